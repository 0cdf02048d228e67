//! Embedding Cloudscape in an app with its own renderer: the host draws its own mesh into its
//! own color and depth targets with its own camera, then adds clouds with `DensityPass` +
//! `CloudPass` reading the host's color and depth. Runs offscreen and writes `embed.png`.
//!
//! `cargo run --release --example embed`

use cloudscape::{CloudDescriptor, CloudParams, CloudPass, CloudSurface, DensityDescriptor, DensityPass, Preset};
use glam::Vec3;
use wgpu::util::DeviceExt;

const HOST_SHADER: &str = r#"
struct Camera { view_proj: mat4x4<f32> }
@group(0) @binding(0) var<uniform> camera: Camera;
struct Out { @builtin(position) clip: vec4<f32>, @location(0) n: vec3<f32> }
@vertex fn vs(@location(0) p: vec3<f32>, @location(1) n: vec3<f32>) -> Out {
    return Out(camera.view_proj * vec4<f32>(p, 1.0), n);
}
@fragment fn fs(in: Out) -> @location(0) vec4<f32> {
    // The host's own lighting: a warm key light and a sky fill, in linear radiance.
    let key = max(dot(normalize(in.n), normalize(vec3<f32>(-0.35, 0.5, 0.75))), 0.0);
    return vec4<f32>(vec3<f32>(0.55, 0.35, 0.25) * (0.15 + 0.9 * key), 1.0);
}"#;

/// Linear HDR images of one embedded frame: the host's own frame, and the frame with clouds.
pub struct EmbedFrame {
    /// The host's color before clouds.
    pub host: cloudscape::LinearImage,
    /// The composited result.
    pub composited: cloudscape::LinearImage,
}

/// Renders the host scene, then the clouds over it.
pub fn render_embedded(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    width: u32,
    height: u32,
) -> cloudscape::Result<EmbedFrame> {
    // --- The host's own frame: a tall tower in front of the cloud layer. ---
    let target = |format, usage| {
        device.create_texture(&wgpu::TextureDescriptor {
            label: Some("host target"),
            size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format,
            usage: usage | wgpu::TextureUsages::RENDER_ATTACHMENT | wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        })
    };
    let color = target(wgpu::TextureFormat::Rgba16Float, wgpu::TextureUsages::COPY_SRC);
    let depth = target(wgpu::TextureFormat::Depth32Float, wgpu::TextureUsages::empty());
    let view =
        glam::camera::rh::view::look_at_mat4(Vec3::new(0.0, 300.0, -2600.0), Vec3::new(0.0, 900.0, 0.0), Vec3::Y);
    let proj =
        glam::camera::rh::proj::directx::perspective(55f32.to_radians(), width as f32 / height as f32, 1.0, 50000.0);
    let tower = cloudscape::Mesh::cuboid([150.0, 900.0, 150.0]);
    let vertices: Vec<f32> = tower
        .positions
        .iter()
        .zip(&tower.normals)
        .flat_map(|(p, n)| [p[0] - 300.0, p[1] + 900.0, p[2] - 1700.0, n[0], n[1], n[2]])
        .collect();
    let vbuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("host vertices"),
        contents: bytemuck::cast_slice(&vertices),
        usage: wgpu::BufferUsages::VERTEX,
    });
    let ibuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("host indices"),
        contents: bytemuck::cast_slice(&tower.indices),
        usage: wgpu::BufferUsages::INDEX,
    });
    let ubuf = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some("host camera"),
        contents: bytemuck::cast_slice(&(proj * view).to_cols_array()),
        usage: wgpu::BufferUsages::UNIFORM,
    });
    let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some("host shader"),
        source: wgpu::ShaderSource::Wgsl(HOST_SHADER.into()),
    });
    let pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some("host pipeline"),
        layout: None,
        vertex: wgpu::VertexState {
            module: &module,
            entry_point: Some("vs"),
            compilation_options: Default::default(),
            buffers: &[Some(wgpu::VertexBufferLayout {
                array_stride: 24,
                step_mode: wgpu::VertexStepMode::Vertex,
                attributes: &wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3],
            })],
        },
        primitive: Default::default(),
        depth_stencil: Some(wgpu::DepthStencilState {
            format: wgpu::TextureFormat::Depth32Float,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module: &module,
            entry_point: Some("fs"),
            compilation_options: Default::default(),
            targets: &[Some(wgpu::TextureFormat::Rgba16Float.into())],
        }),
        multiview_mask: None,
        cache: None,
    });
    let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("host camera"),
        layout: &pipeline.get_bind_group_layout(0),
        entries: &[wgpu::BindGroupEntry { binding: 0, resource: ubuf.as_entire_binding() }],
    });

    // --- Cloudscape: density + clouds over the host's color and depth. ---
    // The density box (a generated volume; the cloud layers would bind `density.noise()`).
    let mut preset = Preset::default();
    preset.layer.enabled = false;
    let density = DensityPass::new(device, &DensityDescriptor { size: [96, 64, 96] })?;
    density.prepare(queue, &preset.density, &preset.domain)?;
    let mut clouds = CloudPass::new(device, &CloudDescriptor::new(width, height))?;
    clouds.bind(
        device,
        density.view(),
        CloudSurface::Host { color: &color, depth: &depth, background_depth: 1.0 },
        None,
        None,
    )?;
    let mut params = CloudParams::from_preset(&preset, width as f32 / height as f32);
    (params.view, params.proj) = (view, proj); // the host's camera
    params.host_shadow = 1.0; // clouds shadow the host's geometry too
    clouds.prepare(queue, &params)?;

    let mut encoder = device.create_command_encoder(&Default::default());
    {
        let color_view = color.create_view(&Default::default());
        let depth_view = depth.create_view(&Default::default());
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("host pass"),
            color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                view: &color_view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color { r: 0.2, g: 0.35, b: 0.65, a: 1.0 }),
                    store: wgpu::StoreOp::Store,
                },
            })],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &depth_view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            ..Default::default()
        });
        pass.set_pipeline(&pipeline);
        pass.set_bind_group(0, &bind_group, &[]);
        pass.set_vertex_buffer(0, vbuf.slice(..));
        pass.set_index_buffer(ibuf.slice(..), wgpu::IndexFormat::Uint32);
        pass.draw_indexed(0..tower.indices.len() as u32, 0, 0..1);
    }
    density.record(&mut encoder);
    clouds.record(&mut encoder)?;
    queue.submit([encoder.finish()]);

    let read = |t: &wgpu::Texture| -> cloudscape::Result<cloudscape::LinearImage> {
        let pixels = cloudscape::read_rgba16f(device, queue, t)?;
        Ok(cloudscape::LinearImage { width, height, pixels })
    };
    Ok(EmbedFrame { host: read(&color)?, composited: read(clouds.output())? })
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    cloudscape_suite::cli::init_logging();
    // The host creates its own device; Cloudscape only borrows it.
    let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
    let adapter = pollster::block_on(instance.request_adapter(&Default::default()))?;
    let (device, queue) = pollster::block_on(adapter.request_device(&Default::default()))?;
    let frame = render_embedded(&device, &queue, 640, 360)?;
    let rgba = cloudscape::tonemap_image(&frame.composited.pixels, 1.0);
    cloudscape::write_png("embed.png", 640, 360, &rgba)?;
    println!("adapter: {}\nwrote embed.png", adapter.get_info().name);
    Ok(())
}
