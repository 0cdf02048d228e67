//! The cloud layers' uniforms (twins of `GpuLayer` and `LayerUniforms` in
//! `shaders/cloud_layer.wgsl`) and their packing: the noise offsets of each layer (the camera's
//! position and the wind's drift since time 0, modulo each tile, in f64, so that the shader's
//! camera-relative f32 positions stay exact at any distance), the steps per layer, and the
//! camera-following ground-shadow map's placement.

use crate::preset::{AnimationParams, LayerParams, MAX_LAYERS};

/// Side of each level of the layers' ground-shadow map (near, and a five times larger far one), texels.
pub const SHADOW_MAP_SIZE: u32 = 160;
/// Half the side of the ground-shadow map, meters.
pub const SHADOW_MAP_EXTENT: f64 = 12_000.0;

crate::gpu::uniforms! {
    /// One layer for the shader. Twin of `GpuLayer` in `shaders/cloud_layer.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct GpuLayer {
        /// Bottom, top, 1 / thickness, density.
        pub altitude: [f32; 4],
        /// Coverage, cloud type, type variation, 1 / shape tile.
        pub shape: [f32; 4],
        /// Shape lookup offset in tiles; w: 1 / detail tile.
        pub shape_offset: [f32; 4],
        /// Detail lookup offset in tiles.
        pub detail_offset: [f32; 4],
        /// Weather lookup offset (xy), skew of the tops (zw, meters).
        pub weather: [f32; 4],
        /// View-ray steps (x).
        pub steps: [u32; 4],
    }
}

crate::gpu::uniforms! {
    /// The layers' uniforms. Twin of `LayerUniforms` in `shaders/cloud_layer.wgsl`.
    #[repr(C)]
    #[derive(Clone, Copy, Debug, Default, PartialEq, bytemuck::Pod, bytemuck::Zeroable)]
    pub(crate) struct LayerUniforms {
        /// The layers.
        pub layers: [GpuLayer; MAX_LAYERS],
        /// Planet radius, camera altitude, max distance, haze distance.
        pub planet: [f32; 4],
        /// 1 / weather tile, 1 / curl tile, detail strength, curl strength.
        pub noise: [f32; 4],
        /// Curl lookup offset (xy), shadow map center relative to the camera (zw).
        pub curl_offset: [f32; 4],
        /// Direction toward the sun (xyz), shadow map half extent (w).
        pub shadow_dir: [f32; 4],
        /// The planet surface's albedo (rgb) and altitude (w).
        pub ground: [f32; 4],
        /// Wind shift (x, z) of the cloud shadows since the ground-shadow map was baked, meters.
        pub shadow_shift: [f32; 4],
        /// Layers in use.
        pub layer_count: u32,
        /// Light-march samples.
        pub light_steps: u32,
        /// Light-march reach, meters.
        pub light_distance: f32,
        /// Index of the shadow map's light, or `u32::MAX`.
        pub shadow_light: u32,
        /// 1: the planet's surface is drawn below the horizon.
        pub ground_on: u32,
        /// Padding.
        pub _pad0: u32,
        /// Padding.
        pub _pad1: u32,
        /// Padding.
        pub _pad2: u32,
    }
}

/// What the layers' uniforms depend on.
#[derive(Clone, Copy)]
pub(crate) struct LayerFrame<'a> {
    pub(crate) layer: &'a LayerParams,
    pub(crate) animation: &'a AnimationParams,
    pub(crate) time: f64,
    pub(crate) camera: [f64; 3],
    pub(crate) planet_radius: f32,
    pub(crate) primary_steps: u32,
    pub(crate) light_steps: u32,
    pub(crate) light_distance: f32,
    /// The sun: its index in the light list and direction.
    pub(crate) sun: Option<(usize, [f32; 3])>,
    /// The planet's surface: albedo and altitude.
    pub(crate) ground: Option<([f32; 3], f32)>,
}

/// Side of a texel of the ground-shadow map's near level, meters.
pub(crate) fn shadow_texel() -> f64 {
    2.0 * SHADOW_MAP_EXTENT / SHADOW_MAP_SIZE as f64
}

/// The point the ground-shadow map is baked from: the map's center on its texel grid, at the
/// ground (the map then depends on the camera only through the texel it is over).
pub(crate) fn shadow_origin(camera: [f64; 3]) -> [f64; 3] {
    let texel = shadow_texel();
    let snap = |x: f64| (x / texel).floor() * texel + 0.5 * texel;
    [snap(camera[0]), 0.0, snap(camera[2])]
}

fn fract(x: f64) -> f32 {
    (x - x.floor()) as f32
}

/// Where layer `index` of `layer` reads its weather map at the world point `xz` (meters) at
/// animation time `time`: map coordinates in [0, 1) (u along +x, v along +z, so texel rows
/// run along +z from v = 0). The map drifts with the layer's wind (`weather_drift` of it) and
/// each layer reads it at its own offset (`pack_layers`). For a map view (the editor's weather
/// painting) and tests.
pub fn weather_map_uv(
    layer: &LayerParams,
    animation: &AnimationParams,
    index: usize,
    time: f64,
    xz: [f64; 2],
) -> [f32; 2] {
    let tile = layer.weather_scale as f64;
    let own = layer.layers.get(index).map_or([0.0; 3], |l| l.wind);
    let wind = [0, 2].map(|i| (own[i] + animation.wind[i]) as f64);
    let decorrelate = [0.37 * index as f64, 0.61 * index as f64];
    let drift = layer.weather_drift as f64 * time;
    [fract((xz[0] - wind[0] * drift) / tile + decorrelate[0]), fract((xz[1] - wind[1] * drift) / tile + decorrelate[1])]
}

/// Packs the layers (sorted by altitude, lowest first, for the march's nearest-first order).
pub(crate) fn pack_layers(f: &LayerFrame) -> LayerUniforms {
    let p = f.layer;
    let c = f.camera;
    let t = f.time;
    let mut sorted: Vec<_> = p.layers.iter().take(MAX_LAYERS).enumerate().collect();
    sorted.sort_by(|a, b| a.1.bottom.total_cmp(&b.1.bottom));
    let thickest = sorted.iter().map(|(_, l)| l.thickness()).fold(1.0f32, f32::max);
    let mut layers = [GpuLayer::default(); MAX_LAYERS];
    let g = f.animation.wind;
    let evolution = f.animation.evolution as f64 * t;
    for (slot, (index, l)) in layers.iter_mut().zip(&sorted) {
        let wind = [0, 1, 2].map(|i| (l.wind[i] + g[i]) as f64);
        let shape_tile = (p.shape_scale * l.scale) as f64;
        let detail_tile = (p.detail_scale * l.scale) as f64;
        let weather_tile = p.weather_scale as f64;
        let moved = |k: f64, i: usize| c[i] - wind[i] * k * t;
        // Each layer reads the weather map at its own place, so that layers do not repeat
        // each other's pattern.
        let decorrelate = [0.37 * *index as f64, 0.61 * *index as f64];
        let horizontal = (wind[0] * wind[0] + wind[2] * wind[2]).sqrt();
        let skew = if horizontal > 1.0e-6 {
            [(wind[0] / horizontal) as f32 * l.skew, (wind[2] / horizontal) as f32 * l.skew]
        } else {
            [0.0, 0.0]
        };
        let steps = (f.primary_steps as f32 * l.thickness() / thickest).ceil().max(8.0) as u32;
        *slot = GpuLayer {
            altitude: [l.bottom, l.top, 1.0 / l.thickness(), l.density],
            shape: [
                (l.coverage * p.coverage).clamp(0.0, 1.0),
                l.cloud_type,
                l.type_variation,
                (1.0 / shape_tile) as f32,
            ],
            shape_offset: [
                fract(moved(1.0, 0) / shape_tile),
                fract((-wind[1] * t) / shape_tile - 0.1 * evolution),
                fract(moved(1.0, 2) / shape_tile),
                (1.0 / detail_tile) as f32,
            ],
            detail_offset: [
                fract(moved(p.detail_drift as f64, 0) / detail_tile),
                fract((-wind[1] * p.detail_drift as f64 * t) / detail_tile - evolution),
                fract(moved(p.detail_drift as f64, 2) / detail_tile),
                0.0,
            ],
            weather: [
                fract(moved(p.weather_drift as f64, 0) / weather_tile + decorrelate[0]),
                fract(moved(p.weather_drift as f64, 2) / weather_tile + decorrelate[1]),
                skew[0],
                skew[1],
            ],
            steps: [steps, 0, 0, 0],
        };
    }
    let curl_tile = p.curl_scale as f64;
    let first_wind = p.motion_wind(g).map(|w| w as f64 * p.detail_drift as f64);
    // The map's center on its own texel grid, relative to the camera.
    let center = shadow_origin(c);
    let (shadow_light, dir) = match f.sun {
        Some((i, d)) => (i as u32, d),
        None => (u32::MAX, [0.0, 1.0, 0.0]),
    };
    LayerUniforms {
        layers,
        planet: [f.planet_radius, c[1] as f32, p.max_distance, p.haze_distance],
        noise: [1.0 / p.weather_scale, 1.0 / p.curl_scale, p.detail_strength, p.curl_strength],
        curl_offset: [
            fract((c[0] - first_wind[0] * t) / curl_tile),
            fract((c[2] - first_wind[2] * t) / curl_tile),
            (center[0] - c[0]) as f32,
            (center[2] - c[2]) as f32,
        ],
        shadow_dir: [dir[0], dir[1], dir[2], SHADOW_MAP_EXTENT as f32],
        ground: f.ground.map_or([0.0; 4], |(a, h)| [a[0], a[1], a[2], h]),
        shadow_shift: [0.0; 4],
        layer_count: sorted.len() as u32,
        light_steps: f.light_steps,
        light_distance: f.light_distance,
        shadow_light,
        ground_on: f.ground.is_some() as u32,
        _pad0: 0,
        _pad1: 0,
        _pad2: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frame<'a>(
        layer: &'a LayerParams,
        animation: &'a AnimationParams,
        time: f64,
        camera: [f64; 3],
    ) -> LayerFrame<'a> {
        LayerFrame {
            layer,
            animation,
            time,
            camera,
            planet_radius: 6.36e6,
            primary_steps: 64,
            light_steps: 6,
            light_distance: 800.0,
            sun: Some((0, [0.0, 1.0, 0.0])),
            ground: None,
        }
    }

    #[test]
    fn the_weather_map_uv_at_the_camera_is_the_packed_offset() {
        // The shader reads the map at (x - camera) / tile + offset: at the camera, the offset.
        let mut p = LayerParams::default();
        p.layers.reverse();
        let a = AnimationParams { wind: [7.0, 0.0, -3.0], ..Default::default() };
        let camera = [12_345.0, 800.0, -54_321.0];
        let u = pack_layers(&frame(&p, &a, 300.0, camera));
        // After sorting, slot 0 holds the lowest layer: its index in the list.
        let lowest = (0..p.layers.len()).min_by(|&i, &j| p.layers[i].bottom.total_cmp(&p.layers[j].bottom)).unwrap();
        let uv = weather_map_uv(&p, &a, lowest, 300.0, [camera[0], camera[2]]);
        let w = u.layers[0].weather;
        assert!((uv[0] - w[0]).abs() < 1e-5 && (uv[1] - w[1]).abs() < 1e-5, "{uv:?} vs {w:?}");
    }

    #[test]
    fn layers_are_sorted_and_steps_follow_thickness() {
        let mut p = LayerParams::default();
        p.layers.reverse();
        let a = AnimationParams::default();
        let u = pack_layers(&frame(&p, &a, 0.0, [0.0; 3]));
        assert_eq!(u.layer_count, 2);
        assert!(u.layers[0].altitude[0] < u.layers[1].altitude[0], "lowest first");
        assert_eq!(u.layers[0].steps[0], 64, "the thickest layer takes primary_steps");
        assert!(u.layers[1].steps[0] >= 8 && u.layers[1].steps[0] < 64);
    }

    #[test]
    fn offsets_are_exact_far_from_the_origin() {
        // A camera 1000 km out and a wind running for a day: the offsets stay in [0, 1) and
        // moving the camera by one tile gives the same offsets (the pattern repeats exactly).
        let p = LayerParams::default();
        let a = AnimationParams::default();
        let tile = p.shape_scale as f64 * p.layers[0].scale as f64;
        let u1 = pack_layers(&frame(&p, &a, 86_400.0, [1.0e6, 500.0, -2.0e6]));
        let u2 = pack_layers(&frame(&p, &a, 86_400.0, [1.0e6 + tile, 500.0, -2.0e6]));
        for v in u1.layers[0].shape_offset[..3].iter() {
            assert!((0.0..1.0).contains(v));
        }
        assert!((u1.layers[0].shape_offset[0] - u2.layers[0].shape_offset[0]).abs() < 1.0e-4);
        // The wind moves the lookup: a second later the offset differs by wind / tile.
        let u3 = pack_layers(&frame(&p, &a, 86_401.0, [1.0e6, 500.0, -2.0e6]));
        let expected = -(p.layers[0].wind[0] as f64) / tile;
        let got = (u3.layers[0].shape_offset[0] - u1.layers[0].shape_offset[0]) as f64;
        assert!((got - expected).abs() < 1.0e-4, "{got} vs {expected}");
    }

    #[test]
    fn coverage_scale_zero_clears_every_layer() {
        let p = LayerParams { coverage: 0.0, ..Default::default() };
        let a = AnimationParams::default();
        let u = pack_layers(&frame(&p, &a, 0.0, [0.0; 3]));
        assert!(u.layers.iter().all(|l| l.shape[0] == 0.0));
    }
}
