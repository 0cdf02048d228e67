//! Determinism: the same preset and seed give the same bytes on the same adapter across two
//! processes, in every mode: a still (box and layers), interactive after convergence, and
//! animated at a given time. The test runs itself twice as a child process, each writing its
//! renders, and compares the files byte for byte.

use cloudscape::{Preset, Renderer, RendererDescriptor};
use std::path::{Path, PathBuf};

const CHILD: &str = "CLOUDSCAPE_DETERMINISM_OUT";

fn modes() -> Vec<(&'static str, Preset, f64, u32)> {
    let still = cloudscape_suite::layer_preset();
    let mut jittered = still.clone();
    jittered.quality.jitter = 1.0;
    let mut interactive = jittered.clone();
    interactive.quality.temporal_subset = 4;
    interactive.quality.resolution_scale = 0.5;
    let mut boxed = cloudscape_suite::test_preset();
    boxed.quality.jitter = 1.0;
    vec![
        ("layer_still", jittered.clone(), 0.0, 1),
        ("box_still", boxed, 0.0, 1),
        // 2 n^2 frames: converged.
        ("layer_interactive", interactive, 0.0, 32),
        ("layer_animated", jittered, 123.4, 3),
    ]
}

fn render_all(dir: &Path) {
    let gpu = cloudscape_suite::gpu();
    for (name, preset, time, frames) in modes() {
        let desc = RendererDescriptor::new(96, 54);
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &preset, &desc).unwrap();
        r.set_time(time);
        for _ in 0..frames {
            r.render(&gpu.device, &gpu.queue).unwrap();
        }
        let img = r.read_hdr(&gpu.device, &gpu.queue).unwrap();
        let bytes: Vec<u8> = img.pixels.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        std::fs::write(dir.join(format!("{name}.bin")), bytes).unwrap();
    }
}

#[test]
fn renders_are_the_same_bytes_across_processes() {
    if let Some(out) = std::env::var_os(CHILD) {
        // The child: render and write.
        render_all(Path::new(&out));
        return;
    }
    let base = std::env::temp_dir().join(format!("cloudscape-determinism-{}", std::process::id()));
    let dirs: Vec<PathBuf> = (0..2).map(|i| base.join(i.to_string())).collect();
    for dir in &dirs {
        std::fs::create_dir_all(dir).unwrap();
        let status = std::process::Command::new(std::env::current_exe().unwrap())
            .args(["--exact", "renders_are_the_same_bytes_across_processes", "--nocapture"])
            .env(CHILD, dir)
            .status()
            .unwrap();
        assert!(status.success(), "the child process failed");
    }
    for (name, ..) in modes() {
        let a = std::fs::read(dirs[0].join(format!("{name}.bin"))).unwrap();
        let b = std::fs::read(dirs[1].join(format!("{name}.bin"))).unwrap();
        assert!(!a.is_empty() && a.iter().any(|&x| x != 0), "{name}: empty render");
        let differing = a.chunks(4).zip(b.chunks(4)).filter(|(x, y)| x != y).count();
        assert_eq!(differing, 0, "{name}: {differing} of {} values differ between two processes", a.len() / 4);
    }
    std::fs::remove_dir_all(&base).ok();
}
