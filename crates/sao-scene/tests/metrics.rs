//! SSIM and the error metrics against values derived here: closed forms for constant
//! regions and small images, and a direct (non-separable) 2-D evaluation of Wang et al.'s
//! formula with the window, constants and clamped edges `metrics`' docs state.

use sao_scene::metrics::{compare, mae, rmse, ssim};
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
