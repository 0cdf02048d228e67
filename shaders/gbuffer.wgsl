// Cloudscape GBufferPass: rasterizes solid meshes into an albedo target (rgba8unorm-srgb,
// linear values in the shader), a world-space normal target (rgba16float), an emission target
// (rgba16float, emitted radiance) and a depth texture (depth32float). The report (section 2.2)
// stored positions; following its own improvement 4.1, the cloud pass reconstructs positions
// from depth instead.
//
// Materials follow glTF 2.0's metallic-roughness model as far as a Lambert G-buffer goes: base
// color factor x base color texture x vertex color (COLOR_0), emissive factor x strength
// (KHR_materials_emissive_strength) x emissive texture, alpha mask (alphaMode MASK: fragments
// under the cutoff are discarded), single- or double-sided (a back face of a single-sided
// material is discarded; a mirroring transform swaps the sides), and per texture a UV set
// (TEXCOORD_0 or _1), a KHR_texture_transform (offset, rotation, scale as a 2x3 matrix) and a
// sampler (filters, wrapping).

// Twin of `CameraUniforms` in crates/cloudscape/src/gbuffer.rs.
struct CameraUniforms {
    view_proj: mat4x4<f32>,
}

// Twin of `InstanceUniforms` in crates/cloudscape/src/gbuffer.rs.
struct InstanceUniforms {
    model: mat4x4<f32>,
    // Inverse transpose of the model matrix, for normals (columns as vec4 for alignment).
    normal_matrix: mat4x4<f32>,
    // Linear albedo: the instance's tint times the material's base color factor; w is 1, or
    // -1 when the transform mirrors (its determinant is negative: front faces turn clockwise).
    albedo: vec4<f32>,
}

// Twin of `MaterialUniforms` in crates/cloudscape/src/gbuffer.rs.
struct MaterialUniforms {
    // Base color texture lookup: uv' = (row0.xy . uv + row0.z, row1.xy . uv + row1.z) with
    // uv the set row0.w (0 or 1).
    base_uv_row0: vec4<f32>,
    base_uv_row1: vec4<f32>,
    // The same for the emissive texture.
    emissive_uv_row0: vec4<f32>,
    emissive_uv_row1: vec4<f32>,
    // Emitted radiance (rgb, linear; the texture multiplies it); w unused.
    emissive: vec4<f32>,
    // x: base color alpha factor; y: alpha cutoff (fragments below it are discarded; 0 when
    // opaque); z: 1 when double-sided, 0 when back faces are culled; w unused.
    alpha: vec4<f32>,
}

// What the mesh's material needs (GBufferPass sets them per pipeline): a base color texture
// to sample, emission to sample and write, an alpha test. Off, the work is not issued.
override BASE_TEXTURE: bool = true;
override EMISSIVE: bool = true;
override ALPHA_MASK: bool = true;

@group(0) @binding(0) var<uniform> camera: CameraUniforms;
@group(1) @binding(0) var<uniform> instance: InstanceUniforms;
// The material's base color texture (sRGB texels, linear when sampled); white when absent.
@group(2) @binding(0) var base_color_tex: texture_2d<f32>;
@group(2) @binding(1) var base_color_sampler: sampler;
@group(2) @binding(2) var<uniform> material: MaterialUniforms;
// The emissive texture (sRGB); white when absent.
@group(2) @binding(3) var emissive_tex: texture_2d<f32>;
@group(2) @binding(4) var emissive_sampler: sampler;

struct VertexIn {
    @location(0) position: vec3<f32>,
    @location(1) normal: vec3<f32>,
    @location(2) uv: vec2<f32>,
}

// The second vertex buffer: per vertex for meshes with vertex colors or a second UV set, one
// element for all vertices (white, uv1 = 0) for the others.
struct ExtraIn {
    @location(3) color: vec4<f32>,
    @location(4) uv1: vec2<f32>,
}

struct VertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) uv: vec2<f32>,
}

struct GBufferVertexOut {
    @builtin(position) clip: vec4<f32>,
    @location(0) normal: vec3<f32>,
    @location(1) uv: vec2<f32>,
    @location(2) color: vec4<f32>,
    @location(3) uv1: vec2<f32>,
}

// The vertex stage of the sun's shadow map (ShadowPass), with its light matrix as `camera`:
// positions only.
@vertex
fn vs_main(v: VertexIn) -> VertexOut {
    var out: VertexOut;
    let world = instance.model * vec4<f32>(v.position, 1.0);
    out.clip = camera.view_proj * world;
    out.normal = (instance.normal_matrix * vec4<f32>(v.normal, 0.0)).xyz;
    out.uv = v.uv;
    return out;
}

@vertex
fn vs_gbuffer(v: VertexIn, e: ExtraIn) -> GBufferVertexOut {
    var out: GBufferVertexOut;
    let world = instance.model * vec4<f32>(v.position, 1.0);
    out.clip = camera.view_proj * world;
    out.normal = (instance.normal_matrix * vec4<f32>(v.normal, 0.0)).xyz;
    out.uv = v.uv;
    out.color = e.color;
    out.uv1 = e.uv1;
    return out;
}

// The shadow map's alpha-masked casters (ShadowPass): the base color texture's alpha (through
// TEXCOORD_0 and its transform; the vertex colors and a second UV set are not read here)
// against the cutoff.
@fragment
fn fs_shadow_mask(in: VertexOut) {
    let base = textureSample(base_color_tex, base_color_sampler,
        texture_uv(material.base_uv_row0, material.base_uv_row1, in.uv, in.uv));
    if material.alpha.x * base.a < material.alpha.y {
        discard;
    }
}

struct GBufferOut {
    @location(0) albedo: vec4<f32>,
    @location(1) normal: vec4<f32>,
    @location(2) emission: vec4<f32>,
}

// A texture's coordinates: its UV set, then its transform.
fn texture_uv(row0: vec4<f32>, row1: vec4<f32>, uv0: vec2<f32>, uv1: vec2<f32>) -> vec2<f32> {
    let uv = select(uv0, uv1, row0.w > 0.5);
    return vec2<f32>(dot(row0.xy, uv) + row0.z, dot(row1.xy, uv) + row1.z);
}

@fragment
fn fs_main(in: GBufferVertexOut, @builtin(front_facing) facing: bool) -> GBufferOut {
    var out: GBufferOut;
    // Every texture is sampled before any discard (uniform control flow).
    var base = vec4<f32>(1.0);
    if BASE_TEXTURE {
        base = textureSample(base_color_tex, base_color_sampler,
            texture_uv(material.base_uv_row0, material.base_uv_row1, in.uv, in.uv1));
    }
    var glow = vec3<f32>(0.0);
    if EMISSIVE {
        glow = material.emissive.rgb * textureSample(emissive_tex, emissive_sampler,
            texture_uv(material.emissive_uv_row0, material.emissive_uv_row1, in.uv, in.uv1)).rgb;
    }
    // A mirroring transform turns front faces clockwise.
    let front = facing == (instance.albedo.w > 0.0);
    if !front && material.alpha.z < 0.5 {
        discard;
    }
    if ALPHA_MASK && material.alpha.x * base.a * in.color.a < material.alpha.y {
        discard;
    }
    out.albedo = vec4<f32>(instance.albedo.rgb * base.rgb * in.color.rgb, 1.0);
    var n = normalize(in.normal);
    if !front {
        n = -n;
    }
    out.normal = vec4<f32>(n, 1.0);
    out.emission = vec4<f32>(glow, 1.0);
    return out;
}
