// Cloudscape DensityPass, the cloud layer's tiling noise textures, baked once per change of the
// noise parameters (Schneider, "The Real-time Volumetric Cloudscapes of Horizon Zero Dawn",
// SIGGRAPH 2015; "Nubis: Authoring Real-Time Volumetric Cloudscapes", SIGGRAPH 2017):
//
// cs_shape    base shape, N^3 rgba8: r = Perlin-Worley (Perlin fBm dilated by Worley fBm),
//             g, b, a = inverted Worley fBm from 2, 4 and 8 cells across the tile (the finest
//             octave has two texels a cell at N = 64).
// cs_detail   detail, (N/2)^3 rgba8: r, g, b = inverted Worley fBm from 1, 2 and 4 cells.
// cs_curl     2D curl of a periodic Perlin fBm (Bridson et al., "Curl-Noise for Procedural
//             Fluid Flow", SIGGRAPH 2007): rg = a divergence-free 2D displacement in about
//             [-1, 1] (rgba16float).
// cs_weather  weather map, 2D rgba8: r = coverage (Perlin fBm at `weather_frequency` features
//             across the tile), g = cloud type, b = density (slower noises), a = 1.
//
// Every texture tiles: the lattices of the Perlin and Worley noises are taken modulo their
// period (a whole number of cells across the tile at every octave), so the opposite faces of
// each texture continue each other under a repeating sampler.
// Requires common.wgsl (hash33).

// Twin of `NoiseUniforms` in crates/cloudscape/src/layer_noise.rs.
struct NoiseUniforms {
    seed: u32,
    weather_frequency: u32,
    _pad0: u32,
    _pad1: u32,
}

// A uniform buffer everywhere: no condition or loop bound below depends on it alone (see
// `u_cf` in cloud.wgsl).
@group(0) @binding(0) var<uniform> n: NoiseUniforms;
@group(0) @binding(1) var shape_out: texture_storage_3d<rgba8unorm, write>;
@group(0) @binding(2) var detail_out: texture_storage_3d<rgba8unorm, write>;
@group(0) @binding(3) var curl_out: texture_storage_2d<rgba16float, write>;
@group(0) @binding(4) var weather_out: texture_storage_2d<rgba8unorm, write>;

fn wrap(c: vec3<i32>, period: i32) -> vec3<i32> {
    return ((c % period) + period) % period;
}

// Periodic gradient noise (Perlin 2002, quintic fade) with `period` lattice cells per unit of
// `p`'s tile: p in [0, period). About [-1, 1].
fn perlin_periodic(p: vec3<f32>, period: i32, seed: u32) -> f32 {
    let i = vec3<i32>(floor(p));
    let f = p - floor(p);
    let w = f * f * f * (f * (f * 6.0 - 15.0) + 10.0);
    var corners: array<f32, 8>;
    for (var k = 0; k < 8; k++) {
        let o = vec3<i32>(k & 1, (k >> 1) & 1, (k >> 2) & 1);
        let g = hash33(wrap(i + o, period), seed) * 2.0 - 1.0;
        corners[k] = dot(g, f - vec3<f32>(o));
    }
    let x0 = mix(corners[0], corners[1], w.x);
    let x1 = mix(corners[2], corners[3], w.x);
    let x2 = mix(corners[4], corners[5], w.x);
    let x3 = mix(corners[6], corners[7], w.x);
    return mix(mix(x0, x1, w.y), mix(x2, x3, w.y), w.z) * 1.6;
}

// Perlin fBm over the unit tile `uvw` with `cells` cells at the first octave (doubling per
// octave, amplitude halving), mapped to about [0, 1].
fn perlin_fbm(uvw: vec3<f32>, cells: i32, octaves: i32, seed: u32) -> f32 {
    var sum = 0.0;
    var amplitude = 1.0;
    var norm = 0.0;
    var c = cells;
    for (var o = 0; o < octaves; o++) {
        sum += perlin_periodic(uvw * f32(c), c, seed + u32(o) * 17u) * amplitude;
        norm += amplitude;
        amplitude *= 0.5;
        c *= 2;
    }
    return saturate(0.5 + 0.5 * sum / norm);
}

// Periodic Worley F1 over `p` in [0, period)^3, one feature point per cell: the distance to
// the nearest feature, clamped to 1. Searches the 2 x 2 x 2 cells nearest to `p` (Gustavson's
// "cellular2x2x2"; rare configurations overestimate the distance slightly), on the periodic
// lattice, so the result tiles exactly.
fn worley_periodic(p: vec3<f32>, period: i32, seed: u32) -> f32 {
    let cell = vec3<i32>(floor(p));
    let f = p - floor(p);
    let side = select(vec3<i32>(-1), vec3<i32>(0), f >= vec3<f32>(0.5));
    var d2 = 8.0;
    for (var z = 0; z <= 1; z++) {
        for (var y = 0; y <= 1; y++) {
            for (var x = 0; x <= 1; x++) {
                let o = side + vec3<i32>(x, y, z);
                let feature = vec3<f32>(o) + hash33(wrap(cell + o, period), seed);
                let d = feature - f;
                d2 = min(d2, dot(d, d));
            }
        }
    }
    return min(sqrt(d2), 1.0);
}

// Inverted Worley at `cells`, 2 `cells`, ... 16 `cells` across the tile (five octaves); the
// fBm of three consecutive ones (weights 0.625, 0.25, 0.125) is an inverted Worley fBm, and
// the three channels share their octaves.
fn worley_octaves(uvw: vec3<f32>, cells: i32, seed: u32) -> array<f32, 5> {
    var w: array<f32, 5>;
    var c = cells;
    for (var o = 0; o < 5; o++) {
        w[o] = 1.0 - worley_periodic(uvw * f32(c), c, seed + u32(o));
        c *= 2;
    }
    return w;
}

fn worley_fbm3(w: array<f32, 5>, first: i32) -> f32 {
    return saturate(0.625 * w[first] + 0.25 * w[first + 1] + 0.125 * w[first + 2]);
}

fn remap01(v: f32, lo: f32, hi: f32) -> f32 {
    return saturate((v - lo) / max(hi - lo, 1.0e-5));
}

@compute @workgroup_size(4, 4, 4)
fn cs_shape(@builtin(global_invocation_id) id: vec3<u32>) {
    let dims = textureDimensions(shape_out);
    if any(id >= dims) {
        return;
    }
    let uvw = (vec3<f32>(id) + 0.5) / vec3<f32>(dims);
    let perlin = perlin_fbm(uvw, 4, 4, n.seed);
    let w = worley_octaves(uvw, 2, n.seed + 101u);
    let w4 = worley_fbm3(w, 0);
    let w8 = worley_fbm3(w, 1);
    let w16 = worley_fbm3(w, 2);
    // Perlin-Worley: the Perlin fBm dilated by the Worley fBm (Schneider 2015).
    let perlin_worley = remap01(perlin, w4 - 1.0, 1.0);
    textureStore(shape_out, vec3<i32>(id), vec4<f32>(perlin_worley, w4, w8, w16));
}

@compute @workgroup_size(4, 4, 4)
fn cs_detail(@builtin(global_invocation_id) id: vec3<u32>) {
    let dims = textureDimensions(detail_out);
    if any(id >= dims) {
        return;
    }
    let uvw = (vec3<f32>(id) + 0.5) / vec3<f32>(dims);
    let w = worley_octaves(uvw, 1, n.seed + 404u);
    textureStore(detail_out, vec3<i32>(id), vec4<f32>(worley_fbm3(w, 0), worley_fbm3(w, 1), worley_fbm3(w, 2), 1.0));
}

@compute @workgroup_size(8, 8, 1)
fn cs_curl(@builtin(global_invocation_id) id: vec3<u32>) {
    let dims = textureDimensions(curl_out);
    if any(id.xy >= dims) {
        return;
    }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(dims);
    // The curl of the scalar potential psi(x, y): (d psi / dy, -d psi / dx), central
    // differences of one texel (the same periodic lattice, so the differences tile too).
    let e = 1.0 / f32(dims.x);
    let px = perlin_fbm(vec3<f32>(uv + vec2<f32>(e, 0.0), 0.5), 4, 3, n.seed + 707u)
        - perlin_fbm(vec3<f32>(uv - vec2<f32>(e, 0.0), 0.5), 4, 3, n.seed + 707u);
    let py = perlin_fbm(vec3<f32>(uv + vec2<f32>(0.0, e), 0.5), 4, 3, n.seed + 707u)
        - perlin_fbm(vec3<f32>(uv - vec2<f32>(0.0, e), 0.5), 4, 3, n.seed + 707u);
    // Scaled so that the displacement is about [-1, 1].
    let curl = vec2<f32>(py, -px) / (2.0 * e) / 8.0;
    textureStore(curl_out, vec2<i32>(id.xy), vec4<f32>(clamp(curl, vec2<f32>(-1.0), vec2<f32>(1.0)), 0.0, 1.0));
}

@compute @workgroup_size(8, 8, 1)
fn cs_weather(@builtin(global_invocation_id) id: vec3<u32>) {
    let dims = textureDimensions(weather_out);
    if any(id.xy >= dims) {
        return;
    }
    let uv = (vec2<f32>(id.xy) + 0.5) / vec2<f32>(dims);
    let f = i32(max(n.weather_frequency, 1u));
    // The z coordinate of the 3D lattice is fixed (0.5 of a cell): a 2D periodic slice.
    let coverage = perlin_fbm(vec3<f32>(uv, 0.5 / f32(f)), f, 5, n.seed + 808u);
    let cloud_type = perlin_fbm(vec3<f32>(uv, 0.25), max(f / 2, 1), 2, n.seed + 909u);
    let density = 0.6 + 0.4 * perlin_fbm(vec3<f32>(uv, 0.75), max(f / 2, 1), 2, n.seed + 1010u);
    // Stretch the coverage so that it spans [0, 1] (fBm values cluster around 0.5).
    let c = saturate(0.5 + (coverage - 0.5) * 2.2);
    textureStore(weather_out, vec2<i32>(id.xy), vec4<f32>(c, cloud_type, density, 1.0));
}
