//! Non-GPU checks of presets: round trips, and clear errors for bad files.

use cloudscape::{Error, Light, Preset};

#[test]
fn default_preset_is_valid_and_round_trips() {
    let preset = Preset::default();
    preset.validate().unwrap();
    let text = preset.to_ron();
    let back = Preset::from_ron(&text).unwrap();
    assert_eq!(preset, back);
}

#[test]
fn edited_preset_round_trips_through_a_file() {
    let mut preset = Preset::default();
    preset.density.seed = 42;
    preset.density.octaves = 7;
    preset.lighting.forward_scattering = -0.3;
    preset.lights.push(Light::point([10.0, 900.0, -5.0], [1.0, 0.4, 0.1], 5.0e5));
    preset.scene.primitives.push(cloudscape::Primitive {
        shape: cloudscape::Shape::Sphere { radius: 40.0 },
        position: [0.0, 40.0, 0.0],
        albedo: [0.8, 0.1, 0.1],
    });
    let path = std::env::temp_dir().join(format!("cloudscape-preset-{}.ron", std::process::id()));
    preset.save(&path).unwrap();
    let back = Preset::load(&path).unwrap();
    std::fs::remove_file(&path).ok();
    assert_eq!(preset, back);
}

#[test]
fn missing_fields_take_defaults() {
    let p = Preset::from_ron("(version: 1, density: (seed: 9))").unwrap();
    assert_eq!(p.density.seed, 9);
    assert_eq!(p.density.octaves, Preset::default().density.octaves);
}

fn invalid(text: &str) -> Error {
    Preset::from_ron(text).expect_err("the preset should be rejected")
}

fn assert_message(err: &Error, parts: &[&str]) {
    let message = err.to_string();
    for part in parts {
        assert!(message.contains(part), "{message:?} should mention {part:?}");
    }
}

#[test]
fn out_of_range_values_name_the_field_and_range() {
    let e = invalid("(density: (octaves: 40))");
    assert!(matches!(e, Error::InvalidParameter { .. }));
    assert_message(&e, &["density.octaves", "40", "[1, 10]"]);
    assert_message(
        &invalid("(lighting: (forward_scattering: 1.5))"),
        &["lighting.forward_scattering", "[-0.99, 0.99]"],
    );
    assert_message(&invalid("(density: (gain: -1.0))"), &["density.gain"]);
    assert_message(&invalid("(quality: (primary_steps: 0))"), &["quality.primary_steps"]);
}

#[test]
fn nan_and_infinity_are_rejected() {
    assert_message(&invalid("(lighting: (cloud_absorption: NaN))"), &["lighting.cloud_absorption", "NaN"]);
    assert_message(&invalid("(density: (density_max: inf))"), &["density.density_max", "inf"]);
    let mut p = Preset::default();
    p.camera.position[1] = f32::NAN;
    assert_message(&p.validate().unwrap_err(), &["camera.position[1]"]);
}

#[test]
fn structural_errors_are_clear() {
    // A typo is an unknown field, not a silently ignored one.
    let e = invalid("(density: (octavs: 3))");
    assert!(matches!(e, Error::PresetParse { .. }));
    assert_message(&e, &["octavs"]);
    // Syntax errors carry a position.
    assert_message(&invalid("(density: (octaves: 3)"), &["malformed preset"]);
    // Wrong types.
    assert_message(&invalid("(density: (octaves: \"five\"))"), &["malformed preset"]);
    // Future versions are refused.
    assert!(matches!(invalid("(version: 2)"), Error::UnsupportedPresetVersion { found: 2, supported: 1 }));
    // A zero light direction.
    assert_message(
        &invalid("(lights: [(kind: Directional(direction: (0.0, 0.0, 0.0)), intensity: 1.0)])"),
        &["lights[0].direction", "non-zero"],
    );
    // Too many lights.
    let mut p = Preset::default();
    p.lights = vec![p.lights[0].clone(); 9];
    assert_message(&p.validate().unwrap_err(), &["at most 8"]);
    // Empty domain, camera looking at itself.
    assert_message(&invalid("(domain: (min: (0.0, 0.0, 0.0), max: (10.0, 0.0, 10.0)))"), &["domain.max[1]"]);
    let mut p = Preset::default();
    p.camera.target = p.camera.position;
    assert_message(&p.validate().unwrap_err(), &["camera.target"]);
}

#[test]
fn a_missing_file_names_the_path() {
    let e = Preset::load("/nonexistent/cloudscape.ron").unwrap_err();
    assert!(matches!(e, Error::Io { .. }));
    assert_message(&e, &["/nonexistent/cloudscape.ron"]);
}

#[test]
fn builtin_presets_are_valid_and_distinct() {
    let all = cloudscape::builtin_presets();
    assert!(all.len() >= 4);
    for (name, p) in &all {
        p.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
    }
    for i in 0..all.len() {
        for j in i + 1..all.len() {
            assert_ne!(all[i].1, all[j].1, "{} and {} are the same", all[i].0, all[j].0);
        }
    }
}
