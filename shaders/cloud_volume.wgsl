// Cloudscape CloudPass volume preprocessing, run once per change of the density or lights.
//
// cs_light_volume: the light volume. For each texel (half the density resolution, at least 64), the
//   optical depth toward each of up to four directional lights (one per channel) over the
//   part of the light ray inside the domain, at most `light_march_distance` long, with
//   `light_steps` samples spaced by `light_step_end` (common.wgsl): the same integral as the
//   per-sample light march of cloud.wgsl,
//   precomputed so that the view march does one lookup instead of a march per sample
//   (a transmittance/shadow volume as in Hillaire 2016, section 5.4, "volumetric shadows").
// cs_max_grid: the empty-space grid. For each cell of `grid_cell`^3 voxels, the maximum
//   density over the voxels a trilinear lookup inside the cell can touch (the cell and a
//   one-voxel margin), so a zero cell is exactly empty (the report's idea 4.2).
// Requires common.wgsl.

// Twin of `VolumeUniforms` in crates/cloudscape/src/cloud.rs.
struct VolumeUniforms {
    domain_min: vec4<f32>,
    domain_max: vec4<f32>,
    // xyz: unit direction toward directional light k; w: 1 when the channel is in use.
    light_dirs: array<vec4<f32>, 4>,
    light_steps: u32,
    grid_cell: u32,
    light_march_distance: f32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> v: VolumeUniforms;
@group(0) @binding(1) var density_tex: texture_3d<f32>;
@group(0) @binding(2) var density_sampler: sampler;
@group(0) @binding(3) var light_out: texture_storage_3d<rgba16float, write>;
@group(0) @binding(4) var grid_out: texture_storage_3d<r32float, write>;

fn density_at(p: vec3<f32>) -> f32 {
    let uvw = (p - v.domain_min.xyz) / (v.domain_max.xyz - v.domain_min.xyz);
    return textureSampleLevel(density_tex, density_sampler, uvw, 0.0).r;
}

@compute @workgroup_size(4, 4, 4)
fn cs_light_volume(@builtin(global_invocation_id) id: vec3<u32>) {
    let dims = textureDimensions(light_out);
    if any(id >= dims) {
        return;
    }
    let uvw = (vec3<f32>(id) + 0.5) / vec3<f32>(dims);
    let p = v.domain_min.xyz + uvw * (v.domain_max.xyz - v.domain_min.xyz);
    var od = vec4<f32>(0.0);
    for (var k = 0; k < 4; k++) {
        let light = v.light_dirs[k];
        if light.w < 0.5 || v.light_steps == 0u {
            continue;
        }
        let dir = light.xyz;
        let r = ray_box(p, dir, v.domain_min.xyz, v.domain_max.xyz);
        let t0 = max(r.x, 0.0);
        // The view march marches the first LIGHT_NEAR_TEXELS texels toward the light itself and
        // looks this volume up there (`optical_depth` in cloud_light.wgsl): the volume's rays are
        // shorter by as much, so that the two together reach `light_march_distance`, as the
        // per-sample light march does.
        let texel = (v.domain_max.xyz - v.domain_min.xyz) / vec3<f32>(dims);
        let near = LIGHT_NEAR_TEXELS * dot(abs(dir), texel);
        let t1 = min(r.y, t0 + max(v.light_march_distance - near, 0.0));
        if t1 <= t0 {
            continue;
        }
        let len = t1 - t0;
        var sum = 0.0;
        var prev = 0.0;
        for (var j = 0u; j < v.light_steps; j++) {
            let end = light_step_end(j, v.light_steps);
            sum += density_at(p + dir * (t0 + 0.5 * (prev + end) * len)) * (end - prev);
            prev = end;
        }
        od[k] = sum * len;
    }
    textureStore(light_out, vec3<i32>(id), od);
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
