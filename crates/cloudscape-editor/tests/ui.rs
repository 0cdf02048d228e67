//! egui_kittest tests of the editor on lavapipe: the panels, a slider changing the viewport,
//! undo, saving and loading presets, and a malformed preset.

use cloudscape_editor::{panels::GROUPS, EditorApp, EditorOptions};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;

fn harness() -> Harness<'static, EditorApp> {
    harness_sized(900.0, 640.0)
}

fn harness_sized(width: f32, height: f32) -> Harness<'static, EditorApp> {
    Harness::builder()
        .with_size(egui::vec2(width, height))
        // Interactive mode keeps rendering for a Bayer cycle after each change (temporal
        // reprojection converging) and while the governor settles.
        .with_max_steps(64)
        .wgpu()
        .build_eframe(|cc| EditorApp::new(cc, EditorOptions::default()))
}

fn viewport_image(h: &Harness<'_, EditorApp>) -> Vec<u8> {
    let app = h.state();
    let rs = app.render_state.as_ref().expect("the harness has a wgpu render state");
    app.viewport.read_image(rs).expect("the viewport rendered").2
}

fn temp(name: &str) -> std::path::PathBuf {
    std::env::temp_dir().join(format!("cloudscape-editor-{}-{name}", std::process::id()))
}

#[test]
fn the_panel_shows_every_group_and_the_viewport_renders() {
    let mut h = harness();
    h.run();
    for name in GROUPS.iter().chain(&["Presets", "View", "Stats"]) {
        assert!(h.query_all_by_label(name).next().is_some(), "no {name} group");
    }
    let app = h.state();
    assert!(app.viewport.frames >= 1, "the viewport did not render");
    assert!(app.viewport.error.is_none(), "{:?}", app.viewport.error);
    assert!(h.query_by_label_contains("adapter:").is_some());
}

#[test]
fn moving_a_lighting_slider_changes_the_viewport() {
    let mut h = harness();
    h.run();
    let before = viewport_image(&h);
    let frames = h.state().viewport.frames;
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "light_absorption").set_value_accesskit(0.2);
    h.run();
    assert!((h.state().preset.lighting.light_absorption - 0.2).abs() < 1e-6);
    assert!(h.state().viewport.frames > frames, "no re-render after the edit");
    let after = viewport_image(&h);
    let differing = before.iter().zip(&after).filter(|(a, b)| a.abs_diff(**b) > 8).count();
    assert!(differing > before.len() / 100, "only {differing} bytes of the viewport changed");
}

#[test]
fn undo_restores_the_previous_value() {
    let mut h = harness();
    h.run();
    let original = h.state().preset.lighting.forward_scattering;
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "forward_scattering").set_value_accesskit(-0.5);
    h.run();
    assert!((h.state().preset.lighting.forward_scattering + 0.5).abs() < 1e-6);
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    assert_eq!(h.state().preset.lighting.forward_scattering, original);
    h.key_press_modifiers(egui::Modifiers::COMMAND | egui::Modifiers::SHIFT, egui::Key::Z);
    h.run();
    assert!((h.state().preset.lighting.forward_scattering + 0.5).abs() < 1e-6, "redo did not restore the edit");
}

#[test]
fn saving_then_loading_a_preset_gives_back_the_same_parameters() {
    let mut h = harness();
    h.run();
    let path = temp("roundtrip.ron");
    h.state_mut().preset_path = path.display().to_string();
    h.state_mut().preset.density.seed = 77;
    h.state_mut().preset.lighting.cloud_absorption = 0.123;
    let saved = h.state().preset.clone();
    h.get_by_label("Save").click();
    h.run();
    assert!(path.exists(), "{:?}", h.state().status);
    h.get_by_label("New").click();
    h.run();
    assert_ne!(h.state().preset, saved);
    h.get_by_label("Open").click();
    h.run();
    assert_eq!(h.state().preset, saved);
    std::fs::remove_file(&path).ok();
}

#[test]
fn a_malformed_preset_shows_an_error_and_keeps_the_state() {
    let mut h = harness();
    h.run();
    let path = temp("broken.ron");
    std::fs::write(&path, "(density: (octaves: \"many\"").unwrap();
    h.state_mut().preset.density.seed = 5;
    let before = h.state().preset.clone();
    h.state_mut().preset_path = path.display().to_string();
    h.get_by_label("Open").click();
    h.run();
    assert_eq!(h.state().preset, before);
    let (message, is_error) = h.state().status.clone().expect("a status message");
    assert!(is_error && message.contains("malformed preset"), "{message}");
    assert!(h.query_by_label_contains("malformed preset").is_some(), "the error is not shown");
    std::fs::remove_file(&path).ok();
}

#[test]
fn every_preset_field_has_a_widget() {
    // Tall enough that the whole panel is on screen (widgets outside the scroll area's view
    // are not in the accessibility tree).
    let mut h = harness_sized(700.0, 6000.0);
    h.state_mut().render_scale = 0.25;
    h.run();
    // Open the groups that start closed.
    for name in ["Layer noise", "Noise", "Sky", "Quality", "Animation", "Camera", "Scene"] {
        h.get_by_label(name).click();
        h.run();
    }
    // Turn the terrain on, and add a primitive and a model, so that their fields show too
    // (the model's file does not exist: the viewport reports it and the panel stays usable).
    let scene = &mut h.state_mut().preset.scene;
    scene.terrain = Some(cloudscape::TerrainParams { resolution: 16, ..Default::default() });
    scene.primitives.push(cloudscape::Primitive {
        shape: cloudscape::Shape::Box { half_extents: [10.0; 3] },
        position: [0.0; 3],
        albedo: [0.5; 3],
    });
    scene.models.push(cloudscape::ModelParams {
        path: "/nonexistent/model.glb".into(),
        translation: [0.0; 3],
        rotation_degrees: [0.0; 3],
        scale: [1.0; 3],
    });
    h.run();
    assert!(h.state().viewport.error.as_deref().is_some_and(|e| e.contains("/nonexistent/model.glb")));
    // Every field by its full path (list entries by index), as the preset declares them.
    struct Paths(Vec<String>);
    impl cloudscape::param::Visitor for Paths {
        fn f32(&mut self, f: cloudscape::param::Field, _: &mut f32) {
            self.0.push(f.path.to_string())
        }
        fn u32(&mut self, f: cloudscape::param::Field, _: &mut u32) {
            self.0.push(f.path.to_string())
        }
        fn bool(&mut self, f: cloudscape::param::Field, _: &mut bool) {
            self.0.push(f.path.to_string())
        }
        fn vec3(&mut self, f: cloudscape::param::Field, _: &mut [f32; 3]) {
            self.0.push(f.path.to_string())
        }
        fn uvec3(&mut self, f: cloudscape::param::Field, _: &mut [u32; 3]) {
            self.0.push(f.path.to_string())
        }
        fn other(&mut self, f: cloudscape::param::Field, _: &dyn std::fmt::Debug) {
            self.0.push(f.path.to_string())
        }
    }
    use cloudscape::param::Params;
    let mut preset = h.state().preset.clone();
    let mut paths = Paths(Vec::new());
    preset.visit("", &mut paths);
    for (i, layer) in preset.layer.layers.iter_mut().enumerate() {
        layer.visit(&format!("layer.layers[{i}]"), &mut paths);
    }
    if let Some(t) = &mut preset.scene.terrain {
        t.visit("scene.terrain", &mut paths);
    }
    let list_fields = |list: &str, n: usize, fields: &[&str]| -> Vec<String> {
        (0..n).flat_map(|i| fields.iter().map(move |f| format!("{list}[{i}].{f}"))).collect()
    };
    paths.0.extend(list_fields("lights", preset.lights.len(), &["kind", "color", "intensity"]));
    paths.0.extend(list_fields("scene.primitives", preset.scene.primitives.len(), &["shape", "position", "albedo"]));
    paths.0.extend(list_fields(
        "scene.models",
        preset.scene.models.len(),
        &["path", "translation", "rotation_degrees", "scale"],
    ));
    // Not parameters: the format version, and the lists, whose entries' fields are checked.
    let containers = ["version", "layer.layers", "lights", "scene.primitives", "scene.models"];
    let fields: Vec<&String> = paths.0.iter().filter(|p| !containers.contains(&p.as_str())).collect();
    let drawn = cloudscape_editor::panels::drawn_parameters(&h.ctx);
    let missing: Vec<&&String> = fields.iter().filter(|f| !drawn.contains(f)).collect();
    assert!(missing.is_empty(), "preset fields without a widget: {missing:?}");
    // And no widget for a field that does not exist (a typo in a hand-drawn path).
    let unknown: Vec<&String> = drawn.iter().filter(|d| !fields.contains(d)).collect();
    assert!(unknown.is_empty(), "widgets of unknown fields: {unknown:?}");
    assert!(fields.len() > 100, "only {} fields found in the preset", fields.len());
    assert!(
        fields.iter().any(|f| f.as_str() == "layer.layers[0].bottom")
            && fields.iter().any(|f| f.as_str() == "density.seed")
    );
}

#[test]
fn interactive_mode_is_the_default_and_the_governor_follows_the_budget() {
    let mut h = harness_sized(900.0, 3000.0);
    h.state_mut().render_scale = 0.25;
    h.run();
    assert_eq!(h.state().mode, cloudscape_editor::RenderMode::Interactive);
    assert!(h.query_by_label_contains("interactive: level").is_some(), "the stats show the governor");
    let frames = |h: &mut Harness<'static, EditorApp>, n: usize| {
        for _ in 0..n {
            h.state_mut().viewport.invalidate();
            h.run();
        }
    };
    // An impossible budget sends the governor to the bottom (one rung per few frames) ...
    h.state_mut().governor.set_budget(0.01);
    frames(&mut h, 24);
    assert_eq!(h.state().governor.level(), 0);
    // ... and a generous one makes it climb. (The timings arrive a frame or two late: the
    // viewport never waits for the GPU.)
    h.state_mut().governor.set_budget(1.0e5);
    frames(&mut h, 16);
    let high = h.state().governor.level();
    assert!(high > 0, "level {high} did not rise from 0");
}

#[test]
fn playing_an_animated_preset_moves_the_clouds() {
    let mut h = harness();
    h.state_mut().render_scale = 0.25;
    h.state_mut().preset.animation.wind = [80.0, 0.0, 0.0];
    h.run();
    let before = viewport_image(&h);
    h.state_mut().time = 40.0;
    h.run();
    let after = viewport_image(&h);
    assert_ne!(before, after, "40 s of wind should move the clouds");
    h.state_mut().playing = true;
    let t = h.state().time;
    h.step();
    h.step();
    assert!(h.state().time > t, "Play advances the time");
}

#[test]
fn the_multiple_scattering_factors_stay_editable_in_the_artistic_mode() {
    // The artistic mode greys out the physical `extinction`, not the octaves' own `extinction`.
    let mut h = harness_sized(700.0, 6000.0);
    h.state_mut().render_scale = 0.25;
    h.run();
    assert_eq!(h.state().preset.lighting.mode, cloudscape::LightingMode::Artistic);
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "multiple_scattering.extinction").set_value_accesskit(0.7);
    h.run();
    assert!((h.state().preset.lighting.multiple_scattering.extinction - 0.7).abs() < 1e-6);
    // The physical mode's extinction is shown greyed out.
    use egui_kittest::kittest::NodeT;
    let physical = h.get_by_role_and_label(egui::accesskit::Role::Slider, "extinction");
    assert!(physical.accesskit_node().is_disabled(), "the physical extinction is editable in the artistic mode");
    let octave = h.get_by_role_and_label(egui::accesskit::Role::Slider, "multiple_scattering.extinction");
    assert!(!octave.accesskit_node().is_disabled());
}

#[test]
fn diffusion_greys_out_the_octaves_in_the_box_only() {
    // Over the cloud layers the diffusion model falls back to the octaves: they stay editable,
    // and a note says so; in the box they do not apply.
    use egui_kittest::kittest::NodeT;
    let mut h = harness_sized(700.0, 6000.0);
    h.state_mut().render_scale = 0.25;
    h.state_mut().preset.lighting.multiple_scattering.model = cloudscape::MultipleScatteringModel::Diffusion;
    h.state_mut().preset.layer.enabled = true;
    h.run();
    let octaves = h.get_by_role_and_label(egui::accesskit::Role::Slider, "multiple_scattering.octaves");
    assert!(!octaves.accesskit_node().is_disabled(), "the layers use the octaves, which are greyed out");
    h.get_by_label("Diffusion runs in the box domain; the cloud layers use the octaves below.");
    h.state_mut().preset.layer.enabled = false;
    h.run();
    let octaves = h.get_by_role_and_label(egui::accesskit::Role::Slider, "multiple_scattering.octaves");
    assert!(octaves.accesskit_node().is_disabled(), "diffusion in the box ignores the octaves, which stay editable");
    assert!(h.query_by_label("Diffusion runs in the box domain; the cloud layers use the octaves below.").is_none());
}

#[test]
fn save_writes_the_current_file_and_save_as_the_field() {
    let mut h = harness();
    h.run();
    let (a, b) = (temp("save-a.ron"), temp("save-b.ron"));
    std::fs::remove_file(&b).ok();
    let app = h.state_mut();
    app.preset_path = a.display().to_string();
    app.save_preset_as();
    assert!(a.exists(), "Save As wrote nothing");
    // Another path in the field: Save still writes the current file, Save As the new one.
    app.preset.density.seed = 77;
    app.preset_path = b.display().to_string();
    app.save_preset();
    assert!(!b.exists(), "Save wrote the field's path instead of the current file");
    assert_eq!(cloudscape::Preset::load(&a).unwrap().density.seed, 77);
    app.save_preset_as();
    assert_eq!(cloudscape::Preset::load(&b).unwrap().density.seed, 77);
    assert_eq!(app.current_file.as_deref(), Some(b.display().to_string().as_str()));
    std::fs::remove_file(&a).ok();
    std::fs::remove_file(&b).ok();
}

#[test]
fn the_screenshot_is_converged_and_at_the_animation_time() {
    // Low quality marches 1/16 of the pixels a frame: the screenshot must be the whole image,
    // at the editor's time (the wind has moved the clouds), the image of a still render.
    let mut h = harness();
    h.state_mut().render_scale = 0.25;
    h.run();
    let app = h.state_mut();
    app.preset.quality = cloudscape::QualityLevel::Low.params();
    app.preset.animation.wind = [60.0, 0.0, 0.0];
    app.time = 30.0;
    app.shot_size = [96, 54];
    app.shot_path = temp("shot").display().to_string();
    let rs = app.render_state.clone().expect("a wgpu render state");
    app.screenshot(&rs).expect("the screenshot is written");
    let shot = cloudscape::LinearImage::read_exr(format!("{}.exr", app.shot_path)).unwrap();
    // The renderer's own still view: converged (`render_converged`, which tests/render.rs
    // holds to the image of `converged_frames` frames), or after `frames` frames (its samples
    // spread over the output pixels, so no single frame equals it).
    let expected = |time: f64, frames: Option<u32>| {
        let desc = cloudscape::RendererDescriptor::new(96, 54);
        let mut r = cloudscape::Renderer::new(&rs.device, &rs.queue, &app.preset, &desc).unwrap();
        r.set_time(time);
        match frames {
            Some(frames) => {
                for _ in 0..frames {
                    r.render(&rs.device, &rs.queue).unwrap();
                }
            }
            None => {
                r.render_converged(&rs.device, &rs.queue, &mut |_, _| ()).unwrap();
            }
        }
        r.read_hdr(&rs.device, &rs.queue).unwrap()
    };
    // Relative RMSE, with radiance clamped at 4 so that the sun disk does not hide the clouds
    // (the tolerance of tests/accel.rs's converged temporal reprojection, 0.001).
    let rel_rmse = |a: &cloudscape::LinearImage, b: &cloudscape::LinearImage| {
        let (mut num, mut den) = (0.0f64, 0.0f64);
        for (x, y) in a.pixels.iter().zip(&b.pixels) {
            for c in 0..3 {
                let (x, y) = (x[c].min(4.0) as f64, y[c].min(4.0) as f64);
                num += (x - y) * (x - y);
                den += y * y;
            }
        }
        (num / den.max(1e-12)).sqrt()
    };
    let e = rel_rmse(&shot, &expected(30.0, None));
    assert!(e < 1.0e-3, "the screenshot is not the converged image: relative RMSE {e}");
    // Not one Bayer cycle of it (1/16 of the pixels a frame, the light volume at 64 texels).
    let e1 = rel_rmse(&shot, &expected(30.0, Some(16)));
    assert!(e1 > 1.0e-2, "the converged image is one cycle's: relative RMSE {e1}");
    let e0 = rel_rmse(&shot, &expected(0.0, None));
    assert!(e0 > 1.0e-2, "the screenshot ignores the animation time: relative RMSE {e0} to t = 0");
    for ext in ["exr", "png"] {
        std::fs::remove_file(format!("{}.{ext}", app.shot_path)).ok();
    }
}

#[test]
fn a_lost_device_is_shown_and_the_viewport_is_rebuilt() {
    let mut h = harness();
    h.run();
    let before = viewport_image(&h);
    let frames = h.state().viewport.frames;
    // What wgpu's device-lost callback leads to, called directly (losing the harness's device
    // for real would end the test).
    let rs = h.state().render_state.clone();
    h.state_mut().device_lost("Unknown: test", rs.as_ref());
    assert!(h.state().viewport.renderer().is_none(), "the renderer was not dropped");
    h.run();
    assert_eq!(h.state().recoveries, 1);
    assert!(h.query_by_label_contains("the GPU device was lost (Unknown: test)").is_some(), "the loss is not shown");
    assert!(h.state().viewport.renderer().is_some(), "the renderer was not rebuilt");
    assert!(h.state().viewport.frames > frames, "no frame after the recovery");
    assert!(h.state().viewport.error.is_none(), "{:?}", h.state().viewport.error);
    assert_eq!(viewport_image(&h), before, "the rebuilt viewport shows another image");
}

/// Sets a file's modification time `secs` seconds ahead, so that a rewrite within the same
/// second still reads as a change.
fn touch_ahead(path: &std::path::Path, secs: u64) {
    let t = std::time::SystemTime::now() + std::time::Duration::from_secs(secs);
    std::fs::File::options().write(true).open(path).unwrap().set_modified(t).unwrap();
}

#[test]
fn an_outside_edit_of_the_open_preset_applies_and_a_broken_one_is_refused() {
    let mut h = harness();
    h.state_mut().render_scale = 0.25;
    h.run();
    let path = temp("watched.ron");
    let mut p = cloudscape::Preset::default();
    p.lighting.light_absorption = 0.3;
    p.save(&path).unwrap();
    h.state_mut().preset_path = path.display().to_string();
    h.get_by_label("Open").click();
    h.run();
    assert_eq!(h.state().preset.lighting.light_absorption, 0.3, "{:?}", h.state().status);
    // Another program changes the file: the editor follows.
    p.lighting.light_absorption = 0.7;
    p.save(&path).unwrap();
    touch_ahead(&path, 2);
    h.run();
    assert_eq!(h.state().preset.lighting.light_absorption, 0.7, "the outside edit did not apply");
    assert!(h.state().status.as_ref().is_some_and(|(m, e)| !e && m.contains("reloaded")), "{:?}", h.state().status);
    // A broken edit: the preset stays, the panel says why.
    std::fs::write(&path, "(lighting: (light_absorption: \"lots\"").unwrap();
    touch_ahead(&path, 4);
    h.run();
    assert_eq!(h.state().preset.lighting.light_absorption, 0.7);
    let (message, is_error) = h.state().status.clone().unwrap();
    assert!(is_error && message.contains("does not load") && message.contains("watched.ron"), "{message}");
    assert!(h.query_by_label_contains("does not load").is_some(), "the error is not shown");
    // Undo takes the outside edit back like any other change (to the state before it: the
    // opened file's, or before the open when both came within the undoer's merge time).
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    assert_ne!(h.state().preset.lighting.light_absorption, 0.7, "undo did not take the reload back");
    std::fs::remove_file(&path).ok();
}

/// Mean grey level of the middle `frac` of an RGBA8 image (its centre square).
fn centre_mean(h: &Harness<'_, EditorApp>, frac: f32) -> f32 {
    let app = h.state();
    let rs = app.render_state.as_ref().unwrap();
    let (w, hh, bytes) = app.viewport.read_image(rs).unwrap();
    let (rx, ry) = ((w as f32 * frac * 0.5) as u32, (hh as f32 * frac * 0.5) as u32);
    let (mut sum, mut n) = (0.0, 0);
    for y in hh / 2 - ry..hh / 2 + ry {
        for x in w / 2 - rx..w / 2 + rx {
            let i = ((y * w + x) * 4) as usize;
            sum += (bytes[i] as f32 + bytes[i + 1] as f32 + bytes[i + 2] as f32) / 3.0;
            n += 1;
        }
    }
    sum / n as f32
}

#[test]
fn a_brush_stroke_on_the_weather_map_raises_the_coverage_under_it_and_undo_restores_it() {
    let mut h = harness_sized(1100.0, 900.0);
    h.state_mut().render_scale = 0.25;
    // The density slice of the lowest layer over one weather tile centred on the camera.
    h.state_mut().debug = cloudscape_editor::DebugChoice::DensitySlice;
    h.run();
    h.get_by_label("Weather painting").click();
    h.run();
    h.get_by_label("Paint").click();
    h.run();
    let before_canvas = h.state().weather.clone().expect("painting started");
    let before = centre_mean(&h, 0.08);
    // Drag across the camera's place on the map (the red ring: the map's point under the
    // camera, the slice's centre).
    let uv = h.state().camera_on_map();
    h.state_mut().brush.strength = 8.0;
    let map = h.get_by_label("weather map").rect();
    let at = |du: f32| map.min + egui::vec2((uv[0] + du).clamp(0.0, 1.0), uv[1]) * map.width();
    h.hover_at(at(-0.02));
    h.drag_at(at(-0.02));
    for k in 0..12 {
        h.hover_at(at(-0.02 + 0.004 * k as f32));
        h.step();
    }
    h.drop_at(at(0.03));
    h.run();
    let painted = h.state().weather.clone().unwrap();
    let channel = cloudscape_editor::weather::Channel::Coverage;
    let (c0, c1) = (before_canvas.mean_around(channel, uv, 0.02), painted.mean_around(channel, uv, 0.02));
    assert!(c1 > c0 + 0.3, "the stroke did not raise the coverage under it: {c0} -> {c1}");
    let after = centre_mean(&h, 0.08);
    assert!(after > before + 10.0, "the density slice does not show the stroke: {before} -> {after}");
    // Undo takes the stroke back, in the map and in the viewport.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    h.run();
    let restored = h.state().weather.clone().map_or(c0, |w| w.mean_around(channel, uv, 0.02));
    assert!((restored - c0).abs() < 1e-6, "undo left coverage {restored}, was {c0}");
    let undone = centre_mean(&h, 0.08);
    assert!((undone - before).abs() < 2.0, "the viewport after undo: {undone}, before the stroke {before}");
}

#[test]
fn the_weather_map_saves_and_loads_as_png() {
    let mut h = harness();
    h.state_mut().render_scale = 0.25;
    h.run();
    h.state_mut().start_painting(None);
    h.state_mut().paint([0.5, 0.5], [0.6, 0.5], 0.5, false);
    let painted = h.state().weather.clone().unwrap();
    let path = temp("weather.png");
    h.state_mut().weather_path = path.display().to_string();
    h.state_mut().save_weather();
    assert_eq!(h.state().preset.layer.weather_map.as_deref(), Some(path.as_path()));
    h.state_mut().weather = None;
    h.state_mut().load_weather();
    assert_eq!(h.state().weather.as_deref(), Some(&*painted), "the PNG does not give back the painted map");
    // The renderer reads the same file as the preset's map.
    let (side, rgba) = cloudscape::NoiseTextures::read_weather_png(&path).unwrap();
    assert_eq!((side, rgba), (painted.side, painted.rgba.clone()));
    std::fs::remove_file(&path).ok();
}

#[test]
fn a_b_compare_shows_the_snapshot_beside_the_live_look() {
    let mut h = harness();
    h.state_mut().render_scale = 0.25;
    h.run();
    h.get_by_label("A/B compare").click();
    h.run();
    h.get_by_label("Snapshot A").click();
    h.run();
    assert_eq!(h.state().compare, cloudscape_editor::Compare::Split);
    let snapshot_image = |h: &Harness<'_, EditorApp>| {
        let app = h.state();
        app.snapshot_viewport.read_image(app.render_state.as_ref().unwrap()).expect("A rendered").2
    };
    // Right after the snapshot, A and B are the same look.
    assert_eq!(snapshot_image(&h), viewport_image(&h));
    // A change shows in B only.
    h.get_by_role_and_label(egui::accesskit::Role::Slider, "light_absorption").set_value_accesskit(0.2);
    h.run();
    let (a, b) = (snapshot_image(&h), viewport_image(&h));
    let differing = a.iter().zip(&b).filter(|(x, y)| x.abs_diff(**y) > 8).count();
    assert!(differing > a.len() / 100, "A and B look the same after the edit: {differing} bytes differ");
    // Side by side: each gets half the width of the split view's images.
    let width = |h: &Harness<'_, EditorApp>| {
        let app = h.state();
        let rs = app.render_state.as_ref().unwrap();
        (app.snapshot_viewport.read_image(rs).unwrap().0, app.viewport.read_image(rs).unwrap().0)
    };
    let (split_a, split_b) = width(&h);
    assert_eq!(split_a, split_b);
    h.get_by_label("Side by side").click();
    h.run();
    let (wa, wb) = width(&h);
    assert_eq!(wa, wb);
    assert!(wa.abs_diff(split_a / 2) <= 1, "side by side {wa} px, split {split_a} px");
}

#[test]
fn the_window_shows_the_viewport_image_and_the_panels_colour() {
    // The editor draws the viewport's image with its own pipeline (blit.rs) and the panels
    // without a background, over a frame cleared to their colour: the window must show both.
    let mut h = harness();
    h.state_mut().render_scale = 1.0;
    h.state_mut().mode = cloudscape_editor::RenderMode::Still;
    h.run();
    let shot = h.render().expect("the harness renders the window");
    let app = h.state();
    let (w, ht, image) = app.viewport.read_image(app.render_state.as_ref().unwrap()).expect("the viewport rendered");
    let rect = app.viewport_rect;
    let ppp = h.ctx.pixels_per_point();
    assert_eq!((w, ht), ((rect.width() * ppp).round() as u32, (rect.height() * ppp).round() as u32));
    // At 1:1 each window pixel inside the rectangle is its image pixel (bilinear at texel
    // centres), within the 8-bit rounding of an sRGB frame.
    let mut worst = 0u8;
    for j in 1..20 {
        for i in 1..20 {
            let (x, y) = (i * w / 20, j * ht / 20);
            let (sx, sy) = ((rect.min.x * ppp).round() as u32 + x, (rect.min.y * ppp).round() as u32 + y);
            let window = shot.get_pixel(sx, sy).0;
            let k = 4 * (y * w + x) as usize;
            for c in 0..3 {
                worst = worst.max(window[c].abs_diff(image[k + c]));
            }
        }
    }
    assert!(worst <= 2, "the window's viewport differs from its image by {worst}/255");
    // Beside it, the frame as cleared (the harness clears to transparent black; eframe to the
    // panels' colour, `clear_color`): the margin left of the viewport, the panel's bottom corner.
    for (x, y) in [((rect.min.x * ppp) as u32 - 3, (rect.center().y * ppp) as u32), (2, shot.height() - 3)] {
        assert_eq!(shot.get_pixel(x, y).0, [0; 4], "pixel ({x}, {y}) is painted over");
    }
    let visuals = h.ctx.global_style().visuals.clone();
    assert_eq!(eframe::App::clear_color(h.state(), &visuals), visuals.panel_fill.to_normalized_gamma_f32());
}

#[test]
fn still_mode_converges_to_the_still_render() {
    // Low marches 1/16 of the pixels a frame. In Still mode the viewport marches them all each
    // frame until it holds a still's samples, so it ends on the image `still` and the
    // screenshot write (`Renderer::render_converged`), not on one Bayer cycle of it.
    let mut h = harness();
    h.state_mut().render_scale = 0.25;
    h.state_mut().mode = cloudscape_editor::RenderMode::Still;
    h.state_mut().preset.quality = cloudscape::QualityLevel::Low.params();
    h.run();
    let app = h.state();
    assert!(!app.viewport.is_converging(), "the viewport is still converging");
    let rs = app.render_state.clone().expect("a wgpu render state");
    let (w, ht, shown) = app.viewport.read_image(&rs).expect("the viewport rendered");
    let desc = cloudscape::RendererDescriptor {
        width: w,
        height: ht,
        display_format: cloudscape_editor::viewport::VIEWPORT_FORMAT,
    };
    let still = |converged: bool| {
        let mut r = cloudscape::Renderer::new(&rs.device, &rs.queue, &app.preset, &desc).unwrap();
        r.set_time(app.time);
        if converged {
            r.render_converged(&rs.device, &rs.queue, &mut |_, _| ()).unwrap();
        } else {
            for _ in 0..16 {
                r.render(&rs.device, &rs.queue).unwrap();
            }
        }
        r.read_ldr(&rs.device, &rs.queue).unwrap()
    };
    let mean_diff =
        |a: &[u8], b: &[u8]| a.iter().zip(b).map(|(x, y)| x.abs_diff(*y) as f64).sum::<f64>() / a.len() as f64;
    let d = mean_diff(&shown, &still(true));
    // Measured 0.044/255 (a few pixels off by one); with the viewport's subset marching 1/16
    // of the pixels a frame, 1.44.
    assert!(d < 0.15, "the Still viewport is not the still render: mean difference {d}/255");
    // One Bayer cycle (what the viewport showed before) is measurably another image (1.78).
    let d1 = mean_diff(&shown, &still(false));
    assert!(d1 > 0.5, "one cycle is already the still render: mean difference {d1}/255");
}
