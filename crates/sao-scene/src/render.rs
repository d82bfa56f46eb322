//! Depth and normals by ray casting: one primary ray per pixel centre (DESIGN.md §2, §3.1).
//!
//! Pixel (x, y) casts the ray `Projection::view_ray((x + ½, y + ½), w, h)` (view space, its
//! direction has z = −1, so the hit at parameter t has camera-space z = origin.z − t),
//! carried to world space by the inverse view matrix. Only hits between the near and far
//! planes count (as a rasteriser clips); each is written as window depth
//! `Projection::depth_from_z(z)` in the projection's own convention (standard, reversed,
//! infinite or orthographic), and a miss as `Projection::clear_depth()`. The normal is the
//! hit triangle's geometric normal in view space, turned to face the camera: the true
//! surface normal, not one reconstructed from depth.

use glam::{DMat4, DVec3, Vec3};
use rayon::prelude::*;

use crate::camera::View;
use crate::tracer::Tracer;

/// What a primary ray found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PrimaryHit {
    /// Camera-space z of the hit, metres (< 0).
    pub z: f64,
    /// World-space hit position.
    pub world_position: Vec3,
    /// Unit world-space geometric normal, facing the camera.
    pub world_normal: Vec3,
    /// Unit view-space normal, facing the camera.
    pub view_normal: Vec3,
    /// Index of the triangle hit, in [`crate::Scene::triangles`].
    pub triangle: u32,
}

/// Per-view constants for casting primary rays.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PrimaryRays {
    view: View,
    inverse: DMat4,
    t_near: f64,
    t_far: f64,
}

impl PrimaryRays {
    pub(crate) fn new(view: &View) -> PrimaryRays {
        let p = &view.projection;
        let (d_near, d_far) = if p.is_reversed() { (1.0, 0.0) } else { (0.0, 1.0) };
        let z_near = p.z_from_depth(d_near);
        let z_far = p.z_from_depth(d_far);
        // The ray origin is on the z = 0 plane and z falls by one per unit of t.
        let t_near = if z_near.is_finite() {
            (-z_near).max(0.0)
        } else {
            0.0
        };
        let t_far = if z_far.is_finite() && -z_far > t_near {
            -z_far
        } else {
            f64::INFINITY
        };
        PrimaryRays {
            view: *view,
            inverse: view.view.inverse(),
            t_near,
            t_far,
        }
    }

    /// Casts the ray through screen position `s` (pixels; a centre is `(x + ½, y + ½)`).
    #[inline]
    pub(crate) fn cast(&self, tracer: &Tracer, s: [f64; 2]) -> Option<PrimaryHit> {
        let v = &self.view;
        let (origin, dir) = v.projection.view_ray(s, v.width, v.height);
        let world_origin = self.inverse.transform_point3(origin);
        let world_dir = self.inverse.transform_vector3(dir);
        let hit = tracer.closest_hit(
            world_origin.as_vec3(),
            world_dir.as_vec3(),
            self.t_near as f32,
            self.t_far.min(f32::MAX as f64) as f32,
        )?;
        let t = hit.t as f64;
        let z = origin.z - t;
        let mut n = hit.normal;
        if n.dot(world_dir.as_vec3()) > 0.0 {
            n = -n;
        }
        let view_normal = v
            .view
            .transform_vector3(n.as_dvec3())
            .normalize_or_zero()
            .as_vec3();
        Some(PrimaryHit {
            z,
            world_position: (world_origin + world_dir * t).as_vec3(),
            world_normal: n,
            view_normal,
            triangle: hit.triangle,
        })
    }
}

/// Casts the primary ray through screen position `s` (pixels) of `view`: a single-pixel
/// version of [`render()`], for probes and tests.
pub fn cast_primary(tracer: &Tracer, view: &View, s: [f64; 2]) -> Option<PrimaryHit> {
    PrimaryRays::new(view).cast(tracer, s)
}

/// A ray-cast frame: window depth, view-space normals, linear depth.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// Window depth per pixel, row-major, in the projection's convention; background holds
    /// `Projection::clear_depth()`. Feed it to `sao` as [`sao::DepthFormat::Window`].
    pub depth: Vec<f32>,
    /// Unit view-space normal per pixel, facing the camera; `[0, 0, 0]` for background.
    pub normals: Vec<[f32; 3]>,
    /// Linear depth −z per pixel, metres; 0 for background (as [`sao::DepthFormat::Linear`]
    /// reads it).
    pub linear_depth: Vec<f32>,
    /// The scene triangle each pixel shows; `u32::MAX` for background.
    pub triangle: Vec<u32>,
}

impl Frame {
    /// The window depth as a `sao` depth image.
    pub fn depth_image(&self) -> sao::DepthImage<'_> {
        sao::DepthImage {
            data: &self.depth,
            width: self.width as usize,
            height: self.height as usize,
            format: sao::DepthFormat::Window,
        }
    }

    /// True where pixel `i` (row-major index) shows a surface.
    pub fn is_surface(&self, i: usize) -> bool {
        self.triangle.get(i).is_some_and(|&t| t != u32::MAX)
    }

    /// Mask of the pixels that show a surface (true) rather than background.
    pub fn surface_mask(&self) -> Vec<bool> {
        self.triangle.iter().map(|&t| t != u32::MAX).collect()
    }
}

/// Ray-casts `view`: one primary ray per pixel centre, in parallel (rayon).
///
/// ```
/// use sao_scene::{render, Scene, Tracer};
/// let (scene, camera) = Scene::builtin();
/// let tracer = Tracer::new(&scene);
/// let frame = render(&tracer, &camera.view(64, 36)?);
/// assert_eq!(frame.depth.len(), 64 * 36);
/// # Ok::<(), sao_scene::SceneError>(())
/// ```
pub fn render(tracer: &Tracer, view: &View) -> Frame {
    let rays = PrimaryRays::new(view);
    let (w, h) = (view.width as usize, view.height as usize);
    let clear = view.projection.clear_depth();
    // Rays are cast in 16×16 tiles (neighbouring rays traverse the same nodes, which stay in
    // cache), a band of 16 rows per task.
    const TILE: usize = 16;
    let bands: Vec<Frame> = (0..h.div_ceil(TILE))
        .into_par_iter()
        .map(|band| {
            let y0 = band * TILE;
            let rows = TILE.min(h - y0);
            let n = rows * w;
            let mut f = Frame {
                width: view.width,
                height: rows as u32,
                depth: vec![clear; n],
                normals: vec![[0.0f32; 3]; n],
                linear_depth: vec![0.0f32; n],
                triangle: vec![u32::MAX; n],
            };
            for x0 in (0..w).step_by(TILE) {
                for dy in 0..rows {
                    for x in x0..(x0 + TILE).min(w) {
                        let s = [x as f64 + 0.5, (y0 + dy) as f64 + 0.5];
                        if let Some(hit) = rays.cast(tracer, s) {
                            let i = dy * w + x;
                            f.depth[i] = view.projection.depth_from_z(hit.z) as f32;
                            f.normals[i] = hit.view_normal.to_array();
                            f.linear_depth[i] = (-hit.z) as f32;
                            f.triangle[i] = hit.triangle;
                        }
                    }
                }
            }
            f
        })
        .collect();
    let mut frame = Frame {
        width: view.width,
        height: view.height,
        depth: Vec::with_capacity(w * h),
        normals: Vec::with_capacity(w * h),
        linear_depth: Vec::with_capacity(w * h),
        triangle: Vec::with_capacity(w * h),
    };
    for band in bands {
        frame.depth.extend(band.depth);
        frame.normals.extend(band.normals);
        frame.linear_depth.extend(band.linear_depth);
        frame.triangle.extend(band.triangle);
    }
    frame
}

/// Camera-space position of a hit at camera-space `z` through screen position `s`
/// (convenience for callers that work from a [`Frame`]).
pub fn view_position(view: &View, s: [f64; 2], z: f64) -> DVec3 {
    view.projection.view_position(s, z, view.width, view.height)
}
