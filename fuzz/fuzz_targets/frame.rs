//! The frame API on arbitrary input: small depth images of any f32 bit patterns, any 4×4
//! projection and view matrices, any `Settings`, any kernel set. `Sao::compute` and
//! `Sao::compute_frame` must return `Ok` with every visibility finite and in [0, 1], or a
//! typed error; never panic, abort or hang. After an error the same context must still
//! compute a good frame, bit-identical to a fresh context's.
#![no_main]

use arbitrary::{Arbitrary, Result, Unstructured};
use glam::Mat4;
use libfuzzer_sys::fuzz_target;
use sao::{
    quantisation::DepthStep, ClipDepth, DepthFormat, DepthImage, Estimator, Falloff, Frame, Isa, IsaKind,
    Projection, Sao, Settings,
};

/// Values that validation and the passes treat specially, mixed with raw bit patterns.
const SPECIAL: [f32; 16] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    1e-3,
    1e3,
    1e30,
    -1e30,
    f32::MIN_POSITIVE,
    1e-40, // subnormal
    f32::MAX,
    f32::INFINITY,
    f32::NEG_INFINITY,
    f32::NAN,
    f32::EPSILON,
];

/// An f32 that is mostly plausible (`lo..hi`), sometimes special, sometimes any bits.
fn float(u: &mut Unstructured<'_>, lo: f32, hi: f32) -> Result<f32> {
    Ok(match u.int_in_range(0u8..=7)? {
        0 => f32::from_bits(u.arbitrary()?),
        1 => SPECIAL[u.choose_index(SPECIAL.len())?],
        _ => lo + (hi - lo) * (u.arbitrary::<u16>()? as f32 / 65535.0),
    })
}

fn settings(u: &mut Unstructured<'_>) -> Result<Settings> {
    let mut s = Settings::default();
    s.radius = float(u, 0.01, 4.0)?;
    s.bias = float(u, 0.0, 0.1)?;
    s.intensity = float(u, 0.0, 4.0)?;
    s.samples = u.int_in_range(0..=104)?;
    s.spiral_turns = if u.arbitrary()? {
        Some(u.int_in_range(0..=40)?)
    } else {
        None
    };
    s.falloff = *u.choose(&Falloff::ALL)?;
    s.estimator = if u.ratio(1u8, 3)? {
        Estimator::Horizon
    } else {
        Estimator::Sum
    };
    s.slices = u.int_in_range(0..=5)?;
    s.horizon_falloff = float(u, 0.0, 1.0)?;
    s.horizon_reach = float(u, 1.0, 3.0)?;
    s.blur_radius = u.int_in_range(0..=7)?;
    s.blur_stride = u.int_in_range(0..=9)?;
    s.sharpness = float(u, 0.0, 8.0)?;
    s.key_far_z = float(u, -500.0, 0.0)?;
    s.guard_band = u.int_in_range(0..=12)?;
    s.quad_filter = u.arbitrary()?;
    s.use_mip = u.arbitrary()?;
    s.temporal = u.arbitrary()?;
    s.temporal_floor = float(u, 0.0, 1.0)?;
    s.temporal_depth_tolerance = float(u, 0.0, 0.5)?;
    s.half_resolution = u.arbitrary()?;
    s.depth_step = match u.int_in_range(0..=3)? {
        0 | 1 => DepthStep::None,
        2 => DepthStep::Linear {
            metres: float(u, -0.01, 0.5)?,
        },
        _ => DepthStep::Disparity {
            pixels: float(u, -0.1, 2.0)?,
            focal_baseline: float(u, -1.0, 200.0)?,
        },
    };
    Ok(s)
}

/// Mostly the shape `Projection::from_matrix` accepts (perspective or orthographic, any
/// values in the free entries), sometimes any 16 floats.
fn projection_matrix(u: &mut Unstructured<'_>) -> Result<Mat4> {
    if u.ratio(1u8, 8)? {
        let mut m = [0f32; 16];
        for v in &mut m {
            *v = float(u, -4.0, 4.0)?;
        }
        return Ok(Mat4::from_cols_array(&m));
    }
    let p00 = float(u, 0.1, 4.0)?;
    let p11 = float(u, 0.1, 4.0)?;
    let (p02, p12) = (float(u, -0.5, 0.5)?, float(u, -0.5, 0.5)?);
    let (a, b) = (float(u, -2.0, 1.0)?, float(u, -1.0, 1.0)?);
    let k = float(u, 0.5, 2.0)?;
    // Column-major: each group of four is a column.
    Ok(Mat4::from_cols_array(&if u.arbitrary()? {
        [
            p00, 0.0, 0.0, 0.0, 0.0, p11, 0.0, 0.0, p02, p12, a, -k, 0.0, 0.0, b, 0.0,
        ]
    } else {
        [
            p00, 0.0, 0.0, 0.0, 0.0, p11, 0.0, 0.0, 0.0, 0.0, a, 0.0, p02, p12, b, k,
        ]
    }))
}

fn view_matrix(u: &mut Unstructured<'_>) -> Result<Mat4> {
    let mut m = Mat4::IDENTITY.to_cols_array();
    for v in &mut m {
        if u.ratio(1u8, 4)? {
            *v = float(u, -2.0, 2.0)?;
        }
    }
    Ok(Mat4::from_cols_array(&m))
}

/// One frame's input: a depth image (its length may disagree with its size), a projection
/// and, for `compute_frame`, a frame with optional motion vectors.
#[derive(Debug)]
struct Call {
    width: usize,
    height: usize,
    format: DepthFormat,
    depth: Vec<f32>,
    matrix: Mat4,
    clip: ClipDepth,
    frame: Option<(Mat4, u32, bool, Option<Vec<[f32; 2]>>)>,
}

impl<'a> Arbitrary<'a> for Call {
    fn arbitrary(u: &mut Unstructured<'a>) -> Result<Call> {
        let width: usize = u.int_in_range(0..=40)?;
        let height: usize = u.int_in_range(0..=40)?;
        let format = *u.choose(&[DepthFormat::Window, DepthFormat::Linear, DepthFormat::Distance])?;
        let (lo, hi) = match format {
            DepthFormat::Window => (0.0, 1.0),
            _ => (0.0, 50.0),
        };
        let n: usize = width * height;
        // Usually the right length; sometimes one off either way.
        let len = match u.int_in_range(0u8..=15)? {
            0 => n.saturating_sub(1),
            1 => n + 1,
            _ => n,
        };
        // A few values from the input, repeated in blocks so that small inputs still make
        // surfaces rather than noise.
        let mut pattern = Vec::new();
        for _ in 0..u.int_in_range(1..=64)? {
            pattern.push(float(u, lo, hi)?);
        }
        let block = u.int_in_range(1..=8usize)?;
        let depth = (0..len)
            .map(|i| pattern[((i % width.max(1)) / block + (i / width.max(1)) / block) % pattern.len()])
            .collect();
        let matrix = projection_matrix(u)?;
        let clip = if u.arbitrary()? {
            ClipDepth::NegOneToOne
        } else {
            ClipDepth::ZeroToOne
        };
        let frame = if u.arbitrary()? {
            let motion = if u.ratio(1u8, 4)? {
                let m = [float(u, -3.0, 3.0)?, float(u, -3.0, 3.0)?];
                let mlen = if u.ratio(1u8, 8)? { n + 1 } else { n };
                Some(vec![m; mlen])
            } else {
                None
            };
            Some((view_matrix(u)?, u.arbitrary()?, u.arbitrary()?, motion))
        } else {
            None
        };
        Ok(Call {
            width,
            height,
            format,
            depth,
            matrix,
            clip,
            frame,
        })
    }
}

/// Runs `call` on `sao`; checks the result if there is one. `Err` means a typed error.
fn run(sao: &mut Sao, call: &Call) -> std::result::Result<Vec<f32>, ()> {
    let projection = Projection::from_matrix(call.matrix, call.clip).map_err(|_| ())?;
    // The fields are public: a length that disagrees with the size reaches `compute`.
    let image = DepthImage {
        data: &call.depth,
        width: call.width,
        height: call.height,
        format: call.format,
    };
    let result = match &call.frame {
        None => sao.compute(&image, &projection),
        Some((view, index, reset, motion)) => {
            let frame = Frame {
                view: *view,
                index: *index,
                motion: motion.as_deref(),
                reset: *reset,
            };
            sao.compute_frame(&image, &projection, &frame)
        }
    };
    let visibility = result.map_err(|_| ())?;
    assert_eq!(visibility.len(), call.width * call.height);
    if let Some((i, v)) = visibility
        .iter()
        .enumerate()
        .find(|(_, v)| !(v.is_finite() && (0.0..=1.0).contains(*v)))
    {
        panic!("visibility {v} at pixel {i} of {}x{}", call.width, call.height);
    }
    Ok(visibility.to_vec())
}

/// A plain frame every valid context must compute: a tilted floor seen from above.
fn good_call() -> Call {
    let (w, h) = (32, 32);
    let depth = (0..w * h).map(|i| 0.9 + 0.002 * (i / w) as f32).collect();
    let p = Projection::perspective(1.0, 1.0, 0.1, 100.0).unwrap();
    Call {
        width: w,
        height: h,
        format: DepthFormat::Window,
        depth,
        matrix: p.matrix_f32(),
        clip: ClipDepth::ZeroToOne,
        frame: None,
    }
}

fuzz_target!(|data: &[u8]| {
    let mut u = Unstructured::new(data);
    let Ok(settings) = settings(&mut u) else { return };
    let kinds = [
        IsaKind::Reference,
        IsaKind::Portable,
        IsaKind::Avx2,
        IsaKind::Avx512,
    ];
    let Ok(kind) = u.choose(&kinds) else { return };
    let Ok(calls) = u
        .arbitrary_iter::<Call>()
        .map(|it| it.take(3).collect::<Result<Vec<_>>>())
    else {
        return;
    };
    let Ok(calls) = calls else { return };
    if std::env::var_os("SAO_FUZZ_DEBUG").is_some() {
        // To turn a crash into a test: `SAO_FUZZ_DEBUG=1 …/frame ARTIFACT` prints the input.
        eprintln!("{settings:?}\n{kind:?}\n{calls:#?}");
    }
    let Ok(mut sao) = Sao::new(settings) else { return };
    if let Some(isa) = Isa::new(*kind) {
        sao.set_isa(isa);
    }
    let mut failed = false;
    for call in &calls {
        failed |= run(&mut sao, call).is_err();
    }
    if failed && !settings.temporal {
        // The context survives its errors: a good frame now is what a fresh context gives.
        let good = good_call();
        let after = run(&mut sao, &good).expect("a good frame after an error");
        let mut fresh = Sao::new(settings).unwrap();
        fresh.set_isa(sao.isa());
        assert_eq!(
            after,
            run(&mut fresh, &good).unwrap(),
            "a failed frame changed the next one"
        );
    }
});
