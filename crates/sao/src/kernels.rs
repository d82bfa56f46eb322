//! The fast path: the CSZ, obscurance and blur passes over 8 or 16 pixels at a time.
//!
//! Each kernel is written once over fixed-size lane arrays (`[f32; L]`) with exactly the
//! operations, in exactly the order, of the scalar reference path in [`crate::csz`],
//! [`crate::obscurance`] and [`crate::blur`], and is compiled three times: plain, with AVX2
//! (L = 8) and with AVX-512 (L = 16), chosen at run time ([`Isa::best`]; an [`Isa`] value is proof of detection). The compiler turns
//! the lane loops into vector instructions; where it does not do that well (the taps' gathers,
//! and on AVX-512 CSZ, the pyramid rows, the obscurance block set-up, the taps and the blur
//! rows) the `x86` module writes the same operations with intrinsics. Nothing reassociates
//! floating-point operations, and multiply-adds are fused exactly where the reference fuses
//! them (`mul_add`), so every path gives the reference's bits, which the tests check. Where
//! the pyramid's rotated-grid rule holds, the AVX-512 and lane taps compute a deeper texel's
//! source pixel from it ([`crate::pyramid::SOURCE_OFFSETS`]) instead of reading
//! [`ZPyramid::sources`], which is then not built ([`needs_sources`]). Pixels a block cannot
//! cover (image edges, odd tails) go through the scalar functions themselves.
//!
//! The only `unsafe` of the crate is here: calling a `#[target_feature]` function after
//! detecting the feature, and the intrinsics' loads, stores and gathers, whose bounds the
//! kernels establish.

// Lane loops index several lane arrays in step by design.
#![allow(clippy::needless_range_loop)]

use crate::blur::{blur_pixel, tap_weight, Axis};
use crate::constants::{
    BACKGROUND_Z, BLUR_WEIGHT_EPSILON, KEY_MAX, MAX_BLUR_RADIUS, MAX_BLUR_STRIDE, MAX_DISK_RADIUS,
    QUAD_FILTER_MAX_DZ, Z_LEVELS,
};
use crate::depth::DepthFormat;
use crate::isa::{Isa, IsaKind};
use crate::key::{pack_key, pack_visibility, unpack_visibility};
use crate::obscurance::{
    cos_sin_turns, falloff_kernel, mip_level, quads_from, rotation_turns, store_pixel, tap_dots, tap_offset,
    SpiralTap,
};
use crate::pyramid::{source_by_rule, ZPyramid};
use crate::uniforms::{SaoUniforms, FLAG_QUAD_FILTER, FLAG_USE_MIP};

/// Whether the kernels of `isa` read [`ZPyramid::sources`] for this pyramid (its size): the
/// lane, AVX2 and AVX-512 taps only where the rotated-grid rule does not hold; the scalar
/// reference follows [`ZPyramid::source_pixel`] down the levels.
pub(crate) fn needs_sources(isa: Isa, zs: &ZPyramid) -> bool {
    isa.kind() != IsaKind::Reference && !zs.sources_follow_the_rule()
}

/// Kernel flavours, the `K` parameter of the lane kernels.
const PORTABLE: u8 = 0;
const AVX2: u8 = 1;
const AVX512: u8 = 2;

/// Defines `$name(isa, args…)`, which runs the lane kernel `$kernel::<L, K>(args…)` compiled
/// for `isa`: 8 lanes for the baseline and AVX2, 16 for AVX-512. With `<O>` after the names,
/// both are generic over the blur's output type `O` as well.
macro_rules! dispatch {
    ($(#[$doc:meta])* $name:ident => $kernel:ident($($arg:ident: $ty:ty),*)) => {
        dispatch!(@ $(#[$doc])* $name [] => $kernel($($arg: $ty),*));
    };
    ($(#[$doc:meta])* $name:ident<O> => $kernel:ident($($arg:ident: $ty:ty),*)) => {
        dispatch!(@ $(#[$doc])* $name [O: BlurOutput] => $kernel($($arg: $ty),*));
    };
    (@ $(#[$doc:meta])* $name:ident [$($g:ident: $bound:ident)?] => $kernel:ident($($arg:ident: $ty:ty),*)) => {
        $(#[$doc])*
        #[allow(clippy::too_many_arguments)]
        pub fn $name<$($g: $bound)?>(isa: Isa, $($arg: $ty),*) {
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx2,fma")]
            #[allow(clippy::too_many_arguments)]
            fn avx2<$($g: $bound)?>($($arg: $ty),*) {
                $kernel::<8, AVX2 $(, $g)?>($($arg),*)
            }
            #[cfg(target_arch = "x86_64")]
            #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
            #[allow(clippy::too_many_arguments)]
            fn avx512<$($g: $bound)?>($($arg: $ty),*) {
                $kernel::<16, AVX512 $(, $g)?>($($arg),*)
            }
            match isa.kind() {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: an `Isa` of kind AVX2 exists only where detection found AVX2 and
                // FMA (its field is private; `Isa::new` checks).
                IsaKind::Avx2 => unsafe { avx2($($arg),*) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: likewise, an AVX-512 `Isa` exists only where detection found it.
                IsaKind::Avx512 => unsafe { avx512($($arg),*) },
                _ => $kernel::<8, PORTABLE $(, $g)?>($($arg),*),
            }
        }
    };
}

// ---------------------------------------------------------------------------------------
// Camera-space z.

/// CSZ of row `y` into `out`, lanes over x. Returns false, leaving `out` partly written, if
/// any value of the row is invalid: the caller then reports the first error through the
/// scalar [`crate::csz::csz_value`].
#[inline(always)]
fn csz_row<const L: usize, const K: u8>(
    u: &SaoUniforms,
    format: DepthFormat,
    y: usize,
    src: &[f32],
    out: &mut [f32],
) -> bool {
    let [c0, c1, c2, clear] = u.clip_info;
    let pi = u.proj_info;
    let ortho = u.is_orthographic();
    let distance = format == DepthFormat::Distance && !ortho;
    let b = (y as f32 + 0.5) * pi[1] + pi[3];
    let mut bad = false;
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if K == AVX512 {
        // SAFETY: K = AVX512 only inside the AVX-512 wrapper (features detected).
        let (n, ok) = unsafe { x86::csz_row_avx512(u, format, b, src, out) };
        (done, bad) = (n, !ok);
    }
    for (i, (chunk, dst)) in src[done..].chunks(L).zip(out[done..].chunks_mut(L)).enumerate() {
        let x0 = done + i * L;
        for (l, (&v, o)) in chunk.iter().zip(dst.iter_mut()).enumerate() {
            let (z, background) = if format == DepthFormat::Window {
                bad |= !(0.0..=1.0).contains(&v);
                let z = if ortho { v * c1 + c2 } else { c0 / (v * c1 + c2) };
                (z, v == clear)
            } else {
                bad |= v < 0.0 || v == f32::INFINITY;
                let z = if distance {
                    let a = ((x0 + l) as f32 + 0.5) * pi[0] + pi[2];
                    -v / (1.0 + a * a + b * b).sqrt()
                } else {
                    -v
                };
                (z, v.is_nan() || v == 0.0)
            };
            let background = background || !z.is_finite() || z >= 0.0 || z <= BACKGROUND_Z;
            *o = if background { BACKGROUND_Z } else { z };
        }
    }
    !bad
}

/// Result slot of [`csz_row_fast`].
fn csz_row_ok<const L: usize, const K: u8>(
    u: &SaoUniforms,
    format: DepthFormat,
    y: usize,
    src: &[f32],
    out: &mut [f32],
    ok: &mut bool,
) {
    *ok = csz_row::<L, K>(u, format, y, src, out);
}

dispatch! {
    /// Camera-space z of one row with the kernels of `isa`; `ok` is set to false if the row
    /// holds an invalid value (then `out` is partly written).
    csz_row_fast => csz_row_ok(u: &SaoUniforms, format: DepthFormat, y: usize, src: &[f32], out: &mut [f32], ok: &mut bool)
}

// ---------------------------------------------------------------------------------------
// z pyramid.

#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn downsample_row<const L: usize, const K: u8>(
    src: &[f32],
    inherited: Option<&[u32]>,
    size: (usize, usize),
    py: usize,
    z_row: &mut [f32],
    source_row: &mut [u32],
    done: &mut usize,
) {
    *done = 0;
    #[cfg(target_arch = "x86_64")]
    if K == AVX512 {
        // SAFETY: K = AVX512 only inside the AVX-512 wrapper (features detected).
        *done = unsafe { x86::downsample_row_avx512(src, inherited, size, py, z_row, source_row) };
    }
    // The lane loops gain nothing over the scalar copy here: the caller finishes the row.
    let _ = (L, src, inherited, size, py, z_row, source_row);
}

dispatch! {
    /// The first texels of row `py` of the level below `src` (see
    /// [`crate::pyramid::downsample_row_from`]) with the kernels of `isa`; `done` is set to
    /// how many, the caller finishes the row.
    downsample_row_fast => downsample_row(
        src: &[f32], inherited: Option<&[u32]>, size: (usize, usize), py: usize, z_row: &mut [f32], source_row: &mut [u32], done: &mut usize
    )
}

// ---------------------------------------------------------------------------------------
// Raw obscurance.

/// Per-level tables a tap needs, as lane-friendly arrays (8 entries, levels 0..=5 used).
struct Levels {
    offset: [u32; 8],
    width: [i32; 8],
    /// The last column and row, `width − 1` and `height − 1`: the clamp's bounds.
    last_x: [i32; 8],
    last_y: [i32; 8],
    /// `last_x | last_y << 16`, the clamp's bounds as 16-bit halves.
    last_xy: [i32; 8],
    /// `1 | width << 16`: (1, width) as 16-bit halves, for a multiply-add of (x, y).
    row_steps: [i32; 8],
    /// Every side below 2¹⁵, so that texel coordinates and widths fit in i16.
    narrow: bool,
    /// The pyramid's sources follow the rotated-grid rule ([`ZPyramid::sources_follow_the_rule`]).
    rule: bool,
    /// Every side at most 2¹⁴ (tap coordinates within ±2¹⁴ of a pixel fit in i16), and `rule`.
    packable: bool,
    sources_base: u32,
}

impl Levels {
    fn new(zs: &ZPyramid) -> Levels {
        let mut l = Levels {
            offset: [0; 8],
            width: [1; 8],
            last_x: [0; 8],
            last_y: [0; 8],
            last_xy: [0; 8],
            row_steps: [1 | 1 << 16; 8],
            narrow: false,
            rule: zs.sources_follow_the_rule(),
            packable: false,
            sources_base: zs.offset(1) as u32,
        };
        for m in 0..Z_LEVELS {
            l.offset[m] = zs.offset(m) as u32;
            let (w, h) = zs.size(m);
            l.width[m] = w as i32;
            l.last_x[m] = w as i32 - 1;
            l.last_y[m] = h as i32 - 1;
            l.last_xy[m] = l.last_x[m] | l.last_y[m] << 16;
            l.row_steps[m] = 1 | (w as i32) << 16;
        }
        let (w, h) = zs.size(0);
        l.narrow = w < 1 << 15 && h < 1 << 15;
        l.packable = w <= 1 << 14 && h <= 1 << 14 && l.rule;
        l
    }
}

/// What the tap loop needs of L pixels of one row (x = `x`..`x + L`).
struct TapLanes<const L: usize> {
    x: i32,
    y: i32,
    /// disk·cos φ and disk·sin φ: the pixel's rotation scaled by its disk radius.
    disk_cos: [f32; L],
    disk_sin: [f32; L],
    disk: [f32; L],
    c: [[f32; L]; 3],
    n: [[f32; L]; 3],
}

/// Σ falloff over the taps, per lane: [`crate::obscurance::pixel_visibility`]'s loop.
#[inline(always)]
fn tap_sums<const L: usize, const FALLOFF: u32>(
    u: &SaoUniforms,
    taps: &[SpiralTap],
    zs: &ZPyramid,
    levels: &Levels,
    p: &TapLanes<L>,
) -> [f32; L] {
    let use_mip = u.flags & FLAG_USE_MIP != 0;
    let all = zs.all_levels();
    let sources = zs.sources();
    let mut sum = [0.0f32; L];
    for t in taps {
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
            let (a, b) = falloff_kernel::<FALLOFF>(u, vv, vn_b);
            sum[l] = a.mul_add(b, sum[l]);
        }
    }
    sum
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
            let (cp, sp) = cos_sin_turns(rotation_turns((xb + l) as u32, y));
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
        // (AVX-512 blocks take `x86::quad_rows_avx512` instead of this function.)
        let sum = match K {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: K = AVX2 is only instantiated inside the AVX2 wrapper of `dispatch!`,
            // which runs only where the features were detected; L = 8 there.
            AVX2 => unsafe {
                if levels.rule {
                    x86::tap_sums_avx2::<L, FALLOFF, true>(u, taps, zs, levels, &lanes)
                } else {
                    x86::tap_sums_avx2::<L, FALLOFF, false>(u, taps, zs, levels, &lanes)
                }
            },
            _ => tap_sums::<L, FALLOFF>(u, taps, zs, levels, &lanes),
        };
        for l in 0..L {
            let visible = (1.0f32 - sum[l] * u.obscurance_scale).max(0.0);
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
            AVX512 => unsafe { x86::quad_rows_avx512::<L, FALLOFF>(u, taps, zs, &levels, x0, y0) },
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
                    unsafe { x86::store_block_avx512::<L>(row, zs_row, u.key_far_z, vis_row, key_row) };
                    continue;
                } else if K == AVX2 {
                    // SAFETY: K = AVX2 only inside the AVX2 wrapper (features detected, L = 8).
                    unsafe { x86::store_block_avx2::<L>(row, zs_row, u.key_far_z, vis_row, key_row) };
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

// ---------------------------------------------------------------------------------------
// Bilateral blur.

/// What a blur pass stores: 8-bit (pass 4) or f32 (pass 5).
pub trait BlurOutput: Copy + bytemuck::Pod {
    /// True for `u8` (stored as `pack_visibility`), false for `f32` (stored as is).
    const PACKED: bool;
    /// The stored form of a blurred visibility.
    fn from_visibility(v: f32) -> Self;
}

impl BlurOutput for u8 {
    const PACKED: bool = true;
    #[inline(always)]
    fn from_visibility(v: f32) -> u8 {
        pack_visibility(v)
    }
}

impl BlurOutput for f32 {
    const PACKED: bool = false;
    #[inline(always)]
    fn from_visibility(v: f32) -> f32 {
        v
    }
}

/// The blurred visibility of the L pixels from index `centre`, whose taps start at `bases`
/// with `weights`: [`blur_pixel`] per lane (radius ≥ 1).
#[inline(always)]
fn blur_block<const L: usize>(
    vis: &[u8],
    keys: &[u16],
    centre: usize,
    bases: &[usize],
    weights: &[f32],
    edge: f32,
) -> [f32; L] {
    let key_src: &[u16; L] = keys[centre..centre + L].try_into().expect("L keys");
    let vis_src: &[u8; L] = vis[centre..centre + L].try_into().expect("L values");
    let mut key_c = [0.0f32; L];
    for l in 0..L {
        key_c[l] = key_src[l] as f32;
    }
    let mut sum = [0.0f32; L];
    let mut total = [0.0f32; L];
    for (&base, &wk) in bases.iter().zip(weights) {
        let tv = &vis[base..base + L];
        let tk = &keys[base..base + L];
        for l in 0..L {
            let weight = wk * (-edge).mul_add((tk[l] as f32 - key_c[l]).abs(), 1.0).max(0.0);
            sum[l] = weight.mul_add(tv[l] as f32, sum[l]);
            total[l] += weight;
        }
    }
    let mut out = [0.0f32; L];
    for l in 0..L {
        let blurred = sum[l] / ((total[l] + BLUR_WEIGHT_EPSILON) * 255.0);
        out[l] = if key_src[l] == KEY_MAX {
            unpack_visibility(vis_src[l])
        } else {
            blurred
        };
    }
    out
}

/// Stores L blurred visibilities as `O` (8-bit through the AVX2 pack where K is AVX2).
#[inline(always)]
fn store_lanes<const L: usize, const K: u8, O: BlurOutput>(v: &[f32; L], dst: &mut [O]) {
    let dst: &mut [O; L] = dst.try_into().expect("L outputs");
    #[cfg(target_arch = "x86_64")]
    if K == AVX2 && O::PACKED {
        let bytes: &mut [u8] = bytemuck::cast_slice_mut(dst);
        // SAFETY: K = AVX2 only inside the AVX2 wrapper (features detected, L = 8).
        unsafe { x86::pack_visibility_avx2(v[..8].try_into().expect("8 lanes"), bytes) };
        return;
    }
    for l in 0..L {
        dst[l] = O::from_visibility(v[l]);
    }
}

/// The weights [`tap_weight`]`(|k − radius|)` of taps k = 0..=2·radius (the rest 0).
fn blur_weights(radius: usize) -> [f32; 2 * MAX_BLUR_RADIUS as usize + 1] {
    let mut weights = [0.0f32; 2 * MAX_BLUR_RADIUS as usize + 1];
    for (k, wk) in weights.iter_mut().enumerate().take(2 * radius + 1) {
        *wk = tap_weight(k.abs_diff(radius));
    }
    weights
}

/// Pixels of a row the horizontal blurs convert to f32 at a time, and the most its taps add
/// to a chunk (both sides).
const ROW_CHUNK: usize = 256;
const ROW_REACH: usize = 2 * MAX_BLUR_RADIUS as usize * MAX_BLUR_STRIDE as usize;

/// The horizontal blur of the `w`-pixel row at `row` in L-pixel blocks from x = 0: tap k of
/// the pixel at x reads `x − back + k·stride` clamped to the row (as [`blur_pixel`]), from
/// the row's values and keys converted to f32, edge-replicated, once per chunk of blocks
/// rather than once per tap; per pixel [`blur_block`]'s operations. Returns the first x not
/// done (the row's last `w mod L` pixels).
#[inline(always)]
fn blur_row_h_lanes<const L: usize, const K: u8, O: BlurOutput>(
    vis: &[u8],
    keys: &[u16],
    (row, w, stride, back): (usize, usize, usize, usize),
    weights: &[f32],
    edge: f32,
    out: &mut [O],
) -> usize {
    assert!((weights.len() - 1) * stride == 2 * back && 2 * back <= ROW_REACH && ROW_CHUNK.is_multiple_of(L));
    let (vis, keys, out) = (&vis[row..row + w], &keys[row..row + w], &mut out[..w]);
    let mut fv = [0.0f32; ROW_CHUNK + ROW_REACH];
    let mut fk = [0.0f32; ROW_CHUNK + ROW_REACH];
    let mut x = 0;
    while x + L <= w {
        let blocks = ((w - x) / L).min(ROW_CHUNK / L);
        // Row positions x − back ..= x + L·blocks − 1 + back, clamped to the row.
        for i in 0..L * blocks + 2 * back {
            let p = (x + i).saturating_sub(back).min(w - 1);
            fv[i] = vis[p] as f32;
            fk[i] = keys[p] as f32;
        }
        for b in 0..blocks {
            let at = L * b;
            let key_c: &[f32; L] = fk[at + back..][..L].try_into().expect("L keys");
            let mut sum = [0.0f32; L];
            let mut total = [0.0f32; L];
            for (k, &wk) in weights.iter().enumerate() {
                let tv: &[f32; L] = fv[at + k * stride..][..L].try_into().expect("L values");
                let tk: &[f32; L] = fk[at + k * stride..][..L].try_into().expect("L keys");
                for l in 0..L {
                    let weight = wk * (-edge).mul_add((tk[l] - key_c[l]).abs(), 1.0).max(0.0);
                    sum[l] = weight.mul_add(tv[l], sum[l]);
                    total[l] += weight;
                }
            }
            let mut v = [0.0f32; L];
            for l in 0..L {
                let blurred = sum[l] / ((total[l] + BLUR_WEIGHT_EPSILON) * 255.0);
                v[l] = if key_c[l] == KEY_MAX as f32 {
                    fv[at + back + l] / 255.0
                } else {
                    blurred
                };
            }
            store_lanes::<L, K, O>(&v, &mut out[x + at..x + at + L]);
        }
        x += L * blocks;
    }
    x
}

/// Blur of row `y` into `out`, lanes over x; pixels whose taps would clamp take the scalar
/// [`blur_pixel`].
#[inline(always)]
fn blur_row<const L: usize, const K: u8, O: BlurOutput>(
    u: &SaoUniforms,
    vis: &[u8],
    keys: &[u16],
    axis: Axis,
    y: usize,
    out: &mut [O],
) {
    let (w, h) = (u.width(), u.height());
    let radius = u.blur_radius as usize;
    let stride = u.blur_stride as usize;
    let edge = u.blur_edge_per_key;
    let weights = blur_weights(radius);
    let row = y * w;
    if radius == 0 {
        for (o, &v) in out.iter_mut().zip(&vis[row..row + w]) {
            *o = O::from_visibility(unpack_visibility(v));
        }
        return;
    }
    let reach = radius * stride;
    // The x range whose taps all lie inside the row (horizontal); every x (vertical).
    let (lo, hi) = match axis {
        Axis::Horizontal => (reach.min(w), w.saturating_sub(reach)),
        Axis::Vertical => (0, w),
    };
    let mut x = 0;
    #[cfg(target_arch = "x86_64")]
    if K == AVX512 && axis == Axis::Horizontal {
        // SAFETY: instantiated only inside the AVX-512 wrapper (features detected, L = 16).
        x = unsafe {
            x86::blur_row_h_avx512::<O>(
                vis,
                keys,
                (row, w, stride, reach),
                &weights[..2 * radius + 1],
                edge,
                out,
            )
        };
    } else if K == AVX2 && axis == Axis::Horizontal {
        // (The portable lanes stay per block: there each multiply-add is a libm call, and
        // the converted row costs more than it saves.)
        x = blur_row_h_lanes::<L, K, O>(
            vis,
            keys,
            (row, w, stride, reach),
            &weights[..2 * radius + 1],
            edge,
            out,
        );
    }
    while x < lo {
        out[x] = O::from_visibility(blur_pixel(u, vis, keys, axis, x, y));
        x += 1;
    }
    // Tap k of the pixel at x reads from starts[k] + x − back (x ≥ back here).
    let back = match axis {
        Axis::Horizontal => reach,
        Axis::Vertical => 0,
    };
    let taps = 2 * radius + 1;
    let mut starts = [0usize; 2 * MAX_BLUR_RADIUS as usize + 1];
    for (k, start) in starts.iter_mut().enumerate().take(taps) {
        *start = match axis {
            Axis::Horizontal => row + k * stride,
            Axis::Vertical => {
                let t =
                    (y as isize + (k as isize - radius as isize) * stride as isize).clamp(0, h as isize - 1);
                t as usize * w
            }
        };
    }
    let (starts, weights) = (&starts[..taps], &weights[..taps]);
    #[cfg(target_arch = "x86_64")]
    if K == AVX512 {
        // SAFETY: instantiated only inside the AVX-512 wrapper (features detected, L = 16).
        x = unsafe {
            x86::blur_blocks_avx512::<O>(vis, keys, row, (starts, back), weights, edge, x, hi, out)
        };
    }
    while x + L <= hi {
        let mut bases = [0usize; 2 * MAX_BLUR_RADIUS as usize + 1];
        for (base, &start) in bases.iter_mut().zip(starts) {
            *base = start + x - back;
        }
        let (bases, centre) = (&bases[..taps], row + x);
        let blurred = match K {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: instantiated only inside the AVX2 wrapper (features detected, L = 8);
            // the centre and every base + L lie inside the image.
            AVX2 => unsafe { x86::blur_block_avx2::<L>(vis, keys, centre, bases, weights, edge) },
            _ => blur_block::<L>(vis, keys, centre, bases, weights, edge),
        };
        store_lanes::<L, K, O>(&blurred, &mut out[x..x + L]);
        x += L;
    }
    while x < w {
        out[x] = O::from_visibility(blur_pixel(u, vis, keys, axis, x, y));
        x += 1;
    }
}

dispatch! {
    /// One row of a blur pass, to 8-bit or f32 visibility, with the kernels of `isa`.
    blur_row_fast<O> => blur_row(u: &SaoUniforms, vis: &[u8], keys: &[u16], axis: Axis, y: usize, out: &mut [O])
}

#[inline(always)]
fn pack_row<const L: usize, const K: u8>(src: &[f32], dst: &mut [u8]) {
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    if K == AVX512 {
        // SAFETY: K = AVX512 only inside the AVX-512 wrapper (features detected).
        done = unsafe { x86::pack_row_avx512(src, dst) };
    } else if K == AVX2 {
        for (o, v) in dst.chunks_exact_mut(8).zip(src.chunks_exact(8)) {
            // SAFETY: K = AVX2 only inside the AVX2 wrapper (features detected).
            unsafe { x86::pack_visibility_avx2(v.try_into().expect("8 values"), o) };
            done += 8;
        }
    }
    for (o, &v) in dst[done..].iter_mut().zip(&src[done..]) {
        *o = pack_visibility(v);
    }
}

dispatch! {
    /// 8-bit unorm of a row of visibilities, with the kernels of `isa`.
    pack_row_fast => pack_row(src: &[f32], dst: &mut [u8])
}

/// The vertical blur of row `y` into `first` and, with `second`, of row `y + stride` into
/// it: two rows whose taps share all rows but one, so AVX-512 loads and converts each
/// shared row once for both and runs their two sums side by side.
#[inline(always)]
fn blur_rows_v<const L: usize, const K: u8, O: BlurOutput>(
    u: &SaoUniforms,
    vis: &[u8],
    keys: &[u16],
    y: usize,
    first: &mut [O],
    second: Option<&mut [O]>,
) {
    let stride = u.blur_stride as usize;
    let Some(second) = second else {
        return blur_row::<L, K, O>(u, vis, keys, Axis::Vertical, y, first);
    };
    #[cfg(target_arch = "x86_64")]
    if K == AVX512 && u.blur_radius > 0 {
        let (w, h) = (u.width(), u.height());
        let radius = u.blur_radius as isize;
        let taps = 2 * radius as usize + 1;
        let weights = blur_weights(radius as usize);
        let mut rows = [0usize; 2 * MAX_BLUR_RADIUS as usize + 2];
        // Row y's tap k and row y + stride's tap k − 1 both read rows[k]: the clamp of the
        // same row index.
        for (k, row) in rows.iter_mut().enumerate().take(taps + 1) {
            *row =
                (y as isize + (k as isize - radius) * stride as isize).clamp(0, h as isize - 1) as usize * w;
        }
        // SAFETY: instantiated only inside the AVX-512 wrapper (features detected, L = 16).
        let done = unsafe {
            x86::blur_pair_v_avx512::<O>(
                vis,
                keys,
                &rows[..taps + 1],
                &weights[..taps],
                u.blur_edge_per_key,
                first,
                second,
            )
        };
        for x in done..w {
            first[x] = O::from_visibility(blur_pixel(u, vis, keys, Axis::Vertical, x, y));
            second[x] = O::from_visibility(blur_pixel(u, vis, keys, Axis::Vertical, x, y + stride));
        }
        return;
    }
    blur_row::<L, K, O>(u, vis, keys, Axis::Vertical, y, first);
    blur_row::<L, K, O>(u, vis, keys, Axis::Vertical, y + stride, second);
}

dispatch! {
    /// The vertical blur of row `y` and, with `second`, of row `y + stride`, to 8-bit or f32
    /// visibility, with the kernels of `isa`.
    blur_rows_v_fast<O> => blur_rows_v(u: &SaoUniforms, vis: &[u8], keys: &[u16], y: usize, first: &mut [O], second: Option<&mut [O]>)
}

/// Explicit AVX-512 and AVX2 intrinsics where the compiler leaves the lane loops scalar or
/// slow: the tap loop (gathers, variable shifts), and on AVX-512 also the per-block set-up of
/// the obscurance pass, its 8-bit packing and the blur rows. Same operations, same order,
/// multiply-adds fused exactly where the reference fuses them.
#[cfg(target_arch = "x86_64")]
mod x86 {
    use std::arch::x86_64::*;

    use super::{BlurOutput, Levels, TapLanes, ROW_CHUNK, ROW_REACH};
    use crate::constants::{
        BACKGROUND_Z, BLUR_WEIGHT_EPSILON, EPSILON, FALLOFF_A_SCALE, FALLOFF_C_SCALE, FALLOFF_D_SCALE,
        HASH_MULTIPLIER, KEY_MAX, LOG_MAX_OFFSET, MAX_BLUR_RADIUS, MAX_DISK_RADIUS, MAX_MIP_LEVEL,
        QUAD_FILTER_MAX_DZ, ROTATION_COS_COEFFICIENTS, ROTATION_SIN_COEFFICIENTS, TURN_TO_RADIANS,
    };
    use crate::depth::DepthFormat;
    use crate::obscurance::SpiralTap;
    use crate::pyramid::{ZPyramid, SOURCE_OFFSETS};
    use crate::uniforms::{SaoUniforms, FLAG_QUAD_FILTER, FLAG_USE_MIP};

    /// [`crate::obscurance::falloff_kernel`]'s two factors for falloff `$f` on a vector of
    /// lanes, in the same operations and order, written once for both instruction sets: the
    /// set's add, sub, mul, div, max and splat, and `$inside(vv)`, 1 where vv < r² and 0
    /// elsewhere. `max(x, 0)` gives 0 for NaN on both, as `f32::max(x, 0.0)` does.
    macro_rules! falloff_factors {
        (
            $f:expr,
            ($vv:expr, $vn_b:expr),
            ($r2:expr, $inv_r2:expr, $eps:expr, $zero:expr, $one:expr),
            [$add:ident, $sub:ident, $mul:ident, $div:ident, $max:ident, $splat:ident],
            $inside:expr
        ) => {{
            let (vv, vn_b) = ($vv, $vn_b);
            match $f {
                0 => {
                    let term = $max($div(vn_b, $add($eps, vv)), $zero);
                    ($mul($mul($inside(vv), term), $r2), $splat(FALLOFF_A_SCALE))
                }
                1 => {
                    let g = $max($sub($r2, vv), $zero);
                    ($mul($mul(g, g), g), $max($div(vn_b, $add($eps, vv)), $zero))
                }
                2 => {
                    let g = $max($sub($one, $mul(vv, $inv_r2)), $zero);
                    ($mul($splat(FALLOFF_C_SCALE), g), $max(vn_b, $zero))
                }
                _ => ($mul($splat(FALLOFF_D_SCALE), $inside(vv)), $max(vn_b, $zero)),
            }
        }};
    }

    /// AVX-512 version of [`super::quad_rows`] for L = 16: the same operations in the same
    /// order (positions, fine derivatives, normals, disk, rotation, taps, quad filter).
    ///
    /// # Safety
    /// The CPU must have AVX-512 F/BW/CD/DQ/VL, and `L` must be 16.
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    pub(super) unsafe fn quad_rows_avx512<const L: usize, const F: u32>(
        u: &SaoUniforms,
        taps: &[SpiralTap],
        zs: &ZPyramid,
        levels: &Levels,
        xb: usize,
        y0: usize,
    ) -> [[f32; L]; 2] {
        assert_eq!(L, 16);
        let w = u.width();
        let z0 = zs.level(0);
        let pi = u.proj_info;
        let ortho = u.is_orthographic();
        let (zero, half, one) = (_mm512_setzero_ps(), _mm512_set1_ps(0.5), _mm512_set1_ps(1.0));
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let xs = _mm512_add_epi32(_mm512_set1_epi32(xb as i32), lane);
        // u.position, unfused.
        let ax = _mm512_add_ps(
            _mm512_mul_ps(_mm512_add_ps(_mm512_cvtepi32_ps(xs), half), _mm512_set1_ps(pi[0])),
            _mm512_set1_ps(pi[2]),
        );
        // Lane l's quad partners: l | 1 and l & !1 (within each group of four lanes).
        let odd = |v: __m512| _mm512_permute_ps::<0xF5>(v);
        let even = |v: __m512| _mm512_permute_ps::<0xA0>(v);

        let mut z = [zero; 2];
        let mut c = [[zero; 3]; 2];
        for r in 0..2 {
            let row = &z0[(y0 + r) * w + xb..][..L];
            // SAFETY: `row` holds 16 f32.
            z[r] = unsafe { _mm512_loadu_ps(row.as_ptr()) };
            let sy = (y0 + r) as f32 + 0.5;
            let ay = _mm512_set1_ps(sy * pi[1] + pi[3]);
            let scale = if ortho { one } else { z[r] };
            c[r] = [_mm512_mul_ps(scale, ax), _mm512_mul_ps(scale, ay), z[r]];
        }
        let dy: [__m512; 3] = std::array::from_fn(|k| _mm512_sub_ps(c[1][k], c[0][k]));
        let dx: [[__m512; 3]; 2] =
            std::array::from_fn(|r| std::array::from_fn(|k| _mm512_sub_ps(odd(c[r][k]), even(c[r][k]))));

        let [s3, s5, s7, s9] = ROTATION_SIN_COEFFICIENTS.map(|v| _mm512_set1_ps(v));
        let [c2, c4, c6, c8] = ROTATION_COS_COEFFICIENTS.map(|v| _mm512_set1_ps(v));
        let turn = _mm512_set1_ps(TURN_TO_RADIANS);
        let sign = _mm512_set1_epi32(i32::MIN);
        let bg_z = _mm512_set1_ps(BACKGROUND_Z);
        let background = z.map(|z| _mm512_cmp_ps_mask::<_CMP_LE_OQ>(z, bg_z));
        let mut a = [one; 2];
        for r in 0..2 {
            let y = (y0 + r) as u32;
            if background[r] == 0xFFFF {
                // All background (sky): the taps' sums would be replaced by 1 anyway.
                continue;
            }
            let ([ay, by, cy], [ax, bx, cx]) = (dy, dx[r]);
            let n0 = _mm512_sub_ps(_mm512_mul_ps(by, cx), _mm512_mul_ps(cy, bx));
            let n1 = _mm512_sub_ps(_mm512_mul_ps(cy, ax), _mm512_mul_ps(ay, cx));
            let n2 = _mm512_sub_ps(_mm512_mul_ps(ay, bx), _mm512_mul_ps(by, ax));
            let len = _mm512_sqrt_ps(_mm512_add_ps(
                _mm512_add_ps(_mm512_mul_ps(n0, n0), _mm512_mul_ps(n1, n1)),
                _mm512_mul_ps(n2, n2),
            ));
            let ok = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(len, zero);
            let n = [
                _mm512_mask_blend_ps(ok, zero, _mm512_div_ps(n0, len)),
                _mm512_mask_blend_ps(ok, zero, _mm512_div_ps(n1, len)),
                _mm512_mask_blend_ps(ok, one, _mm512_div_ps(n2, len)),
            ];
            let disk = if ortho {
                _mm512_set1_ps(u.proj_scale * u.radius)
            } else {
                _mm512_div_ps(_mm512_set1_ps(-u.proj_scale * u.radius), z[r])
            };
            let disk = _mm512_min_ps(disk, _mm512_set1_ps(MAX_DISK_RADIUS));

            // cos_sin_turns(rotation_turns(x, y)), lane-wise.
            let yv = _mm512_set1_epi32(y as i32);
            let hash = _mm512_xor_si512(
                _mm512_add_epi32(xs, _mm512_add_epi32(xs, xs)),
                _mm512_add_epi32(yv, _mm512_mullo_epi32(xs, yv)),
            );
            let turns = _mm512_mullo_epi32(hash, _mm512_set1_epi32(HASH_MULTIPLIER as i32));
            let shifted = _mm512_add_epi32(turns, _mm512_set1_epi32(1 << 29));
            let quadrant = _mm512_srli_epi32::<30>(shifted);
            let offset = _mm512_sub_epi32(
                _mm512_and_si512(shifted, _mm512_set1_epi32(0x3FFF_FFFF)),
                _mm512_set1_epi32(1 << 29),
            );
            let t = _mm512_mul_ps(_mm512_cvtepi32_ps(offset), turn);
            let t2 = _mm512_mul_ps(t, t);
            let horner = |k: [__m512; 4]| {
                let p = _mm512_add_ps(k[2], _mm512_mul_ps(t2, k[3]));
                let p = _mm512_add_ps(k[1], _mm512_mul_ps(t2, p));
                let p = _mm512_add_ps(k[0], _mm512_mul_ps(t2, p));
                _mm512_add_ps(one, _mm512_mul_ps(t2, p))
            };
            let sin_t = _mm512_mul_ps(t, horner([s3, s5, s7, s9]));
            let cos_t = horner([c2, c4, c6, c8]);
            let odd_q = _mm512_test_epi32_mask(quadrant, _mm512_set1_epi32(1));
            let neg_cos = _mm512_test_epi32_mask(
                _mm512_add_epi32(quadrant, _mm512_set1_epi32(1)),
                _mm512_set1_epi32(2),
            );
            let neg_sin = _mm512_test_epi32_mask(quadrant, _mm512_set1_epi32(2));
            let flip = |v: __m512, k: __mmask16| {
                _mm512_castsi512_ps(_mm512_mask_xor_epi32(
                    _mm512_castps_si512(v),
                    k,
                    _mm512_castps_si512(v),
                    sign,
                ))
            };
            let cos_phi = flip(_mm512_mask_blend_ps(odd_q, cos_t, sin_t), neg_cos);
            let sin_phi = flip(_mm512_mask_blend_ps(odd_q, sin_t, cos_t), neg_sin);

            let mut lanes = TapLanes::<L> {
                x: xb as i32,
                y: y as i32,
                disk_cos: [0.0; L],
                disk_sin: [0.0; L],
                disk: [0.0; L],
                c: [[0.0; L]; 3],
                n: [[0.0; L]; 3],
            };
            // SAFETY: each destination holds 16 f32.
            unsafe {
                _mm512_storeu_ps(lanes.disk_cos.as_mut_ptr(), _mm512_mul_ps(disk, cos_phi));
                _mm512_storeu_ps(lanes.disk_sin.as_mut_ptr(), _mm512_mul_ps(disk, sin_phi));
                _mm512_storeu_ps(lanes.disk.as_mut_ptr(), disk);
                for k in 0..3 {
                    _mm512_storeu_ps(lanes.c[k].as_mut_ptr(), c[r][k]);
                    _mm512_storeu_ps(lanes.n[k].as_mut_ptr(), n[k]);
                }
            }
            // SAFETY: the caller's contract (AVX-512, L = 16); packed taps only where they fit.
            let sum = unsafe {
                if packed_taps_fit(levels, disk) {
                    tap_sums_avx512::<L, F, true, true>(u, taps, zs, levels, &lanes)
                } else if levels.rule {
                    tap_sums_avx512::<L, F, false, true>(u, taps, zs, levels, &lanes)
                } else {
                    tap_sums_avx512::<L, F, false, false>(u, taps, zs, levels, &lanes)
                }
            };
            // SAFETY: `sum` holds 16 f32.
            let sum = unsafe { _mm512_loadu_ps(sum.as_ptr()) };
            let visible = _mm512_max_ps(
                _mm512_sub_ps(one, _mm512_mul_ps(sum, _mm512_set1_ps(u.obscurance_scale))),
                zero,
            );
            a[r] = _mm512_mask_blend_ps(background[r], visible, one);
        }
        if u.flags & FLAG_QUAD_FILTER != 0 {
            let max_dz = _mm512_set1_ps(QUAD_FILTER_MAX_DZ);
            let steps = _mm512_setr_ps(
                -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5, -0.5, 0.5,
            );
            for r in 0..2 {
                let da = _mm512_sub_ps(odd(a[r]), even(a[r]));
                let flat = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(dx[r][2]), max_dz);
                a[r] = _mm512_mask_blend_ps(flat, a[r], _mm512_sub_ps(a[r], _mm512_mul_ps(da, steps)));
            }
            let flat = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(dy[2]), max_dz);
            let da = _mm512_sub_ps(a[1], a[0]);
            let a0 = _mm512_sub_ps(a[0], _mm512_mul_ps(da, _mm512_set1_ps(-0.5)));
            let a1 = _mm512_sub_ps(a[1], _mm512_mul_ps(da, half));
            a = [
                _mm512_mask_blend_ps(flat, a[0], a0),
                _mm512_mask_blend_ps(flat, a[1], a1),
            ];
        }
        let mut out = [[0.0f32; L]; 2];
        for r in 0..2 {
            // SAFETY: `out[r]` holds 16 f32.
            unsafe {
                _mm512_storeu_ps(
                    out[r].as_mut_ptr(),
                    _mm512_mask_blend_ps(background[r], a[r], one),
                )
            };
        }
        out
    }

    /// [`super::csz_row`] for the leading multiple of 16 pixels of a row whose ray slope in y
    /// is `b`: the same operations lane-wise. Returns how many pixels it did and whether
    /// all their values were valid.
    ///
    /// # Safety
    /// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA.
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    pub(super) unsafe fn csz_row_avx512(
        u: &SaoUniforms,
        format: DepthFormat,
        b: f32,
        src: &[f32],
        out: &mut [f32],
    ) -> (usize, bool) {
        let [c0, c1, c2, clear] = u.clip_info;
        let pi = u.proj_info;
        let ortho = u.is_orthographic();
        let distance = format == DepthFormat::Distance && !ortho;
        let n = src.len().min(out.len()) / 16 * 16;
        let (zero, one, bg) = (
            _mm512_setzero_ps(),
            _mm512_set1_ps(1.0),
            _mm512_set1_ps(BACKGROUND_Z),
        );
        let (c0, c1, c2, clear) = (
            _mm512_set1_ps(c0),
            _mm512_set1_ps(c1),
            _mm512_set1_ps(c2),
            _mm512_set1_ps(clear),
        );
        let lane = _mm512_setr_ps(
            0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0, 14.0, 15.0,
        );
        let b2 = _mm512_set1_ps(b * b);
        let mut bad: __mmask16 = 0;
        for i in (0..n).step_by(16) {
            // SAFETY: i + 16 ≤ n ≤ both lengths.
            let v = unsafe { _mm512_loadu_ps(src.as_ptr().add(i)) };
            let (z, background) = if format == DepthFormat::Window {
                let inside =
                    _mm512_cmp_ps_mask::<_CMP_GE_OQ>(v, zero) & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(v, one);
                bad |= !inside;
                let d = _mm512_add_ps(_mm512_mul_ps(v, c1), c2);
                let z = if ortho { d } else { _mm512_div_ps(c0, d) };
                (z, _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(v, clear))
            } else {
                bad |= _mm512_cmp_ps_mask::<_CMP_LT_OQ>(v, zero)
                    | _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(v, _mm512_set1_ps(f32::INFINITY));
                // -v: the sign bit flipped.
                let minus_v = _mm512_castsi512_ps(_mm512_xor_si512(
                    _mm512_castps_si512(v),
                    _mm512_set1_epi32(i32::MIN),
                ));
                let z = if distance {
                    let x = _mm512_add_ps(_mm512_set1_ps(i as f32), lane);
                    let a = _mm512_add_ps(
                        _mm512_mul_ps(_mm512_add_ps(x, _mm512_set1_ps(0.5)), _mm512_set1_ps(pi[0])),
                        _mm512_set1_ps(pi[2]),
                    );
                    let r = _mm512_sqrt_ps(_mm512_add_ps(_mm512_add_ps(one, _mm512_mul_ps(a, a)), b2));
                    _mm512_div_ps(minus_v, r)
                } else {
                    minus_v
                };
                let nan_or_zero =
                    _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(v, v) | _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(v, zero);
                (z, nan_or_zero)
            };
            // background || !finite(z) || z ≥ 0 || z ≤ BACKGROUND_Z: all but BACKGROUND_Z < z < 0.
            let surface = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(z, zero) & _mm512_cmp_ps_mask::<_CMP_GT_OQ>(z, bg);
            let z = _mm512_mask_blend_ps(surface & !background, bg, z);
            // SAFETY: as the load.
            unsafe { _mm512_storeu_ps(out.as_mut_ptr().add(i), z) };
        }
        (n, bad == 0)
    }

    /// The first texels of row `py` of the level below the `sw`×`sh` level `src`, 16 at a
    /// time while their samples need no clamp: texel x copies `(2x + (py & 1), 2py + (x & 1))`,
    /// so a block is the even columns of two rows, interleaved. Sources likewise from
    /// `inherited`, or packed from the sampled coordinates, unless `source_row` is empty.
    /// Returns how many texels it did.
    ///
    /// # Safety
    /// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA.
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    pub(super) unsafe fn downsample_row_avx512(
        src: &[f32],
        inherited: Option<&[u32]>,
        (sw, sh): (usize, usize),
        py: usize,
        z_row: &mut [f32],
        source_row: &mut [u32],
    ) -> usize {
        let with_sources = !source_row.is_empty();
        let dw = if with_sources {
            z_row.len().min(source_row.len())
        } else {
            z_row.len()
        };
        let ox = py & 1;
        // Rows of the even and the odd texels (sample_of's clamp, for a 1-row level).
        let (ra, rb) = (2 * py, (2 * py + 1).min(sh - 1));
        if ra >= sh || rb * sw + sw > src.len() || inherited.is_some_and(|s| s.len() < src.len()) {
            return 0;
        }
        let evens = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
        let odd_lanes: __mmask16 = 0xAAAA;
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        // pack_source(sx, sy) for lane j of the block at x: sx = 2(x + j) + ox, sy = ra or rb.
        let rows = _mm512_mask_blend_epi32(
            odd_lanes,
            _mm512_set1_epi32((ra << 16) as i32),
            _mm512_set1_epi32((rb << 16) as i32),
        );
        let columns = _mm512_add_epi32(_mm512_add_epi32(lane, lane), _mm512_set1_epi32(ox as i32));
        let mut x = 0;
        // Columns 2x + ox .. 2x + ox + 32 of both rows are read.
        while x + 16 <= dw && 2 * x + ox + 32 <= sw {
            let (a, b) = (ra * sw + 2 * x + ox, rb * sw + 2 * x + ox);
            // SAFETY: a + 32 ≤ ra·sw + sw ≤ src.len(), likewise b; x + 16 ≤ dw.
            unsafe {
                let even_of = |i: usize| {
                    let p = src.as_ptr().add(i);
                    _mm512_permutex2var_ps(_mm512_loadu_ps(p), evens, _mm512_loadu_ps(p.add(16)))
                };
                let z = _mm512_mask_blend_ps(odd_lanes, even_of(a), even_of(b));
                _mm512_storeu_ps(z_row.as_mut_ptr().add(x), z);
                if !with_sources {
                    x += 16;
                    continue;
                }
                let source = match inherited {
                    Some(s) => {
                        let even_of = |i: usize| {
                            let p = s.as_ptr().add(i).cast::<__m512i>();
                            _mm512_permutex2var_epi32(
                                _mm512_loadu_si512(p),
                                evens,
                                _mm512_loadu_si512(p.add(1)),
                            )
                        };
                        _mm512_mask_blend_epi32(odd_lanes, even_of(a), even_of(b))
                    }
                    None => _mm512_or_si512(_mm512_add_epi32(columns, _mm512_set1_epi32(2 * x as i32)), rows),
                };
                _mm512_storeu_si512(source_row.as_mut_ptr().add(x).cast(), source);
            }
            x += 16;
        }
        x
    }

    /// Whether [`tap_sums_avx512`] may pack the taps of pixels with disk radii `disk` into
    /// 16-bit halves: each offset is at most `disk·(1 + 1e-6)` pixels, so with disks below
    /// 16 000 and sides up to 2¹⁴ every unclamped coordinate stays inside ±2¹⁵ (and the
    /// pyramid's sources follow the rotated-grid rule: sides of at least 32).
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    fn packed_taps_fit(levels: &Levels, disk: __m512) -> bool {
        levels.packable && _mm512_cmp_ps_mask::<_CMP_LT_OQ>(disk, _mm512_set1_ps(16_000.0)) == 0xFFFF
    }

    /// `round_unit_range` of 16 lanes in [0, 2²³].
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    fn round_unit_range_avx512(v: __m512) -> __m512i {
        let whole = _mm512_cvttps_epu32(v);
        let fraction = _mm512_sub_ps(v, _mm512_cvtepu32_ps(whole));
        let up = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(fraction, _mm512_set1_ps(0.5));
        _mm512_mask_add_epi32(whole, up, whole, _mm512_set1_epi32(1))
    }

    /// The interior store of [`super::obscurance_quad_row`] for L = 16: `pack_visibility` and
    /// `pack_key` lane-wise, background pixels keep 255 and 65535.
    ///
    /// # Safety
    /// The CPU must have AVX-512 F/BW/CD/DQ/VL, and `L` must be 16.
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    pub(super) unsafe fn store_block_avx512<const L: usize>(
        a: &[f32; L],
        z: &[f32; L],
        key_far_z: f32,
        vis: &mut [u8; L],
        key: &mut [u16; L],
    ) {
        assert_eq!(L, 16);
        let (zero, one) = (_mm512_setzero_ps(), _mm512_set1_ps(1.0));
        let clamp01 = |v: __m512| _mm512_min_ps(_mm512_max_ps(v, zero), one);
        // SAFETY: both hold 16 f32.
        let (a, z) = unsafe { (_mm512_loadu_ps(a.as_ptr()), _mm512_loadu_ps(z.as_ptr())) };
        let background = _mm512_cmp_ps_mask::<_CMP_LE_OQ>(z, _mm512_set1_ps(BACKGROUND_Z));
        let v = round_unit_range_avx512(_mm512_mul_ps(clamp01(a), _mm512_set1_ps(255.0)));
        let k = round_unit_range_avx512(_mm512_mul_ps(
            clamp01(_mm512_div_ps(z, _mm512_set1_ps(key_far_z))),
            _mm512_set1_ps(65535.0),
        ));
        let v = _mm512_mask_blend_epi32(background, v, _mm512_set1_epi32(255));
        let k = _mm512_mask_blend_epi32(background, k, _mm512_set1_epi32(KEY_MAX as i32));
        // SAFETY: `vis` holds 16 bytes and `key` 16 u16.
        unsafe {
            _mm_storeu_si128(vis.as_mut_ptr().cast(), _mm512_cvtepi32_epi8(v));
            _mm256_storeu_si256(key.as_mut_ptr().cast(), _mm512_cvtepi32_epi16(k));
        }
    }

    /// AVX-512 version of [`super::tap_sums`] for L = 16.
    ///
    /// With `PACKED` the tap addresses are computed on (x, y) pairs of 16-bit halves: one
    /// shift, one clamp and one multiply-add per tap for both axes, and the source pixel of
    /// a deeper texel comes from the rotated-grid rule ([`SOURCE_OFFSETS`]) instead of a
    /// second gather. That is exact only where every unclamped tap coordinate fits in i16,
    /// the image's sides in 14 bits and the rule holds for the pyramid, which the caller
    /// checks per block with [`packed_taps_fit`].
    ///
    /// # Safety
    /// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA, and `L` must be 16.
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    pub(super) unsafe fn tap_sums_avx512<
        const L: usize,
        const F: u32,
        const PACKED: bool,
        const RULE: bool,
    >(
        u: &SaoUniforms,
        taps: &[SpiralTap],
        zs: &ZPyramid,
        levels: &Levels,
        p: &TapLanes<L>,
    ) -> [f32; L] {
        assert_eq!(L, 16);
        // The gathers below read `sources` only without the rule.
        assert!(if RULE { levels.rule } else { zs.has_sources() });
        assert!(!PACKED || RULE);
        // SAFETY (loads and stores below): L = 16 f32 lanes, one __m512.
        let ld = |a: &[f32; L]| unsafe { _mm512_loadu_ps(a.as_ptr()) };
        let (disk_cos, disk_sin, disk) = (ld(&p.disk_cos), ld(&p.disk_sin), ld(&p.disk));
        let (cx, cy, cz) = (ld(&p.c[0]), ld(&p.c[1]), ld(&p.c[2]));
        let (nx, ny, nz) = (ld(&p.n[0]), ld(&p.n[1]), ld(&p.n[2]));
        let lane = _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
        let xi = _mm512_add_epi32(_mm512_set1_epi32(p.x), lane);
        let yi = _mm512_set1_epi32(p.y);
        let xy = _mm512_or_si512(xi, _mm512_slli_epi32::<16>(yi));
        // SAFETY: 8 i32 are one __m256i.
        let tables = |t: &[i32; 8]| _mm512_castsi256_si512(unsafe { _mm256_loadu_si256(t.as_ptr().cast()) });
        let widths = tables(&levels.width);
        let row_steps = tables(&levels.row_steps);
        let last_xs = tables(&levels.last_x);
        let last_ys = tables(&levels.last_y);
        let last_xys = tables(&levels.last_xy);
        let offsets = tables(&levels.offset.map(|o| o as i32));
        let (pi0, pi1, pi2, pi3) = (
            _mm512_set1_ps(u.proj_info[0]),
            _mm512_set1_ps(u.proj_info[1]),
            _mm512_set1_ps(u.proj_info[2]),
            _mm512_set1_ps(u.proj_info[3]),
        );
        let ortho = u.is_orthographic();
        let use_mip = u.flags & FLAG_USE_MIP != 0;
        let (zero, one) = (_mm512_setzero_ps(), _mm512_set1_ps(1.0));
        let izero = _mm512_setzero_si512();
        let exp_bias = _mm512_set1_epi32(127 + LOG_MAX_OFFSET);
        let max_mip = _mm512_set1_epi32(MAX_MIP_LEVEL as i32);
        let lo16 = _mm512_set1_epi32(0xFFFF);
        // Bits of 2²³ and the float 2²³ − ½: (2²³ + s) − (2²³ − ½) = s + ½ exactly, for the
        // 16-bit source coordinates s, in two operations instead of convert and add.
        let magic = _mm512_set1_epi32(0x4B00_0000);
        let magic_half = _mm512_set1_ps(8_388_608.0 - 0.5);
        let (r2, inv_r2, bias) = (
            _mm512_set1_ps(u.radius_sq),
            _mm512_set1_ps(u.inv_radius_sq),
            _mm512_set1_ps(u.bias),
        );
        let eps = _mm512_set1_ps(EPSILON);
        let all = zs.all_levels().as_ptr();
        // `sources` from level 1's first texel on: indexed by the same idx as `all`, read
        // only by lanes with m ≥ 1, whose idx is at least `sources_base`.
        let sources = zs.sources().as_ptr().wrapping_sub(levels.sources_base as usize);
        // SAFETY: SOURCE_OFFSETS holds 32 u32, two __m512i.
        let (rule_lo, rule_hi) = unsafe {
            let t = SOURCE_OFFSETS.as_ptr().cast::<__m512i>();
            (_mm512_loadu_si512(t), _mm512_loadu_si512(t.add(1)))
        };
        let parities = _mm512_set1_epi32(0x1_0001);
        // Tap t's z (gathered) and source pixel. The loop issues tap i + 2's gather before
        // tap i's arithmetic: the arithmetic then finds its z (nearly) landed instead of
        // waiting for it in the scheduler, where it blocks later taps (measured: the pass
        // is ~7 % faster than in tap order; one tap ahead gave half of that, three no more).
        let fetch = |t: &SpiralTap| {
            let (tx, ty) = (_mm512_set1_ps(t.x), _mm512_set1_ps(t.y));
            // tap_offset: |offset| ≤ disk·(1 + 1e-6) with disk ≤ MAX_DISK_RADIUS, never NaN;
            // truncation alone differs from it only past ±2²⁴, where both clamp to the
            // same edge texel below.
            let ox = _mm512_cvttps_epi32(_mm512_sub_ps(
                _mm512_mul_ps(tx, disk_cos),
                _mm512_mul_ps(ty, disk_sin),
            ));
            let oy = _mm512_cvttps_epi32(_mm512_add_ps(
                _mm512_mul_ps(ty, disk_cos),
                _mm512_mul_ps(tx, disk_sin),
            ));
            let ss_r = _mm512_mul_ps(_mm512_set1_ps(t.alpha), disk);
            let m = if use_mip {
                // ss_r ≥ +0, so the shift leaves the biased exponent alone (no sign bit);
                // max(e − bias, 0) is a saturating 16-bit subtraction (e < 256).
                let e = _mm512_srli_epi32::<23>(_mm512_castps_si512(ss_r));
                _mm512_min_epu32(_mm512_subs_epu16(e, exp_bias), max_mip)
            } else {
                izero
            };
            // The clamped level-m texel as (x, y) 16-bit halves, and its row-major index.
            let (own, row_major, m2) = if PACKED {
                // m in both halves, for the 16-bit shifts.
                let m2 = _mm512_or_si512(m, _mm512_slli_epi32::<16>(m));
                let o = _mm512_ternarylogic_epi32::<0xEA>(ox, lo16, _mm512_slli_epi32::<16>(oy));
                let own = _mm512_min_epi16(
                    _mm512_max_epi16(_mm512_srav_epi16(_mm512_add_epi16(o, xy), m2), izero),
                    _mm512_permutexvar_epi32(m, last_xys),
                );
                (
                    own,
                    _mm512_madd_epi16(own, _mm512_permutexvar_epi32(m, row_steps)),
                    m2,
                )
            } else {
                let mx = _mm512_min_epi32(
                    _mm512_max_epi32(_mm512_srav_epi32(_mm512_add_epi32(xi, ox), m), izero),
                    _mm512_permutexvar_epi32(m, last_xs),
                );
                let my = _mm512_min_epi32(
                    _mm512_max_epi32(_mm512_srav_epi32(_mm512_add_epi32(yi, oy), m), izero),
                    _mm512_permutexvar_epi32(m, last_ys),
                );
                let own = _mm512_or_si512(mx, _mm512_slli_epi32::<16>(my));
                let row_major = if levels.narrow {
                    // mx·1 + my·width on the packed pair: one multiply-add of 16-bit halves.
                    _mm512_madd_epi16(own, _mm512_permutexvar_epi32(m, row_steps))
                } else {
                    _mm512_add_epi32(_mm512_mullo_epi32(my, _mm512_permutexvar_epi32(m, widths)), mx)
                };
                (own, row_major, _mm512_or_si512(m, _mm512_slli_epi32::<16>(m)))
            };
            let idx = _mm512_add_epi32(_mm512_permutexvar_epi32(m, offsets), row_major);
            // SAFETY: the texel lies inside level m, so idx inside `all`.
            let zq = unsafe { _mm512_i32gather_ps::<4>(idx, all.cast()) };
            let source = if RULE {
                // The source by the rotated-grid rule (the caller checked that it holds):
                // (x, y)·2^m plus SOURCE_OFFSETS[4m + 2(x & 1) + (y & 1)], for both halves.
                let rule = _mm512_add_epi32(
                    _mm512_slli_epi32::<2>(m),
                    _mm512_madd_epi16(_mm512_and_si512(own, parities), _mm512_set1_epi32(2 | 1 << 16)),
                );
                _mm512_add_epi16(
                    _mm512_sllv_epi16(own, m2),
                    _mm512_permutex2var_epi32(rule_lo, rule, rule_hi),
                )
            } else {
                // Level 0 positions are the clamped pixel itself; deeper levels look it up.
                let deep = _mm512_test_epi32_mask(m, m);
                // SAFETY: lanes with m ≥ 1 read sources[idx − offset(1)], inside levels 1..=5.
                unsafe { _mm512_mask_i32gather_epi32::<4>(own, deep, idx, sources.cast()) }
            };
            (zq, source)
        };
        let mut sum = zero;
        let Some(first) = taps.first() else {
            return [0.0; L];
        };
        // A fetched tap's v·v and v·n − β.
        let dots = |zq: __m512, source: __m512i| {
            let sx = _mm512_castsi512_ps(_mm512_ternarylogic_epi32::<0xEA>(source, lo16, magic));
            let sy = _mm512_castsi512_ps(_mm512_or_si512(_mm512_srli_epi32::<16>(source), magic));
            // u.tap_vector and tap_dots.
            let ax = _mm512_fmadd_ps(_mm512_sub_ps(sx, magic_half), pi0, pi2);
            let ay = _mm512_fmadd_ps(_mm512_sub_ps(sy, magic_half), pi1, pi3);
            let scale = if ortho { one } else { zq };
            let vx = _mm512_fmsub_ps(ax, scale, cx);
            let vy = _mm512_fmsub_ps(ay, scale, cy);
            let vz = _mm512_sub_ps(zq, cz);
            let vv = _mm512_fmadd_ps(vx, vx, _mm512_fmadd_ps(vy, vy, _mm512_mul_ps(vz, vz)));
            let vn_b = _mm512_fmadd_ps(vx, nx, _mm512_fmadd_ps(vy, ny, _mm512_fmsub_ps(vz, nz, bias)));
            (vv, vn_b)
        };
        let accumulate = |sum: __m512, (vv, vn_b): (__m512, __m512)| {
            let inside = |vv| _mm512_mask_blend_ps(_mm512_cmp_ps_mask::<_CMP_LT_OQ>(vv, r2), zero, one);
            let (a, b) = falloff_factors!(
                F,
                (vv, vn_b),
                (r2, inv_r2, eps, zero, one),
                [
                    _mm512_add_ps,
                    _mm512_sub_ps,
                    _mm512_mul_ps,
                    _mm512_div_ps,
                    _mm512_max_ps,
                    _mm512_set1_ps
                ],
                inside
            );
            // falloff_kernel's factors, the product fused into the sum.
            _mm512_fmadd_ps(a, b, sum)
        };
        // Fetched taps i and i + 1 (the second unused past the last tap), and tap i − 1's
        // dot products: its falloff joins the sum one tap late, so that the division's
        // latency does not hold the sum's uops in the scheduler either (~2 % faster).
        let mut next = fetch(first);
        let mut after = taps.get(1).map(&fetch).unwrap_or(next);
        let mut prev = None;
        for i in 0..taps.len() {
            let (zq, source) = next;
            next = after;
            if let Some(t) = taps.get(i + 2) {
                after = fetch(t);
            }
            let d = dots(zq, source);
            if let Some(p) = prev {
                sum = accumulate(sum, p);
            }
            prev = Some(d);
        }
        if let Some(p) = prev {
            sum = accumulate(sum, p);
        }
        let mut out = [0.0f32; L];
        // SAFETY: `out` holds 16 f32.
        unsafe { _mm512_storeu_ps(out.as_mut_ptr(), sum) };
        out
    }

    /// AVX2 version of [`super::tap_sums`] for L = 8.
    ///
    /// # Safety
    /// The CPU must have AVX2, and `L` must be 8.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn tap_sums_avx2<const L: usize, const F: u32, const RULE: bool>(
        u: &SaoUniforms,
        taps: &[SpiralTap],
        zs: &ZPyramid,
        levels: &Levels,
        p: &TapLanes<L>,
    ) -> [f32; L] {
        assert_eq!(L, 8);
        // The source gather below reads `sources` only without the rule.
        assert!(if RULE { levels.rule } else { zs.has_sources() });
        // SAFETY (loads and stores below): L = 8 f32 lanes, one __m256.
        let ld = |a: &[f32; L]| unsafe { _mm256_loadu_ps(a.as_ptr()) };
        let (disk_cos, disk_sin, disk) = (ld(&p.disk_cos), ld(&p.disk_sin), ld(&p.disk));
        let (cx, cy, cz) = (ld(&p.c[0]), ld(&p.c[1]), ld(&p.c[2]));
        let (nx, ny, nz) = (ld(&p.n[0]), ld(&p.n[1]), ld(&p.n[2]));
        let xi = _mm256_add_epi32(_mm256_set1_epi32(p.x), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
        let yi = _mm256_set1_epi32(p.y);
        // SAFETY: 8 i32 are one __m256i.
        let tables = |t: &[i32; 8]| unsafe { _mm256_loadu_si256(t.as_ptr().cast()) };
        let widths = tables(&levels.width);
        let last_xs = tables(&levels.last_x);
        let last_ys = tables(&levels.last_y);
        let offsets = tables(&levels.offset.map(|o| o as i32));
        let base = _mm256_set1_epi32(levels.sources_base as i32);
        let (pi0, pi1, pi2, pi3) = (
            _mm256_set1_ps(u.proj_info[0]),
            _mm256_set1_ps(u.proj_info[1]),
            _mm256_set1_ps(u.proj_info[2]),
            _mm256_set1_ps(u.proj_info[3]),
        );
        let ortho = u.is_orthographic();
        let use_mip = u.flags & FLAG_USE_MIP != 0;
        let (zero, half, one) = (_mm256_setzero_ps(), _mm256_set1_ps(0.5), _mm256_set1_ps(1.0));
        let izero = _mm256_setzero_si256();
        let exp_bias = _mm256_set1_epi32(127 + LOG_MAX_OFFSET);
        let max_mip = _mm256_set1_epi32(MAX_MIP_LEVEL as i32);
        let lo16 = _mm256_set1_epi32(0xFFFF);
        let (r2, inv_r2, bias) = (
            _mm256_set1_ps(u.radius_sq),
            _mm256_set1_ps(u.inv_radius_sq),
            _mm256_set1_ps(u.bias),
        );
        let eps = _mm256_set1_ps(EPSILON);
        let all = zs.all_levels().as_ptr();
        let sources = zs.sources().as_ptr();
        // SOURCE_OFFSETS of level m for parities (x, y) = (0, 1) and (1, 0), as (x, y)
        // halves: the rule's constant is their sum weighted by the parities (that of (1, 1)
        // is the sum of both).
        let rule_table = |k: usize| {
            let t: [i32; 8] = std::array::from_fn(|m| SOURCE_OFFSETS.get(4 * m + k).map_or(0, |&o| o as i32));
            // SAFETY: 8 i32 are one __m256i.
            unsafe { _mm256_loadu_si256(t.as_ptr().cast()) }
        };
        let (rule_y, rule_x) = (rule_table(1), rule_table(2));
        let one_i = _mm256_set1_epi32(1);
        // As in the AVX-512 version: truncation alone equals tap_offset here.
        let offset = |v: __m256| _mm256_cvttps_epi32(v);
        // Tap t's z and source pixel, gathered two taps ahead of the arithmetic (as in the
        // AVX-512 loop).
        let fetch = |t: &SpiralTap| {
            let (tx, ty) = (_mm256_set1_ps(t.x), _mm256_set1_ps(t.y));
            let px = _mm256_add_epi32(
                xi,
                offset(_mm256_sub_ps(
                    _mm256_mul_ps(tx, disk_cos),
                    _mm256_mul_ps(ty, disk_sin),
                )),
            );
            let py = _mm256_add_epi32(
                yi,
                offset(_mm256_add_ps(
                    _mm256_mul_ps(ty, disk_cos),
                    _mm256_mul_ps(tx, disk_sin),
                )),
            );
            let ss_r = _mm256_mul_ps(_mm256_set1_ps(t.alpha), disk);
            let m = if use_mip {
                // ss_r ≥ +0: no sign bit above the exponent.
                let e = _mm256_srli_epi32::<23>(_mm256_castps_si256(ss_r));
                _mm256_min_epi32(_mm256_max_epi32(_mm256_sub_epi32(e, exp_bias), izero), max_mip)
            } else {
                izero
            };
            let lw = _mm256_permutevar8x32_epi32(widths, m);
            let mx = _mm256_min_epi32(
                _mm256_max_epi32(_mm256_srav_epi32(px, m), izero),
                _mm256_permutevar8x32_epi32(last_xs, m),
            );
            let my = _mm256_min_epi32(
                _mm256_max_epi32(_mm256_srav_epi32(py, m), izero),
                _mm256_permutevar8x32_epi32(last_ys, m),
            );
            let idx = _mm256_add_epi32(
                _mm256_permutevar8x32_epi32(offsets, m),
                _mm256_add_epi32(_mm256_mullo_epi32(my, lw), mx),
            );
            // SAFETY: mx < lw and my < lh, so idx lies inside level m of `all`.
            let zq = unsafe { _mm256_i32gather_ps::<4>(all, idx) };
            let own = _mm256_or_si256(mx, _mm256_slli_epi32::<16>(my));
            let packed = if RULE {
                // The source by the rotated-grid rule (the caller checked that it holds), on
                // (x, y) halves: (x, y)·2^m (each stays below 2¹⁶) plus the level's constant
                // for (x & 1, y & 1).
                let odd_x = _mm256_sub_epi32(izero, _mm256_and_si256(mx, one_i));
                let odd_y = _mm256_sub_epi32(izero, _mm256_and_si256(my, one_i));
                let rule = _mm256_add_epi32(
                    _mm256_and_si256(_mm256_permutevar8x32_epi32(rule_y, m), odd_y),
                    _mm256_and_si256(_mm256_permutevar8x32_epi32(rule_x, m), odd_x),
                );
                _mm256_add_epi32(_mm256_sllv_epi32(own, m), rule)
            } else {
                let deep = _mm256_cmpgt_epi32(m, izero);
                // SAFETY: for m ≥ 1, idx − offset(1) indexes `sources` (levels 1..=5).
                unsafe {
                    _mm256_mask_i32gather_epi32::<4>(own, sources.cast(), _mm256_sub_epi32(idx, base), deep)
                }
            };
            (zq, packed)
        };
        let mut sum = zero;
        let Some(first) = taps.first() else {
            return [0.0; L];
        };
        let mut next = fetch(first);
        let mut after = taps.get(1).map(&fetch).unwrap_or(next);
        for i in 0..taps.len() {
            let (zq, packed) = next;
            next = after;
            if let Some(t) = taps.get(i + 2) {
                after = fetch(t);
            }
            let sx = _mm256_cvtepi32_ps(_mm256_and_si256(packed, lo16));
            let sy = _mm256_cvtepi32_ps(_mm256_srli_epi32::<16>(packed));
            // u.tap_vector and tap_dots.
            let ax = _mm256_fmadd_ps(_mm256_add_ps(sx, half), pi0, pi2);
            let ay = _mm256_fmadd_ps(_mm256_add_ps(sy, half), pi1, pi3);
            let scale = if ortho { one } else { zq };
            let vx = _mm256_fmsub_ps(ax, scale, cx);
            let vy = _mm256_fmsub_ps(ay, scale, cy);
            let vz = _mm256_sub_ps(zq, cz);
            let vv = _mm256_fmadd_ps(vx, vx, _mm256_fmadd_ps(vy, vy, _mm256_mul_ps(vz, vz)));
            let vn_b = _mm256_fmadd_ps(vx, nx, _mm256_fmadd_ps(vy, ny, _mm256_fmsub_ps(vz, nz, bias)));
            let inside = |vv| _mm256_and_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(vv, r2), one);
            let (a, b) = falloff_factors!(
                F,
                (vv, vn_b),
                (r2, inv_r2, eps, zero, one),
                [
                    _mm256_add_ps,
                    _mm256_sub_ps,
                    _mm256_mul_ps,
                    _mm256_div_ps,
                    _mm256_max_ps,
                    _mm256_set1_ps
                ],
                inside
            );
            // falloff_kernel's factors, the product fused into the sum.
            sum = _mm256_fmadd_ps(a, b, sum);
        }
        let mut out = [0.0f32; L];
        // SAFETY: `out` holds 8 f32.
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), sum) };
        out
    }

    /// The 16-pixel blocks of one blur row from `x` while `x + 16 ≤ hi`, each
    /// [`super::blur_block`] lane-wise, stored as `O`; returns the first x not done.
    /// Tap k of the block at x reads from `starts[k] + x − back`; the centre is `row + x`.
    /// Does nothing where `x < back`.
    ///
    /// # Safety
    /// The CPU must have AVX-512 F/BW/CD/DQ/VL.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    pub(super) unsafe fn blur_blocks_avx512<O: BlurOutput>(
        vis: &[u8],
        keys: &[u16],
        row: usize,
        (starts, back): (&[usize], usize),
        weights: &[f32],
        edge: f32,
        mut x: usize,
        hi: usize,
        out: &mut [O],
    ) -> usize {
        assert_eq!(starts.len(), weights.len());
        assert!(starts.len() <= 2 * MAX_BLUR_RADIUS as usize + 1);
        let n = vis.len().min(keys.len());
        // Every load below reads 16 values from start + x − back or row + x, x + 16 ≤ hi.
        let last = hi.saturating_sub(16);
        if x < back
            || hi < 16
            || row + last + 16 > n
            || starts.iter().any(|&s| s + last + 16 > n + back)
            || hi > out.len()
        {
            return x;
        }
        let mut wk = [_mm512_setzero_ps(); 2 * MAX_BLUR_RADIUS as usize + 1];
        for (w, &v) in wk.iter_mut().zip(weights) {
            *w = _mm512_set1_ps(v);
        }
        let wk = &wk[..weights.len()];
        let (vp, kp) = (vis.as_ptr(), keys.as_ptr());
        // SAFETY (loads): i + 16 ≤ n for every i = start + x or row + x used, checked above.
        let load = |i: usize| unsafe {
            (
                _mm512_cvtepi32_ps(_mm512_cvtepu8_epi32(_mm_loadu_si128(vp.add(i).cast()))),
                _mm256_loadu_si256(kp.add(i).cast()),
            )
        };
        let unpack_k = |k: __m256i| _mm512_cvtepi32_ps(_mm512_cvtepu16_epi32(k));
        let v_max = _mm512_set1_ps(255.0);
        let edge = _mm512_set1_ps(edge);
        let key_max = _mm256_set1_epi16(KEY_MAX as i16);
        while x + 16 <= hi {
            let at = x;
            x += 16;
            let (cv, ck) = load(row + at);
            let background = _mm256_cmpeq_epi16_mask(ck, key_max) as __mmask16;
            let dst = &mut out[at..at + 16];
            if background == 0xFFFF {
                // All background: every pixel passes through.
                store(dst, _mm512_div_ps(cv, v_max));
                continue;
            }
            let kc = unpack_k(ck);
            let [mut result] = blur_sums_avx512([kc], wk, edge, |k, _| {
                let (tv, tk) = load(starts[k] + at - back);
                (tv, unpack_k(tk))
            });
            if background != 0 {
                result = _mm512_mask_div_ps(result, background, cv, v_max);
            }
            store(dst, result);
        }
        x
    }

    /// One blur tap of [`super::blur_block`] on 16 lanes: the tap's values `tv` and keys `tk`
    /// with weight `w` into the weighted sum and the total of the pixels with keys `kc`.
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    fn blur_tap_avx512(
        (sum, total): (__m512, __m512),
        kc: __m512,
        w: __m512,
        edge: __m512,
        (tv, tk): (__m512, __m512),
    ) -> (__m512, __m512) {
        let diff = _mm512_castsi512_ps(_mm512_and_si512(
            _mm512_castps_si512(_mm512_sub_ps(tk, kc)),
            _mm512_set1_epi32(0x7FFF_FFFF),
        ));
        let keep = _mm512_max_ps(
            _mm512_fnmadd_ps(edge, diff, _mm512_set1_ps(1.0)),
            _mm512_setzero_ps(),
        );
        let weight = _mm512_mul_ps(w, keep);
        (_mm512_fmadd_ps(weight, tv, sum), _mm512_add_ps(total, weight))
    }

    /// [`super::blur_block`]'s quotient of a weighted sum and total.
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    fn blur_quotient_avx512((sum, total): (__m512, __m512)) -> __m512 {
        _mm512_div_ps(
            sum,
            _mm512_mul_ps(
                _mm512_add_ps(total, _mm512_set1_ps(BLUR_WEIGHT_EPSILON)),
                _mm512_set1_ps(255.0),
            ),
        )
    }

    /// [`super::blur_block`]'s sums and quotients for N 16-pixel blocks with centre keys
    /// `kc`, side by side (their sums are independent chains): `tap(k, b)` gives tap k's 16
    /// values and keys of block b as f32.
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    fn blur_sums_avx512<const N: usize>(
        kc: [__m512; N],
        wk: &[__m512],
        edge: __m512,
        mut tap: impl FnMut(usize, usize) -> (__m512, __m512),
    ) -> [__m512; N] {
        let mut acc = [(_mm512_setzero_ps(), _mm512_setzero_ps()); N];
        for (k, &w) in wk.iter().enumerate() {
            for b in 0..N {
                acc[b] = blur_tap_avx512(acc[b], kc[b], w, edge, tap(k, b));
            }
        }
        acc.map(|a| blur_quotient_avx512(a))
    }

    /// The vertical blur of two rows a stride apart, in 16-pixel blocks from x = 0: the
    /// first row's tap k and the second's tap k − 1 read row `rows[k]` (clamped, row-major
    /// start), which is loaded and converted once for both. Per pixel the same operations
    /// in the same order as [`blur_blocks_avx512`]. Returns the first x not done (the last
    /// `w mod 16` pixels).
    ///
    /// # Safety
    /// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA.
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    pub(super) unsafe fn blur_pair_v_avx512<O: BlurOutput>(
        vis: &[u8],
        keys: &[u16],
        rows: &[usize],
        weights: &[f32],
        edge: f32,
        first: &mut [O],
        second: &mut [O],
    ) -> usize {
        let taps = weights.len();
        assert!(taps % 2 == 1 && taps <= 2 * MAX_BLUR_RADIUS as usize + 1 && rows.len() == taps + 1);
        let w = first.len().min(second.len());
        if rows.iter().any(|&r| r + w > vis.len().min(keys.len())) {
            return 0;
        }
        let mut wk = [_mm512_setzero_ps(); 2 * MAX_BLUR_RADIUS as usize + 1];
        for (w, &v) in wk.iter_mut().zip(weights) {
            *w = _mm512_set1_ps(v);
        }
        let wk = &wk[..taps];
        let (vp, kp) = (vis.as_ptr(), keys.as_ptr());
        // SAFETY (loads): i = rows[k] + x with x + 16 ≤ w, so i + 16 ≤ both lengths (checked
        // above).
        let load = |i: usize| unsafe {
            (
                _mm512_cvtepi32_ps(_mm512_cvtepu8_epi32(_mm_loadu_si128(vp.add(i).cast()))),
                _mm512_cvtepi32_ps(_mm512_cvtepu16_epi32(_mm256_loadu_si256(kp.add(i).cast()))),
            )
        };
        let edge = _mm512_set1_ps(edge);
        let mut x = 0;
        while x + 16 <= w {
            let at = x;
            let n = if x + 32 <= w { 2 } else { 1 };
            x += 16 * n;
            let (a, b) = (&mut first[at..at + 16 * n], &mut second[at..at + 16 * n]);
            let load = |row: usize, j: usize| load(row + at + 16 * j);
            if n == 2 {
                blur_pair_v_blocks::<2, O>(load, rows, wk, edge, a, b);
            } else {
                blur_pair_v_blocks::<1, O>(load, rows, wk, edge, a, b);
            }
        }
        x
    }

    /// N 16-pixel column blocks of [`blur_pair_v_avx512`], side by side: `load(row, j)` gives
    /// block j's values and keys of the row starting at `row` as f32.
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    fn blur_pair_v_blocks<const N: usize, O: BlurOutput>(
        load: impl Fn(usize, usize) -> (__m512, __m512),
        rows: &[usize],
        wk: &[__m512],
        edge: __m512,
        first: &mut [O],
        second: &mut [O],
    ) {
        let (taps, last) = (wk.len(), rows.len() - 1);
        let centre = taps / 2;
        let ca: [(__m512, __m512); N] = std::array::from_fn(|j| load(rows[centre], j));
        let cb: [(__m512, __m512); N] = std::array::from_fn(|j| load(rows[centre + 1], j));
        let key_max = _mm512_set1_ps(KEY_MAX as f32);
        let bg_a = ca.map(|(_, k)| _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(k, key_max));
        let bg_b = cb.map(|(_, k)| _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(k, key_max));
        let v_max = _mm512_set1_ps(255.0);
        let mut results = [(_mm512_setzero_ps(), _mm512_setzero_ps()); N];
        if bg_a != [0xFFFF; N] || bg_b != [0xFFFF; N] {
            let zero = (_mm512_setzero_ps(), _mm512_setzero_ps());
            let (mut a, mut b) = ([zero; N], [zero; N]);
            for j in 0..N {
                a[j] = blur_tap_avx512(a[j], ca[j].1, wk[0], edge, load(rows[0], j));
            }
            for k in 1..last {
                for j in 0..N {
                    let tap = load(rows[k], j);
                    a[j] = blur_tap_avx512(a[j], ca[j].1, wk[k], edge, tap);
                    b[j] = blur_tap_avx512(b[j], cb[j].1, wk[k - 1], edge, tap);
                }
            }
            for j in 0..N {
                b[j] = blur_tap_avx512(b[j], cb[j].1, wk[last - 1], edge, load(rows[last], j));
                results[j] = (blur_quotient_avx512(a[j]), blur_quotient_avx512(b[j]));
            }
        }
        for j in 0..N {
            for (dst, result, cv, bg) in [
                (&mut first[16 * j..16 * j + 16], results[j].0, ca[j].0, bg_a[j]),
                (&mut second[16 * j..16 * j + 16], results[j].1, cb[j].0, bg_b[j]),
            ] {
                let result = match bg {
                    0 => result,
                    // All background: every pixel passes through.
                    0xFFFF => _mm512_div_ps(cv, v_max),
                    _ => _mm512_mask_div_ps(result, bg, cv, v_max),
                };
                store(dst, result);
            }
        }
    }

    /// The horizontal blur of the `w`-pixel row at `row` in 16-pixel blocks from x = 0, as
    /// [`blur_blocks_avx512`] with tap k of the pixel at x at `x − back + k·stride` clamped
    /// to the row (the scalar [`super::blur_pixel`]'s clamp): the row's values and keys are
    /// converted to f32, edge-replicated, once per chunk of blocks rather than once per tap.
    /// Returns the first x not done (the row's last `w mod 16` pixels).
    ///
    /// # Safety
    /// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA.
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    pub(super) unsafe fn blur_row_h_avx512<O: BlurOutput>(
        vis: &[u8],
        keys: &[u16],
        (row, w, stride, back): (usize, usize, usize, usize),
        weights: &[f32],
        edge: f32,
        out: &mut [O],
    ) -> usize {
        assert!(weights.len() <= 2 * MAX_BLUR_RADIUS as usize + 1);
        assert!((weights.len() - 1) * stride == 2 * back && 2 * back <= ROW_REACH);
        if row + w > vis.len().min(keys.len()) || w > out.len() || w == 0 {
            return 0;
        }
        let (mut x, hi) = (0, w);
        let mut wk = [_mm512_setzero_ps(); 2 * MAX_BLUR_RADIUS as usize + 1];
        for (w, &v) in wk.iter_mut().zip(weights) {
            *w = _mm512_set1_ps(v);
        }
        let wk = &wk[..weights.len()];
        let edge = _mm512_set1_ps(edge);
        let mut fv = [0.0f32; ROW_CHUNK + ROW_REACH + 16];
        let mut fk = [0.0f32; ROW_CHUNK + ROW_REACH + 16];
        let (vp, kp) = (vis.as_ptr(), keys.as_ptr());
        while x + 16 <= hi {
            let blocks = ((hi - x) / 16).min(ROW_CHUNK / 16);
            // Row positions x − back ..= x + 16·blocks − 1 + back, clamped to the row, as f32.
            let count = 16 * blocks + 2 * back;
            let mut i = 0;
            while i < count {
                let p = (x + i).wrapping_sub(back);
                if x + i >= back && p + 16 <= w {
                    // SAFETY: row + p + 16 ≤ row + w, inside both slices; i + 16 ≤ count + 15
                    // < fv.len().
                    unsafe {
                        let v =
                            _mm512_cvtepi32_ps(_mm512_cvtepu8_epi32(_mm_loadu_si128(vp.add(row + p).cast())));
                        let k = _mm512_cvtepi32_ps(_mm512_cvtepu16_epi32(_mm256_loadu_si256(
                            kp.add(row + p).cast(),
                        )));
                        _mm512_storeu_ps(fv.as_mut_ptr().add(i), v);
                        _mm512_storeu_ps(fk.as_mut_ptr().add(i), k);
                    }
                    i += 16;
                } else {
                    let p = (x + i).saturating_sub(back).min(w - 1);
                    fv[i] = vis[row + p] as f32;
                    fk[i] = keys[row + p] as f32;
                    i += 1;
                }
            }
            // Blocks in fours, whose sums run side by side; the last few one at a time.
            let mut b = 0;
            while b < blocks {
                let at = x + 16 * b;
                let (fv, fk) = (&fv[16 * b..], &fk[16 * b..]);
                b += if b + 4 <= blocks {
                    blur_h_blocks::<4, O>(fv, fk, (back, stride), wk, edge, &mut out[at..at + 64])
                } else {
                    blur_h_blocks::<1, O>(fv, fk, (back, stride), wk, edge, &mut out[at..at + 16])
                };
            }
            x += 16 * blocks;
        }
        x
    }

    /// N 16-pixel blocks of [`blur_row_h_avx512`] from f32 values `fv` and keys `fk` whose
    /// first tap of the first pixel is at index 0: the centre is `back` further, tap k at
    /// `k·stride`. Returns N.
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    fn blur_h_blocks<const N: usize, O: BlurOutput>(
        fv: &[f32],
        fk: &[f32],
        (back, stride): (usize, usize),
        wk: &[__m512],
        edge: __m512,
        out: &mut [O],
    ) -> usize {
        assert!(fv.len().min(fk.len()) >= 16 * N + back.max((wk.len() - 1) * stride) && out.len() == 16 * N);
        // SAFETY (loads): every index + 16 ≤ 16·N + max(back, (taps − 1)·stride), checked above.
        let ld = |a: &[f32], at: usize| unsafe { _mm512_loadu_ps(a.as_ptr().add(at)) };
        let centres: [(__m512, __m512); N] =
            std::array::from_fn(|j| (ld(fv, 16 * j + back), ld(fk, 16 * j + back)));
        let key_max = _mm512_set1_ps(KEY_MAX as f32);
        let background = centres.map(|(_, kc)| _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(kc, key_max));
        let results = if background == [0xFFFF; N] {
            // All background: every pixel passes through.
            [_mm512_setzero_ps(); N]
        } else {
            let tap = |k: usize, j: usize| {
                let i = 16 * j + k * stride;
                (ld(fv, i), ld(fk, i))
            };
            blur_sums_avx512(centres.map(|(_, kc)| kc), wk, edge, tap)
        };
        let v_max = _mm512_set1_ps(255.0);
        for j in 0..N {
            let (mut result, cv, bg) = (results[j], centres[j].0, background[j]);
            if bg == 0xFFFF {
                result = _mm512_div_ps(cv, v_max);
            } else if bg != 0 {
                result = _mm512_mask_div_ps(result, bg, cv, v_max);
            }
            store(&mut out[16 * j..16 * j + 16], result);
        }
        N
    }

    /// Stores 16 blurred visibilities as `O`.
    #[inline]
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    fn store<O: BlurOutput>(dst: &mut [O], v: __m512) {
        if O::PACKED {
            let bytes: &mut [u8] = bytemuck::cast_slice_mut(dst);
            assert_eq!(bytes.len(), 16);
            // SAFETY: `bytes` holds 16 bytes.
            unsafe { _mm_storeu_si128(bytes.as_mut_ptr().cast(), pack_visibility_avx512(v)) };
        } else {
            let values: &mut [f32] = bytemuck::cast_slice_mut(dst);
            assert_eq!(values.len(), 16);
            // SAFETY: `values` holds 16 f32.
            unsafe { _mm512_storeu_ps(values.as_mut_ptr(), v) };
        }
    }

    /// `pack_visibility` of the leading multiple of 16 values of `src` into `dst`; returns
    /// how many were done.
    ///
    /// # Safety
    /// The CPU must have AVX-512 F/BW/CD/DQ/VL.
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    pub(super) unsafe fn pack_row_avx512(src: &[f32], dst: &mut [u8]) -> usize {
        let mut done = 0;
        for (o, v) in dst.chunks_exact_mut(16).zip(src.chunks_exact(16)) {
            // SAFETY: both chunks hold 16 values.
            unsafe {
                _mm_storeu_si128(
                    o.as_mut_ptr().cast(),
                    pack_visibility_avx512(_mm512_loadu_ps(v.as_ptr())),
                )
            };
            done += 16;
        }
        done
    }

    /// `pack_visibility` of 16 lanes, as 16 bytes.
    #[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
    fn pack_visibility_avx512(a: __m512) -> __m128i {
        let clamped = _mm512_min_ps(_mm512_max_ps(a, _mm512_setzero_ps()), _mm512_set1_ps(1.0));
        _mm512_cvtepi32_epi8(round_unit_range_avx512(_mm512_mul_ps(
            clamped,
            _mm512_set1_ps(255.0),
        )))
    }

    /// `round_unit_range` of 8 lanes in [0, 2²³]: the whole part plus one where the fraction
    /// is at least ½ (the comparison's all-ones lanes are −1).
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn round_unit_range_avx2(v: __m256) -> __m256i {
        let whole = _mm256_cvttps_epi32(v);
        let fraction = _mm256_sub_ps(v, _mm256_cvtepi32_ps(whole));
        let up = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_GE_OQ>(fraction, _mm256_set1_ps(0.5)));
        _mm256_sub_epi32(whole, up)
    }

    /// `clamp(v, 0, 1)·scale` lane-wise, NaN to 0 (`max` returns its second operand for
    /// NaN), which the reference's rounding of NaN (0) agrees with.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn unit_scaled_avx2(v: __m256, scale: f32) -> __m256 {
        let clamped = _mm256_min_ps(_mm256_max_ps(v, _mm256_setzero_ps()), _mm256_set1_ps(1.0));
        _mm256_mul_ps(clamped, _mm256_set1_ps(scale))
    }

    /// `pack_visibility` of 8 values into the first 8 bytes of `dst`, lane-wise.
    ///
    /// # Safety
    /// The CPU must have AVX2.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn pack_visibility_avx2(v: &[f32; 8], dst: &mut [u8]) {
        assert!(dst.len() >= 8);
        // SAFETY: `v` holds 8 f32.
        let v = round_unit_range_avx2(unit_scaled_avx2(unsafe { _mm256_loadu_ps(v.as_ptr()) }, 255.0));
        // SAFETY: `dst` holds at least 8 bytes.
        unsafe { _mm_storel_epi64(dst.as_mut_ptr().cast(), bytes_avx2(v)) };
    }

    /// 8 × i32 in 0..=255 as the low 8 bytes: the packs work per 128-bit half, so the two
    /// halves' first four bytes are gathered.
    #[inline]
    #[target_feature(enable = "avx2,fma")]
    fn bytes_avx2(v: __m256i) -> __m128i {
        let words = _mm256_packus_epi32(v, v);
        let bytes = _mm256_packus_epi16(words, words);
        _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(
            bytes,
            _mm256_setr_epi32(0, 4, 0, 0, 0, 0, 0, 0),
        ))
    }

    /// The interior store of [`super::obscurance_quad_row`] for L = 8: `pack_visibility` and
    /// `pack_key` lane-wise, background pixels keep 255 and 65535.
    ///
    /// # Safety
    /// The CPU must have AVX2, and `L` must be 8.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn store_block_avx2<const L: usize>(
        a: &[f32; L],
        z: &[f32; L],
        key_far_z: f32,
        vis: &mut [u8; L],
        key: &mut [u16; L],
    ) {
        assert_eq!(L, 8);
        // SAFETY: both hold 8 f32.
        let (av, zv) = unsafe { (_mm256_loadu_ps(a.as_ptr()), _mm256_loadu_ps(z.as_ptr())) };
        let background = _mm256_castps_si256(_mm256_cmp_ps::<_CMP_LE_OQ>(zv, _mm256_set1_ps(BACKGROUND_Z)));
        let v = round_unit_range_avx2(unit_scaled_avx2(av, 255.0));
        let k = round_unit_range_avx2(unit_scaled_avx2(
            _mm256_div_ps(zv, _mm256_set1_ps(key_far_z)),
            65535.0,
        ));
        let v = _mm256_blendv_epi8(v, _mm256_set1_epi32(255), background);
        let k = _mm256_blendv_epi8(k, _mm256_set1_epi32(KEY_MAX as i32), background);
        // Keys to 16 bits: the pack works per 128-bit half, so the halves' first four words
        // are gathered.
        let order = _mm256_setr_epi32(0, 1, 4, 5, 0, 0, 0, 0);
        let keys = _mm256_permutevar8x32_epi32(_mm256_packus_epi32(k, k), order);
        // SAFETY: `key` holds 8 u16 and `vis` 8 bytes.
        unsafe {
            _mm_storeu_si128(key.as_mut_ptr().cast(), _mm256_castsi256_si128(keys));
            _mm_storel_epi64(vis.as_mut_ptr().cast(), bytes_avx2(v));
        }
    }

    /// AVX2 version of [`super::blur_block`] for L = 8.
    ///
    /// # Safety
    /// The CPU must have AVX2, `L` must be 8.
    #[target_feature(enable = "avx2,fma")]
    pub(super) unsafe fn blur_block_avx2<const L: usize>(
        vis: &[u8],
        keys: &[u16],
        centre: usize,
        bases: &[usize],
        weights: &[f32],
        edge: f32,
    ) -> [f32; L] {
        assert_eq!(L, 8);
        let load = |i: usize| {
            assert!(i + 8 <= vis.len() && i + 8 <= keys.len());
            // SAFETY: checked just above: 8 bytes and 8 u16 from `i`.
            unsafe {
                (
                    _mm_loadl_epi64(vis.as_ptr().add(i).cast()),
                    _mm_loadu_si128(keys.as_ptr().add(i).cast()),
                )
            }
        };
        let v_max = _mm256_set1_ps(255.0);
        let unpack_v = |v: __m128i| _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(v));
        let unpack_k = |k: __m128i| _mm256_cvtepi32_ps(_mm256_cvtepu16_epi32(k));
        let (cv, ck) = load(centre);
        let kc = unpack_k(ck);
        let (zero, one) = (_mm256_setzero_ps(), _mm256_set1_ps(1.0));
        let edge = _mm256_set1_ps(edge);
        let abs_mask = _mm256_castsi256_ps(_mm256_set1_epi32(0x7FFF_FFFF));
        let (mut sum, mut total) = (zero, zero);
        for (&base, &wk) in bases.iter().zip(weights) {
            let (tv, tk) = load(base);
            let diff = _mm256_and_ps(_mm256_sub_ps(unpack_k(tk), kc), abs_mask);
            let keep = _mm256_max_ps(_mm256_fnmadd_ps(edge, diff, one), zero);
            let weight = _mm256_mul_ps(_mm256_set1_ps(wk), keep);
            sum = _mm256_fmadd_ps(weight, unpack_v(tv), sum);
            total = _mm256_add_ps(total, weight);
        }
        let blurred = _mm256_div_ps(
            sum,
            _mm256_mul_ps(_mm256_add_ps(total, _mm256_set1_ps(BLUR_WEIGHT_EPSILON)), v_max),
        );
        let background = _mm256_castsi256_ps(_mm256_cmpeq_epi32(
            _mm256_cvtepu16_epi32(ck),
            _mm256_set1_epi32(KEY_MAX as i32),
        ));
        let result = _mm256_blendv_ps(blurred, _mm256_div_ps(unpack_v(cv), v_max), background);
        let mut out = [0.0f32; L];
        // SAFETY: `out` holds 8 f32.
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), result) };
        out
    }
}
