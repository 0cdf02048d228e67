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

/// Sets the numeric field at `path` of a preset (every component of a vector) to `value`.
fn set_field(preset: &mut Preset, path: &str, value: f64) {
    use cloudscape::param::{Field, Params, Visitor};
    struct Set<'a>(&'a str, f64, bool);
    impl Visitor for Set<'_> {
        fn f32(&mut self, f: Field, v: &mut f32) {
            if f.path == self.0 {
                (*v, self.2) = (self.1 as f32, true);
            }
        }
        fn u32(&mut self, f: Field, v: &mut u32) {
            if f.path == self.0 {
                (*v, self.2) = (self.1 as u32, true);
            }
        }
        fn vec3(&mut self, f: Field, v: &mut [f32; 3]) {
            if f.path == self.0 {
                (*v, self.2) = ([self.1 as f32; 3], true);
            }
        }
        fn uvec3(&mut self, f: Field, v: &mut [u32; 3]) {
            if f.path == self.0 {
                (*v, self.2) = ([self.1 as u32; 3], true);
            }
        }
    }
    let mut set = Set(path, value, false);
    preset.visit("", &mut set);
    // The cloud layers' list: each layer's fields by index.
    for (i, layer) in preset.layer.layers.iter_mut().enumerate() {
        layer.visit(&format!("layer.layers[{i}]"), &mut set);
    }
    assert!(set.2, "no numeric field {path}");
}

/// Every numeric parameter of the preset (its dotted path, declaration, and whether it is an
/// integer), the nested groups included, and the terrain's (which is `None` by default).
fn numeric_params() -> Vec<(String, cloudscape::param::Spec, bool)> {
    use cloudscape::param::{Field, Params, Visitor};
    struct List(Vec<(String, cloudscape::param::Spec, bool)>);
    impl List {
        fn add(&mut self, f: Field, integer: bool) {
            self.0.push((f.path.to_string(), f.param.spec, integer));
        }
    }
    impl Visitor for List {
        fn f32(&mut self, f: Field, _: &mut f32) {
            self.add(f, false)
        }
        fn u32(&mut self, f: Field, _: &mut u32) {
            self.add(f, true)
        }
        fn vec3(&mut self, f: Field, _: &mut [f32; 3]) {
            self.add(f, false)
        }
        fn uvec3(&mut self, f: Field, _: &mut [u32; 3]) {
            self.add(f, true)
        }
    }
    let mut list = List(Vec::new());
    let mut preset = Preset::default();
    preset.scene.terrain = Some(Default::default());
    preset.visit("", &mut list);
    for (i, layer) in preset.layer.layers.iter_mut().enumerate() {
        layer.visit(&format!("layer.layers[{i}]"), &mut list);
    }
    list.0
}

#[test]
fn every_declared_range_is_what_validation_enforces() {
    // The declaration is the only copy of each range: a value just outside it is rejected with
    // the field's path, and its ends are accepted (apart from the fields whose valid range also
    // depends on another field, which have hand-written checks tested above).
    let params = numeric_params();
    assert!(params.len() > 60, "only {} numeric parameters found", params.len());
    let coupled = [
        "version",
        "domain.min",
        "domain.max",
        "camera.near",
        "camera.far",
        "layer.layers[0].bottom",
        "layer.layers[0].top",
        "layer.layers[1].bottom",
        "layer.layers[1].top",
    ];
    let mut base = Preset::default();
    base.scene.terrain = Some(Default::default());
    for (path, spec, integer) in &params {
        if !coupled.contains(&path.as_str()) {
            for end in [spec.min, spec.max] {
                let mut p = base.clone();
                set_field(&mut p, path, end);
                p.validate().unwrap_or_else(|e| panic!("{path} = {end} (an end of its range) is rejected: {e}"));
            }
        }
        if path == "version" {
            continue;
        }
        let below = spec.min - spec.min.abs().max(1.0);
        let above = spec.max + spec.max.abs().max(1.0);
        for outside in [below, above] {
            // An unsigned field cannot hold a value below 0 or above u32::MAX.
            if *integer && !(0.0..=u32::MAX as f64).contains(&outside) {
                continue;
            }
            let mut p = base.clone();
            set_field(&mut p, path, outside);
            match p.validate() {
                Err(Error::InvalidParameter { field, .. }) => {
                    assert!(field.starts_with(path.as_str()), "{path} = {outside} was reported as {field}")
                }
                other => panic!("{path} = {outside} (outside its range) gave {other:?}"),
            }
        }
    }
}

#[test]
fn the_readme_parameter_table_is_the_declaration() {
    // The README's table is generated from the declarations; CLOUDSCAPE_UPDATE_README=1 writes
    // it after a parameter changes.
    let path = cloudscape_suite::repo_root().join("README.md");
    let readme = std::fs::read_to_string(&path).unwrap();
    let (begin, end) = ("<!-- parameters:begin -->\n", "<!-- parameters:end -->");
    let a = readme.find(begin).expect("README has no parameters:begin marker") + begin.len();
    let b = readme.find(end).expect("README has no parameters:end marker");
    let table = cloudscape::param::parameter_table();
    if readme[a..b] != table {
        if std::env::var_os("CLOUDSCAPE_UPDATE_README").is_some() {
            std::fs::write(&path, format!("{}{}{}", &readme[..a], table, &readme[b..])).unwrap();
        } else {
            panic!("the README's parameter table is stale; rerun with CLOUDSCAPE_UPDATE_README=1:\n{table}");
        }
    }
}

#[test]
fn bad_layers_are_errors_naming_the_field() {
    let expect = |p: Preset, field: &str| match p.validate() {
        Err(Error::InvalidParameter { field: f, .. }) => assert_eq!(f, field),
        other => panic!("{field}: expected an error naming it, got {other:?}"),
    };
    let mut p = Preset::default();
    p.layer.layers[0].top = p.layer.layers[0].bottom;
    expect(p, "layer.layers[0].top");
    let mut p = Preset::default();
    p.layer.layers[1].coverage = f32::NAN;
    expect(p, "layer.layers[1].coverage");
    let mut p = Preset::default();
    p.layer.layers = vec![cloudscape::Layer::cumulus(); 5];
    expect(p, "layer.layers");
    let mut p = Preset::default();
    p.sky.atmosphere.planet_radius = -1.0;
    expect(p, "sky.atmosphere.planet_radius");
    let mut p = Preset::default();
    p.sky.atmosphere.planet_radius = 0.0;
    expect(p, "sky.atmosphere.planet_radius");
    let mut p = Preset::default();
    p.layer.max_distance = f32::INFINITY;
    expect(p, "layer.max_distance");
    // A density grid fills the box: with the layers on it is an error, not ignored.
    let mut p = Preset::default();
    p.density.file = Some("grid.npy".into());
    expect(p, "layer.enabled");
    // Ron: a typo in a layer's field is an error.
    let text = "(layer: (layers: [(bottom: 1000.0, topp: 2000.0)]))";
    assert!(matches!(Preset::from_ron(text), Err(Error::PresetParse { .. })));
}

#[test]
fn dense_media_in_small_scenes_are_valid() {
    // How path-tracer test scenes are set up: a 2 m box at sigma_t = 20/m. The ranges catch
    // mistakes (NaN, negative), not dense media.
    let mut p = Preset::default();
    p.layer.enabled = false;
    p.domain.min = [-1.0, 0.0, -1.0];
    p.domain.max = [1.0, 2.0, 1.0];
    p.lighting = cloudscape::LightingParams { extinction: 20.0, ..cloudscape::LightingParams::physical() };
    p.validate().unwrap();
    p.lighting.cloud_absorption = 500.0;
    p.lighting.light_absorption = 500.0;
    p.density.density_max = 1000.0;
    p.validate().unwrap();
    p.lighting.extinction = -1.0;
    assert!(matches!(p.validate(), Err(Error::InvalidParameter { field, .. }) if field == "lighting.extinction"));
}
