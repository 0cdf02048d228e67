//! The sky: the gradient, the physical atmosphere's parameters, the constant environment and
//! the sun disk.

use super::param::{group, other, other_value, range, Widget};
use crate::error::Result;
use serde::{Deserialize, Serialize};

crate::params! {
    /// The sky: what is seen behind the clouds and lights them as ambient light, and the sun disk.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct SkyParams {
        /// Gradient (the colors below), a physical atmosphere, or a constant environment.
        pub model: SkyModel = SkyModel::Gradient, other("`Gradient`, `Atmosphere` or `Constant`");
        /// Gradient: linear radiance straight up.
        pub zenith: [f32; 3] = [0.12, 0.26, 0.62], range(0.0, 1.0e5).widget(Widget::Radiance);
        /// Gradient: linear radiance at the horizon.
        pub horizon: [f32; 3] = [0.45, 0.56, 0.72], range(0.0, 1.0e5).widget(Widget::Radiance);
        /// Gradient: linear radiance below the horizon (seen where there is no ground).
        pub below_horizon: [f32; 3] = [0.2, 0.2, 0.2], range(0.0, 1.0e5).widget(Widget::Radiance);
        /// Constant: the environment's radiance in every direction (background and ambient light;
        /// no sun disk).
        pub constant_radiance: [f32; 3] = [0.0; 3], range(0.0, 1.0e5).widget(Widget::Radiance);
        /// Atmosphere: the physical sky's parameters.
        pub atmosphere: AtmosphereParams = AtmosphereParams::default(), group();
        /// Angular diameter of the sun disk (0 hides it).
        pub sun_disk_degrees: f32 = 0.8, range(0.0, 20.0).unit("°");
        /// Radiance of the sun disk, as a multiple of the light's irradiance.
        pub sun_disk_intensity: f32 = 20.0, range(0.0, 1.0e6);
    }
}

/// How the sky's radiance is made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SkyModel {
    /// A vertical gradient of `zenith`, `horizon` and `below_horizon`.
    #[default]
    Gradient,
    /// A physical atmosphere (Rayleigh, Mie and ozone) lit by the sun ([`crate::Preset::sun`]):
    /// the sky color, the sun's color through the air, and aerial perspective follow the sun's
    /// elevation (see [`crate::Sky`]).
    Atmosphere,
    /// A constant environment of `constant_radiance`: the background, the ambient light, and no
    /// sun disk (the setting of the path-traced validation scenes).
    Constant,
}
other_value!(SkyModel);

crate::params! {
    /// Parameters of the physical atmosphere ([`SkyModel::Atmosphere`]); the physics is in
    /// [`crate::Sky`].
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct AtmosphereParams {
        /// Altitude above sea level of the world's y = 0.
        pub altitude: f32 = 0.0, range(-500.0, 50_000.0).unit("m");
        /// Radius of the planet (Earth's by default, Hillaire 2020); the atmosphere is 100 km
        /// thick above it. A smaller planet drops the horizon below eye level sooner with altitude.
        pub planet_radius: f32 = 6_360_000.0, range(100_000.0, 1.0e9).unit("m");
        /// Multiplier of the Rayleigh scattering (1 = clear air).
        pub rayleigh: f32 = 1.0, range(0.0, 10.0);
        /// Multiplier of the Mie (aerosol) scattering and absorption (1 = Hillaire's clear day;
        /// larger is hazier).
        pub mie: f32 = 1.0, range(0.0, 100.0);
        /// Mie phase asymmetry g (the bright halo around the sun).
        pub mie_g: f32 = 0.8, range(0.0, 0.99);
        /// Multiplier of the ozone absorption (what keeps the sky blue at twilight).
        pub ozone: f32 = 1.0, range(0.0, 10.0);
        /// Albedo of the planet's ground, seen below the horizon (and reflecting light back
        /// into the air's multiple scattering).
        pub ground_albedo: f32 = 0.1, range(0.0, 1.0);
        /// Strength of the air's multiple scattering (Hillaire 2020's transfer table: 1
        /// physical, 0 single scattering only). It lifts the twilight sky and the horizon.
        pub multiple_scattering: f32 = 1.0, range(0.0, 1.0);
        /// Strength of aerial perspective on the clouds and solids (0 off, 1 physical).
        pub aerial_perspective: f32 = 1.0, range(0.0, 10.0);
    }
}

impl AtmosphereParams {
    /// Rejects NaN and out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        super::param::check(self, "sky.atmosphere")
    }
}

impl SkyParams {
    /// Rejects NaN and out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        super::param::check(self, "sky")
    }

    /// Ambient radiance for solids and clouds of the gradient and constant models: the mean of
    /// zenith and horizon, or the constant radiance. (The atmosphere's ambient light depends on
    /// the sun: see [`crate::atmosphere::Sky`].)
    pub fn ambient(&self) -> [f32; 3] {
        match self.model {
            SkyModel::Constant => self.constant_radiance,
            _ => [
                0.5 * (self.zenith[0] + self.horizon[0]),
                0.5 * (self.zenith[1] + self.horizon[1]),
                0.5 * (self.zenith[2] + self.horizon[2]),
            ],
        }
    }
}
