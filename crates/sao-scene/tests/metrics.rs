//! SSIM and the error metrics against values derived here: closed forms for constant
//! regions and small images, and a direct (non-separable) 2-D evaluation of Wang et al.'s
//! formula with the window, constants and clamped edges `metrics`' docs state. Grain
//! against checkerboards whose window means are counted by hand.

use sao_scene::metrics::{compare, grain, mae, rmse, ssim};
use sao_scene::SceneError;

const C1: f64 = 0.01 * 0.01;
const C2: f64 = 0.03 * 0.03;
const RADIUS: i64 = 5;
const SIGMA: f64 = 1.5;

/// The 11 normalised 1-D Gaussian weights, offsets −5..=5.
fn weights() -> Vec<f64> {
    let g: Vec<f64> = (-RADIUS..=RADIUS)
        .map(|i| (-((i * i) as f64) / (2.0 * SIGMA * SIGMA)).exp())
        .collect();
    let total: f64 = g.iter().sum();
    g.iter().map(|v| v / total).collect()
}

/// Mean SSIM over `mask`, each pixel's statistics summed over its 11×11 window directly,
/// coordinates clamped to the image.
fn reference_ssim(a: &[f32], b: &[f32], mask: &[bool], w: usize, h: usize) -> f64 {
    let g = weights();
    let (mut sum, mut n) = (0.0, 0usize);
    for y in 0..h {
        for x in 0..w {
            if !mask[y * w + x] {
                continue;
            }
            let (mut ma, mut mb, mut aa, mut bb, mut ab) = (0.0, 0.0, 0.0, 0.0, 0.0);
            for dy in -RADIUS..=RADIUS {
                for dx in -RADIUS..=RADIUS {
                    let yy = (y as i64 + dy).clamp(0, h as i64 - 1) as usize;
                    let xx = (x as i64 + dx).clamp(0, w as i64 - 1) as usize;
                    let weight = g[(dy + RADIUS) as usize] * g[(dx + RADIUS) as usize];
                    let (p, q) = (a[yy * w + xx] as f64, b[yy * w + xx] as f64);
                    ma += weight * p;
                    mb += weight * q;
                    aa += weight * p * p;
                    bb += weight * q * q;
                    ab += weight * p * q;
                }
            }
            let (va, vb, cov) = (aa - ma * ma, bb - mb * mb, ab - ma * mb);
            sum += (2.0 * ma * mb + C1) * (2.0 * cov + C2) / ((ma * ma + mb * mb + C1) * (va + vb + C2));
            n += 1;
        }
    }
    sum / n as f64
}

/// SSIM of two constant windows: only the luminance term is left.
fn constant_ssim(c: f64, d: f64) -> f64 {
    (2.0 * c * d + C1) / (c * c + d * d + C1)
}

/// Seeded uniform noise in [−1, 1).
fn noise(n: usize, seed: u64) -> Vec<f32> {
    let mut s = seed | 1;
    (0..n)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        })
        .collect()
}

/// A smooth test picture in [0.1, 0.9].
fn picture(w: usize, h: usize) -> Vec<f32> {
    (0..w * h)
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            0.5 + 0.25 * (x * 0.31).sin() + 0.15 * (y * 0.23 + x * 0.05).cos()
        })
        .collect()
}

#[track_caller]
fn close(got: f64, want: f64, tol: f64) {
    assert!((got - want).abs() <= tol, "got {got}, want {want} (±{tol})");
}

#[test]
fn constant_images_give_the_luminance_term() {
    let (w, h) = (13usize, 9usize);
    let mask = vec![true; w * h];
    for (c, d) in [
        (0.5f32, 0.5f32),
        (1.0, 0.0),
        (0.8, 0.6),
        (0.2, 0.9),
        (0.05, 0.01),
        (0.0, 0.0),
    ] {
        let (a, b) = (vec![c; w * h], vec![d; w * h]);
        let got = ssim(&a, &b, &mask, w as u32, h as u32).unwrap();
        close(got, constant_ssim(c as f64, d as f64), 1e-12);
    }
    // Black against white is all constant: C1 / (1 + C1).
    let got = ssim(&[0.0; 6], &[1.0; 6], &[true; 6], 3, 2).unwrap();
    close(got, C1 / (1.0 + C1), 1e-15);
}

#[test]
fn only_masked_pixels_count_and_the_window_reaches_five_pixels() {
    // Left half (x < 20) is (0.2, 0.7), right half (0.9, 0.4). A pixel 5 columns from the
    // seam sees only its own half; one 4 columns away already mixes in the other.
    let (w, h) = (40usize, 12usize);
    let ([a_left, a_right], [b_left, b_right]) = ([0.2f32, 0.9], [0.7f32, 0.4]);
    let a: Vec<f32> = (0..w * h)
        .map(|i| if i % w < 20 { a_left } else { a_right })
        .collect();
    let b: Vec<f32> = (0..w * h)
        .map(|i| if i % w < 20 { b_left } else { b_right })
        .collect();
    let left = constant_ssim(a_left.into(), b_left.into());
    let right = constant_ssim(a_right.into(), b_right.into());
    // Masked: 3 columns on the left (x 0..3, at the image edge) and 1 on the right (x 25).
    let cols = |x: usize| x < 3 || x == 25;
    let mask: Vec<bool> = (0..w * h).map(|i| cols(i % w)).collect();
    let got = ssim(&a, &b, &mask, w as u32, h as u32).unwrap();
    close(got, (3.0 * left + right) / 4.0, 1e-12);
    // Column 24 is 4 from the seam at 19.5..20: it differs from the constant value.
    let mask: Vec<bool> = (0..w * h).map(|i| i % w == 24).collect();
    let got = ssim(&a, &b, &mask, w as u32, h as u32).unwrap();
    assert!((got - right).abs() > 1e-4, "{got} vs {right}");
    close(got, reference_ssim(&a, &b, &mask, w, h), 1e-12);
}

#[test]
fn a_two_pixel_image_by_hand() {
    // Width 2, height 1: the vertical pass sees one row, and clamping gives pixel 0 the
    // weights of offsets −5..=0 on itself and 1..=5 on its neighbour (pixel 1 the mirror).
    let g = weights();
    let own: f64 = g[..=5].iter().sum();
    let other: f64 = g[6..].iter().sum();
    close(own + other, 1.0, 1e-15);
    let (a, b) = ([0.2f32, 0.8], [0.3f32, 0.5]);
    let (x, y) = (a.map(f64::from), b.map(f64::from));
    let at = |p: usize| {
        let q = 1 - p;
        let mx = own * x[p] + other * x[q];
        let my = own * y[p] + other * y[q];
        let vx = own * x[p] * x[p] + other * x[q] * x[q] - mx * mx;
        let vy = own * y[p] * y[p] + other * y[q] * y[q] - my * my;
        let cov = own * x[p] * y[p] + other * x[q] * y[q] - mx * my;
        (2.0 * mx * my + C1) * (2.0 * cov + C2) / ((mx * mx + my * my + C1) * (vx + vy + C2))
    };
    let both = (at(0) + at(1)) / 2.0;
    close(ssim(&a, &b, &[true, true], 2, 1).unwrap(), both, 1e-12);
    // The same image as a column: now the horizontal pass sees one column.
    close(ssim(&a, &b, &[true, true], 1, 2).unwrap(), both, 1e-12);
    // One pixel masked: that pixel's own value.
    close(ssim(&a, &b, &[true, false], 2, 1).unwrap(), at(0), 1e-12);
    close(ssim(&a, &b, &[false, true], 2, 1).unwrap(), at(1), 1e-12);
    assert!((at(0) - at(1)).abs() > 1e-3);
}

#[test]
fn matches_a_direct_window_sum_on_noisy_images() {
    for (w, h) in [(23usize, 17usize), (7, 30), (12, 3)] {
        let a: Vec<f32> = noise(w * h, 7).iter().map(|v| 0.5 + 0.4 * v).collect();
        let b: Vec<f32> = a
            .iter()
            .zip(noise(w * h, 99))
            .map(|(p, n)| (p * 0.8 + 0.1 * n + 0.05).clamp(0.0, 1.0))
            .collect();
        let mask: Vec<bool> = noise(w * h, 3).iter().map(|v| *v > -0.6).collect();
        let got = ssim(&a, &b, &mask, w as u32, h as u32).unwrap();
        let want = reference_ssim(&a, &b, &mask, w, h);
        close(got, want, 1e-12);
        assert!(got < 0.99 && got > 0.0, "{got}");
    }
}

#[test]
fn an_affine_change_follows_the_closed_form() {
    // b = α·a + β: μ_b = α·μ_a + β, σ_b² = α²σ_a², cov = α·σ_a² in every window, so SSIM
    // depends on a's local statistics only. Compare with those fed through the formula.
    let (w, h) = (21usize, 16usize);
    let a = picture(w, h);
    let mask = vec![true; w * h];
    let g = weights();
    for (alpha, beta) in [(1.0f64, 0.0f64), (1.0, 0.1), (0.5, 0.2), (-1.0, 1.0), (0.25, 0.0)] {
        let b: Vec<f32> = a.iter().map(|&v| (alpha * v as f64 + beta) as f32).collect();
        let mut want = 0.0;
        for y in 0..h {
            for x in 0..w {
                let (mut m, mut s) = (0.0, 0.0);
                for dy in -RADIUS..=RADIUS {
                    for dx in -RADIUS..=RADIUS {
                        let yy = (y as i64 + dy).clamp(0, h as i64 - 1) as usize;
                        let xx = (x as i64 + dx).clamp(0, w as i64 - 1) as usize;
                        let weight = g[(dy + RADIUS) as usize] * g[(dx + RADIUS) as usize];
                        let p = a[yy * w + xx] as f64;
                        m += weight * p;
                        s += weight * p * p;
                    }
                }
                let var = s - m * m;
                let mb = alpha * m + beta;
                want += (2.0 * m * mb + C1) * (2.0 * alpha * var + C2)
                    / ((m * m + mb * mb + C1) * ((1.0 + alpha * alpha) * var + C2));
            }
        }
        want /= (w * h) as f64;
        // b went through f32: its rounding bounds the agreement.
        let got = ssim(&b, &a, &mask, w as u32, h as u32).unwrap();
        close(got, want, 1e-6);
        if alpha == 1.0 && beta == 0.0 {
            close(got, 1.0, 1e-12);
        }
        if alpha < 0.0 {
            assert!(got < 0.0, "an inverted image correlates negatively: {got}");
        }
    }
}

#[test]
fn is_symmetric_and_at_most_one() {
    let (w, h) = (19usize, 14usize);
    let a = picture(w, h);
    let b: Vec<f32> = a
        .iter()
        .zip(noise(w * h, 5))
        .map(|(v, n)| v * 0.9 + 0.08 * n)
        .collect();
    let mask: Vec<bool> = (0..w * h).map(|i| i % 5 != 0).collect();
    let ab = ssim(&a, &b, &mask, w as u32, h as u32).unwrap();
    let ba = ssim(&b, &a, &mask, w as u32, h as u32).unwrap();
    assert_eq!(ab, ba);
    assert!(ab < 1.0);
    assert_eq!(compare(&a, &b, &mask, w as u32, h as u32).unwrap().ssim, ab);
}

#[test]
fn falls_as_noise_grows() {
    let (w, h) = (32usize, 32usize);
    let a = picture(w, h);
    let n = noise(w * h, 11);
    let mask = vec![true; w * h];
    let mut last = ssim(&a, &a, &mask, w as u32, h as u32).unwrap();
    close(last, 1.0, 1e-12);
    for amp in [0.005f32, 0.01, 0.02, 0.05, 0.1, 0.2, 0.4] {
        let b: Vec<f32> = a.iter().zip(&n).map(|(v, e)| v + amp * e).collect();
        let s = ssim(&b, &a, &mask, w as u32, h as u32).unwrap();
        assert!(s < last, "noise {amp}: {s} is not below {last}");
        last = s;
    }
    assert!(last < 0.5, "{last}");
}

#[test]
fn bad_sizes_and_empty_masks_are_named() {
    let msg = |r: Result<f64, SceneError>| match r {
        Err(SceneError::Invalid(m)) => m,
        other => panic!("want SceneError::Invalid, got {other:?}"),
    };
    let a = [0.5f32; 6];
    assert_eq!(
        msg(ssim(&a, &a, &[true; 6], 4, 2)),
        "6 values do not make a 4x2 image"
    );
    assert_eq!(
        msg(ssim(&a, &a[..5], &[true; 6], 3, 2)),
        "image sizes differ: test 6, reference 5, mask 6"
    );
    assert_eq!(msg(ssim(&a, &a, &[false; 6], 3, 2)), "the mask selects no pixel");
    assert_eq!(
        msg(rmse(&a, &a, &[true; 5])),
        "image sizes differ: test 6, reference 6, mask 5"
    );
    assert_eq!(msg(mae(&a, &a, &[false; 6])), "the mask selects no pixel");
}

/// `c ± a` in a checkerboard, `+` where x + y is even.
fn checkerboard(w: usize, h: usize, c: f32, a: f32) -> Vec<f32> {
    (0..w * h)
        .map(|i| {
            if (i % w + i / w).is_multiple_of(2) {
                c + a
            } else {
                c - a
            }
        })
        .collect()
}

#[track_caller]
fn grain_of(test: &[f32], truth: &[f32], mask: &[bool], w: usize, h: usize) -> Option<f64> {
    grain(test, truth, mask, w as u32, h as u32).unwrap()
}

#[test]
fn grain_of_a_constant_image_is_zero() {
    let (w, h) = (12usize, 9usize);
    let mask = vec![true; w * h];
    assert_eq!(
        grain_of(&vec![0.7; w * h], &vec![0.4; w * h], &mask, w, h),
        Some(0.0)
    );
    // Only the test's own variation counts, not its difference from the truth.
    assert_eq!(
        grain_of(&vec![0.0; w * h], &vec![1.0; w * h], &mask, w, h),
        Some(0.0)
    );
}

#[test]
fn grain_of_a_checkerboard_by_hand() {
    // In a full 5×5 window 13 pixels share the centre's sign and 12 have the other, so the
    // mean is c ± a/25 and every pixel deviates by 24a/25.
    let (w, h, a) = (14usize, 11usize, 0.1f32);
    let test = checkerboard(w, h, 0.6, a);
    let truth = vec![0.5f32; w * h];
    let full = 24.0 * a as f64 / 25.0;
    close(
        grain_of(&test, &truth, &vec![true; w * h], w, h).unwrap(),
        full,
        1e-7,
    );
    // Background from column 9 on (test and truth 0 there, which no mean may see). Column
    // 8's window has 3 masked columns: 8 of 15 pixels share its sign, so it deviates by
    // 14a/15. Column 7's has 4: 10 against 10, so a. Columns 2..=6 have full windows.
    let mask: Vec<bool> = (0..w * h).map(|i| i % w < 9).collect();
    let masked = |v: &[f32]| -> Vec<f32> {
        v.iter()
            .zip(&mask)
            .map(|(&v, &m)| if m { v } else { 0.0 })
            .collect()
    };
    let (a, n) = (a as f64, 5.0);
    let want = ((n * full * full + a * a + (14.0 * a / 15.0).powi(2)) / (n + 2.0)).sqrt();
    close(
        grain_of(&masked(&test), &masked(&truth), &mask, w, h).unwrap(),
        want,
        1e-7,
    );
}

#[test]
fn grain_needs_the_whole_window_and_a_masked_majority_of_it() {
    // 5×5: only the centre (index 12) has its window inside the image.
    let test: Vec<f32> = (0..25).map(|i| i as f32 / 100.0).collect();
    let truth = [0.5f32; 25];
    // 13 masked (indices 12..=24): the mean is 0.18, the centre 0.12.
    let mask: Vec<bool> = (0..25).map(|i| i >= 12).collect();
    close(grain_of(&test, &truth, &mask, 5, 5).unwrap(), 0.06, 1e-7);
    // 12 masked: too few.
    let mask: Vec<bool> = (0..25).map(|i| i >= 12 && i != 13).collect();
    assert_eq!(grain_of(&test, &truth, &mask, 5, 5), None);
    // The centre itself must be masked.
    let mask: Vec<bool> = (0..25).map(|i| i != 12).collect();
    assert_eq!(grain_of(&test, &truth, &mask, 5, 5), None);
    // No pixel of a 4-wide image has a whole window in it.
    assert_eq!(grain_of(&[0.5; 40], &[0.5; 40], &[true; 40], 4, 10), None);
}

#[test]
fn grain_skips_where_the_truth_is_not_flat() {
    let (w, h) = (16usize, 9usize);
    let mask = vec![true; w * h];
    // A step at column 8: the windows of columns 6..=9 straddle it, and their truth is 0.4/5
    // or more from its mean. The test follows the truth exactly, so those are its only
    // pixels off their mean: excluded, the grain is 0.
    let step: Vec<f32> = (0..w * h).map(|i| if i % w < 8 { 0.5 } else { 0.9 }).collect();
    assert_eq!(grain_of(&step, &step, &mask, w, h), Some(0.0));
    // With a checkerboard on top, the flat columns (2..=5, 10..=13) give 24a/25 each.
    let a = 0.05f32;
    let noisy: Vec<f32> = step
        .iter()
        .zip(checkerboard(w, h, 0.0, a))
        .map(|(s, c)| s + c)
        .collect();
    close(
        grain_of(&noisy, &step, &mask, w, h).unwrap(),
        24.0 * a as f64 / 25.0,
        1e-7,
    );
    // A truth flat nowhere (a checkerboard of ±0.1 deviates by 0.096): no grain at all.
    let rough = checkerboard(w, h, 0.5, 0.1);
    assert_eq!(grain_of(&noisy, &rough, &mask, w, h), None);
    // Curvature: k·x² is 2k below its 5-wide mean (x² against x² + 2), so k = 0.004 is
    // flat (0.008) and k = 0.006 is not (0.012).
    let parabola = |k: f32| -> Vec<f32> { (0..w * h).map(|i| k * ((i % w) as f32).powi(2)).collect() };
    let board = checkerboard(w, h, 0.5, a);
    close(
        grain_of(&board, &parabola(0.004), &mask, w, h).unwrap(),
        24.0 * a as f64 / 25.0,
        1e-7,
    );
    assert_eq!(grain_of(&board, &parabola(0.006), &mask, w, h), None);
}

#[test]
fn a_linear_ramp_is_flat_and_has_no_grain() {
    // 0.05 a pixel, 5 times the tolerance, yet a ramp equals its window mean at the centre:
    // it counts as flat, and a test that follows it has nothing a box filter would remove.
    let (w, h) = (20usize, 8usize);
    let ramp: Vec<f32> = (0..w * h).map(|i| 0.02 + 0.05 * (i % w) as f32).collect();
    let mask = vec![true; w * h];
    close(grain_of(&ramp, &ramp, &mask, w, h).unwrap(), 0.0, 1e-7);
    let a = 0.03f32;
    let noisy: Vec<f32> = ramp
        .iter()
        .zip(checkerboard(w, h, 0.0, a))
        .map(|(r, c)| r + c)
        .collect();
    close(
        grain_of(&noisy, &ramp, &mask, w, h).unwrap(),
        24.0 * a as f64 / 25.0,
        1e-6,
    );
}

#[test]
fn grain_errors_like_the_other_metrics() {
    let msg = |r: Result<Option<f64>, SceneError>| match r {
        Err(SceneError::Invalid(m)) => m,
        other => panic!("want SceneError::Invalid, got {other:?}"),
    };
    let a = [0.5f32; 30];
    assert_eq!(
        msg(grain(&a, &a[..29], &[true; 30], 6, 5)),
        "image sizes differ: test 30, reference 29, mask 30"
    );
    assert_eq!(
        msg(grain(&a, &a, &[true; 29], 6, 5)),
        "image sizes differ: test 30, reference 30, mask 29"
    );
    assert_eq!(
        msg(grain(&a, &a, &[true; 30], 5, 5)),
        "30 values do not make a 5x5 image"
    );
    assert_eq!(
        msg(grain(&a, &a, &[false; 30], 6, 5)),
        "the mask selects no pixel"
    );
}
