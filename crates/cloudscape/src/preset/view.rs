//! The viewpoint, the animation over time and the display mapping.

use super::density::BIG;
use super::lighting::normalize;
use super::param::{invalid, range, Widget};
use crate::error::{check_f32, Result};
use serde::{Deserialize, Serialize};

crate::params! {
    /// Animation of the clouds over time (see [`Renderer::set_time`](crate::Renderer::set_time)).
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct AnimationParams {
        /// Wind velocity: the box's clouds drift with it; the cloud layers add it to each layer's
        /// own wind.
        pub wind: [f32; 3] = [0.0; 3], range(-1000.0, 1000.0).unit("m/s").step(0.5);
        /// Evolution of the clouds' shape. Box: noise units per second by which each finer octave
        /// of the base and detail noise moves (octave `i` moves `i` times as far), so that small
        /// features churn while the large shapes stay. Layers: detail tiles per second by which
        /// the detail noise rises through the shapes (the shapes themselves a tenth of that).
        pub evolution: f32 = 0.0, range(-10.0, 10.0).unit("1/s");
        /// Box only (the layers regenerate nothing): frames over which one regeneration of the
        /// volume is spread while animating (1 = the
        /// whole volume every frame; `n` = a slab of `1/n` of it per frame into a second volume,
        /// shown when complete, with the wind drift applied in the march meanwhile).
        pub regeneration_frames: u32 = 1, range(1.0, 64.0);
    }
}

impl AnimationParams {
    /// True when the clouds change over time.
    pub fn is_animated(&self) -> bool {
        self.wind.iter().any(|w| *w != 0.0) || self.evolution != 0.0
    }

    /// Rejects NaN and out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        super::param::check(self, "animation")
    }
}

crate::params! {
    /// The viewpoint.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct CameraParams {
        /// Eye position.
        pub position: [f32; 3] = [-400.0, 200.0, -2900.0], range(-BIG, BIG).unit("m").widget(Widget::Drag).step(5.0);
        /// Point looked at; not the eye position, and not straight above or below it.
        pub target: [f32; 3] = [0.0, 650.0, 0.0], range(-BIG, BIG).unit("m").widget(Widget::Drag).step(5.0);
        /// Vertical field of view.
        pub fov_y_degrees: f32 = 60.0, range(1.0, 170.0).unit("°");
        /// Near clip plane.
        pub near: f32 = 1.0, range(1.0e-4, 1.0e6).unit("m");
        /// Far clip plane, beyond `near`.
        pub far: f32 = 60000.0, range(1.0e-4, 1.0e9).unit("m");
        /// Roll about the view direction (positive: the horizon tilts as when banking right).
        pub roll_degrees: f32 = 0.0, range(-180.0, 180.0).unit("°");
    }
}

impl CameraParams {
    /// Rejects NaN, a target equal to the position, and bad planes or field of view.
    pub fn validate(&self) -> Result<()> {
        // The eye, the target and the field of view first, then the near plane and the far plane
        // beyond it (the far plane's valid range starts at the near plane).
        let mut first = self.clone();
        (first.near, first.far) = (Self::default().near, Self::default().far);
        super::param::check(&first, "camera")?;
        let (near, far) = (Self::PARAMS[3].spec, Self::PARAMS[4].spec);
        check_f32("camera.near", self.near, near.min as f32, near.max as f32)?;
        check_f32("camera.far", self.far, self.near * 1.001, far.max as f32)?;
        let forward =
            [self.target[0] - self.position[0], self.target[1] - self.position[1], self.target[2] - self.position[2]];
        let target = format!("{:?}", self.target);
        let dir = normalize(forward)
            .ok_or_else(|| invalid("camera.target", target.clone(), "a point different from camera.position"))?;
        if dir[1].abs() > 0.9999 {
            return Err(invalid(
                "camera.target",
                target,
                "a view direction that is not straight up or down (+Y is up)",
            ));
        }
        Ok(())
    }

    /// View matrix (right-handed, +Y up, looking down -Z in view space).
    pub fn view(&self) -> glam::Mat4 {
        let (eye, target) = (glam::Vec3::from(self.position), glam::Vec3::from(self.target));
        let forward = (target - eye).normalize();
        let up = glam::Quat::from_axis_angle(forward, self.roll_degrees.to_radians()) * glam::Vec3::Y;
        glam::camera::rh::view::look_at_mat4(eye, target, up)
    }

    /// Projection matrix (wgpu depth range 0..1, near maps to 0).
    pub fn projection(&self, aspect: f32) -> glam::Mat4 {
        glam::camera::rh::proj::directx::perspective(self.fov_y_degrees.to_radians(), aspect, self.near, self.far)
    }
}

crate::params! {
    /// Display mapping of the HDR image.
    #[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
    pub struct OutputParams {
        /// Linear exposure multiplier before the tonemap (the EXR output is not exposed).
        pub exposure: f32 = 1.0, range(0.0, 1.0e4);
    }
}

impl OutputParams {
    /// Rejects NaN and out-of-range values, naming the field.
    pub fn validate(&self) -> Result<()> {
        super::param::check(self, "output")
    }
}

#[cfg(test)]
mod roll_tests {
    #[test]
    fn roll_turns_the_view_about_its_direction() {
        let mut c = super::CameraParams { position: [0.0, 0.0, 0.0], target: [0.0, 0.0, -10.0], ..Default::default() };
        let up = |c: &super::CameraParams| c.view().transform_vector3(glam::Vec3::Y);
        assert!((up(&c) - glam::Vec3::Y).length() < 1e-5);
        // Banking right by 90 degrees: the world's up is to the left of the view.
        c.roll_degrees = 90.0;
        assert!((up(&c) - glam::Vec3::NEG_X).length() < 1e-5, "{:?}", up(&c));
        c.roll_degrees = 181.0;
        assert!(c.validate().is_err());
    }
}
