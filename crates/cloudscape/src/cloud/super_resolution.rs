//! A still view's temporal super-resolution below the output size: the output-resolution
//! history of `fs_accumulate` (`shaders/cloud_composite.wgsl`; the algorithm is in
//! `temporal.rs`'s module text).
//!
//! While the camera and the scene stay still, each accumulation sample moves the rays inside
//! their cloud pixel, and `fs_accumulate` averages each ray into the output pixel it falls in
//! (a box filter of the output pixel's footprint), with the upsampled cloud buffer as the
//! prior of pixels that hold few samples. The composite then reads these clouds at the output
//! resolution instead of upsampling. The targets (two means, two weights, the clouds) are
//! made on first use, so a pass that never renders a still view below the output size does
//! not hold them.

use super::{Targets, AUX_FORMAT, HDR_FORMAT};
use crate::gpu::{render_target, texture_entry};

type Target = (wgpu::Texture, wgpu::TextureView);

/// The output-resolution history and its bind groups (for one set of cloud targets).
pub(super) struct SuperResolution {
    /// The running mean of each output pixel's samples (rgb in-scattering, a transmittance).
    mean: [Target; 2],
    /// The total weight of the mean (x).
    weight: [Target; 2],
    /// The clouds the composite reads: the mean blended with the upsampled prior.
    clouds: Target,
    /// `fs_accumulate`'s group 1, by [cloud history read][output history read].
    groups: [[wgpu::BindGroup; 2]; 2],
    /// The composite's group 1 that reads `clouds` (its binding 1, `fresh_aux`, is read only
    /// when upsampling, which this composite does not: any texture of the layout's kind).
    pub(super) composite_group: wgpu::BindGroup,
    /// The output history written last.
    written: usize,
}

impl SuperResolution {
    /// The formats of `fs_accumulate`'s targets: mean, weight, clouds.
    pub(super) const FORMATS: [wgpu::TextureFormat; 3] = [HDR_FORMAT, AUX_FORMAT, HDR_FORMAT];

    pub(super) fn new(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        composite_layout: &wgpu::BindGroupLayout,
        t: &Targets,
        (width, height): (u32, u32),
    ) -> Self {
        let target = |label, format| render_target(device, label, width, height, format);
        let mean = [
            target("cloudscape super-resolution mean 0", HDR_FORMAT),
            target("cloudscape super-resolution mean 1", HDR_FORMAT),
        ];
        let weight = [
            target("cloudscape super-resolution weight 0", AUX_FORMAT),
            target("cloudscape super-resolution weight 1", AUX_FORMAT),
        ];
        let clouds = target("cloudscape super-resolution clouds", HDR_FORMAT);
        let group = |h: usize, a: usize| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape super-resolution bind group"),
                layout,
                entries: &[
                    texture_entry(0, &t.history_color[h].1),
                    texture_entry(1, &t.history_aux[h].1),
                    texture_entry(2, &mean[a].1),
                    texture_entry(3, &weight[a].1),
                    texture_entry(4, &t.march_color.1),
                ],
            })
        };
        let groups = [[group(0, 0), group(0, 1)], [group(1, 0), group(1, 1)]];
        let composite_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("cloudscape super-resolution composite bind group"),
            layout: composite_layout,
            entries: &[texture_entry(0, &clouds.1), texture_entry(1, &weight[0].1)],
        });
        Self { mean, weight, clouds, groups, composite_group, written: 1 }
    }

    /// Steps to the next frame's output history; returns it.
    pub(super) fn advance(&mut self) -> usize {
        self.written = 1 - self.written;
        self.written
    }

    /// The color attachments of the frame that writes output history `w`.
    pub(super) fn views(&self, w: usize) -> [&wgpu::TextureView; 3] {
        [&self.mean[w].1, &self.weight[w].1, &self.clouds.1]
    }

    /// `fs_accumulate`'s group 1 for the frame that resolved into cloud history `history` and
    /// writes output history `w` (reading the other one).
    pub(super) fn group(&self, history: usize, w: usize) -> &wgpu::BindGroup {
        &self.groups[history][1 - w]
    }
}
