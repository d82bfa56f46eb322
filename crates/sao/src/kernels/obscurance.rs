//! The obscurance pass's lane kernels (DESIGN.md §3.3): one quad row in blocks of L pixels
//! by two rows, each pixel with the operations of [`crate::pixel::obscurance`]'s
//! `quad_visibility` lane-wise (positions, fine derivatives, normals, disk, rotation, taps,
//! quad filter) and its store; the row's tail and the pixels near the image's edges go
//! through the scalar functions themselves; [`super::avx2`] and [`super::avx512`] take the
//! whole block (the horizon estimator's, only its taps).

use crate::constants::{BACKGROUND_Z, KEY_MAX, MAX_DISK_RADIUS, QUAD_FILTER_MAX_DZ};
use crate::key::{pack_key, pack_visibility};
use crate::pixel::obscurance::{
    cos_sin_turns, falloff_kernel, mip_level, pixel_turns, quads_from, store_pixel, tap_dots, tap_offset,
    SpiralTap,
};
use crate::pixel::pyramid::{source_by_rule, ZPyramid};
use crate::uniforms::{SaoUniforms, FLAG_QUAD_FILTER, FLAG_USE_MIP};

use crate::constants::MAX_SLICES;
use crate::pixel::horizon::{
    arm_direction, horizon_candidate, raise, slice_frame, slice_integrals, view_vector, visibility_from,
    SliceFrame, MAX_ARMS,
};

use super::{Levels, TapLanes, TapOutput, HORIZON};

#[cfg(target_arch = "x86_64")]
use super::{avx2, avx512, AVX2, AVX512};

/// Σ falloff over the taps per lane in `[0]`, or with [`HORIZON`] each arm's highest
/// horizon: [`crate::pixel::obscurance::pixel_visibility`]'s loop.
#[inline(always)]
fn tap_sums<const L: usize, const FALLOFF: u32>(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    levels: &Levels,
    p: &TapLanes<L>,
) -> TapOutput<L> {
    let use_mip = u.flags & FLAG_USE_MIP != 0;
    let all = zs.all_levels();
    let sources = zs.sources();
    let arms = (u.arms as usize).max(1);
    let mut out = [[0.0f32; L]; MAX_ARMS];
    for (i, t) in taps.iter().enumerate() {
        let acc = &mut out[if FALLOFF == HORIZON { i % arms } else { 0 }];
        for l in 0..L {
            let (dc, ds) = (p.disk_cos[l], p.disk_sin[l]);
            let px = p.x + l as i32 + tap_offset(t.x * dc - t.y * ds);
            let py = p.y + tap_offset(t.y * dc + t.x * ds);
            let ss_r = t.alpha * p.disk[l];
            let m = if use_mip { mip_level(ss_r) } else { 0 };
            let lw = levels.width[m];
            let mx = (px >> m).clamp(0, levels.last_x[m]);
            let my = (py >> m).clamp(0, levels.last_y[m]);
            let idx = levels.offset[m] as usize + (my * lw + mx) as usize;
            let zq = all[idx];
            let (sx, sy) = if m == 0 {
                (mx, my)
            } else if levels.rule {
                source_by_rule(m, mx, my)
            } else {
                let packed = sources[idx - levels.sources_base as usize];
                ((packed & 0xFFFF) as i32, (packed >> 16) as i32)
            };
            let c = [p.c[0][l], p.c[1][l], p.c[2][l]];
            let v = u.tap_vector(sx as f32 + 0.5, sy as f32 + 0.5, zq, c);
            let (vv, vn_b) = tap_dots(u, v, [p.n[0][l], p.n[1][l], p.n[2][l]]);
            if FALLOFF == HORIZON {
                acc[l] = raise(acc[l], horizon_candidate(u, vv, vn_b));
            } else {
                let (a, b) = falloff_kernel::<FALLOFF>(u, vv, vn_b);
                acc[l] = a.mul_add(b, acc[l]);
            }
        }
    }
    out
}

/// The horizon estimator's slice frames of a block, per slice and lane, as lane arrays of
/// each field (so that the lane loops vectorise).
struct SliceLanes<const L: usize> {
    len: [[f32; L]; MAX_SLICES as usize],
    inv_len_sq: [[f32; L]; MAX_SLICES as usize],
    cos: [[f32; L]; MAX_SLICES as usize],
    sin: [[f32; L]; MAX_SLICES as usize],
}

impl<const L: usize> SliceLanes<L> {
    /// [`crate::pixel::horizon::pixel_visibility`]'s first loop, lane-wise.
    #[inline(always)]
    fn new(u: &SaoUniforms, taps: &[SpiralTap], p: &TapLanes<L>, rotation: &[[f32; L]; 2]) -> SliceLanes<L> {
        let mut f = SliceLanes {
            len: [[0.0; L]; MAX_SLICES as usize],
            inv_len_sq: [[0.0; L]; MAX_SLICES as usize],
            cos: [[0.0; L]; MAX_SLICES as usize],
            sin: [[0.0; L]; MAX_SLICES as usize],
        };
        let mut view = [[0.0f32; L]; 3];
        for l in 0..L {
            let v = view_vector(u, [p.c[0][l], p.c[1][l], p.c[2][l]]);
            for k in 0..3 {
                view[k][l] = v[k];
            }
        }
        for j in 0..(u.arms as usize / 2).min(MAX_SLICES as usize) {
            let (dx, dy) = arm_direction(taps, j);
            for l in 0..L {
                let (cos_phi, sin_phi) = (rotation[0][l], rotation[1][l]);
                let d = (dx * cos_phi - dy * sin_phi, dy * cos_phi + dx * sin_phi);
                let n = [p.n[0][l], p.n[1][l], p.n[2][l]];
                let frame = slice_frame(u, n, [view[0][l], view[1][l], view[2][l]], d);
                f.len[j][l] = frame.len;
                f.inv_len_sq[j][l] = frame.inv_len_sq;
                f.cos[j][l] = frame.cos;
                f.sin[j][l] = frame.sin;
            }
        }
        f
    }

    /// The visibility of each lane from its arms' horizons `out`: the slices' integrals
    /// summed in slice order, then [`visibility_from`].
    #[inline(always)]
    fn visibility(&self, u: &SaoUniforms, out: &TapOutput<L>) -> [f32; L] {
        let slices = (u.arms as usize / 2).min(MAX_SLICES as usize);
        let mut seen = [0.0f32; L];
        let mut open = [0.0f32; L];
        for j in 0..slices {
            for l in 0..L {
                let frame = SliceFrame {
                    len: self.len[j][l],
                    inv_len_sq: self.inv_len_sq[j][l],
                    cos: self.cos[j][l],
                    sin: self.sin[j][l],
                };
                let (v, o) = slice_integrals(frame, out[j][l], out[j + slices][l]);
                seen[l] += v;
                open[l] += o;
            }
        }
        std::array::from_fn(|l| visibility_from(u, seen[l], open[l]))
    }
}

/// Visibility of the 2·L pixels (xb..xb+L) × (y0, y0+1), after the quad filter.
/// Requires xb even, xb + L ≤ width and y0 + 1 < height.
#[inline(always)]
fn quad_rows<const L: usize, const K: u8, const FALLOFF: u32>(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    levels: &Levels,
    xb: usize,
    y0: usize,
) -> [[f32; L]; 2] {
    let w = u.width();
    let ortho = u.is_orthographic();
    let z0 = zs.level(0);

    // Positions of the quad rows' pixel centres.
    let mut z = [[0.0f32; L]; 2];
    let mut c = [[[0.0f32; L]; 3]; 2];
    for r in 0..2 {
        let row = &z0[(y0 + r) * w + xb..][..L];
        let sy = (y0 + r) as f32 + 0.5;
        for l in 0..L {
            let q = u.position((xb + l) as f32 + 0.5, sy, row[l]);
            z[r][l] = row[l];
            for k in 0..3 {
                c[r][k][l] = q[k];
            }
        }
    }
    // Fine derivatives within each quad, and the normals.
    let mut dx = [[[0.0f32; L]; 3]; 2];
    let mut dy = [[0.0f32; L]; 3];
    for k in 0..3 {
        for l in 0..L {
            dy[k][l] = c[1][k][l] - c[0][k][l];
            for r in 0..2 {
                dx[r][k][l] = c[r][k][l | 1] - c[r][k][l & !1];
            }
        }
    }
    let mut a = [[1.0f32; L]; 2];
    for r in 0..2 {
        let y = (y0 + r) as u32;
        if z[r].iter().all(|&z| z <= BACKGROUND_Z) {
            // All background (sky): the taps' sums would be replaced by 1 anyway.
            continue;
        }
        // Normal n = normalize(cross(dy, dx)).
        let mut n = [[0.0f32; L]; 3];
        let mut disk = [0.0f32; L];
        let mut disk_cos = [0.0f32; L];
        let mut disk_sin = [0.0f32; L];
        let mut rotation = [[1.0f32; L], [0.0f32; L]];
        let k_disk = -u.proj_scale * u.radius;
        let ortho_disk = u.proj_scale * u.radius;
        for l in 0..L {
            let (ay, by, cy) = (dy[0][l], dy[1][l], dy[2][l]);
            let (ax, bx, cx) = (dx[r][0][l], dx[r][1][l], dx[r][2][l]);
            let n0 = by * cx - cy * bx;
            let n1 = cy * ax - ay * cx;
            let n2 = ay * bx - by * ax;
            let len = (n0 * n0 + n1 * n1 + n2 * n2).sqrt();
            let ok = len > 0.0;
            n[0][l] = if ok { n0 / len } else { 0.0 };
            n[1][l] = if ok { n1 / len } else { 0.0 };
            n[2][l] = if ok { n2 / len } else { 1.0 };
            disk[l] = if ortho { ortho_disk } else { k_disk / z[r][l] }.min(MAX_DISK_RADIUS);
            let (cp, sp) = cos_sin_turns(pixel_turns(u, (xb + l) as u32, y));
            (rotation[0][l], rotation[1][l]) = (cp, sp);
            disk_cos[l] = disk[l] * cp;
            disk_sin[l] = disk[l] * sp;
        }
        let lanes = TapLanes::<L> {
            x: xb as i32,
            y: y as i32,
            disk_cos,
            disk_sin,
            disk,
            c: c[r],
            n,
        };
        // (AVX-512 and AVX2 blocks take `quad_rows_avx512` and `quad_rows_avx2` instead of
        // this function, but for the horizon estimator.)
        let frames = (FALLOFF == HORIZON).then(|| SliceLanes::new(u, taps, &lanes, &rotation));
        let out = match K {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: K = AVX2 is only instantiated inside the AVX2 wrapper of `dispatch!`,
            // which runs only where the features were detected; L = 8 there.
            AVX2 => unsafe {
                if levels.rule {
                    avx2::tap_sums_avx2::<L, FALLOFF, true>(u, taps, zs, levels, &lanes)
                } else {
                    avx2::tap_sums_avx2::<L, FALLOFF, false>(u, taps, zs, levels, &lanes)
                }
            },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: K = AVX512 only inside the AVX-512 wrapper (features detected, L = 16).
            AVX512 => unsafe { avx512::tap_sums_for_block::<L, FALLOFF>(u, taps, zs, levels, &lanes) },
            _ => tap_sums::<L, FALLOFF>(u, taps, zs, levels, &lanes),
        };
        let horizon = frames.map(|f| f.visibility(u, &out));
        for l in 0..L {
            let visible = match &horizon {
                Some(v) => v[l],
                None => (1.0f32 - out[0][l] * u.obscurance_scale).max(0.0),
            };
            a[r][l] = if z[r][l] <= BACKGROUND_Z { 1.0 } else { visible };
        }
    }
    if u.flags & FLAG_QUAD_FILTER != 0 {
        for r in 0..2 {
            let mut filtered = a[r];
            for l in 0..L {
                let (l0, l1) = (l & !1, l | 1);
                let da = a[r][l1] - a[r][l0];
                let step = if l & 1 == 0 { da * -0.5 } else { da * 0.5 };
                if dx[r][2][l].abs() < QUAD_FILTER_MAX_DZ {
                    filtered[l] = a[r][l] - step;
                }
            }
            a[r] = filtered;
        }
        for l in 0..L {
            if dy[2][l].abs() < QUAD_FILTER_MAX_DZ {
                let da = a[1][l] - a[0][l];
                a[0][l] -= da * -0.5;
                a[1][l] -= da * 0.5;
            }
        }
    }
    for r in 0..2 {
        for l in 0..L {
            if z[r][l] <= BACKGROUND_Z {
                a[r][l] = 1.0;
            }
        }
    }
    a
}

/// One quad row (two image rows) of raw obscurance into `vis`/`key` (the rows' slices).
#[inline(always)]
fn obscurance_quad_row<const L: usize, const K: u8, const FALLOFF: u32>(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    y0: usize,
    (begin, end): (usize, usize),
    vis: &mut [u8],
    key: &mut [u16],
) {
    let (w, h) = (u.width(), u.height());
    let g = u.guard_band as usize;
    let (x_lo, x_hi, y_lo, y_hi) = (g, w - g, g, h - g);
    let rows = vis.len() / w;
    let z0 = zs.level(0);
    let levels = Levels::new(zs);
    let start = x_lo & !1;
    if rows != 2 {
        // The last, single row: the scalar quads, once.
        if begin <= start {
            quads_from(u, taps, zs, y0, start, vis, key);
        }
        return;
    }
    let mut x0 = start.max(begin);
    while x0 + L <= w && x0 < x_hi && x0 < end {
        let a = match K {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: K = AVX512 only inside the AVX-512 wrapper (features detected, L = 16);
            // the block lies inside the image (x0 + L ≤ w, y0 + 1 < h).
            AVX512 if FALLOFF != HORIZON => unsafe {
                avx512::quad_rows_avx512::<L, FALLOFF>(u, taps, zs, &levels, x0, y0)
            },
            #[cfg(target_arch = "x86_64")]
            // SAFETY: K = AVX2 only inside the AVX2 wrapper (AVX2 and FMA detected, L = 8);
            // the block lies inside the image.
            AVX2 if FALLOFF != HORIZON => unsafe {
                avx2::quad_rows_avx2::<L, FALLOFF>(u, taps, zs, &levels, x0, y0)
            },
            _ => quad_rows::<L, K, FALLOFF>(u, taps, zs, &levels, x0, y0),
        };
        let inside = x0 >= x_lo && x0 + L <= x_hi && y0 >= y_lo && y0 + 2 <= y_hi;
        for (dy, row) in a.iter().enumerate() {
            if inside {
                // The whole block is interior: store lane-wise (background keeps 255/65535).
                let at = dy * w + x0;
                let zs_row: &[f32; L] = z0[(y0 + dy) * w + x0..][..L].try_into().expect("L depths");
                let vis_row: &mut [u8; L] = (&mut vis[at..at + L]).try_into().expect("L values");
                let key_row: &mut [u16; L] = (&mut key[at..at + L]).try_into().expect("L keys");
                #[cfg(target_arch = "x86_64")]
                if K == AVX512 {
                    // SAFETY: as above; the rows hold L values each.
                    unsafe { avx512::store_block_avx512::<L>(row, zs_row, u.key_far_z, vis_row, key_row) };
                    continue;
                } else if K == AVX2 {
                    // SAFETY: K = AVX2 only inside the AVX2 wrapper (features detected, L = 8).
                    unsafe { avx2::store_block_avx2::<L>(row, zs_row, u.key_far_z, vis_row, key_row) };
                    continue;
                }
                for l in 0..L {
                    let background = zs_row[l] <= BACKGROUND_Z;
                    let (v, k) = (pack_visibility(row[l]), pack_key(zs_row[l], u.key_far_z));
                    vis_row[l] = if background { 255 } else { v };
                    key_row[l] = if background { KEY_MAX } else { k };
                }
            } else {
                for (l, &al) in row.iter().enumerate() {
                    store_pixel(u, zs, y0, (x0 + l, dy), al, vis, key);
                }
            }
        }
        x0 += L;
    }
    if x0 < end {
        // Blocks stopped short of the strip's end: the scalar tail finishes the row.
        quads_from(u, taps, zs, y0, x0, vis, key);
    }
}

#[inline(always)]
fn obscurance_rows<const L: usize, const K: u8>(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    y0: usize,
    strip: (usize, usize),
    vis: &mut [u8],
    key: &mut [u16],
) {
    if u.is_horizon() {
        return obscurance_quad_row::<L, K, HORIZON>(u, taps, zs, y0, strip, vis, key);
    }
    match u.falloff {
        0 => obscurance_quad_row::<L, K, 0>(u, taps, zs, y0, strip, vis, key),
        1 => obscurance_quad_row::<L, K, 1>(u, taps, zs, y0, strip, vis, key),
        2 => obscurance_quad_row::<L, K, 2>(u, taps, zs, y0, strip, vis, key),
        _ => obscurance_quad_row::<L, K, 3>(u, taps, zs, y0, strip, vis, key),
    }
}

dispatch! {
    /// Raw obscurance of the blocks of one quad row (rows `y0` and `y0 + 1`, whose slices
    /// `vis` and `key` are, already filled with the background values) that start in
    /// `strip` = [begin, end) (begin on the 16-pixel block grid from the interior's first
    /// even column), with the kernels of `isa`; the strip where the blocks stop short of its
    /// end also does the row's scalar tail.
    obscurance_quad_row_fast => obscurance_rows(
        u: &SaoUniforms, taps: &[SpiralTap], zs: &ZPyramid, y0: usize, strip: (usize, usize), vis: &mut [u8], key: &mut [u16]
    )
}
