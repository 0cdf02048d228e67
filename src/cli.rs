//! The command-line flags shared by the still renderers (`still`, `gltf_scene`, `terrain`),
//! and the render-and-write step they share.

use clap::Args;
use cloudscape::{
    HeadlessGpu, LightKind, LightingMode, MultipleScattering, Preset, QualityLevel, QualityParams, Renderer,
    RendererDescriptor, SkyModel,
};
use std::path::PathBuf;

/// Flags of every still renderer.
#[derive(Args, Debug, Clone)]
pub struct StillArgs {
    /// Image width in pixels.
    #[arg(long, default_value_t = 1280, value_name = "PIXELS")]
    pub width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 720, value_name = "PIXELS")]
    pub height: u32,
    /// Preset file (RON); every parameter not given on the command line comes from it.
    #[arg(long, value_name = "FILE.ron")]
    pub preset: Option<PathBuf>,
    /// Start from a built-in preset: default, report-above, report-below, stormy, physical,
    /// sunset, physical-below.
    #[arg(long, conflicts_with = "preset", value_name = "KEY")]
    pub builtin: Option<String>,
    /// Write the full preset (with the flags applied) to stdout and exit.
    #[arg(long)]
    pub print_preset: bool,
    /// Output file: .png (tonemapped sRGB) or .exr (linear radiance). Default: NAME.png and NAME.exr.
    #[arg(long, value_name = "PATH")]
    pub out: Option<PathBuf>,
    /// Camera position (`camera.position`) in meters.
    #[arg(long = "camera-position", alias = "camera-pos", value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub camera_pos: Option<[f32; 3]>,
    /// Camera target (`camera.target`) in meters.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub camera_target: Option<[f32; 3]>,
    /// Vertical field of view (`camera.fov_y_degrees`) in degrees.
    #[arg(long = "fov-y-degrees", alias = "fov", value_name = "DEGREES")]
    pub fov: Option<f32>,
    /// Direction from the scene toward the sun (normalized; zero is refused).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub sun_dir: Option<[f32; 3]>,
    /// The lights, replacing the preset's (repeat it for several):
    /// `directional:X,Y,Z:R,G,B:INTENSITY` (X,Y,Z toward the light; irradiance) or
    /// `point:X,Y,Z:R,G,B:INTENSITY` (X,Y,Z its position in meters; W/sr).
    #[arg(long = "light", value_name = "KIND:X,Y,Z:R,G,B:INTENSITY", value_parser = parse_light, allow_hyphen_values = true)]
    pub lights: Vec<cloudscape::Light>,
    /// Exposure of the display image (`output.exposure`; the EXR is not scaled).
    #[arg(long, value_name = "SCALE", allow_hyphen_values = true)]
    pub exposure: Option<f32>,
    /// A weather map PNG (square, 8-bit; r coverage, g type, b density): the cloud layers'
    /// (`layer.weather_map`), or the box's (`density.weather_map`) with --box.
    #[arg(long, value_name = "PATH")]
    pub weather_map: Option<PathBuf>,
    /// Noise seed (`density.seed`; the layers' noise and the box's volume).
    #[arg(long, value_name = "N")]
    pub seed: Option<u32>,
    /// Density grid file used as the volume in place of the generated noise: OpenVDB (.vdb:
    /// the grid named "density", else the first float grid; placed by its index-to-world
    /// transform unless --domain-min/--domain-max are given, and the camera framed on it unless
    /// a camera flag is) or NumPy (.npy: float32, C order, indexed `[z][y][x]`; it fills the
    /// domain box).
    #[arg(long, value_name = "PATH")]
    pub density_file: Option<PathBuf>,
    /// Lower corner of the cloud domain (`domain.min`) in meters.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub domain_min: Option<[f32; 3]>,
    /// Upper corner of the cloud domain (`domain.max`) in meters.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3, allow_hyphen_values = true)]
    pub domain_max: Option<[f32; 3]>,
    /// Extinction per meter at density 1 (`lighting.extinction`; the physical lighting mode).
    #[arg(long = "extinction", alias = "sigma-t-scale", value_name = "PER_METER")]
    pub sigma_t_scale: Option<f32>,
    /// Single-scattering albedo (`lighting.albedo`; the physical lighting mode).
    #[arg(long, value_name = "ALBEDO")]
    pub albedo: Option<f32>,
    /// Henyey-Greenstein asymmetry g of a single-lobe phase function
    /// (`lighting.forward_scattering`, with `lobe_blend` 0).
    #[arg(long = "forward-scattering", alias = "phase-g", value_name = "G", allow_hyphen_values = true)]
    pub phase_g: Option<f32>,
    /// Irradiance of the sun (white) on a plane facing it, linear.
    #[arg(long, value_name = "IRRADIANCE")]
    pub sun_irradiance: Option<f32>,
    /// A constant environment of this radiance (`sky.constant_radiance`): the background and
    /// the ambient light, not occluded (0,0,0: a black background); the sky model is off and
    /// no sun disk is drawn.
    #[arg(long = "constant-radiance", alias = "ambient-radiance", value_name = "R,G,B", value_parser = parse_vec3)]
    pub ambient_radiance: Option<[f32; 3]>,
    /// No ground plane.
    #[arg(long)]
    pub no_ground: bool,
    /// Multiple-scattering approximation: on (the octaves' fitted defaults: 3 octaves,
    /// a = b = 0.4, c = 0.5), diffusion (flux-limited diffusion, the box domain) or off
    /// (single scattering).
    #[arg(long, value_name = "on|off|diffusion", value_parser = parse_multiple_scattering)]
    pub multiple_scattering: Option<MultipleScattering>,
    /// Quality: reference (steps fine enough to converge, exact light march), or a level:
    /// low, medium, high, ultra.
    #[arg(long, value_parser = ["reference", "low", "medium", "high", "ultra"])]
    pub quality: Option<String>,
    /// Scale every cloud layer's coverage (`layer.coverage`: 0 = a clear sky, 1 = as in the
    /// preset, up to 2).
    #[arg(long, value_name = "SCALE")]
    pub coverage: Option<f32>,
    /// The animation time of the frame, seconds (the layers' wind and evolution).
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    pub time: Option<f64>,
    /// Draw the density box (`domain`) instead of the sky-wide cloud layers; implied by
    /// --density-file, --domain-min and --domain-max.
    #[arg(long = "box")]
    pub box_domain: bool,
    /// Render an image sequence of N frames (the time advancing 1/FPS a frame from --time) to
    /// --out, whose run of `#` is the frame number (`frames/clouds_####.png`).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub frames: Option<u32>,
    /// Frames per second of the sequence.
    #[arg(long, value_name = "FPS", default_value_t = 30.0, requires = "frames")]
    pub fps: f64,
    /// A camera path (RON: `CameraPath(keys: [(time: 0.0, position: (x, y, z), target: (x, y,
    /// z), fov_y_degrees: 60.0), ...])`), interpolated smoothly through its keys (Catmull–Rom)
    /// at each frame's time.
    #[arg(long, value_name = "FILE.ron")]
    pub camera_path: Option<PathBuf>,
    /// Also write the box's density volume, as generated (or loaded) for this frame, to a NumPy
    /// file (.npy: float32, C order, `[z][y][x]`, voxel centers at `min + (i + 0.5) / n * size`
    /// of the domain box): the input of a path tracer (`tools/reference/`).
    #[arg(long, value_name = "PATH.npy", conflicts_with = "frames")]
    pub write_density: Option<PathBuf>,
    /// With --frames: skip the frames whose file already exists.
    #[arg(long, requires = "frames")]
    pub resume: bool,
    /// With --frames: start at frame K (render K..N-1), for a range of the sequence on one
    /// machine.
    #[arg(long, value_name = "K", default_value_t = 0, requires = "frames")]
    pub first_frame: u32,
}

/// A camera path: keyframes of position, target and field of view at times in seconds.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraPath {
    /// The keys, in increasing time.
    pub keys: Vec<CameraKey>,
}

/// One key of a [`CameraPath`].
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CameraKey {
    /// Seconds.
    pub time: f64,
    /// Eye position, meters.
    pub position: [f32; 3],
    /// Point looked at, meters.
    pub target: [f32; 3],
    /// Vertical field of view, degrees.
    pub fov_y_degrees: f32,
}

impl CameraPath {
    /// Reads and checks a path file (at least one key, finite values, times increasing).
    pub fn load(path: &std::path::Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("--camera-path {}: {e}", path.display()))?;
        let p: CameraPath = ron::from_str(&text).map_err(|e| format!("--camera-path {}: {e}", path.display()))?;
        if p.keys.is_empty() {
            return Err(format!("--camera-path {}: no keys", path.display()));
        }
        for (i, k) in p.keys.iter().enumerate() {
            let finite = k.time.is_finite() && k.position.iter().chain(&k.target).all(|v| v.is_finite());
            if !finite || !(1.0..=170.0).contains(&k.fov_y_degrees) {
                return Err(format!(
                    "--camera-path {}: key {i} has a non-finite value or a bad field of view",
                    path.display()
                ));
            }
            if i > 0 && k.time <= p.keys[i - 1].time {
                return Err(format!("--camera-path {}: key {i}'s time is not after key {}'s", path.display(), i - 1));
            }
        }
        Ok(p)
    }

    /// The camera at time `t`: Catmull–Rom through the keys' positions and targets (so it
    /// passes through every key), linear in the field of view; held before the first key and
    /// after the last.
    pub fn at(&self, t: f64) -> CameraKey {
        let k = &self.keys;
        if k.len() == 1 || t <= k[0].time {
            return CameraKey { time: t, ..k[0] };
        }
        if t >= k[k.len() - 1].time {
            return CameraKey { time: t, ..k[k.len() - 1] };
        }
        let i = k.windows(2).position(|w| t < w[1].time).unwrap_or(k.len() - 2);
        let (a, b) = (k[i], k[i + 1]);
        let (p0, p3) = (k[i.saturating_sub(1)], k[(i + 2).min(k.len() - 1)]);
        let u = ((t - a.time) / (b.time - a.time)) as f32;
        let spline = |v0: [f32; 3], v1: [f32; 3], v2: [f32; 3], v3: [f32; 3]| -> [f32; 3] {
            let (u2, u3) = (u * u, u * u * u);
            std::array::from_fn(|c| {
                0.5 * (2.0 * v1[c]
                    + (v2[c] - v0[c]) * u
                    + (2.0 * v0[c] - 5.0 * v1[c] + 4.0 * v2[c] - v3[c]) * u2
                    + (3.0 * v1[c] - v0[c] - 3.0 * v2[c] + v3[c]) * u3)
            })
        };
        CameraKey {
            time: t,
            position: spline(p0.position, a.position, b.position, p3.position),
            target: spline(p0.target, a.target, b.target, p3.target),
            fov_y_degrees: a.fov_y_degrees + (b.fov_y_degrees - a.fov_y_degrees) * u,
        }
    }
}

/// `pattern` with its run of `#` replaced by `frame`, zero-padded to the run's length.
pub fn frame_path(pattern: &std::path::Path, frame: u32) -> Result<PathBuf, String> {
    let text = pattern.to_string_lossy();
    let start = text.find('#').ok_or_else(|| {
        format!(
            "--out {}: a sequence needs a run of # for the frame number (frames/clouds_####.png)",
            pattern.display()
        )
    })?;
    let len = text[start..].chars().take_while(|&c| c == '#').count();
    Ok(PathBuf::from(format!("{}{frame:0len$}{}", &text[..start], &text[start + len..])))
}

/// Parses `directional:X,Y,Z:R,G,B:INTENSITY` or `point:X,Y,Z:R,G,B:INTENSITY`.
pub fn parse_light(s: &str) -> Result<cloudscape::Light, String> {
    let parts: Vec<&str> = s.split(':').collect();
    let [kind, xyz, rgb, intensity] = parts[..] else {
        return Err(format!("{s:?}: expected KIND:X,Y,Z:R,G,B:INTENSITY (KIND directional or point)"));
    };
    let xyz = parse_vec3(xyz)?;
    let rgb = parse_vec3(rgb)?;
    let intensity: f32 = intensity.parse().map_err(|e| format!("intensity {intensity:?}: {e}"))?;
    if !(intensity.is_finite() && intensity >= 0.0) {
        return Err(format!("intensity {intensity}: expected a finite number >= 0"));
    }
    match kind.to_ascii_lowercase().as_str() {
        "directional" => {
            let dir = cloudscape::normalize(xyz).ok_or("a directional light's direction must not be zero")?;
            Ok(cloudscape::Light::directional(dir, rgb, intensity))
        }
        "point" => Ok(cloudscape::Light::point(xyz, rgb, intensity)),
        other => Err(format!("{other:?}: the kind is directional or point")),
    }
}

/// Why the multiple-scattering model asked for does not run, if so: diffusion is solved in the
/// box domain, and the cloud layers use the octave fields instead.
pub fn multiple_scattering_note(preset: &Preset) -> Option<&'static str> {
    let diffusion = preset.lighting.multiple_scattering.model == cloudscape::MultipleScatteringModel::Diffusion;
    (diffusion && preset.layer.enabled).then_some(
        "--multiple-scattering diffusion runs in the box domain (--box); the cloud layers use the octaves instead",
    )
}

/// `on` (the octaves' defaults), `off` or `diffusion`.
pub fn parse_multiple_scattering(s: &str) -> Result<MultipleScattering, String> {
    match s.to_ascii_lowercase().as_str() {
        "diffusion" => Ok(MultipleScattering::diffusion()),
        _ => parse_on_off(s)
            .map(|on| if on { MultipleScattering::on() } else { MultipleScattering::off() })
            .map_err(|_| format!("expected on, off or diffusion, got {s:?}")),
    }
}

/// Parses `on` or `off`.
pub fn parse_on_off(s: &str) -> Result<bool, String> {
    match s.to_ascii_lowercase().as_str() {
        "on" | "true" | "1" => Ok(true),
        "off" | "false" | "0" => Ok(false),
        _ => Err(format!("expected on or off, got {s:?}")),
    }
}

/// The reference quality of `--quality reference` for a domain: enough view and light steps
/// for the march to converge (about 3 m steps per 1000 m of domain, the exact light march over
/// the whole domain), no early termination to speak of, no jitter (deterministic).
pub fn reference_quality(quality: &QualityParams, domain: &cloudscape::Domain) -> QualityParams {
    let s = domain.size();
    let diagonal = (s[0] * s[0] + s[1] * s[1] + s[2] * s[2]).sqrt();
    QualityParams {
        primary_steps: REFERENCE_PRIMARY_STEPS,
        light_steps: REFERENCE_LIGHT_STEPS,
        light_march_distance: diagonal.max(1.0),
        jitter: 0.0,
        transmittance_cutoff: 1.0e-4,
        // Lossless: the samples taken are those without it.
        empty_space_skipping: true,
        ..quality.clone().reference()
    }
}

/// View-ray samples of [`reference_quality`]. Together with [`REFERENCE_LIGHT_STEPS`] it stays
/// under lavapipe's cap on loop iterations (gallivm's `LP_MAX_TGSI_LOOP_ITERATIONS`, 65535 per
/// invocation; here the light loop's iterations add up over the view ray, as observed): 768
/// view x 192 light steps exceed it for the rays through the validation blob's core, which then
/// come out up to 20% too dark. GPUs have no such cap.
pub const REFERENCE_PRIMARY_STEPS: u32 = 384;
/// Light-ray samples of [`reference_quality`].
pub const REFERENCE_LIGHT_STEPS: u32 = 96;

/// Parses `x,y,z` into three finite floats.
pub fn parse_vec3(s: &str) -> Result<[f32; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!("expected x,y,z (three comma-separated numbers), got {s:?}"));
    }
    let mut v = [0.0f32; 3];
    for (slot, part) in v.iter_mut().zip(&parts) {
        *slot = part.parse::<f32>().map_err(|e| format!("{part:?}: {e}"))?;
        if !slot.is_finite() {
            return Err(format!("{part:?} is not a finite number"));
        }
    }
    Ok(v)
}

impl StillArgs {
    /// The starting preset: `--preset FILE`, or `default`.
    pub fn base_preset(&self, default: Preset) -> Result<Preset, String> {
        if let Some(name) = &self.builtin {
            return cloudscape::builtin_preset(name).ok_or_else(|| {
                format!(
                    "--builtin {name}: no built-in preset of that key (or several match); the keys are: {}",
                    cloudscape::BUILTIN_KEYS.join(", ")
                )
            });
        }
        match &self.preset {
            Some(path) => Preset::load(path).map_err(|e| e.to_string()),
            None => Ok(default),
        }
    }

    /// Applies the camera, sun and seed flags, then validates.
    pub fn apply(&self, mut preset: Preset) -> Result<Preset, String> {
        if let Some(p) = self.camera_pos {
            preset.camera.position = p;
        }
        if let Some(t) = self.camera_target {
            preset.camera.target = t;
        }
        if let Some(f) = self.fov {
            preset.camera.fov_y_degrees = f;
        }
        if let Some(seed) = self.seed {
            preset.density.seed = seed;
        }
        if let Some(path) = &self.density_file {
            preset.density.file = Some(path.clone());
            // A .vdb carries its placement: its box becomes the domain unless one is given,
            // and the camera looks at it unless one is given.
            if self.domain_min.is_none() && self.domain_max.is_none() {
                let grid = cloudscape::DensityGrid::load(path).map_err(|e| format!("--density-file: {e}"))?;
                if let Some(bounds) = grid.domain() {
                    preset.domain = bounds;
                    if self.camera_pos.is_none() && self.camera_target.is_none() && self.camera_path.is_none() {
                        frame_camera(&mut preset.camera, &bounds);
                    }
                }
            }
        }
        if let Some(v) = self.domain_min {
            preset.domain.min = v;
        }
        if let Some(v) = self.domain_max {
            preset.domain.max = v;
        }
        if self.box_domain || self.density_file.is_some() || self.domain_min.is_some() || self.domain_max.is_some() {
            preset.layer.enabled = false;
        }
        if let Some(c) = self.coverage {
            if !(0.0..=2.0).contains(&c) {
                return Err(format!("--coverage {c}: expected a scale in 0..=2 (0 = a clear sky)"));
            }
            preset.layer.coverage = c;
        }
        if let Some(t) = self.time {
            if !t.is_finite() {
                return Err(format!("--time {t}: expected a finite number of seconds"));
            }
        }
        if let Some(s) = self.sigma_t_scale {
            preset.lighting.mode = LightingMode::Physical;
            preset.lighting.extinction = s;
        }
        if let Some(a) = self.albedo {
            preset.lighting.mode = LightingMode::Physical;
            preset.lighting.albedo = a;
        }
        if let Some(g) = self.phase_g {
            preset.lighting.forward_scattering = g;
            preset.lighting.lobe_blend = 0.0;
        }
        if let Some(rgb) = self.ambient_radiance {
            preset.sky.model = SkyModel::Constant;
            preset.sky.constant_radiance = rgb;
            preset.lighting.ambient_strength = 1.0;
            preset.lighting.ambient_occlusion = 0.0;
        }
        if self.no_ground {
            preset.scene.ground = false;
        }
        if let Some(ms) = &self.multiple_scattering {
            preset.lighting.multiple_scattering = ms.clone();
        }
        if let Some(dir) = self.sun_dir {
            let dir = cloudscape::normalize(dir).ok_or("--sun-dir must not be the zero vector")?;
            match preset.sun().map(|s| s.index) {
                Some(i) => preset.lights[i].kind = LightKind::Directional { direction: dir },
                None => preset.lights.push(cloudscape::Light::directional(dir, [1.0, 0.95, 0.88], 14.0)),
            }
        }
        if !self.lights.is_empty() {
            preset.lights = self.lights.clone();
        }
        if let Some(e) = self.exposure {
            preset.output.exposure = e;
        }
        if let Some(path) = &self.weather_map {
            if preset.layer.enabled {
                preset.layer.weather_map = Some(path.clone());
            } else {
                preset.density.weather_map = Some(path.clone());
            }
        }
        if let Some(e) = self.sun_irradiance {
            match preset.sun().map(|s| s.index) {
                Some(i) => {
                    preset.lights[i].intensity = e;
                    preset.lights[i].color = [1.0; 3];
                }
                None => return Err("--sun-irradiance: the preset has no directional light (add --sun-dir)".into()),
            }
        }
        match self.quality.as_deref() {
            Some("reference") => preset.quality = reference_quality(&preset.quality, &preset.domain),
            Some(level) => {
                let level = QualityLevel::ALL
                    .into_iter()
                    .find(|l| l.name().eq_ignore_ascii_case(level))
                    .ok_or_else(|| format!("--quality {level}: unknown level"))?;
                // The level as it is, its temporal subset included: Low and Medium converge
                // over several frames (`Renderer::render_converged`), as tests/quality_accuracy.rs measures
                // them (one frame of them would be a sixteenth or a quarter of the image).
                preset.quality =
                    QualityParams { shadow_map_resolution: preset.quality.shadow_map_resolution, ..level.params() };
            }
            None => {}
        }
        preset.validate().map_err(|e| e.to_string())?;
        if let Some(note) = self.multiple_scattering.as_ref().and_then(|_| multiple_scattering_note(&preset)) {
            eprintln!("warning: {note}");
        }
        Ok(preset)
    }

    /// Prints the preset (with `--print-preset`) or renders it and writes the outputs
    /// (`--out`, or `NAME.png` and `NAME.exr`), printing the adapter and the time per pass;
    /// with `--frames`, the image sequence.
    pub fn render(&self, preset: &Preset, name: &str) -> Result<(), String> {
        if self.print_preset {
            println!("{}", preset.to_ron());
            return Ok(());
        }
        if let Some(frames) = self.frames {
            return self.render_sequence(preset, frames);
        }
        let outputs: Vec<PathBuf> = match &self.out {
            Some(p) => {
                let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("").to_lowercase();
                if ext != "png" && ext != "exr" {
                    return Err(format!("--out {}: the extension must be .png or .exr", p.display()));
                }
                vec![p.clone()]
            }
            None => vec![format!("{name}.png").into(), format!("{name}.exr").into()],
        };
        let gpu = HeadlessGpu::new().map_err(|e| e.to_string())?;
        println!("adapter: {}", gpu.adapter_description());
        let desc = RendererDescriptor::new(self.width, self.height);
        let mut renderer = Renderer::new(&gpu.device, &gpu.queue, preset, &desc).map_err(|e| e.to_string())?;
        renderer.set_time(self.time.unwrap_or(0.0));
        // Long jobs show a progress bar (on a terminal): a large volume's bake slab by slab, and
        // the frames of a converging or reference-quality still.
        let voxels = renderer.density_pass().size().iter().map(|&s| s as u64).product::<u64>();
        let density_ms = if !preset.layer.enabled && voxels >= 1 << 21 {
            let bar = progress_bar(0, "density slabs");
            let ms = renderer
                .regenerate_density_with_progress(&gpu.device, &gpu.queue, &mut |done, total| {
                    bar.set_length(total as u64);
                    bar.set_position(done as u64);
                })
                .map_err(|e| e.to_string())?;
            bar.finish_and_clear();
            ms
        } else {
            renderer.regenerate_density(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?
        };
        // With a temporal subset the view converges over several frames (`render_converged`;
        // the timings are the last frame's).
        let frames = preset.quality.converged_frames_every_pixel();
        let bar =
            (frames > 1 || self.quality.as_deref() == Some("reference")).then(|| progress_bar(frames as u64, "frames"));
        let t = renderer
            .render_converged(&gpu.device, &gpu.queue, &mut |done, _| {
                bar.iter().for_each(|b| b.set_position(done as u64))
            })
            .map_err(|e| e.to_string())?;
        if let Some(b) = bar {
            b.finish_and_clear();
        }
        if let Some(path) = &self.write_density {
            if preset.layer.enabled {
                return Err("--write-density: the cloud layers have no density box; add --box".into());
            }
            let grid = renderer.read_density_grid(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?;
            std::fs::write(path, grid.to_npy()).map_err(|e| format!("--write-density {}: {e}", path.display()))?;
            let [x, y, z] = grid.size;
            println!(
                "wrote {} ({x}x{y}x{z} voxels over {:?}..{:?} m)",
                path.display(),
                preset.domain.min,
                preset.domain.max
            );
        }
        let fmt = |v: Option<f64>| v.map_or("n/a".to_string(), |ms| format!("{ms:.2} ms"));
        let v = renderer.density_pass().size();
        println!("size: {}x{}, volume {}x{}x{}", self.width, self.height, v[0], v[1], v[2]);
        let what = if preset.layer.enabled { "layer noise bake" } else { "density" };
        println!("{what:9}: {density_ms:.2} ms (CPU wall time, submit to finish)");
        println!("gbuffer  : {}", fmt(t.gbuffer_ms));
        println!("shadow   : {}", fmt(t.shadow_ms));
        println!("clouds   : {}", fmt(t.clouds_ms));
        println!("composite: {} (resolve, upscale, composite and tonemap)", fmt(t.upscale_ms));
        println!("frame cpu: {:.2} ms (G-buffer, shadow, clouds and composite, submit to finish)", t.cpu_ms);
        for out in outputs {
            let is_exr = out.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("exr"));
            if is_exr {
                let hdr = renderer.read_hdr(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?;
                hdr.write_exr(&out).map_err(|e| e.to_string())?;
            } else {
                let ldr = renderer.read_ldr(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?;
                cloudscape::write_png(&out, self.width, self.height, &ldr).map_err(|e| e.to_string())?;
            }
            println!("wrote {}", out.display());
        }
        Ok(())
    }
}

impl StillArgs {
    /// The image sequence: frame k at time `--time + k / fps` (and the camera path's camera),
    /// each rendered from the same state whatever was rendered before it (the history reset,
    /// an animated box regenerated at the frame's time), so that frames split across machines
    /// as independent ranges. Ctrl+C finishes the current frame and stops; `--resume` skips
    /// the frames already written.
    fn render_sequence(&self, preset: &Preset, frames: u32) -> Result<(), String> {
        let pattern = self.out.clone().ok_or("--frames needs --out with a run of # (frames/clouds_####.png)")?;
        frame_path(&pattern, 0)?;
        let ext = pattern.extension().and_then(|e| e.to_str()).unwrap_or("").to_lowercase();
        if ext != "png" && ext != "exr" {
            return Err(format!("--out {}: the extension must be .png or .exr", pattern.display()));
        }
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(format!("--fps {}: expected a positive number of frames per second", self.fps));
        }
        let path = self.camera_path.as_deref().map(CameraPath::load).transpose()?;
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        {
            let stop = stop.clone();
            // A second handler (tests that render several sequences) keeps the first.
            ctrlc::set_handler(move || stop.store(true, std::sync::atomic::Ordering::SeqCst)).ok();
        }
        let gpu = HeadlessGpu::new().map_err(|e| e.to_string())?;
        let desc = RendererDescriptor::new(self.width, self.height);
        let mut renderer = Renderer::new(&gpu.device, &gpu.queue, preset, &desc).map_err(|e| e.to_string())?;
        if self.first_frame >= frames {
            return Err(format!("--first-frame {}: the sequence has {frames} frames", self.first_frame));
        }
        let bar = progress_bar((frames - self.first_frame) as u64, "frames");
        let start = self.time.unwrap_or(0.0);
        let mut written = 0;
        for k in self.first_frame..frames {
            if stop.load(std::sync::atomic::Ordering::SeqCst) {
                bar.abandon_with_message(format!("stopped after frame {}", k.saturating_sub(1)));
                return Ok(());
            }
            let out = frame_path(&pattern, k)?;
            if self.resume && out.exists() {
                bar.inc(1);
                continue;
            }
            let t = start + k as f64 / self.fps;
            let mut p = preset.clone();
            if let Some(path) = &path {
                let c = path.at(t);
                p.camera.position = c.position;
                p.camera.target = c.target;
                p.camera.fov_y_degrees = c.fov_y_degrees;
            }
            renderer.set_preset(&gpu.device, &gpu.queue, &p).map_err(|e| format!("frame {k}: {e}"))?;
            renderer.set_time(t);
            renderer.reset_history();
            if !p.layer.enabled && p.animation.is_animated() {
                renderer.regenerate_density(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?;
            }
            renderer.render_converged(&gpu.device, &gpu.queue, &mut |_, _| ()).map_err(|e| e.to_string())?;
            if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            }
            // Written beside its name and renamed when whole: a frame cut off by a kill is
            // never taken as done by --resume.
            let partial = out.with_extension(format!("partial.{ext}"));
            if ext == "exr" {
                let hdr = renderer.read_hdr(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?;
                hdr.write_exr(&partial).map_err(|e| e.to_string())?;
            } else {
                let ldr = renderer.read_ldr(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?;
                cloudscape::write_png(&partial, self.width, self.height, &ldr).map_err(|e| e.to_string())?;
            }
            std::fs::rename(&partial, &out).map_err(|e| format!("{}: {e}", out.display()))?;
            written += 1;
            bar.inc(1);
        }
        bar.finish_with_message(format!("{written} frames written"));
        println!("wrote {written} frames to {}", pattern.display());
        Ok(())
    }
}

/// Installs the binaries' logger: warnings (the library's notes on what it changes or drops:
/// glTF features it does not read, accelerations turned off on wgpu's GL backend, step counts
/// past lavapipe's loop cap) go to stderr; `RUST_LOG` chooses another level.
pub fn init_logging() {
    let env = env_logger::Env::default().default_filter_or("warn");
    // A second call (tests that run several mains) keeps the first logger.
    env_logger::Builder::from_env(env).format_timestamp(None).try_init().ok();
}

/// Runs `f` and turns an error into a message and exit code 1.
pub fn exit_on_error(result: Result<(), String>) -> std::process::ExitCode {
    match result {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// A progress bar with an ETA for `len` steps of a long job (on stderr; hidden when stderr is
/// not a terminal).
pub fn progress_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let bar = indicatif::ProgressBar::new(len);
    let style = indicatif::ProgressStyle::with_template("{msg} {wide_bar} {pos}/{len} ({elapsed}, ETA {eta})")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    bar.set_style(style);
    bar.set_message(what.to_string());
    bar
}

/// Points `camera` at the middle of `domain` from the front (+z), a little above, far enough
/// that the whole box fits the vertical field of view, with near and far planes to match.
pub fn frame_camera(camera: &mut cloudscape::CameraParams, domain: &cloudscape::Domain) {
    let size = domain.size();
    let center = [0, 1, 2].map(|a| 0.5 * (domain.min[a] + domain.max[a]));
    let radius = 0.5 * (size[0] * size[0] + size[1] * size[1] + size[2] * size[2]).sqrt();
    let half_fov = (camera.fov_y_degrees.clamp(10.0, 120.0) * 0.5).to_radians();
    let distance = radius / half_fov.sin() * 1.1;
    let dir = glam::Vec3::new(0.25, 0.2, 1.0).normalize() * distance;
    camera.target = center;
    camera.position = [center[0] + dir.x, center[1] + dir.y, center[2] + dir.z];
    camera.near = (distance - radius).max(distance * 1e-3) * 0.5;
    camera.far = (distance + radius) * 2.0;
}

/// The preset `still` renders for these flags (after the program name), as
/// `examples/still.rs` builds it: the default preset, then the flags.
pub fn still_preset(flags: &[String]) -> Result<Preset, String> {
    #[derive(clap::Parser)]
    struct Command {
        #[command(flatten)]
        still: StillArgs,
    }
    let args =
        <Command as clap::Parser>::try_parse_from(std::iter::once("still".to_string()).chain(flags.iter().cloned()))
            .map_err(|e| e.to_string())?
            .still;
    args.apply(args.base_preset(Preset::default())?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn diffusion_over_the_layers_is_noted_and_in_the_box_not() {
        let mut p = Preset::default();
        p.lighting.multiple_scattering = MultipleScattering::diffusion();
        p.layer.enabled = true;
        assert!(multiple_scattering_note(&p).is_some_and(|n| n.contains("--box")));
        p.layer.enabled = false;
        assert_eq!(multiple_scattering_note(&p), None);
        p.layer.enabled = true;
        p.lighting.multiple_scattering = MultipleScattering::on();
        assert_eq!(multiple_scattering_note(&p), None);
    }

    #[test]
    fn the_multiple_scattering_flag_takes_on_off_or_diffusion_and_names_them() {
        assert_eq!(parse_multiple_scattering("Diffusion").unwrap(), MultipleScattering::diffusion());
        assert_eq!(parse_multiple_scattering("on").unwrap(), MultipleScattering::on());
        assert_eq!(parse_multiple_scattering("off").unwrap(), MultipleScattering::off());
        let e = parse_multiple_scattering("foo").unwrap_err();
        assert!(e.contains("on, off or diffusion") && e.contains("foo"), "{e}");
    }
}
