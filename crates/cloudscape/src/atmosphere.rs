//! A physical sky: single scattering in a planetary atmosphere of Rayleigh and Mie scatterers
//! with ozone absorption, computed on the CPU into a small sky-view table.
//!
//! The model and its constants are those of Hillaire, *A Scalable and Production Ready Sky and
//! Atmosphere Rendering Technique* (EGSR 2020), after Bruneton & Neyret (2008): an Earth of
//! radius 6360 km (`planet_radius`) with a 100 km atmosphere; Rayleigh scattering `(5.802, 13.558, 33.1)e-6 /m`
//! with an 8 km scale height; Mie scattering `3.996e-6 /m` and absorption `0.444e-6 /m` with a
//! 1.2 km scale height and a Cornette-Shanks phase; ozone absorption `(0.650, 1.881, 0.085)e-6 /m`
//! in a tent 30 km wide around 25 km. The sky-view table (like Hillaire's sky-view LUT: world
//! azimuth by elevation, with the rows packed toward the horizon) holds the radiance seen from
//! the camera's altitude in each direction, per unit of sun irradiance at the top of the
//! atmosphere, times the sun's irradiance; it is rebuilt when the sun, the camera altitude
//! or the parameters change, with the sun's transmittance at each sample looked up in a
//! transmittance table (altitude by elevation) built first, as in Hillaire's transmittance LUT. The sun's light reaching the clouds is its top-of-atmosphere
//! irradiance times the transmittance of the air from the domain's center toward it, so a
//! low sun comes out orange and red without hand-tuning. Multiple scattering in the air is
//! left out (the sky is slightly too dark and saturated near the horizon at sunset).
//!
//! Aerial perspective (the air between the camera and the clouds or solids) is applied in
//! `cloud.wgsl` with the same coefficients: `L * T + sky * (1 - T)`, `T` the transmittance of
//! a straight path through the exponential profile at the path's mean altitude.

pub use crate::preset::AtmosphereParams;

/// Thickness of the atmosphere above the ground, meters (its top is at `planet_radius` plus this).
pub const ATMOSPHERE_HEIGHT: f32 = 100_000.0;
/// Rayleigh scattering at sea level, 1/m (linear RGB).
pub const RAYLEIGH_SCATTERING: [f32; 3] = [5.802e-6, 13.558e-6, 33.1e-6];
/// Rayleigh scale height, meters.
pub const RAYLEIGH_HEIGHT: f32 = 8000.0;
/// Mie scattering at sea level, 1/m.
pub const MIE_SCATTERING: f32 = 3.996e-6;
/// Mie absorption at sea level, 1/m.
pub const MIE_ABSORPTION: f32 = 0.444e-6;
/// Mie scale height, meters.
pub const MIE_HEIGHT: f32 = 1200.0;
/// Ozone absorption at the peak of its layer, 1/m.
pub const OZONE_ABSORPTION: [f32; 3] = [0.650e-6, 1.881e-6, 0.085e-6];

/// Width (azimuth) of the sky-view table.
pub const SKY_WIDTH: u32 = 96;
/// Height (elevation, -90 to +90 degrees) of the sky-view table.
pub const SKY_HEIGHT: u32 = 48;

impl AtmosphereParams {
    /// Radius of the top of the atmosphere, meters.
    pub fn top_radius(&self) -> f32 {
        self.planet_radius + ATMOSPHERE_HEIGHT
    }

    fn rayleigh_scattering(&self) -> [f32; 3] {
        RAYLEIGH_SCATTERING.map(|b| b * self.rayleigh)
    }

    /// Scattering (Rayleigh rgb, Mie) and extinction (rgb) at altitude `h` meters.
    fn coefficients(&self, h: f32) -> ([f32; 3], f32, [f32; 3]) {
        let r = (-h.max(0.0) / RAYLEIGH_HEIGHT).exp();
        let m = (-h.max(0.0) / MIE_HEIGHT).exp();
        let o = (1.0 - (h - 25_000.0).abs() / 15_000.0).max(0.0) * self.ozone;
        let rs = self.rayleigh_scattering().map(|b| b * r);
        let ms = MIE_SCATTERING * self.mie * m;
        let ma = MIE_ABSORPTION * self.mie * m;
        let ext = [0, 1, 2].map(|c| rs[c] + ms + ma + OZONE_ABSORPTION[c] * o);
        (rs, ms, ext)
    }

    /// Transmittance of the air from altitude `h` (meters above sea level) toward a direction
    /// whose cosine with the local zenith is `mu`: zero when the ray hits the ground.
    pub fn transmittance(&self, h: f32, mu: f32) -> [f32; 3] {
        let r = self.planet_radius + h.max(0.0);
        if ray_hits_ground(r, mu, self.planet_radius) {
            return [0.0; 3];
        }
        let t_top = ray_sphere_exit(r, mu, self.top_radius());
        let od = self.optical_depth(r, mu, t_top, 16);
        od.map(|x| (-x).exp())
    }

    /// Optical depth (rgb) along `t_end` meters from radius r with zenith cosine mu, with
    /// `n` samples packed toward the start (where the air is densest).
    fn optical_depth(&self, r: f32, mu: f32, t_end: f32, n: u32) -> [f32; 3] {
        let mut od = [0.0f32; 3];
        for i in 0..n {
            let (t, dt) = quadratic_step(i, n, t_end);
            let h = radius_at(r, mu, t) - self.planet_radius;
            let (_, _, ext) = self.coefficients(h);
            for c in 0..3 {
                od[c] += ext[c] * dt;
            }
        }
        od
    }
}

/// Sample `i` of `n` over [0, t_end] with spacing growing linearly: its distance and length.
fn quadratic_step(i: u32, n: u32, t_end: f32) -> (f32, f32) {
    let a = i as f32 / n as f32;
    let b = (i + 1) as f32 / n as f32;
    let m = (i as f32 + 0.5) / n as f32;
    (t_end * m * m, t_end * (b * b - a * a))
}

fn radius_at(r: f32, mu: f32, t: f32) -> f32 {
    (r * r + t * t + 2.0 * r * mu * t).max(0.0).sqrt()
}

fn ray_hits_ground(r: f32, mu: f32, ground: f32) -> bool {
    mu < 0.0 && r * r * (mu * mu - 1.0) + ground * ground >= 0.0
}

fn ray_sphere_exit(r: f32, mu: f32, radius: f32) -> f32 {
    let disc = (r * r * (mu * mu - 1.0) + radius * radius).max(0.0);
    (-r * mu + disc.sqrt()).max(0.0)
}

fn ray_ground_hit(r: f32, mu: f32, ground: f32) -> f32 {
    let disc = (r * r * (mu * mu - 1.0) + ground * ground).max(0.0);
    (-r * mu - disc.sqrt()).max(0.0)
}

fn rayleigh_phase(cos: f32) -> f32 {
    3.0 / (16.0 * std::f32::consts::PI) * (1.0 + cos * cos)
}

/// Cornette-Shanks phase function (the Mie phase of Bruneton and Hillaire).
fn mie_phase(cos: f32, g: f32) -> f32 {
    let g2 = g * g;
    let k = 3.0 / (8.0 * std::f32::consts::PI) * (1.0 - g2) / (2.0 + g2);
    k * (1.0 + cos * cos) / (1.0 + g2 - 2.0 * g * cos).max(1.0e-6).powf(1.5)
}

/// Unit direction of table texel (x, y), world axes (+Y up).
pub fn sky_direction(x: f32, y: f32) -> [f32; 3] {
    let az = (x / SKY_WIDTH as f32) * 2.0 * std::f32::consts::PI - std::f32::consts::PI;
    let s = y / SKY_HEIGHT as f32 * 2.0 - 1.0;
    let el = s * s.abs() * std::f32::consts::FRAC_PI_2;
    [el.cos() * az.cos(), el.sin(), el.cos() * az.sin()]
}

/// The sky for one sun and camera altitude.
#[derive(Clone, Debug, PartialEq)]
pub struct Sky {
    /// Radiance (rgb, a = 1) of each direction, row-major, `SKY_WIDTH x SKY_HEIGHT`; row 0 looks
    /// straight down. Texel (x, y) sees [`sky_direction`]`(x + 0.5, y + 0.5)`.
    pub table: Vec<[f32; 4]>,
    /// Cosine-weighted mean radiance of the upper hemisphere (the sky's irradiance over pi):
    /// the ambient light of solids and clouds.
    pub ambient: [f32; 3],
    /// Transmittance of the air from the domain's center toward the sun.
    pub sun_transmittance: [f32; 3],
}

impl Sky {
    /// The sky seen from `camera_altitude` meters above sea level, lit by a sun in direction
    /// `sun_dir` (unit, toward the sun) of top-of-atmosphere irradiance `sun_irradiance`;
    /// `cloud_altitude` is where the sun's transmittance to the clouds is taken.
    pub fn compute(
        params: &AtmosphereParams,
        sun_dir: [f32; 3],
        sun_irradiance: [f32; 3],
        camera_altitude: f32,
        cloud_altitude: f32,
    ) -> Self {
        let h_cam = camera_altitude.clamp(1.0, ATMOSPHERE_HEIGHT - 1000.0);
        let r_cam = params.planet_radius + h_cam;
        let sun = glam::Vec3::from(sun_dir).normalize_or(glam::Vec3::Y);
        let mut table = Vec::with_capacity((SKY_WIDTH * SKY_HEIGHT) as usize);
        let steps = 20;
        let transmittance = TransmittanceTable::new(params);
        for y in 0..SKY_HEIGHT {
            for x in 0..SKY_WIDTH {
                let d = glam::Vec3::from(sky_direction(x as f32 + 0.5, y as f32 + 0.5));
                let l = single_scattering(params, &transmittance, r_cam, d, sun, steps);
                table.push([l[0] * sun_irradiance[0], l[1] * sun_irradiance[1], l[2] * sun_irradiance[2], 1.0]);
            }
        }
        // Cosine-weighted mean over the upper half of the table.
        let mut ambient = [0.0f32; 3];
        let mut weight = 0.0;
        for y in SKY_HEIGHT / 2..SKY_HEIGHT {
            for x in 0..SKY_WIDTH {
                let d = sky_direction(x as f32 + 0.5, y as f32 + 0.5);
                let s0 = (y as f32 / SKY_HEIGHT as f32 * 2.0 - 1.0).abs();
                let s1 = ((y + 1) as f32 / SKY_HEIGHT as f32 * 2.0 - 1.0).abs();
                // Solid angle of the row (elevation el = s |s| pi/2) times the cosine to zenith.
                let el0 = s0 * s0 * std::f32::consts::FRAC_PI_2;
                let el1 = s1 * s1 * std::f32::consts::FRAC_PI_2;
                let w = (el1.sin() - el0.sin()).abs() * d[1].max(0.0);
                let l = table[(y * SKY_WIDTH + x) as usize];
                for c in 0..3 {
                    ambient[c] += l[c] * w;
                }
                weight += w;
            }
        }
        let ambient = ambient.map(|a| a / weight.max(1.0e-9));
        let sun_transmittance = params.transmittance(cloud_altitude, sun.y);
        Self { table, ambient, sun_transmittance }
    }

    /// The same sky under a sun of irradiance `e` times this one's (radiance is linear in it).
    pub fn scaled(&self, e: [f32; 3]) -> Sky {
        Sky {
            table: self.table.iter().map(|t| [t[0] * e[0], t[1] * e[1], t[2] * e[2], t[3]]).collect(),
            ambient: [0, 1, 2].map(|c| self.ambient[c] * e[c]),
            sun_transmittance: self.sun_transmittance,
        }
    }

    /// The table as rgba16float texels.
    pub fn table_f16(&self) -> Vec<u16> {
        self.table.iter().flatten().map(|v| half::f16::from_f32(*v).to_bits()).collect()
    }
}

/// Single-scattered radiance per unit sun irradiance seen from radius r_cam along d.
/// Transmittance toward the top of the atmosphere by altitude and elevation angle, tabulated
/// once per sky: altitude rows packed toward the ground (h = (i / (rows - 1))^2 * 100 km),
/// elevation columns packed toward the horizon like the sky-view table. Bilinear lookups.
struct TransmittanceTable {
    values: Vec<[f32; 3]>,
}

const T_ROWS: usize = 48;
const T_COLS: usize = 128;

impl TransmittanceTable {
    fn new(p: &AtmosphereParams) -> Self {
        let top = ATMOSPHERE_HEIGHT;
        let mut values = Vec::with_capacity(T_ROWS * T_COLS);
        for i in 0..T_ROWS {
            let a = i as f32 / (T_ROWS - 1) as f32;
            let h = a * a * top;
            for j in 0..T_COLS {
                let s = j as f32 / (T_COLS - 1) as f32 * 2.0 - 1.0;
                let el = s * s.abs() * std::f32::consts::FRAC_PI_2;
                values.push(p.transmittance(h, el.sin()));
            }
        }
        Self { values }
    }

    fn lookup(&self, h: f32, mu: f32) -> [f32; 3] {
        let top = ATMOSPHERE_HEIGHT;
        let y = (h.clamp(0.0, top) / top).sqrt() * (T_ROWS - 1) as f32;
        let el = mu.clamp(-1.0, 1.0).asin() / std::f32::consts::FRAC_PI_2;
        let s = el.signum() * el.abs().sqrt();
        let x = (s * 0.5 + 0.5) * (T_COLS - 1) as f32;
        let (y0, x0) = ((y as usize).min(T_ROWS - 2), (x as usize).min(T_COLS - 2));
        let (fy, fx) = (y - y0 as f32, x - x0 as f32);
        let at = |r: usize, c: usize| self.values[r * T_COLS + c];
        let mut out = [0.0f32; 3];
        for (k, o) in out.iter_mut().enumerate() {
            let top_row = at(y0, x0)[k] * (1.0 - fx) + at(y0, x0 + 1)[k] * fx;
            let bottom_row = at(y0 + 1, x0)[k] * (1.0 - fx) + at(y0 + 1, x0 + 1)[k] * fx;
            *o = top_row * (1.0 - fy) + bottom_row * fy;
        }
        out
    }
}

fn single_scattering(
    p: &AtmosphereParams,
    table: &TransmittanceTable,
    r_cam: f32,
    d: glam::Vec3,
    sun: glam::Vec3,
    n: u32,
) -> [f32; 3] {
    let mu = d.y;
    let ground = ray_hits_ground(r_cam, mu, p.planet_radius);
    let t_end =
        if ground { ray_ground_hit(r_cam, mu, p.planet_radius) } else { ray_sphere_exit(r_cam, mu, p.top_radius()) };
    let cos = d.dot(sun);
    let pr = rayleigh_phase(cos);
    let pm = mie_phase(cos, p.mie_g);
    let origin = glam::Vec3::new(0.0, r_cam, 0.0);
    let mut l = [0.0f32; 3];
    let mut od = [0.0f32; 3];
    for i in 0..n {
        let (t, dt) = quadratic_step(i, n, t_end);
        let x = origin + d * t;
        let r = x.length();
        let up = x / r;
        let (rs, ms, ext) = p.coefficients(r - p.planet_radius);
        let ts = table.lookup(r - p.planet_radius, up.dot(sun));
        for c in 0..3 {
            let tv = (-(od[c] + 0.5 * ext[c] * dt)).exp();
            l[c] += (rs[c] * pr + ms * pm) * ts[c] * tv * dt;
            od[c] += ext[c] * dt;
        }
    }
    if ground {
        // Light reflected by the planet's Lambertian ground.
        let x = origin + d * t_end;
        let up = x.normalize();
        let cos_sun = up.dot(sun).max(0.0);
        let ts = table.lookup(0.0, up.dot(sun));
        for c in 0..3 {
            l[c] += (-od[c]).exp() * p.ground_albedo / std::f32::consts::PI * cos_sun * ts[c];
        }
    }
    l
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sun(elevation_degrees: f32) -> [f32; 3] {
        let e = elevation_degrees.to_radians();
        [e.cos(), e.sin(), 0.0]
    }

    #[test]
    fn noon_sky_is_blue_and_sunset_sun_is_red() {
        let p = AtmosphereParams::default();
        let noon = Sky::compute(&p, sun(60.0), [1.0; 3], 100.0, 1000.0);
        let zenith = noon.table[((SKY_HEIGHT - 1) * SKY_WIDTH) as usize];
        assert!(zenith[2] > zenith[1] && zenith[1] > zenith[0], "zenith {zenith:?}");
        // The noon sun keeps most of its light, white-ish.
        let t = noon.sun_transmittance;
        assert!(t[0] > 0.85 && t[2] > 0.6, "noon sun {t:?}");
        let sunset = Sky::compute(&p, sun(2.0), [1.0; 3], 100.0, 1000.0);
        let t = sunset.sun_transmittance;
        assert!(t[0] > 1.8 * t[1] && t[1] > 2.0 * t[2], "sunset sun {t:?} is not orange-red");
        // The sky is darker at sunset, and the ambient light follows.
        assert!(sunset.ambient[2] < noon.ambient[2]);
        // Below the ground, no sun.
        assert_eq!(p.transmittance(100.0, -0.5), [0.0; 3]);
    }

    #[test]
    fn sky_near_the_sun_is_brighter_than_opposite() {
        let p = AtmosphereParams::default();
        let s = Sky::compute(&p, sun(10.0), [1.0; 3], 100.0, 1000.0);
        // Row at about 10 degrees of elevation; azimuth 0 (toward the sun, +X) and pi (away).
        let y = (SKY_HEIGHT as f32 * (0.5 + 0.5 * (10.0f32 / 90.0).sqrt())) as u32;
        let toward = s.table[(y * SKY_WIDTH + SKY_WIDTH / 2) as usize];
        let away = s.table[(y * SKY_WIDTH) as usize];
        assert!(toward[0] > 2.0 * away[0], "toward {toward:?} away {away:?}");
    }

    #[test]
    fn directions_cover_the_sphere() {
        let up = sky_direction(0.0, SKY_HEIGHT as f32);
        assert!((up[1] - 1.0).abs() < 1e-5);
        let horizon = sky_direction(SKY_WIDTH as f32 / 2.0, SKY_HEIGHT as f32 / 2.0);
        assert!(horizon[1].abs() < 1e-5 && (horizon[0] - 1.0).abs() < 1e-5);
    }

    #[test]
    fn the_planet_radius_sets_where_the_ground_hides_the_sky() {
        // From 20 km up, 5 degrees below eye level: the Earth's ground (its horizon dips 4.5
        // degrees there), but open sky over a 200 km planet (whose horizon dips 25 degrees).
        let earth = AtmosphereParams::default();
        let small = AtmosphereParams { planet_radius: 200_000.0, ..earth.clone() };
        let mu = (-5.0f32).to_radians().sin();
        assert_eq!(earth.transmittance(20_000.0, mu), [0.0; 3]);
        assert!(small.transmittance(20_000.0, mu)[0] > 0.1, "{:?}", small.transmittance(20_000.0, mu));
        // And the sky table sees it: the row 5 degrees down is the ground's on Earth.
        let (a, b) = (
            Sky::compute(&earth, sun(30.0), [1.0; 3], 20_000.0, 1000.0),
            Sky::compute(&small, sun(30.0), [1.0; 3], 20_000.0, 1000.0),
        );
        assert_ne!(a.table, b.table);
    }

    #[test]
    fn bad_parameters_are_errors() {
        let p = AtmosphereParams { mie: f32::NAN, ..Default::default() };
        assert!(p.validate().unwrap_err().to_string().contains("sky.atmosphere.mie"));
    }
}
