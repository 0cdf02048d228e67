//! The viewport's image, drawn into egui's frame by a pipeline of its own (an egui paint
//! callback) instead of as an egui image.
//!
//! egui-wgpu's fragment shader branches on its texture-filtering option and its wrap modes
//! (integer modulos). Mesa 22.3's lavapipe runs every branch body whether or not a lane takes
//! it, so each pixel of an egui mesh costs about 30 ns there: at the default window the
//! viewport's 700x784 image took 16.5 ms a frame, and the panels' background fills another
//! 30 ms (the editor clears the frame to the panel colour instead, see `EditorApp`). This
//! pipeline draws one triangle over the callback's rectangle with one bilinear fetch per pixel
//! and no blending (the image is opaque). The texture holds sRGB-encoded bytes in a unorm
//! format ([`VIEWPORT_FORMAT`](crate::viewport::VIEWPORT_FORMAT)), as egui's native textures
//! do: written as they are to a unorm frame, decoded for an sRGB one (`DECODE_SRGB`).
//!
//! The uv run 0..1 over the callback's rectangle; a clip rectangle shows part of it (the A/B
//! split).

use std::sync::Arc;

const SHADER: &str = r#"
@group(0) @binding(0) var image: texture_2d<f32>;
@group(0) @binding(1) var image_sampler: sampler;
// The frame is sRGB: decode the image's sRGB-encoded bytes (the hardware encodes them again).
override DECODE_SRGB: bool = false;

struct VsOut {
    @builtin(position) position: vec4<f32>,
    @location(0) uv: vec2<f32>,
}

// One triangle covering the viewport (egui sets it to the callback's rectangle).
@vertex
fn vs_main(@builtin(vertex_index) i: u32) -> VsOut {
    let p = vec2<f32>(f32((i << 1u) & 2u), f32(i & 2u));
    var out: VsOut;
    out.position = vec4<f32>(p * 2.0 - 1.0, 0.0, 1.0);
    out.uv = vec2<f32>(p.x, 1.0 - p.y);
    return out;
}

@fragment
fn fs_main(in: VsOut) -> @location(0) vec4<f32> {
    var c = textureSampleLevel(image, image_sampler, in.uv, 0.0).rgb;
    if DECODE_SRGB {
        c = select(pow((c + 0.055) / 1.055, vec3<f32>(2.4)), c / 12.92, c <= vec3<f32>(0.04045));
    }
    return vec4<f32>(c, 1.0);
}
"#;

/// The pipeline, kept in egui-wgpu's callback resources (made on first use).
struct Blit {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    sampler: wgpu::Sampler,
}

impl Blit {
    fn new(device: &wgpu::Device, target: wgpu::TextureFormat) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("cloudscape-editor viewport blit"),
            source: wgpu::ShaderSource::Wgsl(SHADER.into()),
        });
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("cloudscape-editor viewport blit bind group layout"),
            entries: &[
                wgpu::BindGroupLayoutEntry {
                    binding: 0,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Texture {
                        sample_type: wgpu::TextureSampleType::Float { filterable: true },
                        view_dimension: wgpu::TextureViewDimension::D2,
                        multisampled: false,
                    },
                    count: None,
                },
                wgpu::BindGroupLayoutEntry {
                    binding: 1,
                    visibility: wgpu::ShaderStages::FRAGMENT,
                    ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                    count: None,
                },
            ],
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("cloudscape-editor viewport blit pipeline layout"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let constants = [("DECODE_SRGB", if target.is_srgb() { 1.0 } else { 0.0 })];
        let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("cloudscape-editor viewport blit pipeline"),
            layout: Some(&pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("vs_main"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("fs_main"),
                compilation_options: wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() },
                targets: &[Some(wgpu::ColorTargetState {
                    format: target,
                    blend: None,
                    write_mask: wgpu::ColorWrites::ALL,
                })],
            }),
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            multiview_mask: None,
            cache: None,
        });
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("cloudscape-editor viewport blit sampler"),
            mag_filter: wgpu::FilterMode::Linear,
            min_filter: wgpu::FilterMode::Linear,
            ..Default::default()
        });
        Self { pipeline, layout, sampler }
    }
}

/// Drops the pipeline (after a lost device): the next [`BlitImage::new`] makes it again.
pub fn forget(rs: &egui_wgpu::RenderState) {
    rs.renderer.write().callback_resources.remove::<Blit>();
}

/// An image the blit can draw: a bind group of its texture view.
#[derive(Clone)]
pub struct BlitImage(Arc<wgpu::BindGroup>);

impl BlitImage {
    /// The image of `view` (a 2D view of a filterable texture), for egui's frame on `rs`.
    pub fn new(rs: &egui_wgpu::RenderState, view: &wgpu::TextureView) -> Self {
        let mut renderer = rs.renderer.write();
        let resources = &mut renderer.callback_resources;
        if resources.get::<Blit>().is_none() {
            resources.insert(Blit::new(&rs.device, rs.target_format));
        }
        let blit = resources.get::<Blit>().expect("inserted above");
        let group = rs.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("cloudscape-editor viewport blit bind group"),
            layout: &blit.layout,
            entries: &[
                wgpu::BindGroupEntry { binding: 0, resource: wgpu::BindingResource::TextureView(view) },
                wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&blit.sampler) },
            ],
        });
        Self(Arc::new(group))
    }

    /// Draws the image over `rect` with `painter` (its clip rectangle applies).
    pub fn paint(&self, painter: &egui::Painter, rect: egui::Rect) {
        painter.add(egui_wgpu::Callback::new_paint_callback(rect, self.clone()));
    }
}

impl egui_wgpu::CallbackTrait for BlitImage {
    fn paint(
        &self,
        _info: egui::PaintCallbackInfo,
        render_pass: &mut wgpu::RenderPass<'static>,
        resources: &egui_wgpu::CallbackResources,
    ) {
        let Some(blit) = resources.get::<Blit>() else { return };
        render_pass.set_pipeline(&blit.pipeline);
        render_pass.set_bind_group(0, &*self.0, &[]);
        render_pass.draw(0..3, 0..1);
    }
}
