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

/// The validation scenes: what they share, and each camera and sun.
#[derive(Clone, Debug, Deserialize)]
pub struct Scenes {
    /// The density grid (`.npy`), relative to the scenes file.
    pub density_file: String,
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
    /// Relative L1 noise of the single-scattering reference (see the script).
    #[serde(default)]
    pub noise_single: Option<f32>,
    /// Relative L1 noise of the multiple-scattering reference.
    #[serde(default)]
    pub noise_multi: Option<f32>,
}

/// The directory of the validation references.
pub fn dir() -> PathBuf {
    crate::repo_root().join("tests/references/validation")
}

/// Reads `scenes.json`.
pub fn load_scenes() -> Result<Scenes, String> {
    let path = dir().join("scenes.json");
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

fn list(v: [f32; 3]) -> String {
    format!("{},{},{}", v[0], v[1], v[2])
}

/// The `still` command line of a scene (after the program name).
pub fn still_flags(all: &Scenes, scene: &Scene, multiple_scattering: bool) -> Vec<String> {
    let density = dir().join(&all.density_file);
    [
        ("--density-file", density.display().to_string()),
        ("--domain-min", list(all.domain_min)),
        ("--domain-max", list(all.domain_max)),
        ("--extinction", all.sigma_t_scale.to_string()),
        ("--albedo", all.albedo.to_string()),
        ("--forward-scattering", all.phase_g.to_string()),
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
    let path = dir().join(format!("{}_{}.exr", scene.name, if multiple_scattering { "multi" } else { "single" }));
    LinearImage::read_exr(&path).map_err(|e| format!("{}: {e} (render it with tools/reference/)", path.display()))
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
