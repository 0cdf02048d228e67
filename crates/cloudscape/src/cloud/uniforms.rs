//! The cloud shader's uniforms, twins of the WGSL structs `GpuLight`, `CloudUniforms`
//! (`shaders/cloud.wgsl`) and `VolumeUniforms` (`shaders/cloud_volume.wgsl`), and their packing
//! from the [`CloudParams`].

use super::pipelines::Features;
use super::temporal::TemporalFrame;
use super::*;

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
        /// Inverse of projection times the view's rotation: clip space to points relative to
        /// the camera, from which the view rays are taken (see `view_ray` in the shader).
        pub inv_view_proj_camera: [[f32; 4]; 4],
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
        /// Ambient radiance from above: the sky's cosine-weighted mean, times `ambient_strength`.
        pub ambient: [f32; 4],
        /// Ambient radiance from below: the ground's reflection of the sky (or the sky below
        /// the horizon), times `ambient_strength`.
        pub ground_ambient: [f32; 4],
        /// The ground's reflection of the directional lights (rgb, times `ambient_strength`;
        /// darkened in the shader by the clouds' shadow where the ground is), w: the ground's
        /// height (world y).
        pub ground_sun: [f32; 4],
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
        /// Index of the light whose cloud shadow darkens `ground_sun` (the first directional
        /// light), or `u32::MAX`.
        pub ground_light: u32,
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
        /// Texels of the light volume in use along x, y and z (`QualityParams::light_volume_texels`;
        /// the texture is allocated for the largest).
        pub light_volume_x: f32,
        /// See `light_volume_x`.
        pub light_volume_y: f32,
        /// See `light_volume_x`.
        pub light_volume_z: f32,
        /// Exposure of the composite's display output ([`CloudParams::exposure`]; whether it
        /// applies the sRGB curve is the pipelines' `ENCODE_SRGB`).
        pub exposure: f32,
        /// Padding.
        pub _pad_display: u32,
        /// Octave o's extinction is `ms_extinction^o` times `ms_extinction_scale[o / 4][o % 4]`
        /// (the medium's similarity scaling, `MultipleScattering::octave_scales`).
        pub ms_extinction_scale: [[f32; 4]; 2],
        /// Octave o's scattering is `ms_contribution^o` times this.
        pub ms_contribution_scale: [[f32; 4]; 2],
        /// A still view's accumulation (`temporal.rs`): x the weight of this frame's samples in
        /// the history (1 = replace), y the shift of the step jitter, zw 0.
        pub accumulation: [f32; 4],
        /// The march target's layout ([`MarchStrips`]): x columns of the march grid per strip,
        /// y target columns from one strip to the next, zw 0.
        pub march_strips: [u32; 4],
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
        /// Directional lights in `light_dirs` (0 to 4).
        pub light_count: u32,
        /// Depth of one light's slot of the light volume texture (the lights are stacked along z).
        pub slot_depth: u32,
        /// Texels of the light volume to compute (xyz; the texture is allocated larger), w: u32
        /// words per row of the staging buffer.
        pub size: [u32; 4],
    }
}

/// Directional lights with a light-volume channel.
pub const LIGHT_VOLUME_CHANNELS: usize = 4;
/// Edge of a max-grid cell in density voxels.
pub const GRID_CELL: u32 = 8;

/// Everything a frame's uniforms depend on besides its [`CloudParams`].
pub(super) struct Frame<'a> {
    /// Output size.
    pub(super) width: u32,
    pub(super) height: u32,
    /// Size of the cloud buffer (the output times the resolution scale).
    pub(super) cloud_size: (u32, u32),
    /// 0 = G-buffer, 1 = host surface.
    pub(super) surface_mode: u32,
    /// Depth of empty pixels.
    pub(super) background_depth: f32,
    /// The physical sky, when [`Features::atmosphere`].
    pub(super) sky: Option<&'a Sky>,
    pub(super) features: Features,
    pub(super) temporal: TemporalFrame,
    /// Texels of the light volume in use per side (the texture is allocated larger).
    pub(super) light_volume: [u32; 3],
    /// The march target's layout.
    pub(super) march_strips: MarchStrips,
}

/// Checks the per-frame parameters that a [`Preset`] does not hold (the groups it does hold are
/// checked by their own `validate`): the host shadow, the drift and the light count.
pub(super) fn validate(params: &CloudParams) -> Result<()> {
    params.layer.validate()?;
    params.animation.validate()?;
    params.domain.validate()?;
    params.lighting.validate()?;
    params.sky.validate()?;
    params.quality.validate()?;
    crate::error::check_f32("host_shadow", params.host_shadow, 0.0, 1.0)?;
    crate::error::check_vec3("volume_offset", params.volume_offset, -1.0e7, 1.0e7)?;
    crate::preset::validate_lights(&params.lights)?;
    Ok(())
}

/// Checks what changes every frame: the camera matrices, the cloud motion and the exposure.
pub(super) fn check_per_frame(params: &CloudParams) -> Result<()> {
    crate::error::check_f32("output.exposure", params.exposure, 0.0, 1.0e4)?;
    if !params.time.is_finite() {
        return Err(Error::InvalidParameter {
            field: "time".into(),
            value: params.time.to_string(),
            expected: "a finite number of seconds".into(),
        });
    }
    crate::error::check_vec3("cloud_motion", params.cloud_motion, -1.0e7, 1.0e7)?;
    let inv_view_proj = (params.proj * params.view).inverse();
    let camera = params.view.inverse().w_axis;
    if !inv_view_proj.is_finite() || !camera.is_finite() {
        return Err(Error::InvalidParameter {
            field: "camera".into(),
            value: "a singular or non-finite view or projection matrix".into(),
            expected: "invertible, finite matrices".into(),
        });
    }
    Ok(())
}

/// The radiance of the lower hemisphere, which lights the cloud bases from below, in two
/// parts: what the sky gives, and what the directional lights give (which the shader darkens
/// by the clouds' shadow on the ground below each ray). Over a ground (`planet_ground`), a
/// Lambertian reflection: `albedo * ambient` and `albedo * E_lights / pi` (the lights'
/// radiance after the air), so bases over snow are brighter than over forest. Without a
/// ground, what the sky shows below the horizon, and no light part: the physical sky's lower
/// hemisphere, the gradient's `below_horizon`, or the constant environment.
pub(super) fn ground_radiance(
    params: &CloudParams,
    lights: &[GpuLight; MAX_LIGHTS],
    ambient: [f32; 3],
    sky: Option<&Sky>,
) -> ([f32; 3], [f32; 3]) {
    let Some((albedo, _)) = params.planet_ground else {
        let below = match (sky, params.sky.model) {
            (Some(sky), _) => sky.ground_ambient,
            (None, SkyModel::Constant) => params.sky.constant_radiance,
            (None, _) => params.sky.below_horizon,
        };
        return (below, [0.0; 3]);
    };
    let mut e = [0.0f32; 3];
    for l in lights.iter().take(params.lights.len()) {
        if l.vector[3] == 0.0 {
            let cos = l.vector[1].max(0.0);
            (0..3).for_each(|c| e[c] += l.radiance[c] * cos);
        }
    }
    ([0, 1, 2].map(|c| albedo[c] * ambient[c]), [0, 1, 2].map(|c| albedo[c] * e[c] / std::f32::consts::PI))
}

/// The inverse of `proj` times `view`'s rotation, in double precision: it maps clip space to
/// points relative to the camera. The view rays were `unproject(ndc, 0.5) - camera` with the
/// whole inverse view-projection in f32, a point two near-plane distances from a camera some
/// kilometres from the origin: the subtraction cancelled most of its digits and the rounding
/// of the inverse's translation bent every ray the same way, a shift and a scale of the
/// image of 0.1-0.2% at 9.5 km (0.1 pixel at the hold-out towers' silhouettes, 1 point of
/// their error against the path tracer).
pub(super) fn camera_relative_unprojection(proj: Mat4, view: Mat4) -> Mat4 {
    let mut rotation = view.as_dmat4();
    rotation.w_axis = glam::DVec4::W;
    (proj.as_dmat4() * rotation).inverse().as_mat4()
}

/// Packs a frame's parameters (already [`validate`]d, and [`check_per_frame`]) for the
/// shader.
pub(super) fn pack(params: &CloudParams, frame: &Frame) -> CloudUniforms {
    let (width, height, sky, f) = (frame.width, frame.height, frame.sky, &frame.features);
    let (cw, ch) = frame.cloud_size;
    let view_proj = params.proj * params.view;
    let inv_view_proj = view_proj.inverse();
    let camera = params.view.inverse().w_axis;
    let inv_view_proj_camera = camera_relative_unprojection(params.proj, params.view);
    let atmosphere = f.atmosphere;
    let air = &params.sky.atmosphere;
    let cloud_altitude = sky::cloud_altitude(params);
    let mut lights = [GpuLight::default(); MAX_LIGHTS];
    let mut channel = 0;
    for (i, light) in params.lights.iter().enumerate() {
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
    let (ground_ambient, ground_sun) = ground_radiance(params, &lights, ambient, sky.filter(|_| atmosphere));
    let (view_extinction, light_extinction, albedo) = params.lighting.coefficients();
    let ms = &params.lighting.multiple_scattering;
    let scales = ms.octave_scales(albedo, params.lighting.phase_mean_cosine());
    let ap = if atmosphere { air.aerial_perspective } else { 0.0 };
    let rayleigh = crate::atmosphere::RAYLEIGH_SCATTERING.map(|b| b * air.rayleigh * ap);
    let mie = (crate::atmosphere::MIE_SCATTERING + crate::atmosphere::MIE_ABSORPTION) * air.mie * ap;
    CloudUniforms {
        inv_view_proj: inv_view_proj.to_cols_array_2d(),
        inv_view_proj_camera: inv_view_proj_camera.to_cols_array_2d(),
        shadow_view_proj: params.shadow.map_or(Mat4::IDENTITY, |s| s.view_proj).to_cols_array_2d(),
        prev_view_proj: frame.temporal.prev_view_proj.to_cols_array_2d(),
        camera_pos: [camera.x, camera.y, camera.z, 1.0],
        domain_min: v4(params.domain.min),
        domain_max: v4(params.domain.max),
        volume_offset: v4(params.volume_offset),
        cloud_motion: v4(params.cloud_motion),
        sky_zenith: v4(gradient[0]),
        sky_horizon: v4(gradient[1]),
        sky_ground: v4(gradient[2]),
        ambient: v4(ambient.map(|a| a * params.lighting.ambient_strength)),
        ground_ambient: v4(ground_ambient.map(|a| a * params.lighting.ambient_strength)),
        ground_sun: {
            let g = ground_sun.map(|a| a * params.lighting.ambient_strength);
            [g[0], g[1], g[2], params.planet_ground.map_or(0.0, |g| g.1)]
        },
        viewport: [width as f32, height as f32, 1.0 / width as f32, 1.0 / height as f32],
        cloud_viewport: [cw as f32, ch as f32, 1.0 / cw as f32, 1.0 / ch as f32],
        air_rayleigh: [rayleigh[0], rayleigh[1], rayleigh[2], crate::atmosphere::RAYLEIGH_HEIGHT],
        air_mie: [mie, mie, mie, crate::atmosphere::MIE_HEIGHT],
        lights,
        light_count: params.lights.len() as u32,
        primary_steps: q.primary_steps,
        light_steps: q.light_steps,
        surface_mode: frame.surface_mode,
        debug_view: params.debug_view.code(),
        energy_conserving: params.lighting.energy_conserving as u32,
        draw_sky: params.draw_sky as u32,
        shadow_light: f.shadow_light.map_or(u32::MAX, |i| i as u32),
        temporal: frame.temporal.uniforms,
        use_light_volume: f.light_volume as u32,
        use_skipping: f.skipping as u32,
        grid_cell: GRID_CELL,
        ground_light: params
            .lights
            .iter()
            .position(|l| matches!(l.kind, LightKind::Directional { .. }))
            .map_or(u32::MAX, |i| i as u32),
        cloud_absorption: view_extinction,
        light_absorption: light_extinction,
        forward_scattering: params.lighting.forward_scattering,
        jitter: q.jitter,
        light_march_distance: q.light_march_distance,
        background_depth: frame.background_depth,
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
        light_volume_x: frame.light_volume[0] as f32,
        light_volume_y: frame.light_volume[1] as f32,
        light_volume_z: frame.light_volume[2] as f32,
        exposure: params.exposure,
        _pad_display: 0,
        ms_extinction_scale: pack8(scales.extinction),
        ms_contribution_scale: pack8(scales.contribution),
        accumulation: frame.temporal.accumulation,
        march_strips: [frame.march_strips.width, frame.march_strips.pitch, 0, 0],
    }
}

/// The uniforms of the light volume and max-grid prepass: the domain, the directions of the
/// first [`LIGHT_VOLUME_CHANNELS`] directional lights (one channel each), the light march.
pub(super) fn pack_volume(params: &CloudParams, light_volume: [u32; 3], allocated: [u32; 3]) -> VolumeUniforms {
    let (light_dirs, light_count) = light_slots(params);
    let v4 = |v: [f32; 3]| [v[0], v[1], v[2], 0.0];
    VolumeUniforms {
        domain_min: v4(params.domain.min),
        domain_max: v4(params.domain.max),
        light_dirs,
        // Precomputed once per change, the volume's rays reach the domain's boundary and take
        // at least LIGHT_VOLUME_MIN_STEPS samples (LIGHT_VOLUME_FULL_STEPS at full size): their
        // length costs no frame time. 0 stays 0 (no light march: fully lit).
        light_steps: match params.quality.light_steps {
            0 => 0,
            n if light_volume.iter().any(|&side| side >= super::LIGHT_VOLUME_MAX_TEXELS) => {
                n.max(super::LIGHT_VOLUME_FULL_STEPS)
            }
            n => n.max(super::LIGHT_VOLUME_MIN_STEPS),
        },
        grid_cell: GRID_CELL,
        light_count,
        slot_depth: allocated[2],
        size: [light_volume[0], light_volume[1], light_volume[2], super::volumes::light_row_bytes(allocated[0]) / 4],
    }
}

/// The directions toward the first [`LIGHT_VOLUME_CHANNELS`] directional lights (w = 1), one
/// slot each as the light volume and the fluence hold them, and how many there are.
fn light_slots(params: &CloudParams) -> ([[f32; 4]; 4], u32) {
    let mut light_dirs = [[0.0; 4]; 4];
    let directional = params.lights.iter().filter_map(|l| match l.kind {
        LightKind::Directional { direction } => Some(normalize(direction).unwrap_or([0.0, 1.0, 0.0])),
        LightKind::Point { .. } => None,
    });
    let mut light_count = 0;
    for (slot, d) in light_dirs.iter_mut().zip(directional) {
        *slot = [d[0], d[1], d[2], 1.0];
        light_count += 1;
    }
    (light_dirs, light_count)
}

/// What the diffusion solve depends on besides the density: the domain, the first
/// [`LIGHT_VOLUME_CHANNELS`] directional lights (the fluence volume's channels, as the light
/// volume's), the light rays' extinction, the albedo and the phase's mean cosine.
pub(super) fn diffusion_medium(params: &CloudParams) -> super::diffusion::Medium {
    let (light_dirs, light_count) = light_slots(params);
    let (_, light_extinction, albedo) = params.lighting.coefficients();
    super::diffusion::Medium {
        domain_min: params.domain.min,
        domain_max: params.domain.max,
        light_dirs,
        light_count,
        extinction: light_extinction,
        albedo,
        phase_g: params.lighting.phase_mean_cosine(),
    }
}

/// Eight per-octave values as two vec4.
fn pack8(v: [f32; 8]) -> [[f32; 4]; 2] {
    [[v[0], v[1], v[2], v[3]], [v[4], v[5], v[6], v[7]]]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The angle between the shader's view ray (`view_ray`: the camera-relative unprojection
    /// in f32 arithmetic) and the exact ray, for a camera 9.5 km out as in the hold-out's
    /// tower scenes. The rays from the whole f32 inverse view-projection minus the camera's
    /// position were off by about 1e-3 radians there (this test asserts that too, so that it
    /// fails if the shader goes back to them).
    #[test]
    fn view_rays_stay_exact_far_from_the_origin() {
        let (eye, target) = (glam::Vec3::new(1500.0, 1500.0, 9500.0), glam::Vec3::new(0.0, 2300.0, 0.0));
        let view = glam::camera::rh::view::look_at_mat4(eye, target, glam::Vec3::Y);
        let proj = glam::camera::rh::proj::directx::perspective(30f32.to_radians(), 16.0 / 9.0, 1.0, 1.0e6);
        let relative = camera_relative_unprojection(proj, view);
        let whole = (proj * view).inverse();
        // In f64, relative to the camera of the view matrix itself (its f32 translation is
        // `eye` rounded).
        let exact_inverse = (proj.as_dmat4() * view.as_dmat4()).inverse();
        let camera = view.as_dmat4().inverse().w_axis.truncate();
        let (mut worst_relative, mut worst_whole) = (0.0f64, 0.0f64);
        for ndc in [[0.0, 0.0], [0.9, 0.9], [-0.9, 0.3], [0.5, -0.8]] {
            let exact = {
                let h = exact_inverse * glam::DVec4::new(ndc[0], ndc[1], 0.5, 1.0);
                (h.truncate() / h.w - camera).normalize()
            };
            let h = relative * glam::Vec4::new(ndc[0] as f32, ndc[1] as f32, 0.5, 1.0);
            let ray = (h.truncate() / h.w).normalize().as_dvec3();
            let h = whole * glam::Vec4::new(ndc[0] as f32, ndc[1] as f32, 0.5, 1.0);
            let old = (h.truncate() / h.w - eye).normalize().as_dvec3();
            worst_relative = worst_relative.max(ray.angle_between(exact));
            worst_whole = worst_whole.max(old.angle_between(exact));
        }
        assert!(worst_relative < 1.0e-6, "view ray off by {worst_relative} rad");
        assert!(worst_whole > 1.0e-5, "the whole-matrix ray is off by only {worst_whole} rad");
    }

    /// A full-size light volume's rays take LIGHT_VOLUME_FULL_STEPS samples, a coarser one's
    /// LIGHT_VOLUME_MIN_STEPS (at High's 6 light steps), and 0 light steps stay 0.
    #[test]
    fn a_full_size_light_volume_takes_more_samples_a_ray() {
        let mut params = CloudParams::from_preset(&crate::Preset::default(), 16.0 / 9.0);
        let full = super::super::LIGHT_VOLUME_MAX_TEXELS;
        let steps = |p: &CloudParams, side: u32| pack_volume(p, [side, side / 2, side], [full; 3]).light_steps;
        assert_eq!(steps(&params, full), super::super::LIGHT_VOLUME_FULL_STEPS);
        assert_eq!(steps(&params, 64), super::super::LIGHT_VOLUME_MIN_STEPS);
        params.quality.light_steps = 0;
        assert_eq!(steps(&params, full), 0);
    }
}
