//! `sao demo`, `sao render` and `sao compare`: scenes, ray-cast depth and truth.

use crate::{read_visibility, setup, stderr};

#[test]
fn help_lists_every_subcommand() {
    let s = setup("help");
    let out = s.sao(&["--help"]).output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for sub in ["demo", "ao", "render", "compare", "bench"] {
        assert!(text.contains(sub), "{text}");
    }
}

fn rgb_size(path: &std::path::Path) -> (u32, u32) {
    let img = image::open(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    (img.width(), img.height())
}

#[test]
fn demo_writes_every_image_and_the_table() {
    let s = setup("demo");
    let out = s
        .sao(&["demo", "--out", "o", "--size", "128x72"])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "SAO obscurance (cpu)",
        "SAO total",
        "ray-traced truth 32x18",
        "MAE",
        "RMSE",
    ] {
        assert!(text.contains(want), "{want}: {text}");
    }
    let o = s.join("o");
    let depth = sao_scene::formats::read(&o.join("depth.exr"), &Default::default()).unwrap();
    assert_eq!((depth.width, depth.height), (128, 72));
    assert!(depth.data.iter().all(|d| (0.0..=1.0).contains(d)));
    assert!(depth.data.iter().any(|&d| d < 1.0), "something is in view");
    let v = read_visibility(&o.join("visibility.png"), 128, 72);
    let mean = v.iter().sum::<f32>() / v.len() as f32;
    assert!(mean > 0.5 && mean < 1.0, "mean visibility {mean}");
    assert_eq!(rgb_size(&o.join("shaded.png")), (128, 72));
    read_visibility(&o.join("truth.png"), 32, 18);
    assert_eq!(rgb_size(&o.join("error.png")), (32, 18));
    assert_eq!(rgb_size(&o.join("compare.png")), (3 * 32 + 8, 18));
    // MAE is small on the built-in scene.
    let mae: f64 = text
        .split("MAE ")
        .nth(1)
        .and_then(|t| t.split_whitespace().next())
        .and_then(|t| t.parse().ok())
        .unwrap();
    assert!(mae < 0.2, "MAE {mae}");
}

#[test]
fn render_an_obj_with_truth() {
    let s = setup("render");
    // A floor and a box standing on it, in centimetres.
    let obj = "\
v -300 0 -300\nv 300 0 -300\nv 300 0 300\nv -300 0 300\n\
v -50 0 -50\nv 50 0 -50\nv 50 100 -50\nv -50 100 -50\n\
v -50 0 50\nv 50 0 50\nv 50 100 50\nv -50 100 50\n\
o floor\nf 1 2 3 4\n\
o box\nf 5 6 7 8\nf 9 10 11 12\nf 5 9 12 8\nf 6 10 11 7\nf 8 7 11 12\n";
    std::fs::write(s.join("scene.obj"), obj).unwrap();
    let args = [
        "render",
        "scene.obj",
        "--scale",
        "0.01",
        "--eye",
        "2,1.5,2.5",
        "--target",
        "0,0.3,0",
        "--fovy",
        "50",
        "--size",
        "64x48",
        "--truth",
        "--radius",
        "0.5",
        "-o",
        "r",
    ];
    let out = s.sao(&args).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let v = read_visibility(&s.join("r/visibility.png"), 64, 48);
    assert!(
        v.iter().any(|&x| x < 0.8),
        "the box's contact with the floor is occluded"
    );
    for f in ["depth.exr", "shaded.png", "truth.png", "error.png", "compare.png"] {
        assert!(s.join("r").join(f).is_file(), "{f}");
    }
    // Without --truth only the first three; dropping the box leaves a bare floor.
    let out = s
        .sao(&[
            "render",
            "scene.obj",
            "--scale",
            "0.01",
            "--eye",
            "2,1.5,2.5",
            "--target",
            "0,0.3,0",
            "--fovy",
            "50",
            "--size",
            "32x24",
            "--drop",
            "box",
            "-o",
            "r2",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!s.join("r2/truth.png").exists());
    let v = read_visibility(&s.join("r2/visibility.png"), 32, 24);
    assert!(v.iter().all(|&x| x > 0.95), "a bare floor is unoccluded");
}

#[test]
fn render_errors() {
    let s = setup("render-errors");
    let out = s
        .sao(&[
            "render", "none.obj", "--eye", "0,0,1", "--target", "0,0,0", "--fovy", "50", "-o", "r",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(
        stderr(&out).starts_with("sao: loading scene none.obj"),
        "{}",
        stderr(&out)
    );
    std::fs::write(s.join("bad.obj"), "v 0 0 0\nf 1 2 3\n").unwrap();
    let out = s
        .sao(&[
            "render", "bad.obj", "--eye", "0,0,1", "--target", "0,0,0", "--fovy", "50", "-o", "r",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("bad.obj"), "{}", stderr(&out));
    assert!(
        !s.join("r").exists(),
        "no output directory for a scene that did not load"
    );
}

#[test]
fn compare_prints_markdown_and_writes_csv_and_json() {
    let s = setup("compare");
    let out = s
        .sao(&[
            "compare",
            "builtin",
            "--presets",
            "console,pc",
            "--samples",
            "16",
            "--falloffs",
            "b,c",
            "--size",
            "96x54",
            "--rays",
            "32",
            "--csv",
            "c.csv",
            "--json",
            "c.json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.starts_with("| scene"), "{text}");
    for col in ["variant", "ms", "MAE", "RMSE", "SSIM"] {
        assert!(text.lines().next().unwrap().contains(col), "{text}");
    }
    // 3 sample counts × 2 falloffs.
    assert_eq!(
        text.lines().filter(|l| l.starts_with("| builtin")).count(),
        6,
        "{text}"
    );
    let csv = std::fs::read_to_string(s.join("c.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7);
    assert!(
        csv.starts_with("scene,variant,samples,falloff,ms,mae,rmse,ssim\n"),
        "{csv}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.join("c.json")).unwrap()).unwrap();
    assert_eq!(json.as_array().unwrap().len(), 6);
    assert!(json[0]["mae"].as_f64().unwrap() < 0.3);
    // Unknown scenes are usage errors.
    let out = s.sao(&["compare", "atlantis"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}
