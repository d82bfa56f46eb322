//! Quantised depth's conditioning: the 16 × 16 transposes between a band's rows and its row
//! sweep's lines, in registers (the lane loops leave them as 256 scalar moves).

use std::arch::x86_64::*;

/// `dst[i][j] = src[j][i]`: four rounds of shuffles, each pairing vectors one step further
/// apart (neighbouring elements, pairs, 128-bit quarters, halves).
#[inline]
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
pub(in crate::kernels) fn transpose16_avx512(src: [&[f32; 16]; 16], dst: &mut [[f32; 16]; 16]) {
    // SAFETY: each row is 16 f32, one unaligned 64-byte load or store.
    let mut r: [__m512; 16] = std::array::from_fn(|j| unsafe { _mm512_loadu_ps(src[j].as_ptr()) });
    let mut t = [_mm512_setzero_ps(); 16];
    // Rows 2i, 2i+1 interleaved: within each quarter q, columns 4q..4q+1 and 4q+2..4q+3.
    for i in 0..8 {
        t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
        t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
    }
    // r[4i + c], quarter q: column 4q + c of rows 4i..4i+3.
    for i in 0..4 {
        let (a, b, c, d) = (
            _mm512_castps_pd(t[4 * i]),
            _mm512_castps_pd(t[4 * i + 1]),
            _mm512_castps_pd(t[4 * i + 2]),
            _mm512_castps_pd(t[4 * i + 3]),
        );
        r[4 * i] = _mm512_castpd_ps(_mm512_unpacklo_pd(a, c));
        r[4 * i + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(a, c));
        r[4 * i + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(b, d));
        r[4 * i + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(b, d));
    }
    // Quarters 0, 2 (and 1, 3) of rows 8i..8i+3 beside those of rows 8i+4..8i+7.
    for i in 0..2 {
        for j in 0..4 {
            let (a, b) = (r[8 * i + j], r[8 * i + j + 4]);
            t[8 * i + j] = _mm512_shuffle_f32x4::<0x88>(a, b);
            t[8 * i + j + 4] = _mm512_shuffle_f32x4::<0xdd>(a, b);
        }
    }
    // The halves of rows 0..7 and 8..15: whole columns j and j + 8.
    for j in 0..8 {
        r[j] = _mm512_shuffle_f32x4::<0x88>(t[j], t[j + 8]);
        r[j + 8] = _mm512_shuffle_f32x4::<0xdd>(t[j], t[j + 8]);
    }
    for (d, v) in dst.iter_mut().zip(r) {
        // SAFETY: as the loads.
        unsafe { _mm512_storeu_ps(d.as_mut_ptr(), v) };
    }
}
