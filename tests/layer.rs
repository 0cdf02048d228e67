//! The sky-wide cloud layers (issue 12) on lavapipe: tiling noise, clouds to the horizon and
//! far away, the camera below, inside and above the layers, wind, coverage, bad input.

use cloudscape::{DebugView, LinearImage, Preset, Renderer, RendererDescriptor};
use cloudscape_suite::{gpu, layer_preset, TEST_HEIGHT, TEST_WIDTH};

/// Renders `preset` at time `t` (seconds); returns the image and the renderer's bake count.
fn render_at(preset: &Preset, debug: DebugView, t: f64, frames: u32) -> (LinearImage, u64) {
    let gpu = gpu();
    let desc = RendererDescriptor::new(TEST_WIDTH, TEST_HEIGHT);
    let mut r = Renderer::new(&gpu.device, &gpu.queue, preset, &desc).unwrap_or_else(|e| panic!("renderer: {e}"));
    r.set_debug_view(debug);
    for i in 0..frames {
        r.set_time(t + i as f64 * 0.1);
        let timings = r.render(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("render: {e}"));
        assert!(timings.density_ms.is_none(), "frame {i}: a density volume was generated for the layers");
    }
    let img = r.read_hdr(&gpu.device, &gpu.queue).unwrap();
    let bakes = r.density_pass().noise().map_or(0, |n| n.bake_count());
    (img, bakes)
}

fn opacity(p: &Preset) -> LinearImage {
    render_at(p, DebugView::Density, 0.0, 1).0
}

/// Mean of channel 0 over rows [r0, r1).
fn rows_mean(img: &LinearImage, r0: u32, r1: u32) -> f32 {
    let mut sum = 0.0;
    for y in r0..r1 {
        for x in 0..img.width {
            sum += img.pixels[(y * img.width + x) as usize][0];
        }
    }
    sum / ((r1 - r0) * img.width) as f32
}

fn mean_abs_diff(a: &LinearImage, b: &LinearImage) -> f32 {
    let n = a.pixels.len() * 3;
    a.pixels.iter().zip(&b.pixels).map(|(x, y)| (0..3).map(|c| (x[c] - y[c]).abs()).sum::<f32>()).sum::<f32>()
        / n as f32
}

/// A camera at `pos` looking horizontally along +z, tilted by `pitch` (target height offset per
/// 10 km).
fn looking(mut p: Preset, pos: [f32; 3], rise: f32) -> Preset {
    p.camera.position = pos;
    p.camera.target = [pos[0], pos[1] + rise, pos[2] + 10_000.0];
    p
}

#[test]
fn the_baked_noise_tiles_seamlessly() {
    // Opposite faces of every texture continue each other: the step from the last texel to the
    // first (through the wrap) is as small as a step between neighbours, and much smaller than
    // between far-apart texels (which a texture that does not tile would show at the wrap).
    let gpu = gpu();
    let mut density = cloudscape::DensityPass::new(&gpu.device, &Default::default()).unwrap();
    density.enable_noise(&gpu.device, 64).unwrap();
    density.prepare_noise(&gpu.queue, 7, 5);
    let mut encoder = gpu.device.create_command_encoder(&Default::default());
    assert!(density.record_noise(&mut encoder));
    gpu.queue.submit([encoder.finish()]);
    let noise = density.noise().unwrap();
    for (name, texture, texel) in [
        ("shape", noise.shape(), 4usize),
        ("detail", noise.detail(), 4),
        ("curl", noise.curl(), 8),
        ("weather", noise.weather(), 4),
    ] {
        let bytes = cloudscape::read_texture(&gpu.device, &gpu.queue, texture).unwrap();
        let s = texture.size();
        let (w, h, d) = (s.width as usize, s.height as usize, s.depth_or_array_layers as usize);
        let value = |x: usize, y: usize, z: usize, c: usize| -> f32 {
            let i = ((z * h + y) * w + x) * texel;
            if texel == 8 {
                cloudscape::f16_to_f32(u16::from_le_bytes([bytes[i + 2 * c], bytes[i + 2 * c + 1]]))
            } else {
                bytes[i + c] as f32 / 255.0
            }
        };
        let channels = if name == "curl" { 2 } else { 3 };
        for axis in 0..if d > 1 { 3 } else { 2 } {
            let n = [w, h, d][axis];
            // Mean difference between slices a and b along `axis`.
            let slice_diff = |a: usize, b: usize| {
                let mut sum = 0.0;
                let mut count = 0.0;
                for i in 0..[w, h, d][(axis + 1) % 3] {
                    for j in 0..[w, h, d][(axis + 2) % 3] {
                        let mut pa = [0; 3];
                        let mut pb = [0; 3];
                        pa[axis] = a;
                        pb[axis] = b;
                        pa[(axis + 1) % 3] = i;
                        pb[(axis + 1) % 3] = i;
                        pa[(axis + 2) % 3] = j;
                        pb[(axis + 2) % 3] = j;
                        for c in 0..channels {
                            sum += (value(pa[0], pa[1], pa[2], c) - value(pb[0], pb[1], pb[2], c)).abs();
                            count += 1.0;
                        }
                    }
                }
                sum / count
            };
            let neighbours = (0..n - 1).map(|k| slice_diff(k, k + 1)).sum::<f32>() / (n - 1) as f32;
            let wrap = slice_diff(n - 1, 0);
            let far = slice_diff(0, n / 2);
            assert!(
                wrap < 2.0 * neighbours && wrap < 0.5 * far,
                "{name}, axis {axis}: the wrap step {wrap} vs neighbours {neighbours}, far apart {far}"
            );
        }
    }
}

#[test]
fn clouds_reach_the_horizon_and_go_on_far_away() {
    // On the ground, looking at the horizon: the band just above it is cloudy (the box domain
    // of old ended 1.5 km away and left it empty).
    let base = looking(layer_preset(), [0.0, 2.0, 0.0], 300.0);
    let here = opacity(&base);
    let horizon_row = TEST_HEIGHT / 2 - TEST_HEIGHT * 3 / 100; // 300 m rise in 10 km: 1.7 degrees up
    let band = rows_mean(&here, horizon_row - 8, horizon_row);
    assert!(band > 0.3, "cloud opacity just above the horizon: {band}");
    // Below the horizon: the ground.
    assert!(rows_mean(&here, TEST_HEIGHT - 10, TEST_HEIGHT) < 0.05);
    // 50 km sideways: still clouds, in another pattern.
    let far = opacity(&looking(layer_preset(), [50_000.0, 2.0, 0.0], 300.0));
    let band_far = rows_mean(&far, horizon_row - 8, horizon_row);
    assert!(band_far > 0.3, "cloud opacity just above the horizon 50 km away: {band_far}");
    let moved = mean_abs_diff(&here, &far);
    assert!(moved > 0.03, "the clouds 50 km away look the same (mean difference {moved})");
}

#[test]
fn below_inside_and_above_the_layer() {
    let p = layer_preset();
    let cumulus = &p.layer.layers[0];
    // Below, looking up at 45 degrees: some clouds, some sky.
    let below = opacity(&looking(p.clone(), [0.0, 100.0, 0.0], 10_000.0));
    let b = rows_mean(&below, 0, TEST_HEIGHT);
    assert!(b > 0.1 && b < 0.9, "from below: mean opacity {b}");
    // Inside the cumulus layer at its densest height, looking level: clouds above and below
    // eye level.
    let mid = cumulus.bottom + 0.3 * (cumulus.top - cumulus.bottom);
    let inside = opacity(&looking(p.clone(), [0.0, mid, 0.0], 0.0));
    let h2 = TEST_HEIGHT / 2;
    let (up, down) = (rows_mean(&inside, h2 - 12, h2 - 2), rows_mean(&inside, h2 + 2, h2 + 12));
    assert!(up > 0.3 && down > 0.3, "inside: opacity just above eye level {up}, just below {down}");
    // Above the cumulus (and under the cirrus), looking down at 30 degrees: the tops are lit and
    // the ground shows through the gaps.
    let above_pos = [0.0, cumulus.top + 1500.0, 0.0];
    let above = looking(p.clone(), above_pos, -5_800.0);
    let a_opacity = opacity(&above);
    let a_final = render_at(&above, DebugView::Final, 0.0, 1).0;
    let below_final = render_at(&looking(p.clone(), [0.0, 100.0, 0.0], 10_000.0), DebugView::Final, 0.0, 1).0;
    let lum = |img: &LinearImage, i: usize| {
        let p = img.pixels[i];
        0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
    };
    let cloud_lum = |img: &LinearImage, op: &LinearImage| {
        let (mut sum, mut n) = (0.0, 0.0);
        for i in 0..(img.width * img.height) as usize {
            if op.pixels[i][0] > 0.95 {
                sum += lum(img, i);
                n += 1.0;
            }
        }
        assert!(n > 20.0, "too few opaque cloud pixels ({n})");
        sum / n
    };
    let tops = cloud_lum(&a_final, &a_opacity);
    let bases = cloud_lum(&below_final, &below);
    assert!(tops > 1.5 * bases, "cloud tops from above ({tops}) are not brighter than the bases from below ({bases})");
    let gaps = a_opacity.pixels.iter().filter(|p| p[0] < 0.1).count() as f32 / (TEST_WIDTH * TEST_HEIGHT) as f32;
    assert!(gaps > 0.05, "the ground does not show through the gaps from above ({gaps} of the pixels)");
}

#[test]
fn time_moves_the_clouds_without_regenerating_anything() {
    let p = looking(layer_preset(), [0.0, 100.0, 0.0], 10_000.0);
    let (at_0, bakes) = render_at(&p, DebugView::Density, 0.0, 1);
    assert_eq!(bakes, 1);
    // Six frames at advancing times: the noise is baked once, no volume is generated (checked
    // per frame in render_at), the clouds moved.
    let (at_60, bakes) = render_at(&p, DebugView::Density, 60.0, 6);
    assert_eq!(bakes, 1, "the noise was baked again while animating");
    let moved = mean_abs_diff(&at_0, &at_60);
    assert!(moved > 0.02, "a minute of wind did not move the clouds (mean difference {moved})");
    // Without wind, time changes nothing.
    let mut still = p.clone();
    for l in &mut still.layer.layers {
        l.wind = [0.0; 3];
    }
    let a = render_at(&still, DebugView::Density, 0.0, 1).0;
    let b = render_at(&still, DebugView::Density, 60.0, 1).0;
    assert!(mean_abs_diff(&a, &b) < 1.0e-6);
}

#[test]
fn coverage_zero_is_the_clear_sky() {
    let p = looking(layer_preset(), [0.0, 100.0, 0.0], 3_000.0);
    let mut zero = p.clone();
    zero.layer.coverage = 0.0;
    let mut clear = p.clone();
    clear.layer.layers.clear();
    let a = render_at(&zero, DebugView::Final, 0.0, 1).0;
    let b = render_at(&clear, DebugView::Final, 0.0, 1).0;
    let cloudy = render_at(&p, DebugView::Final, 0.0, 1).0;
    let d = mean_abs_diff(&a, &b);
    assert!(d < 1.0e-5, "coverage 0 differs from a sky without layers by {d}");
    assert!(mean_abs_diff(&cloudy, &b) > 0.01, "the test scene has no clouds to clear");
}

#[test]
fn a_bad_weather_map_is_an_error_naming_the_file() {
    let dir = std::env::temp_dir().join("cloudscape-layer-tests");
    std::fs::create_dir_all(&dir).unwrap();
    let not_square = dir.join("weather_20x10.png");
    image::RgbaImage::new(20, 10).save(&not_square).unwrap();
    let grey16 = dir.join("weather_grey16.png");
    image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::new(32, 32).save(&grey16).unwrap();
    let missing = dir.join("missing.png");
    let gpu = gpu();
    for path in [&not_square, &grey16, &missing] {
        let mut p = layer_preset();
        p.layer.weather_map = Some(path.clone());
        let desc = RendererDescriptor::new(TEST_WIDTH, TEST_HEIGHT);
        match Renderer::new(&gpu.device, &gpu.queue, &p, &desc) {
            Ok(_) => panic!("{} was accepted", path.display()),
            Err(e) => assert!(e.to_string().contains(&path.display().to_string()), "{e}"),
        }
    }
    // A good one is used: a white map (coverage 1) over the default is cloudier.
    let good = dir.join("weather_white.png");
    image::RgbaImage::from_pixel(64, 64, image::Rgba([255, 0, 255, 255])).save(&good).unwrap();
    drop(gpu);
    let base = looking(layer_preset(), [0.0, 100.0, 0.0], 3_000.0);
    let mut white = base.clone();
    white.layer.weather_map = Some(good);
    let (a, b) = (opacity(&base), opacity(&white));
    assert!(rows_mean(&b, 0, TEST_HEIGHT / 2) > rows_mean(&a, 0, TEST_HEIGHT / 2) + 0.05);
}

#[test]
fn the_accelerations_act_in_the_layers() {
    // Skipping (coarse then fine) takes fewer samples and gives nearly the same image.
    // At the default 64 steps through the cumulus (a stride of 4; the thin cirrus, 19 steps,
    // is not skipped through).
    let mut base = looking(layer_preset(), [0.0, 100.0, 0.0], 3_000.0);
    base.quality.primary_steps = 64;
    let mut plain = base.clone();
    plain.quality.empty_space_skipping = false;
    let mut skipping = base.clone();
    skipping.quality.empty_space_skipping = true;
    let steps = |p: &Preset| {
        let img = render_at(p, DebugView::Steps, 0.0, 1).0;
        img.pixels.iter().map(|p| p[3]).sum::<f32>() / img.pixels.len() as f32
    };
    let (s_plain, s_skip) = (steps(&plain), steps(&skipping));
    assert!(s_skip < 0.8 * s_plain, "skipping took {s_skip} of the step budget, the plain march {s_plain}");
    let a = render_at(&plain, DebugView::Final, 0.0, 1).0;
    let b = render_at(&skipping, DebugView::Final, 0.0, 1).0;
    let flip = cloudscape_suite::difference(&b, &a).0.flip_mean;
    if std::env::var_os("LAYER_DEBUG").is_some() {
        cloudscape_suite::write_preview(std::path::Path::new("/tmp/l/skip_off.png"), &a);
        cloudscape_suite::write_preview(std::path::Path::new("/tmp/l/skip_on.png"), &b);
    }
    assert!(flip < 0.02, "skipping changed the image: FLIP {flip}");

    // Temporal reprojection with the camera still converges to the full march after 2 n^2
    // frames (the time still too), and a reduced resolution stays close.
    let mut temporal = plain.clone();
    temporal.quality.temporal_subset = 4;
    let gpu = gpu();
    let desc = RendererDescriptor::new(TEST_WIDTH, TEST_HEIGHT);
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &temporal, &desc).unwrap();
    r.set_time(0.0);
    for _ in 0..32 {
        r.render(&gpu.device, &gpu.queue).unwrap();
    }
    let converged = r.read_hdr(&gpu.device, &gpu.queue).unwrap();
    drop(gpu);
    let d = mean_abs_diff(&converged, &a);
    assert!(d < 1.0e-3, "1/16 of the pixels per frame, 32 still frames: mean difference {d}");
    let mut half = plain.clone();
    half.quality.resolution_scale = 0.5;
    let h = render_at(&half, DebugView::Final, 0.0, 1).0;
    let flip = cloudscape_suite::difference(&h, &a).0.flip_mean;
    assert!(flip > 1.0e-4 && flip < 0.08, "half resolution: FLIP {flip} against full");
}

#[test]
fn every_layer_parameter_changes_the_image() {
    // A slider that does nothing is a defect: each numeric field of the layers' group and of a
    // layer, moved within its range, changes the render (at a time when the wind has moved the
    // noise, so the drifts show; toward the horizon, so the distances show).
    use cloudscape::param::{Field, Params, Visitor};
    struct Paths(Vec<(String, f64, f64, f64)>);
    impl Visitor for Paths {
        fn f32(&mut self, f: Field, v: &mut f32) {
            self.0.push((f.path.to_string(), *v as f64, f.param.spec.min, f.param.spec.max));
        }
        fn u32(&mut self, f: Field, v: &mut u32) {
            self.0.push((f.path.to_string(), *v as f64, f.param.spec.min, f.param.spec.max));
        }
        fn vec3(&mut self, f: Field, v: &mut [f32; 3]) {
            self.0.push((f.path.to_string(), v[0] as f64, f.param.spec.min, f.param.spec.max));
        }
    }
    struct Set<'a>(&'a str, f64);
    impl Visitor for Set<'_> {
        fn f32(&mut self, f: Field, v: &mut f32) {
            if f.path == self.0 {
                *v = self.1 as f32;
            }
        }
        fn u32(&mut self, f: Field, v: &mut u32) {
            if f.path == self.0 {
                *v = self.1.round() as u32;
            }
        }
        fn vec3(&mut self, f: Field, v: &mut [f32; 3]) {
            if f.path == self.0 {
                // The vertical component of a wind moves the noise too; change all three.
                *v = [self.1 as f32, 0.5 * self.1 as f32, -(self.1 as f32)];
            }
        }
    }
    let mut base = looking(layer_preset(), [0.0, 300.0, 0.0], 1_500.0);
    base.camera.fov_y_degrees = 75.0;
    let t = 600.0;
    let mut paths = Paths(Vec::new());
    base.layer.clone().visit("layer", &mut paths);
    base.layer.layers[0].clone().visit("layer.layers[0]", &mut paths);
    let reference = render_at(&base, DebugView::Final, t, 1).0;
    let mut inert = Vec::new();
    for (path, value, min, max) in paths.0 {
        // A new value inside the range: halfway toward the far end of the range, capped so that
        // wide ranges stay in a plausible neighbourhood of the default.
        let new = match path.as_str() {
            "layer.layers[0].bottom" => 1000.0,
            "layer.layers[0].top" => 3000.0,
            "layer.coverage" => 0.6,
            "layer.layers[0].wind" => 20.0,
            _ => {
                let up = (value * 2.0).min(max).max(value + 0.25 * (max - min).min(1.0));
                let down = (value * 0.5).max(min);
                if up <= max && up != value {
                    up
                } else {
                    down
                }
            }
        };
        let mut p = base.clone();
        let mut set = Set(&path, new);
        let mut layer = p.layer.clone();
        layer.visit("layer", &mut set);
        layer.layers[0].visit("layer.layers[0]", &mut set);
        p.layer = layer;
        p.validate().unwrap_or_else(|e| panic!("{path} = {new}: {e}"));
        let img = render_at(&p, DebugView::Final, t, 1).0;
        let d = mean_abs_diff(&img, &reference);
        if d < 1.0e-4 {
            inert.push(format!("{path}: {value} -> {new} (mean difference {d})"));
        }
    }
    assert!(inert.is_empty(), "parameters that do not change the image: {inert:#?}");
}

#[test]
fn the_slice_view_shows_the_layer() {
    // A horizontal slice through the cumulus at its densest height: clouds and gaps.
    let img = render_at(&layer_preset(), DebugView::DensitySlice(0.2), 0.0, 1).0;
    let values: Vec<f32> = img.pixels.iter().map(|p| p[0]).collect();
    let empty = values.iter().filter(|v| **v <= 1.0e-4).count() as f32 / values.len() as f32;
    let max = values.iter().cloned().fold(0.0f32, f32::max);
    assert!(empty > 0.1 && empty < 0.95 && max > 0.1, "slice: {empty} of it empty, max {max}");
}

#[test]
fn the_background_split_by_the_horizon_is_the_one_draw_image() {
    // Over the layers the composite draws the background in bands of rows: the sky's, the
    // ground's (each compiled without the other's path) and the full shader where the horizon
    // crosses a band. The image must be the one background draw's: for the default camera and
    // one on the ground (sky bands above the scene's ground plane; a sky 1% off in its bands
    // fails by 0.011), and one 6 km up and pitched down, whose lower rows see the planet's
    // ground beyond the plane (the ground's haze left out of its bands fails by 0.9).
    let cameras = [
        layer_preset(),
        looking(layer_preset(), [0.0, 2.0, 0.0], 300.0),
        looking(layer_preset(), [0.0, 6000.0, 0.0], -6000.0),
    ];
    for (i, preset) in cameras.iter().enumerate() {
        let split = render_at(preset, DebugView::Final, 0.0, 1).0;
        cloudscape::fault::whole_background(true);
        let whole = render_at(preset, DebugView::Final, 0.0, 1).0;
        cloudscape::fault::whole_background(false);
        // (Equal to the bit today; the bound leaves the f16 output's rounding.)
        let mut worst = 0.0f32;
        for (a, b) in split.pixels.iter().zip(&whole.pixels) {
            for c in 0..3 {
                worst = worst.max((a[c] - b[c]).abs() / b[c].abs().max(1.0e-3));
            }
        }
        assert!(worst <= 2.0e-3, "camera {i}: the split background differs from the one draw by {worst}");
    }
}
