// Cloudscape DensityPass: writes cloud density into a W x H x D 3D texture, each voxel computed
// independently (the report's section 2.1).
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
//
// Work that is never issued: a rasterizer like lavapipe runs both sides of every branch, so a
// voxel that an early test leaves empty would still pay for all of its noise. The volume is
// made in stages instead, each dispatched (indirectly) over a list of the voxels that need it,
// which the stage before appended (stream compaction):
//   cs_select  one invocation per (x, z) column of the chunk: s from the coverage and the
//              height profile; the voxels with s > 1e-4 (of a 128^3 default volume: 53%), one
//              run of rows per column (s rises to the layer's peak and falls after it), found
//              by two binary searches, go to list A
//   cs_base    over A: the simplex fBm base; voxels whose Worley blend could still pass the
//              coverage threshold go to list B (14%), the others are finished or empty
//   cs_worley  over B: the inverted Worley fBm blend and the threshold
//   cs_detail  over C, the voxels with density left after the threshold (6%), appended by
//              cs_base or cs_worley: curl-displaced detail fBm, subtracted
//   cs_args    after each appending stage, one invocation turns the lists' counts into the
//              next stage's indirect dispatch sizes.
// Every voxel gets the same arithmetic as a single pass evaluating everything would give it
// (the binary searches assume s's rounding keeps it monotone on each side of the peak; a voxel
// misjudged there would have s within rounding of 1e-4, where the threshold leaves it empty).
// The stages run per chunk of z slices (`chunk`, at most `capacity` voxels), so that the lists
// stay small whatever the volume's size.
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
    _pad0: u32,
    _pad1: u32,
}

// Twin of `ChunkUniforms` in crates/cloudscape/src/density.rs: the z slices [z_begin, z_end)
// this chunk's stages write (bound at a dynamic offset, one block per chunk).
struct ChunkUniforms {
    z_begin: u32,
    z_end: u32,
    // Entries each list holds (the chunk's voxel count at most).
    capacity: u32,
    _pad: u32,
}

// List entries: a voxel packed as x | y << bits_x | (z - z_begin) << (bits_x + bits_y) (no
// integer division to unpack it; `chunking` in density.rs keeps the chunk's slices within the
// bits left), in list A alone; with the stage's value so far in lists B and C (the fBm base in
// B, the thresholded density in C), as vec2(voxel, bitcast value). A stage finds s again from
// its column's coverage (`columns`).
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
// Texels are or-ed in (each half of a word written once into the cleared buffer), as the
// stages finish voxels in any order.
@group(0) @binding(4) var<storage, read_write> density_buffer: array<atomic<u32>>;
@group(0) @binding(6) var<uniform> chunk: ChunkUniforms;
@group(0) @binding(7) var<storage, read_write> list_a: array<u32>;
@group(0) @binding(8) var<storage, read_write> list_b: array<vec2<u32>>;
@group(0) @binding(9) var<storage, read_write> list_c: array<vec2<u32>>;
// The coverage and cloud type of each column of the chunk, at (z - z_begin) * size.x + x.
@group(0) @binding(12) var<storage, read_write> columns: array<vec2<f32>>;
// The entries appended to lists A, B and C (cleared before each chunk).
@group(0) @binding(10) var<storage, read_write> control: array<atomic<u32>, 4>;
// The indirect dispatch sizes of cs_base, cs_worley and cs_detail, from the counts (bound to
// cs_args alone: a dispatch cannot read its own indirect buffer as storage).
@group(0) @binding(11) var<storage, read_write> dispatch_args: array<u32, 12>;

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

// Bits of a packed voxel's x and y fields (the same as `voxel_bits` in density.rs).
fn voxel_bits(n: u32) -> u32 {
    return firstLeadingBit(max(n - 1u, 1u)) + 1u;
}

fn pack_voxel(id: vec3<u32>) -> u32 {
    let bx = voxel_bits(u.size.x);
    return id.x | (id.y << bx) | ((id.z - chunk.z_begin) << (bx + voxel_bits(u.size.y)));
}

fn unpack_voxel(v: u32) -> vec3<u32> {
    let bx = voxel_bits(u.size.x);
    let by = voxel_bits(u.size.y);
    // (A shift by 32 would be one by 0: x and y fill the 32 bits where z has none.)
    let dz = select(v >> (bx + by), 0u, bx + by >= 32u);
    return vec3<u32>(v & ((1u << bx) - 1u), (v >> bx) & ((1u << by) - 1u), dz + chunk.z_begin);
}

// The column of voxel `id`: its coverage and cloud type.
fn column_of(id: vec3<u32>) -> vec2<f32> {
    return columns[(id.z - chunk.z_begin) * u.size.x + id.x];
}

// A voxel of list A or B: its coordinates, its s and its noise-space position.
struct ListedVoxel {
    id: vec3<u32>,
    s: f32,
    q: vec3<f32>,
}

fn listed_voxel(v: u32) -> ListedVoxel {
    let id = unpack_voxel(v);
    return ListedVoxel(id, voxel_s(id, column_of(id)), noise_position(id));
}

// Coverage threshold: the base noise shows through where it exceeds 1 - s.
fn coverage_threshold(base: f32, s: f32) -> f32 {
    return saturate(remap(base, 1.0 - s, 1.0, 0.0, 1.0));
}

// s of voxel `id` in a column of coverage and cloud type `column`: the coverage times the
// height profile (the threshold below which the base noise leaves the voxel empty is 1 - s).
fn voxel_s(id: vec3<u32>, column: vec2<f32>) -> f32 {
    let v = (f32(id.y) + 0.5) / f32(u.size.y);
    return column.x * pow(height_factor(v, column.y), u.alpha);
}

// Writes the finished density `d` (before density_max) of voxel `id` into the cleared buffer.
fn store(id: vec3<u32>, d: f32) {
    let word = (id.z * u.size.y + id.y) * u.size.w + id.x / 2u;
    atomicOr(&density_buffer[word], f16_bits(d * u.density_max) << (16u * (id.x & 1u)));
}

// The detail stage is issued at all: a detail strength and at least one octave.
fn detail_on() -> bool {
    return u_cf.detail_strength > 0.0 && u_cf.detail_octaves > 0u;
}

// Voxel `v` (packed; `id` unpacked) past the coverage threshold with density `d`: empty,
// finished, or on to the detail.
fn threshold_done(v: u32, id: vec3<u32>, d: f32) {
    if d > 0.0 {
        if detail_on() {
            let i = atomicAdd(&control[2], 1u);
            list_c[min(i, chunk.capacity - 1u)] = vec2<u32>(v, bitcast<u32>(d));
        } else {
            store(id, d);
        }
    }
}

const LIST_WORKGROUP: u32 = 64u;
// Entries per invocation of a stage: lavapipe pays a fixed cost per workgroup, which a
// workgroup per 64 entries would make the larger part of a stage.
const ENTRIES_PER_INVOCATION: u32 = 16u;
// Workgroups along x of an indirect dispatch, the rest along y (under the 65535 limit).
const MAX_GROUPS_X: u32 = 16384u;

// The entries of this invocation of an indirect dispatch (see cs_args): `first`, then every
// `stride`-th, up to the list's count.
struct Entries {
    first: u32,
    stride: u32,
    count: u32,
}

fn entries(wid: vec3<u32>, groups: vec3<u32>, lid: u32, list: u32) -> Entries {
    let stride = groups.x * groups.y * LIST_WORKGROUP;
    return Entries((wid.y * groups.x + wid.x) * LIST_WORKGROUP + lid, stride,
        min(atomicLoad(&control[list]), chunk.capacity));
}

// The rows of a column whose s passes `S_MIN`: s rises up to the layer's peak and falls after
// it (the height factor is a tent, the coverage a constant factor), so they are one run, found
// by a binary search on each side of the peak: (first row, number of rows).
const S_MIN: f32 = 1.0e-4;

fn active_rows(x: u32, z: u32, column: vec2<f32>) -> vec2<u32> {
    let rows = i32(u.size.y);
    // The last row whose centre lies below the peak: s rises over 0..=p0, falls over p0+1...
    let peak = cloud_layer(column.y).y;
    let p0 = clamp(i32(floor(peak * f32(rows) - 0.5)), -1, rows - 1);
    // First passing row of the rising side (p0 + 1 when none passes).
    var lo = 0;
    var hi = p0 + 1;
    for (var k = 0u; k <= voxel_bits(u_cf.size.y); k++) {
        if lo < hi {
            let mid = (lo + hi) / 2;
            if voxel_s(vec3<u32>(x, u32(mid), z), column) > S_MIN {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
    }
    let first = lo;
    // One past the last passing row of the falling side (p0 + 1 when none passes).
    lo = p0 + 1;
    hi = rows;
    for (var k = 0u; k <= voxel_bits(u_cf.size.y); k++) {
        if lo < hi {
            let mid = (lo + hi) / 2;
            if voxel_s(vec3<u32>(x, u32(mid), z), column) > S_MIN {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
    }
    let end = lo;
    // Rising rows first..=p0 pass, falling rows p0+1..end pass: one run, or none.
    let begin = select(p0 + 1, first, first <= p0);
    let stop = select(p0 + 1, end, end > p0 + 1);
    return vec2<u32>(u32(begin), u32(max(stop - begin, 0)));
}

// One invocation per column (x, z) of the chunk: its coverage, then the run of its voxels with
// s > S_MIN appended to list A, in one block (one atomic per column).
@compute @workgroup_size(8, 1, 1)
fn cs_select(@builtin(global_invocation_id) gid: vec3<u32>) {
    let x = gid.x % u.size.x;
    let z = gid.x / u.size.x + chunk.z_begin;
    if z >= chunk.z_end {
        return;
    }
    let column = column_coverage(x, z);
    columns[(z - chunk.z_begin) * u.size.x + x] = column;
    let run = active_rows(x, z, column);
    let at = atomicAdd(&control[0], run.y);
    for (var k = 0u; k < run.y; k++) {
        list_a[min(at + k, chunk.capacity - 1u)] = pack_voxel(vec3<u32>(x, run.x + k, z));
    }
}

// One invocation: the appended counts as the next stages' dispatch sizes.
@compute @workgroup_size(1, 1, 1)
fn cs_args() {
    for (var list = 0u; list < 3u; list++) {
        let per_group = LIST_WORKGROUP * ENTRIES_PER_INVOCATION;
        let groups = (min(atomicLoad(&control[list]), chunk.capacity) + per_group - 1u) / per_group;
        dispatch_args[3u * list] = min(groups, MAX_GROUPS_X);
        dispatch_args[3u * list + 1u] = (groups + MAX_GROUPS_X - 1u) / MAX_GROUPS_X;
        dispatch_args[3u * list + 2u] = 1u;
    }
}

// Over list A: the simplex fBm base shape. Where a Worley blend is asked for and could still
// lift the base over the threshold 1 - s (Worley noise is at most 1), the voxel goes to
// list B; where it could not, the voxel stays empty (the blend at 0 is under the threshold).
@compute @workgroup_size(64, 1, 1)
fn cs_base(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lid: u32) {
    let n = entries(wid, groups, lid, 0u);
    for (var i = n.first; i < n.count; i += n.stride) {
        let v = list_a[i];
        let e = listed_voxel(v);
        var base = 0.0;
        if u_cf.worley_mix < 1.0 {
            base = fbm01(e.q * u.frequency, u_cf.octaves, u.gain, u.lacunarity, u.octave_offset.xyz);
        }
        if u_cf.worley_mix > 0.0 {
            if mix(base, 1.0, u.worley_mix) > 1.0 - e.s {
                let j = atomicAdd(&control[1], 1u);
                list_b[min(j, chunk.capacity - 1u)] = vec2<u32>(v, bitcast<u32>(base));
            }
        } else {
            threshold_done(v, e.id, coverage_threshold(base, e.s));
        }
    }
}

// Over list B: the inverted Worley fBm blended into the base, then the threshold.
@compute @workgroup_size(64, 1, 1)
fn cs_worley(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lid: u32) {
    let n = entries(wid, groups, lid, 1u);
    for (var i = n.first; i < n.count; i += n.stride) {
        let entry = list_b[i];
        let e = listed_voxel(entry.x);
        let base = mix(bitcast<f32>(entry.y), worley_fbm01(e.q * u.worley_frequency, u.seed), u.worley_mix);
        threshold_done(entry.x, e.id, coverage_threshold(base, e.s));
    }
}

// Over list C: the detail fBm at detail_frequency, its lookup displaced by curl noise,
// subtracted.
@compute @workgroup_size(64, 1, 1)
fn cs_detail(@builtin(workgroup_id) wid: vec3<u32>, @builtin(num_workgroups) groups: vec3<u32>,
    @builtin(local_invocation_index) lid: u32) {
    let n = entries(wid, groups, lid, 2u);
    for (var i = n.first; i < n.count; i += n.stride) {
        let e = list_c[i];
        let id = unpack_voxel(e.x);
        let q = noise_position(id);
        var dq = q * u.detail_frequency;
        if u_cf.curl_strength > 0.0 {
            dq += curl3(q * u.curl_frequency) * u.curl_strength;
        }
        let detail = fbm01(dq, u_cf.detail_octaves, u.gain, u.lacunarity, u.octave_offset.xyz);
        store(id, max(bitcast<f32>(e.y) - u.detail_strength * detail, 0.0));
    }
}
