//! The light volume (optical depth toward the first four directional lights, at half the
//! density resolution, at least `light_volume_texels` a side: `light_volume_size`) and the
//! max-density grid of empty-space skipping (8^3-voxel cells), both computed by
//! `shaders/cloud_volume.wgsl` after the density or the lights change.

pub(super) struct Volumes {
    pub(super) light: (wgpu::Texture, wgpu::TextureView),
    pub(super) grid: (wgpu::Texture, wgpu::TextureView),
    pub(super) bind_group: Option<wgpu::BindGroup>,
    /// The density's size in voxels, which the light volume's is derived from.
    pub(super) density_size: [u32; 3],
}

pub(super) const LIGHT_VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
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
