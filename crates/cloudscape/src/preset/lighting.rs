//! Light transport through the clouds, and the lights.

use super::density::BIG;
use super::param::{flag, group, invalid, other, other_value, range, Widget};
use crate::error::{check_f32, check_vec3, Result};
use serde::{Deserialize, Serialize};

crate::params! {
    /// Light transport through the clouds.
    ///
    /// Two modes ([`LightingMode`]): the report's artistic parameters (separate view and light
    /// absorption, albedo 1), or physical units (one extinction coefficient in 1/m and a
    /// single-scattering albedo). Both share the phase function, the multiple-scattering
    /// approximation and the ambient light.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct LightingParams {
        /// Artistic (the report's parameters) or physical units.
        pub mode: LightingMode = LightingMode::Artistic, other("`Artistic` or `Physical`");
        /// Artistic mode: extinction coefficient of the view rays, per meter at density 1 (Beer's
        /// law). Not used in the physical mode.
        pub cloud_absorption: f32 = 0.04, range(0.0, 1.0e6).unit("1/m");
        /// Artistic mode: extinction coefficient of the light rays (toward the lights and for cloud
        /// shadows), per meter at density 1. Lower than `cloud_absorption` brightens cloud
        /// interiors, the report's stand-in for multiple scattering. Not used in the physical mode.
        pub light_absorption: f32 = 0.03, range(0.0, 1.0e6).unit("1/m");
        /// Physical mode: extinction coefficient `sigma_t` in 1/m at density 1, for view and light
        /// rays alike (water clouds: about 0.02 to 0.1 1/m). Not used in the artistic mode.
        pub extinction: f32 = 0.04, range(0.0, 1.0e6).unit("1/m");
        /// Physical mode: single-scattering albedo `sigma_s / sigma_t` (about 0.99 for water
        /// clouds); the rest is absorbed. The artistic mode scatters everything (albedo 1).
        pub albedo: f32 = 0.99, range(0.0, 1.0);
        /// Henyey-Greenstein asymmetry g of the forward lobe, in (-1, 1): > 0 scatters forward, a
        /// bright silver lining toward the sun.
        pub forward_scattering: f32 = 0.6, range(-0.99, 0.99);
        /// Asymmetry g of the second (backward) lobe of the dual-lobe phase, in (-1, 1); usually
        /// negative.
        pub back_scattering: f32 = -0.3, range(-0.99, 0.99);
        /// Weight of the backward lobe, 0 (single-lobe Henyey-Greenstein) to 1.
        pub lobe_blend: f32 = 0.0, range(0.0, 1.0);
        /// Multiple scattering approximated by octaves of single scattering (Wrenninge).
        pub multiple_scattering: MultipleScattering = MultipleScattering::default(), group();
        /// Artistic mode: strength of Horizon Zero Dawn's Beer-Powder term `1 - exp(-2 tau)`, which
        /// darkens the edges facing the light (0 = off, 1 = full). Not used in the physical mode.
        pub powder: f32 = 0.0, range(0.0, 1.0);
        /// Scale of the ambient sky light inside the clouds and on solids.
        pub ambient_strength: f32 = 0.6, range(0.0, 100.0);
        /// Height-based occlusion of the ambient light inside the clouds: at the bottom of the
        /// domain the sky's light is `1 - ambient_occlusion` of that at the top, and at the top
        /// the ground's light is `1 - ambient_occlusion` of that at the bottom.
        pub ambient_occlusion: f32 = 0.5, range(0.0, 1.0);
        /// Integrate in-scattering analytically over each step (Hillaire 2016) instead of the
        /// report's `density * step` sum; converges with fewer steps.
        pub energy_conserving: bool = true, flag();
    }
}

/// Which parameters set the extinction and the scattering.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LightingMode {
    /// The report's parameters: `cloud_absorption` for view rays, `light_absorption` for light
    /// rays, everything scattered (albedo 1), the Beer-Powder option.
    #[default]
    Artistic,
    /// Physical units: `extinction` (1/m) for every ray, `albedo`, no Beer-Powder term. With the
    /// lights' intensities as irradiance and the sky as radiance, the output is radiance in the
    /// same unit.
    Physical,
}
other_value!(LightingMode);

crate::params! {
    /// Multiple scattering after Wrenninge, *Oz: The Great and Volumetric* (SIGGRAPH 2013 talk):
    /// the in-scattered light is a sum of `octaves` single-scattering terms; octave `i` has its
    /// scattering scaled by `contribution^i`, its extinction (along the view ray and toward the
    /// lights) by `extinction^i` and the phase eccentricity g by `eccentricity^i`, so the higher
    /// octaves reach deeper and spread wider, as multiply scattered light does. One octave is single
    /// scattering; energy is conserved when `contribution <= extinction`. The defaults were fitted
    /// against path-traced references (`tools/reference/`, `cargo run --example validate -- --sweep`).
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct MultipleScattering {
        /// The model: Wrenninge's `Octaves` (the fields below), or `Diffusion`, flux-limited
        /// diffusion of the once-scattered light solved on a grid after each change of the
        /// density or the lights, in the box domain, where it ignores the octave fields. The
        /// cloud layers and wgpu's GL backend (no 3D storage) use the octave fields instead.
        pub model: MultipleScatteringModel = MultipleScatteringModel::Octaves, other("`Octaves` or `Diffusion`");
        /// Number of octaves, 1 (single scattering) to 8; the physical presets use 3.
        pub octaves: u32 = 1, range(1.0, 8.0);
        /// Contribution factor `a` per octave (scattering).
        pub contribution: f32 = 0.4, range(0.0, 1.0);
        /// Extinction factor `b` per octave (view and light rays).
        pub extinction: f32 = 0.4, range(0.0, 1.0);
        /// Phase eccentricity factor `c` per octave.
        pub eccentricity: f32 = 0.5, range(0.0, 1.0);
        /// How far the octaves follow the medium (0 = Wrenninge's fixed factors, 1 = carried
        /// from the medium they were fitted on to this one's albedo and phase by similarity
        /// theory; see [`MultipleScattering::octave_scales`]).
        pub similarity: f32 = 0.0, range(0.0, 1.0);
    }
}

/// How light scattered more than once is approximated ([`MultipleScattering::model`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum MultipleScatteringModel {
    /// Wrenninge's octaves of single scattering (the octave fields), along the march.
    #[default]
    Octaves,
    /// Flux-limited diffusion (Koerner et al. 2014): the fluence of the once-scattered light
    /// solved on a grid of at most 32 cells a side over the box, after each change of the
    /// density or the lights (`shaders/cloud_diffusion.wgsl`), looked up once per sample with
    /// its forward lobe (the diffusing light still travels mostly along the light). No fitted
    /// constant. The cloud layers (and wgpu's GL backend) use the octave fields instead.
    Diffusion,
}
other_value!(MultipleScatteringModel);

/// Per-octave scales of the octave factors for one medium ([`MultipleScattering::octave_scales`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OctaveScales {
    /// Octave o's extinction is `extinction^o * extinction_scale[o]`.
    pub extinction: [f32; 8],
    /// Octave o's scattering is `contribution^o * contribution_scale[o]`.
    pub contribution: [f32; 8],
}

impl MultipleScattering {
    /// Single scattering only.
    pub fn off() -> Self {
        Self { octaves: 1, ..Self::default() }
    }

    /// The fitted defaults with 3 octaves (see `tools/reference/`).
    pub fn on() -> Self {
        Self { octaves: 3, ..Self::default() }
    }

    /// Flux-limited diffusion (see [`MultipleScatteringModel::Diffusion`]).
    pub fn diffusion() -> Self {
        Self { model: MultipleScatteringModel::Diffusion, ..Self::on() }
    }

    /// True when light scattered more than once is added: diffusion, or more than one octave.
    pub fn is_on(&self) -> bool {
        self.model == MultipleScatteringModel::Diffusion || self.octaves > 1
    }

    /// The albedo the default factors were fitted at (the validation blob, `tools/reference/`).
    pub const FIT_ALBEDO: f32 = 0.99;
    /// The Henyey-Greenstein g the default factors were fitted at.
    pub const FIT_G: f32 = 0.6;

    /// The per-octave scales for a medium of single-scattering `albedo` and mean cosine `g`.
    ///
    /// With `similarity` 0 they are 1: Wrenninge's octaves, the same factors in every medium.
    /// Fitted on one medium (albedo 0.99, g 0.6), those put about twice the path tracer's light
    /// into a cloud of albedo 0.9 and too little into one of albedo 0.999 (the hold-out scenes,
    /// issue 15): in a thick cloud, multiply scattered light decays as the diffusion mode
    /// `exp(-kappa tau)`, `kappa = sqrt(3 (1 - albedo) (1 - albedo g))` (diffusion theory of
    /// the similarity-reduced medium; Ishimaru 1978, Koerner et al. 2014), and kappa is 0.11 in
    /// the fitted medium, 0.37 at albedo 0.9 and 0.02 at 0.999 with g 0.85. With `similarity` 1
    /// octave o's extinction is scaled by `(kappa / kappa_fit)^(o / (N - 1))`, so that the last
    /// of the N octaves decays with the medium's diffusion mode as the fitted one did with the
    /// fitted medium's; the contributions stay. Values in between blend the exponent. In the
    /// fitted medium both models are the same. An albedo above 0.9999 counts as 0.9999 (the
    /// artistic mode's albedo 1 would otherwise take all extinction from the higher octaves).
    ///
    /// Whatever the similarity, each octave's contribution follows the albedo of the light's
    /// scattering orders: light that scattered n times carries albedo^n, so octave o, fitted
    /// at `FIT_ALBEDO`, is scaled by `(albedo / FIT_ALBEDO)^(n_o - 1)` (the shader multiplies
    /// by the albedo once), where n_o is the number of scattering events the octave stands
    /// for. Octave o reaches `extinction^-o` times as deep as single scattering; diffusing
    /// light penetrates as the square root of its event count, so n_o = `extinction^(-2 o)`
    /// (1 for single scattering, 6.25 and 39 for the fitted 0.4), at most
    /// [`MAX_OCTAVE_EVENTS`](Self::MAX_OCTAVE_EVENTS). Nothing was fitted: on the hold-out
    /// scenes (issue 15) it cut the mean multiple-scattering error from 38.4% to 23.8% and the
    /// worst from 110.6% (the absorbing stratus, albedo 0.9, twice too bright) to 47.5%; in
    /// the fitted medium it is 1.
    pub fn octave_scales(&self, albedo: f32, g: f32) -> OctaveScales {
        let kappa = |albedo: f32, g: f32| (3.0 * (1.0 - albedo).max(1.0e-4) * (1.0 - albedo * g).max(1.0e-4)).sqrt();
        let ratio = kappa(albedo.clamp(0.0, 1.0), g.clamp(-0.99, 0.99)) / kappa(Self::FIT_ALBEDO, Self::FIT_G);
        let w = self.similarity.clamp(0.0, 1.0);
        let last = self.octaves.clamp(2, 8) - 1;
        let mut out = OctaveScales { extinction: [1.0; 8], contribution: [1.0; 8] };
        for (o, e) in out.extinction.iter_mut().enumerate() {
            *e = ratio.powf(w * o as f32 / last as f32);
        }
        let per_order = (albedo.clamp(0.0, 0.9999) / Self::FIT_ALBEDO).max(1.0e-6);
        let deeper = 1.0 / self.extinction.clamp(0.05, 1.0);
        for (o, c) in out.contribution.iter_mut().enumerate() {
            let events = deeper.powf(2.0 * o as f32).min(Self::MAX_OCTAVE_EVENTS);
            *c = per_order.powf(events - 1.0);
        }
        out
    }

    /// The most scattering events an octave stands for in [`octave_scales`](Self::octave_scales)'s
    /// albedo weighting (the artistic mode's albedo 1, taken as 0.9999, scales such an octave
    /// by 2.7).
    pub const MAX_OCTAVE_EVENTS: f32 = 100.0;
}

impl LightingParams {
    /// Rejects NaN and out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        super::param::check(self, "lighting")
    }

    /// The phase function's mean cosine: `mix(forward_scattering, back_scattering, lobe_blend)`.
    pub fn phase_mean_cosine(&self) -> f32 {
        let blend = self.lobe_blend.clamp(0.0, 1.0);
        (1.0 - blend) * self.forward_scattering + blend * self.back_scattering
    }

    /// Extinction per meter at density 1 of the view rays, of the light rays, and the
    /// single-scattering albedo, in the current mode.
    pub fn coefficients(&self) -> (f32, f32, f32) {
        match self.mode {
            LightingMode::Artistic => (self.cloud_absorption, self.light_absorption, 1.0),
            LightingMode::Physical => (self.extinction, self.extinction, self.albedo),
        }
    }

    /// The Beer-Powder strength in the current mode (0 in the physical mode).
    pub fn powder_strength(&self) -> f32 {
        match self.mode {
            LightingMode::Artistic => self.powder,
            LightingMode::Physical => 0.0,
        }
    }

    /// Physical units with multiple scattering on: the defaults of the physical mode.
    pub fn physical() -> Self {
        Self { mode: LightingMode::Physical, multiple_scattering: MultipleScattering::on(), ..Self::default() }
    }

    /// The fields that do not apply in the current mode (the editor greys them out); `layer`:
    /// the cloud layers are on, where the `Diffusion` model falls back to the octave fields.
    pub fn unused_fields(&self, layer: bool) -> &'static [&'static str] {
        const OCTAVES: [&str; 5] = [
            "multiple_scattering.octaves",
            "multiple_scattering.contribution",
            "multiple_scattering.extinction",
            "multiple_scattering.eccentricity",
            "multiple_scattering.similarity",
        ];
        const ARTISTIC: [&str; 2] = ["extinction", "albedo"];
        const PHYSICAL: [&str; 3] = ["cloud_absorption", "light_absorption", "powder"];
        const ARTISTIC_DIFFUSION: [&str; 7] = concat_names(ARTISTIC, OCTAVES);
        const PHYSICAL_DIFFUSION: [&str; 8] = concat_names(PHYSICAL, OCTAVES);
        let diffusion = self.multiple_scattering.model == MultipleScatteringModel::Diffusion && !layer;
        match (self.mode, diffusion) {
            (LightingMode::Artistic, false) => &ARTISTIC,
            (LightingMode::Physical, false) => &PHYSICAL,
            (LightingMode::Artistic, true) => &ARTISTIC_DIFFUSION,
            (LightingMode::Physical, true) => &PHYSICAL_DIFFUSION,
        }
    }
}

/// `a` then `b` (N = A + B).
const fn concat_names<const A: usize, const B: usize, const N: usize>(
    a: [&'static str; A],
    b: [&'static str; B],
) -> [&'static str; N] {
    let mut out = [""; N];
    let mut i = 0;
    while i < A {
        out[i] = a[i];
        i += 1;
    }
    while i < N {
        out[i] = b[i - A];
        i += 1;
    }
    out
}

/// A light source.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Light {
    /// Directional or point.
    pub kind: LightKind,
    /// Linear RGB color, each channel in [0, 1] (intensity is separate).
    #[serde(default = "white")]
    pub color: [f32; 3],
    /// Directional: irradiance on a plane facing the light. Point: radiant intensity (watts
    /// per steradian, divided by the squared distance in meters).
    pub intensity: f32,
}

fn white() -> [f32; 3] {
    [1.0, 1.0, 1.0]
}

/// Where a light is.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum LightKind {
    /// Infinitely far away, like the sun.
    Directional {
        /// Points from the scene toward the light; normalized on use; must not be zero.
        direction: [f32; 3],
    },
    /// A point in the scene.
    Point {
        /// Position in meters.
        position: [f32; 3],
    },
}

/// The sun of a light list: the first directional light with a usable direction. Every part of
/// Cloudscape that needs "the sun" (the physical sky, the shadow map, the light through the
/// air) asks this one function.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sun {
    /// Index in the light list.
    pub index: usize,
    /// Unit vector toward the sun.
    pub direction: [f32; 3],
    /// `color * intensity`: the irradiance on a plane facing the sun (above the air).
    pub irradiance: [f32; 3],
}

/// The sun of `lights` (see [`Sun`]); `None` without a directional light.
pub fn sun(lights: &[Light]) -> Option<Sun> {
    lights.iter().enumerate().find_map(|(index, l)| match l.kind {
        LightKind::Directional { direction } => {
            normalize(direction).map(|direction| Sun { index, direction, irradiance: l.color.map(|c| c * l.intensity) })
        }
        LightKind::Point { .. } => None,
    })
}

impl Light {
    /// A directional light (the sun); `direction` points toward it.
    pub fn directional(direction: [f32; 3], color: [f32; 3], intensity: f32) -> Self {
        Self { kind: LightKind::Directional { direction }, color, intensity }
    }

    /// A point light at `position`.
    pub fn point(position: [f32; 3], color: [f32; 3], intensity: f32) -> Self {
        Self { kind: LightKind::Point { position }, color, intensity }
    }

    /// The valid ranges of a light's fields (the editor's widgets read them).
    pub const COLOR: super::param::Spec = range(0.0, 1.0).widget(Widget::Color);
    /// See [`COLOR`](Self::COLOR).
    pub const INTENSITY: super::param::Spec = range(0.0, 1.0e9);
    /// See [`COLOR`](Self::COLOR).
    pub const POSITION: super::param::Spec = range(-BIG, BIG).unit("m").step(5.0);

    /// Rejects NaN, negative colors and zero directions; `index` names the light.
    pub fn validate(&self, index: usize) -> Result<()> {
        let field = |name: &str| format!("lights[{index}].{name}");
        let (c, i, p) = (Self::COLOR, Self::INTENSITY, Self::POSITION);
        check_vec3(&field("color"), self.color, c.min as f32, c.max as f32)?;
        check_f32(&field("intensity"), self.intensity, i.min as f32, i.max as f32)?;
        match &self.kind {
            LightKind::Directional { direction } => {
                check_vec3(&field("direction"), *direction, p.min as f32, p.max as f32)?;
                normalize(*direction).ok_or_else(|| {
                    invalid(field("direction"), format!("{direction:?}"), "a non-zero vector pointing toward the light")
                })?;
            }
            LightKind::Point { position } => check_vec3(&field("position"), *position, p.min as f32, p.max as f32)?,
        }
        Ok(())
    }
}

/// Checks a light list: at most [`MAX_LIGHTS`](crate::MAX_LIGHTS) lights, each valid.
pub fn validate_lights(lights: &[Light]) -> Result<()> {
    if lights.len() > super::MAX_LIGHTS {
        return Err(invalid(
            "lights",
            format!("{} lights", lights.len()),
            format!("at most {} lights", super::MAX_LIGHTS),
        ));
    }
    for (i, light) in lights.iter().enumerate() {
        light.validate(i)?;
    }
    Ok(())
}

/// Normalizes a vector; `None` for zero, tiny or non-finite vectors.
pub fn normalize(v: [f32; 3]) -> Option<[f32; 3]> {
    let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if len.is_finite() && len > 1.0e-6 {
        Some([v[0] / len, v[1] / len, v[2] / len])
    } else {
        None
    }
}

#[cfg(test)]
mod octave_tests {
    use super::MultipleScattering;

    #[test]
    fn similarity_scales_the_octaves_to_the_medium() {
        let fixed = MultipleScattering::on();
        let carried = MultipleScattering { similarity: 1.0, ..MultipleScattering::on() };
        // Wrenninge's fixed factors, and any model in the medium it was fitted on: no scaling.
        assert_eq!(fixed.octave_scales(0.9, 0.3).extinction, [1.0; 8]);
        let fit = carried.octave_scales(MultipleScattering::FIT_ALBEDO, MultipleScattering::FIT_G);
        assert!(fit.extinction.iter().all(|e| (e - 1.0).abs() < 1.0e-5), "{fit:?}");
        // A more absorbing medium: multiply scattered light decays faster, more so in the
        // higher octaves; the last of the 3 octaves by kappa's ratio (0.371 / 0.110).
        let dark = carried.octave_scales(0.9, 0.6);
        assert!(dark.extinction[1] > 1.0 && dark.extinction[2] > dark.extinction[1]);
        assert!((dark.extinction[2] - 3.37).abs() < 0.02, "{dark:?}");
        // A brighter one: it reaches deeper.
        let bright = carried.octave_scales(0.999, 0.85);
        assert!(bright.extinction[2] < bright.extinction[1] && bright.extinction[1] < 1.0);
        assert_eq!(fit.contribution, [1.0; 8]);
    }

    #[test]
    fn each_octave_carries_the_albedo_of_its_scattering_orders() {
        let ms = MultipleScattering::on();
        // Octave o stands for 0.4^(-2 o) events: 1, 6.25, 39.06.
        let dark = ms.octave_scales(0.9, 0.6).contribution;
        assert_eq!(dark[0], 1.0);
        let r: f32 = 0.9 / MultipleScattering::FIT_ALBEDO;
        assert!((dark[1] - r.powf(5.25)).abs() < 1.0e-4, "{dark:?}");
        assert!((dark[2] - r.powf(38.0625)).abs() < 1.0e-4, "{dark:?}");
        let bright = ms.octave_scales(0.999, 0.85).contribution;
        assert!(bright[2] > bright[1] && bright[1] > 1.0, "{bright:?}");
        // Bounded for albedo 1 and many octaves.
        let all = MultipleScattering { octaves: 8, ..ms }.octave_scales(1.0, 0.6).contribution;
        let most = (0.9999f32 / MultipleScattering::FIT_ALBEDO).powf(MultipleScattering::MAX_OCTAVE_EVENTS - 1.0);
        assert!(all.iter().all(|c| c.is_finite() && *c <= most * 1.0001), "{all:?}");
    }
}
