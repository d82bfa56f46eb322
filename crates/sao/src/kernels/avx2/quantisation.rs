//! Quantised depth's conditioning: the 16 × 16 transposes between a band's rows and its row
//! sweep's lines, in registers (the lane loops leave them as 256 scalar moves).

use std::arch::x86_64::*;

/// `dst[i][j] = src[j][i]`: each 8 × 8 quadrant transposed in registers into the mirrored
/// quadrant.
#[inline]
#[target_feature(enable = "avx2,fma")]
pub(in crate::kernels) fn transpose16_avx2(src: [&[f32; 16]; 16], dst: &mut [[f32; 16]; 16]) {
    for (qr, qc) in [(0, 0), (0, 8), (8, 0), (8, 8)] {
        // SAFETY: 8 f32 from column qc ≤ 8 of a 16-f32 row, one unaligned 32-byte load.
        let r: [__m256; 8] = std::array::from_fn(|j| unsafe { _mm256_loadu_ps(src[qr + j][qc..].as_ptr()) });
        let t: [__m256; 8] = std::array::from_fn(|k| {
            let (a, b) = (r[k & !1], r[k | 1]);
            if k % 2 == 0 {
                _mm256_unpacklo_ps(a, b)
            } else {
                _mm256_unpackhi_ps(a, b)
            }
        });
        // s[4i + c], each 128-bit half h: column 4h + c of rows 4i..4i+3.
        let mut s = [_mm256_setzero_ps(); 8];
        for i in 0..2 {
            let (a, b, c, d) = (t[4 * i], t[4 * i + 1], t[4 * i + 2], t[4 * i + 3]);
            s[4 * i] = _mm256_shuffle_ps::<0x44>(a, c);
            s[4 * i + 1] = _mm256_shuffle_ps::<0xee>(a, c);
            s[4 * i + 2] = _mm256_shuffle_ps::<0x44>(b, d);
            s[4 * i + 3] = _mm256_shuffle_ps::<0xee>(b, d);
        }
        for c in 0..4 {
            let (low, high) = (
                _mm256_permute2f128_ps::<0x20>(s[c], s[c + 4]),
                _mm256_permute2f128_ps::<0x31>(s[c], s[c + 4]),
            );
            // SAFETY: as the loads, into row qc + c (and + 4) from column qr.
            unsafe {
                _mm256_storeu_ps(dst[qc + c][qr..].as_mut_ptr(), low);
                _mm256_storeu_ps(dst[qc + c + 4][qr..].as_mut_ptr(), high);
            }
        }
    }
}
