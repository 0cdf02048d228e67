//! `TerrainPass`: a compute shader that generates a heightfield terrain mesh (ridged fBm) into
//! a vertex buffer that the [`GBufferPass`](crate::GBufferPass) draws directly
//! ([`GBufferPass::add_gpu_mesh`](crate::GBufferPass::add_gpu_mesh)). The report's idea 4.2.
//! See `shaders/terrain.wgsl`.

use crate::error::{check_u32, Result};
use crate::gbuffer::{Bounds, VERTEX_STRIDE};
use crate::gpu::{catch, uniform_buffer};
use glam::Vec3;

pub use crate::preset::TerrainParams;

impl TerrainParams {
    /// The terrain's height at a world position: the CPU twin of `height` in
    /// `shaders/terrain.wgsl` (for collisions and placing things on the ground; between the
    /// generated vertices the mesh interpolates linearly, so it differs by up to the curvature
    /// over one grid step).
    pub fn height_at(&self, x: f32, z: f32) -> f32 {
        let o = crate::noise::seed_offset(self.seed);
        let q = Vec3::new(x, 0.0, z) / self.size * self.frequency + Vec3::from(o);
        let (mut sum, mut amplitude, mut frequency, mut norm) = (0.0, 1.0, 1.0, 0.0);
        for i in 0..self.octaves {
            let n = 1.0 - crate::noise::simplex3(q * frequency + i as f32 * Vec3::new(1.7, 9.2, 4.3)).abs();
            sum += n * n * amplitude;
            norm += amplitude;
            amplitude *= 0.5;
            frequency *= 2.0;
        }
        self.base_height + self.amplitude * sum / f32::max(norm, 1.0e-6)
    }

    /// Bounds of the generated mesh (heights are within base_height..base_height + amplitude).
    pub fn bounds(&self) -> Bounds {
        let h = self.size * 0.5;
        let (x, z) = (self.origin_x, self.origin_z);
        Bounds {
            min: Vec3::new(x - h, self.base_height, z - h),
            max: Vec3::new(x + h, self.base_height + self.amplitude, z + h),
        }
    }
}

crate::gpu::uniforms! {
    /// Uniforms of the terrain shader. Twin of `TerrainUniforms` in `shaders/terrain.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct TerrainUniforms {
        /// Noise offset from the seed.
        pub seed_offset: [f32; 4],
        /// Vertices per side.
        pub resolution: u32,
        /// Octaves.
        pub octaves: u32,
        /// Padding.
        pub _pad: [u32; 2],
        /// World xz of the terrain's center (zw: padding).
        pub origin: [f32; 4],
        /// Side, meters.
        pub size: f32,
        /// Ridge height, meters.
        pub amplitude: f32,
        /// Ridges across the terrain.
        pub frequency: f32,
        /// Valley height, meters.
        pub base_height: f32,
    }
}

/// Creation options of a [`TerrainPass`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TerrainDescriptor {
    /// Vertices per side (2..=1024).
    pub resolution: u32,
}

/// Generates the terrain mesh on the GPU.
pub struct TerrainPass {
    pipeline: wgpu::ComputePipeline,
    uniforms: wgpu::Buffer,
    bind_group: wgpu::BindGroup,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    resolution: u32,
}

impl TerrainPass {
    /// Creates the pipeline, a vertex buffer of `resolution²` vertices and the grid's indices.
    pub fn new(device: &wgpu::Device, desc: &TerrainDescriptor) -> Result<Self> {
        check_u32("scene.terrain.resolution", desc.resolution, 2, 1024)?;
        let n = desc.resolution;
        let mut indices = Vec::with_capacity(((n - 1) * (n - 1) * 6) as usize);
        for z in 0..n - 1 {
            for x in 0..n - 1 {
                let a = z * n + x;
                let b = a + n;
                indices.extend([a, b, a + 1, a + 1, b, b + 1]);
            }
        }
        catch(device, "creating the terrain pass", || {
            use wgpu::util::DeviceExt;
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("cloudscape terrain shader"),
                source: wgpu::ShaderSource::Wgsl(crate::shaders::terrain_module().into()),
            });
            let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some("cloudscape terrain pipeline"),
                layout: None,
                module: &module,
                entry_point: Some("cs_main"),
                compilation_options: Default::default(),
                cache: None,
            });
            let uniforms =
                uniform_buffer(device, "cloudscape terrain uniforms", std::mem::size_of::<TerrainUniforms>());
            let vertices = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("cloudscape terrain vertices"),
                size: n as u64 * n as u64 * VERTEX_STRIDE,
                usage: wgpu::BufferUsages::STORAGE | wgpu::BufferUsages::VERTEX | wgpu::BufferUsages::COPY_SRC,
                mapped_at_creation: false,
            });
            let index_buffer = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("cloudscape terrain indices"),
                contents: bytemuck::cast_slice(&indices),
                usage: wgpu::BufferUsages::INDEX,
            });
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape terrain bind group"),
                layout: &pipeline.get_bind_group_layout(0),
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: uniforms.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: vertices.as_entire_binding() },
                ],
            });
            Self { pipeline, uniforms, bind_group, vertices, indices: index_buffer, resolution: n }
        })
    }

    /// Validates and uploads the shape (its `resolution` must be the pass's).
    pub fn prepare(&self, queue: &wgpu::Queue, params: &TerrainParams) -> Result<()> {
        params.validate()?;
        if params.resolution != self.resolution {
            return Err(crate::Error::InvalidParameter {
                field: "scene.terrain.resolution".into(),
                value: params.resolution.to_string(),
                expected: format!("{} (the TerrainPass's; create a new one to change it)", self.resolution),
            });
        }
        let o = crate::noise::seed_offset(params.seed);
        let u = TerrainUniforms {
            seed_offset: [o[0], o[1], o[2], 0.0],
            resolution: self.resolution,
            octaves: params.octaves,
            _pad: [0; 2],
            origin: [params.origin_x, params.origin_z, 0.0, 0.0],
            size: params.size,
            amplitude: params.amplitude,
            frequency: params.frequency,
            base_height: params.base_height,
        };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        Ok(())
    }

    /// Records the generation of every vertex.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder) {
        let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
            label: Some("cloudscape terrain pass"),
            timestamp_writes: None,
        });
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, &self.bind_group, &[]);
        pass.dispatch_workgroups(self.resolution.div_ceil(8), self.resolution.div_ceil(8), 1);
    }

    /// The generated vertices (G-buffer layout).
    pub fn vertex_buffer(&self) -> &wgpu::Buffer {
        &self.vertices
    }

    /// The grid's triangle-list indices.
    pub fn index_buffer(&self) -> &wgpu::Buffer {
        &self.indices
    }

    /// Number of indices.
    pub fn index_count(&self) -> u32 {
        (self.resolution - 1) * (self.resolution - 1) * 6
    }
}
