//! The viewport's camera controls (no GPU).

use cloudscape::CameraParams;
use cloudscape_editor::camera;
use glam::Vec3;

fn dist(c: &CameraParams) -> f32 {
    (Vec3::from(c.position) - Vec3::from(c.target)).length()
}

#[test]
fn orbit_keeps_the_distance_and_the_target() {
    let mut c = CameraParams::default();
    let (d, target) = (dist(&c), c.target);
    camera::orbit(&mut c, egui::vec2(120.0, -40.0));
    assert!((dist(&c) - d).abs() < d * 1e-4);
    assert_eq!(c.target, target);
    assert_ne!(c.position, CameraParams::default().position);
    // Orbiting far up stops short of straight down, which the preset refuses.
    camera::orbit(&mut c, egui::vec2(0.0, 10000.0));
    c.validate().unwrap();
}

#[test]
fn zoom_pan_look_and_fly() {
    let mut c = CameraParams::default();
    let d = dist(&c);
    camera::zoom(&mut c, 200.0);
    assert!(dist(&c) < d, "scrolling up moves closer");
    let before = c.clone();
    camera::pan(&mut c, egui::vec2(50.0, 0.0), 600.0);
    let shift = Vec3::from(c.position) - Vec3::from(before.position);
    assert!(shift.length() > 1.0);
    assert!(
        (Vec3::from(c.target) - Vec3::from(before.target) - shift).length() < 1e-2,
        "pan moves eye and target together"
    );
    let eye = c.position;
    camera::look(&mut c, egui::vec2(30.0, 10.0));
    assert_eq!(c.position, eye, "looking keeps the eye");
    let before = c.clone();
    camera::fly(&mut c, 1.0, 0.0, 0.0, 0.5);
    let moved = Vec3::from(c.position) - Vec3::from(before.position);
    assert!((moved.length() - camera::fly_speed(before.position[1]) * 0.5).abs() < 1e-1);
    // Higher up, faster: 5 km up it covers tens of kilometers in ten seconds.
    assert!(camera::fly_speed(5000.0) * 10.0 > 20_000.0);
    assert!(camera::fly_speed(5000.0) > 5.0 * camera::fly_speed(100.0));
    let forward = (Vec3::from(before.target) - Vec3::from(before.position)).normalize();
    assert!(moved.normalize().dot(forward) > 0.999, "W flies forward");
    assert!(camera::readout(&c).starts_with("--camera-position="));
}
