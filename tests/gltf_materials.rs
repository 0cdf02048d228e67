//! glTF materials as other tools write them: models made with pygltflib
//! (`tools/gltf/make_fixtures.py`, committed in `tests/references/gltf/`), drawn into the
//! G-buffer on lavapipe and read back texel by texel.
//!
//! Every model is a 2 m quad in the z = 0 plane, seen from (0, 0, 3) with a 60° field of view
//! into a 64 x 64 target: x = -0.5 m lands on column 22 and x = +0.5 m on column 41 (row 32
//! is y = 0). The checks are exact where the texture lookups land on texel centres (black 0,
//! white 255 in the sRGB albedo target; the fixtures' samplers are NEAREST) and within
//! interpolation where vertex colours blend.

use cloudscape::{
    load_gltf, DebugView, GBufferDescriptor, GBufferPass, Light, MeshInstance, ModelParams, Renderer,
    RendererDescriptor, SkyModel,
};
use cloudscape_suite::{gpu, repo_root, test_preset};
use glam::Mat4;
use std::path::PathBuf;

const SIZE: u32 = 64;
const LEFT: u32 = 22;
const RIGHT: u32 = 41;
const ROW: u32 = 32;

fn fixture(name: &str) -> PathBuf {
    repo_root().join("tests/references/gltf").join(name)
}

/// What the G-buffer holds after drawing a model: sRGB albedo bytes, normals and emission.
struct Drawn {
    albedo: Vec<[u8; 4]>,
    normal: Vec<[f32; 4]>,
    emission: Vec<[f32; 4]>,
}

impl Drawn {
    fn albedo(&self, x: u32) -> [u8; 4] {
        self.albedo_at(x, ROW)
    }
    fn albedo_at(&self, x: u32, y: u32) -> [u8; 4] {
        self.albedo[(y * SIZE + x) as usize]
    }
    fn drawn(&self, x: u32) -> bool {
        self.albedo(x)[3] == 255
    }
}

fn draw(name: &str, transform: Mat4) -> Drawn {
    let gpu = gpu();
    let (device, queue) = (&gpu.device, &gpu.queue);
    let model = load_gltf(fixture(name)).unwrap_or_else(|e| panic!("{e}"));
    let mut pass = GBufferPass::new(device, queue, &GBufferDescriptor { width: SIZE, height: SIZE }).unwrap();
    let mut instances = Vec::new();
    for part in &model.parts {
        let mesh = pass.add_mesh(device, queue, &part.mesh).unwrap();
        instances.push(MeshInstance {
            mesh,
            transform: transform * part.transform,
            albedo: [1.0; 3],
            casts_shadow: false,
        });
    }
    pass.set_instances(device, queue, &instances).unwrap();
    let view = glam::camera::rh::view::look_at_mat4([0.0, 0.0, 3.0].into(), [0.0; 3].into(), [0.0, 1.0, 0.0].into());
    let proj = glam::camera::rh::proj::directx::perspective(60f32.to_radians(), 1.0, 0.1, 100.0);
    pass.prepare(queue, view, proj).unwrap();
    let mut encoder = device.create_command_encoder(&Default::default());
    pass.record(&mut encoder);
    queue.submit([encoder.finish()]);
    let bytes = cloudscape::read_texture(device, queue, pass.albedo()).unwrap();
    let albedo = bytes.chunks_exact(4).map(|c| [c[0], c[1], c[2], c[3]]).collect();
    let surface = cloudscape::read_rgba16f(device, queue, pass.normal()).unwrap();
    let n = (SIZE * SIZE) as usize;
    Drawn { albedo, normal: surface[..n].to_vec(), emission: surface[n..].to_vec() }
}

#[test]
fn vertex_colors_multiply_the_base_color() {
    let d = draw("vertex_colors.gltf", Mat4::IDENTITY);
    // COLOR_0 runs from red (x = -1) to green (x = +1): at x = -0.5 it is 0.75 red + 0.25
    // green (sRGB 225, 137), at x = +0.5 the reverse. Ignored colours would be white.
    let (l, r) = (d.albedo(LEFT), d.albedo(RIGHT));
    assert!(l[0] > 200 && l[1] > 100 && l[1] < 170 && l[2] < 5, "left {l:?}");
    assert!(r[1] > 200 && r[0] > 100 && r[0] < 170 && r[2] < 5, "right {r:?}");
}

#[test]
fn khr_texture_transform_moves_the_texture() {
    // The texture is black on u < 0.5, white on u > 0.5; offset (0.5, 0) swaps the halves.
    let d = draw("texture_transform.gltf", Mat4::IDENTITY);
    assert_eq!(d.albedo(LEFT), [255, 255, 255, 255], "x = -0.5 reads u = 0.75");
    assert_eq!(d.albedo(RIGHT), [0, 0, 0, 255], "x = +0.5 reads u = 1.25, wrapped to 0.25");
}

#[test]
fn khr_texture_transform_rotates_as_the_extension_says() {
    // rotation pi/2: u' = v (R = [[cos, sin], [-sin, cos]] applied to (u, v)), so the halves
    // lie top (v < 0.5: black) and bottom (white); the transposed matrix would swap them.
    // y = +0.5 m is row 22, y = -0.5 m row 41 (as the columns).
    let d = draw("texture_rotation.gltf", Mat4::IDENTITY);
    assert_eq!(d.albedo_at(32, LEFT), [0, 0, 0, 255], "the upper half");
    assert_eq!(d.albedo_at(32, RIGHT), [255, 255, 255, 255], "the lower half");
}

#[test]
fn a_texture_on_texcoord_1_reads_the_second_uv_set() {
    // TEXCOORD_1 is (0.75, 0.5) everywhere: white; TEXCOORD_0 would make the left half black.
    let d = draw("uv1.gltf", Mat4::IDENTITY);
    assert_eq!(d.albedo(LEFT), [255, 255, 255, 255]);
    assert_eq!(d.albedo(RIGHT), [255, 255, 255, 255]);
}

#[test]
fn alpha_mask_cuts_away_what_is_under_the_cutoff() {
    // Alpha 0.2 on the texture's left half (cutoff 0.5): the background shows there.
    let d = draw("alpha_mask.gltf", Mat4::IDENTITY);
    assert!(!d.drawn(LEFT), "the masked half was drawn: {:?}", d.albedo(LEFT));
    assert_eq!(d.albedo(RIGHT), [255, 255, 255, 255]);
}

#[test]
fn an_alpha_masked_model_casts_a_cut_out_shadow() {
    // The masked quad laid flat 2 m above the ground, the sun behind it: its shadow falls 3 m
    // toward -z. Under the cut-away half (x < 0) the ground is lit, under the kept half shaded.
    let mut p = test_preset();
    p.scene.models = vec![ModelParams {
        path: fixture("alpha_mask.gltf"),
        translation: [0.0, 2.0, 0.0],
        rotation_degrees: [-90.0, 0.0, 0.0],
        scale: [1.0; 3],
    }];
    p.scene.ground_height = 0.0;
    p.lights = vec![Light::directional([0.0, 1.0, 1.5], [1.0; 3], 3.0)];
    p.camera.position = [0.0, 9.0, 5.0];
    p.camera.target = [0.0, 0.0, -3.0];
    p.camera.near = 0.1;
    p.domain.min = [5000.0, 5000.0, 5000.0];
    p.domain.max = [6000.0, 6000.0, 6000.0];
    let img = cloudscape_suite::render_sized(&p, DebugView::Final, 160, 90);
    let ground = |x: f32| {
        let (px, py) = cloudscape_suite::project(&p, 160, 90, [x, 0.0, -3.0]);
        let c = img.pixels[(py * 160 + px) as usize];
        0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
    };
    let (cut, kept, open) = (ground(-0.5), ground(0.5), ground(3.0));
    assert!(kept < 0.5 * open, "the kept half casts no shadow: {kept} vs open ground {open}");
    assert!(cut > 0.9 * open, "the cut-away half casts a shadow: {cut} vs open ground {open}");
}

#[test]
fn single_sided_materials_cull_their_back_faces_even_when_mirrored() {
    // Both quads face away from the camera: the left one is double-sided, the right one not.
    let d = draw("double_sided.gltf", Mat4::IDENTITY);
    assert!(d.drawn(LEFT), "the double-sided quad is missing");
    assert!(!d.drawn(RIGHT), "the single-sided quad's back face was drawn");
    // Seen from behind, the double-sided quad's normal faces the camera.
    let n = d.normal[(ROW * SIZE + LEFT) as usize];
    assert!(n[2] > 0.99, "{n:?}");
    // Mirrored in x, the quads swap sides; the mirror turns the winding around, and the
    // single-sided one must still be culled.
    let d = draw("double_sided.gltf", Mat4::from_scale([-1.0, 1.0, 1.0].into()));
    assert!(!d.drawn(LEFT), "the mirrored single-sided quad's back face was drawn");
    assert!(d.drawn(RIGHT), "the mirrored double-sided quad is missing");
}

#[test]
fn emissive_factor_and_strength_reach_the_emission_target() {
    let d = draw("emissive.gltf", Mat4::IDENTITY);
    // emissiveFactor (1, 0.5, 0.25) x emissiveStrength 4; the base color 0.1 is sRGB 89.
    let e = d.emission[(ROW * SIZE + LEFT) as usize];
    assert_eq!([e[0], e[1], e[2]], [4.0, 2.0, 1.0]);
    assert_eq!(d.albedo(LEFT)[0], 89);
    // Where nothing is drawn, nothing glows.
    assert_eq!(d.emission[0], [0.0; 4]);
}

#[test]
fn an_emissive_model_glows_in_the_dark() {
    // No light at all, a black environment: the quad is visible by its own light only.
    let render = |emissive: bool| {
        let mut p = test_preset();
        p.scene.ground = false;
        p.sky.model = SkyModel::Constant;
        p.sky.constant_radiance = [0.0; 3];
        p.lights = vec![Light::directional([0.3, 1.0, 0.2], [1.0; 3], 0.0)];
        let name = if emissive { "emissive.gltf" } else { "vertex_colors.gltf" };
        p.scene.models = vec![ModelParams {
            path: fixture(name),
            translation: [0.0; 3],
            rotation_degrees: [0.0; 3],
            scale: [1.0; 3],
        }];
        p.camera.position = [0.0, 0.0, 3.0];
        p.camera.target = [0.0; 3];
        p.camera.fov_y_degrees = 60.0;
        p.camera.near = 0.1;
        // The clouds far away, out of view.
        p.domain.min = [5000.0, 5000.0, 5000.0];
        p.domain.max = [6000.0, 6000.0, 6000.0];
        let gpu = gpu();
        let mut r = Renderer::new(&gpu.device, &gpu.queue, &p, &RendererDescriptor::new(SIZE, SIZE)).unwrap();
        r.set_debug_view(DebugView::Final);
        r.render(&gpu.device, &gpu.queue).unwrap();
        r.read_hdr(&gpu.device, &gpu.queue).unwrap()
    };
    let lit = render(true);
    let c = lit.pixels[(ROW * SIZE + LEFT) as usize];
    for (k, want) in [4.0, 2.0, 1.0].into_iter().enumerate() {
        assert!((c[k] - want).abs() < 0.02 * want, "emitted radiance {c:?}, expected (4, 2, 1)");
    }
    let dark = render(false);
    let c = dark.pixels[(ROW * SIZE + LEFT) as usize];
    assert!(c[0] + c[1] + c[2] < 1e-3, "an unlit, non-emissive model is not black: {c:?}");
}

#[test]
fn what_is_not_drawn_is_warned_once_per_feature() {
    // A normal texture on a material two primitives share, and an unknown extension.
    let model = load_gltf(fixture("unsupported.gltf")).unwrap();
    let count = |s: &str| model.warnings.iter().filter(|w| w.contains(s)).count();
    assert_eq!(count("normal textures are not supported"), 1, "{:?}", model.warnings);
    assert!(model.warnings.iter().any(|w| w.contains("(and 1 more)")), "{:?}", model.warnings);
    assert_eq!(count("extension KHR_materials_clearcoat is not supported"), 1, "{:?}", model.warnings);
    assert_eq!(model.warnings.len(), 2, "{:?}", model.warnings);
    // The supported extensions say nothing.
    for name in [
        "texture_transform.gltf",
        "texture_rotation.gltf",
        "emissive.gltf",
        "vertex_colors.gltf",
        "alpha_mask.gltf",
        "uv1.gltf",
    ] {
        let m = load_gltf(fixture(name)).unwrap();
        assert!(m.warnings.is_empty(), "{name}: {:?}", m.warnings);
    }
}
