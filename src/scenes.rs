//! Scenes shared by the examples and the tests: a glTF model under clouds, and mountains.

use cloudscape::{ModelParams, Preset, TerrainParams};
use glam::Vec3;
use std::path::PathBuf;

/// Places `path` on the ground at the origin, the clouds above it and the camera around it.
pub fn scene_for_model(mut preset: Preset, path: PathBuf) -> Result<Preset, String> {
    let model = cloudscape::load_gltf(&path).map_err(|e| e.to_string())?;
    for w in &model.warnings {
        eprintln!("warning: {}: {w}", path.display());
    }
    let b = model.bounds();
    let size = b.max - b.min;
    let radius = (size.length() * 0.5).max(0.01);
    // Stand the model on the ground, centred on the origin.
    let translation =
        Vec3::new(-(b.min.x + b.max.x) * 0.5, preset.scene.ground_height - b.min.y, -(b.min.z + b.max.z) * 0.5);
    preset.scene.models =
        vec![ModelParams { path, translation: translation.into(), rotation_degrees: [0.0; 3], scale: [1.0; 3] }];
    // A cloud box above the model, scaled to it (the defaults are for a 1 km box), not the
    // sky-wide layers.
    preset.layer.enabled = false;
    let top = preset.scene.ground_height + size.y;
    let s = radius.max(50.0);
    let layer = 4.0 * s;
    preset.domain.min = [-15.0 * s, top + 0.5 * s, -15.0 * s];
    preset.domain.max = [15.0 * s, top + 0.5 * s + layer, 15.0 * s];
    let k = 1000.0 / layer;
    preset.lighting.cloud_absorption *= k;
    preset.lighting.light_absorption *= k;
    preset.quality.light_march_distance /= k;
    // Frame the model: it fills about half the view height, with sky above it.
    let center = Vec3::new(0.0, preset.scene.ground_height + size.y * 0.5, 0.0);
    let distance = radius / (preset.camera.fov_y_degrees.to_radians() * 0.5).tan() * 1.8;
    let position = center + Vec3::new(-0.35, 0.02, -1.0).normalize() * distance;
    preset.camera.position = position.into();
    preset.camera.target = (center + Vec3::Y * radius * 0.45).into();
    preset.camera.near = (distance * 0.01).max(0.01);
    Ok(preset)
}

/// The default preset with mountains in place of the ground plane and the clouds above them.
pub fn terrain_preset() -> Preset {
    let mut p = Preset::default();
    p.layer.enabled = false;
    p.scene.ground = false;
    p.scene.terrain = Some(TerrainParams { amplitude: 700.0, ..TerrainParams::default() });
    p.domain.min = [-4000.0, 900.0, -4000.0];
    p.domain.max = [4000.0, 2100.0, 4000.0];
    p.density.coverage = 0.55;
    p.camera.position = [-2600.0, 2300.0, -5800.0];
    p.camera.target = [0.0, 700.0, 0.0];
    p.lights[0] = cloudscape::Light::directional([-0.5, 0.55, 0.65], [1.0, 0.92, 0.8], 14.0);
    p
}
