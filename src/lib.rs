//! Shared helpers of the Cloudscape examples, tests and benches: a shared headless GPU,
//! small test scenes, and reference-image comparison.
//!
//! # Reference comparison
//! Renders are compared with linear EXR references in `tests/references/` by two metrics:
//! - **FLIP** (NVIDIA's perceptual difference, the `nv-flip` crate, at its default 67 pixels
//!   per degree) of both images passed through the fixed display mapping
//!   [`cloudscape::tonemap_pixel`] at exposure 1: ACES fit (Narkowicz 2015), then sRGB.
//!   The mean FLIP over the image is compared with the test's tolerance.
//! - **Relative RMSE** of the linear RGB values: `sqrt(mean((a - b)^2)) / sqrt(mean(b^2))`,
//!   without the sun disk: the pixels brighter than [`SUN_DISK_OVER_MEAN`] times the
//!   reference's mean luminance. Two sun pixels can hold 91% of `sum(b^2)`, and then a 10%
//!   change of every cloud moves the whole-image RMSE by 0.026 only.
//! - **Cloud RMSE**: the relative RMSE over the cloud pixels, where the clouds' opacity
//!   `1 - T` (from a [`DebugView::Transmittance`] render of the same preset) is at least
//!   [`CLOUD_MASK_OPACITY`]. Clouds over a bright sky or ground are a small part of the image's
//!   energy; on their own pixels a change of their light is a change of the same size.
//!
//! [`check_reference`] also checks its own tolerance: the reference with every cloud 10%
//! darker (each pixel's light scaled by `1 - 0.1 (1 - T)`) must fail it, so no reference test
//! can pass a 10% change of the clouds. A view without cloud pixels (the ground under the
//! layer) checks instead that the whole image 10% darker fails.
//!
//! A missing reference fails the test. `CLOUDSCAPE_UPDATE_REFERENCES=1` writes the actual
//! renders as the new references (and a PNG of each under `target/references-review/` to look
//! at before committing). On a failure the actual EXR and PNG and the FLIP error map are written
//! under `target/test-output/<name>/`.

use cloudscape::{DebugView, HeadlessGpu, LinearImage, Preset, Renderer, RendererDescriptor};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

/// The repository root (where `tests/references/` lives).
pub fn repo_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// One headless device for the whole test binary, behind a lock so that GPU tests do not
/// fight over lavapipe's two cores and error scopes stay per test.
pub fn gpu() -> std::sync::MutexGuard<'static, HeadlessGpu> {
    static GPU: OnceLock<Mutex<HeadlessGpu>> = OnceLock::new();
    GPU.get_or_init(|| {
        let gpu = HeadlessGpu::new().unwrap_or_else(|e| {
            panic!("GPU tests need an adapter: {e}\n(run scripts/test, which installs and selects lavapipe)")
        });
        eprintln!("GPU tests on {}", gpu.adapter_description());
        Mutex::new(gpu)
    })
    .lock()
    .unwrap_or_else(|poisoned| poisoned.into_inner())
}

/// An `rgba8unorm` render target of `width` x `height` (a display target for the tests'
/// tonemaps), and its view.
pub fn display_target(device: &wgpu::Device, width: u32, height: u32) -> (wgpu::Texture, wgpu::TextureView) {
    display_target_of(device, width, height, wgpu::TextureFormat::Rgba8Unorm)
}

/// [`display_target`] in `format`, readable back (`cloudscape::read_texture`).
pub fn display_target_of(
    device: &wgpu::Device,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("test display target"),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    (texture, view)
}

/// Width of the test renders.
pub const TEST_WIDTH: u32 = 160;
/// Height of the test renders.
pub const TEST_HEIGHT: u32 = 90;

/// The default scene at test cost: a 48^3 volume, 32 view steps, 4 light steps, no jitter,
/// in the exact reference mode (no light volume, skipping, reduced resolution or temporal
/// reuse; see [`cloudscape::QualityParams::reference`]).
pub fn test_preset() -> Preset {
    let mut p = Preset::default();
    // The box domain: the reference images and the physics tests were made in it.
    p.layer.enabled = false;
    p.quality = p.quality.reference();
    p.quality.volume_size = [48, 32, 48];
    p.quality.primary_steps = 32;
    p.quality.light_steps = 4;
    p.quality.jitter = 0.0;
    p
}

/// The default cloud layers at test cost: 32^3 base noise, 32 view steps through the thickest
/// layer, 4 light steps, no jitter, full resolution, no temporal reuse.
pub fn layer_preset() -> Preset {
    let mut p = Preset::default();
    p.quality.noise_size = 32;
    p.quality.primary_steps = 32;
    p.quality.light_steps = 4;
    p.quality.jitter = 0.0;
    p.quality.resolution_scale = 1.0;
    p.quality.temporal_subset = 1;
    p
}

/// Renders `preset` at the test size and returns the linear HDR image.
pub fn render(preset: &Preset, debug: DebugView) -> LinearImage {
    render_sized(preset, debug, TEST_WIDTH, TEST_HEIGHT)
}

/// Renders `preset` at a given size and returns the linear HDR image.
pub fn render_sized(preset: &Preset, debug: DebugView, width: u32, height: u32) -> LinearImage {
    let gpu = gpu();
    let mut r = Renderer::new(&gpu.device, &gpu.queue, preset, &RendererDescriptor::new(width, height))
        .unwrap_or_else(|e| panic!("renderer: {e}"));
    r.set_debug_view(debug);
    r.render(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("render: {e}"));
    r.read_hdr(&gpu.device, &gpu.queue).unwrap_or_else(|e| panic!("readback: {e}"))
}

/// Allowed difference between a render and its reference.
#[derive(Clone, Copy, Debug)]
pub struct Tolerance {
    /// Largest mean FLIP of the tonemapped images.
    pub flip_mean: f32,
    /// Largest relative RMSE of the linear values (without the sun disk).
    pub rel_rmse: f32,
    /// Largest relative RMSE over the cloud pixels.
    pub cloud_rmse: f32,
}

/// Pixels brighter than this many times the reference's mean luminance are the sun disk, left
/// out of the relative RMSE of [`check_reference`] (the disk is a few pixels, hundreds of times
/// brighter than the sky around it).
pub const SUN_DISK_OVER_MEAN: f32 = 50.0;

/// The cloud pixels of [`check_reference`]: clouds' opacity `1 - T` at least this.
pub const CLOUD_MASK_OPACITY: f32 = 0.05;

/// The difference of a render from its reference as [`check_reference`] measures it.
#[derive(Clone, Copy, Debug)]
pub struct ReferenceDifference {
    /// Mean FLIP of the tonemapped images, the whole image.
    pub flip_mean: f32,
    /// Relative RMSE of the linear values without the sun disk.
    pub rel_rmse: f32,
    /// Relative RMSE over the cloud pixels.
    pub cloud_rmse: f32,
    /// How many pixels the sun disk and the cloud mask hold.
    pub sun_pixels: usize,
    /// How many pixels the cloud mask holds.
    pub cloud_pixels: usize,
}

impl ReferenceDifference {
    /// Whether any metric is past its tolerance.
    pub fn exceeds(&self, tol: &Tolerance) -> bool {
        self.flip_mean > tol.flip_mean || self.rel_rmse > tol.rel_rmse || self.cloud_rmse > tol.cloud_rmse
    }
}

fn luminance(p: &[f32; 4]) -> f32 {
    0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2]
}

fn rel_rmse_where(test: &LinearImage, reference: &LinearImage, keep: impl Fn(usize) -> bool) -> f32 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (i, (a, b)) in test.pixels.iter().zip(&reference.pixels).enumerate() {
        if keep(i) {
            for c in 0..3 {
                num += ((a[c] - b[c]) as f64).powi(2);
                den += (b[c] as f64).powi(2);
            }
        }
    }
    if den > 0.0 {
        (num / den).sqrt() as f32
    } else if num > 0.0 {
        f32::INFINITY
    } else {
        0.0
    }
}

/// The metrics of [`check_reference`] between `test` and `reference`, given the clouds'
/// opacity per pixel (`1 - T`), plus the FLIP error map (RGB8, magma).
pub fn reference_difference(
    test: &LinearImage,
    reference: &LinearImage,
    opacity: &[f32],
) -> (ReferenceDifference, Vec<u8>) {
    assert_eq!(opacity.len(), reference.pixels.len(), "the cloud mask's size differs from the image's");
    let (d, heat) = difference(test, reference);
    let mut lum: Vec<f32> = reference.pixels.iter().map(luminance).collect();
    let sun_above = lum.iter().map(|&l| l as f64).sum::<f64>() as f32 / lum.len() as f32 * SUN_DISK_OVER_MEAN;
    lum.iter_mut().for_each(|l| *l = if *l > sun_above { f32::INFINITY } else { *l });
    let sun = |i: usize| lum[i].is_infinite();
    let cloud = |i: usize| opacity[i] >= CLOUD_MASK_OPACITY && !sun(i);
    let rel_rmse = rel_rmse_where(test, reference, |i| !sun(i));
    let cloud_rmse = rel_rmse_where(test, reference, cloud);
    let sun_pixels = (0..lum.len()).filter(|&i| sun(i)).count();
    let cloud_pixels = (0..lum.len()).filter(|&i| cloud(i)).count();
    (ReferenceDifference { flip_mean: d.flip_mean, rel_rmse, cloud_rmse, sun_pixels, cloud_pixels }, heat)
}

/// The clouds' opacity `1 - T` per pixel of `preset` at the test size.
pub fn cloud_opacity(preset: &Preset) -> Vec<f32> {
    render(preset, DebugView::Transmittance).pixels.iter().map(|p| (1.0 - p[0]).clamp(0.0, 1.0)).collect()
}

/// The measured difference between two images.
#[derive(Clone, Copy, Debug)]
pub struct Difference {
    /// Mean FLIP of the tonemapped images (0 = identical, 1 = maximal).
    pub flip_mean: f32,
    /// Relative RMSE of the linear values.
    pub rel_rmse: f32,
}

fn flip_image(img: &LinearImage) -> nv_flip::FlipImageRgb8 {
    let rgba = cloudscape::tonemap_image(&img.pixels, 1.0);
    let rgb: Vec<u8> = rgba.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect();
    nv_flip::FlipImageRgb8::with_data(img.width, img.height, &rgb)
}

/// FLIP and relative RMSE between `test` and `reference`, plus the FLIP error map (RGB8, magma).
pub fn difference(test: &LinearImage, reference: &LinearImage) -> (Difference, Vec<u8>) {
    assert_eq!((test.width, test.height), (reference.width, reference.height), "image sizes differ");
    let error_map = nv_flip::flip(flip_image(reference), flip_image(test), nv_flip::DEFAULT_PIXELS_PER_DEGREE);
    let flip_mean = nv_flip::FlipPool::from_image(&error_map).mean();
    let heat = error_map.apply_color_lut(&nv_flip::magma_lut()).to_vec();
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (a, b) in test.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            num += ((a[c] - b[c]) as f64).powi(2);
            den += (b[c] as f64).powi(2);
        }
    }
    let rel_rmse = if den > 0.0 {
        (num / den).sqrt() as f32
    } else if num > 0.0 {
        f32::INFINITY
    } else {
        0.0
    };
    (Difference { flip_mean, rel_rmse }, heat)
}

fn write_png_rgb(path: &Path, w: u32, h: u32, rgb: &[u8]) {
    let rgba: Vec<u8> = rgb.chunks_exact(3).flat_map(|p| [p[0], p[1], p[2], 255]).collect();
    cloudscape::write_png(path, w, h, &rgba).unwrap_or_else(|e| panic!("{e}"));
}

/// Writes a linear image as a tonemapped PNG (for looking at).
pub fn write_preview(path: &Path, img: &LinearImage) {
    if let Some(dir) = path.parent() {
        std::fs::create_dir_all(dir).ok();
    }
    let rgba = cloudscape::tonemap_image(&img.pixels, 1.0);
    cloudscape::write_png(path, img.width, img.height, &rgba).unwrap_or_else(|e| panic!("{e}"));
}

/// Compares `actual`, a render of `preset` at the test size, with
/// `tests/references/<name>.exr` within `tol`, and checks that `tol` would fail the reference
/// with its clouds 10% darker (see the module docs).
pub fn check_reference(name: &str, preset: &Preset, actual: &LinearImage, tol: Tolerance) {
    let root = repo_root();
    let reference_path = root.join("tests/references").join(format!("{name}.exr"));
    if std::env::var("CLOUDSCAPE_UPDATE_REFERENCES").is_ok_and(|v| v == "1") {
        std::fs::create_dir_all(reference_path.parent().unwrap()).unwrap();
        actual.write_exr(&reference_path).unwrap_or_else(|e| panic!("{e}"));
        write_preview(&root.join("target/references-review").join(format!("{name}.png")), actual);
        eprintln!("updated reference {}", reference_path.display());
        return;
    }
    let reference = LinearImage::read_exr(&reference_path).unwrap_or_else(|e| {
        panic!(
            "missing or unreadable reference {}: {e}\nRender it with CLOUDSCAPE_UPDATE_REFERENCES=1, look at it, then commit it.",
            reference_path.display()
        )
    });
    assert_eq!(
        (actual.width, actual.height),
        (TEST_WIDTH, TEST_HEIGHT),
        "check_reference takes renders at the test size (its cloud mask is rendered there)"
    );
    let opacity = cloud_opacity(preset);
    let (diff, heat) = reference_difference(actual, &reference, &opacity);
    eprintln!(
        "{name}: FLIP mean {:.5} (max {}), relative RMSE without the sun disk ({} px) {:.5} (max {}), \
         over the clouds ({} px) {:.5} (max {})",
        diff.flip_mean,
        tol.flip_mean,
        diff.sun_pixels,
        diff.rel_rmse,
        tol.rel_rmse,
        diff.cloud_pixels,
        diff.cloud_rmse,
        tol.cloud_rmse
    );
    if diff.exceeds(&tol) {
        let out = root.join("target/test-output").join(name);
        std::fs::create_dir_all(&out).unwrap();
        actual.write_exr(out.join("actual.exr")).unwrap_or_else(|e| panic!("{e}"));
        write_preview(&out.join("actual.png"), actual);
        write_preview(&out.join("reference.png"), &reference);
        write_png_rgb(&out.join("flip.png"), actual.width, actual.height, &heat);
        panic!("{name} differs from its reference: {diff:?} exceeds {tol:?}; see {}", out.display());
    }
    // The tolerance must catch the smallest change we care about: every cloud 10% darker (or,
    // with no clouds in view, the image).
    let clouds_in_view = diff.cloud_pixels >= 20;
    let mut darker = reference.clone();
    for (p, &a) in darker.pixels.iter_mut().zip(&opacity) {
        for c in &mut p[..3] {
            *c *= 1.0 - 0.1 * if clouds_in_view { a } else { 1.0 };
        }
    }
    let (dark, _) = reference_difference(&darker, &reference, &opacity);
    let what = if clouds_in_view { "the clouds" } else { "the image (no clouds in view)" };
    eprintln!(
        "{name}: {what} 10% darker: FLIP {:.5}, RMSE {:.5}, over the clouds {:.5}",
        dark.flip_mean, dark.rel_rmse, dark.cloud_rmse
    );
    assert!(dark.exceeds(&tol), "{name}: the tolerance {tol:?} would pass {what} 10% darker ({dark:?})");
}

/// Mean linear luminance (Rec.709) of the pixels in a rectangle.
pub fn mean_luminance(img: &LinearImage, x0: u32, y0: u32, x1: u32, y1: u32) -> f32 {
    let mut sum = 0.0;
    let mut n = 0;
    for y in y0..y1 {
        for x in x0..x1 {
            let p = img.pixels[(y * img.width + x) as usize];
            sum += 0.2126 * p[0] + 0.7152 * p[1] + 0.0722 * p[2];
            n += 1;
        }
    }
    sum / n.max(1) as f32
}
pub mod cli;
pub mod flight;
pub mod gltf_gen;
pub mod plot;
pub mod scenes;
pub mod validation;

/// The pixel where a world point appears in a render of `preset` at `width` x `height`.
pub fn project(preset: &Preset, width: u32, height: u32, point: [f32; 3]) -> (u32, u32) {
    let view_proj = preset.camera.projection(width as f32 / height as f32) * preset.camera.view();
    let clip = view_proj * glam::Vec4::new(point[0], point[1], point[2], 1.0);
    let ndc = clip.truncate() / clip.w;
    let x = ((ndc.x * 0.5 + 0.5) * width as f32).clamp(0.0, width as f32 - 1.0);
    let y = ((0.5 - ndc.y * 0.5) * height as f32).clamp(0.0, height as f32 - 1.0);
    (x as u32, y as u32)
}

/// Mean linear luminance of a small square of pixels around a world point.
pub fn luminance_at(img: &LinearImage, preset: &Preset, point: [f32; 3], radius: u32) -> f32 {
    let (x, y) = project(preset, img.width, img.height, point);
    mean_luminance(
        img,
        x.saturating_sub(radius),
        y.saturating_sub(radius),
        (x + radius + 1).min(img.width),
        (y + radius + 1).min(img.height),
    )
}
