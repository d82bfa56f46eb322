//! The near-depth-edge mask and the error over it, on hand-made frames with known answers:
//! which pixels a depth step marks, and the MAE and bias of a SAO/truth pair whose pixels
//! are split by an edge.

use sao_scene::ground_truth::{GroundTruth, TruthSettings};
use sao_scene::quality::{edge_metrics, near_depth_edges, EDGE_DISTANCE};
use sao_scene::{metrics, SceneError};

/// `true` at the pixels of `picture` drawn as '#', row by row.
fn pixels(picture: &[&str]) -> Vec<bool> {
    picture
        .iter()
        .flat_map(|row| row.chars().map(|c| c == '#'))
        .collect()
}

/// Depth 1 m left of column `at`, `right` metres from it on.
fn step(w: usize, h: usize, at: usize, right: f32) -> Vec<f32> {
    (0..w * h).map(|i| if i % w < at { 1.0 } else { right }).collect()
}

#[test]
fn a_depth_step_marks_two_columns_each_side() {
    // The step lies between columns 4 and 5: both are at it, and columns 2..=7 are within 2.
    let near = near_depth_edges(&step(10, 3, 5, 2.0), 10, 3).unwrap();
    let want = pixels(&["..######..", "..######..", "..######.."]);
    assert_eq!(near, want);
    // Scale-free: the same step a thousand times farther away marks the same pixels.
    let far: Vec<f32> = step(10, 3, 5, 2.0).iter().map(|z| z * 1000.0).collect();
    assert_eq!(near_depth_edges(&far, 10, 3).unwrap(), want);
    // A step of 4 % is a surface, not an edge; 6 % is an edge.
    assert!(!near_depth_edges(&step(10, 3, 5, 1.04), 10, 3)
        .unwrap()
        .contains(&true));
    assert_eq!(near_depth_edges(&step(10, 3, 5, 1.06), 10, 3).unwrap(), want);
    // And the step is relative to the nearer side: 1 → 0.95 is 5.3 % of 0.95.
    assert_eq!(near_depth_edges(&step(10, 3, 5, 0.95), 10, 3).unwrap(), want);
}

#[test]
fn background_meets_surface_at_an_edge_and_background_alone_has_none() {
    // One surface pixel at (3, 3) in background (0, as `Frame::linear_depth` holds it):
    // it and its four neighbours are at an edge; the near set is every pixel within a
    // Chebyshev distance of 2 of one of them.
    let (w, h) = (7, 7);
    let mut z = vec![0.0f32; w * h];
    z[3 * w + 3] = 2.0;
    let want = pixels(&[
        ".#####.", "#######", "#######", "#######", "#######", "#######", ".#####.",
    ]);
    assert_eq!(near_depth_edges(&z, w as u32, h as u32).unwrap(), want);
    // Negative and non-finite depth is background too.
    for bg in [-1.0, f32::NAN, f32::INFINITY] {
        let z: Vec<f32> = z.iter().map(|&v| if v == 0.0 { bg } else { v }).collect();
        assert_eq!(near_depth_edges(&z, w as u32, h as u32).unwrap(), want, "{bg}");
    }
    assert!(!near_depth_edges(&[0.0; 12], 4, 3).unwrap().contains(&true));
    assert!(!near_depth_edges(&[3.0; 12], 4, 3).unwrap().contains(&true));
}

#[test]
fn the_mask_matches_its_definition_on_a_random_frame() {
    // A direct reading of the docs: pixel p is near an edge if some pixel q with
    // max(|dx|, |dy|) <= 2 has a 4-neighbour across a step (> 5 % of the nearer depth, or
    // surface against background).
    // 8×7 blocks of background, 4 m or 5 m, each pixel jittered by up to 2 % (no edge).
    let (w, h) = (23usize, 17usize);
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let blocks: Vec<f32> = (0..9).map(|_| [0.0, 4.0, 5.0][(next() % 3) as usize]).collect();
    let z: Vec<f32> = (0..w * h)
        .map(|i| {
            let jitter = 1.0 + 0.02 * (next() % 1000) as f32 / 1000.0;
            blocks[(i / w) / 7 * 3 + (i % w) / 8] * jitter
        })
        .collect();
    let surface = |v: f32| v > 0.0;
    let at = |x: usize, y: usize| {
        let a = z[y * w + x];
        let mut n = Vec::new();
        if x > 0 {
            n.push(z[y * w + x - 1]);
        }
        if x + 1 < w {
            n.push(z[y * w + x + 1]);
        }
        if y > 0 {
            n.push(z[(y - 1) * w + x]);
        }
        if y + 1 < h {
            n.push(z[(y + 1) * w + x]);
        }
        n.into_iter().any(|b| match (surface(a), surface(b)) {
            (true, true) => (a - b).abs() > 0.05 * a.min(b),
            (sa, sb) => sa != sb,
        })
    };
    let d = EDGE_DISTANCE as i64;
    let mut want = Vec::new();
    for y in 0..h as i64 {
        for x in 0..w as i64 {
            let near = (-d..=d).any(|dy| {
                (-d..=d).any(|dx| {
                    let (qx, qy) = (x + dx, y + dy);
                    (0..w as i64).contains(&qx) && (0..h as i64).contains(&qy) && at(qx as usize, qy as usize)
                })
            });
            want.push(near);
        }
    }
    let got = near_depth_edges(&z, w as u32, h as u32).unwrap();
    assert_eq!(got, want);
    assert!(got.contains(&false) && got.contains(&true));
}

/// A 4×2 truth on an 8×4 frame at stride 2 (truth pixel (i, j) is frame pixel
/// (2i + 1, 2j + 1)).
fn truth(visibility: Vec<f32>, mask: Vec<bool>) -> GroundTruth {
    GroundTruth {
        width: 4,
        height: 2,
        stride: 2,
        frame_width: 8,
        frame_height: 4,
        weighted_visibility: visibility.clone(),
        visibility,
        mask,
        settings: TruthSettings {
            stride: 2,
            ..TruthSettings::default()
        },
    }
}

/// SAO on the 8×4 frame: `sampled` at the truth's pixels, −9 (far off) everywhere else, so
/// reading any other pixel would show.
fn sao_frame(sampled: &[f32]) -> Vec<f32> {
    let mut frame = vec![-9.0; 8 * 4];
    for (k, &v) in sampled.iter().enumerate() {
        let (i, j) = (k % 4, k / 4);
        frame[(2 * j + 1) * 8 + 2 * i + 1] = v;
    }
    frame
}

#[test]
fn edge_mae_and_bias_of_a_known_pair() {
    // Depth 1 m left of frame column 4, 3 m from it on: columns 3 and 4 are at the edge and
    // columns 1..=6 near it, so truth columns 0, 1 and 2 (frame columns 1, 3, 5) are near
    // and column 3 (frame column 7) is not.
    let edges = near_depth_edges(&step(8, 4, 4, 3.0), 8, 4).unwrap();
    let visibility = vec![1.0, 0.5, 0.8, 0.6, 1.0, 0.5, 0.8, 0.6];
    let sampled = [0.9, 0.3, 0.8, 0.2, 0.7, 0.4, 0.6, 0.7];
    // Truth pixel (1, 1) is not compared (background in the truth).
    let mut mask = vec![true; 8];
    mask[5] = false;
    let t = truth(visibility, mask);
    let sao = sao_frame(&sampled);
    // SAO − truth over the 7 compared pixels: −0.1 −0.2 0 −0.4 / −0.3 (masked) −0.2 +0.1.
    let all = sao_scene::quality::compare(&sao, &t).unwrap().metrics;
    assert_eq!(all.pixels, 7);
    assert!((all.bias - (-1.1 / 7.0)).abs() < 1e-6, "bias {}", all.bias);
    assert!((all.mae - 1.3 / 7.0).abs() < 1e-6, "MAE {}", all.mae);
    // Near the edge: columns 0..=2 less the masked pixel, |errors| 0.1 0.2 0 / 0.3 0.2.
    let e = edge_metrics(&sao, &t, &edges).unwrap();
    assert_eq!(e.pixels, 5);
    let mae = e.mae.unwrap();
    assert!((mae - 0.8 / 5.0).abs() < 1e-6, "edge MAE {mae}");
    // The same number as `metrics::mae` over those pixels.
    let near = [true, true, true, false, true, false, true, false];
    assert!((mae - metrics::mae(&sampled, &t.visibility, &near).unwrap()).abs() < 1e-12);
}

#[test]
fn no_edge_is_none_not_zero() {
    let t = truth(vec![0.5; 8], vec![true; 8]);
    let sao = sao_frame(&[0.7; 8]);
    let flat = near_depth_edges(&[2.0; 32], 8, 4).unwrap();
    assert_eq!(
        edge_metrics(&sao, &t, &flat).unwrap(),
        sao_scene::quality::EdgeMetrics { mae: None, pixels: 0 }
    );
    // Edges only where nothing is compared count nothing either.
    let edges = near_depth_edges(&step(8, 4, 4, 3.0), 8, 4).unwrap();
    let masked = truth(
        vec![0.5; 8],
        vec![false, false, false, true, false, false, false, true],
    );
    assert_eq!(edge_metrics(&sao, &masked, &edges).unwrap().mae, None);
}

#[test]
fn sizes_that_do_not_fit_are_named() {
    let e = near_depth_edges(&[1.0; 5], 2, 3).unwrap_err();
    assert!(matches!(e, SceneError::Invalid(_)));
    assert_eq!(e.to_string(), "5 depth values do not make a 2x3 frame");
    let t = truth(vec![0.5; 8], vec![true; 8]);
    let e = edge_metrics(&sao_frame(&[0.5; 8]), &t, &[false; 31]).unwrap_err();
    assert!(
        e.to_string()
            .contains("edge mask holds 31 values, the truth's frame is 8x4"),
        "{e}"
    );
    assert!(edge_metrics(&[0.5; 30], &t, &[false; 32]).is_err());
}
