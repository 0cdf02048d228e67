// Cloudscape CloudPass, the march (see cloud.wgsl for the whole algorithm and the order of the
// files): a fixed lattice of `primary_steps` samples through the domain, jittered per pixel,
// with empty-space skipping over the max grid and early termination; single scattering of every
// light and the ambient light at each sample (the energy-conserving step integral of Hillaire
// 2016), the higher octaves from `multiple_scattering` (cloud_light.wgsl); and fs_march, one
// pixel of every n x n block of the cloud buffer.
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
            var seen: SampleLights;
            seen.count = min(u.light_count, MAX_LIGHTS);
            var source = ambient;
            for (var k = 0u; k < seen.count; k++) {
                let l = light_at(k, q);
                let depth = optical_depth(l, q);
                // Solids cut the light shafts.
                let lit = l.radiance * solid_visibility(k, q + u.volume_offset.xyz, 1);
                let cos_k = dot(rd, l.dir);
                source += lit * light_response(depth, cos_k, 1.0, 1.0);
                if MULTIPLE_SCATTERING {
                    seen.od[k] = depth;
                    seen.radiance[k] = lit;
                    seen.cos_theta[k] = cos_k;
                }
            }
            if u.energy_conserving != 0u {
                scattered += transmittance * source * u.albedo * (1.0 - step_t);
            } else {
                scattered += transmittance * source * u.albedo * sigma * dt;
            }
            if MULTIPLE_SCATTERING {
                scattered += multiple_scattering(sigma, dt, &seen, &octave_t, octaves);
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
