// Cloudscape noise: 3D simplex noise with its analytic gradient, fractal Brownian motion,
// Worley (cellular) noise and curl noise.
//
// Simplex noise: Ken Perlin's simplex lattice, after the public-domain / MIT GLSL of
// Ashima Arts and Stefan Gustavson ("webgl-noise", noise3Dgrad.glsl, 2011-2022), ported to WGSL.
// Worley noise: Worley, "A Cellular Texture Basis Function", SIGGRAPH 1996 (F1 distance).
// Curl noise: Bridson, Hourihan & Nordenstam, "Curl-Noise for Procedural Fluid Flow",
// SIGGRAPH 2007; used for turbulent cloud edges in Schneider, "The Real-time Volumetric
// Cloudscapes of Horizon Zero Dawn", SIGGRAPH 2015.
// Requires common.wgsl (hash33).

fn mod289_3(x: vec3<f32>) -> vec3<f32> {
    return x - floor(x * (1.0 / 289.0)) * 289.0;
}

fn mod289_4(x: vec4<f32>) -> vec4<f32> {
    return x - floor(x * (1.0 / 289.0)) * 289.0;
}

fn permute4(x: vec4<f32>) -> vec4<f32> {
    return mod289_4(((x * 34.0) + 10.0) * x);
}

fn taylor_inv_sqrt4(r: vec4<f32>) -> vec4<f32> {
    return 1.79284291400159 - 0.85373472095314 * r;
}

// 3D simplex noise. Returns vec4(gradient.xyz, value); value is in about [-1, 1].
fn simplex3_grad(v: vec3<f32>) -> vec4<f32> {
    let C = vec2<f32>(1.0 / 6.0, 1.0 / 3.0);
    let D = vec4<f32>(0.0, 0.5, 1.0, 2.0);

    // First corner
    var i = floor(v + dot(v, C.yyy));
    let x0 = v - i + dot(i, C.xxx);

    // Other corners
    let g = step(x0.yzx, x0.xyz);
    let l = 1.0 - g;
    let i1 = min(g.xyz, l.zxy);
    let i2 = max(g.xyz, l.zxy);
    let x1 = x0 - i1 + C.xxx;
    let x2 = x0 - i2 + C.yyy;
    let x3 = x0 - D.yyy;

    // Permutations
    i = mod289_3(i);
    let p = permute4(permute4(permute4(
        i.z + vec4<f32>(0.0, i1.z, i2.z, 1.0))
        + i.y + vec4<f32>(0.0, i1.y, i2.y, 1.0))
        + i.x + vec4<f32>(0.0, i1.x, i2.x, 1.0));

    // Gradients: 7x7 points over a square, mapped onto an octahedron.
    let n_ = 0.142857142857;
    let ns = n_ * D.wyz - D.xzx;
    let j = p - 49.0 * floor(p * ns.z * ns.z);
    let x_ = floor(j * ns.z);
    let y_ = floor(j - 7.0 * x_);
    let x = x_ * ns.x + ns.yyyy;
    let y = y_ * ns.x + ns.yyyy;
    let h = 1.0 - abs(x) - abs(y);
    let b0 = vec4<f32>(x.xy, y.xy);
    let b1 = vec4<f32>(x.zw, y.zw);
    let s0 = floor(b0) * 2.0 + 1.0;
    let s1 = floor(b1) * 2.0 + 1.0;
    let sh = -step(h, vec4<f32>(0.0));
    let a0 = b0.xzyw + s0.xzyw * sh.xxyy;
    let a1 = b1.xzyw + s1.xzyw * sh.zzww;
    var p0 = vec3<f32>(a0.xy, h.x);
    var p1 = vec3<f32>(a0.zw, h.y);
    var p2 = vec3<f32>(a1.xy, h.z);
    var p3 = vec3<f32>(a1.zw, h.w);

    // Normalise gradients
    let norm = taylor_inv_sqrt4(vec4<f32>(dot(p0, p0), dot(p1, p1), dot(p2, p2), dot(p3, p3)));
    p0 *= norm.x;
    p1 *= norm.y;
    p2 *= norm.z;
    p3 *= norm.w;

    // Mix final noise value and its gradient
    let m = max(0.5 - vec4<f32>(dot(x0, x0), dot(x1, x1), dot(x2, x2), dot(x3, x3)), vec4<f32>(0.0));
    let m2 = m * m;
    let m4 = m2 * m2;
    let pdotx = vec4<f32>(dot(p0, x0), dot(p1, x1), dot(p2, x2), dot(p3, x3));
    let temp = m2 * m * pdotx;
    var grad = -8.0 * (temp.x * x0 + temp.y * x1 + temp.z * x2 + temp.w * x3);
    grad += m4.x * p0 + m4.y * p1 + m4.z * p2 + m4.w * p3;
    return vec4<f32>(grad * 105.0, 105.0 * dot(m4, pdotx));
}

fn simplex3(v: vec3<f32>) -> f32 {
    return simplex3_grad(v).w;
}

// Fractal Brownian motion of simplex noise (the report's section 2.1.2): `octaves` layers,
// frequency multiplied by `lacunarity` and amplitude by `gain` at each octave, each octave
// shifted by `octave_offset`. The sum is divided by the root of the summed squared amplitudes
// (so its spread does not shrink as octaves are added), stretched by FBM_CONTRAST so that
// it spans most of [0, 1] (simplex values cluster around 0), and mapped to [0, 1].
const FBM_CONTRAST: f32 = 1.6;

fn fbm01(p: vec3<f32>, octaves: u32, gain: f32, lacunarity: f32, octave_offset: vec3<f32>) -> f32 {
    var sum = 0.0;
    var amplitude = 1.0;
    var frequency = 1.0;
    var norm = 0.0;
    for (var i = 0u; i < octaves; i++) {
        sum += simplex3(p * frequency + f32(i) * octave_offset) * amplitude;
        norm += amplitude * amplitude;
        amplitude *= gain;
        frequency *= lacunarity;
    }
    return saturate(0.5 + 0.5 * FBM_CONTRAST * sum / sqrt(max(norm, 1.0e-12)));
}

// Worley F1: distance from `p` to the nearest feature point, one random point per unit cell.
// About [0, 1]; 0 at a feature point. Searches the 2 x 2 x 2 cells nearest to `p` (the
// cell and its neighbours on the side of `p`) instead of all 27: the nearest feature lies
// there but in rare configurations, where the distance is then slightly overestimated
// (a standard speed-up, e.g. in Gustavson's "cellular2x2x2").
fn worley3(p: vec3<f32>, seed: u32) -> f32 {
    let cell = vec3<i32>(floor(p));
    let f = fract(p);
    let side = select(vec3<i32>(-1), vec3<i32>(0), f >= vec3<f32>(0.5));
    var d2 = 8.0;
    for (var z = 0; z <= 1; z++) {
        for (var y = 0; y <= 1; y++) {
            for (var x = 0; x <= 1; x++) {
                let o = side + vec3<i32>(x, y, z);
                let feature = vec3<f32>(o) + hash33(cell + o, seed);
                let d = feature - f;
                d2 = min(d2, dot(d, d));
            }
        }
    }
    return min(sqrt(d2), 1.0);
}

// Inverted Worley fBm, three octaves (weights 0.625 / 0.25 / 0.125 as in Schneider 2015):
// billowy cells, 1 at the cell centres, in [0, 1].
fn worley_fbm01(p: vec3<f32>, seed: u32) -> f32 {
    let w = 0.625 * (1.0 - worley3(p, seed))
        + 0.25 * (1.0 - worley3(p * 2.0, seed + 1u))
        + 0.125 * (1.0 - worley3(p * 4.0, seed + 2u));
    return saturate(w);
}

// Curl of the vector potential (N(p), N(p + a), N(p + b)), with N the simplex noise:
// a divergence-free displacement field. Three gradient evaluations.
fn curl3(p: vec3<f32>) -> vec3<f32> {
    let g1 = simplex3_grad(p).xyz;
    let g2 = simplex3_grad(p + vec3<f32>(31.416, -47.853, 12.793)).xyz;
    let g3 = simplex3_grad(p + vec3<f32>(-233.145, 113.7, 71.51)).xyz;
    return vec3<f32>(g3.y - g2.z, g1.z - g3.x, g2.x - g1.y);
}
