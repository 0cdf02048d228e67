//! Validation against a path tracer: the scenes of `tests/references/validation/scenes.json`,
//! rendered by Mitsuba 3 (`tools/reference/make_references.py`) and by Cloudscape from the same
//! command-line description (the `still` flags), and the error metric between them.
//!
//! Metric: the **mean relative error** `sum |ours - ref| / sum ref` over every pixel and RGB
//! channel: the mean absolute error relative to the mean radiance of the reference. Dark
//! pixels (the black background, deep shadow) weigh by their radiance instead of blowing up a
//! per-pixel ratio, and the Monte Carlo noise of the reference adds at most its own relative L1
//! noise (measured by the script and stored in scenes.json) to the figure.

use crate::cli::StillArgs;
use clap::Parser;
use cloudscape::{LinearImage, Preset};
use serde::Deserialize;
use std::path::PathBuf;

/// A set of validation scenes (`scenes.json`): what they share, and each camera, sun and
/// medium. The in-sample set (`tests/references/validation/`: the blob the multiple-scattering
/// constants were fitted on) gives the medium once for all scenes; the hold-out set
/// (`tests/references/holdout/`, issue 15: clouds, media and suns no constant was fitted to)
/// gives it per scene. [`load_set`] resolves both into each [`Scene`]'s own [`Medium`].
#[derive(Clone, Debug, Deserialize)]
pub struct Scenes {
    /// The medium every scene has unless it names its own (the in-sample set's blob).
    #[serde(flatten)]
    pub shared: MediumFields,
    /// Sun irradiance.
    pub sun_irradiance: f32,
    /// Constant environment radiance.
    pub ambient_radiance: [f32; 3],
    /// Image width.
    pub width: u32,
    /// Image height.
    pub height: u32,
    /// The scenes.
    pub scenes: Vec<Scene>,
}

/// The medium fields of `scenes.json`, at the top level or in a scene; each may be absent.
#[derive(Clone, Debug, Default, Deserialize)]
pub struct MediumFields {
    /// The density grid (`.npy`), relative to the scenes file.
    pub density_file: Option<String>,
    /// Lower corner of the domain, meters.
    pub domain_min: Option<[f32; 3]>,
    /// Upper corner of the domain, meters.
    pub domain_max: Option<[f32; 3]>,
    /// Extinction per meter at density 1.
    pub sigma_t_scale: Option<f32>,
    /// Single-scattering albedo.
    pub albedo: Option<f32>,
    /// Henyey-Greenstein g.
    pub phase_g: Option<f32>,
}

/// A scene's medium, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct Medium {
    /// The density grid (`.npy`).
    pub density_file: PathBuf,
    /// Lower corner of the domain, meters.
    pub domain_min: [f32; 3],
    /// Upper corner of the domain, meters.
    pub domain_max: [f32; 3],
    /// Extinction per meter at density 1.
    pub sigma_t_scale: f32,
    /// Single-scattering albedo.
    pub albedo: f32,
    /// Henyey-Greenstein g.
    pub phase_g: f32,
}

/// One validation scene.
#[derive(Clone, Debug, Deserialize)]
pub struct Scene {
    /// Name; the references are `<name>_single.exr` and `<name>_multi.exr`.
    pub name: String,
    /// Camera position, meters.
    pub camera_pos: [f32; 3],
    /// Camera target, meters.
    pub camera_target: [f32; 3],
    /// Vertical field of view, degrees.
    pub fov: f32,
    /// Direction toward the sun.
    pub sun_dir: [f32; 3],
    /// The scene's own medium fields (the hold-out set's), over the set's.
    #[serde(flatten)]
    pub own: MediumFields,
    /// The medium, resolved by [`load_set`].
    #[serde(skip)]
    pub medium: Option<Medium>,
    /// The directory of the scene's files, set by [`load_set`].
    #[serde(skip)]
    pub dir: PathBuf,
    /// Relative L1 noise of the single-scattering reference (see the script).
    #[serde(default)]
    pub noise_single: Option<f32>,
    /// Relative L1 noise of the multiple-scattering reference.
    #[serde(default)]
    pub noise_multi: Option<f32>,
}

impl Scene {
    /// The scene's medium (resolved by [`load_set`]).
    pub fn medium(&self) -> &Medium {
        self.medium.as_ref().expect("scenes are resolved by validation::load_set")
    }
}

/// The directory of the in-sample validation references.
pub fn dir() -> PathBuf {
    crate::repo_root().join("tests/references/validation")
}

/// The directory of the hold-out references (issue 15).
pub fn holdout_dir() -> PathBuf {
    crate::repo_root().join("tests/references/holdout")
}

/// Reads the in-sample set, `tests/references/validation/scenes.json`.
pub fn load_scenes() -> Result<Scenes, String> {
    load_set(&dir())
}

/// Reads the hold-out set, `tests/references/holdout/scenes.json`.
pub fn load_holdout() -> Result<Scenes, String> {
    load_set(&holdout_dir())
}

/// Reads the `scenes.json` of a directory and gives each scene its medium (its own fields over
/// the set's); a field neither gives is an error.
pub fn load_set(dir: &std::path::Path) -> Result<Scenes, String> {
    let path = dir.join("scenes.json");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut all: Scenes = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
    let shared = all.shared.clone();
    for scene in &mut all.scenes {
        let missing = |field: &str| format!("{}: scene {}: no {field}", path.display(), scene.name);
        let own = &scene.own;
        let medium = Medium {
            density_file: dir.join(
                own.density_file.as_ref().or(shared.density_file.as_ref()).ok_or_else(|| missing("density_file"))?,
            ),
            domain_min: own.domain_min.or(shared.domain_min).ok_or_else(|| missing("domain_min"))?,
            domain_max: own.domain_max.or(shared.domain_max).ok_or_else(|| missing("domain_max"))?,
            sigma_t_scale: own.sigma_t_scale.or(shared.sigma_t_scale).ok_or_else(|| missing("sigma_t_scale"))?,
            albedo: own.albedo.or(shared.albedo).ok_or_else(|| missing("albedo"))?,
            phase_g: own.phase_g.or(shared.phase_g).ok_or_else(|| missing("phase_g"))?,
        };
        scene.medium = Some(medium);
        scene.dir = dir.to_path_buf();
    }
    Ok(all)
}

fn list(v: [f32; 3]) -> String {
    format!("{},{},{}", v[0], v[1], v[2])
}

/// The `still` command line of a scene (after the program name).
pub fn still_flags(all: &Scenes, scene: &Scene, multiple_scattering: bool) -> Vec<String> {
    let m = scene.medium();
    [
        ("--density-file", m.density_file.display().to_string()),
        ("--domain-min", list(m.domain_min)),
        ("--domain-max", list(m.domain_max)),
        ("--extinction", m.sigma_t_scale.to_string()),
        ("--albedo", m.albedo.to_string()),
        ("--forward-scattering", m.phase_g.to_string()),
        ("--sun-dir", list(scene.sun_dir)),
        ("--sun-irradiance", all.sun_irradiance.to_string()),
        ("--constant-radiance", list(all.ambient_radiance)),
        ("--camera-position", list(scene.camera_pos)),
        ("--camera-target", list(scene.camera_target)),
        ("--fov-y-degrees", scene.fov.to_string()),
        ("--width", all.width.to_string()),
        ("--height", all.height.to_string()),
        ("--multiple-scattering", if multiple_scattering { "on" } else { "off" }.to_string()),
        ("--quality", "reference".to_string()),
    ]
    .into_iter()
    .flat_map(|(k, v)| [k.to_string(), v])
    .chain(["--no-ground".to_string()])
    .collect()
}

#[derive(Parser)]
struct Command {
    #[command(flatten)]
    still: StillArgs,
}

/// The preset the `still` flags of a scene give.
pub fn preset(all: &Scenes, scene: &Scene, multiple_scattering: bool) -> Result<Preset, String> {
    let flags = still_flags(all, scene, multiple_scattering);
    let args =
        Command::try_parse_from(std::iter::once("still".to_string()).chain(flags)).map_err(|e| e.to_string())?.still;
    // The validation scenes are density boxes.
    let mut base = Preset::default();
    base.layer.enabled = false;
    args.apply(args.base_preset(base)?)
}

/// A reference image, `<scene>_single.exr` or `<scene>_multi.exr`.
pub fn reference(scene: &Scene, multiple_scattering: bool) -> Result<LinearImage, String> {
    let path = scene.dir.join(format!("{}_{}.exr", scene.name, if multiple_scattering { "multi" } else { "single" }));
    LinearImage::read_exr(&path).map_err(|e| format!("{}: {e} (render it with tools/reference/)", path.display()))
}

/// Rays per reference pixel, on each axis: Cloudscape renders the scenes at this multiple of
/// the references' 160x90 and averages each block ([`downsample`]), because Mitsuba's pixels
/// average their footprint (a box filter) while ours are point samples at the pixel centers.
/// At 1x that alone costs up to 6% on a scene with sub-pixel detail (the stratus slab seen at
/// a grazing angle: 6.0% at 1x, 1.9% at 2x, 1.5% at 4x, against a reference noise of 1.4%).
pub const SUPERSAMPLE: u32 = 2;

/// The mean of each `factor` x `factor` block of pixels.
pub fn downsample(img: &LinearImage, factor: u32) -> LinearImage {
    let f = factor.max(1) as usize;
    let (w, h) = (img.width as usize / f, img.height as usize / f);
    let mut pixels = vec![[0.0f32; 4]; w * h];
    for (y, row) in pixels.chunks_mut(w).enumerate() {
        for (x, out) in row.iter_mut().enumerate() {
            for dy in 0..f {
                for dx in 0..f {
                    let p = img.pixels[(y * f + dy) * img.width as usize + x * f + dx];
                    for c in 0..4 {
                        out[c] += p[c] / (f * f) as f32;
                    }
                }
            }
        }
    }
    LinearImage { width: w as u32, height: h as u32, pixels }
}

/// The mean relative error `sum |ours - ref| / sum ref` over all pixels and RGB channels.
pub fn relative_error(ours: &LinearImage, reference: &LinearImage) -> f32 {
    assert_eq!((ours.width, ours.height), (reference.width, reference.height), "image sizes differ");
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (a, b) in ours.pixels.iter().zip(&reference.pixels) {
        for c in 0..3 {
            num += (a[c] - b[c]).abs() as f64;
            den += b[c].abs() as f64;
        }
    }
    (num / den.max(1.0e-12)) as f32
}

/// Mean radiance over all pixels and channels.
pub fn mean(img: &LinearImage) -> f32 {
    let sum: f64 = img.pixels.iter().map(|p| (p[0] + p[1] + p[2]) as f64).sum();
    (sum / (3 * img.pixels.len().max(1)) as f64) as f32
}

/// The absolute yardstick of the bench (issue 18): a set's scenes, each with a renderer and
/// its two references, to measure what a [`QualityParams`](cloudscape::QualityParams) loses against the path tracer.
pub struct Yardstick {
    cases: Vec<YardCase>,
}

struct YardCase {
    renderer: cloudscape::Renderer,
    single: Preset,
    multi: Preset,
    ref_single: LinearImage,
    ref_multi: LinearImage,
}

impl Yardstick {
    /// Renderers and references for every scene of `all`.
    pub fn new(gpu: &cloudscape::HeadlessGpu, all: &Scenes) -> Result<Self, String> {
        let cases = all
            .scenes
            .iter()
            .map(|scene| {
                let single = preset(all, scene, false)?;
                let desc = cloudscape::RendererDescriptor::new(all.width * SUPERSAMPLE, all.height * SUPERSAMPLE);
                let renderer =
                    cloudscape::Renderer::new(&gpu.device, &gpu.queue, &single, &desc).map_err(|e| e.to_string())?;
                Ok(YardCase {
                    renderer,
                    multi: preset(all, scene, true)?,
                    single,
                    ref_single: reference(scene, false)?,
                    ref_multi: reference(scene, true)?,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        Ok(Self { cases })
    }

    /// The relative errors `[single, multiple scattering]` of each scene at `quality` (the
    /// volume size stays the density file's), each rendered at [`SUPERSAMPLE`] times the
    /// references' size with the camera still, as `still` renders it: converged
    /// (`Renderer::render_converged`).
    pub fn scene_errors(
        &mut self,
        gpu: &cloudscape::HeadlessGpu,
        quality: &cloudscape::QualityParams,
    ) -> Result<Vec<[f32; 2]>, String> {
        self.scene_errors_with(gpu, quality, None)
    }

    /// [`Yardstick::scene_errors`] with the multiple-scattering images rendered by `multiple`
    /// (`None`: the fitted octaves of `still --multiple-scattering on`).
    pub fn scene_errors_with(
        &mut self,
        gpu: &cloudscape::HeadlessGpu,
        quality: &cloudscape::QualityParams,
        multiple: Option<&cloudscape::MultipleScattering>,
    ) -> Result<Vec<[f32; 2]>, String> {
        let mut out = Vec::new();
        for case in &mut self.cases {
            let mut e = [0.0f32; 2];
            for (k, base) in [&case.single, &case.multi].into_iter().enumerate() {
                let mut p = base.clone();
                p.quality = cloudscape::QualityParams { volume_size: p.quality.volume_size, ..quality.clone() };
                if let (1, Some(ms)) = (k, multiple) {
                    p.lighting.multiple_scattering = ms.clone();
                }
                case.renderer.set_preset(&gpu.device, &gpu.queue, &p).map_err(|e| e.to_string())?;
                case.renderer.reset_history();
                case.renderer.render_converged(&gpu.device, &gpu.queue, &mut |_, _| ()).map_err(|e| e.to_string())?;
                let img = downsample(
                    &case.renderer.read_hdr(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?,
                    SUPERSAMPLE,
                );
                e[k] = relative_error(&img, if k == 0 { &case.ref_single } else { &case.ref_multi });
            }
            out.push(e);
        }
        Ok(out)
    }

    /// The mean of [`Yardstick::scene_errors_with`] over the scenes.
    pub fn errors(
        &mut self,
        gpu: &cloudscape::HeadlessGpu,
        quality: &cloudscape::QualityParams,
        multiple: Option<&cloudscape::MultipleScattering>,
    ) -> Result<[f32; 2], String> {
        let all = self.scene_errors_with(gpu, quality, multiple)?;
        let n = all.len().max(1) as f32;
        Ok([0, 1].map(|k| all.iter().map(|e| e[k]).sum::<f32>() / n))
    }
}
