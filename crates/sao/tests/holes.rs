//! Hole filling: a sensor's shadow beside a crease, read as background and filled.

use sao::holes::{fill_holes, mark_holes};
use sao::{DepthFormat, DepthImage, Sao, Settings};

use crate::common::perspective;

#[test]
fn filled_holes_keep_the_neighbours_occlusion() {
    // A valley whose bottom runs down the image's middle column, 6 m away; a strip of holes
    // beside it, as a structured-light camera leaves beside an edge.
    let (w, h) = (160usize, 120usize);
    let clean: Vec<f32> = (0..w * h)
        .map(|i| 6.0 - 0.05 * ((i % w) as f32 - w as f32 / 2.0).abs())
        .collect();
    let strip = |x: usize| (w / 2 + 3..w / 2 + 9).contains(&x);
    let holes: Vec<f32> = clean
        .iter()
        .enumerate()
        .map(|(i, &z)| if strip(i % w) { 0.0 } else { z })
        .collect();
    let p = perspective(w, h);
    let settings = Settings {
        radius: 1.0,
        ..Settings::pc()
    };
    let run = |z: &[f32]| {
        let mut sao = Sao::new(settings).unwrap();
        sao.compute(&DepthImage::new(z, w, h, DepthFormat::Linear).unwrap(), &p)
            .unwrap()
            .to_vec()
    };
    let truth = run(&clean);
    let background = run(&holes);
    let mut filled_z = vec![0.0f32; w * h];
    assert_eq!(fill_holes(&holes, w, h, &mut filled_z).unwrap(), 6 * h);
    let mut filled = run(&filled_z);
    mark_holes(&holes, &mut filled, 1.0);
    // The measured pixels within 12 px of the strip (the taps that land in it).
    let near: Vec<usize> = (0..w * h)
        .filter(|&i| {
            let x = i % w;
            !strip(x) && (w / 2 - 9..w / 2 + 21).contains(&x)
        })
        .collect();
    let mae =
        |v: &[f32]| near.iter().map(|&i| (v[i] - truth[i]).abs() as f64).sum::<f64>() / near.len() as f64;
    let (as_background, as_filled) = (mae(&background), mae(&filled));
    eprintln!("holes beside a crease: MAE near them as background {as_background:.4}, filled {as_filled:.4}");
    assert!(as_background > 0.01, "the holes matter: {as_background}");
    assert!(as_filled < 0.5 * as_background, "{as_filled} vs {as_background}");
    // A foreground step before a wall, with the projector's shadow on the wall beside it:
    // the holes take the wall's depth.
    let step: Vec<f32> = (0..w * h)
        .map(|i| if i % w < w / 2 { 3.0 } else { 5.0 })
        .collect();
    let shadow = |x: usize| (w / 2..w / 2 + 6).contains(&x);
    let with_shadow: Vec<f32> = step
        .iter()
        .enumerate()
        .map(|(i, &z)| if shadow(i % w) { 0.0 } else { z })
        .collect();
    fill_holes(&with_shadow, w, h, &mut filled_z).unwrap();
    assert!(
        filled_z.iter().zip(&step).all(|(a, b)| a == b),
        "the shadow is the wall's"
    );
    // The holes' own pixels stay no data.
    for i in 0..w * h {
        if strip(i % w) {
            assert_eq!((background[i], filled[i]), (1.0, 1.0), "pixel {i}");
        }
    }
}
