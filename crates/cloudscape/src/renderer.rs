//! `Renderer`: every pass (density, terrain, G-buffer, shadow map, clouds with the tonemap
//! fused into their composite) wired together for a [`Preset`], with GPU timings, in the passes' own shape: `prepare(queue)`,
//! `record(encoder)` into the host's encoder, and `read_timings()` after the host's submit,
//! which never waits; `render()` does all three and waits. The still renderer, the tests and the editor use it; an embedding app can use it
//! too, or drive the passes one by one (see `examples/embed.rs`).

use crate::cloud::{CloudDescriptor, CloudParams, CloudPass, CloudSurface, CloudTimestamps, DebugView, ShadowParams};
use crate::density::{load_weather_map, DensityDescriptor, DensityPass};
use crate::error::{Error, Result};
use crate::gbuffer::{GBufferDescriptor, GBufferPass, Material, Mesh, MeshId, MeshInstance};
use crate::gpu::{catch, read_rgba16f, read_texture, render_target, wait_for_gpu, TwoStepResize};
use crate::image_io::LinearImage;
use crate::preset::{Preset, SceneParams, Shape};
use crate::shadow::{ShadowDescriptor, ShadowPass};
use crate::terrain::{TerrainDescriptor, TerrainPass};
use glam::{Mat4, Vec3};

/// Default format of the renderer's display output.
pub const LDR_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8UnormSrgb;

/// Frames [`Renderer::render_converged`] submits between waits for the GPU.
const HISTORY_FRAMES_IN_FLIGHT: u32 = 8;

/// Creation options of a [`Renderer`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RendererDescriptor {
    /// Output width in pixels.
    pub width: u32,
    /// Output height in pixels.
    pub height: u32,
    /// Format of the tonemapped display output: [`LDR_FORMAT`] by default; `Rgba8Unorm` holds
    /// the same sRGB-encoded bytes (what egui's `register_native_texture` wants).
    pub display_format: wgpu::TextureFormat,
}

impl RendererDescriptor {
    /// An output of `width` x `height` in the default display format.
    pub fn new(width: u32, height: u32) -> Self {
        Self { width, height, display_format: LDR_FORMAT }
    }
}

/// GPU time per pass of one frame (from timestamp queries; `None` when the device has no
/// `TIMESTAMP_QUERY`, or when the pass did not run) and the CPU wall time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FrameTimings {
    /// Density generation (only on frames that regenerate the volume).
    pub density_ms: Option<f64>,
    /// G-buffer rasterization.
    pub gbuffer_ms: Option<f64>,
    /// The sun's shadow map of the solids.
    pub shadow_ms: Option<f64>,
    /// Cloud ray march (at the cloud-buffer resolution).
    pub clouds_ms: Option<f64>,
    /// Temporal resolve, depth-aware upscale, composition over the surfaces and the display
    /// mapping (the tonemap, which the composite applies as it writes the display output:
    /// [`CloudDescriptor::display_format`](crate::CloudDescriptor::display_format)).
    pub upscale_ms: Option<f64>,
    /// Wall time of `render`, from recording to the GPU finishing.
    pub cpu_ms: f64,
}

/// The timestamp slots of a frame: pass `slot` writes its begin at query `2 * slot` and its
/// end at `2 * slot + 1`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Slot {
    Density = 0,
    GBuffer = 1,
    March = 2,
    Shadow = 3,
    Upscale = 4,
}

impl Slot {
    const COUNT: u32 = 5;

    fn begin(self) -> u32 {
        2 * self as u32
    }

    fn end(self) -> u32 {
        2 * self as u32 + 1
    }
}

const QUERY_COUNT: u32 = 2 * Slot::COUNT;
/// Frames whose timestamps may be in flight at once (a ring of readback buffers).
const READBACKS: usize = 3;

/// Where a readback buffer of the ring is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ReadState {
    /// Free for the next frame.
    Idle,
    /// Recorded into an encoder; the host submits it.
    Recorded,
    /// Submitted and asked to map.
    Mapping,
}

/// One frame's timestamps on their way back.
struct Readback {
    buffer: wgpu::Buffer,
    state: ReadState,
    /// Set by the map callback.
    mapped: std::sync::Arc<std::sync::Mutex<Option<std::result::Result<(), wgpu::BufferAsyncError>>>>,
    /// What the frame ran: density regenerated, shadow map drawn.
    density: bool,
    shadow: bool,
    /// CPU time of `prepare` + `record`, milliseconds.
    cpu_ms: f64,
    /// Which frame (counted by `record`) the timestamps are of.
    frame: u64,
}

struct Timer {
    queries: wgpu::QuerySet,
    resolve: wgpu::Buffer,
    ring: Vec<Readback>,
    period_ns: f64,
    /// Frames recorded so far.
    frames: u64,
    /// The frame of the newest timings read back.
    newest: Option<u64>,
}

/// What [`Renderer::prepare`] decided for [`Renderer::record`].
#[derive(Clone, Copy, Debug, Default)]
struct FramePlan {
    /// Record a density pass: on the back volume (`true`) or the shown one.
    density: Option<bool>,
    /// `prepare` ran since the last `record`.
    prepared: bool,
    start: Option<std::time::Instant>,
}

/// The full frame: DensityPass -> GBufferPass -> CloudPass (its composite also writes the
/// display output, with the TonemapPass's mapping).
pub struct Renderer {
    density: DensityPass,
    gbuffer: GBufferPass,
    shadow: Option<ShadowPass>,
    terrain: Option<TerrainPass>,
    clouds: CloudPass,
    ldr: wgpu::Texture,
    ldr_view: wgpu::TextureView,
    preset: Preset,
    density_dirty: bool,
    debug_view: DebugView,
    /// Every frame marches every pixel ([`set_march_every_pixel`](Self::set_march_every_pixel),
    /// and inside [`render_converged`](Self::render_converged)).
    march_every_pixel: bool,
    timer: Option<Timer>,
    _weather: Option<wgpu::Texture>,
    /// glTF files already read, by path: scene edits (a ground color, a model's transform)
    /// rebuild the G-buffer's meshes but do not read and parse the files again (a file edited
    /// on disk is read again when a new Renderer is made or it leaves and re-enters the scene).
    models: std::collections::HashMap<std::path::PathBuf, std::sync::Arc<crate::model::Model>>,
    /// The app's own weather map for the layers (`set_weather_override`): side, RGBA8.
    weather_override: Option<(u32, Vec<u8>)>,
    animation: AnimationState,
    /// The shadow map's light matrix when it was last drawn; `None` = draw it again (the
    /// solids and the sun are static between scene edits, so the map is reused).
    shadow_drawn: Option<Mat4>,
    plan: FramePlan,
    /// The timings of the last frame whose timestamps came back, not yet read.
    last_timings: Option<FrameTimings>,
    /// The preset scene's instances, and the host app's ([`set_host_instances`](Self::set_host_instances)).
    scene_instances: Vec<MeshInstance>,
    host_instances: Vec<MeshInstance>,
}

/// Time and the second volume of an animated preset.
#[derive(Default)]
struct AnimationState {
    /// The time being rendered, seconds.
    time: f64,
    /// The time the shown volume was generated for.
    front_time: f64,
    /// The time of the previous frame.
    last_frame: Option<f64>,
    /// The volume being built slab by slab, and the time it is built for.
    back: Option<DensityPass>,
    back_time: f64,
    next_slab: u32,
}

/// The density parameters of `preset` at time `t`: the wind moves the noise, and the
/// evolution moves each finer octave further.
pub fn density_at_time(preset: &Preset, t: f64) -> crate::preset::DensityParams {
    let mut d = preset.density.clone();
    let a = &preset.animation;
    let size = preset.domain.size();
    let scale = size[0].max(size[2]) as f64;
    for i in 0..3 {
        d.wind_offset[i] = (d.wind_offset[i] as f64 - a.wind[i] as f64 * t / scale) as f32;
    }
    const EVOLUTION_DIR: [f64; 3] = [0.31, 0.93, 0.19];
    for (offset, dir) in d.octave_offset.iter_mut().zip(EVOLUTION_DIR) {
        *offset = (*offset as f64 + a.evolution as f64 * t * dir) as f32;
    }
    d
}

impl Renderer {
    /// Creates every pass for `preset` (validated first) at the given output size.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, preset: &Preset, desc: &RendererDescriptor) -> Result<Self> {
        preset.validate()?;
        let density = DensityPass::new(device, &DensityDescriptor { size: preset.quality.volume_size })?;
        let gbuffer = GBufferPass::new(device, queue, &GBufferDescriptor { width: desc.width, height: desc.height })?;
        let shadow = match preset.quality.shadow_map_resolution {
            0 => None,
            resolution => Some(ShadowPass::new(device, &gbuffer, &ShadowDescriptor { resolution })?),
        };
        // The composite writes the display output as well (the tonemap in the same pass).
        let clouds = CloudPass::new(
            device,
            &CloudDescriptor {
                display_format: Some(desc.display_format),
                ..CloudDescriptor::new(desc.width, desc.height)
            },
        )?;
        let (ldr, ldr_view) = create_ldr(device, desc.width, desc.height, desc.display_format)?;
        let timer = device.features().contains(wgpu::Features::TIMESTAMP_QUERY).then(|| create_timer(device, queue));
        let mut renderer = Self {
            density,
            gbuffer,
            shadow,
            terrain: None,
            clouds,
            ldr,
            ldr_view,
            preset: preset.clone(),
            density_dirty: true,
            debug_view: DebugView::Final,
            march_every_pixel: false,
            timer,
            _weather: None,
            models: Default::default(),
            weather_override: None,
            animation: AnimationState::default(),
            shadow_drawn: None,
            scene_instances: Vec::new(),
            host_instances: Vec::new(),
            plan: FramePlan::default(),
            last_timings: None,
        };
        renderer.load_weather(device, queue)?;
        renderer.load_layer_noise(device, queue)?;
        if renderer.preset.density.file.is_some() {
            renderer.load_grid(device, queue)?;
        }
        renderer.build_scene(device, queue)?;
        renderer.rebind(device)?;
        Ok(renderer)
    }

    fn load_weather(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<()> {
        let weather = match &self.preset.density.weather_map {
            Some(path) => Some(load_weather_map(device, queue, path)?),
            None => None,
        };
        let view = weather.as_ref().map(|t| t.create_view(&Default::default()));
        self.density.set_weather_map(device, view.as_ref())?;
        self._weather = weather;
        Ok(())
    }

    /// The cloud layers' noise textures (when the layers are on) and their weather map.
    /// Returns whether the weather map's views changed (bind the cloud pass again).
    fn load_layer_noise(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<bool> {
        if !self.preset.layer.enabled {
            return Ok(false);
        }
        self.density.enable_noise(device, self.preset.quality.noise_size)?;
        // The app's own map, else the preset's PNG, else the procedural one.
        let from_file = match (&self.weather_override, &self.preset.layer.weather_map) {
            (None, Some(path)) => Some(crate::NoiseTextures::read_weather_png(path)?),
            _ => None,
        };
        let name = match (&self.weather_override, &self.preset.layer.weather_map) {
            (Some(_), _) => "the weather override".to_string(),
            (None, path) => path.as_ref().map_or(String::new(), |p| p.display().to_string()),
        };
        let image = self.weather_override.as_ref().or(from_file.as_ref()).map(|(side, rgba)| (*side, rgba.as_slice()));
        match self.density.noise_mut() {
            Some(noise) => noise.set_weather_image(device, queue, image, &name),
            None => Ok(false),
        }
    }

    /// Loads `density.file` into the volume, or goes back to a generated volume of
    /// `quality.volume_size` without one.
    fn load_grid(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<()> {
        match &self.preset.density.file {
            Some(path) => {
                // The header is checked against the device's 3D limit before the data is read.
                let grid = crate::grid::DensityGrid::load_with_limit(path, device.limits().max_texture_dimension_3d)?;
                self.density.set_grid(device, queue, Some(&grid))?;
            }
            None => {
                // Resize first: on failure the volume still holds the grid it had.
                self.density.resize(device, self.preset.quality.volume_size)?;
                self.density.set_grid(device, queue, None)?;
            }
        }
        self.animation.back = None;
        self.animation.next_slab = 0;
        self.density_dirty = true;
        self.clouds.invalidate_volume();
        Ok(())
    }

    fn build_scene(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<()> {
        // Every model file is read first: a missing or broken file is an error before the
        // G-buffer changes (set_preset then leaves the scene as it was).
        let mut loaded = Vec::new();
        for m in &self.preset.scene.models {
            let model = match self.models.get(&m.path) {
                Some(model) => model.clone(),
                None => {
                    let model = std::sync::Arc::new(crate::model::load_gltf(&m.path)?);
                    for w in &model.warnings {
                        eprintln!("cloudscape: {}: {w}", m.path.display());
                    }
                    model
                }
            };
            loaded.push((m.path.clone(), model));
        }
        // Keep only the files the new scene still uses.
        self.models.retain(|path, _| loaded.iter().any(|(p, _)| p == path));
        for (path, model) in &loaded {
            self.models.insert(path.clone(), model.clone());
        }
        self.shadow_drawn = None;
        let scene = &self.preset.scene;
        self.gbuffer.clear();
        let mut placed = Vec::new();
        let (meshes, instances) = scene_meshes(scene);
        for (i, (mesh, (transform, albedo))) in meshes.iter().zip(instances).enumerate() {
            let id = self.gbuffer.add_mesh(device, queue, mesh)?;
            // The ground plane (first, when present) receives shadows but does not fit the map.
            let casts_shadow = !(scene.ground && i == 0);
            placed.push(MeshInstance { mesh: id, transform, albedo, casts_shadow });
        }
        for (m, (_, model)) in scene.models.iter().zip(&loaded) {
            let transform = m.transform();
            for part in &model.parts {
                let id = self.gbuffer.add_mesh(device, queue, &part.mesh)?;
                placed.push(MeshInstance {
                    mesh: id,
                    transform: transform * part.transform,
                    albedo: [1.0; 3],
                    casts_shadow: true,
                });
            }
        }
        self.terrain = None;
        if let Some(t) = &scene.terrain {
            let terrain = TerrainPass::new(device, &TerrainDescriptor { resolution: t.resolution })?;
            terrain.prepare(queue, t)?;
            catch(device, "generating the terrain", || {
                let mut encoder = device
                    .create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cloudscape terrain") });
                terrain.record(&mut encoder);
                queue.submit([encoder.finish()]);
            })?;
            let id = self.gbuffer.add_gpu_mesh(
                device,
                queue,
                terrain.vertex_buffer().clone(),
                terrain.index_buffer().clone(),
                terrain.index_count(),
                t.bounds(),
                &Material::default(),
            )?;
            placed.push(MeshInstance { mesh: id, transform: Mat4::IDENTITY, albedo: t.albedo, casts_shadow: true });
            self.terrain = Some(terrain);
        }
        self.scene_instances = placed;
        self.upload_instances(device, queue)
    }

    /// The scene's instances followed by the host's, to the G-buffer; the shadow map is drawn
    /// again when the shadow casters changed (a moving instance that casts no shadow costs no
    /// shadow pass).
    fn upload_instances(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<()> {
        let all: Vec<MeshInstance> = self.scene_instances.iter().chain(&self.host_instances).copied().collect();
        let casters =
            |list: &[MeshInstance]| -> Vec<MeshInstance> { list.iter().filter(|i| i.casts_shadow).copied().collect() };
        if casters(&all) != casters(self.gbuffer.instances()) {
            self.shadow_drawn = None;
        }
        self.gbuffer.set_instances(device, queue, &all)
    }

    /// Uploads a mesh of the host app (an aircraft, a vehicle): drawn, lit, shadowed and
    /// shadowing like the preset's scene, and kept across preset and scene changes. Place it
    /// with [`set_host_instances`](Self::set_host_instances).
    pub fn add_host_mesh(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, mesh: &Mesh) -> Result<MeshId> {
        let id = self.gbuffer.add_mesh(device, queue, mesh)?;
        self.gbuffer.set_persistent(id)?;
        Ok(id)
    }

    /// A host mesh that lives on the GPU (a terrain tile from a [`TerrainPass`]; see
    /// [`GBufferPass::add_gpu_mesh`] for the buffers' layout). `bounds` are in mesh space.
    #[allow(clippy::too_many_arguments)]
    pub fn add_host_gpu_mesh(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        vertices: wgpu::Buffer,
        indices: wgpu::Buffer,
        index_count: u32,
        bounds: crate::Bounds,
        material: &Material,
    ) -> Result<MeshId> {
        let id = self.gbuffer.add_gpu_mesh(device, queue, vertices, indices, index_count, bounds, material)?;
        self.gbuffer.set_persistent(id)?;
        Ok(id)
    }

    /// New bounds of a host mesh whose buffers were written again (a recycled terrain tile).
    pub fn set_host_mesh_bounds(&mut self, id: MeshId, bounds: crate::Bounds) -> Result<()> {
        self.gbuffer.set_mesh_bounds(id, bounds)?;
        self.shadow_drawn = None;
        Ok(())
    }

    /// Places the host's meshes (from [`add_host_mesh`](Self::add_host_mesh)) for the next
    /// frames, drawn with the preset's scene. On error the previous placement stays.
    pub fn set_host_instances(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        instances: &[MeshInstance],
    ) -> Result<()> {
        let old = std::mem::replace(&mut self.host_instances, instances.to_vec());
        let result = self.upload_instances(device, queue);
        if result.is_err() {
            self.host_instances = old;
            self.upload_instances(device, queue)?;
        }
        result
    }

    /// Moves the camera for the next frames (validated; nothing else of the preset changes,
    /// so nothing is rebuilt). The temporal history follows the motion by reprojection.
    pub fn set_camera(&mut self, camera: &crate::CameraParams) -> Result<()> {
        camera.validate()?;
        self.preset.camera = camera.clone();
        Ok(())
    }

    fn rebind(&mut self, device: &wgpu::Device) -> Result<()> {
        let noise = self.density.noise().filter(|_| self.preset.layer.enabled);
        self.clouds.bind(device, self.density.view(), CloudSurface::GBuffer(&self.gbuffer), self.shadow.as_ref(), noise)
    }

    /// Switches to a new preset (validated first). The volume is regenerated on the next
    /// frame only when density, domain or volume size changed; the scene is rebuilt only when
    /// it changed. On error the current preset stays in place.
    pub fn set_preset(&mut self, device: &wgpu::Device, queue: &wgpu::Queue, preset: &Preset) -> Result<()> {
        preset.validate()?;
        // A frame prepared for the old preset is not recorded (`record` asks for `prepare`).
        self.plan.prepared = false;
        let old = std::mem::replace(&mut self.preset, preset.clone());
        let result = (|| {
            if old.density.file != preset.density.file || old.quality.volume_size != preset.quality.volume_size {
                self.load_grid(device, queue)?;
                self.rebind(device)?;
            }
            if old.density.weather_map != preset.density.weather_map {
                self.load_weather(device, queue)?;
            }
            if old.layer.enabled != preset.layer.enabled
                || old.layer.weather_map != preset.layer.weather_map
                || old.quality.noise_size != preset.quality.noise_size
            {
                self.load_layer_noise(device, queue)?;
                self.rebind(device)?;
            }
            if old.density != preset.density || old.domain != preset.domain || old.animation != preset.animation {
                self.density_dirty = true;
            }
            if old.quality.shadow_map_resolution != preset.quality.shadow_map_resolution {
                self.shadow = match preset.quality.shadow_map_resolution {
                    0 => None,
                    resolution => Some(ShadowPass::new(device, &self.gbuffer, &ShadowDescriptor { resolution })?),
                };
                self.shadow_drawn = None;
                self.rebind(device)?;
            }
            if old.scene != preset.scene {
                self.build_scene(device, queue)?;
            }
            Ok(())
        })();
        if result.is_err() {
            let grid_changed = old.density.file != self.preset.density.file;
            let scene_changed = old.scene != self.preset.scene;
            let layer_changed =
                old.layer != self.preset.layer || old.quality.noise_size != self.preset.quality.noise_size;
            self.preset = old;
            if scene_changed {
                // A model that fails to load changes nothing (build_scene reads the files
                // first); a failure after that rebuilds the old scene (best effort).
                self.build_scene(device, queue).ok();
            }
            if layer_changed && self.load_layer_noise(device, queue).is_ok() {
                self.rebind(device).ok();
            }
            self.density_dirty = true;
            if grid_changed {
                // Best effort: put the old preset's volume back (it loaded before).
                if self.load_grid(device, queue).is_ok() {
                    self.rebind(device).ok();
                }
            }
        }
        result
    }

    /// Replaces the cloud layers' weather map with RGBA8 texels held by the app (a map being
    /// painted: red = coverage, green = cloud type, blue = density; square, 16 to 4096 pixels
    /// a side), over `layer.weather_map` and the procedural map, until it is set to `None`.
    /// It outlives preset changes. The temporal history starts again (the clouds changed
    /// under a still camera). Does nothing visible while the layers are off.
    pub fn set_weather_override(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        image: Option<(u32, &[u8])>,
    ) -> Result<()> {
        if let Some((side, rgba)) = image {
            if !crate::layer_noise::WEATHER_PNG_SIDES.contains(&side) || rgba.len() != (side * side * 4) as usize {
                return Err(Error::InvalidParameter {
                    field: "weather override".into(),
                    value: format!("{} bytes, side {side}", rgba.len()),
                    expected: "a square RGBA8 map of 16 to 4096 pixels a side".into(),
                });
            }
        }
        let old = std::mem::replace(&mut self.weather_override, image.map(|(side, rgba)| (side, rgba.to_vec())));
        // A painted map of the same size is written in place: nothing to bind again.
        let rebound = self.load_layer_noise(device, queue).and_then(|changed| match changed {
            true => self.rebind(device),
            false => Ok(()),
        });
        if let Err(e) = rebound {
            self.weather_override = old;
            return Err(e);
        }
        // The clouds changed under a still camera: new history, and the ground-shadow map baked again.
        self.clouds.reset_history();
        Ok(())
    }

    /// The preset in use.
    pub fn preset(&self) -> &Preset {
        &self.preset
    }

    /// Chooses what the cloud pass outputs.
    pub fn set_debug_view(&mut self, view: DebugView) {
        self.debug_view = view;
    }

    /// What the cloud pass outputs.
    pub fn debug_view(&self) -> DebugView {
        self.debug_view
    }

    /// Forces the density volume to be regenerated on the next frame.
    pub fn invalidate_density(&mut self) {
        self.density_dirty = true;
    }

    /// Regenerates the density volume now, in a submission of its own, and waits for it.
    /// Returns the wall time from submit to completion in milliseconds: a measure that does not
    /// depend on timestamp queries (lavapipe writes a compute pass's end timestamp before its
    /// dispatch finishes, so its density timestamps read near zero).
    ///
    /// With the cloud layers on there is no volume: the layers' noise textures are baked
    /// instead, and the time is that of the bake.
    pub fn regenerate_density(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<f64> {
        self.regenerate_in_slabs(device, queue, 1, &mut |_, _| {})
    }

    /// [`regenerate_density`](Self::regenerate_density) in steps, calling `progress(done,
    /// total)` after each: a box volume is generated slab by slab (16 z slices each, at most
    /// 64 slabs), each in a submission of its own that is waited for, so that a large bake
    /// can show a progress bar; the layers' noise bake is one step. The result is the same
    /// volume; the time returned is the sum of the steps.
    pub fn regenerate_density_with_progress(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        progress: &mut dyn FnMut(u32, u32),
    ) -> Result<f64> {
        // A grid from a file is uploaded, not generated: one step.
        let slabs = if self.density.has_grid() { 1 } else { self.density.size()[2].div_ceil(16).clamp(1, 64) };
        self.regenerate_in_slabs(device, queue, slabs, progress)
    }

    fn regenerate_in_slabs(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        slabs: u32,
        progress: &mut dyn FnMut(u32, u32),
    ) -> Result<f64> {
        if self.preset.layer.enabled {
            let (seed, frequency) = (self.preset.density.seed, self.preset.layer.weather_frequency);
            if let Some(noise) = self.density.noise_mut() {
                noise.invalidate();
                noise.prepare(queue, seed, frequency);
            }
            let density = &mut self.density;
            let ms = submit_timed(device, queue, "baking the layer noise", |encoder| {
                density.record_noise(encoder);
            })?;
            progress(1, 1);
            return Ok(ms);
        }
        let params = density_at_time(&self.preset, self.animation.time);
        self.animation.front_time = self.animation.time;
        self.clouds.invalidate_volume();
        let mut ms = 0.0;
        for slab in 0..slabs {
            self.density.prepare_slab(queue, &params, &self.preset.domain, slab, slabs)?;
            let density = &self.density;
            ms += submit_timed(device, queue, "generating the density volume", |encoder| density.record(encoder))?;
            progress(slab + 1, slabs);
        }
        self.density_dirty = false;
        Ok(ms)
    }

    /// Resizes every target. A bad size (0, or past the device's limit) or a failed allocation
    /// is an error and leaves the renderer as it was (after a failed binding of the new
    /// targets, the old ones are back but the clouds' temporal history starts over).
    pub fn resize(&mut self, device: &wgpu::Device, width: u32, height: u32) -> Result<()> {
        crate::gpu::check_target_size(device, width, height)?;
        // Every target is allocated before any is installed, and the old ones come back if
        // binding the new ones fails: a failed resize changes nothing.
        let gbuffer = self.gbuffer.allocate(device, width, height)?;
        let clouds = self.clouds.allocate(device, width, height)?;
        let (ldr, ldr_view) = create_ldr(device, width, height, self.ldr.format())?;
        let old_gbuffer = self.gbuffer.install(gbuffer);
        let old_clouds = self.clouds.install(clouds);
        let old_ldr = (std::mem::replace(&mut self.ldr, ldr), std::mem::replace(&mut self.ldr_view, ldr_view));
        if let Err(e) = self.rebind(device) {
            self.gbuffer.install(old_gbuffer);
            self.clouds.install(old_clouds);
            (self.ldr, self.ldr_view) = old_ldr;
            self.plan.prepared = false;
            self.rebind(device)?;
            return Err(e);
        }
        self.plan.prepared = false;
        Ok(())
    }

    /// Sets the time in seconds that the next frames show (animated presets: wind and
    /// evolution, see [`AnimationParams`](crate::AnimationParams)). Static presets ignore it.
    pub fn set_time(&mut self, seconds: f64) {
        if seconds.is_finite() {
            self.animation.time = seconds;
        }
    }

    /// The time set with [`set_time`](Self::set_time).
    pub fn time(&self) -> f64 {
        self.animation.time
    }

    /// Drops the temporal history of the clouds (e.g. after a camera cut).
    pub fn reset_history(&mut self) {
        self.clouds.reset_history();
    }

    /// Size of the cloud buffer of the last frame (the march resolution).
    pub fn cloud_size(&self) -> (u32, u32) {
        self.clouds.cloud_size()
    }

    /// The volume this frame's density work writes: the second (animation) volume or the shown one.
    fn density_target(&self, back: bool) -> &DensityPass {
        match &self.animation.back {
            Some(b) if back => b,
            _ => &self.density,
        }
    }

    /// Decides this frame's density work: `Some((params, slab, count, back))` to record, where
    /// `back` means the slab goes into the second volume.
    fn plan_density(
        &mut self,
        device: &wgpu::Device,
    ) -> Result<Option<(crate::preset::DensityParams, u32, u32, bool)>> {
        let anim = &self.preset.animation;
        let now = self.animation.time;
        if self.preset.layer.enabled {
            // The layers are evaluated while marching: no volume to generate.
            self.animation.back = None;
            self.animation.next_slab = 0;
            return Ok(None);
        }
        if !anim.is_animated() || self.density.has_grid() {
            self.animation.back = None;
            self.animation.next_slab = 0;
            return Ok(self.density_dirty.then(|| (density_at_time(&self.preset, now), 0, 1, false)));
        }
        let frames = anim.regeneration_frames;
        if frames <= 1 || self.density_dirty {
            // The whole volume, for now.
            self.animation.next_slab = 0;
            let changed = self.density_dirty || self.animation.front_time != now;
            return Ok(changed.then(|| (density_at_time(&self.preset, now), 0, 1, false)));
        }
        if self.animation.back.is_none() {
            self.animation.back =
                Some(DensityPass::new(device, &DensityDescriptor { size: self.preset.quality.volume_size })?);
            let view = self._weather.as_ref().map(|t| t.create_view(&Default::default()));
            if let Some(back) = &mut self.animation.back {
                back.set_weather_map(device, view.as_ref())?;
            }
            self.animation.next_slab = 0;
        }
        if self.animation.next_slab == 0 {
            if self.animation.front_time == now {
                // The volume shown is this time's (the animation is paused): streaming the
                // same volume again would only restart a still view's history at each swap.
                return Ok(None);
            }
            self.animation.back_time = now;
        }
        let slab = self.animation.next_slab;
        Ok(Some((density_at_time(&self.preset, self.animation.back_time), slab, frames, true)))
    }

    /// Renders one frame and waits for the GPU; returns its timings. A convenience over
    /// [`prepare`](Self::prepare), [`record`](Self::record) into a new encoder, a submit, and a
    /// blocking wait for the frame's timestamps.
    pub fn render(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<FrameTimings> {
        let start = std::time::Instant::now();
        self.prepare(device, queue)?;
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cloudscape frame") });
        self.record(device, &mut encoder)?;
        catch(device, "submitting a frame", || queue.submit([encoder.finish()]))?;
        // Ask for this frame's timestamps, wait for the GPU, and take them.
        self.request_timings()?;
        wait_for_gpu(device)?;
        let mut timings = self.read_timings(device)?.unwrap_or_default();
        timings.cpu_ms = start.elapsed().as_secs_f64() * 1.0e3;
        Ok(timings)
    }

    /// Validates and uploads everything the next [`record`](Self::record) draws: the density
    /// work of this frame (a regeneration, or a slab of an animated one), the camera, the
    /// shadow map's light, the clouds and the exposure. Writes only through `queue`.
    pub fn prepare(&mut self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<()> {
        let start = std::time::Instant::now();
        let (width, height) = self.clouds.size();
        let mut params = CloudParams::from_preset(&self.preset, width as f32 / height as f32);
        params.debug_view = self.debug_view;
        params.march_every_pixel = self.march_every_pixel;
        let density_work = self.plan_density(device)?;
        let mut swap = false;
        if let Some((density, slab, count, back)) = &density_work {
            let pass = self.density_target(*back);
            pass.prepare_slab(queue, density, &self.preset.domain, *slab, *count)?;
            swap = *back && slab + 1 == *count;
        }
        self.gbuffer.prepare(queue, params.view, params.proj)?;
        if let Some(shadow) = &mut self.shadow {
            match self.preset.sun().map(|s| (s.index, Vec3::from(s.direction))) {
                Some((i, dir)) => {
                    shadow.prepare(queue, dir, self.gbuffer.caster_bounds());
                    params.shadow = shadow.light_view_proj().map(|view_proj| ShadowParams {
                        light: i,
                        view_proj,
                        resolution: shadow.resolution(),
                    });
                }
                None => shadow.prepare(queue, Vec3::Y, crate::gbuffer::Bounds::EMPTY),
            }
        }
        // Show the finished volume this very frame.
        let mut density = density_work.as_ref().map(|w| w.3);
        if let Some(back) = density {
            if !back {
                self.animation.front_time = self.animation.time;
                self.clouds.invalidate_volume();
            } else {
                self.animation.next_slab += 1;
            }
        }
        if swap {
            if let Some(back) = self.animation.back.as_mut() {
                std::mem::swap(&mut self.density, back);
            }
            // The slab just prepared completes the volume that is now the shown one.
            density = Some(false);
            self.animation.front_time = self.animation.back_time;
            self.animation.next_slab = 0;
            self.rebind(device)?;
            self.clouds.invalidate_volume();
        }
        let now = self.animation.time;
        params.time = now;
        // A density grid stays in place; generated clouds drift with the wind; the layers move
        // their noise lookups themselves (temporal reprojection follows the first layer).
        let layer = self.preset.layer.enabled;
        let wind = if layer {
            self.preset.layer.motion_wind(self.preset.animation.wind)
        } else if self.density.has_grid() {
            [0.0; 3]
        } else {
            self.preset.animation.wind
        };
        let drift = (now - self.animation.front_time) as f32;
        params.volume_offset = if layer { [0.0; 3] } else { wind.map(|w| w * drift) };
        if layer {
            self.density.prepare_noise(queue, self.preset.density.seed, self.preset.layer.weather_frequency);
        }
        let dt = self.animation.last_frame.map_or(0.0, |t| (now - t) as f32);
        params.cloud_motion = wind.map(|w| w * dt);
        self.animation.last_frame = Some(now);
        self.clouds.prepare(queue, &params)?;
        // The density work is in the plan now (a later `set_preset` marks it dirty again).
        self.density_dirty = false;
        self.plan = FramePlan { density, prepared: true, start: Some(start) };
        Ok(())
    }

    /// Records the frame [`prepare`](Self::prepare)d into the host's encoder: density, G-buffer,
    /// shadow map, clouds (their composite writes the display output), and the copy of the GPU timestamps (when the device has
    /// them). The host submits the encoder, then may call [`read_timings`](Self::read_timings).
    pub fn record(&mut self, device: &wgpu::Device, encoder: &mut wgpu::CommandEncoder) -> Result<()> {
        self.record_frame(device, encoder, true)
    }

    /// Renders the view converged, as a still: the image that a still camera's temporal
    /// subset reaches after [`QualityParams::converged_frames`](crate::QualityParams::converged_frames)
    /// frames of [`render`](Self::render), with the same samples per pixel, in fewer and
    /// cheaper frames; without a subset, the average of 1 + `samples_per_pixel` samples of
    /// each pixel's area (one frame through the pixels' centres when it is 1). Returns the
    /// last frame's timings.
    /// `progress(done, total)` is called as the frames finish.
    ///
    /// - Each frame marches every pixel (`CloudParams::march_every_pixel`), so the samples
    ///   take [`converged_frames_every_pixel`](crate::QualityParams::converged_frames_every_pixel)
    ///   frames: 35 instead of 545 at Low.
    /// - Only the first and the last frame are whole. Those between record what the clouds'
    ///   history needs (the density work, the light volume, the march, the resolve) and are
    ///   submitted without a wait for each: the G-buffer, the shadow map and the composite
    ///   would draw the same image again.
    ///
    /// The history starts over at the first frame, and again at the next `render`.
    pub fn render_converged(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        progress: &mut dyn FnMut(u32, u32),
    ) -> Result<FrameTimings> {
        let previous = std::mem::replace(&mut self.march_every_pixel, true);
        let result = self.render_converged_frames(device, queue, progress);
        self.march_every_pixel = previous;
        result
    }

    /// Marches every pixel each frame under the preset's temporal subset, keeping its history
    /// and a still view's accumulation (`CloudParams::march_every_pixel`): a view that will
    /// stand still (an editor's still mode) converges in
    /// [`converged_frames_every_pixel`](crate::QualityParams::converged_frames_every_pixel)
    /// frames, each costing the whole march. Off by default; a change restarts the history.
    pub fn set_march_every_pixel(&mut self, on: bool) {
        self.march_every_pixel = on;
    }

    fn render_converged_frames(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        progress: &mut dyn FnMut(u32, u32),
    ) -> Result<FrameTimings> {
        let frames = self.preset.quality.converged_frames_every_pixel().max(1);
        if frames > 1 {
            self.render(device, queue)?;
            progress(1, frames);
            for k in 2..frames {
                self.prepare(device, queue)?;
                let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor {
                    label: Some("cloudscape history frame"),
                });
                self.record_frame(device, &mut encoder, false)?;
                catch(device, "submitting a frame", || queue.submit([encoder.finish()]))?;
                // Wait now and then, so that the queue holds a bounded number of frames.
                if k % HISTORY_FRAMES_IN_FLIGHT == 0 {
                    wait_for_gpu(device)?;
                    progress(k, frames);
                }
            }
        }
        let timings = self.render(device, queue)?;
        progress(frames, frames);
        Ok(timings)
    }

    /// `record`, or with `full == false` only what the clouds' history needs (see
    /// [`render_converged`](Self::render_converged)).
    fn record_frame(&mut self, device: &wgpu::Device, encoder: &mut wgpu::CommandEncoder, full: bool) -> Result<()> {
        if !self.plan.prepared {
            return Err(crate::Error::CallOrder { call: "Renderer::record", needs: "Renderer::prepare" });
        }
        let plan = self.plan;
        self.plan.prepared = false;
        let slot = self.timer.as_ref().and_then(|t| t.ring.iter().position(|r| r.state == ReadState::Idle));
        let timer = self.timer.as_ref().filter(|_| slot.is_some() && full);
        let ts = |s: Slot| {
            timer.map(|t| wgpu::RenderPassTimestampWrites {
                query_set: &t.queries,
                beginning_of_pass_write_index: Some(s.begin()),
                end_of_pass_write_index: Some(s.end()),
            })
        };
        if let Some(back) = plan.density {
            let writes = timer.map(|t| wgpu::ComputePassTimestampWrites {
                query_set: &t.queries,
                beginning_of_pass_write_index: Some(Slot::Density.begin()),
                end_of_pass_write_index: Some(Slot::Density.end()),
            });
            let pass = self.density_target(back);
            catch(device, "generating the density volume", || pass.record_timed(encoder, writes))?;
        }
        if self.preset.layer.enabled {
            let density = &mut self.density;
            catch(device, "baking the layer noise", || density.record_noise(encoder))?;
        }
        if !full {
            catch(device, "recording a frame", || -> Result<()> { self.clouds.record_history(encoder) })??;
            return Ok(());
        }
        let drawn = self.shadow.as_ref().and_then(|s| s.light_view_proj());
        let draw_shadow = drawn.is_some() && self.shadow_drawn != drawn;
        catch(device, "recording a frame", || -> Result<()> {
            self.gbuffer.record_timed(encoder, ts(Slot::GBuffer));
            if let Some(shadow) = &self.shadow {
                // Only when there are casters, and only when they or the sun changed.
                if draw_shadow {
                    shadow.record_timed(encoder, &self.gbuffer, ts(Slot::Shadow));
                }
            }
            let cloud_ts = timer.map(|t| CloudTimestamps {
                query_set: &t.queries,
                march: (Slot::March.begin(), Slot::March.end()),
                upscale: (Slot::Upscale.begin(), Slot::Upscale.end()),
            });
            self.clouds.record_display(encoder, &self.ldr_view, cloud_ts)?;
            if let (Some(t), Some(i)) = (timer, slot) {
                encoder.resolve_query_set(&t.queries, 0..QUERY_COUNT, &t.resolve, 0);
                encoder.copy_buffer_to_buffer(&t.resolve, 0, &t.ring[i].buffer, 0, QUERY_COUNT as u64 * 8);
            }
            Ok(())
        })??;
        self.shadow_drawn = drawn;
        let cpu_ms = plan.start.map_or(0.0, |s| s.elapsed().as_secs_f64() * 1.0e3);
        if let Some(t) = self.timer.as_mut() {
            t.frames += 1;
            if let Some(i) = slot {
                let r = &mut t.ring[i];
                (r.state, r.density, r.shadow, r.cpu_ms, r.frame) =
                    (ReadState::Recorded, plan.density.is_some(), draw_shadow, cpu_ms, t.frames);
            }
        }
        if self.timer.is_none() {
            self.last_timings = Some(FrameTimings { cpu_ms, ..Default::default() });
        }
        Ok(())
    }

    /// Asks wgpu to map the timestamps of the frames recorded (and, by now, submitted) since the
    /// last request.
    fn request_timings(&mut self) -> Result<()> {
        let Some(t) = self.timer.as_mut() else { return Ok(()) };
        for r in t.ring.iter_mut().filter(|r| r.state == ReadState::Recorded) {
            let mapped = r.mapped.clone();
            *mapped.lock().map_err(|e| crate::Error::Readback(e.to_string()))? = None;
            r.buffer.map_async(wgpu::MapMode::Read, .., move |result| {
                if let Ok(mut m) = mapped.lock() {
                    *m = Some(result);
                }
            });
            r.state = ReadState::Mapping;
        }
        Ok(())
    }

    /// The GPU timings of the latest frame whose timestamps came back since the last call,
    /// without waiting: call it after submitting the encoder given to [`record`](Self::record)
    /// (it asks wgpu to map that frame's timestamps and polls the device once). `None` when no
    /// frame's timestamps arrived since the last call; without `TIMESTAMP_QUERY`, the CPU time
    /// of the last recorded frame only. `cpu_ms` is the CPU time of `prepare` and `record` (the
    /// whole blocking frame with [`render`](Self::render)).
    pub fn read_timings(&mut self, device: &wgpu::Device) -> Result<Option<FrameTimings>> {
        if self.timer.is_none() {
            return Ok(self.last_timings.take());
        }
        self.request_timings()?;
        device.poll(wgpu::PollType::Poll).map_err(|e| crate::Error::Readback(e.to_string()))?;
        let Some(t) = self.timer.as_mut() else { return Ok(None) };
        let period = t.period_ns;
        let newest = &mut t.newest;
        for r in t.ring.iter_mut().filter(|r| r.state == ReadState::Mapping) {
            let done = r.mapped.lock().map_err(|e| crate::Error::Readback(e.to_string()))?.take();
            let Some(result) = done else { continue };
            result.map_err(|e| crate::Error::Readback(e.to_string()))?;
            let ticks: Vec<u64> = bytemuck::pod_collect_to_vec(
                &r.buffer.get_mapped_range(..).map_err(|e| crate::Error::Readback(format!("{e:?}")))?,
            );
            r.buffer.unmap();
            r.state = ReadState::Idle;
            if newest.is_some_and(|n| n > r.frame) {
                continue; // a later frame's timings came back already
            }
            *newest = Some(r.frame);
            let ms = |s: Slot| {
                let (a, b) = (ticks[s.begin() as usize], ticks[s.end() as usize]);
                (b > a).then(|| (b - a) as f64 * period / 1.0e6)
            };
            self.last_timings = Some(FrameTimings {
                density_ms: if r.density { ms(Slot::Density) } else { None },
                gbuffer_ms: ms(Slot::GBuffer),
                shadow_ms: if r.shadow { ms(Slot::Shadow) } else { None },
                clouds_ms: ms(Slot::March),
                upscale_ms: ms(Slot::Upscale),
                cpu_ms: r.cpu_ms,
            });
        }
        Ok(self.last_timings.take())
    }

    /// The linear HDR image of the last frame.
    pub fn read_hdr(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<LinearImage> {
        let (width, height) = self.clouds.size();
        let pixels = read_rgba16f(device, queue, self.clouds.output())?;
        Ok(LinearImage { width, height, pixels })
    }

    /// The display output's view (for showing it in a UI).
    pub fn ldr_view(&self) -> &wgpu::TextureView {
        &self.ldr_view
    }

    /// The tonemapped sRGB image of the last frame, RGBA8.
    pub fn read_ldr(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<u8>> {
        read_texture(device, queue, &self.ldr)
    }

    /// The density volume's raw texels (`r16float`, x fastest, then y, then z).
    pub fn read_density(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Vec<u8>> {
        read_texture(device, queue, self.density.texture())
    }

    /// The density volume as a [`DensityGrid`](crate::DensityGrid) (the box's generated or loaded density, read
    /// back from the GPU; half-float precision): for exporting it (`DensityGrid::to_npy`), e.g.
    /// as a path tracer's input. Its domain is the preset's `domain`.
    pub fn read_density_grid(&self, device: &wgpu::Device, queue: &wgpu::Queue) -> Result<crate::DensityGrid> {
        let bytes = self.read_density(device, queue)?;
        let texels: &[u16] = bytemuck::cast_slice(&bytes);
        let data = texels.iter().map(|t| half::f16::from_bits(*t).to_f32()).collect();
        crate::DensityGrid::new(self.density.size(), data)
    }

    /// The density pass.
    pub fn density_pass(&self) -> &DensityPass {
        &self.density
    }
    /// The G-buffer pass.
    pub fn gbuffer_pass(&self) -> &GBufferPass {
        &self.gbuffer
    }
    /// The shadow pass, when solid shadows are on.
    pub fn shadow_pass(&self) -> Option<&ShadowPass> {
        self.shadow.as_ref()
    }
    /// The cloud pass.
    pub fn cloud_pass(&self) -> &CloudPass {
        &self.clouds
    }
    /// The tonemapped output (`rgba8unorm-srgb`).
    pub fn ldr_texture(&self) -> &wgpu::Texture {
        &self.ldr
    }
    /// Output size in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.clouds.size()
    }
}

/// Records `work` into an encoder of its own, submits it and waits for it; returns the wall
/// time from the start of recording to completion, in milliseconds.
fn submit_timed(
    device: &wgpu::Device,
    queue: &wgpu::Queue,
    context: &str,
    work: impl FnOnce(&mut wgpu::CommandEncoder),
) -> Result<f64> {
    let start = std::time::Instant::now();
    catch(device, context, || {
        let mut encoder = device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some(context) });
        work(&mut encoder);
        queue.submit([encoder.finish()]);
    })?;
    wait_for_gpu(device)?;
    Ok(start.elapsed().as_secs_f64() * 1.0e3)
}

/// The meshes of the built-in scene and, for each, its transform and albedo.
pub fn scene_meshes(scene: &SceneParams) -> (Vec<Mesh>, Vec<(Mat4, [f32; 3])>) {
    let mut meshes = Vec::new();
    let mut instances = Vec::new();
    if scene.ground {
        meshes.push(Mesh::plane(scene.ground_size));
        instances.push((Mat4::from_translation(Vec3::new(0.0, scene.ground_height, 0.0)), scene.ground_albedo));
    }
    for p in &scene.primitives {
        meshes.push(match &p.shape {
            Shape::Box { half_extents } => Mesh::cuboid(*half_extents),
            Shape::Sphere { radius } => Mesh::uv_sphere(*radius, 32, 16),
        });
        instances.push((Mat4::from_translation(p.position.into()), p.albedo));
    }
    (meshes, instances)
}

fn create_ldr(
    device: &wgpu::Device,
    width: u32,
    height: u32,
    format: wgpu::TextureFormat,
) -> Result<(wgpu::Texture, wgpu::TextureView)> {
    crate::gpu::check_target_size(device, width, height)?;
    catch(device, "creating the display target", || {
        render_target(device, "cloudscape ldr output", width, height, format)
    })
}

fn create_timer(device: &wgpu::Device, queue: &wgpu::Queue) -> Timer {
    let size = QUERY_COUNT as u64 * 8;
    let readback = |i: usize| Readback {
        buffer: device.create_buffer(&wgpu::BufferDescriptor {
            label: Some(&format!("cloudscape timestamp readback {i}")),
            size,
            usage: wgpu::BufferUsages::MAP_READ | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        }),
        state: ReadState::Idle,
        mapped: Default::default(),
        density: false,
        shadow: false,
        cpu_ms: 0.0,
        frame: 0,
    };
    Timer {
        queries: device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("cloudscape timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: QUERY_COUNT,
        }),
        resolve: device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("cloudscape timestamp resolve"),
            size,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        }),
        ring: (0..READBACKS).map(readback).collect(),
        period_ns: queue.get_timestamp_period() as f64,
        frames: 0,
        newest: None,
    }
}
