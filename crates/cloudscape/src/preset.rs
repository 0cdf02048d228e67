//! Presets: every parameter of a Cloudscape render in one serde struct, saved as RON.
//!
//! The preset file is the source of truth: the still renderer, the editor and the library's
//! [`Renderer`](crate::Renderer) read every parameter from it, and nothing else changes the
//! look. Field names follow the vocabulary of the report the renderer grew from
//! (`density_max`, `light_absorption`, `cloud_absorption`, `forward_scattering`, `alpha`,
//! `octaves`, ...). Missing fields take their defaults; unknown fields are errors, so a typo
//! never passes silently. [`Preset::validate`] rejects NaN and out-of-range values with a message
//! naming the field and its valid range.
//!
//! Conventions: right-handed coordinates, +Y up, distances in meters, colors linear (not sRGB).

use crate::error::{check_f32, check_u32, check_vec3, Error, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The preset format version this build reads and writes.
pub const PRESET_VERSION: u32 = 1;
/// The most lights a scene may have (the size of the light array in `cloud.wgsl`).
pub const MAX_LIGHTS: usize = 8;

/// Every parameter of a render.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Preset {
    /// Format version; must be [`PRESET_VERSION`].
    pub version: u32,
    /// The box that holds the clouds.
    pub domain: Domain,
    /// How the density volume is generated.
    pub density: DensityParams,
    /// How light travels through the clouds.
    pub lighting: LightingParams,
    /// The lights (1 to [`MAX_LIGHTS`]; 0 renders only ambient light).
    pub lights: Vec<Light>,
    /// Sky colors and sun disk.
    pub sky: SkyParams,
    /// Sample counts, volume resolution and the accelerations.
    pub quality: QualityParams,
    /// Wind and evolution of the clouds over time.
    pub animation: AnimationParams,
    /// The viewpoint.
    pub camera: CameraParams,
    /// The solid geometry of the built-in scene.
    pub scene: SceneParams,
    /// Display mapping.
    pub output: OutputParams,
}

/// The axis-aligned box that holds the clouds, in meters. Density is zero outside it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Domain {
    /// Lower corner (meters).
    pub min: [f32; 3],
    /// Upper corner (meters); larger than `min` on every axis.
    pub max: [f32; 3],
}

/// Density generation (the report's section 2.1, plus Worley, curl noise and cloud types).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DensityParams {
    /// Noise seed: the same seed gives the same volume, bit for bit, on the same adapter.
    pub seed: u32,
    /// fBm octaves of the base shape (1..=10).
    pub octaves: u32,
    /// Base-shape frequency, in features across the domain's larger horizontal side.
    pub frequency: f32,
    /// Amplitude factor from one octave to the next (the report's 0.7).
    pub gain: f32,
    /// Frequency factor from one octave to the next (the report's 2.58).
    pub lacunarity: f32,
    /// Offset added to the noise position per octave index, decorrelating octaves.
    pub octave_offset: [f32; 3],
    /// Fraction of the sky the coverage map lets clouds into (0 clear .. 1 overcast).
    pub coverage: f32,
    /// Frequency of the 2D coverage map, in features across the domain.
    pub coverage_frequency: f32,
    /// Exponent of the height factor `1 - |h|`; larger rounds the clouds more.
    pub alpha: f32,
    /// Frequency of the detail noise subtracted from the shape.
    pub detail_frequency: f32,
    /// fBm octaves of the detail noise (0 disables it).
    pub detail_octaves: u32,
    /// How much of the detail noise is subtracted (0 = none).
    pub detail_strength: f32,
    /// Density at the cores of the clouds (scales the whole volume).
    pub density_max: f32,
    /// Blend of the base shape from simplex fBm (0) to inverted Worley fBm (1).
    pub worley_mix: f32,
    /// Frequency of the Worley cells, in cells across the domain.
    pub worley_frequency: f32,
    /// Displacement of the detail lookup by curl noise, in detail-noise units (0 = off).
    pub curl_strength: f32,
    /// Frequency of the curl noise, in features across the domain.
    pub curl_frequency: f32,
    /// Vertical profile: 0 stratus, 1 stratocumulus, 2 cumulus, 3 cumulonimbus; fractions blend.
    pub cloud_type: f32,
    /// Translation of the noise, in noise units (the domain's larger horizontal side is 1):
    /// animate it for wind.
    pub wind_offset: [f32; 3],
    /// Optional weather map (PNG): red = coverage, green = cloud type (0 stratus .. 1
    /// cumulonimbus), mapped onto the domain's x/z extent. Replaces the noise coverage and
    /// `cloud_type`. A relative path is relative to the working directory.
    pub weather_map: Option<PathBuf>,
    /// Optional density grid file (`.npy`, float32, indexed `[z][y][x]`) used as the volume in
    /// place of the generated noise; it fills the domain box (voxel centers at
    /// `min + (i + 0.5) / n * (max - min)`, trilinear, clamped to the edge voxel), its shape
    /// replaces `quality.volume_size`, and the other density fields do not apply. It stays in
    /// place (no wind, no evolution). See [`crate::grid`].
    pub file: Option<PathBuf>,
}

/// Light transport through the clouds.
///
/// Two modes ([`LightingMode`]): the report's artistic parameters (separate view and light
/// absorption, albedo 1), or physical units (one extinction coefficient in 1/m and a
/// single-scattering albedo). Both share the phase function, the multiple-scattering
/// approximation and the ambient light.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LightingParams {
    /// Artistic (the report's parameters) or physical units.
    pub mode: LightingMode,
    /// Artistic mode: extinction coefficient of the view rays, per meter at density 1 (Beer's
    /// law). Not used in the physical mode.
    pub cloud_absorption: f32,
    /// Artistic mode: extinction coefficient of the light rays (toward the lights and for cloud
    /// shadows), per meter at density 1. Lower than `cloud_absorption` brightens cloud
    /// interiors, the report's stand-in for multiple scattering. Not used in the physical mode.
    pub light_absorption: f32,
    /// Physical mode: extinction coefficient `sigma_t` in 1/m at density 1, for view and light
    /// rays alike (water clouds: about 0.02 to 0.1 1/m). Not used in the artistic mode.
    pub extinction: f32,
    /// Physical mode: single-scattering albedo `sigma_s / sigma_t` (about 0.99 for water
    /// clouds); the rest is absorbed. The artistic mode scatters everything (albedo 1).
    pub albedo: f32,
    /// Henyey-Greenstein asymmetry g of the forward lobe, in (-1, 1): > 0 scatters forward, a
    /// bright silver lining toward the sun.
    pub forward_scattering: f32,
    /// Asymmetry g of the second (backward) lobe of the dual-lobe phase, in (-1, 1); usually
    /// negative.
    pub back_scattering: f32,
    /// Weight of the backward lobe, 0 (single-lobe Henyey-Greenstein) to 1.
    pub lobe_blend: f32,
    /// Multiple scattering approximated by octaves of single scattering (Wrenninge).
    pub multiple_scattering: MultipleScattering,
    /// Artistic mode: strength of Horizon Zero Dawn's Beer-Powder term `1 - exp(-2 tau)`, which
    /// darkens the edges facing the light (0 = off, 1 = full). Not used in the physical mode.
    pub powder: f32,
    /// Scale of the ambient sky light inside the clouds and on solids.
    pub ambient_strength: f32,
    /// Height-based occlusion of the ambient light inside the clouds: at the bottom of the
    /// domain the ambient light is `1 - ambient_occlusion` of that at the top.
    pub ambient_occlusion: f32,
    /// Integrate in-scattering analytically over each step (Hillaire 2016) instead of the
    /// report's `density * step` sum; converges with fewer steps.
    pub energy_conserving: bool,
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

/// Multiple scattering after Wrenninge, *Oz: The Great and Volumetric* (SIGGRAPH 2013 talk):
/// the in-scattered light is a sum of `octaves` single-scattering terms; octave `i` has its
/// scattering scaled by `contribution^i`, its extinction (along the view ray and toward the
/// lights) by `extinction^i` and the phase eccentricity g by `eccentricity^i`, so the higher
/// octaves reach deeper and spread wider, as multiply scattered light does. One octave is single
/// scattering; energy is conserved when `contribution <= extinction`. The defaults were fitted
/// against path-traced references (`tools/reference/`, `cargo run --example validate -- --sweep`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MultipleScattering {
    /// Number of octaves, 1 (single scattering) to 8.
    pub octaves: u32,
    /// Contribution factor `a` per octave, in [0, 1].
    pub contribution: f32,
    /// Extinction factor `b` per octave (view and light rays), in [0, 1].
    pub extinction: f32,
    /// Phase eccentricity factor `c` per octave, in [0, 1].
    pub eccentricity: f32,
}

impl Default for MultipleScattering {
    fn default() -> Self {
        Self { octaves: 1, contribution: 0.4, extinction: 0.4, eccentricity: 0.5 }
    }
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

    /// True when more than one octave is summed.
    pub fn is_on(&self) -> bool {
        self.octaves > 1
    }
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

/// The sky: what is seen behind the clouds and lights them as ambient light, and the sun disk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SkyParams {
    /// Gradient (the colors below), a physical atmosphere, or a constant environment.
    pub model: SkyModel,
    /// Gradient: linear radiance straight up.
    pub zenith: [f32; 3],
    /// Gradient: linear radiance at the horizon.
    pub horizon: [f32; 3],
    /// Gradient: linear radiance below the horizon (seen where there is no ground).
    pub below_horizon: [f32; 3],
    /// Constant: the environment's radiance in every direction (background and ambient light;
    /// no sun disk).
    pub constant_radiance: [f32; 3],
    /// Atmosphere: the physical sky's parameters.
    pub atmosphere: crate::atmosphere::AtmosphereParams,
    /// Angular diameter of the sun disk in degrees (0 hides it).
    pub sun_disk_degrees: f32,
    /// Radiance of the sun disk, as a multiple of the light's irradiance.
    pub sun_disk_intensity: f32,
}

/// How the sky's radiance is made.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum SkyModel {
    /// A vertical gradient of `zenith`, `horizon` and `below_horizon`.
    #[default]
    Gradient,
    /// A physical atmosphere (Rayleigh, Mie and ozone) lit by the first directional light: the
    /// sky color, the sun's color through the air, and aerial perspective follow the sun's
    /// elevation (see [`crate::atmosphere`]).
    Atmosphere,
    /// A constant environment of `constant_radiance`: the background, the ambient light, and no
    /// sun disk (the setting of the path-traced validation scenes).
    Constant,
}

/// Sample counts and resolution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QualityParams {
    /// Density volume size in voxels (x, y, z); each side up to the device's 3D texture limit.
    pub volume_size: [u32; 3],
    /// Samples along each view ray inside the domain.
    pub primary_steps: u32,
    /// Samples along each light ray.
    pub light_steps: u32,
    /// Longest light ray, in meters.
    pub light_march_distance: f32,
    /// Per-pixel jitter of the sample positions (0 = none, 1 = a full step); hides banding.
    pub jitter: f32,
    /// The view march stops once the transmittance falls below this.
    pub transmittance_cutoff: f32,
    /// Side of the sun's shadow map of the solids in texels (0 turns solid shadows off).
    pub shadow_map_resolution: u32,
    /// Light volume: the optical depth toward each of the first four directional lights is
    /// precomputed into a 3D texture (half the density resolution, at least 64 a side) once per density or light
    /// change, and looked up at every sample. `false` marches toward the light at every sample
    /// (the exact reference mode). Point lights are always marched.
    pub light_volume: bool,
    /// Empty-space skipping: a coarse grid of the maximum density (8^3 voxels a cell) lets
    /// view rays jump over empty cells. Lossless: the samples taken are the same as without it.
    pub empty_space_skipping: bool,
    /// Cloud march resolution as a fraction of the output size, 0.25 to 1; the clouds are
    /// upscaled with depth-aware weights so that their edges stay sharp against solids.
    pub resolution_scale: f32,
    /// Temporal reprojection: each frame traces one pixel of every `n x n` block (1 = off,
    /// 2 = a quarter, 4 = a sixteenth of the pixels), in Bayer order, and reprojects the
    /// others from the previous frames with the camera and cloud motion, clamped to the fresh
    /// neighbours. With a still camera and static clouds the image converges to the image
    /// without it after `n * n` frames.
    pub temporal_subset: u32,
}

/// Quality levels: complete [`QualityParams`] from cheap to expensive. Every level uses the
/// light volume and empty-space skipping; [`QualityParams::reference`] is the exact mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum QualityLevel {
    /// 64^3 volume, 32 steps, half resolution, 1/16 of the pixels per frame.
    Low,
    /// 128^3 volume, 48 steps, half resolution, 1/4 of the pixels per frame.
    Medium,
    /// 128^3 volume, 64 steps, full resolution, no temporal reuse (the default).
    High,
    /// 192^3 volume, 128 steps, 8 light steps, full resolution.
    Ultra,
}

impl QualityLevel {
    /// Every level, cheap to expensive.
    pub const ALL: [QualityLevel; 4] =
        [QualityLevel::Low, QualityLevel::Medium, QualityLevel::High, QualityLevel::Ultra];

    /// The parameters of this level.
    pub fn params(self) -> QualityParams {
        let base = QualityParams::default();
        match self {
            QualityLevel::Low => QualityParams {
                volume_size: [64, 64, 64],
                primary_steps: 32,
                light_steps: 4,
                resolution_scale: 0.5,
                temporal_subset: 4,
                ..base
            },
            QualityLevel::Medium => {
                QualityParams { primary_steps: 48, resolution_scale: 0.5, temporal_subset: 2, ..base }
            }
            QualityLevel::High => base,
            QualityLevel::Ultra => {
                QualityParams { volume_size: [192, 192, 192], primary_steps: 128, light_steps: 8, ..base }
            }
        }
    }

    /// The level's name.
    pub fn name(self) -> &'static str {
        match self {
            QualityLevel::Low => "Low",
            QualityLevel::Medium => "Medium",
            QualityLevel::High => "High",
            QualityLevel::Ultra => "Ultra",
        }
    }
}

/// Animation of the clouds over time (see [`Renderer::set_time`](crate::Renderer::set_time)).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnimationParams {
    /// Wind velocity in meters per second: the clouds drift with it.
    pub wind: [f32; 3],
    /// Evolution of the clouds' shape: noise units per second by which each finer octave of
    /// the base and detail noise moves (octave `i` moves `i` times as far), so that small
    /// features churn while the large shapes stay.
    pub evolution: f32,
    /// Frames over which one regeneration of the volume is spread while animating (1 = the
    /// whole volume every frame; `n` = a slab of `1/n` of it per frame into a second volume,
    /// shown when complete, with the wind drift applied in the march meanwhile).
    pub regeneration_frames: u32,
}

impl Default for AnimationParams {
    fn default() -> Self {
        Self { wind: [0.0; 3], evolution: 0.0, regeneration_frames: 1 }
    }
}

impl AnimationParams {
    /// True when the clouds change over time.
    pub fn is_animated(&self) -> bool {
        self.wind.iter().any(|w| *w != 0.0) || self.evolution != 0.0
    }

    /// Rejects NaN and out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        check_vec3("animation.wind", self.wind, -1000.0, 1000.0)?;
        check_f32("animation.evolution", self.evolution, -10.0, 10.0)?;
        check_u32("animation.regeneration_frames", self.regeneration_frames, 1, 64)?;
        Ok(())
    }
}

/// The viewpoint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraParams {
    /// Eye position, meters.
    pub position: [f32; 3],
    /// Point looked at, meters.
    pub target: [f32; 3],
    /// Vertical field of view, degrees.
    pub fov_y_degrees: f32,
    /// Near plane, meters.
    pub near: f32,
    /// Far plane, meters.
    pub far: f32,
}

/// Solid geometry of the built-in scene.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneParams {
    /// Draw a ground plane.
    pub ground: bool,
    /// Height of the ground plane, meters.
    pub ground_height: f32,
    /// Side of the square ground plane, meters.
    pub ground_size: f32,
    /// Linear albedo of the ground.
    pub ground_albedo: [f32; 3],
    /// Boxes and spheres standing in the scene.
    pub primitives: Vec<Primitive>,
    /// glTF models (`.gltf` or `.glb`), each with its own transform.
    pub models: Vec<ModelParams>,
    /// A procedural heightfield terrain generated on the GPU, or none.
    pub terrain: Option<crate::terrain::TerrainParams>,
}

/// A glTF model placed in the scene: `translation * rotation * scale` applied to the file's
/// own node transforms.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelParams {
    /// The `.gltf` or `.glb` file (relative paths are relative to the working directory).
    pub path: PathBuf,
    /// Position, meters.
    #[serde(default)]
    pub translation: [f32; 3],
    /// Rotation about X, Y and Z in degrees, applied in the order Y, X, Z.
    #[serde(default)]
    pub rotation_degrees: [f32; 3],
    /// Scale on each axis (positive).
    #[serde(default = "ones")]
    pub scale: [f32; 3],
}

fn ones() -> [f32; 3] {
    [1.0, 1.0, 1.0]
}

impl ModelParams {
    /// The model-to-world transform.
    pub fn transform(&self) -> glam::Mat4 {
        let [x, y, z] = self.rotation_degrees.map(f32::to_radians);
        glam::Mat4::from_scale_rotation_translation(
            self.scale.into(),
            glam::Quat::from_euler(glam::EulerRot::YXZ, y, x, z),
            self.translation.into(),
        )
    }
}

/// A box or a sphere.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Primitive {
    /// The shape.
    pub shape: Shape,
    /// Center, meters.
    pub position: [f32; 3],
    /// Linear albedo.
    #[serde(default = "grey")]
    pub albedo: [f32; 3],
}

fn grey() -> [f32; 3] {
    [0.5, 0.5, 0.5]
}

/// A primitive's shape.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Shape {
    /// An axis-aligned box.
    Box {
        /// Half the size on each axis, meters.
        half_extents: [f32; 3],
    },
    /// A sphere.
    Sphere {
        /// Radius, meters.
        radius: f32,
    },
}

/// Display mapping of the HDR image.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputParams {
    /// Linear exposure multiplier before the tonemap (the EXR output is not exposed).
    pub exposure: f32,
}

impl Default for Preset {
    fn default() -> Self {
        Self {
            version: PRESET_VERSION,
            domain: Domain::default(),
            density: DensityParams::default(),
            lighting: LightingParams::default(),
            lights: vec![Light {
                kind: LightKind::Directional { direction: [-0.35, 0.5, 0.75] },
                color: [1.0, 0.93, 0.82],
                intensity: 14.0,
            }],
            sky: SkyParams::default(),
            quality: QualityParams::default(),
            animation: AnimationParams::default(),
            camera: CameraParams::default(),
            scene: SceneParams::default(),
            output: OutputParams::default(),
        }
    }
}

impl Default for Domain {
    fn default() -> Self {
        Self { min: [-1500.0, 600.0, -1500.0], max: [1500.0, 1600.0, 1500.0] }
    }
}

impl Default for DensityParams {
    fn default() -> Self {
        Self {
            seed: 1,
            octaves: 5,
            frequency: 4.0,
            gain: 0.7,
            lacunarity: 2.58,
            octave_offset: [0.37, 1.73, 2.91],
            coverage: 0.6,
            coverage_frequency: 2.0,
            alpha: 1.5,
            detail_frequency: 16.0,
            detail_octaves: 3,
            detail_strength: 0.25,
            density_max: 1.0,
            worley_mix: 0.5,
            worley_frequency: 4.0,
            curl_strength: 0.15,
            curl_frequency: 6.0,
            cloud_type: 2.0,
            wind_offset: [0.0, 0.0, 0.0],
            weather_map: None,
            file: None,
        }
    }
}

impl Default for LightingParams {
    fn default() -> Self {
        Self {
            mode: LightingMode::Artistic,
            cloud_absorption: 0.04,
            light_absorption: 0.03,
            extinction: 0.04,
            albedo: 0.99,
            forward_scattering: 0.6,
            back_scattering: -0.3,
            lobe_blend: 0.0,
            multiple_scattering: MultipleScattering::default(),
            powder: 0.0,
            ambient_strength: 0.6,
            ambient_occlusion: 0.5,
            energy_conserving: true,
        }
    }
}

impl LightingParams {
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
}

impl Default for SkyParams {
    fn default() -> Self {
        Self {
            model: SkyModel::Gradient,
            zenith: [0.12, 0.26, 0.62],
            horizon: [0.45, 0.56, 0.72],
            below_horizon: [0.2, 0.2, 0.2],
            constant_radiance: [0.0, 0.0, 0.0],
            atmosphere: Default::default(),
            sun_disk_degrees: 0.8,
            sun_disk_intensity: 20.0,
        }
    }
}

impl Default for QualityParams {
    fn default() -> Self {
        Self {
            volume_size: [128, 128, 128],
            primary_steps: 64,
            light_steps: 6,
            light_march_distance: 800.0,
            jitter: 1.0,
            transmittance_cutoff: 0.01,
            shadow_map_resolution: 2048,
            light_volume: true,
            empty_space_skipping: true,
            resolution_scale: 1.0,
            temporal_subset: 1,
        }
    }
}

impl QualityParams {
    /// The exact reference mode: a light march at every sample, no empty-space skipping, full
    /// resolution, no temporal reuse (other fields as given). Reference tests render in it.
    pub fn reference(self) -> Self {
        Self { light_volume: false, empty_space_skipping: false, resolution_scale: 1.0, temporal_subset: 1, ..self }
    }

    /// The naive configuration the benchmark compares against: [`reference`](Self::reference)
    /// and no early termination either (every ray takes all its steps).
    pub fn naive(self) -> Self {
        Self { transmittance_cutoff: 0.0, ..self.reference() }
    }

    /// True when the image is built over several frames (temporal reprojection on).
    pub fn is_interactive(&self) -> bool {
        self.temporal_subset > 1
    }
}

impl Default for CameraParams {
    fn default() -> Self {
        Self {
            position: [-400.0, 200.0, -2900.0],
            target: [0.0, 650.0, 0.0],
            fov_y_degrees: 60.0,
            near: 1.0,
            far: 60000.0,
        }
    }
}

impl Default for SceneParams {
    fn default() -> Self {
        Self {
            ground: true,
            ground_height: 0.0,
            ground_size: 40000.0,
            ground_albedo: [0.1, 0.13, 0.07],
            primitives: Vec::new(),
            models: Vec::new(),
            terrain: None,
        }
    }
}

impl Default for OutputParams {
    fn default() -> Self {
        Self { exposure: 1.0 }
    }
}

const BIG: f32 = 1.0e7;

impl Domain {
    /// Size of the box on each axis, meters.
    pub fn size(&self) -> [f32; 3] {
        [self.max[0] - self.min[0], self.max[1] - self.min[1], self.max[2] - self.min[2]]
    }

    /// Rejects non-finite corners and empty boxes.
    pub fn validate(&self) -> Result<()> {
        check_vec3("domain.min", self.min, -BIG, BIG)?;
        check_vec3("domain.max", self.max, -BIG, BIG)?;
        for axis in 0..3 {
            if self.max[axis] - self.min[axis] < 1.0e-3 {
                return Err(Error::InvalidParameter {
                    field: format!("domain.max[{axis}]"),
                    value: format!("{}", self.max[axis]),
                    expected: format!("greater than domain.min[{axis}] = {}", self.min[axis]),
                });
            }
        }
        Ok(())
    }
}

impl DensityParams {
    /// Rejects NaN and out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        check_u32("density.octaves", self.octaves, 1, 10)?;
        check_f32("density.frequency", self.frequency, 0.01, 256.0)?;
        check_f32("density.gain", self.gain, 0.0, 1.0)?;
        check_f32("density.lacunarity", self.lacunarity, 1.0, 4.0)?;
        check_vec3("density.octave_offset", self.octave_offset, -1000.0, 1000.0)?;
        check_f32("density.coverage", self.coverage, 0.0, 1.0)?;
        check_f32("density.coverage_frequency", self.coverage_frequency, 0.01, 256.0)?;
        check_f32("density.alpha", self.alpha, 0.05, 16.0)?;
        check_f32("density.detail_frequency", self.detail_frequency, 0.01, 1024.0)?;
        check_u32("density.detail_octaves", self.detail_octaves, 0, 8)?;
        check_f32("density.detail_strength", self.detail_strength, 0.0, 2.0)?;
        check_f32("density.density_max", self.density_max, 0.0, 100.0)?;
        check_f32("density.worley_mix", self.worley_mix, 0.0, 1.0)?;
        check_f32("density.worley_frequency", self.worley_frequency, 0.01, 256.0)?;
        check_f32("density.curl_strength", self.curl_strength, 0.0, 4.0)?;
        check_f32("density.curl_frequency", self.curl_frequency, 0.01, 256.0)?;
        check_f32("density.cloud_type", self.cloud_type, 0.0, 3.0)?;
        check_vec3("density.wind_offset", self.wind_offset, -10000.0, 10000.0)?;
        Ok(())
    }
}

impl LightingParams {
    /// Rejects NaN and out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        check_f32("lighting.cloud_absorption", self.cloud_absorption, 0.0, 10.0)?;
        check_f32("lighting.light_absorption", self.light_absorption, 0.0, 10.0)?;
        check_f32("lighting.extinction", self.extinction, 0.0, 10.0)?;
        check_f32("lighting.albedo", self.albedo, 0.0, 1.0)?;
        check_f32("lighting.forward_scattering", self.forward_scattering, -0.99, 0.99)?;
        check_f32("lighting.back_scattering", self.back_scattering, -0.99, 0.99)?;
        check_f32("lighting.lobe_blend", self.lobe_blend, 0.0, 1.0)?;
        let ms = &self.multiple_scattering;
        check_u32("lighting.multiple_scattering.octaves", ms.octaves, 1, 8)?;
        check_f32("lighting.multiple_scattering.contribution", ms.contribution, 0.0, 1.0)?;
        check_f32("lighting.multiple_scattering.extinction", ms.extinction, 0.0, 1.0)?;
        check_f32("lighting.multiple_scattering.eccentricity", ms.eccentricity, 0.0, 1.0)?;
        check_f32("lighting.powder", self.powder, 0.0, 1.0)?;
        check_f32("lighting.ambient_strength", self.ambient_strength, 0.0, 100.0)?;
        check_f32("lighting.ambient_occlusion", self.ambient_occlusion, 0.0, 1.0)?;
        Ok(())
    }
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

    /// Rejects NaN, negative colors and zero directions; `index` names the light.
    pub fn validate(&self, index: usize) -> Result<()> {
        let field = |name: &str| format!("lights[{index}].{name}");
        check_vec3(&field("color"), self.color, 0.0, 1.0)?;
        check_f32(&field("intensity"), self.intensity, 0.0, 1.0e9)?;
        match &self.kind {
            LightKind::Directional { direction } => {
                check_vec3(&field("direction"), *direction, -BIG, BIG)?;
                normalize(*direction).ok_or_else(|| Error::InvalidParameter {
                    field: field("direction"),
                    value: format!("{direction:?}"),
                    expected: "a non-zero vector pointing toward the light".into(),
                })?;
            }
            LightKind::Point { position } => check_vec3(&field("position"), *position, -BIG, BIG)?,
        }
        Ok(())
    }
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

impl SkyParams {
    /// Rejects NaN and out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        check_vec3("sky.zenith", self.zenith, 0.0, 1.0e5)?;
        check_vec3("sky.horizon", self.horizon, 0.0, 1.0e5)?;
        check_vec3("sky.below_horizon", self.below_horizon, 0.0, 1.0e5)?;
        check_vec3("sky.constant_radiance", self.constant_radiance, 0.0, 1.0e5)?;
        self.atmosphere.validate()?;
        check_f32("sky.sun_disk_degrees", self.sun_disk_degrees, 0.0, 20.0)?;
        check_f32("sky.sun_disk_intensity", self.sun_disk_intensity, 0.0, 1.0e6)?;
        Ok(())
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

impl QualityParams {
    /// Rejects NaN and out-of-range values, naming the field. The volume size is checked
    /// against the device when the [`DensityPass`](crate::DensityPass) is created.
    pub fn validate(&self) -> Result<()> {
        for (i, s) in self.volume_size.iter().enumerate() {
            check_u32(&format!("quality.volume_size[{i}]"), *s, 1, 16384)?;
        }
        check_u32("quality.primary_steps", self.primary_steps, 1, 4096)?;
        check_u32("quality.light_steps", self.light_steps, 0, 256)?;
        check_f32("quality.light_march_distance", self.light_march_distance, 1.0, 1.0e6)?;
        check_f32("quality.jitter", self.jitter, 0.0, 1.0)?;
        check_f32("quality.transmittance_cutoff", self.transmittance_cutoff, 0.0, 1.0)?;
        check_u32("quality.shadow_map_resolution", self.shadow_map_resolution, 0, 8192)?;
        check_f32("quality.resolution_scale", self.resolution_scale, 0.25, 1.0)?;
        if ![1, 2, 4].contains(&self.temporal_subset) {
            return Err(Error::InvalidParameter {
                field: "quality.temporal_subset".into(),
                value: self.temporal_subset.to_string(),
                expected: "1 (off), 2 (a quarter of the pixels per frame) or 4 (a sixteenth)".into(),
            });
        }
        Ok(())
    }
}

impl CameraParams {
    /// Rejects NaN, a target equal to the position, and bad planes or field of view.
    pub fn validate(&self) -> Result<()> {
        check_vec3("camera.position", self.position, -BIG, BIG)?;
        check_vec3("camera.target", self.target, -BIG, BIG)?;
        check_f32("camera.fov_y_degrees", self.fov_y_degrees, 1.0, 170.0)?;
        check_f32("camera.near", self.near, 1.0e-4, 1.0e6)?;
        check_f32("camera.far", self.far, self.near * 1.001, 1.0e9)?;
        let forward =
            [self.target[0] - self.position[0], self.target[1] - self.position[1], self.target[2] - self.position[2]];
        let dir = normalize(forward).ok_or_else(|| Error::InvalidParameter {
            field: "camera.target".into(),
            value: format!("{:?}", self.target),
            expected: "a point different from camera.position".into(),
        })?;
        if dir[1].abs() > 0.9999 {
            return Err(Error::InvalidParameter {
                field: "camera.target".into(),
                value: format!("{:?}", self.target),
                expected: "a view direction that is not straight up or down (+Y is up)".into(),
            });
        }
        Ok(())
    }

    /// View matrix (right-handed, +Y up, looking down -Z in view space).
    pub fn view(&self) -> glam::Mat4 {
        glam::camera::rh::view::look_at_mat4(self.position.into(), self.target.into(), glam::Vec3::Y)
    }

    /// Projection matrix (wgpu depth range 0..1, near maps to 0).
    pub fn projection(&self, aspect: f32) -> glam::Mat4 {
        glam::camera::rh::proj::directx::perspective(self.fov_y_degrees.to_radians(), aspect, self.near, self.far)
    }
}

impl SceneParams {
    /// Rejects NaN and out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        check_f32("scene.ground_height", self.ground_height, -BIG, BIG)?;
        check_f32("scene.ground_size", self.ground_size, 1.0, 1.0e7)?;
        check_vec3("scene.ground_albedo", self.ground_albedo, 0.0, 1.0)?;
        for (i, p) in self.primitives.iter().enumerate() {
            check_vec3(&format!("scene.primitives[{i}].position"), p.position, -BIG, BIG)?;
            check_vec3(&format!("scene.primitives[{i}].albedo"), p.albedo, 0.0, 1.0)?;
            match &p.shape {
                Shape::Box { half_extents } => {
                    check_vec3(&format!("scene.primitives[{i}].half_extents"), *half_extents, 1.0e-3, BIG)?
                }
                Shape::Sphere { radius } => check_f32(&format!("scene.primitives[{i}].radius"), *radius, 1.0e-3, BIG)?,
            }
        }
        Ok(())
    }
}

impl Preset {
    /// Checks every field; the error names the first bad field and its valid range.
    pub fn validate(&self) -> Result<()> {
        if self.version != PRESET_VERSION {
            return Err(Error::UnsupportedPresetVersion { found: self.version, supported: PRESET_VERSION });
        }
        self.domain.validate()?;
        self.density.validate()?;
        self.lighting.validate()?;
        if self.lights.len() > MAX_LIGHTS {
            return Err(Error::InvalidParameter {
                field: "lights".into(),
                value: format!("{} lights", self.lights.len()),
                expected: format!("at most {MAX_LIGHTS} lights"),
            });
        }
        for (i, light) in self.lights.iter().enumerate() {
            light.validate(i)?;
        }
        self.sky.validate()?;
        self.quality.validate()?;
        self.animation.validate()?;
        self.camera.validate()?;
        self.scene.validate()?;
        check_f32("output.exposure", self.output.exposure, 0.0, 1.0e4)?;
        Ok(())
    }

    /// Parses and validates a preset from RON text.
    pub fn from_ron(text: &str) -> Result<Self> {
        Self::parse(text, None)
    }

    fn parse(text: &str, path: Option<&Path>) -> Result<Self> {
        let preset: Preset = ron::from_str(text)
            .map_err(|e| Error::PresetParse { path: path.map(Path::to_path_buf), message: e.to_string() })?;
        preset.validate()?;
        Ok(preset)
    }

    /// Reads, parses and validates a preset file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
        Self::parse(&text, Some(path))
    }

    /// The preset as pretty RON text, every field written out.
    pub fn to_ron(&self) -> String {
        let config = ron::ser::PrettyConfig::new().struct_names(true);
        // Serializing plain data with finite floats cannot fail.
        ron::ser::to_string_pretty(self, config).unwrap_or_else(|e| format!("// serialization failed: {e}"))
    }

    /// Validates, then writes the preset as RON.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        self.validate()?;
        let path = path.as_ref();
        std::fs::write(path, self.to_ron()).map_err(|source| Error::Io { path: path.to_path_buf(), source })
    }
}
