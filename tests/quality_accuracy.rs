//! The accuracy users get at each quality level (issue 18): the path-traced scenes rendered at
//! `QualityLevel::Low`, `Medium`, `High` (the default still quality) and `Ultra` as `still`
//! renders them (the camera still; a temporal subset converged: `render_converged`), at
//! `validation::SUPERSAMPLE` times the references' size and box-filtered to it, against the
//! Mitsuba 3 references, by the mean relative error `sum |ours - ref| / sum ref`
//! (`cloudscape_suite::validation::Yardstick`).
//!
//! Each level has a bound per scattering mode and per set (see `BOUNDS`), measured (lavapipe,
//! this commit) and set about 10% above the figure, so that a change that loses accuracy at
//! a level fails here even when the reference quality stays right. The hold-out set (issue 15:
//! clouds, media and suns no constant was fitted to) is the honest figure; the in-sample blob
//! is kept because its references are the least noisy. Single scattering has no fitted
//! constant; the multiple-scattering figures include the octave model's own error.

use cloudscape::QualityLevel;
use cloudscape_suite::validation::{load_holdout, load_scenes, Scenes, Yardstick};

/// (level, in-sample single, in-sample multiple, hold-out single, hold-out multiple): bounds
/// on the worst scene, except the hold-out's multiple scattering, bounded on the mean over its
/// scenes (its worst scene, the octave model's 0.52x inside the albedo-0.99 slab, would hide
/// any loss elsewhere);
/// each about 10% above the measured figure (lavapipe, `target/validation/quality_errors.txt`):
/// - Low: in-sample 2.1% / 18.1%, hold-out worst single 4.8% (field_low_sun), mean multi 23.9%;
/// - Medium: 2.2% / 18.1%, 2.6% (stratus_overhead_below), 23.8%;
/// - High: 1.5% / 18.1%, 2.0% (tower_backlit), 23.8%;
/// - Ultra: 1.5% / 18.1%, 2.0% (tower_backlit), 23.8%.
///
/// Hold-out means, single scattering: Low 2.7%, Medium 2.0%, High 1.4%, Ultra 1.3%, against
/// the references' own noise of 0.7-1.2% (1.0% mean). Issue 18's targets on every hold-out
/// scene, single scattering: Low 5%, Medium 3%, High 2%; all three are met.
///
/// (Before the single-scattering references were merged with a second render of 8192 spp
/// (tools/reference/README.md: the hold-out's noise 1.4-2.1% -> 0.7-1.2%, the in-sample blob's
/// 1.3-2.4% -> 0.8-1.4%) and before High and
/// Ultra stopped their rays at a transmittance of 0.1% instead of 1%, the hold-out's worst
/// single scattering measured 5.2%, 3.1%, 3.2% and 3.3%, the means 3.2%, 2.5%, 2.3% and 2.2%;
/// the in-sample worst 2.9%, 3.0%, 2.4% and 2.4%.
/// On the merged references with the 1% cutoff, High measured 1.7% mean and 2.7% worst, the
/// stratus from below under an overhead sun; the cutoff at 0.1% takes that scene to 1.3%, and
/// the bound below fails with the old cutoff.)
///
/// (Before the light volume held the square root of the optical depth (its trilinear lookup
/// across a sunlit rim had averaged the optical depths, too dark: the backlit tower 3.8% at
/// High, 2.9% now), the hold-out's worst single scattering measured 5.0%, 4.0%, 3.8% and
/// 3.9%, the means 3.5%, 2.8%, 2.6% and 2.5%.)
///
/// (Before a still view without a temporal subset averaged `samples_per_pixel` samples of
/// each pixel's area, and before the samples' offsets came in antithetic pairs (the plain R2
/// sequence's first points had shifted every accumulated still by 0.07 pixels), the
/// hold-out's worst single scattering measured 5.7%, 4.8%, 4.2% and 4.3%, the means 3.7%,
/// 3.2%, 2.9% and 2.8%.)
///
/// (Before the view rays came from a camera-relative unprojection and a full-size light
/// volume took 32 samples a ray, the hold-out's worst single scattering measured 5.6%, 5.3%,
/// 4.6% and 4.7%; the means went 3.9 -> 3.7% (Low), 3.4 -> 3.2% (Medium), 3.2 -> 2.9%
/// (High).)
///
/// (The hold-out's mean multiple scattering was 38.6-40.4% before the octaves carried the
/// albedo of their scattering orders, `MultipleScattering::octave_scales`.)
///
/// High reaches the reference quality's own figures (a light march at every sample, 384 view
/// and 96 light steps: 3.0% mean and 4.9% worst single scattering on the hold-out) since the
/// light volume has 128 texels a side and its rays reach the domain's boundary (before: 9.8%
/// worst, the backlit tower; and the field under a 10-degree sun 8.8%, its light cut at
/// 800 m). With 64 texels a side High measures 9.1% and fails here. Low and Medium keep a
/// 64-texel volume (quick to rebuild while the sun moves), which a still view rebuilds at 128
/// (the backlit tower 10.7% -> 6.5%, Low's mean 5.7% -> 4.7%); and their still views below
/// the output size converge toward the output resolution (`QualityParams::still_samples`
/// samples per cloud pixel spread over its output pixels: the tower 18.6% -> 10.7% with the
/// 64-texel volume; with 8 samples, 11.8%). 32 samples at half resolution instead of 16 (eight
/// for each output pixel, as a full-resolution still averages): Low's hold-out worst 6.9% ->
/// 5.6%, mean 4.7% -> 3.9%; Medium's 6.5% -> 5.3%, 4.2% -> 3.4%.
const BOUNDS: [(QualityLevel, f32, f32, f32, f32); 4] = [
    (QualityLevel::Low, 0.023, 0.2, 0.053, 0.263),
    (QualityLevel::Medium, 0.024, 0.2, 0.029, 0.263),
    (QualityLevel::High, 0.016, 0.2, 0.022, 0.263),
    (QualityLevel::Ultra, 0.016, 0.2, 0.022, 0.263),
];

/// Single-scattering bounds of one scene at one level, where a defect would hide under the
/// level's worst scene: High's field under a 10-degree sun measures 1.6% with a full-size
/// light volume's 32 samples a ray (`LIGHT_VOLUME_FULL_STEPS`). (On the references before
/// their second render: 2.3% with 32 samples, 3.2% with 16, checked; before the still's
/// samples averaged each pixel, 3.3% and 4.1%.)
const SCENE_BOUNDS: [(QualityLevel, &str, f32); 1] = [(QualityLevel::High, "field_low_sun", 0.018)];

/// [worst single, worst multiple, mean multiple] over a set's scenes at a level; a scene over
/// its `SCENE_BOUNDS` bound adds a failure.
fn measure(
    gpu: &cloudscape::HeadlessGpu,
    all: &Scenes,
    level: QualityLevel,
    report: &mut String,
    failures: &mut Vec<String>,
) -> [f32; 3] {
    let mut yard = Yardstick::new(gpu, all).unwrap_or_else(|e| panic!("{e}"));
    let errors = yard.scene_errors(gpu, &level.params()).unwrap_or_else(|e| panic!("{e}"));
    let mut w = [0.0f32; 3];
    for (scene, e) in all.scenes.iter().zip(&errors) {
        report.push_str(&format!("{} {}: single {:.4} multi {:.4}\n", level.name(), scene.name, e[0], e[1]));
        w = [w[0].max(e[0]), w[1].max(e[1]), w[2] + e[1] / errors.len() as f32];
        for (_, _, bound) in SCENE_BOUNDS.iter().filter(|(l, name, _)| *l == level && *name == scene.name) {
            if e[0] > *bound {
                failures.push(format!(
                    "{} {}: single-scattering error {:.4} > {bound}",
                    level.name(),
                    scene.name,
                    e[0]
                ));
            }
        }
    }
    w
}

#[test]
fn every_quality_level_stays_within_its_error_bound() {
    let guard = cloudscape_suite::gpu();
    let gpu = &*guard;
    let sets = [
        ("in-sample", load_scenes().unwrap_or_else(|e| panic!("{e}"))),
        ("hold-out", load_holdout().unwrap_or_else(|e| panic!("{e}"))),
    ];
    let mut report = String::new();
    let mut failures = Vec::new();
    for (level, in_single, in_multi, out_single, out_multi) in BOUNDS {
        for ((set, all), (single_bound, multi_bound)) in
            sets.iter().zip([(in_single, in_multi), (out_single, out_multi)])
        {
            let [single, worst_multi, mean_multi] = measure(gpu, all, level, &mut report, &mut failures);
            report.push_str(&format!(
                "measured {} {set}: worst single {single:.4}, worst multi {worst_multi:.4}, mean multi {mean_multi:.4}\n",
                level.name()
            ));
            let (multi, what) = if *set == "hold-out" { (mean_multi, "mean") } else { (worst_multi, "worst scene's") };
            if single > single_bound {
                failures.push(format!("{} {set}: single-scattering error {single:.4} > {single_bound}", level.name()));
            }
            if multi > multi_bound {
                failures.push(format!(
                    "{} {set}: {what} multiple-scattering error {multi:.4} > {multi_bound}",
                    level.name()
                ));
            }
        }
    }
    eprint!("{report}");
    let out = cloudscape_suite::repo_root().join("target/validation");
    std::fs::create_dir_all(&out).ok();
    std::fs::write(out.join("quality_errors.txt"), &report).ok();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
