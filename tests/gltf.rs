//! Loading glTF models (no GPU): what is read, and clear errors for bad files.

use cloudscape::{load_gltf, load_gltf_bytes, Error};
use cloudscape_suite::gltf_gen::{box_primitive, tower_model, GenModel, GenNode};
use std::path::PathBuf;

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("cloudscape-gltf-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn the_generated_tower_loads_with_nested_transforms_materials_and_flat_normals() {
    let model = load_gltf_bytes(&tower_model().to_glb(), "tower.glb").unwrap();
    // Four triangle primitives; the line primitive is skipped with a warning.
    assert_eq!(model.parts.len(), 4);
    assert_eq!(model.warnings.len(), 1, "{:?}", model.warnings);
    assert!(model.warnings[0].contains("Lines"));
    // The mast is nested under the roof node: 180 + 45 m up, 15 m half height.
    let b = model.bounds();
    assert!((b.max.y - 240.0).abs() < 1e-3, "top at {}", b.max.y);
    assert!((b.min.y - 0.0).abs() < 1e-3, "bottom at {}", b.min.y);
    // The shaft has the window texture and uvs; the base has its color factor.
    let textured: Vec<_> = model.parts.iter().filter(|p| p.mesh.material.base_color_texture.is_some()).collect();
    assert_eq!(textured.len(), 1);
    let tex = textured[0].mesh.material.base_color_texture.as_ref().unwrap();
    assert_eq!((tex.width, tex.height), (64, 64));
    assert_eq!(textured[0].mesh.uvs.len(), textured[0].mesh.positions.len());
    assert!(model.parts.iter().any(|p| (p.mesh.material.base_color[0] - 0.35).abs() < 1e-6));
    // The roof came without normals: flat normals, one per corner, tilted outward.
    let roof = model.parts.iter().find(|p| (p.mesh.material.base_color[0] - 0.45).abs() < 1e-6).unwrap();
    assert_eq!(roof.mesh.positions.len(), 12);
    for n in &roof.mesh.normals {
        let len = (n[0] * n[0] + n[1] * n[1] + n[2] * n[2]).sqrt();
        assert!((len - 1.0).abs() < 1e-4 && n[1] > 0.1 && n[1] < 0.99, "roof normal {n:?}");
    }
}

#[test]
fn gltf_with_an_external_buffer_loads_like_the_glb() {
    let dir = temp_dir("external");
    let path = tower_model().write_gltf(&dir, "tower");
    let a = load_gltf(&path).unwrap();
    let b = load_gltf_bytes(&tower_model().to_glb(), "tower.glb").unwrap();
    assert_eq!(a.parts, b.parts);
    std::fs::remove_dir_all(&dir).ok();
}

fn assert_gltf_error(result: cloudscape::Result<cloudscape::Model>, name: &str, part: &str) {
    let err = result.expect_err("the file should be rejected");
    assert!(matches!(err, Error::Gltf { .. }), "{err:?}");
    let message = err.to_string();
    assert!(message.contains(name), "{message:?} should name {name:?}");
    assert!(message.to_lowercase().contains(&part.to_lowercase()), "{message:?} should say {part:?}");
}

#[test]
fn bad_files_give_errors_naming_the_file() {
    let dir = temp_dir("bad");
    // Missing file.
    assert_gltf_error(load_gltf(dir.join("nothing.glb")), "nothing.glb", "not found");
    // Truncated GLB.
    let glb = tower_model().to_glb();
    let truncated = dir.join("truncated.glb");
    std::fs::write(&truncated, &glb[..glb.len() / 2]).unwrap();
    assert_gltf_error(load_gltf(&truncated), "truncated.glb", "truncated");
    // Malformed JSON.
    let malformed = dir.join("malformed.gltf");
    std::fs::write(&malformed, b"{ \"asset\": { \"version\": \"2.0\" }, \"nodes\": [ oops").unwrap();
    assert_gltf_error(load_gltf(&malformed), "malformed.gltf", "malformed JSON");
    // A .gltf whose buffer file is missing.
    let path = tower_model().write_gltf(&dir, "nobuffer");
    std::fs::remove_file(dir.join("nobuffer.bin")).unwrap();
    assert_gltf_error(load_gltf(&path), "nobuffer.gltf", "missing");
    // An index out of range.
    let mut bad = box_primitive([1.0, 1.0, 1.0], [1.0; 4], None);
    bad.indices.as_mut().unwrap()[5] = 999;
    let model = GenModel {
        primitives: vec![bad],
        nodes: vec![GenNode { mesh: Some(0), scale: 1.0, ..Default::default() }],
        roots: vec![0],
    };
    assert_gltf_error(load_gltf_bytes(&model.to_glb(), "badindex.glb"), "badindex.glb", "out of range");
    // An accessor that reads past its buffer.
    let (mut doc, bin) = model.document(None);
    doc["accessors"][0]["count"] = serde_json::json!(100000);
    let glb = cloudscape_suite::gltf_gen::glb_from(&doc, &bin);
    assert_gltf_error(load_gltf_bytes(&glb, "overrun.glb"), "overrun.glb", "no readable POSITION");
    // No scene with triangles.
    assert_gltf_error(
        load_gltf_bytes(br#"{"asset":{"version":"2.0"},"scenes":[{"nodes":[]}],"scene":0}"#, "empty.gltf"),
        "empty.gltf",
        "no triangle mesh",
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn attributes_shorter_than_position_are_errors_not_crashes() {
    // The gltf crate does not check attribute counts: a TEXCOORD_0 or NORMAL with fewer elements
    // than POSITION used to index out of bounds (a panic outside the error guard).
    let model_with = |p: cloudscape_suite::gltf_gen::GenPrimitive| GenModel {
        primitives: vec![p],
        nodes: vec![GenNode { mesh: Some(0), scale: 1.0, ..Default::default() }],
        roots: vec![0],
    };
    let mut short_uvs = box_primitive([1.0, 1.0, 1.0], [1.0; 4], None);
    short_uvs.normals = None;
    short_uvs.uvs = Some(vec![[0.0, 0.0]; 3]);
    let glb = model_with(short_uvs).to_glb();
    assert_gltf_error(load_gltf_bytes(&glb, "short_uvs.glb"), "short_uvs.glb", "TEXCOORD_0 has 3 elements");
    let mut short_normals = box_primitive([1.0, 1.0, 1.0], [1.0; 4], None);
    short_normals.normals = Some(vec![[0.0, 1.0, 0.0]; 2]);
    let glb = model_with(short_normals).to_glb();
    assert_gltf_error(load_gltf_bytes(&glb, "short_normals.glb"), "short_normals.glb", "NORMAL has 2 elements");
}

#[test]
fn flat_normals_never_read_out_of_bounds() {
    // A mesh built by hand with mismatched texture coordinates and a bad index: no panic.
    let mut mesh = cloudscape::Mesh::plane(1.0);
    mesh.uvs.truncate(1);
    mesh.indices.push(99);
    mesh.compute_flat_normals();
    assert!(mesh.validate().is_ok(), "{:?}", mesh.validate());
}

#[test]
fn what_is_dropped_is_said() {
    // A base color texture on TEXCOORD_1 is not read: a warning names it instead of silence.
    let png = cloudscape_suite::gltf_gen::window_texture_png();
    let model = GenModel {
        primitives: vec![box_primitive([1.0, 1.0, 1.0], [1.0; 4], Some(png))],
        nodes: vec![GenNode { mesh: Some(0), scale: 1.0, ..Default::default() }],
        roots: vec![0],
    };
    let (mut doc, bin) = model.document(None);
    doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["texCoord"] = serde_json::json!(1);
    let glb = cloudscape_suite::gltf_gen::glb_from(&doc, &bin);
    let loaded = load_gltf_bytes(&glb, "texcoord1.glb").unwrap();
    assert!(loaded.warnings.iter().any(|w| w.contains("TEXCOORD_1")), "{:?}", loaded.warnings);
    assert!(loaded.parts[0].mesh.material.base_color_texture.is_none());
    // The same file on TEXCOORD_0 loads its texture without a warning.
    let glb = model.to_glb();
    let loaded = load_gltf_bytes(&glb, "texcoord0.glb").unwrap();
    assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
    assert!(loaded.parts[0].mesh.material.base_color_texture.is_some());
}
