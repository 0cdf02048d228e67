//! The sky-wide cloud layers over a curved planet (the default domain): their altitudes,
//! coverage, type and wind, and the tiling noise they are evaluated from while marching
//! (Schneider, "The Real-time Volumetric Cloudscapes of Horizon Zero Dawn", SIGGRAPH 2015).

use super::param::{flag, invalid, other, range};
use crate::error::Result;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The most cloud layers (the size of the layer array in the cloud shader).
pub const MAX_LAYERS: usize = 4;

fn default_layers() -> Vec<Layer> {
    vec![Layer::cumulus(), Layer::cirrus()]
}

crate::params! {
    /// The cloud layers: shells between two altitudes over a sphere of
    /// `sky.atmosphere.planet_radius`, centered below the camera, filled from tiling noise and a
    /// weather map while marching, out to `max_distance`.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct LayerParams {
        /// Draw the sky-wide cloud layers (the default). Off: the density box `domain` (density
        /// grids, the validation scenes).
        pub enabled: bool = true, flag();
        /// Scales every layer's coverage: 0 is a clear sky, 1 the layers as declared, 2 overcast.
        pub coverage: f32 = 1.0, range(0.0, 2.0);
        /// Farthest distance marched along a view ray; the clouds fade out over its last fifth.
        pub max_distance: f32 = 120_000.0, range(1000.0, 1.0e6).unit("m");
        /// Gradient sky: distance over which the air dims far clouds to 1/e and replaces them
        /// with the sky's color (the atmosphere's own aerial perspective applies instead).
        pub haze_distance: f32 = 80_000.0, range(100.0, 1.0e7).unit("m");
        /// Side of the base-shape noise tile (Perlin-Worley and Worley fBm), before each layer's
        /// `scale`.
        pub shape_scale: f32 = 6000.0, range(10.0, 1.0e6).unit("m").section("Noise");
        /// Side of the detail noise tile (Worley fBm), before each layer's `scale`.
        pub detail_scale: f32 = 900.0, range(1.0, 1.0e5).unit("m").section("Noise");
        /// How much the detail noise erodes the shape's edges (Schneider's remap; 0 = none).
        pub detail_strength: f32 = 0.4, range(0.0, 1.0).section("Noise");
        /// Side of the 2D curl-noise tile that distorts the detail lookup.
        pub curl_scale: f32 = 4000.0, range(10.0, 1.0e6).unit("m").section("Noise");
        /// Displacement of the detail lookup by the curl noise, in detail tiles (0 = off).
        pub curl_strength: f32 = 0.3, range(0.0, 4.0).section("Noise");
        /// Side of the weather map's tile (it repeats beyond).
        pub weather_scale: f32 = 40_000.0, range(100.0, 1.0e7).unit("m").section("Weather");
        /// Procedural weather map: features across the tile (whole numbers, so that it tiles).
        pub weather_frequency: u32 = 5, range(1.0, 64.0).section("Weather");
        /// Optional weather map (PNG, square, 8-bit RGB or RGBA, 16 to 4096 pixels a side)
        /// replacing the procedural one: red = coverage, green = cloud type (0 stratus .. 1
        /// cumulonimbus), blue = density. It tiles `weather_scale`. A relative path is relative
        /// to the working directory.
        pub weather_map: Option<PathBuf> = None, other("PNG path or None");
        /// The weather map drifts at this fraction of each layer's wind (slower than the shapes).
        pub weather_drift: f32 = 0.5, range(0.0, 4.0).section("Weather");
        /// The detail noise drifts at this multiple of each layer's wind.
        pub detail_drift: f32 = 1.5, range(0.0, 4.0).section("Noise");
        /// The layers, up to 4 (`Layer(bottom: m, top: m, coverage: 0..1, cloud_type: 0..3, ...)`),
        /// each marched with `quality.primary_steps` times its share of the thickest layer's
        /// thickness (at least 8).
        pub layers: Vec<Layer> = default_layers(), other("1 to 4 layers");
    }
}

crate::params! {
    /// One cloud layer.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct Layer {
        /// Altitude of the layer's base above the ground under the camera (world y = 0).
        pub bottom: f32 = 1500.0, range(0.0, 100_000.0).unit("m").step(10.0);
        /// Altitude of the layer's top; above `bottom`.
        pub top: f32 = 3500.0, range(0.0, 100_000.0).unit("m").step(10.0);
        /// Fraction of the sky the layer covers (0 clear .. 1 overcast), applied to the weather
        /// map's coverage.
        pub coverage: f32 = 0.4, range(0.0, 1.0);
        /// Vertical profile: 0 stratus, 1 stratocumulus, 2 cumulus, 3 cumulonimbus; fractions
        /// blend.
        pub cloud_type: f32 = 2.0, range(0.0, 3.0);
        /// How far the weather map's type channel replaces `cloud_type` (0 = not at all).
        pub type_variation: f32 = 0.3, range(0.0, 1.0);
        /// Density at the cores (dimensionless; times the lighting's extinction).
        pub density: f32 = 1.0, range(0.0, 1.0e6);
        /// Wind: the shapes drift with it (the weather map and the detail at their own rates);
        /// `animation.wind` is added.
        pub wind: [f32; 3] = [8.0, 0.0, 3.0], range(-1000.0, 1000.0).unit("m/s").step(0.5);
        /// How far the cloud tops lean downwind of their bases.
        pub skew: f32 = 500.0, range(-100_000.0, 100_000.0).unit("m");
        /// Scales the layer's shape and detail noise tiles (larger: broader, smoother clouds).
        pub scale: f32 = 1.0, range(0.05, 100.0);
    }
}

impl Layer {
    /// Fair-weather cumulus from 1.5 to 3.5 km.
    pub fn cumulus() -> Self {
        Self::default()
    }

    /// A thin, wispy high layer (cirrus / cirrostratus) from 8 to 8.6 km, moving faster.
    pub fn cirrus() -> Self {
        Self {
            bottom: 8000.0,
            top: 8600.0,
            coverage: 0.4,
            cloud_type: 1.0,
            type_variation: 0.0,
            density: 0.06,
            wind: [25.0, 0.0, 10.0],
            skew: 0.0,
            scale: 3.0,
        }
    }

    /// Rejects NaN, out-of-range values and a top not above the bottom; `index` names the layer.
    pub fn validate(&self, index: usize) -> Result<()> {
        let prefix = format!("layer.layers[{index}]");
        super::param::check(self, &prefix)?;
        if self.top - self.bottom < 1.0 {
            return Err(invalid(
                format!("{prefix}.top"),
                self.top.to_string(),
                format!("at least 1 m above {prefix}.bottom = {}", self.bottom),
            ));
        }
        Ok(())
    }

    /// Thickness, meters.
    pub fn thickness(&self) -> f32 {
        self.top - self.bottom
    }
}

impl LayerParams {
    /// Rejects NaN, out-of-range values, bad layers and more than [`MAX_LAYERS`].
    pub fn validate(&self) -> Result<()> {
        super::param::check(self, "layer")?;
        if self.layers.len() > MAX_LAYERS {
            return Err(invalid(
                "layer.layers",
                format!("{} layers", self.layers.len()),
                format!("at most {MAX_LAYERS} layers"),
            ));
        }
        for (i, l) in self.layers.iter().enumerate() {
            l.validate(i)?;
        }
        Ok(())
    }

    /// The layers' wind (the first layer's, plus `global`): what temporal reprojection follows.
    pub fn motion_wind(&self, global: [f32; 3]) -> [f32; 3] {
        let w = self.layers.first().map_or([0.0; 3], |l| l.wind);
        [w[0] + global[0], w[1] + global[1], w[2] + global[2]]
    }
}
