//! A small glTF 2.0 writer for tests and examples: procedural models written as `.glb` or as
//! `.gltf` + `.bin`, so that no asset is downloaded. It writes exactly the features the loader
//! must handle: nested nodes with transforms, indexed and non-indexed primitives, primitives
//! without normals, base color factors, an embedded PNG base color texture, and a line
//! primitive that the loader must skip.

use serde_json::{json, Value};

/// One primitive.
#[derive(Clone, Debug)]
pub struct GenPrimitive {
    /// Positions.
    pub positions: Vec<[f32; 3]>,
    /// Normals, or none (the loader computes flat normals).
    pub normals: Option<Vec<[f32; 3]>>,
    /// Texture coordinates, or none.
    pub uvs: Option<Vec<[f32; 2]>>,
    /// Indices, or none (non-indexed).
    pub indices: Option<Vec<u32>>,
    /// Linear base color factor.
    pub base_color: [f32; 4],
    /// A PNG base color texture, or none.
    pub texture_png: Option<Vec<u8>>,
    /// glTF primitive mode (4 = triangles, 1 = lines).
    pub mode: u32,
}

/// One node: an optional mesh (index into the primitives, one primitive per mesh), a
/// translation and uniform scale, and children (node indices).
#[derive(Clone, Debug, Default)]
pub struct GenNode {
    /// Mesh index.
    pub mesh: Option<usize>,
    /// Translation, meters.
    pub translation: [f32; 3],
    /// Uniform scale.
    pub scale: f32,
    /// Child node indices.
    pub children: Vec<usize>,
}

/// A whole model: primitives, nodes, and the scene's root nodes.
#[derive(Clone, Debug, Default)]
pub struct GenModel {
    /// One mesh per primitive.
    pub primitives: Vec<GenPrimitive>,
    /// The nodes.
    pub nodes: Vec<GenNode>,
    /// Root nodes of the scene.
    pub roots: Vec<usize>,
}

fn push_bytes(bin: &mut Vec<u8>, views: &mut Vec<Value>, bytes: &[u8], target: Option<u32>) -> usize {
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut view = json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len() });
    if let Some(t) = target {
        view["target"] = json!(t);
    }
    bin.extend_from_slice(bytes);
    views.push(view);
    views.len() - 1
}

impl GenModel {
    /// The glTF JSON document and its binary buffer.
    pub fn document(&self, buffer_uri: Option<&str>) -> (Value, Vec<u8>) {
        let mut bin = Vec::new();
        let (mut views, mut accessors, mut meshes, mut materials, mut images, mut textures) =
            (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
        for p in &self.primitives {
            let floats = |v: &[f32]| v.iter().flat_map(|f| f.to_le_bytes()).collect::<Vec<u8>>();
            let pos: Vec<f32> = p.positions.iter().flatten().copied().collect();
            let view = push_bytes(&mut bin, &mut views, &floats(&pos), Some(34962));
            let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
            for q in &p.positions {
                for k in 0..3 {
                    lo[k] = lo[k].min(q[k]);
                    hi[k] = hi[k].max(q[k]);
                }
            }
            accessors.push(json!({ "bufferView": view, "componentType": 5126, "count": p.positions.len(), "type": "VEC3", "min": lo, "max": hi }));
            let mut attributes = json!({ "POSITION": accessors.len() - 1 });
            if let Some(n) = &p.normals {
                let v: Vec<f32> = n.iter().flatten().copied().collect();
                let view = push_bytes(&mut bin, &mut views, &floats(&v), Some(34962));
                accessors.push(json!({ "bufferView": view, "componentType": 5126, "count": n.len(), "type": "VEC3" }));
                attributes["NORMAL"] = json!(accessors.len() - 1);
            }
            if let Some(t) = &p.uvs {
                let v: Vec<f32> = t.iter().flatten().copied().collect();
                let view = push_bytes(&mut bin, &mut views, &floats(&v), Some(34962));
                accessors.push(json!({ "bufferView": view, "componentType": 5126, "count": t.len(), "type": "VEC2" }));
                attributes["TEXCOORD_0"] = json!(accessors.len() - 1);
            }
            let mut primitive = json!({ "attributes": attributes, "mode": p.mode, "material": materials.len() });
            if let Some(i) = &p.indices {
                let bytes: Vec<u8> = i.iter().flat_map(|x| x.to_le_bytes()).collect();
                let view = push_bytes(&mut bin, &mut views, &bytes, Some(34963));
                accessors
                    .push(json!({ "bufferView": view, "componentType": 5125, "count": i.len(), "type": "SCALAR" }));
                primitive["indices"] = json!(accessors.len() - 1);
            }
            let mut pbr = json!({ "baseColorFactor": p.base_color, "metallicFactor": 0.0 });
            if let Some(png) = &p.texture_png {
                let view = push_bytes(&mut bin, &mut views, png, None);
                images.push(json!({ "bufferView": view, "mimeType": "image/png" }));
                textures.push(json!({ "source": images.len() - 1, "sampler": 0 }));
                pbr["baseColorTexture"] = json!({ "index": textures.len() - 1 });
            }
            materials.push(json!({ "pbrMetallicRoughness": pbr }));
            meshes.push(json!({ "primitives": [primitive] }));
        }
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let nodes: Vec<Value> = self
            .nodes
            .iter()
            .map(|n| {
                let mut v = json!({ "translation": n.translation, "scale": [n.scale, n.scale, n.scale] });
                if let Some(m) = n.mesh {
                    v["mesh"] = json!(m);
                }
                if !n.children.is_empty() {
                    v["children"] = json!(n.children);
                }
                v
            })
            .collect();
        let mut buffer = json!({ "byteLength": bin.len() });
        if let Some(uri) = buffer_uri {
            buffer["uri"] = json!(uri);
        }
        let mut doc = json!({
            "asset": { "version": "2.0", "generator": "cloudscape-suite gltf_gen" },
            "scene": 0,
            "scenes": [{ "nodes": self.roots }],
            "nodes": nodes,
            "meshes": meshes,
            "materials": materials,
            "accessors": accessors,
            "bufferViews": views,
            "buffers": [buffer],
        });
        if !images.is_empty() {
            doc["images"] = json!(images);
            doc["textures"] = json!(textures);
            doc["samplers"] = json!([{}]);
        }
        (doc, bin)
    }

    /// The model as a binary `.glb`.
    pub fn to_glb(&self) -> Vec<u8> {
        let (doc, bin) = self.document(None);
        glb_from(&doc, &bin)
    }

    /// The model as `dir/name.gltf` plus `dir/name.bin`; returns the `.gltf` path.
    pub fn write_gltf(&self, dir: &std::path::Path, name: &str) -> std::path::PathBuf {
        let bin_name = format!("{name}.bin");
        let (doc, bin) = self.document(Some(&bin_name));
        std::fs::create_dir_all(dir).unwrap();
        std::fs::write(dir.join(&bin_name), bin).unwrap();
        let path = dir.join(format!("{name}.gltf"));
        std::fs::write(&path, serde_json::to_vec_pretty(&doc).unwrap()).unwrap();
        path
    }
}

/// A `.glb` file of a glTF JSON document and its binary chunk.
pub fn glb_from(doc: &Value, bin: &[u8]) -> Vec<u8> {
    let mut json = serde_json::to_vec(doc).expect("JSON of plain values");
    while !json.len().is_multiple_of(4) {
        json.push(b' ');
    }
    let total = 12 + 8 + json.len() + 8 + bin.len();
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&(total as u32).to_le_bytes());
    out.extend_from_slice(&(json.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&json);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    out
}

/// A box primitive (indexed, with normals and uvs) of the given half extents, centred on the origin.
pub fn box_primitive(half: [f32; 3], base_color: [f32; 4], texture_png: Option<Vec<u8>>) -> GenPrimitive {
    let mesh = cloudscape::Mesh::cuboid(half);
    let uvs = (0..mesh.positions.len()).map(|i| [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]][i % 4]).collect();
    GenPrimitive {
        positions: mesh.positions,
        normals: Some(mesh.normals),
        uvs: Some(uvs),
        indices: Some(mesh.indices),
        base_color,
        texture_png,
        mode: 4,
    }
}

/// A four-sided pyramid (non-indexed, no normals: the loader computes flat normals).
pub fn pyramid_primitive(half: f32, height: f32, base_color: [f32; 4]) -> GenPrimitive {
    let apex = [0.0, height, 0.0];
    let c = [[-half, 0.0, -half], [half, 0.0, -half], [half, 0.0, half], [-half, 0.0, half]];
    let mut positions = Vec::new();
    for i in 0..4 {
        // Counter-clockwise seen from outside.
        positions.extend([c[(i + 1) % 4], c[i], apex]);
    }
    GenPrimitive { positions, normals: None, uvs: None, indices: None, base_color, texture_png: None, mode: 4 }
}

/// A PNG of a window grid on a concrete wall, sRGB.
pub fn window_texture_png() -> Vec<u8> {
    let (w, h) = (64u32, 64u32);
    let mut img = image::RgbaImage::new(w, h);
    for (x, y, p) in img.enumerate_pixels_mut() {
        let window = (x % 16) >= 4 && (x % 16) < 12 && (y % 16) >= 4 && (y % 16) < 12;
        *p = if window { image::Rgba([40, 60, 90, 255]) } else { image::Rgba([200, 190, 170, 255]) };
    }
    let mut out = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png).expect("PNG encoding in memory");
    out
}

/// A tower about 200 m tall: a base block, a textured shaft, a pyramid roof (no normals,
/// non-indexed) and a mast nested under the roof node; plus a line primitive (skipped).
pub fn tower_model() -> GenModel {
    GenModel {
        primitives: vec![
            box_primitive([40.0, 10.0, 40.0], [0.35, 0.33, 0.3, 1.0], None),
            box_primitive([22.0, 80.0, 22.0], [1.0, 1.0, 1.0, 1.0], Some(window_texture_png())),
            pyramid_primitive(24.0, 30.0, [0.45, 0.12, 0.08, 1.0]),
            box_primitive([1.5, 15.0, 1.5], [0.8, 0.8, 0.8, 1.0], None),
            GenPrimitive {
                positions: vec![[0.0, 0.0, 0.0], [0.0, 10.0, 0.0]],
                normals: None,
                uvs: None,
                indices: None,
                base_color: [1.0; 4],
                texture_png: None,
                mode: 1,
            },
        ],
        nodes: vec![
            GenNode { mesh: None, translation: [0.0, 0.0, 0.0], scale: 1.0, children: vec![1, 2, 3, 5] },
            GenNode { mesh: Some(0), translation: [0.0, 10.0, 0.0], scale: 1.0, children: vec![] },
            GenNode { mesh: Some(1), translation: [0.0, 100.0, 0.0], scale: 1.0, children: vec![] },
            GenNode { mesh: Some(2), translation: [0.0, 180.0, 0.0], scale: 1.0, children: vec![4] },
            GenNode { mesh: Some(3), translation: [0.0, 45.0, 0.0], scale: 1.0, children: vec![] },
            GenNode { mesh: Some(4), translation: [30.0, 0.0, 0.0], scale: 1.0, children: vec![] },
        ],
        roots: vec![0],
    }
}
