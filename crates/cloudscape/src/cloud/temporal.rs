//! Temporal reprojection's per-frame state: which pixel of each `n x n` block is marched this
//! frame (Bayer order), whether the history is valid or exact, and which history buffer is
//! written. The reprojection itself is `fs_resolve` in `shaders/cloud_composite.wgsl`.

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
}

impl Temporal {
    /// Steps to the next frame: `key` is (cloud width, height, subset, debug view code);
    /// `changed_volume` is true when the density's light volume or grid is rebuilt this frame.
    pub(super) fn advance(
        &mut self,
        key: (u32, u32, u32, u32),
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
        let history = if subset > 1 { 1 - self.history } else { self.history };
        let frame = TemporalFrame {
            uniforms: [subset, offset[0], offset[1], flags],
            prev_view_proj: self.prev_view_proj.unwrap_or(view_proj),
            history,
        };
        self.history = history;
        self.key = Some(key);
        self.last_scene = Some(scene);
        self.prev_view_proj = Some(view_proj);
        self.frame += 1;
        frame
    }
}
