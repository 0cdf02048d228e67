//! Built-in presets: looks of the sky-wide cloud layers (fair-weather cumulus, the default; an
//! overcast stratocumulus deck; the view from above the layer), the physical model (the
//! atmosphere's sky and sun, physical units, multiple scattering) over the layers at midday, at
//! sunset and seen from below, and in the box domain the report's two final looks and a
//! stormy sky.
//!
//! The report's figures 18-19 (`density_max = 2`, `lightAbsorption = 0.3`,
//! `forwardScattering = 0.74`) and figure 21 (`density_max = 1`, `lightAbsorption = 0.25`,
//! `forwardScattering = 0.75`) used absorption per unit of a domain about ten units across; on
//! our kilometre-scale domain in meters the same optical depths come from coefficients about a
//! tenth as large per meter (0.03 and 0.025 per meter).

use crate::preset::{Layer, Light, LightingParams, Preset, SkyModel};

/// Every built-in preset with its name.
pub fn builtin_presets() -> Vec<(&'static str, Preset)> {
    vec![
        ("Default", Preset::default()),
        ("Layers: overcast stratocumulus", overcast()),
        ("Layers: above the clouds", above_the_layer()),
        ("Report: from above (fig. 18)", report_from_above()),
        ("Report: from below (fig. 19, 21)", report_from_below()),
        ("Stormy", stormy()),
        ("Physical: midday", physical()),
        ("Physical: sunset", sunset()),
        ("Physical: from below", physical_from_below()),
    ]
}

/// Short keys of the built-in presets, in the order of [`builtin_presets`].
pub const BUILTIN_KEYS: [&str; 9] =
    ["default", "overcast", "above", "report-above", "report-below", "stormy", "physical", "sunset", "physical-below"];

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

/// A low, grey deck of stratocumulus covering most of the sky, with a few breaks, under a pale
/// sky; no cirrus.
pub fn overcast() -> Preset {
    let mut p = Preset::default();
    p.layer.layers = vec![Layer {
        bottom: 900.0,
        top: 2000.0,
        coverage: 0.52,
        cloud_type: 1.0,
        type_variation: 0.1,
        density: 0.5,
        wind: [6.0, 0.0, 2.0],
        skew: 200.0,
        scale: 0.8,
    }];
    p.layer.detail_strength = 0.3;
    p.lights = vec![Light::directional([-0.3, 0.55, 0.75], [0.95, 0.95, 1.0], 12.0)];
    p.sky.zenith = [0.3, 0.36, 0.45];
    p.sky.horizon = [0.5, 0.53, 0.58];
    p.lighting.ambient_strength = 0.8;
    p
}

/// Above the cumulus, under the cirrus: the lit tops to the horizon and the ground through the
/// gaps.
pub fn above_the_layer() -> Preset {
    let mut p = Preset::default();
    p.camera.position = [0.0, 5200.0, 0.0];
    p.camera.target = [0.0, 3200.0, 10_000.0];
    p.lights = vec![Light::directional([-0.45, 0.45, 0.77], [1.0, 0.93, 0.82], 14.0)];
    p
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
    p.camera.position = [0.0, 60.0, 0.0];
    p.camera.target = [0.0, 6000.0, 8000.0];
    p.camera.fov_y_degrees = 70.0;
    p.lights = vec![Light::directional([-0.3, 0.8, 0.4], [1.0, 1.0, 1.0], 16.0)];
    p
}

/// The box domain of the report (`layer.enabled` off).
fn report_box() -> Preset {
    let mut p = Preset::default();
    p.layer.enabled = false;
    p
}

/// The report's final look seen from above: `density_max = 2`, light absorption 0.3 (scaled),
/// forward scattering 0.74.
pub fn report_from_above() -> Preset {
    let mut p = report_box();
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
    let mut p = report_box();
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
    let mut p = report_box();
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
