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
//! Each group lives in its own file, and each field is declared once, with its default, range,
//! unit and doc ([`param`]): validation, the editor's widgets, the README's parameter table and
//! the tests read that declaration.
//!
//! Conventions: right-handed coordinates, +Y up, distances in meters, colors linear (not sRGB).

pub mod param;

mod density;
mod layer;
mod lighting;
mod quality;
mod scene;
mod sky;
mod view;

pub use density::{DensityParams, Domain};
pub use layer::{Layer, LayerParams, MAX_LAYERS};
pub use lighting::{
    normalize, sun, validate_lights, Light, LightKind, LightingMode, LightingParams, MultipleScattering,
    MultipleScatteringModel, OctaveScales, Sun,
};
pub use quality::{QualityLevel, QualityParams, STILL_SAMPLES};
pub use scene::{ModelParams, Primitive, SceneParams, Shape, TerrainParams};
pub use sky::{AtmosphereParams, SkyModel, SkyParams};
pub use view::{AnimationParams, CameraParams, OutputParams};

use crate::error::{Error, Result};
use param::{group, other, range};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The preset format version this build reads and writes.
pub const PRESET_VERSION: u32 = 1;
/// The most lights a scene may have (the size of the light array in the cloud shader).
pub const MAX_LIGHTS: usize = 8;

fn default_lights() -> Vec<Light> {
    vec![Light::directional([-0.35, 0.5, 0.75], [1.0, 0.93, 0.82], 14.0)]
}

crate::params! {
    /// Every parameter of a render.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct Preset {
        /// Format version; must be [`PRESET_VERSION`].
        pub version: u32 = PRESET_VERSION, range(PRESET_VERSION as f64, PRESET_VERSION as f64);
        /// The sky-wide cloud layers (the default domain).
        pub layer: LayerParams = LayerParams::default(), group();
        /// The box that holds the clouds when `layer.enabled` is off.
        pub domain: Domain = Domain::default(), group();
        /// How the density volume is generated.
        pub density: DensityParams = DensityParams::default(), group();
        /// How light travels through the clouds.
        pub lighting: LightingParams = LightingParams::default(), group();
        /// The lights, up to 8 (`Light(kind: Directional(direction: (x, y, z)) or Point(position:
        /// (x, y, z)), color: (r, g, b) in 0..1, intensity: irradiance or W/sr up to 1e9)`); none
        /// renders only ambient light. The sun is the first directional light ([`Preset::sun`]).
        pub lights: Vec<Light> = default_lights(), other("0 to 8 lights");
        /// Sky colors and sun disk.
        pub sky: SkyParams = SkyParams::default(), group();
        /// Sample counts, volume resolution and the accelerations.
        pub quality: QualityParams = QualityParams::default(), group();
        /// Wind and evolution of the clouds over time.
        pub animation: AnimationParams = AnimationParams::default(), group();
        /// The viewpoint.
        pub camera: CameraParams = CameraParams::default(), group();
        /// The solid geometry of the built-in scene.
        pub scene: SceneParams = SceneParams::default(), group();
        /// Display mapping.
        pub output: OutputParams = OutputParams::default(), group();
    }
}

impl Preset {
    /// Checks every field; the error names the first bad field and its valid range.
    pub fn validate(&self) -> Result<()> {
        if self.version != PRESET_VERSION {
            return Err(Error::UnsupportedPresetVersion { found: self.version, supported: PRESET_VERSION });
        }
        self.layer.validate()?;
        self.domain.validate()?;
        self.density.validate()?;
        if self.layer.enabled && self.density.file.is_some() {
            return Err(param::invalid(
                "layer.enabled",
                "true",
                "false when density.file is set (a density grid fills the box domain)",
            ));
        }
        self.lighting.validate()?;
        validate_lights(&self.lights)?;
        self.sky.validate()?;
        self.quality.validate()?;
        self.animation.validate()?;
        self.camera.validate()?;
        self.scene.validate()?;
        self.output.validate()
    }

    /// The sun: the first directional light (see [`Sun`]).
    pub fn sun(&self) -> Option<Sun> {
        sun(&self.lights)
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
