//! The bilateral blur of one pixel (DESIGN.md §3.4; the reference's `SAO_blur.pix`): the
//! scalar reference that [`crate::blur`] runs per pixel and the kernels run at the image's
//! edges, and the tap weight the kernels share. The sums' form is explained in
//! [`crate::blur`].

use crate::constants::{BLUR_GAUSSIAN, BLUR_WEIGHT_EPSILON, BLUR_WEIGHT_FLOOR};
use crate::key::{is_background_key, unpack_visibility};
use crate::uniforms::SaoUniforms;

/// The direction a blur pass runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Axis {
    /// Along rows (pass 4).
    Horizontal,
    /// Along columns (pass 5).
    Vertical,
}

/// The weight of blur tap r (|r| = `distance` taps from the centre) before the edge test:
/// `g[0]` alone for the centre, as the reference's `SAO_blur.pix` starts its total at
/// `gaussian[0]`, and `0.3 + g[|r|]` for the others (DESIGN §3.4).
#[inline(always)]
pub(crate) fn tap_weight(distance: usize) -> f32 {
    if distance == 0 {
        BLUR_GAUSSIAN[0]
    } else {
        BLUR_WEIGHT_FLOOR + BLUR_GAUSSIAN[distance]
    }
}

/// The blurred visibility of pixel (x, y): f32 in [0, 1], before 8-bit rounding. Inlined, so
/// that the fast path's edge pixels get FMA instructions in its `#[target_feature]` wrappers.
#[inline(always)]
pub(crate) fn blur_pixel(
    u: &SaoUniforms,
    visibility: &[u8],
    keys: &[u16],
    axis: Axis,
    x: usize,
    y: usize,
) -> f32 {
    let (w, h) = (u.width(), u.height());
    let i = y * w + x;
    let key = keys[i];
    let centre = unpack_visibility(visibility[i]);
    if is_background_key(key) || u.blur_radius == 0 {
        return centre;
    }
    let key_c = key as f32;
    let edge = u.blur_edge_per_key;
    let radius = u.blur_radius as i64;
    let stride = u.blur_stride as i64;
    let (pos, len) = match axis {
        Axis::Horizontal => (x as i64, w as i64),
        Axis::Vertical => (y as i64, h as i64),
    };
    let mut sum = 0.0f32;
    let mut total = 0.0f32;
    for r in -radius..=radius {
        let t = (pos + r * stride).clamp(0, len - 1) as usize;
        let j = match axis {
            Axis::Horizontal => y * w + t,
            Axis::Vertical => t * w + x,
        };
        // 1 − edge·|ΔK| and the weighted sum as fused multiply-adds.
        let keep = (-edge).mul_add((keys[j] as f32 - key_c).abs(), 1.0).max(0.0);
        let weight = tap_weight(r.unsigned_abs() as usize) * keep;
        sum = weight.mul_add(visibility[j] as f32, sum);
        total += weight;
    }
    // One division: the 8-bit scale joins the weights' total.
    sum / ((total + BLUR_WEIGHT_EPSILON) * 255.0)
}
