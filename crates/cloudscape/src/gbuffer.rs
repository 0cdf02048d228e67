//! `GBufferPass`: rasterizes solid meshes into albedo, normal, emission and depth targets.
//!
//! The report's deferred pipeline (section 2.2) renders solids with ordinary rasterization and
//! leaves lighting to the cloud pass. Following its improvement 4.1, the G-buffer stores depth
//! instead of world positions; the cloud pass reconstructs positions from it. Targets:
//! albedo `rgba8unorm-srgb` (linear in shaders), an `rgba16float` array of two layers (world
//! normal, then emitted radiance: one texture binding for the cloud pass's composite, which is
//! at the 16 sampled textures every device allows), depth `depth32float` (cleared to 1.0,
//! standard depth: near = 0). Materials
//! ([`Material`]) carry glTF's base color (factor, texture, vertex colors), emission, alpha
//! mask, sidedness and per-texture UV set and transform. See `shaders/gbuffer.wgsl`.
//!
//! Meshes are plain vertex arrays ([`Mesh`]), so any loader (glTF, procedural terrain, an app's
//! own geometry) can feed the pass; built-in primitives cover a ground plane, boxes and spheres.

use crate::error::{Error, Result};
use crate::gpu::{catch, check_target_size, render_target, uniform_buffer, TwoStepResize};
use glam::{Mat4, Vec3};

/// Albedo target format.
pub const ALBEDO_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;
/// Normal target format.
pub const NORMAL_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Depth target format.
pub const DEPTH_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Depth32Float;

/// An RGBA8 image whose color channels are sRGB-encoded (as glTF base color textures are).
#[derive(Clone, Debug, PartialEq)]
pub struct TextureImage {
    /// Width in texels.
    pub width: u32,
    /// Height in texels.
    pub height: u32,
    /// `width * height * 4` bytes, rows from the top.
    pub rgba8: Vec<u8>,
}

/// How texture coordinates outside [0, 1] wrap (glTF's sampler `wrapS` / `wrapT`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum TextureWrap {
    /// Tiles the texture (glTF's default).
    #[default]
    Repeat,
    /// Holds the edge texel.
    ClampToEdge,
    /// Tiles it mirrored every other time.
    MirroredRepeat,
}

/// How a texture is looked up: which UV set, glTF's `KHR_texture_transform`
/// (`uv' = offset + rotate(rotation) * scale * uv`, rotation in radians, counter-clockwise in
/// UV space as the extension defines it) and its sampler's filters and wrapping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextureLookup {
    /// 0: the mesh's `uvs`; 1: its `uvs1`.
    pub tex_coord: u32,
    /// Translation in UV units.
    pub offset: [f32; 2],
    /// Rotation, radians.
    pub rotation: f32,
    /// Scale.
    pub scale: [f32; 2],
    /// Nearest-texel magnification (glTF `magFilter` `NEAREST`); otherwise bilinear.
    pub mag_nearest: bool,
    /// Nearest-texel minification (glTF `minFilter` `NEAREST` or `NEAREST_MIPMAP_*`; the
    /// textures have one mip level); otherwise bilinear.
    pub min_nearest: bool,
    /// Wrapping along u and v.
    pub wrap: [TextureWrap; 2],
}

impl Default for TextureLookup {
    fn default() -> Self {
        Self {
            tex_coord: 0,
            offset: [0.0; 2],
            rotation: 0.0,
            scale: [1.0; 2],
            mag_nearest: false,
            min_nearest: false,
            wrap: [TextureWrap::Repeat; 2],
        }
    }
}

impl TextureLookup {
    /// The sampler's settings, as a key of the pass's sampler cache.
    fn sampler_key(&self) -> SamplerKey {
        (self.mag_nearest, self.min_nearest, self.wrap)
    }

    /// The two rows of the 2x3 matrix, the UV set in the first row's `w`.
    fn rows(&self) -> [[f32; 4]; 2] {
        // KHR_texture_transform: T * R * S with R = [[cos, sin], [-sin, cos]].
        let (s, c) = self.rotation.sin_cos();
        let [sx, sy] = self.scale;
        [
            [c * sx, s * sy, self.offset[0], if self.tex_coord == 1 { 1.0 } else { 0.0 }],
            [-s * sx, c * sy, self.offset[1], 0.0],
        ]
    }
}

/// Surface properties of a mesh: glTF's material, as far as a Lambert G-buffer goes.
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// Linear base color factor (glTF `baseColorFactor`); its alpha takes part in the alpha
    /// mask only.
    pub base_color: [f32; 4],
    /// Base color texture, multiplied by `base_color` (and by the mesh's vertex colors).
    pub base_color_texture: Option<std::sync::Arc<TextureImage>>,
    /// How the base color texture is looked up: UV set, transform, sampler.
    pub base_color_uv: TextureLookup,
    /// Emitted radiance, linear (glTF `emissiveFactor` times `KHR_materials_emissive_strength`),
    /// in the units of the light intensities; added to the lit surface.
    pub emissive: [f32; 3],
    /// Emissive texture (sRGB), multiplied by `emissive`.
    pub emissive_texture: Option<std::sync::Arc<TextureImage>>,
    /// How the emissive texture is looked up.
    pub emissive_uv: TextureLookup,
    /// glTF `alphaMode` `MASK`: fragments whose alpha (base color factor x texture x vertex
    /// color) is below this are not drawn. `None`: opaque.
    pub alpha_cutoff: Option<f32>,
    /// Drawn from both sides (the default, and glTF's `doubleSided`); `false` culls the back
    /// faces (counter-clockwise triangles are the front, as in glTF).
    pub double_sided: bool,
}

impl Default for Material {
    fn default() -> Self {
        Self {
            base_color: [1.0; 4],
            base_color_texture: None,
            base_color_uv: TextureLookup::default(),
            emissive: [0.0; 3],
            emissive_texture: None,
            emissive_uv: TextureLookup::default(),
            alpha_cutoff: None,
            double_sided: true,
        }
    }
}

impl Material {
    /// What is wrong with the material, if anything.
    pub(crate) fn validate(&self) -> std::result::Result<(), String> {
        let finite = |v: &[f32]| v.iter().all(|x| x.is_finite());
        if !finite(&self.base_color) {
            return Err("non-finite base color".into());
        }
        if !finite(&self.emissive) || self.emissive.iter().any(|&e| e < 0.0) {
            return Err(format!("emissive {:?}: expected finite values >= 0", self.emissive));
        }
        if let Some(c) = self.alpha_cutoff.filter(|c| !(0.0..=1.0).contains(c)) {
            return Err(format!("alpha cutoff {c}: expected 0..=1"));
        }
        for (name, t) in [("base color", &self.base_color_uv), ("emissive", &self.emissive_uv)] {
            if t.tex_coord > 1 || !finite(&[t.offset[0], t.offset[1], t.rotation, t.scale[0], t.scale[1]]) {
                return Err(format!("{name} texture transform {t:?}: expected UV set 0 or 1 and finite values"));
            }
        }
        for (name, t) in [("base color", &self.base_color_texture), ("emissive", &self.emissive_texture)] {
            if let Some(t) = t {
                if t.width == 0 || t.height == 0 || t.rgba8.len() != t.width as usize * t.height as usize * 4 {
                    return Err(format!("{name} texture of {}x{} has {} bytes", t.width, t.height, t.rgba8.len()));
                }
            }
        }
        Ok(())
    }
}

/// Triangle mesh in memory: positions and normals per vertex, three indices per triangle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mesh {
    /// Name used in error messages.
    pub name: String,
    /// Vertex positions, meters, in the mesh's own space.
    pub positions: Vec<[f32; 3]>,
    /// Unit normals, one per position.
    pub normals: Vec<[f32; 3]>,
    /// Texture coordinates, one per position, or empty.
    pub uvs: Vec<[f32; 2]>,
    /// A second set of texture coordinates (glTF `TEXCOORD_1`), one per position, or empty.
    pub uvs1: Vec<[f32; 2]>,
    /// Linear RGBA vertex colors (glTF `COLOR_0`), one per position, or empty (white);
    /// they multiply the base color.
    pub colors: Vec<[f32; 4]>,
    /// Triangle list indices into `positions`.
    pub indices: Vec<u32>,
    /// Base color.
    pub material: Material,
}

impl Mesh {
    /// Checks attribute counts, index ranges and finiteness.
    pub fn validate(&self) -> Result<()> {
        let fail = |reason: String| Err(Error::InvalidMesh { name: self.name.clone(), reason });
        if self.positions.is_empty() || self.indices.is_empty() {
            return fail("no vertices or no indices".into());
        }
        if self.normals.len() != self.positions.len() {
            return fail(format!("{} normals for {} positions", self.normals.len(), self.positions.len()));
        }
        if !self.uvs.is_empty() && self.uvs.len() != self.positions.len() {
            return fail(format!("{} texture coordinates for {} positions", self.uvs.len(), self.positions.len()));
        }
        if !self.uvs1.is_empty() && self.uvs1.len() != self.positions.len() {
            return fail(format!(
                "{} second texture coordinates for {} positions",
                self.uvs1.len(),
                self.positions.len()
            ));
        }
        if !self.colors.is_empty() && self.colors.len() != self.positions.len() {
            return fail(format!("{} vertex colors for {} positions", self.colors.len(), self.positions.len()));
        }
        if self.colors.iter().flatten().chain(self.uvs.iter().chain(&self.uvs1).flatten()).any(|v| !v.is_finite()) {
            return fail("non-finite vertex color or texture coordinate".into());
        }
        self.material.validate().map_err(|reason| Error::InvalidMesh { name: self.name.clone(), reason })?;
        if !self.indices.len().is_multiple_of(3) {
            return fail(format!("{} indices is not a multiple of 3", self.indices.len()));
        }
        if let Some(i) = self.indices.iter().find(|&&i| i as usize >= self.positions.len()) {
            return fail(format!("index {i} out of range for {} vertices", self.positions.len()));
        }
        if self.positions.iter().chain(&self.normals).flatten().any(|v| !v.is_finite()) {
            return fail("non-finite position or normal".into());
        }
        Ok(())
    }

    /// Replaces the normals by face normals (each triangle gets its own three vertices), for
    /// meshes that come without normals. Indices out of range and texture coordinates that do
    /// not match the positions (which [`validate`](Self::validate) rejects) are skipped and
    /// dropped rather than read out of bounds.
    pub fn compute_flat_normals(&mut self) {
        let n = self.positions.len();
        if self.uvs.len() != n {
            self.uvs.clear();
        }
        if self.uvs1.len() != n {
            self.uvs1.clear();
        }
        if self.colors.len() != n {
            self.colors.clear();
        }
        self.indices.retain(|&i| (i as usize) < n);
        self.indices.truncate(self.indices.len() / 3 * 3);
        let mut positions = Vec::with_capacity(self.indices.len());
        let mut normals = Vec::with_capacity(self.indices.len());
        let mut uvs = Vec::new();
        let mut uvs1 = Vec::new();
        let mut colors = Vec::new();
        for tri in self.indices.chunks_exact(3) {
            let p: Vec<Vec3> = tri.iter().map(|&i| Vec3::from(self.positions[i as usize])).collect();
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or(Vec3::Y);
            for (k, &i) in tri.iter().enumerate() {
                positions.push(p[k].into());
                normals.push(n.into());
                if !self.uvs.is_empty() {
                    uvs.push(self.uvs[i as usize]);
                }
                if !self.uvs1.is_empty() {
                    uvs1.push(self.uvs1[i as usize]);
                }
                if !self.colors.is_empty() {
                    colors.push(self.colors[i as usize]);
                }
            }
        }
        self.indices = (0..positions.len() as u32).collect();
        self.positions = positions;
        self.normals = normals;
        self.uvs = uvs;
        self.uvs1 = uvs1;
        self.colors = colors;
    }

    /// Axis-aligned bounds of the positions, in the mesh's own space.
    pub fn bounds(&self) -> Bounds {
        Bounds::from_points(self.positions.iter().map(|&p| Vec3::from(p)))
    }

    /// A horizontal square of side `size` centred on the origin, facing +Y.
    pub fn plane(size: f32) -> Self {
        // A grid of 32 x 32 quads rather than one: a ground that reaches far beyond the near
        // plane is then clipped in small pieces (software rasterizers slow down badly on a
        // few huge clipped triangles).
        const N: u32 = 32;
        let h = size * 0.5;
        let mut mesh = Self { name: "plane".into(), ..Default::default() };
        for j in 0..=N {
            for i in 0..=N {
                let (u, v) = (i as f32 / N as f32, j as f32 / N as f32);
                mesh.positions.push([-h + u * size, 0.0, -h + v * size]);
                mesh.normals.push([0.0, 1.0, 0.0]);
                mesh.uvs.push([u, v]);
            }
        }
        for j in 0..N {
            for i in 0..N {
                let a = j * (N + 1) + i;
                let (b, c, d) = (a + 1, a + N + 2, a + N + 1);
                mesh.indices.extend([a, c, b, a, d, c]);
            }
        }
        mesh
    }

    /// An axis-aligned box centred on the origin, with flat faces.
    pub fn cuboid(half_extents: [f32; 3]) -> Self {
        let e = Vec3::from(half_extents);
        let mut mesh = Self { name: "box".into(), ..Default::default() };
        for axis in 0..3 {
            for sign in [-1.0f32, 1.0] {
                let mut n = Vec3::ZERO;
                n[axis] = sign;
                // A tangent u with v = n x u, so that (u, v, n) is right-handed.
                let u = match axis {
                    0 => Vec3::new(0.0, 0.0, -sign),
                    1 => Vec3::new(1.0, 0.0, 0.0),
                    _ => Vec3::new(sign, 0.0, 0.0),
                };
                let v = n.cross(u);
                let base = mesh.positions.len() as u32;
                for (a, b) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                    let p = (n + u * a + v * b) * e;
                    mesh.positions.push(p.into());
                    mesh.normals.push(n.into());
                }
                mesh.indices.extend([base, base + 1, base + 2, base, base + 2, base + 3]);
            }
        }
        mesh
    }

    /// A UV sphere centred on the origin.
    pub fn uv_sphere(radius: f32, segments: u32, rings: u32) -> Self {
        let segments = segments.max(3);
        let rings = rings.max(2);
        let mut mesh = Self { name: "sphere".into(), ..Default::default() };
        for r in 0..=rings {
            let theta = std::f32::consts::PI * r as f32 / rings as f32;
            for s in 0..=segments {
                let phi = std::f32::consts::TAU * s as f32 / segments as f32;
                let n = Vec3::new(theta.sin() * phi.cos(), theta.cos(), theta.sin() * phi.sin());
                mesh.positions.push((n * radius).into());
                mesh.normals.push(n.into());
            }
        }
        let stride = segments + 1;
        for r in 0..rings {
            for s in 0..segments {
                let a = r * stride + s;
                let b = a + stride;
                mesh.indices.extend([a, a + 1, b, a + 1, b + 1, b]);
            }
        }
        mesh
    }
}

/// An axis-aligned box, meters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bounds {
    /// Lower corner.
    pub min: Vec3,
    /// Upper corner.
    pub max: Vec3,
}

impl Bounds {
    /// The empty box (min > max), the identity of [`union`](Self::union).
    pub const EMPTY: Self = Self { min: Vec3::splat(f32::INFINITY), max: Vec3::splat(f32::NEG_INFINITY) };

    /// The smallest box holding the points.
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points.into_iter().fold(Self::EMPTY, |b, p| Self { min: b.min.min(p), max: b.max.max(p) })
    }

    /// True when the box holds no point.
    pub fn is_empty(&self) -> bool {
        self.min.cmpgt(self.max).any()
    }

    /// The smallest box holding both.
    pub fn union(self, other: Self) -> Self {
        Self { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    /// The box around the eight transformed corners.
    pub fn transformed(&self, m: Mat4) -> Self {
        if self.is_empty() {
            return *self;
        }
        Self::from_points((0..8).map(|i| {
            let c = Vec3::new(
                if i & 1 == 0 { self.min.x } else { self.max.x },
                if i & 2 == 0 { self.min.y } else { self.max.y },
                if i & 4 == 0 { self.min.z } else { self.max.z },
            );
            m.transform_point3(c)
        }))
    }
}

/// Handle of a mesh uploaded with [`GBufferPass::add_mesh`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct MeshId(usize);

/// One placement of a mesh in the scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MeshInstance {
    /// The mesh.
    pub mesh: MeshId,
    /// Model-to-world transform.
    pub transform: Mat4,
    /// Linear albedo tint, multiplied by the mesh's material.
    pub albedo: [f32; 3],
    /// Whether the instance casts a shadow from the sun (the shadow map is fitted around the
    /// casters; a huge ground plane should not be one).
    pub casts_shadow: bool,
}

/// Creation options of a [`GBufferPass`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GBufferDescriptor {
    /// Target width in pixels.
    pub width: u32,
    /// Target height in pixels.
    pub height: u32,
}

crate::gpu::uniforms! {
    /// Camera uniforms of the G-buffer shader. Twin of `CameraUniforms` in `shaders/gbuffer.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct CameraUniforms {
        /// Projection times view.
        pub view_proj: [[f32; 4]; 4],
    }
}

crate::gpu::uniforms! {
    /// Per-instance uniforms. Twin of `InstanceUniforms` in `shaders/gbuffer.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct InstanceUniforms {
        /// Model-to-world transform.
        pub model: [[f32; 4]; 4],
        /// Inverse transpose of `model`.
        pub normal_matrix: [[f32; 4]; 4],
        /// Linear albedo (rgb); w: 1, or -1 when `model` mirrors.
        pub albedo: [f32; 4],
    }
}

crate::gpu::uniforms! {
    /// Per-material uniforms. Twin of `MaterialUniforms` in `shaders/gbuffer.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct MaterialUniforms {
        /// First row of the base color texture's UV transform; w: the UV set.
        pub base_uv_row0: [f32; 4],
        /// Second row.
        pub base_uv_row1: [f32; 4],
        /// First row of the emissive texture's UV transform; w: the UV set.
        pub emissive_uv_row0: [f32; 4],
        /// Second row.
        pub emissive_uv_row1: [f32; 4],
        /// Emitted radiance (rgb).
        pub emissive: [f32; 4],
        /// Base color alpha, alpha cutoff (0: opaque), double-sided (1 or 0).
        pub alpha: [f32; 4],
    }
}

impl MaterialUniforms {
    fn of(m: &Material) -> Self {
        let [b0, b1] = m.base_color_uv.rows();
        let [e0, e1] = m.emissive_uv.rows();
        Self {
            base_uv_row0: b0,
            base_uv_row1: b1,
            emissive_uv_row0: e0,
            emissive_uv_row1: e1,
            emissive: [m.emissive[0], m.emissive[1], m.emissive[2], 0.0],
            alpha: [m.base_color[3], m.alpha_cutoff.unwrap_or(0.0), if m.double_sided { 1.0 } else { 0.0 }, 0.0],
        }
    }
}

/// Bytes per vertex: position, normal, uv (8 floats). GPU meshes handed to
/// [`GBufferPass::add_gpu_mesh`] use this layout.
pub const VERTEX_STRIDE: u64 = 32;
/// What [`GBufferPass::draw_instances`] draws for.
#[derive(Clone, Copy)]
pub(crate) enum Draw<'a> {
    /// The G-buffer: its own pipelines and materials.
    GBuffer,
    /// The shadow map: depth only, alpha-masked materials through their own pipeline.
    Shadow { opaque: &'a wgpu::RenderPipeline, masked: &'a wgpu::RenderPipeline },
}

/// A material sampler's settings: magnification and minification nearest, wrapping.
type SamplerKey = (bool, bool, [TextureWrap; 2]);

/// Bytes per vertex of the second vertex buffer: linear RGBA color, second uv (6 floats).
const EXTRA_STRIDE: u64 = 24;

struct GpuMesh {
    /// Kept by [`GBufferPass::clear`] (meshes of the host app, see
    /// [`GBufferPass::set_persistent`]).
    persistent: bool,
    vertices: wgpu::Buffer,
    indices: wgpu::Buffer,
    index_count: u32,
    /// Vertex colors and second UVs, per vertex; `None`: the shared white default.
    extras: Option<wgpu::Buffer>,
    /// An alpha-masked material: the shadow pass tests its texture's alpha too.
    masked: bool,
    /// The G-buffer pipeline it is drawn with.
    key: PipelineKey,
    base_color: [f32; 4],
    material: wgpu::BindGroup,
    bounds: Bounds,
}

pub(crate) struct Targets {
    albedo: wgpu::Texture,
    /// Two layers: the normal, then the emission.
    normal: wgpu::Texture,
    depth: wgpu::Texture,
    albedo_view: wgpu::TextureView,
    normal_view: wgpu::TextureView,
    emission_view: wgpu::TextureView,
    /// Both layers, as the cloud pass reads them.
    surface_view: wgpu::TextureView,
    depth_view: wgpu::TextureView,
}

/// Rasterizes meshes into the G-buffer.
pub struct GBufferPass {
    module: wgpu::ShaderModule,
    layout: wgpu::PipelineLayout,
    /// A pipeline per kind of mesh its meshes need (created when the first such mesh is
    /// added): work a material does not need is not issued (this rasterizer runs both sides
    /// of every branch).
    pipelines: Vec<(PipelineKey, wgpu::RenderPipeline)>,
    /// The one element of extras of the meshes without: white, uv1 = 0.
    default_extras: wgpu::Buffer,
    camera_layout: wgpu::BindGroupLayout,
    instance_layout: wgpu::BindGroupLayout,
    material_layout: wgpu::BindGroupLayout,
    /// The samplers the materials asked for, created once each.
    samplers: Vec<(SamplerKey, wgpu::Sampler)>,
    white: wgpu::TextureView,
    camera_buffer: wgpu::Buffer,
    camera_bind_group: wgpu::BindGroup,
    /// Uploaded meshes by id; `None`: removed by [`clear`](GBufferPass::clear).
    meshes: Vec<Option<GpuMesh>>,
    instances: Vec<MeshInstance>,
    instance_buffer: Option<(wgpu::Buffer, wgpu::BindGroup)>,
    instance_stride: u64,
    targets: Targets,
    width: u32,
    height: u32,
}

impl GBufferPass {
    /// Creates the pipeline and targets of `desc.width` x `desc.height`.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, desc: &GBufferDescriptor) -> Result<Self> {
        check_target_size(device, desc.width, desc.height)?;
        catch(device, "creating the G-buffer pass", || {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("cloudscape gbuffer shader"),
                source: wgpu::ShaderSource::Wgsl(crate::shaders::gbuffer_module().into()),
            });
            let uniform_entry = |dynamic: bool, size: usize| wgpu::BindGroupLayoutEntry {
                binding: 0,
                visibility: wgpu::ShaderStages::VERTEX_FRAGMENT,
                ty: wgpu::BindingType::Buffer {
                    ty: wgpu::BufferBindingType::Uniform,
                    has_dynamic_offset: dynamic,
                    min_binding_size: wgpu::BufferSize::new(size as u64),
                },
                count: None,
            };
            let camera_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape gbuffer camera layout"),
                entries: &[uniform_entry(false, std::mem::size_of::<CameraUniforms>())],
            });
            let instance_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape gbuffer instance layout"),
                entries: &[uniform_entry(true, std::mem::size_of::<InstanceUniforms>())],
            });
            // Base color texture and sampler, the material's uniforms, emissive texture and sampler.
            use crate::gpu::{bgl_sampler, bgl_texture};
            let filterable = wgpu::TextureSampleType::Float { filterable: true };
            let fragment = |mut e: wgpu::BindGroupLayoutEntry| {
                e.visibility = wgpu::ShaderStages::FRAGMENT;
                e
            };
            let material_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape gbuffer material layout"),
                entries: &[
                    fragment(bgl_texture(0, filterable, wgpu::TextureViewDimension::D2)),
                    fragment(bgl_sampler(1, wgpu::SamplerBindingType::Filtering)),
                    wgpu::BindGroupLayoutEntry {
                        binding: 2,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Buffer {
                            ty: wgpu::BufferBindingType::Uniform,
                            has_dynamic_offset: false,
                            min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<MaterialUniforms>() as u64),
                        },
                        count: None,
                    },
                    fragment(bgl_texture(3, filterable, wgpu::TextureViewDimension::D2)),
                    fragment(bgl_sampler(4, wgpu::SamplerBindingType::Filtering)),
                ],
            });
            let layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                label: Some("cloudscape gbuffer pipeline layout"),
                bind_group_layouts: &[Some(&camera_layout), Some(&instance_layout), Some(&material_layout)],
                immediate_size: 0,
            });
            let default_extras = {
                use wgpu::util::DeviceExt;
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("cloudscape default vertex extras"),
                    contents: bytemuck::cast_slice(&[1.0f32, 1.0, 1.0, 1.0, 0.0, 0.0]),
                    usage: wgpu::BufferUsages::VERTEX,
                })
            };
            let camera_buffer =
                uniform_buffer(device, "cloudscape gbuffer camera", std::mem::size_of::<CameraUniforms>());
            let camera_bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape gbuffer camera bind group"),
                layout: &camera_layout,
                entries: &[wgpu::BindGroupEntry { binding: 0, resource: camera_buffer.as_entire_binding() }],
            });
            let align = device.limits().min_uniform_buffer_offset_alignment as u64;
            let instance_stride = (std::mem::size_of::<InstanceUniforms>() as u64).div_ceil(align) * align;
            let white = upload_texture(
                device,
                queue,
                &TextureImage { width: 1, height: 1, rgba8: vec![255; 4] },
                "cloudscape white texture",
            );
            Self {
                module,
                layout,
                pipelines: Vec::new(),
                default_extras,
                camera_layout,
                instance_layout,
                material_layout,
                samplers: Default::default(),
                white,
                camera_buffer,
                camera_bind_group,
                meshes: Vec::new(),
                instances: Vec::new(),
                instance_buffer: None,
                instance_stride,
                targets: create_targets(device, desc.width, desc.height),
                width: desc.width,
                height: desc.height,
            }
        })
    }

    /// Recreates the targets at a new size. Rebind them in the CloudPass afterwards.
    pub fn resize(&mut self, device: &wgpu::Device, width: u32, height: u32) -> Result<()> {
        if (width, height) != (self.width, self.height) {
            let targets = self.allocate(device, width, height)?;
            self.install(targets);
        }
        Ok(())
    }

    /// Uploads a mesh and its material; place it with [`set_instances`](Self::set_instances).
    pub fn add_mesh(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, mesh: &Mesh) -> Result<MeshId> {
        mesh.validate()?;
        let vertices: Vec<f32> = (0..mesh.positions.len())
            .flat_map(|i| {
                let (p, n) = (mesh.positions[i], mesh.normals[i]);
                let uv = mesh.uvs.get(i).copied().unwrap_or([0.0, 0.0]);
                [p[0], p[1], p[2], n[0], n[1], n[2], uv[0], uv[1]]
            })
            .collect();
        // Vertex colors and a second UV set, when the mesh has either.
        let extras: Option<Vec<f32>> = (!mesh.colors.is_empty() || !mesh.uvs1.is_empty()).then(|| {
            (0..mesh.positions.len())
                .flat_map(|i| {
                    let c = mesh.colors.get(i).copied().unwrap_or([1.0; 4]);
                    let uv = mesh.uvs1.get(i).copied().unwrap_or([0.0; 2]);
                    [c[0], c[1], c[2], c[3], uv[0], uv[1]]
                })
                .collect()
        });
        let (vertices, indices, extras) = catch(device, "uploading a mesh", || {
            use wgpu::util::DeviceExt;
            (
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("cloudscape mesh vertices"),
                    contents: bytemuck::cast_slice(&vertices),
                    usage: wgpu::BufferUsages::VERTEX,
                }),
                device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                    label: Some("cloudscape mesh indices"),
                    contents: bytemuck::cast_slice(&mesh.indices),
                    usage: wgpu::BufferUsages::INDEX,
                }),
                extras.map(|e| {
                    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                        label: Some("cloudscape mesh vertex extras"),
                        contents: bytemuck::cast_slice(&e),
                        usage: wgpu::BufferUsages::VERTEX,
                    })
                }),
            )
        })?;
        let geometry = (vertices, indices, mesh.indices.len() as u32, mesh.bounds());
        self.add_gpu_mesh_with(device, queue, geometry, extras, &mesh.material)
    }

    /// Registers a mesh that already lives on the GPU (e.g. generated by a compute shader, as
    /// the terrain is): `vertices` holds [`VERTEX_STRIDE`]-byte vertices (position, normal, uv as
    /// f32) and needs `VERTEX` usage; `indices` holds `index_count` u32 triangle-list indices and
    /// needs `INDEX` usage. `bounds` (mesh space) fits the sun's shadow map.
    #[allow(clippy::too_many_arguments)]
    pub fn add_gpu_mesh(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        vertices: wgpu::Buffer,
        indices: wgpu::Buffer,
        index_count: u32,
        bounds: Bounds,
        material: &Material,
    ) -> Result<MeshId> {
        self.add_gpu_mesh_with(device, queue, (vertices, indices, index_count, bounds), None, material)
    }

    fn add_gpu_mesh_with(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        (vertices, indices, index_count, bounds): (wgpu::Buffer, wgpu::Buffer, u32, Bounds),
        extras: Option<wgpu::Buffer>,
        material: &Material,
    ) -> Result<MeshId> {
        if !vertices.usage().contains(wgpu::BufferUsages::VERTEX)
            || !indices.usage().contains(wgpu::BufferUsages::INDEX)
        {
            return Err(Error::InvalidMesh {
                name: "gpu mesh".into(),
                reason: "the vertex buffer needs VERTEX usage and the index buffer INDEX usage".into(),
            });
        }
        if index_count as u64 * 4 > indices.size() || !index_count.is_multiple_of(3) {
            return Err(Error::InvalidMesh {
                name: "gpu mesh".into(),
                reason: format!("{index_count} indices in a {}-byte index buffer", indices.size()),
            });
        }
        material.validate().map_err(|reason| Error::InvalidMesh { name: "gpu mesh".into(), reason })?;
        // The pipeline this kind of mesh needs, the first time one is added.
        let key = PipelineKey::of(material, extras.is_some());
        if !self.pipelines.iter().any(|(k, _)| *k == key) {
            let pipeline = catch(device, "creating a G-buffer pipeline", || {
                create_pipeline(device, &self.module, &self.layout, key)
            })?;
            self.pipelines.push((key, pipeline));
        }
        let base_sampler = self.sampler(device, material.base_color_uv.sampler_key());
        let glow_sampler = self.sampler(device, material.emissive_uv.sampler_key());
        let material_group = catch(device, "uploading a material", || {
            let upload = |image: &Option<std::sync::Arc<TextureImage>>, label| {
                image.as_ref().map(|image| upload_texture(device, queue, image, label))
            };
            let base = upload(&material.base_color_texture, "cloudscape base color texture");
            let glow = upload(&material.emissive_texture, "cloudscape emissive texture");
            use wgpu::util::DeviceExt;
            let uniforms = device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
                label: Some("cloudscape material uniforms"),
                contents: bytemuck::bytes_of(&MaterialUniforms::of(material)),
                usage: wgpu::BufferUsages::UNIFORM,
            });
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape material bind group"),
                layout: &self.material_layout,
                entries: &[
                    wgpu::BindGroupEntry {
                        binding: 0,
                        resource: wgpu::BindingResource::TextureView(base.as_ref().unwrap_or(&self.white)),
                    },
                    wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::Sampler(&base_sampler) },
                    wgpu::BindGroupEntry { binding: 2, resource: uniforms.as_entire_binding() },
                    wgpu::BindGroupEntry {
                        binding: 3,
                        resource: wgpu::BindingResource::TextureView(glow.as_ref().unwrap_or(&self.white)),
                    },
                    wgpu::BindGroupEntry { binding: 4, resource: wgpu::BindingResource::Sampler(&glow_sampler) },
                ],
            })
        })?;
        let mesh = GpuMesh {
            persistent: false,
            vertices,
            indices,
            index_count,
            masked: material.alpha_cutoff.is_some(),
            key,
            extras,
            base_color: material.base_color,
            material: material_group,
            bounds,
        };
        // A slot freed by `clear`, or a new one.
        let slot = self.meshes.iter().position(Option::is_none).unwrap_or(self.meshes.len());
        if slot == self.meshes.len() {
            self.meshes.push(None);
        }
        self.meshes[slot] = Some(mesh);
        Ok(MeshId(slot))
    }

    /// Removes every mesh (but the persistent ones) and every instance. The ids of removed
    /// meshes become invalid and are reused.
    pub fn clear(&mut self) {
        for slot in &mut self.meshes {
            if slot.as_ref().is_some_and(|m| !m.persistent) {
                *slot = None;
            }
        }
        self.instances.clear();
        self.instance_buffer = None;
    }

    /// Makes a mesh survive [`clear`](Self::clear): the host app's own meshes (an aircraft,
    /// streamed terrain tiles) kept across scene rebuilds.
    pub fn set_persistent(&mut self, id: MeshId) -> Result<()> {
        self.mesh_mut(id)?.persistent = true;
        Ok(())
    }

    /// Replaces a mesh's bounds (mesh space; they fit the sun's shadow map), after its GPU
    /// buffers were written again (a recycled terrain tile).
    pub fn set_mesh_bounds(&mut self, id: MeshId, bounds: Bounds) -> Result<()> {
        self.mesh_mut(id)?.bounds = bounds;
        Ok(())
    }

    /// The sampler of `key`, created the first time a material asks for it.
    fn sampler(&mut self, device: &wgpu::Device, key: SamplerKey) -> wgpu::Sampler {
        if let Some((_, s)) = self.samplers.iter().find(|(k, _)| *k == key) {
            return s.clone();
        }
        let (mag, min, [u, v]) = key;
        let filter = |nearest| if nearest { wgpu::FilterMode::Nearest } else { wgpu::FilterMode::Linear };
        let address = |w| match w {
            TextureWrap::Repeat => wgpu::AddressMode::Repeat,
            TextureWrap::ClampToEdge => wgpu::AddressMode::ClampToEdge,
            TextureWrap::MirroredRepeat => wgpu::AddressMode::MirrorRepeat,
        };
        let sampler = device.create_sampler(&wgpu::SamplerDescriptor {
            label: Some("cloudscape material sampler"),
            address_mode_u: address(u),
            address_mode_v: address(v),
            mag_filter: filter(mag),
            min_filter: filter(min),
            ..Default::default()
        });
        self.samplers.push((key, sampler.clone()));
        sampler
    }

    fn mesh_mut(&mut self, id: MeshId) -> Result<&mut GpuMesh> {
        let n = self.meshes.len();
        self.meshes.get_mut(id.0).and_then(Option::as_mut).ok_or_else(|| Error::InvalidParameter {
            field: "mesh".into(),
            value: id.0.to_string(),
            expected: format!("the id of a mesh in the G-buffer (below {n}, not cleared)"),
        })
    }

    fn mesh(&self, id: MeshId) -> &GpuMesh {
        self.meshes[id.0].as_ref().expect("instances are validated against live meshes")
    }

    /// Sets what is drawn: each instance places an uploaded mesh with a transform and albedo.
    pub fn set_instances(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        instances: &[MeshInstance],
    ) -> Result<()> {
        for (i, inst) in instances.iter().enumerate() {
            if self.meshes.get(inst.mesh.0).is_none_or(Option::is_none) {
                return Err(Error::InvalidParameter {
                    field: format!("instances[{i}].mesh"),
                    value: format!("{}", inst.mesh.0),
                    expected: format!("the id of a mesh in the G-buffer (below {}, not cleared)", self.meshes.len()),
                });
            }
            if !inst.transform.is_finite() || inst.albedo.iter().any(|a| !a.is_finite()) {
                return Err(Error::InvalidParameter {
                    field: format!("instances[{i}]"),
                    value: "non-finite transform or albedo".into(),
                    expected: "finite values".into(),
                });
            }
        }
        self.instances = instances.to_vec();
        if instances.is_empty() {
            self.instance_buffer = None;
            return Ok(());
        }
        let stride = self.instance_stride as usize;
        let mut bytes = vec![0u8; stride * instances.len()];
        for (i, inst) in instances.iter().enumerate() {
            let u = InstanceUniforms {
                model: inst.transform.to_cols_array_2d(),
                normal_matrix: inst.transform.inverse().transpose().to_cols_array_2d(),
                albedo: {
                    let c = self.mesh(inst.mesh).base_color;
                    let mirrored = inst.transform.determinant() < 0.0;
                    [
                        inst.albedo[0] * c[0],
                        inst.albedo[1] * c[1],
                        inst.albedo[2] * c[2],
                        if mirrored { -1.0 } else { 1.0 },
                    ]
                },
            };
            bytes[i * stride..i * stride + std::mem::size_of::<InstanceUniforms>()]
                .copy_from_slice(bytemuck::bytes_of(&u));
        }
        let layout = &self.instance_layout;
        self.instance_buffer = Some(catch(device, "uploading instances", || {
            let buffer = device.create_buffer(&wgpu::BufferDescriptor {
                label: Some("cloudscape gbuffer instances"),
                size: bytes.len() as u64,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            });
            queue.write_buffer(&buffer, 0, &bytes);
            let bind_group = device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape gbuffer instance bind group"),
                layout,
                entries: &[wgpu::BindGroupEntry {
                    binding: 0,
                    resource: wgpu::BindingResource::Buffer(wgpu::BufferBinding {
                        buffer: &buffer,
                        offset: 0,
                        size: wgpu::BufferSize::new(std::mem::size_of::<InstanceUniforms>() as u64),
                    }),
                }],
            });
            (buffer, bind_group)
        })?);
        Ok(())
    }

    /// Uploads the camera for the next [`record`](Self::record).
    pub fn prepare(&self, queue: &wgpu::Queue, view: Mat4, proj: Mat4) -> Result<()> {
        let view_proj = proj * view;
        if !view_proj.is_finite() {
            return Err(Error::InvalidParameter {
                field: "camera".into(),
                value: "non-finite view or projection matrix".into(),
                expected: "finite matrices".into(),
            });
        }
        let u = CameraUniforms { view_proj: view_proj.to_cols_array_2d() };
        queue.write_buffer(&self.camera_buffer, 0, bytemuck::bytes_of(&u));
        Ok(())
    }

    /// Clears the targets and draws every instance into them.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder) {
        self.record_timed(encoder, None);
    }

    /// Like [`record`](Self::record), writing GPU timestamps at the start and end of the pass.
    pub fn record_timed(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) {
        let clear = |view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                ops: wgpu::Operations {
                    load: wgpu::LoadOp::Clear(wgpu::Color::TRANSPARENT),
                    store: wgpu::StoreOp::Store,
                },
            })
        };
        let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
            label: Some("cloudscape gbuffer pass"),
            color_attachments: &[
                clear(&self.targets.albedo_view),
                clear(&self.targets.normal_view),
                clear(&self.targets.emission_view),
            ],
            depth_stencil_attachment: Some(wgpu::RenderPassDepthStencilAttachment {
                view: &self.targets.depth_view,
                depth_ops: Some(wgpu::Operations { load: wgpu::LoadOp::Clear(1.0), store: wgpu::StoreOp::Store }),
                stencil_ops: None,
            }),
            timestamp_writes: timestamps,
            occlusion_query_set: None,
            multiview_mask: None,
        });
        pass.set_bind_group(0, &self.camera_bind_group, &[]);
        self.draw_instances(&mut pass, Draw::GBuffer);
    }

    /// Draws every instance (vertex buffers, groups 1 and 2, the pipeline each mesh needs) into
    /// a pass whose group 0 is set: the G-buffer's, or the shadow pass's (which shares this).
    pub(crate) fn draw_instances(&self, pass: &mut wgpu::RenderPass<'_>, draw: Draw<'_>) {
        let Some((_, bind_group)) = &self.instance_buffer else {
            return;
        };
        let mut bound: Option<*const wgpu::RenderPipeline> = None;
        let mut set_pipeline = |pass: &mut wgpu::RenderPass<'_>, p: &wgpu::RenderPipeline| {
            if bound != Some(p as *const _) {
                pass.set_pipeline(p);
                bound = Some(p as *const _);
            }
        };
        for (i, inst) in self.instances.iter().enumerate() {
            let mesh = self.mesh(inst.mesh);
            pass.set_bind_group(1, bind_group, &[(i as u64 * self.instance_stride) as u32]);
            match draw {
                Draw::GBuffer => {
                    // Per-vertex extras need the pipeline that steps them per vertex.
                    let Some((_, pipeline)) = self.pipelines.iter().find(|(k, _)| *k == mesh.key) else {
                        continue;
                    };
                    set_pipeline(pass, pipeline);
                    pass.set_bind_group(2, &mesh.material, &[]);
                    pass.set_vertex_buffer(1, mesh.extras.as_ref().unwrap_or(&self.default_extras).slice(..));
                }
                Draw::Shadow { opaque, masked } => {
                    if mesh.masked {
                        set_pipeline(pass, masked);
                        pass.set_bind_group(2, &mesh.material, &[]);
                    } else {
                        set_pipeline(pass, opaque);
                    }
                }
            }
            pass.set_vertex_buffer(0, mesh.vertices.slice(..));
            pass.set_index_buffer(mesh.indices.slice(..), wgpu::IndexFormat::Uint32);
            pass.draw_indexed(0..mesh.index_count, 0, 0..1);
        }
    }

    /// The instances drawn, as last set.
    pub fn instances(&self) -> &[MeshInstance] {
        &self.instances
    }

    /// World bounds of the instances that cast shadows (empty when none do).
    pub fn caster_bounds(&self) -> Bounds {
        self.instances
            .iter()
            .filter(|i| i.casts_shadow)
            .fold(Bounds::EMPTY, |b, i| b.union(self.mesh(i.mesh).bounds.transformed(i.transform)))
    }

    /// The layouts of groups 0 (camera) and 1 (instance), for passes that reuse the vertex stage.
    pub(crate) fn vertex_layouts(&self) -> (&wgpu::BindGroupLayout, &wgpu::BindGroupLayout) {
        (&self.camera_layout, &self.instance_layout)
    }

    /// The layout of group 2 (the material), for the shadow pass's alpha-masked casters.
    pub(crate) fn material_layout(&self) -> &wgpu::BindGroupLayout {
        &self.material_layout
    }

    /// Albedo target (linear albedo, sRGB-encoded storage).
    pub fn albedo(&self) -> &wgpu::Texture {
        &self.targets.albedo
    }
    /// World-space normal (array layer 0) and emitted radiance (layer 1, linear; zero where
    /// nothing glows).
    pub fn normal(&self) -> &wgpu::Texture {
        &self.targets.normal
    }
    /// Depth target (`depth32float`, 1.0 where nothing was drawn).
    pub fn depth(&self) -> &wgpu::Texture {
        &self.targets.depth
    }
    /// View of the albedo target.
    pub fn albedo_view(&self) -> &wgpu::TextureView {
        &self.targets.albedo_view
    }
    /// View of the normal (layer 0 of [`normal`](Self::normal)).
    pub fn normal_view(&self) -> &wgpu::TextureView {
        &self.targets.normal_view
    }
    /// View of the depth target.
    pub fn depth_view(&self) -> &wgpu::TextureView {
        &self.targets.depth_view
    }
    /// View of the emission (layer 1 of [`normal`](Self::normal)).
    pub fn emission_view(&self) -> &wgpu::TextureView {
        &self.targets.emission_view
    }
    /// Both layers of [`normal`](Self::normal) as a 2D array view (the cloud pass's input).
    pub(crate) fn surface_view(&self) -> &wgpu::TextureView {
        &self.targets.surface_view
    }
    /// Target size in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }
}

/// The vertex buffer layout of every G-buffer mesh: position, normal, uv.
pub(crate) fn vertex_layout() -> wgpu::VertexBufferLayout<'static> {
    const ATTRIBUTES: [wgpu::VertexAttribute; 3] =
        wgpu::vertex_attr_array![0 => Float32x3, 1 => Float32x3, 2 => Float32x2];
    wgpu::VertexBufferLayout {
        array_stride: VERTEX_STRIDE,
        step_mode: wgpu::VertexStepMode::Vertex,
        attributes: &ATTRIBUTES,
    }
}

/// What a mesh needs of the G-buffer pipeline: per-vertex extras (else the one shared
/// element, stepped per instance), a base color texture, emission, an alpha test. Each is an
/// override constant of `fs_main` (or the vertex layout), so a plain mesh samples no texture
/// and writes no emission.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct PipelineKey {
    extras: bool,
    base_texture: bool,
    emissive: bool,
    alpha_mask: bool,
}

impl PipelineKey {
    fn of(material: &Material, extras: bool) -> Self {
        Self {
            extras,
            base_texture: material.base_color_texture.is_some(),
            emissive: material.emissive.iter().any(|&e| e > 0.0),
            alpha_mask: material.alpha_cutoff.is_some(),
        }
    }
}

fn create_pipeline(
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    key: PipelineKey,
) -> wgpu::RenderPipeline {
    const EXTRAS: [wgpu::VertexAttribute; 2] = wgpu::vertex_attr_array![3 => Float32x4, 4 => Float32x2];
    let step_mode = if key.extras { wgpu::VertexStepMode::Vertex } else { wgpu::VertexStepMode::Instance };
    let extras = wgpu::VertexBufferLayout { array_stride: EXTRA_STRIDE, step_mode, attributes: &EXTRAS };
    let flag = |b: bool| if b { 1.0 } else { 0.0 };
    let constants = [
        ("BASE_TEXTURE", flag(key.base_texture)),
        ("EMISSIVE", flag(key.emissive)),
        ("ALPHA_MASK", flag(key.alpha_mask)),
    ];
    // Without emission the layer keeps its clear value (zero): no write.
    let emission = wgpu::ColorTargetState {
        format: NORMAL_FORMAT,
        blend: None,
        write_mask: if key.emissive { wgpu::ColorWrites::ALL } else { wgpu::ColorWrites::empty() },
    };
    device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
        label: Some(&format!("cloudscape gbuffer pipeline {key:?}")),
        layout: Some(layout),
        vertex: wgpu::VertexState {
            module,
            entry_point: Some("vs_gbuffer"),
            compilation_options: Default::default(),
            buffers: &[Some(vertex_layout()), Some(extras)],
        },
        primitive: wgpu::PrimitiveState {
            topology: wgpu::PrimitiveTopology::TriangleList,
            cull_mode: None,
            ..Default::default()
        },
        depth_stencil: Some(wgpu::DepthStencilState {
            format: DEPTH_FORMAT,
            depth_write_enabled: Some(true),
            depth_compare: Some(wgpu::CompareFunction::Less),
            stencil: Default::default(),
            bias: Default::default(),
        }),
        multisample: Default::default(),
        fragment: Some(wgpu::FragmentState {
            module,
            entry_point: Some("fs_main"),
            compilation_options: wgpu::PipelineCompilationOptions { constants: &constants, ..Default::default() },
            targets: &[Some(ALBEDO_FORMAT.into()), Some(NORMAL_FORMAT.into()), Some(emission)],
        }),
        multiview_mask: None,
        cache: None,
    })
}

fn upload_texture(device: &wgpu::Device, queue: &wgpu::Queue, image: &TextureImage, label: &str) -> wgpu::TextureView {
    let size = wgpu::Extent3d { width: image.width, height: image.height, depth_or_array_layers: 1 };
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size,
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: wgpu::TextureFormat::Rgba8UnormSrgb,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    queue.write_texture(
        texture.as_image_copy(),
        &image.rgba8,
        wgpu::TexelCopyBufferLayout {
            offset: 0,
            bytes_per_row: Some(image.width * 4),
            rows_per_image: Some(image.height),
        },
        size,
    );
    texture.create_view(&Default::default())
}

impl crate::gpu::TwoStepResize for GBufferPass {
    type Targets = Targets;
    const CONTEXT: &'static str = "resizing the G-buffer";
    fn create(device: &wgpu::Device, width: u32, height: u32) -> Targets {
        create_targets(device, width, height)
    }
    fn fields(&mut self) -> (&mut Targets, &mut u32, &mut u32) {
        (&mut self.targets, &mut self.width, &mut self.height)
    }
}

fn create_targets(device: &wgpu::Device, width: u32, height: u32) -> Targets {
    let make = |label, format| render_target(device, label, width, height, format);
    let (albedo, albedo_view) = make("cloudscape gbuffer albedo", ALBEDO_FORMAT);
    let (depth, depth_view) = make("cloudscape gbuffer depth", DEPTH_FORMAT);
    let normal = device.create_texture(&wgpu::TextureDescriptor {
        label: Some("cloudscape gbuffer normal and emission"),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 2 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format: NORMAL_FORMAT,
        usage: wgpu::TextureUsages::RENDER_ATTACHMENT
            | wgpu::TextureUsages::TEXTURE_BINDING
            | wgpu::TextureUsages::COPY_SRC,
        view_formats: &[],
    });
    let layer = |i: u32| {
        normal.create_view(&wgpu::TextureViewDescriptor {
            label: Some(if i == 0 { "cloudscape gbuffer normal" } else { "cloudscape gbuffer emission" }),
            dimension: Some(wgpu::TextureViewDimension::D2),
            base_array_layer: i,
            array_layer_count: Some(1),
            ..Default::default()
        })
    };
    let (normal_view, emission_view) = (layer(0), layer(1));
    let surface_view = normal.create_view(&wgpu::TextureViewDescriptor {
        label: Some("cloudscape gbuffer surface"),
        dimension: Some(wgpu::TextureViewDimension::D2Array),
        ..Default::default()
    });
    Targets { albedo, normal, depth, albedo_view, normal_view, emission_view, surface_view, depth_view }
}
