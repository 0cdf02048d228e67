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
//!   noise. Bound: 5%. A wrong convention is far outside it: the phase function's sign flipped
//!   gives 98% (toward the sun), the sun mirrored to the other side 168% (side-lit).
//! - Multiple scattering (ours with the Wrenninge octaves, Mitsuba unbounded depth): an
//!   approximation; bound: well below the single-scattering-only error, at most 0.35 of it,
//!   and under a fixed ceiling (25%).

use cloudscape::DebugView;
use cloudscape_suite::validation::{load_scenes, mean, preset, reference, relative_error};
use cloudscape_suite::{render_sized, write_preview};

const SINGLE_TOLERANCE: f32 = 0.05;
/// Ceiling of the multiple-scattering error, whatever the single-only error.
const MULTI_CEILING: f32 = 0.25;
/// The multiple-scattering error must be at most this fraction of the single-only error.
const MULTI_FRACTION: f32 = 0.35;

#[test]
fn single_and_multiple_scattering_match_the_path_tracer() {
    let all = load_scenes().unwrap_or_else(|e| panic!("{e}"));
    assert!(all.scenes.len() >= 3, "expected at least three validation scenes");
    let out = cloudscape_suite::repo_root().join("target/validation");
    let mut report = String::new();
    let mut failures = Vec::new();
    for scene in &all.scenes {
        let render = |ms: bool| {
            let p = preset(&all, scene, ms).unwrap_or_else(|e| panic!("{}: {e}", scene.name));
            render_sized(&p, DebugView::Final, all.width, all.height)
        };
        let (ours_single, ours_multi) = (render(false), render(true));
        let ref_single = reference(scene, false).unwrap_or_else(|e| panic!("{e}"));
        let ref_multi = reference(scene, true).unwrap_or_else(|e| panic!("{e}"));
        write_preview(&out.join(format!("{}_ours_single.png", scene.name)), &ours_single);
        write_preview(&out.join(format!("{}_ours_multi.png", scene.name)), &ours_multi);
        let single = relative_error(&ours_single, &ref_single);
        let multi = relative_error(&ours_multi, &ref_multi);
        let single_only = relative_error(&ours_single, &ref_multi);
        let line = format!(
            "{}: single {single:.4} (ref noise {:?}), multi {multi:.4} (ref noise {:?}), single-only vs multi {single_only:.4}; \
             mean radiance ours/ref single {:.4}/{:.4}, multi {:.4}/{:.4}\n",
            scene.name,
            scene.noise_single,
            scene.noise_multi,
            mean(&ours_single),
            mean(&ref_single),
            mean(&ours_multi),
            mean(&ref_multi),
        );
        eprint!("{line}");
        report.push_str(&line);
        if single > SINGLE_TOLERANCE {
            failures.push(format!("{}: single-scattering error {single:.4} > {SINGLE_TOLERANCE}", scene.name));
        }
        if multi > MULTI_FRACTION * single_only || multi > MULTI_CEILING {
            failures.push(format!(
                "{}: multiple-scattering error {multi:.4} not below {MULTI_FRACTION} x the single-only error {single_only:.4} \
                 and {MULTI_CEILING}",
                scene.name
            ));
        }
    }
    std::fs::create_dir_all(&out).ok();
    std::fs::write(out.join("errors.txt"), &report).ok();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
