//! The pyramid pass on AVX2: a row of the level below, 8 texels (and their sources) at a
//! time, as `kernels::avx512::pyramid` does 16. Copies only, so the bits are the scalar
//! `downsample_row_from`'s by construction.

use std::arch::x86_64::*;

use crate::kernels::DownsampleRow;

/// The even elements of the 16 32-bit values at `p`, in order: the low 64 bits of each
/// pair's lane survive `shuffle_ps`, then the 64-bit quarters are put back in order.
///
/// # Safety
/// `p` must point at 16 readable 32-bit values.
#[inline]
#[target_feature(enable = "avx2,fma")]
unsafe fn evens(p: *const f32) -> __m256 {
    // SAFETY: 16 values from p, the caller's promise.
    let (lo, hi) = unsafe { (_mm256_loadu_ps(p), _mm256_loadu_ps(p.add(8))) };
    // [lo0 lo2 hi0 hi2 | lo4 lo6 hi4 hi6] → [lo0 lo2 lo4 lo6 | hi0 hi2 hi4 hi6].
    let mixed = _mm256_shuffle_ps::<0b10_00_10_00>(lo, hi);
    _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(mixed)))
}

/// The first texels of row `py` of the level below the `sw`×`sh` level `src`, 8 at a time
/// while their samples need no clamp: texel x copies `(2x + (py & 1), 2py + (x & 1))`, so a
/// block is the even columns of two rows, interleaved. Sources likewise from `inherited`,
/// or packed from the sampled coordinates, unless `source_row` is empty. Returns how many
/// texels it did.
///
/// # Safety
/// The CPU must have AVX2 and FMA.
#[target_feature(enable = "avx2,fma")]
pub(in crate::kernels) unsafe fn downsample_row_avx2(
    src: &[f32],
    inherited: Option<&[u32]>,
    (sw, sh): (usize, usize),
    py: usize,
    z_row: &mut [f32],
    source_row: &mut [u32],
) -> usize {
    let lengths = (z_row.len(), source_row.len());
    let Some(DownsampleRow {
        texels: dw,
        with_sources,
        ox,
        rows: (ra, rb),
    }) = DownsampleRow::new(src.len(), inherited, (sw, sh), py, lengths)
    else {
        return 0;
    };
    const ODD_LANES: i32 = 0b1010_1010;
    // pack_source(sx, sy) for lane j of the block at x: sx = 2(x + j) + ox, sy = ra or rb.
    let rows = _mm256_blend_epi32::<ODD_LANES>(
        _mm256_set1_epi32((ra << 16) as i32),
        _mm256_set1_epi32((rb << 16) as i32),
    );
    let lane = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
    let columns = _mm256_add_epi32(_mm256_add_epi32(lane, lane), _mm256_set1_epi32(ox as i32));
    let mut x = 0;
    // Columns 2x + ox .. 2x + ox + 16 of both rows are read.
    while x + 8 <= dw && 2 * x + ox + 16 <= sw {
        let (a, b) = (ra * sw + 2 * x + ox, rb * sw + 2 * x + ox);
        // SAFETY: a + 16 ≤ ra·sw + sw ≤ src.len(), likewise b (and `inherited` is at least
        // as long); x + 8 ≤ dw.
        unsafe {
            let z = _mm256_blend_ps::<ODD_LANES>(evens(src.as_ptr().add(a)), evens(src.as_ptr().add(b)));
            _mm256_storeu_ps(z_row.as_mut_ptr().add(x), z);
            if with_sources {
                let source = match inherited {
                    Some(s) => {
                        let p = s.as_ptr().cast::<f32>();
                        _mm256_castps_si256(_mm256_blend_ps::<ODD_LANES>(evens(p.add(a)), evens(p.add(b))))
                    }
                    None => _mm256_or_si256(_mm256_add_epi32(columns, _mm256_set1_epi32(2 * x as i32)), rows),
                };
                _mm256_storeu_si256(source_row.as_mut_ptr().add(x).cast(), source);
            }
        }
        x += 8;
    }
    x
}
