// Cloudscape tonemap: linear HDR radiance -> display color.
// color = ACES(exposure * hdr), with Narkowicz's fit of the ACES filmic curve
// ("ACES Filmic Tone Mapping Curve", 2015), then the sRGB transfer function (IEC 61966-2-1),
// applied by the hardware for *-srgb targets or here otherwise (`display_color` in
// common.wgsl; the cloud composite's display output uses it too). The same curve is
// `cloudscape::tonemap::tonemap_pixel` on the CPU, used by the reference tests.
// Requires common.wgsl.

// Twin of `TonemapUniforms` in crates/cloudscape/src/tonemap.rs.
struct TonemapUniforms {
    exposure: f32,
    _pad0: u32,
    _pad1: u32,
    _pad2: u32,
}

// The target does not encode sRGB itself (not *-srgb): the shader applies the curve. A
// pipeline constant, not a uniform: this Mesa runs a branch's body whichever way it goes.
override ENCODE_SRGB: bool = false;

@group(0) @binding(0) var<uniform> u: TonemapUniforms;
@group(0) @binding(1) var hdr_tex: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_position(vi);
}

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let hdr = textureLoad(hdr_tex, vec2<i32>(frag.xy), 0).rgb;
    return display_color(hdr, u.exposure, ENCODE_SRGB);
}
