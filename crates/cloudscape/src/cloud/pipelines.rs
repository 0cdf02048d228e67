//! The pipeline specialization: the WGSL override constants a march or composite pipeline is
//! compiled for, named in a [`PipelineKey`] built from the frame's parameters, and the cache
//! of compiled pipelines (software rasterizers run both sides of a branch, so a feature that a
//! frame does not use must not be in its pipeline at all).

use super::uniforms::LIGHT_VOLUME_CHANNELS;
use super::*;

/// What a frame uses, decided once from its parameters and the pass's state: the packing of
/// the uniforms and the pipeline keys both read it (nothing is derived back from packed
/// integers).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Features {
    /// Directional lights are looked up in the light volume.
    pub(super) light_volume: bool,
    /// Empty-space skipping over the max grid.
    pub(super) skipping: bool,
    /// Index of the light whose shadow map of the solids is bound and valid.
    pub(super) shadow_light: Option<usize>,
    /// Some light is marched at every sample: a point light, a directional light beyond the
    /// light volume's channels, or every light without the light volume.
    pub(super) marched_lights: bool,
    /// More than one Wrenninge octave.
    pub(super) multiple_scattering: bool,
    /// Multiple scattering by flux-limited diffusion (the fluence volume; the box only).
    pub(super) diffusion: bool,
    /// The physical sky's table is in use.
    pub(super) atmosphere: bool,
    /// The clouds are the sky-wide layers (no light volume, no box grid).
    pub(super) layer: bool,
    /// The lights in use (at most [`MAX_LIGHTS`]).
    pub(super) light_count: u32,
}

impl Features {
    /// The features of a frame with `params`; `volumes_supported` is false on wgpu's GL
    /// backend, `sky` says whether the physical sky was computed for this frame.
    pub(super) fn new(params: &CloudParams, volumes_supported: bool, sky: bool) -> Self {
        let q = &params.quality;
        let layer = params.layer.enabled;
        let light_volume = q.light_volume && volumes_supported && !layer;
        let directional = params.lights.iter().filter(|l| matches!(l.kind, LightKind::Directional { .. })).count();
        let points = params.lights.len() - directional;
        let without_channel = points > 0 || directional > LIGHT_VOLUME_CHANNELS;
        let ms = &params.lighting.multiple_scattering;
        let diffusion = ms.model == MultipleScatteringModel::Diffusion && volumes_supported && !layer;
        Self {
            light_volume,
            // The box skips over its max grid; the layers step coarse then fine.
            skipping: q.empty_space_skipping && (volumes_supported || layer),
            shadow_light: params
                .shadow
                .filter(|s| s.light < params.lights.len() && s.view_proj.is_finite())
                .map(|s| s.light),
            marched_lights: !light_volume || without_channel,
            // The diffusion solve needs the box and 3D storage; elsewhere (the layers, wgpu's
            // GL backend) the model falls back to the octave fields.
            multiple_scattering: ms.octaves > 1 && !diffusion,
            diffusion,
            atmosphere: params.sky.model == SkyModel::Atmosphere && sky,
            layer,
            light_count: params.lights.len().min(MAX_LIGHTS) as u32,
        }
    }
}

/// The override constants a pipeline is specialized for (see the top of `shaders/cloud.wgsl`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub(super) struct PipelineKey {
    pub(super) light_volume: bool,
    pub(super) skipping: bool,
    pub(super) shadow_map: bool,
    pub(super) marched_lights: bool,
    pub(super) host_surface: bool,
    pub(super) slice_view: bool,
    pub(super) upsample: bool,
    pub(super) multiple_scattering: bool,
    pub(super) diffusion: bool,
    pub(super) atmosphere: bool,
    pub(super) layer: bool,
    /// The composite's display output applies the sRGB curve (its target is not `*-srgb`).
    pub(super) encode_srgb: bool,
    /// The lights in use.
    pub(super) light_count: u32,
    /// Which pixels a composite pipeline shades (see [`CompositePart`]).
    pub(super) part: CompositePart,
}

/// The pixels of the G-buffer composite one draw shades. This Mesa runs both sides of every
/// branch, so the composite paid the solids' shading and the sky on each pixel; split in two
/// draws with an early depth test against the G-buffer's depth (which it does skip: measured
/// on a 300-`sin` shader, 92 ms with every pixel passing, 47.6 with half, 0.5 with none),
/// each pixel runs its own path only.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub(super) enum CompositePart {
    /// Every pixel, no depth test (the host's surface, the debug views).
    #[default]
    All,
    /// The background (depth 1): the sky, and with the layers the planet's ground.
    Background,
    /// The solids (depth below 1).
    Solids,
    /// Background pixels that see the sky alone (over the layers: rows above the planet's
    /// horizon, `horizon::background_bands`).
    Sky,
    /// Background pixels that see the planet's ground alone (rows below its horizon).
    Ground,
}

impl CompositePart {
    /// The depth test that selects the part's pixels, against a fullscreen triangle on the far
    /// plane (`vs_far`); `None` for [`All`](Self::All).
    pub(super) fn depth_compare(self) -> Option<wgpu::CompareFunction> {
        match self {
            CompositePart::All => None,
            CompositePart::Background | CompositePart::Sky | CompositePart::Ground => {
                Some(wgpu::CompareFunction::LessEqual)
            }
            CompositePart::Solids => Some(wgpu::CompareFunction::Greater),
        }
    }

    /// A draw of background pixels (the whole background, or its sky's or ground's rows).
    pub(super) fn is_background(self) -> bool {
        matches!(self, CompositePart::Background | CompositePart::Sky | CompositePart::Ground)
    }
}

impl PipelineKey {
    /// The march pipeline of a frame.
    pub(super) fn march(f: &Features) -> Self {
        Self {
            light_volume: f.light_volume,
            skipping: f.skipping,
            shadow_map: f.shadow_light.is_some(),
            marched_lights: f.marched_lights,
            multiple_scattering: f.multiple_scattering,
            diffusion: f.diffusion,
            atmosphere: f.atmosphere,
            layer: f.layer,
            light_count: f.light_count,
            ..Self::default()
        }
    }

    /// The composite pipeline of a frame: over the host's surface or the G-buffer, with the
    /// density-slice view, upsampling when the clouds were marched below the output size,
    /// sRGB-encoding its display output where the target does not.
    pub(super) fn composite(
        f: &Features,
        host_surface: bool,
        slice_view: bool,
        upsample: bool,
        encode_srgb: bool,
    ) -> Self {
        Self {
            encode_srgb,
            light_volume: f.light_volume,
            shadow_map: f.shadow_light.is_some(),
            marched_lights: f.marched_lights,
            host_surface,
            slice_view,
            upsample,
            atmosphere: f.atmosphere,
            layer: f.layer,
            light_count: f.light_count,
            ..Self::default()
        }
    }

    /// The WGSL override constants.
    pub(super) fn constants(&self) -> [(&'static str, f64); 17] {
        let f = |b: bool| if b { 1.0 } else { 0.0 };
        [
            ("LIGHT_VOLUME", f(self.light_volume)),
            ("SKIPPING", f(self.skipping)),
            ("SHADOW_MAP", f(self.shadow_map)),
            ("MARCHED_LIGHTS", f(self.marched_lights)),
            ("HOST_SURFACE", f(self.host_surface)),
            ("SLICE_VIEW", f(self.slice_view)),
            ("UPSAMPLE", f(self.upsample)),
            ("MULTIPLE_SCATTERING", f(self.multiple_scattering)),
            ("MS_DIFFUSION", f(self.diffusion)),
            ("ATMOSPHERE", f(self.atmosphere)),
            ("LAYER", f(self.layer)),
            ("BACKGROUND_ONLY", f(self.part.is_background())),
            ("SOLIDS_ONLY", f(self.part == CompositePart::Solids)),
            ("SKY_ONLY", f(self.part == CompositePart::Sky)),
            ("GROUND_ONLY", f(self.part == CompositePart::Ground)),
            ("ENCODE_SRGB", f(self.encode_srgb)),
            ("LIGHT_COUNT", self.light_count as f64),
        ]
    }
}

/// The pipeline of fragment entry `entry` compiled for `key`, from `cache` or compiled now.
#[allow(clippy::too_many_arguments)]
pub(super) fn cached_pipeline<'a>(
    cache: &'a mut std::collections::HashMap<PipelineKey, wgpu::RenderPipeline>,
    device: &wgpu::Device,
    module: &wgpu::ShaderModule,
    layout: &wgpu::PipelineLayout,
    label: &str,
    entry: &str,
    formats: &[wgpu::TextureFormat],
    key: PipelineKey,
) -> Result<&'a wgpu::RenderPipeline> {
    match cache.entry(key) {
        std::collections::hash_map::Entry::Occupied(e) => Ok(e.into_mut()),
        std::collections::hash_map::Entry::Vacant(e) => {
            let compare = key.part.depth_compare();
            let pipeline = catch(device, &format!("compiling {label}"), || {
                fullscreen_pipeline_depth_tested(
                    device,
                    label,
                    module,
                    layout,
                    entry,
                    formats,
                    &key.constants(),
                    compare,
                )
            })?;
            Ok(e.insert(pipeline))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::preset::MultipleScattering;

    #[test]
    fn diffusion_runs_in_the_box_and_falls_back_to_the_octaves_elsewhere() {
        let mut p = Preset::default();
        p.lighting.multiple_scattering = MultipleScattering::diffusion();
        p.layer.enabled = true;
        let layers = Features::new(&CloudParams::from_preset(&p, 1.0), true, false);
        assert!(layers.multiple_scattering && !layers.diffusion, "layers: {layers:?}");
        p.layer.enabled = false;
        let params = CloudParams::from_preset(&p, 1.0);
        let in_box = Features::new(&params, true, false);
        assert!(in_box.diffusion && !in_box.multiple_scattering, "box: {in_box:?}");
        let gl = Features::new(&params, false, false);
        assert!(gl.multiple_scattering && !gl.diffusion, "GL backend: {gl:?}");
        p.lighting.multiple_scattering = MultipleScattering::off();
        let off = Features::new(&CloudParams::from_preset(&p, 1.0), true, false);
        assert!(!off.multiple_scattering && !off.diffusion);
    }
}
