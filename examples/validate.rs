//! Compares Cloudscape with the Mitsuba 3 references (see `tools/reference/`): the in-sample
//! set of `tests/references/validation/` (the blob the multiple-scattering constants were
//! fitted on) and the hold-out set of `tests/references/holdout/` (issue 15: clouds no constant
//! was fitted to). It prints the mean relative errors as a markdown table, with each set's
//! mean, and writes a side-by-side picture. By default it measures both multiple-scattering
//! models (the fitted octaves and flux-limited diffusion); `--ms`, repeated, picks the models;
//! `--sweep` searches the octave factors that fit the in-sample images best (how the defaults
//! were chosen).
//!
//! ```text
//! cargo run --release --example validate                       # the table, target/validation/
//! cargo run --release --example validate -- --set holdout --picture docs/validation.png
//! cargo run --release --example validate -- --set holdout --ms 8,0.5,0.5,0.5
//! cargo run --release --example validate -- --ms diffusion --ms 3,0.4,0.4,0.5
//! cargo run --release --example validate -- --sweep
//! ```

use clap::Parser;
use cloudscape::{
    HeadlessGpu, LinearImage, MultipleScattering, MultipleScatteringModel, Preset, Renderer, RendererDescriptor,
};
use cloudscape_suite::cli::exit_on_error;
use cloudscape_suite::validation::{
    downsample, load_holdout, load_scenes, mean, preset, reference, relative_error, Scene, Scenes, SUPERSAMPLE,
};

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
    /// Write a side-by-side picture of every scene: ours and Mitsuba's single scattering, ours
    /// with each multiple-scattering model, Mitsuba's all orders.
    #[arg(long)]
    picture: Option<std::path::PathBuf>,
    /// Exposure of the picture.
    #[arg(long, default_value_t = 3.0)]
    exposure: f32,
    /// A directory of references of your own (a `scenes.json` as `tools/reference/` writes it,
    /// and its files), measured in place of --set.
    #[arg(long, value_name = "DIR")]
    dir: Option<std::path::PathBuf>,
    /// Which references: `validation` (in-sample), `holdout`, or `both`.
    #[arg(long, default_value = "both", value_parser = ["validation", "holdout", "both"])]
    set: String,
    /// A multiple-scattering model to measure, repeatable: `OCTAVES,A,B,C` (octave count,
    /// contribution, extinction, eccentricity factors; the fitted default is `3,0.4,0.4,0.5`),
    /// or `diffusion` (flux-limited diffusion). Without it: the default octaves and diffusion.
    #[arg(long, value_name = "OCTAVES,A,B,C|diffusion", value_parser = parse_ms)]
    ms: Vec<MultipleScattering>,
    /// Experiment (octave models): scale the octaves' extinction factor by (kappa / kappa_fit)^(1/(N-1)), kappa
    /// the diffusion decay sqrt(3 (1 - albedo) (1 - albedo g)) of the scene's medium.
    #[arg(long)]
    kappa_scale: Option<f32>,
    /// Experiment (octave models): scale the contribution factor by (albedo / 0.99)^X.
    #[arg(long)]
    albedo_power: Option<f32>,
    /// The octave models' `similarity` (0 = Wrenninge's fixed octaves, 1 = carried to each medium).
    #[arg(long)]
    similarity: Option<f32>,
}

fn kappa(albedo: f32, g: f32) -> f32 {
    (3.0 * (1.0 - albedo) * (1.0 - albedo * g)).max(0.0).sqrt()
}

/// A model's name in the table's header.
fn label(ms: &MultipleScattering) -> String {
    if ms.model == MultipleScatteringModel::Diffusion {
        "diffusion".into()
    } else {
        format!("octaves {},{},{},{}", ms.octaves, ms.contribution, ms.extinction, ms.eccentricity)
    }
}

fn parse_ms(s: &str) -> Result<MultipleScattering, String> {
    if s.trim().eq_ignore_ascii_case("diffusion") {
        return Ok(MultipleScattering::diffusion());
    }
    let v: Vec<&str> = s.split(',').collect();
    let [o, a, b, c] = v[..] else { return Err("expected OCTAVES,A,B,C".into()) };
    let f = |t: &str| t.trim().parse::<f32>().map_err(|e| format!("{t}: {e}"));
    let ms = MultipleScattering {
        octaves: o.trim().parse().map_err(|e| format!("{o}: {e}"))?,
        contribution: f(a)?,
        extinction: f(b)?,
        eccentricity: f(c)?,
        ..MultipleScattering::on()
    };
    if !(1..=8).contains(&ms.octaves) {
        return Err("OCTAVES must be 1 to 8".into());
    }
    Ok(ms)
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
    Ok(downsample(&case.renderer.read_hdr(&gpu.device, &gpu.queue).map_err(|e| e.to_string())?, SUPERSAMPLE))
}

fn cases(gpu: &HeadlessGpu, all: &Scenes) -> Result<Vec<Case>, String> {
    all.scenes
        .iter()
        .map(|scene| {
            let preset = preset(all, scene, true)?;
            let desc = RendererDescriptor::new(all.width * SUPERSAMPLE, all.height * SUPERSAMPLE);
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
                    let ms = MultipleScattering {
                        octaves,
                        contribution,
                        extinction,
                        eccentricity,
                        similarity: 0.0,
                        ..MultipleScattering::on()
                    };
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
        let gpu = HeadlessGpu::new().map_err(|e| e.to_string())?;
        println!("adapter: {}", gpu.adapter_description());
        if args.sweep {
            let mut cases = cases(&gpu, &load_scenes()?)?;
            return sweep(&gpu, &mut cases);
        }
        let mut models = if args.ms.is_empty() {
            vec![MultipleScattering::on(), MultipleScattering::diffusion()]
        } else {
            args.ms.clone()
        };
        for m in &mut models {
            if let (Some(w), MultipleScatteringModel::Octaves) = (args.similarity, m.model) {
                m.similarity = w;
            }
            println!("multiple scattering: {m:?}");
        }
        let mut sets = Vec::new();
        if let Some(dir) = &args.dir {
            sets.push(("own", cloudscape_suite::validation::load_set(dir)?));
        } else if args.set != "holdout" {
            sets.push(("in-sample", load_scenes()?));
        }
        if args.dir.is_none() && args.set != "validation" {
            sets.push(("hold-out", load_holdout()?));
        }
        let out = cloudscape_suite::repo_root().join("target/validation");
        std::fs::create_dir_all(&out).map_err(|e| e.to_string())?;
        let model_columns: String = models.iter().map(|m| format!(" multiple: {} |", label(m))).collect();
        println!(
            "| set | scene | albedo, g | single scattering |{model_columns} single scattering only vs path-traced | reference noise (single / multi) |"
        );
        println!("|---|---|---|---|{}---|---|", "---|".repeat(models.len()));
        let mut rows: Vec<Vec<u8>> = Vec::new();
        let mut width = 0;
        for (set, all) in &sets {
            let (w, h) = (all.width as usize, all.height as usize);
            width = (3 + models.len() as u32) * all.width;
            // [single, each model's multiple, single vs all orders]
            let columns = models.len() + 2;
            let mut sums = vec![0.0f32; columns];
            let mut worst = vec![0.0f32; columns];
            let mut cases = cases(&gpu, all)?;
            for case in &mut cases {
                let single = render(&gpu, case, &MultipleScattering::off())?;
                let m = case.scene.medium().clone();
                let mut multis = Vec::new();
                for model in &models {
                    let mut model = model.clone();
                    if model.model == MultipleScatteringModel::Octaves {
                        if let Some(p) = args.kappa_scale {
                            let ratio = kappa(m.albedo, m.phase_g) / kappa(0.99, 0.6);
                            model.extinction =
                                (model.extinction * ratio.powf(p / (model.octaves.max(2) - 1) as f32)).clamp(0.0, 1.0);
                        }
                        if let Some(p) = args.albedo_power {
                            model.contribution = (model.contribution * (m.albedo / 0.99).powf(p)).clamp(0.0, 1.0);
                        }
                    }
                    multis.push(render(&gpu, case, &model)?);
                }
                let mut e = vec![relative_error(&single, &case.ref_single)];
                e.extend(multis.iter().map(|multi| relative_error(multi, &case.ref_multi)));
                e.push(relative_error(&single, &case.ref_multi));
                for k in 0..columns {
                    sums[k] += e[k];
                    worst[k] = worst[k].max(e[k]);
                }
                let noise = |n: Option<f32>| n.map_or("?".to_string(), |n| format!("{:.1}%", n * 100.0));
                let cells: String = e.iter().map(|e| format!(" {:.1}% |", e * 100.0)).collect();
                println!(
                    "| {set} | {} | {}, {} |{cells} {} / {} |",
                    case.scene.name,
                    m.albedo,
                    m.phase_g,
                    noise(case.scene.noise_single),
                    noise(case.scene.noise_multi)
                );
                let means: String = models
                    .iter()
                    .zip(&multis)
                    .map(|(model, multi)| format!(", {} {:.5}", label(model), mean(multi)))
                    .collect();
                println!(
                    "<!-- {}: mean radiance ours/ref: single {:.5}/{:.5}; reference all orders {:.5}{means} -->",
                    case.scene.name,
                    mean(&single),
                    mean(&case.ref_single),
                    mean(&case.ref_multi)
                );
                single
                    .write_exr(out.join(format!("{}_ours_single.exr", case.scene.name)))
                    .map_err(|e| e.to_string())?;
                for (model, multi) in models.iter().zip(&multis) {
                    let tag = label(model).replace([' ', ','], "_");
                    multi
                        .write_exr(out.join(format!("{}_ours_{tag}.exr", case.scene.name)))
                        .map_err(|e| e.to_string())?;
                }
                // One row of the picture: ours single, Mitsuba single, ours with each model,
                // Mitsuba all orders, each tile exposed so that the reference's mean is
                // mid-grey-ish.
                let exposure = args.exposure * 0.0149 / mean(&case.ref_multi).max(1.0e-6);
                let mut images = vec![&single, &case.ref_single];
                images.extend(multis.iter());
                images.push(&case.ref_multi);
                let tiles: Vec<Vec<u8>> =
                    images.iter().map(|i| cloudscape::tonemap_image(&i.pixels, exposure)).collect();
                for y in 0..h {
                    let mut row = Vec::with_capacity(tiles.len() * w * 4);
                    for t in &tiles {
                        row.extend_from_slice(&t[y * w * 4..(y + 1) * w * 4]);
                    }
                    rows.push(row);
                }
            }
            let n = cases.len().max(1) as f32;
            let cells: String =
                sums.iter().zip(&worst).map(|(s, w)| format!(" {:.1}% ({:.1}%) |", s / n * 100.0, w * 100.0)).collect();
            println!("| {set} | **mean** (worst) | |{cells} |");
        }
        if let Some(path) = &args.picture {
            let rgba: Vec<u8> = rows.concat();
            cloudscape::write_png(path, width, rows.len() as u32, &rgba).map_err(|e| e.to_string())?;
            println!("wrote {}", path.display());
        }
        Ok(())
    })())
}
