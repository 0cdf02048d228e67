// Cloudscape CloudPass volume preprocessing, run once per change of the density or lights.
//
// cs_light_volume: the light volume. For each texel (half the density resolution, at least
//   `light_volume_texels` a side: crates/cloudscape/src/cloud/mod.rs), the optical depth
//   toward each of up to four directional lights (one slot of the texture's depth each, see
//   cloud/volumes.rs) over the whole part of the
//   light ray inside the domain, with `light_steps` samples (at least LIGHT_VOLUME_MIN_STEPS)
//   spaced by `light_step_end` (common.wgsl): the integral of the per-sample light march of
//   cloud.wgsl, precomputed so that the view march does one lookup instead of a march per
//   sample (a transmittance/shadow volume as in Hillaire 2016, section 5.4, "volumetric
//   shadows"). Being computed once per change, its rays are not cut at
//   `light_march_distance`: a low sun's light crosses kilometres of a cloud field (cut at
//   800 m, the hold-out's field under a 10-degree sun came out 9% too bright at High).
//   Each texel holds the square root of its optical depth, squared after the lookup
//   (light_volume_at): across a sunlit rim the trilinear weights mix texels whose rays miss
//   the cloud with texels whose rays cross its core, and the plain optical depths' average
//   darkened the rim (the hold-out's backlit tower 3.0% too dark, 3.8% error at High; 1.0%
//   and 2.9% with the root, 0.4% and 2.4% with the light marched at every sample; High's
//   mean 2.6% -> 2.3%, Medium's 2.8% -> 2.5%, Low's 3.5% -> 3.2%). The cube root measured
//   the same (2.25% at High) and made Low's field under a low sun brighter still.
// cs_max_grid: the empty-space grid. For each cell of `grid_cell`^3 voxels, the maximum
//   density over the voxels a trilinear lookup inside the cell can touch (the cell and a
//   one-voxel margin), so a zero cell is exactly empty (the report's idea 4.2).
// Requires common.wgsl and box_light.wgsl.

// Twin of `VolumeUniforms` in crates/cloudscape/src/cloud.rs.
struct VolumeUniforms {
    domain_min: vec4<f32>,
    domain_max: vec4<f32>,
    // xyz: unit direction toward directional light k (the first light_count are in use).
    light_dirs: array<vec4<f32>, 4>,
    light_steps: u32,
    grid_cell: u32,
    // Directional lights in light_dirs (0 to 4).
    light_count: u32,
    // Depth of one light's slot of the light volume (the lights are stacked along z).
    slot_depth: u32,
    // Texels to compute (xyz): the part of each slot in use; w: u32 words per row of light_out.
    size: vec4<u32>,
}

@group(0) @binding(0) var<uniform> v: VolumeUniforms;
// The same block, read by the loop bounds (see `u_cf` in cloud.wgsl).
@group(0) @binding(5) var<uniform> v_cf: VolumeUniforms;
@group(0) @binding(1) var density_tex: texture_3d<f32>;
@group(0) @binding(2) var density_sampler: sampler;
// The light volume's r16float texels, two to a u32 (even x in the low half), slot k (light k)
// at z + k slot_depth, in rows of size.w u32 and images of size.y rows (the part in use);
// copied into the r16float texture after the pass
// (WebGPU cannot store to r16float, which lavapipe samples twice as fast as rgba16float).
@group(0) @binding(3) var<storage, read_write> light_out: array<u32>;
@group(0) @binding(4) var grid_out: texture_storage_3d<r32float, write>;

fn density_at(p: vec3<f32>) -> f32 {
    let uvw = (p - v.domain_min.xyz) / (v.domain_max.xyz - v.domain_min.xyz);
    return textureSampleLevel(density_tex, density_sampler, uvw, 0.0).r;
}

// One invocation per pair of columns (x, z) of texels, looping up through them (as
// density.wgsl does): lavapipe pays a fixed cost per invocation that one texel's few samples
// do not cover, and the loop over the lights ends at the number in use (a loop whose trip
// count is uniform issues no work for the lights past it; a skipped `if` body would still be
// issued).
@compute @workgroup_size(8, 8, 1)
fn cs_light_volume(@builtin(global_invocation_id) gid: vec3<u32>) {
    let dims = v.size.xyz;
    let x0 = 2u * gid.x;
    if x0 >= dims.x || gid.y >= dims.z {
        return;
    }
    let x1 = min(x0 + 1u, dims.x - 1u);
    let size = v.domain_max.xyz - v.domain_min.xyz;
    let rows = v_cf.size.y;
    let lights = v_cf.light_count;
    for (var y = 0u; y < rows; y++) {
        for (var k = 0u; k < lights; k++) {
            let od0 = texel_optical_depth(vec3<u32>(x0, y, gid.y), k, size);
            let od1 = texel_optical_depth(vec3<u32>(x1, y, gid.y), k, size);
            let z = k * v.slot_depth + gid.y;
            light_out[(z * rows + y) * v.size.w + gid.x] = f16_bits(sqrt(od0)) | (f16_bits(sqrt(od1)) << 16u);
        }
    }
}

// The optical depth from the centre of texel `id` toward directional light k.
fn texel_optical_depth(id: vec3<u32>, k: u32, size: vec3<f32>) -> f32 {
    let p = v.domain_min.xyz + (vec3<f32>(id) + 0.5) / vec3<f32>(v.size.xyz) * size;
    // The view march marches the first LIGHT_NEAR_TEXELS texels toward the light itself and
    // looks this volume up there (`optical_depth` in cloud_light.wgsl), so the volume holds the
    // optical depth from the texel to the domain's boundary.
    return box_optical_depth(p, v.light_dirs[k].xyz, v.domain_min.xyz, v.domain_max.xyz, v_cf.light_steps);
}

@compute @workgroup_size(4, 4, 4)
fn cs_max_grid(@builtin(global_invocation_id) id: vec3<u32>) {
    let dims = textureDimensions(grid_out);
    if any(id >= dims) {
        return;
    }
    let size = vec3<i32>(textureDimensions(density_tex));
    let c = i32(v.grid_cell);
    let lo = max(vec3<i32>(id) * c - 1, vec3<i32>(0));
    let hi = min(vec3<i32>(id) * c + c, size - 1);
    var m = 0.0;
    for (var z = lo.z; z <= hi.z; z++) {
        for (var y = lo.y; y <= hi.y; y++) {
            for (var x = lo.x; x <= hi.x; x++) {
                m = max(m, textureLoad(density_tex, vec3<i32>(x, y, z), 0).r);
            }
        }
    }
    textureStore(grid_out, vec3<i32>(id), vec4<f32>(m, 0.0, 0.0, 0.0));
}
