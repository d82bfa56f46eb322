//! The pyramid pass's row kernel (DESIGN.md §3.2): only the intrinsics gain over the scalar
//! copy ([`super::avx512::downsample_row_avx512`], [`super::avx2::downsample_row_avx2`]);
//! [`crate::pyramid`] finishes every row with its scalar `downsample_row_from`.

#[cfg(target_arch = "x86_64")]
use super::{avx2, avx512, AVX2, AVX512};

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
        *done = unsafe { avx512::downsample_row_avx512(src, inherited, size, py, z_row, source_row) };
    } else if K == AVX2 {
        // SAFETY: K = AVX2 only inside the AVX2 wrapper (features detected).
        *done = unsafe { avx2::downsample_row_avx2(src, inherited, size, py, z_row, source_row) };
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
