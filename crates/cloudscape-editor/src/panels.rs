//! The parameter panels: one widget for every preset field, grouped as Density / Noise /
//! Lighting / Lights / Sky / Quality / Animation / Camera / Scene, each with a tooltip giving its meaning
//! and unit, and a reset-to-default button per group. Widget ranges are the preset's
//! validation ranges, so an invalid value cannot be entered.

use cloudscape::{Light, LightKind, Preset};
use egui::Ui;
use std::ops::RangeInclusive;

/// The group names, in panel order.
pub const GROUPS: [&str; 9] =
    ["Density", "Noise", "Lighting", "Lights", "Sky", "Quality", "Animation", "Camera", "Scene"];

fn slider(ui: &mut Ui, value: &mut f32, range: RangeInclusive<f32>, label: &str, tip: &str) -> bool {
    let log = *range.end() / range.start().max(1.0e-6) > 1000.0 && *range.start() > 0.0;
    ui.add(egui::Slider::new(value, range).text(label).logarithmic(log).clamping(egui::SliderClamping::Always))
        .on_hover_text(tip)
        .changed()
}

fn slider_u32(ui: &mut Ui, value: &mut u32, range: RangeInclusive<u32>, label: &str, tip: &str) -> bool {
    ui.add(egui::Slider::new(value, range).text(label).clamping(egui::SliderClamping::Always))
        .on_hover_text(tip)
        .changed()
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
fn radiance(ui: &mut Ui, value: &mut [f32; 3], label: &str, tip: &str) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        let peak = value.iter().copied().fold(0.0f32, f32::max).max(1.0e-6);
        let mut hue = value.map(|c| c / peak);
        let mut scale = peak;
        if ui.color_edit_button_rgb(&mut hue).on_hover_text(tip).changed() {
            changed = true;
        }
        if ui.add(egui::DragValue::new(&mut scale).range(0.0..=100.0).speed(0.01)).on_hover_text(tip).changed() {
            changed = true;
        }
        if changed {
            *value = hue.map(|c| (c * scale).clamp(0.0, 1.0e5));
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
fn choice<T: PartialEq + Copy>(ui: &mut Ui, value: &mut T, options: &[(T, &str)], label: &str, tip: &str) -> bool {
    let mut changed = false;
    ui.horizontal(|ui| {
        for (option, name) in options {
            changed |= ui.radio_value(value, *option, *name).on_hover_text(tip).changed();
        }
        ui.label(label).on_hover_text(tip);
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
    let d = Preset::default();
    let mut changed = false;

    let mut density = preset.density.clone();
    let mut domain = preset.domain;
    let c = group(ui, "Density", true, |ui| {
        let p = &mut density;
        let mut c = false;
        c |= slider(
            ui,
            &mut p.density_max,
            0.0..=100.0,
            "density_max",
            "Density at the cloud cores (dimensionless); scales the whole volume",
        );
        c |= slider(
            ui,
            &mut p.coverage,
            0.0..=1.0,
            "coverage",
            "Fraction of the sky the coverage map lets clouds into (0 clear, 1 overcast)",
        );
        c |= slider(
            ui,
            &mut p.coverage_frequency,
            0.01..=256.0,
            "coverage_frequency",
            "Features of the 2D coverage map across the domain",
        );
        c |= slider(
            ui,
            &mut p.alpha,
            0.05..=16.0,
            "alpha",
            "Exponent of the height factor 1 - |h|: larger rounds the clouds more",
        );
        c |= slider(
            ui,
            &mut p.cloud_type,
            0.0..=3.0,
            "cloud_type",
            "Vertical profile: 0 stratus, 1 stratocumulus, 2 cumulus, 3 cumulonimbus; fractions blend",
        );
        c |= slider(
            ui,
            &mut p.detail_strength,
            0.0..=2.0,
            "detail_strength",
            "How much of the detail noise is subtracted from the shape",
        );
        c |= ui
            .add(egui::DragValue::new(&mut p.seed).prefix("seed "))
            .on_hover_text("Noise seed: the same seed gives the same volume")
            .changed();
        c |= path_field(
            ui,
            &mut p.weather_map,
            "weather_map",
            "Weather map PNG: red = coverage, green = cloud type; empty for the noise coverage",
        );
        c |= path_field(
            ui,
            &mut p.file,
            "density file",
            "Density grid (.npy, float32, [z][y][x]) used as the volume in place of the noise; it fills the \
             domain box and its shape replaces the volume size; empty for the noise",
        );
        c |= vec3(ui, &mut domain.min, -1.0e6..=1.0e6, 10.0, "domain.min", "Lower corner of the cloud box, meters");
        c |= vec3(
            ui,
            &mut domain.max,
            -1.0e6..=1.0e6,
            10.0,
            "domain.max",
            "Upper corner of the cloud box, meters (above min on every axis)",
        );
        for a in 0..3 {
            domain.max[a] = domain.max[a].max(domain.min[a] + 1.0);
        }
        c
    });
    if c.1 {
        let d2 = Preset::default();
        {
            density.density_max = d2.density.density_max;
            density.coverage = d2.density.coverage;
            density.coverage_frequency = d2.density.coverage_frequency;
            density.alpha = d2.density.alpha;
            density.cloud_type = d2.density.cloud_type;
            density.detail_strength = d2.density.detail_strength;
            density.seed = d2.density.seed;
            density.weather_map = None;
            density.file = None;
            domain = d2.domain;
        }
    }
    if c.0 || c.1 {
        preset.density = density;
        preset.domain = domain;
        changed = true;
    }

    let mut noise = preset.density.clone();
    let c = group(ui, "Noise", false, |ui| {
        let p = &mut noise;
        let mut c = false;
        c |= slider_u32(ui, &mut p.octaves, 1..=10, "octaves", "fBm octaves of the base shape");
        c |= slider(
            ui,
            &mut p.frequency,
            0.01..=256.0,
            "frequency",
            "Base-shape features across the domain's larger horizontal side",
        );
        c |= slider(
            ui,
            &mut p.gain,
            0.0..=1.0,
            "gain",
            "Amplitude factor from one octave to the next (the report's 0.7)",
        );
        c |= slider(
            ui,
            &mut p.lacunarity,
            1.0..=4.0,
            "lacunarity",
            "Frequency factor from one octave to the next (the report's 2.58)",
        );
        c |= vec3(
            ui,
            &mut p.octave_offset,
            -1000.0..=1000.0,
            0.01,
            "octave_offset",
            "Noise offset per octave index (noise units)",
        );
        c |= slider(
            ui,
            &mut p.detail_frequency,
            0.01..=1024.0,
            "detail_frequency",
            "Frequency of the subtracted detail noise",
        );
        c |= slider_u32(
            ui,
            &mut p.detail_octaves,
            0..=8,
            "detail_octaves",
            "Octaves of the detail noise (0 turns it off)",
        );
        c |= slider(
            ui,
            &mut p.worley_mix,
            0.0..=1.0,
            "worley_mix",
            "Base shape from simplex fBm (0) to inverted Worley fBm (1)",
        );
        c |= slider(ui, &mut p.worley_frequency, 0.01..=256.0, "worley_frequency", "Worley cells across the domain");
        c |= slider(
            ui,
            &mut p.curl_strength,
            0.0..=4.0,
            "curl_strength",
            "Curl-noise displacement of the detail lookup (detail-noise units)",
        );
        c |= slider(ui, &mut p.curl_frequency, 0.01..=256.0, "curl_frequency", "Curl-noise features across the domain");
        c |= vec3(
            ui,
            &mut p.wind_offset,
            -10000.0..=10000.0,
            0.005,
            "wind_offset",
            "Translation of the noise (noise units; 1 = the domain's width)",
        );
        c
    });
    if c.1 {
        {
            let d2 = Preset::default().density;
            noise = cloudscape::DensityParams {
                seed: noise.seed,
                coverage: noise.coverage,
                coverage_frequency: noise.coverage_frequency,
                alpha: noise.alpha,
                cloud_type: noise.cloud_type,
                detail_strength: noise.detail_strength,
                density_max: noise.density_max,
                weather_map: noise.weather_map.clone(),
                file: noise.file.clone(),
                ..d2
            };
        }
    }
    if c.0 || c.1 {
        preset.density = noise;
        changed = true;
    }

    let mut lighting = preset.lighting.clone();
    let mut exposure = preset.output.exposure;
    let c = group(ui, "Lighting", true, |ui| {
        let p = &mut lighting;
        let mut c = false;
        use cloudscape::LightingMode;
        c |= choice(
            ui,
            &mut p.mode,
            &[(LightingMode::Artistic, "Artistic"), (LightingMode::Physical, "Physical")],
            "mode",
            "Artistic: the report's separate view and light absorption; Physical: one extinction in 1/m and an albedo",
        );
        let artistic = p.mode == LightingMode::Artistic;
        ui.add_enabled_ui(artistic, |ui| {
            c |= slider(
                ui,
                &mut p.cloud_absorption,
                0.0..=10.0,
                "cloud_absorption",
                "Artistic: extinction of view rays, per meter at density 1 (Beer's law)",
            );
            c |= slider(
                ui,
                &mut p.light_absorption,
                0.0..=10.0,
                "light_absorption",
                "Artistic: extinction of light rays and cloud shadows, per meter at density 1",
            );
            c |= slider(
                ui,
                &mut p.powder,
                0.0..=1.0,
                "powder",
                "Artistic: Beer-Powder strength (Horizon Zero Dawn), darkens the edges facing the light",
            );
        });
        ui.add_enabled_ui(!artistic, |ui| {
            c |= slider(
                ui,
                &mut p.extinction,
                0.0..=10.0,
                "extinction",
                "Physical: extinction sigma_t in 1/m at density 1, view and light rays",
            );
            c |= slider(
                ui,
                &mut p.albedo,
                0.0..=1.0,
                "albedo",
                "Physical: single-scattering albedo (about 0.99 for water clouds)",
            );
        });
        c |= slider(
            ui,
            &mut p.forward_scattering,
            -0.99..=0.99,
            "forward_scattering",
            "Henyey-Greenstein g of the forward lobe: > 0 scatters forward (silver lining toward the sun)",
        );
        c |= slider(
            ui,
            &mut p.back_scattering,
            -0.99..=0.99,
            "back_scattering",
            "Henyey-Greenstein g of the second (backward) lobe",
        );
        c |= slider(ui, &mut p.lobe_blend, 0.0..=1.0, "lobe_blend", "Weight of the backward lobe (0 = single lobe)");
        let ms = &mut p.multiple_scattering;
        c |= slider_u32(
            ui,
            &mut ms.octaves,
            1..=8,
            "multiple_scattering.octaves",
            "Octaves of the multiple-scattering approximation (Wrenninge); 1 = single scattering",
        );
        c |= slider(ui, &mut ms.contribution, 0.0..=1.0, "ms contribution", "Per-octave contribution factor a");
        c |= slider(
            ui,
            &mut ms.extinction,
            0.0..=1.0,
            "ms extinction",
            "Per-octave extinction factor b of the view and light rays (>= a)",
        );
        c |= slider(ui, &mut ms.eccentricity, 0.0..=1.0, "ms eccentricity", "Per-octave phase eccentricity factor c");
        c |= slider(
            ui,
            &mut p.ambient_occlusion,
            0.0..=1.0,
            "ambient_occlusion",
            "Height-based occlusion of the ambient light at the bottom of the clouds",
        );
        c |= slider(
            ui,
            &mut p.ambient_strength,
            0.0..=100.0,
            "ambient_strength",
            "Scale of the sky's ambient light on clouds and solids",
        );
        c |= ui
            .checkbox(&mut p.energy_conserving, "energy_conserving")
            .on_hover_text("Analytic in-scattering per step (Hillaire 2016) instead of the report's density * step sum")
            .changed();
        c |= slider(
            ui,
            &mut exposure,
            0.0..=1.0e4,
            "exposure",
            "Linear exposure before the tonemap (display only; EXR is unexposed)",
        );
        c
    });
    if c.1 {
        lighting = d.lighting.clone();
        exposure = d.output.exposure;
    }
    if c.0 || c.1 {
        preset.lighting = lighting;
        preset.output.exposure = exposure;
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
        let mut c = false;
        use cloudscape::SkyModel;
        c |= choice(
            ui,
            &mut sky.model,
            &[(SkyModel::Gradient, "Gradient"), (SkyModel::Atmosphere, "Atmosphere"), (SkyModel::Constant, "Constant")],
            "model",
            "Gradient colors, a physical atmosphere lit by the sun (Rayleigh, Mie, ozone), or a constant environment",
        );
        c |= radiance(
            ui,
            &mut sky.constant_radiance,
            "constant_radiance",
            "Constant model: the environment's radiance in every direction (background and ambient light)",
        );
        let a = &mut sky.atmosphere;
        c |= slider(ui, &mut a.altitude, -500.0..=50_000.0, "atmosphere.altitude", "Altitude of world y = 0, meters");
        c |= slider(
            ui,
            &mut a.rayleigh,
            0.0..=10.0,
            "atmosphere.rayleigh",
            "Rayleigh scattering multiplier (clear air = 1)",
        );
        c |= slider(ui, &mut a.mie, 0.0..=100.0, "atmosphere.mie", "Mie (haze) multiplier; larger is hazier");
        c |=
            slider(ui, &mut a.mie_g, 0.0..=0.99, "atmosphere.mie_g", "Mie phase asymmetry g (the halo around the sun)");
        c |= slider(ui, &mut a.ozone, 0.0..=10.0, "atmosphere.ozone", "Ozone absorption multiplier");
        c |= slider(
            ui,
            &mut a.ground_albedo,
            0.0..=1.0,
            "atmosphere.ground_albedo",
            "Planet ground albedo below the horizon",
        );
        c |= slider(
            ui,
            &mut a.aerial_perspective,
            0.0..=10.0,
            "atmosphere.aerial_perspective",
            "Strength of the haze between the camera and the clouds or solids (0 off, 1 physical)",
        );
        c |= radiance(ui, &mut sky.zenith, "zenith", "Sky radiance straight up (linear; the number scales it)");
        c |= radiance(ui, &mut sky.horizon, "horizon", "Sky radiance at the horizon (linear)");
        c |= radiance(
            ui,
            &mut sky.below_horizon,
            "below_horizon",
            "Radiance below the horizon where there is no ground (linear)",
        );
        c |= slider(
            ui,
            &mut sky.sun_disk_degrees,
            0.0..=20.0,
            "sun_disk_degrees",
            "Angular diameter of the sun disk in degrees (0 hides it)",
        );
        c |= slider(
            ui,
            &mut sky.sun_disk_intensity,
            0.0..=1.0e6,
            "sun_disk_intensity",
            "Radiance of the sun disk per unit of the light's irradiance",
        );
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
        ui.horizontal(|ui| {
            for v in q.volume_size.iter_mut() {
                c |= ui
                    .add(egui::DragValue::new(v).range(1..=512))
                    .on_hover_text("Density voxels on this axis")
                    .changed();
            }
            ui.label("volume_size").on_hover_text("Density volume size in voxels (x, y, z)");
        });
        c |= slider_u32(
            ui,
            &mut q.primary_steps,
            1..=4096,
            "primary_steps",
            "Samples along each view ray inside the domain",
        );
        c |= slider_u32(ui, &mut q.light_steps, 0..=256, "light_steps", "Samples along each light ray");
        c |= slider(ui, &mut q.light_march_distance, 1.0..=1.0e6, "light_march_distance", "Longest light ray, meters");
        c |= slider(
            ui,
            &mut q.jitter,
            0.0..=1.0,
            "jitter",
            "Per-pixel offset of the samples (0 none, 1 a full step); hides banding",
        );
        c |= slider(
            ui,
            &mut q.transmittance_cutoff,
            0.0..=1.0,
            "transmittance_cutoff",
            "The view march stops below this transmittance",
        );
        c |= slider_u32(
            ui,
            &mut q.shadow_map_resolution,
            0..=8192,
            "shadow_map_resolution",
            "The sun's shadow map of the solids, texels per side (0 = off)",
        );
        c |= ui
            .checkbox(&mut q.light_volume, "light_volume")
            .on_hover_text("Precompute the optical depth toward the directional lights into a 3D texture (off: a light march at every sample, the exact reference)")
            .changed();
        c |= ui
            .checkbox(&mut q.empty_space_skipping, "empty_space_skipping")
            .on_hover_text("Jump over empty cells of a coarse max-density grid (lossless)")
            .changed();
        c |= slider(
            ui,
            &mut q.resolution_scale,
            0.25..=1.0,
            "resolution_scale",
            "Cloud march resolution as a fraction of the output, upscaled depth-aware (Still mode; the governor sets it in Interactive mode)",
        );
        ui.horizontal(|ui| {
            for (n, label) in [(1, "all"), (2, "1/4"), (4, "1/16")] {
                c |= ui
                    .selectable_value(&mut q.temporal_subset, n, label)
                    .on_hover_text("Pixels traced per frame; the rest are reprojected from earlier frames")
                    .changed();
            }
            ui.label("temporal_subset").on_hover_text("Temporal reprojection: trace one pixel of each n x n block per frame (Still mode; the governor sets it in Interactive mode)");
        });
        c
    });
    if c.0 || c.1 {
        preset.quality = if c.1 { d.quality.clone() } else { q };
        changed = true;
    }

    let mut anim = preset.animation.clone();
    let c = group(ui, "Animation", false, |ui| {
        let mut c = false;
        c |= vec3(
            ui,
            &mut anim.wind,
            -1000.0..=1000.0,
            0.5,
            "wind",
            "Wind velocity, meters per second: the clouds drift with it",
        );
        c |= slider(
            ui,
            &mut anim.evolution,
            -10.0..=10.0,
            "evolution",
            "Shape evolution: noise units per second by which finer octaves move (octave i moves i times as far)",
        );
        c |= slider_u32(
            ui,
            &mut anim.regeneration_frames,
            1..=64,
            "regeneration_frames",
            "Frames over which one regeneration of the volume is spread (1 = all of it every frame)",
        );
        c
    });
    if c.0 || c.1 {
        preset.animation = if c.1 { d.animation.clone() } else { anim };
        changed = true;
    }

    let mut cam = preset.camera.clone();
    let c = group(ui, "Camera", false, |ui| {
        let mut c = false;
        c |= vec3(ui, &mut cam.position, -1.0e6..=1.0e6, 5.0, "position", "Eye position, meters");
        c |= vec3(ui, &mut cam.target, -1.0e6..=1.0e6, 5.0, "target", "Point looked at, meters");
        c |= slider(ui, &mut cam.fov_y_degrees, 1.0..=170.0, "fov_y_degrees", "Vertical field of view, degrees");
        c |= slider(ui, &mut cam.near, 1.0e-3..=1.0e4, "near", "Near clip plane, meters");
        c |= slider(ui, &mut cam.far, 10.0..=1.0e9, "far", "Far clip plane, meters");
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
            match &mut light.kind {
                LightKind::Directional { direction } => {
                    let mut d = *direction;
                    if vec3(ui, &mut d, -1.0..=1.0, 0.01, "direction", "Toward the light (normalized; not zero)") {
                        if cloudscape::preset::normalize(d).is_some() {
                            *direction = d;
                            changed = true;
                        }
                    }
                }
                LightKind::Point { position } => {
                    changed |= vec3(ui, position, -1.0e6..=1.0e6, 5.0, "position", "Light position, meters");
                }
            }
            changed |= color(ui, &mut light.color, "color", "Linear color of the light");
            changed |= slider(
                ui,
                &mut light.intensity,
                0.0..=1.0e9,
                "intensity",
                "Directional: irradiance facing the light. Point: radiant intensity (W/sr)",
            );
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
    c |= ui.checkbox(&mut scene.ground, "ground").on_hover_text("Draw the ground plane").changed();
    c |= slider(ui, &mut scene.ground_height, -1.0e4..=1.0e4, "ground_height", "Height of the ground plane, meters");
    c |= slider(ui, &mut scene.ground_size, 1.0..=1.0e7, "ground_size", "Side of the ground plane, meters");
    c |= color(ui, &mut scene.ground_albedo, "ground_albedo", "Linear albedo of the ground");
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
                    c |= slider(ui, radius, 1.0e-3..=1.0e5, "radius", "Sphere radius, meters");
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
    let mut terrain = scene.terrain.is_some();
    if ui.checkbox(&mut terrain, "terrain").on_hover_text("A procedural heightfield generated on the GPU").changed() {
        scene.terrain = terrain.then(cloudscape::TerrainParams::default);
        c = true;
    }
    if let Some(t) = &mut scene.terrain {
        c |= slider(ui, &mut t.size, 1.0..=1.0e6, "terrain size", "Side of the terrain, meters");
        c |= slider_u32(ui, &mut t.resolution, 2..=1024, "terrain resolution", "Vertices per side");
        c |= slider(ui, &mut t.amplitude, 0.0..=1.0e5, "terrain amplitude", "Height of the ridges, meters");
        c |= slider(ui, &mut t.frequency, 0.01..=256.0, "terrain frequency", "Ridges across the terrain");
        c |= slider_u32(ui, &mut t.octaves, 1..=10, "terrain octaves", "Octaves of ridged noise");
        c |= slider(ui, &mut t.base_height, -1.0e5..=1.0e5, "terrain base_height", "Height of the valleys, meters");
        c |= ui
            .add(egui::DragValue::new(&mut t.seed).prefix("terrain seed "))
            .on_hover_text("Noise seed of the terrain")
            .changed();
        c |= color(ui, &mut t.albedo, "terrain albedo", "Linear albedo of the terrain");
    }
    c
}
