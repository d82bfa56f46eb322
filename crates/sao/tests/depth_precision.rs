//! How much of z survives a trip through an f32 depth buffer, per convention (the slides'
//! "Depth Error" figures): reversed-Z is nearly uniform, standard-Z is worst far away.

use sao::{ClipDepth, Projection};

const NEAR: f64 = 0.1;
const FAR: f64 = 1000.0;

/// Worst relative z error over [near, far] per decade, with d stored as f32 and z rebuilt in
/// f64.
fn error_by_decade(p: &Projection) -> Vec<f64> {
    let decades = (FAR / NEAR).log10().round() as usize;
    (0..decades)
        .map(|k| {
            let mut worst = 0.0f64;
            for i in 0..2000 {
                let z = -NEAR * 10f64.powf(k as f64 + i as f64 / 2000.0);
                let d = p.depth_from_z(z) as f32;
                let back = p.z_from_depth(d as f64);
                worst = worst.max(((back - z) / z).abs());
            }
            worst
        })
        .collect()
}

#[test]
fn f32_depth_error_per_convention_is_pinned() {
    let fovy = 1.0;
    let gl = {
        let std = Projection::perspective(fovy, 1.0, NEAR, FAR).unwrap().matrix();
        // The same frustum with OpenGL's [−1, 1] depth rows.
        let mut m = std;
        m.z_axis.z = (FAR + NEAR) / (NEAR - FAR);
        m.w_axis.z = 2.0 * FAR * NEAR / (NEAR - FAR);
        Projection::from_matrix_f64(m, ClipDepth::NegOneToOne).unwrap()
    };
    let cases = [
        ("standard", Projection::perspective(fovy, 1.0, NEAR, FAR).unwrap()),
        (
            "standard infinite",
            Projection::perspective_infinite(fovy, 1.0, NEAR).unwrap(),
        ),
        ("opengl", gl),
        (
            "reversed",
            Projection::perspective_reversed(fovy, 1.0, NEAR, FAR).unwrap(),
        ),
        (
            "reversed infinite",
            Projection::perspective_infinite_reversed(fovy, 1.0, NEAR).unwrap(),
        ),
    ];
    for (name, p) in cases {
        let e = error_by_decade(&p);
        let worst = e.iter().copied().fold(0.0, f64::max);
        eprintln!(
            "{name}: worst relative z error per decade {:?}",
            e.iter().map(|x| format!("{x:.2e}")).collect::<Vec<_>>()
        );
        if name.starts_with("reversed") {
            // Floating point spreads reversed-Z's error evenly: ≈ 2^-24 everywhere.
            assert!(worst < 1.5e-7, "{name}: {worst:e}");
            let best = e.iter().copied().fold(1.0, f64::min);
            assert!(worst / best < 2.5, "{name} is not uniform: {e:?}");
        } else {
            // Standard-Z: d crowds toward 1, so the far decade is the worst, by far.
            assert_eq!(
                e.iter().copied().fold(0.0, f64::max),
                e[e.len() - 1],
                "{name}: {e:?}"
            );
            assert!(e[e.len() - 1] > 100.0 * e[0], "{name}: {e:?}");
            assert!(worst < 1.5e-3, "{name}: {worst:e}");
        }
    }
}
