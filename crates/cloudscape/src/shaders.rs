//! The WGSL sources of every pass.
//!
//! The files live in the repository's `shaders/` folder. WGSL has no `#include`, so each pass's
//! module is the concatenation of the shared files it needs and its own file; the functions
//! here return those composed sources (the naga validation test checks each one).

/// Shared math: ray-box intersection, hashing, phase function, fullscreen triangle.
pub const COMMON: &str = include_str!("../../../shaders/common.wgsl");
/// Simplex noise with gradient, fBm, Worley and curl noise.
pub const NOISE: &str = include_str!("../../../shaders/noise.wgsl");
/// The DensityPass compute shader (needs COMMON and NOISE).
pub const DENSITY: &str = include_str!("../../../shaders/density.wgsl");
/// The GBufferPass vertex and fragment shaders (standalone).
pub const GBUFFER: &str = include_str!("../../../shaders/gbuffer.wgsl");
/// The CloudPass fullscreen ray-march (needs COMMON).
pub const CLOUD: &str = include_str!("../../../shaders/cloud.wgsl");
/// The CloudPass light volume and empty-space grid (needs COMMON).
pub const CLOUD_VOLUME: &str = include_str!("../../../shaders/cloud_volume.wgsl");
/// The tonemap pass (needs COMMON).
pub const TONEMAP: &str = include_str!("../../../shaders/tonemap.wgsl");

/// The TerrainPass compute shader (needs COMMON and NOISE).
pub const TERRAIN: &str = include_str!("../../../shaders/terrain.wgsl");

/// Every shader file by name, as it is on disk (for tests and tools).
pub const FILES: &[(&str, &str)] = &[
    ("common.wgsl", COMMON),
    ("noise.wgsl", NOISE),
    ("density.wgsl", DENSITY),
    ("gbuffer.wgsl", GBUFFER),
    ("cloud.wgsl", CLOUD),
    ("cloud_volume.wgsl", CLOUD_VOLUME),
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
    [COMMON, CLOUD].join("\n")
}

/// The complete module of the CloudPass volume preprocessing.
pub fn cloud_volume_module() -> String {
    [COMMON, CLOUD_VOLUME].join("\n")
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
pub fn modules() -> Vec<(&'static str, String)> {
    vec![
        ("density", density_module()),
        ("gbuffer", gbuffer_module()),
        ("cloud", cloud_module()),
        ("cloud_volume", cloud_volume_module()),
        ("tonemap", tonemap_module()),
        ("terrain", terrain_module()),
    ]
}
