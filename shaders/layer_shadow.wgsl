// Cloudscape cloud layers, the ground-shadow map: a camera-following 2D map (its center snapped
// to its texels, so that shadows do not crawl as the camera moves) of the optical depth through
// every layer toward the sun, from the points of the lowest layer base. The composite looks a
// surface point up where its sun ray crosses that base (shade_surface in cloud_light.wgsl).
// Two levels: a near square and a FAR_LEVEL times larger one, side by side in the texture.
// Rebuilt when the layers, the sun, the time or the camera change.
// Requires common.wgsl and cloud_layer.wgsl.

@group(0) @binding(18) var shadow_out: texture_storage_2d<rgba16float, write>;

@compute @workgroup_size(8, 8, 1)
fn cs_layer_shadow(@builtin(global_invocation_id) id: vec3<u32>) {
    let dims = textureDimensions(shadow_out);
    if any(id.xy >= dims) {
        return;
    }
    // Two levels side by side: the near square (left half of the texture) and one of
    // FAR_LEVEL times its side (right half), both centered on the camera.
    let side = dims.x / 2u;
    let level = id.x / side;
    let uv = (vec2<f32>(f32(id.x % side), f32(id.y)) + 0.5) / vec2<f32>(f32(side), f32(dims.y));
    let extent = lu.shadow_dir.w * select(1.0, FAR_LEVEL, level == 1u);
    let xz = lu.curl_offset.zw + (uv * 2.0 - 1.0) * extent;
    let base = lowest_base();
    let x = vec3<f32>(xz.x, base - lu.planet.y, xz.y);
    let od = layers_column_depth(x, base, lu_cf.shadow_dir.xyz, max(lu_cf.light_steps, 4u));
    textureStore(shadow_out, vec2<i32>(id.xy), vec4<f32>(od, 0.0, 0.0, 1.0));
}
