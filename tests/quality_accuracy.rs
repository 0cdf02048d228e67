//! The accuracy users get at each quality level (issue 18): the validation scenes rendered at
//! `--quality low`, `medium`, `high` (the default still quality) and `ultra`, as `still` renders
//! them (one frame, no temporal reuse), against the Mitsuba 3 references, by the mean relative
//! error `sum |ours - ref| / sum ref` (`cloudscape_suite::validation`).
//!
//! Each level has a bound per scattering mode, measured (lavapipe, this commit) and set a
//! little above the worst of the three scenes, so that a change that loses accuracy at a level
//! fails here even when the reference quality stays right. Single scattering has no fitted
//! constant, so these scenes measure it fairly; the multiple-scattering figures are in-sample
//! (the octave constants were fitted on these three images), a hold-out set is issue 15's.

use cloudscape::DebugView;
use cloudscape_suite::render_sized;
use cloudscape_suite::validation::{load_scenes, reference, relative_error, still_flags};

/// (level, single-scattering bound, multiple-scattering bound): the worst scene's error
/// measured on lavapipe (side-lit / toward the sun / from below) and about 8% above it, so
/// that an image 10% too dark or too bright at any level fails. Measured (single; multiple):
/// Low 4.2 / 9.7 / 4.3%; 18.3 / 13.4 / 7.4%. Medium 3.8 / 8.9 / 4.3%; 18.1 / 13.3 / 7.3%.
/// High 2.2 / 4.2 / 2.3%; 17.9 / 11.2 / 7.0%. Ultra 2.0 / 4.1 / 2.2%; 17.9 / 11.1 / 7.0%.
/// The reference quality gives 1.5–2.6% single. What High loses to it (found by varying one
/// setting at a time): the early termination at transmittance 0.01 (toward the sun 4.2% ->
/// 3.6% at 1e-4), and the light volume's interpolated optical depth (marching 24 light steps
/// instead: 1.6 / 3.3 / 1.6%); more view steps change nothing (64 -> 256: within 0.1%).
const BOUNDS: [(&str, f32, f32); 4] =
    [("low", 0.105, 0.198), ("medium", 0.097, 0.196), ("high", 0.046, 0.194), ("ultra", 0.045, 0.194)];

#[test]
fn every_quality_level_stays_within_its_error_bound() {
    let all = load_scenes().unwrap_or_else(|e| panic!("{e}"));
    let mut report = String::new();
    let mut failures = Vec::new();
    for (level, single_bound, multi_bound) in BOUNDS {
        let mut worst = [0.0f32; 2];
        for scene in &all.scenes {
            for (k, ms) in [false, true].into_iter().enumerate() {
                let mut flags = still_flags(&all, scene, ms);
                let at = flags.iter().position(|f| f == "--quality").unwrap();
                flags[at + 1] = level.to_string();
                let p = cloudscape_suite::cli::still_preset(&flags).unwrap_or_else(|e| panic!("{e}"));
                let ours = render_sized(&p, DebugView::Final, all.width, all.height);
                let reference = reference(scene, ms).unwrap_or_else(|e| panic!("{e}"));
                let e = relative_error(&ours, &reference);
                worst[k] = worst[k].max(e);
                report.push_str(&format!("{level} {}: {} {e:.4}\n", scene.name, if ms { "multi" } else { "single" }));
            }
        }
        if worst[0] > single_bound {
            failures.push(format!("{level}: single-scattering error {:.4} > {single_bound}", worst[0]));
        }
        if worst[1] > multi_bound {
            failures.push(format!("{level}: multiple-scattering error {:.4} > {multi_bound}", worst[1]));
        }
    }
    eprint!("{report}");
    let out = cloudscape_suite::repo_root().join("target/validation");
    std::fs::create_dir_all(&out).ok();
    std::fs::write(out.join("quality_errors.txt"), &report).ok();
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}
