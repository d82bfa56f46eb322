//! Every error a user can meet: a one-line message naming the file and the problem, exit
//! code 2 for usage and 1 for data, no panic, and no output left behind.

use std::path::Path;

use crate::{box_scene, setup, stderr, write_depth, Setup};

const W: usize = 16;
const H: usize = 12;

fn bad_file(name: &str) -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/bad")
        .join(name)
}

/// Runs `sao ARGS`, checks the exit code, that stderr is one `sao: ` line containing
/// every `want`, and that no output file (or temporary) appeared in the directory.
fn fails(s: &Setup, args: &[&str], code: i32, want: &[&str]) {
    let before = s.files();
    let out = s.sao(args).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(code), "{args:?}: {err}");
    assert!(
        err.starts_with("sao: ") || err.starts_with("error: "),
        "{args:?}: {err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: one line, got {err}");
    for w in want {
        assert!(err.contains(w), "{args:?}: {err:?} lacks {w:?}");
    }
    assert!(!err.contains("panicked") && !err.contains("backtrace"), "{err}");
    assert!(out.stdout.is_empty(), "{args:?}: nothing on stdout");
    assert_eq!(s.files(), before, "{args:?}: no output left behind");
}

const CAM: [&str; 4] = ["--depth", "linear", "--fovy", "60"];

fn ao<'a>(input: &'a str, output: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["ao", input, "-o", output];
    v.extend_from_slice(extra);
    v
}

#[test]
fn missing_and_unreadable_files() {
    let s = setup("bad-missing");
    fails(
        &s,
        &ao("nope.pfm", "v.png", &CAM),
        1,
        &["reading depth map nope.pfm", "No such file"],
    );
    std::fs::create_dir(s.join("dir.pfm")).unwrap();
    fails(
        &s,
        &ao("dir.pfm", "v.png", &CAM),
        2,
        &["no depth files", "dir.pfm"],
    );
}

#[test]
fn unknown_extensions_are_usage_errors() {
    let s = setup("bad-ext");
    std::fs::write(s.join("d.tiff"), b"II*\0").unwrap();
    fails(
        &s,
        &ao("d.tiff", "v.png", &CAM),
        2,
        &["input d.tiff", "unknown extension \"tiff\""],
    );
    write_depth(&s.join("d.pfm"), W, H, box_scene(W, H));
    fails(
        &s,
        &ao("d.pfm", "v.jpg", &CAM),
        2,
        &["output v.jpg", "unknown extension \"jpg\""],
    );
    fails(&s, &ao("d.pfm", "v", &CAM), 2, &["output v", "unknown extension"]);
}

#[test]
fn truncated_corrupt_and_absurd_files() {
    let s = setup("bad-files");
    for (name, want) in [
        (
            "truncated.pfm",
            "truncated PFM file: pixel data: expected 64 bytes, found 6",
        ),
        ("wrong_magic.pfm", "invalid PFM file: magic is \"P6\""),
        (
            "absurd.pfm",
            "image of 100000x100000 pixels exceeds the memory limit of 512 MiB",
        ),
        (
            "absurd.npy",
            "image of 200000x200000 pixels exceeds the memory limit",
        ),
        ("garbage.exr", "EXR file"),
        ("truncated.png", "PNG file"),
    ] {
        let path = bad_file(name);
        let p = path.to_str().unwrap();
        fails(&s, &ao(p, "v.png", &CAM), 1, &["reading depth map", name, want]);
    }
}

#[test]
fn bad_values() {
    let s = setup("bad-values");
    // NaN is the library's "no measurement" in linear depth, and an error in window depth.
    let mut nan = box_scene(W, H);
    nan[3 * W + 5] = f32::NAN;
    write_depth(&s.join("nan.pfm"), W, H, nan);
    s.sao(&ao("nan.pfm", "nan.pfm.png", &CAM)).assert().success();
    std::fs::remove_file(s.join("nan.pfm.png")).unwrap();
    let mut nan = vec![0.9f32; W * H];
    nan[3 * W + 5] = f32::NAN;
    write_depth(&s.join("nanw.pfm"), W, H, nan);
    fails(
        &s,
        &ao(
            "nanw.pfm",
            "v.png",
            &["--fovy", "60", "--near", "0.1", "--far", "100"],
        ),
        1,
        &["depth map nanw.pfm", "window depth at pixel (5, 3) is NaN"],
    );
    let mut neg = box_scene(W, H);
    neg[7] = -1.0;
    write_depth(&s.join("neg.npy"), W, H, neg);
    fails(
        &s,
        &ao("neg.npy", "v.png", &CAM),
        1,
        &["depth map neg.npy", "linear depth at pixel (7, 0) is negative"],
    );
    write_depth(&s.join("far.pfm"), W, H, vec![1.5; W * H]);
    fails(
        &s,
        &ao(
            "far.pfm",
            "v.png",
            &["--fovy", "60", "--near", "0.1", "--far", "10"],
        ),
        1,
        &["depth map far.pfm", "outside [0, 1]"],
    );
}

#[test]
fn mask_of_the_wrong_size() {
    let s = setup("bad-mask");
    write_depth(&s.join("d.pfm"), W, H, box_scene(W, H));
    image::GrayImage::new(4, 4).save(s.join("m.png")).unwrap();
    let mut args = ao("d.pfm", "v.png", &CAM);
    args.extend_from_slice(&["--mask", "m.png"]);
    fails(&s, &args, 1, &["mask is 4x4 but depth map d.pfm is 16x12"]);
    let mut args = ao("d.pfm", "v.png", &CAM);
    args.extend_from_slice(&["--mask", "none.png"]);
    fails(&s, &args, 1, &["reading mask none.png"]);
}

#[test]
fn missing_or_bad_camera() {
    let s = setup("bad-camera");
    write_depth(&s.join("d.pfm"), W, H, box_scene(W, H));
    fails(
        &s,
        &ao("d.pfm", "v.png", &["--depth", "linear"]),
        2,
        &["depth map d.pfm", "missing camera"],
    );
    fails(
        &s,
        &ao("d.pfm", "v.png", &["--fovy", "60"]),
        2,
        &["missing camera", "--near M and --far"],
    );
    fails(
        &s,
        &ao("d.pfm", "v.png", &["--fovy", "200", "--depth", "linear"]),
        2,
        &["invalid camera"],
    );
    std::fs::write(s.join("c.json"), "{\"fovy\": 60, \"ortho_height\": 2}").unwrap();
    fails(
        &s,
        &ao("d.pfm", "v.png", &["--camera", "c.json"]),
        1,
        &["reading camera c.json", "only one of"],
    );
    fails(
        &s,
        &ao("d.pfm", "v.png", &["--camera", "none.json"]),
        1,
        &["reading camera none.json"],
    );
    fails(
        &s,
        &ao("d.pfm", "v.png", &["--depth", "disparity", "--fovy", "60"]),
        2,
        &["disparity input needs --baseline"],
    );
}

#[test]
fn bad_flags_are_usage_errors() {
    let s = setup("bad-flags");
    write_depth(&s.join("d.pfm"), W, H, box_scene(W, H));
    let mut args = ao("d.pfm", "v.png", &CAM);
    args.extend_from_slice(&["--radius", "-1"]);
    fails(&s, &args, 2, &["--radius must be > 0 and finite, got -1"]);
    // The flag the user typed, never the Rust field.
    let mut args = ao("d.pfm", "v.png", &CAM);
    args.extend_from_slice(&["--blur-radius", "9"]);
    fails(&s, &args, 2, &["sao: --blur-radius must be in 0..=6, got 9"]);
    let mut args = ao("d.pfm", "v.png", &CAM);
    args.extend_from_slice(&["--blur-stride", "0"]);
    fails(&s, &args, 2, &["sao: --blur-stride must be"]);
    let mut args = ao("d.pfm", "v.png", &CAM);
    args.extend_from_slice(&["--backend", "tpu"]);
    let out = s.sao(&args).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = s
        .sao(&["ao", "d.pfm", "-o", "v.png", "--frobnicate"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("--frobnicate"));
    let out = s.sao(&["ao", "--help"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("--depth-scale"));
}

#[test]
fn failure_keeps_an_existing_output() {
    let s = setup("bad-keep");
    std::fs::write(s.join("v.png"), b"previous").unwrap();
    let path = bad_file("truncated.pfm");
    fails(
        &s,
        &ao(path.to_str().unwrap(), "v.png", &CAM),
        1,
        &["truncated PFM"],
    );
    assert_eq!(std::fs::read(s.join("v.png")).unwrap(), b"previous");
    // Success replaces it.
    write_depth(&s.join("d.pfm"), W, H, box_scene(W, H));
    s.sao(&ao("d.pfm", "v.png", &CAM)).assert().success();
    assert_ne!(std::fs::read(s.join("v.png")).unwrap(), b"previous");
}

#[test]
fn batch_with_one_bad_file() {
    let s = setup("bad-batch");
    std::fs::create_dir(s.join("in")).unwrap();
    write_depth(&s.join("in/a.pfm"), W, H, box_scene(W, H));
    write_depth(&s.join("in/c.npy"), W, H, box_scene(W, H));
    std::fs::copy(bad_file("truncated.pfm"), s.join("in/b.pfm")).unwrap();
    let out = s
        .sao(&["ao", "in", "-o", "out", "-q", "--depth", "linear", "--fovy", "60"])
        .output()
        .unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("reading depth map in/b.pfm: truncated PFM file"),
        "{err}"
    );
    assert!(err.contains("1 of 3 inputs failed: in/b.pfm"), "{err}");
    let mut written: Vec<String> = std::fs::read_dir(s.join("out"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    written.sort();
    assert_eq!(written, ["a.png", "c.png"]);
    // Two inputs that would write the same output are refused before any work.
    write_depth(&s.join("in2.pfm"), W, H, box_scene(W, H));
    write_depth(&s.join("in2.npy"), W, H, box_scene(W, H));
    let out = s
        .sao(&[
            "ao", "in2.pfm", "in2.npy", "-o", "o2", "--depth", "linear", "--fovy", "60",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("same output"), "{}", stderr(&out));
    assert!(!s.join("o2").exists());
}

/// `--backend gpu` computes 8-bit visibility: float outputs are refused by name, before any
/// GPU is opened (so this holds on machines without one).
#[test]
fn gpu_backend_refuses_float_outputs() {
    let s = setup("gpu-float");
    write_depth(&s.join("d.pfm"), W, H, box_scene(W, H));
    for (out, extra, want) in [
        ("v.exr", &[][..], ".exr output"),
        ("v.npy", &[], ".npy output"),
        ("v.pfm", &[], ".pfm output"),
        ("v.png", &["--png16"], "--png16"),
    ] {
        let mut args = ao("d.pfm", out, &CAM);
        args.extend_from_slice(extra);
        args.extend_from_slice(&["--backend", "gpu"]);
        fails(
            &s,
            &args,
            2,
            &["--backend gpu writes 8-bit visibility", want, "--backend cpu"],
        );
    }
    // A directory batch with --format exr too.
    std::fs::create_dir(s.join("outdir")).unwrap();
    let mut args = ao("d.pfm", "outdir/", &CAM);
    args.extend_from_slice(&["--format", "exr", "--backend", "gpu"]);
    fails(&s, &args, 2, &[".exr output"]);
}

/// One camera schema: a scene camera beside a depth file is read (its field of view), with
/// a warning for each key a depth file's camera does not have.
#[test]
fn a_scene_camera_beside_a_depth_file_warns_and_works() {
    let s = setup("camera-schema");
    write_depth(&s.join("d.pfm"), W, H, box_scene(W, H));
    std::fs::write(
        s.join("d.json"),
        r#"{"eye": [0, 0, 1], "target": [0, 0, 0], "fov_y_degrees": 60, "depth": "linear"}"#,
    )
    .unwrap();
    let out = s.sao(&["ao", "d.pfm", "-o", "v.png"]).output().unwrap();
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(err.contains("sao: warning: ") && err.contains("d.json"), "{err}");
    assert!(err.contains("\"fov_y_degrees\" is read as \"fovy\""), "{err}");
    assert!(err.contains("\"eye\", \"target\" ignored"), "{err}");
    // The same file in the one schema's spelling is silent and gives the same image.
    let first = std::fs::read(s.join("v.png")).unwrap();
    std::fs::write(s.join("d.json"), r#"{"fovy": 60, "depth": "linear"}"#).unwrap();
    let out = s.sao(&["ao", "d.pfm", "-o", "v.png"]).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(stderr(&out), "");
    assert_eq!(std::fs::read(s.join("v.png")).unwrap(), first);
    std::fs::write(s.join("d.json"), r#"{"fovy": 60, "fov_y_degrees": 60}"#).unwrap();
    fails(&s, &["ao", "d.pfm", "-o", "w.png"], 1, &["not both"]);
}
