//! Temporal accumulation ([`crate::Settings::temporal`]): the last pass, after the blur (or
//! the upsample), blends each frame into a reprojected history, as G3D's temporal filter
//! and every engine's TAA do.
//!
//! Each frame turns the whole spiral by [`FRAME_ROTATION_TURNS`] more (the golden angle), so
//! that N frames see N·s different taps. A pixel's camera-space position C (from this
//! frame's z) goes through the previous frame's view and projection to the history's screen
//! position; the four nearest history texels count with their bilinear weights where their
//! z is within [`crate::Settings::temporal_depth_tolerance`] of the reprojected z (anything
//! else is a disocclusion), and where none counts, or the position is off screen or behind
//! the previous camera, the history is rejected. A still camera (the same view and
//! projection as the history's, no motion vectors: [`TEMPORAL_FLAG_STILL`]) reads each
//! pixel's own texel and tests it against its own z. With n frames of history the new frame's
//! weight is `max(1/(n + 1), temporal_floor)`: a plain mean until the floor, an exponential
//! moving average after it.
//!
//! The history is one [`HistoryTexel`] per pixel: the accumulated visibility as 16-bit
//! fixed point, the pixel's frame count and its camera-space z. The blend reads the frame's
//! 8-bit visibility (what the GPU's blur writes), and the arithmetic is plain f32 with no
//! fused operations, so that a GPU that does not fuse gets the same bits. One
//! implementation serves every instruction set.

use bytemuck::{Pod, Zeroable};
use glam::{DMat4, DVec4, Mat4};
use rayon::prelude::*;

use crate::camera::Projection;
use crate::constants::{BACKGROUND_Z, FRAME_ROTATION_TURNS, TEMPORAL_MAX_FRAMES};
use crate::error::FrameError;
use crate::isa::Isa;
use crate::kernels::accumulate_row_fast;
use crate::key::{pack_visibility, round_unit_range, unpack_visibility};
use crate::settings::Settings;
use crate::uniforms::SaoUniforms;

/// Bit of [`TemporalUniforms::flags`]: the history holds an earlier frame of this size.
pub const TEMPORAL_FLAG_HISTORY: u32 = 1;
/// Bit of [`TemporalUniforms::flags`]: the caller's motion vectors give the history position.
pub const TEMPORAL_FLAG_MOTION: u32 = 2;
/// Bit of [`TemporalUniforms::flags`]: a still camera, the history seen through this frame's
/// own view and projection and no motion vectors given: each pixel reads its own history
/// texel (the reprojection is the identity, which its rounding would only blur by ~10⁻⁴ of
/// a texel) and tests it against its own z, one texel instead of four.
pub const TEMPORAL_FLAG_STILL: u32 = 4;

/// History texels whose bilinear weights sum to less than this are rejected: the reprojected
/// point lies almost wholly on texels of another surface.
pub const MIN_HISTORY_WEIGHT: f32 = 0.01;

/// The spiral's turn in frame `index` as a 32-bit fraction of a turn
/// ([`SaoUniforms::frame_turns`]).
pub fn frame_turns(index: u32) -> u32 {
    index.wrapping_mul(FRAME_ROTATION_TURNS)
}

/// This frame's view matrix and spiral turn ([`SaoUniforms::frame_turns`]): the frame's own,
/// or for a still camera (no frame) the previous frame's view (the identity before the first)
/// and the turn of `frames_so_far`. The CPU context and `sao-wgpu`'s pass both use it.
pub fn frame_view(
    frame: Option<&Frame<'_>>,
    previous_view: Option<DMat4>,
    frames_so_far: u32,
) -> (DMat4, u32) {
    match frame {
        Some(f) => (f.view.as_dmat4(), frame_turns(f.index)),
        None => (
            previous_view.unwrap_or(DMat4::IDENTITY),
            frame_turns(frames_so_far),
        ),
    }
}

/// One frame of a sequence, for temporal accumulation ([`crate::Sao::compute_frame`]).
#[derive(Debug, Clone, Copy)]
pub struct Frame<'a> {
    /// This frame's view matrix (world → camera space, glam's right-handed convention). The
    /// context keeps it, with the projection, to reproject the next frame.
    pub view: Mat4,
    /// The frame number: it picks the spiral's turn ([`frame_turns`]). Consecutive numbers
    /// spread the turns best.
    pub index: u32,
    /// Optional screen-space motion, one `[dx, dy]` per pixel, row-major: this frame's
    /// position of the pixel's surface point minus its position in the previous frame, in
    /// pixels (x right, y down). Give it for moving objects; without it only the camera's
    /// motion is reprojected. The depth test still expects the z that the camera's motion
    /// alone gives, so history of objects that move in depth is rejected rather than
    /// smeared.
    pub motion: Option<&'a [[f32; 2]]>,
    /// Drop the history before this frame (a camera cut).
    pub reset: bool,
}

impl Frame<'_> {
    /// A frame seen through `view`, numbered `index`, with no motion vectors and no reset.
    pub fn new(view: Mat4, index: u32) -> Frame<'static> {
        Frame {
            view,
            index,
            motion: None,
            reset: false,
        }
    }

    /// Checks the view matrix and the motion vectors of a `width`×`height` frame.
    pub fn validate(&self, width: usize, height: usize) -> Result<(), FrameError> {
        if let Some(i) = self.view.to_cols_array().iter().position(|v| !v.is_finite()) {
            return Err(FrameError::NonFiniteView {
                row: i % 4,
                col: i / 4,
            });
        }
        if self.view.determinant().abs() < 1e-12 {
            return Err(FrameError::SingularView);
        }
        if let Some(motion) = self.motion {
            if motion.len() != width * height {
                return Err(FrameError::MotionSize {
                    width,
                    height,
                    actual: motion.len(),
                });
            }
            if let Some(i) = motion
                .iter()
                .position(|m| !(m[0].is_finite() && m[1].is_finite()))
            {
                return Err(FrameError::NonFiniteMotion {
                    x: i % width,
                    y: i / width,
                });
            }
        }
        Ok(())
    }
}

/// One pixel of the history, as the GPU stores it (an `rg32uint` texel).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Pod, Zeroable)]
pub struct HistoryTexel {
    /// The accumulated visibility as 16-bit fixed point in the low half, the frames it holds
    /// (0 = none) in the high half.
    pub packed: u32,
    /// The pixel's camera-space z, as f32 bits.
    pub z_bits: u32,
}

const _: () = assert!(std::mem::size_of::<HistoryTexel>() == 8);

impl HistoryTexel {
    /// A texel holding `frames` frames of accumulated `visibility` at camera-space `z`.
    pub fn new(visibility: f32, frames: u32, z: f32) -> HistoryTexel {
        let v = round_unit_range(visibility.clamp(0.0, 1.0) * 65535.0);
        HistoryTexel {
            packed: v | (frames.min(TEMPORAL_MAX_FRAMES) << 16),
            z_bits: z.to_bits(),
        }
    }

    /// The accumulated visibility.
    pub fn visibility(&self) -> f32 {
        (self.packed & 0xFFFF) as f32 / 65535.0
    }

    /// Frames accumulated here (0: no history).
    pub fn frames(&self) -> u32 {
        self.packed >> 16
    }

    /// Camera-space z of the pixel when it was stored.
    pub fn z(&self) -> f32 {
        f32::from_bits(self.z_bits)
    }
}

/// What the accumulation pass needs besides its images, as a `#[repr(C)]` block a GPU can
/// take verbatim (96 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct TemporalUniforms {
    /// Rows applied to a pixel's camera-space (x, y, z, 1): the previous frame's screen x·w,
    /// screen y·w (pixels), clip w, and camera-space z.
    pub reprojection: [[f32; 4]; 4],
    /// Image width and height in pixels.
    pub size: [u32; 2],
    /// [`Settings::temporal_floor`].
    pub floor: f32,
    /// [`Settings::temporal_depth_tolerance`].
    pub depth_tolerance: f32,
    /// `TEMPORAL_FLAG_*` bits.
    pub flags: u32,
    /// Padding to a multiple of 16 bytes.
    pub _pad: [u32; 3],
}

const _: () = assert!(std::mem::size_of::<TemporalUniforms>() == 96);

impl TemporalUniforms {
    /// The block for a `width`×`height` frame seen through `view` and `projection` whose
    /// history was seen through `previous_view` and `previous_projection` (all view matrices
    /// world → camera). `history` says whether there is one; `motion` whether the caller's
    /// motion vectors replace the reprojected screen position. Derived in f64, rounded once.
    /// The same view and projection with no motion vectors is a still camera
    /// ([`TEMPORAL_FLAG_STILL`]).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        settings: &Settings,
        (view, projection): (DMat4, &Projection),
        previous_view: DMat4,
        previous_projection: &Projection,
        width: u32,
        height: u32,
        history: bool,
        motion: bool,
    ) -> TemporalUniforms {
        let relative = previous_view * view.inverse();
        let clip = previous_projection.matrix() * relative;
        let (w, h) = (width as f64 * 0.5, height as f64 * 0.5);
        let rows: [DVec4; 4] = [
            (clip.row(0) + clip.row(3)) * w,
            (clip.row(3) - clip.row(1)) * h,
            clip.row(3),
            relative.row(2),
        ];
        let mut flags = 0;
        if history {
            flags |= TEMPORAL_FLAG_HISTORY;
        }
        if motion {
            flags |= TEMPORAL_FLAG_MOTION;
        } else if history && view == previous_view && projection == previous_projection {
            flags |= TEMPORAL_FLAG_STILL;
        }
        TemporalUniforms {
            reprojection: rows.map(|r| r.as_vec4().to_array()),
            size: [width, height],
            floor: settings.temporal_floor,
            depth_tolerance: settings.temporal_depth_tolerance,
            flags,
            _pad: [0; 3],
        }
    }
}

#[inline(always)]
fn dot(r: &[f32; 4], c: [f32; 3]) -> f32 {
    r[0] * c[0] + r[1] * c[1] + r[2] * c[2] + r[3]
}

/// The accumulated visibility of pixel (x, y) and its new history texel, from its 8-bit
/// visibility `current` this frame, its camera-space z, its motion (if the caller gave it)
/// and the previous history.
#[inline(always)]
pub(crate) fn accumulate_pixel(
    u: &SaoUniforms,
    t: &TemporalUniforms,
    history: &[HistoryTexel],
    (x, y): (usize, usize),
    z: f32,
    current: u8,
    motion: [f32; 2],
) -> (f32, HistoryTexel) {
    let current = unpack_visibility(current);
    if z <= BACKGROUND_Z {
        return (current, HistoryTexel::new(current, 0, z));
    }
    let (w, h) = (t.size[0] as usize, t.size[1] as usize);
    let (sx, sy) = (x as f32 + 0.5, y as f32 + 0.5);
    let c = u.position(sx, sy, z);
    let r = &t.reprojection;
    let expected_z = dot(&r[3], c);
    let (mut sum, mut total, mut frames) = (0.0f32, 0.0f32, TEMPORAL_MAX_FRAMES);
    if t.flags & TEMPORAL_FLAG_STILL != 0 {
        // The pixel's own texel, weight 1, against its own z.
        let texel = history[y * w + x];
        let rejected = texel.frames() == 0 || (texel.z() - z).abs() > t.depth_tolerance * z.abs();
        if !rejected {
            sum = (texel.packed & 0xFFFF) as f32;
            total = 1.0;
            frames = texel.frames();
        }
    } else if t.flags & TEMPORAL_FLAG_HISTORY != 0 {
        let clip_w = dot(&r[2], c);
        let (px, py) = if t.flags & TEMPORAL_FLAG_MOTION != 0 {
            (sx - motion[0], sy - motion[1])
        } else {
            (dot(&r[0], c) / clip_w, dot(&r[1], c) / clip_w)
        };
        let on_screen = clip_w > 0.0 && px >= 0.0 && px <= w as f32 && py >= 0.0 && py <= h as f32;
        if on_screen {
            // px, py ≥ 0, so fx, fy ≥ −½ and their floor is −1 or the truncation.
            let (fx, fy) = (px - 0.5, py - 0.5);
            let x0 = if fx < 0.0 { -1 } else { fx as i32 };
            let y0 = if fy < 0.0 { -1 } else { fy as i32 };
            let (ax, ay) = (fx - x0 as f32, fy - y0 as f32);
            let limit = t.depth_tolerance * expected_z.abs();
            for (dx, dy, weight) in [
                (0, 0, (1.0 - ax) * (1.0 - ay)),
                (1, 0, ax * (1.0 - ay)),
                (0, 1, (1.0 - ax) * ay),
                (1, 1, ax * ay),
            ] {
                let (tx, ty) = (x0 + dx, y0 + dy);
                if weight <= 0.0 || tx < 0 || ty < 0 || tx as usize >= w || ty as usize >= h {
                    continue;
                }
                let texel = history[ty as usize * w + tx as usize];
                if texel.frames() == 0 || (texel.z() - expected_z).abs() > limit {
                    continue;
                }
                // In 16-bit steps: one division by 65535 at the end rather than one per tap.
                sum += weight * (texel.packed & 0xFFFF) as f32;
                total += weight;
                frames = frames.min(texel.frames());
            }
        }
    }
    let (previous, frames) = if total >= MIN_HISTORY_WEIGHT {
        (sum / (total * 65535.0), frames)
    } else {
        (current, 0)
    };
    let frames = (frames + 1).min(TEMPORAL_MAX_FRAMES);
    let alpha = (1.0 / frames as f32).max(t.floor);
    // Σ w·v / (Σ w·65535) rounds a ulp over 1 at some positions between texels of a history
    // that is all 1: the result stays a visibility.
    let v = (previous + (current - previous) * alpha).min(1.0);
    (v, HistoryTexel::new(v, frames, z))
}

/// Row `y` of the accumulation from column `from` on, pixel by pixel: `z` and `motion` are the
/// row's, `row_u8` holds the frame's 8-bit visibility on entry. The reference path runs it as
/// it is, the kernels for the columns their vectors leave.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn accumulate_row(
    u: &SaoUniforms,
    t: &TemporalUniforms,
    history: &[HistoryTexel],
    motion: Option<&[[f32; 2]]>,
    z: &[f32],
    (from, y): (usize, usize),
    row: &mut [f32],
    row_u8: &mut [u8],
    row_next: &mut [HistoryTexel],
) {
    for x in from..row.len() {
        let m = motion.map_or([0.0; 2], |m| m[x]);
        let (v, texel) = accumulate_pixel(u, t, history, (x, y), z[x], row_u8[x], m);
        row[x] = v;
        row_u8[x] = pack_visibility(v);
        row_next[x] = texel;
    }
}

/// The accumulation pass over the whole image on the scalar reference path. `visibility_u8`
/// holds this frame's 8-bit visibility on entry and the accumulated one on return, `out` gets
/// it as f32 and `next` the new history, from the camera-space z `z`, optional motion vectors
/// and the previous `history` (all `width·height`, row-major; `u` is the full-size uniforms).
#[allow(clippy::too_many_arguments)]
pub fn accumulate(
    u: &SaoUniforms,
    t: &TemporalUniforms,
    z: &[f32],
    motion: Option<&[[f32; 2]]>,
    history: &[HistoryTexel],
    out: &mut [f32],
    visibility_u8: &mut [u8],
    next: &mut [HistoryTexel],
) {
    accumulate_with(Isa::REFERENCE, u, t, z, motion, history, out, visibility_u8, next);
}

/// [`accumulate`] with the kernels of `isa` (every choice gives the same bits).
#[allow(clippy::too_many_arguments)]
pub fn accumulate_with(
    isa: Isa,
    u: &SaoUniforms,
    t: &TemporalUniforms,
    z: &[f32],
    motion: Option<&[[f32; 2]]>,
    history: &[HistoryTexel],
    out: &mut [f32],
    visibility_u8: &mut [u8],
    next: &mut [HistoryTexel],
) {
    let (w, h) = (t.size[0] as usize, t.size[1] as usize);
    for (name, len) in [
        ("z", z.len()),
        ("history", history.len()),
        ("out", out.len()),
        ("visibility_u8", visibility_u8.len()),
        ("next", next.len()),
        ("motion", motion.map_or(w * h, <[_]>::len)),
    ] {
        assert_eq!(len, w * h, "{name} must hold one value per pixel");
    }
    out.par_chunks_mut(w)
        .zip(visibility_u8.par_chunks_mut(w))
        .zip(next.par_chunks_mut(w))
        .enumerate()
        .for_each(|(y, ((row, row_u8), row_next))| {
            let zr = &z[y * w..(y + 1) * w];
            let mr = motion.map(|m| &m[y * w..(y + 1) * w]);
            if isa == Isa::REFERENCE {
                accumulate_row(u, t, history, mr, zr, (0, y), row, row_u8, row_next);
            } else {
                accumulate_row_fast(isa, u, t, history, mr, zr, y, row, row_u8, row_next);
            }
        });
}
