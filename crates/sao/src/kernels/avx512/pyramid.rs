//! The pyramid pass on AVX-512: a row of the level below, 16 texels (and their sources) at a
//! time.

use std::arch::x86_64::*;

use crate::kernels::DownsampleRow;

/// The first texels of row `py` of the level below the `sw`×`sh` level `src`, 16 at a
/// time while their samples need no clamp: texel x copies `(2x + (py & 1), 2py + (x & 1))`,
/// so a block is the even columns of two rows, interleaved. Sources likewise from
/// `inherited`, or packed from the sampled coordinates, unless `source_row` is empty.
/// Returns how many texels it did.
///
/// # Safety
/// The CPU must have AVX-512 F/BW/CD/DQ/VL and FMA.
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
pub(in crate::kernels) unsafe fn downsample_row_avx512(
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
                        _mm512_permutex2var_epi32(_mm512_loadu_si512(p), evens, _mm512_loadu_si512(p.add(1)))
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
