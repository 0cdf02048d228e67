// Cloudscape common math, shared by every pass.
//
// Ray / axis-aligned box intersection (the slab method, Kay & Kajiya 1986), integer hashing
// (PCG3D, Jarzynski & Olano, "Hash Functions for GPU Rendering", JCGT 2020), the
// Henyey-Greenstein phase function (Henyey & Greenstein 1941), small remapping helpers and
// the half-float packing of the buffers that fill r16float textures.
// WGSL has no #include: the Rust side prepends this file to each pass's source.

const PI: f32 = 3.14159265358979;
const INF: f32 = 1.0e30;

// Maps `v` from [lo, hi] to [new_lo, new_hi] (not clamped).
fn remap(v: f32, lo: f32, hi: f32, new_lo: f32, new_hi: f32) -> f32 {
    return new_lo + (v - lo) / (hi - lo) * (new_hi - new_lo);
}

// Entry and exit distances of the ray `ro + t * rd` through the box [bmin, bmax].
// The ray misses when x > y. Distances may be negative (box behind the origin).
fn ray_box(ro: vec3<f32>, rd: vec3<f32>, bmin: vec3<f32>, bmax: vec3<f32>) -> vec2<f32> {
    // Avoid a division by zero on axis-aligned rays: a tiny component gives a huge
    // but finite slab distance with the right sign.
    let safe = select(rd, vec3<f32>(1.0e-8), abs(rd) < vec3<f32>(1.0e-8));
    let inv = 1.0 / safe;
    let t0 = (bmin - ro) * inv;
    let t1 = (bmax - ro) * inv;
    let tmin = min(t0, t1);
    let tmax = max(t0, t1);
    let enter = max(max(tmin.x, tmin.y), tmin.z);
    let exit = min(min(tmax.x, tmax.y), tmax.z);
    return vec2<f32>(enter, exit);
}

// PCG3D integer hash: three well-mixed 32-bit outputs from three inputs.
fn pcg3d(v_in: vec3<u32>) -> vec3<u32> {
    var v = v_in * 1664525u + 1013904223u;
    v.x += v.y * v.z;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    v = v ^ (v >> vec3<u32>(16u));
    v.x += v.y * v.z;
    v.y += v.z * v.x;
    v.z += v.x * v.y;
    return v;
}

// Three uniform floats in [0, 1) from an integer lattice point and a seed.
fn hash33(cell: vec3<i32>, seed: u32) -> vec3<f32> {
    let h = pcg3d(bitcast<vec3<u32>>(cell) + vec3<u32>(seed, seed * 7919u, seed * 104729u));
    return vec3<f32>(h >> vec3<u32>(8u)) * (1.0 / 16777216.0);
}

// Henyey-Greenstein phase function, normalized over the sphere (integrates to 1).
// `cos_theta` is the cosine between the direction of propagation and the direction toward
// the light's origin reversed, i.e. dot(view ray, direction toward the light): g > 0 favours
// forward scattering, which brightens the view toward the light.
fn henyey_greenstein(cos_theta: f32, g: f32) -> f32 {
    let g2 = g * g;
    let denom = max(1.0 + g2 - 2.0 * g * cos_theta, 1.0e-6);
    return (1.0 - g2) / (4.0 * PI * denom * sqrt(denom));
}

// Fullscreen triangle: three vertices cover the viewport; no vertex buffer needed.
fn fullscreen_position(vertex_index: u32) -> vec4<f32> {
    let uv = vec2<f32>(f32((vertex_index << 1u) & 2u), f32(vertex_index & 2u));
    return vec4<f32>(uv * 2.0 - 1.0, 0.0, 1.0);
}

// The display mapping (tonemap.wgsl, and the cloud composite's display output): Narkowicz's
// fit of the ACES filmic curve ("ACES Filmic Tone Mapping Curve", 2015), clamped to [0, 1],
// then the sRGB transfer function (IEC 61966-2-1). `cloudscape::tonemap::tonemap_pixel` is
// the same on the CPU.
fn aces_narkowicz(x: vec3<f32>) -> vec3<f32> {
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), vec3<f32>(0.0), vec3<f32>(1.0));
}

fn srgb_encode(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

// The display color of linear radiance `hdr`: ACES(exposure * hdr), sRGB-encoded here when
// the target does not encode it itself (`encode_srgb`).
fn display_color(hdr: vec3<f32>, exposure: f32, encode_srgb: bool) -> vec4<f32> {
    var c = aces_narkowicz(max(hdr, vec3<f32>(0.0)) * exposure);
    if encode_srgb {
        c = srgb_encode(c);
    }
    return vec4<f32>(c, 1.0);
}

// Light-march sample spacing (the box's per-sample light march and its light volume): the end
// of interval j of n along a light ray, as a fraction of the ray's length. The intervals grow
// linearly, x (1 + LIGHT_SPACING_GROWTH x) / (1 + LIGHT_SPACING_GROWTH): the first is about
// 1 / (1 + growth) of a uniform step, the last (1 + 2 growth) / (1 + growth) of it. Fine steps
// where the light enters the cloud near the sample (the sunlit skin under a low sun, where
// the optical depth changes fastest), long ones deep toward the light, where the
// transmittance is small anyway; each sample weighs its interval (midpoint rule).
const LIGHT_SPACING_GROWTH: f32 = 2.0;
fn light_step_end(j: u32, n: u32) -> f32 {
    let x = f32(j + 1u) / f32(n);
    return x * (1.0 + LIGHT_SPACING_GROWTH * x) / (1.0 + LIGHT_SPACING_GROWTH);
}

// The light volume's near field: the view march marches this many light-volume texels toward
// a light itself and looks the volume up beyond them (cloud_light.wgsl), where the volume holds
// the optical depth on to the domain's boundary (cloud_volume.wgsl).
const LIGHT_NEAR_TEXELS: f32 = 2.0;

// IEEE half-precision bits of a float, rounded to nearest even; values below the normal range
// flush to zero. (pack2x16float would need a float16 capability that not every device has.)
fn f16_bits(x: f32) -> u32 {
    let b = bitcast<u32>(x);
    let sign = (b >> 16u) & 0x8000u;
    let e = i32((b >> 23u) & 0xffu) - 127 + 15;
    let m = b & 0x7fffffu;
    if e <= 0 {
        return sign;
    }
    if e >= 31 {
        return sign | 0x7c00u;
    }
    var h = sign | (u32(e) << 10u) | (m >> 13u);
    let rest = m & 0x1fffu;
    if rest > 0x1000u || (rest == 0x1000u && (h & 1u) == 1u) {
        h += 1u;
    }
    return h;
}
