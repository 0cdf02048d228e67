//! Compares Cloudscape with the Mitsuba 3 references of `tests/references/validation/`
//! (see `tools/reference/`), prints the mean relative errors as a markdown table, and writes a
//! side-by-side picture. `--sweep` searches the multiple-scattering factors that fit the
//! path-traced images best (how the defaults were chosen).
//!
//! ```text
//! cargo run --release --example validate                       # the table, target/validation/
//! cargo run --release --example validate -- --picture docs/validation.png
//! cargo run --release --example validate -- --sweep
//! ```

use clap::Parser;
use cloudscape::{HeadlessGpu, LinearImage, MultipleScattering, Preset, Renderer, RendererDescriptor};
use cloudscape_suite::cli::exit_on_error;
use cloudscape_suite::validation::{load_scenes, mean, preset, reference, relative_error, Scene, Scenes};

#[derive(Parser, Debug)]
#[command(
    version,
    about = "Compare Cloudscape with the path-traced validation references",
    after_help = "Examples:\n  cargo run --release --example validate                       # the table, target/validation/\n  cargo run --release --example validate -- --picture docs/validation.png"
)]
struct Args {
    /// Grid-search the multiple-scattering factors (octaves, contribution, extinction, eccentricity).
    #[arg(long)]
    sweep: bool,
    /// Write a side-by-side picture (ours / Mitsuba, single / multiple scattering) of every scene.
    #[arg(long)]
    picture: Option<std::path::PathBuf>,
    /// Exposure of the picture.
    #[arg(long, default_value_t = 3.0)]
    exposure: f32,
}

struct Case {
    scene: Scene,
    renderer: Renderer,
    preset: Preset,
    ref_single: LinearImage,
    ref_multi: LinearImage,
}

fn render(gpu: &HeadlessGpu, case: &mut Case, ms: &MultipleScattering) -> Result<LinearImage, String> {
    let mut p = case.preset.clone();
    p.lighting.multiple_scattering = ms.clone();
    case.renderer.set_preset(&gpu.device, &gpu.queue, &p).map_err(|e| e.to_string())?;
    case.renderer.render(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?;
    case.renderer.read_hdr(&gpu.device, &gpu.queue).map_err(|e| e.to_string())
}

fn cases(gpu: &HeadlessGpu, all: &Scenes) -> Result<Vec<Case>, String> {
    all.scenes
        .iter()
        .map(|scene| {
            let preset = preset(all, scene, true)?;
            let desc = RendererDescriptor::new(all.width, all.height);
            let renderer = Renderer::new(&gpu.device, &gpu.queue, &preset, &desc).map_err(|e| e.to_string())?;
            Ok(Case {
                scene: scene.clone(),
                renderer,
                preset,
                ref_single: reference(scene, false)?,
                ref_multi: reference(scene, true)?,
            })
        })
        .collect()
}

fn sweep(gpu: &HeadlessGpu, cases: &mut [Case]) -> Result<(), String> {
    let mut results = Vec::new();
    // A coarse search (octaves 2-4, a 0.4-0.8, b 0.2-0.6, c 0.2 and 0.5) found the best fit near
    // 3 octaves, a = b = 0.4, c = 0.5; this refines it.
    for octaves in [3u32] {
        for contribution in [0.35f32, 0.4, 0.45] {
            for extinction in [0.35f32, 0.4, 0.45] {
                for eccentricity in [0.4f32, 0.5, 0.6, 0.7] {
                    let ms = MultipleScattering { octaves, contribution, extinction, eccentricity };
                    let mut errors = Vec::new();
                    for case in cases.iter_mut() {
                        let img = render(gpu, case, &ms)?;
                        errors.push(relative_error(&img, &case.ref_multi));
                    }
                    let worst = errors.iter().copied().fold(0.0, f32::max);
                    let mean = errors.iter().sum::<f32>() / errors.len() as f32;
                    println!("{ms:?}: {errors:.4?} mean {mean:.4} worst {worst:.4}");
                    results.push((mean, worst, ms));
                }
            }
        }
    }
    results.sort_by(|a, b| a.0.total_cmp(&b.0));
    println!("best by mean error:");
    for (mean, worst, ms) in results.iter().take(8) {
        println!("  {ms:?}: mean {mean:.4}, worst {worst:.4}");
    }
    Ok(())
}

fn main() -> std::process::ExitCode {
    cloudscape_suite::cli::init_logging();
    let args = Args::parse();
    exit_on_error((|| {
        let all = load_scenes()?;
        let gpu = HeadlessGpu::new().map_err(|e| e.to_string())?;
        println!("adapter: {}", gpu.adapter_description());
        let mut cases = cases(&gpu, &all)?;
        if args.sweep {
            return sweep(&gpu, &mut cases);
        }
        let out = cloudscape_suite::repo_root().join("target/validation");
        std::fs::create_dir_all(&out).map_err(|e| e.to_string())?;
        println!("| scene | single scattering | multiple scattering | single scattering only vs path-traced | reference noise (single / multi) |");
        println!("|---|---|---|---|---|");
        let (w, h) = (all.width as usize, all.height as usize);
        let mut rows: Vec<Vec<u8>> = Vec::new();
        for case in &mut cases {
            let single = render(&gpu, case, &MultipleScattering::off())?;
            let multi = render(&gpu, case, &MultipleScattering::on())?;
            let e_single = relative_error(&single, &case.ref_single);
            let e_multi = relative_error(&multi, &case.ref_multi);
            let e_only = relative_error(&single, &case.ref_multi);
            let noise = |n: Option<f32>| n.map_or("?".to_string(), |n| format!("{:.1}%", n * 100.0));
            println!(
                "| {} | {:.1}% | {:.1}% | {:.1}% | {} / {} |",
                case.scene.name,
                e_single * 100.0,
                e_multi * 100.0,
                e_only * 100.0,
                noise(case.scene.noise_single),
                noise(case.scene.noise_multi)
            );
            println!(
                "<!-- {}: mean radiance ours/ref: single {:.5}/{:.5}, multi {:.5}/{:.5} -->",
                case.scene.name,
                mean(&single),
                mean(&case.ref_single),
                mean(&multi),
                mean(&case.ref_multi)
            );
            for (img, tag) in [(&single, "ours_single"), (&multi, "ours_multi")] {
                img.write_exr(out.join(format!("{}_{tag}.exr", case.scene.name))).map_err(|e| e.to_string())?;
            }
            // One row of the picture: ours single, Mitsuba single, ours multi, Mitsuba multi.
            let tiles = [&single, &case.ref_single, &multi, &case.ref_multi]
                .map(|i| cloudscape::tonemap_image(&i.pixels, args.exposure));
            for y in 0..h {
                let mut row = Vec::with_capacity(4 * w * 4);
                for t in &tiles {
                    row.extend_from_slice(&t[y * w * 4..(y + 1) * w * 4]);
                }
                rows.push(row);
            }
        }
        if let Some(path) = &args.picture {
            let rgba: Vec<u8> = rows.concat();
            cloudscape::write_png(path, 4 * all.width, rows.len() as u32, &rgba).map_err(|e| e.to_string())?;
            println!("wrote {}", path.display());
        }
        Ok(())
    })())
}
