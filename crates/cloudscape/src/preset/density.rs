//! The cloud box and the density generation (the report's section 2.1, plus Worley, curl
//! noise and cloud types).

use super::param::{invalid, other, range, Widget};
use crate::error::Result;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// The largest coordinate a position may have, meters.
pub(crate) const BIG: f64 = 1.0e7;

crate::params! {
    /// The axis-aligned box that holds the clouds, in meters. Density is zero outside it.
    #[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
    pub struct Domain {
        /// Lower corner of the cloud box.
        pub min: [f32; 3] = [-1500.0, 600.0, -1500.0], range(-BIG, BIG).unit("m").widget(Widget::Drag).step(10.0);
        /// Upper corner of the cloud box; larger than `min` on every axis.
        pub max: [f32; 3] = [1500.0, 1600.0, 1500.0], range(-BIG, BIG).unit("m").widget(Widget::Drag).step(10.0);
    }
}

impl Domain {
    /// Size of the box on each axis, meters.
    pub fn size(&self) -> [f32; 3] {
        [self.max[0] - self.min[0], self.max[1] - self.min[1], self.max[2] - self.min[2]]
    }

    /// Rejects non-finite corners and empty boxes.
    pub fn validate(&self) -> Result<()> {
        super::param::check(self, "domain")?;
        for axis in 0..3 {
            if self.max[axis] - self.min[axis] < 1.0e-3 {
                return Err(invalid(
                    format!("domain.max[{axis}]"),
                    self.max[axis].to_string(),
                    format!("greater than domain.min[{axis}] = {}", self.min[axis]),
                ));
            }
        }
        Ok(())
    }
}

crate::params! {
    /// Density generation (the report's section 2.1, plus Worley, curl noise and cloud types).
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct DensityParams {
        /// Noise seed of the box's volume and of the layers' noise textures: the same seed gives
        /// the same clouds, bit for bit, on the same adapter.
        pub seed: u32 = 1, range(0.0, u32::MAX as f64).widget(Widget::Drag).step(1.0);
        /// fBm octaves of the base shape.
        pub octaves: u32 = 5, range(1.0, 10.0).section("Noise");
        /// Base-shape frequency, in features across the domain's larger horizontal side.
        pub frequency: f32 = 4.0, range(0.01, 256.0).section("Noise");
        /// Amplitude factor from one octave to the next (the report's 0.7).
        pub gain: f32 = 0.7, range(0.0, 1.0).section("Noise");
        /// Frequency factor from one octave to the next (the report's 2.58).
        pub lacunarity: f32 = 2.58, range(1.0, 4.0).section("Noise");
        /// Offset added to the noise position per octave index, decorrelating octaves.
        pub octave_offset: [f32; 3] = [0.37, 1.73, 2.91], range(-1000.0, 1000.0).step(0.01).section("Noise");
        /// Fraction of the sky the coverage map lets clouds into (0 clear .. 1 overcast).
        pub coverage: f32 = 0.6, range(0.0, 1.0);
        /// Frequency of the 2D coverage map, in features across the domain.
        pub coverage_frequency: f32 = 2.0, range(0.01, 256.0);
        /// Exponent of the height factor `1 - |h|`; larger rounds the clouds more.
        pub alpha: f32 = 1.5, range(0.05, 16.0);
        /// Frequency of the detail noise subtracted from the shape.
        pub detail_frequency: f32 = 16.0, range(0.01, 1024.0).section("Noise");
        /// fBm octaves of the detail noise (0 disables it).
        pub detail_octaves: u32 = 3, range(0.0, 8.0).section("Noise");
        /// How much of the detail noise is subtracted from the shape (0 = none).
        pub detail_strength: f32 = 0.25, range(0.0, 2.0);
        /// Density at the cores of the clouds (dimensionless; scales the whole volume).
        pub density_max: f32 = 1.0, range(0.0, 1.0e6);
        /// Blend of the base shape from simplex fBm (0) to inverted Worley fBm (1).
        pub worley_mix: f32 = 0.5, range(0.0, 1.0).section("Noise");
        /// Frequency of the Worley cells, in cells across the domain.
        pub worley_frequency: f32 = 4.0, range(0.01, 256.0).section("Noise");
        /// Displacement of the detail lookup by curl noise, in detail-noise units (0 = off).
        pub curl_strength: f32 = 0.15, range(0.0, 4.0).section("Noise");
        /// Frequency of the curl noise, in features across the domain.
        pub curl_frequency: f32 = 6.0, range(0.01, 256.0).section("Noise");
        /// Vertical profile: 0 stratus, 1 stratocumulus, 2 cumulus, 3 cumulonimbus; fractions blend.
        pub cloud_type: f32 = 2.0, range(0.0, 3.0);
        /// Translation of the noise, in noise units (the domain's larger horizontal side is 1): a
        /// fixed offset; for wind over time see `animation.wind`.
        pub wind_offset: [f32; 3] = [0.0; 3], range(-10000.0, 10000.0).step(0.01).section("Noise");
        /// Optional weather map (PNG): red = coverage, green = cloud type (0 stratus .. 1
        /// cumulonimbus), mapped onto the domain's x/z extent. Replaces the noise coverage and
        /// `cloud_type`. A relative path is relative to the working directory.
        pub weather_map: Option<PathBuf> = None, other("PNG path or None");
        /// Optional density grid file (OpenVDB `.vdb`, or `.npy`: float32, indexed `[z][y][x]`)
        /// used as the volume in place of the generated noise; it fills the domain box (a
        /// `.vdb`'s own placement is `DensityGrid::domain`; voxel centers at
        /// `min + (i + 0.5) / n * (max - min)`, trilinear, clamped to the edge voxel), its shape
        /// replaces `quality.volume_size`, and the other density fields do not apply. It stays in
        /// place (no wind, no evolution). See [`crate::DensityGrid`].
        pub file: Option<PathBuf> = None, other("`.vdb` or `.npy` path, or None");
    }
}

impl DensityParams {
    /// The fields that the cloud layers do not use (all but the seed; the editor greys them out).
    pub fn box_only_fields() -> Vec<&'static str> {
        Self::PARAMS.iter().map(|p| p.name).filter(|n| *n != "seed").collect()
    }

    /// Rejects NaN and out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        super::param::check(self, "density")
    }
}
