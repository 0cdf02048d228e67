//! The WGSL sources of every pass.
//!
//! The files live in the repository's `shaders/` folder. WGSL has no `#include`, so each pass's
//! module is the concatenation of the shared files it needs and its own file; the functions
//! here return those composed sources (the naga validation test checks each one).

/// Shared math: ray-box intersection, hashing, phase function, fullscreen triangle.
pub const COMMON: &str = include_str!("../shaders/common.wgsl");
/// Simplex noise with gradient, fBm, Worley and curl noise.
pub const NOISE: &str = include_str!("../shaders/noise.wgsl");
/// The DensityPass compute shader (needs COMMON and NOISE).
pub const DENSITY: &str = include_str!("../shaders/density.wgsl");
/// The GBufferPass vertex and fragment shaders (standalone).
pub const GBUFFER: &str = include_str!("../shaders/gbuffer.wgsl");
/// The CloudPass's uniforms, switches, group-0 bindings and shared helpers (needs COMMON).
pub const CLOUD: &str = include_str!("../shaders/cloud.wgsl");
/// The cloud layers' density, light march and bindings (needs COMMON).
pub const CLOUD_LAYER: &str = include_str!("../shaders/cloud_layer.wgsl");
/// The cloud layers' ground-shadow map (needs COMMON, CLOUD_LAYER).
pub const LAYER_SHADOW: &str = include_str!("../shaders/layer_shadow.wgsl");
/// The cloud layers' tiling noise bake (needs COMMON).
pub const LAYER_NOISE: &str = include_str!("../shaders/layer_noise.wgsl");
/// The CloudPass's lights, sky, phase and multiple-scattering model (needs COMMON, CLOUD).
pub const CLOUD_LIGHT: &str = include_str!("../shaders/cloud_light.wgsl");
/// The CloudPass's view-ray march and `fs_march` (needs COMMON, CLOUD, CLOUD_LIGHT).
pub const CLOUD_MARCH: &str = include_str!("../shaders/cloud_march.wgsl");
/// The CloudPass's `fs_resolve` and `fs_composite` (needs COMMON, CLOUD, CLOUD_LIGHT).
pub const CLOUD_COMPOSITE: &str = include_str!("../shaders/cloud_composite.wgsl");
/// The box domain's light march to the domain's boundary (needs COMMON and the includer's
/// `density_at`).
pub const BOX_LIGHT: &str = include_str!("../shaders/box_light.wgsl");
/// The CloudPass light volume and empty-space grid (needs COMMON, BOX_LIGHT).
pub const CLOUD_VOLUME: &str = include_str!("../shaders/cloud_volume.wgsl");
/// The CloudPass multiple scattering by flux-limited diffusion (needs COMMON, BOX_LIGHT).
pub const CLOUD_DIFFUSION: &str = include_str!("../shaders/cloud_diffusion.wgsl");
/// The tonemap pass (needs COMMON).
pub const TONEMAP: &str = include_str!("../shaders/tonemap.wgsl");

/// The TerrainPass compute shader (needs COMMON and NOISE).
pub const TERRAIN: &str = include_str!("../shaders/terrain.wgsl");

/// Every shader file by name, as it is on disk (for the tests).
#[cfg(test)]
pub const FILES: &[(&str, &str)] = &[
    ("common.wgsl", COMMON),
    ("noise.wgsl", NOISE),
    ("density.wgsl", DENSITY),
    ("gbuffer.wgsl", GBUFFER),
    ("cloud.wgsl", CLOUD),
    ("cloud_layer.wgsl", CLOUD_LAYER),
    ("layer_shadow.wgsl", LAYER_SHADOW),
    ("layer_noise.wgsl", LAYER_NOISE),
    ("cloud_light.wgsl", CLOUD_LIGHT),
    ("cloud_march.wgsl", CLOUD_MARCH),
    ("cloud_composite.wgsl", CLOUD_COMPOSITE),
    ("box_light.wgsl", BOX_LIGHT),
    ("cloud_volume.wgsl", CLOUD_VOLUME),
    ("cloud_diffusion.wgsl", CLOUD_DIFFUSION),
    ("tonemap.wgsl", TONEMAP),
    ("terrain.wgsl", TERRAIN),
];

/// The complete module of the DensityPass.
pub fn density_module() -> String {
    [COMMON, NOISE, DENSITY].join("\n")
}

/// The complete module of the GBufferPass.
pub fn gbuffer_module() -> String {
    GBUFFER.to_string()
}

/// The complete module of the CloudPass.
pub fn cloud_module() -> String {
    [COMMON, CLOUD, CLOUD_LAYER, CLOUD_LIGHT, CLOUD_MARCH, CLOUD_COMPOSITE].join("\n")
}

/// The complete module of the cloud layers' ground-shadow map.
pub fn layer_shadow_module() -> String {
    [COMMON, CLOUD_LAYER, LAYER_SHADOW].join("\n")
}

/// The complete module of the layer noise bake.
pub fn layer_noise_module() -> String {
    [COMMON, LAYER_NOISE].join("\n")
}

/// The complete module of the CloudPass volume preprocessing.
pub fn cloud_volume_module() -> String {
    [COMMON, BOX_LIGHT, CLOUD_VOLUME].join("\n")
}

/// The complete module of the CloudPass diffusion solve.
pub fn cloud_diffusion_module() -> String {
    [COMMON, BOX_LIGHT, CLOUD_DIFFUSION].join("\n")
}

/// The complete module of the TonemapPass.
pub fn tonemap_module() -> String {
    [COMMON, TONEMAP].join("\n")
}

/// The complete module of the TerrainPass.
pub fn terrain_module() -> String {
    [COMMON, NOISE, TERRAIN].join("\n")
}

/// Every composed pass module by name.
#[cfg(test)]
pub fn modules() -> Vec<(&'static str, String)> {
    vec![
        ("density", density_module()),
        ("gbuffer", gbuffer_module()),
        ("cloud", cloud_module()),
        ("cloud_volume", cloud_volume_module()),
        ("cloud_diffusion", cloud_diffusion_module()),
        ("layer_shadow", layer_shadow_module()),
        ("layer_noise", layer_noise_module()),
        ("tonemap", tonemap_module()),
        ("terrain", terrain_module()),
    ]
}

/// Non-GPU checks of the WGSL: every file parses and validates with naga (shared files with the
/// files they need prepended, exactly as the passes compose them), and every uniform struct has
/// the same size and member offsets in Rust and in WGSL.
#[cfg(test)]
mod tests {
    use super::*;

    fn validate(name: &str, source: &str) -> naga::Module {
        let module = naga::front::wgsl::parse_str(source)
            .unwrap_or_else(|e| panic!("{name}: parse error:\n{}", e.emit_to_string(source)));
        naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default())
            .validate(&module)
            .unwrap_or_else(|e| panic!("{name}: validation error:\n{}", e.emit_to_string(source)));
        module
    }

    #[test]
    fn every_shader_file_validates() {
        // Shared libraries: common stands alone; noise needs common.
        validate("common.wgsl", COMMON);
        validate("common.wgsl + noise.wgsl", &[COMMON, NOISE].join("\n"));
        for (name, source) in modules() {
            validate(name, &source);
        }
        // Every file on disk is one of the embedded ones (no stray, unvalidated shader).
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
        let mut seen = 0;
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "wgsl") {
                let file = path.file_name().unwrap().to_str().unwrap().to_string();
                let on_disk = std::fs::read_to_string(&path).unwrap();
                let embedded =
                    FILES.iter().find(|(n, _)| *n == file).unwrap_or_else(|| panic!("{file} is not embedded"));
                assert_eq!(embedded.1, on_disk, "{file} differs from the embedded copy (rebuild)");
                seen += 1;
            }
        }
        assert_eq!(seen, FILES.len(), "a shader file is embedded but not on disk");
    }

    #[test]
    fn a_broken_shader_is_reported_not_accepted() {
        // The validation above can fail: a type error must be caught.
        let broken = format!("{COMMON}\nfn bad() -> f32 {{ return vec3<f32>(1.0); }}");
        let module = naga::front::wgsl::parse_str(&broken).unwrap();
        let result =
            naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default())
                .validate(&module);
        assert!(result.is_err());
    }

    /// Compares a Rust uniform struct (its size and `MEMBERS`) with its WGSL twin: the same
    /// members in the same order at the same offsets. Padding (`_`-prefixed) may differ in name.
    fn check_layout(module: &naga::Module, name: &str, size: usize, members: &[(&str, usize)]) {
        let ty = module
            .types
            .iter()
            .find(|(_, t)| t.name.as_deref() == Some(name))
            .unwrap_or_else(|| panic!("no WGSL struct {name}"));
        let naga::TypeInner::Struct { members: wgsl, span } = &ty.1.inner else { panic!("{name} is not a struct") };
        assert_eq!(size as u32, *span, "size of {name} in Rust vs WGSL");
        let real = |n: &str| !n.starts_with('_');
        let rust: Vec<(String, u32)> =
            members.iter().filter(|(n, _)| real(n)).map(|(n, o)| (n.to_string(), *o as u32)).collect();
        let wgsl: Vec<(String, u32)> =
            wgsl.iter().map(|m| (m.name.clone().unwrap_or_default(), m.offset)).filter(|(n, _)| real(n)).collect();
        assert_eq!(rust, wgsl, "members and offsets of {name}: Rust (left) vs WGSL (right)");
    }

    macro_rules! layout {
        ($module:expr, $($rust:ty),* $(,)?) => {
            $( check_layout(&$module, stringify!($rust), std::mem::size_of::<$rust>(), <$rust>::MEMBERS); )*
        };
    }

    #[test]
    fn uniform_structs_match_their_wgsl_twins() {
        use crate::cloud::{CloudUniforms, DiffusionUniforms, GpuLayer, GpuLight, LayerUniforms, VolumeUniforms};
        use crate::density::{ChunkUniforms, DensityUniforms};
        use crate::gbuffer::{CameraUniforms, InstanceUniforms, MaterialUniforms};
        use crate::layer_noise::NoiseUniforms;
        use crate::terrain::TerrainUniforms;
        use crate::tonemap::TonemapUniforms;
        layout!(validate("density", &density_module()), DensityUniforms, ChunkUniforms);
        layout!(validate("cloud", &cloud_module()), GpuLight, CloudUniforms, GpuLayer, LayerUniforms);
        layout!(validate("layer_shadow", &layer_shadow_module()), GpuLayer, LayerUniforms);
        layout!(validate("layer_noise", &layer_noise_module()), NoiseUniforms);
        layout!(validate("cloud_volume", &cloud_volume_module()), VolumeUniforms);
        layout!(validate("cloud_diffusion", &cloud_diffusion_module()), DiffusionUniforms);
        layout!(validate("gbuffer", &gbuffer_module()), CameraUniforms, InstanceUniforms, MaterialUniforms);
        layout!(validate("terrain", &terrain_module()), TerrainUniforms);
        layout!(validate("tonemap", &tonemap_module()), TonemapUniforms);
    }

    #[test]
    fn a_layout_mismatch_is_caught() {
        // The comparison can fail: a member missing from the Rust list, or moved.
        let module = validate("density", &density_module());
        let missing =
            std::panic::catch_unwind(|| check_layout(&module, "ChunkUniforms", 16, &[("z_begin", 0), ("z_end", 4)]));
        assert!(missing.is_err());
        let moved = std::panic::catch_unwind(|| {
            check_layout(&module, "ChunkUniforms", 16, &[("z_begin", 0), ("capacity", 4), ("z_end", 8)])
        });
        assert!(moved.is_err());
    }
}
