//! The light volume (optical depth toward the first four directional lights, at half the
//! density resolution, at least `light_volume_texels` a side: `light_volume_size`) and the
//! max-density grid of empty-space skipping (8^3-voxel cells), both computed by
//! `shaders/cloud_volume.wgsl` after the density or the lights change.
//!
//! The light volume is one `r16float` texture with the lights' volumes stacked along z
//! ([`LIGHT_SLOTS`] slots), which lavapipe samples about twice as fast as an `rgba16float`
//! texture of one light per channel (the march looks it up at every sample). WebGPU cannot
//! store to `r16float` from a shader: the build writes a buffer, copied into the texture.

pub(super) struct Volumes {
    pub(super) light: (wgpu::Texture, wgpu::TextureView),
    /// What the light volume's build writes, copied into `light`.
    pub(super) light_staging: wgpu::Buffer,
    pub(super) grid: (wgpu::Texture, wgpu::TextureView),
    pub(super) bind_group: Option<wgpu::BindGroup>,
    /// The density's size in voxels, which the light volume's is derived from.
    pub(super) density_size: [u32; 3],
}

pub(super) const LIGHT_VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R16Float;
/// Lights the light volume holds, one slot of the texture's depth each.
pub(super) const LIGHT_SLOTS: u32 = super::uniforms::LIGHT_VOLUME_CHANNELS as u32;

/// Bytes of one row of the light volume's staging buffer: `width` r16float texels padded for
/// `copy_buffer_to_texture`.
pub(super) fn light_row_bytes(width: u32) -> u32 {
    (width * 2).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

/// The light volume for slots of `slot` texels (x, y, z): its texture, `LIGHT_SLOTS` slots
/// deep, and its staging buffer.
pub(super) fn create_light_volume(
    device: &wgpu::Device,
    slot: [u32; 3],
) -> ((wgpu::Texture, wgpu::TextureView), wgpu::Buffer) {
    let extent = wgpu::Extent3d { width: slot[0], height: slot[1], depth_or_array_layers: LIGHT_SLOTS * slot[2] };
    let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST;
    let texture = crate::gpu::texture_with_view(
        device,
        "cloudscape light volume",
        extent,
        wgpu::TextureDimension::D3,
        LIGHT_VOLUME_FORMAT,
        usage,
    );
    let staging = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cloudscape light volume staging"),
        size: light_row_bytes(slot[0]) as u64 * slot[1] as u64 * (LIGHT_SLOTS * slot[2]) as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC,
        mapped_at_creation: false,
    });
    (texture, staging)
}
pub(super) const GRID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

pub(super) fn create_3d(
    device: &wgpu::Device,
    label: &str,
    size: [u32; 3],
    format: wgpu::TextureFormat,
) -> (wgpu::Texture, wgpu::TextureView) {
    let extent = wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: size[2] };
    let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING;
    crate::gpu::texture_with_view(device, label, extent, wgpu::TextureDimension::D3, format, usage)
}
