//! `ShadowPass`: a shadow map of the solids for the sun, so that solids shadow the ground and
//! each other, and cut light shafts in the clouds (the report's improvement 4.1: "we could use
//! traditional shadow mapping").
//!
//! Classic shadow mapping (Williams, "Casting Curved Shadows on Curved Surfaces", SIGGRAPH
//! 1978): the shadow-casting instances of a [`GBufferPass`] are rasterized into a depth texture
//! from the first directional light, with an orthographic projection fitted around their
//! bounds. The cloud pass compares against it with hardware percentage-closer filtering for
//! surfaces and for every view-ray sample inside the clouds. Points outside the map are lit.
//! The vertex stage is the G-buffer's (`shaders/gbuffer.wgsl`); alpha-masked materials (glTF
//! `MASK`) are drawn through a second pipeline whose fragment stage discards what their base
//! color texture cuts away, so that cut-outs cast cut-out shadows.

use crate::error::{Error, Result};
use crate::gbuffer::{vertex_layout, Bounds, Draw, GBufferPass, DEPTH_FORMAT};
use crate::gpu::{catch, uniform_buffer};
use glam::{Mat4, Vec3};

/// Creation options of a [`ShadowPass`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowDescriptor {
    /// Side of the square shadow map in texels.
    pub resolution: u32,
}

impl Default for ShadowDescriptor {
    fn default() -> Self {
        Self { resolution: 2048 }
    }
}

/// Renders the sun's shadow map.
pub struct ShadowPass {
    pipeline: wgpu::RenderPipeline,
    /// Alpha-masked casters: their texture's alpha against the cutoff.
    masked_pipeline: wgpu::RenderPipeline,
    camera_buffer: wgpu::Buffer,
    camera_bind_group: wgpu::BindGroup,
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    resolution: u32,
    light_view_proj: Option<Mat4>,
}

impl ShadowPass {
    /// Creates the depth-only pipeline (sharing `gbuffer`'s layouts) and the map.
    pub fn new(device: &wgpu::Device, gbuffer: &GBufferPass, desc: &ShadowDescriptor) -> Result<Self> {
        let max = device.limits().max_texture_dimension_2d;
        if desc.resolution == 0 || desc.resolution > max {
            return Err(Error::InvalidSize { width: desc.resolution, height: desc.resolution, max });
        }
        let (camera_layout, instance_layout) = gbuffer.vertex_layouts();
        catch(device, "creating the shadow pass", || {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("cloudscape shadow shader"),
                source: wgpu::ShaderSource::Wgsl(crate::shaders::gbuffer_module().into()),
            });
            // Opaque casters write depth only; alpha-masked ones test their texture's alpha
            // (fs_shadow_mask, with the material as group 2).
            let create = |label: &str, masked: bool| {
                let groups = [Some(camera_layout), Some(instance_layout), Some(gbuffer.material_layout())];
                let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some(label),
                    bind_group_layouts: if masked { &groups } else { &groups[..2] },
                    immediate_size: 0,
                });
                device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
                    label: Some(label),
                    layout: Some(&layout),
                    vertex: wgpu::VertexState {
                        module: &module,
                        entry_point: Some("vs_main"),
                        compilation_options: Default::default(),
                        buffers: &[Some(vertex_layout())],
                    },
                    primitive: wgpu::PrimitiveState { cull_mode: None, ..Default::default() },
                    depth_stencil: Some(wgpu::DepthStencilState {
                        format: DEPTH_FORMAT,
                        depth_write_enabled: Some(true),
                        depth_compare: Some(wgpu::CompareFunction::Less),
                        stencil: Default::default(),
                        bias: wgpu::DepthBiasState { constant: 2, slope_scale: 2.0, clamp: 0.0 },
                    }),
                    multisample: Default::default(),
                    fragment: masked.then(|| wgpu::FragmentState {
                        module: &module,
                        entry_point: Some("fs_shadow_mask"),
                        compilation_options: Default::default(),
                        targets: &[],
                    }),
                    multiview_mask: None,
                    cache: None,
                })
            };
            let pipeline = create("cloudscape shadow pipeline", false);
            let masked_pipeline = create("cloudscape shadow pipeline (alpha mask)", true);
            let camera_buffer = uniform_buffer(device, "cloudscape shadow camera", 64);
            let camera_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape shadow camera bind group"),
                layout: camera_layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: camera_buffer.as_entire_binding() }],
            });
            let texture = device.create_texture(&wgpu::TextureDescriptor {
                label: Some("cloudscape shadow map"),
                size: wgpu::Extent3d { width: desc.resolution, height: desc.resolution, depth_or_array_layers: 1 },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format: DEPTH_FORMAT,
                usage: wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
                view_formats: &[],
            });
            let view = texture.create_view(&Default::default());
            Self {
                pipeline,
                masked_pipeline,
                camera_buffer,
                camera_bind_group,
                texture,
                view,
                resolution: desc.resolution,
                light_view_proj: None,
            }
        })
    }

    /// Fits the light's orthographic projection around `casters` (world bounds) for a light
    /// in direction `toward_light`. With no casters the map is inactive (everything lit).
    pub fn prepare(&mut self, queue: &wgpu::Queue, toward_light: Vec3, casters: Bounds) {
        self.light_view_proj = light_matrix(toward_light, casters);
        if let Some(m) = self.light_view_proj {
            queue.write_buffer(&self.camera_buffer, 0, bytemuck::cast_slice(&m.to_cols_array()));
        }
    }

    /// Clears the map and draws the casters of `gbuffer` into it.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder, gbuffer: &GBufferPass) {
        self.record_timed(encoder, gbuffer, None);
    }

    /// Like [`record`](Self::record), writing GPU timestamps at the start and end of the pass.
    pub fn record_timed(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        gbuffer: &GBufferPass,
        timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) {
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("cloudscape shadow pass"),
            color_attachments: &[],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: timestamps,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        if self.light_view_proj.is_some() {
            pass.set_bind_group(0, &self.camera_bind_group, &[]);
            gbuffer.draw_instances(&mut pass, Draw::Shadow { opaque: &self.pipeline, masked: &self.masked_pipeline });
        }
    }

    /// World-to-shadow-clip matrix of the last [`prepare`](Self::prepare), or `None` when inactive.
    pub fn light_view_proj(&self) -> Option<Mat4> {
        self.light_view_proj
    }

    /// The shadow map (`depth32float`).
    pub fn view(&self) -> &wgpu::TextureView {
        &self.view
    }

    /// The shadow map texture.
    pub fn texture(&self) -> &wgpu::Texture {
        &self.texture
    }

    /// Side of the map in texels.
    pub fn resolution(&self) -> u32 {
        self.resolution
    }
}

/// An orthographic light matrix that holds `casters`, looking along `-toward_light`.
pub fn light_matrix(toward_light: Vec3, casters: Bounds) -> Option<Mat4> {
    let dir = toward_light.try_normalize()?;
    if casters.is_empty() || !casters.min.is_finite() || !casters.max.is_finite() {
        return None;
    }
    let center = (casters.min + casters.max) * 0.5;
    let radius = ((casters.max - casters.min).length() * 0.5).max(1.0);
    let up = if dir.y.abs() > 0.99 { Vec3::Z } else { Vec3::Y };
    let view = glam::camera::rh::view::look_at_mat4(center + dir * radius * 2.0, center, up);
    let b = casters.transformed(view);
    // View space looks down -Z: distances in front of the light are -z.
    let margin = radius * 0.02;
    let proj = glam::camera::rh::proj::directx::orthographic(
        b.min.x - margin,
        b.max.x + margin,
        b.min.y - margin,
        b.max.y + margin,
        (-b.max.z - margin).max(0.0),
        -b.min.z + margin,
    );
    Some(proj * view)
}
