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
//! low sun comes out orange and red without hand-tuning.
//!
//! Multiple scattering in the air follows Hillaire 2020 (section 5.5): at each altitude and sun
//! zenith angle, the light scattered twice (isotropically, the ground's Lambertian reflection
//! included) is integrated over 64 directions of the sphere, and the higher orders are summed
//! as the geometric series `1 / (1 - f_ms)` of the fraction `f_ms` that one more scattering
//! keeps. That transfer `psi_ms` is tabulated once per atmosphere (it depends on neither the sun's
//! direction nor the viewer) and adds `sigma_s * psi_ms` to every sample of the sky's march:
//! it lifts the twilight sky and desaturates the horizon. `multiple_scattering` scales it (0
//! gives the single-scattering sky).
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
    /// The same mean of the lower hemisphere (the planet's ground and the air below the
    /// horizon): the light from below, where the scene has no ground of its own.
    pub ground_ambient: [f32; 3],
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
        Self::from_tables(&AtmosphereTables::new(params), sun_dir, sun_irradiance, camera_altitude, cloud_altitude)
    }

    /// [`compute`](Self::compute) with the atmosphere's tables already built (they depend on
    /// neither the sun nor the viewer, so a moving sun reuses them).
    pub fn from_tables(
        tables: &AtmosphereTables,
        sun_dir: [f32; 3],
        sun_irradiance: [f32; 3],
        camera_altitude: f32,
        cloud_altitude: f32,
    ) -> Self {
        let params = &tables.params;
        let h_cam = camera_altitude.clamp(1.0, ATMOSPHERE_HEIGHT - 1000.0);
        let r_cam = params.planet_radius + h_cam;
        let sun = glam::Vec3::from(sun_dir).normalize_or(glam::Vec3::Y);
        let mut table = Vec::with_capacity((SKY_WIDTH * SKY_HEIGHT) as usize);
        let steps = 20;
        for y in 0..SKY_HEIGHT {
            for x in 0..SKY_WIDTH {
                let d = glam::Vec3::from(sky_direction(x as f32 + 0.5, y as f32 + 0.5));
                let l = scattering(tables, r_cam, d, sun, steps);
                table.push([l[0] * sun_irradiance[0], l[1] * sun_irradiance[1], l[2] * sun_irradiance[2], 1.0]);
            }
        }
        let ambient = hemisphere_mean(&table, SKY_HEIGHT / 2..SKY_HEIGHT);
        let ground_ambient = hemisphere_mean(&table, 0..SKY_HEIGHT / 2);
        let sun_transmittance = params.transmittance(cloud_altitude, sun.y);
        Self { table, ambient, ground_ambient, sun_transmittance }
    }

    /// The same sky under a sun of irradiance `e` times this one's (radiance is linear in it).
    pub fn scaled(&self, e: [f32; 3]) -> Sky {
        Sky {
            table: self.table.iter().map(|t| [t[0] * e[0], t[1] * e[1], t[2] * e[2], t[3]]).collect(),
            ambient: [0, 1, 2].map(|c| self.ambient[c] * e[c]),
            ground_ambient: [0, 1, 2].map(|c| self.ground_ambient[c] * e[c]),
            sun_transmittance: self.sun_transmittance,
        }
    }

    /// The table as rgba16float texels.
    pub fn table_f16(&self) -> Vec<u16> {
        self.table.iter().flatten().map(|v| half::f16::from_f32(*v).to_bits()).collect()
    }
}

/// The tables of one atmosphere, which depend on neither the sun nor the viewer: the
/// transmittance toward the top of the atmosphere, and the multiple-scattering transfer
/// `psi_ms` of Hillaire 2020 (both by altitude and zenith angle).
#[derive(Clone, Debug, PartialEq)]
pub struct AtmosphereTables {
    params: AtmosphereParams,
    transmittance: TransmittanceTable,
    multiple_scattering: Vec<[f32; 3]>,
}

/// Rows (altitude, packed toward the ground like the transmittance table's) and columns (the
/// sun's zenith cosine, -1 to 1) of the multiple-scattering table.
const MS_ROWS: usize = 16;
const MS_COLS: usize = 32;
/// Directions of the sphere over which the second scattering is integrated (Hillaire's 64).
const MS_DIRECTIONS: u32 = 64;
/// Samples along each of those rays.
const MS_STEPS: u32 = 20;

impl AtmosphereTables {
    /// Builds the tables: 655k samples for the multiple scattering, about seven times a sky-view
    /// table's ([`Sky::from_tables`] reuses them while only the sun or the viewer moves).
    pub fn new(params: &AtmosphereParams) -> Self {
        let transmittance = TransmittanceTable::new(params);
        let mut tables = Self { params: params.clone(), transmittance, multiple_scattering: Vec::new() };
        if params.multiple_scattering > 0.0 {
            let mut values = Vec::with_capacity(MS_ROWS * MS_COLS);
            for i in 0..MS_ROWS {
                let a = i as f32 / (MS_ROWS - 1) as f32;
                let h = a * a * ATMOSPHERE_HEIGHT;
                for j in 0..MS_COLS {
                    let mu_s = j as f32 / (MS_COLS - 1) as f32 * 2.0 - 1.0;
                    values.push(tables.transfer(h, mu_s).map(|v| v * params.multiple_scattering));
                }
            }
            tables.multiple_scattering = values;
        }
        tables
    }

    /// The parameters the tables were built for.
    pub fn params(&self) -> &AtmosphereParams {
        &self.params
    }

    /// Hillaire 2020's `psi_ms` at altitude `h` under a sun of zenith cosine `mu_s`: the
    /// radiance, per unit of sun irradiance and of scattering coefficient, scattered there by
    /// light that has already scattered once or more (isotropic). Times the local scattering
    /// coefficient, it is the multiple-scattering source of the sky's march. Zero with
    /// `multiple_scattering = 0`.
    pub fn multiple_scattering(&self, h: f32, mu_s: f32) -> [f32; 3] {
        if self.multiple_scattering.is_empty() {
            return [0.0; 3];
        }
        let top = ATMOSPHERE_HEIGHT;
        let y = (h.clamp(0.0, top) / top).sqrt() * (MS_ROWS - 1) as f32;
        let x = (mu_s.clamp(-1.0, 1.0) * 0.5 + 0.5) * (MS_COLS - 1) as f32;
        bilinear(&self.multiple_scattering, MS_ROWS, MS_COLS, y, x)
    }

    /// `psi_ms` computed (Hillaire 2020, equations 5 to 10): from a point at altitude h, march
    /// 64 directions of the sphere; along each, the light the sun scatters once toward the
    /// point (isotropic phase) plus the ground's reflection gives `L_2`, and the scattering
    /// itself gives `f_ms`, the part of a uniform radiance that scatters back. The orders
    /// 2, 3, ... sum to `L_2 / (1 - f_ms)`.
    fn transfer(&self, h: f32, mu_s: f32) -> [f32; 3] {
        let p = &self.params;
        let r0 = p.planet_radius + h.clamp(1.0, ATMOSPHERE_HEIGHT - 1.0);
        let origin = glam::Vec3::new(0.0, r0, 0.0);
        let sun = glam::Vec3::new((1.0 - mu_s * mu_s).max(0.0).sqrt(), mu_s, 0.0);
        let isotropic = 1.0 / (4.0 * std::f32::consts::PI);
        let (mut l2, mut f_ms) = ([0.0f32; 3], [0.0f32; 3]);
        for k in 0..MS_DIRECTIONS {
            // A spherical Fibonacci set: directions of equal solid angle.
            let z = 1.0 - (2.0 * k as f32 + 1.0) / MS_DIRECTIONS as f32;
            let phi = k as f32 * std::f32::consts::PI * (3.0 - 5.0f32.sqrt());
            let s = (1.0 - z * z).max(0.0).sqrt();
            let d = glam::Vec3::new(s * phi.cos(), z, s * phi.sin());
            let ground = ray_hits_ground(r0, d.y, p.planet_radius);
            let t_end = if ground {
                ray_ground_hit(r0, d.y, p.planet_radius)
            } else {
                ray_sphere_exit(r0, d.y, p.top_radius())
            };
            let mut od = [0.0f32; 3];
            for i in 0..MS_STEPS {
                let (t, dt) = quadratic_step(i, MS_STEPS, t_end);
                let x = origin + d * t;
                let r = x.length();
                let (rs, ms, ext) = p.coefficients(r - p.planet_radius);
                let ts = self.transmittance.lookup(r - p.planet_radius, x.dot(sun) / r);
                for c in 0..3 {
                    let tv = (-(od[c] + 0.5 * ext[c] * dt)).exp();
                    let sigma_s = rs[c] + ms;
                    l2[c] += sigma_s * ts[c] * isotropic * tv * dt;
                    f_ms[c] += sigma_s * tv * dt;
                    od[c] += ext[c] * dt;
                }
            }
            if ground {
                let up = (origin + d * t_end).normalize();
                let ts = self.transmittance.lookup(0.0, up.dot(sun));
                let cos_sun = up.dot(sun).max(0.0);
                for c in 0..3 {
                    l2[c] += (-od[c]).exp() * ts[c] * cos_sun * p.ground_albedo / std::f32::consts::PI;
                }
            }
        }
        // The integrals over the sphere with the isotropic phase: 4 pi / N per direction,
        // times 1 / (4 pi).
        let n = MS_DIRECTIONS as f32;
        [0, 1, 2].map(|c| l2[c] / n / (1.0 - f_ms[c] / n).max(1.0e-3))
    }
}

/// Bilinear lookup at fractional texel (y, x) of a row-major rows x cols table.
fn bilinear(values: &[[f32; 3]], rows: usize, cols: usize, y: f32, x: f32) -> [f32; 3] {
    let (y0, x0) = ((y.max(0.0) as usize).min(rows - 2), (x.max(0.0) as usize).min(cols - 2));
    let (fy, fx) = (y - y0 as f32, x - x0 as f32);
    let at = |r: usize, c: usize| values[r * cols + c];
    let mut out = [0.0f32; 3];
    for (k, o) in out.iter_mut().enumerate() {
        let top_row = at(y0, x0)[k] * (1.0 - fx) + at(y0, x0 + 1)[k] * fx;
        let bottom_row = at(y0 + 1, x0)[k] * (1.0 - fx) + at(y0 + 1, x0 + 1)[k] * fx;
        *o = top_row * (1.0 - fy) + bottom_row * fy;
    }
    out
}

/// Transmittance toward the top of the atmosphere by altitude and elevation angle, tabulated
/// once per sky: altitude rows packed toward the ground (h = (i / (rows - 1))^2 * 100 km),
/// elevation columns packed toward the horizon like the sky-view table. Bilinear lookups.
#[derive(Clone, Debug, PartialEq)]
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
        bilinear(&self.values, T_ROWS, T_COLS, y, x)
    }
}

/// Cosine-weighted mean radiance of the table's rows `rows` (one hemisphere: the cosine is to
/// the zenith for the upper rows, to the nadir for the lower).
fn hemisphere_mean(table: &[[f32; 4]], rows: std::ops::Range<u32>) -> [f32; 3] {
    let mut sum = [0.0f32; 3];
    let mut weight = 0.0;
    for y in rows {
        for x in 0..SKY_WIDTH {
            let d = sky_direction(x as f32 + 0.5, y as f32 + 0.5);
            let s0 = (y as f32 / SKY_HEIGHT as f32 * 2.0 - 1.0).abs();
            let s1 = ((y + 1) as f32 / SKY_HEIGHT as f32 * 2.0 - 1.0).abs();
            // Solid angle of the row (elevation el = s |s| pi/2) times the cosine to the pole.
            let el0 = s0 * s0 * std::f32::consts::FRAC_PI_2;
            let el1 = s1 * s1 * std::f32::consts::FRAC_PI_2;
            let w = (el1.sin() - el0.sin()).abs() * d[1].abs();
            let l = table[(y * SKY_WIDTH + x) as usize];
            for c in 0..3 {
                sum[c] += l[c] * w;
            }
            weight += w;
        }
    }
    sum.map(|a| a / weight.max(1.0e-9))
}

/// Radiance per unit sun irradiance seen from radius r_cam along d: the sun's light scattered
/// once (Rayleigh and Mie phases), the multiple-scattering source `sigma_s * psi_ms`, and the
/// ground's reflection where the ray ends on it.
fn scattering(tables: &AtmosphereTables, r_cam: f32, d: glam::Vec3, sun: glam::Vec3, n: u32) -> [f32; 3] {
    let p = &tables.params;
    let table = &tables.transmittance;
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
        let psi = tables.multiple_scattering(r - p.planet_radius, up.dot(sun));
        for c in 0..3 {
            let tv = (-(od[c] + 0.5 * ext[c] * dt)).exp();
            l[c] += ((rs[c] * pr + ms * pm) * ts[c] + (rs[c] + ms) * psi[c]) * tv * dt;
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
    fn the_multiple_scattering_table_is_finite_grows_with_the_ground_and_switches_off() {
        let with = AtmosphereParams::default();
        let without = AtmosphereParams { multiple_scattering: 0.0, ..with.clone() };
        // The higher orders are a geometric series with f_ms < 1 everywhere.
        let t = AtmosphereTables::new(&with);
        for h in [0.0, 2_000.0, 20_000.0, 90_000.0] {
            for mu in [-0.2, 0.0, 0.5, 1.0] {
                let psi = t.multiple_scattering(h, mu);
                assert!(psi.iter().all(|v| v.is_finite() && *v >= 0.0), "psi({h}, {mu}) = {psi:?}");
            }
        }
        // More light comes back from a brighter ground.
        let snow = AtmosphereTables::new(&AtmosphereParams { ground_albedo: 0.9, ..with.clone() });
        assert!(snow.multiple_scattering(500.0, 0.7)[1] > 1.5 * t.multiple_scattering(500.0, 0.7)[1]);
        // And nothing with the switch off.
        assert_eq!(AtmosphereTables::new(&without).multiple_scattering(500.0, 0.7), [0.0; 3]);
    }

    /// A Monte Carlo path tracer of the same atmosphere, for one channel: the radiance seen
    /// from altitude `h` along `d` per unit sun irradiance, every order of scattering (delta
    /// tracking against the sea-level extinction plus the ozone peak, next-event estimation
    /// of the sun at each scattering and on the Lambertian ground, phases sampled uniformly and
    /// weighted). The sun's transmittance is the same table's: what is tested is the scattering.
    fn path_traced(tables: &AtmosphereTables, h: f32, d: glam::Vec3, sun: glam::Vec3, c: usize, paths: u32) -> f32 {
        let p = &tables.params;
        let mut state = 0x9e37_79b9_7f4a_7c15u64 ^ ((c as u64 + 1) * 0x1234_5678) ^ (d.x.to_bits() as u64) << 20;
        let mut rand = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 40) as f32 / (1u64 << 24) as f32
        };
        let majorant = p.coefficients(0.0).2[c] + OZONE_ABSORPTION[c] * p.ozone;
        let pi = std::f32::consts::PI;
        let mut sum = 0.0f64;
        for _ in 0..paths {
            let mut x = glam::Vec3::new(0.0, p.planet_radius + h, 0.0);
            let mut dir = d;
            let mut w = 1.0f32;
            for _bounce in 0..64 {
                let r = x.length();
                let mu = x.dot(dir) / r;
                let hits = ray_hits_ground(r, mu, p.planet_radius);
                let t_max =
                    if hits { ray_ground_hit(r, mu, p.planet_radius) } else { ray_sphere_exit(r, mu, p.top_radius()) };
                // Delta tracking to the next real collision.
                let mut t = 0.0;
                let collided = loop {
                    t -= (1.0 - rand()).max(1e-12).ln() / majorant;
                    if t >= t_max {
                        break false;
                    }
                    let (_, _, ext) = p.coefficients((x + dir * t).length() - p.planet_radius);
                    if rand() < ext[c] / majorant {
                        break true;
                    }
                };
                if collided {
                    x += dir * t;
                    let up = x.normalize();
                    let (rs, ms, ext) = p.coefficients(x.length() - p.planet_radius);
                    w *= (rs[c] + ms) / ext[c];
                    let ts = tables.transmittance.lookup(x.length() - p.planet_radius, up.dot(sun))[c];
                    let phase = |cos: f32| (rs[c] * rayleigh_phase(cos) + ms * mie_phase(cos, p.mie_g)) / (rs[c] + ms);
                    sum += (w * phase(dir.dot(sun)) * ts) as f64;
                    // A uniform direction, weighted by the phase over its density 1 / (4 pi).
                    let z = 1.0 - 2.0 * rand();
                    let a = 2.0 * pi * rand();
                    let s = (1.0 - z * z).max(0.0).sqrt();
                    let next = glam::Vec3::new(s * a.cos(), z, s * a.sin());
                    w *= phase(dir.dot(next)) * 4.0 * pi;
                    dir = next;
                } else if hits {
                    x += dir * t_max;
                    let up = x.normalize();
                    let ts = tables.transmittance.lookup(0.0, up.dot(sun))[c];
                    sum += (w * p.ground_albedo / pi * up.dot(sun).max(0.0) * ts) as f64;
                    // A cosine-distributed direction about the ground's normal.
                    let (r1, a) = (rand().sqrt(), 2.0 * pi * rand());
                    let (t1, t2) = (up.any_orthonormal_vector(), up.cross(up.any_orthonormal_vector()));
                    dir = (t1 * r1 * a.cos() + t2 * r1 * a.sin() + up * (1.0 - r1 * r1).max(0.0).sqrt()).normalize();
                    x += up * 0.01;
                    w *= p.ground_albedo;
                } else {
                    break;
                }
                if w < 1e-4 {
                    break;
                }
            }
        }
        (sum / paths as f64) as f32
    }

    #[test]
    fn multiple_scattering_matches_a_path_tracer_of_the_same_air() {
        let with = AtmosphereParams::default();
        let tables = AtmosphereTables::new(&with);
        let single = AtmosphereTables::new(&AtmosphereParams { multiple_scattering: 0.0, ..with.clone() });
        let r = with.planet_radius + 100.0;
        for elevation in [60.0f32, 10.0, 2.0, -3.0] {
            let s = glam::Vec3::from(sun(elevation));
            let mut err = [[0.0f32; 3]; 3];
            for view in [(90.0f32, 0.0f32), (30.0, 0.0), (30.0, 180.0), (10.0, 90.0), (5.0, 180.0)] {
                let (e, a) = (view.0.to_radians(), view.1.to_radians());
                let d = glam::Vec3::new(e.cos() * a.cos(), e.sin(), e.cos() * a.sin());
                let ours = scattering(&tables, r, d, s, 64);
                let ss = scattering(&single, r, d, s, 64);
                for c in 0..3 {
                    let mc = path_traced(&tables, 100.0, d, s, c, 40_000);
                    err[0][c] += mc;
                    err[1][c] += (ours[c] - mc).abs();
                    err[2][c] += (ss[c] - mc).abs();
                }
            }
            // Relative L1 over the five views, per channel. Measured (40k paths per view and
            // channel, their noise about 1%): 1-2% at 60 degrees, 3-7% at 10 and 2 degrees,
            // 5-15% at -3 degrees (Hillaire's isotropic higher orders are weakest in the
            // Earth's shadow), against 12-45% for single scattering alone. The bounds fail a
            // table without the series (14% off in blue at noon), or with a wrong 4 pi.
            let ms = [0, 1, 2].map(|c| err[1][c] / err[0][c]);
            let ss = [0, 1, 2].map(|c| err[2][c] / err[0][c]);
            let bound = if elevation > 0.0 { 0.08 } else { 0.2 };
            for c in 0..3 {
                assert!(
                    ms[c] < bound && ms[c] < 0.5 * ss[c],
                    "sun at {elevation} degrees: error {ms:?}, single {ss:?}"
                );
            }
        }
    }

    #[test]
    fn bad_parameters_are_errors() {
        let p = AtmosphereParams { mie: f32::NAN, ..Default::default() };
        assert!(p.validate().unwrap_err().to_string().contains("sky.atmosphere.mie"));
    }
}
