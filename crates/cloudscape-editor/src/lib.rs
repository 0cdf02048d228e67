//! # Cloudscape editor
//!
//! An eframe app to tune every parameter of a Cloudscape preset live: the viewport shows the
//! renderer's output on eframe's own wgpu device (egui-wgpu's `register_native_texture`),
//! density and noise edits regenerate the volume at once, lighting edits only re-render.
//! Presets open and save as RON, with built-in looks; undo and redo cover every parameter
//! change (slider drags merged, `egui::util::undoer`); screenshots write linear EXR and
//! tonemapped PNG through the still renderer's path; the stats show GPU time per pass from
//! timestamp queries, the CPU frame time and the adapter.
//!
//! The viewport renders in **Interactive** mode by default: temporal reprojection and a
//! reduced march resolution chosen each frame by a [`cloudscape::Governor`] that holds the
//! cloud work inside a budget (33 ms by default). **Still** mode renders the preset's own
//! quality settings as the still renderer does. Animated presets (wind, evolution) play with
//! the Play button.

pub mod camera;
pub mod panels;
pub mod viewport;

use camera::CameraMode;
use cloudscape::{DebugView, Preset};
use egui::util::undoer::Undoer;
use std::path::PathBuf;
use std::time::Instant;
use viewport::Viewport;

/// Command-line options of the editor.
#[derive(Clone, Debug)]
pub struct EditorOptions {
    /// A preset to open at start.
    pub preset: Option<PathBuf>,
    /// Quit after this many rendered frames (for smoke tests).
    pub frames: Option<u64>,
    /// With `frames`: a screenshot of the window written here before quitting.
    pub screenshot: Option<PathBuf>,
    /// Interactive mode's budget, milliseconds.
    pub budget_ms: f64,
    /// Start in Still mode.
    pub still: bool,
    /// Viewport resolution as a fraction of its pixels.
    pub render_scale: f32,
    /// Set when a scripted run (`frames`, `screenshot`) fails: the binary then exits non-zero.
    pub failed: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

impl Default for EditorOptions {
    fn default() -> Self {
        Self {
            preset: None,
            frames: None,
            screenshot: None,
            budget_ms: 33.0,
            still: false,
            render_scale: 0.5,
            failed: Default::default(),
        }
    }
}

/// How the viewport renders.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderMode {
    /// Temporal reprojection and reduced resolution, chosen by the governor to hold the budget.
    Interactive,
    /// The preset's own quality settings, as the still renderer uses them.
    Still,
}

/// The debug views offered in the UI.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DebugChoice {
    /// The lit image.
    Final,
    /// Cloud opacity.
    Density,
    /// A horizontal density slice at `slice_height`.
    DensitySlice,
    /// View transmittance.
    Transmittance,
    /// Samples per pixel.
    Steps,
}

/// The editor's whole state.
pub struct EditorApp {
    /// The preset being edited: the source of truth of every parameter.
    pub preset: Preset,
    undoer: Undoer<Preset>,
    /// The preset file path field (Open and Save As use it).
    pub preset_path: String,
    /// The file the preset was last opened from or saved to (Save writes it); `None` until
    /// then, when Save writes the path in the field.
    pub current_file: Option<String>,
    /// The last message, and whether it is an error.
    pub status: Option<(String, bool)>,
    /// The viewport.
    pub viewport: Viewport,
    /// Orbit or fly.
    pub camera_mode: CameraMode,
    /// What the viewport shows.
    pub debug: DebugChoice,
    /// Height fraction of the density slice view.
    pub slice_height: f32,
    /// Viewport resolution as a fraction of its pixels (the image is scaled up to fit).
    pub render_scale: f32,
    /// Interactive (governed) or Still rendering.
    pub mode: RenderMode,
    /// Holds the cloud work inside its budget in Interactive mode.
    pub governor: cloudscape::Governor,
    /// Whether the animation plays.
    pub playing: bool,
    /// Animation time, seconds.
    pub time: f64,
    /// Frames per second of the UI, smoothed.
    pub fps: f32,
    viewport_pixels: (u32, u32),
    /// Screenshot size (0 = the viewport's size) and base path.
    pub shot_size: [u32; 2],
    /// Screenshot base path (without extension).
    pub shot_path: String,
    /// The glTF path field.
    pub model_path: String,
    options: EditorOptions,
    last_frame: Option<Instant>,
    /// CPU time of the last UI frame, milliseconds.
    pub cpu_frame_ms: f32,
    adapter: String,
    screenshot_requested: bool,
    smoke_start: Option<Instant>,
    screenshot_slot: std::sync::Arc<std::sync::Mutex<Option<std::sync::Arc<egui::ColorImage>>>>,
    /// eframe's wgpu state (device, queue, egui renderer), kept for readbacks.
    pub render_state: Option<egui_wgpu::RenderState>,
    /// Set by wgpu's device-lost callback; the next frame recovers (see
    /// [`device_lost`](Self::device_lost)).
    lost: std::sync::Arc<std::sync::Mutex<Option<String>>>,
    /// How many times the viewport was rebuilt after a device loss.
    pub recoveries: u32,
}

impl EditorApp {
    /// Creates the app; `cc` must carry eframe's wgpu render state.
    pub fn new(cc: &eframe::CreationContext<'_>, options: EditorOptions) -> Self {
        // wgpu's default handler panics on an error outside an error scope: log it instead (the
        // library captures the errors of its own calls; this is the net under everything else).
        let lost: std::sync::Arc<std::sync::Mutex<Option<String>>> = Default::default();
        if let Some(rs) = &cc.wgpu_render_state {
            rs.device.on_uncaptured_error(std::sync::Arc::new(|e: wgpu::Error| {
                eprintln!("cloudscape-editor: uncaptured wgpu error: {e}");
            }));
            // A lost device (driver reset, GPU removed) is shown and recovered from on the next
            // frame, instead of a panic at the next call.
            let slot = lost.clone();
            let ctx = cc.egui_ctx.clone();
            rs.device.set_device_lost_callback(move |reason, message| {
                log::error!("the GPU device was lost ({reason:?}): {message}");
                *slot.lock().unwrap_or_else(|p| p.into_inner()) = Some(format!("{reason:?}: {message}"));
                ctx.request_repaint();
            });
        }
        let adapter = cc
            .wgpu_render_state
            .as_ref()
            .map(|rs| {
                let info = rs.adapter.get_info();
                format!("{} ({:?})", info.name, info.backend)
            })
            .unwrap_or_else(|| "no wgpu render state".into());
        let mut app = Self {
            preset: Preset::default(),
            undoer: Undoer::default(),
            preset_path: "cloudscape.ron".into(),
            current_file: None,
            status: None,
            viewport: Viewport::default(),
            camera_mode: CameraMode::Orbit,
            debug: DebugChoice::Final,
            slice_height: 0.3,
            render_scale: options.render_scale.clamp(0.25, 1.0),
            mode: if options.still { RenderMode::Still } else { RenderMode::Interactive },
            governor: cloudscape::Governor::new(options.budget_ms),
            playing: false,
            time: 0.0,
            fps: 0.0,
            viewport_pixels: (1, 1),
            shot_size: [0, 0],
            shot_path: "cloudscape-shot".into(),
            model_path: String::new(),
            options: options.clone(),
            last_frame: None,
            cpu_frame_ms: 0.0,
            adapter,
            screenshot_requested: false,
            smoke_start: None,
            screenshot_slot: Default::default(),
            render_state: cc.wgpu_render_state.clone(),
            lost,
            recoveries: 0,
        };
        if let Some(path) = options.preset {
            app.preset_path = path.display().to_string();
            app.open_preset();
        }
        app
    }

    /// Loads the preset at `preset_path`; on error the current preset stays and the error shows.
    pub fn open_preset(&mut self) {
        match Preset::load(self.preset_path.trim()) {
            Ok(p) => {
                self.preset = p;
                self.current_file = Some(self.preset_path.trim().to_string());
                self.status = Some((format!("opened {}", self.preset_path), false));
            }
            Err(e) => self.status = Some((e.to_string(), true)),
        }
    }

    /// Save: writes the preset to the file it was opened from or last saved to (the path in
    /// the field when there is none yet).
    pub fn save_preset(&mut self) {
        let path = self.current_file.clone().unwrap_or_else(|| self.preset_path.trim().to_string());
        self.write_preset(path);
    }

    /// Save As: writes the preset to the path in the field, which becomes the current file.
    pub fn save_preset_as(&mut self) {
        self.write_preset(self.preset_path.trim().to_string());
    }

    fn write_preset(&mut self, path: String) {
        self.status = Some(match self.preset.save(&path) {
            Ok(()) => {
                let message = format!("saved {path}");
                self.current_file = Some(path);
                (message, false)
            }
            Err(e) => (e.to_string(), true),
        });
    }

    /// Undoes the last parameter change.
    pub fn undo(&mut self) {
        if let Some(p) = self.undoer.undo(&self.preset) {
            self.preset = p.clone();
        }
    }

    /// Redoes the last undone change.
    pub fn redo(&mut self) {
        if let Some(p) = self.undoer.redo(&self.preset) {
            self.preset = p.clone();
        }
    }

    /// The cloud pass's debug view for the current choice.
    pub fn debug_view(&self) -> DebugView {
        match self.debug {
            DebugChoice::Final => DebugView::Final,
            DebugChoice::Density => DebugView::Density,
            DebugChoice::DensitySlice => DebugView::DensitySlice(self.slice_height),
            DebugChoice::Transmittance => DebugView::Transmittance,
            DebugChoice::Steps => DebugView::Steps,
        }
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        let redo = KeyboardShortcut::new(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
        let undo = KeyboardShortcut::new(Modifiers::COMMAND, Key::Z);
        // Check the longer shortcut first: Ctrl+Shift+Z also matches Ctrl+Z's keys.
        if ctx.input_mut(|i| i.consume_shortcut(&redo)) {
            self.redo();
        } else if ctx.input_mut(|i| i.consume_shortcut(&undo)) {
            self.undo();
        }
    }

    fn presets_panel(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Presets").default_open(true).show(ui, |ui| {
            ui.horizontal(|ui| {
                ui.label("file");
                ui.text_edit_singleline(&mut self.preset_path)
                    .on_hover_text("Preset file (RON) for Open, Save and Save As");
            });
            ui.horizontal(|ui| {
                if ui.button("New").on_hover_text("Start from the default preset").clicked() {
                    self.preset = Preset::default();
                }
                if ui.button("Open").on_hover_text("Load the preset file").clicked() {
                    self.open_preset();
                }
                let current = self.current_file.clone().unwrap_or_else(|| self.preset_path.trim().to_string());
                if ui.button("Save").on_hover_text(format!("Write the preset to {current}")).clicked() {
                    self.save_preset();
                }
                if ui
                    .button("Save As")
                    .on_hover_text("Write the preset to the path in the file field, which Save then writes")
                    .clicked()
                {
                    self.save_preset_as();
                }
            });
            ui.horizontal_wrapped(|ui| {
                for (name, preset) in cloudscape::builtin_presets() {
                    if ui.button(name).on_hover_text("Load this built-in preset").clicked() {
                        self.preset = preset;
                        self.status = Some((format!("built-in preset {name}"), false));
                    }
                }
            });
            ui.horizontal(|ui| {
                ui.label("glTF");
                ui.text_edit_singleline(&mut self.model_path).on_hover_text("A .gltf or .glb file to add to the scene");
                if ui.button("Add model").clicked() {
                    match cloudscape::load_gltf(self.model_path.trim()) {
                        Ok(model) => {
                            let b = model.bounds();
                            self.preset.scene.models.push(cloudscape::ModelParams {
                                path: self.model_path.trim().into(),
                                translation: [0.0, self.preset.scene.ground_height - b.min.y, 0.0],
                                rotation_degrees: [0.0; 3],
                                scale: [1.0; 3],
                            });
                            self.status = Some((format!("added {} ({} meshes)", model.name, model.parts.len()), false));
                        }
                        Err(e) => self.status = Some((e.to_string(), true)),
                    }
                }
            });
        });
    }

    fn view_panel(&mut self, ui: &mut egui::Ui, rs: Option<&egui_wgpu::RenderState>) {
        egui::CollapsingHeader::new("View").default_open(true).show(ui, |ui| {
            ui.horizontal_wrapped(|ui| {
                for (choice, label, tip) in [
                    (DebugChoice::Final, "Final", "The lit image"),
                    (DebugChoice::Density, "Density", "Cloud opacity 1 - T, no lighting"),
                    (DebugChoice::DensitySlice, "Slice", "A horizontal slice of the density volume"),
                    (DebugChoice::Transmittance, "Transmittance", "View transmittance T"),
                    (DebugChoice::Steps, "Steps", "Samples per pixel (heatmap)"),
                ] {
                    ui.selectable_value(&mut self.debug, choice, label).on_hover_text(tip);
                }
            });
            if self.debug == DebugChoice::DensitySlice {
                ui.add(egui::Slider::new(&mut self.slice_height, 0.0..=1.0).text("slice height"))
                    .on_hover_text("Height of the slice as a fraction of the domain");
            }
            ui.add(egui::Slider::new(&mut self.render_scale, 0.25..=1.0).text("render scale"))
                .on_hover_text("Viewport resolution as a fraction of its pixels; lower is faster");
            ui.horizontal(|ui| {
                ui.selectable_value(&mut self.mode, RenderMode::Interactive, "Interactive").on_hover_text(
                    "Temporal reprojection and reduced cloud resolution, adapted each frame to hold the budget",
                );
                ui.selectable_value(&mut self.mode, RenderMode::Still, "Still")
                    .on_hover_text("The preset's own quality settings, as the still renderer renders them");
            });
            if self.mode == RenderMode::Interactive {
                let mut budget = self.governor.budget_ms() as f32;
                if ui
                    .add(egui::Slider::new(&mut budget, 4.0..=500.0).logarithmic(true).text("budget ms"))
                    .on_hover_text("GPU time per frame for the clouds (march + upscale) the governor aims for")
                    .changed()
                {
                    self.governor.set_budget(budget as f64);
                }
            }
            ui.horizontal(|ui| {
                let label = if self.playing { "Pause" } else { "Play" };
                if ui.button(label).on_hover_text("Play the animation (the preset's Animation group)").clicked() {
                    self.playing = !self.playing;
                }
                ui.add(egui::DragValue::new(&mut self.time).speed(0.1).range(0.0..=1.0e6).suffix(" s"))
                    .on_hover_text("Animation time");
            });
            ui.horizontal(|ui| {
                ui.selectable_value(&mut self.camera_mode, CameraMode::Orbit, "Orbit")
                    .on_hover_text("Drag to orbit, wheel to zoom, right drag or Shift+drag to pan");
                ui.selectable_value(&mut self.camera_mode, CameraMode::Fly, "Fly")
                    .on_hover_text("WASD to move, Q/E down/up, drag to look");
            });
            ui.horizontal(|ui| {
                ui.label("screenshot");
                ui.add(egui::DragValue::new(&mut self.shot_size[0]).range(0..=8192).prefix("w "));
                ui.add(egui::DragValue::new(&mut self.shot_size[1]).range(0..=8192).prefix("h "));
                ui.text_edit_singleline(&mut self.shot_path)
                    .on_hover_text("Base path: writes .exr (linear) and .png (tonemapped)");
            });
            if ui
                .button("Screenshot")
                .on_hover_text("EXR + PNG at the viewport's full size, or at w x h when both are set")
                .clicked()
            {
                if let Some(rs) = rs {
                    self.status = Some(match self.screenshot(rs) {
                        Ok(msg) => (msg, false),
                        Err(e) => (e, true),
                    });
                }
            }
        });
    }

    /// Writes `shot_path`.exr and .png, at the viewport size or at `shot_size`.
    pub fn screenshot(&mut self, rs: &egui_wgpu::RenderState) -> Result<String, String> {
        let base = self.shot_path.trim().to_string();
        let (exr, png) = (format!("{base}.exr"), format!("{base}.png"));
        let (device, queue) = (&rs.device, &rs.queue);
        let write = |r: &cloudscape::Renderer| -> Result<(u32, u32), String> {
            let hdr = r.read_hdr(device, queue).map_err(|e| e.to_string())?;
            hdr.write_exr(&exr).map_err(|e| e.to_string())?;
            let ldr = r.read_ldr(device, queue).map_err(|e| e.to_string())?;
            cloudscape::write_png(&png, hdr.width, hdr.height, &ldr).map_err(|e| e.to_string())?;
            Ok((hdr.width, hdr.height))
        };
        // The still renderer's path, at the chosen size or the viewport's full pixel size.
        let (w, h) = if self.shot_size[0] > 0 && self.shot_size[1] > 0 {
            (self.shot_size[0], self.shot_size[1])
        } else {
            self.viewport_pixels
        };
        let desc = cloudscape::RendererDescriptor::new(w, h);
        let mut r = cloudscape::Renderer::new(device, queue, &self.preset, &desc).map_err(|e| e.to_string())?;
        r.set_debug_view(self.debug_view());
        // At the animation's time, and converged: with a temporal subset n, each frame marches
        // 1/n² of the pixels. After n² unchanged frames the history is taken as exact, and one
        // more Bayer cycle replaces the pixels clamped before that: 2n² frames give the image
        // of the subset off, exactly.
        r.set_time(self.time);
        let n = self.preset.quality.temporal_subset.max(1);
        let frames = if n > 1 { 2 * n * n } else { 1 };
        for _ in 0..frames {
            r.render(device, queue).map_err(|e| e.to_string())?;
        }
        let (w, h) = write(&r)?;
        Ok(format!("wrote {exr} and {png} ({w}x{h})"))
    }

    fn stats_panel(&self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("Stats").default_open(true).show(ui, |ui| {
            let t = &self.viewport.timings;
            let f = |v: Option<f64>| v.map_or("n/a".to_string(), |ms| format!("{ms:.1} ms"));
            ui.label(format!("adapter: {}", self.adapter));
            egui::Grid::new("stats").show(ui, |ui| {
                ui.label(if self.preset.layer.enabled {
                    "layer noise (last bake)"
                } else {
                    "density (last regeneration)"
                });
                ui.label(f(self.viewport.density_ms));
                ui.end_row();
                for (name, v) in [
                    ("gbuffer", t.gbuffer_ms),
                    ("shadow", t.shadow_ms),
                    ("cloud march", t.clouds_ms),
                    ("resolve + upscale", t.upscale_ms),
                    ("tonemap", t.tonemap_ms),
                ] {
                    ui.label(name);
                    ui.label(f(v));
                    ui.end_row();
                }
                ui.label("prepare + record (CPU)");
                ui.label(format!("{:.1} ms", t.cpu_ms));
                ui.end_row();
                ui.label("UI frame (CPU)");
                ui.label(format!("{:.1} ms", self.cpu_frame_ms));
                ui.end_row();
                ui.label("fps");
                ui.label(format!("{:.1}", self.fps));
                ui.end_row();
                if let Some(r) = self.viewport.renderer() {
                    let (w, h) = r.cloud_size();
                    ui.label("cloud buffer");
                    ui.label(format!("{w}x{h}"));
                    ui.end_row();
                }
                ui.label("mode");
                ui.label(match self.mode {
                    RenderMode::Interactive => {
                        let r = self.governor.rung();
                        format!(
                            "interactive: level {}/{}, scale {:.2}, 1/{} px, {:.0}% steps, budget {:.0} ms",
                            self.governor.level(),
                            cloudscape::GOVERNOR_LADDER.len() - 1,
                            r.resolution_scale,
                            r.temporal_subset * r.temporal_subset,
                            r.steps_fraction * 100.0,
                            self.governor.budget_ms()
                        )
                    }
                    RenderMode::Still => "still (the preset's quality)".to_string(),
                });
                ui.end_row();
            });
            ui.small("density: CPU wall time of its own submission; the others: GPU timestamps");
        });
    }

    fn viewport_input(&mut self, ui: &egui::Ui, response: &egui::Response) {
        let cam = &mut self.preset.camera;
        let drag = response.drag_delta();
        let pan_drag = response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
            || (response.dragged_by(egui::PointerButton::Primary) && ui.input(|i| i.modifiers.shift));
        match self.camera_mode {
            CameraMode::Orbit => {
                if pan_drag {
                    camera::pan(cam, drag, response.rect.height());
                } else if response.dragged_by(egui::PointerButton::Primary) {
                    camera::orbit(cam, drag);
                }
                if response.hovered() {
                    let scroll = ui.input(|i| i.smooth_scroll_delta.y);
                    if scroll != 0.0 {
                        camera::zoom(cam, scroll);
                    }
                }
            }
            CameraMode::Fly => {
                if response.dragged() {
                    camera::look(cam, drag);
                }
                let (f, r, u, dt) = ui.input(|i| {
                    let k = |key| if i.key_down(key) { 1.0 } else { 0.0 };
                    (
                        k(egui::Key::W) - k(egui::Key::S),
                        k(egui::Key::D) - k(egui::Key::A),
                        k(egui::Key::E) - k(egui::Key::Q),
                        i.stable_dt.min(0.1),
                    )
                });
                if f != 0.0 || r != 0.0 || u != 0.0 {
                    camera::fly(cam, f, r, u, dt);
                    ui.ctx().request_repaint();
                }
            }
        }
    }

    /// Recovers from a lost GPU device (wgpu's device-lost callback calls this through the
    /// next frame; tests call it directly): says so in the status line, drops the viewport's
    /// renderer, its passes and its texture, and lets the next frame build them again from the
    /// current preset on the device eframe holds. (eframe owns the device and cannot swap it:
    /// when that device is gone for good, the viewport shows the creation error and the rest
    /// of the editor stays usable, so the preset can be saved.)
    pub fn device_lost(&mut self, message: &str, rs: Option<&egui_wgpu::RenderState>) {
        self.status = Some((
            format!("the GPU device was lost ({message}); the renderer is rebuilt from the current preset"),
            true,
        ));
        self.viewport.reset(rs);
        self.recoveries += 1;
    }

    /// One UI frame (the body of `eframe::App::ui`).
    pub fn frame(&mut self, ui: &mut egui::Ui, rs: Option<&egui_wgpu::RenderState>) {
        let start = Instant::now();
        let ctx = ui.ctx().clone();
        let lost = self.lost.lock().unwrap_or_else(|p| p.into_inner()).take();
        if let Some(message) = lost {
            self.device_lost(&message, rs);
        }
        self.shortcuts(&ctx);
        egui::Panel::left("parameters").resizable(true).default_size(380.0).show(ui, |ui| {
            egui::ScrollArea::vertical().show(ui, |ui| {
                ui.heading("Cloudscape");
                if let Some((msg, is_error)) = &self.status {
                    let color =
                        if *is_error { egui::Color32::from_rgb(230, 80, 60) } else { ui.visuals().text_color() };
                    ui.colored_label(color, msg);
                }
                if let Some(e) = &self.viewport.error {
                    ui.colored_label(egui::Color32::from_rgb(230, 80, 60), format!("render: {e}"));
                }
                ui.horizontal(|ui| {
                    if ui
                        .add_enabled(self.undoer.has_undo(&self.preset), egui::Button::new("Undo"))
                        .on_hover_text("Ctrl+Z")
                        .clicked()
                    {
                        self.undo();
                    }
                    if ui
                        .add_enabled(self.undoer.has_redo(&self.preset), egui::Button::new("Redo"))
                        .on_hover_text("Ctrl+Shift+Z")
                        .clicked()
                    {
                        self.redo();
                    }
                });
                self.presets_panel(ui);
                self.view_panel(ui, rs);
                self.stats_panel(ui);
                ui.separator();
                panels::parameter_panels(ui, &mut self.preset);
            });
        });
        egui::CentralPanel::default().show(ui, |ui| {
            let size = ui.available_size();
            let px = (size * ui.ctx().pixels_per_point()).round();
            self.viewport_pixels = ((px.x as u32).max(1), (px.y as u32).max(1));
            let scaled = (px * self.render_scale).round();
            let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
            if let Some(rs) = rs {
                let debug = self.debug_view();
                let mut shown = self.preset.clone();
                if self.mode == RenderMode::Interactive {
                    shown.quality = self.governor.apply(&self.preset.quality);
                }
                let size = (scaled.x as u32, scaled.y as u32);
                let texture = self.viewport.update(rs, &shown, debug, size, self.time);
                if self.viewport.fresh_timings && self.mode == RenderMode::Interactive {
                    let t = &self.viewport.timings;
                    let ms = match (t.clouds_ms, t.upscale_ms) {
                        (Some(a), b) => a + b.unwrap_or(0.0),
                        _ => t.cpu_ms,
                    };
                    self.governor.update(ms);
                }
                if self.viewport.is_converging() || self.playing {
                    ui.ctx().request_repaint();
                }
                if let Some(id) = texture {
                    ui.painter().image(
                        id,
                        rect,
                        egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                        egui::Color32::WHITE,
                    );
                }
            } else {
                ui.label("no wgpu render state: run with the wgpu renderer");
            }
            self.viewport_input(ui, &response);
        });
        // Every change lands in the undo history; changes within a second (a slider drag)
        // merge into one step.
        self.undoer.feed_state(ctx.input(|i| i.time), &self.preset);
        if let Some(last) = self.last_frame {
            let dt = start.duration_since(last).as_secs_f64();
            if self.playing {
                self.time += dt.min(0.25);
            }
            if dt > 0.0 {
                self.fps = if self.fps > 0.0 { 0.9 * self.fps + 0.1 / dt as f32 } else { 1.0 / dt as f32 };
            }
        }
        self.cpu_frame_ms = start.elapsed().as_secs_f32() * 1.0e3;
        self.last_frame = Some(start);
        self.smoke_test(&ctx);
    }

    fn smoke_test(&mut self, ctx: &egui::Context) {
        let Some(frames) = self.options.frames else {
            return;
        };
        ctx.request_repaint();
        if self.viewport.frames == 1 && self.smoke_start.is_none() {
            self.smoke_start = Some(Instant::now());
        }
        if self.viewport.frames < frames {
            // Re-render every frame, as if the camera moved, to measure steady frames.
            self.viewport.invalidate();
            return;
        }
        if let (Some(start), false) = (self.smoke_start, self.screenshot_requested) {
            let n = self.viewport.frames.saturating_sub(1).max(1);
            let secs = start.elapsed().as_secs_f64();
            let (w, h) = self.viewport.renderer().map_or((0, 0), |r| r.size());
            println!("{n} frames in {secs:.2} s: {:.2} fps at {w}x{h} ({})", n as f64 / secs, self.adapter);
        }
        match self.options.screenshot.clone() {
            Some(path) => {
                let shot = self.screenshot_slot.lock().ok().and_then(|mut s| s.take());
                if let Some(image) = shot {
                    let [w, h] = image.size;
                    let bytes: Vec<u8> = image.pixels.iter().flat_map(|c| c.to_array()).collect();
                    match cloudscape::write_png(&path, w as u32, h as u32, &bytes) {
                        Ok(()) => println!("wrote {}", path.display()),
                        Err(e) => {
                            eprintln!("error: screenshot: {e}");
                            self.options.failed.store(true, std::sync::atomic::Ordering::SeqCst);
                        }
                    }
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                } else if !self.screenshot_requested {
                    self.screenshot_requested = true;
                    let slot = self.screenshot_slot.clone();
                    let repaint = ctx.clone();
                    ctx.send_viewport_cmd(egui::ViewportCommand::Screenshot(egui::ScreenshotCallback::new(
                        move |image| {
                            if let Ok(mut s) = slot.lock() {
                                *s = Some(image);
                            }
                            repaint.request_repaint();
                        },
                    )));
                }
            }
            None => {
                self.screenshot_requested = true;
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
        }
    }
}

impl eframe::App for EditorApp {
    fn ui(&mut self, ui: &mut egui::Ui, frame: &mut eframe::Frame) {
        let rs = frame.wgpu_render_state().cloned().or_else(|| self.render_state.clone());
        self.frame(ui, rs.as_ref());
    }
}

/// eframe's options for a Cloudscape window of `size` points titled `title`: the wgpu renderer
/// on a new device with the adapter's limits and, when it has them, timestamp queries (the
/// per-pass GPU times). The editor and the flight example use it.
pub fn native_options(title: &str, size: [f32; 2]) -> eframe::NativeOptions {
    let mut setup = egui_wgpu::WgpuSetupCreateNew::without_display_handle();
    setup.device_descriptor = std::sync::Arc::new(|adapter: &wgpu::Adapter| wgpu::DeviceDescriptor {
        label: Some("cloudscape device"),
        required_features: adapter.features() & wgpu::Features::TIMESTAMP_QUERY,
        required_limits: adapter.limits(),
        ..Default::default()
    });
    eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_inner_size(size).with_title(title),
        renderer: eframe::Renderer::Wgpu,
        wgpu_options: egui_wgpu::WgpuConfiguration {
            wgpu_setup: egui_wgpu::WgpuSetup::CreateNew(setup),
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Value parsers of the windowed binaries' flags (the editor, the flight example): each error
/// reaches the user as `invalid value … for '--flag <NAME>': …`.
pub mod args {
    /// A window size in points, 200 to 16384.
    pub fn window_size(s: &str) -> Result<f32, String> {
        match s.parse::<f32>() {
            Ok(v) if v.is_finite() && (200.0..=16384.0).contains(&v) => Ok(v),
            _ => Err("must be a window size in points between 200 and 16384".into()),
        }
    }

    /// A positive budget in milliseconds.
    pub fn budget(s: &str) -> Result<f64, String> {
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
            _ => Err("must be a positive number of milliseconds".into()),
        }
    }

    /// A render scale, 0.25 to 1.
    pub fn render_scale(s: &str) -> Result<f32, String> {
        match s.parse::<f32>() {
            Ok(v) if (0.25..=1.0).contains(&v) => Ok(v),
            _ => Err("must be between 0.25 and 1".into()),
        }
    }
}
