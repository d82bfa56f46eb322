//! The CSZ pass's lane kernel (DESIGN.md §3.1): camera-space z of one row, lanes over x, with
//! [`crate::csz::csz_value`]'s operations; on AVX-512 the leading blocks of 16 take
//! [`super::avx512::csz_row_avx512`].

use crate::constants::BACKGROUND_Z;
use crate::depth::DepthFormat;
use crate::uniforms::SaoUniforms;

#[cfg(target_arch = "x86_64")]
use super::{avx512, AVX512};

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
        let (n, ok) = unsafe { avx512::csz_row_avx512(u, format, b, src, out) };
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
