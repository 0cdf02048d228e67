//! Shared helpers of the Cloudscape examples, tests and benches: a shared headless GPU,
//! small test scenes, and reference-image comparison.
//!
//! # Reference comparison
//! Renders are compared with linear EXR references in `tests/references/` by two metrics:
//! - **FLIP** (NVIDIA's perceptual difference, the `nv-flip` crate, at its default 67 pixels
//!   per degree) of both images passed through the fixed display mapping
//!   [`cloudscape::tonemap_pixel`] at exposure 1: ACES fit (Narkowicz 2015), then sRGB.
//!   The mean FLIP over the image is compared with the test's tolerance.
//! - **Relative RMSE** of the linear RGB values: `sqrt(mean((a - b)^2)) / sqrt(mean(b^2))`.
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
    /// Largest relative RMSE of the linear values.
    pub rel_rmse: f32,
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

/// Compares `actual` with `tests/references/<name>.exr` within `tol` (see the module docs).
pub fn check_reference(name: &str, actual: &LinearImage, tol: Tolerance) {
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
    let (diff, heat) = difference(actual, &reference);
    eprintln!(
        "{name}: FLIP mean {:.5} (max {}), relative RMSE {:.5} (max {})",
        diff.flip_mean, tol.flip_mean, diff.rel_rmse, tol.rel_rmse
    );
    if diff.flip_mean > tol.flip_mean || diff.rel_rmse > tol.rel_rmse {
        let out = root.join("target/test-output").join(name);
        std::fs::create_dir_all(&out).unwrap();
        actual.write_exr(out.join("actual.exr")).unwrap_or_else(|e| panic!("{e}"));
        write_preview(&out.join("actual.png"), actual);
        write_preview(&out.join("reference.png"), &reference);
        write_png_rgb(&out.join("flip.png"), actual.width, actual.height, &heat);
        panic!(
            "{name} differs from its reference: FLIP mean {:.5} > {} or relative RMSE {:.5} > {}; see {}",
            diff.flip_mean,
            tol.flip_mean,
            diff.rel_rmse,
            tol.rel_rmse,
            out.display()
        );
    }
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
pub mod gltf_gen;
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
