//! The planet's horizon on screen, for the composite over the cloud layers.
//!
//! Over the layers the composite's background pixels show either the sky or the planet's
//! ground, and this Mesa runs both sides of a branch: every background pixel paid the
//! ground's lighting (its cloud shadow, the haze) and the sky. So the background draw is split
//! into bands of output rows by what their pixels can see, each drawn under a scissor by a
//! pipeline compiled for it (`CompositePart::Sky`, `CompositePart::Ground`, and the full
//! background shader for the bands the horizon crosses).
//!
//! The test is exact on the sphere: from a camera at distance c from the planet's center, a
//! view ray of unit direction d reaches the ground sphere of radius r (before any other
//! crossing) iff d.y <= -sqrt(1 - r^2 / c^2) (`sphere_hits` in `shaders/cloud_layer.wgsl`:
//! its discriminant c^2 d.y^2 - (c^2 - r^2) and its near root's sign). Over a band's rectangle
//! of pixel centers, d.y takes its extremes on the rectangle's edges unless the zenith or the
//! nadir projects inside it; along an edge (a segment of screen points, unnormalized
//! directions a + x b) d.y has one critical point, x* = (a.y B - b.y A) / (b.y B - a.y C)
//! with A = |a|^2, B = a.b, C = |b|^2. So each band is classified from its corners, four
//! critical points and the two poles, in f64, with a margin far above the shader's f32
//! rounding.

use super::pipelines::CompositePart;
use glam::{DVec2, DVec3, DVec4, Mat4};

/// Output rows per band of the split background.
pub(super) const BAND_ROWS: u32 = 8;

/// Margin of the classification in d.y (about 0.006 degrees; the shader's f32 direction is
/// good to about 1e-6).
const MARGIN: f64 = 1.0e-4;

/// Whether the tests turned the split off (`fault::whole_background`).
pub(super) fn split_disabled() -> bool {
    #[cfg(feature = "fault-injection")]
    if crate::gpu::fault::whole_background_on() {
        return true;
    }
    false
}

/// The planet as the composite sees it: its radius, the camera's altitude and the ground's
/// (meters), `None` where no ground is drawn.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Planet {
    pub(super) radius: f64,
    pub(super) camera_altitude: f64,
    pub(super) ground_altitude: f64,
}

/// The background's draws over the layers: runs of output rows `[y0, y1)` and what they show
/// (`Sky`, `Ground`, or `Background` where the horizon may cross them). `inv_view_proj_camera`
/// maps NDC (at depth 0.5) to camera-relative points, as the shader's `view_ray` uses it.
/// Without a ground (`None`, or a camera at or below it) every row shows the sky.
pub(super) fn background_bands(
    inv_view_proj_camera: Mat4,
    size: (u32, u32),
    planet: Option<Planet>,
) -> Vec<(CompositePart, u32, u32)> {
    let (w, h) = size;
    let Some(p) = planet.filter(|p| p.camera_altitude > p.ground_altitude && w > 0 && h > 0) else {
        return vec![(CompositePart::Sky, 0, h)];
    };
    let c = p.radius + p.camera_altitude;
    let r = p.radius + p.ground_altitude;
    // The ground's pixels: d.y <= -dip.
    let dip = (1.0 - (r / c) * (r / c)).max(0.0).sqrt();
    let m = inv_view_proj_camera.as_dmat4();
    // The view direction through a pixel position (pixels, as the shader's ndc_of).
    let ndc = |x: f64, y: f64| DVec2::new(x / w as f64 * 2.0 - 1.0, 1.0 - y / h as f64 * 2.0);
    let homogeneous = |x: f64, y: f64| {
        let n = ndc(x, y);
        m * DVec4::new(n.x, n.y, 0.5, 1.0)
    };
    // The unprojection's w must keep one sign across the screen (a perspective or orthographic
    // projection: w depends on the depth alone); otherwise nothing is split.
    let corners = [(0.5, 0.5), (w as f64 - 0.5, 0.5), (0.5, h as f64 - 0.5), (w as f64 - 0.5, h as f64 - 0.5)];
    let signs = corners.map(|(x, y)| homogeneous(x, y).w);
    if !signs.iter().all(|&s| s > 0.0) && !signs.iter().all(|&s| s < 0.0) {
        return vec![(CompositePart::Background, 0, h)];
    }
    let sign = signs[0].signum();
    let direction = |x: f64, y: f64| homogeneous(x, y).truncate() * sign;
    let elevation = |d: DVec3| d.y / d.length();
    // Range of d.y along the segment from pixel position s0 to s1.
    let segment = |s0: (f64, f64), s1: (f64, f64)| {
        let a = direction(s0.0, s0.1);
        let b = direction(s1.0, s1.1) - a;
        let (ea, eb) = (elevation(a), elevation(a + b));
        let (mut lo, mut hi) = (ea.min(eb), ea.max(eb));
        let (aa, ab, bb) = (a.dot(a), a.dot(b), b.dot(b));
        let den = b.y * ab - a.y * bb;
        if den.abs() > 0.0 {
            let t = (a.y * ab - b.y * aa) / den;
            if (0.0..=1.0).contains(&t) {
                let e = elevation(a + b * t);
                lo = lo.min(e);
                hi = hi.max(e);
            }
        }
        (lo, hi)
    };
    // Where the zenith and the nadir fall on screen (pixel positions), when in front.
    let forward = m.inverse();
    let pole = |y: f64| {
        let clip = forward * DVec4::new(0.0, y, 0.0, 1.0);
        (clip.w > 0.0).then(|| {
            let n = clip.truncate() / clip.w;
            ((n.x + 1.0) * 0.5 * w as f64, (1.0 - n.y) * 0.5 * h as f64)
        })
    };
    let (zenith, nadir) = (pole(1.0), pole(-1.0));
    let (x0, x1) = (0.5, w as f64 - 0.5);
    let mut bands: Vec<(CompositePart, u32, u32)> = Vec::new();
    for y0 in (0..h).step_by(BAND_ROWS as usize) {
        let y1 = (y0 + BAND_ROWS).min(h);
        let (top, bottom) = (y0 as f64 + 0.5, y1 as f64 - 0.5);
        let inside =
            |q: Option<(f64, f64)>| q.is_some_and(|(x, y)| (x0..=x1).contains(&x) && (top..=bottom).contains(&y));
        let edges = [
            segment((x0, top), (x1, top)),
            segment((x0, bottom), (x1, bottom)),
            segment((x0, top), (x0, bottom)),
            segment((x1, top), (x1, bottom)),
        ];
        let mut lo = edges.iter().map(|e| e.0).fold(f64::INFINITY, f64::min);
        let mut hi = edges.iter().map(|e| e.1).fold(f64::NEG_INFINITY, f64::max);
        if inside(nadir) {
            lo = -1.0;
        }
        if inside(zenith) {
            hi = 1.0;
        }
        let part = if lo > -dip + MARGIN {
            CompositePart::Sky
        } else if hi < -dip - MARGIN {
            CompositePart::Ground
        } else {
            CompositePart::Background
        };
        match bands.last_mut() {
            Some(last) if last.0 == part => last.2 = y1,
            _ => bands.push((part, y0, y1)),
        }
    }
    bands
}

#[cfg(test)]
mod tests {
    use super::*;

    const EARTH: Planet = Planet { radius: 6_371_000.0, camera_altitude: 1000.0, ground_altitude: 0.0 };

    fn camera(pitch_deg: f32, roll_deg: f32) -> Mat4 {
        camera_fov(pitch_deg, roll_deg, 60.0)
    }

    fn camera_fov(pitch_deg: f32, roll_deg: f32, fov_deg: f32) -> Mat4 {
        let proj = glam::camera::rh::proj::directx::perspective(fov_deg.to_radians(), 16.0 / 9.0, 1.0, 100_000.0);
        let rot =
            glam::Quat::from_rotation_x(pitch_deg.to_radians()) * glam::Quat::from_rotation_z(roll_deg.to_radians());
        let view = Mat4::from_quat(rot.inverse());
        super::super::uniforms::camera_relative_unprojection(proj, view)
    }

    /// Whether the shader's test puts pixel (x, y) on the ground (f64, as `sphere_hits`).
    fn ground_pixel(m: Mat4, size: (u32, u32), x: f64, y: f64, p: Planet) -> bool {
        let n = DVec2::new(x / size.0 as f64 * 2.0 - 1.0, 1.0 - y / size.1 as f64 * 2.0);
        let hv = m.as_dmat4() * DVec4::new(n.x, n.y, 0.5, 1.0);
        let d = (hv.truncate() / hv.w).normalize();
        let c = p.radius + p.camera_altitude;
        let r = p.radius + p.ground_altitude;
        d.y < 0.0 && c * c * d.y * d.y >= c * c - r * r
    }

    /// Every pixel of a Sky band misses the ground and every pixel of a Ground band hits it,
    /// for level, pitched and rolled cameras of several fields of view; a level camera splits
    /// into sky, one band across the horizon, and ground.
    #[test]
    fn bands_hold_only_the_pixels_they_are_drawn_for() {
        let size = (160, 90);
        // Pitches from straight down to straight up, level and rolled, narrow and wide (a
        // sweep that fails with the edges' critical points left out: a camera pitched 55
        // degrees down sees the horizon bend across its rows).
        let mut cases = vec![(0.0, 90.0, 60.0)];
        for pitch in (-90..=90).step_by(5) {
            for roll in [0.0, 5.0, 30.0] {
                for fov in [60.0, 100.0, 140.0] {
                    cases.push((pitch as f32, roll, fov));
                }
            }
        }
        for (pitch, roll, fov) in cases {
            let m = camera_fov(pitch, roll, fov);
            let bands = background_bands(m, size, Some(EARTH));
            assert_eq!(bands.first().map(|b| b.1), Some(0));
            assert_eq!(bands.last().map(|b| b.2), Some(size.1));
            for pair in bands.windows(2) {
                assert_eq!(pair[0].2, pair[1].1, "{pitch} {roll} {fov}: bands are contiguous");
            }
            for &(part, y0, y1) in &bands {
                for y in y0..y1 {
                    for x in 0..size.0 {
                        let g = ground_pixel(m, size, x as f64 + 0.5, y as f64 + 0.5, EARTH);
                        match part {
                            CompositePart::Sky => assert!(!g, "{pitch} {roll} {fov}: ground in a sky band at {x},{y}"),
                            CompositePart::Ground => {
                                assert!(g, "{pitch} {roll} {fov}: sky in a ground band at {x},{y}")
                            }
                            _ => {}
                        }
                    }
                }
            }
        }
        let level = background_bands(camera(0.0, 0.0), size, Some(EARTH));
        let parts: Vec<_> = level.iter().map(|b| b.0).collect();
        assert_eq!(parts, [CompositePart::Sky, CompositePart::Background, CompositePart::Ground]);
        assert_eq!(level[1].2 - level[1].1, BAND_ROWS, "the horizon crosses one band");
        // Rolled 90 degrees the horizon runs down the screen: every band is mixed.
        let rolled = background_bands(camera(0.0, 90.0), size, Some(EARTH));
        assert_eq!(rolled, [(CompositePart::Background, 0, size.1)]);
        // Looking straight down from 1 km, the whole view is ground.
        let down = background_bands(camera(-90.0, 0.0), size, Some(EARTH));
        assert_eq!(down, [(CompositePart::Ground, 0, size.1)]);
    }

    #[test]
    fn without_a_ground_every_row_is_sky() {
        let m = camera(-10.0, 0.0);
        assert_eq!(background_bands(m, (64, 48), None), [(CompositePart::Sky, 0, 48)]);
        let below = Planet { ground_altitude: 2000.0, ..EARTH };
        assert_eq!(background_bands(m, (64, 48), Some(below)), [(CompositePart::Sky, 0, 48)]);
    }
}
