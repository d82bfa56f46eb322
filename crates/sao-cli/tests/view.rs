//! `sao view --frames N --screenshot FILE`: in the window where there is a display (CI runs
//! the tests under Xvfb), offscreen where there is none; the screenshot of the visibility view
//! against `sao demo`'s CPU visibility of the same scene, camera and size; its errors.

use crate::{read_visibility, setup, stderr};

/// How many times a run that could not reach the X server is tried in all.
const DISPLAY_TRIES: u32 = 3;

/// Runs `sao view` with `args` in `s`; `None` (after saying so) when there is no GPU adapter
/// and `SAO_REQUIRE_GPU` is not 1.
///
/// A run that could not connect to the display is tried again, up to [`DISPLAY_TRIES`] times
/// in all, saying so: under Xvfb on a loaded CI machine a connection has once been refused
/// ("Failed to open connection to X server") while the other windows opened, and winit caches
/// that failure for the life of the process, so only a new process can try again. Any other
/// failure is returned at once.
fn view(s: &crate::Setup, args: &[&str]) -> Option<std::process::Output> {
    let mut all = vec!["view"];
    all.extend_from_slice(args);
    let run = || s.sao(&all).env("XDG_RUNTIME_DIR", s.path()).output().unwrap();
    let mut out = run();
    for _ in 1..DISPLAY_TRIES {
        if out.status.success() || !stderr(&out).contains("cannot open a window") {
            break;
        }
        eprintln!("retrying: {}", stderr(&out).trim());
        std::thread::sleep(std::time::Duration::from_secs(1));
        out = run();
    }
    if !out.status.success() && stderr(&out).starts_with("sao: opening the GPU") {
        assert!(
            std::env::var("SAO_REQUIRE_GPU").as_deref() != Ok("1"),
            "SAO_REQUIRE_GPU=1 but there is no GPU: {}",
            stderr(&out)
        );
        eprintln!(
            "skipped: {} (set SAO_REQUIRE_GPU=1 to fail instead)",
            stderr(&out).trim()
        );
        return None;
    }
    Some(out)
}

#[test]
fn visibility_screenshot_equals_the_cpu_on_ray_cast_depth() {
    let s = setup("view-visibility");
    let Some(out) = view(
        &s,
        &[
            "--size",
            "640x360",
            "--mode",
            "visibility",
            "--frames",
            "3",
            "--screenshot",
            "v.png",
        ],
    ) else {
        return;
    };
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("median frame"), "{text}");
    assert!(text.contains("wrote v.png"), "{text}");
    s.sao(&["demo", "--size", "640x360", "--out", "cpu"])
        .assert()
        .success();
    let gpu = read_visibility(&s.join("v.png"), 640, 360);
    let cpu = read_visibility(&s.join("cpu/visibility.png"), 640, 360);
    let diffs: Vec<f32> = gpu.iter().zip(&cpu).map(|(a, b)| (a - b).abs()).collect();
    let mae = diffs.iter().sum::<f32>() / diffs.len() as f32;
    let close = diffs.iter().filter(|&&d| d <= 8.0 / 255.0 + 1e-6).count() as f32 / diffs.len() as f32;
    assert!(mae <= 0.01, "MAE {mae}");
    assert!(close >= 0.99, "{close} within 8/255");
}

#[test]
fn without_a_display_the_frames_render_offscreen() {
    let s = setup("view-offscreen");
    let mut cmd = s.sao(&[
        "view",
        "--size",
        "96x54",
        "--frames",
        "2",
        "--screenshot",
        "o.png",
    ]);
    cmd.env("XDG_RUNTIME_DIR", s.path())
        .env_remove("DISPLAY")
        .env_remove("WAYLAND_DISPLAY");
    let out = cmd.output().unwrap();
    if !out.status.success() && stderr(&out).starts_with("sao: opening the GPU") {
        eprintln!("skipped: no GPU adapter");
        return;
    }
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("rendering offscreen"), "{text}");
    read_visibility(&s.join("o.png"), 96, 54);
}

#[test]
fn with_a_display_the_frames_render_in_the_window() {
    if std::env::var_os("DISPLAY").is_none_or(|d| d.is_empty()) {
        eprintln!("skipped: no DISPLAY (CI runs the tests under Xvfb)");
        return;
    }
    let s = setup("view-window");
    let Some(out) = view(
        &s,
        &["--size", "160x90", "--frames", "3", "--screenshot", "w.png"],
    ) else {
        return;
    };
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(!text.contains("offscreen"), "{text}");
    assert!(text.contains("over 3 frames"), "{text}");
    read_visibility(&s.join("w.png"), 160, 90);
}

#[test]
fn every_mode_writes_its_screenshot() {
    let s = setup("view-modes");
    for mode in ["shaded", "visibility", "raw", "depth", "normals"] {
        let file = format!("{mode}.png");
        let args = [
            "--size",
            "96x54",
            "--mode",
            mode,
            "--frames",
            "1",
            "--screenshot",
            &file,
        ];
        let Some(out) = view(&s, &args) else { return };
        assert!(out.status.success(), "{mode}: {}", stderr(&out));
        assert!(s.join(&file).is_file(), "{mode}");
    }
}

#[test]
fn a_camera_from_flags_moves_the_view() {
    let s = setup("view-camera");
    let base = ["--size", "96x54", "--mode", "depth", "--frames", "1"];
    let Some(out) = view(&s, &[&base[..], &["--screenshot", "a.png"]].concat()) else {
        return;
    };
    assert!(out.status.success(), "{}", stderr(&out));
    let flags = [
        "--eye",
        "3,2,6",
        "--target",
        "0,0.5,0",
        "--fovy",
        "50",
        "--screenshot",
        "b.png",
    ];
    let out = view(&s, &[&base[..], &flags[..]].concat()).unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert_ne!(
        std::fs::read(s.join("a.png")).unwrap(),
        std::fs::read(s.join("b.png")).unwrap()
    );
}

#[test]
fn a_scene_file_with_a_bad_camera_is_an_error() {
    let s = setup("view-bad-camera");
    std::fs::write(s.join("tri.obj"), "v 0 0 -2\nv 1 0 -2\nv 0 1 -2\nf 1 2 3\n").unwrap();
    std::fs::write(s.join("tri.json"), "{\"eye\": [0, 0]").unwrap();
    let out = s
        .sao(&["view", "tri.obj", "--frames", "1", "--screenshot", "x.png"])
        .output()
        .unwrap();
    let code = out.status.code();
    assert!(code == Some(1) || code == Some(2), "{code:?}: {}", stderr(&out));
    assert!(stderr(&out).contains("tri.json"), "{}", stderr(&out));
    assert!(!s.join("x.png").exists());
}

#[test]
fn bad_view_arguments_are_usage_errors() {
    let s = setup("view-bad");
    let cases: [(&[&str], &str); 6] = [
        (
            &["--mode", "sepia", "--frames", "1", "--screenshot", "x.png"],
            "unknown --mode \"sepia\"",
        ),
        (
            &["--frames", "1"],
            "--frames N and --screenshot FILE.png go together",
        ),
        (
            &["--frames", "0", "--screenshot", "x.png"],
            "--frames must be >= 1",
        ),
        (
            &["nowhere.glb", "--frames", "1", "--screenshot", "x.png"],
            "is not \"builtin\"",
        ),
        (
            &["--scale", "0.5", "--frames", "1", "--screenshot", "x.png"],
            "--scale and --drop apply to scene files only",
        ),
        (
            &["--eye", "0,1,2", "--frames", "1", "--screenshot", "x.png"],
            "required",
        ),
    ];
    for (args, message) in cases {
        let mut all = vec!["view"];
        all.extend_from_slice(args);
        let out = s.sao(&all).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(message), "{args:?}: {}", stderr(&out));
        assert!(!s.join("x.png").exists(), "{args:?} wrote a file");
    }
}
