//! glTF 2.0 models (`.gltf` with its buffers and images, or `.glb`) as [`Mesh`]es for the
//! [`GBufferPass`](crate::GBufferPass).
//!
//! Read with the `gltf` crate: the default scene's node hierarchy (nested transforms
//! multiplied down the tree), positions, normals (flat normals computed when absent), two
//! texture coordinate sets (`TEXCOORD_0`, `TEXCOORD_1`), vertex colors (`COLOR_0`), indexed and
//! non-indexed triangle lists, strips and fans, and of each material: the base color factor and
//! texture (sRGB), the emissive factor and texture with `KHR_materials_emissive_strength`,
//! `alphaMode` `MASK` with its cutoff, `doubleSided`, and per texture its UV set,
//! `KHR_texture_transform` and sampler (filters, wrapping). What is not drawn (points and lines, normal / occlusion /
//! metallic-roughness textures, `BLEND`, other extensions, a third UV set) is skipped with one
//! warning per feature and file. Every problem with the file is an [`Error::Gltf`] naming it.

use crate::error::{Error, Result};
use crate::gbuffer::{Bounds, Material, Mesh, TextureImage, TextureLookup, TextureWrap};
use glam::Mat4;
use std::path::Path;
use std::sync::Arc;

/// One mesh of a model, placed by its node's world transform.
#[derive(Clone, Debug, PartialEq)]
pub struct ModelPart {
    /// Geometry and material, in the node's space.
    pub mesh: Mesh,
    /// Node-to-model transform (the product of the node's ancestors' transforms and its own).
    pub transform: Mat4,
}

/// A loaded model.
#[derive(Clone, Debug, PartialEq)]
pub struct Model {
    /// The file name, for messages.
    pub name: String,
    /// Every triangle primitive of every mesh node.
    pub parts: Vec<ModelPart>,
    /// What was skipped (unsupported primitive modes), one line each.
    pub warnings: Vec<String>,
}

impl Model {
    /// Bounds of the whole model in model space.
    pub fn bounds(&self) -> Bounds {
        self.parts.iter().fold(Bounds::EMPTY, |b, p| b.union(p.mesh.bounds().transformed(p.transform)))
    }
}

/// The gltf crate's import error, said in the file's terms.
fn import_error(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Io(io) if io.kind() == std::io::ErrorKind::UnexpectedEof => {
            format!("the file is truncated ({io})")
        }
        gltf::Error::Io(io) if io.kind() == std::io::ErrorKind::NotFound => {
            format!("a file it refers to is missing ({io})")
        }
        gltf::Error::Deserialize(d) => format!("malformed JSON: {d}"),
        other => other.to_string(),
    }
}

/// Loads a `.gltf` (with external or embedded buffers and images) or `.glb` file.
pub fn load_gltf(path: impl AsRef<Path>) -> Result<Model> {
    let path = path.as_ref();
    let fail = |message: String| Error::Gltf { path: path.to_path_buf(), message };
    if !path.is_file() {
        return Err(fail("file not found".into()));
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let imported = guard(|| gltf::import(path)).map_err(&fail)?.map_err(|e| fail(import_error(&e)))?;
    convert(name, imported).map_err(fail)
}

/// Loads a model from `.glb` bytes, or `.gltf` JSON whose buffers and images are embedded as
/// data URIs. `name` is used in messages.
pub fn load_gltf_bytes(bytes: &[u8], name: &str) -> Result<Model> {
    let fail = |message: String| Error::Gltf { path: name.into(), message };
    let imported = guard(|| gltf::import_slice(bytes)).map_err(&fail)?.map_err(|e| fail(import_error(&e)))?;
    convert(name.to_string(), imported).map_err(fail)
}

type Imported = (gltf::Document, Vec<gltf::buffer::Data>, Vec<gltf::image::Data>);

/// Runs a parser step, turning a panic inside the `gltf` crate on hostile input into an error.
fn guard<T>(f: impl FnOnce() -> T) -> std::result::Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(f))
        .map_err(|_| "the glTF reader failed on malformed data".to_string())
}

/// The extensions whose effect is drawn.
const SUPPORTED_EXTENSIONS: [&str; 2] = ["KHR_texture_transform", "KHR_materials_emissive_strength"];

fn convert(name: String, (document, buffers, images): Imported) -> std::result::Result<Model, String> {
    let mut model = Model { name, parts: Vec::new(), warnings: Vec::new() };
    for ext in document.extensions_used().filter(|e| !SUPPORTED_EXTENSIONS.contains(e)) {
        model.warnings.push(format!("extension {ext} is not supported; drawn without it"));
    }
    let mut warn = |w: String| {
        log::warn!("{w}");
        model.warnings.push(w);
    };
    let textures: Vec<Arc<TextureImage>> = images
        .iter()
        .enumerate()
        .map(|(i, image)| {
            Arc::new(to_rgba8(image).unwrap_or_else(|| {
                warn(format!(
                    "image {i}: {}x{} {:?} pixels do not decode to its size; drawn white",
                    image.width, image.height, image.format
                ));
                TextureImage { width: 1, height: 1, rgba8: vec![255; 4] }
            }))
        })
        .collect();
    let mut dropped = Vec::new();
    let scene = document.default_scene().or_else(|| document.scenes().next());
    let Some(scene) = scene else {
        return Err("the file has no scene".into());
    };
    let mut stack: Vec<(gltf::Node, Mat4)> = scene.nodes().map(|n| (n, Mat4::IDENTITY)).collect();
    let mut visited = 0usize;
    while let Some((node, parent)) = stack.pop() {
        visited += 1;
        if visited > 1_000_000 {
            return Err("the node hierarchy is cyclic or too large".into());
        }
        let transform = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
        if !transform.is_finite() {
            return Err(format!("node {} has a non-finite transform", node.index()));
        }
        if let Some(mesh) = node.mesh() {
            for primitive in mesh.primitives() {
                let label = format!("mesh {} primitive {}", mesh.index(), primitive.index());
                match read_primitive(&primitive, &buffers, &textures, &label, &mut dropped)? {
                    Some(m) => model.parts.push(ModelPart { mesh: m, transform }),
                    None => {
                        let w = format!("{label}: skipped, mode {:?} is not a triangle mode", primitive.mode());
                        log::warn!("{w}");
                        model.warnings.push(w);
                    }
                }
            }
        }
        stack.extend(node.children().map(|c| (c, transform)));
    }
    // One warning per feature: the first place it was met, and how many more.
    let mut features: Vec<(String, String, usize)> = Vec::new();
    for (feature, place) in dropped {
        match features.iter_mut().find(|(f, ..)| *f == feature) {
            Some((.., more)) => *more += 1,
            None => features.push((feature, place, 0)),
        }
    }
    for (feature, place, more) in features {
        let also = if more > 0 { format!(" (and {more} more)") } else { String::new() };
        let w = format!("{feature} ({place}{also})");
        log::warn!("{w}");
        model.warnings.push(w);
    }
    if model.parts.is_empty() {
        return Err("the scene has no triangle mesh".into());
    }
    Ok(model)
}

fn read_primitive(
    primitive: &gltf::Primitive,
    buffers: &[gltf::buffer::Data],
    textures: &[Arc<TextureImage>],
    label: &str,
    warnings: &mut Vec<(String, String)>,
) -> std::result::Result<Option<Mesh>, String> {
    use gltf::mesh::Mode;
    let mode = primitive.mode();
    if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
        return Ok(None);
    }
    let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
    let positions: Vec<[f32; 3]> = guard(|| reader.read_positions().map(|p| p.collect()))?
        .ok_or_else(|| format!("{label}: no readable POSITION"))?;
    let normals: Option<Vec<[f32; 3]>> = guard(|| reader.read_normals().map(|n| n.collect()))?;
    let uvs: Vec<[f32; 2]> = guard(|| reader.read_tex_coords(0).map(|t| t.into_f32().collect()))?.unwrap_or_default();
    let uvs1: Vec<[f32; 2]> = guard(|| reader.read_tex_coords(1).map(|t| t.into_f32().collect()))?.unwrap_or_default();
    let colors: Vec<[f32; 4]> =
        guard(|| reader.read_colors(0).map(|c| c.into_rgba_f32().collect()))?.unwrap_or_default();
    let raw: Vec<u32> = match guard(|| reader.read_indices().map(|i| i.into_u32().collect()))? {
        Some(i) => i,
        None if primitive.indices().is_some() => return Err(format!("{label}: indices are not readable")),
        None => (0..positions.len() as u32).collect(),
    };
    let indices = match mode {
        Mode::TriangleStrip => (2..raw.len())
            .flat_map(|i| if i % 2 == 0 { [raw[i - 2], raw[i - 1], raw[i]] } else { [raw[i - 1], raw[i - 2], raw[i]] })
            .collect(),
        Mode::TriangleFan => (2..raw.len()).flat_map(|i| [raw[0], raw[i - 1], raw[i]]).collect(),
        _ => raw,
    };
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= positions.len()) {
        return Err(format!("{label}: index {bad} out of range for {} vertices", positions.len()));
    }
    let gltf_material = primitive.material();
    let mut material = read_material(&gltf_material, textures, label, warnings)?;
    // A texture on a UV set the primitive lacks: drawn without the texture.
    for (set, texture) in [
        (material.base_color_uv.tex_coord, &mut material.base_color_texture),
        (material.emissive_uv.tex_coord, &mut material.emissive_texture),
    ] {
        let missing = if set == 0 { uvs.is_empty() } else { uvs1.is_empty() };
        if texture.is_some() && missing {
            warnings.push((
                format!("a texture reads TEXCOORD_{set}, which the primitive lacks; drawn without it"),
                label.into(),
            ));
            *texture = None;
        }
    }
    // The gltf crate does not check that a primitive's attributes have as many elements as
    // POSITION: a short TEXCOORD_0 or NORMAL is an error here, before anything indexes them.
    for (name, n) in [("TEXCOORD_0", uvs.len()), ("TEXCOORD_1", uvs1.len()), ("COLOR_0", colors.len())] {
        if n != 0 && n != positions.len() {
            return Err(format!("{label}: {name} has {n} elements for {} positions", positions.len()));
        }
    }
    if let Some(n) = normals.as_ref().filter(|n| n.len() != positions.len()) {
        return Err(format!("{label}: NORMAL has {} elements for {} positions", n.len(), positions.len()));
    }
    let needs_flat = normals.is_none();
    let mut mesh = Mesh {
        name: label.to_string(),
        normals: normals.unwrap_or_else(|| vec![[0.0, 1.0, 0.0]; positions.len()]),
        positions,
        uvs,
        uvs1,
        colors,
        indices,
        material,
    };
    // Validated before the flat normals, which index every attribute.
    mesh.validate().map_err(|e| e.to_string())?;
    if needs_flat {
        mesh.compute_flat_normals();
    }
    Ok(Some(mesh))
}

/// A material as far as the G-buffer draws it; what it does not draw goes to `warnings` as
/// (feature, where).
fn read_material(
    m: &gltf::Material,
    textures: &[Arc<TextureImage>],
    label: &str,
    warnings: &mut Vec<(String, String)>,
) -> std::result::Result<Material, String> {
    let place = match m.index() {
        Some(i) => format!("material {i}, {label}"),
        None => label.to_string(),
    };
    let mut warn = |feature: &str| warnings.push((feature.to_string(), place.clone()));
    let pbr = m.pbr_metallic_roughness();
    let mut material =
        Material { base_color: pbr.base_color_factor(), double_sided: m.double_sided(), ..Material::default() };
    // A texture's image and how it is looked up (its UV set, KHR_texture_transform).
    let mut texture = |info: gltf::texture::Info| -> std::result::Result<_, String> {
        let index = info.texture().source().index();
        let image = textures.get(index).cloned().ok_or_else(|| format!("{label}: image {index} is missing"))?;
        let mut uv = TextureLookup { tex_coord: info.tex_coord(), ..Default::default() };
        let sampler = info.texture().sampler();
        use gltf::texture::{MagFilter, MinFilter, WrappingMode};
        uv.mag_nearest = sampler.mag_filter() == Some(MagFilter::Nearest);
        uv.min_nearest = matches!(
            sampler.min_filter(),
            Some(MinFilter::Nearest | MinFilter::NearestMipmapNearest | MinFilter::NearestMipmapLinear)
        );
        let wrap = |w| match w {
            WrappingMode::Repeat => TextureWrap::Repeat,
            WrappingMode::ClampToEdge => TextureWrap::ClampToEdge,
            WrappingMode::MirroredRepeat => TextureWrap::MirroredRepeat,
        };
        uv.wrap = [wrap(sampler.wrap_s()), wrap(sampler.wrap_t())];
        if let Some(t) = info.texture_transform() {
            uv.offset = t.offset();
            uv.rotation = t.rotation();
            uv.scale = t.scale();
            uv.tex_coord = t.tex_coord().unwrap_or(uv.tex_coord);
        }
        if uv.tex_coord > 1 {
            warn(&format!("TEXCOORD_{} is not read; the texture uses TEXCOORD_0", uv.tex_coord));
            uv.tex_coord = 0;
        }
        Ok((image, uv))
    };
    if let Some(info) = pbr.base_color_texture() {
        let (image, uv) = texture(info)?;
        material.base_color_texture = Some(image);
        material.base_color_uv = uv;
    }
    let strength = m.emissive_strength().unwrap_or(1.0);
    material.emissive = m.emissive_factor().map(|e| e * strength);
    if let Some(info) = m.emissive_texture() {
        let (image, uv) = texture(info)?;
        material.emissive_texture = Some(image);
        material.emissive_uv = uv;
    }
    match m.alpha_mode() {
        gltf::material::AlphaMode::Opaque => {}
        gltf::material::AlphaMode::Mask => {
            material.alpha_cutoff = Some(m.alpha_cutoff().unwrap_or(0.5).clamp(0.0, 1.0))
        }
        gltf::material::AlphaMode::Blend => {
            warn("alphaMode BLEND is not supported (the G-buffer is opaque); drawn opaque")
        }
    }
    if m.normal_texture().is_some() {
        warn("normal textures are not supported; drawn with the vertex normals");
    }
    if m.occlusion_texture().is_some() {
        warn("occlusion textures are not supported; drawn without");
    }
    if pbr.metallic_roughness_texture().is_some() {
        warn("metallic-roughness textures are not drawn (surfaces are Lambertian)");
    }
    if material.emissive.iter().any(|e| !e.is_finite() || *e < 0.0) {
        return Err(format!("{place}: emissive {:?} is not finite and >= 0", material.emissive));
    }
    Ok(material)
}

/// The image as RGBA8, or `None` when its pixels do not decode to its size.
fn to_rgba8(image: &gltf::image::Data) -> Option<TextureImage> {
    use gltf::image::Format;
    let n = (image.width * image.height) as usize;
    let px = &image.pixels;
    let rgba8: Vec<u8> = match image.format {
        Format::R8G8B8A8 => px.clone(),
        Format::R8G8B8 => px.chunks_exact(3).flat_map(|c| [c[0], c[1], c[2], 255]).collect(),
        Format::R8G8 => px.chunks_exact(2).flat_map(|c| [c[0], c[1], 0, 255]).collect(),
        Format::R8 => px.iter().flat_map(|&c| [c, c, c, 255]).collect(),
        // 16-bit and float images: keep the high byte of each channel / clamp.
        Format::R16G16B16A16 => px.chunks_exact(8).flat_map(|c| [c[1], c[3], c[5], c[7]]).collect(),
        Format::R16G16B16 => px.chunks_exact(6).flat_map(|c| [c[1], c[3], c[5], 255]).collect(),
        Format::R16G16 => px.chunks_exact(4).flat_map(|c| [c[1], c[3], 0, 255]).collect(),
        Format::R16 => px.chunks_exact(2).flat_map(|c| [c[1], c[1], c[1], 255]).collect(),
        Format::R32G32B32FLOAT | Format::R32G32B32A32FLOAT => {
            let ch = if image.format == Format::R32G32B32FLOAT { 3 } else { 4 };
            px.chunks_exact(4 * ch)
                .flat_map(|c| {
                    let f = |k: usize| {
                        let v = f32::from_le_bytes([c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]]);
                        (crate::tonemap::srgb_encode(v.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8
                    };
                    [f(0), f(1), f(2), 255]
                })
                .collect()
        }
    };
    if rgba8.len() != n * 4 {
        // A decoder mismatch: the caller warns and draws white rather than read out of bounds.
        return None;
    }
    Some(TextureImage { width: image.width, height: image.height, rgba8 })
}
