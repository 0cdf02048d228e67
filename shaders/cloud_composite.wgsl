// Cloudscape CloudPass, resolve and composite (see cloud.wgsl for the whole algorithm and the
// order of the files): fs_resolve reprojects the history (Karis 2014's neighbourhood clamp) at
// the cloud-buffer resolution; fs_composite upsamples the clouds depth-aware to the output,
// lights the solids or draws the sky, and composites surface * transmittance + in-scattering.
// Requires common.wgsl, cloud.wgsl and cloud_light.wgsl.

// fs_resolve: this frame's marched pixels and the history. fs_composite: the clouds.
// color: rgb = in-scattered light, a = transmittance. aux: x = distance to the surface,
// y = transmittance-weighted distance to the clouds (FAR without clouds), both as log2 of
// meters (rgba16float everywhere, the GL backend included, keeps about 1% precision).
@group(1) @binding(0) var fresh_color: texture_2d<f32>;
@group(1) @binding(1) var fresh_aux: texture_2d<f32>;
@group(1) @binding(2) var history_color: texture_2d<f32>;
@group(1) @binding(3) var history_aux: texture_2d<f32>;
// fs_accumulate: bindings 0 and 1 are the resolved cloud buffer (the prior it upsamples),
// 2 and 3 the output-resolution history (mean and weight), 4 this frame's marched rays.
@group(1) @binding(4) var march_color: texture_2d<f32>;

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
    let flags = u_cf.temporal.w;
    if all(cp % n == u.temporal.yz) {
        // Marched this frame: replaces the history, or is averaged into it (a still view's
        // accumulation: weight 1/k for its k-th sample, temporal.rs).
        out.color = textureLoad(fresh_color, march_texel(vec2<i32>(block)), 0);
        out.aux = textureLoad(fresh_aux, march_texel(vec2<i32>(block)), 0);
        if (flags & HISTORY_STILL) != 0u {
            out.color = mix(textureLoad(history_color, vec2<i32>(cp), 0), out.color, u.accumulation.x);
        }
        return out;
    }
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
        let c = textureLoad(fresh_color, march_texel(clamp(center + o, vec2<i32>(0), fresh_hi)), 0);
        lo = min(lo, c);
        hi = max(hi, c);
    }
    let nearest = textureLoad(fresh_color, march_texel(center), 0);
    let cloud_t = decode_distance(textureLoad(fresh_aux, march_texel(center), 0).y);
    if (flags & HISTORY_VALID) == 0u {
        out.color = nearest;
        out.aux = aux_of(s.t, cloud_t);
        return out;
    }
    let ro = u.camera_pos.xyz;
    let rd = view_ray(ndc);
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
    // A point that did not move takes its own texel: bilinear weights off by float rounding
    // would blur the history a little every frame.
    let moved_px = length(prev_xy - (vec2<f32>(cp) + 0.5));
    let history = select(history_bilinear(prev_xy), textureLoad(history_color, vec2<i32>(cp), 0), moved_px < 1.0e-3);
    // The clamp guards against history that moved (disocclusion, ghosting), but its box holds
    // only the four marched neighbours, n pixels apart: applied in full to history that did not
    // move, it erodes every detail finer than n pixels toward that range frame after frame and
    // leaves the marched pixels standing out as a dot pattern (at n = 4 even with a still
    // camera, as soon as the time advances). So it acts in proportion to how far the point
    // moved on screen: fully from half a cloud pixel on.
    let w = saturate(2.0 * moved_px);
    out.color = mix(history, clamp(history, lo, hi), w);
    // The clouds' distance (the haze and aerial perspective on them) follows the colour: the
    // pixel's own from the history, the nearest marched neighbour's as the clamp takes over.
    let history_xy = vec2<i32>(clamp(prev_xy, vec2<f32>(0.5), u.cloud_viewport.xy - 0.5));
    let history_t = textureLoad(history_aux, history_xy, 0).y;
    out.aux = vec4<f32>(encode_distance(s.t), mix(history_t, encode_distance(cloud_t), w), 0.0, 0.0);
    return out;
}

// Depth-aware upsampling of the cloud buffer to output pixel `pix` whose surface lies at
// distance t, in one filtered fetch: the four nearest cloud texels' surface distances come
// from one gather, and the bilinear lookup's coordinate is moved so that its weights fall on
// the texels that see the same surface (log2 distances within 0.05, about 3.5%):
// - all four: the plain bilinear weights;
// - an edge's two texels (a row or a column of the 2 x 2): the coordinate moved onto that
//   edge, which interpolates the two alone, linearly along it;
// - any other set: the centre of the closest-depth texel, which returns it alone.
// The fetch is the clouds' only one: the 2 x 2 loads and weights of a bilateral filter cost
// 2.5 ms of a 640x360 composite on lavapipe (4 loads and a gather against a gather and a
// lookup), and a moved coordinate gives the same weights wherever the matching texels form
// a row, a column or the whole block (a bilateral weight differs only where 3 or 2 diagonal
// texels match, a pixel or two along a silhouette).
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
    let same = diff < vec4<f32>(0.05);
    // Texel centres: lo (the (-,-) texel) and hi = lo + 1, clamped to the cloud viewport.
    let lo = floor(pc - 0.5) + 0.5;
    let hi = min(lo + 1.0, u.cloud_viewport.xy - 0.5);
    // The closest-depth texel's centre (the centres in gather order).
    let centres = array<vec2<f32>, 4>(vec2<f32>(lo.x, hi.y), hi, vec2<f32>(hi.x, lo.y), lo);
    var best = centres[0];
    var best_diff = diff.x;
    for (var k = 1; k < 4; k++) {
        let closer = diff[k] < best_diff;
        best = select(best, centres[k], closer);
        best_diff = select(best_diff, diff[k], closer);
    }
    var at = best;
    // Rows: (-,+)(+,+) is the upper one (y = hi), (-,-)(+,-) the lower; columns likewise.
    let upper = same.x && same.y && !same.z && !same.w;
    let lower = same.w && same.z && !same.x && !same.y;
    let left = same.x && same.w && !same.y && !same.z;
    let right = same.y && same.z && !same.x && !same.w;
    at = select(at, vec2<f32>(pc.x, hi.y), upper);
    at = select(at, vec2<f32>(pc.x, lo.y), lower);
    at = select(at, vec2<f32>(lo.x, pc.y), left);
    at = select(at, vec2<f32>(hi.x, pc.y), right);
    at = select(at, pc, all(same));
    return textureSampleLevel(fresh_color, density_sampler, at / full, 0.0);
}

// The composite into the HDR output alone.
@fragment
fn fs_composite(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    return composite(frag);
}

// The composite's two outputs: the HDR radiance and its display color.
struct DisplayOut {
    @location(0) hdr: vec4<f32>,
    @location(1) display: vec4<f32>,
}

// The composite into the HDR output and the display target (`CloudDescriptor::display_format`):
// the TonemapPass's mapping (common.wgsl's display_color) applied here saves the frame a
// full-resolution pass.
@fragment
fn fs_composite_display(@builtin(position) frag: vec4<f32>) -> DisplayOut {
    var out: DisplayOut;
    out.hdr = composite(frag);
    out.display = display_color(out.hdr.rgb, u.exposure, ENCODE_SRGB);
    return out;
}

fn composite(frag: vec4<f32>) -> vec4<f32> {
    let pix = vec2<i32>(frag.xy);
    let ndc = ndc_of(frag.xy, u.viewport.zw);
    let ro = u.camera_pos.xyz;
    let rd = view_ray(ndc);

    if SLICE_VIEW {
        let uvw = vec3<f32>(frag.x * u.viewport.z, u.slice_height, frag.y * u.viewport.w);
        var d: f32;
        if LAYER {
            // The lowest layer at that height fraction, over one weather tile centered on the
            // camera (x left to right, z top to bottom).
            // (u_cf: layer_shape_in branches on the height fraction, here a parameter.)
            let lay = lu.layers[0];
            let h = mix(lay.altitude.x, lay.altitude.y, u_cf.slice_height);
            let xz = (uvw.xz - 0.5) / lu.noise.x;
            d = layer_density(0u, vec3<f32>(xz.x, h - lu.planet.y, xz.y), h, 1.0);
        } else {
            d = textureSampleLevel(density_tex, density_sampler, uvw, 0.0).r;
        }
        return vec4<f32>(vec3<f32>(d), 1.0);
    }
    let s = surface_at(pix, ndc);
    let clouds = upsample_clouds(pix, s.t);
    let debug_view = u_cf.debug_view;
    if debug_view == DEBUG_DENSITY || debug_view == DEBUG_TRANSMITTANCE {
        return vec4<f32>(clouds.rgb, 1.0);
    }
    if debug_view == DEBUG_STEPS {
        // Alpha: the samples taken as a fraction of primary_steps.
        return clouds;
    }

    var surface: vec3<f32>;
    if HOST_SURFACE {
        surface = textureLoad(color_tex, pix, 0).rgb;
        if !s.background && u_cf.host_shadow > 0.0 && u_cf.light_count > 0u {
            let q = s.pos - u.volume_offset.xyz;
            let l = light_at(0u, q);
            var od: f32;
            if LAYER {
                od = layer_surface_depth(0u, s.pos, l.dir);
            } else {
                od = surface_optical_depth(l, q);
            }
            surface *= mix(1.0, exp(-od * u.light_absorption) * solid_visibility(0u, s.pos, 3), u.host_shadow);
        }
    } else {
        // One lit point per pixel: the solid under it or, with the layers, the planet's surface
        // beyond the solids (so that each pixel shades once: this rasterizer runs both sides
        // of a branch).
        var pos = s.pos;
        var t = s.t;
        // (The split draws fix `lit` at compile time where they can, so the other path is
        // not issued.)
        var lit = !s.background;
        if SOLIDS_ONLY {
            lit = true;
        } else if BACKGROUND_ONLY {
            lit = false;
        }
        var albedo = textureLoad(color_tex, pix, 0).rgb;
        var n = textureLoad(normal_tex, pix, 0, 0).xyz;
        // What the solid emits (glTF emissive), added to what it reflects.
        var glow = textureLoad(normal_tex, pix, 1, 0).rgb;
        // (A ground-only draw's pixels all see the ground, which the host checked: no sky
        // path is compiled into it.)
        if LAYER && !SOLIDS_ONLY && !SKY_ONLY && (GROUND_ONLY || (s.background && lu_cf.ground_on != 0u)) {
            let hit = sphere_hits(rd, lu.ground.w);
            if GROUND_ONLY || (lu_cf.planet.y > lu_cf.ground.w && hit.x > 0.0) {
                let x = rd * hit.x;
                pos = ro + x;
                t = hit.x;
                n = vec3<f32>(x.x, x.y + lu.planet.x + lu.planet.y, x.z);
                albedo = lu.ground.rgb;
                glow = vec3<f32>(0.0);
                lit = true;
            }
        }
        if lit {
            surface = shade_surface(pos, normalize(n), albedo) + glow;
            if ATMOSPHERE {
                let air = air_transmittance(ro, pos);
                surface = surface * air + sky_light(rd) * (1.0 - air);
            } else if LAYER {
                // The layers' haze, as on the clouds.
                let air = exp(-t / lu.planet.w);
                surface = surface * air + sky_light(rd) * (1.0 - air);
            }
        } else if u_cf.draw_sky != 0u {
            surface = sky_radiance(rd);
        } else {
            surface = vec3<f32>(0.0);
        }
    }
    return vec4<f32>(surface * clouds.a + clouds.rgb, 1.0);
}

// fs_accumulate's targets: the running mean of the samples inside each output pixel, their
// total weight (x), and the clouds the composite uses.
struct AccumulateOut {
    @location(0) mean: vec4<f32>,
    @location(1) weight: vec4<f32>,
    @location(2) clouds: vec4<f32>,
}

// Weight of the upsampled clouds against the mean of an output pixel's own samples: a pixel
// with one sample takes 4/5 of it, one with eight 32/33 (each sample is a point of the pixel,
// the prior a blur over 2 cloud pixels).
const ACCUMULATION_PRIOR: f32 = 0.25;
// Samples averaged per output pixel before the mean becomes an exponential average.
const ACCUMULATION_MAX: f32 = 64.0;

// Temporal super-resolution of a still view below the output size. This frame's rays left
// their cloud pixels' centers by accumulation.zw; the one nearest output pixel `pix` is
// averaged into the pixel's mean when it falls inside the pixel (a box filter, the output
// pixel's own footprint: the mean converges to the pixel's average over its area, as at full
// resolution). The composite then takes the mean, blended with the depth-aware upsampling of
// the resolved cloud buffer by their weights.
@fragment
fn fs_accumulate(@builtin(position) frag: vec4<f32>) -> AccumulateOut {
    var out: AccumulateOut;
    let pix = vec2<i32>(frag.xy);
    let s = surface_at(pix, ndc_of(frag.xy, u.viewport.zw));
    // Cloud pixels per output pixel, and this pixel's center in cloud pixels.
    let scale = u.cloud_viewport.xy * u.viewport.zw;
    let pc = frag.xy * scale;
    let n = f32(u.temporal.x);
    let first = vec2<f32>(u.temporal.yz) + 0.5 + u.accumulation.zw;
    // The marched ray nearest the pixel's center: ray b of the march target sits at
    // b * n + first in the cloud buffer.
    let b = clamp(vec2<i32>(round((pc - first) / n)), vec2<i32>(0), fresh_max());
    let d = (vec2<f32>(b) * n + first - pc) / scale;
    let w = select(0.0, 1.0, all(abs(d) <= vec2<f32>(0.5)));
    let sample = textureLoad(march_color, march_texel(b), 0);
    var mean = vec4<f32>(0.0);
    var weight = 0.0;
    if (u_cf.temporal.w & ACCUMULATION_RESET) == 0u {
        mean = textureLoad(history_color, pix, 0);
        weight = textureLoad(history_aux, pix, 0).x;
    }
    let total = min(weight + w, ACCUMULATION_MAX);
    out.mean = mix(mean, sample, w / max(total, 1.0e-6));
    out.weight = vec4<f32>(total, 0.0, 0.0, 0.0);
    let prior = upsample_clouds(pix, s.t);
    out.clouds = (out.mean * total + prior * ACCUMULATION_PRIOR) / (total + ACCUMULATION_PRIOR);
    return out;
}
