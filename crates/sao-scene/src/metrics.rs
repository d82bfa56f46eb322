//! Error metrics between two visibility images (1 = unoccluded) under a mask.
//!
//! `test` is the image judged (SAO), `reference` the truth; `mask[i]` is true where pixel i
//! counts (a surface in both), false for background. Signed errors are `test − reference`,
//! so a positive bias means SAO is too bright (finds too little obscurance).
//!
//! SSIM is Wang et al. (2004) with an 11×11 Gaussian window (σ = 1.5), C1 = (0.01)²,
//! C2 = (0.03)² for a dynamic range of 1, computed over the whole image with background at
//! its value and averaged over the masked pixels.
//!
//! [`grain`] measures noise that the truth does not have: the RMS of the test's deviation
//! from its local 5×5 mean, over the pixels where the truth is flat in the same sense.

use crate::error::{Result, SceneError};

/// [`grain`]'s window is the (2·`GRAIN_RADIUS` + 1)² block centred on a pixel: 5×5.
pub const GRAIN_RADIUS: usize = 2;

/// A pixel counts for [`grain`] only if at least this many of its window's 25 pixels are
/// masked (a majority), so a mean of a few pixels at a silhouette does not pass for one.
pub const GRAIN_MIN_MASKED: usize = 13;

/// The truth is flat at a pixel, for [`grain`], when it is within this of its own window
/// mean (visibility units).
pub const GRAIN_FLAT_TOLERANCE: f64 = 0.01;

/// The raw numbers of one comparison.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Metrics {
    /// Mean absolute error.
    pub mae: f64,
    /// Root mean square error.
    pub rmse: f64,
    /// Mean signed error `test − reference` (bias).
    pub bias: f64,
    /// Mean structural similarity over the masked pixels (1 = identical).
    pub ssim: f64,
    /// Pixels compared.
    pub pixels: usize,
}

/// A least-squares intensity fit: the scale k that best maps the test's obscurance onto the
/// reference's, `1 − v_ref ≈ k·(1 − v_test)`, and the errors after applying it. Report it
/// beside the raw [`Metrics`], never instead of them.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct IntensityFit {
    /// The fitted scale of obscurance, `Σ o_t·o_r / Σ o_t²` (1 when the test has none).
    pub scale: f64,
    /// Metrics of `1 − k·(1 − v_test)`, clamped to [0, 1], against the reference.
    pub fitted: Metrics,
}

/// An 8-bit RGB image, row-major, 3 bytes per pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RgbImage {
    /// Width, pixels.
    pub width: u32,
    /// Height, pixels.
    pub height: u32,
    /// `3·width·height` bytes, R G B.
    pub data: Vec<u8>,
}

fn check(test: &[f32], reference: &[f32], mask: &[bool]) -> Result<usize> {
    if test.len() != reference.len() || test.len() != mask.len() {
        return Err(SceneError::Invalid(format!(
            "image sizes differ: test {}, reference {}, mask {}",
            test.len(),
            reference.len(),
            mask.len()
        )));
    }
    let n = mask.iter().filter(|&&m| m).count();
    if n == 0 {
        return Err(SceneError::Invalid("the mask selects no pixel".into()));
    }
    Ok(n)
}

fn check_size(len: usize, width: u32, height: u32) -> Result<()> {
    if len != width as usize * height as usize {
        return Err(SceneError::Invalid(format!(
            "{len} values do not make a {width}x{height} image"
        )));
    }
    Ok(())
}

fn mean_of(test: &[f32], reference: &[f32], mask: &[bool], f: impl Fn(f64) -> f64) -> Result<f64> {
    let n = check(test, reference, mask)?;
    let sum: f64 = test
        .iter()
        .zip(reference)
        .zip(mask)
        .filter(|(_, &m)| m)
        .map(|((&t, &r), _)| f(t as f64 - r as f64))
        .sum();
    Ok(sum / n as f64)
}

/// Mean absolute error over the masked pixels.
pub fn mae(test: &[f32], reference: &[f32], mask: &[bool]) -> Result<f64> {
    mean_of(test, reference, mask, f64::abs)
}

/// Root mean square error over the masked pixels.
pub fn rmse(test: &[f32], reference: &[f32], mask: &[bool]) -> Result<f64> {
    Ok(mean_of(test, reference, mask, |e| e * e)?.sqrt())
}

/// Mean signed error `test − reference` over the masked pixels.
pub fn mean_signed_error(test: &[f32], reference: &[f32], mask: &[bool]) -> Result<f64> {
    mean_of(test, reference, mask, |e| e)
}

/// Separable Gaussian blur of a `w`×`h` image with clamped edges.
fn gaussian(img: &[f64], w: usize, h: usize, kernel: &[f64]) -> Vec<f64> {
    let r = kernel.len() / 2;
    let mut tmp = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (k, g) in kernel.iter().enumerate() {
                let xx = (x + k).saturating_sub(r).min(w - 1);
                s += g * img[y * w + xx];
            }
            tmp[y * w + x] = s;
        }
    }
    let mut out = vec![0.0; w * h];
    for y in 0..h {
        for x in 0..w {
            let mut s = 0.0;
            for (k, g) in kernel.iter().enumerate() {
                let yy = (y + k).saturating_sub(r).min(h - 1);
                s += g * tmp[yy * w + x];
            }
            out[y * w + x] = s;
        }
    }
    out
}

/// Mean SSIM over the masked pixels (see the module docs for the window and constants).
pub fn ssim(test: &[f32], reference: &[f32], mask: &[bool], width: u32, height: u32) -> Result<f64> {
    let n = check(test, reference, mask)?;
    check_size(test.len(), width, height)?;
    let (w, h) = (width as usize, height as usize);
    let sigma = 1.5f64;
    let mut kernel: Vec<f64> = (-5..=5)
        .map(|i: i32| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    kernel.iter_mut().for_each(|k| *k /= total);
    let a: Vec<f64> = test.iter().map(|&v| v as f64).collect();
    let b: Vec<f64> = reference.iter().map(|&v| v as f64).collect();
    let prod = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(p, q)| p * q).collect::<Vec<f64>>();
    let mu_a = gaussian(&a, w, h, &kernel);
    let mu_b = gaussian(&b, w, h, &kernel);
    let aa = gaussian(&prod(&a, &a), w, h, &kernel);
    let bb = gaussian(&prod(&b, &b), w, h, &kernel);
    let ab = gaussian(&prod(&a, &b), w, h, &kernel);
    let (c1, c2) = (0.01f64 * 0.01, 0.03f64 * 0.03);
    let mut sum = 0.0;
    for i in 0..w * h {
        if !mask[i] {
            continue;
        }
        let (ma, mb) = (mu_a[i], mu_b[i]);
        let va = (aa[i] - ma * ma).max(0.0);
        let vb = (bb[i] - mb * mb).max(0.0);
        let cov = ab[i] - ma * mb;
        sum += ((2.0 * ma * mb + c1) * (2.0 * cov + c2)) / ((ma * ma + mb * mb + c1) * (va + vb + c2));
    }
    Ok(sum / n as f64)
}

/// Grain: the RMS of `test − mean(test)` over the pixels where the reference is flat,
/// `|reference − mean(reference)| ≤` [`GRAIN_FLAT_TOLERANCE`]; `None` when no pixel
/// qualifies (no flat region has no grain, not a zero one).
///
/// Each mean is over the masked pixels of the pixel's 5×5 window ([`GRAIN_RADIUS`]). A pixel
/// qualifies only if it is masked, its whole window lies inside the image (pixels within 2
/// of the image's border never do) and at least [`GRAIN_MIN_MASKED`] of the window's pixels
/// are masked. A linear ramp equals its window mean at the window's centre, so a truth that
/// varies linearly counts as flat, and a test that follows it smoothly has no grain there:
/// what counts is what a 5×5 box filter would remove, noise and not gradients. Errors as
/// the other metrics do: images of different lengths, a length that is not
/// `width × height`, a mask that selects no pixel.
pub fn grain(test: &[f32], reference: &[f32], mask: &[bool], width: u32, height: u32) -> Result<Option<f64>> {
    check(test, reference, mask)?;
    check_size(test.len(), width, height)?;
    let (w, h, r) = (width as usize, height as usize, GRAIN_RADIUS);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for y in r..h.saturating_sub(r) {
        for x in r..w.saturating_sub(r) {
            if !mask[y * w + x] {
                continue;
            }
            let (mut count, mut sum_t, mut sum_r) = (0usize, 0.0f64, 0.0f64);
            for yy in y - r..=y + r {
                for i in yy * w + x - r..=yy * w + x + r {
                    if mask[i] {
                        count += 1;
                        sum_t += test[i] as f64;
                        sum_r += reference[i] as f64;
                    }
                }
            }
            let i = y * w + x;
            if count < GRAIN_MIN_MASKED
                || (reference[i] as f64 - sum_r / count as f64).abs() > GRAIN_FLAT_TOLERANCE
            {
                continue;
            }
            let d = test[i] as f64 - sum_t / count as f64;
            sum += d * d;
            n += 1;
        }
    }
    Ok((n > 0).then(|| (sum / n as f64).sqrt()))
}

/// All of MAE, RMSE, bias and SSIM at once.
pub fn compare(test: &[f32], reference: &[f32], mask: &[bool], width: u32, height: u32) -> Result<Metrics> {
    let pixels = check(test, reference, mask)?;
    Ok(Metrics {
        mae: mae(test, reference, mask)?,
        rmse: rmse(test, reference, mask)?,
        bias: mean_signed_error(test, reference, mask)?,
        ssim: ssim(test, reference, mask, width, height)?,
        pixels,
    })
}

/// The least-squares intensity fit of `test` to `reference` (see [`IntensityFit`]).
pub fn intensity_fit(
    test: &[f32],
    reference: &[f32],
    mask: &[bool],
    width: u32,
    height: u32,
) -> Result<IntensityFit> {
    check(test, reference, mask)?;
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for ((&t, &r), _) in test.iter().zip(reference).zip(mask).filter(|(_, &m)| m) {
        let (ot, or) = (1.0 - t as f64, 1.0 - r as f64);
        num += ot * or;
        den += ot * ot;
    }
    let scale = if den > 0.0 { num / den } else { 1.0 };
    let fitted: Vec<f32> = test
        .iter()
        .map(|&t| (1.0 - scale * (1.0 - t as f64)).clamp(0.0, 1.0) as f32)
        .collect();
    Ok(IntensityFit {
        scale,
        fitted: compare(&fitted, reference, mask, width, height)?,
    })
}

/// A heat map of |test − reference|: black (0) through red and yellow to white at
/// `max_error` and above (an "inferno"-like ramp, readable in greyscale); background pixels
/// (mask false) are mid blue-grey (60, 70, 90).
pub fn heat_map(
    test: &[f32],
    reference: &[f32],
    mask: &[bool],
    width: u32,
    height: u32,
    max_error: f32,
) -> Result<RgbImage> {
    if test.len() != reference.len() || test.len() != mask.len() {
        return Err(SceneError::Invalid(format!(
            "image sizes differ: test {}, reference {}, mask {}",
            test.len(),
            reference.len(),
            mask.len()
        )));
    }
    check_size(test.len(), width, height)?;
    if !(max_error.is_finite() && max_error > 0.0) {
        return Err(SceneError::Invalid(format!(
            "heat map max_error must be > 0, got {max_error}"
        )));
    }
    let mut data = Vec::with_capacity(test.len() * 3);
    for i in 0..test.len() {
        if !mask[i] {
            data.extend_from_slice(&[60, 70, 90]);
            continue;
        }
        let e = ((test[i] - reference[i]).abs() / max_error).clamp(0.0, 1.0);
        data.extend_from_slice(&ramp(e));
    }
    Ok(RgbImage { width, height, data })
}

/// Black → dark purple → red → orange → yellow → white.
fn ramp(e: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 6] = [
        [0.0, 0.0, 0.0],
        [0.34, 0.06, 0.43],
        [0.73, 0.21, 0.33],
        [0.98, 0.55, 0.04],
        [0.98, 0.9, 0.3],
        [1.0, 1.0, 1.0],
    ];
    let x = e * (STOPS.len() - 1) as f32;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - k as f32;
    let c = |ch: usize| ((STOPS[k][ch] * (1.0 - f) + STOPS[k + 1][ch] * f) * 255.0).round() as u8;
    [c(0), c(1), c(2)]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_values() {
        let reference = [1.0, 0.5, 0.0, 0.25];
        let test = [0.9, 0.5, 0.2, 0.0];
        let mask = [true, true, true, false];
        assert!((mae(&test, &reference, &mask).unwrap() - 0.1).abs() < 1e-6);
        assert!((rmse(&test, &reference, &mask).unwrap() - ((0.01f64 + 0.04) / 3.0).sqrt()).abs() < 1e-6);
        assert!((mean_signed_error(&test, &reference, &mask).unwrap() - (0.1 / 3.0)).abs() < 1e-6);
        assert!(mae(&test, &reference, &[false; 4]).is_err());
        assert!(mae(&test[..3], &reference, &mask).is_err());
    }

    #[test]
    fn ssim_is_one_for_identical_images_and_less_otherwise() {
        let (w, h) = (32u32, 24u32);
        let a: Vec<f32> = (0..w * h).map(|i| (i % w) as f32 / w as f32).collect();
        let mask = vec![true; a.len()];
        assert!((ssim(&a, &a, &mask, w, h).unwrap() - 1.0).abs() < 1e-9);
        let b: Vec<f32> = a
            .iter()
            .enumerate()
            .map(|(i, v)| if i % 3 == 0 { v * 0.5 } else { *v })
            .collect();
        assert!(ssim(&b, &a, &mask, w, h).unwrap() < 0.95);
    }

    #[test]
    fn intensity_fit_recovers_a_scale() {
        let reference: Vec<f32> = (0..100).map(|i| 1.0 - i as f32 / 200.0).collect();
        let test: Vec<f32> = reference.iter().map(|r| 1.0 - (1.0 - r) / 2.0).collect();
        let mask = vec![true; 100];
        let fit = intensity_fit(&test, &reference, &mask, 10, 10).unwrap();
        assert!((fit.scale - 2.0).abs() < 1e-6, "{}", fit.scale);
        assert!(fit.fitted.mae < 1e-6);
    }

    #[test]
    fn heat_map_colours() {
        let img = heat_map(
            &[0.0, 1.0, 0.3],
            &[0.0, 0.0, 0.3],
            &[true, true, false],
            3,
            1,
            0.5,
        )
        .unwrap();
        assert_eq!(&img.data[0..3], &[0, 0, 0]);
        assert_eq!(&img.data[3..6], &[255, 255, 255]);
        assert_eq!(&img.data[6..9], &[60, 70, 90]);
    }
}
