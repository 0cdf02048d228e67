//! Per-pass GPU time of the default scene in the naive, still and interactive modes, with
//! speed-ups and image differences against the naive reference, in the box domain and over the
//! sky-wide cloud layers (`domain` in the results: "box" or "layer"; the layer rows also time
//! an animated layer against a static one, and the noise bake).
//!
//! `cargo bench --bench passes` renders the default preset (jitter on) along a slow orbit of
//! the camera (0.25 degrees a frame), for each configuration: 3 warm-up frames, then
//! `CLOUDSCAPE_BENCH_FRAMES` (default 30) measured frames. It reports the median and p95 of
//! the GPU time of each pass from timestamp queries (G-buffer, cloud march, and the resolve,
//! upscale and composite, which also writes the display image: the renderer has no tonemap
//! pass of its own) and of the CPU wall time of the frame; `median_ms` / `p95_ms` are
//! the cloud work (march + upscale), the figure the interactive target is about. Density
//! regeneration is timed separately by CPU wall time (submit to completion), because lavapipe
//! writes a compute pass's end timestamp before its dispatch finishes.
//!
//! Configurations (see `QualityParams`):
//! - `naive`: full resolution, fixed steps, a light march at every sample, no skipping, no
//!   early termination, no temporal reuse, one ray through each pixel's centre
//!   ([`QualityParams::naive`]);
//! - `naive + X`: one acceleration alone (at 640x360, 128^3), to measure each;
//! - `still`: light volume + empty-space skipping + early termination, full or half
//!   resolution, no temporal reuse;
//! - `interactive`: the same at half resolution with temporal reprojection (1/4 or 1/16 of
//!   the pixels marched per frame), the camera moving, and the light volume of the governor's
//!   interactive rungs (`INTERACTIVE_LIGHT_VOLUME_TEXELS`, 64 texels a side).
//!
//! Each configuration's last frame is compared with the naive configuration's last frame at
//! the same camera (FLIP mean on the fixed tonemap). The table is printed as markdown and
//! written to `target/bench/results.md`, and as JSON to `target/bench/results.json`.
//! `CLOUDSCAPE_BENCH_QUICK=1` runs only 640x360 with a 128^3 volume (`CLOUDSCAPE_BENCH_QUICK_VOLUME=N`
//! for another volume); `CLOUDSCAPE_BENCH_ONLY=text` (or `a|b|...`) runs only the configurations whose name
//! contains it; `CLOUDSCAPE_BENCH_DOMAIN=box|layer` runs one domain's rows;
//! `CLOUDSCAPE_BENCH_STILL_CAMERA=1` holds the camera still. The light volume's rebuild (after a
//! density or light change) is timed per quality level by CPU wall time (`light_volume_rebuild`).
//!
//! **Multiple scattering (issue 15).** The rows named `..., 3 octaves` and `..., diffusion` render
//! the still and interactive rows with that model in place of the default scene's single
//! scattering (`multiple_scattering` in the JSON): its cost is their ratio to the row without.
//! `diffusion_solve` is what the solve adds to a frame whose sun moves (High, CPU wall): a
//! warm-started solve (the sun turning 0.1 degree a frame) and the full cascade (20 degrees).
//!
//! The `flight` rows (`CLOUDSCAPE_BENCH_ONLY=flight` alone) time the flight example's frame
//! along the autopilot's path (`flight_frames`).
//!
//! **Accuracy (issue 18).** "FLIP vs naive" compares with a march that is itself a few percent
//! off the truth, so each box configuration (and each `QualityLevel`, the `level` rows) is also
//! measured against the path tracer: the hold-out scenes of `tests/references/holdout/`
//! (Mitsuba 3; issue 15) rendered at 160x90 with the configuration's quality, the camera still
//! (a temporal subset converged by `Renderer::render_converged`, as `still` renders it), by the mean
//! relative error `sum |ours - ref| / sum ref`, single scattering (`error_vs_reference_ss`)
//! and multiple scattering (`error_vs_reference_ms`, the octave model's error included; the
//! diffusion rows' with diffusion). The layer rows have no references (n/a). `target/bench/accuracy.png` plots the errors against
//! the clouds' milliseconds of the 640x360 box rows. `CLOUDSCAPE_BENCH_NO_ACCURACY=1` skips it.

use cloudscape::{
    HeadlessGpu, LinearImage, MultipleScattering, Preset, QualityLevel, QualityParams, Renderer, RendererDescriptor,
};
use std::fmt::Write as _;

fn stats(mut v: Vec<f64>) -> Option<(f64, f64)> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let pick = |q: f64| v[((v.len() - 1) as f64 * q).round() as usize];
    Some((pick(0.5), pick(0.95)))
}

struct Config {
    name: String,
    mode: &'static str,
    width: u32,
    height: u32,
    volume: u32,
    quality: QualityParams,
    /// "box" (the density volume) or "layer" (the sky-wide cloud layers).
    domain: &'static str,
    /// The layers' time advances a frame (1/30 s) per frame: the wind moves them.
    animated: bool,
    /// The multiple-scattering model in place of the default preset's (single scattering).
    multiple: Option<MultipleScattering>,
}

/// The preset a configuration starts from: the default scene in its domain.
fn base_preset(domain: &str) -> Preset {
    let mut p = Preset::default();
    p.layer.enabled = domain == "layer";
    p
}

struct Record {
    config: Config,
    cloud: (f64, f64),
    march: Option<(f64, f64)>,
    upscale: Option<(f64, f64)>,
    gbuffer: Option<(f64, f64)>,
    cpu: (f64, f64),
    speedup: f64,
    flip: f32,
    /// Mean relative error against the path-traced hold-out references: [single, multiple].
    error: Option<[f32; 2]>,
}

/// Moves the camera for frame `frame`: the box orbits 0.25 degrees a frame around its target;
/// over the layers the camera flies forward 10 m a frame.
fn orbit(preset: &mut Preset, frame: usize) {
    let base = Preset::default();
    if preset.layer.enabled {
        let step = glam::Vec3::new(0.0, 0.0, 10.0 * frame as f32);
        preset.camera.position = (glam::Vec3::from(base.camera.position) + step).into();
        preset.camera.target = (glam::Vec3::from(base.camera.target) + step).into();
        return;
    }
    let c = glam::Vec3::from(base.camera.target);
    let start = glam::Vec3::from(base.camera.position) - c;
    let rot = glam::Quat::from_rotation_y((frame as f32 * 0.25).to_radians());
    preset.camera.position = (c + rot * start).into();
}

fn run(gpu: &HeadlessGpu, config: &Config, frames: usize) -> (Vec<[Option<f64>; 3]>, Vec<f64>, LinearImage) {
    let mut preset = Preset {
        quality: QualityParams { volume_size: [config.volume; 3], ..config.quality.clone() },
        ..base_preset(config.domain)
    };
    if let Some(ms) = &config.multiple {
        preset.lighting.multiple_scattering = ms.clone();
    }
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &preset, &RendererDescriptor::new(config.width, config.height))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut gpu_times = Vec::new();
    let mut cpu = Vec::new();
    let still_camera = std::env::var_os("CLOUDSCAPE_BENCH_STILL_CAMERA").is_some();
    for i in 0..frames + 3 {
        if !still_camera {
            orbit(&mut preset, i);
        }
        r.set_preset(&gpu.device, &gpu.queue, &preset).unwrap_or_else(|e| panic!("{e}"));
        if config.animated {
            r.set_time(i as f64 / 30.0);
        }
        let t = r.render(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("{e}"));
        if i >= 3 {
            gpu_times.push([t.gbuffer_ms, t.clouds_ms, t.upscale_ms]);
            cpu.push(t.cpu_ms);
        }
    }
    let image = r.read_hdr(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("{e}"));
    (gpu_times, cpu, image)
}

/// The flight example's frame along the autopilot's path at 640x360 under the governor (33 ms
/// budget): CPU wall time of a whole frame (tile generation, G-buffer, clouds and their display output; submit
/// to completion), after 30 frames of warm-up. `streaming`: the tiles stream and the layer is
/// animated; otherwise the tiles are generated once and the time holds still.
fn flight_frames(gpu: &HeadlessGpu, frames: usize, streaming: bool) -> (f64, f64, usize) {
    use cloudscape_suite::flight::{self, Aircraft, Autopilot, View, World};
    let (device, queue) = (&gpu.device, &gpu.queue);
    let base = flight::base_preset();
    let mut world = World::new(device, queue, &base, (640, 360), wgpu::TextureFormat::Rgba8Unorm, None)
        .unwrap_or_else(|e| panic!("{e}"));
    let pilot = Autopilot::default();
    let mut aircraft = Aircraft::trimmed(pilot.cruise_altitude, pilot.speed, 0.0);
    let mut governor = cloudscape::Governor::new(33.0);
    let mut times = Vec::new();
    let dt = 1.0 / 30.0;
    for i in 0..frames + 30 {
        let t = i as f64 * dt;
        aircraft.step(&pilot.controls(&aircraft, t), dt, &flight::ground_height);
        let start = std::time::Instant::now();
        let mut p = base.clone();
        p.quality = governor.apply(&base.quality);
        if world.renderer.preset() != &p {
            world.renderer.set_preset(device, queue, &p).unwrap_or_else(|e| panic!("{e}"));
        }
        let cam = flight::camera_params(&p.camera, &aircraft, View::Chase, (0.0, 0.0));
        if streaming || i == 0 {
            // Without streaming, every tile is generated before the first frame.
            let jobs = if streaming { 4 } else { usize::MAX };
            world.update(device, queue, &aircraft, true, &cam, jobs).unwrap_or_else(|e| panic!("{e}"));
        } else {
            world.renderer.set_camera(&cam).unwrap_or_else(|e| panic!("{e}"));
        }
        world.renderer.set_time(if streaming { t } else { 0.0 });
        let timings = world.renderer.render(device, queue).unwrap_or_else(|e| panic!("{e}"));
        if let Some(c) = timings.clouds_ms {
            governor.update(c + timings.upscale_ms.unwrap_or(0.0));
        }
        if i >= 30 {
            times.push(start.elapsed().as_secs_f64() * 1.0e3);
        }
    }
    let (m, p95) = stats(times).unwrap_or((f64::NAN, f64::NAN));
    (m, p95, governor.level())
}

/// Wall time of a density regeneration (box, `volume`^3) or of the layers' noise bake
/// (`layer`, base noise `volume`^3).
fn density_wall(gpu: &HeadlessGpu, volume: u32, runs: usize, layer: bool) -> (f64, f64) {
    let mut preset = base_preset(if layer { "layer" } else { "box" });
    preset.quality.volume_size = [volume; 3];
    preset.quality.noise_size = volume.clamp(16, 256);
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &preset, &RendererDescriptor::new(64, 36))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut v = Vec::new();
    for i in 0..runs + 1 {
        let ms = r.regenerate_density(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("{e}"));
        if i >= 1 {
            v.push(ms);
        }
    }
    stats(v).unwrap_or((f64::NAN, f64::NAN))
}

/// What a rebuild of the light volume and the empty-space grid adds to a frame at `level`
/// (box, 640x360, the level's volume size): the median CPU wall time of frames whose sun moves
/// by `step` degrees (each one rebuilds them) minus that of frames with the sun still; wall
/// time, because lavapipe's compute timestamps read near zero. Returns (rebuild ms, frame ms).
fn light_volume_wall(
    gpu: &HeadlessGpu,
    level: QualityLevel,
    frames: usize,
    multiple: Option<&MultipleScattering>,
    step: f32,
) -> (f64, f64) {
    let mut preset = base_preset("box");
    preset.quality = level.params();
    if let Some(ms) = multiple {
        preset.lighting.multiple_scattering = ms.clone();
    }
    let sun = preset.sun().map(|s| s.index).expect("the default preset has a sun");
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &preset, &RendererDescriptor::new(640, 360))
        .unwrap_or_else(|e| panic!("{e}"));
    let mut still = Vec::new();
    let mut moving = Vec::new();
    for i in 0..2 * (frames + 3) {
        let phase = i / (frames + 3);
        if phase == 1 {
            let a = (i as f32 * step).to_radians();
            preset.lights[sun].kind =
                cloudscape::LightKind::Directional { direction: [a.cos() * 0.6, 0.8, a.sin() * 0.6] };
            r.set_preset(&gpu.device, &gpu.queue, &preset).unwrap_or_else(|e| panic!("{e}"));
        }
        let t = r.render(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("{e}"));
        if i % (frames + 3) >= 3 {
            [&mut still, &mut moving][phase].push(t.cpu_ms);
        }
    }
    let (s, _) = stats(still).unwrap_or((f64::NAN, f64::NAN));
    let (m, _) = stats(moving).unwrap_or((f64::NAN, f64::NAN));
    (m - s, m)
}

/// The errors of every box configuration against the path-traced hold-out scenes (each
/// distinct quality measured once), and the plot of error against time.
fn accuracy(gpu: &HeadlessGpu, records: &mut [Record]) {
    use cloudscape_suite::validation::{load_holdout, Yardstick};
    eprintln!("measuring the accuracy against the path-traced hold-out references ...");
    let all = load_holdout().unwrap_or_else(|e| panic!("{e}"));
    let mut yard = Yardstick::new(gpu, &all).unwrap_or_else(|e| panic!("{e}"));
    // The default octaves are the yardstick's model for the rows without one of their own.
    let mut measured: Vec<(QualityParams, Option<MultipleScattering>, [f32; 2])> = Vec::new();
    for r in records.iter_mut().filter(|r| r.config.domain == "box") {
        let q = &r.config.quality;
        let ms = r.config.multiple.clone().filter(|m| m.model == cloudscape::MultipleScatteringModel::Diffusion);
        let e = match measured.iter().find(|(m, model, _)| m == q && model == &ms) {
            Some((_, _, e)) => *e,
            None => {
                let e = yard.errors(gpu, q, ms.as_ref()).unwrap_or_else(|e| panic!("{e}"));
                measured.push((q.clone(), ms, e));
                e
            }
        };
        r.error = Some(e);
    }
    // The plot: the 640x360 box rows at the first volume size.
    let rows: Vec<&Record> = records
        .iter()
        .filter(|r| r.config.domain == "box" && (r.config.width, r.config.height) == (640, 360) && r.error.is_some())
        .collect();
    let Some(volume) = rows.iter().find(|r| r.config.mode != "level").map(|r| r.config.volume) else { return };
    // The levels at their own volume sizes; the other rows at the group's.
    let rows: Vec<&Record> =
        rows.into_iter().filter(|r| r.config.mode == "level" || r.config.volume == volume).collect();
    let pick = |levels: bool, k: usize| -> Vec<(f64, f64, String)> {
        rows.iter()
            .filter(|r| (r.config.mode == "level") == levels)
            .map(|r| {
                let label =
                    if levels { r.config.name.trim_start_matches("level ").to_string() } else { short(&r.config.name) };
                (r.cloud.0, r.error.unwrap()[k] as f64 * 100.0, label)
            })
            .collect()
    };
    use cloudscape_suite::plot::{draw, Chart, Series};
    let chart = Chart {
        title: format!("Error vs path tracer (7 hold-out scenes, mean) against time, box rows, 640x360, {volume}^3"),
        x_label: "clouds ms (march + upscale), median".into(),
        y_label: "relative L1 error, %".into(),
        series: vec![
            Series {
                name: "quality levels, single".into(),
                color: [20, 90, 200],
                points: pick(true, 0),
                lines: true,
                labels: true,
            },
            Series {
                name: "quality levels, multiple".into(),
                color: [200, 60, 30],
                points: pick(true, 1),
                lines: true,
                labels: true,
            },
            Series {
                name: "other rows, single".into(),
                color: [120, 160, 220],
                points: pick(false, 0),
                lines: false,
                labels: true,
            },
            Series {
                name: "other rows, multiple".into(),
                color: [230, 150, 120],
                points: pick(false, 1),
                lines: false,
                labels: false,
            },
        ],
    };
    let (w, h) = (960, 600);
    let dir = cloudscape_suite::repo_root().join("target/bench");
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    let path = dir.join("accuracy.png");
    cloudscape::write_png(&path, w, h, &draw(&chart, w, h)).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("wrote {}", path.display());
}

/// A short label for a plotted row.
fn short(name: &str) -> String {
    name.replace("interactive", "int.").replace(", full res", "").replace(" res", "").replace("naive + ", "+")
}

fn fmt(v: Option<(f64, f64)>) -> String {
    v.map_or("n/a".into(), |(m, p)| format!("{m:.1} / {p:.1}"))
}

fn main() {
    let frames: usize = std::env::var("CLOUDSCAPE_BENCH_FRAMES").ok().and_then(|s| s.parse().ok()).unwrap_or(30);
    let quick = std::env::var_os("CLOUDSCAPE_BENCH_QUICK").is_some();
    let gpu = HeadlessGpu::new().unwrap_or_else(|e| panic!("{e}"));
    let adapter = gpu.adapter_description();
    eprintln!("adapter: {adapter}");

    let base = QualityParams { jitter: 1.0, ..QualityParams::default() };
    let naive = base.clone().naive();
    let still = base.clone();
    let still_half = QualityParams { resolution_scale: 0.5, ..base.clone() };
    // The interactive rows have the light volume of the governor's rungs with temporal reuse
    // (what the editor's Interactive mode renders while the camera moves).
    let moving = QualityParams { light_volume_texels: cloudscape::INTERACTIVE_LIGHT_VOLUME_TEXELS, ..base.clone() };
    let inter2 = QualityParams { resolution_scale: 0.5, temporal_subset: 2, ..moving.clone() };
    let inter4 = QualityParams { resolution_scale: 0.5, temporal_subset: 4, ..moving.clone() };
    let quarter2 = QualityParams { resolution_scale: 0.25, temporal_subset: 2, ..moving.clone() };
    let quick_volume = std::env::var("CLOUDSCAPE_BENCH_QUICK_VOLUME").ok().and_then(|s| s.parse().ok()).unwrap_or(128);
    let mut groups: Vec<(u32, u32, u32, &str)> = vec![(640, 360, quick_volume, "box"), (640, 360, 64, "layer")];
    if !quick {
        groups.extend([
            (1280, 720, 128, "box"),
            (1920, 1080, 128, "box"),
            (640, 360, 64, "box"),
            (640, 360, 256, "box"),
            (1280, 720, 64, "layer"),
        ]);
    }
    let mut records = Vec::new();
    let only_domain = std::env::var("CLOUDSCAPE_BENCH_DOMAIN").ok();
    for (w, h, v, domain) in groups {
        if only_domain.as_deref().is_some_and(|d| d != domain) {
            continue;
        }
        let make = |name: &str, mode, quality: &QualityParams| Config {
            name: name.to_string(),
            mode,
            width: w,
            height: h,
            volume: v,
            quality: quality.clone(),
            domain,
            animated: false,
            multiple: None,
        };
        let mut configs = vec![make("naive", "naive", &naive)];
        if domain == "layer" {
            configs.extend([
                make("still, full res", "still", &still),
                make("interactive, 1/2 res, 1/4 px", "interactive", &inter2),
                make("interactive, 1/2 res, 1/16 px", "interactive", &inter4),
                make("interactive, 1/4 res, 1/4 px", "interactive", &quarter2),
                Config { animated: true, ..make("interactive, 1/4 res, 1/4 px, animated", "interactive", &quarter2) },
            ]);
        }
        if domain == "box" && (w, h, v) == (640, 360, 128) && std::env::var_os("CLOUDSCAPE_BENCH_ONLY").is_none() {
            // Each acceleration alone on top of the naive configuration.
            configs.extend([
                make("naive + light volume", "still", &QualityParams { light_volume: true, ..naive.clone() }),
                make("naive + skipping", "still", &QualityParams { empty_space_skipping: true, ..naive.clone() }),
                make(
                    "naive + early termination",
                    "still",
                    &QualityParams { transmittance_cutoff: base.transmittance_cutoff, ..naive.clone() },
                ),
                make("naive + 1/2 res", "still", &QualityParams { resolution_scale: 0.5, ..naive.clone() }),
            ]);
        }
        if domain == "box" && (w, h) == (640, 360) {
            // Each quality level as users get it (jitter on, as in the other rows).
            configs.extend(QualityLevel::ALL.map(|level| {
                let name = format!("level {}", level.name());
                let q = QualityParams { jitter: 1.0, ..level.params() };
                // The level's own volume size (Low's 64^3 is part of its cost).
                Config { volume: q.volume_size[0], ..make(&name, "level", &q) }
            }));
        }
        if domain == "box" {
            configs.extend([
                make("still, full res", "still", &still),
                make("still, 1/2 res", "still", &still_half),
                make("interactive, 1/2 res, 1/4 px", "interactive", &inter2),
                make("interactive, 1/2 res, 1/16 px", "interactive", &inter4),
                make("interactive, 1/4 res, 1/4 px", "interactive", &quarter2),
            ]);
        }
        if domain == "box" && (w, h) == (640, 360) {
            // What multiple scattering costs (issue 15: at most twice single scattering), beside
            // the single-scattering rows above: the fitted octaves and diffusion (solved once
            // here, as the density and the lights hold still; its solve is timed below).
            for (label, ms) in [("3 octaves", MultipleScattering::on()), ("diffusion", MultipleScattering::diffusion())]
            {
                for (name, mode, q) in
                    [("still, full res", "still", &still), ("interactive, 1/2 res, 1/4 px", "interactive", &inter2)]
                {
                    configs.push(Config { multiple: Some(ms.clone()), ..make(&format!("{name}, {label}"), mode, q) });
                }
            }
        }
        let mut naive_ms = f64::NAN;
        let mut naive_image = None;
        let only = std::env::var("CLOUDSCAPE_BENCH_ONLY").ok();
        for config in configs {
            if only.as_ref().is_some_and(|o| !o.split('|').any(|o| config.name.contains(o))) {
                continue;
            }
            eprintln!("running {} ({domain}) at {w}x{h}, {v}^3 ...", config.name);
            let (times, cpu, image) = run(&gpu, &config, frames);
            let col = |k: usize| stats(times.iter().filter_map(|t| t[k]).collect());
            let cloud = stats(times.iter().filter_map(|t| Some(t[1]? + t[2].unwrap_or(0.0))).collect())
                .unwrap_or_else(|| stats(cpu.clone()).unwrap_or((f64::NAN, f64::NAN)));
            if config.mode == "naive" {
                naive_ms = cloud.0;
            }
            let flip = match &naive_image {
                Some(reference) => cloudscape_suite::difference(&image, reference).0.flip_mean,
                None => 0.0,
            };
            if naive_image.is_none() {
                naive_image = Some(image);
            }
            records.push(Record {
                cloud,
                march: col(1),
                upscale: col(2),
                gbuffer: col(0),
                cpu: stats(cpu).unwrap_or((f64::NAN, f64::NAN)),
                speedup: naive_ms / cloud.0,
                flip,
                error: None,
                config,
            });
        }
    }
    let volumes: Vec<u32> = if quick { vec![128] } else { vec![64, 128, 256] };
    let density: Vec<(u32, (f64, f64))> = volumes
        .iter()
        .map(|&v| {
            eprintln!("timing density {v}^3 ...");
            (v, density_wall(&gpu, v, if v >= 256 { frames.min(10) } else { frames }, false))
        })
        .collect();
    let light_volume: Vec<(QualityLevel, (f64, f64))> = if only_domain.as_deref() == Some("layer") {
        Vec::new()
    } else {
        QualityLevel::ALL
            .iter()
            .map(|&level| {
                eprintln!("timing the light volume's rebuild at {} ...", level.name());
                (level, light_volume_wall(&gpu, level, frames.min(10), None, 0.1))
            })
            .collect()
    };
    // The diffusion solve: the same rebuild at High with the diffusion model, minus without;
    // warm-started (the sun turning 0.1 degree a frame) and full (jumping 20 degrees a frame).
    let diffusion_solve: Vec<(&str, (f64, f64))> = if only_domain.as_deref() == Some("layer") {
        Vec::new()
    } else {
        let without = light_volume.iter().find(|(l, _)| *l == QualityLevel::High).map_or(f64::NAN, |(_, (r, _))| *r);
        [("warm-started", 0.1), ("full", 20.0)]
            .into_iter()
            .map(|(kind, step)| {
                eprintln!("timing the diffusion solve at High, {kind} ...");
                let ms = MultipleScattering::diffusion();
                let (with, frame) = light_volume_wall(&gpu, QualityLevel::High, frames.min(10), Some(&ms), step);
                (kind, (with - without, frame))
            })
            .collect()
    };
    let noise_sizes: Vec<u32> = if quick { vec![64] } else { vec![64, 128] };
    let bakes: Vec<(u32, (f64, f64))> = noise_sizes
        .iter()
        .map(|&v| {
            eprintln!("timing the layer noise bake, {v}^3 ...");
            (v, density_wall(&gpu, v, frames.min(5), true))
        })
        .collect();

    if std::env::var_os("CLOUDSCAPE_BENCH_NO_ACCURACY").is_none() {
        accuracy(&gpu, &mut records);
    }

    let mut md = String::new();
    let _ = writeln!(md, "Adapter: {adapter}. Default scene, 64 view steps, 6 light steps; box: camera orbiting 0.25 degrees a frame; layer: camera flying 10 m a frame (animated: the time advancing 1/30 s a frame); {frames} frames after 3 of warm-up; times in ms, median / p95.\n");
    let _ = writeln!(md, "| configuration | domain | mode | size | volume / noise | clouds (march + upscale) | march | upscale (+ tonemap) | G-buffer | frame (CPU) | speed-up vs naive | FLIP vs naive | error vs path tracer, single / multiple |");
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for r in &records {
        let c = &r.config;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {}x{} | {}^3 | {} | {} | {} | {} | {} | {:.1}x | {:.4} | {} |",
            c.name,
            c.domain,
            c.mode,
            c.width,
            c.height,
            c.volume,
            fmt(Some(r.cloud)),
            fmt(r.march),
            fmt(r.upscale),
            fmt(r.gbuffer),
            fmt(Some(r.cpu)),
            r.speedup,
            r.flip,
            r.error.map_or("n/a".to_string(), |[ss, ms]| format!("{:.1}% / {:.1}%", ss * 100.0, ms * 100.0))
        );
    }
    let only = std::env::var("CLOUDSCAPE_BENCH_ONLY").ok();
    let flight: Vec<(&str, (f64, f64, usize))> =
        if only.is_none() || only.as_deref().is_some_and(|o| "flight".contains(o)) {
            eprintln!("running the flight rows at 640x360 ...");
            vec![
                ("flight: streaming + animated layer", flight_frames(&gpu, frames, true)),
                ("flight: static layer, no streaming", flight_frames(&gpu, frames, false)),
            ]
        } else {
            Vec::new()
        };
    if !flight.is_empty() {
        let _ = writeln!(
            md,
            "\n| flight, autopilot path, 640x360, governor 33 ms (frame CPU wall) | median ms | p95 ms | governor rung |\n|---|---|---|---|"
        );
        for (name, (m, p, level)) in &flight {
            let _ = writeln!(md, "| {name} | {m:.1} | {p:.1} | {level} |");
        }
    }
    let _ = writeln!(md, "\n| density regeneration (CPU wall) | median ms | p95 ms |\n|---|---|---|");
    for (v, (m, p)) in &density {
        let _ = writeln!(md, "| {v}^3 | {m:.1} | {p:.1} |");
    }
    let _ = writeln!(
        md,
        "\n| light volume + grid rebuild, box 640x360 (CPU wall: frames with the sun moving minus frames without) | rebuild ms | frame ms with it |\n|---|---|---|"
    );
    for (level, (rebuild, frame)) in &light_volume {
        let _ = writeln!(md, "| {} | {rebuild:.1} | {frame:.1} |", level.name());
    }
    if !diffusion_solve.is_empty() {
        let _ = writeln!(
            md,
            "\n| diffusion solve at High, box 640x360 (CPU wall: the rebuild above with `multiple_scattering.model = Diffusion` minus without) | solve ms | frame ms with it |\n|---|---|---|"
        );
        for (kind, (solve, frame)) in &diffusion_solve {
            let step =
                if *kind == "full" { "sun jumping 20 degrees a frame" } else { "sun turning 0.1 degree a frame" };
            let _ = writeln!(md, "| {kind} ({step}) | {solve:.1} | {frame:.1} |");
        }
    }
    let _ = writeln!(md, "\n| layer noise bake (CPU wall) | median ms | p95 ms |\n|---|---|---|");
    for (v, (m, p)) in &bakes {
        let _ = writeln!(md, "| {v}^3 base, {}^3 detail | {m:.1} | {p:.1} |", v / 2);
    }
    println!("{md}");

    let json_records: Vec<serde_json::Value> = records
        .iter()
        .map(|r| {
            let c = &r.config;
            serde_json::json!({
                "name": c.name,
                "domain": c.domain,
                "animated": c.animated,
                "mode": c.mode,
                "multiple_scattering": c.multiple.as_ref().map(|m| format!("{:?}", m.model)),
                "width": c.width,
                "height": c.height,
                "volume": c.volume,
                "median_ms": r.cloud.0,
                "p95_ms": r.cloud.1,
                "speedup_vs_naive": r.speedup,
                "flip_vs_naive": r.flip,
                "frame_cpu_median_ms": r.cpu.0,
                "march_median_ms": r.march.map(|m| m.0),
                "upscale_median_ms": r.upscale.map(|m| m.0),
                "error_vs_reference_ss": r.error.map(|e| e[0]),
                "error_vs_reference_ms": r.error.map(|e| e[1]),
            })
        })
        .collect();
    let json = serde_json::json!({
        "adapter": adapter,
        "frames": frames,
        "records": json_records,
        "density_regeneration": density.iter().map(|(v, (m, p))| serde_json::json!({
            "volume": v, "median_ms": m, "p95_ms": p
        })).collect::<Vec<_>>(),
        "flight": flight.iter().map(|(name, (m, p, level))| serde_json::json!({
            "name": name, "median_ms": m, "p95_ms": p, "governor_rung": level
        })).collect::<Vec<_>>(),
        "light_volume_rebuild": light_volume.iter().map(|(level, (rebuild, frame))| serde_json::json!({
            "level": level.name(), "rebuild_ms": rebuild, "frame_ms": frame
        })).collect::<Vec<_>>(),
        "diffusion_solve": diffusion_solve.iter().map(|(kind, (solve, frame))| serde_json::json!({
            "level": "High", "kind": kind, "solve_ms": solve, "frame_ms": frame
        })).collect::<Vec<_>>(),
        "layer_noise_bake": bakes.iter().map(|(v, (m, p))| serde_json::json!({
            "noise_size": v, "median_ms": m, "p95_ms": p
        })).collect::<Vec<_>>(),
    });
    let dir = cloudscape_suite::repo_root().join("target/bench");
    std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dir.join("results.json"), serde_json::to_string_pretty(&json).unwrap_or_default())
        .unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(dir.join("results.md"), &md).unwrap_or_else(|e| panic!("{e}"));
    eprintln!("wrote {}", dir.join("results.json").display());
}
