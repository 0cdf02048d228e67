//! Validation against Mitsuba 3's volumetric path tracer (lavapipe).
//!
//! The scenes (`tests/references/validation/scenes.json`: a cumulus blob from a `.npy` grid,
//! side-lit, toward the sun, from below; black environment, white sun of irradiance 1,
//! physical units, albedo 0.99, single-lobe HG) are rendered from their `still` command line
//! (see `cloudscape_suite::validation`) and compared with the committed Mitsuba images by the
//! mean relative error `sum |ours - ref| / sum ref`.
//!
//! Tolerances, and why:
//! - Single scattering (ours with `--multiple-scattering off`, Mitsuba `max_depth = 2`): the
//!   same integral computed two ways, so what is left is the march's discretization (384 view
//!   and 96 light steps, trilinear density stored as half floats), Mitsuba's pixel box filter
//!   against our pixel-center rays at the blob's silhouette, and the reference's Monte Carlo
//!   noise. Bound: 1.6%, about 10% above the worst scene (1.4%, toward the sun; the scenes
//!   measure 0.8-1.4%, each at its reference's own noise since the references were merged with
//!   a second render; before, 1.4-2.4% against a bound of 5%). A wrong convention is far
//!   outside it: the phase function's sign flipped gives 98% (toward the sun), the sun
//!   mirrored to the other side 168% (side-lit).
//! - Multiple scattering (ours with the Wrenninge octaves, Mitsuba unbounded depth): an
//!   approximation; bound: well below the single-scattering-only error, at most 0.35 of it,
//!   and under a fixed ceiling (25%).

use cloudscape::{DebugView, MultipleScattering};
use cloudscape_suite::validation::{
    downsample, load_holdout, load_scenes, mean, preset, reference, relative_error, Scenes, SUPERSAMPLE,
};
use cloudscape_suite::{render_sized, write_preview};

const SINGLE_TOLERANCE: f32 = 0.016;
/// Ceiling of the multiple-scattering error, whatever the single-only error.
const MULTI_CEILING: f32 = 0.25;
/// The multiple-scattering error must be at most this fraction of the single-only error.
const MULTI_FRACTION: f32 = 0.35;

/// Errors of one scene: single, multiple, and single-only against the multiple reference.
struct Errors {
    single: f32,
    multi: f32,
    single_only: f32,
}

/// Renders every scene of a set at the reference quality, single and multiple scattering
/// (`model`, or the scene's own: the default octaves), writes previews and
/// `target/validation/<file>`, and gives each scene's errors.
fn measure(all: &Scenes, prefix: &str, file: &str, model: Option<&MultipleScattering>) -> Vec<(String, Errors)> {
    let out = cloudscape_suite::repo_root().join("target/validation");
    let mut report = String::new();
    let mut rows = Vec::new();
    for scene in &all.scenes {
        let render = |ms: bool| {
            let mut p = preset(all, scene, ms).unwrap_or_else(|e| panic!("{}: {e}", scene.name));
            if let (true, Some(m)) = (ms, model) {
                p.lighting.multiple_scattering = m.clone();
            }
            let f = SUPERSAMPLE;
            downsample(&render_sized(&p, DebugView::Final, all.width * f, all.height * f), f)
        };
        let (ours_single, ours_multi) = (render(false), render(true));
        let ref_single = reference(scene, false).unwrap_or_else(|e| panic!("{e}"));
        let ref_multi = reference(scene, true).unwrap_or_else(|e| panic!("{e}"));
        write_preview(&out.join(format!("{prefix}{}_ours_single.png", scene.name)), &ours_single);
        write_preview(&out.join(format!("{prefix}{}_ours_multi.png", scene.name)), &ours_multi);
        let e = Errors {
            single: relative_error(&ours_single, &ref_single),
            multi: relative_error(&ours_multi, &ref_multi),
            single_only: relative_error(&ours_single, &ref_multi),
        };
        let line = format!(
            "{}: single {:.4} (ref noise {:?}), multi {:.4} (ref noise {:?}), single-only vs multi {:.4}; \
             mean radiance ours/ref single {:.4}/{:.4}, multi {:.4}/{:.4}\n",
            scene.name,
            e.single,
            scene.noise_single,
            e.multi,
            scene.noise_multi,
            e.single_only,
            mean(&ours_single),
            mean(&ref_single),
            mean(&ours_multi),
            mean(&ref_multi),
        );
        eprint!("{line}");
        report.push_str(&line);
        rows.push((scene.name.clone(), e));
    }
    std::fs::create_dir_all(&out).ok();
    std::fs::write(out.join(file), &report).ok();
    rows
}

#[test]
fn single_and_multiple_scattering_match_the_path_tracer() {
    let all = load_scenes().unwrap_or_else(|e| panic!("{e}"));
    assert!(all.scenes.len() >= 3, "expected at least three validation scenes");
    let mut failures = Vec::new();
    for (name, e) in measure(&all, "", "errors.txt", None) {
        if e.single > SINGLE_TOLERANCE {
            failures.push(format!("{name}: single-scattering error {:.4} > {SINGLE_TOLERANCE}", e.single));
        }
        if e.multi > MULTI_FRACTION * e.single_only || e.multi > MULTI_CEILING {
            failures.push(format!(
                "{name}: multiple-scattering error {:.4} not below {MULTI_FRACTION} x the single-only error {:.4} \
                 and {MULTI_CEILING}",
                e.multi, e.single_only
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Hold-out bound (issue 15), single scattering, each scene: the worst measured, 2.9%
/// (tower_backlit: the sharp rim of a g = 0.85 cloud against the sun, at 2x2 rays per pixel),
/// plus 10%. The others measure 1.0-2.5%, against reference noises of 0.7-1.2% (the
/// references merged with a second render, tools/reference/README.md; before, with noises of
/// 1.4-2.1%, the worst was 3.3% and the others 1.7-3.0%).
/// Before the view rays came from a camera-relative unprojection (`view_ray`), the towers,
/// seen from 9.5 km, measured 4.7% and 3.1%: the rounding of the f32 inverse view-projection
/// shifted their silhouettes by 0.1 pixel. This bound fails that.
const HOLDOUT_SINGLE: f32 = 0.032;
/// Hold-out bounds, multiple scattering (the fitted octaves, today's default, each carrying
/// the albedo of its scattering orders): the mean over the scenes, measured 23.8%, and the
/// worst scene, 47.5% (stratus_inside: half the path tracer's light deep in an albedo-0.99
/// slab), each plus about 10%. Before the albedo weighting: 38.4% and 110.6% (stratus_grazing,
/// albedo 0.9, twice the light); with it removed this test fails. The target is 10%
/// and 15%.
const HOLDOUT_MULTI_MEAN: f32 = 0.262;
const HOLDOUT_MULTI_WORST: f32 = 0.523;

/// The hold-out set (`tests/references/holdout/`, issue 15): a thin stratus slab, a dense
/// cumulonimbus tower and a broken cumulus field baked from Cloudscape's own noise, seen from
/// outside, from below and from inside, at albedos 0.9 to 0.999, g 0.3 to 0.85 and suns 5 to
/// 90 degrees high; no constant of the renderer was fitted to them. Same metric; the bounds
/// are today's figures with a margin (see the constants), so that a change that loses accuracy
/// on clouds it was not tuned for fails even when the in-sample figures hold.
#[test]
fn holdout_scenes_match_the_path_tracer() {
    let all = load_holdout().unwrap_or_else(|e| panic!("{e}"));
    assert!(all.scenes.len() >= 6, "expected at least six hold-out scenes");
    let rows = measure(&all, "holdout_", "holdout_errors.txt", None);
    let mut failures = Vec::new();
    for (name, e) in &rows {
        if e.single > HOLDOUT_SINGLE {
            failures.push(format!("{name}: single-scattering error {:.4} > {HOLDOUT_SINGLE}", e.single));
        }
        if e.multi > HOLDOUT_MULTI_WORST {
            failures.push(format!("{name}: multiple-scattering error {:.4} > {HOLDOUT_MULTI_WORST}", e.multi));
        }
    }
    let mean_multi = rows.iter().map(|(_, e)| e.multi).sum::<f32>() / rows.len() as f32;
    if mean_multi > HOLDOUT_MULTI_MEAN {
        failures.push(format!("mean multiple-scattering error {mean_multi:.4} > {HOLDOUT_MULTI_MEAN}"));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Hold-out bounds of the diffusion model (`MultipleScatteringModel::Diffusion`, no fitted
/// constant): the mean, measured 17.9%, and the worst scene, 22.5% (stratus_grazing: 0.65 of
/// the path tracer's multiply scattered light in an absorbing slab under a 5 degree sun), each
/// plus about 10%. With the von Mises-Fisher lobe alone for the whole fluence (no
/// once-scattered part in the phase function's own lobe) it measures 19.8% and 27.5% (the
/// backlit tower) and fails both; without the forward lobe (isotropic in-scattering of the
/// fluence) 22.1% and 33.6%; without the first moment of the once-scattered light in the solve
/// (an isotropic source, with the Jacobi solver before) 27.1% and 44.2%. The octaves measure
/// 23.8% and 47.5% on the same scenes.
const DIFFUSION_MULTI_MEAN: f32 = 0.197;
const DIFFUSION_MULTI_WORST: f32 = 0.248;

/// In-sample bound of the diffusion model on its worst scene, measured 19.7% (side-lit; 14.9%
/// toward the sun, 11.8% from below), plus about 10%. Without the forward lobe: 17.8%, 22.2%
/// and 22.9%, which fails.
const DIFFUSION_IN_SAMPLE_WORST: f32 = 0.217;

/// The diffusion model on the in-sample blob (nothing of it is fitted there either): the
/// forward lobe brings the views toward the sun and from below within the bound.
#[test]
fn diffusion_model_matches_the_path_tracer_in_sample() {
    let all = load_scenes().unwrap_or_else(|e| panic!("{e}"));
    let rows = measure(&all, "diffusion_", "diffusion_errors.txt", Some(&MultipleScattering::diffusion()));
    let failures: Vec<String> = rows
        .iter()
        .filter(|(_, e)| e.multi > DIFFUSION_IN_SAMPLE_WORST)
        .map(|(name, e)| format!("{name}: multiple-scattering error {:.4} > {DIFFUSION_IN_SAMPLE_WORST}", e.multi))
        .collect();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The diffusion model on the hold-out set: within its bounds, whose worst scene is well
/// inside the octaves' (what it is for: light deep inside thick clouds).
#[test]
fn diffusion_model_matches_the_path_tracer_on_the_holdout() {
    let all = load_holdout().unwrap_or_else(|e| panic!("{e}"));
    let rows =
        measure(&all, "holdout_diffusion_", "holdout_diffusion_errors.txt", Some(&MultipleScattering::diffusion()));
    let mut failures = Vec::new();
    for (name, e) in &rows {
        if e.multi > DIFFUSION_MULTI_WORST {
            failures.push(format!("{name}: multiple-scattering error {:.4} > {DIFFUSION_MULTI_WORST}", e.multi));
        }
    }
    let mean_multi = rows.iter().map(|(_, e)| e.multi).sum::<f32>() / rows.len() as f32;
    if mean_multi > DIFFUSION_MULTI_MEAN {
        failures.push(format!("mean multiple-scattering error {mean_multi:.4} > {DIFFUSION_MULTI_MEAN}"));
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
