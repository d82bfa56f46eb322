//! The viewer's camera controls as plain state, apart from any window: orbit (drag rotates
//! around the target, the wheel zooms, a pan moves eye and target together) and fly (drag
//! looks around, WASD moves), switched without a jump. A window turns its input events into
//! these calls; tests drive them directly.

use glam::DVec3;
use sao_scene::Camera;

/// How drags and keys move the camera.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ControlMode {
    /// Drag rotates the eye around the target; the wheel zooms; pan slides both.
    #[default]
    Orbit,
    /// Drag turns the view direction around the eye; WASD moves the eye.
    Fly,
}

/// Radians of rotation per pixel dragged.
const RADIANS_PER_PIXEL: f64 = 0.005;
/// Highest elevation of the view direction, short of straight up or down (where the up
/// vector would be parallel to it).
const MAX_PITCH: f64 = 1.55;

/// The camera the controls move: a [`Camera`] (fov, near, far, depth convention kept from the
/// start camera) whose eye and target they change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraControls {
    camera: Camera,
    mode: ControlMode,
}

impl CameraControls {
    /// Starts at `camera` in orbit mode; up is taken as +Y.
    pub fn new(camera: Camera) -> CameraControls {
        CameraControls {
            camera: Camera {
                up: [0.0, 1.0, 0.0],
                ..camera
            },
            mode: ControlMode::Orbit,
        }
    }

    /// The camera as it stands.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// The control mode.
    pub fn mode(&self) -> ControlMode {
        self.mode
    }

    /// Switches between orbit and fly; the view does not move.
    pub fn toggle_mode(&mut self) {
        self.mode = match self.mode {
            ControlMode::Orbit => ControlMode::Fly,
            ControlMode::Fly => ControlMode::Orbit,
        };
    }

    fn eye(&self) -> DVec3 {
        DVec3::from_array(self.camera.eye)
    }

    fn target(&self) -> DVec3 {
        DVec3::from_array(self.camera.target)
    }

    fn set(&mut self, eye: DVec3, target: DVec3) {
        self.camera.eye = eye.to_array();
        self.camera.target = target.to_array();
    }

    /// A drag of (dx, dy) pixels (x right, y down): orbit turns the eye around the target,
    /// fly turns the view around the eye. The distance between them is kept either way.
    pub fn drag(&mut self, dx: f64, dy: f64) {
        let (eye, target) = (self.eye(), self.target());
        let offset = match self.mode {
            ControlMode::Orbit => eye - target,
            ControlMode::Fly => target - eye,
        };
        let distance = offset.length();
        let yaw = offset.x.atan2(offset.z) - dx * RADIANS_PER_PIXEL;
        let sign = if self.mode == ControlMode::Orbit {
            1.0
        } else {
            -1.0
        };
        let pitch = ((offset.y / distance).clamp(-1.0, 1.0).asin() + sign * dy * RADIANS_PER_PIXEL)
            .clamp(-MAX_PITCH, MAX_PITCH);
        let turned = DVec3::new(pitch.cos() * yaw.sin(), pitch.sin(), pitch.cos() * yaw.cos()) * distance;
        match self.mode {
            ControlMode::Orbit => self.set(target + turned, target),
            ControlMode::Fly => self.set(eye, eye + turned),
        }
    }

    /// The camera's right and up directions on screen, world space.
    fn screen_axes(&self) -> (DVec3, DVec3) {
        let forward = (self.target() - self.eye()).normalize();
        let right = forward.cross(DVec3::Y).normalize();
        (right, right.cross(forward))
    }

    /// Slides eye and target together by (dx, dy) pixels of a `height`-pixel view, so that the
    /// point at the target's depth follows the pointer.
    pub fn pan(&mut self, dx: f64, dy: f64, height: u32) {
        let (right, up) = self.screen_axes();
        let distance = (self.target() - self.eye()).length();
        let metres_per_pixel =
            2.0 * distance * (self.camera.fov_y_degrees.to_radians() * 0.5).tan() / height.max(1) as f64;
        let shift = (right * -dx + up * dy) * metres_per_pixel;
        self.set(self.eye() + shift, self.target() + shift);
    }

    /// Wheel `steps` (positive: closer): the eye moves toward the target by 10 % a step, never
    /// past it.
    pub fn zoom(&mut self, steps: f64) {
        let (eye, target) = (self.eye(), self.target());
        let factor = 0.9f64.powf(steps).max(1e-3);
        self.set(target + (eye - target) * factor, target);
    }

    /// Fly movement: `forward`, `right` and `up` in metres (along the view, its right and
    /// world up); the target moves with the eye.
    pub fn fly(&mut self, forward: f64, right: f64, up: f64) {
        let f = (self.target() - self.eye()).normalize();
        let (r, _) = self.screen_axes();
        let shift = f * forward + r * right + DVec3::Y * up;
        self.set(self.eye() + shift, self.target() + shift);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn start() -> CameraControls {
        CameraControls::new(Camera::look_at([1.0, 2.0, 6.0], [0.0, 0.5, 0.0], 60.0))
    }

    fn distance(c: &CameraControls) -> f64 {
        (c.eye() - c.target()).length()
    }

    #[test]
    fn orbit_keeps_the_target_and_the_distance() {
        let mut c = start();
        let (d0, target) = (distance(&c), c.target());
        c.drag(120.0, -40.0);
        assert!((distance(&c) - d0).abs() < 1e-9);
        assert_eq!(c.target(), target);
        assert_ne!(c.eye(), start().eye());
        // Dragging back returns to the start.
        c.drag(-120.0, 40.0);
        assert!((c.eye() - start().eye()).length() < 1e-9);
        // Pitch stops short of the pole, so the camera stays valid.
        c.drag(0.0, 1e6);
        c.camera().validate().unwrap();
    }

    #[test]
    fn fly_turns_around_the_eye_and_moves_along_the_view() {
        let mut c = start();
        c.toggle_mode();
        assert_eq!(c.mode(), ControlMode::Fly);
        let eye = c.eye();
        c.drag(50.0, 20.0);
        assert_eq!(c.eye(), eye);
        let f = (c.target() - c.eye()).normalize();
        c.fly(2.0, 0.0, 0.0);
        assert!((c.eye() - (eye + f * 2.0)).length() < 1e-9);
        c.toggle_mode();
        assert_eq!(c.mode(), ControlMode::Orbit);
    }

    #[test]
    fn zoom_and_pan() {
        let mut c = start();
        let d0 = distance(&c);
        c.zoom(1.0);
        assert!((distance(&c) - 0.9 * d0).abs() < 1e-9);
        c.zoom(-1.0);
        assert!((distance(&c) - d0).abs() < 1e-9);
        c.zoom(1e6);
        assert!(distance(&c) > 0.0);
        c.camera().validate().unwrap();
        let mut c = start();
        let offset = c.eye() - c.target();
        c.pan(30.0, -10.0, 720);
        assert!((c.eye() - c.target() - offset).length() < 1e-9);
        assert_ne!(c.target(), start().target());
    }
}
