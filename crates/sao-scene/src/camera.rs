//! Cameras: look-at, vertical field of view, near/far, and the depth convention of the
//! core crate's projections (DESIGN.md §2).
//!
//! A [`Camera`] is plain data with a JSON form (serde). Its keys are those of the `sao`
//! command line's depth-file cameras (`fovy` in degrees, `near`, `far`), plus the pose
//! (`eye`, `target`, `up`) and `depth`: one schema for scenes and depth files. The older key
//! `fov_y_degrees` is still read; [`Camera::from_json_with_warnings`] says when it was.
//!
//! ```
//! let json = r#"{ "eye": [0, 1.2, 0.4], "target": [-10, 2, 0.4], "fovy": 75 }"#;
//! let camera = sao_scene::Camera::from_json(json)?;
//! assert_eq!(camera.near, 0.1); // defaults: up +Y, near 0.1 m, far 100 m, standard depth
//! let view = camera.view(480, 270)?;
//! assert_eq!(view.projection.clear_depth(), 1.0);
//! # Ok::<(), sao_scene::SceneError>(())
//! ```

use glam::{DMat4, DVec3, DVec4};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SceneError};
use sao::Projection;

/// Which depth convention a camera's projection uses (all from `sao::Projection`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DepthConvention {
    /// d = 0 at near, 1 at far ([`Projection::perspective`]).
    #[default]
    Standard,
    /// d = 1 at near, 0 at far ([`Projection::perspective_reversed`]).
    Reversed,
    /// Standard with the far plane at infinity ([`Projection::perspective_infinite`]).
    Infinite,
    /// Reversed with the far plane at infinity ([`Projection::perspective_infinite_reversed`]).
    InfiniteReversed,
}

/// A pinhole camera: where it is, where it looks, how wide, and its depth range.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Camera {
    /// Eye position, world units (metres).
    pub eye: [f64; 3],
    /// A point the camera looks at; must differ from `eye`.
    pub target: [f64; 3],
    /// Up direction (not parallel to the view direction). Default +Y.
    #[serde(default = "default_up")]
    pub up: [f64; 3],
    /// Vertical field of view, degrees, in (0, 180). JSON key `fovy` (`fov_y_degrees` is read
    /// too).
    #[serde(rename = "fovy", alias = "fov_y_degrees")]
    pub fov_y_degrees: f64,
    /// Near plane distance, metres, > 0. Default 0.1.
    #[serde(default = "default_near")]
    pub near: f64,
    /// Far plane distance, metres, > near (ignored by the infinite conventions). Default 100.
    #[serde(default = "default_far")]
    pub far: f64,
    /// Depth convention of [`Camera::projection`]. Default standard.
    #[serde(default)]
    pub depth: DepthConvention,
}

fn default_up() -> [f64; 3] {
    [0.0, 1.0, 0.0]
}
fn default_near() -> f64 {
    0.1
}
fn default_far() -> f64 {
    100.0
}

/// Everything a ray caster needs to produce one image: world-to-view matrix, projection and
/// image size.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct View {
    /// World to view space (rigid: rotation and translation only).
    pub view: DMat4,
    /// The projection of the image.
    pub projection: Projection,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
}

impl View {
    /// A view from its parts; checks the size is non-zero and below `sao`'s limit.
    pub fn new(view: DMat4, projection: Projection, width: u32, height: u32) -> Result<View> {
        if width == 0
            || height == 0
            || width as usize >= sao::depth::MAX_SIDE
            || height as usize >= sao::depth::MAX_SIDE
        {
            return Err(SceneError::Invalid(format!(
                "image size must be non-zero and below {} per side, got {width}x{height}",
                sao::depth::MAX_SIDE
            )));
        }
        if !view.is_finite() {
            return Err(SceneError::Invalid("view matrix is not finite".into()));
        }
        Ok(View {
            view,
            projection,
            width,
            height,
        })
    }

    /// Pixel count.
    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Aspect ratio width / height.
    pub fn aspect(&self) -> f64 {
        self.width as f64 / self.height as f64
    }
}

impl Camera {
    /// A camera with the defaults (up +Y, near 0.1 m, far 100 m, standard depth).
    pub fn look_at(eye: [f64; 3], target: [f64; 3], fov_y_degrees: f64) -> Camera {
        Camera {
            eye,
            target,
            up: default_up(),
            fov_y_degrees,
            near: default_near(),
            far: default_far(),
            depth: DepthConvention::Standard,
        }
    }

    /// Parses the JSON form and validates it.
    pub fn from_json(json: &str) -> Result<Camera> {
        Camera::from_json_with_warnings(json).map(|(camera, _)| camera)
    }

    /// [`Camera::from_json`], and what a user should hear about the file, each as a sentence
    /// without the file's name: the older key `fov_y_degrees`, and keys of a depth file's
    /// camera that a scene camera does not use (`intrinsics`, `ortho_height`, `matrix`,
    /// `clip`, `depth_scale`, `baseline`, `doffs`), which are ignored.
    pub fn from_json_with_warnings(json: &str) -> Result<(Camera, Vec<String>)> {
        let value: serde_json::Value = serde_json::from_str(json)?;
        let mut warnings = Vec::new();
        if value.get("fov_y_degrees").is_some() {
            warnings.push("\"fov_y_degrees\" is read as \"fovy\", the key of the one camera schema".into());
        }
        let unused: Vec<String> = [
            "intrinsics",
            "ortho_height",
            "matrix",
            "clip",
            "depth_scale",
            "baseline",
            "doffs",
        ]
        .into_iter()
        .filter(|k| value.get(k).is_some())
        .map(|k| format!("\"{k}\""))
        .collect();
        if !unused.is_empty() {
            warnings.push(format!(
                "{} ignored: a scene camera is a look-at with \"fovy\"",
                unused.join(", ")
            ));
        }
        let camera: Camera = serde_json::from_value(value)?;
        camera.validate()?;
        Ok((camera, warnings))
    }

    /// The JSON form (pretty-printed).
    pub fn to_json(&self) -> String {
        // Serialising plain numbers and a unit enum cannot fail.
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        let bad = |name, requirement, value: String| SceneError::Camera {
            name,
            requirement,
            value,
        };
        let v3 = |a: [f64; 3]| DVec3::from_array(a);
        for (name, v) in [("eye", self.eye), ("target", self.target), ("up", self.up)] {
            if !v3(v).is_finite() {
                return Err(bad(name, "finite", format!("{v:?}")));
            }
        }
        let forward = v3(self.target) - v3(self.eye);
        if forward.length_squared() == 0.0 {
            return Err(bad("target", "different from eye", format!("{:?}", self.target)));
        }
        if forward.normalize().cross(v3(self.up)).length_squared() < 1e-12 {
            return Err(bad(
                "up",
                "not parallel to the view direction",
                format!("{:?}", self.up),
            ));
        }
        if !(self.fov_y_degrees > 0.0 && self.fov_y_degrees < 180.0) {
            return Err(bad("fovy", "in (0, 180)", self.fov_y_degrees.to_string()));
        }
        if !(self.near.is_finite() && self.near > 0.0) {
            return Err(bad("near", "> 0 and finite", self.near.to_string()));
        }
        let infinite = matches!(
            self.depth,
            DepthConvention::Infinite | DepthConvention::InfiniteReversed
        );
        if !(infinite || (self.far.is_finite() && self.far > self.near)) {
            return Err(bad("far", "> near and finite", self.far.to_string()));
        }
        Ok(())
    }

    /// The camera with its eye turned by `degrees` about the axis through the target along
    /// `up` (right-handed): an orbit that keeps the target and the distance, for camera
    /// paths.
    pub fn orbited(&self, degrees: f64) -> Camera {
        let (eye, target) = (DVec3::from_array(self.eye), DVec3::from_array(self.target));
        let turn = glam::DQuat::from_axis_angle(DVec3::from_array(self.up).normalize(), degrees.to_radians());
        Camera {
            eye: (target + turn * (eye - target)).to_array(),
            ..*self
        }
    }

    /// World-to-view matrix (right-handed, looking down −Z, +Y up), f64.
    pub fn view_matrix(&self) -> DMat4 {
        let eye = DVec3::from_array(self.eye);
        let f = (DVec3::from_array(self.target) - eye).normalize();
        let s = f.cross(DVec3::from_array(self.up)).normalize();
        let u = s.cross(f);
        // Rows: right, up, backward (the camera looks down −Z).
        DMat4::from_cols(
            DVec4::new(s.x, u.x, -f.x, 0.0),
            DVec4::new(s.y, u.y, -f.y, 0.0),
            DVec4::new(s.z, u.z, -f.z, 0.0),
            DVec4::new(-s.dot(eye), -u.dot(eye), f.dot(eye), 1.0),
        )
    }

    /// The projection for a `width`×`height` image under [`Camera::depth`].
    pub fn projection(&self, width: u32, height: u32) -> Result<Projection> {
        self.validate()?;
        if width == 0 || height == 0 {
            return Err(SceneError::Invalid(format!(
                "image size must be non-zero, got {width}x{height}"
            )));
        }
        let fovy = self.fov_y_degrees.to_radians();
        let aspect = width as f64 / height as f64;
        let p = match self.depth {
            DepthConvention::Standard => Projection::perspective(fovy, aspect, self.near, self.far),
            DepthConvention::Reversed => Projection::perspective_reversed(fovy, aspect, self.near, self.far),
            DepthConvention::Infinite => Projection::perspective_infinite(fovy, aspect, self.near),
            DepthConvention::InfiniteReversed => {
                Projection::perspective_infinite_reversed(fovy, aspect, self.near)
            }
        }?;
        Ok(p)
    }

    /// An orthographic projection looking the same way, `height` metres tall, with this
    /// camera's near/far (`reversed` for reversed-Z).
    pub fn orthographic_projection(
        &self,
        height: f64,
        width_px: u32,
        height_px: u32,
        reversed: bool,
    ) -> Result<Projection> {
        if width_px == 0 || height_px == 0 {
            return Err(SceneError::Invalid(format!(
                "image size must be non-zero, got {width_px}x{height_px}"
            )));
        }
        let aspect = width_px as f64 / height_px as f64;
        Ok(Projection::orthographic(
            height, aspect, self.near, self.far, reversed,
        )?)
    }

    /// View matrix, projection and size together: what [`crate::render()`] and
    /// [`crate::ground_truth::obscurance`] take.
    pub fn view(&self, width: u32, height: u32) -> Result<View> {
        View::new(self.view_matrix(), self.projection(width, height)?, width, height)
    }

    /// The same camera with another depth convention.
    pub fn with_depth(mut self, depth: DepthConvention) -> Camera {
        self.depth = depth;
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_orbit_keeps_the_target_and_the_distance() {
        let camera = Camera::look_at([1.0, 2.0, 7.0], [1.0, 2.0, 3.0], 60.0);
        let turned = camera.orbited(90.0);
        assert_eq!(
            (turned.target, turned.up, turned.fov_y_degrees),
            (camera.target, camera.up, 60.0)
        );
        // +z of the target turns to +x about +y.
        for (got, want) in turned.eye.iter().zip([5.0, 2.0, 3.0]) {
            assert!((got - want).abs() < 1e-12, "{:?}", turned.eye);
        }
        assert_eq!(camera.orbited(0.0).eye, camera.eye);
    }

    #[test]
    fn json_round_trip_and_defaults() {
        let c = Camera::look_at([1.0, 2.0, 3.0], [0.0, 0.0, 0.0], 60.0)
            .with_depth(DepthConvention::InfiniteReversed);
        let back = Camera::from_json(&c.to_json()).unwrap();
        assert_eq!(back, c);
        assert!(c.to_json().contains("infinite_reversed"));
        let e = Camera::from_json(r#"{"eye":[0,0,0],"target":[0,0,0],"fov_y_degrees":60}"#).unwrap_err();
        assert!(e.to_string().contains("target must be different from eye"), "{e}");
        let e = Camera::from_json(r#"{"eye":[0,0,0],"target":[0,0,-1],"fovy":190}"#).unwrap_err();
        assert!(e.to_string().contains("fovy"), "{e}");
        // One schema: "fovy" as depth-file cameras spell it; the older key with a warning.
        assert!(c.to_json().contains("\"fovy\""), "{}", c.to_json());
        let (new, none) =
            Camera::from_json_with_warnings(r#"{"eye":[0,0,1],"target":[0,0,0],"fovy":50}"#).unwrap();
        assert!(none.is_empty(), "{none:?}");
        let (old, warnings) =
            Camera::from_json_with_warnings(r#"{"eye":[0,0,1],"target":[0,0,0],"fov_y_degrees":50}"#)
                .unwrap();
        assert_eq!(old, new);
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].contains("fov_y_degrees"), "{warnings:?}");
        // A depth file's keys are read past, each named.
        let (_, warnings) = Camera::from_json_with_warnings(
            r#"{"eye":[0,0,1],"target":[0,0,0],"fovy":50,"intrinsics":[1,1,1,1],"depth_scale":2}"#,
        )
        .unwrap();
        assert_eq!(
            warnings,
            ["\"intrinsics\", \"depth_scale\" ignored: a scene camera is a look-at with \"fovy\""]
        );
        assert!(matches!(Camera::from_json("{"), Err(SceneError::CameraJson(_))));
    }

    #[test]
    fn view_matrix_looks_down_minus_z() {
        let c = Camera::look_at([0.0, 1.0, 5.0], [0.0, 1.0, 0.0], 60.0);
        let p = c.view_matrix().transform_point3(DVec3::new(0.0, 1.0, 0.0));
        assert!((p - DVec3::new(0.0, 0.0, -5.0)).length() < 1e-12);
        let right = c.view_matrix().transform_point3(DVec3::new(1.0, 1.0, 5.0));
        assert!((right - DVec3::X).length() < 1e-12);
    }
}
