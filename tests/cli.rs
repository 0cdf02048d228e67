//! The still renderers' command line: every flag named after a preset field sets it (old names
//! kept as aliases), the new flags reach the image, bad values are errors naming the flag, and
//! `--help` / `--version` work for every binary.

use clap::Parser;
use cloudscape::Preset;
use cloudscape_suite::cli::StillArgs;

#[derive(Parser)]
struct Cli {
    #[command(flatten)]
    still: StillArgs,
}

fn parse(args: &[&str]) -> Result<Preset, String> {
    let cli = Cli::try_parse_from(std::iter::once("still").chain(args.iter().copied())).map_err(|e| e.to_string())?;
    cli.still.apply(cli.still.base_preset(cloudscape_suite::layer_preset())?)
}

fn render(args: &[&str]) -> cloudscape::LinearImage {
    let p = parse(args).unwrap();
    cloudscape_suite::render(&p, cloudscape::DebugView::Final)
}

fn ldr(args: &[&str]) -> Vec<u8> {
    let p = parse(args).unwrap();
    let img = cloudscape_suite::render(&p, cloudscape::DebugView::Final);
    cloudscape::tonemap_image(&img.pixels, p.output.exposure)
}

#[test]
fn flags_named_after_fields_set_them_and_the_old_names_still_work() {
    let p = parse(&[
        "--extinction",
        "0.05",
        "--forward-scattering",
        "0.7",
        "--camera-position",
        "-400,200,-2800",
        "--fov-y-degrees",
        "40",
    ])
    .unwrap();
    assert_eq!(p.lighting.extinction, 0.05);
    assert_eq!(p.lighting.forward_scattering, 0.7);
    assert_eq!(p.camera.position, [-400.0, 200.0, -2800.0]);
    assert_eq!(p.camera.fov_y_degrees, 40.0);
    let old = parse(&["--sigma-t-scale", "0.05", "--phase-g", "0.7", "--camera-pos", "-400,200,-2800", "--fov", "40"])
        .unwrap();
    assert_eq!(old, p);
    let c = parse(&["--constant-radiance", "0.1,0.2,0.3"]).unwrap();
    assert_eq!(c, parse(&["--ambient-radiance", "0.1,0.2,0.3"]).unwrap());
    assert_eq!(c.sky.constant_radiance, [0.1, 0.2, 0.3]);
}

#[test]
fn exposure_reaches_the_png_and_not_the_exr() {
    let p = parse(&["--exposure", "2.5"]).unwrap();
    assert_eq!(p.output.exposure, 2.5);
    let (dim, bright) = (ldr(&[]), ldr(&["--exposure", "2.5"]));
    let mean = |v: &[u8]| v.iter().map(|&b| b as f64).sum::<f64>() / v.len() as f64;
    assert!(mean(&bright) > mean(&dim) + 10.0, "{} vs {}", mean(&bright), mean(&dim));
    // The EXR is linear radiance, whatever the exposure.
    assert_eq!(render(&["--exposure", "2.5"]).pixels, render(&[]).pixels);
}

#[test]
fn lights_replace_the_presets_and_change_the_image() {
    let p = parse(&["--light", "directional:0,1,0:1,0.5,0.2:8", "--light", "point:0,2000,0:1,1,1:1e6"]).unwrap();
    assert_eq!(p.lights.len(), 2);
    assert!(matches!(p.lights[0].kind, cloudscape::LightKind::Directional { .. }));
    assert_eq!(p.lights[0].color, [1.0, 0.5, 0.2]);
    assert!(matches!(p.lights[1].kind, cloudscape::LightKind::Point { position } if position == [0.0, 2000.0, 0.0]));
    let base = render(&[]);
    let lit = render(&["--light", "directional:0,1,0:1,0.5,0.2:8"]);
    let (d, _) = cloudscape_suite::difference(&lit, &base);
    assert!(d.rel_rmse > 0.05, "a red overhead sun did not change the image: {d:?}");
}

#[test]
fn a_weather_map_reaches_the_layers_or_the_box() {
    let dir = std::env::temp_dir().join(format!("cloudscape-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("clear.png");
    // A weather map with no coverage anywhere: a clear sky.
    cloudscape::write_png(&path, 16, 16, &vec![0u8; 16 * 16 * 4]).unwrap();
    let arg = path.to_str().unwrap();
    let p = parse(&["--weather-map", arg]).unwrap();
    assert_eq!(p.layer.weather_map.as_deref(), Some(path.as_path()));
    let b = parse(&["--box", "--weather-map", arg]).unwrap();
    assert_eq!(b.density.weather_map.as_deref(), Some(path.as_path()));
    let clear = render(&["--weather-map", arg]);
    let cloudy = render(&[]);
    let (d, _) = cloudscape_suite::difference(&clear, &cloudy);
    assert!(d.rel_rmse > 0.05, "an empty weather map left the clouds: {d:?}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_values_are_errors_naming_the_flag() {
    for (args, flag) in [
        (vec!["--light", "spot:0,1,0:1,1,1:1"], "--light"),
        (vec!["--light", "directional:0,0,0:1,1,1:1"], "--light"),
        (vec!["--light", "point:0,1,0:1,1,1:-3"], "--light"),
        (vec!["--light", "directional:0,1,0"], "--light"),
        (vec!["--camera-position", "1,2"], "--camera-position"),
        (vec!["--exposure", "abc"], "--exposure"),
        (vec!["--extinction", "x"], "--extinction"),
        (vec!["--coverage", "5"], "--coverage"),
    ] {
        let err = parse(&args).expect_err(&format!("{args:?} was accepted"));
        assert!(err.contains(flag), "{args:?}: {err}");
    }
    // A value the preset's ranges refuse names the field.
    let err = parse(&["--exposure", "-1"]).unwrap_err();
    assert!(err.contains("output.exposure"), "{err}");
}

#[test]
fn every_binary_has_help_with_examples_value_names_and_a_version() {
    let exe = std::env::current_exe().unwrap();
    let debug = exe.parent().unwrap().parent().unwrap();
    let mut binaries: Vec<std::path::PathBuf> = ["still", "gltf_scene", "terrain", "validate", "flight"]
        .iter()
        .map(|n| debug.join("examples").join(n))
        .collect();
    binaries.push(debug.join("cloudscape-editor"));
    for bin in binaries {
        assert!(bin.exists(), "{} is missing: `cargo test` builds the examples", bin.display());
        let help = std::process::Command::new(&bin).arg("--help").output().unwrap();
        let text = String::from_utf8_lossy(&help.stdout);
        assert!(
            help.status.success() && text.contains("Examples:"),
            "{}: no examples in --help:\n{text}",
            bin.display()
        );
        let version = std::process::Command::new(&bin).arg("--version").output().unwrap();
        let v = String::from_utf8_lossy(&version.stdout);
        assert!(
            version.status.success() && v.contains(env!("CARGO_PKG_VERSION")),
            "{}: --version printed {v:?}",
            bin.display()
        );
    }
    let help = std::process::Command::new(debug.join("examples").join("still")).arg("--help").output().unwrap();
    let text = String::from_utf8_lossy(&help.stdout);
    for name in [
        "--camera-position <X,Y,Z>",
        "--light <KIND:X,Y,Z:R,G,B:INTENSITY>",
        "--constant-radiance <R,G,B>",
        "--out <PATH>",
    ] {
        assert!(text.contains(name), "still --help lacks {name}:\n{text}");
    }
}

#[test]
fn a_camera_path_passes_through_its_keys_smoothly() {
    use cloudscape_suite::cli::{CameraKey, CameraPath};
    let key = |time: f64, x: f32, fov: f32| CameraKey {
        time,
        position: [x, 100.0, 0.0],
        target: [x, 100.0, -500.0],
        fov_y_degrees: fov,
    };
    let path = CameraPath {
        keys: vec![key(0.0, 0.0, 60.0), key(1.0, 100.0, 50.0), key(2.0, 400.0, 40.0), key(3.0, 500.0, 40.0)],
    };
    for k in &path.keys {
        let c = path.at(k.time);
        assert!(
            (c.position[0] - k.position[0]).abs() < 1e-4 && (c.fov_y_degrees - k.fov_y_degrees).abs() < 1e-4,
            "{c:?} at key {k:?}"
        );
    }
    // Between keys: inside the segment, and without a kink (the velocity is continuous at a key).
    let mid = path.at(1.5).position[0];
    assert!(mid > 100.0 && mid < 400.0, "{mid}");
    let v = |a: f64, b: f64| (path.at(b).position[0] - path.at(a).position[0]) / (b - a) as f32;
    let (before, after) = (v(0.999, 1.0), v(1.0, 1.001));
    assert!((before - after).abs() < 0.01 * before.abs().max(1.0), "kink at a key: {before} vs {after}");
    assert_eq!(path.at(-1.0).position, path.keys[0].position);
    assert_eq!(path.at(9.0).position, path.keys[3].position);
    assert_eq!(path.at(0.5).fov_y_degrees, 55.0);
}

#[test]
fn a_sequence_is_deterministic_per_frame_and_resume_skips_the_written_frames() {
    let dir = std::env::temp_dir().join(format!("cloudscape-sequence-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    let camera = dir.join("path.ron");
    std::fs::write(
        &camera,
        "CameraPath(keys: [(time: 0.0, position: (-400.0, 200.0, -2900.0), target: (0.0, 650.0, 0.0), fov_y_degrees: 60.0), \
         (time: 0.1, position: (-300.0, 260.0, -2800.0), target: (0.0, 700.0, 0.0), fov_y_degrees: 55.0)])",
    )
    .unwrap();
    let pattern = dir.join("f_###.png");
    let run = |extra: &[&str]| {
        let mut args = vec!["still", "--width", "96", "--height", "54", "--frames", "3", "--fps", "20", "--time", "5"];
        args.extend(["--out", pattern.to_str().unwrap(), "--camera-path", camera.to_str().unwrap()]);
        args.extend(extra);
        let cli = Cli::try_parse_from(args).unwrap();
        let preset = cli.still.apply(cli.still.base_preset(cloudscape_suite::layer_preset()).unwrap()).unwrap();
        cli.still.render(&preset, "sequence").unwrap();
    };
    run(&[]);
    let frame = |k: u32| std::fs::read(dir.join(format!("f_{k:03}.png"))).unwrap();
    let all: Vec<Vec<u8>> = (0..3).map(frame).collect();
    assert_ne!(all[0], all[2], "the camera path and the time did not change the frames");
    // Frames 1 and 2 again, alone (--resume keeps frame 0, whose file is left in place with a
    // marker to show it was not rewritten): the same bytes as when rendered after frame 0.
    std::fs::remove_file(dir.join("f_001.png")).unwrap();
    std::fs::remove_file(dir.join("f_002.png")).unwrap();
    std::fs::write(dir.join("f_000.png"), b"kept").unwrap();
    run(&["--resume"]);
    assert_eq!(std::fs::read(dir.join("f_000.png")).unwrap(), b"kept", "--resume rewrote a finished frame");
    assert_eq!(frame(1), all[1], "frame 1 differs when rendered without frame 0 before it");
    assert_eq!(frame(2), all[2]);
    // A range on its own: frame 2 alone is the same frame again.
    std::fs::remove_file(dir.join("f_002.png")).unwrap();
    run(&["--first-frame", "2"]);
    assert_eq!(frame(2), all[2], "frame 2 rendered alone differs");
    assert_eq!(std::fs::read(dir.join("f_000.png")).unwrap(), b"kept", "--first-frame 2 wrote frame 0");
    // Bad sequences: no # in --out, --resume without --frames, a broken camera path.
    let err = Cli::try_parse_from(["still", "--resume"]).err().unwrap().to_string();
    assert!(err.contains("--frames"), "{err}");
    let cli = Cli::try_parse_from(["still", "--frames", "2", "--out", "plain.png"]).unwrap();
    let e = cli.still.render(&cloudscape_suite::layer_preset(), "x").unwrap_err();
    assert!(e.contains("--out") && e.contains('#'), "{e}");
    std::fs::write(&camera, "CameraPath(keys: [])").unwrap();
    let cli = Cli::try_parse_from([
        "still",
        "--frames",
        "2",
        "--out",
        pattern.to_str().unwrap(),
        "--camera-path",
        camera.to_str().unwrap(),
    ])
    .unwrap();
    let e = cli.still.render(&cloudscape_suite::layer_preset(), "x").unwrap_err();
    assert!(e.contains("--camera-path") && e.contains("no keys"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn ctrl_c_finishes_the_current_frame_and_resume_completes_the_sequence() {
    // The real binary, interrupted with SIGINT (what Ctrl+C sends) once its first frame is
    // written: it exits successfully with whole frames only, and --resume renders the rest
    // without touching them.
    let exe = std::env::current_exe().unwrap();
    let still = exe.parent().unwrap().parent().unwrap().join("examples").join("still");
    assert!(still.exists(), "{} is missing: `cargo test` builds the examples", still.display());
    let dir = std::env::temp_dir().join(format!("cloudscape-ctrlc-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    let pattern = dir.join("f_####.png");
    let args = |frames: &str| {
        let mut a: Vec<String> = ["--box", "--quality", "low", "--width", "32", "--height", "18", "--fps", "10"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        a.extend(["--frames".into(), frames.into(), "--out".into(), pattern.display().to_string()]);
        a
    };
    let frames = || {
        let mut v: Vec<String> =
            std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        v.sort();
        v
    };
    let mut child = std::process::Command::new(&still)
        .args(args("5000"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = std::time::Instant::now();
    while !dir.join("f_0001.png").exists() {
        assert!(started.elapsed().as_secs() < 120, "no frame written in 2 minutes");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let kill = std::process::Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert!(status.success(), "Ctrl+C is a clean exit, got {status}");
    let written = frames();
    assert!(written.len() >= 2 && written.len() < 5000, "{} frames after Ctrl+C", written.len());
    assert!(
        written.iter().all(|f| f.ends_with(".png") && !f.contains("partial")),
        "a partial frame was left: {written:?}"
    );
    for f in &written {
        let bytes = std::fs::read(dir.join(f)).unwrap();
        assert!(image::load_from_memory(&bytes).is_ok(), "{f} is not a whole PNG");
    }
    let stamps: Vec<_> = written.iter().map(|f| std::fs::metadata(dir.join(f)).unwrap().modified().unwrap()).collect();
    // Resume to three more frames than were written.
    let total = written.len() + 3;
    let mut resume = args(&total.to_string());
    resume.push("--resume".into());
    let out = std::process::Command::new(&still).args(resume).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(frames().len(), total);
    for (f, t) in written.iter().zip(&stamps) {
        assert_eq!(std::fs::metadata(dir.join(f)).unwrap().modified().unwrap(), *t, "--resume rewrote {f}");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn write_density_exports_the_box_volume_and_the_layers_are_refused() {
    let dir = std::env::temp_dir().join(format!("cloudscape-write-density-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let npy = dir.join("box.npy");
    let run = |extra: &[&str]| {
        let mut args = vec!["still", "--width", "32", "--height", "18", "--quality", "low"];
        let out = dir.join("box.exr");
        args.extend(["--out", out.to_str().unwrap(), "--write-density", npy.to_str().unwrap()]);
        args.extend(extra);
        let cli = Cli::try_parse_from(args).unwrap();
        let preset = cli.still.apply(cli.still.base_preset(cloudscape_suite::layer_preset())?)?;
        cli.still.render(&preset, "box")
    };
    let err = run(&[]).unwrap_err();
    assert!(err.contains("--write-density") && err.contains("--box"), "{err}");
    run(&["--box"]).unwrap();
    let grid = cloudscape::DensityGrid::load(&npy).unwrap();
    assert_eq!(grid.size, [64, 64, 64], "Low's volume");
    let max = grid.max();
    assert!(max > 0.1 && grid.data.iter().filter(|&&d| d > 0.0).count() > 1000, "an empty volume (max {max})");
    // Read back in as the box's density file, it renders the same clouds.
    let a = render(&["--box", "--quality", "low", "--width", "64", "--height", "36"]);
    let b = render(&["--density-file", npy.to_str().unwrap(), "--quality", "low", "--width", "64", "--height", "36"]);
    let diff = cloudscape_suite::difference(&b, &a).0.flip_mean;
    assert!(diff < 0.02, "the exported volume renders differently: FLIP {diff}");
    std::fs::remove_dir_all(&dir).ok();
}
