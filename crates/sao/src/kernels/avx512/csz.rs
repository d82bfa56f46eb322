//! The CSZ pass on AVX-512: [`crate::kernels::csz`]'s row, 16 pixels at a time.

use std::arch::x86_64::*;

use crate::constants::BACKGROUND_Z;
use crate::depth::DepthFormat;
use crate::uniforms::SaoUniforms;

/// `kernels::csz::csz_row` for the leading multiple of 16 pixels of a row whose ray slope in
/// y is `b`: the same operations lane-wise. Returns how many pixels it did and whether all
/// their values were valid.
///
/// # Safety
/// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA.
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
pub(in crate::kernels) unsafe fn csz_row_avx512(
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
            let inside = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(v, zero) & _mm512_cmp_ps_mask::<_CMP_LE_OQ>(v, one);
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
