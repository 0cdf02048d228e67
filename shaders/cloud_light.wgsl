// Cloudscape CloudPass, lighting and sky (see cloud.wgsl for the whole algorithm and the
// order of the files): the lights seen from a sample, their optical depth from a light march
// or the light volume, the solids' shadow map, the sky's radiance and aerial perspective, the
// lighting of solids, the dual-lobe Henyey-Greenstein phase, and the multiple-scattering model
// (Wrenninge, "Oz: The Great and Volumetric", SIGGRAPH 2013 talk) behind one function,
// `multiple_scattering`, that another model can replace.
// Requires common.wgsl and cloud.wgsl.

struct LightSample {
    dir: vec3<f32>,
    radiance: vec3<f32>,
    max_dist: f32,
    channel: i32,
}

// Light `i` seen from the volume-space point q.
fn light_at(i: u32, q: vec3<f32>) -> LightSample {
    let light = u.lights[i];
    // Both kinds computed and one selected, with no branch on the parameters (see u_cf).
    let directional = light.vector.w < 0.5;
    let to_light = light.vector.xyz - (q + u.volume_offset.xyz);
    let d2 = max(dot(to_light, to_light), 1.0e-4);
    let d = sqrt(d2);
    var s: LightSample;
    s.dir = select(to_light / d, light.vector.xyz, directional);
    s.radiance = select(light.radiance.rgb / d2, light.radiance.rgb, directional);
    s.max_dist = select(d, INF, directional);
    // `optical_depth` branches on the channel: read through u_cf (the host composite asks for
    // light 0, a constant index, so the condition would depend on the parameters alone).
    let control = u_cf.lights[i];
    s.channel = select(-1, i32(control.radiance.w), control.vector.w < 0.5);
    return s;
}

// Optical depth (integral of density, before the absorption factor) from q toward a light,
// over the part of the ray inside the domain, at most `light_march_distance` long, by
// `light_steps` samples spaced by `light_step_end`.
fn light_optical_depth(q: vec3<f32>, dir: vec3<f32>, max_dist: f32) -> f32 {
    let r = ray_box(q, dir, u.domain_min.xyz, u.domain_max.xyz);
    let t0 = max(r.x, 0.0);
    let t1 = min(min(r.y, max_dist), t0 + u.light_march_distance);
    let n = u_cf.light_steps;
    if t1 <= t0 || n == 0u {
        return 0.0;
    }
    // Intervals growing away from q (light_step_end in common.wgsl).
    let len = t1 - t0;
    var sum = 0.0;
    var prev = 0.0;
    for (var j = 0u; j < n; j++) {
        let end = light_step_end(j, n);
        sum += sample_density(q + dir * (t0 + 0.5 * (prev + end) * len)) * (end - prev);
        prev = end;
    }
    return sum * len;
}

// Whether light l is marched rather than looked up in the light volume (no light volume in
// this pipeline, or a light without a channel: a point light or a fifth directional one).
fn marched(l: LightSample) -> bool {
    return !LIGHT_VOLUME || (MARCHED_LIGHTS && l.channel < 0);
}

// The same optical depth, from the light volume when it holds this light: points outside
// the domain look it up where their light ray enters the domain.
fn optical_depth(l: LightSample, q: vec3<f32>) -> f32 {
    if marched(l) {
        return light_optical_depth(q, l.dir, l.max_dist);
    }
    let r = ray_box(q, l.dir, u.domain_min.xyz, u.domain_max.xyz);
    if r.y <= max(r.x, 0.0) {
        return 0.0;
    }
    let t0 = max(r.x, 0.0);
    // The near field, marched: the first LIGHT_NEAR_TEXELS (2) light-volume texels toward the light
    // by LIGHT_NEAR_SAMPLES (2) samples, and the volume's optical depth from there on. Interpolating
    // the volume at the sample itself averages the texels on both sides of a sunlit surface, so
    // a sample in the sunlit skin (where most of a thick cloud's single scattering comes from)
    // would take some of the optical depth of the texel behind it and come out too dark (10-12%
    // darker than the path tracer on the hold-out's grazing slab and backlit tower at High).
    let used = vec3<f32>(u.light_volume_x, u.light_volume_y, u.light_volume_z);
    let texel = (u.domain_max.xyz - u.domain_min.xyz) / used;
    let near = min(LIGHT_NEAR_TEXELS * dot(abs(l.dir), texel), r.y - t0);
    var od_near = 0.0;
    for (var j = 0u; j < LIGHT_NEAR_SAMPLES; j++) {
        od_near += sample_density(q + l.dir * (t0 + (f32(j) + 0.5) / f32(LIGHT_NEAR_SAMPLES) * near));
    }
    let far = q + l.dir * (t0 + near);
    return od_near * near / f32(LIGHT_NEAR_SAMPLES) + light_volume_at(far, l.channel);
}

// The light volume's optical depth at volume-space point q toward the light of `channel`: its
// slot of the texture (the lights are stacked along z, cloud/volumes.rs), the part in use,
// clamped to its outer texels' centres (clamp to edge, and no filtering across slots). The
// texels hold the square root of the optical depth (cs_light_volume), squared after the
// trilinear lookup.
fn light_volume_at(q: vec3<f32>, channel: i32) -> f32 {
    let used = vec3<f32>(u.light_volume_x, u.light_volume_y, u.light_volume_z);
    let dims = vec3<f32>(textureDimensions(light_volume));
    var at = clamp(volume_uvw(q) * used, vec3<f32>(0.5), used - 0.5);
    at.z += f32(max(channel, 0)) * (dims.z / f32(LIGHT_SLOTS));
    let e = textureSampleLevel(light_volume, density_sampler, at / dims, 0.0).r;
    return e * e;
}

// Lights the light volume holds (cloud/volumes.rs).
const LIGHT_SLOTS: u32 = 4u;

// The optical depth toward a light from a solid's point q: the light volume where the light ray
// enters the domain (at q when inside), without `optical_depth`'s near field. The near field
// corrects the sunlit skin of a cloud sample; a solid seldom stands inside a cloud, and a point
// below the domain looks the volume up at its boundary, where the height profile leaves little
// density in the half texel the lookup misses. Two 3D fetches fewer per output pixel: the
// composite at 640x360 took 3.6 ms less of 21 on lavapipe, and the ground of the default box
// view moved from 2.5% to 2.8% mean error against a 128-step light march (the light volume's
// own resolution is most of both).
fn surface_optical_depth(l: LightSample, q: vec3<f32>) -> f32 {
    if marched(l) {
        return light_optical_depth(q, l.dir, l.max_dist);
    }
    let r = ray_box(q, l.dir, u.domain_min.xyz, u.domain_max.xyz);
    let od = light_volume_at(q + l.dir * max(r.x, 0.0), l.channel);
    // (A ray that misses the domain: zero, selected rather than branched.)
    return select(od, 0.0, r.y <= max(r.x, 0.0));
}

// The light volume's near field (see `optical_depth`; LIGHT_NEAR_TEXELS is in common.wgsl).
const LIGHT_NEAR_SAMPLES: u32 = 2u;

// Fraction of light `i` that solids let through to the world point p (1 = lit), from the
// shadow map, with `taps` x `taps` percentage-closer filtering on top of the hardware's 2x2.
fn solid_visibility(i: u32, p: vec3<f32>, taps: i32) -> f32 {
    if !SHADOW_MAP || i != u_cf.shadow_light {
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

// The lights the composite loops over: LIGHT_COUNT, a constant, in its split draws (the
// G-buffer's solids and background, Final view). The draw over every pixel (the host's surface,
// the debug views) keeps the count from u_cf: with its loops unrolled there, Mesa 22.3 inlined
// uniforms into the debug views' composite and recompiled it at every draw
// (tests/soak.rs, no_pipeline_variant_recompiles_per_frame: 36-56 MB over 40 frames).
fn composite_light_count() -> u32 {
    var count = min(u_cf.light_count, MAX_LIGHTS);
    if SOLIDS_ONLY || BACKGROUND_ONLY {
        count = min(LIGHT_COUNT, MAX_LIGHTS);
    }
    return count;
}

// The background: the sky and the sun disks.
fn sky_radiance(rd: vec3<f32>) -> vec3<f32> {
    var c = sky_light(rd);
    let count = composite_light_count();
    for (var i = 0u; i < count; i++) {
        let light = u.lights[i];
        let disk = light.vector.w < 0.5 && dot(rd, light.vector.xyz) > u.sun_disk_cos;
        c += select(vec3<f32>(0.0), light.radiance.rgb * u.sun_disk_intensity, disk);
    }
    return c;
}

// Lambert diffuse from every light, shadowed by the clouds (light volume or light march),
// plus ambient sky light.
fn shade_surface(p: vec3<f32>, n: vec3<f32>, albedo: vec3<f32>) -> vec3<f32> {
    var c = albedo * u.ambient.rgb;
    let q = p - u.volume_offset.xyz;
    let count = composite_light_count();
    for (var i = 0u; i < count; i++) {
        let l = light_at(i, q);
        let ndl = dot(n, l.dir);
        if ndl > 0.0 {
            var od: f32;
            if LAYER {
                od = layer_surface_depth(i, p, l.dir);
            } else {
                od = surface_optical_depth(l, q);
            }
            let solid = solid_visibility(i, p + n * 0.05, 3);
            c += albedo / PI * l.radiance * ndl * exp(-od * u.light_absorption) * solid;
        }
    }
    return c;
}

// Optical depth through the cloud layers from the world point p toward light `i`: the
// ground-shadow map where the sun's ray from p crosses the lowest base (0 for other lights
// and outside the map's far level).
fn layer_surface_depth(i: u32, p: vec3<f32>, dir: vec3<f32>) -> f32 {
    if i != lu_cf.shadow_light || dir.y <= 0.01 {
        return 0.0;
    }
    let x = p - u.camera_pos.xyz;
    let rise = max(lowest_base() - layer_altitude(x), 0.0);
    let xz = x.xz + dir.xz * (rise / dir.y);
    let uv = (xz - lu.shadow_shift.xy - lu.curl_offset.zw) / (2.0 * lu.shadow_dir.w) + 0.5;
    let uv_far = (uv - 0.5) / FAR_LEVEL + 0.5;
    if any(uv_far < vec2<f32>(0.0)) || any(uv_far > vec2<f32>(1.0)) {
        return 0.0;
    }
    // Left half: the near level; right half: the far one. The near level fades into the far
    // one over its outer tenth.
    let half_texel = 0.5 / f32(textureDimensions(layer_shadow).y);
    let near_uv = clamp(uv, vec2<f32>(half_texel), vec2<f32>(1.0 - half_texel));
    let far_uv = clamp(uv_far, vec2<f32>(half_texel), vec2<f32>(1.0 - half_texel));
    let near = textureSampleLevel(layer_shadow, density_sampler, vec2<f32>(near_uv.x * 0.5, near_uv.y), 0.0).r;
    let far = textureSampleLevel(layer_shadow, density_sampler, vec2<f32>(0.5 + far_uv.x * 0.5, far_uv.y), 0.0).r;
    let edge = max(abs(uv.x - 0.5), abs(uv.y - 0.5)) * 2.0;
    return mix(near, far, smoothstep(0.9, 1.0, edge));
}

// Dual-lobe Henyey-Greenstein phase with both eccentricities scaled by `scale`.
fn phase(cos_theta: f32, scale: f32) -> f32 {
    let forward = henyey_greenstein(cos_theta, u.forward_scattering * scale);
    if u_cf.lobe_blend <= 0.0 {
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
    if u_cf.powder > 0.0 {
        r *= mix(1.0, 2.0 * (1.0 - exp(-2.0 * tau)), u.powder);
    }
    return r;
}

const MAX_OCTAVES: u32 = 8u;

// The lights at one sample as octave 0 (single scattering) saw them: for each of the first
// `count` lights, the optical depth toward it (density integral, before the extinction
// factor), its radiance after the solids, and the cosine of the angle between the view ray and
// the direction toward it.
struct SampleLights {
    count: u32,
    od: array<f32, MAX_LIGHTS>,
    radiance: array<vec3<f32>, MAX_LIGHTS>,
    cos_theta: array<f32, MAX_LIGHTS>,
}

// The multiple-scattering model, for one step of the view march.
// In: the sample's extinction `sigma` (1/m, view rays) over a step of `dt` meters, the lights
// as octave 0 saw them, `octaves` (>= 1; 1 = single scattering only), and `octave_t`, the
// view-ray transmittance of each octave o >= 1 from the camera to this step.
// Out: the radiance that octaves o >= 1 scatter toward the camera over this step (octave 0 is
// the march's own); `octave_t` advanced past the step. The march stops once
// `octave_t[octaves - 1]` falls below the cutoff.
// This model (Wrenninge 2013): octave o scatters a^o sigma_s, is extinguished by b^o sigma_t
// along the view and light rays (each octave its own view transmittance), with the phase
// eccentricity c^o g; a^o and b^o are scaled per octave to the medium
// (`ms_contribution_scale`, `ms_extinction_scale`: 1 for Wrenninge's fixed factors).
fn multiple_scattering(
    sigma: f32,
    dt: f32,
    lights: ptr<function, SampleLights>,
    octave_t: ptr<function, array<f32, MAX_OCTAVES>>,
    octaves: u32,
) -> vec3<f32> {
    var scattered = vec3<f32>(0.0);
    var a = 1.0;
    var b = 1.0;
    var c = 1.0;
    for (var o = 1u; o < octaves; o++) {
        a *= u.ms_contribution;
        b *= u.ms_extinction;
        c *= u.ms_eccentricity;
        let a_o = a * u.ms_contribution_scale[o / 4u][o % 4u];
        let b_o = b * u.ms_extinction_scale[o / 4u][o % 4u];
        var octave_source = vec3<f32>(0.0);
        for (var k = 0u; k < (*lights).count; k++) {
            octave_source += (*lights).radiance[k] * light_response((*lights).od[k], (*lights).cos_theta[k], b_o, c);
        }
        let x = sigma * b_o * dt;
        let step_o = exp(-x);
        if u_cf.energy_conserving != 0u {
            // Integral over the step of T(s) a^o sigma_s: T a^o albedo (1 - e^(-x)) / b, with
            // x = b sigma dt; its series sigma dt (1 - x / 2) where x is tiny (b -> 0).
            let integral = select((1.0 - step_o) / max(b_o, 1.0e-12), sigma * dt * (1.0 - 0.5 * x), x < 1.0e-3);
            scattered += (*octave_t)[o] * octave_source * u.albedo * a_o * integral;
        } else {
            scattered += (*octave_t)[o] * octave_source * u.albedo * a_o * sigma * dt;
        }
        (*octave_t)[o] *= step_o;
    }
    return scattered;
}
