//! Starts the real editor binary under Xvfb on lavapipe, renders a few frames, writes a
//! screenshot of the window and exits cleanly.

use std::process::Command;

#[test]
fn the_editor_starts_renders_and_exits_under_xvfb() {
    let shot = std::env::temp_dir().join(format!("cloudscape-editor-smoke-{}.png", std::process::id()));
    let status = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(env!("CARGO_BIN_EXE_cloudscape-editor"))
        .args(["--frames", "3", "--width", "960", "--height", "600", "--screenshot"])
        .arg(&shot)
        .status()
        .unwrap_or_else(|e| {
            panic!("xvfb-run could not start ({e}): install it with `apt-get install xvfb` (scripts/test does)")
        });
    assert!(status.success(), "the editor exited with {status}");
    let image = image::open(&shot).unwrap_or_else(|e| panic!("no screenshot at {}: {e}", shot.display())).to_rgba8();
    assert!(image.width() >= 900 && image.height() >= 500, "screenshot {}x{}", image.width(), image.height());
    // Not a blank window: many distinct colors (panel text, sky, clouds).
    let mut colors: Vec<[u8; 4]> = image.pixels().map(|p| p.0).collect();
    colors.sort_unstable();
    colors.dedup();
    assert!(colors.len() > 200, "only {} colors in the screenshot", colors.len());
    std::fs::remove_file(&shot).ok();
}

#[test]
fn bad_window_sizes_are_refused_with_a_message() {
    for (flag, value) in [("--width", "0"), ("--height", "-5"), ("--width", "NaN"), ("--height", "100000")] {
        let out = Command::new(env!("CARGO_BIN_EXE_cloudscape-editor"))
            .arg(format!("{flag}={value}"))
            .args(["--frames", "1"])
            .output()
            .expect("the editor binary runs");
        assert!(!out.status.success(), "{flag} {value} was accepted");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(flag) && err.contains("between 200 and 16384"), "{flag} {value}: {err}");
    }
}

#[test]
fn a_screenshot_that_cannot_be_written_is_an_error_not_wrote() {
    let shot = std::env::temp_dir().join("cloudscape-no-such-dir").join("sub").join("shot.png");
    let out = Command::new("xvfb-run")
        .args(["-a", "-s", "-screen 0 1280x800x24"])
        .arg(env!("CARGO_BIN_EXE_cloudscape-editor"))
        .args(["--frames", "2", "--width", "640", "--height", "400", "--screenshot"])
        .arg(&shot)
        .output()
        .expect("xvfb-run could not start: install it with `apt-get install xvfb` (scripts/test does)");
    let (stdout, stderr) = (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
    assert!(!out.status.success(), "exit {}: {stdout}", out.status);
    assert!(stderr.contains("error: screenshot"), "{stderr}");
    assert!(!stdout.contains("wrote"), "{stdout}");
}
