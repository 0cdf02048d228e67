// Cloudscape CloudPass: ray-marches the density volume from the camera and composites the
// clouds over the solid surfaces and the sky (the report's section 2.3).
//
// - Camera rays come from the inverse view-projection matrix; surface positions are
//   reconstructed from the depth texture, so the march stops at the first solid.
// - The cloud domain is an axis-aligned box; a ray-box intersection skips the empty space
//   before and after it.
// - Primary march: Beer-Lambert transmittance T *= exp(-sigma_t * dt), sigma_t = density times
//   the view extinction (`cloud_absorption`: the artistic mode's own, or the physical mode's
//   extinction in 1/m); scattering sigma_s = albedo * sigma_t.
// - Light toward each light: optical depth from a secondary march (`light_steps` samples) or,
//   for directional lights, a lookup of the precomputed light volume (cloud_volume.wgsl),
//   times the light extinction (`light_absorption`).
// - Phase: dual-lobe Henyey-Greenstein, mix(HG(g_forward), HG(g_back), lobe_blend).
// - Multiple scattering after Wrenninge, "Oz: The Great and Volumetric" (SIGGRAPH 2013 talk):
//   a sum of ms_octaves single-scattering integrals, octave i with scattering a^i sigma_s,
//   extinction b^i sigma_t along the view ray (its own transmittance) and toward the lights,
//   and phase eccentricity c^i g; one octave is single scattering. Beer-Powder (Schneider 2015), artistic mode only: the light is scaled
//   by mix(1, 2 * (1 - exp(-2 tau)), powder).
// - Ambient: isotropic in-scattering of two hemispheres, each half the sphere: the sky's
//   ambient radiance from above, occluded toward the base (1 - ambient_occlusion at the
//   bottom of the domain, 1 at the top), and the ground's from below (its albedo times the
//   sun's and the sky's light, or the sky below the horizon), occluded toward the top.
// - In-scattering per step uses the energy-conserving analytic integral of Hillaire,
//   "Physically Based Sky, Atmosphere and Cloud Rendering in Frostbite" (SIGGRAPH 2016):
//   T * S * (1 - exp(-sigma_t * dt)) / sigma_t * sigma_s; the report's Riemann sum
//   (S * sigma_s * dt) is kept behind `energy_conserving = 0`.
// - Sky: a gradient, a constant, or the physical atmosphere's sky-view table (atmosphere.rs);
//   aerial perspective L * T_air + sky * (1 - T_air) on clouds and solids, T_air through an
//   exponential Rayleigh + Mie profile at the path's mean altitude.
// - Empty-space skipping (the report's idea 4.2): a coarse grid of the maximum density lets
//   the march jump over empty cells to the next sample of its own fixed lattice, so the
//   samples it does take are exactly those of the plain march. Early termination once the
//   transmittance falls below `transmittance_cutoff`.
// - Three fragment passes:
//   fs_march     marches at the cloud-buffer resolution (a fraction of the output), or, with
//                temporal reprojection, one pixel of every n x n block in Bayer order
//                (Schneider 2015 renders 1/16 of the pixels per frame); blue-noise ray jitter.
//   fs_resolve   temporal reprojection: fresh pixels are taken as marched, the others are
//                fetched from the history at their previous screen position (camera and cloud
//                motion) and clamped to the range of the fresh neighbours (Karis, "High
//                Quality Temporal Supersampling", SIGGRAPH 2014) to hold ghosting down.
//   fs_composite full resolution: lights the solids (Lambert + ambient, cloud shadows from
//                the light volume or a light march, the report's section 4.1) or draws the
//                sky, and adds the clouds, upsampled with depth-aware weights (bilateral
//                upsampling) so that cloud edges stay sharp against solids:
//                final = surface * transmittance + in-scattered light.
//   fs_accumulate a still view below the output size (temporal.rs): the rays move inside
//                their cloud pixel from one accumulation sample to the next (the R2 sequence),
//                and each output pixel averages the samples that fall inside it, with the
//                upsampled clouds as the prior where it has few (temporal super-resolution
//                after Yang et al., "Amortized Supersampling", 2009, and Karis 2014), so that a
//                still view converges to the output resolution's image.
// - The volume may be drifted by `volume_offset` (wind since it was generated): the march
//   runs in volume space, p - volume_offset.
// - The sky-wide cloud layers (LAYER, the default domain): cloud_layer.wgsl's density over a
//   curved planet, marched per layer with steps growing with distance (see march_layers).
// The CloudPass module is common.wgsl and five files, concatenated in this order:
//   cloud.wgsl            the uniforms, the override switches, the bindings of group 0 and the
//                         helpers every entry point shares (this file);
//   cloud_layer.wgsl      the cloud layers' density, light march and bindings 12 to 17;
//   cloud_light.wgsl      lights, optical depth, solid shadows, the sky, the phase function and
//                         the multiple-scattering model;
//   cloud_march.wgsl      the view-ray march and fs_march;
//   cloud_composite.wgsl  fs_resolve and fs_composite, and their bindings of group 1.
// Requires common.wgsl.

const MAX_LIGHTS: u32 = 8u;

// Twin of `GpuLight` in crates/cloudscape/src/cloud/uniforms.rs.
struct GpuLight {
    // xyz: unit direction toward the light (directional) or position in meters (point).
    // w: 0 = directional, 1 = point.
    vector: vec4<f32>,
    // rgb: linear color times intensity. Directional: irradiance on a plane facing the light.
    // Point: radiant intensity (divided by the squared distance).
    // w: channel of the light volume that holds this light's optical depth, or -1.
    radiance: vec4<f32>,
}

// Twin of `CloudUniforms` in crates/cloudscape/src/cloud/uniforms.rs.
struct CloudUniforms {
    inv_view_proj: mat4x4<f32>,
    // Clip space to camera-relative points (the view rays; uniforms.rs).
    inv_view_proj_camera: mat4x4<f32>,
    // World to the sun's shadow-map clip space (see ShadowPass).
    shadow_view_proj: mat4x4<f32>,
    // The previous frame's world to clip (temporal reprojection).
    prev_view_proj: mat4x4<f32>,
    camera_pos: vec4<f32>,
    domain_min: vec4<f32>,
    domain_max: vec4<f32>,
    // xyz: drift of the volume's contents in meters (wind since the volume was generated).
    volume_offset: vec4<f32>,
    // xyz: how far the clouds moved since the previous frame, meters.
    cloud_motion: vec4<f32>,
    sky_zenith: vec4<f32>,
    sky_horizon: vec4<f32>,
    sky_ground: vec4<f32>,
    // Ambient radiance from above (the sky) and from below (the ground), times
    // ambient_strength.
    ambient: vec4<f32>,
    ground_ambient: vec4<f32>,
    // The ground's reflection of the directional lights, before the clouds' shadow (rgb), w:
    // the ground's height (world y).
    ground_sun: vec4<f32>,
    // Output: width, height, 1 / width, 1 / height.
    viewport: vec4<f32>,
    // Cloud buffer (the march resolution): width, height, 1 / width, 1 / height.
    cloud_viewport: vec4<f32>,
    // Aerial perspective: sea-level Rayleigh / Mie extinction (rgb, 1/m), w: scale height (m).
    air_rayleigh: vec4<f32>,
    air_mie: vec4<f32>,
    lights: array<GpuLight, 8>,
    light_count: u32,
    primary_steps: u32,
    light_steps: u32,
    // 0 = G-buffer, 1 = host (the HOST_SURFACE switch, for inspection).
    surface_mode: u32,
    debug_view: u32,
    energy_conserving: u32,
    draw_sky: u32,
    // Index of the light that has the shadow map, or NO_SHADOW.
    shadow_light: u32,
    // x: n of the n x n temporal subset (1 = off); yz: this frame's pixel within the block;
    // w: HISTORY_* flags.
    temporal: vec4<u32>,
    // The pipeline's LIGHT_VOLUME and SKIPPING switches, for inspection (the shader branches on
    // the override constants).
    use_light_volume: u32,
    use_skipping: u32,
    // Edge of a max-grid cell in voxels.
    grid_cell: u32,
    // The light whose cloud shadow darkens ground_sun (the first directional one), or NO_SHADOW.
    ground_light: u32,
    cloud_absorption: f32,
    light_absorption: f32,
    forward_scattering: f32,
    jitter: f32,
    light_march_distance: f32,
    background_depth: f32,
    sun_disk_cos: f32,
    sun_disk_intensity: f32,
    host_shadow: f32,
    transmittance_cutoff: f32,
    // Size of one shadow-map texel in uv units.
    shadow_texel: f32,
    // Height fraction of the density slice view.
    slice_height: f32,
    albedo: f32,
    back_scattering: f32,
    lobe_blend: f32,
    powder: f32,
    ambient_occlusion: f32,
    ms_octaves: u32,
    ms_contribution: f32,
    ms_extinction: f32,
    ms_eccentricity: f32,
    // 1: the sky is the atmosphere's sky-view table; 0: the gradient (the pipeline's ATMOSPHERE
    // switch, for inspection).
    sky_model: u32,
    // Altitude above sea level of world y = 0, meters.
    air_altitude: f32,
    // Texels of the light volume in use per axis (the texture is allocated larger).
    light_volume_x: f32,
    light_volume_y: f32,
    light_volume_z: f32,
    // The composite's display output's exposure (fs_composite_display; whether it applies the
    // sRGB curve is ENCODE_SRGB).
    exposure: f32,
    _pad_display: u32,
    // Octave o's extinction is ms_extinction^o times ms_extinction_scale[o / 4][o % 4], its
    // scattering ms_contribution^o times ms_contribution_scale (the medium's similarity
    // scaling, `MultipleScattering::octave_scales`).
    ms_extinction_scale: array<vec4<f32>, 2>,
    ms_contribution_scale: array<vec4<f32>, 2>,
    // A still view's accumulation (crates/cloudscape/src/cloud/temporal.rs): x the weight of
    // this frame's samples in the history (1 = replace), y the shift of the step jitter, zw
    // the rays' offset from their cloud pixel's center (cloud pixels, in [-0.5, 0.5)).
    accumulation: vec4<f32>,
    // The march target's layout (`MarchStrips` in crates/cloudscape/src/cloud/mod.rs): the
    // march grid's columns in strips of x columns, strip s at target column s * y (x = y: the
    // grid as it is).
    march_strips: vec4<u32>,
}

// Pipeline-overridable switches: each CloudPass pipeline is compiled for one combination, so
// the code of the features not in use is not in the shader at all. (Software rasterizers such
// as lavapipe run both sides of a branch with the lanes masked, so a runtime switch would
// still pay for the code it skips: the light march behind the light volume, the PCF taps of an
// absent shadow map, the host-mode and slice paths of the composite.)
// The light volume holds the directional lights' optical depth (else: a light march).
override LIGHT_VOLUME: bool = false;
// Empty-space skipping over the max-density grid.
override SKIPPING: bool = false;
// A shadow map of the solids is bound for light `shadow_light`.
override SHADOW_MAP: bool = false;
// Some light is a point light, or a directional light beyond the light volume's four channels.
override MARCHED_LIGHTS: bool = true;
// The surface is the host's color (else the G-buffer).
override HOST_SURFACE: bool = false;
// The composite shows DebugView::DensitySlice.
override SLICE_VIEW: bool = false;
// The cloud buffer is smaller than the output: depth-aware upsampling (else a plain load).
override UPSAMPLE: bool = false;
// More than one multiple-scattering octave (else the plain single-scattering march).
override MULTIPLE_SCATTERING: bool = false;
// Multiple scattering from the diffusion solve's fluence volume (cloud_diffusion.wgsl).
override MS_DIFFUSION: bool = false;
// The sky is the atmosphere's sky-view table, with aerial perspective (else the gradient).
override ATMOSPHERE: bool = false;
// The clouds are the sky-wide layers of cloud_layer.wgsl (else the density box).
override LAYER: bool = false;
// The G-buffer composite in two draws, each shading only its pixels (the early depth test
// against the G-buffer's depth skips the others; `if` would not): the background's (the sky,
// and with the layers the planet's ground beyond the solids), or the solids'. Over the layers
// the background's draw is split again by the planet's horizon (cloud/horizon.rs): rows that
// see only the sky (SKY_ONLY) or only the ground (GROUND_ONLY, which the host guarantees), each
// drawn under a scissor, and the full background shader for the rows the horizon crosses.
override BACKGROUND_ONLY: bool = false;
override SOLIDS_ONLY: bool = false;
override SKY_ONLY: bool = false;
override GROUND_ONLY: bool = false;
// The display output's target does not encode sRGB itself (not *-srgb): fs_composite_display
// applies the curve (its three pow cost 4-6% of a frame on lavapipe as a runtime branch,
// whose body ran on every pixel even for an sRGB target).
override ENCODE_SRGB: bool = false;
// The lights in use (at most MAX_LIGHTS): the loops over them (the march's samples, the solids'
// shading, the sun disks) get a trip count the compiler knows. With the count a uniform, this
// Mesa's loop control and the lights' loads through a dynamic index cost 7% of a 640x360
// interactive frame in the composite and 2-5% in the march (one light, paired frames).
override LIGHT_COUNT: u32 = 0u;

const NO_SHADOW: u32 = 0xffffffffu;

const DEBUG_DENSITY: u32 = 1u;
const DEBUG_TRANSMITTANCE: u32 = 2u;
const DEBUG_STEPS: u32 = 3u;

// The history holds last frame's clouds.
const HISTORY_VALID: u32 = 1u;
// Nothing moved since the last frame: the history is exact where it was marched.
const HISTORY_STILL: u32 = 2u;
// fs_accumulate starts over: the output-resolution history is empty.
const ACCUMULATION_RESET: u32 = 4u;

// Cloud distance stored for pixels without clouds, and surface distance of the background.
const FAR: f32 = 1.0e8;

@group(0) @binding(0) var<uniform> u: CloudUniforms;
// The same block again, read wherever an `if` condition or a loop bound depends on nothing but
// parameters (and constants): `u_cf.primary_steps`, never `u.primary_steps`, in a loop bound.
// On lavapipe it is a read-only storage buffer (gpu::split_params_source): Mesa 22.3 inlines
// uniform values that such conditions read, recompiling the shader at every draw, while
// storage buffers are never inlined; and the values the arithmetic reads stay in the uniform
// buffer, about twice as fast to load there as from storage (issue 17). Elsewhere both are
// uniform buffers.
@group(0) @binding(19) var<uniform> u_cf: CloudUniforms;
@group(0) @binding(1) var density_tex: texture_3d<f32>;
@group(0) @binding(2) var density_sampler: sampler;
// G-buffer mode: linear albedo. Host mode: the host's linear color.
@group(0) @binding(3) var color_tex: texture_2d<f32>;
// G-buffer mode: layer 0 the world normal, layer 1 the emitted radiance (unread in host mode).
@group(0) @binding(4) var normal_tex: texture_2d_array<f32>;
// Depth, bound as an unfilterable float texture (WebGPU allows it for depth formats), which
// every backend can load from, the GL one included.
@group(0) @binding(5) var depth_tex: texture_2d<f32>;
@group(0) @binding(6) var shadow_map: texture_depth_2d;
@group(0) @binding(7) var shadow_sampler: sampler_comparison;
// Optical depth toward up to four directional lights (one per channel), over the domain.
@group(0) @binding(8) var light_volume: texture_3d<f32>;
// Maximum density of each cell of `grid_cell`^3 voxels, with a one-voxel margin.
@group(0) @binding(9) var max_grid: texture_3d<f32>;
// Blue noise in [0, 1), tiled over the screen (void and cluster, see cloud.rs).
@group(0) @binding(10) var blue_noise: texture_2d<f32>;
// The atmosphere's radiance by world azimuth (x) and elevation (y, packed toward the horizon).
@group(0) @binding(11) var sky_table: texture_2d<f32>;
// Bindings 12 to 17: the cloud layers (cloud_layer.wgsl). The layers' optical depth toward the
// sun over a camera-following square (layer_shadow.wgsl).
@group(0) @binding(18) var layer_shadow: texture_2d<f32>;
// The diffusion solve's in-scattered radiance of every order above the first per unit
// scattering coefficient, one directional light (irradiance 1) per channel, over the domain
// (cloud_diffusion.wgsl; a placeholder unless MS_DIFFUSION). In the march's own group 2: group
// 0 and the composite's group 1 hold WebGPU's limit of 16 sampled textures per stage.
@group(2) @binding(0) var ms_fluence: texture_3d<f32>;
// Its forward lobe's mean cosine per light (the same layout; cloud_diffusion.wgsl).
@group(2) @binding(1) var ms_lobe: texture_3d<f32>;

// The diffusing light's in-scattering toward a view ray at cosine mu to the light, relative to
// isotropic: a von Mises-Fisher lobe of mean cosine a, normalized over the sphere
// (cloud_diffusion.wgsl).
fn diffusion_lobe(mean_cosine: f32, mu: f32) -> f32 {
    let a = clamp(mean_cosine, 0.0, 0.95);
    let kappa = a * (3.0 - a * a) / (1.0 - a * a);
    return select(2.0 * kappa * exp(kappa * (mu - 1.0)) / (1.0 - exp(-2.0 * kappa)), 1.0, kappa < 1.0e-3);
}

// The in-scattering of once-scattered light toward a view ray at cosine mu to the light,
// relative to isotropic: the phase function convolved with itself (the once-scattered
// radiance is distributed as the phase function about the light, and scatters by it again).
// Henyey-Greenstein lobes convolve to nearly a lobe of the product of their eccentricities
// (exact in the first moment; at g = 0.85 both give 1.78 / sr toward the light), so the
// dual lobe's square expands into three.
fn fresh_lobe(mu: f32) -> f32 {
    let gf = u.forward_scattering;
    let gb = u.back_scattering;
    let b = u.lobe_blend;
    let a = 1.0 - b;
    return 4.0 * PI * (a * a * henyey_greenstein(mu, gf * gf) + 2.0 * a * b * henyey_greenstein(mu, gf * gb)
        + b * b * henyey_greenstein(mu, gb * gb));
}


@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_position(vi);
}

// The fullscreen triangle on the far plane (depth 1, the G-buffer's background), for the
// composite's depth-tested draws (BACKGROUND_ONLY: LessEqual, SOLIDS_ONLY: Greater).
@vertex
fn vs_far(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    let p = fullscreen_position(vi);
    return vec4<f32>(p.xy, 1.0, 1.0);
}

// The unit view ray through NDC point ndc, from camera-relative points (no cancellation
// against the camera's position).
fn view_ray(ndc: vec2<f32>) -> vec3<f32> {
    let h = u.inv_view_proj_camera * vec4<f32>(ndc, 0.5, 1.0);
    return normalize(h.xyz / h.w);
}

fn unproject(ndc: vec2<f32>, depth: f32) -> vec3<f32> {
    let h = u.inv_view_proj * vec4<f32>(ndc, depth, 1.0);
    return h.xyz / h.w;
}

// Volume-space position (p - volume_offset) to texture coordinates.
fn volume_uvw(q: vec3<f32>) -> vec3<f32> {
    return (q - u.domain_min.xyz) / (u.domain_max.xyz - u.domain_min.xyz);
}

fn sample_density(q: vec3<f32>) -> f32 {
    return textureSampleLevel(density_tex, density_sampler, volume_uvw(q), 0.0).r;
}

// The step jitter of pixel `pix`, shifted for each sample of a still view's accumulation.
fn blue_noise_at(pix: vec2<u32>) -> f32 {
    let size = textureDimensions(blue_noise);
    return fract(textureLoad(blue_noise, vec2<i32>(pix % size), 0).r + u.accumulation.y);
}

fn heatmap(x: f32) -> vec3<f32> {
    let t = saturate(x);
    return saturate(vec3<f32>(1.5 - abs(4.0 * t - 3.0), 1.5 - abs(4.0 * t - 2.0), 1.5 - abs(4.0 * t - 1.0)));
}

// Distance from the camera to the surface seen through output pixel `pix` (FAR for the
// background), and the surface point.
struct Surface {
    t: f32,
    pos: vec3<f32>,
    background: bool,
}

fn surface_at(pix: vec2<i32>, ndc: vec2<f32>) -> Surface {
    var s: Surface;
    let depth = textureLoad(depth_tex, pix, 0).r;
    s.background = depth == u.background_depth;
    s.t = FAR;
    s.pos = vec3<f32>(0.0);
    if !s.background {
        s.pos = unproject(ndc, depth);
        s.t = length(s.pos - u.camera_pos.xyz);
    }
    return s;
}

// The march target's texel that holds march-grid cell `block` (see `march_strips`).
fn march_texel(block: vec2<i32>) -> vec2<i32> {
    let w = i32(u.march_strips.x);
    let s = block.x / w;
    return vec2<i32>(s * i32(u.march_strips.y) + block.x - s * w, block.y);
}

// The march-grid cell that the march target's texel `texel` holds.
fn march_block(texel: vec2<u32>) -> vec2<u32> {
    let s = texel.x / u.march_strips.y;
    return vec2<u32>(s * u.march_strips.x + texel.x - s * u.march_strips.y, texel.y);
}

// NDC of a point given in pixels of a target of size `size` (pixel centers at +0.5).
fn ndc_of(xy: vec2<f32>, inv_size: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(xy.x * inv_size.x * 2.0 - 1.0, 1.0 - xy.y * inv_size.y * 2.0);
}

// The output pixel under the center of cloud-buffer pixel `cp`.
fn output_pixel(cp: vec2<u32>) -> vec2<i32> {
    return output_pixel_at(vec2<f32>(cp) + 0.5);
}

// The output pixel under position `xy` of the cloud buffer (pixel units).
fn output_pixel_at(xy: vec2<f32>) -> vec2<i32> {
    let o = xy * u.viewport.xy * u.cloud_viewport.zw;
    return clamp(vec2<i32>(o), vec2<i32>(0), vec2<i32>(u.viewport.xy) - 1);
}

struct CloudOut {
    @location(0) color: vec4<f32>,
    @location(1) aux: vec4<f32>,
}

fn encode_distance(t: f32) -> f32 {
    return log2(clamp(t, 1.0, FAR));
}

fn decode_distance(x: f32) -> f32 {
    return exp2(x);
}

fn aux_of(surface_t: f32, cloud_t: f32) -> vec4<f32> {
    return vec4<f32>(encode_distance(surface_t), encode_distance(cloud_t), 0.0, 0.0);
}
