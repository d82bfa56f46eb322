//! Pass 1, camera-space z (DESIGN.md §3.1; the reference's `reconstructCSZ`).
//!
//! Turns a depth image into level 0 of the z pyramid: one f32 camera-space z per pixel
//! (metres, < 0), with [`BACKGROUND_Z`] where nothing was measured or drawn. Values are
//! checked on the way; the first bad pixel in row-major order is reported.

use rayon::prelude::*;

use crate::constants::BACKGROUND_Z;
use crate::depth::{DepthFormat, DepthImage};
use crate::error::DepthError;
use crate::isa::Isa;
use crate::kernels::csz_row_fast;
use crate::uniforms::SaoUniforms;

/// Camera-space z of one window-depth value (f32, as the shader computes it).
#[inline(always)]
pub fn z_from_window_depth(u: &SaoUniforms, d: f32) -> f32 {
    let [c0, c1, c2, _] = u.clip_info;
    if u.is_orthographic() {
        d * c1 + c2
    } else {
        c0 / (d * c1 + c2)
    }
}

/// Level-0 z of one input value at pixel (x, y), or the error that value deserves.
///
/// Background (the clear depth, 0/NaN for linear inputs, a non-finite or non-negative z, or
/// anything farther than [`BACKGROUND_Z`]) becomes [`BACKGROUND_Z`].
#[inline]
pub fn csz_value(
    u: &SaoUniforms,
    format: DepthFormat,
    value: f32,
    x: usize,
    y: usize,
) -> Result<f32, DepthError> {
    let z = match format {
        DepthFormat::Window => {
            if !(0.0..=1.0).contains(&value) {
                return Err(DepthError::WindowDepthOutOfRange { x, y, value });
            }
            if value == u.clip_info[3] {
                return Ok(BACKGROUND_Z);
            }
            z_from_window_depth(u, value)
        }
        DepthFormat::Linear | DepthFormat::Distance => {
            if value.is_nan() || value == 0.0 {
                return Ok(BACKGROUND_Z);
            }
            let name = format.name();
            if value < 0.0 {
                return Err(DepthError::Negative {
                    format: name,
                    x,
                    y,
                    value,
                });
            }
            if value.is_infinite() {
                return Err(DepthError::Infinite { format: name, x, y });
            }
            if format == DepthFormat::Distance && !u.is_orthographic() {
                // z = −t / √(1 + a² + b²), (a, b) the ray's slope at the pixel centre.
                let pi = u.proj_info;
                let a = (x as f32 + 0.5) * pi[0] + pi[2];
                let b = (y as f32 + 0.5) * pi[1] + pi[3];
                -value / (1.0 + a * a + b * b).sqrt()
            } else {
                -value
            }
        }
    };
    if !z.is_finite() || z >= 0.0 || z <= BACKGROUND_Z {
        return Ok(BACKGROUND_Z);
    }
    Ok(z)
}

/// Writes camera-space z of `depth` into `out` (`width·height` values), in parallel by rows,
/// with the scalar reference path.
///
/// `u` must have been made for this image's size and format.
pub fn reconstruct(depth: &DepthImage<'_>, u: &SaoUniforms, out: &mut [f32]) -> Result<(), DepthError> {
    reconstruct_with(Isa::REFERENCE, depth, u, out)
}

/// [`reconstruct`] with the kernels of `isa` (every choice gives the same bits and errors).
pub fn reconstruct_with(
    isa: Isa,
    depth: &DepthImage<'_>,
    u: &SaoUniforms,
    out: &mut [f32],
) -> Result<(), DepthError> {
    depth.check_size()?;
    let w = depth.width;
    assert_eq!(
        out.len(),
        depth.data.len(),
        "csz output must match the depth image"
    );
    assert_eq!(
        (u.width(), u.height()),
        (depth.width, depth.height),
        "uniforms made for another size"
    );
    let first_error = out
        .par_chunks_mut(w)
        .zip(depth.data.par_chunks(w))
        .enumerate()
        .map(|(y, (dst, src))| {
            if isa != Isa::REFERENCE {
                let mut ok = false;
                csz_row_fast(isa, u, depth.format, y, src, dst, &mut ok);
                if ok {
                    return None;
                }
            }
            for (x, (o, &v)) in dst.iter_mut().zip(src).enumerate() {
                match csz_value(u, depth.format, v, x, y) {
                    Ok(z) => *o = z,
                    Err(e) => return Some(e),
                }
            }
            None
        })
        .find_first(|e| e.is_some());
    match first_error {
        Some(Some(e)) => Err(e),
        _ => Ok(()),
    }
}
