// Cloudscape cloud layers: the density of up to four shells between two altitudes over a
// sphere, evaluated while marching from tiling noise (Schneider, "The Real-time Volumetric
// Cloudscapes of Horizon Zero Dawn", SIGGRAPH 2015, and "Nubis", SIGGRAPH 2017):
//
//   weather  = weather map at the column (r coverage, g cloud type, b density), drifting with
//              the wind at `weather_drift`
//   c        = saturate(weather.r + 2 coverage - 1)       (coverage 0: clear, 0.5: the map, 1: overcast)
//   base     = remap(perlin_worley, worley_fbm - 1, 1, 0, 1) * profile(h, type)
//   shape    = remap(base, 1 - c, 1, 0, 1) * c            (Schneider's coverage remap)
//   erosion  = detail Worley fBm, its lookup displaced by 2D curl noise, wispy at the base and
//              billowy at the top (mix(d, 1 - d, h * 10))
//   density  = remap(shape, erosion * detail_strength, 1, 0, 1) * density * weather.b
//
// Positions are relative to the camera (f32 keeps centimeters at kilometers from the origin):
// the planet's center is straight below the camera, at (0, -(R + camera altitude), 0), so that
// the world's y is the altitude near the camera and far clouds drop below the horizon as over
// a sphere. Altitudes use the cancellation-free form h = h_cam + (2 c.x + x.x) / (|c + x| + |c|).
// The noise offsets (camera position and wind drift, modulo each tile) are computed in f64 on
// the CPU. The tops lean downwind by `skew` (the lookup shifts with the height fraction).
// Light: `light_steps` samples toward the light inside the layer, their spacing growing
// quadratically over `light_distance`, plus one far sample standing for the next two
// `light_distance`s (Schneider 2015's short march and long-distance sample; along the light ray,
// without his cone), without the detail erosion. Ground and solids: a camera-following 2D map of the optical depth through
// every layer toward the sun (layer_shadow.wgsl), looked up where the sun ray from the point
// crosses the lowest base.
// Bindings: group 0, 12 to 17 (the CloudPass module and the layer-shadow module share them).
// Requires common.wgsl.

const MAX_LAYERS: u32 = 4u;
// The ground-shadow map's far level covers this many times the near level's side.
const FAR_LEVEL: f32 = 5.0;

// Twin of `GpuLayer` in crates/cloudscape/src/cloud/layer.rs.
struct GpuLayer {
    // x: bottom altitude, y: top altitude (m), z: 1 / thickness, w: density.
    altitude: vec4<f32>,
    // x: coverage in [0, 1] (scaled), y: cloud type, z: type variation, w: 1 / shape tile (m).
    shape: vec4<f32>,
    // xyz: offset of the shape lookup in tiles (camera and wind, modulo 1); w: 1 / detail tile.
    shape_offset: vec4<f32>,
    // xyz: offset of the detail lookup in tiles.
    detail_offset: vec4<f32>,
    // xy: offset of the weather lookup in tiles; zw: skew of the tops (x, z), meters.
    weather: vec4<f32>,
    // x: view-ray steps through the layer.
    steps: vec4<u32>,
}

// Twin of `LayerUniforms` in crates/cloudscape/src/cloud/layer.rs.
struct LayerUniforms {
    layers: array<GpuLayer, 4>,
    // x: planet radius, y: camera altitude (its world y), z: max distance, w: haze distance (m).
    planet: vec4<f32>,
    // x: 1 / weather tile, y: 1 / curl tile (m), z: detail strength, w: curl strength (tiles).
    noise: vec4<f32>,
    // xy: offset of the curl lookup in tiles; zw: offset of the shadow map's center from the
    // camera (x, z), meters.
    curl_offset: vec4<f32>,
    // xyz: unit direction toward the sun (the shadow map's light); w: the map's half extent (m).
    shadow_dir: vec4<f32>,
    // The planet's surface beyond the solids: rgb albedo, w altitude (m).
    ground: vec4<f32>,
    // xy: how far (x, z) the clouds' shadows moved with the wind since the ground-shadow map
    // was baked, meters (it is baked again once that passes half a texel).
    shadow_shift: vec4<f32>,
    layer_count: u32,
    light_steps: u32,
    light_distance: f32,
    // Index of the light the shadow map belongs to, or 0xffffffff.
    shadow_light: u32,
    // 1: background pixels below the horizon show the planet's surface.
    ground_on: u32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

@group(0) @binding(12) var<uniform> lu: LayerUniforms;
// The same block, read where a condition or a loop bound depends on parameters alone (see
// `u_cf` in cloud.wgsl).
@group(0) @binding(20) var<uniform> lu_cf: LayerUniforms;
@group(0) @binding(13) var shape_tex: texture_3d<f32>;
@group(0) @binding(14) var detail_tex: texture_3d<f32>;
@group(0) @binding(15) var curl_tex: texture_2d<f32>;
@group(0) @binding(16) var weather_tex: texture_2d<f32>;
@group(0) @binding(17) var repeat_sampler: sampler;

// Altitude of the camera-relative point x (the cancellation-free form above).
fn layer_altitude(x: vec3<f32>) -> f32 {
    let c = lu.planet.x + lu.planet.y;
    let p = vec3<f32>(x.x, x.y + c, x.z);
    return lu.planet.y + (2.0 * c * x.y + dot(x, x)) / (length(p) + c);
}

// Distances along the unit ray x = t rd (from the camera) where it crosses the sphere of
// altitude `alt`: (near, far), both FAR_MISS when it misses. Stable quadratic roots.
const FAR_MISS: f32 = -1.0e30;

fn sphere_hits(rd: vec3<f32>, alt: f32) -> vec2<f32> {
    let c = lu.planet.x + lu.planet.y;
    let b = c * rd.y;
    // c^2 - r^2 without cancellation.
    let cc = (lu.planet.y - alt) * (2.0 * lu.planet.x + lu.planet.y + alt);
    let disc = b * b - cc;
    if disc < 0.0 {
        return vec2<f32>(FAR_MISS);
    }
    let q = -(b + select(-1.0, 1.0, b >= 0.0) * sqrt(disc));
    let t0 = q;
    let t1 = cc / select(q, -1.0e-30, q == 0.0);
    return vec2<f32>(min(t0, t1), max(t0, t1));
}

// The stretch of the view ray inside layer `l`, from the camera: (enter, exit), enter >= exit
// when it misses. One stretch: a ray from above that grazes below the base and rises again
// is not followed out (the ground or the distance ends it first in practice).
fn layer_segment(l: u32, rd: vec3<f32>) -> vec2<f32> {
    let lay = lu.layers[l];
    let h = lu.planet.y;
    let inner = sphere_hits(rd, lay.altitude.x);
    let outer = sphere_hits(rd, lay.altitude.y);
    var seg = vec2<f32>(0.0, -1.0);
    if h < lay.altitude.x {
        // Below: from the base (the far hit of the inner sphere) to the top.
        seg = vec2<f32>(inner.y, outer.y);
    } else if h <= lay.altitude.y {
        // Inside: to the top, or to the base when the ray comes down to it.
        var exit = outer.y;
        if inner.x > 0.0 {
            exit = min(exit, inner.x);
        }
        seg = vec2<f32>(0.0, exit);
    } else if outer.x > 0.0 {
        // Above: from the top to the base, or out through the top again.
        var exit = outer.y;
        if inner.x > 0.0 {
            exit = inner.x;
        }
        seg = vec2<f32>(outer.x, exit);
    }
    return seg;
}

// Vertical profile of a cloud type over the layer's height fraction (0 stratus .. 3
// cumulonimbus: where it peaks and where it ends), flat at the base.
fn layer_profile(hf: f32, cloud_type: f32) -> f32 {
    let t = clamp(cloud_type, 0.0, 3.0);
    // (peak, top) of stratus, stratocumulus, cumulus, cumulonimbus.
    var shape: vec2<f32>;
    if t < 1.0 {
        shape = mix(vec2<f32>(0.1, 0.3), vec2<f32>(0.2, 0.5), t);
    } else if t < 2.0 {
        shape = mix(vec2<f32>(0.2, 0.5), vec2<f32>(0.3, 0.85), t - 1.0);
    } else {
        shape = mix(vec2<f32>(0.3, 0.85), vec2<f32>(0.45, 1.0), t - 2.0);
    }
    let rise = smoothstep(0.0, 0.08, hf);
    let fall = 1.0 - smoothstep(shape.x, shape.y, hf);
    return rise * fall;
}

// The shape of layer `l` at a point before the detail erosion: its density `c` (an upper
// bound of the eroded density, which only takes away), and what the erosion needs.
struct LayerShape {
    c: f32,
    hf: f32,
    xz: vec2<f32>,
    p: vec3<f32>,
    scale: f32,
}

// The weather map (r coverage, g type, b density) under the camera-relative point x.
fn layer_weather(l: u32, x: vec3<f32>, h: f32) -> vec4<f32> {
    let lay = lu.layers[l];
    let hf = (h - lay.altitude.x) * lay.altitude.z;
    let xz = x.xz - lay.weather.zw * hf;
    return textureSampleLevel(weather_tex, repeat_sampler, xz * lu.noise.x + lay.weather.xy, 0.0);
}

fn layer_shape(l: u32, x: vec3<f32>, h: f32) -> LayerShape {
    return layer_shape_in(l, x, h, layer_weather(l, x, h));
}

// layer_shape with the weather `w` given (the light march reuses its start point's).
fn layer_shape_in(l: u32, x: vec3<f32>, h: f32, w: vec4<f32>) -> LayerShape {
    let lay = lu.layers[l];
    var s: LayerShape;
    s.hf = (h - lay.altitude.x) * lay.altitude.z;
    s.c = 0.0;
    if s.hf <= 0.0 || s.hf >= 1.0 {
        return s;
    }
    // Tops lean downwind.
    s.xz = x.xz - lay.weather.zw * s.hf;
    let coverage = saturate(w.r + 2.0 * lay.shape.x - 1.0);
    let cloud_type = mix(lay.shape.y, w.g * 3.0, lay.shape.z);
    s.p = vec3<f32>(s.xz.x, h, s.xz.y);
    let b = textureSampleLevel(shape_tex, repeat_sampler, s.p * lay.shape.w + lay.shape_offset.xyz, 0.0);
    let low = b.g * 0.625 + b.b * 0.25 + b.a * 0.125;
    let base = saturate(remap(b.r, low - 1.0, 1.0, 0.0, 1.0)) * layer_profile(s.hf, cloud_type);
    s.c = saturate(remap(base, 1.0 - coverage, 1.0, 0.0, 1.0)) * coverage;
    s.scale = lay.altitude.w * w.b;
    return s;
}

// The density from the shape: the detail erosion scaled by `detail` (0 skips it: the light
// march; the view march fades it with distance, where the steps grow too long to resolve it
// and it would only sparkle), times the layer's and the weather map's density.
fn layer_erode(l: u32, s: LayerShape, detail: f32) -> f32 {
    let lay = lu.layers[l];
    var c = s.c;
    if detail > 0.0 && lu_cf.noise.z > 0.0 {
        let curl = textureSampleLevel(curl_tex, repeat_sampler, s.xz * lu.noise.y + lu.curl_offset.xy, 0.0).xy;
        let q = s.p * lay.shape_offset.w + lay.detail_offset.xyz + vec3<f32>(curl.x, 0.0, curl.y) * lu.noise.w * (1.0 - s.hf);
        let d = textureSampleLevel(detail_tex, repeat_sampler, q, 0.0);
        let high = d.r * 0.625 + d.g * 0.25 + d.b * 0.125;
        let erosion = mix(high, 1.0 - high, saturate(s.hf * 10.0));
        c = saturate(remap(c, erosion * lu.noise.z * detail, 1.0, 0.0, 1.0));
    }
    return c * s.scale;
}

// Density of layer `l` at the camera-relative point x of altitude h (see layer_erode).
fn layer_density(l: u32, x: vec3<f32>, h: f32, detail: f32) -> f32 {
    return layer_erode(l, layer_shape(l, x, h), detail);
}

// Optical depth (density integral) of layer `l` from x (altitude h) toward unit direction
// `dir`, at most `max_dist`: `light_steps` samples spaced quadratically over `light_distance`
// and one far sample at twice it,
// without the erosion, under the weather of the start point (the light ray's few hundred
// meters cross a few texels of the weather map: one lookup instead of one per sample).
fn layer_light_depth(l: u32, x: vec3<f32>, h: f32, dir: vec3<f32>, max_dist: f32) -> f32 {
    let n = lu_cf.light_steps;
    if n == 0u {
        return 0.0;
    }
    let w = layer_weather(l, x, h);
    let reach = min(lu.light_distance, max_dist);
    var od = 0.0;
    var prev = 0.0;
    for (var j = 0u; j < n; j++) {
        let s = f32(j + 1u) / f32(n);
        let t1 = reach * s * s;
        let mid = 0.5 * (prev + t1);
        let y = x + dir * mid;
        od += layer_erode(l, layer_shape_in(l, y, layer_altitude(y), w), 0.0) * (t1 - prev);
        prev = t1;
    }
    // One far sample stands for [reach, 3 reach] (Schneider 2015's long-distance sample): the
    // shadow of the rest of a tall cloud.
    if max_dist > 3.0 * reach {
        let y = x + dir * (2.0 * reach);
        od += layer_density(l, y, layer_altitude(y), 0.0) * (2.0 * reach);
    }
    return od;
}

// Optical depth through every layer toward `dir` from a point at altitude h below or at the
// lowest base, camera-relative position x: `steps` samples per layer, each layer's crossing
// taken as flat (its base and top planes; fine over the map's few tens of kilometers).
fn layers_column_depth(x: vec3<f32>, h: f32, dir: vec3<f32>, steps: u32) -> f32 {
    if dir.y <= 0.01 {
        return 0.0;
    }
    var od = 0.0;
    let count = min(lu_cf.layer_count, MAX_LAYERS);
    for (var l = 0u; l < count; l++) {
        let lay = lu.layers[l];
        let t0 = max(lay.altitude.x - h, 0.0) / dir.y;
        let t1 = max(lay.altitude.y - h, 0.0) / dir.y;
        let dt = (t1 - t0) / f32(steps);
        for (var j = 0u; j < steps; j++) {
            let y = x + dir * (t0 + (f32(j) + 0.5) * dt);
            od += layer_density(l, y, layer_altitude(y), 0.0) * dt;
        }
    }
    return od;
}

// Altitude of the lowest layer base: the first layer's (the CPU sorts them by their base).
fn lowest_base() -> f32 {
    return lu.layers[0].altitude.x;
}
