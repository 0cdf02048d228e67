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
// - Ambient: isotropic in-scattering of the sky's ambient radiance, occluded with height
//   (1 - ambient_occlusion at the bottom of the domain, 1 at the top).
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
// - The volume may be drifted by `volume_offset` (wind since it was generated): the march
//   runs in volume space, p - volume_offset.
// Requires common.wgsl.

const MAX_LIGHTS: u32 = 8u;

// Twin of `GpuLight` in crates/cloudscape/src/cloud.rs.
struct GpuLight {
    // xyz: unit direction toward the light (directional) or position in meters (point).
    // w: 0 = directional, 1 = point.
    vector: vec4<f32>,
    // rgb: linear color times intensity. Directional: irradiance on a plane facing the light.
    // Point: radiant intensity (divided by the squared distance).
    // w: channel of the light volume that holds this light's optical depth, or -1.
    radiance: vec4<f32>,
}

// Twin of `CloudUniforms` in crates/cloudscape/src/cloud.rs.
struct CloudUniforms {
    inv_view_proj: mat4x4<f32>,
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
    ambient: vec4<f32>,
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
    _pad0: u32,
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
    _pad1: u32,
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
// The sky is the atmosphere's sky-view table, with aerial perspective (else the gradient).
override ATMOSPHERE: bool = false;

const NO_SHADOW: u32 = 0xffffffffu;

const DEBUG_DENSITY: u32 = 1u;
const DEBUG_TRANSMITTANCE: u32 = 2u;
const DEBUG_STEPS: u32 = 3u;

// The history holds last frame's clouds.
const HISTORY_VALID: u32 = 1u;
// Nothing moved since the last frame: the history is exact where it was marched.
const HISTORY_STILL: u32 = 2u;

// Cloud distance stored for pixels without clouds, and surface distance of the background.
const FAR: f32 = 1.0e8;

@group(0) @binding(0) var<uniform> u: CloudUniforms;
@group(0) @binding(1) var density_tex: texture_3d<f32>;
@group(0) @binding(2) var density_sampler: sampler;
// G-buffer mode: linear albedo. Host mode: the host's linear color.
@group(0) @binding(3) var color_tex: texture_2d<f32>;
@group(0) @binding(4) var normal_tex: texture_2d<f32>;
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

// fs_resolve: this frame's marched pixels and the history. fs_composite: the clouds.
// color: rgb = in-scattered light, a = transmittance. aux: x = distance to the surface,
// y = transmittance-weighted distance to the clouds (FAR without clouds), both as log2 of
// meters (rgba16float everywhere, the GL backend included, keeps about 1% precision).
@group(1) @binding(0) var fresh_color: texture_2d<f32>;
@group(1) @binding(1) var fresh_aux: texture_2d<f32>;
@group(1) @binding(2) var history_color: texture_2d<f32>;
@group(1) @binding(3) var history_aux: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_position(vi);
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

fn blue_noise_at(pix: vec2<u32>) -> f32 {
    let size = textureDimensions(blue_noise);
    return textureLoad(blue_noise, vec2<i32>(pix % size), 0).r;
}

struct LightSample {
    dir: vec3<f32>,
    radiance: vec3<f32>,
    max_dist: f32,
    channel: i32,
}

// Light `i` seen from the volume-space point q.
fn light_at(i: u32, q: vec3<f32>) -> LightSample {
    let light = u.lights[i];
    var s: LightSample;
    s.channel = i32(light.radiance.w);
    if light.vector.w < 0.5 {
        s.dir = light.vector.xyz;
        s.radiance = light.radiance.rgb;
        s.max_dist = INF;
    } else {
        let to_light = light.vector.xyz - (q + u.volume_offset.xyz);
        let d2 = max(dot(to_light, to_light), 1.0e-4);
        let d = sqrt(d2);
        s.dir = to_light / d;
        s.radiance = light.radiance.rgb / d2;
        s.max_dist = d;
        s.channel = -1;
    }
    return s;
}

// Optical depth (integral of density, before the absorption factor) from q toward a light,
// over the part of the ray inside the domain, at most `light_march_distance` long.
fn light_optical_depth(q: vec3<f32>, dir: vec3<f32>, max_dist: f32) -> f32 {
    let r = ray_box(q, dir, u.domain_min.xyz, u.domain_max.xyz);
    let t0 = max(r.x, 0.0);
    let t1 = min(min(r.y, max_dist), t0 + u.light_march_distance);
    if t1 <= t0 || u.light_steps == 0u {
        return 0.0;
    }
    let dt = (t1 - t0) / f32(u.light_steps);
    var sum = 0.0;
    for (var j = 0u; j < u.light_steps; j++) {
        sum += sample_density(q + dir * (t0 + (f32(j) + 0.5) * dt));
    }
    return sum * dt;
}

// The same optical depth, from the light volume when it holds this light: points outside
// the domain look it up where their light ray enters the domain.
fn optical_depth(l: LightSample, q: vec3<f32>) -> f32 {
    if !LIGHT_VOLUME {
        return light_optical_depth(q, l.dir, l.max_dist);
    }
    if MARCHED_LIGHTS && l.channel < 0 {
        return light_optical_depth(q, l.dir, l.max_dist);
    }
    let r = ray_box(q, l.dir, u.domain_min.xyz, u.domain_max.xyz);
    if r.y <= max(r.x, 0.0) {
        return 0.0;
    }
    let entry = q + l.dir * max(r.x, 0.0);
    let od = textureSampleLevel(light_volume, density_sampler, volume_uvw(entry), 0.0);
    return od[l.channel];
}

// Fraction of light `i` that solids let through to the world point p (1 = lit), from the
// shadow map, with `taps` x `taps` percentage-closer filtering on top of the hardware's 2x2.
fn solid_visibility(i: u32, p: vec3<f32>, taps: i32) -> f32 {
    if !SHADOW_MAP || i != u.shadow_light {
        return 1.0;
    }
    let c = u.shadow_view_proj * vec4<f32>(p, 1.0);
    let ndc = c.xyz / c.w;
    let uv = vec2<f32>(ndc.x * 0.5 + 0.5, 0.5 - ndc.y * 0.5);
    if any(uv < vec2<f32>(0.0)) || any(uv > vec2<f32>(1.0)) || ndc.z < 0.0 {
        return 1.0;
    }
    let z = min(ndc.z, 1.0) - 1.0e-4;
    var sum = 0.0;
    let half = f32(taps - 1) * 0.5;
    for (var y = 0; y < taps; y++) {
        for (var x = 0; x < taps; x++) {
            let o = (vec2<f32>(f32(x), f32(y)) - half) * u.shadow_texel;
            sum += textureSampleCompareLevel(shadow_map, shadow_sampler, uv + o, z);
        }
    }
    return sum / f32(taps * taps);
}

// The sky's radiance toward rd, without the sun disk.
fn sky_light(rd: vec3<f32>) -> vec3<f32> {
    if ATMOSPHERE {
        // atmosphere.rs: sky_direction() inverted.
        let az = atan2(rd.z, rd.x);
        let el = asin(clamp(rd.y, -1.0, 1.0));
        let s = sign(el) * sqrt(abs(el) / (0.5 * PI));
        let uv = vec2<f32>((az + PI) / (2.0 * PI), 0.5 + 0.5 * s);
        return textureSampleLevel(sky_table, density_sampler, uv, 0.0).rgb;
    }
    if rd.y >= 0.0 {
        return mix(u.sky_horizon.rgb, u.sky_zenith.rgb, sqrt(rd.y));
    }
    return mix(u.sky_horizon.rgb, u.sky_ground.rgb, saturate(-rd.y * 8.0));
}

// Transmittance of the air between world points a and b (1 without aerial perspective).
fn air_transmittance(a: vec3<f32>, b: vec3<f32>) -> vec3<f32> {
    let h = max(0.5 * (a.y + b.y) + u.air_altitude, 0.0);
    let sigma = u.air_rayleigh.rgb * exp(-h / u.air_rayleigh.w) + u.air_mie.rgb * exp(-h / u.air_mie.w);
    return exp(-sigma * distance(a, b));
}

// The background: the sky and the sun disks.
fn sky_radiance(rd: vec3<f32>) -> vec3<f32> {
    var c = sky_light(rd);
    for (var i = 0u; i < min(u.light_count, MAX_LIGHTS); i++) {
        let light = u.lights[i];
        if light.vector.w < 0.5 && dot(rd, light.vector.xyz) > u.sun_disk_cos {
            c += light.radiance.rgb * u.sun_disk_intensity;
        }
    }
    return c;
}

// Lambert diffuse from every light, shadowed by the clouds (light volume or light march),
// plus ambient sky light.
fn shade_surface(p: vec3<f32>, n: vec3<f32>, albedo: vec3<f32>) -> vec3<f32> {
    var c = albedo * u.ambient.rgb;
    let q = p - u.volume_offset.xyz;
    for (var i = 0u; i < min(u.light_count, MAX_LIGHTS); i++) {
        let l = light_at(i, q);
        let ndl = dot(n, l.dir);
        if ndl > 0.0 {
            let od = optical_depth(l, q);
            let solid = solid_visibility(i, p + n * 0.05, 3);
            c += albedo / PI * l.radiance * ndl * exp(-od * u.light_absorption) * solid;
        }
    }
    return c;
}

// Dual-lobe Henyey-Greenstein phase with both eccentricities scaled by `scale`.
fn phase(cos_theta: f32, scale: f32) -> f32 {
    let forward = henyey_greenstein(cos_theta, u.forward_scattering * scale);
    if u.lobe_blend <= 0.0 {
        return forward;
    }
    return mix(forward, henyey_greenstein(cos_theta, u.back_scattering * scale), u.lobe_blend);
}

// Light of octave `o` (factors b^o and c^o given) arriving at a sample through optical depth
// `od` (density integral) toward a light, per unit of the light's radiance, scattered toward
// the viewer: Beer's law times the phase, and the Beer-Powder option.
fn light_response(od: f32, cos_theta: f32, b: f32, c: f32) -> f32 {
    let tau = od * u.light_absorption;
    var r = phase(cos_theta, c) * exp(-b * tau);
    if u.powder > 0.0 {
        r *= mix(1.0, 2.0 * (1.0 - exp(-2.0 * tau)), u.powder);
    }
    return r;
}

const MAX_OCTAVES: u32 = 8u;

struct MarchResult {
    scattered: vec3<f32>,
    transmittance: f32,
    steps: u32,
    // Transmittance-weighted mean distance of the clouds along the ray (FAR when none).
    depth: f32,
}

// The max-grid cell around volume-space point q: whether it is empty, and the distance along
// the ray at which the ray leaves it.
struct Cell {
    empty: bool,
    exit: f32,
}

fn grid_cell(q: vec3<f32>, ro: vec3<f32>, rd: vec3<f32>) -> Cell {
    let dims = vec3<i32>(textureDimensions(max_grid));
    let voxels = vec3<f32>(textureDimensions(density_tex));
    let cell_size = f32(u.grid_cell);
    let cell = clamp(vec3<i32>(floor(volume_uvw(q) * voxels / cell_size)), vec3<i32>(0), dims - 1);
    let size = u.domain_max.xyz - u.domain_min.xyz;
    let cmin = u.domain_min.xyz + vec3<f32>(cell) * cell_size / voxels * size;
    let cmax = u.domain_min.xyz + vec3<f32>(cell + 1) * cell_size / voxels * size;
    var c: Cell;
    c.empty = textureLoad(max_grid, cell, 0).r <= 0.0;
    c.exit = ray_box(ro, rd, cmin, cmax).y;
    return c;
}

// March from the world-space ray origin `ro_world` along rd up to t_max; `noise` in [0, 1)
// places the samples within their steps.
fn march_clouds(ro_world: vec3<f32>, rd: vec3<f32>, t_max: f32, noise: f32) -> MarchResult {
    var result: MarchResult;
    result.scattered = vec3<f32>(0.0);
    result.transmittance = 1.0;
    result.steps = 0u;
    result.depth = FAR;
    let ro = ro_world - u.volume_offset.xyz;
    let r = ray_box(ro, rd, u.domain_min.xyz, u.domain_max.xyz);
    let t_enter = max(r.x, 0.0);
    let t_exit = min(r.y, t_max);
    if t_exit <= t_enter || u.primary_steps == 0u {
        return result;
    }
    let dt = (t_exit - t_enter) / f32(u.primary_steps);
    let offset = mix(0.5, noise, u.jitter);
    let height = u.domain_max.y - u.domain_min.y;
    var transmittance = 1.0;
    // The view-ray transmittance of each multiple-scattering octave >= 1 (octave 0's is
    // `transmittance`).
    var octave_t: array<f32, MAX_OCTAVES>;
    let octaves = select(1u, clamp(u.ms_octaves, 1u, MAX_OCTAVES), MULTIPLE_SCATTERING);
    for (var o = 0u; o < MAX_OCTAVES; o++) {
        octave_t[o] = 1.0;
    }
    var scattered = vec3<f32>(0.0);
    var depth_sum = 0.0;
    var weight_sum = 0.0;
    var i = 0u;
    // End of the occupied grid cell the ray is in: no grid lookups until it leaves it.
    var occupied_until = -1.0;
    loop {
        if i >= u.primary_steps {
            break;
        }
        let t = t_enter + (f32(i) + offset) * dt;
        let q = ro + rd * t;
        if SKIPPING && t >= occupied_until {
            let cell = grid_cell(q, ro, rd);
            if cell.empty {
                // The next sample of the lattice beyond the empty cell.
                let next = ceil((cell.exit - t_enter) / dt - offset);
                i = max(i + 1u, u32(max(next, 0.0)));
                continue;
            }
            occupied_until = cell.exit;
        }
        let density = sample_density(q);
        result.steps += 1u;
        if density > 1.0e-5 {
            let sigma = density * u.cloud_absorption;
            // Ambient sky light, occluded toward the cloud base.
            let v = saturate((q.y - u.domain_min.y) / height);
            let ambient = u.ambient.rgb * mix(1.0 - u.ambient_occlusion, 1.0, v);
            let step_t = exp(-sigma * dt);
            // Octave 0: single scattering of every light, plus the ambient light. Each light's
            // optical depth, radiance (cut by solids) and phase angle are kept for the
            // multiple-scattering octaves.
            var od: array<f32, MAX_LIGHTS>;
            var radiance: array<vec3<f32>, MAX_LIGHTS>;
            var cos_theta: array<f32, MAX_LIGHTS>;
            let lights = min(u.light_count, MAX_LIGHTS);
            var source = ambient;
            for (var k = 0u; k < lights; k++) {
                let l = light_at(k, q);
                let depth = optical_depth(l, q);
                // Solids cut the light shafts.
                let lit = l.radiance * solid_visibility(k, q + u.volume_offset.xyz, 1);
                let cos_k = dot(rd, l.dir);
                source += lit * light_response(depth, cos_k, 1.0, 1.0);
                if MULTIPLE_SCATTERING {
                    od[k] = depth;
                    radiance[k] = lit;
                    cos_theta[k] = cos_k;
                }
            }
            if u.energy_conserving != 0u {
                scattered += transmittance * source * u.albedo * (1.0 - step_t);
            } else {
                scattered += transmittance * source * u.albedo * sigma * dt;
            }
            // Octaves o >= 1: scattering a^o sigma_s, extinction b^o sigma_t along the view and
            // light rays (each octave its own view transmittance), eccentricity c^o g (Wrenninge).
            if MULTIPLE_SCATTERING {
                var a = 1.0;
                var b = 1.0;
                var c = 1.0;
                for (var o = 1u; o < octaves; o++) {
                    a *= u.ms_contribution;
                    b *= u.ms_extinction;
                    c *= u.ms_eccentricity;
                    var octave_source = vec3<f32>(0.0);
                    for (var k = 0u; k < lights; k++) {
                        octave_source += radiance[k] * light_response(od[k], cos_theta[k], b, c);
                    }
                    let x = sigma * b * dt;
                    let step_o = exp(-x);
                    if u.energy_conserving != 0u {
                        // Integral over the step of T(s) a^o sigma_s: T a^o albedo (1 - e^(-x)) / b, with
                        // x = b sigma dt; its series sigma dt (1 - x / 2) where x is tiny (b -> 0).
                        let integral = select((1.0 - step_o) / max(b, 1.0e-12), sigma * dt * (1.0 - 0.5 * x), x < 1.0e-3);
                        scattered += octave_t[o] * octave_source * u.albedo * a * integral;
                    } else {
                        scattered += octave_t[o] * octave_source * u.albedo * a * sigma * dt;
                    }
                    octave_t[o] *= step_o;
                }
            }
            let w = transmittance * (1.0 - step_t);
            depth_sum += w * t;
            weight_sum += w;
            transmittance *= step_t;
            // Done when the most penetrating octave has no light left to add.
            if MULTIPLE_SCATTERING {
                if octave_t[octaves - 1u] < u.transmittance_cutoff {
                    break;
                }
            } else if transmittance < u.transmittance_cutoff {
                break;
            }
        }
        i += 1u;
    }
    result.scattered = scattered;
    result.transmittance = transmittance;
    if weight_sum > 1.0e-4 {
        result.depth = depth_sum / weight_sum;
    }
    return result;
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

// NDC of a point given in pixels of a target of size `size` (pixel centers at +0.5).
fn ndc_of(xy: vec2<f32>, inv_size: vec2<f32>) -> vec2<f32> {
    return vec2<f32>(xy.x * inv_size.x * 2.0 - 1.0, 1.0 - xy.y * inv_size.y * 2.0);
}

// The output pixel under the center of cloud-buffer pixel `cp`.
fn output_pixel(cp: vec2<u32>) -> vec2<i32> {
    let xy = (vec2<f32>(cp) + 0.5) * u.viewport.xy * u.cloud_viewport.zw;
    return min(vec2<i32>(xy), vec2<i32>(u.viewport.xy) - 1);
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

// Marches cloud-buffer pixel `cp`.
fn march_pixel(cp: vec2<u32>) -> CloudOut {
    var out: CloudOut;
    let ndc = ndc_of(vec2<f32>(cp) + 0.5, u.cloud_viewport.zw);
    let ro = u.camera_pos.xyz;
    let rd = normalize(unproject(ndc, 0.5) - ro);
    let s = surface_at(output_pixel(cp), ndc);
    var t_max = INF;
    if !s.background {
        t_max = s.t;
    }
    let m = march_clouds(ro, rd, t_max, blue_noise_at(cp));
    var scattered = m.scattered;
    if ATMOSPHERE && m.depth < FAR {
        // Aerial perspective: the air in front of the clouds dims them and adds its own light
        // where they hide what is behind.
        let air = air_transmittance(ro, ro + rd * m.depth);
        scattered = scattered * air + sky_light(rd) * (1.0 - air) * (1.0 - m.transmittance);
    }
    out.color = vec4<f32>(scattered, m.transmittance);
    if u.debug_view == DEBUG_DENSITY {
        out.color = vec4<f32>(vec3<f32>(1.0 - m.transmittance), 0.0);
    } else if u.debug_view == DEBUG_TRANSMITTANCE {
        out.color = vec4<f32>(vec3<f32>(m.transmittance), 0.0);
    } else if u.debug_view == DEBUG_STEPS {
        let fraction = f32(m.steps) / f32(max(u.primary_steps, 1u));
        out.color = vec4<f32>(heatmap(fraction), fraction);
    }
    out.aux = aux_of(s.t, m.depth);
    return out;
}

// One pixel of each n x n block of the cloud buffer (all of them when n = 1).
@fragment
fn fs_march(@builtin(position) frag: vec4<f32>) -> CloudOut {
    let n = u.temporal.x;
    let cp = vec2<u32>(frag.xy) * n + u.temporal.yz;
    if any(vec2<f32>(cp) >= u.cloud_viewport.xy) {
        var out: CloudOut;
        out.color = vec4<f32>(0.0, 0.0, 0.0, 1.0);
        out.aux = aux_of(FAR, FAR);
        return out;
    }
    return march_pixel(cp);
}

fn fresh_max() -> vec2<i32> {
    let n = u.temporal.x;
    return vec2<i32>((vec2<u32>(u.cloud_viewport.xy) + n - 1u - u.temporal.yz) / n) - 1;
}

// Bilinear fetch from the history buffer at cloud-buffer position xy (pixel units); the
// history is allocated at the output size and used in part.
fn history_bilinear(xy: vec2<f32>) -> vec4<f32> {
    let full = vec2<f32>(textureDimensions(history_color));
    let p = clamp(xy, vec2<f32>(0.5), u.cloud_viewport.xy - 0.5);
    return textureSampleLevel(history_color, density_sampler, p / full, 0.0);
}

// Temporal reprojection at the cloud-buffer resolution.
@fragment
fn fs_resolve(@builtin(position) frag: vec4<f32>) -> CloudOut {
    var out: CloudOut;
    let cp = vec2<u32>(frag.xy);
    let n = u.temporal.x;
    let block = cp / n;
    let fresh_hi = fresh_max();
    if all(cp % n == u.temporal.yz) {
        // Marched this frame.
        out.color = textureLoad(fresh_color, vec2<i32>(block), 0);
        out.aux = textureLoad(fresh_aux, vec2<i32>(block), 0);
        return out;
    }
    let flags = u.temporal.w;
    let ndc = ndc_of(vec2<f32>(cp) + 0.5, u.cloud_viewport.zw);
    let s = surface_at(output_pixel(cp), ndc);
    if (flags & HISTORY_STILL) != 0u {
        out.color = textureLoad(history_color, vec2<i32>(cp), 0);
        out.aux = vec4<f32>(encode_distance(s.t), textureLoad(history_aux, vec2<i32>(cp), 0).y, 0.0, 0.0);
        return out;
    }
    // Range of the four marched neighbours around this pixel for clamping, and the nearest
    // one's cloud distance for reprojecting.
    let center = min(vec2<i32>(block), fresh_hi);
    let side = select(vec2<i32>(-1), vec2<i32>(1), cp % n > u.temporal.yz);
    var lo = vec4<f32>(1.0e30);
    var hi = vec4<f32>(-1.0e30);
    for (var k = 0; k < 4; k++) {
        let o = vec2<i32>(k & 1, k >> 1u) * side;
        let c = textureLoad(fresh_color, clamp(center + o, vec2<i32>(0), fresh_hi), 0);
        lo = min(lo, c);
        hi = max(hi, c);
    }
    let nearest = textureLoad(fresh_color, center, 0);
    let cloud_t = decode_distance(textureLoad(fresh_aux, center, 0).y);
    if (flags & HISTORY_VALID) == 0u {
        out.color = nearest;
        out.aux = aux_of(s.t, cloud_t);
        return out;
    }
    let ro = u.camera_pos.xyz;
    let rd = normalize(unproject(ndc, 0.5) - ro);
    // Reproject the clouds' point, or the surface where the ray sees no cloud.
    let t = min(min(cloud_t, s.t), FAR * 0.5);
    let world = ro + rd * t - u.cloud_motion.xyz;
    let clip = u.prev_view_proj * vec4<f32>(world, 1.0);
    let prev_ndc = clip.xy / clip.w;
    let prev_xy = vec2<f32>(prev_ndc.x * 0.5 + 0.5, 0.5 - prev_ndc.y * 0.5) * u.cloud_viewport.xy;
    if clip.w <= 0.0 || any(prev_xy < vec2<f32>(0.0)) || any(prev_xy > u.cloud_viewport.xy) {
        out.color = nearest;
        out.aux = aux_of(s.t, cloud_t);
        return out;
    }
    let history = history_bilinear(prev_xy);
    out.color = clamp(history, lo, hi);
    out.aux = aux_of(s.t, cloud_t);
    return out;
}

// Depth-aware upsampling of the cloud buffer to output pixel `pix` whose surface lies at
// distance t: bilinear weights where the four nearest cloud texels see the same surface (log2
// distances within 0.05, about 3.5%); at depth edges, bilinear weights times a weight that
// falls with the difference of the surface distances, or the closest-depth texel when none
// matches. One gather and four loads either way (both paths run on SIMD rasterizers).
fn upsample_clouds(pix: vec2<i32>, t: f32) -> vec4<f32> {
    if !UPSAMPLE {
        return textureLoad(fresh_color, pix, 0);
    }
    let full = vec2<f32>(textureDimensions(fresh_color));
    let p = (vec2<f32>(pix) + 0.5) * u.cloud_viewport.xy * u.viewport.zw;
    let pc = clamp(p, vec2<f32>(0.5), u.cloud_viewport.xy - 0.5);
    // Surface distances of the 2 x 2 texels, in gather order (-,+) (+,+) (+,-) (-,-).
    let d = textureGather(0, fresh_aux, density_sampler, pc / full);
    let diff = abs(d - vec4<f32>(encode_distance(t)));
    let edge = any(diff >= vec4<f32>(0.05));
    let q = pc - 0.5;
    let i = vec2<i32>(floor(q));
    let f = q - floor(q);
    let hi = vec2<i32>(u.cloud_viewport.xy) - 1;
    let offsets = array<vec2<i32>, 4>(vec2<i32>(0, 1), vec2<i32>(1, 1), vec2<i32>(1, 0), vec2<i32>(0, 0));
    var sum = vec4<f32>(0.0);
    var wsum = 0.0;
    var best = vec4<f32>(0.0, 0.0, 0.0, 1.0);
    var best_diff = 1.0e30;
    for (var k = 0; k < 4; k++) {
        let o = offsets[k];
        let color = textureLoad(fresh_color, clamp(i + o, vec2<i32>(0), hi), 0);
        var w = select(1.0 - f.x, f.x, o.x == 1) * select(1.0 - f.y, f.y, o.y == 1);
        if edge {
            w = w / (1.0e-3 + diff[k] * diff[k] * 100.0);
        }
        sum += color * w;
        wsum += w;
        if diff[k] < best_diff {
            best_diff = diff[k];
            best = color;
        }
    }
    if edge && best_diff > 0.1 {
        // No texel sees the same surface: take the closest one rather than a blend.
        return best;
    }
    return sum / max(wsum, 1.0e-8);
}

@fragment
fn fs_composite(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let pix = vec2<i32>(frag.xy);
    let ndc = ndc_of(frag.xy, u.viewport.zw);
    let ro = u.camera_pos.xyz;
    let rd = normalize(unproject(ndc, 0.5) - ro);

    if SLICE_VIEW {
        let uvw = vec3<f32>(frag.x * u.viewport.z, u.slice_height, frag.y * u.viewport.w);
        let d = textureSampleLevel(density_tex, density_sampler, uvw, 0.0).r;
        return vec4<f32>(vec3<f32>(d), 1.0);
    }
    let s = surface_at(pix, ndc);
    let clouds = upsample_clouds(pix, s.t);
    if u.debug_view == DEBUG_DENSITY || u.debug_view == DEBUG_TRANSMITTANCE {
        return vec4<f32>(clouds.rgb, 1.0);
    }
    if u.debug_view == DEBUG_STEPS {
        // Alpha: the samples taken as a fraction of primary_steps.
        return clouds;
    }

    var surface: vec3<f32>;
    if HOST_SURFACE {
        surface = textureLoad(color_tex, pix, 0).rgb;
        if !s.background && u.host_shadow > 0.0 && u.light_count > 0u {
            let q = s.pos - u.volume_offset.xyz;
            let l = light_at(0u, q);
            let od = optical_depth(l, q);
            surface *= mix(1.0, exp(-od * u.light_absorption) * solid_visibility(0u, s.pos, 3), u.host_shadow);
        }
    } else if s.background {
        if u.draw_sky != 0u {
            surface = sky_radiance(rd);
        } else {
            surface = vec3<f32>(0.0);
        }
    } else {
        let albedo = textureLoad(color_tex, pix, 0).rgb;
        let n = normalize(textureLoad(normal_tex, pix, 0).xyz);
        surface = shade_surface(s.pos, n, albedo);
        if ATMOSPHERE {
            let air = air_transmittance(ro, s.pos);
            surface = surface * air + sky_light(rd) * (1.0 - air);
        }
    }
    return vec4<f32>(surface * clouds.a + clouds.rgb, 1.0);
}
