//! Renders a still of the clouds to PNG (tonemapped sRGB) and/or EXR (linear radiance).
//!
//! ```text
//! cargo run --release --example still                     # clouds.png + clouds.exr
//! cargo run --release --example still -- --out sky.exr --sun-dir 0.3,0.2,1 --seed 7
//! cargo run --release --example still -- --print-preset > my.ron
//! cargo run --release --example still -- --preset my.ron
//! ```

use clap::Parser;
use cloudscape::{HeadlessGpu, LightKind, Preset, Renderer, RendererDescriptor};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(about = "Render volumetric clouds to a PNG and/or a linear EXR")]
struct Args {
    /// Image width in pixels.
    #[arg(long, default_value_t = 1280)]
    width: u32,
    /// Image height in pixels.
    #[arg(long, default_value_t = 720)]
    height: u32,
    /// Preset file (RON); every parameter not given on the command line comes from it.
    #[arg(long)]
    preset: Option<PathBuf>,
    /// Write the full preset (defaults, or --preset, with the flags applied) to stdout and exit.
    #[arg(long)]
    print_preset: bool,
    /// Output file: .png (tonemapped sRGB) or .exr (linear radiance). Default: clouds.png and clouds.exr.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Camera position x,y,z in meters.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    camera_pos: Option<[f32; 3]>,
    /// Camera target x,y,z in meters.
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    camera_target: Option<[f32; 3]>,
    /// Vertical field of view in degrees.
    #[arg(long)]
    fov: Option<f32>,
    /// Direction from the scene toward the sun, x,y,z (normalized; zero is refused).
    #[arg(long, value_parser = parse_vec3, allow_hyphen_values = true)]
    sun_dir: Option<[f32; 3]>,
    /// Noise seed of the density volume.
    #[arg(long)]
    seed: Option<u32>,
}

fn parse_vec3(s: &str) -> Result<[f32; 3], String> {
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

fn build_preset(args: &Args) -> Result<Preset, String> {
    let mut preset = match &args.preset {
        Some(path) => Preset::load(path).map_err(|e| e.to_string())?,
        None => Preset::default(),
    };
    if let Some(p) = args.camera_pos {
        preset.camera.position = p;
    }
    if let Some(t) = args.camera_target {
        preset.camera.target = t;
    }
    if let Some(f) = args.fov {
        preset.camera.fov_y_degrees = f;
    }
    if let Some(seed) = args.seed {
        preset.density.seed = seed;
    }
    if let Some(dir) = args.sun_dir {
        let dir = cloudscape::preset::normalize(dir).ok_or("--sun-dir must not be the zero vector")?;
        match preset.lights.iter_mut().find(|l| matches!(l.kind, LightKind::Directional { .. })) {
            Some(sun) => sun.kind = LightKind::Directional { direction: dir },
            None => preset.lights.push(cloudscape::Light::directional(dir, [1.0, 0.95, 0.88], 10.0)),
        }
    }
    preset.validate().map_err(|e| e.to_string())?;
    Ok(preset)
}

fn run(args: Args) -> Result<(), String> {
    let preset = build_preset(&args)?;
    if args.print_preset {
        println!("{}", preset.to_ron());
        return Ok(());
    }
    let outputs: Vec<PathBuf> = match &args.out {
        Some(p) => {
            let ext = p.extension().and_then(|e| e.to_str()).unwrap_or("").to_lowercase();
            if ext != "png" && ext != "exr" {
                return Err(format!("--out {}: the extension must be .png or .exr", p.display()));
            }
            vec![p.clone()]
        }
        None => vec!["clouds.png".into(), "clouds.exr".into()],
    };
    let gpu = HeadlessGpu::new().map_err(|e| e.to_string())?;
    println!("adapter: {}", gpu.adapter_description());
    let desc = RendererDescriptor { width: args.width, height: args.height };
    let mut renderer = Renderer::new(&gpu.device, &gpu.queue, &preset, &desc).map_err(|e| e.to_string())?;
    let density_ms = renderer.regenerate_density(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?;
    let t = renderer.render(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?;
    let fmt = |v: Option<f64>| v.map_or("n/a (no timestamp queries)".to_string(), |ms| format!("{ms:.2} ms"));
    let v = preset.quality.volume_size;
    println!("size: {}x{}, volume {}x{}x{}", args.width, args.height, v[0], v[1], v[2]);
    println!("density  : {density_ms:.2} ms (CPU wall time, submit to finish)");
    println!("gbuffer  : {}", fmt(t.gbuffer_ms));
    println!("clouds   : {}", fmt(t.clouds_ms));
    println!("tonemap  : {}", fmt(t.tonemap_ms));
    println!("frame cpu: {:.2} ms (G-buffer, clouds and tonemap, submit to finish)", t.cpu_ms);
    for out in outputs {
        let is_exr = out.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case("exr"));
        if is_exr {
            let hdr = renderer.read_hdr(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?;
            hdr.write_exr(&out).map_err(|e| e.to_string())?;
        } else {
            let ldr = renderer.read_ldr(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?;
            cloudscape::image_io::write_png(&out, args.width, args.height, &ldr).map_err(|e| e.to_string())?;
        }
        println!("wrote {}", out.display());
    }
    Ok(())
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
