//! The physical sky of the cloud pass: the sky-view table of [`crate::Sky`], computed
//! on the CPU per unit of sun irradiance when the sun, the camera's altitude (in 100 m or 5%
//! steps) or the atmosphere change (the atmosphere's transmittance and multiple-scattering
//! tables only with the atmosphere), rescaled when only the sun's irradiance changes, and
//! uploaded to the texture the march samples.

use super::*;

impl CloudPass {
    /// The physical sky of [`SkyModel::Atmosphere`] for these parameters: recomputed per unit of
    /// sun irradiance (on the CPU, about 10 ms in release) when the sun's direction or the camera's
    /// altitude (in steps of 100 m or 5%) changed, with the atmosphere's tables too when the
    /// atmosphere changed (about seven times the sky-view table's samples), and scaled and uploaded when
    /// the sun's irradiance changed too; `None` for the other sky models or without a
    /// directional light.
    pub(super) fn update_sky(&mut self, queue: &wgpu::Queue, params: &CloudParams) -> Option<&Sky> {
        if params.sky.model != SkyModel::Atmosphere || params.sky.atmosphere.validate().is_err() {
            return None;
        }
        let sun = crate::preset::sun(&params.lights)?;
        let sun = (sun.direction, sun.irradiance);
        let camera = params.view.inverse().w_axis;
        if !camera.is_finite() || !sun.1.iter().all(|c| c.is_finite()) {
            return None;
        }
        let air = &params.sky.atmosphere;
        let key = SkyKey {
            params: air.clone(),
            sun_dir: sun.0,
            // The sky changes little with the viewer's height: steps of 100 m or 5%, so that a
            // moving camera does not recompute the table every frame.
            camera_altitude: {
                let h = (air.altitude + camera.y).max(0.0);
                let step = (0.05 * h).max(100.0);
                (h / step).round() * step
            },
            cloud_altitude: cloud_altitude(params),
        };
        let fresh = self.sky.as_ref().map(|s| &s.key) != Some(&key);
        if fresh {
            // The atmosphere's tables (transmittance, multiple scattering) outlive a moving sun.
            let tables = match self.sky.take() {
                Some(old) if old.tables.params() == air => old.tables,
                _ => AtmosphereTables::new(air),
            };
            let unit = Sky::from_tables(&tables, key.sun_dir, [1.0; 3], key.camera_altitude, key.cloud_altitude);
            self.sky = Some(SkyCache { key, tables, scaled: unit.clone(), unit, irradiance: sun.1 });
        }
        let cache = self.sky.as_mut()?;
        if fresh || cache.irradiance != sun.1 {
            cache.irradiance = sun.1;
            cache.scaled = cache.unit.scaled(sun.1);
            let sky = &cache.scaled;
            let (w, h) = (crate::atmosphere::SKY_WIDTH, crate::atmosphere::SKY_HEIGHT);
            queue.write_texture(
                self.sky_table.0.as_image_copy(),
                bytemuck::cast_slice(&sky.table_f16()),
                wgpu::TexelCopyBufferLayout { offset: 0, bytes_per_row: Some(w * 8), rows_per_image: Some(h) },
                wgpu::Extent3d { width: w, height: h, depth_or_array_layers: 1 },
            );
        }
        self.sky.as_ref().map(|s| &s.scaled)
    }

    /// The physical sky last computed by [`prepare`](Self::prepare) (sky model `Atmosphere`).
    pub fn sky(&self) -> Option<&Sky> {
        self.sky.as_ref().map(|s| &s.scaled)
    }
}

/// Altitude above sea level where the sun's transmittance is taken: the middle of the first
/// cloud layer, or of the box.
pub(super) fn cloud_altitude(params: &CloudParams) -> f32 {
    let middle = match params.layer.layers.first().filter(|_| params.layer.enabled) {
        Some(l) => 0.5 * (l.bottom + l.top),
        None => 0.5 * (params.domain.min[1] + params.domain.max[1]),
    };
    params.sky.atmosphere.altitude + middle
}

/// The physical sky: what it was computed for, per unit of sun irradiance, and at the
/// irradiance last uploaded.
pub(super) struct SkyCache {
    pub(super) key: SkyKey,
    pub(super) tables: AtmosphereTables,
    pub(super) unit: Sky,
    pub(super) irradiance: [f32; 3],
    pub(super) scaled: Sky,
}

/// What the physical sky was computed for.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct SkyKey {
    pub(super) params: crate::atmosphere::AtmosphereParams,
    pub(super) sun_dir: [f32; 3],
    pub(super) camera_altitude: f32,
    pub(super) cloud_altitude: f32,
}

pub(super) fn create_sky_table(device: &wgpu::Device) -> (wgpu::Texture, wgpu::TextureView) {
    let size = (crate::atmosphere::SKY_WIDTH, crate::atmosphere::SKY_HEIGHT);
    create_sampled_2d(device, "cloudscape sky-view table", size, wgpu::TextureFormat::Rgba16Float)
}
