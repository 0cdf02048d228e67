//! The flight simulator's logic, apart from any window or GPU (`examples/flight.rs` draws it;
//! `tests/flight.rs` tests it): a small flight model, an autopilot that flies a fixed path, the
//! chase and cockpit cameras, and the bookkeeping of the terrain tiles streamed around the
//! aircraft.
//!
//! **Flight model** (arcade, but forces, not a free camera): thrust along the nose; lift
//! `½ρv²S·C_L(α)` perpendicular to the airflow in the plane of the wings, with
//! `C_L = C_L0 + C_Lα·α` up to the stall angle and a collapse past it; drag
//! `½ρv²S·(C_D0 + k·C_L²)` against the airflow; gravity; air density `1.225·exp(−h/8500)`
//! kg/m³. The stick sets pitch, roll and yaw rates (scaled down at low airspeed); the
//! airflow turns the nose into the wind (weathercock stability) and a stalled wing drops the
//! nose. The ground is a floor under the wheels. Integrated with semi-implicit Euler at 240 Hz
//! sub-steps. Constants of a light jet trainer: 5 t, 20 m² of wing, 25 kN of thrust; it cruises
//! at about 150 m/s on a quarter of its thrust at 1500 m.
//!
//! **Terrain streaming:** square tiles of `tile_size` on a grid, keyed by their integer
//! coordinates. The tiles within `radius` (Chebyshev distance) of the aircraft's tile are
//! needed, the ring at `radius + 1` is generated ahead into empty slots, and a tile is kept
//! until it is farther than `radius + 1` and its slot is needed, so flying along a tile edge
//! does not generate the same tile twice. The slots (one GPU mesh each, reused) number
//! `(2·radius + 3)²`, so the count of live tiles and GPU buffers is bounded, and constant once
//! the slots are filled (a few frames after the start).

use glam::{DQuat, DVec3, Vec3};

/// Gravity, m/s².
pub const G: f64 = 9.81;

/// The aircraft's constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Airframe {
    /// Mass, kg.
    pub mass: f64,
    /// Wing area, m².
    pub wing_area: f64,
    /// Thrust at full throttle, N.
    pub max_thrust: f64,
    /// Lift coefficient at zero angle of attack.
    pub cl0: f64,
    /// Lift slope, per radian.
    pub cl_alpha: f64,
    /// Stall angle of attack, radians.
    pub stall_alpha: f64,
    /// Drag at zero lift.
    pub cd0: f64,
    /// Induced drag factor.
    pub k: f64,
    /// Pitch, roll and yaw rates at full stick, rad/s.
    pub rates: [f64; 3],
}

impl Default for Airframe {
    fn default() -> Self {
        Self {
            mass: 5000.0,
            wing_area: 20.0,
            max_thrust: 25_000.0,
            cl0: 0.2,
            cl_alpha: 5.0,
            stall_alpha: 15f64.to_radians(),
            cd0: 0.025,
            k: 0.05,
            rates: [0.9, 2.0, 0.4],
        }
    }
}

/// The pilot's (or the autopilot's) inputs, each in [-1, 1] (throttle in [0, 1]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Controls {
    /// Nose up (+) or down.
    pub pitch: f64,
    /// Right wing down (+).
    pub roll: f64,
    /// Nose right (+).
    pub yaw: f64,
    /// Throttle, 0 to 1.
    pub throttle: f64,
}

/// The aircraft's state. World axes: y up, x east, −z north.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aircraft {
    /// Position, m (f64: flights go far from the origin).
    pub position: DVec3,
    /// Velocity, m/s.
    pub velocity: DVec3,
    /// Body-to-world rotation; the body's nose is −z, its up +y, its right wing +x.
    pub orientation: DQuat,
    /// The throttle in use.
    pub throttle: f64,
    /// On the ground this step.
    pub on_ground: bool,
    /// The angle of attack the airframe's stability returns to with the stick centered
    /// (trimmed for the cruise by [`trimmed`](Self::trimmed)), radians.
    pub trim_alpha: f64,
    /// The constants.
    pub airframe: Airframe,
}

/// Air density at an altitude, kg/m³ (exponential atmosphere, 8.5 km scale height).
pub fn air_density(altitude: f64) -> f64 {
    1.225 * (-altitude.max(0.0) / 8500.0).exp()
}

impl Aircraft {
    /// Level flight at `altitude` and `speed` heading `heading_degrees` (0 north, 90 east),
    /// trimmed: the angle of attack whose lift carries the weight, and the throttle whose
    /// thrust equals the drag.
    pub fn trimmed(altitude: f64, speed: f64, heading_degrees: f64) -> Self {
        let a = Airframe::default();
        let q = 0.5 * air_density(altitude) * speed * speed * a.wing_area;
        let cl = a.mass * G / q;
        let alpha = (cl - a.cl0) / a.cl_alpha;
        let drag = q * (a.cd0 + a.k * cl * cl);
        let yaw = DQuat::from_rotation_y(-heading_degrees.to_radians());
        let forward = yaw * DVec3::NEG_Z;
        Self {
            position: DVec3::new(0.0, altitude, 0.0),
            velocity: forward * speed,
            orientation: yaw * DQuat::from_rotation_x(alpha),
            throttle: (drag / (a.max_thrust * alpha.cos())).clamp(0.0, 1.0),
            on_ground: false,
            trim_alpha: alpha,
            airframe: a,
        }
    }

    /// The nose direction.
    pub fn forward(&self) -> DVec3 {
        self.orientation * DVec3::NEG_Z
    }

    /// The body's up.
    pub fn up(&self) -> DVec3 {
        self.orientation * DVec3::Y
    }

    /// The right wing.
    pub fn right(&self) -> DVec3 {
        self.orientation * DVec3::X
    }

    /// Airspeed, m/s (no wind on the aircraft).
    pub fn airspeed(&self) -> f64 {
        self.velocity.length()
    }

    /// Altitude above sea level (y), m.
    pub fn altitude(&self) -> f64 {
        self.position.y
    }

    /// Heading of the nose, degrees in [0, 360): 0 north, 90 east.
    pub fn heading_degrees(&self) -> f64 {
        let f = self.forward();
        f.x.atan2(-f.z).to_degrees().rem_euclid(360.0)
    }

    /// Bank angle, radians (right wing down positive).
    pub fn bank(&self) -> f64 {
        let f = self.forward();
        let level_right = f.cross(DVec3::Y).normalize_or_zero();
        let up = self.up();
        up.dot(level_right).atan2(up.dot(level_right.cross(f)))
    }

    /// Flight-path angle, radians (climbing positive).
    pub fn path_angle(&self) -> f64 {
        let v = self.velocity;
        if v.length() < 1.0e-6 {
            return 0.0;
        }
        (v.y / v.length()).clamp(-1.0, 1.0).asin()
    }

    /// Angle of attack, radians: the airflow's angle below the nose in the body's symmetry
    /// plane.
    pub fn alpha(&self) -> f64 {
        let v = self.velocity;
        if v.length() < 1.0e-3 {
            return 0.0;
        }
        let (f, u) = (self.forward(), self.up());
        (-v.dot(u)).atan2(v.dot(f))
    }

    /// Whether the wing is stalled.
    pub fn stalled(&self) -> bool {
        self.alpha() > self.airframe.stall_alpha && !self.on_ground
    }

    /// Advances `dt` seconds with `controls`; `ground` gives the ground's height at (x, z).
    pub fn step(&mut self, controls: &Controls, dt: f64, ground: &dyn Fn(f64, f64) -> f64) {
        let n = (dt * 240.0).ceil().max(1.0) as usize;
        let h = dt / n as f64;
        for _ in 0..n {
            self.substep(controls, h, ground);
        }
    }

    fn substep(&mut self, c: &Controls, dt: f64, ground: &dyn Fn(f64, f64) -> f64) {
        let a = self.airframe;
        self.throttle = c.throttle.clamp(0.0, 1.0);
        let v = self.velocity;
        let speed = v.length();
        let (f, u, r) = (self.forward(), self.up(), self.right());
        let rho = air_density(self.position.y);
        let q = 0.5 * rho * speed * speed * a.wing_area;
        let alpha = self.alpha();
        let stalled = alpha > a.stall_alpha;
        let cl = if stalled {
            // Past the stall the lift collapses to half of its peak.
            0.5 * (a.cl0 + a.cl_alpha * a.stall_alpha)
        } else {
            (a.cl0 + a.cl_alpha * alpha).max(-1.2)
        };
        let mut force = f * (self.throttle * a.max_thrust) + DVec3::new(0.0, -a.mass * G, 0.0);
        if speed > 1.0 {
            let flow = v / speed;
            // Lift: perpendicular to the airflow, in the plane of the body's up.
            let lift_dir = (u - flow * u.dot(flow)).normalize_or_zero();
            force += lift_dir * (q * cl) - flow * (q * (a.cd0 + a.k * cl * cl));
            // Side force from sideslip, so that a bank turns the flight path (the fuselage).
            let slip = flow.dot(r);
            force -= r * (q * 0.8 * slip);
        }
        self.velocity += force / a.mass * dt;
        // The stick sets body rates, weaker at low airspeed; the airflow turns the nose into
        // the wind; a stall drops the nose.
        let authority = (speed / 60.0).clamp(0.1, 1.0);
        let mut pitch = c.pitch.clamp(-1.0, 1.0) * a.rates[0] * authority;
        let roll = c.roll.clamp(-1.0, 1.0) * a.rates[1] * authority;
        let mut yaw = c.yaw.clamp(-1.0, 1.0) * a.rates[2] * authority;
        if speed > 1.0 {
            let flow = v / speed;
            let stability = 0.02 * speed.min(200.0);
            yaw += stability * flow.dot(r);
            // Static stability in pitch: the nose returns to the trimmed angle of attack.
            pitch -= 0.3 * stability * (alpha - self.trim_alpha);
        }
        if stalled {
            pitch -= 0.8;
        }
        // Body rates: pitch about the right wing, roll about the nose (right wing down = +),
        // yaw about the body's up (nose right = +).
        let w = r * pitch + f * roll - u * yaw;
        let angle = w.length() * dt;
        if angle > 0.0 {
            self.orientation = (DQuat::from_axis_angle(w / w.length(), angle) * self.orientation).normalize();
        }
        self.position += self.velocity * dt;
        // The ground: a floor 2 m under the wheels; touching it stops the sink and brakes.
        let floor = ground(self.position.x, self.position.z) + 2.0;
        self.on_ground = self.position.y <= floor;
        if self.on_ground {
            self.position.y = floor;
            self.velocity.y = self.velocity.y.max(0.0);
            self.velocity *= (1.0 - 0.5 * dt).max(0.0);
        }
    }
}

/// The autopilot's fixed path: cruise, climb through the layer, turn, descend; then again.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Autopilot {
    /// Cruise altitude, m.
    pub cruise_altitude: f64,
    /// Altitude reached by the climb (above the layer), m.
    pub high_altitude: f64,
    /// Airspeed held, m/s.
    pub speed: f64,
    /// Seconds of cruise before the climb (and after the descent).
    pub cruise_seconds: f64,
}

impl Default for Autopilot {
    fn default() -> Self {
        Self { cruise_altitude: 1500.0, high_altitude: 4500.0, speed: 150.0, cruise_seconds: 30.0 }
    }
}

/// What the autopilot is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// Level at the cruise altitude.
    Cruise,
    /// Climbing through the layer.
    Climb,
    /// Turning around above it.
    Turn,
    /// Descending back through it.
    Descend,
}

impl Autopilot {
    /// The phase and the targets (altitude m, heading degrees) at `t` seconds of the path.
    pub fn target(&self, t: f64) -> (Phase, f64, f64) {
        let climb = (self.high_altitude - self.cruise_altitude) / 12.0; // 12 m/s
        let turn = 45.0;
        let period = 2.0 * self.cruise_seconds + 2.0 * climb + 2.0 * turn;
        let lap = (t / period).floor() as i64;
        let base_heading = if lap % 2 == 0 { 0.0 } else { 180.0 };
        let t = t.rem_euclid(period);
        let c = self.cruise_seconds;
        if t < c {
            (Phase::Cruise, self.cruise_altitude, base_heading)
        } else if t < c + climb {
            (Phase::Climb, self.high_altitude, base_heading)
        } else if t < c + climb + turn {
            let k = ((t - c - climb) / turn).min(1.0);
            (Phase::Turn, self.high_altitude, (base_heading + 180.0 * k).rem_euclid(360.0))
        } else if t < c + 2.0 * climb + turn {
            (Phase::Descend, self.cruise_altitude, (base_heading + 180.0).rem_euclid(360.0))
        } else {
            (Phase::Cruise, self.cruise_altitude, (base_heading + 180.0).rem_euclid(360.0))
        }
    }

    /// The controls that fly `aircraft` toward the path at `t`.
    pub fn controls(&self, aircraft: &Aircraft, t: f64) -> Controls {
        let (_, altitude, heading) = self.target(t);
        let speed = aircraft.airspeed().max(1.0);
        // Altitude: a vertical speed toward the target, as a flight-path angle.
        let vs = (0.25 * (altitude - aircraft.altitude())).clamp(-12.0, 12.0);
        let gamma = (vs / speed).clamp(-0.5, 0.5).asin();
        let pitch = (3.0 * (gamma - aircraft.path_angle())).clamp(-1.0, 1.0);
        // Heading: a bank toward it, at most 35 degrees.
        let error = (heading - aircraft.heading_degrees() + 540.0).rem_euclid(360.0) - 180.0;
        let bank = (error * 1.5).clamp(-35.0, 35.0).to_radians();
        let roll = (2.0 * (bank - aircraft.bank())).clamp(-1.0, 1.0);
        // Speed: the throttle around its cruise value.
        let throttle = (0.3 + 0.05 * (self.speed - speed) + 0.6 * gamma.max(0.0) * 4.0).clamp(0.0, 1.0);
        Controls { pitch, roll, yaw: 0.0, throttle }
    }
}

/// Which camera the view uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum View {
    /// Behind and above the aircraft; the mouse orbits it.
    Chase,
    /// From the pilot's seat.
    Cockpit,
}

/// The camera (position, target, up) of a view. `orbit` (yaw, pitch in radians) turns the
/// chase camera around the aircraft.
pub fn camera(aircraft: &Aircraft, view: View, orbit: (f64, f64)) -> (DVec3, DVec3) {
    let p = aircraft.position;
    match view {
        View::Cockpit => {
            let eye = p + aircraft.forward() * 2.5 + aircraft.up() * 0.9;
            (eye, eye + aircraft.forward() * 100.0)
        }
        View::Chase => {
            // Behind the flight path (not the nose: a stall does not swing the camera), level.
            let v = aircraft.velocity;
            let back = if v.length() > 1.0 { -v.normalize() } else { -aircraft.forward() };
            let flat = DVec3::new(back.x, 0.0, back.z).normalize_or(DVec3::Z);
            let dir = DQuat::from_rotation_y(orbit.0) * flat;
            let right = dir.cross(DVec3::Y).normalize_or(DVec3::X);
            let dir = DQuat::from_axis_angle(right, orbit.1 + 0.18) * dir;
            (p + dir * 38.0, p + DVec3::Y * 2.0)
        }
    }
}

/// A terrain tile's grid coordinates (its center is `key * tile_size`).
pub type TileKey = (i32, i32);

/// Which tile goes in which slot, as the aircraft flies (see the module docs).
#[derive(Clone, Debug)]
pub struct TileStreamer {
    /// Side of a tile, m.
    pub tile_size: f64,
    /// Tiles kept in each direction of the aircraft's tile.
    pub radius: i32,
    slots: Vec<Option<TileKey>>,
    /// Every generation so far, in order (the tests check that none repeats needlessly).
    pub generated: Vec<TileKey>,
}

impl TileStreamer {
    /// Slots for `(2·radius + 3)²` tiles, all empty.
    pub fn new(tile_size: f64, radius: i32) -> Self {
        let side = (2 * radius + 3) as usize;
        Self { tile_size, radius, slots: vec![None; side * side], generated: Vec::new() }
    }

    /// The tile under a position.
    pub fn key_at(&self, x: f64, z: f64) -> TileKey {
        ((x / self.tile_size).round() as i32, (z / self.tile_size).round() as i32)
    }

    /// The world center of a tile.
    pub fn center(&self, key: TileKey) -> (f64, f64) {
        (key.0 as f64 * self.tile_size, key.1 as f64 * self.tile_size)
    }

    /// The slots and what they hold.
    pub fn slots(&self) -> &[Option<TileKey>] {
        &self.slots
    }

    /// Tiles held now.
    pub fn live(&self) -> usize {
        self.slots.iter().filter(|s| s.is_some()).count()
    }

    /// Updates for an aircraft at (x, z): returns up to `max_jobs` (slot, tile) to generate
    /// this frame, nearest first. The tiles within `radius` are needed: they take an empty
    /// slot, or the slot of a tile out of the keep range (farther than `radius + 1`). Then the
    /// ring at `radius + 1` is generated ahead into empty slots only, so after warm-up every
    /// slot holds a tile and the count of live tiles stays constant.
    pub fn update(&mut self, x: f64, z: f64, max_jobs: usize) -> Vec<(usize, TileKey)> {
        let c = self.key_at(x, z);
        let dist = |k: TileKey| (k.0 - c.0).abs().max((k.1 - c.1).abs());
        let ring = |r: i32| (-r..=r).flat_map(move |dz| (-r..=r).map(move |dx| (c.0 + dx, c.1 + dz)));
        let mut wanted: Vec<TileKey> = ring(self.radius + 1).filter(|k| !self.slots.contains(&Some(*k))).collect();
        wanted.sort_by_key(|&k| dist(k));
        let mut jobs = Vec::new();
        for key in wanted {
            if jobs.len() == max_jobs {
                break;
            }
            let empty = self.slots.iter().position(Option::is_none);
            let slot = if dist(key) <= self.radius {
                empty.or_else(|| self.slots.iter().position(|s| s.is_some_and(|k| dist(k) > self.radius + 1)))
            } else {
                empty
            };
            let Some(slot) = slot else { continue };
            self.slots[slot] = Some(key);
            self.generated.push(key);
            jobs.push((slot, key));
        }
        jobs
    }
}

/// Keys the flight example reads: `(key, what it does)`, shown in the HUD.
pub const KEYS: &[(&str, &str)] = &[
    ("W / S", "pitch down / up"),
    ("A / D", "roll left / right"),
    ("Q / E", "yaw left / right"),
    ("Shift / Ctrl", "throttle up / down"),
    ("C", "chase / cockpit camera"),
    ("drag", "orbit the chase camera"),
    ("O", "autopilot on / off"),
    ("Space", "pause"),
    ("1 2 3 4", "quality Low / Medium / High / Ultra"),
    ("G", "governor on / off"),
    ("[ / ]", "governor budget -/+ 5 ms"),
    ("T / Y", "time of day -/+ 30 min"),
    ("F12", "screenshot (PNG + EXR)"),
];

/// The sun's direction (toward it) at a time of day in hours (6 sunrise in the east, 12 noon,
/// 18 sunset in the west), tilted 25 degrees to the south.
pub fn sun_direction(hours: f64) -> Vec3 {
    let a = (hours - 6.0) / 12.0 * std::f64::consts::PI;
    let tilt = 25f64.to_radians();
    let v = DVec3::new(a.cos(), a.sin() * tilt.cos(), a.sin() * tilt.sin());
    v.normalize().as_vec3()
}

/// A small procedural jet (body space: nose −z, up +y, right wing +x; about 11 m long with a
/// 9 m span): fuselage, canopy, wings, tailplane and fin, one mesh.
pub fn aircraft_mesh() -> cloudscape::Mesh {
    // (half extents, center) of each part.
    let parts: [([f32; 3], [f32; 3]); 6] = [
        ([0.7, 0.7, 5.5], [0.0, 0.0, 0.0]),    // fuselage
        ([0.45, 0.4, 1.2], [0.0, 0.75, -2.2]), // canopy
        ([4.5, 0.12, 1.3], [0.0, -0.1, 0.3]),  // wings
        ([1.9, 0.08, 0.6], [0.0, 0.2, 4.7]),   // tailplane
        ([0.08, 1.2, 0.8], [0.0, 1.4, 4.6]),   // fin
        ([0.35, 0.35, 0.6], [0.0, 0.0, -5.9]), // nose cone
    ];
    let mut mesh = cloudscape::Mesh { name: "aircraft".into(), ..Default::default() };
    for (half, center) in parts {
        let part = cloudscape::Mesh::cuboid(half);
        let base = mesh.positions.len() as u32;
        mesh.positions.extend(part.positions.iter().map(|p| [p[0] + center[0], p[1] + center[1], p[2] + center[2]]));
        mesh.normals.extend(&part.normals);
        mesh.indices.extend(part.indices.iter().map(|i| i + base));
    }
    mesh.material.base_color = [0.75, 0.72, 0.68, 1.0];
    mesh
}

/// Terrain tiles of the flight: 6 km, 49 vertices a side (125 m apart; 4,600 triangles a
/// tile, 225,000 for the 49 tiles, which lavapipe rasterizes in about 15 ms).
pub const TILE_SIZE: f64 = 6000.0;
/// Vertices per tile side.
pub const TILE_RESOLUTION: u32 = 49;
/// Tiles around the aircraft's own (a 30 km square of terrain, 42 km with the ring generated
/// ahead; the planet's surface beyond).
pub const TILE_RADIUS: i32 = 2;

/// The terrain of one tile: the default terrain's ridges (3 over 12 km), 900 m high.
pub fn terrain_tile(key: TileKey) -> cloudscape::TerrainParams {
    cloudscape::TerrainParams {
        size: TILE_SIZE as f32,
        resolution: TILE_RESOLUTION,
        amplitude: 900.0,
        frequency: (3.0 * TILE_SIZE / 12000.0) as f32,
        octaves: 6,
        seed: 3,
        base_height: 0.0,
        albedo: [0.09, 0.085, 0.06],
        origin_x: (key.0 as f64 * TILE_SIZE) as f32,
        origin_z: (key.1 as f64 * TILE_SIZE) as f32,
    }
}

/// The ground's height under (x, z): the streamed terrain's height function.
pub fn ground_height(x: f64, z: f64) -> f64 {
    let key = ((x / TILE_SIZE).round() as i32, (z / TILE_SIZE).round() as i32);
    terrain_tile(key).height_at(x as f32, z as f32) as f64
}

/// The preset the flight starts from: the physical built-in (the atmosphere's sky and aerial
/// perspective, so that the time of day moves the sky and the clouds' light with the sun) over
/// the default cloud layer, animated by its wind; no ground plane (the tiles are the ground;
/// the planet's surface beyond them has the terrain's albedo), Medium quality, a far plane for
/// the horizon.
pub fn base_preset() -> cloudscape::Preset {
    let mut p = cloudscape::builtin_preset("physical").expect("a built-in");
    p.scene.ground = false;
    p.scene.ground_albedo = terrain_tile((0, 0)).albedo;
    p.quality = cloudscape::QualityLevel::Medium.params();
    p.camera.far = 200_000.0;
    p
}

/// The GPU side of the flight, without a window: the library's [`Renderer`] with the host's
/// meshes (the aircraft, and one [`TerrainPass`] tile per streamer slot, generated into its
/// slot's buffers when the slot gets a new tile).
///
/// [`Renderer`]: cloudscape::Renderer
/// [`TerrainPass`]: cloudscape::TerrainPass
pub struct World {
    /// The renderer: resize it, set its preset and time, then record its frame.
    pub renderer: cloudscape::Renderer,
    aircraft: Vec<(cloudscape::MeshId, glam::Mat4)>,
    tiles: Vec<(cloudscape::TerrainPass, cloudscape::MeshId)>,
    /// The tile bookkeeping.
    pub streamer: TileStreamer,
}

impl World {
    /// The renderer at `size` for `preset`, the aircraft (built in, or a glTF file) and the
    /// tile slots (buffers made once, reused).
    pub fn new(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        preset: &cloudscape::Preset,
        size: (u32, u32),
        display_format: wgpu::TextureFormat,
        model: Option<&std::path::Path>,
    ) -> cloudscape::Result<Self> {
        let desc = cloudscape::RendererDescriptor { width: size.0, height: size.1, display_format };
        let mut renderer = cloudscape::Renderer::new(device, queue, preset, &desc)?;
        let mut aircraft = Vec::new();
        match model {
            Some(path) => {
                let model = cloudscape::load_gltf(path)?;
                for part in &model.parts {
                    aircraft.push((renderer.add_host_mesh(device, queue, &part.mesh)?, part.transform));
                }
            }
            None => aircraft.push((renderer.add_host_mesh(device, queue, &aircraft_mesh())?, glam::Mat4::IDENTITY)),
        }
        let streamer = TileStreamer::new(TILE_SIZE, TILE_RADIUS);
        let mut tiles = Vec::new();
        for _ in 0..streamer.slots().len() {
            let pass =
                cloudscape::TerrainPass::new(device, &cloudscape::TerrainDescriptor { resolution: TILE_RESOLUTION })?;
            let mesh = renderer.add_host_gpu_mesh(
                device,
                queue,
                pass.vertex_buffer().clone(),
                pass.index_buffer().clone(),
                pass.index_count(),
                cloudscape::Bounds::EMPTY,
                &cloudscape::Material::default(),
            )?;
            tiles.push((pass, mesh));
        }
        Ok(Self { renderer, aircraft, tiles, streamer })
    }

    /// GPU buffers the tiles hold (vertex and index buffer per slot): constant.
    pub fn tile_buffers(&self) -> usize {
        self.tiles.len() * 2
    }

    /// Streams the tiles around `aircraft` (at most `max_jobs` generated, submitted at once),
    /// places the tiles and (when `show_aircraft`) the aircraft, and moves the camera. Then
    /// `renderer.prepare` and `renderer.record` draw the frame.
    pub fn update(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        aircraft: &Aircraft,
        show_aircraft: bool,
        camera: &cloudscape::CameraParams,
        max_jobs: usize,
    ) -> cloudscape::Result<usize> {
        let p = aircraft.position;
        let jobs = self.streamer.update(p.x, p.z, max_jobs);
        if !jobs.is_empty() {
            let mut encoder =
                device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("flight tiles") });
            for (slot, key) in &jobs {
                let t = terrain_tile(*key);
                let (pass, mesh) = &self.tiles[*slot];
                pass.prepare(queue, &t)?;
                pass.record(&mut encoder);
                self.renderer.set_host_mesh_bounds(*mesh, t.bounds())?;
            }
            queue.submit([encoder.finish()]);
        }
        let mut instances: Vec<cloudscape::MeshInstance> = self
            .streamer
            .slots()
            .iter()
            .zip(&self.tiles)
            .filter_map(|(s, (_, mesh))| {
                s.map(|key| cloudscape::MeshInstance {
                    mesh: *mesh,
                    transform: glam::Mat4::IDENTITY,
                    albedo: terrain_tile(key).albedo,
                    casts_shadow: true,
                })
            })
            .collect();
        if show_aircraft {
            let body = glam::Mat4::from_rotation_translation(aircraft.orientation.as_quat(), p.as_vec3());
            for (mesh, part) in &self.aircraft {
                // It casts no shadow: a moving caster would redraw the sun's shadow map of the
                // whole terrain every frame, for a shadow smaller than one of its texels.
                instances.push(cloudscape::MeshInstance {
                    mesh: *mesh,
                    transform: body * *part,
                    albedo: [1.0; 3],
                    casts_shadow: false,
                });
            }
        }
        self.renderer.set_host_instances(device, queue, &instances)?;
        self.renderer.set_camera(camera)?;
        Ok(jobs.len())
    }
}

/// The camera parameters of a view of `aircraft` (near plane closer in the cockpit).
pub fn camera_params(
    base: &cloudscape::CameraParams,
    aircraft: &Aircraft,
    view: View,
    orbit: (f64, f64),
) -> cloudscape::CameraParams {
    let (eye, target) = camera(aircraft, view, orbit);
    let mut cam = base.clone();
    cam.position = eye.as_vec3().into();
    cam.target = target.as_vec3().into();
    cam.near = if view == View::Cockpit { 0.3 } else { 1.0 };
    // The cockpit banks with the aircraft; the chase camera stays level.
    cam.roll_degrees = if view == View::Cockpit { aircraft.bank().to_degrees() as f32 } else { 0.0 };
    cam
}
