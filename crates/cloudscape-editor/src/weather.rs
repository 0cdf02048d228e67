//! Painting the weather: an in-memory weather map of the cloud layers (red = coverage, green =
//! cloud type, blue = density, as a weather-map PNG holds them) edited with a round brush.
//!
//! The brush adds `strength` (or, erasing, takes it away) to one channel, weighted by a
//! smooth falloff `(1 - (d / radius)²)²` that reaches zero at the radius, so that strokes
//! blend without rims; a stroke is a run of dabs spaced a fifth of the radius apart along the
//! pointer's path, each scaled by the frame's share of a second so that the paint builds at
//! the same rate whatever the frame rate. The change is kept in full precision (what the
//! 8-bit map could not hold is carried to the next dab), so that slow or light strokes still
//! paint. The map tiles as the layers' weather map does: dabs
//! wrap around its edges. The canvas is shared (`Arc`) with the editor's undo history, which
//! keeps a copy per stroke; the renderer shows it through
//! [`Renderer::set_weather_override`](cloudscape::Renderer::set_weather_override).

use std::path::Path;

/// The channel a brush paints.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// Red: the fraction of the sky covered (with the layers' `coverage`).
    Coverage,
    /// Green: the cloud type (0 stratus .. 1 cumulonimbus).
    Type,
    /// Blue: the density multiplier.
    Density,
}

impl Channel {
    fn index(self) -> usize {
        match self {
            Channel::Coverage => 0,
            Channel::Type => 1,
            Channel::Density => 2,
        }
    }
}

/// A brush: its radius as a fraction of the map's side, how much a second of painting adds,
/// and whether it erases.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Brush {
    /// Radius, fraction of the map's side (0.005 to 0.5).
    pub radius: f32,
    /// Change per second at the centre, in channel units (0 to 1 is the channel's range).
    pub strength: f32,
    /// Lowers the channel instead of raising it.
    pub erase: bool,
    /// The channel painted.
    pub channel: Channel,
}

impl Default for Brush {
    fn default() -> Self {
        Self { radius: 0.06, strength: 1.5, erase: false, channel: Channel::Coverage }
    }
}

/// A square RGBA8 weather map.
#[derive(Clone, Debug)]
pub struct WeatherCanvas {
    /// Pixels a side.
    pub side: u32,
    /// `side * side * 4` bytes, rows from the top (v = 0), x (u) fastest.
    pub rgba: Vec<u8>,
    /// What the bytes could not hold of the paint, per byte (in byte units, within ±0.5).
    residual: Vec<f32>,
}

/// Two maps are equal when their texels are (the carried fractions are not compared).
impl PartialEq for WeatherCanvas {
    fn eq(&self, other: &Self) -> bool {
        self.side == other.side && self.rgba == other.rgba
    }
}

impl WeatherCanvas {
    /// Side of a new canvas.
    pub const SIDE: u32 = 256;
    /// The largest map painted (each stroke keeps a copy for undo: 4 MiB at this side).
    pub const MAX_SIDE: u32 = 1024;

    /// A map of `side` x `side` RGBA8 texels; `None` when the sizes disagree or the side is
    /// outside 16 to [`MAX_SIDE`](Self::MAX_SIDE).
    pub fn from_rgba(side: u32, rgba: Vec<u8>) -> Option<Self> {
        ((16..=Self::MAX_SIDE).contains(&side) && rgba.len() == (side * side * 4) as usize).then(|| Self {
            side,
            residual: vec![0.0; rgba.len()],
            rgba,
        })
    }

    /// A canvas of uniform coverage `coverage`, cumulus (type 0.67), full density.
    pub fn uniform(coverage: f32) -> Self {
        let px = [(coverage.clamp(0.0, 1.0) * 255.0).round() as u8, 170, 255, 255];
        let n = (Self::SIDE * Self::SIDE) as usize;
        Self { side: Self::SIDE, rgba: px.iter().copied().cycle().take(n * 4).collect(), residual: vec![0.0; n * 4] }
    }

    /// Reads a weather-map PNG (square, 16 to 4096 pixels a side), as the renderer does.
    pub fn load_png(path: &Path) -> Result<Self, String> {
        let (side, rgba) = cloudscape::NoiseTextures::read_weather_png(path).map_err(|e| e.to_string())?;
        Self::from_rgba(side, rgba).ok_or_else(|| {
            format!("{}: {side} px a side; the painter takes maps up to {} px", path.display(), Self::MAX_SIDE)
        })
    }

    /// Writes the map as an RGBA PNG.
    pub fn save_png(&self, path: &Path) -> Result<(), String> {
        cloudscape::write_png(path, self.side, self.side, &self.rgba).map_err(|e| e.to_string())
    }

    /// The value of `channel` at texel (x, y), 0 to 1.
    pub fn value(&self, channel: Channel, x: u32, y: u32) -> f32 {
        self.rgba[((y * self.side + x) * 4) as usize + channel.index()] as f32 / 255.0
    }

    /// The mean of `channel` over the texels within `radius` (fraction of the side) of `uv`.
    pub fn mean_around(&self, channel: Channel, uv: [f32; 2], radius: f32) -> f32 {
        let (mut sum, mut n) = (0.0, 0);
        self.for_each_near(uv, radius, |i, _| {
            sum += self.rgba[i + channel.index()] as f32 / 255.0;
            n += 1;
        });
        if n == 0 {
            0.0
        } else {
            sum / n as f32
        }
    }

    /// Calls `f(byte index of the texel, weight)` for each texel within `radius` of `uv`,
    /// wrapping around the edges; the weight falls smoothly from 1 at `uv` to 0 at `radius`.
    fn for_each_near(&self, uv: [f32; 2], radius: f32, mut f: impl FnMut(usize, f32)) {
        let side = self.side as i64;
        let r = (radius * self.side as f32).max(0.5);
        let (cx, cy) = (uv[0] * self.side as f32 - 0.5, uv[1] * self.side as f32 - 0.5);
        let (x0, x1) = ((cx - r).floor() as i64, (cx + r).ceil() as i64);
        let (y0, y1) = ((cy - r).floor() as i64, (cy + r).ceil() as i64);
        for y in y0..=y1 {
            for x in x0..=x1 {
                let d2 = ((x as f32 - cx).powi(2) + (y as f32 - cy).powi(2)) / (r * r);
                if d2 >= 1.0 {
                    continue;
                }
                let (wx, wy) = (x.rem_euclid(side), y.rem_euclid(side));
                f(((wy * side + wx) * 4) as usize, (1.0 - d2) * (1.0 - d2));
            }
        }
    }

    /// One dab of `brush` at `uv` (map coordinates, 0 to 1 across), for `seconds` of painting.
    pub fn dab(&mut self, brush: &Brush, uv: [f32; 2], seconds: f32) {
        let amount = brush.strength * seconds * if brush.erase { -255.0 } else { 255.0 };
        let c = brush.channel.index();
        let mut changes = Vec::new();
        self.for_each_near(uv, brush.radius.clamp(0.001, 0.5), |i, w| changes.push((i + c, w)));
        for (i, w) in changes {
            let v = self.rgba[i] as f32 + self.residual[i] + amount * w;
            let byte = v.round().clamp(0.0, 255.0);
            self.rgba[i] = byte as u8;
            // Carried unless the channel is at its end.
            self.residual[i] = if (0.0..=255.0).contains(&v) { v - byte } else { 0.0 };
        }
    }

    /// A stroke segment from `from` to `to` (map coordinates), spread over `seconds`: dabs a
    /// fifth of the radius apart, sharing the time.
    pub fn stroke(&mut self, brush: &Brush, from: [f32; 2], to: [f32; 2], seconds: f32) {
        let length = ((to[0] - from[0]).powi(2) + (to[1] - from[1]).powi(2)).sqrt();
        let dabs = ((length / (brush.radius * 0.2).max(1e-4)).ceil() as usize).clamp(1, 256);
        for k in 1..=dabs {
            let t = k as f32 / dabs as f32;
            let uv = [from[0] + (to[0] - from[0]) * t, from[1] + (to[1] - from[1]) * t];
            self.dab(brush, uv, seconds / dabs as f32);
        }
    }

    /// The map as an egui image: coverage as brightness, type tinting it from blue (stratus)
    /// to orange (cumulonimbus), density as opacity over a dark background.
    pub fn to_color_image(&self) -> egui::ColorImage {
        let pixels = self
            .rgba
            .chunks_exact(4)
            .map(|p| {
                let (c, t, d) = (p[0] as f32 / 255.0, p[1] as f32 / 255.0, p[2] as f32 / 255.0);
                let tint = [0.55 + 0.45 * t, 0.75, 1.0 - 0.5 * t];
                let v = |k: usize| ((0.08 + 0.92 * c * (0.35 + 0.65 * d)) * tint[k] * 255.0) as u8;
                egui::Color32::from_rgb(v(0), v(1), v(2))
            })
            .collect();
        egui::ColorImage::new([self.side as usize, self.side as usize], pixels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn light_slow_strokes_still_paint_and_the_map_wraps() {
        // 5 s of a brush at 0.05 per second, in 600 frames at 120 fps: each dab is a tenth of
        // a byte, which rounding alone would lose; carried, the centre gains 0.25.
        let mut c = WeatherCanvas::uniform(0.0);
        let brush = Brush { radius: 0.05, strength: 0.05, erase: false, channel: Channel::Coverage };
        for _ in 0..600 {
            c.stroke(&brush, [0.5, 0.5], [0.5, 0.5], 1.0 / 120.0);
        }
        let centre = c.value(Channel::Coverage, 127, 127);
        assert!((centre - 0.25).abs() < 0.02, "the centre gained {centre}, expected 0.25");
        assert_eq!(c.value(Channel::Type, 127, 127), 170.0 / 255.0, "another channel changed");
        // A dab on the edge paints the opposite edge too (the map tiles).
        c.dab(&Brush { strength: 10.0, ..brush }, [0.0, 0.5], 1.0);
        assert!(c.value(Channel::Coverage, 0, 127) > 0.9 && c.value(Channel::Coverage, 255, 127) > 0.9);
        // Erasing takes it back to zero and no lower.
        c.dab(&Brush { strength: 10.0, erase: true, ..brush }, [0.0, 0.5], 1.0);
        assert_eq!(c.value(Channel::Coverage, 0, 127), 0.0);
    }
}
