//! The viewport: Cloudscape's [`Renderer`] on eframe's own wgpu device, rendering into an
//! `rgba8unorm` texture that the editor draws into egui's frame with its own pipeline
//! ([`BlitImage`]: an egui image costs lavapipe about 30 ns a pixel). It re-renders when
//! the preset, the debug view, the size or the time changes, and for a few more frames after
//! that while temporal reprojection converges; the renderer regenerates the density volume
//! only when density parameters change.

use crate::blit::BlitImage;
use crate::weather::WeatherCanvas;
use cloudscape::{DebugView, FrameTimings, Preset, Renderer, RendererDescriptor};
use std::sync::Arc;

/// Display format of the viewport's image (sRGB-encoded bytes in a unorm texture, as egui's
/// native textures hold them).
pub const VIEWPORT_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;

/// What a rendered frame showed: the preset, the debug view, the size, the time's bits, and
/// whether it converged as a still.
type Shown = (Preset, DebugView, (u32, u32), u64, bool);

/// What the viewport shows and how it is doing.
#[derive(Default)]
pub struct Viewport {
    renderer: Option<Renderer>,
    texture: Option<BlitImage>,
    shown: Option<Shown>,
    /// Frames still to render after a change, for temporal reprojection to converge.
    converging: u32,
    /// True when the last `update` rendered a frame.
    pub rendered: bool,
    time: f64,
    /// GPU timings of the latest frame whose timestamps came back (they arrive a frame or two
    /// after the frame: the viewport never waits for the GPU).
    pub timings: FrameTimings,
    /// True when `timings` came back during the last `update`.
    pub fresh_timings: bool,
    /// Wall time of the last density regeneration (submit to finish), milliseconds.
    pub density_ms: Option<f64>,
    /// The last error (a bad preset value the renderer refused), shown in the UI.
    pub error: Option<String>,
    /// Frames rendered so far.
    pub frames: u64,
    /// The view converges as a still (the editor's Still mode): every pixel marched each frame
    /// under a temporal subset, until the accumulation has the still's samples (the image
    /// `still` and the screenshot write), instead of one Bayer cycle.
    pub still: bool,
    /// The painted weather map to show (see [`set_weather`](Self::set_weather)).
    weather: Option<Arc<WeatherCanvas>>,
    /// The map the renderer holds.
    weather_applied: Option<Arc<WeatherCanvas>>,
}

impl Viewport {
    /// Renders `preset` at `size` if anything changed since the last frame; returns the texture
    /// to show. On error the previous image stays and `error` says why.
    pub fn update(
        &mut self,
        rs: &egui_wgpu::RenderState,
        preset: &Preset,
        debug: DebugView,
        size: (u32, u32),
        time: f64,
    ) -> Option<BlitImage> {
        self.rendered = false;
        self.fresh_timings = false;
        if let Some(r) = &mut self.renderer {
            // The timestamps of earlier frames, if they are back (never waits).
            if let Ok(Some(t)) = r.read_timings(&rs.device) {
                self.timings = t;
                self.fresh_timings = true;
            }
        }
        let size = (size.0.max(1), size.1.max(1));
        let wanted = (preset.clone(), debug, size, time.to_bits(), self.still);
        let changed = self.shown.as_ref() != Some(&wanted) || (self.weather_pending() && self.renderer.is_some());
        if !changed && self.converging == 0 {
            return self.texture.clone();
        }
        if changed {
            // One Bayer cycle of the temporal subset, plus one frame; or, as a still, the
            // frames of its accumulation.
            let n = preset.quality.temporal_subset.max(1);
            self.converging = if self.still { preset.quality.converged_frames_every_pixel() } else { n * n };
        } else {
            self.converging -= 1;
        }
        self.time = time;
        self.rendered = true;
        match self.render(rs, preset, debug, size) {
            Ok(()) => {
                self.error = None;
                self.shown = Some(wanted);
            }
            Err(e) => {
                self.error = Some(e.to_string());
                // Do not retry the same failing state every frame.
                self.shown = Some(wanted);
            }
        }
        self.texture.clone()
    }

    fn render(
        &mut self,
        rs: &egui_wgpu::RenderState,
        preset: &Preset,
        debug: DebugView,
        size: (u32, u32),
    ) -> cloudscape::Result<()> {
        let (device, queue) = (&rs.device, &rs.queue);
        let mut rebind = false;
        let mut regenerate = false;
        match &mut self.renderer {
            None => {
                let desc = RendererDescriptor { width: size.0, height: size.1, display_format: VIEWPORT_FORMAT };
                self.renderer = Some(Renderer::new(device, queue, preset, &desc)?);
                rebind = true;
                regenerate = true;
            }
            Some(r) => {
                if r.size() != size {
                    r.resize(device, size.0, size.1)?;
                    rebind = true;
                }
                if r.preset() != preset {
                    let old = r.preset();
                    regenerate = old.density != preset.density
                        || old.domain != preset.domain
                        || old.quality.volume_size != preset.quality.volume_size;
                    r.set_preset(device, queue, preset)?;
                }
            }
        }
        let pending = self.weather_pending();
        let r = self.renderer.as_mut().expect("created above");
        if pending {
            // Taken as applied even when it fails: the error shows, and the next map tries again.
            self.weather_applied = self.weather.clone();
            r.set_weather_override(device, queue, self.weather.as_ref().map(|w| (w.side, w.rgba.as_slice())))?;
            rebind = true;
        }
        r.set_time(self.time);
        // Animated presets regenerate inside `render`, at the frame's time.
        let regenerate = regenerate && !preset.animation.is_animated();
        if regenerate {
            // Timed on the CPU: lavapipe's compute timestamps read near zero.
            self.density_ms = Some(r.regenerate_density(device, queue)?);
        }
        r.set_debug_view(debug);
        r.set_march_every_pixel(self.still);
        // Recorded into our own encoder and submitted without waiting for the GPU: egui draws
        // the texture after it on the same queue.
        r.prepare(device, queue)?;
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("cloudscape viewport") });
        r.record(device, &mut encoder)?;
        queue.submit([encoder.finish()]);
        if let Some(t) = r.read_timings(device)? {
            self.timings = t;
            self.fresh_timings = true;
        }
        self.frames += 1;
        if rebind || self.texture.is_none() {
            self.texture = Some(BlitImage::new(rs, r.ldr_view()));
        }
        Ok(())
    }

    /// Drops the renderer (its passes and GPU resources) and the image's bind group; the next
    /// `update` builds them again (after a lost device).
    pub fn reset(&mut self) {
        self.renderer = None;
        self.texture = None;
        self.shown = None;
        self.weather_applied = None;
        self.converging = 0;
    }

    /// True while frames are still being rendered after a change (temporal convergence).
    pub fn is_converging(&self) -> bool {
        self.converging > 0
    }

    /// Whether the map to show is not the one the renderer holds.
    fn weather_pending(&self) -> bool {
        match (&self.weather, &self.weather_applied) {
            (None, None) => false,
            (Some(a), Some(b)) => !Arc::ptr_eq(a, b),
            _ => true,
        }
    }

    /// Shows a painted weather map on the cloud layers in place of the preset's (`None`: the
    /// preset's again), from the next [`update`](Self::update).
    pub fn set_weather(&mut self, weather: Option<Arc<WeatherCanvas>>) {
        self.weather = weather;
    }

    /// Forces a re-render on the next update (the smoke test measures steady frames this way).
    pub fn invalidate(&mut self) {
        self.shown = None;
    }

    /// The renderer, once the first frame is drawn.
    pub fn renderer(&self) -> Option<&Renderer> {
        self.renderer.as_ref()
    }

    /// The shown image as tonemapped sRGB RGBA8 bytes (for tests and screenshots).
    pub fn read_image(&self, rs: &egui_wgpu::RenderState) -> Option<(u32, u32, Vec<u8>)> {
        let r = self.renderer.as_ref()?;
        let (w, h) = r.size();
        r.read_ldr(&rs.device, &rs.queue).ok().map(|bytes| (w, h, bytes))
    }
}
