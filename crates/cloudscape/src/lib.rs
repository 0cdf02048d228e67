//! # Cloudscape
//!
//! Real-time volumetric clouds for [wgpu]: six GPU passes written in WGSL, each usable on its
//! own inside any wgpu application.
//!
//! - [`DensityPass`] — a compute shader that writes the cloud density into a 3D texture
//!   (simplex and Worley fBm, 2D coverage, cloud-type height profiles, curl-distorted detail).
//! - [`GBufferPass`] — rasterizes solid meshes into albedo, normal and depth targets.
//! - [`CloudPass`] — ray-marches the volume from the camera, marches toward each light,
//!   applies Beer's law and a Henyey-Greenstein phase, and composites over the G-buffer (or
//!   the host's own color and depth) and the sky, into a linear HDR target.
//! - [`TonemapPass`] — maps the HDR output to an sRGB display target (or let the
//!   [`CloudPass`] write the display image in its composite: [`CloudDescriptor::display_format`]).
//! - [`ShadowPass`] — the sun's shadow map of the solids (shadows on solids, cut light shafts).
//! - [`TerrainPass`] — a compute shader that generates a heightfield terrain mesh.
//!
//! and [`load_gltf`], glTF models as meshes for the G-buffer.
//!
//! Speed: every acceleration of the cloud march is a [`QualityParams`] switch, each tested
//! against the exact reference mode ([`QualityParams::reference`]): the **light volume**
//! (optical depth toward the first four directional lights, precomputed after each density or
//! light change), **empty-space skipping** (a max-density grid of 8³-voxel cells; lossless),
//! **reduced resolution** with depth-aware upsampling, and **temporal reprojection** (one pixel
//! of each 2×2 or 4×4 block per frame, in Bayer order). The march and composite pipelines are
//! specialized with WGSL override constants for the features a frame uses: software
//! rasterizers run both sides of a branch, so code behind a runtime switch would still cost.
//! [`QualityLevel`] gives complete settings from Low to Ultra, and a [`Governor`] adapts
//! resolution, temporal subset and steps to a frame-time budget. Animated presets
//! ([`AnimationParams`]) move with [`Renderer::set_time`].
//!
//! [`Renderer`] wires them together for a [`Preset`]. The host owns the `Device` and `Queue`;
//! every pass, and the `Renderer`, follows the same shape: `new(device, &Descriptor)`,
//! `resize`, `prepare(queue, &params)` and `record` into the caller's encoder. Creation options
//! (sizes, formats) are apart from per-frame parameters. Every parameter is declared once
//! ([`param`]), with its default, range, unit and doc.
//!
//! ## Sources
//! The design follows a student report, P. Telo, *Real-time Volumetric Cloud Rendering*
//! (project report, IGR202, Télécom Paris; supervised by A. D. Parakkat and K. Um), which
//! follows A. Schneider, *The Real-time Volumetric Cloudscapes of Horizon Zero Dawn*
//! (SIGGRAPH 2015 Advances in Real-Time Rendering). "The report" in these docs and in the
//! shaders means Telo's report. Other sources are cited where they are used: Hillaire 2016
//! (energy-conserving integration) and 2020 (sky), Wrenninge 2013 (multiple-scattering
//! octaves), Karis 2014 (temporal reprojection).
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
//!   (exposure, ACES fit, sRGB; see [`tonemap_pixel`]).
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

// The README's embedding snippet, compiled (not run) as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
struct ReadmeDoctests;

mod atmosphere;
mod blue_noise;
mod builtin;
mod cloud;
mod density;
mod error;
mod gbuffer;
mod governor;
mod gpu;
mod grid;
mod image_io;
mod layer_noise;
mod model;
mod noise;
mod preset;
mod renderer;
mod shaders;
mod shadow;
mod terrain;
mod tonemap;
mod vdb;

pub use atmosphere::{sky_direction, AtmosphereTables, Sky};
pub use builtin::{builtin_preset, builtin_presets, BUILTIN_KEYS};
pub use cloud::weather_map_uv;
pub use cloud::{
    bayer_offset, CloudDescriptor, CloudParams, CloudPass, CloudStage, CloudSurface, CloudTimestamps, DebugView,
    ShadowParams, HDR_FORMAT,
};
pub use density::{load_weather_map, weather_map_from_rgba8, DensityDescriptor, DensityPass, DENSITY_FORMAT};
pub use error::{Error, Result};
pub use gbuffer::{
    Bounds, GBufferDescriptor, GBufferPass, Material, Mesh, MeshId, MeshInstance, TextureImage, TextureLookup,
    TextureWrap, ALBEDO_FORMAT, DEPTH_FORMAT, NORMAL_FORMAT, VERTEX_STRIDE,
};
pub use governor::{Governor, Rung, INTERACTIVE_LIGHT_VOLUME_TEXELS, LADDER as GOVERNOR_LADDER};
#[cfg(feature = "fault-injection")]
pub use gpu::fault;
pub use gpu::{block_on, f16_to_f32, map_read, read_buffer, read_rgba16f, read_texture, HeadlessGpu};
pub use grid::DensityGrid;
pub use image_io::{write_png, LinearImage};
pub use layer_noise::NoiseTextures;
pub use model::{load_gltf, load_gltf_bytes, Model, ModelPart};
pub use preset::param;
pub use preset::{
    normalize, sun, AnimationParams, AtmosphereParams, CameraParams, DensityParams, Domain, Layer, LayerParams, Light,
    LightKind, LightingMode, LightingParams, ModelParams, MultipleScattering, MultipleScatteringModel, OctaveScales,
    OutputParams, Preset, Primitive, QualityLevel, QualityParams, SceneParams, Shape, SkyModel, SkyParams, Sun,
    TerrainParams, MAX_LAYERS, MAX_LIGHTS, PRESET_VERSION, STILL_SAMPLES,
};
pub use renderer::{density_at_time, FrameTimings, Renderer, RendererDescriptor, LDR_FORMAT};
pub use shadow::{ShadowDescriptor, ShadowPass};
pub use terrain::{TerrainDescriptor, TerrainPass};
pub use tonemap::{tonemap_image, tonemap_pixel, TonemapDescriptor, TonemapPass};
