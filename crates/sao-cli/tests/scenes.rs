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
    let out = s.sao(&["demo", "-o", "o", "--size", "128x72"]).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    for want in [
        "SAO obscurance (cpu)",
        "SAO total",
        "median of 5 warm frames",
        "SAO first frame",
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
    // The error against the truth, pinned: SAO and the truth are deterministic (and
    // bit-identical across ISAs and thread counts), so any change to either formula moves
    // these. Measured at 128x72 against 32x18 truth, 256 rays: MAE 0.0401, RMSE 0.0935, SSIM
    // 0.609, bias +0.0027. Each tolerance is the printed rounding (half the last digit) with
    // as much again for slack; a 3 % change of intensity moves RMSE, SSIM and bias past it.
    let metric = |name: &str| -> f64 {
        text.split(&format!("{name} "))
            .nth(1)
            .and_then(|t| t.split_whitespace().next())
            .and_then(|t| t.parse().ok())
            .unwrap_or_else(|| panic!("no {name} in {text}"))
    };
    for (name, pinned, tolerance) in [
        ("MAE", 0.0401, 1e-4),
        ("RMSE", 0.0935, 1e-4),
        ("SSIM", 0.609, 1e-3),
        ("bias", 0.0027, 1e-4),
    ] {
        let got = metric(name);
        assert!(
            (got - pinned).abs() <= tolerance,
            "demo {name} {got} moved from the pinned {pinned} by more than {tolerance} \
             (re-measure if deliberate)"
        );
    }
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
    // Each error of the chain once: the system's message is not repeated after the path's.
    let said = stderr(&out);
    assert_eq!(said.matches("No such file").count(), 1, "{said}");
    // A glTF that needs an extension the loader lacks: named, once.
    std::fs::write(
        s.join("draco.gltf"),
        r#"{"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_draco_mesh_compression"],
            "extensionsRequired": ["KHR_draco_mesh_compression"]}"#,
    )
    .unwrap();
    let out = s
        .sao(&[
            "render",
            "draco.gltf",
            "--eye",
            "0,0,1",
            "--target",
            "0,0,0",
            "--fovy",
            "50",
            "-o",
            "r",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(
        stderr(&out).trim_end(),
        "sao: loading scene draco.gltf: draco.gltf: invalid glTF: extensionsRequired[0] = \
         \"KHR_draco_mesh_compression\": Unsupported extension"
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
    assert_eq!(
        stderr(&out).matches("out of bounds").count(),
        1,
        "{}",
        stderr(&out)
    );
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
    for col in [
        "variant", "ms", "MAE", "RMSE", "SSIM", "bias", "edge MAE", "grain",
    ] {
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
        csv.starts_with("scene,variant,samples,falloff,ms,mae,rmse,ssim,bias,edge_mae,edge_pixels,grain\n"),
        "{csv}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.join("c.json")).unwrap()).unwrap();
    let rows = json.as_array().unwrap();
    // Each variant's MAE, pinned: SAO and the truth are deterministic (bit-identical across
    // ISAs and thread counts), so a change to either formula shows here. Measured at 96x54
    // against 48x27 truth with 32 rays. The tolerance, ±1e-5 (0.02 %), leaves room only for
    // libm rounding in the truth's ray directions; a 3 % change of intensity moves pc/b by
    // 2e-4.
    // Bias, near-edge MAE and grain are pinned the same way (variant, samples, MAE, bias,
    // edge MAE, grain).
    let pinned = [
        ("console/b", 6, 0.047113, 0.027856, 0.065980, 0.019528),
        ("console/c", 6, 0.053463, 0.003921, 0.073730, 0.031789),
        ("pc/b", 11, 0.053753, 0.021574, 0.075948, 0.027034),
        ("pc/c", 11, 0.059502, -0.003886, 0.082698, 0.039255),
        ("16/b", 16, 0.054895, 0.019245, 0.077479, 0.036969),
        ("16/c", 16, 0.056685, -0.001775, 0.078324, 0.040608),
    ];
    assert_eq!(rows.len(), pinned.len());
    let csv_rows: Vec<&str> = csv.lines().skip(1).collect();
    let table: Vec<&str> = text.lines().filter(|l| l.starts_with("| builtin")).collect();
    for (((r, (variant, samples, mae, bias, edge_mae, grain)), csv_row), line) in
        rows.iter().zip(pinned).zip(csv_rows).zip(table)
    {
        assert_eq!(
            (r["scene"].as_str(), r["variant"].as_str()),
            (Some("builtin"), Some(variant))
        );
        assert_eq!(r["samples"], samples, "{variant}");
        let got = r["mae"].as_f64().unwrap();
        assert!(
            (got - mae).abs() <= 1e-5,
            "{variant}: MAE {got} moved from the pinned {mae} (re-measure if deliberate)"
        );
        let (rmse, ssim) = (r["rmse"].as_f64().unwrap(), r["ssim"].as_f64().unwrap());
        assert!(rmse >= got && ssim > 0.0 && ssim <= 1.0, "{variant}: {r}");
        assert!(r["ms"].as_f64().unwrap() > 0.0, "{variant}: {r}");
        // The CSV holds the same numbers as the JSON.
        let cells: Vec<&str> = csv_row.split(',').collect();
        assert_eq!(cells[1], variant);
        assert_eq!(cells[5], format!("{got:.6}"), "{variant}");
        // Bias is signed and no larger than the MAE; the near-edge MAE is over the same
        // pixels for every variant (the frame is the same), a part of the compared ones.
        let (got_bias, got_edge) = (r["bias"].as_f64().unwrap(), r["edge_mae"].as_f64().unwrap());
        assert!(
            (got_bias - bias).abs() <= 1e-5 && (got_edge - edge_mae).abs() <= 1e-5,
            "{variant}: bias {got_bias}, edge MAE {got_edge} moved from the pinned {bias}, {edge_mae}"
        );
        assert!(got_bias.abs() <= got && got_edge <= 1.0, "{variant}: {r}");
        assert_eq!(r["edge_pixels"], 562, "{variant}: {r}");
        let got_grain = r["grain"].as_f64().unwrap();
        assert!(
            (got_grain - grain).abs() <= 1e-5,
            "{variant}: grain {got_grain} moved from the pinned {grain}"
        );
        assert_eq!(
            cells[8..],
            [
                format!("{got_bias:.6}"),
                format!("{got_edge:.6}"),
                "562".into(),
                format!("{got_grain:.6}")
            ]
        );
        let shown: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        assert_eq!(
            shown[6..],
            [
                format!("{got_bias:+.4}"),
                format!("{got_edge:.4}"),
                format!("{got_grain:.4}")
            ],
            "{variant}: {line}"
        );
    }
}

#[test]
fn compare_without_depth_edges_reports_no_edge_mae() {
    // A floor filling the view, seen straight down: one depth everywhere, no edge, so the
    // near-edge MAE is absent (n/a, empty, null), never 0. SAO sees a plane, flat as the
    // truth, so its grain is 0.
    let s = setup("compare-no-edges");
    std::fs::write(
        s.join("floor.obj"),
        "v -100 -100 0\nv 100 -100 0\nv 100 100 0\nv -100 100 0\nf 1 2 3\nf 1 3 4\n",
    )
    .unwrap();
    std::fs::write(
        s.join("floor.json"),
        r#"{"eye": [0, 0, 2], "target": [0, 0, 0], "fovy": 60}"#,
    )
    .unwrap();
    let out = s
        .sao(&[
            "compare",
            "floor.obj",
            "--size",
            "32x18",
            "--rays",
            "8",
            "--csv",
            "f.csv",
            "--json",
            "f.json",
            "-q",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    let row = text
        .lines()
        .find(|l| l.starts_with("| floor"))
        .unwrap_or_else(|| panic!("{text}"));
    let cells: Vec<&str> = row.trim_matches('|').split('|').map(str::trim).collect();
    assert_eq!(cells[cells.len() - 2..], ["n/a", "0.0000"], "{text}");
    let csv = std::fs::read_to_string(s.join("f.csv")).unwrap();
    assert!(csv.lines().nth(1).unwrap().ends_with(",,0,0.000000"), "{csv}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.join("f.json")).unwrap()).unwrap();
    assert_eq!(json[0]["edge_mae"], serde_json::Value::Null, "{json}");
    assert_eq!(json[0]["edge_pixels"], 0, "{json}");
    assert_eq!(json[0]["grain"], 0.0, "{json}");
    assert!(json[0]["bias"].as_f64().is_some(), "{json}");
    // At 8x8 the truth is 4x4: no pixel has its whole 5x5 window inside, so no grain either.
    let out = s
        .sao(&[
            "compare",
            "floor.obj",
            "--size",
            "8x8",
            "--rays",
            "8",
            "--csv",
            "g.csv",
            "--json",
            "g.json",
            "-q",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8_lossy(&out.stdout);
    let row = text.lines().find(|l| l.starts_with("| floor")).unwrap();
    assert!(row.ends_with("|   n/a |"), "{text}");
    let csv = std::fs::read_to_string(s.join("g.csv")).unwrap();
    assert!(csv.lines().nth(1).unwrap().ends_with(",,0,"), "{csv}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(s.join("g.json")).unwrap()).unwrap();
    assert_eq!(json[0]["grain"], serde_json::Value::Null, "{json}");
}

#[test]
fn compare_max_mae_exit_codes() {
    let s = setup("compare-max-mae");
    // console/b has MAE 0.0471 and pc/b 0.0538 here (see the test above): 0.05 is between.
    let run = |extra: &[&str]| {
        let mut args = vec![
            "compare",
            "builtin",
            "--presets",
            "console,pc",
            "--size",
            "96x54",
            "--rays",
            "32",
            "-q",
        ];
        args.extend_from_slice(extra);
        s.sao(&args).output().unwrap()
    };
    let out = run(&["--max-mae", "0.06"]);
    assert_eq!(out.status.code(), Some(0), "{}", stderr(&out));
    assert_eq!(stderr(&out), "");
    // Over: 3, a code of its own, naming each variant over (and only those); the table is
    // still printed.
    let out = run(&["--max-mae", "0.05", "--json", "over.json"]);
    assert_eq!(out.status.code(), Some(3), "{}", stderr(&out));
    assert_eq!(
        stderr(&out),
        "sao: over --max-mae 0.05: builtin pc/b (MAE 0.0538)\n"
    );
    assert_eq!(
        String::from_utf8_lossy(&out.stdout)
            .lines()
            .filter(|l| l.starts_with("| builtin"))
            .count(),
        2
    );
    assert!(s.join("over.json").is_file());
    // Errors are never 3 (which means "over"): usage ones are 2 ...
    for bad in [
        &["atlantis"][..],
        &["builtin", "--max-mae", "nan"],
        &["builtin", "--max-mae=-1"],
    ] {
        let mut args = vec!["compare"];
        args.extend_from_slice(bad);
        let out = s.sao(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad:?}: {}", stderr(&out));
        assert!(stderr(&out).starts_with("sao: "), "{bad:?}: {}", stderr(&out));
    }
    // ... a shared scene without the data folder ...
    let out = s
        .sao(&["compare", "cornell", "--max-mae", "1"])
        .env_remove("SAO_DATA_DIR")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(stderr(&out).contains("SAO_DATA_DIR"), "{}", stderr(&out));
    // ... and a scene file that does not load.
    std::fs::write(s.join("bad.obj"), "v 0 0 0\nf 1 2 3\n").unwrap();
    std::fs::write(
        s.join("bad.json"),
        r#"{"eye": [0, 0, 1], "target": [0, 0, 0], "fovy": 60}"#,
    )
    .unwrap();
    // ... and a scene file that does not load is 1, as in every command.
    let out = s.sao(&["compare", "bad.obj", "--max-mae", "1"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    assert!(stderr(&out).contains("bad.obj"), "{}", stderr(&out));
    // --help documents the codes.
    let out = s.sao(&["compare", "--help"]).output().unwrap();
    let help = String::from_utf8_lossy(&out.stdout);
    assert!(
        help.contains("3 done but a row's MAE is over --max-mae"),
        "{help}"
    );
    // Presets and falloffs are clap's: an unknown one lists the possible values.
    let out = s
        .sao(&["compare", "builtin", "--presets", "ultra"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("possible values: console, pc, high, future, accurate"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn compare_temporal_and_half_res_add_a_row_beside_each_variant() {
    let s = setup("compare-temporal");
    let args = |backend: &'static str, name: &'static str| {
        vec![
            "compare",
            "builtin",
            "--presets",
            "accurate",
            "--samples",
            "4",
            "--size",
            "96x64",
            "--rays",
            "8",
            "--temporal",
            "3",
            "--half-res",
            "--backend",
            backend,
            "--json",
            name,
            "-q",
        ]
    };
    let mut cpu_args = args("cpu", "cpu.json");
    cpu_args.extend(["--csv", "cpu.csv"]);
    let out = s.sao(&cpu_args).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let names = [
        "accurate",
        "accurate + temporal 3",
        "accurate + half-res",
        "4/b",
        "4/b + temporal 3",
        "4/b + half-res",
    ];
    let text = String::from_utf8_lossy(&out.stdout);
    let shown: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("| builtin"))
        .map(|l| l.split('|').nth(2).unwrap().trim())
        .collect();
    assert_eq!(shown, names, "{text}");
    let csv = std::fs::read_to_string(s.join("cpu.csv")).unwrap();
    let csv_names: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap())
        .collect();
    assert_eq!(csv_names, names, "{csv}");
    let read = |name: &str| -> Vec<serde_json::Value> {
        let text = std::fs::read_to_string(s.join(name)).unwrap();
        serde_json::from_str::<serde_json::Value>(&text)
            .unwrap()
            .as_array()
            .unwrap()
            .clone()
    };
    let rows = read("cpu.json");
    let json_names: Vec<&str> = rows.iter().map(|r| r["variant"].as_str().unwrap()).collect();
    assert_eq!(json_names, names);
    for group in rows.chunks(3) {
        let single = &group[0];
        for r in &group[1..] {
            // The same variant (samples, falloff) and pixels, run another way.
            for key in ["samples", "falloff", "edge_pixels"] {
                assert_eq!(r[key], single[key], "{key}: {r} against {single}");
            }
            assert_ne!(r["mae"], single["mae"], "{r} ran as {single}");
            assert!(r["ms"].as_f64().unwrap() > 0.0, "{r}");
        }
    }
    // The GPU runs the added rows too: each row's MAE within 1/255 of the CPU's (its
    // visibility is 8-bit, rounded: about 0.25/255 apart on average).
    let out = s
        .sao(&args("gpu", "gpu.json"))
        .env("XDG_RUNTIME_DIR", s.path())
        .output()
        .unwrap();
    if !out.status.success() {
        // Only a missing adapter is a skip, as in `ao::gpu_backend_matches_the_cpu`.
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
            "skipped the GPU rows: {} (set SAO_REQUIRE_GPU=1 to fail instead)",
            err.trim()
        );
    } else {
        for (g, c) in read("gpu.json").iter().zip(&rows) {
            assert_eq!(g["variant"], c["variant"]);
            let (gm, cm) = (g["mae"].as_f64().unwrap(), c["mae"].as_f64().unwrap());
            assert!(
                (gm - cm).abs() <= 1.0 / 255.0,
                "{}: GPU MAE {gm}, CPU {cm}",
                c["variant"]
            );
        }
    }
    // Accumulating needs two frames at least: a usage error (2) before any work.
    for n in ["0", "1"] {
        let out = s
            .sao(&["compare", "builtin", "--temporal", n, "--csv", "bad.csv"])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
        assert_eq!(
            stderr(&out),
            format!("sao: --temporal must be >= 2 (frames to accumulate), got {n}\n")
        );
        assert!(!s.join("bad.csv").exists());
    }
    let out = s.sao(&["compare", "builtin", "--temporal"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
}

/// One vocabulary: `-o/--output` for every command's output (`demo --out` kept, hidden), and
/// the shared flags defined once, with each command's own default.
#[test]
fn output_flag_and_shared_flags_are_spelled_alike() {
    let s = setup("vocabulary");
    for cmd in ["ao", "demo", "render"] {
        let out = s.sao(&[cmd, "--help"]).output().unwrap();
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(help.contains("-o, --output"), "{cmd}: {help}");
        assert!(!help.contains("--out "), "{cmd}: --out is hidden: {help}");
        assert!(help.contains("--backend <NAME>"), "{cmd}: {help}");
    }
    for (cmd, size) in [
        ("demo", "1920x1080"),
        ("compare", "480x270"),
        ("view", "1280x720"),
    ] {
        let out = s.sao(&[cmd, "--help"]).output().unwrap();
        let help = String::from_utf8_lossy(&out.stdout);
        assert!(help.contains(&format!("[default: {size}]")), "{cmd}: {help}");
    }
    for cmd in ["ao", "compare"] {
        let out = s.sao(&[cmd, "--help"]).output().unwrap();
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("-q, --quiet"),
            "{cmd}"
        );
    }
    // The hidden --out still works.
    s.sao(&["demo", "--out", "old", "--size", "32x18"])
        .assert()
        .success();
    assert!(s.join("old/visibility.png").is_file());
    // Top-level help lists the exit codes.
    let out = s.sao(&["--help"]).output().unwrap();
    assert!(
        String::from_utf8_lossy(&out.stdout).contains("3 `compare` over"),
        "exit codes"
    );
}
