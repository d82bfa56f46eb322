//! `sao ao` on depth files: every format both ways, every depth kind and camera source,
//! batches, and the real depth maps of the shared data folder.

use crate::{box_scene, read_visibility, setup, stderr, write_depth};

const W: usize = 48;
const H: usize = 36;

/// The box scene's visibility is plausible: the open wall far from the box is unoccluded,
/// the wall beside the box is darker.
fn check_box(v: &[f32]) {
    let corner = v[2 * W + 2];
    let beside = v[(H / 2) * W + W / 3 - 2];
    assert!(corner > 0.95, "open wall {corner}");
    assert!(
        beside < corner - 0.02,
        "wall beside the box {beside} vs open wall {corner}"
    );
}

#[test]
fn linear_pfm_to_every_output_format() {
    let s = setup("ao-outputs");
    write_depth(&s.join("box.pfm"), W, H, box_scene(W, H));
    let mut all = Vec::new();
    for out in ["vis.png", "vis.exr", "vis.pfm", "vis.npy"] {
        s.sao(&["ao", "box.pfm", "-o", out, "--depth", "linear", "--fovy", "60"])
            .assert()
            .success();
        let v = read_visibility(&s.join(out), W, H);
        check_box(&v);
        all.push(v);
    }
    // Float formats hold the same values; the 8-bit PNG is within rounding.
    assert_eq!(all[1], all[2]);
    assert_eq!(all[2], all[3]);
    assert!(all[0]
        .iter()
        .zip(&all[1])
        .all(|(a, b)| (a - b).abs() <= 0.5 / 255.0 + 1e-6));
    s.sao(&[
        "ao",
        "box.pfm",
        "-o",
        "vis16.png",
        "--png16",
        "--depth",
        "linear",
        "--fovy",
        "60",
    ])
    .assert()
    .success();
    let v16 = read_visibility(&s.join("vis16.png"), W, H);
    assert!(v16
        .iter()
        .zip(&all[1])
        .all(|(a, b)| (a - b).abs() <= 0.5 / 65535.0 + 1e-6));
}

#[test]
fn every_input_format_gives_the_same_result() {
    let s = setup("ao-inputs");
    let metres = box_scene(W, H);
    write_depth(&s.join("d.pfm"), W, H, metres.clone());
    write_depth(&s.join("d.exr"), W, H, metres.clone());
    write_depth(&s.join("d.npy"), W, H, metres.clone());
    // 16-bit PNG in millimetres, scaled back to metres.
    let mm: Vec<f32> = metres.iter().map(|m| m * 1000.0).collect();
    let png = sao_scene::formats::DepthMap::new(W, H, mm.iter().map(|v| v / 65535.0).collect()).unwrap();
    let options = sao_scene::formats::WriteOptions {
        png_depth: sao_scene::formats::PngDepth::Sixteen,
        ..Default::default()
    };
    sao_scene::formats::write(&s.join("d.png"), &png, &options).unwrap();
    let mut results = Vec::new();
    for (input, scale) in [("d.pfm", "1"), ("d.exr", "1"), ("d.npy", "1"), ("d.png", "0.001")] {
        let out = format!("{input}.out.pfm");
        s.sao(&[
            "ao",
            input,
            "-o",
            &out,
            "--depth",
            "linear",
            "--depth-scale",
            scale,
            "--fovy",
            "60",
        ])
        .assert()
        .success();
        results.push(read_visibility(&s.join(&out), W, H));
    }
    for r in &results[1..] {
        assert_eq!(r, &results[0]);
    }
}

#[test]
fn window_depth_standard_and_reversed_match_linear() {
    let s = setup("ao-window");
    let metres = box_scene(W, H);
    let aspect = W as f64 / H as f64;
    let fovy = 60f64.to_radians();
    let standard = sao::Projection::perspective(fovy, aspect, 0.5, 20.0).unwrap();
    let reversed = sao::Projection::perspective_reversed(fovy, aspect, 0.5, 20.0).unwrap();
    let window = |p: &sao::Projection| {
        metres
            .iter()
            .map(|&m| p.depth_from_z(-m as f64) as f32)
            .collect::<Vec<f32>>()
    };
    write_depth(&s.join("std.exr"), W, H, window(&standard));
    write_depth(&s.join("rev.exr"), W, H, window(&reversed));
    write_depth(&s.join("lin.exr"), W, H, metres.clone());
    let base = ["--fovy", "60", "--near", "0.5", "--far", "20"];
    let run = |input: &str, depth: &str| {
        let out = format!("{input}.pfm");
        let mut args = vec!["ao", input, "-o", &out, "--depth", depth];
        args.extend_from_slice(&base);
        s.sao(&args).assert().success();
        read_visibility(&s.join(&out), W, H)
    };
    let lin = run("lin.exr", "linear");
    let std = run("std.exr", "window");
    let rev = run("rev.exr", "window-reversed");
    check_box(&std);
    for (name, v) in [("standard", &std), ("reversed", &rev)] {
        let worst = v.iter().zip(&lin).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
        assert!(worst <= 2.0 / 255.0, "{name} differs from linear by {worst}");
    }
}

#[test]
fn camera_from_sidecar_file_and_intrinsics() {
    let s = setup("ao-camera");
    write_depth(&s.join("box.pfm"), W, H, box_scene(W, H));
    std::fs::write(s.join("box.pfm.json"), r#"{"fovy": 60, "depth": "linear"}"#).unwrap();
    s.sao(&["ao", "box.pfm", "-o", "side.pfm"]).assert().success();
    let side = read_visibility(&s.join("side.pfm"), W, H);
    s.sao(&[
        "ao",
        "box.pfm",
        "-o",
        "flags.pfm",
        "--fovy",
        "60",
        "--depth",
        "linear",
    ])
    .assert()
    .success();
    assert_eq!(side, read_visibility(&s.join("flags.pfm"), W, H));
    // The same camera as intrinsics: fy = (H/2)/tan(30°), centred.
    let f = (H as f64 / 2.0) / 30f64.to_radians().tan();
    let k = format!(
        "{{\"intrinsics\": [{f}, {f}, {}, {}], \"depth\": \"linear\"}}",
        W as f64 / 2.0 - 0.5,
        H as f64 / 2.0 - 0.5
    );
    std::fs::write(s.join("cam.json"), k).unwrap();
    s.sao(&["ao", "box.pfm", "-o", "k.pfm", "--camera", "cam.json"])
        .assert()
        .success();
    let kv = read_visibility(&s.join("k.pfm"), W, H);
    let worst = kv
        .iter()
        .zip(&side)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(worst < 1e-3, "intrinsics vs fovy: {worst}");
    // A 4×4 matrix in the JSON, OpenGL convention.
    let p = sao::Projection::perspective(60f64.to_radians(), W as f64 / H as f64, 0.1, 100.0).unwrap();
    let rows: Vec<Vec<f64>> = (0..4).map(|r| (0..4).map(|c| p.entry(r, c)).collect()).collect();
    let m = serde_json::json!({ "matrix": rows, "depth": "linear" });
    std::fs::write(s.join("m.json"), m.to_string()).unwrap();
    s.sao(&["ao", "box.pfm", "-o", "m.pfm", "--camera", "m.json"])
        .assert()
        .success();
    let mv = read_visibility(&s.join("m.pfm"), W, H);
    let worst = mv
        .iter()
        .zip(&side)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f32::max);
    assert!(worst < 1e-3, "matrix vs fovy: {worst}");
}

/// `--ortho-height`: the CLI's visibility is the library's for the same orthographic
/// projection, settings and depth, pixel for pixel (exactly in a float format, within the
/// rounding of 8- and 16-bit PNGs), for linear and for window depth.
#[test]
fn orthographic_camera_matches_the_library() {
    let s = setup("ao-ortho");
    let metres = box_scene(W, H);
    let aspect = W as f64 / H as f64;
    let library = |depth: &[f32], format: sao::DepthFormat, p: &sao::Projection| {
        let image = sao::DepthImage::new(depth, W, H, format).unwrap();
        sao::compute(&image, p, &sao::Settings::pc()).unwrap()
    };
    let close = |got: &[f32], want: &[f32], step: f32, what: &str| {
        let worst = got
            .iter()
            .zip(want)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f32::max);
        // A float format must match exactly; a PNG within half a step (and f32 noise).
        let slack = if step == 0.0 { 0.0 } else { 1e-6 };
        assert!(worst <= 0.5 * step + slack, "{what}: off the library by {worst}");
    };
    // Linear depth: the planes only bound the depth, and default to 0 and 1e6 m.
    write_depth(&s.join("box.pfm"), W, H, metres.clone());
    let p = sao::Projection::orthographic(3.0, aspect, 0.0, 1e6, false).unwrap();
    let want = library(&metres, sao::DepthFormat::Linear, &p);
    // A 3 m tall view of the box scene: the open wall is lit, the wall beside the box dark.
    check_box(&want);
    let ortho = ["--ortho-height", "3", "--depth", "linear"];
    for (out, extra, step) in [
        ("o.pfm", None, 0.0),
        ("o.png", None, 1.0 / 255.0),
        ("o16.png", Some("--png16"), 1.0 / 65535.0),
    ] {
        let mut args = vec!["ao", "box.pfm", "-o", out];
        args.extend_from_slice(&ortho);
        args.extend(extra);
        s.sao(&args).assert().success();
        close(&read_visibility(&s.join(out), W, H), &want, step, out);
    }
    // Window depth, standard and reversed, with the planes given.
    for (depth, reversed) in [("window", false), ("window-reversed", true)] {
        let p = sao::Projection::orthographic(3.0, aspect, 1.0, 10.0, reversed).unwrap();
        let window: Vec<f32> = metres.iter().map(|&m| p.depth_from_z(-m as f64) as f32).collect();
        let input = format!("{depth}.exr");
        let out = format!("{depth}.pfm");
        write_depth(&s.join(&input), W, H, window.clone());
        s.sao(&[
            "ao",
            &input,
            "-o",
            &out,
            "--ortho-height",
            "3",
            "--depth",
            depth,
            "--near",
            "1",
            "--far",
            "10",
        ])
        .assert()
        .success();
        let want = library(&window, sao::DepthFormat::Window, &p);
        check_box(&want);
        close(&read_visibility(&s.join(&out), W, H), &want, 0.0, &out);
    }
}

#[test]
fn settings_flags_change_the_result() {
    let s = setup("ao-settings");
    write_depth(&s.join("box.pfm"), W, H, box_scene(W, H));
    let run = |out: &str, extra: &[&str]| {
        let mut args = vec!["ao", "box.pfm", "-o", out, "--depth", "linear", "--fovy", "60"];
        args.extend_from_slice(extra);
        s.sao(&args).assert().success();
        read_visibility(&s.join(out), W, H)
    };
    let base = run("a.pfm", &[]);
    let strong = run(
        "b.pfm",
        &[
            "--intensity",
            "3",
            "--radius",
            "2",
            "--preset",
            "high",
            "--falloff",
            "c",
        ],
    );
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    assert!(mean(&strong) < mean(&base));
    let off = run("c.pfm", &["--intensity", "0"]);
    assert!(
        off.iter().all(|&v| v > 0.999),
        "intensity 0 leaves everything unoccluded"
    );
}

#[test]
fn mask_makes_background() {
    let s = setup("ao-mask");
    write_depth(&s.join("box.pfm"), W, H, box_scene(W, H));
    let mask = image::GrayImage::from_fn(W as u32, H as u32, |x, _| {
        image::Luma([if x < 8 { 0 } else { 255 }])
    });
    mask.save(s.join("mask.png")).unwrap();
    s.sao(&[
        "ao", "box.pfm", "-o", "v.pfm", "--mask", "mask.png", "--depth", "linear", "--fovy", "60",
    ])
    .assert()
    .success();
    let v = read_visibility(&s.join("v.pfm"), W, H);
    assert!((0..H).all(|y| (0..8).all(|x| v[y * W + x] == 1.0)));
}

#[test]
fn batch_of_files_and_directories() {
    let s = setup("ao-batch");
    std::fs::create_dir(s.join("in")).unwrap();
    for name in ["a.pfm", "b.exr", "c.npy"] {
        write_depth(&s.join("in").join(name), W, H, box_scene(W, H));
    }
    std::fs::write(s.join("in").join("notes.txt"), "not a depth map").unwrap();
    let out = s
        .sao(&[
            "ao", "in", "-o", "out", "--depth", "linear", "--fovy", "60", "--format", "exr", "-q",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(stderr(&out), "", "-q prints nothing on success");
    for name in ["a.exr", "b.exr", "c.exr"] {
        check_box(&read_visibility(&s.join("out").join(name), W, H));
    }
    // Explicit files into an existing directory, with a summary when not quiet.
    let out = s
        .sao(&[
            "ao", "in/a.pfm", "in/b.exr", "-o", "out2/", "--depth", "linear", "--fovy", "60",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("wrote 2 visibility images"),
        "{}",
        stderr(&out)
    );
    assert_eq!(std::fs::read_dir(s.join("out2")).unwrap().count(), 2);
}

#[test]
fn gpu_backend_matches_the_cpu() {
    let s = setup("ao-gpu");
    write_depth(&s.join("box.pfm"), W, H, box_scene(W, H));
    s.sao(&[
        "ao",
        "box.pfm",
        "-o",
        "cpu.pfm",
        "--depth",
        "linear",
        "--fovy",
        "60",
        "--backend",
        "cpu",
    ])
    .assert()
    .success();
    let out = s
        .sao(&[
            "ao",
            "box.pfm",
            "-o",
            // 8-bit: the GPU backend refuses float outputs (its visibility is R8Unorm).
            "gpu.png",
            "--depth",
            "linear",
            "--fovy",
            "60",
            "--backend",
            "gpu",
        ])
        .env("XDG_RUNTIME_DIR", s.path())
        .output()
        .unwrap();
    if !out.status.success() {
        // Only a missing adapter is a skip: a GPU that is there and fails (a shader, a
        // limit, a lost device) is a failure, and so is no adapter under SAO_REQUIRE_GPU=1.
        let err = stderr(&out);
        assert!(
            err.starts_with("sao: no GPU adapter"),
            "the GPU backend failed: {err}"
        );
        assert!(
            std::env::var("SAO_REQUIRE_GPU").as_deref() != Ok("1"),
            "SAO_REQUIRE_GPU=1 but there is no GPU adapter: {err}"
        );
        eprintln!(
            "skipped gpu_backend_matches_the_cpu: {} (set SAO_REQUIRE_GPU=1 to fail instead)",
            err.trim()
        );
        return;
    }
    let cpu = read_visibility(&s.join("cpu.pfm"), W, H);
    let gpu = read_visibility(&s.join("gpu.png"), W, H);
    let diffs: Vec<f32> = cpu.iter().zip(&gpu).map(|(a, b)| (a - b).abs()).collect();
    let max = diffs.iter().copied().fold(0.0, f32::max);
    let mean = diffs.iter().sum::<f32>() / diffs.len() as f32;
    // DESIGN §5: max 2/255, mean 0.25/255 (the CPU's f32 output vs the GPU's 8-bit target).
    assert!(
        max <= 2.0 / 255.0 + 1e-6 && mean <= 0.25 / 255.0 + 1e-6,
        "max {max}, mean {mean}"
    );
}

/// The real depth maps of `$SAO_DATA_DIR` (skipped, saying so, when it is unset; failing
/// when `SAO_REQUIRE_DATA=1`).
mod real_data {
    use super::*;
    use sao_scene::shared::data_dir_for_test;

    #[test]
    fn tum_kinect_png() {
        let Some(data) = data_dir_for_test("ao::real_data::tum_kinect_png") else {
            return;
        };
        let s = setup("ao-tum");
        let input = data.join("tum_rgbd/TUM_depth.png");
        let run = |out: &str, extra: &[&str]| {
            let mut args = vec![
                "ao",
                input.to_str().unwrap(),
                "-o",
                out,
                "--depth",
                "linear",
                "--depth-scale",
                "0.0002",
                "--intrinsics",
                "525,525,319.5,239.5",
                "--radius",
                "0.3",
            ];
            args.extend_from_slice(extra);
            let o = s.sao(&args).output().unwrap();
            assert!(o.status.success(), "{}", stderr(&o));
            (read_visibility(&s.join(out), 640, 480), stderr(&o))
        };
        let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
        // Kinect depth is quantised in 1/z: found, and smoothed without a hand-set bias.
        let (v, said) = run("tum.png", &[]);
        assert!(said.contains("their reciprocals come in steps of"), "{said}");
        assert!(!said.contains("warning"), "{said}");
        // Its raw values read as metres without the scale: a warning that names the flag,
        // and the run goes on with the values as given.
        let o = s
            .sao(&[
                "ao",
                input.to_str().unwrap(),
                "-o",
                "unscaled.png",
                "--depth",
                "linear",
                "--intrinsics",
                "525,525,319.5,239.5",
            ])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("warning: ") && stderr(&o).contains("give --depth-scale 0.001"),
            "{}",
            stderr(&o)
        );
        let (raw, _) = run("raw.png", &["--depth-step", "none"]);
        let (m, m_raw) = (mean(&v), mean(&raw));
        assert!(
            m > m_raw + 0.15 && m < 0.95,
            "mean visibility {m}, unconditioned {m_raw}"
        );
        let dark = v.iter().filter(|&&x| x < 0.7).count() as f32 / v.len() as f32;
        assert!(dark > 0.005, "some creases are occluded: {dark}");
        // Holes filled for the taps: a different image, holes still no data (1).
        let (filled, said) = run("filled.png", &["--holes", "fill"]);
        assert!(said.contains("holes filled"), "{said}");
        assert_ne!(filled, v);
        let depth = sao_scene::formats::read(&input, &Default::default()).unwrap();
        for (i, &z) in depth.data.iter().enumerate() {
            if z == 0.0 {
                assert_eq!(filled[i], 1.0, "hole {i}");
            }
        }
    }

    #[test]
    fn middlebury_disparity_pfm() {
        let Some(data) = data_dir_for_test("ao::real_data::middlebury_disparity_pfm") else {
            return;
        };
        let s = setup("ao-middlebury");
        let dir = data.join("middlebury2014_Q/Adirondack");
        let input = dir.join("disp0GT.pfm");
        let calib = dir.join("calib.txt");
        // The README's intrinsics and calibration, by flags ...
        s.sao(&[
            "ao",
            input.to_str().unwrap(),
            "-o",
            "flags.png",
            "--depth",
            "disparity",
            "--intrinsics",
            "1038.018,1038.018,322.037,243.393",
            "--baseline",
            "0.176252",
            "--doffs",
            "53.271",
            "--radius",
            "0.2",
        ])
        .assert()
        .success();
        // ... or from calib.txt, with the non-occlusion mask.
        let mask = dir.join("mask0nocc.png");
        s.sao(&[
            "ao",
            input.to_str().unwrap(),
            "-o",
            "calib.png",
            "--calib",
            calib.to_str().unwrap(),
            "--mask",
            mask.to_str().unwrap(),
            "--radius",
            "0.2",
        ])
        .assert()
        .success();
        let a = read_visibility(&s.join("flags.png"), 718, 496);
        let b = read_visibility(&s.join("calib.png"), 718, 496);
        for v in [&a, &b] {
            let mean = v.iter().sum::<f32>() / v.len() as f32;
            assert!(mean > 0.5 && mean < 0.99, "mean visibility {mean}");
        }
        // The full-size calib.txt beside the quarter-size map: its intrinsics are four times
        // too long for it, which is an error naming both sizes, and nothing is written.
        let full = std::fs::read_to_string(&calib)
            .unwrap()
            .replace("width= 718", "width= 2872")
            .replace("height= 496", "height= 1984");
        std::fs::write(s.join("full.txt"), full).unwrap();
        let out = s
            .sao(&[
                "ao",
                input.to_str().unwrap(),
                "-o",
                "full.png",
                "--calib",
                "full.txt",
            ])
            .output()
            .unwrap();
        let said = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{said}");
        assert!(
            said.contains("the camera is for 2872x1984 images but the depth map is 718x496"),
            "{said}"
        );
        assert!(!s.join("full.png").exists());
    }

    /// Disparity rounded to ¼ px, as a stereo matcher gives it: `--depth-step auto` (the
    /// default) finds the step, says so and brings SAO back near the clean input's result;
    /// `none` keeps today's dark staircase; float disparity has no step.
    #[test]
    fn rounded_disparity_finds_its_step() {
        let Some(data) = data_dir_for_test("ao::real_data::rounded_disparity_finds_its_step") else {
            return;
        };
        let s = setup("ao-rounded-disparity");
        let dir = data.join("middlebury2014_Q/Adirondack");
        let clean = sao_scene::formats::read(&dir.join("disp0GT.pfm"), &Default::default()).unwrap();
        let (w, h) = (clean.width, clean.height);
        let rounded: Vec<f32> = clean
            .data
            .iter()
            .map(|&d| if d.is_finite() { (d * 4.0).round() / 4.0 } else { d })
            .collect();
        write_depth(&s.join("rounded.pfm"), w, h, rounded);
        let calib = dir.join("calib.txt");
        let run = |input: &str, out: &str, extra: &[&str]| {
            let mut args = vec![
                "ao",
                input,
                "-o",
                out,
                "--calib",
                calib.to_str().unwrap(),
                "--radius",
                "0.3",
            ];
            args.extend_from_slice(extra);
            let o = s.sao(&args).output().unwrap();
            assert!(o.status.success(), "{}", stderr(&o));
            (read_visibility(&s.join(out), w, h), stderr(&o))
        };
        let (clean_v, clean_err) = run(dir.join("disp0GT.pfm").to_str().unwrap(), "clean.pfm", &[]);
        assert!(!clean_err.contains("steps of"), "{clean_err}");
        let (auto_v, auto_err) = run("rounded.pfm", "auto.pfm", &[]);
        assert!(
            auto_err.contains("steps of 0.25 (found in the data)"),
            "{auto_err}"
        );
        let (none_v, none_err) = run("rounded.pfm", "none.pfm", &["--depth-step", "none"]);
        assert!(!none_err.contains("steps of"), "{none_err}");
        let (given_v, _) = run("rounded.pfm", "given.pfm", &["--depth-step", "0.25"]);
        assert_eq!(given_v, auto_v);
        let mae = |v: &[f32]| {
            let n = v.len() as f64;
            v.iter()
                .zip(&clean_v)
                .map(|(a, b)| (a - b).abs() as f64)
                .sum::<f64>()
                / n
        };
        let (today, now) = (mae(&none_v), mae(&auto_v));
        eprintln!("rounded disparity: MAE against clean {today:.4} as is, {now:.4} conditioned");
        assert!(today > 0.1 && now < 0.04, "{today} {now}");
    }
}

#[test]
fn depth_step_values_are_checked() {
    let s = setup("ao-depth-step");
    write_depth(&s.join("box.pfm"), W, H, box_scene(W, H));
    for (bad, want) in [
        (&["--depth-step", "0"][..], "expected auto, none or a step > 0"),
        (&["--depth-step", "fine"][..], "expected auto, none or a step > 0"),
    ] {
        let mut args = vec![
            "ao", "box.pfm", "-o", "v.png", "--depth", "linear", "--fovy", "60",
        ];
        args.extend_from_slice(bad);
        let o = s.sao(&args).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(want), "{}", stderr(&o));
    }
    // Window depth has no step to smooth.
    let o = s
        .sao(&[
            "ao",
            "box.pfm",
            "-o",
            "v.png",
            "--fovy",
            "60",
            "--near",
            "0.1",
            "--far",
            "100",
            "--depth-step",
            "0.01",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not window depth"), "{}", stderr(&o));
    // Nor holes: its clear value is background.
    let o = s
        .sao(&[
            "ao", "box.pfm", "-o", "v.png", "--fovy", "60", "--near", "0.1", "--far", "100", "--holes",
            "fill",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--holes fill applies to linear"),
        "{}",
        stderr(&o)
    );
    let o = s
        .sao(&[
            "ao", "box.pfm", "-o", "v.png", "--fovy", "60", "--depth", "linear", "--holes", "some",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}
