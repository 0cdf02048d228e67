//! The parameter panels: one widget for every preset field, grouped as Density / Noise /
//! Lighting / Lights / Sky / Quality / Animation / Camera / Scene, each with a tooltip giving its
//! meaning, unit and range, and a reset-to-default button per group.
//!
//! The widgets are made from the preset's own declaration of each parameter
//! ([`cloudscape::param`]): the range, unit, widget kind and doc are those that
//! [`Preset::validate`] checks, so no value the validation accepts is clamped by showing a panel,
//! and a new parameter gets its widget without an edit here. Only lists (lights, primitives,
//! models) and choices (modes, models, the temporal subset) are drawn by hand.

use cloudscape::param::{Field, Param, Params, Spec, Visitor, Widget};
use cloudscape::{Light, LightKind, Preset};
use egui::Ui;
use std::fmt::Debug;
use std::ops::RangeInclusive;

/// The group names, in panel order.
pub const GROUPS: [&str; 9] =
    ["Density", "Noise", "Lighting", "Lights", "Sky", "Quality", "Animation", "Camera", "Scene"];

/// The tooltip of a declared parameter: its doc, unit and range.
fn tooltip(param: &Param) -> String {
    let s = param.spec;
    let mut tip = param.doc_line();
    if s.is_numeric() {
        let unit = if s.unit.is_empty() { String::new() } else { format!(" {}", s.unit) };
        tip.push_str(&format!("\n[{}, {}]{unit}", s.min, s.max));
    }
    tip
}

fn f32_range(s: &Spec) -> RangeInclusive<f32> {
    s.min as f32..=s.max as f32
}

/// Drag speed per pixel: the declared step, or a thousandth of the range (at most 1).
fn speed(s: &Spec) -> f64 {
    if s.step > 0.0 {
        s.step
    } else {
        ((s.max - s.min) / 1000.0).clamp(1.0e-3, 1.0)
    }
}

/// Draws the widgets of a group's declared parameters (of one editor section), and notes
/// whether one changed.
struct Widgets<'a> {
    ui: &'a mut Ui,
    changed: bool,
    /// Only the fields of this sub-heading (`None`: the main list).
    section: Option<&'static str>,
    /// Paths (inside the group) shown greyed out: they do not apply in the current mode.
    disabled: &'a [&'static str],
    /// Paths (inside the group) drawn by hand instead.
    skip: &'a [&'static str],
    /// The group's path from the preset's root (for [`drawn_parameters`]).
    root: &'a str,
}

const DRAWN: &str = "cloudscape-editor drawn parameters";

/// Notes that the widget of the parameter at `path` (from the preset's root) was drawn.
fn drawn(ui: &Ui, path: String) {
    ui.ctx().data_mut(|d| d.get_temp_mut_or_default::<Vec<String>>(egui::Id::unique(DRAWN)).push(path));
}

/// `root.path`, or `path` at the root.
fn join(root: &str, path: &str) -> String {
    if root.is_empty() {
        path.to_string()
    } else {
        format!("{root}.{path}")
    }
}

/// The paths (from the preset's root, as in the README's table, with list indices: e.g.
/// `layer.layers[0].bottom`) of the parameters whose widgets the last call of
/// [`parameter_panels`] drew, in order. The test that every preset field has a widget
/// compares them with the preset's own fields.
pub fn drawn_parameters(ctx: &egui::Context) -> Vec<String> {
    ctx.data(|d| d.get_temp::<Vec<String>>(egui::Id::unique(DRAWN))).unwrap_or_default()
}

impl Widgets<'_> {
    fn show(&mut self, field: Field, add: impl FnOnce(&mut Ui, &str, &str) -> bool) {
        let p = field.param;
        if p.spec.section != self.section || self.skip.contains(&field.path) {
            return;
        }
        let enabled = !self.disabled.contains(&field.path);
        drawn(self.ui, join(self.root, field.path));
        let tip = tooltip(p);
        let changed = self.ui.add_enabled_ui(enabled, |ui| add(ui, field.path, &tip)).inner;
        self.changed |= changed;
    }
}

impl Visitor for Widgets<'_> {
    fn f32(&mut self, field: Field, value: &mut f32) {
        let s = field.param.spec;
        self.show(field, |ui, label, tip| {
            if s.widget == Widget::Drag {
                return ui
                    .add(egui::DragValue::new(value).range(f32_range(&s)).speed(speed(&s)).prefix(format!("{label} ")))
                    .on_hover_text(tip)
                    .changed();
            }
            let log = s.min > 0.0 && s.max / s.min > 1000.0;
            ui.add(
                egui::Slider::new(value, f32_range(&s))
                    .text(label)
                    .logarithmic(log)
                    .clamping(egui::SliderClamping::Always),
            )
            .on_hover_text(tip)
            .changed()
        });
    }

    fn u32(&mut self, field: Field, value: &mut u32) {
        let s = field.param.spec;
        self.show(field, |ui, label, tip| {
            let range = s.min as u32..=s.max as u32;
            if s.widget == Widget::Drag {
                return ui
                    .add(egui::DragValue::new(value).range(range).speed(speed(&s)).prefix(format!("{label} ")))
                    .on_hover_text(tip)
                    .changed();
            }
            ui.add(egui::Slider::new(value, range).text(label).clamping(egui::SliderClamping::Always))
                .on_hover_text(tip)
                .changed()
        });
    }

    fn bool(&mut self, field: Field, value: &mut bool) {
        self.show(field, |ui, label, tip| ui.checkbox(value, label).on_hover_text(tip).changed());
    }

    fn vec3(&mut self, field: Field, value: &mut [f32; 3]) {
        let s = field.param.spec;
        self.show(field, |ui, label, tip| match s.widget {
            Widget::Color => color(ui, value, label, tip),
            Widget::Radiance => radiance(ui, value, s.max as f32, label, tip),
            _ => vec3(ui, value, f32_range(&s), speed(&s), label, tip),
        });
    }

    fn uvec3(&mut self, field: Field, value: &mut [u32; 3]) {
        let s = field.param.spec;
        self.show(field, |ui, label, tip| {
            ui.horizontal(|ui| {
                let mut c = false;
                for v in value.iter_mut() {
                    c |= ui
                        .add(egui::DragValue::new(v).range(s.min as u32..=s.max as u32).speed(speed(&s)))
                        .on_hover_text(tip)
                        .changed();
                }
                ui.label(label).on_hover_text(tip);
                c
            })
            .inner
        });
    }

    fn other(&mut self, _: Field, _: &dyn Debug) {}
}

/// The declared widgets of `group` in `section`, labelled by their path inside the group.
fn widgets<P: Params>(
    ui: &mut Ui,
    root: &str,
    group: &mut P,
    section: Option<&'static str>,
    disabled: &[&'static str],
    skip: &[&'static str],
) -> bool {
    widgets_at(ui, root, group, "", section, disabled, skip)
}

/// [`widgets`] with labels prefixed by `prefix.`.
fn widgets_at<P: Params>(
    ui: &mut Ui,
    root: &str,
    group: &mut P,
    prefix: &str,
    section: Option<&'static str>,
    disabled: &[&'static str],
    skip: &[&'static str],
) -> bool {
    let mut w = Widgets { ui, changed: false, section, disabled, skip, root };
    group.visit(prefix, &mut w);
    w.changed
}

/// A declaration by field name (for the few widgets drawn by hand).
fn param(params: &'static [Param], name: &str) -> &'static Param {
    params.iter().find(|p| p.name == name).unwrap_or(&params[0])
}

/// Resets the fields of one editor section of a group to their defaults (the other sections
/// keep their values).
fn reset_section<P: Params + Default>(group: &mut P, section: Option<&'static str>) {
    #[derive(Clone)]
    enum V {
        F(f32),
        U(u32),
        B(bool),
        V3([f32; 3]),
        U3([u32; 3]),
    }
    struct Collect(Vec<V>);
    impl Visitor for Collect {
        fn f32(&mut self, _: Field, v: &mut f32) {
            self.0.push(V::F(*v))
        }
        fn u32(&mut self, _: Field, v: &mut u32) {
            self.0.push(V::U(*v))
        }
        fn bool(&mut self, _: Field, v: &mut bool) {
            self.0.push(V::B(*v))
        }
        fn vec3(&mut self, _: Field, v: &mut [f32; 3]) {
            self.0.push(V::V3(*v))
        }
        fn uvec3(&mut self, _: Field, v: &mut [u32; 3]) {
            self.0.push(V::U3(*v))
        }
    }
    struct Apply(std::vec::IntoIter<V>, Option<&'static str>);
    impl Apply {
        fn next(&mut self, field: Field) -> Option<V> {
            let v = self.0.next();
            v.filter(|_| field.param.spec.section == self.1)
        }
    }
    impl Visitor for Apply {
        fn f32(&mut self, f: Field, v: &mut f32) {
            if let Some(V::F(d)) = self.next(f) {
                *v = d
            }
        }
        fn u32(&mut self, f: Field, v: &mut u32) {
            if let Some(V::U(d)) = self.next(f) {
                *v = d
            }
        }
        fn bool(&mut self, f: Field, v: &mut bool) {
            if let Some(V::B(d)) = self.next(f) {
                *v = d
            }
        }
        fn vec3(&mut self, f: Field, v: &mut [f32; 3]) {
            if let Some(V::V3(d)) = self.next(f) {
                *v = d
            }
        }
        fn uvec3(&mut self, f: Field, v: &mut [u32; 3]) {
            if let Some(V::U3(d)) = self.next(f) {
                *v = d
            }
        }
    }
    let mut defaults = Collect(Vec::new());
    P::default().visit("", &mut defaults);
    group.visit("", &mut Apply(defaults.0.into_iter(), section));
}

fn vec3(ui: &mut Ui, value: &mut [f32; 3], range: RangeInclusive<f32>, speed: f64, label: &str, tip: &str) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        for v in value.iter_mut() {
            changed |= ui.add(egui::DragValue::new(v).range(range.clone()).speed(speed)).on_hover_text(tip).changed();
        }
        ui.label(label).on_hover_text(tip);
    });
    changed
}

fn color(ui: &mut Ui, value: &mut [f32; 3], label: &str, tip: &str) -> bool {
    ui.horizontal(|ui| {
        let changed = ui.color_edit_button_rgb(value).on_hover_text(tip).changed();
        ui.label(label).on_hover_text(tip);
        changed
    })
    .inner
}

/// HDR colors (sky radiance) may exceed 1: a color picker for the hue plus a scale.
fn radiance(ui: &mut Ui, value: &mut [f32; 3], max: f32, label: &str, tip: &str) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        let peak = value.iter().copied().fold(0.0f32, f32::max).max(1.0e-6);
        let mut hue = value.map(|c| c / peak);
        let mut scale = peak;
        if ui.color_edit_button_rgb(&mut hue).on_hover_text(tip).changed() {
            changed = true;
        }
        if ui.add(egui::DragValue::new(&mut scale).range(0.0..=max).speed(0.01)).on_hover_text(tip).changed() {
            changed = true;
        }
        if changed {
            *value = hue.map(|c| (c * scale).clamp(0.0, max));
        }
        ui.label(label).on_hover_text(tip);
    });
    changed
}

/// A file path typed into a text field, applied when the field loses focus (empty = none).
fn path_field(ui: &mut Ui, value: &mut Option<std::path::PathBuf>, label: &str, tip: &str) -> bool {
    let current = value.as_ref().map(|p| p.display().to_string()).unwrap_or_default();
    let id = ui.scope_id().with(label).with("path_text");
    let mut path = ui.data_mut(|d| d.get_temp::<String>(id)).unwrap_or(current);
    let mut changed = false;
    ui.horizontal(|ui| {
        if ui.text_edit_singleline(&mut path).on_hover_text(tip).lost_focus() {
            let new = if path.trim().is_empty() { None } else { Some(path.trim().into()) };
            if new != *value {
                *value = new;
                changed = true;
            }
        }
        ui.label(label).on_hover_text(tip);
    });
    ui.data_mut(|d| d.insert_temp(id, path));
    changed
}

/// One of a few choices as radio buttons in a row.
fn choice<T: PartialEq + Copy>(ui: &mut Ui, value: &mut T, options: &[(T, &str)], param: &Param) -> bool {
    let mut changed = false;
    let tip = tooltip(param);
    ui.horizontal(|ui| {
        for (option, name) in options {
            changed |= ui.radio_value(value, *option, *name).on_hover_text(&tip).changed();
        }
        ui.label(param.name).on_hover_text(&tip);
    });
    changed
}

/// A collapsible group; returns (a widget changed, the reset button was clicked).
fn group(ui: &mut Ui, name: &str, open: bool, body: impl FnOnce(&mut Ui) -> bool) -> (bool, bool) {
    let (mut changed, mut reset) = (false, false);
    egui::CollapsingHeader::new(name).default_open(open).show(ui, |ui| {
        changed = body(ui);
        reset = ui.button(format!("Reset {name}")).on_hover_text("Back to the default values of this group").clicked();
    });
    (changed, reset)
}

/// Every parameter of `preset`; returns true when one changed.
pub fn parameter_panels(ui: &mut Ui, preset: &mut Preset) -> bool {
    use cloudscape::{
        DensityParams, LightingMode, LightingParams, MultipleScattering, MultipleScatteringModel, QualityParams,
        SkyModel, SkyParams,
    };
    let d = Preset::default();
    let mut changed = false;
    ui.ctx().data_mut(|data| data.insert_temp(egui::Id::unique(DRAWN), Vec::<String>::new()));

    let mut layer = preset.layer.clone();
    let c = group(ui, "Cloud layers", true, |ui| {
        let mut c = widgets(ui, "layer", &mut layer, None, &[], &[]);
        c |= layers_panel(ui, &mut layer.layers);
        c
    });
    if c.0 || c.1 {
        preset.layer = if c.1 { Preset::default().layer } else { layer };
        changed = true;
    }
    let mut layer = preset.layer.clone();
    let c = group(ui, "Layer noise", false, |ui| {
        let mut c = widgets(ui, "layer", &mut layer, Some("Noise"), &[], &[]);
        ui.label("Weather");
        c |= widgets(ui, "layer", &mut layer, Some("Weather"), &[], &[]);
        let tip = tooltip(param(cloudscape::LayerParams::PARAMS, "weather_map"));
        c |= path_field(ui, &mut layer.weather_map, "layer weather_map", &tip);
        drawn(ui, "layer.weather_map".into());
        c
    });
    if c.1 {
        reset_section(&mut layer, Some("Noise"));
        reset_section(&mut layer, Some("Weather"));
        layer.weather_map = None;
    }
    if c.0 || c.1 {
        preset.layer = layer;
        changed = true;
    }

    let mut density = preset.density.clone();
    let mut domain = preset.domain;
    // With the layers on, the box's fields are greyed out (the seed stays: the layers use it).
    let box_only = DensityParams::box_only_fields();
    let box_disabled: &[&str] = if preset.layer.enabled { &box_only } else { &[] };
    let c = group(ui, "Density", true, |ui| {
        let mut c = widgets(ui, "density", &mut density, None, box_disabled, &[]);
        let params = DensityParams::PARAMS;
        c |= path_field(ui, &mut density.weather_map, "weather_map", &tooltip(param(params, "weather_map")));
        c |= path_field(ui, &mut density.file, "density file", &tooltip(param(params, "file")));
        drawn(ui, "density.weather_map".into());
        drawn(ui, "density.file".into());
        let domain_disabled: &[&str] = if preset.layer.enabled { &["domain.min", "domain.max"] } else { &[] };
        c |= widgets_at(ui, "", &mut domain, "domain", None, domain_disabled, &[]);
        for a in 0..3 {
            domain.max[a] = domain.max[a].max(domain.min[a] + 1.0);
        }
        c
    });
    if c.1 {
        reset_section(&mut density, None);
        (density.weather_map, density.file) = (None, None);
        domain = d.domain;
    }
    if c.0 || c.1 {
        preset.density = density;
        preset.domain = domain;
        changed = true;
    }

    let mut noise = preset.density.clone();
    let c = group(ui, "Noise", false, |ui| widgets(ui, "density", &mut noise, Some("Noise"), box_disabled, &[]));
    if c.1 {
        reset_section(&mut noise, Some("Noise"));
    }
    if c.0 || c.1 {
        preset.density = noise;
        changed = true;
    }

    let mut lighting = preset.lighting.clone();
    let mut output = preset.output.clone();
    let layer = preset.layer.enabled;
    let c = group(ui, "Lighting", true, |ui| {
        let mut c = choice(
            ui,
            &mut lighting.mode,
            &[(LightingMode::Artistic, "Artistic"), (LightingMode::Physical, "Physical")],
            param(LightingParams::PARAMS, "mode"),
        );
        drawn(ui, "lighting.mode".into());
        c |= choice(
            ui,
            &mut lighting.multiple_scattering.model,
            &[(MultipleScatteringModel::Octaves, "Octaves"), (MultipleScatteringModel::Diffusion, "Diffusion")],
            param(MultipleScattering::PARAMS, "model"),
        );
        drawn(ui, "lighting.multiple_scattering.model".into());
        if lighting.multiple_scattering.model == MultipleScatteringModel::Diffusion && layer {
            ui.label("Diffusion runs in the box domain; the cloud layers use the octaves below.");
        }
        let disabled = lighting.unused_fields(layer);
        c |= widgets(ui, "lighting", &mut lighting, None, disabled, &[]);
        c |= widgets(ui, "output", &mut output, None, &[], &[]);
        c
    });
    if c.1 {
        lighting = d.lighting.clone();
        output = d.output.clone();
    }
    if c.0 || c.1 {
        preset.lighting = lighting;
        preset.output = output;
        changed = true;
    }

    let mut lights = preset.lights.clone();
    let c = group(ui, "Lights", true, |ui| lights_panel(ui, &mut lights));
    if c.1 {
        lights = d.lights.clone();
    }
    if c.0 || c.1 {
        preset.lights = lights;
        changed = true;
    }

    let mut sky = preset.sky.clone();
    let c = group(ui, "Sky", false, |ui| {
        let mut c = choice(
            ui,
            &mut sky.model,
            &[(SkyModel::Gradient, "Gradient"), (SkyModel::Atmosphere, "Atmosphere"), (SkyModel::Constant, "Constant")],
            param(SkyParams::PARAMS, "model"),
        );
        drawn(ui, "sky.model".into());
        c |= widgets(ui, "sky", &mut sky, None, &[], &[]);
        c
    });
    if c.0 || c.1 {
        preset.sky = if c.1 { d.sky.clone() } else { sky };
        changed = true;
    }

    let mut q = preset.quality.clone();
    let c = group(ui, "Quality", false, |ui| {
        let mut c = false;
        ui.horizontal(|ui| {
            ui.label("level").on_hover_text("Sets every quality field to a level, cheap to expensive");
            for level in cloudscape::QualityLevel::ALL {
                if ui.button(level.name()).on_hover_text(format!("{:?}", level.params())).clicked() {
                    q = level.params();
                    c = true;
                }
            }
        });
        let unused = QualityParams::unused_fields(preset.layer.enabled);
        c |= widgets(ui, "quality", &mut q, None, unused, &["temporal_subset"]);
        let tip = tooltip(param(QualityParams::PARAMS, "temporal_subset"));
        ui.horizontal(|ui| {
            for (n, label) in [(1, "all"), (2, "1/4"), (4, "1/16")] {
                c |= ui.selectable_value(&mut q.temporal_subset, n, label).on_hover_text(&tip).changed();
            }
            ui.label("temporal_subset").on_hover_text(&tip);
            drawn(ui, "quality.temporal_subset".into());
        });
        c
    });
    if c.0 || c.1 {
        preset.quality = if c.1 { d.quality.clone() } else { q };
        changed = true;
    }

    let mut anim = preset.animation.clone();
    let c = group(ui, "Animation", false, |ui| widgets(ui, "animation", &mut anim, None, &[], &[]));
    if c.0 || c.1 {
        preset.animation = if c.1 { d.animation.clone() } else { anim };
        changed = true;
    }

    let mut cam = preset.camera.clone();
    let c = group(ui, "Camera", false, |ui| {
        let c = widgets(ui, "camera", &mut cam, None, &[], &[]);
        cam.far = cam.far.max(cam.near * 1.01);
        ui.horizontal(|ui| {
            let text = crate::camera::readout(&cam);
            ui.monospace(&text);
            if ui.button("Copy").on_hover_text("Copy the still renderer's camera flags").clicked() {
                ui.ctx().copy_text(text);
            }
        });
        c
    });
    if c.1 {
        preset.camera = d.camera.clone();
        changed = true;
    } else if c.0 && cam.validate().is_ok() {
        preset.camera = cam;
        changed = true;
    }

    let mut scene = preset.scene.clone();
    let c = group(ui, "Scene", false, |ui| scene_panel(ui, &mut scene));
    if c.0 || c.1 {
        preset.scene = if c.1 { d.scene.clone() } else { scene };
        changed = true;
    }
    changed
}

/// The cloud layers: each layer's declared widgets, remove, and add up to
/// [`cloudscape::MAX_LAYERS`].
fn layers_panel(ui: &mut Ui, layers: &mut Vec<cloudscape::Layer>) -> bool {
    let mut changed = false;
    let mut remove = None;
    for (i, layer) in layers.iter_mut().enumerate() {
        ui.push_id(("layer", i), |ui| {
            ui.separator();
            ui.horizontal(|ui| {
                ui.label(format!("Layer {i}"));
                if ui.button("Remove").on_hover_text("Remove this layer").clicked() {
                    remove = Some(i);
                }
            });
            changed |= widgets_at(ui, "layer", layer, &format!("layers[{i}]"), None, &[], &[]);
            layer.top = layer.top.max(layer.bottom + 1.0);
        });
    }
    if let Some(i) = remove {
        layers.remove(i);
        changed = true;
    }
    ui.horizontal(|ui| {
        let full = layers.len() >= cloudscape::MAX_LAYERS;
        if ui.add_enabled(!full, egui::Button::new("Add cumulus")).clicked() {
            layers.push(cloudscape::Layer::cumulus());
            changed = true;
        }
        if ui.add_enabled(!full, egui::Button::new("Add cirrus")).clicked() {
            layers.push(cloudscape::Layer::cirrus());
            changed = true;
        }
    });
    changed
}

fn lights_panel(ui: &mut Ui, lights: &mut Vec<Light>) -> bool {
    let mut changed = false;
    let mut remove = None;
    for (i, light) in lights.iter_mut().enumerate() {
        ui.push_id(i, |ui| {
            ui.separator();
            ui.horizontal(|ui| {
                ui.label(format!("Light {i}"));
                let is_dir = matches!(light.kind, LightKind::Directional { .. });
                if ui.selectable_label(is_dir, "Directional").on_hover_text("Infinitely far, like the sun").clicked()
                    && !is_dir
                {
                    light.kind = LightKind::Directional { direction: [0.0, 1.0, 0.0] };
                    changed = true;
                }
                if ui.selectable_label(!is_dir, "Point").on_hover_text("A point in the scene").clicked() && is_dir {
                    light.kind = LightKind::Point { position: [0.0, 1000.0, 0.0] };
                    changed = true;
                }
                if ui.button("Remove").clicked() {
                    remove = Some(i);
                }
            });
            for field in ["kind", "color", "intensity"] {
                drawn(ui, format!("lights[{i}].{field}"));
            }
            match &mut light.kind {
                LightKind::Directional { direction } => {
                    let mut d = *direction;
                    if vec3(ui, &mut d, -1.0..=1.0, 0.01, "direction", "Toward the light (normalized; not zero)")
                        && cloudscape::normalize(d).is_some()
                    {
                        *direction = d;
                        changed = true;
                    }
                }
                LightKind::Point { position } => {
                    let s = Light::POSITION;
                    changed |= vec3(ui, position, f32_range(&s), speed(&s), "position", "Light position, meters");
                }
            }
            changed |= color(ui, &mut light.color, "color", "Linear color of the light");
            changed |= ui
                .add(
                    egui::Slider::new(&mut light.intensity, f32_range(&Light::INTENSITY))
                        .text("intensity")
                        .logarithmic(true)
                        .clamping(egui::SliderClamping::Always),
                )
                .on_hover_text("Directional: irradiance facing the light. Point: radiant intensity (W/sr)")
                .changed();
        });
    }
    if let Some(i) = remove {
        lights.remove(i);
        changed = true;
    }
    ui.horizontal(|ui| {
        let full = lights.len() >= cloudscape::MAX_LIGHTS;
        if ui.add_enabled(!full, egui::Button::new("Add directional")).clicked() {
            lights.push(Light::directional([0.3, 0.6, 0.5], [1.0, 1.0, 1.0], 5.0));
            changed = true;
        }
        if ui.add_enabled(!full, egui::Button::new("Add point")).clicked() {
            lights.push(Light::point([0.0, 1100.0, 0.0], [1.0, 0.6, 0.3], 1.0e6));
            changed = true;
        }
    });
    changed
}

fn scene_panel(ui: &mut Ui, scene: &mut cloudscape::SceneParams) -> bool {
    let mut c = false;
    c |= widgets(ui, "scene", scene, None, &[], &[]);
    ui.label("primitives").on_hover_text("Boxes and spheres standing in the scene");
    let mut remove = None;
    for (i, p) in scene.primitives.iter_mut().enumerate() {
        ui.push_id(("primitive", i), |ui| {
            ui.horizontal(|ui| {
                let is_box = matches!(p.shape, cloudscape::Shape::Box { .. });
                ui.label(format!("primitive {i} shape"));
                if ui.selectable_label(is_box, "Box").clicked() && !is_box {
                    p.shape = cloudscape::Shape::Box { half_extents: [20.0; 3] };
                    c = true;
                }
                if ui.selectable_label(!is_box, "Sphere").clicked() && is_box {
                    p.shape = cloudscape::Shape::Sphere { radius: 20.0 };
                    c = true;
                }
                if ui.button("Remove").clicked() {
                    remove = Some(i);
                }
            });
            for field in ["shape", "position", "albedo"] {
                drawn(ui, format!("scene.primitives[{i}].{field}"));
            }
            match &mut p.shape {
                cloudscape::Shape::Box { half_extents } => {
                    c |= vec3(
                        ui,
                        half_extents,
                        1.0e-3..=1.0e6,
                        1.0,
                        "half_extents",
                        "Half the box's size per axis, meters",
                    );
                }
                cloudscape::Shape::Sphere { radius } => {
                    c |= ui
                        .add(
                            egui::Slider::new(radius, 1.0e-3..=1.0e5)
                                .text("radius")
                                .logarithmic(true)
                                .clamping(egui::SliderClamping::Never),
                        )
                        .on_hover_text("Sphere radius, meters")
                        .changed();
                }
            }
            c |= vec3(ui, &mut p.position, -1.0e6..=1.0e6, 1.0, "position", "Center, meters");
            c |= color(ui, &mut p.albedo, "albedo", "Linear albedo");
        });
    }
    if let Some(i) = remove {
        scene.primitives.remove(i);
        c = true;
    }
    ui.horizontal(|ui| {
        if ui.button("Add box").clicked() {
            scene.primitives.push(cloudscape::Primitive {
                shape: cloudscape::Shape::Box { half_extents: [40.0, 80.0, 40.0] },
                position: [0.0, 80.0, 0.0],
                albedo: [0.5, 0.5, 0.5],
            });
            c = true;
        }
        if ui.button("Add sphere").clicked() {
            scene.primitives.push(cloudscape::Primitive {
                shape: cloudscape::Shape::Sphere { radius: 60.0 },
                position: [0.0, 60.0, 0.0],
                albedo: [0.5, 0.5, 0.5],
            });
            c = true;
        }
    });
    ui.label("models").on_hover_text("glTF models (add them with the glTF field in Presets)");
    let mut remove = None;
    for (i, m) in scene.models.iter_mut().enumerate() {
        ui.push_id(("model", i), |ui| {
            ui.horizontal(|ui| {
                ui.label(m.path.display().to_string());
                if ui.button("Remove").clicked() {
                    remove = Some(i);
                }
            });
            for field in ["path", "translation", "rotation_degrees", "scale"] {
                drawn(ui, format!("scene.models[{i}].{field}"));
            }
            c |= vec3(ui, &mut m.translation, -1.0e6..=1.0e6, 1.0, "translation", "Model position, meters");
            c |= vec3(
                ui,
                &mut m.rotation_degrees,
                -360.0..=360.0,
                1.0,
                "rotation_degrees",
                "Rotation about x, y, z in degrees (order Y, X, Z)",
            );
            c |= vec3(ui, &mut m.scale, 1.0e-3..=1.0e3, 0.01, "scale", "Scale per axis");
        });
    }
    if let Some(i) = remove {
        scene.models.remove(i);
        c = true;
    }
    drawn(ui, "scene.terrain".into());
    let mut terrain = scene.terrain.is_some();
    if ui.checkbox(&mut terrain, "terrain").on_hover_text("A procedural heightfield generated on the GPU").changed() {
        scene.terrain = terrain.then(cloudscape::TerrainParams::default);
        c = true;
    }
    if let Some(t) = &mut scene.terrain {
        c |= widgets_at(ui, "scene", t, "terrain", None, &[], &[]);
    }
    c
}
