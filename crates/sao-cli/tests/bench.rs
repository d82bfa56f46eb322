//! `sao bench`: the table, the JSON fields, and its usage errors.

use crate::{setup, stderr};

#[test]
fn bench_usage_errors() {
    let s = setup("bench-usage");
    let out = s.sao(&["bench", "--frames", "0"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert_eq!(stderr(&out), "sao: --frames must be >= 1\n");
    let out = s.sao(&["bench", "--sizes", "64"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = s.sao(&["bench", "--backend", "cpu,npu"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("unknown backend \"npu\""),
        "{}",
        stderr(&out)
    );
}

#[test]
fn bench_json_has_one_object_per_size_radius_and_backend() {
    let s = setup("bench-json");
    let out = s
        .sao(&[
            "bench",
            "--sizes",
            "64x36,48x32",
            "--radii",
            "0.5,2",
            "--frames",
            "2",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let rows = v.as_array().unwrap();
    assert_eq!(rows.len(), 4);
    assert_eq!(rows[0]["size"], "64x36");
    assert_eq!(rows[3]["size"], "48x32");
    assert_eq!(rows[1]["radius"], 2.0);
    let order = [("64x36", 0.5), ("64x36", 2.0), ("48x32", 0.5), ("48x32", 2.0)];
    for (r, (size, radius)) in rows.iter().zip(order) {
        assert_eq!(
            (r["size"].as_str(), r["radius"].as_f64()),
            (Some(size), Some(radius))
        );
        assert_eq!(r["backend"], "cpu");
        assert_eq!(r["samples"], 11);
        let ms = |k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k}: {r}"));
        // Every pass runs (the pyramid too: mips are on), so none can take no time.
        let passes = ["csz_ms", "pyramid_ms", "ao_ms", "blur_h_ms", "blur_v_ms"].map(ms);
        assert!(passes.iter().all(|&t| t > 0.0), "{r}");
        // The CPU's frame time is the sum of its passes, and with 2 frames each median is the
        // mean of the two, which adds up: the passes' medians sum to the total's.
        let (total, worst) = (ms("total_ms"), ms("total_max_ms"));
        let sum: f64 = passes.iter().sum();
        assert!(
            (sum - total).abs() <= 1e-9 * total.max(1.0),
            "passes {sum} vs total {total}: {r}"
        );
        // The worst of 2 frames is at least their mean and at most their sum.
        assert!(worst >= total && worst <= 2.0 * total, "{r}");
        let (w, h) = size.split_once('x').unwrap();
        let pixels: f64 = w.parse::<f64>().unwrap() * h.parse::<f64>().unwrap();
        let per_px = ms("ns_per_px");
        assert!((per_px - total * 1e6 / pixels).abs() <= 1e-9 * per_px, "{r}");
    }
}

#[test]
fn bench_table() {
    let s = setup("bench-table");
    let out = s
        .sao(&[
            "bench", "--sizes", "32x16", "--radii", "1", "--frames", "1", "--no-mip",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[0].starts_with("| size") && lines[0].contains("total ms"),
        "{text}"
    );
    assert!(lines[1].starts_with("| ----"), "{text}");
    assert!(lines[2].starts_with("| 32x16"), "{text}");
    assert!(
        text.contains("median of 1 frames after a warm-up; camera still;"),
        "{text}"
    );
    // size, radius, backend, samples, then the five passes, upsample, temporal, total, worst
    // and ns/px.
    let cells: Vec<&str> = lines[2].trim_matches('|').split('|').map(str::trim).collect();
    assert_eq!(cells[..4], ["32x16", "1", "cpu", "11"], "{text}");
    let n: Vec<f64> = cells[4..].iter().map(|c| c.parse().unwrap()).collect();
    assert_eq!(n.len(), 10, "{text}");
    assert_eq!(n[5..7], [0.0, 0.0], "no upsample or accumulation ran: {text}");
    // One frame: the total is the passes' sum (each printed to 0.01 ms) and the worst is it.
    let sum: f64 = n[..7].iter().sum();
    assert!(n[7] > 0.0 && (sum - n[7]).abs() <= 0.04, "{text}");
    assert_eq!(n[8], n[7], "{text}");
    let per_px = n[7] * 1e6 / 512.0;
    assert!((n[9] - per_px).abs() <= 0.005 * 1e6 / 512.0 + 0.05, "{text}");
}

#[test]
fn bench_times_half_resolution_and_temporal_accumulation() {
    let s = setup("bench-half-temporal");
    let out = s
        .sao(&[
            "bench",
            "--sizes",
            "64x36",
            "--radii",
            "1",
            "--frames",
            "2",
            "--half-res",
            "--temporal",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = &v[0];
    assert_eq!(
        (r["half_res"].as_bool(), r["temporal"].as_bool()),
        (Some(true), Some(true)),
        "{r}"
    );
    let ms = |k: &str| r[k].as_f64().unwrap_or_else(|| panic!("{k}: {r}"));
    let passes = [
        "csz_ms",
        "pyramid_ms",
        "ao_ms",
        "blur_h_ms",
        "blur_v_ms",
        "upsample_ms",
        "temporal_ms",
    ]
    .map(ms);
    assert!(passes.iter().all(|&t| t > 0.0), "{r}");
    let sum: f64 = passes.iter().sum();
    assert!((sum - ms("total_ms")).abs() <= 1e-9 * sum.max(1.0), "{r}");
}

#[test]
fn bench_times_a_moving_camera_and_says_so() {
    let s = setup("bench-moving");
    let args = [
        "bench",
        "--sizes",
        "64x36",
        "--radii",
        "1",
        "--frames",
        "2",
        "--temporal",
        "--moving",
    ];
    let out = s.sao(&args).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("camera moving (0.5° a frame)"), "{text}");
    let out = s.sao(&[&args[..], &["--json"]].concat()).output().unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = &v[0];
    assert_eq!(
        (r["temporal"].as_bool(), r["moving"].as_bool()),
        (Some(true), Some(true)),
        "{r}"
    );
    assert!(r["temporal_ms"].as_f64().unwrap() > 0.0, "{r}");
}

#[test]
fn broken_pipe_exits_quietly() {
    use std::io::Read;
    use std::process::{Command, Stdio};
    let mut child = Command::new(env!("CARGO_BIN_EXE_sao"))
        .args([
            "bench",
            "--sizes",
            "32x16,32x16,32x16",
            "--radii",
            "1",
            "--frames",
            "1",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    assert!(status.success(), "{status}: {err}");
    assert_eq!(err, "");
}

#[test]
fn bench_takes_the_settings_flags() {
    let s = setup("bench-settings");
    let out = s
        .sao(&[
            "bench", "--sizes", "32x16", "--radii", "1", "--frames", "1", "--preset", "console", "--json",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let r = &v[0];
    assert_eq!(
        (
            &r["preset"],
            &r["samples"],
            &r["falloff"],
            &r["blur_radius"],
            &r["mip"]
        ),
        (&"console".into(), &6.into(), &"b".into(), &4.into(), &true.into()),
        "{v}"
    );
    // The table's samples column and the settings line say the same.
    let out = s
        .sao(&[
            "bench",
            "--sizes",
            "32x16",
            "--radii",
            "1",
            "--frames",
            "1",
            "--preset",
            "console",
            "--falloff",
            "c",
            "--blur-radius",
            "0",
            "--no-mip",
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", stderr(&out));
    let text = String::from_utf8(out.stdout).unwrap();
    let cells: Vec<&str> = text
        .lines()
        .nth(2)
        .unwrap()
        .trim_matches('|')
        .split('|')
        .map(str::trim)
        .collect();
    assert_eq!(cells[..4], ["32x16", "1", "cpu", "6"], "{text}");
    assert!(
        text.contains("\nsettings: preset console, 6 samples, falloff c, ")
            && text.contains("blur radius 0 ")
            && text.contains("mips off"),
        "{text}"
    );
    // --samples alone runs a custom count.
    let out = s
        .sao(&[
            "bench",
            "--sizes",
            "32x16",
            "--radii",
            "1",
            "--frames",
            "1",
            "--samples",
            "16",
            "--json",
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(
        (&v[0]["preset"], &v[0]["samples"]),
        (&"custom".into(), &16.into()),
        "{v}"
    );
}

#[test]
fn bad_settings_flags_are_usage_errors() {
    let s = setup("bench-bad-settings");
    for (args, want) in [
        (
            &["--preset", "ultra"][..],
            "invalid value 'ultra' for '--preset <NAME>'",
        ),
        (&["--samples", "0"], "samples must be in 1..=99, got 0"),
        (&["--blur-radius", "9"], "--blur-radius must be in 0..=6, got 9"),
        (&["--bias", "-1"], "bias"),
        (
            &["--radius", "2"],
            "sao bench takes its radii from --radii, not --radius (got --radius 2)",
        ),
        (
            &["--radii=-1"],
            "--radii must be > 0 and finite metres each, got -1",
        ),
    ] {
        let mut all = vec!["bench", "--sizes", "32x16", "--frames", "1"];
        all.extend_from_slice(args);
        let out = s.sao(&all).output().unwrap();
        assert_eq!(out.status.code(), Some(2), "{args:?}: {}", stderr(&out));
        assert!(stderr(&out).contains(want), "{args:?}: {}", stderr(&out));
        assert!(out.stdout.is_empty(), "{args:?}");
    }
}
