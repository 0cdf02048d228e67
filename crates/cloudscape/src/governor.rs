//! The frame-time governor: holds the cloud work inside a budget in milliseconds by moving
//! along a ladder of quality rungs (march resolution, temporal subset, view steps), from the
//! GPU times the timestamp queries measure.
//!
//! Each rung has a relative cost (`scale^2 / subset^2 * steps`, the number of samples a frame
//! takes). The governor smooths the measured time; over budget, it jumps down to the highest
//! rung that the measured time, scaled by the cost ratio, predicts to fit; well under budget,
//! it climbs one rung when the prediction says the next one fits. After each change it waits a
//! few frames for the measurements of the new rung. Nothing in it reads a clock, so it is
//! tested with a simulated cost model.

use crate::preset::QualityParams;

/// One step of the quality ladder.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rung {
    /// Cloud march resolution as a fraction of the output.
    pub resolution_scale: f32,
    /// Temporal subset n (one pixel of each n x n block per frame).
    pub temporal_subset: u32,
    /// Fraction of the preset's view steps.
    pub steps_fraction: f32,
}

impl Rung {
    /// Samples per frame relative to a full-resolution, full-step frame.
    pub fn relative_cost(&self) -> f64 {
        let s = self.resolution_scale as f64;
        let n = self.temporal_subset as f64;
        s * s / (n * n) * self.steps_fraction as f64
    }
}

/// The default ladder, cheap to expensive.
pub const LADDER: [Rung; 8] = [
    Rung { resolution_scale: 0.25, temporal_subset: 4, steps_fraction: 0.5 },
    Rung { resolution_scale: 0.5, temporal_subset: 4, steps_fraction: 0.5 },
    Rung { resolution_scale: 0.5, temporal_subset: 4, steps_fraction: 1.0 },
    Rung { resolution_scale: 0.5, temporal_subset: 2, steps_fraction: 0.75 },
    Rung { resolution_scale: 0.5, temporal_subset: 2, steps_fraction: 1.0 },
    Rung { resolution_scale: 0.75, temporal_subset: 2, steps_fraction: 1.0 },
    Rung { resolution_scale: 1.0, temporal_subset: 2, steps_fraction: 1.0 },
    Rung { resolution_scale: 1.0, temporal_subset: 1, steps_fraction: 1.0 },
];

/// The light volume's largest side on the governor's rungs with temporal reuse: it is
/// rebuilt after every change of the density or the lights, and at 128 texels a side that
/// takes 0.5-0.7 s on lavapipe against 0.07-0.13 s at 64 (the bench's rebuild table).
pub const INTERACTIVE_LIGHT_VOLUME_TEXELS: u32 = 64;

/// Frames to wait after a change before acting on the measurements again.
const SETTLE_FRAMES: u32 = 3;
/// Target fraction of the budget when choosing a rung.
const TARGET: f64 = 0.85;
/// Climb only when the smoothed time is below this fraction of the budget.
const CLIMB_BELOW: f64 = 0.7;

/// Adapts the quality to a frame-time budget.
#[derive(Clone, Debug)]
pub struct Governor {
    budget_ms: f64,
    level: usize,
    smoothed: Option<f64>,
    settle: u32,
}

impl Governor {
    /// A governor for `budget_ms` per frame of cloud work, starting in the middle of the ladder.
    pub fn new(budget_ms: f64) -> Self {
        Self { budget_ms: sanitize(budget_ms), level: LADDER.len() / 2, smoothed: None, settle: 0 }
    }

    /// Changes the budget (milliseconds; NaN or non-positive values become 1 ms).
    pub fn set_budget(&mut self, budget_ms: f64) {
        self.budget_ms = sanitize(budget_ms);
    }

    /// The budget in milliseconds.
    pub fn budget_ms(&self) -> f64 {
        self.budget_ms
    }

    /// The current rung's index in [`LADDER`] (0 = cheapest).
    pub fn level(&self) -> usize {
        self.level
    }

    /// The current rung.
    pub fn rung(&self) -> Rung {
        LADDER[self.level]
    }

    /// The smoothed measured time, milliseconds.
    pub fn smoothed_ms(&self) -> Option<f64> {
        self.smoothed
    }

    /// `quality` with the current rung's resolution, temporal subset and steps; on the rungs
    /// with temporal reuse, also a light volume of at most [`INTERACTIVE_LIGHT_VOLUME_TEXELS`]
    /// a side, so that dragging the sun or editing the density stays interactive.
    pub fn apply(&self, quality: &QualityParams) -> QualityParams {
        let r = self.rung();
        let light_volume_texels = if r.temporal_subset > 1 {
            quality.light_volume_texels.min(INTERACTIVE_LIGHT_VOLUME_TEXELS)
        } else {
            quality.light_volume_texels
        };
        QualityParams {
            resolution_scale: r.resolution_scale,
            temporal_subset: r.temporal_subset,
            primary_steps: ((quality.primary_steps as f32 * r.steps_fraction).round() as u32).max(8),
            light_volume_texels,
            ..quality.clone()
        }
    }

    /// Feeds the measured GPU time of the last frame's cloud work (march + upscale) in
    /// milliseconds; returns true when the rung changed. Non-finite or negative values are
    /// ignored.
    pub fn update(&mut self, measured_ms: f64) -> bool {
        if !measured_ms.is_finite() || measured_ms < 0.0 {
            return false;
        }
        if self.settle > 0 {
            self.settle -= 1;
            return false;
        }
        let smoothed = match self.smoothed {
            Some(s) => 0.6 * s + 0.4 * measured_ms,
            None => measured_ms,
        };
        self.smoothed = Some(smoothed);
        let cost = LADDER[self.level].relative_cost();
        let predict = |level: usize| smoothed * LADDER[level].relative_cost() / cost;
        let new_level = if smoothed > self.budget_ms {
            (0..self.level).rev().find(|&l| predict(l) <= self.budget_ms * TARGET).unwrap_or(0)
        } else if smoothed < self.budget_ms * CLIMB_BELOW
            && self.level + 1 < LADDER.len()
            && predict(self.level + 1) <= self.budget_ms * TARGET
        {
            self.level + 1
        } else {
            self.level
        };
        if new_level != self.level {
            self.level = new_level;
            self.smoothed = None;
            self.settle = SETTLE_FRAMES;
            true
        } else {
            false
        }
    }
}

fn sanitize(ms: f64) -> f64 {
    if ms.is_finite() && ms > 0.0 {
        ms
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Simulated GPU: a fixed cost plus a cost proportional to the samples of the rung.
    fn simulate(governor: &mut Governor, frames: usize, fixed_ms: f64, full_ms: f64) -> f64 {
        let mut last = 0.0;
        for _ in 0..frames {
            last = fixed_ms + full_ms * governor.rung().relative_cost();
            governor.update(last);
        }
        last
    }

    #[test]
    fn the_ladder_gets_more_expensive() {
        for pair in LADDER.windows(2) {
            assert!(pair[1].relative_cost() > pair[0].relative_cost(), "{pair:?}");
        }
    }

    #[test]
    fn holds_the_budget_and_uses_what_it_can() {
        // A frame at full quality would cost 300 ms.
        let mut g = Governor::new(33.0);
        let ms = simulate(&mut g, 200, 2.0, 300.0);
        assert!(ms <= 33.0, "settled at {ms} ms on level {}", g.level());
        // The next rung up would not fit.
        let next = 2.0 + 300.0 * LADDER[g.level() + 1].relative_cost();
        assert!(next > 33.0 * TARGET, "level {} leaves room: next costs {next}", g.level());
    }

    #[test]
    fn lowers_quality_when_the_budget_is_cut_and_raises_it_when_it_grows() {
        let mut g = Governor::new(33.0);
        simulate(&mut g, 200, 2.0, 300.0);
        let at_33 = g.level();
        g.set_budget(8.0);
        let ms = simulate(&mut g, 200, 2.0, 300.0);
        assert!(g.level() < at_33, "budget cut: level {} was {at_33}", g.level());
        assert!(ms <= 8.0, "{ms} ms over an 8 ms budget");
        g.set_budget(1000.0);
        simulate(&mut g, 200, 2.0, 300.0);
        assert_eq!(g.level(), LADDER.len() - 1, "a generous budget reaches the top");
        g.set_budget(0.5);
        simulate(&mut g, 200, 2.0, 300.0);
        assert_eq!(g.level(), 0, "an impossible budget ends at the bottom");
    }

    #[test]
    fn bad_measurements_and_budgets_are_ignored() {
        let mut g = Governor::new(f64::NAN);
        assert_eq!(g.budget_ms(), 1.0);
        let level = g.level();
        assert!(!g.update(f64::NAN));
        assert!(!g.update(-5.0));
        assert_eq!(g.level(), level);
    }

    #[test]
    fn apply_keeps_the_other_quality_fields() {
        let g = Governor::new(33.0);
        let q = QualityParams { primary_steps: 100, volume_size: [64, 64, 64], ..Default::default() };
        let a = g.apply(&q);
        assert_eq!(a.volume_size, [64, 64, 64]);
        assert_eq!(a.resolution_scale, g.rung().resolution_scale);
        assert_eq!(a.primary_steps, (100.0 * g.rung().steps_fraction).round() as u32);
        assert!(a.validate().is_ok());
    }

    #[test]
    fn temporal_rungs_cap_the_light_volume_and_the_still_rung_keeps_it() {
        let q = QualityParams::default();
        assert_eq!(q.light_volume_texels, 128);
        let mut g = Governor::new(1.0e6);
        assert!(g.rung().temporal_subset > 1);
        assert_eq!(g.apply(&q).light_volume_texels, INTERACTIVE_LIGHT_VOLUME_TEXELS);
        // A lot of headroom climbs to the top rung: full resolution, no temporal reuse.
        simulate(&mut g, 200, 0.0, 1.0);
        assert_eq!(g.rung().temporal_subset, 1);
        assert_eq!(g.apply(&q).light_volume_texels, 128);
    }
}
