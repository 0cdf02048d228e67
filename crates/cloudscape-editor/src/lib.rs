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
//! The open preset file is watched: an edit made outside the editor applies at once (a file
//! that no longer loads leaves the preset as it was and says why). **Paint the weather**: the
//! cloud layers' weather map as a 2D view with a brush (coverage, type or density; size,
//! strength, erase), live in the viewport, in the undo history, saved and loaded as PNG
//! ([`weather`]). **A/B**: a snapshot of the current look shown beside the live one, or split
//! with it, from the same camera.
//!
//! The viewport renders in **Interactive** mode by default: temporal reprojection and a
//! reduced march resolution chosen each frame by a [`cloudscape::Governor`] that holds the
//! cloud work inside a budget (33 ms by default). **Still** mode renders the preset's own
//! quality settings as the still renderer does. Animated presets (wind, evolution) play with
//! the Play button.

pub mod blit;
pub mod camera;
pub mod panels;
pub mod viewport;
pub mod weather;

use camera::CameraMode;
use cloudscape::{DebugView, Preset};
use egui::util::undoer::Undoer;
use std::path::PathBuf;
use std::sync::Arc;
use std::time::Instant;
use viewport::Viewport;
use weather::{Brush, Channel, WeatherCanvas};

/// What undo and redo restore: the preset and the painted weather map.
#[derive(Clone, Debug, PartialEq)]
struct EditState {
    preset: Preset,
    weather: Option<Arc<WeatherCanvas>>,
}

/// How the A/B comparison shows the snapshot (A) and the live look (B).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compare {
    /// Only the live look.
    Off,
    /// A on the left half, B on the right, each the whole view.
    SideBySide,
    /// One view: A left of the divider, B right of it.
    Split,
}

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
    undoer: Undoer<EditState>,
    /// The weather map being painted (shown on the cloud layers in place of the preset's);
    /// `None` when not painting.
    pub weather: Option<Arc<WeatherCanvas>>,
    /// The weather brush.
    pub brush: Brush,
    /// The weather map PNG path field (Save map, Load map).
    pub weather_path: String,
    /// Where the pointer was in the map during the current stroke.
    stroke_at: Option<[f32; 2]>,
    /// The map view's texture and the canvas it shows.
    map_texture: Option<(egui::TextureHandle, Arc<WeatherCanvas>)>,
    /// The A/B snapshot: the look (the preset but its camera) and the weather map it had.
    pub snapshot: Option<(Preset, Option<Arc<WeatherCanvas>>)>,
    /// How A and B are shown.
    pub compare: Compare,
    /// The split view's divider, fraction of the width.
    pub split: f32,
    /// Renders the snapshot.
    pub snapshot_viewport: Viewport,
    /// The current file's modification time and length when it was last read or written (hot
    /// reload).
    file_stamp: Option<(std::time::SystemTime, u64)>,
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
    /// Where the viewport's image was drawn last frame, in points.
    pub viewport_rect: egui::Rect,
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
            weather: None,
            brush: Brush::default(),
            weather_path: "weather.png".into(),
            stroke_at: None,
            map_texture: None,
            snapshot: None,
            compare: Compare::Off,
            split: 0.5,
            snapshot_viewport: Viewport::default(),
            file_stamp: None,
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
            viewport_rect: egui::Rect::NOTHING,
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
        let path = self.preset_path.trim().to_string();
        let stamp = modified(&path);
        match Preset::load(&path) {
            Ok(p) => {
                self.preset = p;
                self.current_file = Some(path.clone());
                self.file_stamp = stamp;
                self.status = Some((format!("opened {path}"), false));
            }
            Err(e) => self.status = Some((e.to_string(), true)),
        }
    }

    /// Hot reload: when the current file changed on disk since it was last read or written,
    /// loads it again (an undoable change); a file that no longer loads leaves the preset as
    /// it is and shows the error. Called every frame (one `stat`).
    pub fn check_preset_file(&mut self) {
        let Some(path) = self.current_file.clone() else {
            return;
        };
        let stamp = modified(&path);
        if stamp.is_none() || stamp == self.file_stamp {
            return;
        }
        self.file_stamp = stamp;
        match Preset::load(&path) {
            Ok(p) => {
                if p != self.preset {
                    self.preset = p;
                }
                self.status = Some((format!("reloaded {path} (changed on disk)"), false));
            }
            Err(e) => {
                self.status = Some((format!("{path} changed on disk but does not load; kept the preset: {e}"), true))
            }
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
                // Our own write is not an outside edit.
                self.file_stamp = modified(&path);
                self.current_file = Some(path);
                (message, false)
            }
            Err(e) => (e.to_string(), true),
        });
    }

    fn edit_state(&self) -> EditState {
        EditState { preset: self.preset.clone(), weather: self.weather.clone() }
    }

    /// Undoes the last parameter change or weather stroke.
    pub fn undo(&mut self) {
        if let Some(s) = self.undoer.undo(&self.edit_state()) {
            self.preset = s.preset.clone();
            self.weather = s.weather.clone();
        }
    }

    /// Redoes the last undone change.
    pub fn redo(&mut self) {
        if let Some(s) = self.undoer.redo(&self.edit_state()) {
            self.preset = s.preset.clone();
            self.weather = s.weather.clone();
        }
    }

    /// Starts painting from the weather map the viewport shows (read back from the GPU: the
    /// procedural map, or the preset's PNG), or a uniform map when there is none yet.
    pub fn start_painting(&mut self, rs: Option<&egui_wgpu::RenderState>) {
        let shown = rs.zip(self.viewport.renderer()).and_then(|(rs, r)| {
            let noise = r.density_pass().noise()?;
            let t = noise.weather();
            let rgba = cloudscape::read_texture(&rs.device, &rs.queue, t).ok()?;
            WeatherCanvas::from_rgba(t.width(), rgba).filter(|_| t.width() == t.height())
        });
        self.weather = Some(Arc::new(shown.unwrap_or_else(|| WeatherCanvas::uniform(0.5))));
        self.status = Some(("painting the weather: drag on the map (right drag erases)".into(), false));
    }

    /// Paints `brush` from `from` to `to` (map coordinates) over `seconds`.
    pub fn paint(&mut self, from: [f32; 2], to: [f32; 2], seconds: f32, erase: bool) {
        let mut brush = self.brush;
        brush.erase ^= erase;
        let canvas = self.weather.get_or_insert_with(|| Arc::new(WeatherCanvas::uniform(0.5)));
        // A new map for each change: the undo history keeps the old one.
        Arc::make_mut(canvas).stroke(&brush, from, to, seconds);
    }

    /// Writes the painted map to `weather_path` and points `layer.weather_map` at it.
    pub fn save_weather(&mut self) {
        let path = PathBuf::from(self.weather_path.trim());
        self.status = Some(match self.weather.as_ref().map(|w| w.save_png(&path)) {
            Some(Ok(())) => {
                self.preset.layer.weather_map = Some(path.clone());
                (format!("saved the weather map to {} (layer.weather_map)", path.display()), false)
            }
            Some(Err(e)) => (e, true),
            None => ("nothing painted yet".into(), true),
        });
    }

    /// Loads the PNG at `weather_path` into the painting.
    pub fn load_weather(&mut self) {
        let path = PathBuf::from(self.weather_path.trim());
        self.status = Some(match WeatherCanvas::load_png(&path) {
            Ok(c) => {
                self.weather = Some(Arc::new(c));
                (format!("painting {}", path.display()), false)
            }
            Err(e) => (e, true),
        });
    }

    /// Where the camera is on the lowest layer's weather map (map coordinates; each layer
    /// reads the map at its own offset, and the density slice view shows the lowest).
    pub fn camera_on_map(&self) -> [f32; 2] {
        let layers = &self.preset.layer.layers;
        let lowest = (0..layers.len()).min_by(|&i, &j| layers[i].bottom.total_cmp(&layers[j].bottom)).unwrap_or(0);
        let cam = self.preset.camera.position;
        cloudscape::weather_map_uv(
            &self.preset.layer,
            &self.preset.animation,
            lowest,
            self.time,
            [cam[0] as f64, cam[2] as f64],
        )
    }

    /// Holds the current look (every parameter but the camera, and the painted map) as A.
    pub fn take_snapshot(&mut self) {
        self.snapshot = Some((self.preset.clone(), self.weather.clone()));
        if self.compare == Compare::Off {
            self.compare = Compare::Split;
        }
    }

    fn weather_panel(&mut self, ui: &mut egui::Ui, rs: Option<&egui_wgpu::RenderState>) {
        egui::CollapsingHeader::new("Weather painting").default_open(false).show(ui, |ui| {
            if !self.preset.layer.enabled {
                ui.label("The weather map belongs to the cloud layers (Layers: enabled).");
                return;
            }
            ui.horizontal(|ui| {
                if self.weather.is_none() {
                    if ui.button("Paint").on_hover_text("Start from the map the viewport shows").clicked() {
                        self.start_painting(rs);
                    }
                } else if ui
                    .button("Stop")
                    .on_hover_text("Back to the preset's weather map (Save map keeps the painting)")
                    .clicked()
                {
                    self.weather = None;
                }
                ui.text_edit_singleline(&mut self.weather_path).on_hover_text("PNG path for Save map and Load map");
            });
            ui.horizontal(|ui| {
                if ui
                    .add_enabled(self.weather.is_some(), egui::Button::new("Save map"))
                    .on_hover_text("Write the PNG and set layer.weather_map to it")
                    .clicked()
                {
                    self.save_weather();
                }
                if ui.button("Load map").on_hover_text("Paint on this PNG").clicked() {
                    self.load_weather();
                }
            });
            ui.horizontal(|ui| {
                for (c, label) in
                    [(Channel::Coverage, "coverage"), (Channel::Type, "type"), (Channel::Density, "density")]
                {
                    ui.selectable_value(&mut self.brush.channel, c, label);
                }
                ui.checkbox(&mut self.brush.erase, "erase");
            });
            ui.add(egui::Slider::new(&mut self.brush.radius, 0.005..=0.5).logarithmic(true).text("brush size"))
                .on_hover_text("Radius, fraction of the map's side");
            ui.add(egui::Slider::new(&mut self.brush.strength, 0.05..=8.0).logarithmic(true).text("strength"))
                .on_hover_text("Change per second of painting at the brush's centre");
            let Some(canvas) = self.weather.clone() else {
                return;
            };
            let side = ui.available_width().min(300.0);
            // The texture is kept (a dropped handle frees it) and updated when the map changes.
            match &mut self.map_texture {
                Some((_, shown)) if Arc::ptr_eq(shown, &canvas) => {}
                Some((handle, shown)) => {
                    handle.set(canvas.to_color_image(), egui::TextureOptions::NEAREST);
                    *shown = canvas.clone();
                }
                None => {
                    let handle = ui.ctx().load_texture(
                        "cloudscape weather map",
                        canvas.to_color_image(),
                        egui::TextureOptions::NEAREST,
                    );
                    self.map_texture = Some((handle, canvas.clone()));
                }
            }
            let texture = &self.map_texture.as_ref().expect("set above").0;
            let (rect, response) = ui.allocate_exact_size(egui::vec2(side, side), egui::Sense::drag());
            response.widget_info(|| egui::WidgetInfo::labeled(egui::Role::Image, true, "weather map"));
            ui.painter().image(
                texture.id(),
                rect,
                egui::Rect::from_min_max(egui::pos2(0.0, 0.0), egui::pos2(1.0, 1.0)),
                egui::Color32::WHITE,
            );
            // The camera's place on the lowest layer's map.
            let uv = self.camera_on_map();
            let at = rect.min + egui::vec2(uv[0], uv[1]) * side;
            ui.painter().circle_stroke(at, 4.0, egui::Stroke::new(2.0, egui::Color32::from_rgb(255, 80, 60)));
            if let Some(p) = response.hover_pos() {
                ui.painter().circle_stroke(p, self.brush.radius * side, egui::Stroke::new(1.0, egui::Color32::WHITE));
            }
            let pointer = response.interact_pointer_pos().map(|p| {
                let q = (p - rect.min) / side;
                [q.x.clamp(0.0, 1.0), q.y.clamp(0.0, 1.0)]
            });
            let painting = response.dragged_by(egui::PointerButton::Primary)
                || response.dragged_by(egui::PointerButton::Secondary);
            match (pointer, painting) {
                (Some(to), true) => {
                    let from = self.stroke_at.unwrap_or(to);
                    let dt = ui.input(|i| i.stable_dt).clamp(1.0 / 240.0, 0.1);
                    self.paint(from, to, dt, response.dragged_by(egui::PointerButton::Secondary));
                    self.stroke_at = Some(to);
                    ui.ctx().request_repaint();
                }
                _ => self.stroke_at = None,
            }
            ui.small("red ring: the camera on the lowest layer's map; right drag erases");
        });
    }

    fn compare_panel(&mut self, ui: &mut egui::Ui) {
        egui::CollapsingHeader::new("A/B compare").default_open(false).show(ui, |ui| {
            ui.horizontal(|ui| {
                if ui.button("Snapshot A").on_hover_text("Hold the current look (all but the camera) as A").clicked() {
                    self.take_snapshot();
                }
                if ui.add_enabled(self.snapshot.is_some(), egui::Button::new("Clear")).clicked() {
                    self.snapshot = None;
                    self.compare = Compare::Off;
                    // Its renderer and GPU resources go with it.
                    self.snapshot_viewport.reset();
                }
            });
            ui.add_enabled_ui(self.snapshot.is_some(), |ui| {
                ui.horizontal(|ui| {
                    ui.selectable_value(&mut self.compare, Compare::Off, "Off");
                    ui.selectable_value(&mut self.compare, Compare::SideBySide, "Side by side")
                        .on_hover_text("A left, B (live) right");
                    ui.selectable_value(&mut self.compare, Compare::Split, "Split")
                        .on_hover_text("A left of the divider, B (live) right of it");
                });
                if self.compare == Compare::Split {
                    ui.add(egui::Slider::new(&mut self.split, 0.0..=1.0).text("divider"));
                }
            });
        });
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
        // At the animation's time, and converged (`Renderer::render_converged`).
        r.set_time(self.time);
        r.render_converged(device, queue, &mut |_, _| ()).map_err(|e| e.to_string())?;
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
                    ("resolve + upscale + composite", t.upscale_ms),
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
        self.viewport.reset();
        self.snapshot_viewport.reset();
        if let Some(rs) = rs {
            blit::forget(rs);
        }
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
        self.check_preset_file();
        if self.current_file.is_some() {
            // Look at the file again soon even when nothing else happens.
            ctx.request_repaint_after(std::time::Duration::from_millis(500));
        }
        // One copy of the state for the buttons' checks.
        let (can_undo, can_redo) = {
            let state = self.edit_state();
            (self.undoer.has_undo(&state), self.undoer.has_redo(&state))
        };
        // The panels draw no background: the frame is cleared to their colour (`clear_color`),
        // as an egui fill costs lavapipe about 30 ns a pixel (see `blit`): 30 ms a frame at the
        // default window for the two panels.
        let unfilled = |frame: egui::Frame| frame.fill(egui::Color32::TRANSPARENT);
        let side = unfilled(egui::Frame::side_top_panel(ui.style()));
        let central = unfilled(egui::Frame::central_panel(ui.style()));
        egui::Panel::left("parameters").resizable(true).default_size(380.0).frame(side).show(ui, |ui| {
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
                    if ui.add_enabled(can_undo, egui::Button::new("Undo")).on_hover_text("Ctrl+Z").clicked() {
                        self.undo();
                    }
                    if ui.add_enabled(can_redo, egui::Button::new("Redo")).on_hover_text("Ctrl+Shift+Z").clicked() {
                        self.redo();
                    }
                });
                self.presets_panel(ui);
                self.view_panel(ui, rs);
                self.compare_panel(ui);
                self.weather_panel(ui, rs);
                self.stats_panel(ui);
                ui.separator();
                panels::parameter_panels(ui, &mut self.preset);
            });
        });
        egui::CentralPanel::default().frame(central).show(ui, |ui| {
            let size = ui.available_size();
            let px = (size * ui.ctx().pixels_per_point()).round();
            self.viewport_pixels = ((px.x as u32).max(1), (px.y as u32).max(1));
            let compare = if self.snapshot.is_some() { self.compare } else { Compare::Off };
            // Side by side: each look gets half the width.
            let px = if compare == Compare::SideBySide { egui::vec2((px.x * 0.5).floor().max(1.0), px.y) } else { px };
            let scaled = (px * self.render_scale).round();
            let (rect, response) = ui.allocate_exact_size(size, egui::Sense::click_and_drag());
            self.viewport_rect = rect;
            if let Some(rs) = rs {
                let debug = self.debug_view();
                let mut shown = self.preset.clone();
                if self.mode == RenderMode::Interactive {
                    shown.quality = self.governor.apply(&self.preset.quality);
                }
                let size = (scaled.x as u32, scaled.y as u32);
                self.viewport.set_weather(self.weather.clone());
                let still = self.mode == RenderMode::Still;
                self.viewport.still = still;
                self.snapshot_viewport.still = still;
                let texture = self.viewport.update(rs, &shown, debug, size, self.time);
                // A: the snapshot's look from the live camera, at the same quality.
                let snapshot_texture = match (&self.snapshot, compare) {
                    (Some((look, weather)), Compare::SideBySide | Compare::Split) => {
                        let mut a = look.clone();
                        a.camera = shown.camera.clone();
                        a.quality = shown.quality.clone();
                        self.snapshot_viewport.set_weather(weather.clone());
                        self.snapshot_viewport.update(rs, &a, debug, size, self.time)
                    }
                    _ => None,
                };
                if self.viewport.fresh_timings && self.mode == RenderMode::Interactive {
                    let t = &self.viewport.timings;
                    let ms = match (t.clouds_ms, t.upscale_ms) {
                        (Some(a), b) => a + b.unwrap_or(0.0),
                        _ => t.cpu_ms,
                    };
                    self.governor.update(ms);
                }
                let comparing = snapshot_texture.is_some();
                if self.viewport.is_converging()
                    || (comparing && self.snapshot_viewport.is_converging())
                    || self.playing
                {
                    ui.ctx().request_repaint();
                }
                let painter = ui.painter();
                let label = |at: egui::Pos2, text: &str| {
                    painter.text(
                        at,
                        egui::Align2::LEFT_TOP,
                        text,
                        egui::FontId::proportional(14.0),
                        egui::Color32::WHITE,
                    );
                };
                match (compare, snapshot_texture, texture) {
                    (Compare::SideBySide, Some(a), Some(b)) => {
                        let (left, right) = rect.split_left_right_at_fraction(0.5);
                        a.paint(painter, left);
                        b.paint(painter, right);
                        label(left.min + egui::vec2(6.0, 4.0), "A (snapshot)");
                        label(right.min + egui::vec2(6.0, 4.0), "B (live)");
                    }
                    (Compare::Split, Some(a), Some(b)) => {
                        let s = self.split.clamp(0.0, 1.0);
                        let x = rect.min.x + rect.width() * s;
                        let left = egui::Rect::from_min_max(rect.min, egui::pos2(x, rect.max.y));
                        let right = egui::Rect::from_min_max(egui::pos2(x, rect.min.y), rect.max);
                        // Each look over the whole rectangle, clipped to its side of the split.
                        a.paint(&painter.with_clip_rect(left.intersect(painter.clip_rect())), rect);
                        b.paint(&painter.with_clip_rect(right.intersect(painter.clip_rect())), rect);
                        painter.vline(x, rect.y_range(), egui::Stroke::new(2.0, egui::Color32::WHITE));
                        label(rect.min + egui::vec2(6.0, 4.0), "A (snapshot)");
                        label(egui::pos2(x + 6.0, rect.min.y + 4.0), "B (live)");
                    }
                    (_, _, Some(b)) => b.paint(painter, rect),
                    _ => {}
                }
            } else {
                ui.label("no wgpu render state: run with the wgpu renderer");
            }
            self.viewport_input(ui, &response);
        });
        // Every change lands in the undo history; changes within a second (a slider drag)
        // merge into one step.
        self.undoer.feed_state(ctx.input(|i| i.time), &self.edit_state());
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

    /// The panels' colour: they draw no background of their own (see `frame`).
    fn clear_color(&self, visuals: &egui::Visuals) -> [f32; 4] {
        visuals.panel_fill.to_normalized_gamma_f32()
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

/// The modification time and length of a file, if it has them (a second write within the
/// file system's time resolution usually changes the length).
fn modified(path: &str) -> Option<(std::time::SystemTime, u64)> {
    std::fs::metadata(path).and_then(|m| Ok((m.modified()?, m.len()))).ok()
}
