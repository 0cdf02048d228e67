//! `DensityPass`: a compute shader that writes the cloud density into a 3D texture.
//!
//! Each voxel is computed independently (the report's section 2.1): a 2D coverage map from
//! simplex fBm (or a user weather map), the report's height factor `(1 - |h|)^alpha` over the
//! layer of a cloud type (stratus .. cumulonimbus, Schneider 2015), a 3D base shape from simplex
//! fBm blended with inverted Worley fBm, a coverage-threshold remap, and higher-frequency
//! detail fBm displaced by curl noise and subtracted. See `shaders/density.wgsl`.
//!
//! The texture is `r16float`: filterable on every WebGPU device, and sampled twice as fast as
//! `rgba16float` on lavapipe at 128^3 (211 against 92 M fetches/s; the march samples it several
//! times a step). WebGPU cannot store to it from a shader, so the shader writes its texels
//! into a buffer, two to a u32, and the pass copies the buffer into the texture.
//!
//! The volume is made in stages, each dispatched indirectly over a list of the voxels that
//! need it (stream compaction; lavapipe runs both sides of every branch, so a voxel that an
//! early test leaves empty would otherwise pay for all of its noise): the coverage and height
//! profile per column, the simplex base over the voxels they leave room for, the Worley blend
//! over those it could still lift over the threshold, the detail over those with density left.
//! The stages run per chunk of z slices so that the lists stay small (about 10 MB of lists and
//! columns at most). The pass binds seven storage buffers to one stage (WebGPU's default limit
//! is eight) and dispatches indirectly. See `shaders/density.wgsl`.

use crate::error::{Error, Result};
use crate::gpu::{
    bgl_sampler, bgl_storage_buffer, bgl_texture, bgl_uniform_cf, bgl_uniform_values, catch, linear_sampler,
    placeholder_view, texture_entry, uniform_buffer,
};
use crate::layer_noise::NoiseTextures;
use crate::preset::{DensityParams, Domain};
use std::path::Path;

/// Texture format of the density volume.
pub const DENSITY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R16Float;
/// Workgroup size of the column dispatch (one invocation per column of a chunk, looping over y).
const SELECT_WORKGROUP: u32 = 8;
/// Voxels of one chunk of z slices at most (unless one slice is larger): the capacity of each
/// stage's list (4 bytes an entry in list A, 8 in lists B and C: 10 MB in all).
const CHUNK_VOXELS: u64 = 1 << 19;
/// Bytes of the lists' counts (three and a spare).
const CONTROL_BYTES: u64 = 4 * 4;
/// Bytes of the stages' indirect dispatch sizes (three, of three u32).
const ARGS_BYTES: u64 = 12 * 4;
/// Bytes of one entry of lists A, B and C (see density.wgsl).
const ENTRY_BYTES: [u64; 3] = [4, 8, 8];

/// Creation options of a [`DensityPass`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DensityDescriptor {
    /// Volume size in voxels (x, y, z). Each side must be in `1..=max_texture_dimension_3d`.
    pub size: [u32; 3],
}

impl Default for DensityDescriptor {
    fn default() -> Self {
        Self { size: [128, 128, 128] }
    }
}

crate::gpu::uniforms! {
    /// Uniforms of the density shader. Twin of `DensityUniforms` in `shaders/density.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct DensityUniforms {
        /// Domain lower corner, meters (xyz).
        pub domain_min: [f32; 4],
        /// Domain size, meters (xyz).
        pub domain_size: [f32; 4],
        /// Per-octave noise offset (xyz).
        pub octave_offset: [f32; 4],
        /// Noise offset derived from the seed (xyz).
        pub seed_offset: [f32; 4],
        /// Wind translation in noise units (xyz).
        pub wind_offset: [f32; 4],
        /// Volume size in voxels (xyz); w: row stride of the GL fallback buffer, in u32 words.
        pub size: [u32; 4],
        /// Base fBm octaves.
        pub octaves: u32,
        /// Detail fBm octaves.
        pub detail_octaves: u32,
        /// 1 when a weather map replaces the noise coverage.
        pub use_weather_map: u32,
        /// The seed, for the Worley hash.
        pub seed: u32,
        /// See [`DensityParams::frequency`].
        pub frequency: f32,
        /// See [`DensityParams::gain`].
        pub gain: f32,
        /// See [`DensityParams::lacunarity`].
        pub lacunarity: f32,
        /// See [`DensityParams::coverage`].
        pub coverage: f32,
        /// See [`DensityParams::coverage_frequency`].
        pub coverage_frequency: f32,
        /// See [`DensityParams::alpha`].
        pub alpha: f32,
        /// See [`DensityParams::detail_frequency`].
        pub detail_frequency: f32,
        /// See [`DensityParams::detail_strength`].
        pub detail_strength: f32,
        /// See [`DensityParams::density_max`].
        pub density_max: f32,
        /// See [`DensityParams::worley_mix`].
        pub worley_mix: f32,
        /// See [`DensityParams::worley_frequency`].
        pub worley_frequency: f32,
        /// See [`DensityParams::curl_strength`].
        pub curl_strength: f32,
        /// See [`DensityParams::curl_frequency`].
        pub curl_frequency: f32,
        /// See [`DensityParams::cloud_type`].
        pub cloud_type: f32,
        /// Padding.
        pub _pad0: u32,
        /// Padding.
        pub _pad1: u32,
    }
}

crate::gpu::uniforms! {
    /// The z slices of one chunk. Twin of `ChunkUniforms` in `shaders/density.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct ChunkUniforms {
        /// First z slice the chunk writes.
        pub z_begin: u32,
        /// One past the last z slice the chunk writes.
        pub z_end: u32,
        /// Entries each list holds.
        pub capacity: u32,
        /// Padding.
        pub _pad: u32,
    }
}

/// Bits of a packed voxel's field for a side of `n` voxels (`voxel_bits` in density.wgsl).
fn voxel_bits(n: u32) -> u32 {
    32 - n.saturating_sub(1).max(1).leading_zeros()
}

/// The chunks of z slices a volume of `size` is made in: (slices per chunk, voxels per chunk).
/// A chunk's slices fit the bits a packed voxel leaves to z.
fn chunking(size: [u32; 3]) -> (u32, u64) {
    let slice = size[0] as u64 * size[1] as u64;
    let z_bits = 32 - (voxel_bits(size[0]) + voxel_bits(size[1])).min(32);
    // The column dispatch is one-dimensional: at most 65535 workgroups of a chunk's columns.
    let columns = (65535 * SELECT_WORKGROUP as u64) / size[0] as u64;
    let slices = (CHUNK_VOXELS / slice).min(1 << z_bits).min(columns).clamp(1, size[2] as u64);
    (slices as u32, slices * slice)
}

/// The chunks of `slices` z slices that the slab [z_begin, z_end) meets: (chunk index, first
/// slice, end slice), the slab's part of each.
fn of_slab(slices: u32, z_begin: u32, z_end: u32) -> impl Iterator<Item = (u32, u32, u32)> {
    let first = z_begin / slices;
    let last = z_end.div_ceil(slices);
    (first..last).map(move |c| (c, (c * slices).max(z_begin), ((c + 1) * slices).min(z_end)))
}

/// The buffers of the staged generation, sized for a volume.
struct Stages {
    /// Lists A, B and C (see density.wgsl).
    lists: [wgpu::Buffer; 3],
    /// The coverage and cloud type of each column of a chunk.
    columns: wgpu::Buffer,
    /// The lists' counts.
    control: wgpu::Buffer,
    /// The indirect dispatch sizes of the stages over lists A, B, C.
    args: wgpu::Buffer,
    /// cs_args's bindings: the chunk, the counts, the dispatch sizes.
    args_bind_group: wgpu::BindGroup,
    /// One `ChunkUniforms` per chunk, `stride` bytes apart (dynamic offsets).
    chunks: wgpu::Buffer,
    stride: u64,
    /// Slices per chunk and entries per list.
    slices: u32,
    capacity: u32,
}

impl Stages {
    fn new(device: &wgpu::Device, size: [u32; 3], args_layout: &wgpu::BindGroupLayout) -> Self {
        let (slices, capacity) = chunking(size);
        let buffer = |name: &str, size: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(name),
                size,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            })
        };
        let lists = [
            buffer("cloudscape density list A", capacity * ENTRY_BYTES[0]),
            buffer("cloudscape density list B", capacity * ENTRY_BYTES[1]),
            buffer("cloudscape density list C", capacity * ENTRY_BYTES[2]),
        ];
        let columns = buffer("cloudscape density columns", slices as u64 * size[0] as u64 * 8);
        let control = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cloudscape density list control"),
            size: CONTROL_BYTES,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_DST | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        let args = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cloudscape density stage dispatches"),
            size: ARGS_BYTES,
            usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::INDIRECT,
            mapped_at_creation: false,
        });
        let align = device.limits().min_uniform_buffer_offset_alignment as u64;
        let stride = (std::mem::size_of::<ChunkUniforms>() as u64).div_ceil(align) * align;
        let count = size[2].div_ceil(slices) as u64;
        let chunks = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cloudscape density chunks"),
            size: count * stride,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let args_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("cloudscape density dispatch sizes"),
            layout: args_layout,
            entries: &[
                chunk_entry(&chunks),
                wgpu::BindGroupEntry { binding: 10, resource: control.as_entire_binding() },
                wgpu::BindGroupEntry { binding: 11, resource: args.as_entire_binding() },
            ],
        });
        Self { lists, columns, control, args, args_bind_group, chunks, stride, slices, capacity: capacity as u32 }
    }
}

/// Bytes per row of the GL fallback buffer: 8 bytes per texel, padded for buffer-to-texture copies.
/// Bytes of one row of the staging buffer: `width` r16float texels, padded for
/// `copy_buffer_to_texture` (so also a whole number of u32).
fn padded_row_bytes(width: u32) -> u32 {
    (width * 2).div_ceil(wgpu::COPY_BYTES_PER_ROW_ALIGNMENT) * wgpu::COPY_BYTES_PER_ROW_ALIGNMENT
}

impl DensityUniforms {
    /// Packs the parameters for the shader.
    pub fn new(params: &DensityParams, domain: &Domain, size: [u32; 3], use_weather_map: bool) -> Self {
        let row_words = padded_row_bytes(size[0]) / 4;
        let o = crate::noise::seed_offset(params.seed);
        let s = domain.size();
        Self {
            domain_min: [domain.min[0], domain.min[1], domain.min[2], 0.0],
            domain_size: [s[0], s[1], s[2], 0.0],
            octave_offset: [params.octave_offset[0], params.octave_offset[1], params.octave_offset[2], 0.0],
            seed_offset: [o[0], o[1], o[2], 0.0],
            wind_offset: [params.wind_offset[0], params.wind_offset[1], params.wind_offset[2], 0.0],
            size: [size[0], size[1], size[2], row_words],
            octaves: params.octaves,
            detail_octaves: params.detail_octaves,
            use_weather_map: use_weather_map as u32,
            seed: params.seed,
            frequency: params.frequency,
            gain: params.gain,
            lacunarity: params.lacunarity,
            coverage: params.coverage,
            coverage_frequency: params.coverage_frequency,
            alpha: params.alpha,
            detail_frequency: params.detail_frequency,
            detail_strength: params.detail_strength,
            density_max: params.density_max,
            worley_mix: params.worley_mix,
            worley_frequency: params.worley_frequency,
            curl_strength: params.curl_strength,
            curl_frequency: params.curl_frequency,
            cloud_type: params.cloud_type,
            _pad0: 0,
            _pad1: 0,
        }
    }
}

/// Generates the cloud density volume on the GPU.
///
/// ```no_run
/// # fn demo(device: &wgpu::Device, queue: &wgpu::Queue) -> cloudscape::Result<()> {
/// use cloudscape::{DensityDescriptor, DensityPass, Preset};
/// let preset = Preset::default();
/// let density = DensityPass::new(device, &DensityDescriptor { size: [128, 64, 128] })?;
/// density.prepare(queue, &preset.density, &preset.domain)?;
/// let mut encoder = device.create_command_encoder(&Default::default());
/// density.record(&mut encoder);
/// queue.submit([encoder.finish()]);
/// // density.view() is the 3D texture to hand to CloudPass.
/// # Ok(()) }
/// ```
pub struct DensityPass {
    /// cs_select, cs_args, cs_base, cs_worley, cs_detail.
    pipelines: [wgpu::ComputePipeline; 5],
    layout: wgpu::BindGroupLayout,
    args_layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    sampler: wgpu::Sampler,
    default_weather: wgpu::TextureView,
    weather: Option<wgpu::TextureView>,
    texture: wgpu::Texture,
    view: wgpu::TextureView,
    /// The buffer the shader writes, copied into `texture` (see density.wgsl).
    staging: wgpu::Buffer,
    stages: Stages,
    bind_group: wgpu::BindGroup,
    size: [u32; 3],
    /// The z slices the next `record` writes (set by `prepare` / `prepare_slab`).
    slab: std::cell::Cell<(u32, u32)>,
    /// The volume holds an external grid (see `set_grid`): nothing is generated.
    external: bool,
    /// The cloud layers' tiling noise textures, once [`enable_noise`](Self::enable_noise) made
    /// them.
    noise: Option<NoiseTextures>,
}

impl DensityPass {
    /// Creates the pipeline and a volume of `desc.size` voxels.
    ///
    /// Fails with [`Error::VolumeTooLarge`] when a side exceeds the device's
    /// `max_texture_dimension_3d`, and [`Error::InvalidParameter`] for a zero side.
    pub fn new(device: &wgpu::Device, desc: &DensityDescriptor) -> Result<Self> {
        check_volume(device, desc.size)?;
        catch(device, "creating the density pass", || {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("cloudscape density shader"),
                source: wgpu::ShaderSource::Wgsl(
                    crate::gpu::split_params_source(device, crate::shaders::density_module()).into(),
                ),
            });
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape density bind group layout"),
                entries: &[
                    bgl_uniform_values(0, std::mem::size_of::<DensityUniforms>()),
                    bgl_uniform_cf(device, 5, std::mem::size_of::<DensityUniforms>()),
                    bgl_storage_buffer(4),
                    bgl_chunk(),
                    bgl_storage_buffer(7),
                    bgl_storage_buffer(8),
                    bgl_storage_buffer(9),
                    bgl_storage_buffer(10),
                    bgl_storage_buffer(12),
                    bgl_texture(2, wgpu::TextureSampleType::Float { filterable: true }, wgpu::TextureViewDimension::D2),
                    bgl_sampler(3, wgpu::SamplerBindingType::Filtering),
                ],
            });
            // cs_args alone writes the stages' indirect dispatch sizes.
            let args_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape density dispatch sizes layout"),
                entries: &[bgl_chunk(), bgl_storage_buffer(10), bgl_storage_buffer(11)],
            });
            let pipeline_layout = |layout: &wgpu::BindGroupLayout| {
                device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("cloudscape density pipeline layout"),
                    bind_group_layouts: &[Some(layout)],
                    immediate_size: 0,
                })
            };
            let (stage_layout, args_pipeline_layout) = (pipeline_layout(&layout), pipeline_layout(&args_layout));
            let pipelines = ["cs_select", "cs_args", "cs_base", "cs_worley", "cs_detail"].map(|entry| {
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(entry),
                    layout: Some(if entry == "cs_args" { &args_pipeline_layout } else { &stage_layout }),
                    module: &module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
            });
            let uniforms =
                uniform_buffer(device, "cloudscape density uniforms", std::mem::size_of::<DensityUniforms>());
            let sampler = linear_sampler(device, "cloudscape weather sampler");
            let default_weather = placeholder_view(device, "cloudscape default weather map");
            let (texture, view) = create_volume(device, desc.size);
            let staging = create_staging(device, desc.size);
            let stages = Stages::new(device, desc.size, &args_layout);
            let bind_group =
                create_bind_group(device, &layout, &uniforms, &staging, &stages, &default_weather, &sampler);
            Self {
                pipelines,
                layout,
                args_layout,
                uniforms,
                sampler,
                default_weather,
                weather: None,
                texture,
                view,
                staging,
                stages,
                bind_group,
                size: desc.size,
                slab: std::cell::Cell::new((0, desc.size[2])),
                external: false,
                noise: None,
            }
        })
    }

    /// Makes the cloud layers' tiling noise textures (base shape `size`³, see
    /// [`NoiseTextures`]) when they are not there or have another size. They are baked by
    /// [`record_noise`](Self::record_noise) after [`prepare_noise`](Self::prepare_noise).
    /// Returns true when they were (re)made: bind the cloud pass again.
    pub fn enable_noise(&mut self, device: &wgpu::Device, size: u32) -> Result<bool> {
        if self.noise.as_ref().is_some_and(|n| n.size() == size) {
            return Ok(false);
        }
        self.noise = Some(NoiseTextures::new(device, size)?);
        Ok(true)
    }

    /// The cloud layers' noise textures, when made.
    pub fn noise(&self) -> Option<&NoiseTextures> {
        self.noise.as_ref()
    }

    /// The noise textures, to replace their weather map.
    pub fn noise_mut(&mut self) -> Option<&mut NoiseTextures> {
        self.noise.as_mut()
    }

    /// Uploads the noise bake's parameters (the seed and the weather features across its tile);
    /// the next [`record_noise`](Self::record_noise) bakes when they changed.
    pub fn prepare_noise(&mut self, queue: &wgpu::Queue, seed: u32, weather_frequency: u32) {
        if let Some(n) = &mut self.noise {
            n.prepare(queue, seed, weather_frequency);
        }
    }

    /// Records the noise bake when pending; returns whether it did.
    pub fn record_noise(&mut self, encoder: &mut wgpu::CommandEncoder) -> bool {
        self.noise.as_mut().is_some_and(|n| n.record(encoder))
    }

    /// Replaces the volume with one of `size` voxels (the contents are undefined until the
    /// next [`record`](Self::record)). Rebind [`view`](Self::view) in the CloudPass afterwards.
    pub fn resize(&mut self, device: &wgpu::Device, size: [u32; 3]) -> Result<()> {
        check_volume(device, size)?;
        if size == self.size {
            return Ok(());
        }
        let (texture, view, staging, stages) = catch(device, "resizing the density volume", || {
            let (texture, view) = create_volume(device, size);
            (texture, view, create_staging(device, size), Stages::new(device, size, &self.args_layout))
        })?;
        self.texture = texture;
        self.view = view;
        self.staging = staging;
        self.stages = stages;
        self.size = size;
        self.slab.set((0, size[2]));
        self.rebind(device);
        Ok(())
    }

    /// Uses `grid` as the volume in place of the generated noise: the volume takes the grid's
    /// size and data, and [`prepare`](Self::prepare) and [`record`](Self::record) leave it alone
    /// until `set_grid(.., None)` (after which the contents are undefined until the next
    /// `record`). Rebind [`view`](Self::view) in the CloudPass afterwards. A grid larger than
    /// the device allows is [`Error::VolumeTooLarge`].
    pub fn set_grid(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        grid: Option<&crate::grid::DensityGrid>,
    ) -> Result<()> {
        let Some(grid) = grid else {
            self.external = false;
            return Ok(());
        };
        self.resize(device, grid.size)?;
        let [w, h, d] = grid.size;
        let texels = grid.texels_f16();
        catch(device, "uploading the density grid", || {
            queue.write_texture(
                self.texture.as_image_copy(),
                bytemuck::cast_slice(&texels),
                wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(w * 2), rows_per_image: Some(h) },
                wgpu::Extent3d { width: w, height: h, depth_or_array_layers: d },
            )
        })?;
        self.external = true;
        Ok(())
    }

    /// True while the volume holds an external grid ([`set_grid`](Self::set_grid)).
    pub fn has_grid(&self) -> bool {
        self.external
    }

    /// Uses a 2D weather map (red = coverage, green = cloud type) in place of the noise
    /// coverage and `cloud_type`, or goes back to the noise with `None`. The view must be a
    /// filterable float 2D texture (e.g. `rgba8unorm`).
    pub fn set_weather_map(&mut self, device: &wgpu::Device, weather: Option<&wgpu::TextureView>) -> Result<()> {
        self.weather = weather.cloned();
        catch(device, "binding the weather map", || self.rebind(device))
    }

    fn rebind(&mut self, device: &wgpu::Device) {
        let weather = self.weather.as_ref().unwrap_or(&self.default_weather);
        self.bind_group = create_bind_group(
            device,
            &self.layout,
            &self.uniforms,
            &self.staging,
            &self.stages,
            weather,
            &self.sampler,
        );
    }

    /// Validates the parameters and uploads them for the next [`record`](Self::record).
    pub fn prepare(&self, queue: &wgpu::Queue, params: &DensityParams, domain: &Domain) -> Result<()> {
        self.prepare_slab(queue, params, domain, 0, 1)
    }

    /// Like [`prepare`](Self::prepare), for slab `index` of `count`: the next
    /// [`record`](Self::record) writes only that slab of z slices (`index * depth / count` up
    /// to `(index + 1) * depth / count`), so that a regeneration can be spread over frames.
    pub fn prepare_slab(
        &self,
        queue: &wgpu::Queue,
        params: &DensityParams,
        domain: &Domain,
        index: u32,
        count: u32,
    ) -> Result<()> {
        params.validate()?;
        domain.validate()?;
        if count == 0 || index >= count {
            return Err(Error::InvalidParameter {
                field: "density slab".into(),
                value: format!("slab {index} of {count}"),
                expected: "an index below a non-zero count".into(),
            });
        }
        let depth = self.size[2] as u64;
        let z_begin = (index as u64 * depth / count as u64) as u32;
        let z_end = ((index as u64 + 1) * depth / count as u64) as u32;
        let uniforms = DensityUniforms::new(params, domain, self.size, self.weather.is_some());
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms));
        for (c, begin, end) in of_slab(self.stages.slices, z_begin, z_end) {
            let chunk = ChunkUniforms { z_begin: begin, z_end: end, capacity: self.stages.capacity, _pad: 0 };
            queue.write_buffer(&self.stages.chunks, c as u64 * self.stages.stride, bytemuck::bytes_of(&chunk));
        }
        self.slab.set((z_begin, z_end));
        Ok(())
    }

    /// Records the generation of the volume (or of the slab given to
    /// [`prepare_slab`](Self::prepare_slab)) into `encoder`.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder) {
        self.record_timed(encoder, None);
    }

    /// Like [`record`](Self::record), writing GPU timestamps at the start and end of the pass.
    pub fn record_timed(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<wgpu::ComputePassTimestampWrites<'_>>,
    ) {
        if self.external {
            return;
        }
        let (z_begin, z_end) = self.slab.get();
        let row = padded_row_bytes(self.size[0]) as u64;
        let slab_offset = z_begin as u64 * self.size[1] as u64 * row;
        // The stages write only the voxels with density.
        encoder.clear_buffer(&self.staging, slab_offset, Some((z_end - z_begin) as u64 * self.size[1] as u64 * row));
        let chunks: Vec<_> = of_slab(self.stages.slices, z_begin, z_end).collect();
        let [select, args, base, worley, detail] = &self.pipelines;
        for (n, &(c, begin, end)) in chunks.iter().enumerate() {
            encoder.clear_buffer(&self.stages.control, 0, Some(16));
            // The start on the first chunk's pass, the end on the last's; none between (a pass
            // given neither index is an error).
            let timestamp_writes = timestamps
                .as_ref()
                .map(|t| wgpu::ComputePassTimestampWrites {
                    query_set: t.query_set,
                    beginning_of_pass_write_index: t.beginning_of_pass_write_index.filter(|_| n == 0),
                    end_of_pass_write_index: t.end_of_pass_write_index.filter(|_| n + 1 == chunks.len()),
                })
                .filter(|t| t.beginning_of_pass_write_index.is_some() || t.end_of_pass_write_index.is_some());
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("cloudscape density pass"),
                timestamp_writes,
            });
            let offset = [(c as u64 * self.stages.stride) as u32];
            // One invocation per column of the chunk, then each stage over its list.
            pass.set_pipeline(select);
            pass.set_bind_group(0, &self.bind_group, &offset);
            pass.dispatch_workgroups((self.size[0] * (end - begin)).div_ceil(SELECT_WORKGROUP), 1, 1);
            for (k, stage) in [base, worley, detail].into_iter().enumerate() {
                pass.set_pipeline(args);
                pass.set_bind_group(0, &self.stages.args_bind_group, &offset);
                pass.dispatch_workgroups(1, 1, 1);
                pass.set_pipeline(stage);
                pass.set_bind_group(0, &self.bind_group, &offset);
                pass.dispatch_workgroups_indirect(&self.stages.args, 12 * k as u64);
            }
        }
        {
            encoder.copy_buffer_to_texture(
                wgpu::TexelCopyBufferInfo {
                    buffer: &self.staging,
                    layout: wgpu::TexelCopyBufferLayout {
                        offset: slab_offset,
                        bytes_per_row: Some(row as u32),
                        rows_per_image: Some(self.size[1]),
                    },
                },
                wgpu::TexelCopyTextureInfo {
                    texture: &self.texture,
                    mip_level: 0,
                    origin: wgpu::Origin3d { x: 0, y: 0, z: z_begin },
                    aspect: wgpu::TextureAspect::All,
                },
                wgpu::Extent3d { width: self.size[0], height: self.size[1], depth_or_array_layers: z_end - z_begin },
            );
        }
    }

    /// How many voxels each stage went over in the last chunk made (the whole volume when it
    /// is one chunk, at most 2^19 voxels): the base fBm's (those the coverage and height profile
    /// leave room for), the Worley blend's, the detail's. Waits for the GPU; for tests and
    /// statistics.
    pub fn read_stage_counts(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<[u32; 3]> {
        let bytes = crate::gpu::read_buffer(device, queue, &self.stages.control)?;
        let counts: &[u32] = bytemuck::cast_slice(&bytes);
        let capacity = self.stages.capacity;
        Ok([counts[0].min(capacity), counts[1].min(capacity), counts[2].min(capacity)])
    }

    /// The density volume (`r16float`).
    pub fn texture(&self) -> &wgpu::Texture {
        &self.texture
    }

    /// A 3D view of the density volume, for [`CloudPass`](crate::CloudPass).
    pub fn view(&self) -> &wgpu::TextureView {
        &self.view
    }

    /// Volume size in voxels.
    pub fn size(&self) -> [u32; 3] {
        self.size
    }
}

fn check_volume(device: &wgpu::Device, size: [u32; 3]) -> Result<()> {
    let max = device.limits().max_texture_dimension_3d;
    if size.contains(&0) {
        return Err(Error::InvalidParameter {
            field: "quality.volume_size".into(),
            value: format!("{size:?}"),
            expected: format!("each side in 1..={max}"),
        });
    }
    if size.iter().any(|&s| s > max) {
        return Err(Error::VolumeTooLarge { requested: size, max });
    }
    Ok(())
}

fn create_volume(device: &wgpu::Device, size: [u32; 3]) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("cloudscape density volume"),
        size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: size[2] },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format: DENSITY_FORMAT,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_SRC | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let view = texture.create_view(&wgpu::TextureViewDescriptor {
        label: Some("cloudscape density volume view"),
        ..Default::default()
    });
    (texture, view)
}

fn create_staging(device: &wgpu::Device, size: [u32; 3]) -> wgpu::Buffer {
    device.create_buffer(&wgpu::BufferDescriptor {
        label: Some("cloudscape density staging"),
        size: padded_row_bytes(size[0]) as u64 * size[1] as u64 * size[2] as u64,
        usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::COPY_SRC | wgpu::BufferUsages::COPY_DST,
        mapped_at_creation: false,
    })
}

/// The layout entry of the chunk's uniforms (binding 6, at a dynamic offset).
fn bgl_chunk() -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding: 6,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Uniform,
            has_dynamic_offset: true,
            min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<ChunkUniforms>() as u64),
        },
        count: None,
    }
}

/// The chunk's uniforms: one block of `chunks`, chosen by the dynamic offset.
fn chunk_entry(chunks: &wgpu::Buffer) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry {
        binding: 6,
        resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
            buffer: chunks,
            offset: 0,
            size: wgpu::BufferSize::new(std::mem::size_of::<ChunkUniforms>() as u64),
        }),
    }
}

fn create_bind_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    uniforms: &wgpu::Buffer,
    staging: &wgpu::Buffer,
    stages: &Stages,
    weather: &wgpu::TextureView,
    sampler: &wgpu::Sampler,
) -> wgpu::BindGroup {
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("cloudscape density bind group"),
        layout,
        entries: &[
            wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 5, resource: uniforms.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 4, resource: staging.as_entire_binding() },
            chunk_entry(&stages.chunks),
            wgpu::BindGroupEntry { binding: 7, resource: stages.lists[0].as_entire_binding() },
            wgpu::BindGroupEntry { binding: 8, resource: stages.lists[1].as_entire_binding() },
            wgpu::BindGroupEntry { binding: 9, resource: stages.lists[2].as_entire_binding() },
            wgpu::BindGroupEntry { binding: 10, resource: stages.control.as_entire_binding() },
            wgpu::BindGroupEntry { binding: 12, resource: stages.columns.as_entire_binding() },
            texture_entry(2, weather),
            wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::Sampler(sampler) },
        ],
    })
}

/// Loads a weather map PNG (red = coverage, green = cloud type) into an `rgba8unorm` texture
/// for [`DensityPass::set_weather_map`].
pub fn load_weather_map(device: &wgpu::Device, queue: &wgpu::Queue, path: &Path) -> Result<wgpu::Texture> {
    let image =
        image::open(path).map_err(|e| Error::Image { path: path.to_path_buf(), message: e.to_string() })?.to_rgba8();
    weather_map_from_rgba8(device, queue, image.width(), image.height(), image.as_raw())
}

/// Uploads RGBA8 texels (red = coverage, green = cloud type) as a weather map texture.
pub fn weather_map_from_rgba8(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    width: u32,
    height: u32,
    rgba: &[u8],
) -> Result<wgpu::Texture> {
    crate::gpu::check_target_size(device, width, height)?;
    if rgba.len() != width as usize * height as usize * 4 {
        return Err(Error::IncompatibleTexture {
            name: "weather map",
            reason: format!("{} bytes for {width}x{height} RGBA8 texels", rgba.len()),
        });
    }
    catch(device, "uploading the weather map", || {
        let size = wgpu::Extent3d { width, height, depth_or_array_layers: 1 };
        let texture = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("cloudscape weather map"),
            size,
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rgba8Unorm,
            // COPY_SRC: the editor reads the map back to paint on it.
            usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST | wgpu::TextureUsages::COPY_SRC,
            view_formats: &[],
        });
        queue.write_texture(
            texture.as_image_copy(),
            rgba,
            wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(width * 4), rows_per_image: Some(height) },
            size,
        );
        texture
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chunks_cover_each_slab_once_within_their_capacity() {
        for size in [[128, 128, 128], [16, 16, 16], [2048, 2048, 4], [100, 37, 61], [128, 64, 128]] {
            let (slices, capacity) = chunking(size);
            assert!(slices >= 1 && slices <= size[2]);
            assert_eq!(capacity, slices as u64 * size[0] as u64 * size[1] as u64);
            assert!(capacity <= CHUNK_VOXELS.max(size[0] as u64 * size[1] as u64));
            // A packed voxel's fields fit in 32 bits.
            let z_bits = voxel_bits(slices);
            assert!(voxel_bits(size[0]) + voxel_bits(size[1]) + z_bits <= 32 || slices == 1, "{size:?}");
            let count = size[2].div_ceil(slices);
            for (begin, end) in [(0, size[2]), (0, 1), (size[2] / 3, size[2] / 2 + 1), (size[2] - 1, size[2])] {
                let mut next = begin;
                for (c, b, e) in of_slab(slices, begin, end) {
                    assert!(c < count, "{size:?}: chunk {c} of {count}");
                    assert_eq!(b, next, "{size:?}: slab {begin}..{end}");
                    assert!(e > b && e - b <= slices && b >= c * slices && e <= (c + 1) * slices);
                    next = e;
                }
                assert_eq!(next, end, "{size:?}: slab {begin}..{end}");
            }
        }
        assert_eq!(chunking([128, 128, 128]), (32, 1 << 19));
        assert_eq!((voxel_bits(1), voxel_bits(2), voxel_bits(3), voxel_bits(128), voxel_bits(129)), (1, 1, 2, 7, 8));
        // 16 + 16 bits for x and y leave none for z: one slice a chunk.
        assert_eq!(chunking([40000, 40000, 3]).0, 1);
        // A flat volume: its columns, not its voxels, bound the chunk (one workgroup of the
        // column dispatch per 8 columns, at most 65535 of them).
        for size in [[2048, 1, 2048], [600, 1, 5000], [8, 1, 1 << 20]] {
            let (slices, _) = chunking(size);
            assert!((size[0] as u64 * slices as u64).div_ceil(SELECT_WORKGROUP as u64) <= 65535, "{size:?}");
        }
    }
}
