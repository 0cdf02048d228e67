// Cloudscape GBufferPass: rasterizes solid meshes into an albedo target (rgba8unorm-srgb,
// linear values in the shader), a world-space normal target (rgba16float) and a depth
// texture (depth32float). The report (section 2.2) stored positions; following its own
// improvement 4.1, the cloud pass reconstructs positions from depth instead.

// Twin of `CameraUniforms` in crates/cloudscape/src/gbuffer.rs.
struct CameraUniforms {
    view_proj: mat4x4<f32>,
}

// Twin of `InstanceUniforms` in crates/cloudscape/src/gbuffer.rs.
struct InstanceUniforms {
    model: mat4x4<f32>,
    // Inverse transpose of the model matrix, for normals (columns as vec4 for alignment).
    normal_matrix: mat4x4<f32>,
    // Linear albedo: the instance's tint times the material's base color factor.
    albedo: vec4<f32>,
}

@group(0) @binding(0) var<uniform> camera: CameraUniforms;
@group(1) @binding(0) var<uniform> instance: InstanceUniforms;
// The material's base color texture (sRGB texels, linear when sampled); white when absent.
@group(2) @binding(0) var base_color_tex: texture_2d<f32>;
@group(2) @binding(1) var base_color_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) uv: vec2<f32>,
}

// Also the vertex stage of the sun's shadow map (ShadowPass), with its light matrix as `camera`.
@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let world = instance.model * vec4<f32>(v.position, 1.0);
    out.clip = camera.view_proj * world;
    out.normal = (instance.normal_matrix * vec4<f32>(v.normal, 0.0)).xyz;
    out.uv = v.uv;
    return out;
}

struct GBufferOut {
    @location(0) albedo: vec4<f32>,
    @location(1) normal: vec4<f32>,
}

@fragment
fn fs_main(in: VertexOut, @builtin(front_facing) front: bool) -> GBufferOut {
    var out: GBufferOut;
    let texel = textureSample(base_color_tex, base_color_sampler, in.uv);
    out.albedo = vec4<f32>(instance.albedo.rgb * texel.rgb, 1.0);
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
    out.normal = vec4<f32>(n, 1.0);
    return out;
}
