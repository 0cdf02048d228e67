// Cloudscape CloudPass, the march (see cloud.wgsl for the whole algorithm and the order of the
// files): the box (march_clouds) or the cloud layers (march_layers, cloud_layer.wgsl). Box: a fixed lattice of `primary_steps` samples through the domain, jittered per pixel,
// with empty-space skipping over the max grid and early termination; single scattering of every
// light and the ambient light at each sample (the energy-conserving step integral of Hillaire
// 2016), the higher octaves from `multiple_scattering` (cloud_light.wgsl); and fs_march, one
// pixel of every n x n block of the cloud buffer. Both marches split their loop in two (Aila and
// Laine 2009's while-while): an inner loop that only finds the next sample with density, an
// outer one that lights it, since this Mesa never skips the body of an `if`.
// Requires common.wgsl, cloud.wgsl and cloud_light.wgsl.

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

// The running sums of a view march.
struct MarchState {
    scattered: vec3<f32>,
    transmittance: f32,
    // The view-ray transmittance of each multiple-scattering octave >= 1 (octave 0's is
    // `transmittance`).
    octave_t: array<f32, MAX_OCTAVES>,
    octaves: u32,
    depth_sum: f32,
    weight_sum: f32,
    steps: u32,
    // The ground's radiance below GROUND_TAPS points spread evenly over [ground_t.x,
    // ground_t.x + ground_t.y] of the ray (see `ground_light`), interpolated between them for
    // the samples: it lights them from below.
    ground: array<vec3<f32>, GROUND_TAPS>,
    ground_t: vec2<f32>,
}

// Points along a ray where the ground's light below it is looked up.
const GROUND_TAPS: u32 = 4u;

fn march_state() -> MarchState {
    var s: MarchState;
    s.scattered = vec3<f32>(0.0);
    s.transmittance = 1.0;
    for (var o = 0u; o < MAX_OCTAVES; o++) {
        s.octave_t[o] = 1.0;
    }
    s.octaves = select(1u, clamp(u_cf.ms_octaves, 1u, MAX_OCTAVES), MULTIPLE_SCATTERING);
    s.depth_sum = 0.0;
    s.weight_sum = 0.0;
    s.steps = 0u;
    // (ground and ground_t: set by ground_profile before the first sample.)
    return s;
}

// Looks the ground's light up below GROUND_TAPS points of the ray from ro (world space)
// along rd, over [t0, t1]: a piecewise-linear profile, so that a sample is lit by the ground
// below its own part of the ray (a cloud's base over its own shadow), at the cost of four
// lookups per ray rather than one per sample.
fn ground_profile(s: ptr<function, MarchState>, ro: vec3<f32>, rd: vec3<f32>, t0: f32, t1: f32) {
    (*s).ground_t = vec2<f32>(t0, max(t1 - t0, 1.0e-3));
    for (var g = 0u; g < GROUND_TAPS; g++) {
        let t = t0 + (t1 - t0) * f32(g) / f32(GROUND_TAPS - 1u);
        (*s).ground[g] = ground_light(ro + rd * t);
    }
}

// The ground's light below the sample at distance t (ground_profile's interpolation).
fn ground_at(s: ptr<function, MarchState>, t: f32) -> vec3<f32> {
    let f = saturate((t - (*s).ground_t.x) / (*s).ground_t.y) * f32(GROUND_TAPS - 1u);
    let i = min(u32(f), GROUND_TAPS - 2u);
    return mix((*s).ground[i], (*s).ground[i + 1u], f - f32(i));
}

// The ground's radiance below the world point p, taken once per ray where it enters the
// clouds: the sky's part, plus the directional lights' part darkened by the clouds' shadow of
// light `ground_light` on the ground there (the light volume, or the layers' ground-shadow
// map). In a cloud's shadow the ground sends little light up into its base.
fn ground_light(p: vec3<f32>) -> vec3<f32> {
    let g = vec3<f32>(p.x, u.ground_sun.w, p.z);
    let k = min(u_cf.ground_light, MAX_LIGHTS - 1u);
    var od: f32;
    if LAYER {
        // The ground-shadow map ends FAR_LEVEL times its near half side from the camera:
        // faded out over its outer third (the ground there reflects the light unshadowed),
        // rather than a sharp line across the distant bases.
        let reach = lu.shadow_dir.w * FAR_LEVEL;
        let fade = 1.0 - smoothstep(0.6 * reach, 0.95 * reach, length(g.xz - u.camera_pos.xz));
        od = layer_surface_depth(u_cf.ground_light, g, light_at(k, g).dir) * fade;
    } else {
        // Where the light's ray from the ground enters the box, clamped into its footprint:
        // beyond the box's own shadow the ground takes the shadow of the box's nearest edge,
        // as if the cloud field went on (a point-sampled edge of the box's shadow would draw a
        // sharp line across the cloud bases that see it).
        let q = g - u.volume_offset.xyz;
        let l = light_at(k, q);
        let rise = max(u.domain_min.y - q.y, 0.0);
        let inset = (u.domain_max.xyz - u.domain_min.xyz) * 1.0e-3;
        let e = clamp(q + l.dir * (rise / max(l.dir.y, 0.05)), u.domain_min.xyz + inset, u.domain_max.xyz - inset);
        if marched(l) {
            od = light_optical_depth(e, l.dir, l.max_dist);
        } else {
            od = light_volume_at(e, l.channel);
        }
    }
    return u.ground_ambient.rgb + u.ground_sun.rgb * exp(-od * u.light_absorption);
}

// Where a sample is: its volume-space position q (box: the world minus volume_offset; layers:
// the world), its height fraction v in the box or layer (ambient occlusion), and for the
// layers, its layer, camera-relative position and altitude.
struct SamplePoint {
    q: vec3<f32>,
    v: f32,
    layer: u32,
    x: vec3<f32>,
    h: f32,
}

// One step of `dt` at distance t through density > 0: single scattering of every light and the
// ambient light (the energy-conserving step integral of Hillaire 2016), the higher octaves,
// the transmittance. Returns true when the march can stop (the most penetrating octave has no
// light left to add).
fn scatter_step(s: ptr<function, MarchState>, at: SamplePoint, rd: vec3<f32>, t: f32, dt: f32, density: f32) -> bool {
    let sigma = density * u.cloud_absorption;
    // Ambient light, isotropic: half the sphere sees the sky, occluded toward the cloud base,
    // and half the ground, occluded toward the top.
    let ambient = 0.5 * (u.ambient.rgb * mix(1.0 - u.ambient_occlusion, 1.0, at.v)
        + ground_at(s, t) * mix(1.0 - u.ambient_occlusion, 1.0, 1.0 - at.v));
    let step_t = exp(-sigma * dt);
    // Octave 0: single scattering of every light, plus the ambient light. Each light's
    // optical depth, radiance (cut by solids) and phase angle are kept for the
    // multiple-scattering octaves.
    var seen: SampleLights;
    seen.count = min(LIGHT_COUNT, MAX_LIGHTS);
    var source = ambient;
    // Multiple scattering by diffusion: the fluence of each light in the light volume's
    // channels, which the same step integral scatters toward the camera.
    var fluence = vec4<f32>(0.0);
    var lobe = vec4<f32>(0.0);
    if MS_DIFFUSION {
        fluence = textureSampleLevel(ms_fluence, density_sampler, volume_uvw(at.q), 0.0);
        lobe = textureSampleLevel(ms_lobe, density_sampler, volume_uvw(at.q), 0.0);
    }
    for (var k = 0u; k < seen.count; k++) {
        let l = light_at(k, at.q);
        var depth: f32;
        if LAYER {
            depth = layer_light_depth(at.layer, at.x, at.h, l.dir, l.max_dist);
        } else {
            depth = optical_depth(l, at.q);
        }
        // Solids cut the light shafts.
        let lit = l.radiance * solid_visibility(k, at.q + u.volume_offset.xyz, 1);
        let cos_k = dot(rd, l.dir);
        source += lit * light_response(depth, cos_k, 1.0, 1.0);
        if MS_DIFFUSION {
            let c = clamp(l.channel, 0, 3);
            // The part of the fluence that has scattered once: light scattered once per volume
            // (Q = albedo sigma_t T) travels a mean free path before its next event, so
            // where the cloud is thick around the sample its fluence is Q / sigma_t = albedo T
            // (less where it escapes: then all of phi is fresh). Its in-scattering is the phase
            // function convolved with itself (fresh_lobe), the rest's the diffusion lobe.
            let fresh = saturate(u.albedo * exp(-depth * u.light_absorption) / max(4.0 * PI * fluence[c], 1.0e-30));
            let spread = mix(diffusion_lobe(lobe[c], cos_k), fresh_lobe(cos_k), fresh);
            source += lit * select(0.0, fluence[c] * spread, l.channel >= 0);
        }
        if MULTIPLE_SCATTERING {
            seen.od[k] = depth;
            seen.radiance[k] = lit;
            seen.cos_theta[k] = cos_k;
        }
    }
    let transmittance = (*s).transmittance;
    if u_cf.energy_conserving != 0u {
        (*s).scattered += transmittance * source * u.albedo * (1.0 - step_t);
    } else {
        (*s).scattered += transmittance * source * u.albedo * sigma * dt;
    }
    if MULTIPLE_SCATTERING {
        var octave_t = (*s).octave_t;
        (*s).scattered += multiple_scattering(sigma, dt, &seen, &octave_t, (*s).octaves);
        (*s).octave_t = octave_t;
    }
    let w = transmittance * (1.0 - step_t);
    (*s).depth_sum += w * t;
    (*s).weight_sum += w;
    (*s).transmittance = transmittance * step_t;
    if MULTIPLE_SCATTERING {
        return (*s).octave_t[(*s).octaves - 1u] < u.transmittance_cutoff;
    }
    return (*s).transmittance < u.transmittance_cutoff;
}

fn march_result(s: MarchState) -> MarchResult {
    var result: MarchResult;
    result.scattered = s.scattered;
    result.transmittance = s.transmittance;
    result.steps = s.steps;
    result.depth = FAR;
    if s.weight_sum > 1.0e-4 {
        result.depth = s.depth_sum / s.weight_sum;
    }
    return result;
}

// March from the world-space ray origin `ro_world` along rd up to t_max; `noise` in [0, 1)
// places the samples within their steps.
fn march_clouds(ro_world: vec3<f32>, rd: vec3<f32>, t_max: f32, noise: f32) -> MarchResult {
    var s = march_state();
    let ro = ro_world - u.volume_offset.xyz;
    let r = ray_box(ro, rd, u.domain_min.xyz, u.domain_max.xyz);
    let t_enter = max(r.x, 0.0);
    let t_exit = min(r.y, t_max);
    let steps = u_cf.primary_steps;
    if t_exit <= t_enter || steps == 0u {
        return march_result(s);
    }
    ground_profile(&s, ro_world, rd, t_enter, t_exit);
    let dt = (t_exit - t_enter) / f32(steps);
    let offset = mix(0.5, noise, u.jitter);
    let height = u.domain_max.y - u.domain_min.y;
    var i = 0u;
    // End of the occupied grid cell the ray is in: no grid lookups until it leaves it.
    var occupied_until = -1.0;
    // While-while (Aila and Laine 2009, "Understanding the efficiency of ray traversal on
    // GPUs"): the inner loop finds the next sample with density, the outer one lights it.
    // This Mesa runs the body of every `if` for the whole 8-wide vector, so a loop that lit
    // its sample under `if density > 0` paid the lights (the light volume, its near field,
    // the octaves) at every sample, empty or not; here a vector pays them once per sample
    // that some lane of it lights (lavapipe, paired frames: the march 0.70x at full
    // resolution, 0.77x at 1/2 res; the image is the same).
    loop {
        var found = false;
        var t_hit = 0.0;
        var q_hit = vec3<f32>(0.0);
        var density_hit = 0.0;
        loop {
            if i >= steps {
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
            s.steps += 1u;
            i += 1u;
            if density > 1.0e-5 {
                found = true;
                t_hit = t;
                q_hit = q;
                density_hit = density;
                break;
            }
        }
        if !found {
            break;
        }
        var at: SamplePoint;
        at.q = q_hit;
        at.v = saturate((q_hit.y - u.domain_min.y) / height);
        if scatter_step(&s, at, rd, t_hit, dt, density_hit) {
            break;
        }
    }
    return march_result(s);
}

// March through the cloud layers from the camera along rd, up to t_max (a solid) and the
// layers' max distance. The layers are taken nearest first (upward rays bottom to top,
// downward rays top to bottom). In each, `steps` samples over the stretch of the ray inside it,
// at t = enter + L u^p for u = (i + jitter) / steps: uniform (p = 1) through a short stretch,
// growing with distance (p up to 2) along the grazing stretches toward the horizon, so that
// near clouds keep fine steps. The density fades out over the last fifth of the max distance,
// the detail erosion between DETAIL_NEAR and DETAIL_FAR.
const DETAIL_NEAR: f32 = 15000.0;
// Lattice samples a coarse step of the layers' skipping covers.
const SKIP_STRIDE: u32 = 4u;
const DETAIL_FAR: f32 = 45000.0;

fn march_layers(rd: vec3<f32>, t_max: f32, noise: f32) -> MarchResult {
    var s = march_state();
    let offset = mix(0.5, noise, u.jitter);
    let count = min(lu_cf.layer_count, MAX_LAYERS);
    let max_distance = lu.planet.z;
    var done = false;
    // The ground's light: one profile over every layer the ray crosses (four lookups per ray,
    // not per layer: a profile per layer cost 10% of the march on lavapipe).
    var g0 = FAR;
    var g1 = 0.0;
    for (var k = 0u; k < count; k++) {
        let seg = layer_segment(k, rd);
        let a = max(seg.x, 0.0);
        let b = min(min(seg.y, t_max), max_distance);
        g0 = select(g0, min(g0, a), b > a);
        g1 = select(g1, max(g1, b), b > a);
    }
    ground_profile(&s, u.camera_pos.xyz, rd, min(g0, g1), g1);
    for (var k = 0u; k < count; k++) {
        let l = select(count - 1u - k, k, rd.y >= 0.0);
        let seg = layer_segment(l, rd);
        let t0 = max(seg.x, 0.0);
        let t1 = min(min(seg.y, t_max), max_distance);
        let steps = lu.layers[l].steps.x;
        if done || t1 <= t0 || steps == 0u {
            continue;
        }
        let lay = lu.layers[l];
        let span = t1 - t0;
        let thickness = lay.altitude.y - lay.altitude.x;
        let p = 1.0 + saturate((span - 2.0 * thickness) / (20.0 * thickness));
        // Coarse then fine (SKIPPING): through empty stretches the march takes every
        // stride-th sample of its lattice (stride = steps / 16, 1 to SKIP_STRIDE: a thin layer
        // with few steps is not skipped through), testing the shape before erosion (an upper
        // bound of the density); on a hit it steps back and goes on sample by sample until
        // SKIP_STRIDE samples in a row are empty again. The samples it takes are samples of the
        // plain march; a cloud thinner than the stride that no coarse sample touches is missed.
        let stride = clamp(steps / 16u, 1u, SKIP_STRIDE);
        var coarse = SKIPPING && stride > 1u;
        var empty_run = 0u;
        var last_fine = -1;
        var i = 0u;
        // While-while, as in march_clouds: the inner loop looks for the next sample whose
        // shape (before erosion) has density, the outer one erodes and lights it. This Mesa
        // runs the body of every `if` for the whole 8-wide vector, so a loop that
        // eroded and lit under `if` paid both at every sample, coarse ones included. With the
        // erosion in the inner loop too (the box's split) the march was 14% slower on lavapipe:
        // the lanes' hits interleave, and the inner loop runs as long as the slowest lane's gap.
        // This form: 0.87x at full resolution, 0.92x at 1/2 res, 0.96-0.99x at 1/4 res.
        loop {
            var found = false;
            var a_hit = 0.0;
            var t_hit = 0.0;
            var x_hit = vec3<f32>(0.0);
            var h_hit = 0.0;
            var shape_hit: LayerShape;
            loop {
                if i >= steps {
                    break;
                }
                let a = (f32(i) + offset) / f32(steps);
                let t = t0 + span * pow(a, p);
                let x = rd * t;
                let h = layer_altitude(x);
                let shape = layer_shape(l, x, h);
                // Every iteration costs a shape lookup: the step count counts them all.
                s.steps += 1u;
                if SKIPPING && coarse {
                    if shape.c <= 0.0 {
                        i += stride;
                        continue;
                    }
                    // A hit: back to the first sample after the last fine one or the last
                    // empty coarse one.
                    coarse = false;
                    empty_run = 0u;
                    let back = u32(max(i32(i) - i32(stride) + 1, last_fine + 1));
                    if back < i {
                        i = back;
                        continue;
                    }
                }
                last_fine = i32(i);
                if SKIPPING {
                    empty_run = select(0u, empty_run + 1u, shape.c <= 0.0);
                    coarse = stride > 1u && empty_run >= stride;
                }
                i += 1u;
                if shape.c > 0.0 {
                    found = true;
                    a_hit = a;
                    t_hit = t;
                    x_hit = x;
                    h_hit = h;
                    shape_hit = shape;
                    break;
                }
            }
            if !found {
                break;
            }
            let fade = 1.0 - smoothstep(0.8 * max_distance, max_distance, t_hit);
            let detail = 1.0 - smoothstep(DETAIL_NEAR, DETAIL_FAR, t_hit);
            let density_hit = layer_erode(l, shape_hit, detail) * fade;
            if density_hit <= 1.0e-5 {
                continue;
            }
            var at: SamplePoint;
            at.q = u.camera_pos.xyz + x_hit;
            at.v = saturate((h_hit - lay.altitude.x) * lay.altitude.z);
            at.layer = l;
            at.x = x_hit;
            at.h = h_hit;
            let dt_hit = span * p * pow(a_hit, p - 1.0) / f32(steps);
            if scatter_step(&s, at, rd, t_hit, dt_hit, density_hit) {
                done = true;
                break;
            }
        }
    }
    return march_result(s);
}

// Marches cloud-buffer pixel `cp`.
fn march_pixel(cp: vec2<u32>) -> CloudOut {
    var out: CloudOut;
    // The ray through the pixel's center, or, while a still view accumulates, through this
    // sample's point of the pixel (accumulation.zw).
    let xy = vec2<f32>(cp) + 0.5 + u.accumulation.zw;
    let ndc = ndc_of(xy, u.cloud_viewport.zw);
    let ro = u.camera_pos.xyz;
    let rd = view_ray(ndc);
    let s = surface_at(output_pixel_at(xy), ndc);
    var t_max = INF;
    if !s.background {
        t_max = s.t;
    }
    var m: MarchResult;
    if LAYER {
        m = march_layers(rd, t_max, blue_noise_at(cp));
    } else {
        m = march_clouds(ro, rd, t_max, blue_noise_at(cp));
    }
    var scattered = m.scattered;
    if LAYER && !ATMOSPHERE && m.depth < FAR {
        // Haze: far clouds fade into the sky's color.
        let air = exp(-m.depth / lu.planet.w);
        scattered = scattered * air + sky_light(rd) * (1.0 - air) * (1.0 - m.transmittance);
    }
    if ATMOSPHERE && m.depth < FAR {
        // Aerial perspective: the air in front of the clouds dims them and adds its own light
        // where they hide what is behind.
        let air = air_transmittance(ro, ro + rd * m.depth);
        scattered = scattered * air + sky_light(rd) * (1.0 - air) * (1.0 - m.transmittance);
    }
    out.color = vec4<f32>(scattered, m.transmittance);
    let debug_view = u_cf.debug_view;
    if debug_view == DEBUG_DENSITY {
        out.color = vec4<f32>(vec3<f32>(1.0 - m.transmittance), 0.0);
    } else if debug_view == DEBUG_TRANSMITTANCE {
        out.color = vec4<f32>(vec3<f32>(m.transmittance), 0.0);
    } else if debug_view == DEBUG_STEPS {
        var budget = u.primary_steps;
        if LAYER {
            budget = 0u;
            for (var l = 0u; l < min(lu_cf.layer_count, MAX_LAYERS); l++) {
                budget += lu.layers[l].steps.x;
            }
        }
        let fraction = f32(m.steps) / f32(max(budget, 1u));
        out.color = vec4<f32>(heatmap(fraction), fraction);
    }
    out.aux = aux_of(s.t, m.depth);
    return out;
}

// One pixel of each n x n block of the cloud buffer (all of them when n = 1).
@fragment
fn fs_march(@builtin(position) frag: vec4<f32>) -> CloudOut {
    let n = u.temporal.x;
    let cp = march_block(vec2<u32>(frag.xy)) * n + u.temporal.yz;
    if any(vec2<f32>(cp) >= u.cloud_viewport.xy) {
        var out: CloudOut;
        out.color = vec4<f32>(0.0, 0.0, 0.0, 1.0);
        out.aux = aux_of(FAR, FAR);
        return out;
    }
    return march_pixel(cp);
}
