//! Projections and camera-space reconstruction (DESIGN.md §2, §3.1; the slides'
//! "Reconstructing Position and Normal").
//!
//! Conventions (as glam's): view space is right-handed, +X right, +Y up, the camera looks
//! down −Z so visible points have z < 0, units are metres. Window depth d is in [0, 1].
//! Images are row-major with row 0 at the top; pixel (x, y) has its centre at (x + ½, y + ½).
//! `P[r][c]` is row r, column c of the matrix that maps view space to clip space.
//!
//! All camera math is done in f64; the f32 constants the passes use are rounded once.

use glam::{DMat4, DVec3, DVec4, Mat4, Vec4};

use crate::error::ProjectionError;

/// The clip-space depth convention of a projection matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum ClipDepth {
    /// Direct3D, Vulkan, Metal and wgpu: clip z/w in [0, 1] is the window depth.
    #[default]
    ZeroToOne,
    /// OpenGL: clip z/w in [−1, 1], window depth = (z/w + 1)/2.
    NegOneToOne,
}

/// Whether a projection divides by depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ProjectionKind {
    /// w = −z: a pinhole camera.
    Perspective,
    /// w = 1: parallel rays along −Z.
    Orthographic,
}

/// OpenCV-style pinhole intrinsics (DESIGN §2): a view-space point projects to
/// `u = fx·X/(−Z) + cx`, `v = −fy·Y/(−Z) + cy`, with pixel (x, y) centred on integer (u, v).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intrinsics {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels.
    pub cx: f64,
    /// Principal point y, pixels (rows counted downward).
    pub cy: f64,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// Constants that turn window depth d into camera-space z (DESIGN §3.1).
///
/// Perspective: `z = c0 / (d·c1 + c2)`. Orthographic: `z = d·c1 + c2` (c0 is 0).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClipConstants {
    /// Numerator (perspective only).
    pub c0: f64,
    /// Scale of d.
    pub c1: f64,
    /// Offset.
    pub c2: f64,
}

/// A validated perspective or orthographic projection.
///
/// Build it from a matrix ([`Projection::from_matrix`]) or with a constructor; it yields the
/// clip constants, the position-reconstruction constants and `projScale` of DESIGN §3.1.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    matrix: DMat4,
    clip: ClipDepth,
    kind: ProjectionKind,
    reversed: bool,
}

fn param(name: &'static str, requirement: &'static str, value: f64) -> ProjectionError {
    ProjectionError::Parameter {
        name,
        requirement,
        value: value.to_string(),
    }
}

fn check_near_far(near: f64, far: f64, allow_infinite_far: bool) -> Result<(), ProjectionError> {
    if !(near.is_finite() && near > 0.0) {
        return Err(param("near", "> 0 and finite", near));
    }
    let far_ok = if allow_infinite_far {
        far == f64::INFINITY || (far.is_finite() && far > near)
    } else {
        far.is_finite() && far > near
    };
    if !far_ok {
        return Err(param("far", "> near (finite or +inf)", far));
    }
    Ok(())
}

/// Depth rows (`P[2][2]`, `P[2][3]`) of a [0, 1] perspective projection; far may be +inf.
fn perspective_depth_rows(near: f64, far: f64, reversed: bool) -> (f64, f64) {
    match (far.is_infinite(), reversed) {
        (false, false) => (far / (near - far), near * far / (near - far)),
        (false, true) => (near / (far - near), near * far / (far - near)),
        (true, false) => (-1.0, -near),
        (true, true) => (0.0, near),
    }
}

/// Builds a [0, 1] perspective matrix from its non-zero entries.
fn perspective_matrix(p00: f64, p02: f64, p11: f64, p12: f64, a: f64, b: f64) -> DMat4 {
    // glam is column-major: each DVec4 below is a column.
    DMat4::from_cols(
        DVec4::new(p00, 0.0, 0.0, 0.0),
        DVec4::new(0.0, p11, 0.0, 0.0),
        DVec4::new(p02, p12, a, -1.0),
        DVec4::new(0.0, 0.0, b, 0.0),
    )
}

impl Projection {
    /// Validates any 4×4 matrix (f64) under the given clip-depth convention.
    ///
    /// Accepts a perspective matrix (last row (0, 0, −k, 0), k > 0) or an orthographic one
    /// (last row (0, 0, 0, k), k > 0), aligned with the view axes: x and y must not mix, depth
    /// must depend on z alone, and `P[0][0]`, `P[1][1]` must be positive (row 0 of the image at the
    /// top). Off-centre principal points (`P[0][2]`, `P[1][2]`) are fine. Anything else is
    /// [`ProjectionError::NotPerspectiveOrOrthographic`].
    pub fn from_matrix_f64(matrix: DMat4, clip: ClipDepth) -> Result<Projection, ProjectionError> {
        let at = |m: &DMat4, r: usize, c: usize| m.col(c)[r];
        for r in 0..4 {
            for c in 0..4 {
                let value = at(&matrix, r, c);
                if !value.is_finite() {
                    return Err(ProjectionError::NonFinite {
                        row: r,
                        col: c,
                        value,
                    });
                }
            }
        }
        let not = |reason: String| ProjectionError::NotPerspectiveOrOrthographic { reason };
        let (p30, p31, p32, p33) = (
            at(&matrix, 3, 0),
            at(&matrix, 3, 1),
            at(&matrix, 3, 2),
            at(&matrix, 3, 3),
        );
        if p30 != 0.0 || p31 != 0.0 {
            return Err(not(format!(
                "last row must be (0, 0, -k, 0) or (0, 0, 0, k), got ({p30}, {p31}, {p32}, {p33})"
            )));
        }
        let (kind, scale) = if p32 < 0.0 && p33 == 0.0 {
            (ProjectionKind::Perspective, -p32)
        } else if p32 == 0.0 && p33 > 0.0 {
            (ProjectionKind::Orthographic, p33)
        } else {
            return Err(not(format!(
                "last row must be (0, 0, -k, 0) or (0, 0, 0, k) with k > 0, got ({p30}, {p31}, {p32}, {p33})"
            )));
        };
        // Scaling clip space by 1/k changes nothing after the divide.
        let m = matrix * (1.0 / scale);
        let e = |r, c| at(&m, r, c);
        for (r, c) in [(0, 1), (1, 0), (2, 0), (2, 1)] {
            if e(r, c) != 0.0 {
                return Err(not(format!(
                    "P[{r}][{c}] must be 0 (axis-aligned projection), got {}",
                    e(r, c)
                )));
            }
        }
        let must_be_zero: &[(usize, usize)] = match kind {
            ProjectionKind::Perspective => &[(0, 3), (1, 3)],
            ProjectionKind::Orthographic => &[(0, 2), (1, 2)],
        };
        for &(r, c) in must_be_zero {
            if e(r, c) != 0.0 {
                return Err(not(format!(
                    "P[{r}][{c}] must be 0 for this kind of projection, got {}",
                    e(r, c)
                )));
            }
        }
        if e(0, 0) <= 0.0 || e(1, 1) <= 0.0 {
            return Err(not(format!(
                "P[0][0] and P[1][1] must be > 0 (no mirrored axes), got {} and {}",
                e(0, 0),
                e(1, 1)
            )));
        }
        let (a, b) = (e(2, 2), e(2, 3));
        let reversed = match kind {
            ProjectionKind::Perspective => {
                if b == 0.0 {
                    return Err(not("P[2][3] is 0: depth does not vary with distance".into()));
                }
                b > 0.0
            }
            ProjectionKind::Orthographic => {
                if a == 0.0 {
                    return Err(not("P[2][2] is 0: depth does not vary with distance".into()));
                }
                a > 0.0
            }
        };
        Ok(Projection {
            matrix: m,
            clip,
            kind,
            reversed,
        })
    }

    /// [`Projection::from_matrix_f64`] for a glam `Mat4`.
    pub fn from_matrix(matrix: Mat4, clip: ClipDepth) -> Result<Projection, ProjectionError> {
        Projection::from_matrix_f64(matrix.as_dmat4(), clip)
    }

    fn perspective_impl(
        fovy: f64,
        aspect: f64,
        near: f64,
        far: f64,
        reversed: bool,
    ) -> Result<Projection, ProjectionError> {
        if !(fovy.is_finite() && fovy > 0.0 && fovy < std::f64::consts::PI) {
            return Err(param("vertical fov (radians)", "in (0, pi)", fovy));
        }
        if !(aspect.is_finite() && aspect > 0.0) {
            return Err(param("aspect", "> 0 and finite", aspect));
        }
        check_near_far(near, far, true)?;
        let p11 = 1.0 / (fovy / 2.0).tan();
        let (a, b) = perspective_depth_rows(near, far, reversed);
        Projection::from_matrix_f64(
            perspective_matrix(p11 / aspect, 0.0, p11, 0.0, a, b),
            ClipDepth::ZeroToOne,
        )
    }

    /// Standard perspective: vertical field of view `fovy` (radians), aspect = width/height,
    /// d = 0 at `near`, 1 at `far` (metres).
    pub fn perspective(fovy: f64, aspect: f64, near: f64, far: f64) -> Result<Projection, ProjectionError> {
        if far.is_infinite() {
            return Err(param("far", "finite (use perspective_infinite)", far));
        }
        Projection::perspective_impl(fovy, aspect, near, far, false)
    }

    /// Standard perspective with the far plane at infinity (d → 1 as z → −∞).
    pub fn perspective_infinite(fovy: f64, aspect: f64, near: f64) -> Result<Projection, ProjectionError> {
        Projection::perspective_impl(fovy, aspect, near, f64::INFINITY, false)
    }

    /// Reversed-Z perspective: d = 1 at `near`, 0 at `far`.
    pub fn perspective_reversed(
        fovy: f64,
        aspect: f64,
        near: f64,
        far: f64,
    ) -> Result<Projection, ProjectionError> {
        if far.is_infinite() {
            return Err(param("far", "finite (use perspective_infinite_reversed)", far));
        }
        Projection::perspective_impl(fovy, aspect, near, far, true)
    }

    /// Reversed-Z perspective with the far plane at infinity (d = near/−z).
    pub fn perspective_infinite_reversed(
        fovy: f64,
        aspect: f64,
        near: f64,
    ) -> Result<Projection, ProjectionError> {
        Projection::perspective_impl(fovy, aspect, near, f64::INFINITY, true)
    }

    /// Pinhole intrinsics (DESIGN §2); `far` may be `f64::INFINITY`; `reversed` selects
    /// reversed-Z depth.
    pub fn from_intrinsics(
        k: &Intrinsics,
        near: f64,
        far: f64,
        reversed: bool,
    ) -> Result<Projection, ProjectionError> {
        for (name, v) in [("fx", k.fx), ("fy", k.fy)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(param(name, "> 0 and finite", v));
            }
        }
        for (name, v) in [("cx", k.cx), ("cy", k.cy)] {
            if !v.is_finite() {
                return Err(param(name, "finite", v));
            }
        }
        if k.width == 0 || k.height == 0 {
            return Err(param("image size", "non-zero", (k.width.min(k.height)) as f64));
        }
        check_near_far(near, far, true)?;
        let (w, h) = (k.width as f64, k.height as f64);
        let (a, b) = perspective_depth_rows(near, far, reversed);
        let m = perspective_matrix(
            2.0 * k.fx / w,
            1.0 - 2.0 * (k.cx + 0.5) / w,
            2.0 * k.fy / h,
            2.0 * (k.cy + 0.5) / h - 1.0,
            a,
            b,
        );
        Projection::from_matrix_f64(m, ClipDepth::ZeroToOne)
    }

    /// Orthographic view of a box `height` metres tall and `height·aspect` wide, centred on
    /// the view axis, with d = 0 at `near` and 1 at `far` (`reversed` swaps them).
    pub fn orthographic(
        height: f64,
        aspect: f64,
        near: f64,
        far: f64,
        reversed: bool,
    ) -> Result<Projection, ProjectionError> {
        if !(height.is_finite() && height > 0.0) {
            return Err(param("height", "> 0 and finite", height));
        }
        if !(aspect.is_finite() && aspect > 0.0) {
            return Err(param("aspect", "> 0 and finite", aspect));
        }
        if !(near.is_finite() && near >= 0.0) {
            return Err(param("near", ">= 0 and finite", near));
        }
        if !(far.is_finite() && far > near) {
            return Err(param("far", "> near and finite", far));
        }
        let (a, b) = if reversed {
            (1.0 / (far - near), far / (far - near))
        } else {
            (1.0 / (near - far), near / (near - far))
        };
        let m = DMat4::from_cols(
            DVec4::new(2.0 / (height * aspect), 0.0, 0.0, 0.0),
            DVec4::new(0.0, 2.0 / height, 0.0, 0.0),
            DVec4::new(0.0, 0.0, a, 0.0),
            DVec4::new(0.0, 0.0, b, 1.0),
        );
        Projection::from_matrix_f64(m, ClipDepth::ZeroToOne)
    }

    /// The (normalised) matrix, f64.
    pub fn matrix(&self) -> DMat4 {
        self.matrix
    }

    /// The matrix rounded to f32, as a renderer would upload it.
    pub fn matrix_f32(&self) -> Mat4 {
        self.matrix.as_mat4()
    }

    /// `P[row][col]`.
    pub fn entry(&self, row: usize, col: usize) -> f64 {
        self.matrix.col(col)[row]
    }

    /// The clip-depth convention.
    pub fn clip_depth(&self) -> ClipDepth {
        self.clip
    }

    /// Perspective or orthographic.
    pub fn kind(&self) -> ProjectionKind {
        self.kind
    }

    /// True when window depth decreases with distance (reversed-Z).
    pub fn is_reversed(&self) -> bool {
        self.reversed
    }

    /// Window depth a depth buffer is cleared to where nothing was drawn: 1, or 0 reversed.
    pub fn clear_depth(&self) -> f32 {
        if self.reversed {
            0.0
        } else {
            1.0
        }
    }

    /// The clip constants of DESIGN §3.1.
    pub fn clip_constants(&self) -> ClipConstants {
        let (a, b) = (self.entry(2, 2), self.entry(2, 3));
        match (self.kind, self.clip) {
            (ProjectionKind::Perspective, ClipDepth::ZeroToOne) => ClipConstants {
                c0: -b,
                c1: 1.0,
                c2: a,
            },
            (ProjectionKind::Perspective, ClipDepth::NegOneToOne) => ClipConstants {
                c0: -b,
                c1: 2.0,
                c2: a - 1.0,
            },
            (ProjectionKind::Orthographic, ClipDepth::ZeroToOne) => ClipConstants {
                c0: 0.0,
                c1: 1.0 / a,
                c2: -b / a,
            },
            (ProjectionKind::Orthographic, ClipDepth::NegOneToOne) => ClipConstants {
                c0: 0.0,
                c1: 2.0 / a,
                c2: -(1.0 + b) / a,
            },
        }
    }

    /// Camera-space z (metres, < 0) of window depth `d`; ±inf or NaN where d maps to no
    /// finite point (the far plane of an infinite projection).
    pub fn z_from_depth(&self, d: f64) -> f64 {
        let k = self.clip_constants();
        match self.kind {
            ProjectionKind::Perspective => k.c0 / (d * k.c1 + k.c2),
            ProjectionKind::Orthographic => d * k.c1 + k.c2,
        }
    }

    /// Window depth of camera-space z (z < 0 in front of the camera).
    pub fn depth_from_z(&self, z: f64) -> f64 {
        let (a, b) = (self.entry(2, 2), self.entry(2, 3));
        let ndc = match self.kind {
            ProjectionKind::Perspective => -a - b / z,
            ProjectionKind::Orthographic => a * z + b,
        };
        match self.clip {
            ClipDepth::ZeroToOne => ndc,
            ClipDepth::NegOneToOne => (ndc + 1.0) * 0.5,
        }
    }

    /// Position-reconstruction constants `pi` of DESIGN §3.1 for a `width`×`height` image.
    ///
    /// Perspective: `x = z·(S.x·pi.x + pi.z)`, `y = z·(S.y·pi.y + pi.w)`.
    /// Orthographic: `x = S.x·pi.x + pi.z`, `y = S.y·pi.y + pi.w`.
    pub fn position_constants_f64(&self, width: u32, height: u32) -> DVec4 {
        let (w, h) = (width as f64, height as f64);
        let (p00, p11) = (self.entry(0, 0), self.entry(1, 1));
        match self.kind {
            ProjectionKind::Perspective => DVec4::new(
                -2.0 / (w * p00),
                2.0 / (h * p11),
                (1.0 - self.entry(0, 2)) / p00,
                -(1.0 + self.entry(1, 2)) / p11,
            ),
            ProjectionKind::Orthographic => DVec4::new(
                2.0 / (w * p00),
                -2.0 / (h * p11),
                (-1.0 - self.entry(0, 3)) / p00,
                (1.0 - self.entry(1, 3)) / p11,
            ),
        }
    }

    /// [`Projection::position_constants_f64`] rounded to f32.
    pub fn position_constants(&self, width: u32, height: u32) -> Vec4 {
        self.position_constants_f64(width, height).as_vec4()
    }

    /// `projScale = H·P[1][1]/2`: pixels per metre at z = −1 (perspective) or everywhere
    /// (orthographic).
    pub fn proj_scale(&self, height: u32) -> f64 {
        height as f64 * self.entry(1, 1) * 0.5
    }

    /// View-space position of the point at screen position `s` (pixels, e.g. a centre
    /// `(x + ½, y + ½)`) and camera-space z.
    pub fn view_position(&self, s: [f64; 2], z: f64, width: u32, height: u32) -> DVec3 {
        let pi = self.position_constants_f64(width, height);
        let (x, y) = (s[0] * pi.x + pi.z, s[1] * pi.y + pi.w);
        match self.kind {
            ProjectionKind::Perspective => DVec3::new(z * x, z * y, z),
            ProjectionKind::Orthographic => DVec3::new(x, y, z),
        }
    }

    /// View-space ray through screen position `s`: `(origin, direction)` with direction.z = −1,
    /// so the point at parameter t has z = origin.z − t (the origin is on the z = 0 plane).
    pub fn view_ray(&self, s: [f64; 2], width: u32, height: u32) -> (DVec3, DVec3) {
        match self.kind {
            ProjectionKind::Perspective => (DVec3::ZERO, -self.view_position(s, 1.0, width, height)),
            ProjectionKind::Orthographic => {
                let p = self.view_position(s, 0.0, width, height);
                (p, DVec3::new(0.0, 0.0, -1.0))
            }
        }
    }

    /// Screen position (pixels) and window depth of a view-space point.
    pub fn project(&self, p: DVec3, width: u32, height: u32) -> ([f64; 2], f64) {
        let clip = self.matrix * p.extend(1.0);
        let ndc = clip.truncate() / clip.w;
        let s = [
            (ndc.x + 1.0) * 0.5 * width as f64,
            (1.0 - ndc.y) * 0.5 * height as f64,
        ];
        (s, self.depth_from_z(p.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FOVY: f64 = 1.0471975511965976; // 60°

    fn all() -> Vec<(&'static str, Projection)> {
        let k = Intrinsics {
            fx: 525.0,
            fy: 520.0,
            cx: 300.5,
            cy: 250.25,
            width: 640,
            height: 480,
        };
        let gl = {
            // OpenGL's glFrustum-style matrix, near 0.1, far 100.
            let (n, f) = (0.1, 100.0);
            let t = 1.0 / (FOVY / 2.0).tan();
            DMat4::from_cols(
                DVec4::new(t / 1.5, 0.0, 0.0, 0.0),
                DVec4::new(0.0, t, 0.0, 0.0),
                DVec4::new(0.0, 0.0, (f + n) / (n - f), -1.0),
                DVec4::new(0.0, 0.0, 2.0 * f * n / (n - f), 0.0),
            )
        };
        vec![
            (
                "standard",
                Projection::perspective(FOVY, 1.5, 0.1, 100.0).unwrap(),
            ),
            (
                "reversed",
                Projection::perspective_reversed(FOVY, 1.5, 0.1, 100.0).unwrap(),
            ),
            (
                "infinite",
                Projection::perspective_infinite(FOVY, 1.5, 0.1).unwrap(),
            ),
            (
                "infinite reversed",
                Projection::perspective_infinite_reversed(FOVY, 1.5, 0.1).unwrap(),
            ),
            (
                "opengl",
                Projection::from_matrix_f64(gl, ClipDepth::NegOneToOne).unwrap(),
            ),
            (
                "intrinsics",
                Projection::from_intrinsics(&k, 0.1, 100.0, false).unwrap(),
            ),
            (
                "intrinsics reversed inf",
                Projection::from_intrinsics(&k, 0.1, f64::INFINITY, true).unwrap(),
            ),
            (
                "ortho",
                Projection::orthographic(10.0, 1.5, 0.5, 100.0, false).unwrap(),
            ),
            (
                "ortho reversed",
                Projection::orthographic(10.0, 1.5, 0.5, 100.0, true).unwrap(),
            ),
        ]
    }

    #[test]
    fn z_depth_round_trip_f64() {
        for (name, p) in all() {
            for i in 0..=200 {
                let z = -(0.1 + (100.0 - 0.1) * (i as f64 / 200.0).powi(3)).max(0.5);
                let d = p.depth_from_z(z);
                assert!((0.0..=1.0).contains(&d), "{name}: d({z}) = {d}");
                let back = p.z_from_depth(d);
                assert!(((back - z) / z).abs() <= 1e-5, "{name}: z {z} -> d {d} -> {back}");
            }
        }
    }

    #[test]
    fn near_and_far_map_to_the_ends() {
        let p = Projection::perspective(FOVY, 1.0, 0.5, 50.0).unwrap();
        assert!((p.depth_from_z(-0.5)).abs() < 1e-12);
        assert!((p.depth_from_z(-50.0) - 1.0).abs() < 1e-12);
        let r = Projection::perspective_reversed(FOVY, 1.0, 0.5, 50.0).unwrap();
        assert!((r.depth_from_z(-0.5) - 1.0).abs() < 1e-12);
        assert!(r.depth_from_z(-50.0).abs() < 1e-12);
        assert!(r.is_reversed() && !p.is_reversed());
        assert_eq!((p.clear_depth(), r.clear_depth()), (1.0, 0.0));
        // Classic closed form z = n·f / ((f − n)·d − f).
        for d in [0.0, 0.3, 0.9, 0.999] {
            let want = 0.5 * 50.0 / ((50.0 - 0.5) * d - 50.0);
            assert!((p.z_from_depth(d) - want).abs() < 1e-9 * want.abs());
        }
        let inf = Projection::perspective_infinite(FOVY, 1.0, 0.5).unwrap();
        assert!(inf.z_from_depth(1.0).is_infinite());
    }

    #[test]
    fn positions_reconstruct_projected_points() {
        for (name, p) in all() {
            let (w, h) = (640, 480);
            for pt in [
                DVec3::new(0.3, -0.2, -2.0),
                DVec3::new(-1.5, 1.1, -7.5),
                DVec3::new(0.0, 0.0, -1.0),
            ] {
                let (s, d) = p.project(pt, w, h);
                let z = p.z_from_depth(d);
                let back = p.view_position(s, z, w, h);
                assert!(
                    (back - pt).length() < 1e-6 * pt.length(),
                    "{name}: {pt} -> {s:?},{d} -> {back}"
                );
                let (o, dir) = p.view_ray(s, w, h);
                let on_ray = o + dir * (o.z - pt.z);
                assert!(
                    (on_ray - pt).length() < 1e-6 * pt.length(),
                    "{name}: ray {o} {dir}"
                );
            }
        }
    }

    #[test]
    fn intrinsics_follow_opencv() {
        let k = Intrinsics {
            fx: 500.0,
            fy: 480.0,
            cx: 100.0,
            cy: 60.0,
            width: 320,
            height: 240,
        };
        let p = Projection::from_intrinsics(&k, 0.1, 10.0, false).unwrap();
        let pt = DVec3::new(0.4, 0.25, -2.0);
        let (s, _) = p.project(pt, 320, 240);
        let u = k.fx * pt.x / -pt.z + k.cx;
        let v = -k.fy * pt.y / -pt.z + k.cy;
        // Pixel (x, y) is centred on (u, v) = (x, y): its centre is at s = u + ½.
        assert!(
            (s[0] - (u + 0.5)).abs() < 1e-9 && (s[1] - (v + 0.5)).abs() < 1e-9,
            "{s:?} vs {u},{v}"
        );
        // The principal point is where the optical axis lands.
        let (s0, _) = p.project(DVec3::new(0.0, 0.0, -3.0), 320, 240);
        assert!((s0[0] - 100.5).abs() < 1e-9 && (s0[1] - 60.5).abs() < 1e-9);
    }

    #[test]
    fn opengl_and_wgpu_conventions_give_the_same_window_depth() {
        let all = all();
        let std = all[0].1;
        let gl = all[4].1;
        for z in [-0.2, -1.0, -33.0, -99.0] {
            assert!((std.depth_from_z(z) - gl.depth_from_z(z)).abs() < 1e-9);
        }
    }

    #[test]
    fn bad_matrices_are_rejected_with_reasons() {
        let p = Projection::perspective(FOVY, 1.0, 0.1, 10.0).unwrap().matrix();
        let mut skew = p;
        skew.y_axis.x = 0.1; // P[0][1]
        let e = Projection::from_matrix_f64(skew, ClipDepth::ZeroToOne).unwrap_err();
        assert!(e.to_string().contains("P[0][1] must be 0"), "{e}");
        let mut w = p;
        w.w_axis.w = 1.0; // last row (0, 0, -1, 1)
        let e = Projection::from_matrix_f64(w, ClipDepth::ZeroToOne).unwrap_err();
        assert!(
            e.to_string().contains("neither perspective nor orthographic"),
            "{e}"
        );
        let e = Projection::from_matrix_f64(DMat4::IDENTITY * 0.0, ClipDepth::ZeroToOne).unwrap_err();
        assert!(matches!(e, ProjectionError::NotPerspectiveOrOrthographic { .. }));
        let mut nan = p;
        nan.x_axis.x = f64::NAN;
        assert!(matches!(
            Projection::from_matrix_f64(nan, ClipDepth::ZeroToOne),
            Err(ProjectionError::NonFinite { row: 0, col: 0, .. })
        ));
        let mut flipped = p;
        flipped.y_axis.y = -flipped.y_axis.y;
        assert!(Projection::from_matrix_f64(flipped, ClipDepth::ZeroToOne).is_err());
        assert!(Projection::perspective(FOVY, 1.0, 0.0, 10.0).is_err());
        assert!(Projection::perspective(FOVY, 1.0, 1.0, 0.5).is_err());
        assert!(Projection::perspective(0.0, 1.0, 0.1, 10.0).is_err());
        // A scaled matrix is the same projection.
        let scaled = Projection::from_matrix_f64(p * 3.0, ClipDepth::ZeroToOne).unwrap();
        assert!(
            (scaled.z_from_depth(0.7)
                - Projection::from_matrix_f64(p, ClipDepth::ZeroToOne)
                    .unwrap()
                    .z_from_depth(0.7))
            .abs()
                < 1e-12
        );
    }
}
