//! Small GPU helpers: capturing wgpu errors as [`Error`]s, reading textures back, and a
//! headless device for tools, tests and examples.
//!
//! Passes never own the device: an embedding app passes its own. [`HeadlessGpu`] is only a
//! convenience for programs that have none (the still renderer, the tests).

use crate::error::{Error, Result};
use std::future::Future;
use std::sync::{Arc, Mutex};
use std::task::{Context, Poll, Waker};

/// Drives a future to completion on this thread. wgpu's native futures (error scopes,
/// adapter requests) resolve without an executor, so a busy poll is enough.
pub fn block_on<F: Future>(future: F) -> F::Output {
    let mut future = std::pin::pin!(future);
    let mut cx = Context::from_waker(Waker::noop());
    loop {
        if let Poll::Ready(v) = future.as_mut().poll(&mut cx) {
            return v;
        }
        std::thread::yield_now();
    }
}

/// Runs `f` inside validation, out-of-memory and internal error scopes and turns a captured
/// error into [`Error::Wgpu`], so that bad input never reaches wgpu's uncaptured-error handler
/// (which panics by default). Internal errors include shaders a backend cannot translate.
pub fn catch<T>(device: &wgpu::Device, context: &str, f: impl FnOnce() -> T) -> Result<T> {
    #[cfg(feature = "fault-injection")]
    if fault::take(context) {
        return Err(Error::Wgpu { context: context.to_string(), message: "injected fault".into() });
    }
    let internal = device.push_error_scope(wgpu::ErrorFilter::Internal);
    let oom = device.push_error_scope(wgpu::ErrorFilter::OutOfMemory);
    let validation = device.push_error_scope(wgpu::ErrorFilter::Validation);
    let value = f();
    let validation_error = block_on(validation.pop());
    let oom_error = block_on(oom.pop());
    let internal_error = block_on(internal.pop());
    match validation_error.or(oom_error).or(internal_error) {
        None => Ok(value),
        Some(e) => Err(Error::Wgpu { context: context.to_string(), message: e.to_string() }),
    }
}

/// A pass's targets with their size, allocated by [`allocate_resized`] and not yet installed:
/// a resize in two steps, so that a renderer can allocate every pass's targets before
/// changing any.
pub(crate) struct Resized<T> {
    targets: T,
    width: u32,
    height: u32,
}

impl<T> Resized<T> {
    /// Installs these targets and size in a pass's fields; returns the old ones.
    pub(crate) fn install(self, targets: &mut T, width: &mut u32, height: &mut u32) -> Resized<T> {
        let old = Resized { targets: std::mem::replace(targets, self.targets), width: *width, height: *height };
        (*width, *height) = (self.width, self.height);
        old
    }
}

/// A pass whose size-dependent targets resize in two steps: [`allocate`](Self::allocate)
/// (which can fail and changes nothing), then [`install`](Self::install).
pub(crate) trait TwoStepResize {
    /// The size-dependent targets.
    type Targets;
    /// The error guard's context of the allocation.
    const CONTEXT: &'static str;
    /// Creates the targets (inside the error guard).
    fn create(device: &wgpu::Device, width: u32, height: u32) -> Self::Targets;
    /// The pass's targets and size fields.
    fn fields(&mut self) -> (&mut Self::Targets, &mut u32, &mut u32);
    /// What else a new size resets (bindings, history).
    fn after_install(&mut self) {}

    /// The targets of a resize to `width` x `height` (checked), not yet installed.
    fn allocate(&self, device: &wgpu::Device, width: u32, height: u32) -> Result<Resized<Self::Targets>> {
        check_target_size(device, width, height)?;
        let targets = catch(device, Self::CONTEXT, || Self::create(device, width, height))?;
        Ok(Resized { targets, width, height })
    }

    /// Installs targets from [`allocate`](Self::allocate); returns the old ones.
    fn install(&mut self, new: Resized<Self::Targets>) -> Resized<Self::Targets> {
        let (targets, width, height) = self.fields();
        let old = new.install(targets, width, height);
        self.after_install();
        old
    }
}

/// Checks a 2D target size against the device limits.
pub fn check_target_size(device: &wgpu::Device, width: u32, height: u32) -> Result<()> {
    let max = device.limits().max_texture_dimension_2d;
    if width == 0 || height == 0 || width > max || height > max {
        return Err(Error::InvalidSize { width, height, max });
    }
    Ok(())
}

/// A device and queue of its own, for programs without a host app.
pub struct HeadlessGpu {
    /// The adapter in use.
    pub adapter: wgpu::Adapter,
    /// The device; passes borrow it.
    pub device: wgpu::Device,
    /// The queue.
    pub queue: wgpu::Queue,
    /// Uncaptured wgpu errors, collected instead of panicking.
    pub uncaptured: Arc<Mutex<Vec<String>>>,
}

impl HeadlessGpu {
    /// Picks an adapter and creates a device with timestamp queries when supported.
    ///
    /// `WGPU_BACKEND` (e.g. `vulkan`) restricts the backends, and `WGPU_ADAPTER_NAME`
    /// (e.g. `llvmpipe`) picks an adapter by a substring of its name; when no adapter of that
    /// name exists, any adapter is used and a warning is printed. With no adapter at all, the
    /// error says how to install lavapipe.
    pub fn new() -> Result<Self> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let mut adapters = block_on(instance.enumerate_adapters(wgpu::Backends::all()));
        if adapters.is_empty() {
            // WGPU_BACKEND may have excluded the only driver present: try every backend.
            let all = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle());
            adapters = block_on(all.enumerate_adapters(wgpu::Backends::all()));
            if !adapters.is_empty() {
                log::warn!("no adapter on the backends in WGPU_BACKEND; using any backend");
            }
        }
        if adapters.is_empty() {
            return Err(Error::NoAdapter("wgpu enumerated no adapter on any backend".into()));
        }
        let wanted = std::env::var("WGPU_ADAPTER_NAME").ok().map(|s| s.to_lowercase());
        let position = match &wanted {
            Some(name) => {
                let found = adapters.iter().position(|a| a.get_info().name.to_lowercase().contains(name));
                if found.is_none() {
                    eprintln!(
                        "warning: no adapter named like WGPU_ADAPTER_NAME={name:?}; falling back to {}",
                        adapters[0].get_info().name
                    );
                }
                found.unwrap_or(0)
            }
            None => adapters.iter().position(|a| a.get_info().device_type != wgpu::DeviceType::Cpu).unwrap_or(0),
        };
        let adapter = adapters.swap_remove(position);
        Self::from_adapter(adapter)
    }

    /// Creates the device on a chosen adapter.
    pub fn from_adapter(adapter: wgpu::Adapter) -> Result<Self> {
        let features = adapter.features() & wgpu::Features::TIMESTAMP_QUERY;
        let (device, queue) = block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("cloudscape headless device"),
            required_features: features,
            required_limits: adapter.limits(),
            ..Default::default()
        }))
        .map_err(|e| Error::RequestDevice(e.to_string()))?;
        let uncaptured = Arc::new(Mutex::new(Vec::new()));
        let sink = uncaptured.clone();
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            eprintln!("cloudscape: uncaptured wgpu error: {e}");
            if let Ok(mut v) = sink.lock() {
                v.push(e.to_string());
            }
        }));
        Ok(Self { adapter, device, queue, uncaptured })
    }

    /// A one-line description of the adapter, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) (Vulkan, Cpu)`.
    pub fn adapter_description(&self) -> String {
        let info = self.adapter.get_info();
        format!("{} ({:?}, {:?})", info.name, info.backend, info.device_type)
    }
}

/// Copies a 2D texture's first mip into memory, with rows packed tightly.
/// Supports formats with a fixed block size of one texel (e.g. rgba8, rgba16float, r32float).
pub fn read_texture(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Result<Vec<u8>> {
    let size = texture.size();
    let format = texture.format();
    let texel =
        format.block_copy_size(None).ok_or_else(|| Error::Readback(format!("format {format:?} cannot be copied")))?;
    let row = size.width * texel;
    let padded = row.div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT;
    let layers = size.depth_or_array_layers;
    let buffer = device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cloudscape readback"),
        size: padded as u64 * size.height as u64 * layers as u64,
        usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
        mapped_at_creation: false,
    });
    let mut encoder =
        device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cloudscape readback") });
    encoder.copy_texture_to_buffer(
        texture.as_image_copy(),
        wgpu::TexelCopyBufferInfo {
            buffer: &buffer,
            layout: wgpu::TexelCopyBufferLayout {
                offset: 0,
                bytes_per_row: Some(padded),
                rows_per_image: Some(size.height),
            },
        },
        size,
    );
    queue.submit([encoder.finish()]);
    let data = map_read(device, &buffer)?;
    let mut out = Vec::with_capacity((row * size.height * layers) as usize);
    for chunk in data.chunks(padded as usize) {
        out.extend_from_slice(&chunk[..row as usize]);
    }
    Ok(out)
}

/// Copies a `COPY_SRC` buffer's contents into memory (after the work already submitted).
pub fn read_buffer(device: &wgpu::Device, queue: &wgpu::Queue, buffer: &wgpu::Buffer) -> Result<Vec<u8>> {
    let readback = catch(device, "reading a buffer back", || {
        let readback = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cloudscape readback"),
            size: buffer.size(),
            usage: wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::MAP_READ,
            mapped_at_creation: false,
        });
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cloudscape readback") });
        encoder.copy_buffer_to_buffer(buffer, 0, &readback, 0, buffer.size());
        queue.submit([encoder.finish()]);
        readback
    })?;
    map_read(device, &readback)
}

/// Maps a `MAP_READ` buffer, waits for the GPU, and copies its contents out.
pub fn map_read(device: &wgpu::Device, buffer: &wgpu::Buffer) -> Result<Vec<u8>> {
    let (tx, rx) = std::sync::mpsc::channel();
    buffer.map_async(wgpu::MapMode::Read, .., move |r| {
        let _ = tx.send(r);
    });
    wait_for_gpu(device)?;
    rx.recv().map_err(|e| Error::Readback(e.to_string()))?.map_err(|e| Error::Readback(e.to_string()))?;
    let data = buffer.get_mapped_range(..).map_err(|e| Error::Readback(format!("{e:?}")))?.to_vec();
    buffer.unmap();
    Ok(data)
}

/// Whether the parameter blocks bound with [`bgl_uniform_cf`] go in read-only storage buffers on
/// this device instead of uniform buffers: the control-flow views (`u_cf`) of the cloud,
/// light-volume and density modules ([`split_params_source`]), whose values stay in uniform
/// buffers.
///
/// A workaround for lavapipe (Mesa's Vulkan on the CPU; measured on Mesa 22.3.6). Lavapipe
/// *inlines uniforms*: when a shader's `if` conditions or loop bounds read a uniform buffer at a
/// constant offset, every draw or dispatch after the buffer's descriptor set is bound clones the
/// shader's NIR, substitutes the buffer's current values and compiles the result again (Mesa
/// 22.3's `update_inline_shader_state`). The clones are allocated under the pipeline and only
/// freed with it, so the cloud march leaked about 2 MB and 5 ms a frame (`tests/soak.rs`).
/// Storage buffers are never inlined. Other drivers keep uniform buffers, the faster path on
/// GPUs. `CLOUDSCAPE_UNIFORM_PARAMS=1` keeps uniform buffers on lavapipe too (to measure the
/// difference).
pub(crate) fn params_in_storage(device: &wgpu::Device) -> bool {
    let info = device.adapter_info();
    info.backend == wgpu::Backend::Vulkan
        && info.device_type == wgpu::DeviceType::Cpu
        && std::env::var_os("CLOUDSCAPE_UNIFORM_PARAMS").is_none_or(|v| v != "1")
}

/// `wgsl` with its *control-flow views* of the parameter blocks (the `var<uniform>` declarations
/// whose name ends in `_cf`) as read-only storage where [`params_in_storage`] says so; its other
/// `var<uniform>` declarations stay uniform buffers.
///
/// A module that declares its block twice, `u` (bound with [`bgl_uniform_values`]) and `u_cf`
/// (the same buffer, bound with [`bgl_uniform_cf`]), and reads through `u_cf` wherever an `if`
/// condition or a loop bound depends on parameters alone, keeps lavapipe from inlining (see
/// [`params_in_storage`]) while its arithmetic loads from the uniform buffer: on lavapipe a
/// one-step march at 640x360 took 61 ms with every parameter in storage and 34 ms with them
/// in a uniform buffer (issue 17's measurement).
pub(crate) fn split_params_source(device: &wgpu::Device, wgsl: String) -> String {
    if !params_in_storage(device) {
        return wgsl;
    }
    wgsl.lines()
        .map(|line| match line.find("var<uniform> ") {
            Some(at) if line[at..].split(':').next().is_some_and(|decl| decl.trim_end().ends_with("_cf")) => {
                line.replacen("var<uniform>", "var<storage, read>", 1)
            }
            _ => line.to_string(),
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// A uniform buffer of `size` bytes, written with `Queue::write_buffer` (also a storage buffer
/// where [`params_in_storage`]).
pub(crate) fn uniform_buffer(device: &wgpu::Device, label: &str, size: usize) -> wgpu::Buffer {
    let storage = if params_in_storage(device) { wgpu::BufferUsages::STORAGE } else { wgpu::BufferUsages::empty() };
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some(label),
        size: size as u64,
        usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST | storage,
        mapped_at_creation: false,
    })
}

/// A bilinear, clamp-to-edge sampler.
pub(crate) fn linear_sampler(device: &wgpu::Device, label: &str) -> wgpu::Sampler {
    device.create_sampler(&wgpu::SamplerDescriptor {
        label: Some(label),
        mag_filter: wgpu::FilterMode::Linear,
        min_filter: wgpu::FilterMode::Linear,
        ..Default::default()
    })
}

/// A 1x1 `rgba8unorm` texture view, bound where an optional input is absent.
pub(crate) fn placeholder_view(device: &wgpu::Device, label: &str) -> wgpu::TextureView {
    placeholder_texture(device, label, 1).create_view(&Default::default())
}

/// A 1x1 zero texture of `layers` array layers, viewed as a 2D array.
pub(crate) fn placeholder_array_view(device: &wgpu::Device, label: &str, layers: u32) -> wgpu::TextureView {
    placeholder_texture(device, label, layers).create_view(&wgpu::TextureViewDescriptor {
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    })
}

fn placeholder_texture(device: &wgpu::Device, label: &str, layers: u32) -> wgpu::Texture {
    device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: 1, height: 1, depth_or_array_layers: layers },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8Unorm,
        usage: wgpu::TextureUsages::TEXTURE_BINDING,
        view_formats: &[],
    })
}

/// A texture and its default view, single-mip and single-sample.
pub(crate) fn texture_with_view(
    device: &wgpu::Device,
    label: &str,
    size: wgpu::Extent3d,
    dimension: wgpu::TextureDimension,
    format: wgpu::TextureFormat,
    usage: wgpu::TextureUsages,
) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension,
        format,
        usage,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    (texture, view)
}

/// A 2D render target that can also be sampled and copied out, with its default view.
pub(crate) fn render_target(
    device: &wgpu::Device,
    label: &str,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
) -> (wgpu::Texture, wgpu::TextureView) {
    use wgpu::TextureUsages as U;
    let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
    let usage = U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::COPY_SRC;
    texture_with_view(device, label, size, wgpu::TextureDimension::D2, format, usage)
}

/// A pipeline that draws the fullscreen triangle of `vs_main` with `fs_main` into one target,
/// from one bind group, with values for the shader's override constants.
pub(crate) fn fullscreen_pipeline(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    layout: &wgpu::BindGroupLayout,
    format: wgpu::TextureFormat,
    constants: &[(&str, f64)],
) -> wgpu::RenderPipeline {
    let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
        label: Some(label),
        bind_group_layouts: &[Some(layout)],
        immediate_size: 0,
    });
    fullscreen_pipeline_with(device, label, module, &pipeline_layout, "fs_main", &[format], constants)
}

/// A pipeline that draws the fullscreen triangle of `vs_main` with fragment entry `entry` into
/// `formats`, with values for the shader's override constants.
pub(crate) fn fullscreen_pipeline_with(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    entry: &str,
    formats: &[wgpu::TextureFormat],
    constants: &[(&str, f64)],
) -> wgpu::RenderPipeline {
    fullscreen_pipeline_depth_tested(device, label, module, layout, entry, formats, constants, None)
}

/// [`fullscreen_pipeline_with`], and with `compare` its triangle lies on the far plane (the
/// module's `vs_far`) and is depth-tested by `compare` against a read-only
/// [`DEPTH_FORMAT`](crate::gbuffer::DEPTH_FORMAT) attachment: only the pixels that pass are
/// shaded.
#[allow(clippy::too_many_arguments)]
pub(crate) fn fullscreen_pipeline_depth_tested(
    device: &wgpu::Device,
    label: &str,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    entry: &str,
    formats: &[wgpu::TextureFormat],
    constants: &[(&str, f64)],
    compare: Option<wgpu::CompareFunction>,
) -> wgpu::RenderPipeline {
    let targets: Vec<Option<wgpu::ColorTargetState>> = formats.iter().map(|f| Some((*f).into())).collect();
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(label),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some(if compare.is_some() { "vs_far" } else { "vs_main" }),
            compilation_options: Default::default(),
            buffers: &[],
        },
        primitive: Default::default(),
        depth_stencil: compare.map(|compare| wgpu::DepthStencilState {
            format: crate::gbuffer::DEPTH_FORMAT,
            depth_write_enabled: Some(false),
            depth_compare: Some(compare),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some(entry),
            compilation_options: wgpu::PipelineCompilationOptions { constants, ..Default::default() },
            targets: &targets,
        }),
        multiview_mask: None,
        cache: None,
    })
}

/// Records a render pass that clears `target` and draws the fullscreen triangle.
pub(crate) fn draw_fullscreen(
    encoder: &mut wgpu::CommandEncoder,
    label: &str,
    target: &wgpu::TextureView,
    pipeline: &wgpu::RenderPipeline,
    bind_group: Option<&wgpu::BindGroup>,
    timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
) {
    let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
        label: Some(label),
        color_attachments: &[Some(wgpu::RenderPassColorAttachment {
            view: target,
            depth_slice: None,
            resolve_target: None,
            ops: wgpu::Operations { load: wgpu::LoadOp::Clear(wgpu::Color::BLACK), store: wgpu::StoreOp::Store },
        })],
        depth_stencil_attachment: None,
        timestamp_writes: timestamps,
        occlusion_query_set: None,
        multiview_mask: None,
    });
    if let Some(group) = bind_group {
        pass.set_pipeline(pipeline);
        pass.set_bind_group(0, group, &[]);
        pass.draw(0..3, 0..1);
    }
}

/// Reads an `rgba16float` texture back as linear RGBA `f32` values, row by row from the top.
pub fn read_rgba16f(device: &wgpu::Device, queue: &wgpu::Queue, texture: &wgpu::Texture) -> Result<Vec<[f32; 4]>> {
    if texture.format() != wgpu::TextureFormat::Rgba16Float {
        return Err(Error::Readback(format!("expected rgba16float, got {:?}", texture.format())));
    }
    let bytes = read_texture(device, queue, texture)?;
    let halves: &[u16] = bytemuck::cast_slice(&bytes);
    Ok(halves
        .chunks_exact(4)
        .map(|c| [f16_to_f32(c[0]), f16_to_f32(c[1]), f16_to_f32(c[2]), f16_to_f32(c[3])])
        .collect())
}

/// Converts an IEEE 754 half-precision float to `f32`.
pub fn f16_to_f32(h: u16) -> f32 {
    let sign = ((h >> 15) & 1) as u32;
    let exp = ((h >> 10) & 0x1f) as u32;
    let frac = (h & 0x3ff) as u32;
    let bits = if exp == 0 {
        if frac == 0 {
            sign << 31
        } else {
            // Subnormal: renormalize.
            let mut e = 127 - 15 + 1;
            let mut f = frac;
            while f & 0x400 == 0 {
                f <<= 1;
                e -= 1;
            }
            (sign << 31) | ((e as u32) << 23) | ((f & 0x3ff) << 13)
        }
    } else if exp == 0x1f {
        (sign << 31) | (0xff << 23) | (frac << 13)
    } else {
        (sign << 31) | ((exp + 127 - 15) << 23) | (frac << 13)
    };
    f32::from_bits(bits)
}

/// Declares a `#[repr(C)]` uniform struct, the twin of a WGSL struct of the same name, with
/// the list of its members and byte offsets (`MEMBERS`) that the layout test compares with
/// the WGSL, member by member: adding a field here and in the shader needs no test edit.
macro_rules! uniforms {
    (
        $(#[$meta:meta])*
        $vis:vis struct $name:ident {
            $( $(#[$fmeta:meta])* $fvis:vis $field:ident : $ty:ty ),* $(,)?
        }
    ) => {
        $(#[$meta])*
        $vis struct $name {
            $( $(#[$fmeta])* $fvis $field: $ty, )*
        }

        impl $name {
            /// Every member and its byte offset, in order (for the layout test).
            #[allow(dead_code)]
            pub(crate) const MEMBERS: &'static [(&'static str, usize)] =
                &[ $( (stringify!($field), std::mem::offset_of!($name, $field)), )* ];
        }
    };
}
pub(crate) use uniforms;

/// A bind group layout entry: a sampled texture, seen by fragment and compute shaders.
pub(crate) fn bgl_texture(
    binding: u32,
    sample_type: wgpu::TextureSampleType,
    view_dimension: wgpu::TextureViewDimension,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Texture { sample_type, view_dimension, multisampled: false },
        count: None,
    }
}

/// A bind group layout entry: the control-flow view (`u_cf`) of a parameter block of `size`
/// bytes: a uniform buffer, or a read-only storage buffer where [`params_in_storage`]; the
/// module must come through [`split_params_source`].
pub(crate) fn bgl_uniform_cf(device: &wgpu::Device, binding: u32, size: usize) -> wgpu::BindGroupLayoutEntry {
    let ty = if params_in_storage(device) {
        wgpu::BufferBindingType::Storage { read_only: true }
    } else {
        wgpu::BufferBindingType::Uniform
    };
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(size as u64),
        },
        count: None,
    }
}

/// A bind group layout entry: a parameter block of `size` bytes, always a uniform buffer (the
/// values of a module made with [`split_params_source`]).
pub(crate) fn bgl_uniform_values(binding: u32, size: usize) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: false,
            min_binding_size: wgpu::BufferSize::new(size as u64),
        },
        count: None,
    }
}

/// A bind group layout entry: a sampler.
pub(crate) fn bgl_sampler(binding: u32, ty: wgpu::SamplerBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Sampler(ty),
        count: None,
    }
}

/// A bind group layout entry: a read-write storage buffer (compute).
pub(crate) fn bgl_storage_buffer(binding: u32) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: false },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    }
}

/// A bind group layout entry: a write-only 3D storage texture (compute).
pub(crate) fn storage_3d(binding: u32, format: wgpu::TextureFormat) -> wgpu::BindGroupLayoutEntry {
    storage_texture(binding, format, wgpu::TextureViewDimension::D3)
}

/// A bind group layout entry: a write-only 2D storage texture (compute).
pub(crate) fn storage_2d(binding: u32, format: wgpu::TextureFormat) -> wgpu::BindGroupLayoutEntry {
    storage_texture(binding, format, wgpu::TextureViewDimension::D2)
}

fn storage_texture(
    binding: u32,
    format: wgpu::TextureFormat,
    view_dimension: wgpu::TextureViewDimension,
) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::StorageTexture { access: wgpu::StorageTextureAccess::WriteOnly, format, view_dimension },
        count: None,
    }
}

/// A bind group entry: a texture view.
pub(crate) fn texture_entry(binding: u32, view: &wgpu::TextureView) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry { binding, resource: wgpu::BindingResource::TextureView(view) }
}

/// A 2D texture the cloud shader samples, filled by `write_texture`.
pub(crate) fn create_sampled_2d(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
) -> (wgpu::Texture, wgpu::TextureView) {
    let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
    let usage = wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST;
    texture_with_view(device, label, size, wgpu::TextureDimension::D2, format, usage)
}

/// Fault injection for tests (feature `fault-injection`): the next GPU step whose context
/// contains a given text fails as if the device had run out of memory, without running.
#[cfg(feature = "fault-injection")]
pub mod fault {
    use std::sync::Mutex;

    static NEXT: Mutex<Vec<String>> = Mutex::new(Vec::new());

    /// Makes the next guarded step whose context (e.g. `"resizing the cloud targets"`)
    /// contains `context` fail with [`Error::Wgpu`](crate::Error::Wgpu), once.
    pub fn fail_next(context: &str) {
        NEXT.lock().unwrap_or_else(|p| p.into_inner()).push(context.to_string());
    }

    static WHOLE_BACKGROUND: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

    /// Makes the composite over the cloud layers draw its background in one draw, not in bands
    /// of rows split by the planet's horizon (the tests compare the two: the same image).
    pub fn whole_background(on: bool) {
        WHOLE_BACKGROUND.store(on, std::sync::atomic::Ordering::SeqCst);
    }

    pub(crate) fn whole_background_on() -> bool {
        WHOLE_BACKGROUND.load(std::sync::atomic::Ordering::SeqCst)
    }

    pub(crate) fn take(context: &str) -> bool {
        let mut next = NEXT.lock().unwrap_or_else(|p| p.into_inner());
        match next.iter().position(|c| context.contains(c.as_str())) {
            Some(i) => {
                next.remove(i);
                true
            }
            None => false,
        }
    }
}

/// Blocks until the device has finished the work submitted so far.
pub(crate) fn wait_for_gpu(device: &wgpu::Device) -> Result<()> {
    device.poll(wgpu::PollType::wait_indefinitely()).map_err(|e| Error::Readback(e.to_string()))?;
    Ok(())
}
