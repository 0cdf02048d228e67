//! Temporal reprojection's per-frame state: which pixel of each `n x n` block is marched this
//! frame (Bayer order), whether the history is valid or exact, and which history buffer is
//! written. The reprojection itself is `fs_resolve` in `shaders/cloud_composite.wgsl`.
//!
//! **Accumulation.** Once nothing has changed for two Bayer cycles (the history is exact), each
//! further cycle marches its pixels again with the step jitter shifted by the golden ratio's
//! next multiple, and the resolve averages them into the history (weight 1/k for the k-th
//! sample, down to 1/[`MAX_SAMPLES`]). A still view thus converges to the integral along
//! each ray rather than to one placement of its steps (`QualityParams::converged_frames`).
//!
//! **Super-resolution.** From that second sample on, the rays also move inside their cloud
//! pixel (the R2 sequence, Roberts 2018: the best-spread 2D sequence), so each cloud pixel is
//! sampled all over its area. Averaged in the cloud buffer, that alone adds a box filter to
//! the upsampling's blur (measured: the hold-out's backlit tower 18.5% -> 23.5% at half
//! resolution). So below the output size, `fs_accumulate` (`cloud_composite.wgsl`) also
//! averages each sample into the one output pixel it falls in, and a still view converges to
//! the output resolution's image rather than to the upsampled cloud buffer.

use super::CloudParams;
use glam::Mat4;

/// The pixel of an `n x n` block marched on frame `frame`: the blocks' pixels in the order of
/// the Bayer (ordered dithering) matrix, so each frame's pixels are spread evenly.
pub fn bayer_offset(n: u32, frame: u64) -> [u32; 2] {
    const BAYER2: [[u32; 2]; 4] = [[0, 0], [1, 1], [1, 0], [0, 1]];
    match n {
        2 => BAYER2[(frame % 4) as usize],
        4 => {
            // Index i of the 4x4 Bayer matrix: coarse 2x2 order, then the fine one.
            let i = (frame % 16) as usize;
            let coarse = BAYER2[i % 4];
            let fine = BAYER2[i / 4];
            [coarse[0] * 2 + fine[0], coarse[1] * 2 + fine[1]]
        }
        _ => [0, 0],
    }
}

/// Samples averaged per pixel by a still view's accumulation before the weights stop falling
/// (`1 / k` up to here, then an exponential average of this length).
pub const MAX_SAMPLES: u64 = 64;

/// The shift of the step jitter of accumulation sample `k` (1: none), in [0, 1): the golden
/// ratio's multiples, the best-spread 1D sequence.
pub(super) fn jitter_shift(k: u64) -> f32 {
    const G: f64 = 0.618_033_988_749_894_8;
    (G * k.saturating_sub(1) as f64).fract() as f32
}

/// The offset of the rays from their cloud pixel's center for accumulation sample `k` (1:
/// none), in cloud pixels, each coordinate in [-0.5, 0.5]: antithetic pairs of the R2
/// sequence (Roberts 2018, "The Unreasonable Effectiveness of Quasirandom Sequences"), whose
/// points spread evenly over the pixel for any number of them: samples 2 and 3 take its
/// first point p and -p, 4 and 5 the second, and so on. So after every odd k the offsets
/// average exactly the pixel's center, and a still of 1 + 2m samples is not shifted. (The
/// plain sequence's first points average (-0.07, -0.01) pixels: a still of its first 8
/// samples came out shifted by that much, 1.0% off a 64-ray box filter of each pixel on the
/// hold-out scenes against 0.3% for 16 rays through fixed points, lavapipe.)
pub(super) fn subpixel_offset(k: u64) -> [f32; 2] {
    if k <= 1 {
        return [0.0; 2];
    }
    // 1 / phi_2 and 1 / phi_2^2, phi_2 the plastic number (x^3 = x + 1).
    const A: [f64; 2] = [0.754_877_666_246_692_7, 0.569_840_290_998_053_2];
    let j = k / 2;
    let sign = if k.is_multiple_of(2) { 1.0 } else { -1.0 };
    A.map(|a| (sign * ((0.5 + a * j as f64).fract() - 0.5)) as f32)
}

/// What the image depends on apart from the camera: the parameters with the view, the
/// projection and the cloud motion neutralized, and the surface's mode and background depth.
/// While it stays the same and the camera stands still, the history converges.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Scene {
    pub(super) params: CloudParams,
    pub(super) surface_mode: u32,
    pub(super) background_depth: f32,
}

impl Scene {
    pub(super) fn new(params: &CloudParams, surface_mode: u32, background_depth: f32) -> Self {
        let params =
            CloudParams { view: Mat4::IDENTITY, proj: Mat4::IDENTITY, cloud_motion: [0.0; 3], ..params.clone() };
        Self { params, surface_mode, background_depth }
    }
}

/// This frame's temporal uniforms (see [`Temporal::advance`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct TemporalFrame {
    /// Subset n, this frame's pixel in the block (x, y), flags (1: the history is valid,
    /// 2: nothing changed for a whole Bayer cycle, so the history is exact).
    pub(super) uniforms: [u32; 4],
    /// The previous frame's view-projection (this frame's when there is none).
    pub(super) prev_view_proj: Mat4,
    /// The history buffer written this frame.
    pub(super) history: usize,
    /// Accumulation (see the module): the weight of this frame's samples in the history (1 =
    /// replace), the shift of the step jitter, and the rays' offset inside their cloud pixel.
    pub(super) accumulation: [f32; 4],
    /// A still view's samples are averaged at the output resolution this frame (below the
    /// output size): `Some(true)` when that average starts over, `Some(false)` when it goes on.
    pub(super) super_resolution: Option<bool>,
}

/// The per-frame state of the temporal reprojection.
#[derive(Default)]
pub(super) struct Temporal {
    frame: u64,
    prev_view_proj: Option<Mat4>,
    /// Cloud buffer size, subset and debug view of the last frame: a change resets the history.
    key: Option<(u32, u32, u32, u32)>,
    /// What the last frame showed, apart from the camera.
    last_scene: Option<Scene>,
    /// Frames since anything but the frame offset changed.
    pub(super) frames_unchanged: u64,
    /// History buffer written last frame.
    history: usize,
    /// Last frame averaged a sample at the output resolution (`super_resolution`).
    accumulating: bool,
}

impl Temporal {
    /// Steps to the next frame: `key` is (cloud width, height, subset, debug view code), the
    /// subset the march takes (1 under `CloudParams::march_every_pixel`); `temporal` is true
    /// when the history runs (a temporal subset, whether or not the march takes all pixels);
    /// `changed_volume` is true when the density's light volume or grid is rebuilt this frame.
    pub(super) fn advance(
        &mut self,
        key: (u32, u32, u32, u32),
        temporal: bool,
        scene: Scene,
        view_proj: Mat4,
        cloud_motion: [f32; 3],
        changed_volume: bool,
    ) -> TemporalFrame {
        let subset = key.2;
        let moved = self.prev_view_proj != Some(view_proj) || cloud_motion != [0.0; 3];
        if self.key != Some(key) || self.last_scene.is_none() {
            self.frame = 0;
            self.frames_unchanged = 0;
            self.prev_view_proj = None;
        } else if moved || self.last_scene.as_ref() != Some(&scene) || changed_volume {
            self.frames_unchanged = 0;
        } else {
            self.frames_unchanged += 1;
        }
        let history_valid = self.prev_view_proj.is_some();
        // Still: nothing has changed for a whole Bayer cycle, so every pixel of the history is
        // exact and it is taken as is.
        let still = history_valid && self.frames_unchanged >= (subset * subset) as u64;
        let offset = bayer_offset(subset, self.frame);
        let flags = history_valid as u32 | (still as u32) << 1;
        let history = if temporal { 1 - self.history } else { self.history };
        // Sample k of each pixel: the second cycle replaces the first (exact from then on),
        // each later one is averaged in.
        let cycle = self.frames_unchanged / (subset * subset) as u64;
        let k = if still && temporal { cycle } else { 1 };
        let weight = 1.0 / k.clamp(1, MAX_SAMPLES) as f32;
        let accumulating = k >= 2;
        let reset = accumulating && !self.accumulating;
        self.accumulating = accumulating;
        let flags = flags | (reset as u32) << 2;
        let [ox, oy] = subpixel_offset(k);
        let frame = TemporalFrame {
            uniforms: [subset, offset[0], offset[1], flags],
            prev_view_proj: self.prev_view_proj.unwrap_or(view_proj),
            history,
            accumulation: [weight, jitter_shift(k), ox, oy],
            super_resolution: accumulating.then_some(reset),
        };
        self.history = history;
        self.key = Some(key);
        self.last_scene = Some(scene);
        self.prev_view_proj = Some(view_proj);
        self.frame += 1;
        frame
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_subpixel_offsets_cover_the_pixel_evenly() {
        // Any 16 consecutive samples put between 2 and 6 points in each quarter of the pixel
        // (4 on average), and every offset stays inside it.
        for start in [2u64, 10, 50] {
            let mut quarters = [0u32; 4];
            for k in start..start + 16 {
                let [x, y] = subpixel_offset(k);
                assert!((-0.5..=0.5).contains(&x) && (-0.5..=0.5).contains(&y));
                quarters[(x >= 0.0) as usize + 2 * (y >= 0.0) as usize] += 1;
            }
            assert!(quarters.iter().all(|&q| (2..=6).contains(&q)), "{quarters:?}");
        }
        assert_eq!(subpixel_offset(1), [0.0; 2]);
        // Samples 1..=k for every odd k average the pixel's center (a still is not shifted).
        let mut sum = [0.0f64; 2];
        for k in 1..=65u64 {
            let [x, y] = subpixel_offset(k);
            sum = [sum[0] + x as f64, sum[1] + y as f64];
            if k % 2 == 1 {
                assert!(sum[0].abs() < 1.0e-6 && sum[1].abs() < 1.0e-6, "samples 1..={k} average {sum:?} / {k}");
            }
        }
    }

    #[test]
    fn a_still_view_replaces_for_two_cycles_then_averages_with_shifted_jitter() {
        let mut t = Temporal::default();
        let scene = Scene::new(&CloudParams::from_preset(&crate::Preset::default(), 16.0 / 9.0), 0, 1.0);
        let n = 2u32;
        let frames: Vec<TemporalFrame> = (0..5 * n * n)
            .map(|_| t.advance((64, 36, n, 0), true, scene.clone(), Mat4::IDENTITY, [0.0; 3], false))
            .collect();
        // The first two Bayer cycles replace the history with one sample at the step jitter.
        for f in &frames[..(2 * n * n) as usize] {
            assert_eq!(f.accumulation, [1.0, 0.0, 0.0, 0.0]);
        }
        // Then cycle k averages its k-th sample in, with the jitter shifted.
        for (k, cycle) in frames[(2 * n * n) as usize..].chunks((n * n) as usize).enumerate() {
            let k = k as u64 + 2;
            for f in cycle {
                assert_eq!(f.accumulation[0], 1.0 / k as f32, "cycle {k}");
                assert_eq!(f.accumulation[1], jitter_shift(k));
                assert!(f.accumulation[1] > 0.0 && f.accumulation[1] < 1.0);
                assert_eq!([f.accumulation[2], f.accumulation[3]], subpixel_offset(k));
                // The output-resolution average starts over with the first averaged sample.
                assert_eq!(f.super_resolution, Some(f.uniforms[3] & 4 != 0));
            }
        }
        assert_eq!(frames[(2 * n * n) as usize].super_resolution, Some(true));
        assert_eq!(frames[(2 * n * n) as usize + 1].super_resolution, Some(false));
        assert!(frames[..(2 * n * n) as usize].iter().all(|f| f.super_resolution.is_none()));
        // A change starts over.
        let moved = t.advance((64, 36, n, 0), true, scene, Mat4::from_translation(glam::Vec3::X), [0.0; 3], false);
        assert_eq!(moved.accumulation, [1.0, 0.0, 0.0, 0.0]);
        assert_eq!(moved.super_resolution, None);
        // Marching every pixel under a subset (`march_every_pixel`): a Bayer cycle of one
        // frame, the history written alternately, the k-th frame's sample averaged in.
        let mut every = Temporal::default();
        let scene_every = Scene::new(&CloudParams::from_preset(&crate::Preset::default(), 16.0 / 9.0), 0, 1.0);
        let frames: Vec<TemporalFrame> = (0..6)
            .map(|_| every.advance((64, 36, 1, 0), true, scene_every.clone(), Mat4::IDENTITY, [0.0; 3], false))
            .collect();
        let weights: Vec<f32> = frames.iter().map(|f| f.accumulation[0]).collect();
        assert_eq!(weights, [1.0, 1.0, 1.0 / 2.0, 1.0 / 3.0, 1.0 / 4.0, 1.0 / 5.0]);
        assert!(frames.windows(2).all(|w| w[0].history != w[1].history));
        assert_eq!(frames[2].accumulation[1], jitter_shift(2));
        assert_eq!(frames[2].super_resolution, Some(true));
        // Without temporal reuse there is no history to average into.
        let mut single = Temporal::default();
        let scene = Scene::new(&CloudParams::from_preset(&crate::Preset::default(), 16.0 / 9.0), 0, 1.0);
        for _ in 0..10 {
            let f = single.advance((64, 36, 1, 0), false, scene.clone(), Mat4::IDENTITY, [0.0; 3], false);
            assert_eq!(f.accumulation[0], 1.0);
        }
    }
}
