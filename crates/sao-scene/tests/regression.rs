//! SAO (`pc()`) on the built-in scene against the ray-traced truth: the error is pinned, so
//! a change to either side that moves it shows up here.

use sao_scene::ground_truth::TruthSettings;
use sao_scene::{quality, Scene, Tracer};

/// MAE of `sao::Settings::pc()` at 480×270 against 256-ray truth on the stride-4 grid
/// (120×67 pixels), re-measured after the blur's centre weight became g[0] alone (RMSE
/// 0.0837, bias +0.0073, SSIM 0.847). If a deliberate change to `sao` or to the truth moves
/// it, re-measure (the test prints the numbers) and update it here and in docs/QUALITY.md.
const PINNED_MAE: f64 = 0.030671;
/// Allowed drift: platform rounding in the BVH and f32 maths, not algorithm changes (f³ → f²
/// in falloff B moved it by 9e-4).
const TOLERANCE: f64 = 0.00005;

#[test]
fn sao_pc_on_the_builtin_scene_at_480x270_has_the_pinned_mae() {
    let (scene, camera) = Scene::builtin();
    let tracer = Tracer::new(&scene);
    let view = camera.view(480, 270).unwrap();
    let truth = TruthSettings {
        stride: 4,
        ..TruthSettings::default()
    };
    let e = quality::evaluate(&tracer, &view, &sao::Settings::pc(), &truth, None).unwrap();
    let m = e.comparison.metrics;
    eprintln!(
        "builtin 480x270 pc(): MAE {:.6} RMSE {:.6} bias {:+.6} SSIM {:.4} over {} px; fit x{:.3} -> MAE {:.6}; weighted MAE {:.6}",
        m.mae, m.rmse, m.bias, m.ssim, m.pixels, e.comparison.fit.scale, e.comparison.fit.fitted.mae,
        e.comparison.weighted_metrics.mae
    );
    assert_eq!((e.truth.width, e.truth.height), (120, 67));
    assert!(m.pixels > 4000, "{}", m.pixels);
    assert!(
        (m.mae - PINNED_MAE).abs() <= TOLERANCE,
        "MAE {:.6} moved from the pinned {PINNED_MAE} (tolerance {TOLERANCE})",
        m.mae
    );
}
