//! Camera control for the viewport: orbit (drag), zoom (wheel) and pan (right or middle drag,
//! or Shift+drag) around the target; fly mode (WASD + Q/E to move, drag to look; faster with
//! altitude, see [`fly_speed`]). The camera
//! lives in the preset (`preset.camera`), which stays the source of truth.

use cloudscape::CameraParams;
use glam::Vec3;

/// Which control scheme the viewport uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CameraMode {
    /// Orbit, zoom and pan around the target.
    Orbit,
    /// Move the eye with WASD (Q/E down/up), look with the mouse.
    Fly,
}

/// Speed of fly mode near the ground, meters per second.
pub const FLY_SPEED: f32 = 150.0;

/// Speed of fly mode at `altitude` meters: it grows with the altitude (half the altitude per
/// second on top of [`FLY_SPEED`]), so that tens of kilometers of cloud layer are crossed in
/// seconds from above while close work near the ground stays slow.
pub fn fly_speed(altitude: f32) -> f32 {
    FLY_SPEED + 0.5 * altitude.abs()
}

fn clamp_pitch(dir: Vec3) -> Vec3 {
    // Keep away from straight up or down (the preset refuses those).
    let y = dir.y.clamp(-0.995, 0.995);
    let h = Vec3::new(dir.x, 0.0, dir.z).normalize_or(Vec3::Z) * (1.0 - y * y).sqrt();
    Vec3::new(h.x, y, h.z)
}

fn rotate(dir: Vec3, yaw: f32, pitch: f32) -> Vec3 {
    let d = glam::Quat::from_rotation_y(yaw) * dir;
    let right = d.cross(Vec3::Y).normalize_or(Vec3::X);
    clamp_pitch(glam::Quat::from_axis_angle(right, pitch) * d)
}

/// Orbits the eye around the target by a mouse drag of `delta` pixels.
pub fn orbit(camera: &mut CameraParams, delta: egui::Vec2) {
    let target = Vec3::from(camera.target);
    let offset = Vec3::from(camera.position) - target;
    let distance = offset.length().max(1.0);
    let dir = rotate(offset / distance, -delta.x * 0.005, delta.y * 0.005);
    camera.position = (target + dir * distance).into();
}

/// Moves eye and target across the view by a drag of `delta` pixels.
pub fn pan(camera: &mut CameraParams, delta: egui::Vec2, viewport_height: f32) {
    let eye = Vec3::from(camera.position);
    let target = Vec3::from(camera.target);
    let forward = (target - eye).normalize_or(Vec3::Z);
    let right = forward.cross(Vec3::Y).normalize_or(Vec3::X);
    let up = right.cross(forward);
    let scale =
        (target - eye).length() * (camera.fov_y_degrees.to_radians() * 0.5).tan() * 2.0 / viewport_height.max(1.0);
    let shift = (-right * delta.x + up * delta.y) * scale;
    camera.position = (eye + shift).into();
    camera.target = (target + shift).into();
}

/// Moves the eye toward (scroll > 0) or away from the target.
pub fn zoom(camera: &mut CameraParams, scroll: f32) {
    let target = Vec3::from(camera.target);
    let offset = Vec3::from(camera.position) - target;
    let distance = (offset.length() * (-scroll * 0.002).exp()).clamp(1.0, 1.0e6);
    camera.position = (target + offset.normalize_or(Vec3::NEG_Z) * distance).into();
}

/// Turns the view direction by a drag of `delta` pixels, keeping the eye in place.
pub fn look(camera: &mut CameraParams, delta: egui::Vec2) {
    let eye = Vec3::from(camera.position);
    let offset = Vec3::from(camera.target) - eye;
    let distance = offset.length().max(1.0);
    let dir = rotate(offset / distance, -delta.x * 0.004, -delta.y * 0.004);
    camera.target = (eye + dir * distance).into();
}

/// Moves eye and target: `forward`, `right` and `up` in [-1, 1], for `dt` seconds.
pub fn fly(camera: &mut CameraParams, forward: f32, right: f32, up: f32, dt: f32) {
    let eye = Vec3::from(camera.position);
    let target = Vec3::from(camera.target);
    let f = (target - eye).normalize_or(Vec3::Z);
    let r = f.cross(Vec3::Y).normalize_or(Vec3::X);
    let step = (f * forward + r * right + Vec3::Y * up) * fly_speed(eye.y) * dt;
    camera.position = (eye + step).into();
    camera.target = (target + step).into();
}

/// The still renderer's flags for this camera.
pub fn readout(camera: &CameraParams) -> String {
    let v = |a: [f32; 3]| format!("{:.1},{:.1},{:.1}", a[0], a[1], a[2]);
    format!(
        "--camera-position={} --camera-target={} --fov-y-degrees {:.1}",
        v(camera.position),
        v(camera.target),
        camera.fov_y_degrees
    )
}
