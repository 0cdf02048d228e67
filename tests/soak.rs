//! A soak (ignored by `cargo test`; run it with `scripts/soak`): `CLOUDSCAPE_SOAK_FRAMES`
//! (10,000 by default) frames of the renderer at 64x36 with the layers animated, the camera
//! flying, the preset changing every 100 frames (layers, box, physical sky) and the size every
//! 500. The resident memory, sampled every 100 frames after 1,000 frames of warm-up, stays
//! within 5% of its level after warm-up, with no upward trend (the last quarter's mean within
//! 5% of the first quarter's).
//!
//! Bisection aids (environment): `SOAK_TRACE=1` prints the memory every 100 frames;
//! `SOAK_PRESET=KEY` starts from a built-in preset; `SOAK_NO_PRESET=1` and `SOAK_NO_RESIZE=1`
//! hold the preset and the size; `SOAK_NO_TIMESTAMPS=1` uses a device without timestamp
//! queries; `SOAK_PART=empty|prepare|gbuffer|clouds|march|composite|nosubmit|tonemap|record`
//! runs one part of the frame instead of `Renderer::render`.
//!
//! What it found (2026-12-15, lavapipe, Mesa 22.3.6): about 2 MB and 5 ms a frame, in the
//! cloud pass. Lavapipe inlines uniforms: a shader whose branches or loop bounds read a uniform
//! buffer is cloned, specialized to the buffer's values and compiled again at each draw after
//! its bind group is set, and the clones live as long as the pipeline (found with heaptrack and
//! an allocation-site count: `ralloc` under `nir_shader_clone`; Mesa 22.3's
//! `update_inline_shader_state`). The cloud, density and noise passes now read every parameter
//! that a branch or a loop bound depends on alone from a read-only storage buffer on lavapipe
//! (`u_cf` in shaders/cloud.wgsl, `gpu::split_params_source`), which is never inlined;
//! [`a_short_soak_does_not_grow`] and [`no_pipeline_variant_recompiles_per_frame`] in the suite
//! fail without that.

use cloudscape::{Preset, Renderer, RendererDescriptor};

fn resident_bytes() -> u64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    statm.split_whitespace().nth(1).and_then(|p| p.parse::<u64>().ok()).unwrap_or(0) * 4096
}

#[test]
#[ignore = "long: run scripts/soak"]
fn the_renderer_does_not_grow() {
    let frames: usize = std::env::var("CLOUDSCAPE_SOAK_FRAMES").ok().and_then(|s| s.parse().ok()).unwrap_or(10_000);
    soak(frames, 1000, 100);
}

/// The soak's first 900 frames, in the suite (every preset and a resize before the
/// samples): the leak it found grew 2 MB a frame, 600 MB over the 300 sampled frames, far past
/// the 5% bound.
#[test]
fn a_short_soak_does_not_grow() {
    soak(900, 600, 25);
}

/// The pipeline variants that the soak's presets do not reach (the debug views and the density
/// slice in both domains, a point light), and two that it does (the box and the layers): 40
/// frames of each at 64x36 with the camera moving, after 10 frames of warm-up, grow the
/// resident memory by less than 16 MB. A branch or loop bound that reads a uniform buffer alone
/// is inlined on lavapipe and recompiled at every draw (see the module's docs, and `u_cf` in
/// shaders/cloud.wgsl): checked by breaking the code once, fs_march's debug-view branch read
/// from `u` grew the memory by 57 to 91 MB over each variant's 40 frames.
#[test]
fn no_pipeline_variant_recompiles_per_frame() {
    let gpu = cloudscape_suite::gpu();
    let small = |key: &str| {
        let mut p = cloudscape::builtin_preset(key).unwrap();
        p.quality.noise_size = 32;
        p.quality.volume_size = [32, 24, 32];
        p.quality.primary_steps = 24;
        p.quality.light_steps = 3;
        p.quality.shadow_map_resolution = 256;
        p
    };
    let point = |mut p: Preset| {
        p.lights.push(cloudscape::Light {
            kind: cloudscape::LightKind::Point { position: [0.0, 1500.0, 0.0] },
            color: [1.0, 0.8, 0.6],
            intensity: 1.0e6,
        });
        p
    };
    use cloudscape::DebugView as V;
    let mut variants = Vec::new();
    for key in ["default", "report-below"] {
        for view in [V::Final, V::Density, V::Transmittance, V::Steps, V::DensitySlice(0.4)] {
            variants.push((format!("{key}, {view:?}"), small(key), view));
        }
        variants.push((format!("{key}, a point light"), point(small(key)), V::Final));
    }
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &variants[0].1, &RendererDescriptor::new(64, 36)).unwrap();
    let mut grown = Vec::new();
    for (name, preset, view) in &variants {
        r.set_preset(&gpu.device, &gpu.queue, preset).unwrap();
        r.set_debug_view(*view);
        let mut before = 0;
        for i in 0..50 {
            let mut camera = preset.camera.clone();
            camera.position[0] += i as f32 * 5.0;
            camera.target[0] += i as f32 * 5.0;
            r.set_camera(&camera).unwrap();
            r.set_time(i as f64 / 30.0);
            r.render(&gpu.device, &gpu.queue).unwrap();
            if i == 9 {
                before = resident_bytes();
            }
        }
        let growth = resident_bytes() as f64 / 1.0e6 - before as f64 / 1.0e6;
        eprintln!("{name}: {growth:+.1} MB over 40 frames");
        if growth >= 16.0 {
            grown.push(format!("{name}: {growth:+.1} MB"));
        }
    }
    assert!(grown.is_empty(), "memory grew while rendering (a shader recompiled per draw?): {grown:?}");
    assert!(gpu.uncaptured.lock().unwrap().is_empty());
}

/// `frames` frames; the resident memory sampled every `every` frames after `warmup`.
fn soak(frames: usize, warmup: usize, every: usize) {
    let small = |mut p: Preset| {
        p.quality.noise_size = 32;
        p.quality.volume_size = [32, 24, 32];
        p.quality.primary_steps = 24;
        p.quality.light_steps = 3;
        p.quality.shadow_map_resolution = 256;
        p
    };
    let presets: Vec<Preset> = ["default", "overcast", "stormy", "above", "physical", "report-below"]
        .iter()
        .map(|k| small(cloudscape::builtin_preset(k).unwrap()))
        .collect();
    let gpu = cloudscape_suite::gpu();
    let notime;
    let gpu: &cloudscape::HeadlessGpu = if std::env::var_os("SOAK_NO_TIMESTAMPS").is_some() {
        let (device, queue) =
            pollster::block_on(gpu.adapter.request_device(&wgpu::DeviceDescriptor {
                required_limits: gpu.adapter.limits(),
                ..Default::default()
            }))
            .unwrap();
        notime =
            cloudscape::HeadlessGpu { adapter: gpu.adapter.clone(), device, queue, uncaptured: Default::default() };
        &notime
    } else {
        &gpu
    };
    let sizes = [(64, 36), (80, 45)];
    let first = std::env::var("SOAK_PRESET")
        .ok()
        .and_then(|k| cloudscape::builtin_preset(&k))
        .map(small)
        .unwrap_or_else(|| presets[0].clone());
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &first, &RendererDescriptor::new(64, 36)).unwrap();
    let mut tonemap = cloudscape::TonemapPass::new(
        &gpu.device,
        &cloudscape::TonemapDescriptor { target_format: wgpu::TextureFormat::Rgba8Unorm },
    )
    .unwrap();
    tonemap.bind(&gpu.device, r.cloud_pass().output_view()).unwrap();
    let (_ldr, ldr_view) = cloudscape_suite::display_target(&gpu.device, 64, 36);
    let mut samples = Vec::new();
    let start = std::time::Instant::now();
    for i in 0..frames {
        if i % 100 == 0 && std::env::var_os("SOAK_NO_PRESET").is_none() {
            let mut p = presets[(i / 100) % presets.len()].clone();
            p.camera.position[2] += i as f32 * 10.0;
            p.camera.target[2] += i as f32 * 10.0;
            r.set_preset(&gpu.device, &gpu.queue, &p).unwrap();
        }
        if i % 500 == 0 && i > 0 && std::env::var_os("SOAK_NO_RESIZE").is_none() {
            let (w, h) = sizes[(i / 500) % 2];
            r.resize(&gpu.device, w, h).unwrap();
        }
        r.set_time(i as f64 / 30.0);
        match std::env::var("SOAK_PART").as_deref() {
            Ok("empty") => {
                let e = gpu.device.create_command_encoder(&Default::default());
                gpu.queue.submit([e.finish()]);
                gpu.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            }
            Ok("prepare") => {
                r.prepare(&gpu.device, &gpu.queue).unwrap();
                let e = gpu.device.create_command_encoder(&Default::default());
                gpu.queue.submit([e.finish()]);
                gpu.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            }
            Ok("nosubmit") => {
                r.prepare(&gpu.device, &gpu.queue).unwrap();
                let mut e = gpu.device.create_command_encoder(&Default::default());
                r.cloud_pass().record_stage(&mut e, cloudscape::CloudStage::March).unwrap();
                drop(e.finish());
                let e = gpu.device.create_command_encoder(&Default::default());
                gpu.queue.submit([e.finish()]);
                gpu.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            }
            Ok("tonemap") => {
                tonemap.prepare(&gpu.queue, 1.0).unwrap();
                let mut e = gpu.device.create_command_encoder(&Default::default());
                tonemap.record(&mut e, &ldr_view);
                gpu.queue.submit([e.finish()]);
                gpu.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            }
            Ok("march") | Ok("composite") => {
                r.prepare(&gpu.device, &gpu.queue).unwrap();
                let mut e = gpu.device.create_command_encoder(&Default::default());
                let stage = if std::env::var("SOAK_PART").as_deref() == Ok("march") {
                    cloudscape::CloudStage::March
                } else {
                    cloudscape::CloudStage::Composite
                };
                r.cloud_pass().record_stage(&mut e, stage).unwrap();
                gpu.queue.submit([e.finish()]);
                gpu.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            }
            Ok("gbuffer") | Ok("clouds") => {
                r.prepare(&gpu.device, &gpu.queue).unwrap();
                let mut e = gpu.device.create_command_encoder(&Default::default());
                if std::env::var("SOAK_PART").as_deref() == Ok("gbuffer") {
                    r.gbuffer_pass().record(&mut e);
                } else {
                    r.cloud_pass().record(&mut e).unwrap();
                }
                gpu.queue.submit([e.finish()]);
                gpu.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
            }
            Ok("record") => {
                r.prepare(&gpu.device, &gpu.queue).unwrap();
                let mut e = gpu.device.create_command_encoder(&Default::default());
                r.record(&gpu.device, &mut e).unwrap();
                gpu.queue.submit([e.finish()]);
                gpu.device.poll(wgpu::PollType::wait_indefinitely()).unwrap();
                r.read_timings(&gpu.device).unwrap();
            }
            _ => {
                r.render(&gpu.device, &gpu.queue).unwrap();
            }
        }
        if std::env::var_os("SOAK_TRACE").is_some() && i % 100 == 0 {
            eprintln!("frame {i}: {:.1} MB", resident_bytes() as f64 / 1e6);
        }
        if i >= warmup && i % every == 0 {
            samples.push(resident_bytes());
        }
    }
    assert!(!samples.is_empty(), "run more than {warmup} frames (warm-up)");
    let mb = |b: u64| b as f64 / 1.0e6;
    let (first, last, max) = (samples[0], *samples.last().unwrap(), *samples.iter().max().unwrap());
    let q = samples.len() / 4;
    let mean = |s: &[u64]| s.iter().sum::<u64>() as f64 / s.len().max(1) as f64;
    let (early, late) = (mean(&samples[..q.max(1)]), mean(&samples[samples.len() - q.max(1)..]));
    eprintln!(
        "soak: {frames} frames in {:.0} s; resident memory after warm-up {:.1} MB, at the end {:.1} MB, max {:.1} MB; \
         first-quarter mean {:.1} MB, last-quarter mean {:.1} MB",
        start.elapsed().as_secs_f64(),
        mb(first),
        mb(last),
        mb(max),
        early / 1.0e6,
        late / 1.0e6
    );
    assert!(max as f64 <= first as f64 * 1.05, "memory grew past 5%: {:.1} -> max {:.1} MB", mb(first), mb(max));
    assert!(late <= early * 1.05, "memory trends up: {:.1} -> {:.1} MB", early / 1.0e6, late / 1.0e6);
}
