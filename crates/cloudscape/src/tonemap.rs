//! `TonemapPass`: maps the linear HDR output to display colors.
//!
//! `ACES(exposure * radiance)` with Krzysztof Narkowicz's fit of the ACES filmic curve (2015),
//! then the sRGB transfer function (IEC 61966-2-1): by the hardware for `*-srgb` targets, in
//! the shader otherwise. [`tonemap_pixel`] is the same curve on the CPU; the reference tests
//! compare images through it, so a test never depends on the GPU tonemap. See
//! `shaders/tonemap.wgsl`.

use crate::error::{check_f32, Result};
use crate::gpu::{catch, draw_fullscreen, fullscreen_pipeline, uniform_buffer};

/// Creation options of a [`TonemapPass`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TonemapDescriptor {
    /// Format of the targets the pass will draw into (e.g. the swapchain format).
    pub target_format: wgpu::TextureFormat,
}

crate::gpu::uniforms! {
    /// Uniforms of the tonemap shader. Twin of `TonemapUniforms` in `shaders/tonemap.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct TonemapUniforms {
        /// Linear exposure multiplier.
        pub exposure: f32,
        /// Padding.
        pub _pad: [u32; 3],
    }
}

/// Draws a tonemapped copy of an HDR texture into a target.
pub struct TonemapPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    bind_group: Option<wgpu::BindGroup>,
}

impl TonemapPass {
    /// Creates the pipeline for targets of `desc.target_format`.
    pub fn new(device: &wgpu::Device, desc: &TonemapDescriptor) -> Result<Self> {
        catch(device, "creating the tonemap pass", || {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("cloudscape tonemap shader"),
                source: wgpu::ShaderSource::Wgsl(crate::shaders::tonemap_module().into()),
            });
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape tonemap bind group layout"),
                entries: &[
                    wgpu::BindGroupLayoutEntry {
                        binding: 0,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Buffer {
                            ty: wgpu::BufferBindingType::Uniform,
                            has_dynamic_offset: false,
                            min_binding_size: None,
                        },
                        count: None,
                    },
                    wgpu::BindGroupLayoutEntry {
                        binding: 1,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Texture {
                            sample_type: wgpu::TextureSampleType::Float { filterable: false },
                            view_dimension: wgpu::TextureViewDimension::D2,
                            multisampled: false,
                        },
                        count: None,
                    },
                ],
            });
            // The sRGB curve is compiled in only for a target that does not encode it: this
            // Mesa runs the body of a runtime branch on every pixel whichever way it goes.
            let encode = if desc.target_format.is_srgb() { 0.0 } else { 1.0 };
            let pipeline = fullscreen_pipeline(
                device,
                "cloudscape tonemap pipeline",
                &module,
                &layout,
                desc.target_format,
                &[("ENCODE_SRGB", encode)],
            );
            let uniforms =
                uniform_buffer(device, "cloudscape tonemap uniforms", std::mem::size_of::<TonemapUniforms>());
            Self { pipeline, layout, uniforms, bind_group: None }
        })
    }

    /// Binds the HDR texture to read (e.g. [`CloudPass::output_view`](crate::CloudPass::output_view)).
    /// Call again when that texture is recreated (after a resize).
    pub fn bind(&mut self, device: &wgpu::Device, hdr: &wgpu::TextureView) -> Result<()> {
        let group = catch(device, "binding the tonemap input", || {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape tonemap bind group"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: self.uniforms.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(hdr) },
                ],
            })
        })?;
        self.bind_group = Some(group);
        Ok(())
    }

    /// Uploads the exposure.
    pub fn prepare(&self, queue: &wgpu::Queue, exposure: f32) -> Result<()> {
        check_f32("output.exposure", exposure, 0.0, 1.0e4)?;
        let u = TonemapUniforms { exposure, _pad: [0; 3] };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        Ok(())
    }

    /// Records the tonemap into `target` (same size as the bound HDR texture).
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, target: &wgpu::TextureView) {
        self.record_timed(encoder, target, None);
    }

    /// Like [`record`](Self::record), writing GPU timestamps at the start and end of the pass.
    pub fn record_timed(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        target: &wgpu::TextureView,
        timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) {
        draw_fullscreen(
            encoder,
            "cloudscape tonemap pass",
            target,
            &self.pipeline,
            self.bind_group.as_ref(),
            timestamps,
        );
    }
}

/// Narkowicz's ACES fit, per channel, clamped to [0, 1].
pub fn aces_narkowicz(x: f32) -> f32 {
    ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
}

/// The sRGB transfer function (linear -> encoded), for values in [0, 1].
pub fn srgb_encode(c: f32) -> f32 {
    if c <= 0.003_130_8 {
        c * 12.92
    } else {
        1.055 * c.powf(1.0 / 2.4) - 0.055
    }
}

/// The display mapping of the renderer on the CPU: exposure, ACES fit, sRGB, 8 bits.
/// NaN and negative radiance map to black.
pub fn tonemap_pixel(rgb: [f32; 3], exposure: f32) -> [u8; 3] {
    rgb.map(|c| {
        let c = if c.is_finite() { c.max(0.0) } else { 0.0 };
        (srgb_encode(aces_narkowicz(c * exposure)) * 255.0 + 0.5) as u8
    })
}

/// Tonemaps a whole linear RGBA image to RGBA8 (alpha 255).
pub fn tonemap_image(pixels: &[[f32; 4]], exposure: f32) -> Vec<u8> {
    pixels
        .iter()
        .flat_map(|p| {
            let [r, g, b] = tonemap_pixel([p[0], p[1], p[2]], exposure);
            [r, g, b, 255]
        })
        .collect()
}
