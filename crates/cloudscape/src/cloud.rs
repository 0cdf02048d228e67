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
//!   lights is precomputed at half the density resolution (at least 64 texels a side;
//!   `shaders/cloud_volume.wgsl`) after
//!   each change of the density or the lights, and the march looks it up instead of marching
//!   toward the light at every sample.
//! - **Empty-space skipping** (`empty_space_skipping`): a max-density grid of 8^3-voxel cells;
//!   the march jumps over empty cells to the next sample of its own lattice (lossless).
//!   Early termination: `transmittance_cutoff`.
//! - **Reduced resolution** (`resolution_scale`): the march runs at a fraction of the output
//!   and the clouds are upsampled with depth-aware weights.
//! - **Temporal reprojection** (`temporal_subset`): one pixel of each 2x2 or 4x4 block is
//!   traced per frame in Bayer order; the others are reprojected from the history with the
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
//! See `shaders/cloud.wgsl`.

use crate::atmosphere::Sky;
use crate::error::{Error, Result};
use crate::gbuffer::GBufferPass;
use crate::gpu::{
    catch, check_target_size, fullscreen_pipeline_with, linear_sampler, placeholder_view, render_target, uniform_buffer,
};
use crate::preset::{
    normalize, Domain, LightKind, LightingParams, Preset, QualityParams, SkyModel, SkyParams, MAX_LIGHTS,
};
use glam::Mat4;

/// Format of the HDR output.
pub const HDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;

/// Creation options of a [`CloudPass`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CloudDescriptor {
    /// Output width in pixels (must match the surface textures).
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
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
    /// density (1 is white).
    DensitySlice(f32),
}

impl DebugView {
    /// The shader's code for the view.
    fn code(self) -> u32 {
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
    /// The cloud box, meters.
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
        }
    }
}

crate::gpu::uniforms! {
    /// One light for the shader. Twin of `GpuLight` in `shaders/cloud.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct GpuLight {
        /// Direction toward the light (w = 0) or position (w = 1).
        pub vector: [f32; 4],
        /// Color times intensity (rgb); w: light-volume channel or -1.
        pub radiance: [f32; 4],
    }
}

crate::gpu::uniforms! {
    /// Uniforms of the cloud shader. Twin of `CloudUniforms` in `shaders/cloud.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct CloudUniforms {
        /// Inverse of projection times view.
        pub inv_view_proj: [[f32; 4]; 4],
        /// World to shadow-map clip space.
        pub shadow_view_proj: [[f32; 4]; 4],
        /// The previous frame's projection times view.
        pub prev_view_proj: [[f32; 4]; 4],
        /// Camera position, meters.
        pub camera_pos: [f32; 4],
        /// Domain lower corner.
        pub domain_min: [f32; 4],
        /// Domain upper corner.
        pub domain_max: [f32; 4],
        /// Drift of the volume, meters (xyz).
        pub volume_offset: [f32; 4],
        /// Cloud motion since the previous frame, meters (xyz).
        pub cloud_motion: [f32; 4],
        /// Sky radiance at the zenith.
        pub sky_zenith: [f32; 4],
        /// Sky radiance at the horizon.
        pub sky_horizon: [f32; 4],
        /// Sky radiance below the horizon.
        pub sky_ground: [f32; 4],
        /// Ambient radiance.
        pub ambient: [f32; 4],
        /// Output width, height, 1/width, 1/height.
        pub viewport: [f32; 4],
        /// Cloud-buffer width, height, 1/width, 1/height.
        pub cloud_viewport: [f32; 4],
        /// Aerial perspective: Rayleigh extinction at sea level (rgb, 1/m, times the strength),
        /// w = scale height in meters.
        pub air_rayleigh: [f32; 4],
        /// Aerial perspective: Mie extinction at sea level (rgb, 1/m, times the strength), w = scale
        /// height in meters.
        pub air_mie: [f32; 4],
        /// The lights.
        pub lights: [GpuLight; MAX_LIGHTS],
        /// Number of lights in use.
        pub light_count: u32,
        /// Samples per view ray.
        pub primary_steps: u32,
        /// Samples per light ray.
        pub light_steps: u32,
        /// 0 = G-buffer, 1 = host color (the pipeline's `HOST_SURFACE` switch, for inspection).
        pub surface_mode: u32,
        /// See [`DebugView`].
        pub debug_view: u32,
        /// 1 = analytic step integral.
        pub energy_conserving: u32,
        /// 1 = sky gradient behind the clouds.
        pub draw_sky: u32,
        /// Index of the light with the shadow map, or `u32::MAX`.
        pub shadow_light: u32,
        /// Temporal subset n, this frame's pixel in the block (x, y), history flags.
        pub temporal: [u32; 4],
        /// 1 = look directional lights up in the light volume.
        pub use_light_volume: u32,
        /// 1 = empty-space skipping.
        pub use_skipping: u32,
        /// Edge of a max-grid cell in voxels.
        pub grid_cell: u32,
        /// Padding.
        pub _pad0: u32,
        /// Extinction of view rays per meter at density 1.
        pub cloud_absorption: f32,
        /// Extinction of light rays per meter at density 1.
        pub light_absorption: f32,
        /// Henyey-Greenstein g.
        pub forward_scattering: f32,
        /// Jitter amount.
        pub jitter: f32,
        /// Longest light ray, meters.
        pub light_march_distance: f32,
        /// Depth value of empty pixels.
        pub background_depth: f32,
        /// Cosine of the sun disk's angular radius.
        pub sun_disk_cos: f32,
        /// Sun disk radiance factor.
        pub sun_disk_intensity: f32,
        /// Host mode cloud shadow strength.
        pub host_shadow: f32,
        /// Early termination threshold.
        pub transmittance_cutoff: f32,
        /// One shadow-map texel in uv units.
        pub shadow_texel: f32,
        /// Height fraction of [`DebugView::DensitySlice`].
        pub slice_height: f32,
        /// Single-scattering albedo.
        pub albedo: f32,
        /// Henyey-Greenstein g of the backward lobe.
        pub back_scattering: f32,
        /// Weight of the backward lobe.
        pub lobe_blend: f32,
        /// Beer-Powder strength.
        pub powder: f32,
        /// Ambient occlusion at the bottom of the domain.
        pub ambient_occlusion: f32,
        /// Multiple-scattering octaves (1 = single scattering).
        pub ms_octaves: u32,
        /// Per-octave contribution factor.
        pub ms_contribution: f32,
        /// Per-octave extinction factor.
        pub ms_extinction: f32,
        /// Per-octave eccentricity factor.
        pub ms_eccentricity: f32,
        /// 0 = gradient (constant: a flat gradient), 1 = the atmosphere's sky-view table.
        pub sky_model: u32,
        /// Altitude above sea level of world y = 0, meters (aerial perspective).
        pub air_altitude: f32,
        /// Padding.
        pub _pad1: u32,
    }
}

crate::gpu::uniforms! {
    /// Uniforms of the volume preprocessing. Twin of `VolumeUniforms` in `shaders/cloud_volume.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct VolumeUniforms {
        /// Domain lower corner.
        pub domain_min: [f32; 4],
        /// Domain upper corner.
        pub domain_max: [f32; 4],
        /// Direction toward directional light k (xyz), w = 1 when used.
        pub light_dirs: [[f32; 4]; 4],
        /// Samples per light ray.
        pub light_steps: u32,
        /// Edge of a max-grid cell in voxels.
        pub grid_cell: u32,
        /// Longest light ray, meters.
        pub light_march_distance: f32,
        /// Padding.
        pub _pad: u32,
    }
}

/// Directional lights with a light-volume channel.
pub const LIGHT_VOLUME_CHANNELS: usize = 4;
/// Edge of a max-grid cell in density voxels.
pub const GRID_CELL: u32 = 8;

impl CloudUniforms {
    /// Packs the parameters for the shader; validates them first.
    ///
    /// `sky` is the physical sky of [`SkyModel::Atmosphere`] (computed by the caller for the
    /// first directional light); without it that model renders the gradient.
    pub fn new(
        params: &CloudParams,
        width: u32,
        height: u32,
        surface_mode: u32,
        background_depth: f32,
        sky: Option<&Sky>,
    ) -> Result<Self> {
        params.domain.validate()?;
        params.lighting.validate()?;
        params.sky.validate()?;
        params.quality.validate()?;
        crate::error::check_f32("host_shadow", params.host_shadow, 0.0, 1.0)?;
        crate::error::check_vec3("volume_offset", params.volume_offset, -1.0e7, 1.0e7)?;
        crate::error::check_vec3("cloud_motion", params.cloud_motion, -1.0e7, 1.0e7)?;
        if params.lights.len() > MAX_LIGHTS {
            return Err(Error::InvalidParameter {
                field: "lights".into(),
                value: format!("{} lights", params.lights.len()),
                expected: format!("at most {MAX_LIGHTS} lights"),
            });
        }
        let view_proj = params.proj * params.view;
        let inv_view_proj = view_proj.inverse();
        let camera = params.view.inverse().w_axis;
        if !inv_view_proj.is_finite() || !camera.is_finite() {
            return Err(Error::InvalidParameter {
                field: "camera".into(),
                value: "a singular or non-finite view or projection matrix".into(),
                expected: "invertible, finite matrices".into(),
            });
        }
        let atmosphere = params.sky.model == SkyModel::Atmosphere && sky.is_some();
        let air = &params.sky.atmosphere;
        let cloud_altitude = cloud_altitude(params);
        let mut lights = [GpuLight::default(); MAX_LIGHTS];
        let mut channel = 0;
        for (i, light) in params.lights.iter().enumerate() {
            light.validate(i)?;
            let mut r = [
                light.color[0] * light.intensity,
                light.color[1] * light.intensity,
                light.color[2] * light.intensity,
                -1.0,
            ];
            let vector = match light.kind {
                LightKind::Directional { direction } => {
                    if channel < LIGHT_VOLUME_CHANNELS {
                        r[3] = channel as f32;
                        channel += 1;
                    }
                    let d = normalize(direction).unwrap_or([0.0, 1.0, 0.0]);
                    if atmosphere {
                        // The sun's light through the air, at the domain's center.
                        let t = params.sky.atmosphere.transmittance(cloud_altitude, d[1]);
                        for c in 0..3 {
                            r[c] *= t[c];
                        }
                    }
                    [d[0], d[1], d[2], 0.0]
                }
                LightKind::Point { position } => [position[0], position[1], position[2], 1.0],
            };
            lights[i] = GpuLight { vector, radiance: r };
        }
        let v4 = |v: [f32; 3]| [v[0], v[1], v[2], 0.0];
        let q = &params.quality;
        let sky_params = &params.sky;
        let constant = sky_params.model == SkyModel::Constant;
        let gradient = if constant {
            [sky_params.constant_radiance; 3]
        } else {
            [sky_params.zenith, sky_params.horizon, sky_params.below_horizon]
        };
        let ambient = match sky {
            Some(sky) if atmosphere => sky.ambient,
            _ => sky_params.ambient(),
        };
        let (view_extinction, light_extinction, albedo) = params.lighting.coefficients();
        let ms = &params.lighting.multiple_scattering;
        let ap = if atmosphere { air.aerial_perspective } else { 0.0 };
        let rayleigh = crate::atmosphere::RAYLEIGH_SCATTERING.map(|b| b * air.rayleigh * ap);
        let mie = (crate::atmosphere::MIE_SCATTERING + crate::atmosphere::MIE_ABSORPTION) * air.mie * ap;
        Ok(Self {
            inv_view_proj: inv_view_proj.to_cols_array_2d(),
            shadow_view_proj: params.shadow.map_or(Mat4::IDENTITY, |s| s.view_proj).to_cols_array_2d(),
            prev_view_proj: view_proj.to_cols_array_2d(),
            camera_pos: [camera.x, camera.y, camera.z, 1.0],
            domain_min: v4(params.domain.min),
            domain_max: v4(params.domain.max),
            volume_offset: v4(params.volume_offset),
            cloud_motion: v4(params.cloud_motion),
            sky_zenith: v4(gradient[0]),
            sky_horizon: v4(gradient[1]),
            sky_ground: v4(gradient[2]),
            ambient: v4(ambient.map(|a| a * params.lighting.ambient_strength)),
            viewport: [width as f32, height as f32, 1.0 / width as f32, 1.0 / height as f32],
            cloud_viewport: [width as f32, height as f32, 1.0 / width as f32, 1.0 / height as f32],
            air_rayleigh: [rayleigh[0], rayleigh[1], rayleigh[2], crate::atmosphere::RAYLEIGH_HEIGHT],
            air_mie: [mie, mie, mie, crate::atmosphere::MIE_HEIGHT],
            lights,
            light_count: params.lights.len() as u32,
            primary_steps: q.primary_steps,
            light_steps: q.light_steps,
            surface_mode,
            debug_view: params.debug_view.code(),
            energy_conserving: params.lighting.energy_conserving as u32,
            draw_sky: params.draw_sky as u32,
            shadow_light: match params.shadow {
                Some(s) if s.light < params.lights.len() && s.view_proj.is_finite() => s.light as u32,
                _ => u32::MAX,
            },
            temporal: [1, 0, 0, 0],
            use_light_volume: q.light_volume as u32,
            use_skipping: q.empty_space_skipping as u32,
            grid_cell: GRID_CELL,
            _pad0: 0,
            cloud_absorption: view_extinction,
            light_absorption: light_extinction,
            forward_scattering: params.lighting.forward_scattering,
            jitter: q.jitter,
            light_march_distance: q.light_march_distance,
            background_depth,
            sun_disk_cos: if params.sky.sun_disk_degrees > 0.0 && !constant {
                (params.sky.sun_disk_degrees.to_radians() * 0.5).cos()
            } else {
                2.0
            },
            sun_disk_intensity: params.sky.sun_disk_intensity,
            host_shadow: params.host_shadow,
            transmittance_cutoff: q.transmittance_cutoff,
            shadow_texel: params.shadow.map_or(0.0, |s| 1.0 / s.resolution.max(1) as f32),
            slice_height: match params.debug_view {
                DebugView::DensitySlice(h) if h.is_finite() => h.clamp(0.0, 1.0),
                _ => 0.5,
            },
            albedo,
            back_scattering: params.lighting.back_scattering,
            lobe_blend: params.lighting.lobe_blend,
            powder: params.lighting.powder_strength(),
            ambient_occlusion: params.lighting.ambient_occlusion,
            ms_octaves: ms.octaves,
            ms_contribution: ms.contribution,
            ms_extinction: ms.extinction,
            ms_eccentricity: ms.eccentricity,
            sky_model: atmosphere as u32,
            air_altitude: air.altitude,
            _pad1: 0,
        })
    }

    /// The uniforms of the volume preprocessing that go with these.
    fn volume(&self) -> VolumeUniforms {
        let mut light_dirs = [[0.0; 4]; 4];
        for light in &self.lights[..self.light_count as usize] {
            if light.radiance[3] >= 0.0 {
                let c = light.radiance[3] as usize;
                light_dirs[c] = [light.vector[0], light.vector[1], light.vector[2], 1.0];
            }
        }
        VolumeUniforms {
            domain_min: self.domain_min,
            domain_max: self.domain_max,
            light_dirs,
            light_steps: self.light_steps,
            grid_cell: GRID_CELL,
            light_march_distance: self.light_march_distance,
            _pad: 0,
        }
    }
}

/// The pixel of an `n x n` block traced on frame `frame`: the blocks' pixels in the order of
/// the Bayer (ordered dithering) matrix, so each frame's pixels are spread evenly.
pub fn bayer_offset(n: u32, frame: u64) -> [u32; 2] {
    const BAYER2: [[u32; 2]; 4] = [[0, 0], [1, 1], [1, 0], [0, 1]];
    match n {
        2 => BAYER2[(frame % 4) as usize],
        4 => {
            // Index i of the 4x4 Bayer matrix: coarse 2x2 order, then the fine one.
            let i = (frame % 16) as usize;
            let coarse = BAYER2[i % 4];
            let fine = BAYER2[i / 4];
            [coarse[0] * 2 + fine[0], coarse[1] * 2 + fine[1]]
        }
        _ => [0, 0],
    }
}

/// The stages of a cloud frame, in the order they run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CloudStage {
    /// Light volume and max-density grid (compute; only after the density or lights changed).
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

/// The per-frame state of the temporal reprojection.
#[derive(Default)]
struct Temporal {
    frame: u64,
    prev_view_proj: Option<Mat4>,
    /// Cloud buffer size, subset and debug view of the last frame: a change resets the history.
    key: Option<(u32, u32, u32, u32)>,
    /// The last frame's uniforms with the camera and temporal fields zeroed.
    last_scene: Option<CloudUniforms>,
    /// Frames since anything but the frame offset changed.
    frames_unchanged: u64,
    /// History buffer written last frame.
    history: usize,
}

/// What `record` does this frame (decided by `prepare`).
#[derive(Clone, Copy, Default)]
struct Plan {
    trace: Switches,
    composite: Switches,
    run_volume: bool,
    cloud_size: (u32, u32),
    trace_size: (u32, u32),
    subset: u32,
    /// History written this frame (when subset > 1).
    history: usize,
}

struct Targets {
    trace_color: (wgpu::Texture, wgpu::TextureView),
    trace_aux: (wgpu::Texture, wgpu::TextureView),
    history_color: [(wgpu::Texture, wgpu::TextureView); 2],
    history_aux: [(wgpu::Texture, wgpu::TextureView); 2],
    output: Output,
}

struct Output {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
}

struct Volumes {
    light: (wgpu::Texture, wgpu::TextureView),
    grid: (wgpu::Texture, wgpu::TextureView),
    bind_group: Option<wgpu::BindGroup>,
}

/// Format of the cloud buffers' auxiliary target (log2 of the surface and cloud distances):
/// renderable on every backend, GL included.
const AUX_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
const LIGHT_VOLUME_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba16Float;
const GRID_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;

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
    trace_layout: wgpu::PipelineLayout,
    composite_layout_pl: wgpu::PipelineLayout,
    /// March and composite pipelines by the switches they are compiled for.
    trace_pipelines: std::collections::HashMap<Switches, wgpu::RenderPipeline>,
    composite_pipelines: std::collections::HashMap<Switches, wgpu::RenderPipeline>,
    resolve: wgpu::RenderPipeline,
    light_volume_pipeline: wgpu::ComputePipeline,
    grid_pipeline: wgpu::ComputePipeline,
    layout: wgpu::BindGroupLayout,
    resolve_layout: wgpu::BindGroupLayout,
    composite_layout: wgpu::BindGroupLayout,
    volume_layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    volume_uniforms: wgpu::Buffer,
    sampler: wgpu::Sampler,
    dummy_normal: wgpu::TextureView,
    no_shadow: wgpu::TextureView,
    shadow_sampler: wgpu::Sampler,
    blue_noise: (wgpu::Texture, wgpu::TextureView),
    blue_noise_uploaded: bool,
    /// The atmosphere's sky-view table (see [`crate::atmosphere`]), and the sky it holds.
    sky_table: (wgpu::Texture, wgpu::TextureView),
    sky: Option<SkyCache>,
    bind_group: Option<wgpu::BindGroup>,
    resolve_groups: Vec<wgpu::BindGroup>,
    composite_groups: Vec<wgpu::BindGroup>,
    volumes: Option<Volumes>,
    /// The light volume and grid need recomputing.
    volume_dirty: bool,
    last_volume: Option<VolumeUniforms>,
    /// wgpu's GL backend binds one slice of a 3D storage texture: no light volume or grid there.
    volumes_supported: bool,
    surface_mode: u32,
    background_depth: f32,
    targets: Targets,
    temporal: Temporal,
    plan: Plan,
    width: u32,
    height: u32,
}

fn bgl_texture(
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

fn bgl_uniform(binding: u32, size: usize) -> wgpu::BindGroupLayoutEntry {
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

fn bgl_sampler(binding: u32, ty: wgpu::SamplerBindingType) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::FRAGMENT | wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::Sampler(ty),
        count: None,
    }
}

fn storage_3d(binding: u32, format: wgpu::TextureFormat) -> wgpu::BindGroupLayoutEntry {
    wgpu::BindGroupLayoutEntry {
        binding,
        visibility: wgpu::ShaderStages::COMPUTE,
        ty: wgpu::BindingType::StorageTexture {
            access: wgpu::StorageTextureAccess::WriteOnly,
            format,
            view_dimension: wgpu::TextureViewDimension::D3,
        },
        count: None,
    }
}

/// The override constants a pipeline is specialized for (see the top of `shaders/cloud.wgsl`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
struct Switches {
    light_volume: bool,
    skipping: bool,
    shadow_map: bool,
    marched_lights: bool,
    host_surface: bool,
    slice_view: bool,
    upsample: bool,
    multiple_scattering: bool,
    atmosphere: bool,
}

impl Switches {
    fn constants(&self) -> [(&'static str, f64); 9] {
        let f = |b: bool| if b { 1.0 } else { 0.0 };
        [
            ("LIGHT_VOLUME", f(self.light_volume)),
            ("SKIPPING", f(self.skipping)),
            ("SHADOW_MAP", f(self.shadow_map)),
            ("MARCHED_LIGHTS", f(self.marched_lights)),
            ("HOST_SURFACE", f(self.host_surface)),
            ("SLICE_VIEW", f(self.slice_view)),
            ("UPSAMPLE", f(self.upsample)),
            ("MULTIPLE_SCATTERING", f(self.multiple_scattering)),
            ("ATMOSPHERE", f(self.atmosphere)),
        ]
    }
}

/// The pipeline of fragment entry `entry` compiled for `switches`, from `cache` or compiled now.
#[allow(clippy::too_many_arguments)]
fn cached_pipeline<'a>(
    cache: &'a mut std::collections::HashMap<Switches, wgpu::RenderPipeline>,
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    label: &str,
    entry: &str,
    formats: &[wgpu::TextureFormat],
    switches: Switches,
) -> Result<&'a wgpu::RenderPipeline> {
    match cache.entry(switches) {
        std::collections::hash_map::Entry::Occupied(e) => Ok(e.into_mut()),
        std::collections::hash_map::Entry::Vacant(e) => {
            let pipeline = catch(device, &format!("compiling {label}"), || {
                fullscreen_pipeline_with(device, label, module, layout, entry, formats, &switches.constants())
            })?;
            Ok(e.insert(pipeline))
        }
    }
}

fn texture_entry(binding: u32, view: &wgpu::TextureView) -> wgpu::BindGroupEntry<'_> {
    wgpu::BindGroupEntry { binding, resource: wgpu::BindingResource::TextureView(view) }
}

fn create_3d(
    device: &wgpu::Device,
    label: &str,
    size: [u32; 3],
    format: wgpu::TextureFormat,
) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width: size[0], height: size[1], depth_or_array_layers: size[2] },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D3,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::STORAGE_BINDING,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    (texture, view)
}

fn create_targets(device: &wgpu::Device, width: u32, height: u32) -> Targets {
    let color = |label| render_target(device, label, width, height, HDR_FORMAT);
    let aux = |label| render_target(device, label, width, height, AUX_FORMAT);
    let (texture, view) = render_target(device, "cloudscape cloud hdr output", width, height, HDR_FORMAT);
    Targets {
        trace_color: color("cloudscape cloud trace color"),
        trace_aux: aux("cloudscape cloud trace aux"),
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
                source: wgpu::ShaderSource::Wgsl(crate::shaders::cloud_module().into()),
            });
            let volume_module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("cloudscape cloud volume shader"),
                source: wgpu::ShaderSource::Wgsl(crate::shaders::cloud_volume_module().into()),
            });
            use wgpu::TextureViewDimension::{D2, D3};
            let filterable = wgpu::TextureSampleType::Float { filterable: true };
            let unfilterable = wgpu::TextureSampleType::Float { filterable: false };
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape cloud bind group layout"),
                entries: &[
                    bgl_uniform(0, std::mem::size_of::<CloudUniforms>()),
                    bgl_texture(1, filterable, D3),
                    bgl_sampler(2, wgpu::SamplerBindingType::Filtering),
                    bgl_texture(3, unfilterable, D2),
                    bgl_texture(4, unfilterable, D2),
                    bgl_texture(5, unfilterable, D2),
                    bgl_texture(6, wgpu::TextureSampleType::Depth, D2),
                    bgl_sampler(7, wgpu::SamplerBindingType::Comparison),
                    bgl_texture(8, filterable, D3),
                    bgl_texture(9, unfilterable, D3),
                    bgl_texture(10, unfilterable, D2),
                    bgl_texture(11, filterable, D2),
                ],
            });
            let resolve_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape cloud resolve bind group layout"),
                entries: &[
                    bgl_texture(0, unfilterable, D2),
                    bgl_texture(1, unfilterable, D2),
                    bgl_texture(2, filterable, D2),
                    bgl_texture(3, unfilterable, D2),
                ],
            });
            let composite_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape cloud composite bind group layout"),
                entries: &[bgl_texture(0, filterable, D2), bgl_texture(1, filterable, D2)],
            });
            let volume_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape cloud volume bind group layout"),
                entries: &[
                    bgl_uniform(0, std::mem::size_of::<VolumeUniforms>()),
                    bgl_texture(1, filterable, D3),
                    bgl_sampler(2, wgpu::SamplerBindingType::Filtering),
                    storage_3d(3, LIGHT_VOLUME_FORMAT),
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
            let trace_layout = pipeline_layout("cloudscape cloud trace pipeline layout", &[Some(&layout)]);
            let resolve_layout_pl =
                pipeline_layout("cloudscape cloud resolve pipeline layout", &[Some(&layout), Some(&resolve_layout)]);
            let composite_layout_pl = pipeline_layout(
                "cloudscape cloud composite pipeline layout",
                &[Some(&layout), Some(&composite_layout)],
            );
            let resolve = fullscreen_pipeline_with(
                device,
                "cloudscape cloud resolve pipeline",
                &module,
                &resolve_layout_pl,
                "fs_resolve",
                &[HDR_FORMAT, AUX_FORMAT],
                &Switches::default().constants(),
            );
            let compute = |label: &str, entry: &str| {
                let pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
                    label: Some(label),
                    bind_group_layouts: &[Some(&volume_layout)],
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
            let light_volume_pipeline = compute("cloudscape light volume pipeline", "cs_light_volume");
            let grid_pipeline = compute("cloudscape max grid pipeline", "cs_max_grid");
            let uniforms = uniform_buffer(device, "cloudscape cloud uniforms", std::mem::size_of::<CloudUniforms>());
            let volume_uniforms =
                uniform_buffer(device, "cloudscape cloud volume uniforms", std::mem::size_of::<VolumeUniforms>());
            let sampler = linear_sampler(device, "cloudscape density sampler");
            let dummy_normal = placeholder_view(device, "cloudscape dummy normal");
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
                trace_layout,
                composite_layout_pl,
                trace_pipelines: Default::default(),
                composite_pipelines: Default::default(),
                resolve,
                light_volume_pipeline,
                grid_pipeline,
                layout,
                resolve_layout,
                composite_layout,
                volume_layout,
                uniforms,
                volume_uniforms,
                sampler,
                dummy_normal,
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
                volumes_supported,
                surface_mode: 0,
                background_depth: 1.0,
                targets: create_targets(device, desc.width, desc.height),
                temporal: Temporal::default(),
                plan: Plan::default(),
                width: desc.width,
                height: desc.height,
            }
        })
    }

    /// Recreates the HDR output at a new size; [`bind`](Self::bind) surfaces of that size next.
    pub fn resize(&mut self, device: &wgpu::Device, width: u32, height: u32) -> Result<()> {
        check_target_size(device, width, height)?;
        if (width, height) != (self.width, self.height) {
            self.targets = catch(device, "resizing the cloud targets", || create_targets(device, width, height))?;
            self.width = width;
            self.height = height;
            self.bind_group = None;
            self.resolve_groups.clear();
            self.composite_groups.clear();
            self.temporal = Temporal::default();
        }
        Ok(())
    }

    /// Binds the density volume, the surface the clouds composite over (of the pass's size),
    /// and optionally the sun's shadow map of the solids (then set [`CloudParams::shadow`]).
    pub fn bind(
        &mut self,
        device: &wgpu::Device,
        density: &wgpu::TextureView,
        surface: CloudSurface<'_>,
        shadow: Option<&crate::ShadowPass>,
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
                (g.albedo_view().clone(), g.normal_view().clone(), g.depth_view().clone(), 0, 1.0)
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
                (color.create_view(&Default::default()), self.dummy_normal.clone(), depth_view, 1, background_depth)
            }
        };
        let d = density.texture().size();
        let volume_size = [d.width, d.height, d.depth_or_array_layers];
        catch(device, "binding the cloud pass inputs", || {
            // Half the density resolution, but not below 64 (or the density's own) per side.
            let light_size = volume_size.map(|s| s.div_ceil(2).max(s.min(64)));
            let grid_size = volume_size.map(|s| s.div_ceil(GRID_CELL).max(1));
            // Kept across binds of same-sized volumes (e.g. the animation's swaps).
            let reuse = self.volumes.take().filter(|v| {
                let size = |t: &wgpu::Texture| [t.width(), t.height(), t.depth_or_array_layers()];
                size(&v.light.0) == light_size && size(&v.grid.0) == grid_size
            });
            let (light, grid) = match reuse {
                Some(v) => (v.light, v.grid),
                None => (
                    create_3d(device, "cloudscape light volume", light_size, LIGHT_VOLUME_FORMAT),
                    create_3d(device, "cloudscape max density grid", grid_size, GRID_FORMAT),
                ),
            };
            let volume_group = self.volumes_supported.then(|| {
                device.create_bind_group(&wgpu::BindGroupDescriptor {
                    label: Some("cloudscape cloud volume bind group"),
                    layout: &self.volume_layout,
                    entries: &[
                        wgpu::BindGroupEntry { binding: 0, resource: self.volume_uniforms.as_entire_binding() },
                        texture_entry(1, density),
                        wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&self.sampler) },
                        texture_entry(3, &light.1),
                        texture_entry(4, &grid.1),
                    ],
                })
            });
            self.bind_group = Some(device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape cloud bind group"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: self.uniforms.as_entire_binding() },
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
                ],
            }));
            self.volumes = Some(Volumes { light, grid, bind_group: volume_group });
            let t = &self.targets;
            self.resolve_groups = (0..2)
                .map(|i| {
                    device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("cloudscape cloud resolve bind group"),
                        layout: &self.resolve_layout,
                        entries: &[
                            texture_entry(0, &t.trace_color.1),
                            texture_entry(1, &t.trace_aux.1),
                            texture_entry(2, &t.history_color[i].1),
                            texture_entry(3, &t.history_aux[i].1),
                        ],
                    })
                })
                .collect();
            let sources = [
                (&t.trace_color.1, &t.trace_aux.1),
                (&t.history_color[0].1, &t.history_aux[0].1),
                (&t.history_color[1].1, &t.history_aux[1].1),
            ];
            self.composite_groups = sources
                .iter()
                .map(|(c, a)| {
                    device.create_bind_group(&wgpu::BindGroupDescriptor {
                        label: Some("cloudscape cloud composite bind group"),
                        layout: &self.composite_layout,
                        entries: &[texture_entry(0, c), texture_entry(1, a)],
                    })
                })
                .collect();
        })?;
        self.surface_mode = mode;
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
        self.temporal.frames_unchanged = 0;
    }

    /// Drops the temporal history: the next frame starts over (e.g. after a camera cut).
    pub fn reset_history(&mut self) {
        self.temporal = Temporal::default();
    }

    /// Validates the parameters and uploads them for the next [`record`](Self::record).
    pub fn prepare(&mut self, queue: &wgpu::Queue, params: &CloudParams) -> Result<()> {
        let (width, height, mode, background) = (self.width, self.height, self.surface_mode, self.background_depth);
        let sky = self.update_sky(queue, params);
        let mut u = CloudUniforms::new(params, width, height, mode, background, sky)?;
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
        let q = &params.quality;
        // Cloud buffer size (dynamic resolution inside the full-size targets).
        let cw = ((self.width as f32 * q.resolution_scale).ceil() as u32).clamp(1, self.width);
        let ch = ((self.height as f32 * q.resolution_scale).ceil() as u32).clamp(1, self.height);
        let mut subset = q.temporal_subset;
        while subset > 1 && (subset > cw || subset > ch) {
            subset /= 2;
        }
        if !self.volumes_supported {
            u.use_light_volume = 0;
            u.use_skipping = 0;
        }
        u.cloud_viewport = [cw as f32, ch as f32, 1.0 / cw as f32, 1.0 / ch as f32];
        let view_proj = params.proj * params.view;

        // The light volume and grid: rebuilt when the density or what they depend on changed.
        let volume = u.volume();
        let needs_volume = u.use_light_volume != 0 || u.use_skipping != 0;
        if self.last_volume != Some(volume) {
            self.volume_dirty = true;
            self.last_volume = Some(volume);
        }
        let run_volume = needs_volume && self.volume_dirty;
        if run_volume {
            queue.write_buffer(&self.volume_uniforms, 0, bytemuck::bytes_of(&volume));
            self.volume_dirty = false;
        }

        // The pipelines specialized for this frame's features, compiled on first use.
        let marched_lights = u.lights[..u.light_count as usize].iter().any(|l| l.radiance[3] < 0.0);
        let lv = u.use_light_volume != 0;
        let shadow_map = u.shadow_light != u32::MAX;
        let trace = Switches {
            light_volume: lv,
            skipping: u.use_skipping != 0,
            shadow_map,
            marched_lights: !lv || marched_lights,
            multiple_scattering: u.ms_octaves > 1,
            atmosphere: u.sky_model == 1,
            ..Default::default()
        };
        let composite = Switches {
            light_volume: lv,
            shadow_map,
            marched_lights: !lv || marched_lights,
            host_surface: self.surface_mode == 1,
            slice_view: matches!(params.debug_view, DebugView::DensitySlice(_)),
            upsample: (cw, ch) != (self.width, self.height),
            atmosphere: u.sky_model == 1,
            ..Default::default()
        };
        self.ensure_pipelines(trace, composite)?;
        // Temporal state.
        let t = &mut self.temporal;
        let key = (cw, ch, subset, u.debug_view);
        let mut scene = u;
        scene.inv_view_proj = [[0.0; 4]; 4];
        scene.prev_view_proj = [[0.0; 4]; 4];
        scene.camera_pos = [0.0; 4];
        scene.cloud_motion = [0.0; 4];
        let moved = t.prev_view_proj != Some(view_proj) || params.cloud_motion != [0.0; 3];
        if t.key != Some(key) || t.last_scene.is_none() {
            t.frame = 0;
            t.frames_unchanged = 0;
            t.prev_view_proj = None;
        } else if moved || t.last_scene != Some(scene) || run_volume {
            t.frames_unchanged = 0;
        } else {
            t.frames_unchanged += 1;
        }
        let history_valid = t.prev_view_proj.is_some();
        // Still: nothing has changed for a whole Bayer cycle, so every pixel of the history is
        // exact and it is taken as is.
        let still = history_valid && t.frames_unchanged >= (subset * subset) as u64;
        let offset = bayer_offset(subset, t.frame);
        let flags = history_valid as u32 | (still as u32) << 1;
        u.temporal = [subset, offset[0], offset[1], flags];
        u.prev_view_proj = t.prev_view_proj.unwrap_or(view_proj).to_cols_array_2d();
        let history = if subset > 1 { 1 - t.history } else { t.history };
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        self.plan = Plan {
            trace,
            composite,
            run_volume,
            cloud_size: (cw, ch),
            trace_size: (cw.div_ceil(subset), ch.div_ceil(subset)),
            subset,
            history,
        };
        t.history = history;
        t.key = Some(key);
        t.last_scene = Some(scene);
        t.prev_view_proj = Some(view_proj);
        t.frame += 1;
        Ok(())
    }

    /// The physical sky of [`SkyModel::Atmosphere`] for these parameters: recomputed per unit of
    /// sun irradiance (on the CPU, about 10 ms in release) when the sun's direction, the camera's
    /// altitude (in steps of 100 m or 5%) or the atmosphere changed, and scaled and uploaded when
    /// the sun's irradiance changed too; `None` for the other sky models or without a
    /// directional light.
    fn update_sky(&mut self, queue: &wgpu::Queue, params: &CloudParams) -> Option<&Sky> {
        if params.sky.model != SkyModel::Atmosphere || params.sky.atmosphere.validate().is_err() {
            return None;
        }
        let sun = crate::preset::sun(&params.lights)?;
        let sun = (sun.direction, sun.irradiance);
        let camera = params.view.inverse().w_axis;
        if !camera.is_finite() || !sun.1.iter().all(|c| c.is_finite()) {
            return None;
        }
        let air = &params.sky.atmosphere;
        let key = SkyKey {
            params: air.clone(),
            sun_dir: sun.0,
            // The sky changes little with the viewer's height: steps of 100 m or 5%, so that a
            // moving camera does not recompute the table every frame.
            camera_altitude: {
                let h = (air.altitude + camera.y).max(0.0);
                let step = (0.05 * h).max(100.0);
                (h / step).round() * step
            },
            cloud_altitude: cloud_altitude(params),
        };
        let fresh = self.sky.as_ref().map(|s| &s.key) != Some(&key);
        if fresh {
            let unit = Sky::compute(air, key.sun_dir, [1.0; 3], key.camera_altitude, key.cloud_altitude);
            self.sky = Some(SkyCache { key, scaled: unit.clone(), unit, irradiance: sun.1 });
        }
        let cache = self.sky.as_mut()?;
        if fresh || cache.irradiance != sun.1 {
            cache.irradiance = sun.1;
            cache.scaled = cache.unit.scaled(sun.1);
            let sky = &cache.scaled;
            let (w, h) = (crate::atmosphere::SKY_WIDTH, crate::atmosphere::SKY_HEIGHT);
            queue.write_texture(
                self.sky_table.0.as_image_copy(),
                bytemuck::cast_slice(&sky.table_f16()),
                wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(w * 8), rows_per_image: Some(h) },
                wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            );
        }
        self.sky.as_ref().map(|s| &s.scaled)
    }

    /// The physical sky last computed by [`prepare`](Self::prepare) (sky model `Atmosphere`).
    pub fn sky(&self) -> Option<&Sky> {
        self.sky.as_ref().map(|s| &s.scaled)
    }

    fn ensure_pipelines(&mut self, trace: Switches, composite: Switches) -> Result<()> {
        let (device, module) = (&self.device, &self.module);
        let trace_targets = [HDR_FORMAT, AUX_FORMAT];
        let (label, layout) = ("cloudscape cloud trace pipeline", &self.trace_layout);
        cached_pipeline(&mut self.trace_pipelines, device, module, layout, label, "fs_trace", &trace_targets, trace)?;
        let (label, layout) = ("cloudscape cloud composite pipeline", &self.composite_layout_pl);
        cached_pipeline(
            &mut self.composite_pipelines,
            device,
            module,
            layout,
            label,
            "fs_composite",
            &[HDR_FORMAT],
            composite,
        )?;
        Ok(())
    }

    /// Records the clouds into the HDR output. Fails when nothing is bound.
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
        self.record_stages(encoder, timestamps, &CloudStage::ALL)
    }

    /// Records one stage of the frame; call them in [`CloudStage::ALL`] order (e.g. to
    /// interleave the host's own work between the march and the composite).
    pub fn record_stage(&self, encoder: &mut wgpu::CommandEncoder, stage: CloudStage) -> Result<()> {
        self.record_stages(encoder, None, &[stage])
    }

    fn record_stages(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<CloudTimestamps<'_>>,
        stages: &[CloudStage],
    ) -> Result<()> {
        let not_bound = || Error::IncompatibleTexture {
            name: "cloud pass inputs",
            reason: "nothing bound: call CloudPass::bind after new and resize".into(),
        };
        let not_prepared = || Error::IncompatibleTexture {
            name: "cloud pass pipelines",
            reason: "call CloudPass::prepare before record".into(),
        };
        let bind_group = self.bind_group.as_ref().ok_or_else(not_bound)?;
        let volumes = self.volumes.as_ref().ok_or_else(not_bound)?;
        let plan = self.plan;
        if plan.run_volume && stages.contains(&CloudStage::Volume) {
            if let Some(group) = &volumes.bind_group {
                let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some("cloudscape cloud volume pass"),
                    timestamp_writes: None,
                });
                pass.set_bind_group(0, group, &[]);
                for (pipeline, texture) in
                    [(&self.light_volume_pipeline, &volumes.light.0), (&self.grid_pipeline, &volumes.grid.0)]
                {
                    let s = texture.size();
                    pass.set_pipeline(pipeline);
                    pass.dispatch_workgroups(
                        s.width.div_ceil(4),
                        s.height.div_ceil(4),
                        s.depth_or_array_layers.div_ceil(4),
                    );
                }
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
                label: Some("cloudscape cloud trace pass"),
                color_attachments: &[attach(&t.trace_color.1), attach(&t.trace_aux.1)],
                depth_stencil_attachment: None,
                timestamp_writes: ts(timestamps.map(|s| s.march.0), timestamps.map(|s| s.march.1)),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let (w, h) = plan.trace_size;
            pass.set_viewport(0.0, 0.0, w as f32, h as f32, 0.0, 1.0);
            pass.set_scissor_rect(0, 0, w, h);
            let Some(pipeline) = self.trace_pipelines.get(&plan.trace) else {
                return Err(not_prepared());
            };
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bind_group, &[]);
            pass.draw(0..3, 0..1);
        }
        let (cw, ch) = plan.cloud_size;
        let temporal = plan.subset > 1;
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
            pass.set_bind_group(0, bind_group, &[]);
            pass.set_bind_group(1, &self.resolve_groups[1 - cur], &[]);
            pass.draw(0..3, 0..1);
        }
        if stages.contains(&CloudStage::Composite) {
            let source = if temporal { 1 + plan.history } else { 0 };
            let begin = if temporal { None } else { timestamps.map(|s| s.upscale.0) };
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("cloudscape cloud composite pass"),
                color_attachments: &[attach(&t.output.view)],
                depth_stencil_attachment: None,
                timestamp_writes: ts(begin, timestamps.map(|s| s.upscale.1)),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            let Some(pipeline) = self.composite_pipelines.get(&plan.composite) else {
                return Err(not_prepared());
            };
            pass.set_pipeline(pipeline);
            pass.set_bind_group(0, bind_group, &[]);
            pass.set_bind_group(1, &self.composite_groups[source], &[]);
            pass.draw(0..3, 0..1);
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

/// Altitude above sea level of the domain's center, where the sun's transmittance is taken.
fn cloud_altitude(params: &CloudParams) -> f32 {
    params.sky.atmosphere.altitude + 0.5 * (params.domain.min[1] + params.domain.max[1])
}

/// The physical sky: what it was computed for, per unit of sun irradiance, and at the
/// irradiance last uploaded.
struct SkyCache {
    key: SkyKey,
    unit: Sky,
    irradiance: [f32; 3],
    scaled: Sky,
}

/// What the physical sky was computed for.
#[derive(Clone, Debug, PartialEq)]
struct SkyKey {
    params: crate::atmosphere::AtmosphereParams,
    sun_dir: [f32; 3],
    camera_altitude: f32,
    cloud_altitude: f32,
}

/// A 2D texture the cloud shader samples, filled by `write_texture`.
fn create_sampled_2d(
    device: &wgpu::Device,
    label: &str,
    (width, height): (u32, u32),
    format: wgpu::TextureFormat,
) -> (wgpu::Texture, wgpu::TextureView) {
    let texture = device.create_texture(&wgpu::TextureDescriptor {
        label: Some(label),
        size: wgpu::Extent3d { width, height, depth_or_array_layers: 1 },
        mip_level_count: 1,
        sample_count: 1,
        dimension: wgpu::TextureDimension::D2,
        format,
        usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
        view_formats: &[],
    });
    let view = texture.create_view(&Default::default());
    (texture, view)
}

fn create_sky_table(device: &wgpu::Device) -> (wgpu::Texture, wgpu::TextureView) {
    let size = (crate::atmosphere::SKY_WIDTH, crate::atmosphere::SKY_HEIGHT);
    create_sampled_2d(device, "cloudscape sky-view table", size, wgpu::TextureFormat::Rgba16Float)
}

fn create_blue_noise(device: &wgpu::Device) -> (wgpu::Texture, wgpu::TextureView) {
    let size = crate::blue_noise::SIZE as u32;
    create_sampled_2d(device, "cloudscape blue noise", (size, size), wgpu::TextureFormat::R32Float)
}
