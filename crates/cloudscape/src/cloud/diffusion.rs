//! Multiple scattering by flux-limited diffusion (the [`MultipleScatteringModel::Diffusion`]
//! model): the fluence of the light that has scattered at least once, solved on a grid over
//! the domain after each change of the density or the lights, which the march looks up as the
//! in-scattering of every order above the first, spread over directions by a forward lobe
//! (the once-scattered light's flux along the light, Minerbo's maximum-entropy closure).
//!
//! The equations, their sources and the solver are described at the top of
//! `shaders/cloud_diffusion.wgsl`. In short: P1 diffusion with the once-scattered light as its
//! source (and its first moment, so forward scattering carries light on into the cloud),
//! Larsen's flux limiter at the flux of a diffuse half-space (Koerner et al. 2014), Marshak's
//! condition at the domain's faces, relaxed coarse to fine (a cascade of red-black
//! Gauss-Seidel sweeps) on a
//! grid of at most [`MAX_CELLS`] cells a side. Two textures come out: the fluence and the
//! forward lobe's mean cosine, per light.
//!
//! [`MultipleScatteringModel::Diffusion`]: crate::preset::MultipleScatteringModel::Diffusion

use crate::gpu::{bgl_sampler, bgl_storage_buffer, bgl_texture, bgl_uniform_cf, bgl_uniform_values, storage_3d};

/// The finest grid's cells per axis at most (one per density voxel, up to this). At 64 the
/// hold-out's mean error is 1-2 points lower (2026-12-25, with the fresh lobe: 16.9% mean and
/// 20.6% worst against 17.9% and 22.5%; in-sample 14.1% against 15.5%), and the solve of a
/// 128^3 density takes about 13 s on lavapipe instead of 1.4 s.
pub(crate) const MAX_CELLS: u32 = 32;
/// Levels of the cascade at most (each halves the grid; the coarsest has at least
/// [`MIN_COARSE_CELLS`] cells on its shortest axis).
const MAX_LEVELS: usize = 5;
const MIN_COARSE_CELLS: u32 = 4;
/// Red-black Gauss-Seidel sweeps on each level; the coarsest, started from zero, takes twice
/// as many, half of them without the limiter. Too few and the cascade does not wash out the
/// coarse levels' error: at 50 the hold-out's cumulus field from above came out at 2.4 times the
/// path tracer's light (141% error). Before the fresh lobe of cloud_diffusion.wgsl the hold-out
/// measured 19.8% mean and 27.6% worst at 100, 20.8% and 27.7% at 150 (the field from above
/// 16.5% and 21.6%, the others within 2 points); 17.9% and 22.5% now at 100. The
/// Jacobi sweeps before (the same work per sweep) measured 22.6% and 27.9% at 100: they had not
/// converged as far. The finest level's sweeps are most of the solve's time.
pub(crate) const SWEEPS: u32 = 100;
/// Sweeps of a warm-started solve: while the lights turn by at most [`WARM_MAX_DEGREES`] a
/// frame (a sun dragged in the editor, a time of day advancing), the finest level relaxes from
/// the last solution with the new source (its coefficient from that solution) instead of
/// running the cascade: about a sixth of its cost (0.23 s against 1.4 s for a 128^3 density on
/// the EPYC VM's lavapipe, the source's light march included). It is an approximation: the
/// cascade's finest level is not converged either (its coefficient comes from the coarser
/// solution), and the warm sweeps head elsewhere: after five turns of 3 degrees the image is
/// 4.5% from the cascade's (`tests/light.rs`; 11% with the Jacobi sweeps before). So the
/// frame after the lights stop, the cascade runs once more, and a still view ends on the
/// validated solve.
pub(crate) const WARM_SWEEPS: u32 = 10;
/// The largest turn of a light between two solves for which a solve is warm-started.
pub(crate) const WARM_MAX_DEGREES: f32 = 10.0;
/// The flux limit: |F| <= FLUX_LIMIT phi, the flux of a diffuse half-space (see the shader).
const FLUX_LIMIT: f32 = 0.5;
/// Light-march samples from each cell octant to the domain's boundary (the source).
const SOURCE_STEPS: u32 = 48;

/// The fluence texture's format (four lights, one per channel; filterable and storable).
pub(crate) const FLUENCE_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

crate::gpu::uniforms! {
    /// Uniforms of one level of the diffusion solve. Twin of `DiffusionUniforms` in
    /// `shaders/cloud_diffusion.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct DiffusionUniforms {
        /// Domain lower corner.
        pub domain_min: [f32; 4],
        /// Domain upper corner.
        pub domain_max: [f32; 4],
        /// Direction toward directional light k (xyz).
        pub light_dirs: [[f32; 4]; 4],
        /// This level's cells (xyz) and its first element in the arrays (w).
        pub dims: [u32; 4],
        /// The level read from: the finer one (restriction) or the coarser one (prolongation).
        pub other: [u32; 4],
        /// This level's cell size, meters (xyz); w: the flux limit.
        pub cell: [f32; 4],
        /// Extinction of the light rays per unit density, 1/m.
        pub extinction: f32,
        /// Single-scattering albedo.
        pub albedo: f32,
        /// The phase function's mean cosine.
        pub phase_g: f32,
        /// Light-march samples of the source.
        pub light_steps: u32,
        /// Directional lights in `light_dirs` (0 to 4).
        pub light_count: u32,
        /// Upper bound of the diffusion coefficient, meters.
        pub max_coefficient: f32,
        pub _pad0: u32,
        pub _pad1: u32,
    }
}

/// What the solve depends on besides the density: the medium and the directions of the first
/// four directional lights.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Medium {
    pub(crate) domain_min: [f32; 3],
    pub(crate) domain_max: [f32; 3],
    pub(crate) light_dirs: [[f32; 4]; 4],
    pub(crate) light_count: u32,
    pub(crate) extinction: f32,
    pub(crate) albedo: f32,
    pub(crate) phase_g: f32,
}

impl Medium {
    /// Whether a solve for `self` may start from a converged solve for `last`: the same medium,
    /// its lights each turned by at most [`WARM_MAX_DEGREES`].
    fn warm_from(&self, last: &Medium) -> bool {
        let cos_max = WARM_MAX_DEGREES.to_radians().cos();
        let same = Medium { light_dirs: last.light_dirs, ..*self } == *last;
        let near = (0..self.light_count as usize).all(|k| {
            let (a, b) = (self.light_dirs[k], last.light_dirs[k]);
            let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            let norms = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]) * (b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
            dot >= cos_max * norms.sqrt()
        });
        same && near
    }
}

/// The work of one frame's solve ([`Solver::prepare`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Solve {
    /// Nothing changed.
    None,
    /// The cascade, coarse to fine, from zero.
    Full,
    /// [`WARM_SWEEPS`] sweeps of the finest level from the last solution.
    Warm,
}

/// The levels of the cascade for a density of `density` voxels: cells per axis, finest first.
pub(crate) fn levels(density: [u32; 3]) -> Vec<[u32; 3]> {
    let mut dims = density.map(|n| n.clamp(1, MAX_CELLS));
    let mut out = vec![dims];
    while out.len() < MAX_LEVELS && dims.iter().all(|&n| n.div_ceil(2) >= MIN_COARSE_CELLS) {
        dims = dims.map(|n| n.div_ceil(2));
        out.push(dims);
    }
    out
}

/// The solve's bind group layout (made with the [`CloudPass`](super::CloudPass)).
pub(super) fn bind_group_layout(device: &wgpu::Device) -> wgpu::BindGroupLayout {
    let size = std::mem::size_of::<DiffusionUniforms>();
    let read_only = wgpu::BindGroupLayoutEntry {
        binding: 6,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Buffer {
            ty: wgpu::BufferBindingType::Storage { read_only: true },
            has_dynamic_offset: false,
            min_binding_size: None,
        },
        count: None,
    };
    device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
        label: Some("cloudscape diffusion bind group layout"),
        entries: &[
            bgl_uniform_values(0, size),
            bgl_uniform_cf(device, 1, size),
            bgl_texture(2, wgpu::TextureSampleType::Float { filterable: true }, wgpu::TextureViewDimension::D3),
            bgl_sampler(3, wgpu::SamplerBindingType::Filtering),
            bgl_storage_buffer(4),
            bgl_storage_buffer(5),
            read_only,
            bgl_storage_buffer(7),
            bgl_storage_buffer(8),
            storage_3d(9, FLUENCE_FORMAT),
            storage_3d(10, FLUENCE_FORMAT),
        ],
    })
}

/// The solve's pipelines (made on the first use of the model).
pub(super) struct Pipelines {
    source: wgpu::ComputePipeline,
    restrict: wgpu::ComputePipeline,
    clear: wgpu::ComputePipeline,
    prolong: wgpu::ComputePipeline,
    coefficient: wgpu::ComputePipeline,
    /// `cs_coefficient` without the flux limiter (the coarsest level's first sweeps).
    classical: wgpu::ComputePipeline,
    /// `cs_relax` on the red cells, then the black ones (red-black Gauss-Seidel).
    relax: [wgpu::ComputePipeline; 2],
    store: wgpu::ComputePipeline,
}

impl Pipelines {
    pub(super) fn new(device: &wgpu::Device, layout: &wgpu::BindGroupLayout) -> Self {
        let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
            label: Some("cloudscape diffusion shader"),
            source: wgpu::ShaderSource::Wgsl(
                crate::gpu::split_params_source(device, crate::shaders::cloud_diffusion_module()).into(),
            ),
        });
        let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("cloudscape diffusion pipeline layout"),
            bind_group_layouts: &[Some(layout)],
            immediate_size: 0,
        });
        let with = |entry: &str, classical: f64, parity: f64| {
            device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(&format!("cloudscape diffusion {entry}")),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some(entry),
                compilation_options: wgpu::PipelineCompilationOptions {
                    constants: &[("CLASSICAL", classical), ("PARITY", parity)],
                    ..Default::default()
                },
                cache: None,
            })
        };
        let compute = |entry: &str| with(entry, 0.0, 0.0);
        Self {
            source: compute("cs_source"),
            restrict: compute("cs_restrict"),
            clear: compute("cs_clear"),
            prolong: compute("cs_prolong"),
            coefficient: compute("cs_coefficient"),
            classical: with("cs_coefficient", 1.0, 0.0),
            relax: [with("cs_relax", 0.0, 0.0), with("cs_relax", 0.0, 1.0)],
            store: compute("cs_store"),
        }
    }
}

/// The solve's buffers for one density size, its uniforms (two blocks per level: reading the
/// finer level, and the coarser one), bind groups and the fluence texture.
pub(super) struct Solver {
    levels: Vec<[u32; 4]>,
    /// `down[l]`: level l reading level l - 1 (finer); `up[l]`: reading level l + 1.
    down: Vec<wgpu::Buffer>,
    up: Vec<wgpu::Buffer>,
    /// Bind groups per level: [down, up] x [phi in buffer 0, phi in buffer 1].
    groups: Vec<[[wgpu::BindGroup; 2]; 2]>,
    pub(super) fluence: (wgpu::Texture, wgpu::TextureView),
    /// The forward lobe's mean cosine per light (same layout as `fluence`).
    pub(super) lobe: (wgpu::Texture, wgpu::TextureView),
    last: Option<Medium>,
    /// The last solve was warm-started: a full one follows when the medium holds still.
    unsettled: bool,
    /// This frame's solve.
    plan: Solve,
}

impl Solver {
    /// The solver for a density of `density` voxels (`layout`: [`bind_group_layout`]).
    pub(super) fn new(
        device: &wgpu::Device,
        layout: &wgpu::BindGroupLayout,
        density_view: &wgpu::TextureView,
        sampler: &wgpu::Sampler,
        density: [u32; 3],
    ) -> Self {
        let dims = levels(density);
        let mut offset = 0;
        let levels: Vec<[u32; 4]> = dims
            .iter()
            .map(|d| {
                let l = [d[0], d[1], d[2], offset];
                offset += d[0] * d[1] * d[2];
                l
            })
            .collect();
        let cells = offset as u64;
        let buffer = |label: &str, bytes: u64| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size: bytes * cells,
                usage: wgpu::BufferUsages::STORAGE,
                mapped_at_creation: false,
            })
        };
        let sigma = buffer("cloudscape diffusion sigma", 4);
        let source = buffer("cloudscape diffusion source", 16);
        let phi = [buffer("cloudscape diffusion phi 0", 16), buffer("cloudscape diffusion phi 1", 16)];
        let coefficient = buffer("cloudscape diffusion coefficient", 16);
        let fine = dims[0];
        let texture = |label: &str| {
            crate::gpu::texture_with_view(
                device,
                label,
                wgpu::Extent3d { width: fine[0], height: fine[1], depth_or_array_layers: fine[2] },
                wgpu::TextureDimension::D3,
                FLUENCE_FORMAT,
                wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING,
            )
        };
        let fluence = texture("cloudscape diffusion fluence");
        let lobe = texture("cloudscape diffusion lobe");
        let size = std::mem::size_of::<DiffusionUniforms>();
        let uniform = |label: &str| crate::gpu::uniform_buffer(device, label, size);
        let down: Vec<_> = levels.iter().map(|_| uniform("cloudscape diffusion uniforms (finer)")).collect();
        let up: Vec<_> = levels.iter().map(|_| uniform("cloudscape diffusion uniforms (coarser)")).collect();
        let group = |u: &wgpu::Buffer, input: usize| {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape diffusion bind group"),
                layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: u.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: u.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::TextureView(density_view) },
                    wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::Sampler(sampler) },
                    wgpu::BindGroupEntry { binding: 4, resource: sigma.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 5, resource: source.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 6, resource: phi[input].as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 7, resource: phi[1 - input].as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 8, resource: coefficient.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 9, resource: wgpu::BindingResource::TextureView(&fluence.1) },
                    wgpu::BindGroupEntry { binding: 10, resource: wgpu::BindingResource::TextureView(&lobe.1) },
                ],
            })
        };
        let groups = (0..levels.len())
            .map(|l| [[group(&down[l], 0), group(&down[l], 1)], [group(&up[l], 0), group(&up[l], 1)]])
            .collect();
        Self { levels, down, up, groups, fluence, lobe, last: None, unsettled: false, plan: Solve::None }
    }

    /// Uploads the uniforms for `medium` and plans this frame's solve (see [`Solve`]); returns
    /// whether one runs.
    pub(super) fn prepare(&mut self, queue: &wgpu::Queue, medium: &Medium) -> bool {
        self.plan = match &self.last {
            Some(last) if last == medium && !self.unsettled => Solve::None,
            Some(last) if last == medium => Solve::Full,
            Some(last) if medium.warm_from(last) => Solve::Warm,
            _ => Solve::Full,
        };
        self.unsettled = self.plan == Solve::Warm;
        if self.plan == Solve::None || self.last == Some(*medium) {
            return self.plan != Solve::None;
        }
        self.last = Some(*medium);
        let extent = [0, 1, 2].map(|k| medium.domain_max[k] - medium.domain_min[k]);
        let v4 = |v: [f32; 3]| [v[0], v[1], v[2], 0.0];
        let n = self.levels.len();
        for (l, dims) in self.levels.iter().enumerate() {
            let cell = [0, 1, 2].map(|k| extent[k] / dims[k] as f32);
            let block = |other: [u32; 4]| DiffusionUniforms {
                domain_min: v4(medium.domain_min),
                domain_max: v4(medium.domain_max),
                light_dirs: medium.light_dirs,
                dims: *dims,
                other,
                cell: [cell[0], cell[1], cell[2], FLUX_LIMIT],
                extinction: medium.extinction,
                albedo: medium.albedo,
                phase_g: medium.phase_g,
                light_steps: SOURCE_STEPS,
                light_count: medium.light_count,
                // A few domains across: clear air conducts, and the domain's faces let it out.
                max_coefficient: 4.0 * extent.iter().fold(0.0f32, |a, &b| a.max(b)),
                _pad0: 0,
                _pad1: 0,
            };
            let finer = if l > 0 { self.levels[l - 1] } else { *dims };
            let coarser = if l + 1 < n { self.levels[l + 1] } else { *dims };
            queue.write_buffer(&self.down[l], 0, bytemuck::bytes_of(&block(finer)));
            queue.write_buffer(&self.up[l], 0, bytemuck::bytes_of(&block(coarser)));
        }
        true
    }

    /// Forgets the uploaded medium: the next [`prepare`](Self::prepare) runs the full solve
    /// again (the density changed).
    pub(super) fn invalidate(&mut self) {
        self.last = None;
    }

    /// (sweeps, of them without the limiter) on level `l` of the cascade: the coarsest starts
    /// from zero without the limiter; the coefficient is computed once per level (and once more
    /// on the coarsest when the limiter comes in). (With four times as many on the coarsest,
    /// the hold-out measured 20.6% and 27.7%.)
    fn sweeps(&self, l: usize) -> (u32, u32) {
        if l == self.levels.len() - 1 {
            (2 * SWEEPS, SWEEPS)
        } else {
            (SWEEPS, 0)
        }
    }

    /// The phi buffer that holds the finest level's solution: the cascade's first solve starts
    /// every solve after an invalidation, each level's start writes the other buffer, and the
    /// sweeps (the warm-started ones too) relax in place.
    fn solution_buffer(&self) -> usize {
        self.levels.len() % 2
    }

    /// Records this frame's solve into `pass`: the source, its restriction to every level, the
    /// cascade (or the warm-started sweeps of the finest level), and the fluence and lobe
    /// textures.
    pub(super) fn record(&self, pass: &mut wgpu::ComputePass<'_>, p: &Pipelines) {
        let groups = |l: usize| {
            let d = self.levels[l];
            (d[0].div_ceil(4), d[1].div_ceil(4), d[2].div_ceil(4))
        };
        let dispatch = |pass: &mut wgpu::ComputePass<'_>, pipeline: &wgpu::ComputePipeline, l: usize| {
            let (x, y, z) = groups(l);
            pass.set_pipeline(pipeline);
            pass.dispatch_workgroups(x, y, z);
        };
        const DOWN: usize = 0;
        const UP: usize = 1;
        pass.set_bind_group(0, &self.groups[0][DOWN][0], &[]);
        dispatch(pass, &p.source, 0);
        // One red-black sweep of level l in place in buffer `phi` (bound as phi_out; each
        // colour's dispatch covers its half of the cells).
        let sweep = |pass: &mut wgpu::ComputePass<'_>, l: usize, phi: usize| {
            let (x, y, z) = groups(l);
            let half = self.levels[l][0].div_ceil(2).div_ceil(4).max(1);
            pass.set_bind_group(0, &self.groups[l][UP][1 - phi], &[]);
            for colour in &p.relax {
                pass.set_pipeline(colour);
                pass.dispatch_workgroups(half.min(x), y, z);
            }
        };
        if self.plan == Solve::Warm {
            // From the last solution, in place.
            let phi = self.solution_buffer();
            pass.set_bind_group(0, &self.groups[0][UP][phi], &[]);
            dispatch(pass, &p.coefficient, 0);
            for _ in 0..WARM_SWEEPS {
                sweep(pass, 0, phi);
            }
            pass.set_bind_group(0, &self.groups[0][UP][phi], &[]);
            dispatch(pass, &p.store, 0);
            return;
        }
        for l in 1..self.levels.len() {
            pass.set_bind_group(0, &self.groups[l][DOWN][0], &[]);
            dispatch(pass, &p.restrict, l);
        }
        // `phi`: the buffer that holds the current solution.
        let mut phi = 0;
        let coarsest = self.levels.len() - 1;
        for l in (0..=coarsest).rev() {
            pass.set_bind_group(0, &self.groups[l][UP][phi], &[]);
            dispatch(pass, if l == coarsest { &p.clear } else { &p.prolong }, l);
            phi = 1 - phi;
            let (sweeps, classical) = self.sweeps(l);
            for k in 0..sweeps {
                if k == 0 || k == classical {
                    pass.set_bind_group(0, &self.groups[l][UP][phi], &[]);
                    dispatch(pass, if k < classical { &p.classical } else { &p.coefficient }, l);
                }
                sweep(pass, l, phi);
            }
        }
        debug_assert_eq!(phi, self.solution_buffer());
        pass.set_bind_group(0, &self.groups[0][UP][phi], &[]);
        dispatch(pass, &p.store, 0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_solve_is_warm_started_only_after_a_small_turn_of_the_lights() {
        let dir = |deg: f32| {
            let a = deg.to_radians();
            // Not unit length: the lights' directions are compared as directions.
            [2.0 * a.cos(), 1.0, 2.0 * a.sin(), 0.0]
        };
        let last = Medium {
            domain_min: [0.0; 3],
            domain_max: [1.0; 3],
            light_dirs: [dir(0.0), [0.0; 4], [0.0; 4], [0.0; 4]],
            light_count: 1,
            extinction: 0.04,
            albedo: 0.99,
            phase_g: 0.6,
        };
        let turned = |deg: f32| Medium { light_dirs: [dir(deg), [0.0; 4], [0.0; 4], [0.0; 4]], ..last };
        assert!(turned(3.0).warm_from(&last));
        assert!(!turned(30.0).warm_from(&last));
        assert!(!Medium { albedo: 0.9, ..turned(3.0) }.warm_from(&last), "a new medium solves from zero");
        assert!(!Medium { light_count: 2, ..turned(3.0) }.warm_from(&last), "a new light solves from zero");
    }

    #[test]
    fn the_cascade_halves_down_to_a_few_cells() {
        assert_eq!(levels([128, 128, 128]), vec![[32, 32, 32], [16, 16, 16], [8, 8, 8], [4, 4, 4]]);
        assert_eq!(levels([64, 16, 64]), vec![[32, 16, 32], [16, 8, 16], [8, 4, 8]]);
        assert_eq!(levels([48, 32, 48]), vec![[32, 32, 32], [16, 16, 16], [8, 8, 8], [4, 4, 4]]);
        assert_eq!(levels([1, 1, 1]), vec![[1, 1, 1]]);
    }
}
