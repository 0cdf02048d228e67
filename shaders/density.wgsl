// Cloudscape DensityPass: writes cloud density into a W x H x D 3D texture, each voxel computed
// independently (the report's section 2.1); one invocation walks a column (x, z) so that the 2D
// coverage is computed once per column.
//
// density = density_max * max(remap(base, 1 - s, 1, 0, 1) - detail_strength * detail, 0)
//   s      = coverage(x, z) * profile(h)^alpha
//   base   = mix(simplex fBm, inverted Worley fBm, worley_mix)          (3D, low frequency)
//   detail = simplex fBm at detail_frequency, its lookup displaced by curl noise (3D, high frequency)
//   profile: the report's 1 - |h| height factor, with h in [-1, 1] measured over the vertical
//            layer of the cloud type (stratus .. cumulonimbus, blended by `cloud_type`).
// The coverage-threshold remap and the cloud-type height gradients follow Schneider,
// "The Real-time Volumetric Cloudscapes of Horizon Zero Dawn" (SIGGRAPH 2015).
// Noise coordinates: the domain's larger horizontal side spans 1 unit, so frequencies count
// features across the domain whatever its size in meters.
// Requires common.wgsl and noise.wgsl.

// Twin of `DensityUniforms` in crates/cloudscape/src/density.rs.
struct DensityUniforms {
    domain_min: vec4<f32>,
    domain_size: vec4<f32>,
    octave_offset: vec4<f32>,
    seed_offset: vec4<f32>,
    wind_offset: vec4<f32>,
    size: vec4<u32>,
    octaves: u32,
    detail_octaves: u32,
    use_weather_map: u32,
    seed: u32,
    frequency: f32,
    gain: f32,
    lacunarity: f32,
    coverage: f32,
    coverage_frequency: f32,
    alpha: f32,
    detail_frequency: f32,
    detail_strength: f32,
    density_max: f32,
    worley_mix: f32,
    worley_frequency: f32,
    curl_strength: f32,
    curl_frequency: f32,
    cloud_type: f32,
    // The slab of z slices this dispatch writes: [z_begin, z_end).
    z_begin: u32,
    z_end: u32,
}

@group(0) @binding(0) var<uniform> u: DensityUniforms;
// The same block, read wherever a condition or a loop bound depends on parameters alone (see
// `u_cf` in cloud.wgsl).
@group(0) @binding(5) var<uniform> u_cf: DensityUniforms;
@group(0) @binding(2) var weather_map: texture_2d<f32>;
@group(0) @binding(3) var weather_sampler: sampler;
// The volume's r16float texels, two to a u32 (x even in the low half), in rows of `size.w` u32
// (the rows padded for copy_buffer_to_texture), copied into the texture after the dispatch:
// r16float is not a storage format in WebGPU, and samples twice as fast as rgba16float on
// lavapipe at 128^3 (211 against 92 M/s).
@group(0) @binding(4) var<storage, read_write> density_buffer: array<u32>;

// Vertical layer of a cloud type, as fractions of the domain height:
// (bottom, height of maximum density, top).
fn cloud_layer(cloud_type: f32) -> vec3<f32> {
    let stratus = vec3<f32>(0.0, 0.08, 0.22);
    let stratocumulus = vec3<f32>(0.0, 0.18, 0.45);
    let cumulus = vec3<f32>(0.0, 0.3, 0.8);
    let cumulonimbus = vec3<f32>(0.0, 0.4, 1.0);
    let t = clamp(cloud_type, 0.0, 3.0);
    if t < 1.0 {
        return mix(stratus, stratocumulus, t);
    } else if t < 2.0 {
        return mix(stratocumulus, cumulus, t - 1.0);
    }
    return mix(cumulus, cumulonimbus, t - 2.0);
}

// The report's height factor 1 - |h|, h in [-1, 1] over the cloud type's layer (0 at its peak).
fn height_factor(v: f32, cloud_type: f32) -> f32 {
    let layer = cloud_layer(cloud_type);
    var h: f32;
    if v < layer.y {
        h = (v - layer.y) / max(layer.y - layer.x, 1.0e-4);
    } else {
        h = (v - layer.y) / max(layer.z - layer.y, 1.0e-4);
    }
    return max(1.0 - abs(h), 0.0);
}

// Noise-space position of the centre of voxel `id`.
fn noise_position(id: vec3<u32>) -> vec3<f32> {
    let uvw = (vec3<f32>(id) + 0.5) / vec3<f32>(u.size.xyz);
    let scale = max(u.domain_size.x, u.domain_size.z);
    return uvw * u.domain_size.xyz / scale + u.wind_offset.xyz + u.seed_offset.xyz;
}

// Coverage and cloud type of the column (x, z): computed once per column, not per voxel.
fn column_coverage(x: u32, z: u32) -> vec2<f32> {
    if u_cf.use_weather_map != 0u {
        let uv = (vec2<f32>(f32(x), f32(z)) + 0.5) / vec2<f32>(u.size.xz);
        let w = textureSampleLevel(weather_map, weather_sampler, uv, 0.0);
        return vec2<f32>(saturate(w.r), saturate(w.g) * 3.0);
    }
    // 2D coverage map: simplex fBm sampled on a horizontal plane.
    let q = noise_position(vec3<u32>(x, 0u, z));
    let c = fbm01(vec3<f32>(q.x, 0.0, q.z) * u.coverage_frequency, min(u_cf.octaves, 4u),
        u.gain, u.lacunarity, u.octave_offset.xyz);
    // `coverage` is the fraction of the sky the map lets clouds into.
    return vec2<f32>(saturate(remap(c, 1.0 - u.coverage, 1.0, 0.0, 1.0)), u.cloud_type);
}

fn voxel_density(id: vec3<u32>, column: vec2<f32>) -> f32 {
    let uvw = (vec3<f32>(id) + 0.5) / vec3<f32>(u.size.xyz);
    let q = noise_position(id);
    let coverage = column.x;
    let cloud_type = column.y;
    let s = coverage * pow(height_factor(uvw.y, cloud_type), u.alpha);
    var density = 0.0;
    if s > 1.0e-4 {
        var base = 0.0;
        let worley_mix = u_cf.worley_mix;
        if worley_mix < 1.0 {
            base = fbm01(q * u.frequency, u_cf.octaves, u.gain, u.lacunarity, u.octave_offset.xyz);
        }
        // Worley noise is at most 1: when even that cannot lift the base over the coverage
        // threshold, the voxel is empty and the 81 Worley cells are not evaluated (exact).
        if worley_mix > 0.0 && mix(base, 1.0, u.worley_mix) > 1.0 - s {
            base = mix(base, worley_fbm01(q * u.worley_frequency, u.seed), u.worley_mix);
        } else if worley_mix > 0.0 {
            base = 0.0;
        }
        // Coverage threshold: the base noise shows through where it exceeds 1 - s.
        var d = saturate(remap(base, 1.0 - s, 1.0, 0.0, 1.0));
        if d > 0.0 && u_cf.detail_strength > 0.0 {
            var dq = q * u.detail_frequency;
            if u_cf.curl_strength > 0.0 {
                dq += curl3(q * u.curl_frequency) * u.curl_strength;
            }
            let detail = fbm01(dq, u_cf.detail_octaves, u.gain, u.lacunarity, u.octave_offset.xyz);
            d = max(d - u.detail_strength * detail, 0.0);
        }
        density = d * u.density_max;
    }
    return density;
}

// One invocation per pair of columns (2x, z) and (2x + 1, z) of the slab [z_begin, z_end),
// looping up through them: the coverage is computed once per column, and each iteration
// writes the two columns' voxels as one u32. The slab of the buffer is cleared before this
// pass, so a pair without coverage returns at once (when all the lanes of a SIMD group do,
// its loop is not issued).
@compute @workgroup_size(8, 8, 1)
fn cs_main(@builtin(global_invocation_id) gid: vec3<u32>) {
    let pair = vec2<u32>(gid.x, gid.y + u.z_begin);
    let x0 = 2u * pair.x;
    if x0 >= u.size.x || pair.y >= u.z_end {
        return;
    }
    let x1 = min(x0 + 1u, u.size.x - 1u);
    let has_second = x0 + 1u < u.size.x;
    let c0 = column_coverage(x0, pair.y);
    let c1 = column_coverage(x1, pair.y);
    if c0.x <= 0.0 && (c1.x <= 0.0 || !has_second) {
        return;
    }
    let rows = u_cf.size.y;
    for (var y = 0u; y < rows; y++) {
        let d0 = select(0.0, voxel_density(vec3<u32>(x0, y, pair.y), c0), c0.x > 0.0);
        let d1 = select(0.0, voxel_density(vec3<u32>(x1, y, pair.y), c1), c1.x > 0.0 && has_second);
        density_buffer[(pair.y * u.size.y + y) * u.size.w + pair.x] = f16_bits(d0) | (f16_bits(d1) << 16u);
    }
}
