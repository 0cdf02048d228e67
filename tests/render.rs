//! GPU tests on lavapipe: reference renders and the physics of the renderer.
//!
//! Tolerances: on the same lavapipe build the renders are deterministic (no jitter, fixed
//! seeds), so the references match to float rounding. The tolerances (FLIP mean 0.01, relative
//! RMSE 2% without the sun disk and 2% over the cloud pixels) leave room for another LLVM or
//! Mesa version rounding transcendental functions and half-float storage differently, yet catch
//! a real change of the look: raising `light_absorption` by 20% fails them (checked by a test
//! below), and every reference check also verifies that its clouds 10% darker would fail
//! (`check_reference`).

use cloudscape::{DebugView, Error, Light, LinearImage, Preset, Renderer, RendererDescriptor};
use cloudscape_suite::{check_reference, gpu, mean_luminance, render, test_preset, Tolerance};

const TOL: Tolerance = Tolerance { flip_mean: 0.01, rel_rmse: 0.02, cloud_rmse: 0.02 };

/// Cloud pixels: where the density view shows an opacity above `threshold`.
fn cloud_mask(preset: &Preset, threshold: f32) -> Vec<bool> {
    render(preset, DebugView::Density).pixels.iter().map(|p| p[0] > threshold).collect()
}

fn masked_luminance(img: &LinearImage, mask: &[bool]) -> f32 {
    let (mut sum, mut n) = (0.0, 0);
    for (p, &m) in img.pixels.iter().zip(mask) {
        if m {
            sum += 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
            n += 1;
        }
    }
    assert!(n > 20, "only {n} cloud pixels in the mask");
    sum / n as f32
}

fn multi_light_preset() -> Preset {
    let mut p = test_preset();
    p.lights = vec![
        Light::directional([0.8, 0.35, -0.2], [0.35, 0.55, 1.0], 6.0),
        Light::point([-300.0, 1000.0, -600.0], [1.0, 0.45, 0.1], 1.5e6),
        Light::point([500.0, 800.0, -900.0], [0.9, 0.1, 0.6], 1.0e6),
    ];
    p.sky.zenith = [0.02, 0.03, 0.06];
    p.sky.horizon = [0.05, 0.05, 0.08];
    p
}

fn shadow_preset() -> Preset {
    let mut p = test_preset();
    // Looking down at the ground from below the cloud layer, the sun high.
    p.camera.position = [0.0, 450.0, -700.0];
    p.camera.target = [0.0, 0.0, 0.0];
    p.lights = vec![Light::directional([0.2, 1.0, 0.3], [1.0, 0.95, 0.9], 14.0)];
    p
}

#[test]
fn reference_default_scene() {
    let p = test_preset();
    check_reference("default_scene", &p, &render(&p, DebugView::Final), TOL);
}

#[test]
fn reference_density_only() {
    let p = test_preset();
    check_reference("density_only", &p, &render(&p, DebugView::Density), TOL);
}

#[test]
fn reference_multi_light_colored() {
    let p = multi_light_preset();
    check_reference("multi_light_colored", &p, &render(&p, DebugView::Final), TOL);
}

#[test]
fn reference_shadow_on_ground() {
    let p = shadow_preset();
    check_reference("shadow_on_ground", &p, &render(&p, DebugView::Final), TOL);
}

#[test]
fn raising_light_absorption_darkens_the_lit_cloud() {
    let mut p = test_preset();
    let mask = cloud_mask(&p, 0.5);
    p.lighting.light_absorption = 0.01;
    let light = masked_luminance(&render(&p, DebugView::Final), &mask);
    p.lighting.light_absorption = 0.1;
    let dark = masked_luminance(&render(&p, DebugView::Final), &mask);
    assert!(dark < 0.8 * light, "light_absorption 0.1 gives {dark}, 0.01 gives {light}");
}

#[test]
fn forward_scattering_brightens_the_view_toward_the_sun() {
    // Only sunlight: black sky (so no ambient), no sun disk, no ground.
    let mut p = test_preset();
    p.sky.zenith = [0.0; 3];
    p.sky.horizon = [0.0; 3];
    p.sky.below_horizon = [0.0; 3];
    p.sky.sun_disk_degrees = 0.0;
    p.scene.ground = false;
    p.lights = vec![Light::directional([0.0, 0.25, 1.0], [1.0, 1.0, 1.0], 10.0)];
    let view = |p: &mut Preset, toward: bool| {
        let z = if toward { -2600.0 } else { 2600.0 };
        p.camera.position = [0.0, 1000.0, z];
        p.camera.target = [0.0, 1000.0, 0.0];
    };
    let ratio = |p: &mut Preset, g: f32| {
        p.lighting.forward_scattering = g;
        view(p, true);
        let toward = masked_luminance(&render(p, DebugView::Final), &cloud_mask(p, 0.3));
        view(p, false);
        let away = masked_luminance(&render(p, DebugView::Final), &cloud_mask(p, 0.3));
        toward / away
    };
    let isotropic = ratio(&mut p, 0.0);
    let forward = ratio(&mut p, 0.8);
    assert!(forward > 2.0 * isotropic, "toward/away ratio: g=0.8 gives {forward}, g=0 gives {isotropic}");
}

#[test]
fn ground_under_a_cloud_is_darker_than_open_ground() {
    // A weather map puts clouds over x < 0 only; the sun is straight overhead.
    let (w, h) = (64u32, 64u32);
    let mut rgba = Vec::new();
    for _y in 0..h {
        for x in 0..w {
            let covered = x < w / 2;
            rgba.extend([if covered { 255 } else { 0 }, 170, 0, 255]);
        }
    }
    let path = std::env::temp_dir().join(format!("cloudscape-weather-{}.png", std::process::id()));
    cloudscape::write_png(&path, w, h, &rgba).unwrap();
    let mut p = test_preset();
    p.density.weather_map = Some(path.clone());
    p.lights = vec![Light::directional([0.0, 1.0, 0.0], [1.0, 1.0, 1.0], 14.0)];
    // Below the clouds, looking down at the ground along +z: screen right is world -x.
    p.camera.position = [0.0, 400.0, -300.0];
    p.camera.target = [0.0, 0.0, 0.0];
    let img = render(&p, DebugView::Final);
    std::fs::remove_file(&path).ok();
    let (wi, hi) = (img.width, img.height);
    let open = mean_luminance(&img, 0, hi / 2, wi / 2 - 10, hi);
    let under = mean_luminance(&img, wi / 2 + 10, hi / 2, wi, hi);
    assert!(under < 0.6 * open, "ground under the cloud {under}, in the open {open}");
}

fn density_bytes(seed: u32) -> Vec<u8> {
    let mut p = test_preset();
    p.density.seed = seed;
    let gpu = gpu();
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &p, &RendererDescriptor::new(16, 16)).unwrap();
    r.render(&gpu.device, &gpu.queue).unwrap();
    r.read_density(&gpu.device, &gpu.queue).unwrap()
}

#[test]
fn the_same_seed_gives_the_same_volume() {
    let a = density_bytes(1);
    let b = density_bytes(1);
    let c = density_bytes(2);
    assert!(a == b, "two volumes of seed 1 differ");
    assert!(a != c, "seeds 1 and 2 give the same volume");
    // The volume is not empty (else the comparison above means little).
    let halves: &[u16] = bytemuck::cast_slice(&a);
    assert!(halves.chunks(4).filter(|t| cloudscape::f16_to_f32(t[0]) > 0.05).count() > 100);
}

#[test]
fn zero_density_renders_exactly_the_sky_and_ground() {
    let mut p = test_preset();
    p.density.density_max = 0.0;
    let empty = render(&p, DebugView::Final);
    assert!(render(&p, DebugView::Density).pixels.iter().all(|px| px[0] == 0.0));
    // The same scene with the cloud box moved far away: nothing in it can touch the image.
    let mut far = test_preset();
    far.domain.min = [1.0e6, 1.0e6, 1.0e6];
    far.domain.max = [1.001e6, 1.001e6, 1.001e6];
    let no_clouds = render(&far, DebugView::Final);
    assert!(empty.pixels == no_clouds.pixels, "zero density changed the image");
    // And a real cloud does change it.
    assert!(render(&test_preset(), DebugView::Final).pixels != no_clouds.pixels);
}

#[test]
fn bad_input_gives_clear_errors_not_panics() {
    let gpu = gpu();
    let device = &gpu.device;
    let max3d = device.limits().max_texture_dimension_3d;
    let err =
        cloudscape::DensityPass::new(device, &cloudscape::DensityDescriptor { size: [max3d + 1, 8, 8] }).err().unwrap();
    assert!(matches!(err, Error::VolumeTooLarge { .. }), "{err}");
    assert!(err.to_string().contains("max_texture_dimension_3d"));
    let err = cloudscape::DensityPass::new(device, &cloudscape::DensityDescriptor { size: [0, 8, 8] }).err().unwrap();
    assert!(matches!(err, Error::InvalidParameter { .. }), "{err}");

    let p = test_preset();
    let mut r = Renderer::new(device, &gpu.queue, &p, &RendererDescriptor::new(32, 16)).unwrap();
    let err = r.resize(device, 0, 0).unwrap_err();
    assert!(matches!(err, Error::InvalidSize { width: 0, height: 0, .. }), "{err}");
    let err = Renderer::new(device, &gpu.queue, &p, &RendererDescriptor::new(0, 0)).err().unwrap();
    assert!(matches!(err, Error::InvalidSize { .. }), "{err}");

    let mut bad = p.clone();
    bad.lighting.forward_scattering = f32::NAN;
    let err = r.set_preset(device, &gpu.queue, &bad).unwrap_err();
    assert!(err.to_string().contains("lighting.forward_scattering"), "{err}");
    // The renderer still works with its previous preset.
    r.render(device, &gpu.queue).unwrap();

    let mut missing = p.clone();
    missing.density.weather_map = Some("/nonexistent/weather.png".into());
    let err = r.set_preset(device, &gpu.queue, &missing).unwrap_err();
    assert!(err.to_string().contains("/nonexistent/weather.png"), "{err}");

    // Host textures of the wrong size or kind.
    let mut clouds = cloudscape::CloudPass::new(device, &cloudscape::CloudDescriptor::new(32, 16)).unwrap();
    let tex = |w, h, format| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some("test host texture"),
            size: wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::RENDER_ATTACHMENT,
            view_formats: &[],
        })
    };
    let color = tex(32, 16, wgpu::TextureFormat::Rgba16Float);
    let small_depth = tex(16, 16, wgpu::TextureFormat::Depth32Float);
    let density = r.density_pass().view().clone();
    let host = |depth| cloudscape::CloudSurface::Host { color: &color, depth, background_depth: 1.0 };
    let err = clouds.bind(device, &density, host(&small_depth), None, None).unwrap_err();
    assert!(matches!(err, Error::IncompatibleTexture { name: "host depth", .. }), "{err}");
    let err = clouds.bind(device, &density, host(&color), None, None).unwrap_err();
    assert!(err.to_string().contains("not a depth format"), "{err}");
    // Recording before anything is bound is an error too.
    let mut encoder = device.create_command_encoder(&Default::default());
    let err = clouds.record(&mut encoder).unwrap_err();
    assert!(matches!(err, Error::CallOrder { call: "CloudPass::record", .. }), "{err}");

    assert!(gpu.uncaptured.lock().unwrap().is_empty(), "uncaptured wgpu errors: {:?}", gpu.uncaptured.lock().unwrap());
}

#[test]
fn the_reference_tolerance_catches_a_small_change_of_the_look() {
    // A 20% change of one lighting parameter must fail a reference comparison at TOL.
    let base = render(&test_preset(), DebugView::Final);
    let mut p = test_preset();
    p.lighting.light_absorption *= 1.2;
    let changed = render(&p, DebugView::Final);
    let opacity = cloudscape_suite::cloud_opacity(&test_preset());
    let (diff, _) = cloudscape_suite::reference_difference(&changed, &base, &opacity);
    eprintln!("light_absorption x1.2: {diff:?}");
    assert!(diff.exceeds(&TOL), "{diff:?} is within {TOL:?}");
}

#[test]
fn the_display_output_is_the_tonemap_of_the_hdr_output() {
    // The renderer's display image comes from the composite (CloudDescriptor::display_format),
    // not from a TonemapPass: it must be the CPU tonemap of the HDR output (exposure, ACES,
    // sRGB) in both display formats, the one whose sRGB curve the hardware applies and the one
    // whose curve the shader applies. Tolerance: one 8-bit step (rounding of the store); a
    // missing or doubled sRGB curve, or the exposure left out, moves the mid-tones by tens.
    let gpu = gpu();
    let (device, queue) = (&gpu.device, &gpu.queue);
    let mut preset = test_preset();
    preset.output.exposure = 1.7;
    for format in [wgpu::TextureFormat::Rgba8UnormSrgb, wgpu::TextureFormat::Rgba8Unorm] {
        let desc = RendererDescriptor { display_format: format, ..RendererDescriptor::new(64, 36) };
        let mut r = Renderer::new(device, queue, &preset, &desc).unwrap();
        r.render(device, queue).unwrap();
        let hdr = r.read_hdr(device, queue).unwrap();
        let expected = cloudscape::tonemap_image(&hdr.pixels, preset.output.exposure);
        let ldr = r.read_ldr(device, queue).unwrap();
        assert_eq!(ldr.len(), expected.len());
        let worst = ldr.iter().zip(&expected).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
        assert!(worst <= 1, "{format:?}: the display output is up to {worst} steps off the tonemap of the HDR output");

        // The TonemapPass (for hosts that composite the HDR output themselves) maps it the
        // same way into a target of either format.
        let mut tonemap =
            cloudscape::TonemapPass::new(device, &cloudscape::TonemapDescriptor { target_format: format }).unwrap();
        tonemap.bind(device, r.cloud_pass().output_view()).unwrap();
        tonemap.prepare(queue, preset.output.exposure).unwrap();
        let (target, view) = cloudscape_suite::display_target_of(device, 64, 36, format);
        let mut encoder = device.create_command_encoder(&Default::default());
        tonemap.record(&mut encoder, &view);
        queue.submit([encoder.finish()]);
        let mapped = cloudscape::read_texture(device, queue, &target).unwrap();
        let worst = mapped.iter().zip(&expected).map(|(a, b)| a.abs_diff(*b)).max().unwrap();
        assert!(worst <= 1, "{format:?}: the TonemapPass is up to {worst} steps off the tonemap of the HDR output");
    }

    // A pass with a display output records through record_display, one without it cannot.
    let display = Some(wgpu::TextureFormat::Rgba8Unorm);
    let clouds = cloudscape::CloudPass::new(
        device,
        &cloudscape::CloudDescriptor { display_format: display, ..cloudscape::CloudDescriptor::new(32, 16) },
    )
    .unwrap();
    let mut encoder = device.create_command_encoder(&Default::default());
    let err = clouds.record(&mut encoder).unwrap_err();
    assert!(err.to_string().contains("record_display"), "{err}");
    let plain = cloudscape::CloudPass::new(device, &cloudscape::CloudDescriptor::new(32, 16)).unwrap();
    let (_target, view) = cloudscape_suite::display_target(device, 32, 16);
    let err = plain.record_display(&mut encoder, &view, None).unwrap_err();
    assert!(matches!(err, Error::CallOrder { call: "CloudPass::record_display", .. }), "{err}");
    assert!(gpu.uncaptured.lock().unwrap().is_empty(), "uncaptured wgpu errors: {:?}", gpu.uncaptured.lock().unwrap());
}

#[test]
fn the_renderer_records_into_the_hosts_encoder_and_never_waits_for_timings() {
    // The pass shape: prepare, record into the host's encoder, the host submits, read_timings
    // polls. The image is the blocking render()'s, and the timings come back without a wait.
    let preset = test_preset();
    let gpu = gpu();
    let (device, queue) = (&gpu.device, &gpu.queue);
    let desc = RendererDescriptor::new(64, 36);
    let mut blocking = Renderer::new(device, queue, &preset, &desc).unwrap();
    let t = blocking.render(device, queue).unwrap();
    let timestamps = device.features().contains(wgpu::Features::TIMESTAMP_QUERY);
    assert!(!timestamps || (t.clouds_ms.is_some() && t.gbuffer_ms.is_some()), "render() lost its timings: {t:?}");
    let expected = blocking.read_hdr(device, queue).unwrap();

    let mut r = Renderer::new(device, queue, &preset, &desc).unwrap();
    let mut encoder = device.create_command_encoder(&Default::default());
    let err = r.record(device, &mut encoder).unwrap_err();
    assert!(matches!(err, Error::CallOrder { call: "Renderer::record", .. }), "{err}");
    r.prepare(device, queue).unwrap();
    r.record(device, &mut encoder).unwrap();
    queue.submit([encoder.finish()]);
    let mut timings = r.read_timings(device).unwrap();
    for _ in 0..200 {
        if timings.is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
        timings = r.read_timings(device).unwrap();
    }
    let timings = timings.expect("the frame's timings came back");
    if timestamps {
        assert!(timings.clouds_ms.is_some(), "{timings:?}");
    }
    assert!(r.read_timings(device).unwrap().is_none(), "a frame's timings are returned once");
    let image = r.read_hdr(device, queue).unwrap();
    assert_eq!(image.pixels, expected.pixels, "record + submit differs from render()");
}

#[test]
fn a_still_of_a_preset_with_a_temporal_subset_is_the_whole_image() {
    // A preset at Low quality marches 1/16 of the pixels a frame; the still renderer must write
    // the converged image (the image with the subset off), not one frame of it.
    use clap::Parser;
    #[derive(Parser)]
    struct Cli {
        #[command(flatten)]
        still: cloudscape_suite::cli::StillArgs,
    }
    let mut preset = test_preset();
    preset.quality = cloudscape::QualityLevel::Low.params();
    let out = std::env::temp_dir().join(format!("cloudscape-still-subset-{}.exr", std::process::id()));
    let cli = Cli::parse_from(["still", "--width", "96", "--height", "54", "--out", out.to_str().unwrap()]);
    cli.still.render(&preset, "subset").unwrap();
    let still = LinearImage::read_exr(&out).unwrap();
    std::fs::remove_file(&out).ok();
    // The renderer's own still view after `frames` frames (its samples spread over the output
    // pixels and its light volume rebuilt at 128 texels, so no single frame equals it).
    let gpu = gpu();
    let after = |frames: u32| {
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &preset, &RendererDescriptor::new(96, 54)).unwrap();
        for _ in 0..frames {
            r.render(&gpu.device, &gpu.queue).unwrap();
        }
        r.read_hdr(&gpu.device, &gpu.queue).unwrap()
    };
    // The suite's metric and the tolerance of tests/accel.rs's converged reprojection.
    let (d, _) = cloudscape_suite::difference(&still, &after(preset.quality.converged_frames()));
    assert!(d.rel_rmse < 1.0e-3 && d.flip_mean < 1.0e-3, "the still is not the converged image: {d:?}");
    // Nor is one Bayer cycle of it the converged image (a still of one frame would fail both).
    let (d1, _) = cloudscape_suite::difference(&still, &after(16));
    assert!(d1.rel_rmse > 1.0e-2, "one cycle is already the converged image: {d1:?}");
    // `render_converged` gets there marching every pixel a frame: 36 frames instead of 561.
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &preset, &RendererDescriptor::new(96, 54)).unwrap();
    let mut reported = Vec::new();
    r.render_converged(&gpu.device, &gpu.queue, &mut |done, total| reported.push((done, total))).unwrap();
    let frames = preset.quality.converged_frames_every_pixel();
    assert_eq!(frames, 36);
    assert_eq!(reported.last(), Some(&(frames, frames)));
    assert!(reported.windows(2).all(|w| w[0].0 < w[1].0), "{reported:?}");
    let (d2, _) = cloudscape_suite::difference(&still, &r.read_hdr(&gpu.device, &gpu.queue).unwrap());
    assert!(d2.rel_rmse < 1.0e-6, "render_converged is not the still: {d2:?}");
    // And the next `render` starts over with the subset (one frame of it is not the image).
    r.render(&gpu.device, &gpu.queue).unwrap();
    let (d3, _) = cloudscape_suite::difference(&still, &r.read_hdr(&gpu.device, &gpu.queue).unwrap());
    assert!(d3.rel_rmse > 1.0e-2, "the history did not start over: {d3:?}");
}

#[test]
fn a_failed_resize_changes_nothing() {
    // Each step of a resize fails once (as when the device runs out of memory): the renderer
    // keeps its size and renders the same image.
    let gpu = gpu();
    let p = test_preset();
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &p, &RendererDescriptor::new(64, 36)).unwrap();
    r.render(&gpu.device, &gpu.queue).unwrap();
    let before = r.read_hdr(&gpu.device, &gpu.queue).unwrap();
    for step in ["resizing the G-buffer", "resizing the cloud targets", "creating the display target", "binding"] {
        cloudscape::fault::fail_next(step);
        let err = r.resize(&gpu.device, 80, 45).expect_err(step);
        assert!(err.to_string().contains("injected fault"), "{step}: {err}");
        assert_eq!(r.size(), (64, 36), "{step}");
        assert_eq!(r.gbuffer_pass().size(), (64, 36), "{step}: the G-buffer was resized by a failed resize");
        assert_eq!(r.cloud_pass().size(), (64, 36), "{step}: the cloud pass was resized by a failed resize");
        r.render(&gpu.device, &gpu.queue).unwrap();
        assert_eq!(r.read_hdr(&gpu.device, &gpu.queue).unwrap(), before, "{step}: the image changed");
    }
    r.resize(&gpu.device, 80, 45).unwrap();
    assert_eq!(r.gbuffer_pass().size(), (80, 45));
}

#[test]
fn a_bake_in_slabs_with_progress_gives_the_same_volume() {
    // The still renderer's progress bar bakes large volumes slab by slab: the volume must be
    // exactly the one-pass bake, and the progress must count up to the total.
    let gpu = cloudscape_suite::gpu();
    let mut p = cloudscape_suite::test_preset();
    p.quality.volume_size = [40, 24, 50];
    let desc = cloudscape::RendererDescriptor::new(32, 18);
    let mut r = cloudscape::Renderer::new(&gpu.device, &gpu.queue, &p, &desc).unwrap();
    r.regenerate_density(&gpu.device, &gpu.queue).unwrap();
    let whole = cloudscape::read_texture(&gpu.device, &gpu.queue, r.density_pass().texture()).unwrap();
    let mut seen = Vec::new();
    r.regenerate_density_with_progress(&gpu.device, &gpu.queue, &mut |done, total| seen.push((done, total))).unwrap();
    let slabbed = cloudscape::read_texture(&gpu.device, &gpu.queue, r.density_pass().texture()).unwrap();
    assert_eq!(seen, vec![(1, 4), (2, 4), (3, 4), (4, 4)], "50 slices in 16-slice slabs");
    assert!(whole.iter().any(|&b| b != 0), "the volume is empty");
    assert!(whole == slabbed, "the slabs differ from the one-pass bake");
}

#[test]
fn cloud_bases_over_snow_are_brighter_than_over_forest_in_both_domains() {
    // The ground's reflection of the sun and the sky lights the cloud bases from below
    // (`ground_radiance`, `ground_light`): the same clouds seen from below, over a ground of
    // albedo 0.9 and 0.05. Measured: 1.39x brighter in the box, 1.55x in the layers; without
    // the ground light they were equal. The bounds fail a ground term left out or halved
    // (about 1.2x and 1.27x).
    let box_view = {
        let mut p = test_preset();
        p.camera.position = [0.0, 150.0, -900.0];
        p.camera.target = [0.0, 900.0, 0.0];
        p
    };
    let layer_view = {
        let mut p = cloudscape_suite::layer_preset();
        p.camera.position = [0.0, 200.0, 0.0];
        p.camera.target = [0.0, 1400.0, 2000.0];
        p
    };
    for (name, mut p, bound) in [("box", box_view, 1.3), ("layers", layer_view, 1.4)] {
        p.lights = vec![Light::directional([0.3, 0.8, 0.5], [1.0, 0.95, 0.9], 8.0)];
        let mask = cloud_mask(&p, 0.5);
        let mut base = |albedo: f32| {
            p.scene.ground = true;
            p.scene.ground_albedo = [albedo; 3];
            masked_luminance(&render(&p, DebugView::Final), &mask)
        };
        let (snow, forest) = (base(0.9), base(0.05));
        assert!(snow > bound * forest, "{name}: cloud bases over snow {snow}, over forest {forest}");
    }
}

/// The density volume of `p` (at `size` voxels), made whole or slab by slab.
fn volume_of(p: &Preset, size: [u32; 3], in_slabs: bool) -> Vec<f32> {
    let mut p = p.clone();
    p.quality.volume_size = size;
    let gpu = gpu();
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &p, &RendererDescriptor::new(16, 16)).unwrap();
    if in_slabs {
        r.regenerate_density_with_progress(&gpu.device, &gpu.queue, &mut |_, _| {}).unwrap();
    } else {
        r.regenerate_density(&gpu.device, &gpu.queue).unwrap();
    }
    r.read_density_grid(&gpu.device, &gpu.queue).unwrap().data
}

#[test]
fn a_density_of_several_chunks_regenerates_inside_a_timed_frame() {
    // 128 x 64 x 128 voxels: two chunks, each its own compute pass; the frame's timestamps go
    // on the first's start and the last's end (a middle pass given none is a wgpu error).
    let mut p = test_preset();
    p.quality.volume_size = [128, 64, 192];
    let mut seeded = p.clone();
    seeded.density.seed += 1;
    // Made on its own, outside a frame.
    let expected = volume_of(&seeded, p.quality.volume_size, false);
    let gpu = gpu();
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &p, &RendererDescriptor::new(32, 18)).unwrap();
    r.render(&gpu.device, &gpu.queue).unwrap();
    r.set_preset(&gpu.device, &gpu.queue, &seeded).unwrap();
    // The new seed's volume is made inside this frame.
    r.render(&gpu.device, &gpu.queue).unwrap();
    assert!(r.read_density_grid(&gpu.device, &gpu.queue).unwrap().data == expected, "the in-frame volume differs");
    assert!(gpu.uncaptured.lock().unwrap().is_empty());
}

#[test]
fn the_staged_density_is_the_same_in_chunks_and_slabs_and_each_stage_acts() {
    // 128 x 64 x 128 voxels: made whole, the stages run in two chunks of 64 slices; slab by
    // slab (16 slices each), every slab lies in one chunk. A chunk given the wrong slices, or
    // a list read past its count, makes the two differ.
    let size = [128, 64, 128];
    let p = test_preset();
    let whole = volume_of(&p, size, false);
    assert!(whole == volume_of(&p, size, true), "the volume made whole differs from the one made in slabs");
    // Every quarter of the slices holds cloud (both ways of making it would leave the same
    // slices empty if a chunk got another's slices).
    let quarter = whole.len() / 4;
    for (i, q) in whole.chunks(quarter).enumerate() {
        let filled = q.iter().filter(|&&d| d > 0.05).count();
        assert!(filled > 500, "slices {}..{} are nearly empty ({filled} voxels)", i * 32, i * 32 + 32);
    }
    // The detail stage acts: it only subtracts, and somewhere it does.
    let mut no_detail = p.clone();
    no_detail.density.detail_strength = 0.0;
    let plain = volume_of(&no_detail, size, false);
    assert!(whole.iter().zip(&plain).all(|(d, n)| d <= n), "the detail added density");
    assert!(whole.iter().zip(&plain).filter(|(d, n)| d < n).count() > 1000, "the detail changed nothing");
    // The Worley stage acts, and without it (or without the fBm) the other paths still fill
    // the volume.
    for worley_mix in [0.0, 1.0] {
        let mut q = p.clone();
        q.density.worley_mix = worley_mix;
        let v = volume_of(&q, size, false);
        assert!(v.iter().filter(|&&d| d > 0.05).count() > 1000, "worley_mix {worley_mix}: nearly empty");
        assert!(v != whole, "worley_mix {worley_mix} gives the default volume");
    }
}

#[test]
fn a_flat_wide_volume_regenerates() {
    // 2048 x 1 x 300: a chunk of 255 slices holds 522240 columns, the most the column
    // dispatch's 65535 workgroups of 8 can take (256 slices would be one workgroup too many).
    let v = volume_of(&test_preset(), [2048, 1, 300], false);
    assert_eq!(v.len(), 2048 * 300);
    assert!(v.iter().all(|d| d.is_finite()));
}

#[test]
fn each_density_stage_goes_over_fewer_voxels_than_the_one_before() {
    // The compaction acts: the default volume (one chunk) issues the base fBm for the voxels
    // the coverage leaves room for, the Worley blend for fewer, the detail for fewer still, and
    // every voxel with density went through the detail.
    let counts = |p: &Preset| {
        let gpu = gpu();
        let mut r = Renderer::new(&gpu.device, &gpu.queue, p, &RendererDescriptor::new(16, 16)).unwrap();
        r.regenerate_density(&gpu.device, &gpu.queue).unwrap();
        let filled = r.read_density_grid(&gpu.device, &gpu.queue).unwrap().data.iter().filter(|&&d| d > 0.0).count();
        (r.density_pass().read_stage_counts(&gpu.device, &gpu.queue).unwrap(), filled)
    };
    let p = test_preset();
    let voxels = p.quality.volume_size.iter().product::<u32>();
    let ([base, worley, detail], filled) = counts(&p);
    assert!(base < voxels * 3 / 4 && worley < base / 2 && detail < worley, "{base} {worley} {detail} of {voxels}");
    assert!(detail as usize >= filled && filled > 100, "{filled} voxels with density, {detail} through the detail");
    // No coverage: no stage is issued for any voxel.
    let mut clear = p.clone();
    clear.density.coverage = 0.0;
    assert_eq!(counts(&clear).0, [0, 0, 0]);
}
