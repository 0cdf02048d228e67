//! Built-in presets: the report's two final looks, a stormy sky, and the physical model (the
//! atmosphere's sky and sun, physical units, multiple scattering) at midday, at sunset and
//! seen from below.
//!
//! The report's figures 18-19 (`density_max = 2`, `lightAbsorption = 0.3`,
//! `forwardScattering = 0.74`) and figure 21 (`density_max = 1`, `lightAbsorption = 0.25`,
//! `forwardScattering = 0.75`) used absorption per unit of a domain about ten units across; on
//! our kilometre-scale domain in meters the same optical depths come from coefficients about a
//! tenth as large per meter (0.03 and 0.025 per meter).

use crate::preset::{Light, LightingParams, Preset, SkyModel};

/// Every built-in preset with its name.
pub fn builtin_presets() -> Vec<(&'static str, Preset)> {
    vec![
        ("Default", Preset::default()),
        ("Report: from above (fig. 18)", report_from_above()),
        ("Report: from below (fig. 19, 21)", report_from_below()),
        ("Stormy", stormy()),
        ("Physical: midday", physical()),
        ("Physical: sunset", sunset()),
        ("Physical: from below", physical_from_below()),
    ]
}

/// Short keys of the built-in presets, in the order of [`builtin_presets`].
pub const BUILTIN_KEYS: [&str; 7] =
    ["default", "report-above", "report-below", "stormy", "physical", "sunset", "physical-below"];

/// The built-in preset of key `name` (see [`BUILTIN_KEYS`]), or else the one whose display name
/// contains `name` (case-insensitive) when exactly one does; `None` when none or several match.
pub fn builtin_preset(name: &str) -> Option<Preset> {
    let name = name.to_lowercase();
    let all = builtin_presets();
    if let Some(i) = BUILTIN_KEYS.iter().position(|k| *k == name) {
        return all.into_iter().nth(i).map(|(_, p)| p);
    }
    let mut matches = all.into_iter().filter(|(n, _)| n.to_lowercase().contains(&name));
    match (matches.next(), matches.next()) {
        (Some((_, p)), None) => Some(p),
        _ => None,
    }
}

/// The default scene in the physical model: extinction in 1/m, albedo 0.99, multiple
/// scattering, a dual-lobe phase (strong forward peak, some back-scattering), the atmosphere's
/// sky, sun color and aerial perspective.
pub fn physical() -> Preset {
    let mut p = Preset {
        lighting: LightingParams {
            extinction: 0.04,
            albedo: 0.99,
            forward_scattering: 0.8,
            back_scattering: -0.3,
            lobe_blend: 0.25,
            ambient_strength: 1.0,
            ..LightingParams::physical()
        },
        ..Preset::default()
    };
    p.sky.model = SkyModel::Atmosphere;
    p.lights = vec![Light::directional([-0.35, 0.5, 0.75], [1.0, 1.0, 1.0], 16.0)];
    p.output.exposure = 1.2;
    p
}

/// The physical model with the sun 1 degree above the horizon, to the side ahead of the
/// camera: the air turns the sunlight orange and the clouds orange and pink.
pub fn sunset() -> Preset {
    let mut p = physical();
    let e = 1.0f32.to_radians();
    p.lights = vec![Light::directional([0.8 * e.cos(), e.sin(), 0.6 * e.cos()], [1.0, 1.0, 1.0], 16.0)];
    p.output.exposure = 3.0;
    p
}

/// The physical model seen from under the clouds, the sun high: multiple scattering keeps the
/// bases bright and soft.
pub fn physical_from_below() -> Preset {
    let mut p = physical();
    p.camera = report_from_below().camera;
    p.lights = vec![Light::directional([-0.3, 0.8, 0.4], [1.0, 1.0, 1.0], 16.0)];
    p
}

/// The report's final look seen from above: `density_max = 2`, light absorption 0.3 (scaled),
/// forward scattering 0.74.
pub fn report_from_above() -> Preset {
    let mut p = Preset::default();
    p.density.density_max = 2.0;
    p.lighting.light_absorption = 0.03;
    p.lighting.forward_scattering = 0.74;
    p.camera.position = [-1200.0, 2600.0, -2600.0];
    p.camera.target = [0.0, 1000.0, 0.0];
    p.lights = vec![Light::directional([-0.4, 0.6, 0.7], [1.0, 0.95, 0.88], 14.0)];
    p
}

/// The report's final look seen from below (figure 21): `density_max = 1`, light absorption
/// 0.25 (scaled), forward scattering 0.75.
pub fn report_from_below() -> Preset {
    let mut p = Preset::default();
    p.density.density_max = 1.0;
    p.lighting.light_absorption = 0.025;
    p.lighting.forward_scattering = 0.75;
    p.camera.position = [-300.0, 60.0, -1800.0];
    p.camera.target = [0.0, 1100.0, 0.0];
    p.camera.fov_y_degrees = 70.0;
    p
}

/// A dark, overcast sky of towering cumulonimbus.
pub fn stormy() -> Preset {
    let mut p = Preset::default();
    p.density.coverage = 0.85;
    p.density.cloud_type = 3.0;
    p.density.density_max = 1.5;
    p.density.worley_mix = 0.6;
    p.density.detail_strength = 0.15;
    p.domain.max[1] = 2600.0;
    p.lighting.light_absorption = 0.035;
    p.lighting.cloud_absorption = 0.05;
    p.lighting.ambient_strength = 0.5;
    p.lights = vec![Light::directional([0.3, 0.35, 0.9], [0.85, 0.85, 0.9], 10.0)];
    p.sky.zenith = [0.16, 0.18, 0.22];
    p.sky.horizon = [0.3, 0.31, 0.33];
    p.scene.ground_albedo = [0.06, 0.08, 0.05];
    p
}
