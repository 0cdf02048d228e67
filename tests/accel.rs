//! The accelerations of issue 5, each against the exact reference mode
//! ([`cloudscape::QualityParams::reference`]) on the test scenes, plus temporal convergence
//! and animation. Correctness only: speed is measured by `cargo bench`, not asserted here.
//!
//! Metric: FLIP mean on the fixed tonemap and relative RMSE of the linear values (see the
//! suite's docs). Each tolerance below says why it is what it is.

use cloudscape::{DebugView, LinearImage, Preset, Renderer, RendererDescriptor};
use cloudscape_suite::{difference, gpu, test_preset, Difference, TEST_HEIGHT, TEST_WIDTH};

/// Renders `frames` frames of `preset` with one renderer (camera and time from `step`) and
/// returns the last image.
fn render_frames(preset: &Preset, frames: usize, mut step: impl FnMut(usize, &mut Preset) -> f64) -> LinearImage {
    let gpu = gpu();
    let mut p = preset.clone();
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &p, &RendererDescriptor::new(TEST_WIDTH, TEST_HEIGHT))
        .unwrap_or_else(|e| panic!("renderer: {e}"));
    for i in 0..frames {
        let t = step(i, &mut p);
        r.set_preset(&gpu.device, &gpu.queue, &p).unwrap_or_else(|e| panic!("{e}"));
        r.set_time(t);
        r.render(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("render: {e}"));
    }
    r.read_hdr(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("readback: {e}"))
}

fn render_once(preset: &Preset) -> LinearImage {
    render_frames(preset, 1, |_, _| 0.0)
}

fn compare(name: &str, test: &LinearImage, reference: &LinearImage, flip_max: f32, rmse_max: f32) -> Difference {
    let (d, _) = difference(test, reference);
    eprintln!(
        "{name}: FLIP mean {:.5} (max {flip_max}), relative RMSE {:.5} (max {rmse_max})",
        d.flip_mean, d.rel_rmse
    );
    if d.flip_mean > flip_max || d.rel_rmse > rmse_max {
        let out = cloudscape_suite::repo_root().join("target/test-output").join(name);
        cloudscape_suite::write_preview(&out.join("actual.png"), test);
        cloudscape_suite::write_preview(&out.join("reference.png"), reference);
        panic!(
            "{name}: FLIP {:.5} > {flip_max} or RMSE {:.5} > {rmse_max}; see {}",
            d.flip_mean,
            d.rel_rmse,
            out.display()
        );
    }
    d
}

/// The default test scene with a wall in front of the clouds, so that upscaling meets a
/// sharp depth edge.
fn scene_with_wall() -> Preset {
    let mut p = test_preset();
    p.scene.primitives = vec![cloudscape::Primitive {
        shape: cloudscape::Shape::Box { half_extents: [250.0, 150.0, 10.0] },
        position: [0.0, 650.0, -1700.0],
        albedo: [0.6, 0.2, 0.2],
    }];
    p
}

#[test]
fn the_light_volume_matches_the_per_sample_light_march() {
    for (name, mut base) in [("light_volume_default", test_preset()), ("light_volume_wall", scene_with_wall())] {
        // The same integral: the light volume's rays reach the domain's boundary with at least
        // 16 samples, so the per-sample march does as well.
        base.quality.light_march_distance = 1.0e5;
        base.quality.light_steps = base.quality.light_steps.max(16);
        let reference = render_once(&base);
        let mut p = base.clone();
        p.quality.light_volume = true;
        // Tolerance: the light volume holds the same optical depth, but at texel centers,
        // interpolated trilinearly; the ground's cloud shadows (looked up where the sun ray
        // enters the domain) and the self-shadowing at sharp density edges come out slightly
        // softer. The view march marches the volume's first two texels toward the sun itself
        // (the sunlit skin), with two samples where the per-sample march has one in its first
        // 44 m. Measured FLIP 0.0193 and 0.0191, RMSE 0.0038 and 0.0038 (the renders are
        // deterministic on this adapter; 64 texels a side instead of 128: FLIP 0.0223, RMSE
        // 0.0075, and it fails): the bounds sit about 15% above, so a change of the light volume's lookup shows.
        let d = compare(name, &render_once(&p), &reference, 0.022, 0.0045);
        // It acts: a light volume that was not used would give the reference exactly.
        assert!(d.flip_mean > 1.0e-3, "{name}: the light volume changed nothing (FLIP {})", d.flip_mean);
    }
}

#[test]
fn every_acceleration_together_with_point_lights_stays_close() {
    // A directional light in the light volume plus two point lights that are still marched:
    // the pipeline variant with both paths.
    let mut base = test_preset();
    base.lights = vec![
        cloudscape::Light::directional([0.8, 0.35, -0.2], [0.35, 0.55, 1.0], 6.0),
        cloudscape::Light::point([-300.0, 1000.0, -600.0], [1.0, 0.45, 0.1], 1.5e6),
        cloudscape::Light::point([500.0, 800.0, -900.0], [0.9, 0.1, 0.6], 1.0e6),
    ];
    let reference = render_once(&base);
    let mut p = base.clone();
    p.quality.light_volume = true;
    p.quality.empty_space_skipping = true;
    p.quality.resolution_scale = 0.5;
    // Tolerance: measured 0.013; the half resolution's own bound is 0.06, but this scene has
    // softer clouds; 0.04 still fails if the point lights lost their march (they carry most of
    // the color here).
    compare("all_accelerations_point_lights", &render_once(&p), &reference, 0.04, 0.06);
}

#[test]
fn empty_space_skipping_is_lossless_and_takes_fewer_samples() {
    let base = test_preset();
    let reference = render_once(&base);
    let mut p = base.clone();
    p.quality.empty_space_skipping = true;
    // Tolerance: the samples taken are the same as without skipping, so only float rounding
    // of the sample positions may differ.
    compare("skipping", &render_once(&p), &reference, 0.002, 0.002);

    let mut steps = base.clone();
    steps.quality.transmittance_cutoff = 0.0;
    let all = cloudscape_suite::render(&steps, DebugView::Steps);
    steps.quality.empty_space_skipping = true;
    let skipped = cloudscape_suite::render(&steps, DebugView::Steps);
    // The Steps view's alpha is the samples taken as a fraction of primary_steps.
    let mean_steps = |img: &LinearImage| img.pixels.iter().map(|p| p[3] as f64).sum::<f64>() / img.pixels.len() as f64;
    let (a, b) = (mean_steps(&all), mean_steps(&skipped));
    eprintln!("mean samples per pixel (fraction of primary_steps): {a:.4} without skipping, {b:.4} with");
    assert!(b < a * 0.8, "skipping should take fewer samples: {b} vs {a}");
}

#[test]
fn early_termination_stays_close_to_the_full_march() {
    let mut base = test_preset();
    base.quality.transmittance_cutoff = 0.0;
    let reference = render_once(&base);
    let mut p = base.clone();
    p.quality.transmittance_cutoff = 0.01;
    // Tolerance: stopping at T < 1% drops at most 1% of the surface and sky behind a cloud
    // (and the light scattered beyond), so the relative error stays around 1%.
    compare("early_termination", &render_once(&p), &reference, 0.01, 0.02);
}

#[test]
fn half_resolution_with_depth_aware_upscale_stays_close_and_keeps_solid_edges() {
    let base = scene_with_wall();
    let reference = render_once(&base);
    let mut p = base.clone();
    p.quality.resolution_scale = 0.5;
    let half = render_once(&p);
    // Tolerance: a quarter of the rays, so cloud detail finer than two pixels blurs (FLIP
    // sees the blur at cloud edges); solids keep full resolution. Measured FLIP 0.0277, RMSE
    // 0.0435; the bounds sit about 25% above.
    let d = compare("half_resolution", &half, &reference, 0.035, 0.055);
    // It acts: the clouds were marched at a quarter of the pixels, so they differ somewhat.
    assert!(d.flip_mean > 1.0e-3, "half resolution changed nothing (FLIP {})", d.flip_mean);
    // The wall's pixels are composited exactly: no cloud leaks over its edges.
    let (x0, y0) = cloudscape_suite::project(&p, half.width, half.height, [240.0, 790.0, -1710.0]);
    let (x1, y1) = cloudscape_suite::project(&p, half.width, half.height, [-240.0, 510.0, -1710.0]);
    let mut worst = 0.0f32;
    for y in y0.min(y1)..=y0.max(y1) {
        for x in x0.min(x1)..=x0.max(x1) {
            let i = (y * half.width + x) as usize;
            for c in 0..3 {
                let (a, b) = (half.pixels[i][c], reference.pixels[i][c]);
                worst = worst.max((a - b).abs() / (b.abs() + 1.0e-3));
            }
        }
    }
    eprintln!("worst relative error on the wall: {worst:.4}");
    assert!(worst < 0.02, "cloud bled over the wall: relative error {worst}");
}

#[test]
fn temporal_reprojection_with_a_still_camera_converges_to_the_still_image() {
    for subset in [2u32, 4] {
        let mut still = test_preset();
        still.quality.resolution_scale = 0.5;
        still.quality.jitter = 1.0;
        let expected = render_once(&still);
        let mut p = still.clone();
        p.quality.temporal_subset = subset;
        let frames = (subset * subset) as usize;
        // After one Bayer cycle every pixel has been marched once.
        let converged = render_frames(&p, 2 * frames, |_, _| 0.0);
        // Tolerance: once converged, each pixel is the very sample the still mode takes.
        compare(&format!("temporal_{subset}_converged"), &converged, &expected, 0.001, 0.001);
        // One frame in, most pixels are reprojected guesses: clearly not converged yet.
        let early = render_frames(&p, 1, |_, _| 0.0);
        let (d, _) = difference(&early, &expected);
        eprintln!("temporal {subset}: first frame FLIP {:.4}", d.flip_mean);
        // It acts: a subset that marched every pixel would be converged on the first frame.
        assert!(d.flip_mean > 0.01, "temporal {subset}: the first frame is already converged (FLIP {})", d.flip_mean);
    }
}

#[test]
fn a_still_view_accumulates_toward_the_integral_along_its_rays() {
    // Few, jittered steps: each placement of the samples is off the integral along the ray by
    // its own error; the accumulation averages `still_samples` placements.
    let mut p = test_preset();
    p.quality.resolution_scale = 0.5;
    p.quality.primary_steps = 12;
    p.quality.jitter = 1.0;
    p.quality.temporal_subset = 2;
    // The truth is the output resolution's converged still view: the accumulation also moves
    // the rays over their cloud pixel and averages them per output pixel (super-resolution),
    // so it tends to each output pixel's average over its area.
    let mut truth = p.clone();
    truth.quality.primary_steps = 384;
    truth.quality.jitter = 0.0;
    truth.quality.resolution_scale = 1.0;
    let truth = render_frames(&truth, truth.quality.converged_frames() as usize, |_, _| 0.0);
    let n2 = 4;
    // After two Bayer cycles: one sample per pixel, the still image without temporal reuse.
    let one = render_frames(&p, 2 * n2, |_, _| 0.0);
    let converged = render_frames(&p, p.quality.converged_frames() as usize, |_, _| 0.0);
    // Compared at the cloud pixel's scale (2 x 2 output pixels), where every sample of a cloud
    // pixel counts wherever in it it fell: the resolution's part is the next test's.
    let at_cloud_scale = |img: &LinearImage| cloudscape_suite::validation::downsample(img, 2);
    let truth = at_cloud_scale(&truth);
    let (d1, _) = difference(&at_cloud_scale(&one), &truth);
    let (dn, _) = difference(&at_cloud_scale(&converged), &truth);
    let samples = p.quality.still_samples();
    eprintln!(
        "accumulation: relative RMSE to 384 steps, 1 sample {:.4}, {samples} samples {:.4}",
        d1.rel_rmse, dn.rel_rmse
    );
    // It acts, and toward the integral: measured 0.0842 -> 0.0333 (16 samples); half fails a
    // shift that repeats the same placement (no gain) or an average that drifts.
    assert!(
        dn.rel_rmse < 0.5 * d1.rel_rmse,
        "accumulation: {samples} samples {} vs 1 sample {}",
        dn.rel_rmse,
        d1.rel_rmse
    );
}

#[test]
fn a_still_view_below_the_output_size_converges_to_the_output_resolution() {
    // Half resolution, a quarter of the pixels per frame, in front of a wall: once the view
    // stands still, each sample moves inside its cloud pixel and is averaged into the output
    // pixel it falls in, so the image tends to the full-resolution one, thin cloud edges and
    // the wall's outline included.
    let base = scene_with_wall();
    let mut full = base.clone();
    full.quality.temporal_subset = 2;
    // (Four times its converged frames: 32 samples a pixel, so that the truth's own noise
    // stays below what the half-resolution view converges to.)
    let truth = render_frames(&full, 4 * full.quality.converged_frames() as usize, |_, _| 0.0);
    let mut p = base.clone();
    p.quality.resolution_scale = 0.5;
    p.quality.temporal_subset = 2;
    let frames = p.quality.converged_frames() as usize;
    // After two Bayer cycles: the half-resolution image, upsampled.
    let upsampled = render_frames(&p, 8, |_, _| 0.0);
    let converged = render_frames(&p, frames, |_, _| 0.0);
    let longer = render_frames(&p, 4 * frames, |_, _| 0.0);
    let (du, _) = difference(&upsampled, &truth);
    let (dc, _) = difference(&converged, &truth);
    let (dl, _) = difference(&longer, &truth);
    eprintln!(
        "super-resolution: relative RMSE to full resolution, upsampled {:.4}, {frames} frames {:.4}, {} frames {:.4}",
        du.rel_rmse,
        dc.rel_rmse,
        4 * frames,
        dl.rel_rmse
    );
    // It acts, and toward the full-resolution image: measured 0.0298 upsampled, 0.0048 after
    // the converged frames (32 samples a cloud pixel), 0.0019 after four times as many (with
    // 16 samples and a truth of 8: 0.0311, 0.0106, 0.0041; the upsampling alone would not
    // move once the history is exact; with the rays kept at the cloud pixels' centers it
    // ends worse than the upsampling, 0.046).
    assert!(dc.rel_rmse < 0.6 * du.rel_rmse, "super-resolution: {} vs upsampled {}", dc.rel_rmse, du.rel_rmse);
    assert!(
        dl.rel_rmse <= dc.rel_rmse * 1.05,
        "rendering on drifts away: {} after {} vs {}",
        dl.rel_rmse,
        4 * frames,
        dc.rel_rmse
    );
}

#[test]
fn a_still_view_rebuilds_a_coarse_light_volume_at_full_size() {
    // Under temporal reuse a 32-texel light volume (quick to rebuild while things change) is
    // rebuilt at 128 texels once the view stands still, so the converged view matches the one
    // with 128 texels from the start.
    let mut base = test_preset();
    base.quality.light_volume = true;
    base.quality.temporal_subset = 2;
    let mut coarse = base.clone();
    coarse.quality.light_volume_texels = 32;
    let mut fine = base.clone();
    fine.quality.light_volume_texels = 128;
    let frames = coarse.quality.converged_frames() as usize;
    let truth = render_frames(&fine, frames, |_, _| 0.0);
    // One Bayer cycle: the coarse volume still in use.
    let before = render_frames(&coarse, 4, |_, _| 0.0);
    let after = render_frames(&coarse, frames, |_, _| 0.0);
    let (db, _) = difference(&before, &truth);
    let (da, _) = difference(&after, &truth);
    eprintln!(
        "still light volume: relative RMSE to 128 texels, 32 texels {:.4}, rebuilt {:.4}",
        db.rel_rmse, da.rel_rmse
    );
    // Measured 0.0191 -> 0.0021; without the rebuild it stays at the first figure.
    assert!(da.rel_rmse < 0.25 * db.rel_rmse, "the light volume was not rebuilt: {} vs {}", da.rel_rmse, db.rel_rmse);
}

/// An orbit step of the test camera: `deg` degrees about the domain's center per frame.
fn orbit(p: &mut Preset, i: usize, deg: f32) {
    let c = glam::Vec3::new(0.0, 650.0, 0.0);
    let start = glam::Vec3::from(test_preset().camera.position) - c;
    let rot = glam::Quat::from_rotation_y((i as f32 * deg).to_radians());
    p.camera.position = (c + rot * start).into();
    p.camera.target = c.into();
}

#[test]
fn temporal_reprojection_follows_a_moving_camera() {
    let mut base = test_preset();
    base.quality.jitter = 1.0;
    let frames = 24;
    let mut p = base.clone();
    p.quality.resolution_scale = 0.5;
    p.quality.temporal_subset = 2;
    let moving = render_frames(&p, frames, |i, p| {
        orbit(p, i, 0.5);
        0.0
    });
    let mut at_end = base.clone();
    orbit(&mut at_end, frames - 1, 0.5);
    let reference = render_once(&at_end);
    let mut half = at_end.clone();
    half.quality.resolution_scale = 0.5;
    let (d_half, _) = difference(&render_once(&half), &reference);
    eprintln!("half resolution alone at the last camera: FLIP {:.5} RMSE {:.5}", d_half.flip_mean, d_half.rel_rmse);
    // Tolerance: the interactive target of issue 5 is FLIP <= 0.05 against the reference;
    // reprojected pixels (up to four frames old, resampled and clamped to their fresh
    // neighbours) may at most double the error of the half resolution itself (measured:
    // 0.045 vs 0.025 at 0.5 degrees of orbit a frame). RMSE measured 0.18 (the sun disk's few
    // pixels dominate it): bounded at 0.22.
    let d = compare("temporal_moving_camera", &moving, &reference, 0.05, 0.22);
    assert!(d.flip_mean < 2.0 * d_half.flip_mean + 0.005, "reprojection adds too much: {d:?} vs {d_half:?}");
}

#[test]
fn wind_moves_the_clouds_and_slab_regeneration_keeps_up() {
    let mut base = test_preset();
    base.animation.wind = [40.0, 0.0, 0.0];
    base.animation.evolution = 0.002;
    let at_0 = render_frames(&base, 1, |_, _| 0.0);
    let at_20 = render_frames(&base, 1, |_, _| 20.0);
    let (d, _) = difference(&at_20, &at_0);
    assert!(d.rel_rmse > 0.02, "20 s of 40 m/s wind should move the clouds: RMSE {}", d.rel_rmse);

    // Spread over 4 frames: the volume shown lags by up to 4 frames, with the wind drift
    // applied in the march meanwhile.
    let mut slabs = base.clone();
    slabs.animation.regeneration_frames = 4;
    let dt = 0.25;
    // At frame 10 (t = 2.5 s) the volume shown was generated for t = 1.25 s.
    let lagged = render_frames(&slabs, 11, |i, _| i as f64 * dt);
    let exact = render_frames(&base, 1, |_, _| 10.0 * dt);
    let uncompensated = render_frames(&base, 1, |_, _| 5.0 * dt);
    let (d_lag, _) = difference(&lagged, &exact);
    let (d_none, _) = difference(&uncompensated, &exact);
    eprintln!(
        "slab regeneration vs exact: FLIP {:.4} RMSE {:.4}; the 1.25 s old volume undrifted: FLIP {:.4} RMSE {:.4}",
        d_lag.flip_mean, d_lag.rel_rmse, d_none.flip_mean, d_none.rel_rmse
    );
    // The drift puts the old volume where the wind has taken the clouds: much closer than
    // the old volume left in place.
    assert!(d_lag.rel_rmse < 0.6 * d_none.rel_rmse, "drift compensation did not help");
    // Tolerance: what remains is the lag itself, which no correct implementation removes: the
    // resampling of a volume shifted by a fraction of a voxel (62 m voxels at this test's 48^3),
    // the evolution of the fine octaves over 1.25 s, and clamped edge voxels on the domain's
    // upwind side. Measured FLIP 0.060, RMSE 0.109 (lavapipe); the bounds leave 8% for
    // rounding, below the undrifted volume's 0.096 and 0.327.
    compare("slab_regeneration", &lagged, &exact, 0.065, 0.118);
}

#[test]
fn a_paused_animation_generates_its_volume_once() {
    // Wind, with the time standing still: the volume shown is that time's, so streaming it
    // again over `regeneration_frames` would only restart a still view's accumulation at every
    // swap (the editor's screenshot of a paused animation never converged).
    let mut p = test_preset();
    p.animation.wind = [40.0, 0.0, 0.0];
    p.animation.regeneration_frames = 4;
    let gpu = gpu();
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &p, &RendererDescriptor::new(TEST_WIDTH, TEST_HEIGHT)).unwrap();
    let frame = |r: &mut Renderer, t: f64| {
        r.set_time(t);
        r.render(&gpu.device, &gpu.queue).unwrap()
    };
    if frame(&mut r, 5.0).gbuffer_ms.is_none() {
        eprintln!("skipped: the adapter has no timestamps to tell density work by");
        return;
    }
    let paused: Vec<bool> = (0..10).map(|_| frame(&mut r, 5.0).density_ms.is_some()).collect();
    assert!(paused.iter().all(|d| !d), "density work while paused: {paused:?}");
    // Once the time moves on, the volume streams again, a slab a frame.
    let playing: Vec<bool> = (1..=8).map(|k| frame(&mut r, 5.0 + 0.1 * k as f64).density_ms.is_some()).collect();
    assert!(playing.iter().all(|d| *d), "no density work while playing: {playing:?}");
}

#[test]
fn temporal_reuse_survives_moving_clouds_without_smearing() {
    let mut base = test_preset();
    base.animation.wind = [60.0, 0.0, 20.0];
    base.quality.jitter = 1.0;
    let dt = 0.5;
    let frames = 16;
    let mut p = base.clone();
    p.quality.temporal_subset = 2;
    let reused = render_frames(&p, frames, |i, _| i as f64 * dt);
    let exact = render_frames(&base, 1, |_, _| (frames - 1) as f64 * dt);
    // Tolerance: reprojected pixels follow the cloud motion and are clamped to fresh
    // neighbours; what remains is the 2x2 reconstruction at cloud edges.
    compare("temporal_moving_clouds", &reused, &exact, 0.04, 0.08);
}

#[test]
fn quality_levels_are_valid_and_ordered() {
    let mut last = 0.0;
    for level in cloudscape::QualityLevel::ALL {
        let q = level.params();
        q.validate().unwrap_or_else(|e| panic!("{}: {e}", level.name()));
        let v = q.volume_size.iter().map(|&s| s as f64).product::<f64>();
        let cost = q.primary_steps as f64 * (q.resolution_scale as f64).powi(2) / (q.temporal_subset as f64).powi(2)
            * v.cbrt();
        assert!(cost > last, "{} is not more expensive than the level below", level.name());
        last = cost;
    }
    let mut bad = test_preset();
    bad.quality.temporal_subset = 3;
    let err = bad.validate().unwrap_err().to_string();
    assert!(err.contains("temporal_subset"), "{err}");
    bad.quality.temporal_subset = 1;
    bad.quality.resolution_scale = f32::NAN;
    assert!(bad.validate().unwrap_err().to_string().contains("resolution_scale"));
    bad.quality.resolution_scale = 1.0;
    bad.animation.regeneration_frames = 0;
    assert!(bad.validate().unwrap_err().to_string().contains("regeneration_frames"));
}

#[test]
fn temporal_reuse_keeps_a_still_view_when_only_the_time_advances() {
    // The layers without wind: advancing the time changes nothing in the image, but it makes
    // every frame a new scene, so the history is reprojected and clamped rather than taken as
    // exact. The clamp's box (four marched neighbours, 4 pixels apart) used to erode every finer
    // detail and leave the marched pixels as a dot pattern; the history must stay the image.
    let mut p = cloudscape_suite::layer_preset();
    for l in &mut p.layer.layers {
        l.wind = [0.0; 3];
    }
    p.animation.wind = [0.0; 3];
    p.quality.resolution_scale = 0.5;
    p.quality.temporal_subset = 4;
    p.quality.jitter = 0.0;
    p.camera.position = [0.0, 3300.0, 0.0];
    p.camera.target = [0.0, 3200.0, -1000.0];
    let advancing = render_frames(&p, 40, |i, _| i as f64 / 30.0);
    let still = render_frames(&p, 40, |_, _| 0.0);
    let (d, _) = difference(&advancing, &still);
    eprintln!(
        "time advancing vs time still, 40 frames at 1/16 of the pixels: FLIP {:.5} RMSE {:.5}",
        d.flip_mean, d.rel_rmse
    );
    // Measured FLIP 0.024, RMSE 0.017 (lavapipe), the rest along the horizon band; with the
    // clamp applied in full (before the fix) FLIP 0.066, RMSE 0.078.
    assert!(d.flip_mean < 0.035 && d.rel_rmse < 0.03, "the history drifts from the still image: {d:?}");
}

#[test]
fn a_still_view_without_a_subset_averages_its_pixels_area() {
    // Without a temporal subset (High, Ultra), a converged still (`render_converged`) marches
    // each pixel `samples_per_pixel` more times from antithetic pairs of points of it, so it
    // tends to each pixel's average over its area (Mitsuba's box filter). The truth: 4 x 4
    // rays through fixed points of each pixel, one frame at 4 times the size.
    let gpu = gpu();
    // No jitter: the samples differ only in where they cross the pixel. No ground and no sun
    // disk: the composite shades surfaces and the sky at the output pixels' centres (their
    // edges alias alike in both, and the disk's pixel outweighs the clouds).
    let mut p = test_preset();
    p.scene.ground = false;
    p.sky.sun_disk_intensity = 0.0;
    let converged = |p: &Preset, scale: u32| {
        let desc = RendererDescriptor::new(TEST_WIDTH * scale, TEST_HEIGHT * scale);
        let mut r = Renderer::new(&gpu.device, &gpu.queue, p, &desc).unwrap_or_else(|e| panic!("renderer: {e}"));
        r.render_converged(&gpu.device, &gpu.queue, &mut |_, _| ()).unwrap_or_else(|e| panic!("render: {e}"));
        let img = r.read_hdr(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("readback: {e}"));
        cloudscape_suite::validation::downsample(&img, scale)
    };
    let mut one = p.clone();
    one.quality.samples_per_pixel = 1;
    let truth = converged(&one, 4);
    let centres = converged(&one, 1);
    let averaged = converged(&p, 1);
    let e = |img: &LinearImage| cloudscape_suite::validation::relative_error(img, &truth);
    let (e1, e8) = (e(&centres), e(&averaged));
    eprintln!("pixel average: relative L1 to 4 x 4 rays, 1 sample {e1:.4}, 1 + 8 samples {e8:.4}");
    // Tolerance: measured 0.0118 -> 0.0017. The plain R2 sequence's first points (averaging
    // 0.07 pixels off the centre: a shifted image) measured 0.0092 and fail (checked), as
    // does a still of one sample.
    assert!(e8 < 0.3 * e1, "the still's samples do not average the pixels: {e1:.4} -> {e8:.4}");
}
