//! # Cloudscape
//!
//! Real-time volumetric clouds for [wgpu]: three GPU passes written in WGSL, each usable on
//! its own inside any wgpu application.
//!
//! - [`DensityPass`] — a compute shader that writes the cloud density into a 3D texture
//!   (simplex and Worley fBm, 2D coverage, cloud-type height profiles, curl-distorted detail).
//! - [`GBufferPass`] — rasterizes solid meshes into albedo, normal and depth targets.
//! - [`CloudPass`] — ray-marches the volume from the camera, marches toward each light,
//!   applies Beer's law and a Henyey-Greenstein phase, and composites over the G-buffer (or
//!   the host's own color and depth) and the sky, into a linear HDR target.
//! - [`TonemapPass`] — maps the HDR output to an sRGB display target.
//! - [`ShadowPass`] — the sun's shadow map of the solids (shadows on solids, cut light shafts).
//! - [`TerrainPass`] — a compute shader that generates a heightfield terrain mesh.
//! - [`load_gltf`] — glTF models as meshes for the G-buffer.
//!
//! Speed: every acceleration of the cloud march is a [`QualityParams`] switch (light volume,
//! empty-space skipping, reduced resolution with depth-aware upsampling, temporal reprojection;
//! see [`cloud`]), [`QualityLevel`] gives complete settings from Low to Ultra, and a
//! [`Governor`] adapts resolution, temporal subset and steps to a frame-time budget. Animated
//! presets ([`AnimationParams`]) move with [`Renderer::set_time`].
//!
//! [`Renderer`] wires them together for a [`Preset`]. The host owns the `Device` and `Queue`;
//! every pass follows the same shape: `new(device, &Descriptor)`, `resize`, `prepare(queue,
//! &params)` and `record` into the caller's encoder. Creation options (sizes, formats) are
//! apart from per-frame parameters.
//!
//! ## Conventions
//! - **Axes:** right-handed, **+Y up**. Camera matrices follow glam's `camera::rh::view::look_at_mat4`
//!   and `camera::rh::proj::directx::perspective` (view space looks down -Z; clip depth 0..1). Light directions point from
//!   the scene *toward* the light.
//! - **Units:** distances and the cloud domain in **meters**. `cloud_absorption` and
//!   `light_absorption` are extinction coefficients **per meter at density 1**; density is
//!   dimensionless (`density_max` at the cores). Noise frequencies count features across the
//!   domain's larger horizontal side.
//! - **Color:** every color parameter and the HDR output are **linear** Rec.709 radiance. EXR
//!   files hold these linear values, untonemapped and unexposed. PNGs are tonemapped
//!   (exposure, ACES fit, sRGB; see [`tonemap`]).
//! - **Presets:** the [`Preset`] (RON file) is the source of truth for every parameter.
//!
//! ## Errors
//! Construction and parameter calls return [`Result`]. Bad input (NaN or out-of-range values,
//! volumes over the device limit, 0x0 sizes, malformed presets or meshes) is an [`Error`],
//! never a panic; wgpu validation errors raised by Cloudscape's calls are captured in error
//! scopes and returned as [`Error::Wgpu`].
//!
//! [wgpu]: https://wgpu.rs

#![warn(missing_docs)]

pub mod atmosphere;
pub mod blue_noise;
pub mod builtin;
pub mod cloud;
pub mod density;
pub mod error;
pub mod gbuffer;
pub mod governor;
pub mod gpu;
pub mod grid;
pub mod image_io;
pub mod model;
mod noise;
pub mod preset;
pub mod renderer;
pub mod shaders;
pub mod shadow;
pub mod terrain;
pub mod tonemap;

pub use atmosphere::Sky;
pub use builtin::{builtin_preset, builtin_presets};
pub use cloud::{
    CloudDescriptor, CloudParams, CloudPass, CloudStage, CloudSurface, CloudTimestamps, DebugView, ShadowParams,
    HDR_FORMAT,
};
pub use density::{DensityDescriptor, DensityPass, DENSITY_FORMAT};
pub use error::{Error, Result};
pub use gbuffer::{Bounds, GBufferDescriptor, GBufferPass, Material, Mesh, MeshId, MeshInstance, TextureImage};
pub use governor::Governor;
pub use gpu::HeadlessGpu;
pub use grid::DensityGrid;
pub use image_io::LinearImage;
pub use model::{load_gltf, load_gltf_bytes, Model, ModelPart};
pub use preset::{
    AnimationParams, AtmosphereParams, CameraParams, DensityParams, Domain, Light, LightKind, LightingMode,
    LightingParams, ModelParams, MultipleScattering, OutputParams, Preset, Primitive, QualityLevel, QualityParams,
    SceneParams, Shape, SkyModel, SkyParams, Sun, TerrainParams, MAX_LIGHTS, PRESET_VERSION,
};
pub use renderer::{density_at_time, FrameTimings, Renderer, RendererDescriptor, LDR_FORMAT};
pub use shadow::{ShadowDescriptor, ShadowPass};
pub use terrain::{TerrainDescriptor, TerrainPass};
pub use tonemap::{TonemapDescriptor, TonemapPass};
