//! Sample counts, resolution and the accelerations of the march; the quality levels.

use super::param::{flag, invalid, range, Widget};
use crate::error::Result;
use serde::{Deserialize, Serialize};

crate::params! {
    /// Sample counts and resolution.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct QualityParams {
        /// The box's density volume size in voxels (x, y, z); each side up to the device's 3D
        /// texture limit (checked when the [`DensityPass`](crate::DensityPass) is created).
        pub volume_size: [u32; 3] = [128, 128, 128], range(1.0, 16384.0).widget(Widget::Drag).step(1.0);
        /// Side of the cloud layer's base-shape noise texture in texels (the detail texture is
        /// half of it, at least 8); baked once per noise change.
        pub noise_size: u32 = 64, range(16.0, 256.0);
        /// Samples along each view ray inside the domain (the box, or the thickest layer).
        pub primary_steps: u32 = 64, range(1.0, 4096.0);
        /// Samples along each light ray marched per sample (point lights, the layers, the box
        /// without the light volume); the light volume's rays take at least 16. 0: no light
        /// march (fully lit).
        pub light_steps: u32 = 6, range(0.0, 256.0);
        /// Longest light ray marched per sample (as `light_steps`). The light volume's rays,
        /// computed once per change, always reach the domain's boundary.
        pub light_march_distance: f32 = 800.0, range(1.0, 1.0e6).unit("m");
        /// Per-pixel jitter of the sample positions (0 = none, 1 = a full step); hides banding.
        pub jitter: f32 = 1.0, range(0.0, 1.0);
        /// The view march stops once the transmittance falls below this. 0.1% by default (High
        /// and Ultra): at 1% the light a ray drops beyond the cut showed against the path
        /// tracer, where a slab seen from below forward-scatters a sun overhead (2.7% error at
        /// High against 1.3%), for 0-9% more march time; Low and Medium stop at 1%.
        pub transmittance_cutoff: f32 = 0.001, range(0.0, 1.0);
        /// Side of the sun's shadow map of the solids in texels (0 turns solid shadows off).
        pub shadow_map_resolution: u32 = 2048, range(0.0, 8192.0);
        /// Light volume: the optical depth toward each of the first four directional lights is
        /// precomputed into a 3D texture (half the density resolution, at least
        /// `light_volume_texels` a side) once per density or light change, its rays reaching the
        /// domain's boundary, and looked up at every sample. `false` marches toward the light at
        /// every sample (the exact reference mode). Point lights are always marched. The box
        /// only: the cloud layers always march toward the light.
        pub light_volume: bool = true, flag();
        /// The light volume's least side in texels: each side is the larger of this and half
        /// the density's (and at most 4 texels per density voxel). Finer texels follow a
        /// sunlit skin more closely, and cost a longer rebuild after each change of the
        /// density or the lights (about 8x from 64 to 128); the march's lookups cost the same.
        /// Under temporal reuse a still view rebuilds a coarser volume at 128 once.
        pub light_volume_texels: u32 = 128, range(16.0, 128.0);
        /// Empty-space skipping. The box: a coarse grid of the maximum density (8^3 voxels a cell)
        /// lets view rays jump over empty cells; lossless, the samples taken are the same as
        /// without it. The layers: coarse then fine, every 2nd to 4th sample through empty air.
        pub empty_space_skipping: bool = true, flag();
        /// Cloud march resolution as a fraction of the output size; the clouds are upscaled with
        /// depth-aware weights so that their edges stay sharp against solids.
        pub resolution_scale: f32 = 1.0, range(0.25, 1.0);
        /// Temporal reprojection: each frame marches one pixel of every `n x n` block (1 = off,
        /// 2 = a quarter, 4 = a sixteenth of the pixels), in Bayer order, and reprojects the
        /// others from the previous frames with the camera and cloud motion, clamped to the fresh
        /// neighbours. With a still camera and static clouds the image converges to the image
        /// without it after `n * n` frames. 1, 2 or 4.
        pub temporal_subset: u32 = 1, range(1.0, 4.0);
        /// Samples per output pixel that a still view averages
        /// ([`Renderer::render_converged`](crate::Renderer::render_converged), `still`, the
        /// editor's still mode): each marches the pixel again from another point of it
        /// (antithetic pairs of the R2 sequence) with another placement of its steps, so the
        /// image converges to the pixels' averages, antialiased, rather than to one ray
        /// through each centre. Below the output size each cloud pixel takes this many for
        /// every output pixel it covers (see [`still_samples`](Self::still_samples)). 1: one frame,
        /// each pixel marched once through its centre (without a temporal subset). A frame's
        /// cost does not change; a still takes `2 + samples` frames (n^2 times that under a
        /// subset `n` when the view is not marched every pixel).
        pub samples_per_pixel: u32 = STILL_SAMPLES, range(1.0, 64.0);
    }
}

impl QualityParams {
    /// Rejects NaN and out-of-range values, naming the field. The volume size is checked
    /// against the device when the [`DensityPass`](crate::DensityPass) is created.
    pub fn validate(&self) -> Result<()> {
        let subset = || {
            invalid(
                "quality.temporal_subset",
                self.temporal_subset.to_string(),
                "1 (off), 2 (a quarter of the pixels per frame) or 4 (a sixteenth)",
            )
        };
        match super::param::check(self, "quality") {
            Err(crate::Error::InvalidParameter { field, .. }) if field == "quality.temporal_subset" => Err(subset()),
            Err(e) => Err(e),
            Ok(()) if ![1, 2, 4].contains(&self.temporal_subset) => Err(subset()),
            Ok(()) => Ok(()),
        }
    }

    /// The exact reference mode: a light march at every sample, no empty-space skipping, full
    /// resolution, no temporal reuse (other fields as given). Reference tests render in it.
    pub fn reference(self) -> Self {
        Self { light_volume: false, empty_space_skipping: false, resolution_scale: 1.0, temporal_subset: 1, ..self }
    }

    /// The naive configuration the benchmark compares against: [`reference`](Self::reference)
    /// and no early termination either (every ray takes all its steps), one ray through each
    /// pixel's centre (a still of it is one frame, `samples_per_pixel = 1`).
    pub fn naive(self) -> Self {
        Self { transmittance_cutoff: 0.0, samples_per_pixel: 1, ..self.reference() }
    }

    /// The fields that do not apply to the domain in use (the editor greys them out).
    pub fn unused_fields(layer: bool) -> &'static [&'static str] {
        if layer {
            &["volume_size", "light_volume", "light_volume_texels"]
        } else {
            &["noise_size"]
        }
    }

    /// True when the image is built over several frames (temporal reprojection on).
    pub fn is_interactive(&self) -> bool {
        self.temporal_subset > 1
    }

    /// Frames a still view takes to converge under [`Renderer::render`](crate::Renderer::render)
    /// (1 without temporal reuse: `render` marches each pixel once a frame through its centre,
    /// and only [`converged_frames_every_pixel`](Self::converged_frames_every_pixel) averages
    /// more samples). With a temporal subset n each frame marches 1/n^2 of the pixels: after
    /// n^2 unchanged frames the history is exact, one more Bayer cycle replaces the pixels
    /// clamped before that (each through its centre), and each further cycle marches every
    /// pixel again from another point of it (antithetic pairs, so that the points average the
    /// centre) with another placement of its steps, and averages it in, below the output size
    /// into the output pixel it falls in. This returns n^2 (2 + [`still_samples`](Self::still_samples)):
    /// the average of the centre's sample and `still_samples` more per cloud pixel. Rendering
    /// on keeps refining it.
    ///
    /// A light volume coarser than 128 texels a side (`light_volume_texels`, Low and Medium:
    /// quick to rebuild while the sun or the density changes) is rebuilt at 128 once the view
    /// has stood still for a Bayer cycle, and kept until the density or the lights change:
    /// that adds n^2 + 1 frames (the cycle before, and the frame of the rebuild, after which
    /// the history starts over). (The cloud layers have no light volume; there the estimate
    /// is that many frames long.)
    pub fn converged_frames(&self) -> u32 {
        if self.temporal_subset.max(1) == 1 {
            return 1;
        }
        self.frames_to_converge(self.temporal_subset)
    }

    /// [`converged_frames`](Self::converged_frames) when each frame marches every pixel
    /// (`CloudParams::march_every_pixel`, as [`Renderer::render_converged`](crate::Renderer::render_converged)
    /// does): the same samples per pixel, with a Bayer cycle of one frame, so
    /// 2 + [`still_samples`](Self::still_samples) frames, and 2 more for the light volume's
    /// rebuild. Without a temporal subset too: the history then runs for the still alone (1
    /// frame when `samples_per_pixel` is 1; High, 8 samples: 10 frames).
    pub fn converged_frames_every_pixel(&self) -> u32 {
        self.frames_to_converge(1)
    }

    /// True when a still view marched every pixel keeps a history to average its samples in
    /// (a temporal subset, or more than one sample per pixel).
    pub(crate) fn accumulates_when_still(&self) -> bool {
        self.temporal_subset > 1 || self.samples_per_pixel > 1
    }

    /// The frames a still view converges in when each frame marches `1 / march_subset^2` of
    /// the pixels (see [`converged_frames`](Self::converged_frames)).
    fn frames_to_converge(&self, march_subset: u32) -> u32 {
        if !self.accumulates_when_still() {
            return 1;
        }
        let n = march_subset;
        let upgrade = if self.rebuilds_light_volume_when_still() { n * n + 1 } else { 0 };
        n * n * (2 + self.still_samples()) + upgrade
    }

    /// A still view under temporal reuse rebuilds this light volume at
    /// `LIGHT_VOLUME_MAX_TEXELS` (see [`converged_frames`](Self::converged_frames); the pass
    /// also needs a box domain and a backend with the light volume).
    pub(crate) fn rebuilds_light_volume_when_still(&self) -> bool {
        self.temporal_subset > 1
            && self.light_volume
            && self.light_volume_texels < crate::cloud::LIGHT_VOLUME_MAX_TEXELS
    }

    /// Samples per cloud pixel that a converged still view averages: `samples_per_pixel`,
    /// and below the output size that many for each output pixel the cloud pixel covers (32
    /// at half resolution, 128 at a quarter with the default 8). Each output pixel then
    /// averages about as many of its own points as a full-resolution still's: what is left of
    /// the error beside the references' is mostly that noise. Capped at four times
    /// `samples_per_pixel` as this was, a quarter resolution's output pixels got 2 samples
    /// each: the interactive rung at 1/4 resolution, 1/4 of the pixels, converged after the
    /// camera stopped, was 5.1% off the hold-out references (single scattering, mean), and
    /// 2.6% with 128 (half resolution's: 2.3%); a quarter-resolution frame marches a quarter
    /// of the rays, so its still costs about what half resolution's does.
    /// Measured on the hold-out scenes at half resolution (lavapipe, single scattering, with
    /// the 128-texel light volume of a still view), mean / worst, 16 -> 32 -> 64 samples:
    /// Medium 4.2% / 6.5% (the backlit tower) -> 3.4% / 5.3% -> 3.1% / 4.3%, Low 4.7% / 6.9%
    /// (the field under a low sun) -> 3.9% / 5.6% -> 3.5% / 5.5%, against Medium at full
    /// resolution 3.2% / 5.0% (8 samples). 32 keeps a Low still at 35 frames (1.4 s -> 2.2 s
    /// for the box at 640x360); before that, 8 -> 16 -> 32 had taken Low's backlit tower from
    /// 11.8% to 10.7% and 9.5% with the 64-texel volume.
    pub fn still_samples(&self) -> u32 {
        let spp = self.samples_per_pixel.max(1);
        let scale = self.resolution_scale.clamp(0.25, 1.0);
        (spp as f32 / (scale * scale)).ceil() as u32
    }
}

/// The default of [`QualityParams::samples_per_pixel`]: the samples a still view averages per
/// output pixel. Measured on the hold-out scenes (lavapipe, mean single-scattering error),
/// 1 sample -> 8: Low 9.1% -> 8.0% (the cumulus field under a 10-degree sun 16.4% -> 10.3%),
/// Medium 7.9% -> 7.7%, before the samples moved over the output pixels (super-resolution),
/// which took the worst scene, the backlit tower's thin rims, from 18.6% (the half
/// resolution's upsampling) to 10.7%. Without a temporal subset (High, Ultra), 1 sample (one
/// ray through each pixel's centre) -> 1 + 8 (2x2 rays per reference pixel): High's mean
/// 2.9% -> 2.6%, worst 4.2% -> 3.8% (the backlit tower).
pub const STILL_SAMPLES: u32 = 8;

/// Quality levels: complete [`QualityParams`] from cheap to expensive. Every level uses the
/// light volume and empty-space skipping; [`QualityParams::reference`] is the exact mode.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum QualityLevel {
    /// 64^3 volume, 32 steps, half resolution, 1/16 of the pixels per frame, a light volume
    /// of 64 texels a side (quick to rebuild while the sun moves).
    Low,
    /// 128^3 volume, 48 steps, half resolution, 1/4 of the pixels per frame, a light volume of
    /// 64 texels a side.
    Medium,
    /// 128^3 volume, 64 steps, full resolution, no temporal reuse (the default).
    High,
    /// 192^3 volume, 128 steps, 8 light steps, full resolution.
    Ultra,
}

impl QualityLevel {
    /// Every level, cheap to expensive.
    pub const ALL: [QualityLevel; 4] =
        [QualityLevel::Low, QualityLevel::Medium, QualityLevel::High, QualityLevel::Ultra];

    /// The parameters of this level.
    pub fn params(self) -> QualityParams {
        let base = QualityParams::default();
        match self {
            QualityLevel::Low => QualityParams {
                volume_size: [64, 64, 64],
                light_volume_texels: 64,
                primary_steps: 32,
                light_steps: 4,
                resolution_scale: 0.5,
                temporal_subset: 4,
                transmittance_cutoff: 0.01,
                ..base
            },
            QualityLevel::Medium => QualityParams {
                primary_steps: 48,
                resolution_scale: 0.5,
                temporal_subset: 2,
                light_volume_texels: 64,
                transmittance_cutoff: 0.01,
                ..base
            },
            QualityLevel::High => base,
            QualityLevel::Ultra => {
                QualityParams { volume_size: [192, 192, 192], primary_steps: 128, light_steps: 8, ..base }
            }
        }
    }

    /// The level's name.
    pub fn name(self) -> &'static str {
        match self {
            QualityLevel::Low => "Low",
            QualityLevel::Medium => "Medium",
            QualityLevel::High => "High",
            QualityLevel::Ultra => "Ultra",
        }
    }
}
