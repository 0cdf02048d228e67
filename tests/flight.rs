//! The flight simulator: its flight model, its autopilot, the terrain tiles streamed around it
//! (the bookkeeping, and the GPU tiles joining without a seam and matching the CPU height
//! used for collisions), and the windowed example run under Xvfb.

use cloudscape_suite::flight::{Aircraft, Autopilot, Controls, Phase, TileStreamer};

fn flat(_: f64, _: f64) -> f64 {
    0.0
}

fn fly(a: &mut Aircraft, c: Controls, seconds: f64) {
    for _ in 0..(seconds * 60.0) as usize {
        a.step(&c, 1.0 / 60.0, &flat);
    }
}

#[test]
fn level_flight_at_cruise_throttle_holds_its_altitude() {
    let mut a = Aircraft::trimmed(1500.0, 150.0, 0.0);
    let cruise = Controls { throttle: a.throttle, ..Default::default() };
    eprintln!("trimmed: throttle {:.3}, alpha {:.2} deg", a.throttle, a.alpha().to_degrees());
    let (mut lo, mut hi) = (f64::MAX, f64::MIN);
    for _ in 0..60 {
        fly(&mut a, cruise, 1.0);
        lo = lo.min(a.altitude());
        hi = hi.max(a.altitude());
    }
    eprintln!("a minute hands off: altitude {lo:.1}..{hi:.1} m, airspeed {:.1} m/s", a.airspeed());
    // Within 30 m of 1500 m for a minute (the phugoid of a trimmed aircraft is damped).
    assert!(lo > 1470.0 && hi < 1530.0, "altitude {lo:.1}..{hi:.1}");
    assert!((a.airspeed() - 150.0).abs() < 10.0, "airspeed {:.1}", a.airspeed());
    assert!(a.heading_degrees() < 1.0 || a.heading_degrees() > 359.0, "heading {:.2}", a.heading_degrees());
}

#[test]
fn zero_throttle_descends() {
    let mut a = Aircraft::trimmed(1500.0, 150.0, 90.0);
    fly(&mut a, Controls::default(), 60.0);
    eprintln!("a minute at idle: altitude {:.0} m, airspeed {:.0} m/s", a.altitude(), a.airspeed());
    assert!(a.altitude() < 1300.0, "altitude {:.0}", a.altitude());
}

#[test]
fn a_pull_up_at_low_speed_stalls() {
    let mut a = Aircraft::trimmed(1500.0, 70.0, 0.0);
    assert!(!a.stalled());
    let mut stalled = false;
    for _ in 0..(4 * 60) {
        a.step(&Controls { pitch: 1.0, throttle: 0.2, ..Default::default() }, 1.0 / 60.0, &flat);
        stalled |= a.stalled();
    }
    assert!(stalled, "alpha {:.1} deg", a.alpha().to_degrees());
    // And a fast aircraft pulling up for a moment does not.
    let mut b = Aircraft::trimmed(1500.0, 180.0, 0.0);
    for _ in 0..30 {
        b.step(&Controls { pitch: 1.0, throttle: 0.5, ..Default::default() }, 1.0 / 60.0, &flat);
        assert!(!b.stalled(), "alpha {:.1} deg at 180 m/s", b.alpha().to_degrees());
    }
}

#[test]
fn the_ground_stops_the_aircraft() {
    let mut a = Aircraft::trimmed(300.0, 120.0, 0.0);
    let hill = |x: f64, _z: f64| 100.0 + 0.01 * x;
    for _ in 0..(60 * 60) {
        a.step(&Controls { pitch: -0.3, ..Default::default() }, 1.0 / 60.0, &hill);
        assert!(a.altitude() >= hill(a.position.x, a.position.z) + 1.99, "through the ground at {:?}", a.position);
    }
    assert!(a.on_ground);
}

#[test]
fn roll_right_banks_right_and_turns_right() {
    let mut a = Aircraft::trimmed(2000.0, 150.0, 0.0);
    for _ in 0..30 {
        a.step(&Controls { roll: 1.0, throttle: a.throttle, ..Default::default() }, 1.0 / 60.0, &flat);
    }
    assert!(a.bank() > 0.3, "bank {:.2}", a.bank());
    let throttle = a.throttle;
    fly(&mut a, Controls { throttle, pitch: 0.2, ..Default::default() }, 5.0);
    let h = a.heading_degrees();
    assert!(h > 5.0 && h < 180.0, "heading {h:.1}: the turn should be to the right (east)");
}

#[test]
fn the_autopilot_flies_its_path() {
    let pilot = Autopilot::default();
    let mut a = Aircraft::trimmed(pilot.cruise_altitude, pilot.speed, 0.0);
    let dt = 1.0 / 30.0;
    let mut seen = Vec::new();
    let mut max_alt: f64 = 0.0;
    let mut t = 0.0;
    while t < 400.0 {
        let c = pilot.controls(&a, t);
        a.step(&c, dt, &flat);
        let (phase, target_alt, _) = pilot.target(t);
        if seen.last() != Some(&phase) {
            seen.push(phase);
        }
        if phase == Phase::Cruise && t > 5.0 && t < pilot.cruise_seconds {
            assert!((a.altitude() - target_alt).abs() < 60.0, "cruise at {:.0} m (t {t:.0})", a.altitude());
        }
        max_alt = max_alt.max(a.altitude());
        t += dt;
    }
    eprintln!(
        "phases {seen:?}; highest {max_alt:.0} m; at 400 s {:.0} m heading {:.0}",
        a.altitude(),
        a.heading_degrees()
    );
    assert_eq!(&seen[..4], &[Phase::Cruise, Phase::Climb, Phase::Turn, Phase::Descend]);
    assert!(max_alt > 4300.0, "the climb did not get above the layer: {max_alt:.0} m");
    let (_, _, heading) = pilot.target(t);
    let error = (heading - a.heading_degrees() + 540.0).rem_euclid(360.0) - 180.0;
    assert!(error.abs() < 20.0, "heading {:.0} for a target of {heading:.0}", a.heading_degrees());
}

#[test]
fn streaming_keeps_the_tiles_bounded_and_generates_nothing_twice_in_range() {
    // 100 km of the autopilot's path (sped up: 1 s steps), 2 km tiles, radius 2.
    let pilot = Autopilot { cruise_seconds: 120.0, ..Default::default() };
    let mut a = Aircraft::trimmed(pilot.cruise_altitude, pilot.speed, 0.0);
    let mut s = TileStreamer::new(2000.0, 2);
    let slots = s.slots().len();
    let mut travelled = 0.0;
    let mut last = a.position;
    let mut t = 0.0;
    let mut live_after_warmup = None;
    let mut out_of_range_since: std::collections::HashMap<(i32, i32), bool> = Default::default();
    let mut generations: std::collections::HashMap<(i32, i32), usize> = Default::default();
    while travelled < 100_000.0 {
        for _ in 0..30 {
            let c = pilot.controls(&a, t);
            a.step(&c, 1.0 / 30.0, &flat);
            t += 1.0 / 30.0;
        }
        travelled += (a.position - last).length();
        last = a.position;
        let jobs = s.update(a.position.x, a.position.z, 4);
        for (_, key) in &jobs {
            let n = generations.entry(*key).or_default();
            if *n > 0 {
                assert!(
                    out_of_range_since.get(key).copied().unwrap_or(false),
                    "tile {key:?} generated again while it stayed in range"
                );
            }
            *n += 1;
            out_of_range_since.insert(*key, false);
        }
        // Which held tiles went out of the keep range this step.
        let c = s.key_at(a.position.x, a.position.z);
        for (key, out) in out_of_range_since.iter_mut() {
            if (key.0 - c.0).abs().max((key.1 - c.1).abs()) > s.radius + 1 {
                *out = true;
            }
        }
        assert_eq!(s.slots().len(), slots, "the slot count changed");
        if t > 150.0 {
            let live = s.live();
            let first = *live_after_warmup.get_or_insert(live);
            assert_eq!(live, first, "live tiles changed after warm-up: {first} -> {live}");
        }
    }
    let wanted = (2 * s.radius + 1).pow(2) as usize;
    eprintln!(
        "{:.0} km in {t:.0} s: {} generations of {} tiles, {} live of {slots} slots",
        travelled / 1000.0,
        s.generated.len(),
        generations.len(),
        s.live()
    );
    assert!(s.live() >= wanted && s.live() <= slots);
}

fn terrain_tile(x: i32, z: i32) -> cloudscape::TerrainParams {
    cloudscape::TerrainParams {
        size: 4000.0,
        resolution: 17,
        frequency: 1.0,
        origin_x: x as f32 * 4000.0,
        origin_z: z as f32 * 4000.0,
        ..Default::default()
    }
}

/// The vertices (x, y, z) a TerrainPass generates for `t`.
fn generate(t: &cloudscape::TerrainParams) -> Vec<[f32; 3]> {
    let gpu = cloudscape_suite::gpu();
    let (device, queue) = (&gpu.device, &gpu.queue);
    let pass =
        cloudscape::TerrainPass::new(device, &cloudscape::TerrainDescriptor { resolution: t.resolution }).unwrap();
    pass.prepare(queue, t).unwrap();
    let mut encoder = device.create_command_encoder(&Default::default());
    pass.record(&mut encoder);
    queue.submit([encoder.finish()]);
    let bytes = cloudscape::read_buffer(device, queue, pass.vertex_buffer()).unwrap();
    bytemuck::cast_slice::<u8, f32>(&bytes).chunks(8).map(|v| [v[0], v[1], v[2]]).collect()
}

#[test]
fn streamed_terrain_tiles_join_without_a_seam_and_match_the_cpu_height() {
    let (a, b) = (terrain_tile(3, -2), terrain_tile(4, -2));
    let (va, vb) = (generate(&a), generate(&b));
    let n = a.resolution as usize;
    // a's east edge is b's west edge: the same positions and heights, bit for bit.
    for row in 0..n {
        let (ea, wb) = (va[row * n + n - 1], vb[row * n]);
        assert_eq!(ea, wb, "row {row}: the tiles do not join");
    }
    // The tile sits at its origin.
    let (min_x, max_x) = va.iter().fold((f32::MAX, f32::MIN), |(lo, hi), v| (lo.min(v[0]), hi.max(v[0])));
    assert_eq!((min_x, max_x), (10_000.0, 14_000.0));
    // The CPU height (collisions) is the GPU's within float rounding.
    let worst = va.iter().map(|v| (a.height_at(v[0], v[2]) - v[1]).abs()).fold(0.0f32, f32::max);
    eprintln!("CPU vs GPU terrain height: at most {worst} m apart (amplitude {} m)", a.amplitude);
    assert!(worst < 0.05, "CPU and GPU heights differ by up to {worst} m");
    assert!(va.iter().any(|v| v[1] > 300.0), "the tile is flat");
}

/// The flight example's binary (`cargo test` builds the examples next to the tests).
fn flight_binary() -> std::path::PathBuf {
    let exe = std::env::current_exe().unwrap();
    let path = exe.parent().unwrap().parent().unwrap().join("examples").join("flight");
    assert!(path.exists(), "{} is missing: `cargo test` builds the examples", path.display());
    path
}

fn mean_rgb(img: &image::RgbaImage, y0: u32, y1: u32, keep: impl Fn(&[u8; 4]) -> bool) -> ([f32; 3], usize) {
    let (mut sum, mut n) = ([0.0f32; 3], 0);
    for y in y0..y1 {
        for x in 0..img.width() {
            let p = img.get_pixel(x, y).0;
            if keep(&p) {
                for c in 0..3 {
                    sum[c] += p[c] as f32;
                }
                n += 1;
            }
        }
    }
    (sum.map(|s| s / n.max(1) as f32), n)
}

#[test]
fn the_flight_example_flies_the_autopilot_under_xvfb() {
    let dir = std::env::temp_dir().join(format!("cloudscape-flight-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shot = dir.join("flight.png");
    let out = std::process::Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(flight_binary())
        .args(["--frames", "45", "--width", "480", "--height", "270", "--render-scale", "0.5", "--screenshot"])
        .arg(&shot)
        .output()
        .unwrap_or_else(|e| {
            panic!("xvfb-run could not start ({e}): install it with `apt-get install xvfb` (scripts/test does)")
        });
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("{stderr}");
    assert!(out.status.success(), "the flight example exited with {}", out.status);
    assert!(shot.with_extension("exr").exists(), "no EXR next to the PNG");
    let img = image::open(&shot).unwrap_or_else(|e| panic!("no screenshot at {}: {e}", shot.display())).to_rgba8();
    let h = img.height();
    // Sky: the top rows are the sky, or the cloud layer overhead lit by the sky and by the
    // terrain below: no warmer than neutral (blue over red). (The clouds were bluer before the
    // ground's light reached their bases: blue over red by 8 of 255 now.)
    let (sky, _) = mean_rgb(&img, 0, h / 8, |_| true);
    assert!(sky[2] > sky[0] + 3.0, "the top of the view is not sky: {sky:?}");
    // Terrain: the bottom rows are darker than the sky, with relief (lit slopes and shadowed
    // ones: a spread of brightness a fog or a sky does not have).
    let (ground, _) = mean_rgb(&img, h * 7 / 8, h, |_| true);
    assert!(
        ground.iter().sum::<f32>() < 0.8 * sky.iter().sum::<f32>(),
        "the bottom is not terrain: {ground:?} vs sky {sky:?}"
    );
    let lum: Vec<f32> = (h / 2..h)
        .flat_map(|y| (0..img.width()).map(move |x| (x, y)))
        .map(|(x, y)| img.get_pixel(x, y).0[..3].iter().map(|&c| c as f32).sum::<f32>() / 3.0)
        .collect();
    let mean = lum.iter().sum::<f32>() / lum.len() as f32;
    let spread = (lum.iter().map(|l| (l - mean).powi(2)).sum::<f32>() / lum.len() as f32).sqrt();
    assert!(spread > 15.0, "no relief below the horizon: brightness spread {spread:.1}");
    // Clouds: bright grey-white pixels (all channels high and close together).
    let (_, cloud_pixels) = mean_rgb(&img, 0, h, |p| {
        let (lo, hi) = (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]));
        lo > 150 && hi - lo < 40
    });
    let total = (img.width() * h) as usize;
    assert!(cloud_pixels > total / 100, "only {cloud_pixels} cloud pixels of {total}");
    assert!(stderr.contains("tiles generated"), "no flight summary");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_flight_example_refuses_bad_input_with_a_message() {
    let dir = std::env::temp_dir().join(format!("cloudscape-flight-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let broken = dir.join("broken.glb");
    std::fs::write(&broken, b"glTF\x02\x00\x00\x00garbage").unwrap();
    let missing = dir.join("missing.glb");
    let cases: Vec<(Vec<String>, String)> = vec![
        (vec!["--model".into(), missing.display().to_string()], "missing.glb".into()),
        (vec!["--model".into(), broken.display().to_string()], "broken.glb".into()),
        (vec!["--width".into(), "0".into()], "--width".into()),
        (vec!["--height".into(), "NaN".into()], "--height".into()),
        (vec!["--screenshot".into(), "x.png".into()], "--frames".into()),
        (vec!["--frames".into(), "0".into()], "--frames".into()),
    ];
    for (args, expected) in cases {
        let out = std::process::Command::new(flight_binary()).args(&args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(err.contains(&expected) && !err.contains("panicked"), "{args:?}: {err}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_world_streams_tiles_into_a_fixed_set_of_gpu_buffers() {
    use cloudscape_suite::flight::{self, View, World};
    let gpu = cloudscape_suite::gpu();
    let (device, queue) = (&gpu.device, &gpu.queue);
    let base = flight::base_preset();
    let mut world = World::new(device, queue, &base, (64, 36), wgpu::TextureFormat::Rgba8Unorm, None).unwrap();
    let buffers = world.tile_buffers();
    let pilot = Autopilot { cruise_seconds: 1000.0, ..Default::default() };
    let mut a = Aircraft::trimmed(pilot.cruise_altitude, 600.0, 45.0);
    let mut generated = 0;
    // 60 km north-east at a sped-up 600 m/s, a frame every simulated second.
    for i in 0..100 {
        a.step(&Controls { throttle: 1.0, ..Default::default() }, 1.0, &|_, _| 0.0);
        a.position.y = pilot.cruise_altitude;
        let cam = flight::camera_params(&base.camera, &a, View::Chase, (0.0, 0.0));
        generated += world.update(device, queue, &a, true, &cam, 8).unwrap();
        assert_eq!(world.tile_buffers(), buffers);
        if i > 10 {
            assert_eq!(world.streamer.live(), world.streamer.slots().len(), "frame {i}: a slot is empty after warm-up");
        }
    }
    // The last frame renders (the tiles and the aircraft are valid G-buffer instances).
    world.renderer.render(device, queue).unwrap();
    assert!(generated > world.streamer.slots().len(), "only {generated} tiles generated over 60 km");
    assert!(gpu.uncaptured.lock().unwrap().is_empty(), "{:?}", gpu.uncaptured.lock().unwrap());
}

#[test]
fn the_flight_example_records_frames_with_a_gltf_aircraft() {
    let dir = std::env::temp_dir().join(format!("cloudscape-flight-record-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("plane.glb");
    std::fs::write(&model, cloudscape_suite::gltf_gen::tower_model().to_glb()).unwrap();
    let frames = dir.join("frames");
    let out = std::process::Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(flight_binary())
        .args(["--frames", "3", "--width", "400", "--height", "225", "--model"])
        .arg(&model)
        .arg("--record")
        .arg(&frames)
        .output()
        .expect("xvfb-run runs");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    for i in 0..3 {
        let png = frames.join(format!("frame_{i:05}.png"));
        let img = image::open(&png).unwrap_or_else(|e| panic!("{}: {e}", png.display()));
        assert!(img.width() > 100 && img.height() > 50, "{}: {}x{}", png.display(), img.width(), img.height());
    }
    assert!(!frames.join("frame_00003.png").exists(), "more frames than asked for");
    std::fs::remove_dir_all(&dir).ok();
}
