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
//! See `shaders/cloud.wgsl`.

use crate::error::{Error, Result};
use crate::gbuffer::GBufferPass;
use crate::gpu::{
    catch, check_target_size, draw_fullscreen, fullscreen_pipeline, linear_sampler, placeholder_view, render_target,
    uniform_buffer,
};
use crate::preset::{normalize, Domain, LightKind, LightingParams, Preset, QualityParams, SkyParams, MAX_LIGHTS};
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
    /// Samples taken per pixel as a heatmap (blue few .. red `primary_steps`).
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
        }
    }
}

/// One light for the shader. Twin of `GpuLight` in `shaders/cloud.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, bytemuck::Pod, bytemuck::Zeroable)]
pub struct GpuLight {
    /// Direction toward the light (w = 0) or position (w = 1).
    pub vector: [f32; 4],
    /// Color times intensity (rgb).
    pub radiance: [f32; 4],
}

/// Uniforms of the cloud shader. Twin of `CloudUniforms` in `shaders/cloud.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, bytemuck::Pod, bytemuck::Zeroable)]
pub struct CloudUniforms {
    /// Inverse of projection times view.
    pub inv_view_proj: [[f32; 4]; 4],
    /// World to shadow-map clip space.
    pub shadow_view_proj: [[f32; 4]; 4],
    /// Camera position, meters.
    pub camera_pos: [f32; 4],
    /// Domain lower corner.
    pub domain_min: [f32; 4],
    /// Domain upper corner.
    pub domain_max: [f32; 4],
    /// Sky radiance at the zenith.
    pub sky_zenith: [f32; 4],
    /// Sky radiance at the horizon.
    pub sky_horizon: [f32; 4],
    /// Sky radiance below the horizon.
    pub sky_ground: [f32; 4],
    /// Ambient radiance.
    pub ambient: [f32; 4],
    /// Width, height, 1/width, 1/height.
    pub viewport: [f32; 4],
    /// The lights.
    pub lights: [GpuLight; MAX_LIGHTS],
    /// Number of lights in use.
    pub light_count: u32,
    /// Samples per view ray.
    pub primary_steps: u32,
    /// Samples per light ray.
    pub light_steps: u32,
    /// 0 = G-buffer, 1 = host color.
    pub surface_mode: u32,
    /// See [`DebugView`].
    pub debug_view: u32,
    /// 1 = analytic step integral.
    pub energy_conserving: u32,
    /// 1 = sky gradient behind the clouds.
    pub draw_sky: u32,
    /// Index of the light with the shadow map, or `u32::MAX`.
    pub shadow_light: u32,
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
}

impl CloudUniforms {
    /// Packs the parameters for the shader; validates them first.
    pub fn new(
        params: &CloudParams,
        width: u32,
        height: u32,
        surface_mode: u32,
        background_depth: f32,
    ) -> Result<Self> {
        params.domain.validate()?;
        params.lighting.validate()?;
        params.sky.validate()?;
        params.quality.validate()?;
        crate::error::check_f32("host_shadow", params.host_shadow, 0.0, 1.0)?;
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
        let mut lights = [GpuLight::default(); MAX_LIGHTS];
        for (i, light) in params.lights.iter().enumerate() {
            light.validate(i)?;
            let r = [
                light.color[0] * light.intensity,
                light.color[1] * light.intensity,
                light.color[2] * light.intensity,
                0.0,
            ];
            let vector = match light.kind {
                LightKind::Directional { direction } => {
                    let d = normalize(direction).unwrap_or([0.0, 1.0, 0.0]);
                    [d[0], d[1], d[2], 0.0]
                }
                LightKind::Point { position } => [position[0], position[1], position[2], 1.0],
            };
            lights[i] = GpuLight { vector, radiance: r };
        }
        let v4 = |v: [f32; 3]| [v[0], v[1], v[2], 0.0];
        let q = &params.quality;
        Ok(Self {
            inv_view_proj: inv_view_proj.to_cols_array_2d(),
            shadow_view_proj: params.shadow.map_or(Mat4::IDENTITY, |s| s.view_proj).to_cols_array_2d(),
            camera_pos: [camera.x, camera.y, camera.z, 1.0],
            domain_min: v4(params.domain.min),
            domain_max: v4(params.domain.max),
            sky_zenith: v4(params.sky.zenith),
            sky_horizon: v4(params.sky.horizon),
            sky_ground: v4(params.sky.below_horizon),
            ambient: v4(params.sky.ambient().map(|a| a * params.lighting.ambient_strength)),
            viewport: [width as f32, height as f32, 1.0 / width as f32, 1.0 / height as f32],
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
            cloud_absorption: params.lighting.cloud_absorption,
            light_absorption: params.lighting.light_absorption,
            forward_scattering: params.lighting.forward_scattering,
            jitter: q.jitter,
            light_march_distance: q.light_march_distance,
            background_depth,
            sun_disk_cos: if params.sky.sun_disk_degrees > 0.0 {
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
        })
    }
}

struct Output {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
}

/// Ray-marches the clouds into an HDR target.
///
/// Order of calls: [`new`](Self::new), [`bind`](Self::bind) the density and the surface,
/// then per frame [`prepare`](Self::prepare) and [`record`](Self::record). After a
/// [`resize`](Self::resize) or when an input texture is recreated, `bind` again.
pub struct CloudPass {
    pipeline: wgpu::RenderPipeline,
    layout: wgpu::BindGroupLayout,
    uniforms: wgpu::Buffer,
    sampler: wgpu::Sampler,
    dummy_normal: wgpu::TextureView,
    no_shadow: wgpu::TextureView,
    shadow_sampler: wgpu::Sampler,
    bind_group: Option<wgpu::BindGroup>,
    surface_mode: u32,
    background_depth: f32,
    output: Output,
    width: u32,
    height: u32,
}

impl CloudPass {
    /// Creates the pipeline and an HDR output of `desc.width` x `desc.height`.
    pub fn new(device: &wgpu::Device, desc: &CloudDescriptor) -> Result<Self> {
        check_target_size(device, desc.width, desc.height)?;
        catch(device, "creating the cloud pass", || {
            let module = device.create_shader_module(wgpu::ShaderModuleDescriptor {
                label: Some("cloudscape cloud shader"),
                source: wgpu::ShaderSource::Wgsl(crate::shaders::cloud_module().into()),
            });
            let tex = |binding, sample_type, view_dimension| wgpu::BindGroupLayoutEntry {
                binding,
                visibility: wgpu::ShaderStages::FRAGMENT,
                ty: wgpu::BindingType::Texture { sample_type, view_dimension, multisampled: false },
                count: None,
            };
            let unfilterable = wgpu::TextureSampleType::Float { filterable: false };
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some("cloudscape cloud bind group layout"),
                entries: &[
                    wgpu::BindGroupLayoutEntry {
                        binding: 0,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Buffer {
                            ty: wgpu::BufferBindingType::Uniform,
                            has_dynamic_offset: false,
                            min_binding_size: wgpu::BufferSize::new(std::mem::size_of::<CloudUniforms>() as u64),
                        },
                        count: None,
                    },
                    tex(1, wgpu::TextureSampleType::Float { filterable: true }, wgpu::TextureViewDimension::D3),
                    wgpu::BindGroupLayoutEntry {
                        binding: 2,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Filtering),
                        count: None,
                    },
                    tex(3, unfilterable, wgpu::TextureViewDimension::D2),
                    tex(4, unfilterable, wgpu::TextureViewDimension::D2),
                    tex(5, unfilterable, wgpu::TextureViewDimension::D2),
                    tex(6, wgpu::TextureSampleType::Depth, wgpu::TextureViewDimension::D2),
                    wgpu::BindGroupLayoutEntry {
                        binding: 7,
                        visibility: wgpu::ShaderStages::FRAGMENT,
                        ty: wgpu::BindingType::Sampler(wgpu::SamplerBindingType::Comparison),
                        count: None,
                    },
                ],
            });
            let pipeline = fullscreen_pipeline(device, "cloudscape cloud pipeline", &module, &layout, HDR_FORMAT);
            let uniforms = uniform_buffer(device, "cloudscape cloud uniforms", std::mem::size_of::<CloudUniforms>());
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
                pipeline,
                layout,
                uniforms,
                sampler,
                dummy_normal,
                no_shadow,
                shadow_sampler,
                bind_group: None,
                surface_mode: 0,
                background_depth: 1.0,
                output: create_output(device, desc.width, desc.height),
                width: desc.width,
                height: desc.height,
            }
        })
    }

    /// Recreates the HDR output at a new size; [`bind`](Self::bind) surfaces of that size next.
    pub fn resize(&mut self, device: &wgpu::Device, width: u32, height: u32) -> Result<()> {
        check_target_size(device, width, height)?;
        if (width, height) != (self.width, self.height) {
            self.output = catch(device, "resizing the cloud output", || create_output(device, width, height))?;
            self.width = width;
            self.height = height;
            self.bind_group = None;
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
        let bind_group = catch(device, "binding the cloud pass inputs", || {
            device.create_bind_group(&wgpu::BindGroupDescriptor {
                label: Some("cloudscape cloud bind group"),
                layout: &self.layout,
                entries: &[
                    wgpu::BindGroupEntry { binding: 0, resource: self.uniforms.as_entire_binding() },
                    wgpu::BindGroupEntry { binding: 1, resource: wgpu::BindingResource::TextureView(density) },
                    wgpu::BindGroupEntry { binding: 2, resource: wgpu::BindingResource::Sampler(&self.sampler) },
                    wgpu::BindGroupEntry { binding: 3, resource: wgpu::BindingResource::TextureView(&color) },
                    wgpu::BindGroupEntry { binding: 4, resource: wgpu::BindingResource::TextureView(&normal) },
                    wgpu::BindGroupEntry { binding: 5, resource: wgpu::BindingResource::TextureView(&depth) },
                    wgpu::BindGroupEntry { binding: 6, resource: wgpu::BindingResource::TextureView(shadow_view) },
                    wgpu::BindGroupEntry { binding: 7, resource: wgpu::BindingResource::Sampler(&self.shadow_sampler) },
                ],
            })
        })?;
        self.bind_group = Some(bind_group);
        self.surface_mode = mode;
        self.background_depth = background;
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

    /// Validates the parameters and uploads them for the next [`record`](Self::record).
    pub fn prepare(&self, queue: &wgpu::Queue, params: &CloudParams) -> Result<()> {
        let u = CloudUniforms::new(params, self.width, self.height, self.surface_mode, self.background_depth)?;
        queue.write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&u));
        Ok(())
    }

    /// Records the ray march into the HDR output. Fails when nothing is bound.
    pub fn record(&self, encoder: &mut wgpu::CommandEncoder) -> Result<()> {
        self.record_timed(encoder, None)
    }

    /// Like [`record`](Self::record), writing GPU timestamps at the start and end of the pass.
    pub fn record_timed(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        timestamps: Option<wgpu::RenderPassTimestampWrites<'_>>,
    ) -> Result<()> {
        let bind_group = self.bind_group.as_ref().ok_or_else(|| Error::IncompatibleTexture {
            name: "cloud pass inputs",
            reason: "nothing bound: call CloudPass::bind after new and resize".into(),
        })?;
        draw_fullscreen(
            encoder,
            "cloudscape cloud pass",
            &self.output.view,
            &self.pipeline,
            Some(bind_group),
            timestamps,
        );
        Ok(())
    }

    /// The HDR output (`rgba16float`, linear radiance).
    pub fn output(&self) -> &wgpu::Texture {
        &self.output.texture
    }

    /// A view of the HDR output.
    pub fn output_view(&self) -> &wgpu::TextureView {
        &self.output.view
    }

    /// Output size in pixels.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }
}

fn create_output(device: &wgpu::Device, width: u32, height: u32) -> Output {
    let (texture, view) = render_target(device, "cloudscape cloud hdr output", width, height, HDR_FORMAT);
    Output { texture, view }
}
