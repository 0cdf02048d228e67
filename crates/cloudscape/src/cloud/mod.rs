//! `CloudPass`: ray-marches the density volume and composites clouds over solids and sky.
//!
//! The report's section 2.3: camera rays from the inverse view-projection matrix, a ray-box
//! intersection with the cloud domain, a primary march with Beer's-law transmittance
//! (`cloud_absorption`), a secondary march toward each light (`light_absorption`,
//! `light_steps`), a Henyey-Greenstein phase function (`forward_scattering`), and
//! `surface * transmittance + in-scattered light`. The march stops at the surface depth.
//! In-scattering per step is integrated analytically (Hillaire, "Physically Based Sky,
//! Atmosphere and Cloud Rendering in Frostbite", SIGGRAPH 2016). Solids from a
//! [`GBufferPass`] are lit here (Lambert + ambient) and shadowed by the clouds with a light
//! march from their surface; an app's own color and depth can replace the G-buffer
//! ([`CloudSurface::Host`]). The output is linear HDR radiance in an `rgba16float` texture.
//!
//! # Speed
//! Each acceleration is a [`QualityParams`] switch, and each is tested against the exact
//! reference mode ([`QualityParams::reference`]):
//! - **Light volume** (`light_volume`): the optical depth toward the first four directional
//!   lights, to the domain's boundary, is precomputed at half the density resolution (at
//!   least `light_volume_texels` a side, 128 by default; `shaders/cloud_volume.wgsl`) after
//!   each change of the density or the lights, and the march looks it up instead of marching
//!   toward the light at every sample.
//! - **Empty-space skipping** (`empty_space_skipping`): a max-density grid of 8^3-voxel cells;
//!   the march jumps over empty cells to the next sample of its own lattice (lossless).
//!   Early termination: `transmittance_cutoff`.
//! - **Reduced resolution** (`resolution_scale`): the march runs at a fraction of the output
//!   and the clouds are upsampled with depth-aware weights.
//! - **Temporal reprojection** (`temporal_subset`): one pixel of each 2x2 or 4x4 block is
//!   marched per frame in Bayer order; the others are reprojected from the history with the
//!   camera and cloud motion and clamped to their fresh neighbours. A still camera converges to
//!   the image without it in `n * n` frames.
//!
//! The intermediate targets are allocated at the output size and used in part (dynamic
//! resolution), so the scale and the subset can change every frame without reallocation.
//! The march and composite pipelines are specialized with WGSL override constants for the
//! features a frame uses (light volume, skipping, shadow map, point lights, host surface,
//! upsampling, slice view) and compiled on first use: software rasterizers run both sides of
//! a branch with masked lanes, so code behind a runtime switch would still cost.
//! After the density volume's contents change, call [`CloudPass::invalidate_volume`].
//! See `shaders/cloud.wgsl` (and `cloud_light.wgsl`, `cloud_march.wgsl`, `cloud_composite.wgsl`).

mod diffusion;
mod horizon;
mod layer;
mod pipelines;
mod sky;
mod strips;
mod super_resolution;
mod temporal;
mod uniforms;
mod volumes;

#[cfg(test)]
pub(crate) use diffusion::DiffusionUniforms;
pub use layer::weather_map_uv;
#[cfg(test)]
pub(crate) use layer::GpuLayer;
pub(crate) use layer::LayerUniforms;
pub use temporal::bayer_offset;
use uniforms::Frame;
#[cfg(test)]
pub(crate) use uniforms::GpuLight;
pub(crate) use uniforms::{CloudUniforms, VolumeUniforms};

use crate::atmosphere::{AtmosphereTables, Sky};
use crate::error::{Error, Result};
use crate::gbuffer::GBufferPass;
use crate::gpu::{
    bgl_sampler, bgl_storage_buffer, bgl_texture, bgl_uniform_cf, bgl_uniform_values, catch, check_target_size,
    create_sampled_2d, fullscreen_pipeline_depth_tested, fullscreen_pipeline_with, linear_sampler, placeholder_view,
    render_target, storage_2d, storage_3d, texture_entry, uniform_buffer, TwoStepResize,
};
use crate::layer_noise::NoiseTextures;
use crate::preset::{
    normalize, AnimationParams, Domain, LayerParams, LightKind, LightingParams, MultipleScatteringModel, Preset,
    QualityParams, SkyModel, SkyParams, MAX_LIGHTS,
};
use glam::Mat4;
use layer::{LayerFrame, SHADOW_MAP_SIZE};
use pipelines::{cached_pipeline, CompositePart, Features, PipelineKey};
use sky::{create_sky_table, SkyCache};
use strips::MarchStrips;
use super_resolution::SuperResolution;
use temporal::{Scene, Temporal};
use uniforms::GRID_CELL;
use volumes::{create_3d, create_light_volume, Volumes, GRID_FORMAT, LIGHT_SLOTS};

/// Format of the HDR output.
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// Creation options of a [`CloudPass`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudDescriptor {
    /// Output width in pixels (must match the surface textures).
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// When set, the composite also writes the display image into a target of this format,
    /// given to [`CloudPass::record_display`]: the [`TonemapPass`](crate::TonemapPass)'s
    /// mapping (ACES of [`CloudParams::exposure`] times the radiance, then sRGB: by the
    /// hardware for `*-srgb` formats, in the shader otherwise), without the tonemap's own
    /// full-resolution pass. The HDR output is written as before. `None`: HDR only (then
    /// tonemap it with a `TonemapPass`, or use it as is).
    pub display_format: Option<wgpu::TextureFormat>,
}

impl CloudDescriptor {
    /// A pass of the given output size that writes the HDR output alone.
    pub fn new(width: u32, height: u32) -> Self {
        Self { width, height, display_format: None }
    }
}

/// What the clouds are composited over.
#[derive(Clone, Copy)]
pub enum CloudSurface<'a> {
    /// Cloudscape's own G-buffer: solids are lit by the cloud pass (Lambert + ambient, with
    /// cloud shadows), the background shows the sky gradient.
    GBuffer(&'a GBufferPass),
    /// An app's own frame. `color` holds linear, already lit radiance (any float format; an
    /// `-srgb` format decodes to linear) and is kept as is where `depth == background_depth`.
    /// `depth` is any depth format, single-sampled, with `TEXTURE_BINDING` usage; it must come
    /// from the same view and projection matrices as [`CloudParams::view`]/`proj`.
    Host {
        /// The host's color (read, not written).
        color: &'a wgpu::Texture,
        /// The host's depth.
        depth: &'a wgpu::Texture,
        /// The depth value of pixels with no geometry (1.0 for standard depth, 0.0 for reversed Z).
        background_depth: f32,
    },
}

/// Extra outputs for inspecting the march.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum DebugView {
    /// The lit, composited image.
    #[default]
    Final,
    /// Cloud opacity `1 - T` in grey, no lighting: the density as the camera sees it.
    Density,
    /// View transmittance `T` in grey.
    Transmittance,
    /// Samples taken per pixel as a heatmap (blue few .. red `primary_steps`); the alpha
    /// channel holds the count as a fraction of `primary_steps`.
    Steps,
    /// A horizontal slice of the density volume at a height fraction in [0, 1] of the domain,
    /// the image spanning the domain's x (left to right) and z (top to bottom); grey level =
    /// density (1 is white). With the cloud layers: the lowest layer at that fraction of its
    /// height, over one weather tile centered on the camera.
    DensitySlice(f32),
}

impl DebugView {
    /// The shader's code for the view.
    pub(crate) fn code(self) -> u32 {
        match self {
            DebugView::Final => 0,
            DebugView::Density => 1,
            DebugView::Transmittance => 2,
            DebugView::Steps => 3,
            DebugView::DensitySlice(_) => 4,
        }
    }
}

/// Per-frame parameters of a [`CloudPass`].
#[derive(Clone, Debug, PartialEq)]
pub struct CloudParams {
    /// World-to-view matrix (right-handed, +Y up).
    pub view: Mat4,
    /// View-to-clip matrix (wgpu depth range 0..1; standard or reversed Z).
    pub proj: Mat4,
    /// The sky-wide cloud layers (drawn when `layer.enabled`; then the box is not).
    pub layer: LayerParams,
    /// The cloud box, meters (when `layer.enabled` is off).
    pub domain: Domain,
    /// Absorption and phase.
    pub lighting: LightingParams,
    /// The lights (at most [`MAX_LIGHTS`]).
    pub lights: Vec<crate::preset::Light>,
    /// Sky gradient and sun disk.
    pub sky: SkyParams,
    /// Step counts.
    pub quality: QualityParams,
    /// What to output.
    pub debug_view: DebugView,
    /// Draw the sky gradient behind the clouds (G-buffer mode); black when false.
    pub draw_sky: bool,
    /// Host mode: how much the cloud shadow of the first light darkens the host's color (0..1).
    pub host_shadow: f32,
    /// The solids' shadow map of one light, when a [`ShadowPass`](crate::ShadowPass) is bound.
    pub shadow: Option<ShadowParams>,
    /// Drift of the volume's contents in meters: the clouds are drawn shifted by it (the wind
    /// since the volume was generated).
    pub volume_offset: [f32; 3],
    /// How far the clouds moved since the previous frame, meters (temporal reprojection
    /// follows them).
    pub cloud_motion: [f32; 3],
    /// The layers' wind (`animation.wind` adds to each layer's) and evolution.
    pub animation: AnimationParams,
    /// The time the layers are drawn at, seconds: the wind has moved their noise by
    /// `wind * time` (no regeneration: the lookups move).
    pub time: f64,
    /// The planet's surface (albedo, altitude). Its reflection of the sun and the sky lights
    /// the cloud bases from below (both domains), and with the layers, background pixels
    /// below the horizon show it beyond the solids, lit and shadowed by the clouds. `None`:
    /// the sky below the horizon shows there and lights the bases.
    pub planet_ground: Option<([f32; 3], f32)>,
    /// Under a temporal subset, march every pixel each frame and keep the history and the
    /// still view's accumulation as the subset would: a still converges in n^2 times fewer
    /// frames, each marching n^2 times the pixels, so the frames' fixed work (the resolve, the
    /// super-resolution) runs n^2 times less (see
    /// [`QualityParams::converged_frames_every_pixel`](crate::QualityParams::converged_frames_every_pixel)).
    /// For renders that look only at the converged image, such as
    /// [`Renderer::render_converged`](crate::Renderer::render_converged); a moving view would
    /// pay the whole march each frame.
    pub march_every_pixel: bool,
    /// Exposure of the display output, when the pass has one
    /// ([`CloudDescriptor::display_format`]): the same mapping as
    /// [`TonemapPass`](crate::TonemapPass)'s (`output.exposure` of a preset). The HDR output
    /// is not scaled.
    pub exposure: f32,
}

/// Which light the bound shadow map belongs to, and its projection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShadowParams {
    /// Index into [`CloudParams::lights`].
    pub light: usize,
    /// World to shadow clip ([`ShadowPass::light_view_proj`](crate::ShadowPass::light_view_proj)).
    pub view_proj: Mat4,
    /// Side of the map in texels.
    pub resolution: u32,
}

impl CloudParams {
    /// Parameters of `preset` for a target of the given aspect ratio (width / height).
    pub fn from_preset(preset: &Preset, aspect: f32) -> Self {
        Self {
            view: preset.camera.view(),
            proj: preset.camera.projection(aspect),
            layer: preset.layer.clone(),
            domain: preset.domain,
            lighting: preset.lighting.clone(),
            lights: preset.lights.clone(),
            sky: preset.sky.clone(),
            quality: preset.quality.clone(),
            debug_view: DebugView::Final,
            draw_sky: true,
            host_shadow: 0.0,
            shadow: None,
            volume_offset: [0.0; 3],
            cloud_motion: [0.0; 3],
            animation: preset.animation.clone(),
            time: 0.0,
            planet_ground: preset.scene.ground.then_some((preset.scene.ground_albedo, preset.scene.ground_height)),
            march_every_pixel: false,
            exposure: preset.output.exposure,
        }
    }
}

/// The stages of a cloud frame, in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CloudStage {
    /// Light volume and max-density grid (compute; only after the density or lights changed),
    /// or the cloud layers' ground-shadow map (after the layers, the time or the camera moved).
    Volume,
    /// The ray march into the cloud buffer.
    March,
    /// Temporal reprojection (only with a temporal subset).
    Resolve,
    /// Depth-aware upscale and composition over the surfaces, at the output size.
    Composite,
}

impl CloudStage {
    /// Every stage, in order.
    pub const ALL: [CloudStage; 4] =
        [CloudStage::Volume, CloudStage::March, CloudStage::Resolve, CloudStage::Composite];
}

/// GPU timestamps for [`CloudPass::record_timed`]: query indices in `query_set`.
#[derive(Clone, Copy)]
pub struct CloudTimestamps<'a> {
    /// The query set.
    pub query_set: &'a wgpu::QuerySet,
    /// Begin and end of the ray march.
    pub march: (u32, u32),
    /// Begin and end of the temporal resolve and depth-aware upscale/composite.
    pub upscale: (u32, u32),
}

/// The most draws of one composite: the solids' and up to seven bands of the background.
const MAX_COMPOSITE_DRAWS: usize = 8;

/// One draw of the composite: its pipeline, and the output rows `[y0, y1)` it covers (a
/// scissor; `None`: every row).
#[derive(Clone, Copy, Debug, PartialEq)]
struct CompositeDraw {
    key: PipelineKey,
    rows: Option<(u32, u32)>,
}

/// What `record` does this frame (decided by `prepare`).
#[derive(Clone, Copy, Default)]
struct Plan {
    march: PipelineKey,
    /// The composite's draws: one for every pixel, or the background's (over the layers, in
    /// bands of rows split by the planet's horizon) and the solids'.
    composite: [Option<CompositeDraw>; MAX_COMPOSITE_DRAWS],
    run_volume: bool,
    /// The diffusion solve runs this frame.
    run_diffusion: bool,
    run_layer_shadow: bool,
    cloud_size: (u32, u32),
    march_size: (u32, u32),
    /// The march target's layout.
    march_strips: MarchStrips,
    /// The temporal history runs (a temporal subset).
    temporal: bool,
    /// History written this frame (with `temporal`).
    history: usize,
    /// The output history `fs_accumulate` writes this frame (a still view below the output
    /// size), if it runs.
    accumulate: Option<usize>,
}

pub(crate) struct Targets {
    march_color: (wgpu::Texture, wgpu::TextureView),
    march_aux: (wgpu::Texture, wgpu::TextureView),
    history_color: [(wgpu::Texture, wgpu::TextureView); 2],
    history_aux: [(wgpu::Texture, wgpu::TextureView); 2],
    output: Output,
}

struct Output {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
}

/// Format of the cloud buffers' auxiliary target (log2 of the surface and cloud distances):
/// renderable on every backend, GL included.
const AUX_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
/// Format of the cloud layers' ground-shadow map (optical depth in r).
const LAYER_SHADOW_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// Ray-marches the clouds into an HDR target.
///
/// Order of calls: [`new`](Self::new), [`bind`](Self::bind) the density and the surface,
/// then per frame [`prepare`](Self::prepare) and [`record`](Self::record). After a
/// [`resize`](Self::resize) or when an input texture is recreated, `bind` again; after the
/// density volume's contents change, [`invalidate_volume`](Self::invalidate_volume).
pub struct CloudPass {
    /// For compiling the specialized pipelines on first use (a handle; the host owns the device).
    device: wgpu::Device,
    module: wgpu::ShaderModule,
    march_pipeline_layout: wgpu::PipelineLayout,
    composite_pipeline_layout: wgpu::PipelineLayout,
    /// March and composite pipelines by the switches they are compiled for.
    march_pipelines: std::collections::HashMap<PipelineKey, wgpu::RenderPipeline>,
    composite_pipelines: std::collections::HashMap<PipelineKey, wgpu::RenderPipeline>,
    /// [`CloudDescriptor::display_format`]: the composite pipelines also write it.
    display_format: Option<wgpu::TextureFormat>,
    resolve: wgpu::RenderPipeline,
    /// `fs_accumulate` (compiled on first use), its group-1 layout, and its output-resolution
    /// history (made on first use, dropped on resize).
    accumulate: Option<[wgpu::RenderPipeline; 2]>,
    accumulate_layout: wgpu::BindGroupLayout,
    accumulate_pipeline_layout: wgpu::PipelineLayout,
    super_resolution: Option<SuperResolution>,
    light_volume_pipeline: wgpu::ComputePipeline,
    grid_pipeline: wgpu::ComputePipeline,
    /// The diffusion model's solve: its bind group layout, pipelines (compiled on first use)
    /// and solver for the bound density (see `diffusion.rs`).
    diffusion_layout: wgpu::BindGroupLayout,
    diffusion_pipelines: Option<diffusion::Pipelines>,
    diffusion: Option<diffusion::Solver>,
    /// The bound density and its size, for making the solver on the first frame that uses
    /// the diffusion model (about 3 MB for a 128^3 density: no pass that keeps the octaves
    /// holds it).
    diffusion_source: Option<(wgpu::TextureView, [u32; 3])>,
    /// The march's group 2 (the fluence, or a placeholder) and its layout.
    march_extra_layout: wgpu::BindGroupLayout,
    march_extra_group: Option<wgpu::BindGroup>,
    group_layout: wgpu::BindGroupLayout,
    resolve_group_layout: wgpu::BindGroupLayout,
    resolve_base_layout: wgpu::BindGroupLayout,
    resolve_base_group: Option<wgpu::BindGroup>,
    composite_group_layout: wgpu::BindGroupLayout,
    volume_group_layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    volume_uniforms: wgpu::Buffer,
    /// The cloud layers: their uniforms, the ground-shadow map and its compute pipeline, the
    /// noise textures' views (placeholders until [`bind`](Self::bind) gets them), the last
    /// uploaded uniforms.
    layer_uniforms: wgpu::Buffer,
    /// The layers' uniforms of the ground-shadow bake: seen from the map's center (on its texel
    /// grid) instead of the camera, so that the map is baked again only when the center moves
    /// a texel, the time changes, or the layers or the sun do.
    layer_shadow_uniforms: wgpu::Buffer,
    last_layer_shadow: Option<LayerUniforms>,
    /// The time the ground-shadow map was baked for.
    shadow_time: Option<f64>,
    layer_shadow: (wgpu::Texture, wgpu::TextureView),
    layer_shadow_pipeline: wgpu::ComputePipeline,
    layer_shadow_layout: wgpu::BindGroupLayout,
    layer_shadow_group: Option<wgpu::BindGroup>,
    noise_bound: bool,
    placeholder_3d: wgpu::TextureView,
    last_layer: Option<LayerUniforms>,
    sampler: wgpu::Sampler,
    dummy_normal: wgpu::TextureView,
    /// The normal and emission layers of host mode (unread: zero).
    dummy_surface: wgpu::TextureView,
    /// The G-buffer's depth (bound in its mode): the read-only depth attachment of the split
    /// composite (`CompositePart`).
    surface_depth: Option<wgpu::TextureView>,
    no_shadow: wgpu::TextureView,
    shadow_sampler: wgpu::Sampler,
    blue_noise: (wgpu::Texture, wgpu::TextureView),
    blue_noise_uploaded: bool,
    /// The atmosphere's sky-view table (see [`crate::Sky`]), and the sky it holds.
    sky_table: (wgpu::Texture, wgpu::TextureView),
    sky: Option<SkyCache>,
    bind_group: Option<wgpu::BindGroup>,
    resolve_groups: Vec<wgpu::BindGroup>,
    composite_groups: Vec<wgpu::BindGroup>,
    volumes: Option<Volumes>,
    /// The light volume and grid need recomputing.
    volume_dirty: bool,
    last_volume: Option<VolumeUniforms>,
    /// The volume uniforms at `QualityParams::light_volume_texels`, and whether a still view
    /// has rebuilt the light volume at [`LIGHT_VOLUME_MAX_TEXELS`] since they last changed
    /// (see `QualityParams::converged_frames`).
    last_volume_base: Option<VolumeUniforms>,
    still_light_volume: bool,
    /// The last parameters that passed validation (camera neutralized).
    validated: Option<CloudParams>,
    /// wgpu's GL backend binds one slice of a 3D storage texture: no light volume or grid there.
    volumes_supported: bool,
    /// The adapter is Mesa's llvmpipe, whose loops stop at 65535 iterations per invocation.
    llvmpipe: bool,
    /// The warnings already logged (each once per pass).
    warned: std::collections::HashSet<&'static str>,
    surface_mode: u32,
    background_depth: f32,
    targets: Targets,
    temporal: Temporal,
    plan: Plan,
    width: u32,
    height: u32,
}

impl crate::gpu::TwoStepResize for CloudPass {
    type Targets = Targets;
    const CONTEXT: &'static str = "resizing the cloud targets";
    fn create(device: &wgpu::Device, width: u32, height: u32) -> Targets {
        create_targets(device, width, height)
    }
    fn fields(&mut self) -> (&mut Targets, &mut u32, &mut u32) {
        (&mut self.targets, &mut self.width, &mut self.height)
    }
    fn after_install(&mut self) {
        self.bind_group = None;
        self.resolve_groups.clear();
        self.composite_groups.clear();
        self.super_resolution = None;
        self.temporal = Temporal::default();
    }
}

fn create_targets(device: &wgpu::Device, width: u32, height: u32) -> Targets {
    let color = |label| render_target(device, label, width, height, HDR_FORMAT);
    let aux = |label| render_target(device, label, width, height, AUX_FORMAT);
    let (texture, view) = render_target(device, "cloudscape cloud hdr output", width, height, HDR_FORMAT);
    Targets {
        march_color: color("cloudscape cloud march color"),
        march_aux: aux("cloudscape cloud march aux"),
        history_color: [color("cloudscape cloud history color 0"), color("cloudscape cloud history color 1")],
        history_aux: [aux("cloudscape cloud history aux 0"), aux("cloudscape cloud history aux 1")],
        output: Output { texture, view },
    }
}

impl CloudPass {
    /// Creates the pipelines and the targets for an output of `desc.width` x `desc.height`.
    pub fn new(device: &wgpu::Device, desc: &CloudDescriptor) -> Result<Self> {
        check_target_size(device, desc.width, desc.height)?;
        let volumes_supported = device.adapter_info().backend != wgpu::Backend::Gl;
        catch(device, "creating the cloud pass", || {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("cloudscape cloud shader"),
                source: wgpu::ShaderSource::Wgsl(
                    crate::gpu::split_params_source(device, crate::shaders::cloud_module()).into(),
                ),
            });
            let volume_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("cloudscape cloud volume shader"),
                source: wgpu::ShaderSource::Wgsl(
                    crate::gpu::split_params_source(device, crate::shaders::cloud_volume_module()).into(),
                ),
            });
            use wgpu::TextureViewDimension::{D2, D3};
            let filterable = wgpu::TextureSampleType::Float { filterable: true };
            let unfilterable = wgpu::TextureSampleType::Float { filterable: false };
            let group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape cloud bind group layout"),
                entries: &[
                    bgl_uniform_values(0, std::mem::size_of::<CloudUniforms>()),
                    bgl_uniform_cf(device, 19, std::mem::size_of::<CloudUniforms>()),
                    bgl_texture(1, filterable, D3),
                    bgl_sampler(2, wgpu::SamplerBindingType::Filtering),
                    bgl_texture(3, unfilterable, D2),
                    bgl_texture(4, unfilterable, wgpu::TextureViewDimension::D2Array),
                    bgl_texture(5, unfilterable, D2),
                    bgl_texture(6, wgpu::TextureSampleType::Depth, D2),
                    bgl_sampler(7, wgpu::SamplerBindingType::Comparison),
                    bgl_texture(8, filterable, D3),
                    bgl_texture(9, unfilterable, D3),
                    bgl_texture(10, unfilterable, D2),
                    bgl_texture(11, filterable, D2),
                    bgl_uniform_values(12, std::mem::size_of::<LayerUniforms>()),
                    bgl_uniform_cf(device, 20, std::mem::size_of::<LayerUniforms>()),
                    bgl_texture(13, filterable, D3),
                    bgl_texture(14, filterable, D3),
                    bgl_texture(15, filterable, D2),
                    bgl_texture(16, filterable, D2),
                    bgl_sampler(17, wgpu::SamplerBindingType::Filtering),
                    bgl_texture(18, filterable, D2),
                ],
            });
            // The march's group 2: the diffusion model's fluence (group 0 is at WebGPU's 16
            // sampled textures per stage with the composite's group 1).
            let march_extra_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape cloud march fluence bind group layout"),
                entries: &[bgl_texture(0, filterable, D3), bgl_texture(1, filterable, D3)],
            });
            let layer_shadow_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape layer shadow bind group layout"),
                entries: &[
                    bgl_uniform_values(12, std::mem::size_of::<LayerUniforms>()),
                    bgl_uniform_cf(device, 20, std::mem::size_of::<LayerUniforms>()),
                    bgl_texture(13, filterable, D3),
                    bgl_texture(14, filterable, D3),
                    bgl_texture(15, filterable, D2),
                    bgl_texture(16, filterable, D2),
                    bgl_sampler(17, wgpu::SamplerBindingType::Filtering),
                    storage_2d(18, LAYER_SHADOW_FORMAT),
                ],
            });
            // fs_resolve reads only the uniforms, the sampler and the depth of group 0: its own
            // group-0 layout keeps its pipeline under the 16 sampled textures per stage that
            // every device allows.
            let resolve_base_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape cloud resolve base bind group layout"),
                entries: &[
                    bgl_uniform_values(0, std::mem::size_of::<CloudUniforms>()),
                    bgl_uniform_cf(device, 19, std::mem::size_of::<CloudUniforms>()),
                    bgl_sampler(2, wgpu::SamplerBindingType::Filtering),
                    bgl_texture(5, unfilterable, D2),
                ],
            });
            let resolve_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape cloud resolve bind group layout"),
                entries: &[
                    bgl_texture(0, unfilterable, D2),
                    bgl_texture(1, unfilterable, D2),
                    bgl_texture(2, filterable, D2),
                    bgl_texture(3, unfilterable, D2),
                ],
            });
            let composite_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape cloud composite bind group layout"),
                entries: &[bgl_texture(0, filterable, D2), bgl_texture(1, filterable, D2)],
            });
            // fs_accumulate: the resolved cloud buffer (upsampled), the output history (mean,
            // weight) and the marched rays.
            let accumulate_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape super-resolution bind group layout"),
                entries: &[
                    bgl_texture(0, filterable, D2),
                    bgl_texture(1, filterable, D2),
                    bgl_texture(2, unfilterable, D2),
                    bgl_texture(3, unfilterable, D2),
                    bgl_texture(4, unfilterable, D2),
                ],
            });
            let volume_group_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape cloud volume bind group layout"),
                entries: &[
                    bgl_uniform_values(0, std::mem::size_of::<VolumeUniforms>()),
                    bgl_uniform_cf(device, 5, std::mem::size_of::<VolumeUniforms>()),
                    bgl_texture(1, filterable, D3),
                    bgl_sampler(2, wgpu::SamplerBindingType::Filtering),
                    bgl_storage_buffer(3),
                    storage_3d(4, GRID_FORMAT),
                ],
            });
            let pipeline_layout = |label: &str, groups: &[Option<&wgpu::BindGroupLayout>]| {
                device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some(label),
                    bind_group_layouts: groups,
                    immediate_size: 0,
                })
            };
            let march_pipeline_layout = pipeline_layout(
                "cloudscape cloud march pipeline layout",
                &[Some(&group_layout), None, Some(&march_extra_layout)],
            );
            let resolve_pipeline_layout = pipeline_layout(
                "cloudscape cloud resolve pipeline layout",
                &[Some(&resolve_base_layout), Some(&resolve_group_layout)],
            );
            let composite_pipeline_layout = pipeline_layout(
                "cloudscape cloud composite pipeline layout",
                &[Some(&group_layout), Some(&composite_group_layout)],
            );
            let accumulate_pipeline_layout = pipeline_layout(
                "cloudscape super-resolution pipeline layout",
                &[Some(&resolve_base_layout), Some(&accumulate_layout)],
            );
            let resolve = fullscreen_pipeline_with(
                device,
                "cloudscape cloud resolve pipeline",
                &module,
                &resolve_pipeline_layout,
                "fs_resolve",
                &[HDR_FORMAT, AUX_FORMAT],
                &PipelineKey::default().constants(),
            );
            let compute = |label: &str, entry: &str| {
                let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some(label),
                    bind_group_layouts: &[Some(&volume_group_layout)],
                    immediate_size: 0,
                });
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some(label),
                    layout: Some(&pipeline_layout),
                    module: &volume_module,
                    entry_point: Some(entry),
                    compilation_options: Default::default(),
                    cache: None,
                })
            };
            let layer_shadow_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("cloudscape layer shadow shader"),
                source: wgpu::ShaderSource::Wgsl(
                    crate::gpu::split_params_source(device, crate::shaders::layer_shadow_module()).into(),
                ),
            });
            let layer_shadow_pipeline = {
                let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some("cloudscape layer shadow pipeline layout"),
                    bind_group_layouts: &[Some(&layer_shadow_layout)],
                    immediate_size: 0,
                });
                device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                    label: Some("cloudscape layer shadow pipeline"),
                    layout: Some(&pipeline_layout),
                    module: &layer_shadow_module,
                    entry_point: Some("cs_layer_shadow"),
                    compilation_options: Default::default(),
                    cache: None,
                })
            };
            let layer_shadow = crate::gpu::texture_with_view(
                device,
                "cloudscape layer shadow map",
                // The near and far levels side by side.
                wgpu::Extent3d { width: 2 * SHADOW_MAP_SIZE, height: SHADOW_MAP_SIZE, depth_or_array_layers: 1 },
                wgpu::TextureDimension::D2,
                LAYER_SHADOW_FORMAT,
                wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING,
            );
            let placeholder_3d =
                create_3d(device, "cloudscape layer placeholder", [1, 1, 1], wgpu::TextureFormat::Rgba8Unorm).1;
            let light_volume_pipeline = compute("cloudscape light volume pipeline", "cs_light_volume");
            let grid_pipeline = compute("cloudscape max grid pipeline", "cs_max_grid");
            let uniforms = uniform_buffer(device, "cloudscape cloud uniforms", std::mem::size_of::<CloudUniforms>());
            let volume_uniforms =
                uniform_buffer(device, "cloudscape cloud volume uniforms", std::mem::size_of::<VolumeUniforms>());
            let sampler = linear_sampler(device, "cloudscape density sampler");
            let dummy_normal = placeholder_view(device, "cloudscape dummy normal");
            let dummy_surface = crate::gpu::placeholder_array_view(device, "cloudscape dummy surface", 2);
            let no_shadow = device
                .create_texture(&wgpu::TextureDescriptor {
                    label: Some("cloudscape no shadow map"),
                    size: wgpu::Extent3d { width: 1, height: 1, depth_or_array_layers: 1 },
                    mip_level_count: 1,
                    sample_count: 1,
                    dimension: wgpu::TextureDimension::D2,
                    format: crate::gbuffer::DEPTH_FORMAT,
                    usage: wgpu::TextureUsages::TEXTURE_BINDING,
                    view_formats: &[],
                })
                .create_view(&Default::default());
            let shadow_sampler = device.create_sampler(&wgpu::SamplerDescriptor {
                label: Some("cloudscape shadow sampler"),
                mag_filter: wgpu::FilterMode::Linear,
                min_filter: wgpu::FilterMode::Linear,
                compare: Some(wgpu::CompareFunction::LessEqual),
                ..Default::default()
            });
            Self {
                device: device.clone(),
                module,
                march_pipeline_layout,
                composite_pipeline_layout,
                march_pipelines: Default::default(),
                composite_pipelines: Default::default(),
                resolve,
                accumulate: None,
                accumulate_layout,
                accumulate_pipeline_layout,
                super_resolution: None,
                light_volume_pipeline,
                grid_pipeline,
                diffusion_layout: diffusion::bind_group_layout(device),
                march_extra_layout,
                march_extra_group: None,
                diffusion_pipelines: None,
                diffusion: None,
                diffusion_source: None,
                group_layout,
                resolve_group_layout,
                resolve_base_layout,
                resolve_base_group: None,
                composite_group_layout,
                volume_group_layout,
                uniforms,
                volume_uniforms,
                layer_uniforms: uniform_buffer(
                    device,
                    "cloudscape layer uniforms",
                    std::mem::size_of::<LayerUniforms>(),
                ),
                layer_shadow_uniforms: uniform_buffer(
                    device,
                    "cloudscape layer shadow uniforms",
                    std::mem::size_of::<LayerUniforms>(),
                ),
                last_layer_shadow: None,
                shadow_time: None,
                layer_shadow,
                layer_shadow_pipeline,
                layer_shadow_layout,
                layer_shadow_group: None,
                noise_bound: false,
                placeholder_3d,
                last_layer: None,
                sampler,
                dummy_normal,
                dummy_surface,
                surface_depth: None,
                no_shadow,
                shadow_sampler,
                blue_noise: create_blue_noise(device),
                blue_noise_uploaded: false,
                sky_table: create_sky_table(device),
                sky: None,
                bind_group: None,
                resolve_groups: Vec::new(),
                composite_groups: Vec::new(),
                volumes: None,
                volume_dirty: true,
                last_volume: None,
                last_volume_base: None,
                still_light_volume: false,
                validated: None,
                volumes_supported,
                llvmpipe: device.adapter_info().name.contains("llvmpipe"),
                warned: Default::default(),
                surface_mode: 0,
                background_depth: 1.0,
                targets: create_targets(device, desc.width, desc.height),
                temporal: Temporal::default(),
                plan: Plan::default(),
                width: desc.width,
                height: desc.height,
                display_format: desc.display_format,
            }
        })
    }

    /// Recreates the HDR output at a new size; [`bind`](Self::bind) surfaces of that size next.
    pub fn resize(&mut self, device: &wgpu::Device, width: u32, height: u32) -> Result<()> {
        if (width, height) != (self.width, self.height) {
            let targets = self.allocate(device, width, height)?;
            self.install(targets);
        }
        Ok(())
    }

    /// Binds the density volume, the surface the clouds composite over (of the pass's size),
    /// optionally the sun's shadow map of the solids (then set [`CloudParams::shadow`]), and
    /// the cloud layers' noise textures ([`DensityPass::noise`](crate::DensityPass::noise);
    /// needed when [`CloudParams::layer`] is enabled).
    pub fn bind(
        &mut self,
        device: &wgpu::Device,
        density: &wgpu::TextureView,
        surface: CloudSurface<'_>,
        shadow: Option<&crate::ShadowPass>,
        noise: Option<&NoiseTextures>,
    ) -> Result<()> {
        let shadow_view = shadow.map_or(&self.no_shadow, |s| s.view());
        let (color, normal, depth, mode, background) = match surface {
            CloudSurface::GBuffer(g) => {
                if g.size() != (self.width, self.height) {
                    return Err(Error::IncompatibleTexture {
                        name: "G-buffer",
                        reason: format!("{:?} but the cloud pass is {}x{}", g.size(), self.width, self.height),
                    });
                }
                (g.albedo_view().clone(), g.surface_view().clone(), g.depth_view().clone(), 0, 1.0)
            }
            CloudSurface::Host { color, depth, background_depth } => {
                self.check_host("host color", color, false)?;
                self.check_host("host depth", depth, true)?;
                if !background_depth.is_finite() {
                    return Err(Error::InvalidParameter {
                        field: "background_depth".into(),
                        value: format!("{background_depth}"),
                        expected: "a finite depth value (1.0 or 0.0)".into(),
                    });
                }
                let depth_view = depth.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("cloudscape host depth view"),
                    aspect: wgpu::TextureAspect::DepthOnly,
                    ..Default::default()
                });
                (color.create_view(&Default::default()), self.dummy_surface.clone(), depth_view, 1, background_depth)
            }
        };
        let d = density.texture().size();
        let volume_size = [d.width, d.height, d.depth_or_array_layers];
        let placeholder_2d = &self.dummy_normal;
        let noise_views =
            noise.map_or([&self.placeholder_3d, &self.placeholder_3d, placeholder_2d, placeholder_2d], |n| n.views());
        let noise_sampler = noise.map_or(&self.sampler, |n| n.sampler());
        // Bindings 12 to 17 (the layers' uniforms, noise textures and sampler), shared by the
        // main group and the ground-shadow bake's (which binds its own uniforms at 12).
        let entries = [
            wgpu::BindGroupEntry { binding: 12, resource: self.layer_uniforms.as_entire_binding() },
            texture_entry(13, noise_views[0]),
            texture_entry(14, noise_views[1]),
            texture_entry(15, noise_views[2]),
            texture_entry(16, noise_views[3]),
            wgpu::BindGroupEntry { binding: 17, resource: wgpu::BindingResource::Sampler(noise_sampler) },
        ];
        catch(device, "binding the cloud pass inputs", || {
            // One light's slot; the texture stacks LIGHT_SLOTS of them along z.
            let light_size = light_volume_size(
                volume_size,
                LIGHT_VOLUME_MAX_TEXELS,
                device.limits().max_texture_dimension_3d / LIGHT_SLOTS,
            );
            let grid_size = volume_size.map(|s| s.div_ceil(GRID_CELL).max(1));
            // Kept across binds of same-sized volumes (e.g. the animation's swaps).
            let reuse = self.volumes.take().filter(|v| {
                let size = |t: &wgpu::Texture| [t.width(), t.height(), t.depth_or_array_layers()];
                let [x, y, z] = light_size;
                size(&v.light.0) == [x, y, LIGHT_SLOTS * z] && size(&v.grid.0) == grid_size
            });
            let (light, light_staging, grid) = match reuse {
                Some(v) => (v.light, v.light_staging, v.grid),
                None => {
                    let (light, staging) = create_light_volume(device, light_size);
                    (light, staging, create_3d(device, "cloudscape max density grid", grid_size, GRID_FORMAT))
                }
            };
            // The solver is made on first use (`prepare`); until then the march's fluence
            // bindings hold placeholders.
            self.diffusion = None;
            self.diffusion_source = self.volumes_supported.then(|| (density.clone(), volume_size));
            let volume_group = self.volumes_supported.then(|| {
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("cloudscape cloud volume bind group"),
                    layout: &self.volume_group_layout,
                    entries: &[
                        wgpu::BindGroupEntry { binding: 0, resource: self.volume_uniforms.as_entire_binding() },
                        wgpu::BindGroupEntry { binding: 5, resource: self.volume_uniforms.as_entire_binding() },
                        texture_entry(1, density),
                        wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&self.sampler) },
                        wgpu::BindGroupEntry { binding: 3, resource: light_staging.as_entire_binding() },
                        texture_entry(4, &grid.1),
                    ],
                })
            });
            self.bind_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape cloud bind group"),
                layout: &self.group_layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: self.uniforms.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 19, resource: self.uniforms.as_entire_binding() },
                    texture_entry(1, density),
                    wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&self.sampler) },
                    texture_entry(3, &color),
                    texture_entry(4, &normal),
                    texture_entry(5, &depth),
                    texture_entry(6, shadow_view),
                    wgpu::BindGroupEntry { binding: 7, resource: wgpu::BindingResource::Sampler(&self.shadow_sampler) },
                    texture_entry(8, &light.1),
                    texture_entry(9, &grid.1),
                    texture_entry(10, &self.blue_noise.1),
                    texture_entry(11, &self.sky_table.1),
                    entries[0].clone(),
                    entries[1].clone(),
                    entries[2].clone(),
                    entries[3].clone(),
                    entries[4].clone(),
                    entries[5].clone(),
                    wgpu::BindGroupEntry { binding: 20, resource: self.layer_uniforms.as_entire_binding() },
                    texture_entry(18, &self.layer_shadow.1),
                ],
            }));
            self.march_extra_group =
                Some(march_extra_group(device, &self.march_extra_layout, None, &self.placeholder_3d));
            self.resolve_base_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape cloud resolve base bind group"),
                layout: &self.resolve_base_layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: self.uniforms.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 19, resource: self.uniforms.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&self.sampler) },
                    texture_entry(5, &depth),
                ],
            }));
            self.layer_shadow_group = noise.map(|_| {
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("cloudscape layer shadow bind group"),
                    layout: &self.layer_shadow_layout,
                    entries: &[
                        wgpu::BindGroupEntry { binding: 12, resource: self.layer_shadow_uniforms.as_entire_binding() },
                        wgpu::BindGroupEntry { binding: 20, resource: self.layer_shadow_uniforms.as_entire_binding() },
                        entries[1].clone(),
                        entries[2].clone(),
                        entries[3].clone(),
                        entries[4].clone(),
                        entries[5].clone(),
                        texture_entry(18, &self.layer_shadow.1),
                    ],
                })
            });
            self.noise_bound = noise.is_some();
            self.last_layer = None;
            self.last_layer_shadow = None;
            self.volumes =
                Some(Volumes { light, light_staging, grid, bind_group: volume_group, density_size: volume_size });
            let t = &self.targets;
            self.resolve_groups = (0..2)
                .map(|i| {
                    device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("cloudscape cloud resolve bind group"),
                        layout: &self.resolve_group_layout,
                        entries: &[
                            texture_entry(0, &t.march_color.1),
                            texture_entry(1, &t.march_aux.1),
                            texture_entry(2, &t.history_color[i].1),
                            texture_entry(3, &t.history_aux[i].1),
                        ],
                    })
                })
                .collect();
            let sources = [
                (&t.march_color.1, &t.march_aux.1),
                (&t.history_color[0].1, &t.history_aux[0].1),
                (&t.history_color[1].1, &t.history_aux[1].1),
            ];
            self.composite_groups = sources
                .iter()
                .map(|(c, a)| {
                    device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("cloudscape cloud composite bind group"),
                        layout: &self.composite_group_layout,
                        entries: &[texture_entry(0, c), texture_entry(1, a)],
                    })
                })
                .collect();
        })?;
        self.surface_mode = mode;
        self.surface_depth = (mode == 0).then(|| depth.clone());
        self.background_depth = background;
        // New inputs (e.g. the animation swapping in its next volume): rebuild the light volume
        // and clamp the history until it is fresh, but keep it (a size change resets it).
        self.invalidate_volume();
        Ok(())
    }

    fn check_host(&self, name: &'static str, texture: &wgpu::Texture, want_depth: bool) -> Result<()> {
        let fail = |reason: String| Err(Error::IncompatibleTexture { name, reason });
        let size = texture.size();
        if (size.width, size.height) != (self.width, self.height) || size.depth_or_array_layers != 1 {
            return fail(format!(
                "{}x{}x{} but the cloud pass is {}x{}",
                size.width, size.height, size.depth_or_array_layers, self.width, self.height
            ));
        }
        if texture.dimension() != wgpu::TextureDimension::D2 || texture.sample_count() != 1 {
            return fail("must be a single-sampled 2D texture (resolve MSAA first)".into());
        }
        if !texture.usage().contains(wgpu::TextureUsages::TEXTURE_BINDING) {
            return fail("needs TextureUsages::TEXTURE_BINDING".into());
        }
        let format = texture.format();
        if want_depth != format.has_depth_aspect() {
            return fail(format!("format {format:?} is not a {} format", if want_depth { "depth" } else { "color" }));
        }
        if !want_depth && !matches!(format.sample_type(None, None), Some(wgpu::TextureSampleType::Float { .. })) {
            return fail(format!("format {format:?} is not a float color format"));
        }
        Ok(())
    }

    /// Tells the pass that the density volume's contents changed (it was regenerated): the
    /// light volume and the empty-space grid are rebuilt on the next frame, and the temporal
    /// history is clamped until it is fresh again.
    pub fn invalidate_volume(&mut self) {
        self.volume_dirty = true;
        if let Some(solver) = &mut self.diffusion {
            solver.invalidate();
        }
        self.still_light_volume = false;
        self.temporal.frames_unchanged = 0;
    }

    /// Drops the temporal history and the cached ground-shadow map: the next frame starts over
    /// (after a camera cut; each frame of an image sequence).
    pub fn reset_history(&mut self) {
        self.temporal = Temporal::default();
        // And the layers' ground-shadow map: baked again at the next frame's time, so that a
        // frame after a reset is the same whatever came before it (image sequences).
        self.shadow_time = None;
        self.last_layer_shadow = None;
    }

    /// Validates the parameters and uploads them for the next [`record`](Self::record).
    ///
    /// The parameters are validated when they differ from the last validated ones (apart
    /// from the camera, whose matrices are checked every frame).
    pub fn prepare(&mut self, queue: &wgpu::Queue, params: &CloudParams) -> Result<()> {
        let scene = Scene::new(params, self.surface_mode, self.background_depth);
        if self.validated.as_ref() != Some(&scene.params) {
            uniforms::validate(params)?;
            self.validated = Some(scene.params.clone());
            self.warn_degradations(params);
        }
        uniforms::check_per_frame(params)?;
        if !self.blue_noise_uploaded {
            let size = crate::blue_noise::SIZE as u32;
            queue.write_texture(
                self.blue_noise.0.as_image_copy(),
                bytemuck::cast_slice(crate::blue_noise::tile()),
                wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(size * 4), rows_per_image: Some(size) },
                wgpu::Extent3d { width: size, height: size, depth_or_array_layers: 1 },
            );
            self.blue_noise_uploaded = true;
        }
        let volumes_supported = self.volumes_supported;
        let sky = self.update_sky(queue, params).is_some();
        let features = Features::new(params, volumes_supported, sky);
        let q = &params.quality;
        // Cloud buffer size (dynamic resolution inside the full-size targets).
        let cw = ((self.width as f32 * q.resolution_scale).ceil() as u32).clamp(1, self.width);
        let ch = ((self.height as f32 * q.resolution_scale).ceil() as u32).clamp(1, self.height);
        let mut subset = q.temporal_subset;
        while subset > 1 && (subset > cw || subset > ch) {
            subset /= 2;
        }
        // The history runs under a subset, and for a still view marched every pixel that
        // averages several samples; the march takes 1/subset^2 of the pixels, or all.
        let temporal_on = subset > 1 || (params.march_every_pixel && q.accumulates_when_still());
        if params.march_every_pixel {
            subset = 1;
        }

        // The light volume and grid: rebuilt when the density or what they depend on changed.
        // The part of the light volume in use (allocated for LIGHT_VOLUME_MAX_TEXELS).
        let pack = |texels: u32| {
            let (light_volume, allocated) = self.volumes.as_ref().map_or(([1; 3], [1; 3]), |v| {
                let t = &v.light.0;
                let allocated = [t.width(), t.height(), t.depth_or_array_layers() / LIGHT_SLOTS];
                let used = light_volume_size(v.density_size, texels, u32::MAX);
                ([0, 1, 2].map(|k| used[k].min(allocated[k])), allocated)
            });
            (uniforms::pack_volume(params, light_volume, allocated), light_volume)
        };
        // A still view under temporal reuse rebuilds a coarser light volume once at full size
        // (LIGHT_VOLUME_MAX_TEXELS), and keeps it until the density or the lights change.
        let (base, _) = pack(q.light_volume_texels);
        if self.last_volume_base != Some(base) {
            self.last_volume_base = Some(base);
            self.still_light_volume = false;
        }
        let n2 = (subset * subset) as u64;
        if q.rebuilds_light_volume_when_still()
            && temporal_on
            && features.light_volume
            && !features.layer
            && self.temporal.frames_unchanged >= n2
        {
            self.still_light_volume = true;
        }
        let texels = if self.still_light_volume { LIGHT_VOLUME_MAX_TEXELS } else { q.light_volume_texels };
        let (volume, light_volume) = pack(texels);
        if self.last_volume != Some(volume) {
            self.volume_dirty = true;
            self.last_volume = Some(volume);
        }
        let run_volume = (features.light_volume || features.skipping) && !features.layer && self.volume_dirty;
        if run_volume {
            queue.write_buffer(&self.volume_uniforms, 0, bytemuck::bytes_of(&volume));
            self.volume_dirty = false;
        }
        // The diffusion solve: its solver made on first use, then run when the density, the
        // medium or the lights changed.
        if features.diffusion && self.diffusion.is_none() {
            if let Some((density, size)) = &self.diffusion_source {
                let device = &self.device;
                self.diffusion = Some(catch(device, "allocating the diffusion solve", || {
                    diffusion::Solver::new(device, &self.diffusion_layout, density, &self.sampler, *size)
                })?);
                let group =
                    march_extra_group(device, &self.march_extra_layout, self.diffusion.as_ref(), &self.placeholder_3d);
                self.march_extra_group = Some(group);
            }
        }
        let run_diffusion = match &mut self.diffusion {
            Some(solver) if features.diffusion => {
                if self.diffusion_pipelines.is_none() {
                    let layout = &self.diffusion_layout;
                    self.diffusion_pipelines = Some(catch(&self.device, "compiling the diffusion solve", || {
                        diffusion::Pipelines::new(&self.device, layout)
                    })?);
                }
                solver.prepare(queue, &uniforms::diffusion_medium(params))
            }
            _ => false,
        };

        // The cloud layers: their uniforms, and the ground-shadow map when they changed.
        let mut run_layer_shadow = false;
        if features.layer {
            if !self.noise_bound {
                return Err(Error::CallOrder {
                    call: "CloudPass::prepare with layer.enabled",
                    needs: "CloudPass::bind with the noise textures (DensityPass::noise)",
                });
            }
            let camera = params.view.inverse().w_axis;
            let frame = LayerFrame {
                layer: &params.layer,
                animation: &params.animation,
                time: params.time,
                camera: [camera.x as f64, camera.y as f64, camera.z as f64],
                planet_radius: params.sky.atmosphere.planet_radius,
                primary_steps: q.primary_steps,
                light_steps: q.light_steps,
                light_distance: q.light_march_distance,
                sun: crate::preset::sun(&params.lights).map(|s| (s.index, s.direction)),
                ground: params.planet_ground,
            };
            // The shadows move with the first layer's wind: the map baked at `shadow_time` is
            // looked up shifted, and baked again once the shift passes half a texel.
            let wind = params.layer.motion_wind(params.animation.wind);
            let speed = (wind[0] as f64).hypot(wind[2] as f64);
            let bake_time = match self.shadow_time {
                Some(t0) if speed * (params.time - t0).abs() <= 0.5 * layer::shadow_texel() => t0,
                _ => params.time,
            };
            self.shadow_time = Some(bake_time);
            let shift = (params.time - bake_time) as f32;
            let mut lu = layer::pack_layers(&frame);
            lu.shadow_shift = [wind[0] * shift, wind[2] * shift, 0.0, 0.0];
            if self.last_layer != Some(lu) {
                queue.write_buffer(&self.layer_uniforms, 0, bytemuck::bytes_of(&lu));
                self.last_layer = Some(lu);
            }
            let shadow = layer::pack_layers(&LayerFrame {
                camera: layer::shadow_origin(frame.camera),
                time: bake_time,
                ..frame
            });
            if self.last_layer_shadow != Some(shadow) {
                queue.write_buffer(&self.layer_shadow_uniforms, 0, bytemuck::bytes_of(&shadow));
                self.last_layer_shadow = Some(shadow);
                run_layer_shadow = true;
            }
        }

        let view_proj = params.proj * params.view;
        let key = (cw, ch, subset, params.debug_view.code());
        let temporal =
            self.temporal.advance(key, temporal_on, scene, view_proj, params.cloud_motion, run_volume || run_diffusion);
        // A still view below the output size converges at the output resolution, which the
        // composite then reads as is.
        let upsample = (cw, ch) != (self.width, self.height);
        let accumulate = match temporal.super_resolution.filter(|_| upsample && temporal_on) {
            Some(_) => Some(self.ensure_super_resolution()?),
            None => None,
        };

        // The pipelines specialized for this frame's features, compiled on first use.
        let march = PipelineKey::march(&features);
        let composite = PipelineKey::composite(
            &features,
            self.surface_mode == 1,
            matches!(params.debug_view, DebugView::DensitySlice(_)),
            upsample && accumulate.is_none(),
            self.display_format.is_some_and(|f| !f.is_srgb()),
        );
        // Over the G-buffer, the final image's composite in two depth-tested draws (not on
        // wgpu's GL backend, where a depth texture attached and sampled at once is a feedback
        // loop to the driver).
        let split = self.surface_depth.is_some() && params.debug_view == DebugView::Final && volumes_supported;
        // The march target (allocated at the output size) in strips under temporal reuse.
        let march_size = (cw.div_ceil(subset), ch.div_ceil(subset));
        let march_strips = MarchStrips::new(march_size.0, self.width, temporal_on);
        let frame = Frame {
            width: self.width,
            height: self.height,
            cloud_size: (cw, ch),
            surface_mode: self.surface_mode,
            background_depth: self.background_depth,
            sky: self.sky.as_ref().map(|s| &s.scaled).filter(|_| sky),
            features,
            temporal,
            light_volume,
            march_strips,
        };
        let u = uniforms::pack(params, &frame);
        // The bands are found with the unprojection the shader gets.
        let layer = features.layer.then_some(self.last_layer).flatten();
        let composite =
            self.composite_draws(composite, split, layer, Mat4::from_cols_array_2d(&u.inv_view_proj_camera));
        self.ensure_pipelines(march, &composite)?;
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        self.plan = Plan {
            march,
            composite,
            run_volume,
            run_diffusion,
            run_layer_shadow,
            cloud_size: (cw, ch),
            march_size,
            march_strips,
            temporal: temporal_on,
            history: temporal.history,
            accumulate,
        };
        Ok(())
    }

    /// `fs_accumulate`'s pipeline and output-resolution history, made on first use; steps to
    /// the next output history and returns it.
    fn ensure_super_resolution(&mut self) -> Result<usize> {
        if self.accumulate.is_none() {
            // With the upsampled prior for the composite, and without it for the frames that
            // only build the history (`record_history`; UPSAMPLE off makes the prior one load).
            let pipelines = [true, false].map(|upsample| {
                let key = PipelineKey { upsample, ..PipelineKey::default() };
                catch(&self.device, "compiling the super-resolution pipeline", || {
                    fullscreen_pipeline_with(
                        &self.device,
                        "cloudscape super-resolution pipeline",
                        &self.module,
                        &self.accumulate_pipeline_layout,
                        "fs_accumulate",
                        &SuperResolution::FORMATS,
                        &key.constants(),
                    )
                })
            });
            let [full, history] = pipelines;
            self.accumulate = Some([full?, history?]);
        }
        let sr = match &mut self.super_resolution {
            Some(sr) => sr,
            slot => slot.insert(SuperResolution::new(
                &self.device,
                &self.accumulate_layout,
                &self.composite_group_layout,
                &self.targets,
                (self.width, self.height),
            )),
        };
        Ok(sr.advance())
    }

    /// Logs, once each, what this device changes about the parameters without an error: the
    /// box's accelerations turned off on wgpu's GL backend, and step counts past llvmpipe's cap
    /// on loop iterations (65535 per invocation, counted over the nested light loops), where
    /// rays stop early and come out too dark.
    fn warn_degradations(&mut self, params: &CloudParams) {
        let q = &params.quality;
        let mut warn = |key: &'static str, message: String| {
            if self.warned.insert(key) {
                log::warn!("cloudscape: {message}");
            }
        };
        if !self.volumes_supported && !params.layer.enabled && (q.light_volume || q.empty_space_skipping) {
            warn(
                "gl volumes",
                "wgpu's GL backend cannot write 3D storage textures: the light volume and empty-space \
                 skipping are off (the image is the same, slower)"
                    .into(),
            );
        }
        let marched = if q.light_volume && !params.layer.enabled { 0 } else { params.lights.len() as u64 };
        let layers = if params.layer.enabled { params.layer.layers.len().max(1) as u64 } else { 1 };
        let iterations = layers * q.primary_steps as u64 * (1 + marched * q.light_steps as u64);
        if self.llvmpipe && iterations > 65_535 {
            warn(
                "loop cap",
                format!(
                    "{} view steps x {} light steps x {} marched lights = {iterations} loop iterations per \
                     ray exceed llvmpipe's cap of 65535: dense rays stop early and come out too dark",
                    q.primary_steps, q.light_steps, marched
                ),
            );
        }
    }

    /// The composite's draws: `composite` for every pixel, or split (over the G-buffer) into
    /// the solids' draw and the background's, which over the layers (their uniforms `layer`)
    /// is cut into bands of rows by the planet's horizon (horizon.rs).
    fn composite_draws(
        &self,
        composite: PipelineKey,
        split: bool,
        layer: Option<LayerUniforms>,
        inv_view_proj_camera: Mat4,
    ) -> [Option<CompositeDraw>; MAX_COMPOSITE_DRAWS] {
        let mut draws = [None; MAX_COMPOSITE_DRAWS];
        let draw = |part, rows| Some(CompositeDraw { key: PipelineKey { part, ..composite }, rows });
        if !split {
            draws[0] = draw(CompositePart::All, None);
            return draws;
        }
        draws[0] = draw(CompositePart::Solids, None);
        let bands = match layer.filter(|_| !horizon::split_disabled()) {
            Some(lu) => horizon::background_bands(
                inv_view_proj_camera,
                (self.width, self.height),
                (lu.ground_on != 0).then_some(horizon::Planet {
                    radius: lu.planet[0] as f64,
                    camera_altitude: lu.planet[1] as f64,
                    ground_altitude: lu.ground[3] as f64,
                }),
            ),
            None => Vec::new(),
        };
        if bands.is_empty() || bands.len() >= MAX_COMPOSITE_DRAWS {
            draws[1] = draw(CompositePart::Background, None);
        } else {
            for (slot, (part, y0, y1)) in draws[1..].iter_mut().zip(bands) {
                *slot = draw(part, Some((y0, y1)));
            }
        }
        draws
    }

    fn ensure_pipelines(&mut self, march: PipelineKey, composite: &[Option<CompositeDraw>]) -> Result<()> {
        let (device, module) = (&self.device, &self.module);
        let march_targets = [HDR_FORMAT, AUX_FORMAT];
        let (label, layout) = ("cloudscape cloud march pipeline", &self.march_pipeline_layout);
        cached_pipeline(&mut self.march_pipelines, device, module, layout, label, "fs_march", &march_targets, march)?;
        let (label, layout) = ("cloudscape cloud composite pipeline", &self.composite_pipeline_layout);
        // The HDR output, and the display output of a pass that has one.
        let (entry, targets, target_count) = match self.display_format {
            Some(display) => ("fs_composite_display", [HDR_FORMAT, display], 2),
            None => ("fs_composite", [HDR_FORMAT; 2], 1),
        };
        for draw in composite.iter().flatten() {
            let pipelines = &mut self.composite_pipelines;
            cached_pipeline(pipelines, device, module, layout, label, entry, &targets[..target_count], draw.key)?;
        }
        Ok(())
    }

    /// Records the clouds into the HDR output. Fails when nothing is bound, and for a pass
    /// with a [`display_format`](CloudDescriptor::display_format) (use
    /// [`record_display`](Self::record_display)).
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder) -> Result<()> {
        self.record_timed(encoder, None)
    }

    /// Like [`record`](Self::record), writing GPU timestamps around the march and around the
    /// resolve + upscale + composite passes.
    pub fn record_timed(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<CloudTimestamps<'_>>,
    ) -> Result<()> {
        self.record_stages_with(encoder, timestamps, &CloudStage::ALL, false, None)
    }

    /// Like [`record_timed`](Self::record_timed), for a pass created with a
    /// [`display_format`](CloudDescriptor::display_format): the composite also writes the
    /// display image into `display` (a view of that format, of the output's size).
    pub fn record_display(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        display: &wgpu::TextureView,
        timestamps: Option<CloudTimestamps<'_>>,
    ) -> Result<()> {
        if self.display_format.is_none() {
            return Err(Error::CallOrder {
                call: "CloudPass::record_display",
                needs: "a CloudPass created with CloudDescriptor::display_format",
            });
        }
        self.record_stages_with(encoder, timestamps, &CloudStage::ALL, false, Some(display))
    }

    /// Records one stage of the frame; call them in [`CloudStage::ALL`] order (e.g. to
    /// interleave the host's own work between the march and the composite). The composite
    /// stage of a pass with a [`display_format`](CloudDescriptor::display_format) goes
    /// through [`record_display`](Self::record_display) instead.
    pub fn record_stage(&self, encoder: &mut wgpu::CommandEncoder, stage: CloudStage) -> Result<()> {
        self.record_stages_with(encoder, None, &[stage], false, None)
    }

    /// Records what a frame adds to the clouds' history, the volume, march and resolve
    /// stages, for a frame whose image is not looked at: a still view's accumulation before
    /// its last frame (`Renderer::render_converged`). The super-resolution's clouds, which
    /// only the composite reads, are left for the next whole frame's [`record`](Self::record)
    /// to write.
    pub fn record_history(&self, encoder: &mut wgpu::CommandEncoder) -> Result<()> {
        let stages = [CloudStage::Volume, CloudStage::March, CloudStage::Resolve];
        self.record_stages_with(encoder, None, &stages, true, None)
    }

    fn record_stages_with(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<CloudTimestamps<'_>>,
        stages: &[CloudStage],
        history_only: bool,
        display: Option<&wgpu::TextureView>,
    ) -> Result<()> {
        if stages.contains(&CloudStage::Composite) && self.display_format.is_some() && display.is_none() {
            return Err(Error::CallOrder {
                call: "CloudPass::record",
                needs: "CloudPass::record_display for a pass created with CloudDescriptor::display_format",
            });
        }
        let not_bound =
            || Error::CallOrder { call: "CloudPass::record", needs: "CloudPass::bind (after new and resize)" };
        let not_prepared = || Error::CallOrder { call: "CloudPass::record", needs: "CloudPass::prepare" };
        let bind_group = self.bind_group.as_ref().ok_or_else(not_bound)?;
        let volumes = self.volumes.as_ref().ok_or_else(not_bound)?;
        let plan = self.plan;
        // The box's light volume and grid, or the layers' ground-shadow map: one compute pass.
        let volume_group = volumes.bind_group.as_ref().filter(|_| plan.run_volume);
        let shadow_group = self.layer_shadow_group.as_ref().filter(|_| plan.run_layer_shadow);
        if stages.contains(&CloudStage::Volume) && (volume_group.is_some() || shadow_group.is_some()) {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("cloudscape cloud volume pass"),
                timestamp_writes: None,
            });
            if let Some(group) = volume_group {
                pass.set_bind_group(0, group, &[]);
                // The light volume: one invocation per pair of columns (x, z) of the part in
                // use (cloud_volume.wgsl); the grid: one per cell.
                let used = self.last_volume.map_or([0; 4], |v| v.size);
                pass.set_pipeline(&self.light_volume_pipeline);
                pass.dispatch_workgroups(used[0].div_ceil(2).div_ceil(8), used[2].div_ceil(8), 1);
                let g = volumes.grid.0.size();
                pass.set_pipeline(&self.grid_pipeline);
                pass.dispatch_workgroups(
                    g.width.div_ceil(4),
                    g.height.div_ceil(4),
                    g.depth_or_array_layers.div_ceil(4),
                );
            }
            if let Some(group) = shadow_group {
                pass.set_bind_group(0, group, &[]);
                pass.set_pipeline(&self.layer_shadow_pipeline);
                pass.dispatch_workgroups((2 * SHADOW_MAP_SIZE).div_ceil(8), SHADOW_MAP_SIZE.div_ceil(8), 1);
            }
            drop(pass);
            if volume_group.is_some() {
                // The light volume's texels from the buffer the build wrote: the part in use of
                // each slot (rows of the allocated width, images of the used height).
                let t = &volumes.light.0;
                let used = self.last_volume.map_or([1; 4], |v| v.size);
                encoder.copy_buffer_to_texture(
                    wgpu::TexelCopyBufferInfo {
                        buffer: &volumes.light_staging,
                        layout: wgpu::TexelCopyBufferLayout {
                            offset: 0,
                            bytes_per_row: Some(volumes::light_row_bytes(t.width())),
                            rows_per_image: Some(used[1]),
                        },
                    },
                    t.as_image_copy(),
                    wgpu::Extent3d {
                        width: used[0],
                        height: used[1],
                        depth_or_array_layers: t.depth_or_array_layers(),
                    },
                );
            }
        }
        if stages.contains(&CloudStage::Volume) && plan.run_diffusion {
            if let (Some(solver), Some(pipelines)) = (&self.diffusion, &self.diffusion_pipelines) {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("cloudscape diffusion pass"),
                    timestamp_writes: None,
                });
                solver.record(&mut pass, pipelines);
            }
        }
        let t = &self.targets;
        let ts = |begin: Option<u32>, end: Option<u32>| {
            timestamps.map(|s| wgpu::RenderPassTimestampWrites {
                query_set: s.query_set,
                beginning_of_pass_write_index: begin,
                end_of_pass_write_index: end,
            })
        };
        let attach = |view| {
            Some(wgpu::RenderPassColorAttachment {
                view,
                depth_slice: None,
                resolve_target: None,
                // Every pixel of the used region is written: nothing to clear (clears of float
                // targets are not free on software rasterizers).
                ops: wgpu::Operations { load: wgpu::LoadOp::Load, store: wgpu::StoreOp::Store },
            })
        };
        if stages.contains(&CloudStage::March) {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("cloudscape cloud march pass"),
                color_attachments: &[attach(&t.march_color.1), attach(&t.march_aux.1)],
                depth_stencil_attachment: None,
                timestamp_writes: ts(timestamps.map(|s| s.march.0), timestamps.map(|s| s.march.1)),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let (w, h) = plan.march_size;
            let strips = plan.march_strips;
            let Some(pipeline) = self.march_pipelines.get(&plan.march) else {
                return Err(not_prepared());
            };
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bind_group, &[]);
            pass.set_bind_group(2, self.march_extra_group.as_ref().ok_or_else(not_bound)?, &[]);
            if strips.width == strips.pitch {
                pass.set_viewport(0.0, 0.0, w as f32, h as f32, 0.0, 1.0);
                pass.set_scissor_rect(0, 0, w, h);
                pass.draw(0..3, 0..1);
            } else {
                // One draw per strip, each under its scissor (the gaps between are not shaded).
                let (_, extent) = strips.columns(strips.count - 1, w);
                pass.set_viewport(0.0, 0.0, extent as f32, h as f32, 0.0, 1.0);
                for s in 0..strips.count {
                    let (x0, x1) = strips.columns(s, w);
                    pass.set_scissor_rect(x0, 0, x1 - x0, h);
                    pass.draw(0..3, 0..1);
                }
            }
        }
        let (cw, ch) = plan.cloud_size;
        let temporal = plan.temporal;
        if temporal && stages.contains(&CloudStage::Resolve) {
            let cur = plan.history;
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("cloudscape cloud resolve pass"),
                color_attachments: &[attach(&t.history_color[cur].1), attach(&t.history_aux[cur].1)],
                depth_stencil_attachment: None,
                timestamp_writes: ts(timestamps.map(|s| s.upscale.0), None),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_viewport(0.0, 0.0, cw as f32, ch as f32, 0.0, 1.0);
            pass.set_scissor_rect(0, 0, cw, ch);
            pass.set_pipeline(&self.resolve);
            pass.set_bind_group(0, self.resolve_base_group.as_ref().ok_or_else(not_bound)?, &[]);
            pass.set_bind_group(1, &self.resolve_groups[1 - cur], &[]);
            pass.draw(0..3, 0..1);
            drop(pass);
            if let (Some(w), Some(sr), Some(pipelines)) = (plan.accumulate, &self.super_resolution, &self.accumulate) {
                let pipeline = &pipelines[history_only as usize];
                let views = sr.views(w);
                let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some("cloudscape super-resolution pass"),
                    color_attachments: &views.map(attach),
                    depth_stencil_attachment: None,
                    timestamp_writes: None,
                    occlusion_query_set: None,
                    multiview_mask: None,
                });
                pass.set_pipeline(pipeline);
                pass.set_bind_group(0, self.resolve_base_group.as_ref().ok_or_else(not_bound)?, &[]);
                pass.set_bind_group(1, sr.group(cur, w), &[]);
                pass.draw(0..3, 0..1);
            }
        }
        if stages.contains(&CloudStage::Composite) {
            let source = if temporal { 1 + plan.history } else { 0 };
            let begin = if temporal { None } else { timestamps.map(|s| s.upscale.0) };
            // The split draws test against the G-buffer's depth, read-only (it is also bound).
            let split = plan.composite.iter().flatten().any(|d| d.key.part != CompositePart::All);
            let depth = self
                .surface_depth
                .as_ref()
                .filter(|_| split)
                .map(|view| wgpu::RenderPassDepthStencilAttachment { view, depth_ops: None, stencil_ops: None });
            // The HDR output, and the display output of a pass that has one.
            let targets = [attach(&t.output.view), display.and_then(attach)];
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("cloudscape cloud composite pass"),
                color_attachments: &targets[..1 + display.is_some() as usize],
                depth_stencil_attachment: depth,
                timestamp_writes: ts(begin, timestamps.map(|s| s.upscale.1)),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            pass.set_bind_group(0, bind_group, &[]);
            let group = match (plan.accumulate, &self.super_resolution) {
                (Some(_), Some(sr)) => &sr.composite_group,
                _ => &self.composite_groups[source],
            };
            pass.set_bind_group(1, group, &[]);
            for draw in plan.composite.iter().flatten() {
                let Some(pipeline) = self.composite_pipelines.get(&draw.key) else {
                    return Err(not_prepared());
                };
                let (y0, y1) = draw.rows.unwrap_or((0, self.height));
                pass.set_scissor_rect(0, y0, self.width, y1 - y0);
                pass.set_pipeline(pipeline);
                pass.draw(0..3, 0..1);
            }
        }
        Ok(())
    }

    /// The HDR output (`rgba16float`, linear radiance).
    pub fn output(&self) -> &wgpu::Texture {
        &self.targets.output.texture
    }

    /// A view of the HDR output.
    pub fn output_view(&self) -> &wgpu::TextureView {
        &self.targets.output.view
    }

    /// Output size in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// Size of the cloud buffer of the last prepared frame (the march resolution).
    pub fn cloud_size(&self) -> (u32, u32) {
        self.plan.cloud_size
    }
}

fn create_blue_noise(device: &wgpu::Device) -> (wgpu::Texture, wgpu::TextureView) {
    let size = crate::blue_noise::SIZE as u32;
    create_sampled_2d(device, "cloudscape blue noise", (size, size), wgpu::TextureFormat::R32Float)
}

/// Texels of the light volume per side for a density of `volume_size` voxels: half the
/// density's, but at least `least` or 4 per density voxel, whichever is less, and at most
/// `max_dimension`. Its error is the interpolation of the optical depth across texels, where a
/// sunlit skin is a few texels deep: a small grid over kilometres, or a thin slab's few voxels
/// across, would get coarse texels exactly there. The texture is allocated for
/// [`LIGHT_VOLUME_MAX_TEXELS`] and `QualityParams::light_volume_texels` picks the part in use.
pub(crate) fn light_volume_size(volume_size: [u32; 3], least: u32, max_dimension: u32) -> [u32; 3] {
    volume_size.map(|s| s.div_ceil(2).max(least.min(4 * s)).clamp(1, max_dimension.max(1)))
}

/// The largest `QualityParams::light_volume_texels`, for which the light volume is allocated
/// (16 MiB for densities up to 256 a side). Measured on the hold-out scenes at High (lavapipe,
/// mean / worst single-scattering error, the volume's rays to the domain's boundary): 64
/// texels 4.4% / 9.2%, 96 3.5% / 5.4%, 128 3.3% / 5.2%, against 3.0% / 4.9% with the light
/// marched at every sample; the march costs 0-3% more at 128 than at 64 (the bench's High row).
pub(crate) const LIGHT_VOLUME_MAX_TEXELS: u32 = 128;

/// The light volume's least number of samples per ray (see `pack_volume`): 16 for the
/// coarser volumes that Low and Medium rebuild while the sun moves, and
/// [`LIGHT_VOLUME_FULL_STEPS`] for a volume of [`LIGHT_VOLUME_MAX_TEXELS`] (High, Ultra, and
/// the volume a still view rebuilds).
pub(crate) const LIGHT_VOLUME_MIN_STEPS: u32 = 16;

/// The least samples per ray of a light volume at full size. A low sun's rays cross
/// kilometres of cloud, and 16 samples spaced by `light_step_end` left steps of several
/// hundred metres there: the hold-out's field under a 10-degree sun measured 4.1% at High
/// (2x2 rays per reference pixel, lavapipe), 3.3% with 32 samples, 3.3% with 64; the towers
/// did not change (4.2% and 2.5%).
pub(crate) const LIGHT_VOLUME_FULL_STEPS: u32 = 32;

/// The march's group 2: the diffusion solve's fluence and lobe, or `placeholder` without a
/// solver.
fn march_extra_group(
    device: &wgpu::Device,
    layout: &wgpu::BindGroupLayout,
    solver: Option<&diffusion::Solver>,
    placeholder: &wgpu::TextureView,
) -> wgpu::BindGroup {
    let fluence = solver.map_or(placeholder, |s| &s.fluence.1);
    let lobe = solver.map_or(placeholder, |s| &s.lobe.1);
    device.create_bind_group(&wgpu::BindGroupDescriptor {
        label: Some("cloudscape cloud march fluence bind group"),
        layout,
        entries: &[texture_entry(0, fluence), texture_entry(1, lobe)],
    })
}
