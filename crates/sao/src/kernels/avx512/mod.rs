//! AVX-512 (F, BW, CD, DQ, VL, with FMA) intrinsics where the compiler leaves the lane loops
//! scalar or slow, one file per pass: the CSZ rows ([`csz`]), the pyramid rows ([`pyramid`]),
//! the obscurance block set-up, taps and store ([`obscurance`]), the blur rows and 8-bit
//! packing ([`blur`]), temporal accumulation's rows ([`resolve`]) and the conditioning's
//! transposes ([`quantisation`]). Same operations, same order, multiply-adds fused exactly where the
//! reference fuses them. The lane kernels call these only inside `dispatch!`'s AVX-512
//! wrapper (K = AVX512, L = 16).

use std::arch::x86_64::*;

mod blur;
mod csz;
mod obscurance;
mod pyramid;
mod quantisation;
mod resolve;

pub(super) use blur::{blur_blocks_avx512, blur_pair_v_avx512, blur_row_h_avx512, pack_row_avx512};
pub(super) use csz::csz_row_avx512;
pub(super) use obscurance::{quad_rows_avx512, store_block_avx512, tap_sums_for_block};
pub(super) use pyramid::downsample_row_avx512;
pub(super) use quantisation::transpose16_avx512;
pub(super) use resolve::accumulate_row_avx512;

/// `round_unit_range` of 16 lanes in [0, 2²³].
#[target_feature(enable = "avx512f,avx512bw,avx512cd,avx512dq,avx512vl,fma")]
fn round_unit_range_avx512(v: __m512) -> __m512i {
    let whole = _mm512_cvttps_epu32(v);
    let fraction = _mm512_sub_ps(v, _mm512_cvtepu32_ps(whole));
    let up = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(fraction, _mm512_set1_ps(0.5));
    _mm512_mask_add_epi32(whole, up, whole, _mm512_set1_epi32(1))
}
