//! Per-pass GPU time of the default scene, from timestamp queries.
//!
//! `cargo bench --bench passes` renders the default preset at 640x360 with a 128^3 volume:
//! two warm-up frames, then `CLOUDSCAPE_BENCH_FRAMES` (default 15) frames that each regenerate
//! the volume, and prints the median and p95 of every pass and of the CPU frame time, with the
//! adapter's name.

use cloudscape::{HeadlessGpu, Preset, Renderer, RendererDescriptor};

fn stats(mut v: Vec<f64>) -> (f64, f64) {
    v.sort_by(|a, b| a.total_cmp(b));
    let pick = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    (pick(0.5), pick(0.95))
}

fn main() {
    let frames: usize = std::env::var("CLOUDSCAPE_BENCH_FRAMES").ok().and_then(|s| s.parse().ok()).unwrap_or(15);
    let gpu = HeadlessGpu::new().unwrap_or_else(|e| panic!("{e}"));
    let preset = Preset::default();
    let (w, h) = (640, 360);
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &preset, &RendererDescriptor::new(w, h))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut samples: [Vec<f64>; 5] = Default::default();
    for i in 0..frames + 2 {
        if std::env::var_os("CLOUDSCAPE_BENCH_STATIC").is_none() {
            r.invalidate_density();
        }
        let t = r.render(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("{e}"));
        if i >= 2 {
            for (s, v) in
                samples.iter_mut().zip([t.density_ms, t.gbuffer_ms, t.clouds_ms, t.tonemap_ms, Some(t.cpu_ms)])
            {
                s.extend(v);
            }
        }
    }
    // Density alone, timed on the CPU from submit to completion: on lavapipe the compute
    // pass's timestamps are written before its dispatch finishes, so they read near zero.
    let mut density_wall = Vec::new();
    for i in 0..frames + 1 {
        let ms = r.regenerate_density(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("{e}"));
        if i >= 1 {
            density_wall.push(ms);
        }
    }
    let v = preset.quality.volume_size;
    println!("adapter: {}", gpu.adapter_description());
    println!(
        "scene: default preset, {w}x{h}, volume {}x{}x{}, {} view steps, {} light steps, {frames} frames",
        v[0], v[1], v[2], preset.quality.primary_steps, preset.quality.light_steps
    );
    println!("| pass | median ms | p95 ms |\n|---|---|---|");
    let names =
        ["density (timestamps)", "gbuffer", "clouds", "tonemap", "frame (CPU wall)", "density alone (CPU wall)"];
    let mut samples = samples.to_vec();
    samples.push(density_wall);
    for (name, s) in names.iter().zip(samples) {
        if s.is_empty() {
            println!("| {name} | n/a | n/a |");
        } else {
            let (median, p95) = stats(s);
            println!("| {name} | {median:.1} | {p95:.1} |");
        }
    }
}
