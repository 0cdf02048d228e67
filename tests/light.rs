//! The physically based light model on lavapipe: multiple scattering, albedo, the dual-lobe
//! phase, Beer-Powder, the physical sky (sunset colors, aerial perspective), the constant
//! environment, and density grids from `.npy` files (their axis order and bad files).

use cloudscape::{
    DebugView, DensityGrid, Light, LightingMode, LinearImage, MultipleScattering, Preset, Renderer, RendererDescriptor,
    SkyModel,
};
use cloudscape_suite::{gpu, project, render, test_preset};

/// The test scene in the physical mode, lit by the sun alone (black constant environment).
fn physical_preset() -> Preset {
    let mut p = test_preset();
    p.lighting.mode = LightingMode::Physical;
    p.lighting.extinction = 0.04;
    p.lighting.albedo = 0.99;
    p.sky.model = SkyModel::Constant;
    p.sky.constant_radiance = [0.0; 3];
    p.scene.ground = false;
    p
}

/// Mean luminance of the pixels where the density view shows an opacity above 0.5.
fn cloud_luminance(p: &Preset, img: &LinearImage) -> f32 {
    let mask = render(p, DebugView::Density);
    let (mut sum, mut n) = (0.0, 0);
    for (c, m) in img.pixels.iter().zip(&mask.pixels) {
        if m[0] > 0.5 {
            sum += 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
            n += 1;
        }
    }
    assert!(n > 20, "only {n} cloud pixels");
    sum / n as f32
}

/// Mean rgb of the cloud pixels.
fn cloud_color(p: &Preset, img: &LinearImage) -> [f32; 3] {
    let mask = render(p, DebugView::Density);
    let mut sum = [0.0f32; 3];
    let mut n = 0;
    for (c, m) in img.pixels.iter().zip(&mask.pixels) {
        if m[0] > 0.5 {
            for k in 0..3 {
                sum[k] += c[k];
            }
            n += 1;
        }
    }
    assert!(n > 20, "only {n} cloud pixels");
    sum.map(|s| s / n as f32)
}

fn from_below(p: &mut Preset) {
    p.camera.position = [-300.0, 60.0, -1800.0];
    p.camera.target = [0.0, 1100.0, 0.0];
    p.camera.fov_y_degrees = 70.0;
    p.lights = vec![Light::directional([-0.3, 0.8, 0.4], [1.0; 3], 10.0)];
}

/// Mean luminance of the cloud bases seen from below with single scattering, and with `ms`.
fn bases_single_and_with(ms: MultipleScattering) -> (f32, f32) {
    let mut p = physical_preset();
    from_below(&mut p);
    p.lighting.multiple_scattering = MultipleScattering::off();
    let single = cloud_luminance(&p, &render(&p, DebugView::Final));
    p.lighting.multiple_scattering = ms;
    (single, cloud_luminance(&p, &render(&p, DebugView::Final)))
}

#[test]
fn multiple_scattering_brightens_the_cloud_bases_seen_from_below() {
    let (single, multi) = bases_single_and_with(MultipleScattering::on());
    assert!(multi > 1.5 * single, "bases: single scattering {single}, with multiple scattering {multi}");
}

#[test]
fn diffusion_brightens_the_cloud_bases_seen_from_below() {
    let (single, multi) = bases_single_and_with(MultipleScattering::diffusion());
    assert!(multi > 1.5 * single, "bases: single scattering {single}, with diffusion {multi}");
}

/// Mean absolute difference over the mean, of two images of one size.
fn relative_difference(a: &LinearImage, b: &LinearImage) -> f32 {
    let (mut diff, mut sum) = (0.0f64, 0.0f64);
    for (x, y) in a.pixels.iter().zip(&b.pixels) {
        for c in 0..3 {
            diff += (x[c] - y[c]).abs() as f64;
            sum += y[c].abs() as f64;
        }
    }
    (diff / sum.max(1e-30)) as f32
}

/// The physical test scene with the diffusion model, and its size (160x90).
fn diffusion_preset() -> (Preset, RendererDescriptor) {
    let mut p = physical_preset();
    p.lighting.multiple_scattering = MultipleScattering::diffusion();
    (p, RendererDescriptor::new(160, 90))
}

/// One frame of `r`, read back.
fn frame(gpu: &cloudscape::HeadlessGpu, r: &mut Renderer) -> LinearImage {
    r.render(&gpu.device, &gpu.queue).unwrap();
    r.read_hdr(&gpu.device, &gpu.queue).unwrap()
}

/// The diffusion solve runs once per change, and again when what it depends on changes: a
/// renderer that changes the sun, then the albedo, draws what a new renderer draws (a stale
/// solve would keep the old fluence).
#[test]
fn the_diffusion_solve_follows_the_sun_and_the_albedo() {
    let gpu = gpu();
    let (p, desc) = diffusion_preset();
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &p, &desc).unwrap();
    let frame = |r: &mut Renderer| frame(&gpu, r);
    let first = frame(&mut r);
    let mut changes = Vec::new();
    let mut q = p.clone();
    q.lights = vec![Light::directional([-0.8, 0.4, 0.2], [1.0; 3], 10.0)];
    changes.push(("the sun", q.clone()));
    q.lighting.albedo = 0.9;
    changes.push(("the albedo", q));
    let mut previous = first;
    for (what, q) in changes {
        r.set_preset(&gpu.device, &gpu.queue, &q).unwrap();
        let changed = frame(&mut r);
        let fresh = frame(&mut Renderer::new(&gpu.device, &gpu.queue, &q, &desc).unwrap());
        let d = relative_difference(&changed, &fresh);
        assert!(d < 0.01, "after changing {what}: {d} from a new renderer's image");
        let moved = relative_difference(&previous, &fresh);
        assert!(moved > 0.05, "changing {what} changed the image by only {moved}");
        previous = changed;
    }
}

/// While the sun turns a few degrees a frame, the solve starts from the last one (a fifth of
/// the cascade's cost, `diffusion::WARM_SWEEPS`) and stays near a full solve; the frame after
/// it stops, the full solve runs again and the image is a new renderer's (a solve that never
/// settled stays about 4% off and fails).
#[test]
fn a_turning_sun_warm_starts_the_diffusion_solve_and_settles() {
    let gpu = gpu();
    let (p, desc) = diffusion_preset();
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &p, &desc).unwrap();
    let frame = |r: &mut Renderer| frame(&gpu, r);
    frame(&mut r);
    let start = frame(&mut r);
    let mut q = p.clone();
    for step in 1..=5 {
        let a = (40.0f32 + 3.0 * step as f32).to_radians();
        q.lights = vec![Light::directional([a.cos(), 0.6, a.sin()], [1.0; 3], 10.0)];
        r.set_preset(&gpu.device, &gpu.queue, &q).unwrap();
        frame(&mut r);
    }
    let turned = r.read_hdr(&gpu.device, &gpu.queue).unwrap();
    let fresh = frame(&mut Renderer::new(&gpu.device, &gpu.queue, &q, &desc).unwrap());
    let warm = relative_difference(&turned, &fresh);
    // Measured 0.045 (the warm sweeps do not end where the cascade does; diffusion.rs).
    assert!(warm < 0.08, "the warm-started solve is {warm} from a full one");
    let moved = relative_difference(&start, &fresh);
    assert!(moved > 3.0 * warm, "turning the sun 15 degrees moved the image by only {moved}");
    let settled = frame(&mut r);
    let d = relative_difference(&settled, &fresh);
    assert!(d < 0.01, "the frame after the sun stopped is {d} from a new renderer's image");
}

#[test]
fn a_lower_albedo_absorbs_light_and_the_artistic_mode_ignores_it() {
    let mut p = physical_preset();
    let bright = cloud_luminance(&p, &render(&p, DebugView::Final));
    p.lighting.albedo = 0.5;
    let dark = cloud_luminance(&p, &render(&p, DebugView::Final));
    assert!(dark < 0.6 * bright, "albedo 0.5 gives {dark}, 0.99 gives {bright}");
    // The artistic mode scatters everything: albedo does not apply.
    p.lighting.mode = LightingMode::Artistic;
    let a = render(&p, DebugView::Final);
    p.lighting.albedo = 0.99;
    let b = render(&p, DebugView::Final);
    assert_eq!(a.pixels, b.pixels);
}

#[test]
fn a_back_scattering_lobe_brightens_the_view_away_from_the_sun() {
    let mut p = physical_preset();
    // The sun behind the camera.
    p.lights = vec![Light::directional([0.0, 0.3, -1.0], [1.0; 3], 10.0)];
    p.lighting.forward_scattering = 0.8;
    p.lighting.lobe_blend = 0.0;
    let forward_only = cloud_luminance(&p, &render(&p, DebugView::Final));
    p.lighting.back_scattering = -0.5;
    p.lighting.lobe_blend = 0.3;
    let dual = cloud_luminance(&p, &render(&p, DebugView::Final));
    assert!(dual > 1.5 * forward_only, "away from the sun: single lobe {forward_only}, dual lobe {dual}");
}

#[test]
fn beer_powder_darkens_the_thin_lit_parts_in_the_artistic_mode_only() {
    let mut p = test_preset();
    p.sky.model = SkyModel::Constant;
    p.scene.ground = false;
    let plain = render(&p, DebugView::Final);
    p.lighting.powder = 1.0;
    let powder = render(&p, DebugView::Final);
    // Thin, sunlit parts (optical depth toward the sun below ln(2)/2) lose light.
    let darker = plain.pixels.iter().zip(&powder.pixels).filter(|(a, b)| b[1] < 0.9 * a[1] && a[1] > 0.05).count();
    assert!(darker > 50, "only {darker} pixels darkened by the powder term");
    // The physical mode has no powder term.
    p.lighting.mode = LightingMode::Physical;
    let on = render(&p, DebugView::Final);
    p.lighting.powder = 0.0;
    let off = render(&p, DebugView::Final);
    assert_eq!(on.pixels, off.pixels);
}

fn sunset_preset(elevation_degrees: f32) -> Preset {
    let mut p = test_preset();
    p.lighting = cloudscape::LightingParams { ambient_strength: 1.0, ..cloudscape::LightingParams::physical() };
    p.sky.model = SkyModel::Atmosphere;
    let e = elevation_degrees.to_radians();
    p.lights = vec![Light::directional([0.8 * e.cos(), e.sin(), 0.6 * e.cos()], [1.0; 3], 16.0)];
    p
}

#[test]
fn a_low_sun_turns_the_clouds_orange() {
    let noon = sunset_preset(50.0);
    let c = cloud_color(&noon, &render(&noon, DebugView::Final));
    assert!(c[0] < 1.3 * c[2], "midday clouds are not white-ish: {c:?}");
    let sunset = sunset_preset(3.0);
    let c = cloud_color(&sunset, &render(&sunset, DebugView::Final));
    assert!(c[0] > 1.3 * c[1] && c[1] > 1.1 * c[2], "sunset clouds are not orange: {c:?}");
}

#[test]
fn aerial_perspective_hazes_the_distant_ground() {
    let mut p = sunset_preset(40.0);
    // Looking at the horizon over the ground, below the clouds.
    p.camera.position = [0.0, 300.0, -2000.0];
    p.camera.target = [0.0, 0.0, 6000.0];
    p.domain.min[1] = 3000.0;
    p.domain.max[1] = 3500.0;
    let far = [0.0, 0.0, 6000.0];
    let hazy = render(&p, DebugView::Final);
    p.sky.atmosphere.aerial_perspective = 0.0;
    let clear = render(&p, DebugView::Final);
    let (x, y) = project(&p, hazy.width, hazy.height, far);
    let blue = |img: &LinearImage| {
        let px = img.pixels[(y * img.width + x) as usize];
        px[2] / px[0].max(1e-6)
    };
    assert!(blue(&hazy) > 1.08 * blue(&clear), "distant ground blue/red: hazy {}, clear {}", blue(&hazy), blue(&clear));
}

#[test]
fn a_constant_environment_is_the_background_and_lights_the_cloud() {
    let mut p = physical_preset();
    p.lights.clear();
    let black = render(&p, DebugView::Final);
    assert!(black.pixels.iter().all(|px| px[0] == 0.0 && px[1] == 0.0 && px[2] == 0.0), "not black");
    p.sky.constant_radiance = [0.5, 0.25, 0.125];
    p.lighting.ambient_strength = 1.0;
    let lit = render(&p, DebugView::Final);
    // The corner is background: exactly the environment (no sun disk).
    let corner = lit.pixels[0];
    assert!((corner[0] - 0.5).abs() < 1e-3 && (corner[2] - 0.125).abs() < 1e-3, "{corner:?}");
    // The cloud scatters the environment's light (albedo 0.99, so never more than it).
    let c = cloud_color(&p, &lit);
    assert!(c[0] > 0.1 && c[0] <= 0.5 + 1e-3 && c[0] > 3.0 * c[2], "{c:?}");
}

/// A grid with one dense block in the +x, low-y, low-z corner of the domain.
fn corner_grid() -> DensityGrid {
    let (nx, ny, nz) = (16u32, 8u32, 12u32);
    let mut data = vec![0.0f32; (nx * ny * nz) as usize];
    for z in 1..4 {
        for y in 1..3 {
            for x in 11..15 {
                data[((z * ny + y) * nx + x) as usize] = 1.0;
            }
        }
    }
    DensityGrid::new([nx, ny, nz], data).unwrap()
}

#[test]
fn a_npy_grid_fills_the_domain_in_z_y_x_order() {
    let path = std::env::temp_dir().join(format!("cloudscape-grid-{}.npy", std::process::id()));
    std::fs::write(&path, corner_grid().to_npy()).unwrap();
    let mut p = physical_preset();
    p.density.file = Some(path.clone());
    p.domain.min = [-800.0, 400.0, -600.0];
    p.domain.max = [800.0, 1200.0, 600.0];
    p.lighting.extinction = 0.05;
    // From the front (-z), above the domain's middle, looking at its center.
    p.camera.position = [0.0, 1400.0, -2600.0];
    p.camera.target = [0.0, 800.0, 0.0];
    let density = render(&p, DebugView::Density);
    std::fs::remove_file(&path).ok();
    // Voxel centers: min + (i + 0.5) / n * size. The block spans x 11..15 of 16, y 1..3 of 8, z 1..4 of 12.
    let center = [-800.0 + 13.0 / 16.0 * 1600.0, 400.0 + 2.0 / 8.0 * 800.0, -600.0 + 2.5 / 12.0 * 1200.0];
    let mirrored = [-center[0], center[1], center[2]];
    let flipped_y = [center[0], 400.0 + 6.0 / 8.0 * 800.0, center[2]];
    let flipped_z = [center[0], center[1], -center[2]];
    let opacity = |point: [f32; 3]| {
        let (x, y) = project(&p, density.width, density.height, point);
        density.pixels[(y * density.width + x) as usize][0]
    };
    assert!(opacity(center) > 0.9, "the block is not where its voxels are: opacity {}", opacity(center));
    assert!(opacity(mirrored) < 0.01, "density at the x-mirrored position: {}", opacity(mirrored));
    assert!(opacity(flipped_y) < 0.01, "density at the y-flipped position: {}", opacity(flipped_y));
    assert!(opacity(flipped_z) < 0.01, "density at the z-flipped position: {}", opacity(flipped_z));
    let covered: f32 = density.pixels.iter().map(|px| px[0]).sum();
    assert!(covered > 20.0, "the block covers too few pixels: {covered}");
}

#[test]
fn bad_density_files_are_clear_errors() {
    let gpu = gpu();
    let dir = std::env::temp_dir();
    let cases: Vec<(std::path::PathBuf, Vec<u8>, &str)> = vec![
        (dir.join(format!("cs-bad-{}.npy", std::process::id())), b"not numpy at all".to_vec(), "magic"),
        (
            dir.join(format!("cs-short-{}.npy", std::process::id())),
            corner_grid().to_npy()[..200].to_vec(),
            "bytes of data",
        ),
    ];
    for (path, bytes, expected) in &cases {
        std::fs::write(path, bytes).unwrap();
        let mut p = test_preset();
        p.density.file = Some(path.clone());
        let err = Renderer::new(&gpu.device, &gpu.queue, &p, &RendererDescriptor::new(32, 32)).err().expect("no error");
        let msg = err.to_string();
        std::fs::remove_file(path).ok();
        assert!(msg.contains(expected) && msg.contains(&*path.display().to_string()), "{msg}");
    }
    let mut p = test_preset();
    p.density.file = Some("/nonexistent/cloud.npy".into());
    let err = Renderer::new(&gpu.device, &gpu.queue, &p, &RendererDescriptor::new(32, 32)).err().expect("no error");
    assert!(err.to_string().contains("/nonexistent/cloud.npy"), "{err}");
    // A bad preset field names itself.
    let mut p = test_preset();
    p.lighting.multiple_scattering.octaves = 0;
    assert!(p.validate().unwrap_err().to_string().contains("lighting.multiple_scattering.octaves"));
    p = test_preset();
    p.sky.atmosphere.mie_g = f32::NAN;
    assert!(p.validate().unwrap_err().to_string().contains("sky.atmosphere.mie_g"));
}

#[test]
fn switching_density_files_keeps_the_volume_on_error() {
    let path = std::env::temp_dir().join(format!("cloudscape-switch-{}.npy", std::process::id()));
    std::fs::write(&path, corner_grid().to_npy()).unwrap();
    let gpu = gpu();
    let mut p = physical_preset();
    p.density.file = Some(path.clone());
    let mut r = Renderer::new(&gpu.device, &gpu.queue, &p, &RendererDescriptor::new(64, 36)).unwrap();
    r.set_debug_view(DebugView::Density);
    let frame = |r: &mut Renderer| {
        r.render(&gpu.device, &gpu.queue).unwrap();
        r.read_hdr(&gpu.device, &gpu.queue).unwrap().pixels
    };
    let grid = frame(&mut r);
    assert_eq!(r.density_pass().size(), [16, 8, 12]);
    // A missing file is an error, and the grid stays.
    let mut bad = p.clone();
    bad.density.file = Some("/nonexistent/other.npy".into());
    assert!(r.set_preset(&gpu.device, &gpu.queue, &bad).is_err());
    assert_eq!(r.preset().density.file, p.density.file);
    assert_eq!(frame(&mut r), grid);
    // No file: back to the generated noise at quality.volume_size.
    let mut noise = p.clone();
    noise.density.file = None;
    r.set_preset(&gpu.device, &gpu.queue, &noise).unwrap();
    assert_eq!(r.density_pass().size(), noise.quality.volume_size);
    assert_ne!(frame(&mut r), grid);
    std::fs::remove_file(&path).ok();
}
