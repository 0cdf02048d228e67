// Cloudscape tonemap: linear HDR radiance -> display color.
// color = ACES(exposure * hdr), with Narkowicz's fit of the ACES filmic curve
// ("ACES Filmic Tone Mapping Curve", 2015), then the sRGB transfer function (IEC 61966-2-1),
// applied by the hardware for *-srgb targets or here otherwise. The same curve is
// `cloudscape::tonemap::tonemap_pixel` on the CPU, used by the reference tests.
// Requires common.wgsl.

// Twin of `TonemapUniforms` in crates/cloudscape/src/tonemap.rs.
struct TonemapUniforms {
    exposure: f32,
    encode_srgb: u32,
    _pad0: u32,
    _pad1: u32,
}

@group(0) @binding(0) var<uniform> u: TonemapUniforms;
@group(0) @binding(1) var hdr_tex: texture_2d<f32>;

@vertex
fn vs_main(@builtin(vertex_index) vi: u32) -> @builtin(position) vec4<f32> {
    return fullscreen_position(vi);
}

fn aces_narkowicz(x: vec3<f32>) -> vec3<f32> {
    return clamp((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), vec3<f32>(0.0), vec3<f32>(1.0));
}

fn srgb_encode(c: vec3<f32>) -> vec3<f32> {
    let lo = c * 12.92;
    let hi = 1.055 * pow(c, vec3<f32>(1.0 / 2.4)) - 0.055;
    return select(hi, lo, c <= vec3<f32>(0.0031308));
}

@fragment
fn fs_main(@builtin(position) frag: vec4<f32>) -> @location(0) vec4<f32> {
    let hdr = textureLoad(hdr_tex, vec2<i32>(frag.xy), 0).rgb;
    var c = aces_narkowicz(max(hdr, vec3<f32>(0.0)) * u.exposure);
    if u.encode_srgb != 0u {
        c = srgb_encode(c);
    }
    return vec4<f32>(c, 1.0);
}
