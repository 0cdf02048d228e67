// Cloudscape CloudPass: ray-marches the density volume from the camera and composites the
// clouds over the solid surfaces and the sky (the report's section 2.3).
//
// - Camera rays come from the inverse view-projection matrix; surface positions are
//   reconstructed from the depth texture, so the march stops at the first solid.
// - The cloud domain is an axis-aligned box; a ray-box intersection skips the empty space
//   before and after it.
// - Primary march: Beer-Lambert transmittance T *= exp(-sigma * dt), sigma = density * cloud_absorption.
// - Secondary march toward each light (`light_steps` samples, `light_absorption`), scaled by
//   the Henyey-Greenstein phase function with g = forward_scattering.
// - In-scattering per step uses the energy-conserving analytic integral of Hillaire,
//   "Physically Based Sky, Atmosphere and Cloud Rendering in Frostbite" (SIGGRAPH 2016):
//   T * S * (1 - exp(-sigma * dt)) / sigma * sigma_s, with single-scattering albedo 1; the
//   report's Riemann sum (S * sigma * dt) is kept behind `energy_conserving = 0`.
// - Solids (G-buffer mode): Lambert diffuse for every light times the cloud shadow (a light
//   march from the surface point, the report's section 4.1), plus ambient sky light.
// - Final color = surface * transmittance + in-scattered light (the report's formula).
// Requires common.wgsl.

const MAX_LIGHTS: u32 = 8u;

// Twin of `GpuLight` in crates/cloudscape/src/cloud.rs.
struct GpuLight {
    // xyz: unit direction toward the light (directional) or position in meters (point).
    // w: 0 = directional, 1 = point.
    vector: vec4<f32>,
    // rgb: linear color times intensity. Directional: irradiance on a plane facing the light.
    // Point: radiant intensity (divided by the squared distance).
    radiance: vec4<f32>,
}

// Twin of `CloudUniforms` in crates/cloudscape/src/cloud.rs.
struct CloudUniforms {
    inv_view_proj: mat4x4<f32>,
    // World to the sun's shadow-map clip space (see ShadowPass).
    shadow_view_proj: mat4x4<f32>,
    camera_pos: vec4<f32>,
    domain_min: vec4<f32>,
    domain_max: vec4<f32>,
    sky_zenith: vec4<f32>,
    sky_horizon: vec4<f32>,
    sky_ground: vec4<f32>,
    ambient: vec4<f32>,
    viewport: vec4<f32>,
    lights: array<GpuLight, 8>,
    light_count: u32,
    primary_steps: u32,
    light_steps: u32,
    surface_mode: u32,
    debug_view: u32,
    energy_conserving: u32,
    draw_sky: u32,
    // Index of the light that has the shadow map, or NO_SHADOW.
    shadow_light: u32,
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
}

const NO_SHADOW: u32 = 0xffffffffu;

const SURFACE_GBUFFER: u32 = 0u;
const SURFACE_HOST: u32 = 1u;

const DEBUG_NONE: u32 = 0u;
const DEBUG_DENSITY: u32 = 1u;
const DEBUG_TRANSMITTANCE: u32 = 2u;
const DEBUG_STEPS: u32 = 3u;
const DEBUG_SLICE: u32 = 4u;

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

@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_position(vi);
}

fn unproject(ndc: vec2<f32>, depth: f32) -> vec3<f32> {
    let h = u.inv_view_proj * vec4<f32>(ndc, depth, 1.0);
    return h.xyz / h.w;
}

fn sample_density(p: vec3<f32>) -> f32 {
    let uvw = (p - u.domain_min.xyz) / (u.domain_max.xyz - u.domain_min.xyz);
    return textureSampleLevel(density_tex, density_sampler, uvw, 0.0).r;
}

// Interleaved gradient noise (Jimenez, "Next Generation Post Processing in Call of Duty:
// Advanced Warfare", SIGGRAPH 2014): a per-pixel offset in [0, 1) that hides banding.
fn interleaved_gradient_noise(pix: vec2<f32>) -> f32 {
    return fract(52.9829189 * fract(dot(pix, vec2<f32>(0.06711056, 0.00583715))));
}

struct LightSample {
    dir: vec3<f32>,
    radiance: vec3<f32>,
    max_dist: f32,
}

fn light_at(i: u32, p: vec3<f32>) -> LightSample {
    let light = u.lights[i];
    var s: LightSample;
    if light.vector.w < 0.5 {
        s.dir = light.vector.xyz;
        s.radiance = light.radiance.rgb;
        s.max_dist = INF;
    } else {
        let to_light = light.vector.xyz - p;
        let d2 = max(dot(to_light, to_light), 1.0e-4);
        let d = sqrt(d2);
        s.dir = to_light / d;
        s.radiance = light.radiance.rgb / d2;
        s.max_dist = d;
    }
    return s;
}

// Optical depth (integral of density, before the absorption factor) from p toward a light,
// over the part of the ray inside the domain, at most `light_march_distance` long.
fn light_optical_depth(p: vec3<f32>, dir: vec3<f32>, max_dist: f32) -> f32 {
    let r = ray_box(p, dir, u.domain_min.xyz, u.domain_max.xyz);
    let t0 = max(r.x, 0.0);
    let t1 = min(min(r.y, max_dist), t0 + u.light_march_distance);
    if t1 <= t0 || u.light_steps == 0u {
        return 0.0;
    }
    let dt = (t1 - t0) / f32(u.light_steps);
    var sum = 0.0;
    for (var j = 0u; j < u.light_steps; j++) {
        sum += sample_density(p + dir * (t0 + (f32(j) + 0.5) * dt));
    }
    return sum * dt;
}

// Fraction of light `i` that solids let through to p (1 = lit), from the shadow map, with
// `taps` x `taps` percentage-closer filtering on top of the hardware's 2x2.
fn solid_visibility(i: u32, p: vec3<f32>, taps: i32) -> f32 {
    if i != u.shadow_light {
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

fn sky_radiance(rd: vec3<f32>) -> vec3<f32> {
    var c: vec3<f32>;
    if rd.y >= 0.0 {
        c = mix(u.sky_horizon.rgb, u.sky_zenith.rgb, sqrt(rd.y));
    } else {
        c = mix(u.sky_horizon.rgb, u.sky_ground.rgb, saturate(-rd.y * 8.0));
    }
    for (var i = 0u; i < min(u.light_count, MAX_LIGHTS); i++) {
        let light = u.lights[i];
        if light.vector.w < 0.5 && dot(rd, light.vector.xyz) > u.sun_disk_cos {
            c += light.radiance.rgb * u.sun_disk_intensity;
        }
    }
    return c;
}

// Lambert diffuse from every light, shadowed by the clouds, plus ambient sky light.
fn shade_surface(p: vec3<f32>, n: vec3<f32>, albedo: vec3<f32>) -> vec3<f32> {
    var c = albedo * u.ambient.rgb;
    for (var i = 0u; i < min(u.light_count, MAX_LIGHTS); i++) {
        let l = light_at(i, p);
        let ndl = dot(n, l.dir);
        if ndl > 0.0 {
            let od = light_optical_depth(p, l.dir, l.max_dist);
            let solid = solid_visibility(i, p + n * 0.05, 3);
            c += albedo / PI * l.radiance * ndl * exp(-od * u.light_absorption) * solid;
        }
    }
    return c;
}

struct MarchResult {
    scattered: vec3<f32>,
    transmittance: f32,
    steps: u32,
}

fn march_clouds(ro: vec3<f32>, rd: vec3<f32>, t_max: f32, pix: vec2<f32>) -> MarchResult {
    var result: MarchResult;
    result.scattered = vec3<f32>(0.0);
    result.transmittance = 1.0;
    result.steps = 0u;
    let r = ray_box(ro, rd, u.domain_min.xyz, u.domain_max.xyz);
    let t_enter = max(r.x, 0.0);
    let t_exit = min(r.y, t_max);
    if t_exit <= t_enter || u.primary_steps == 0u {
        return result;
    }
    let dt = (t_exit - t_enter) / f32(u.primary_steps);
    let offset = mix(0.5, interleaved_gradient_noise(pix), u.jitter);
    let height = u.domain_max.y - u.domain_min.y;
    var transmittance = 1.0;
    var scattered = vec3<f32>(0.0);
    for (var i = 0u; i < u.primary_steps; i++) {
        let p = ro + rd * (t_enter + (f32(i) + offset) * dt);
        let density = sample_density(p);
        result.steps += 1u;
        if density > 1.0e-5 {
            let sigma = density * u.cloud_absorption;
            // Ambient sky light, occluded toward the cloud base.
            let v = saturate((p.y - u.domain_min.y) / height);
            var source = u.ambient.rgb * mix(0.5, 1.0, v);
            for (var k = 0u; k < min(u.light_count, MAX_LIGHTS); k++) {
                let l = light_at(k, p);
                let od = light_optical_depth(p, l.dir, l.max_dist);
                let phase = henyey_greenstein(dot(rd, l.dir), u.forward_scattering);
                // Solids cut the light shafts.
                let solid = solid_visibility(k, p, 1);
                source += l.radiance * exp(-od * u.light_absorption) * phase * solid;
            }
            let step_t = exp(-sigma * dt);
            if u.energy_conserving != 0u {
                scattered += transmittance * source * (1.0 - step_t);
            } else {
                scattered += transmittance * source * sigma * dt;
            }
            transmittance *= step_t;
            if transmittance < u.transmittance_cutoff {
                break;
            }
        }
    }
    result.scattered = scattered;
    result.transmittance = transmittance;
    return result;
}

fn heatmap(x: f32) -> vec3<f32> {
    let t = saturate(x);
    return saturate(vec3<f32>(1.5 - abs(4.0 * t - 3.0), 1.5 - abs(4.0 * t - 2.0), 1.5 - abs(4.0 * t - 1.0)));
}

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let pix = vec2<i32>(frag.xy);
    let ndc = vec2<f32>(frag.x * u.viewport.z * 2.0 - 1.0, 1.0 - frag.y * u.viewport.w * 2.0);
    let ro = u.camera_pos.xyz;
    let rd = normalize(unproject(ndc, 0.5) - ro);

    if u.debug_view == DEBUG_SLICE {
        let uvw = vec3<f32>(frag.x * u.viewport.z, u.slice_height, frag.y * u.viewport.w);
        let d = textureSampleLevel(density_tex, density_sampler, uvw, 0.0).r;
        return vec4<f32>(vec3<f32>(d), 1.0);
    }
    let depth = textureLoad(depth_tex, pix, 0).r;
    let background = depth == u.background_depth;
    var t_surface = INF;
    var surface_pos = vec3<f32>(0.0);
    if !background {
        surface_pos = unproject(ndc, depth);
        t_surface = length(surface_pos - ro);
    }

    let m = march_clouds(ro, rd, t_surface, frag.xy);

    if u.debug_view == DEBUG_DENSITY {
        return vec4<f32>(vec3<f32>(1.0 - m.transmittance), 1.0);
    } else if u.debug_view == DEBUG_TRANSMITTANCE {
        return vec4<f32>(vec3<f32>(m.transmittance), 1.0);
    } else if u.debug_view == DEBUG_STEPS {
        return vec4<f32>(heatmap(f32(m.steps) / f32(max(u.primary_steps, 1u))), 1.0);
    }

    var surface: vec3<f32>;
    if u.surface_mode == SURFACE_HOST {
        surface = textureLoad(color_tex, pix, 0).rgb;
        if !background && u.host_shadow > 0.0 && u.light_count > 0u {
            let l = light_at(0u, surface_pos);
            let od = light_optical_depth(surface_pos, l.dir, l.max_dist);
            surface *= mix(1.0, exp(-od * u.light_absorption) * solid_visibility(0u, surface_pos, 3), u.host_shadow);
        }
    } else if background {
        if u.draw_sky != 0u {
            surface = sky_radiance(rd);
        } else {
            surface = vec3<f32>(0.0);
        }
    } else {
        let albedo = textureLoad(color_tex, pix, 0).rgb;
        let n = normalize(textureLoad(normal_tex, pix, 0).xyz);
        surface = shade_surface(surface_pos, n, albedo);
    }
    return vec4<f32>(surface * m.transmittance + m.scattered, 1.0);
}
