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
    for r in rows {
        assert_eq!(r["backend"], "cpu");
        assert_eq!(r["samples"], 11);
        let total = r["total_ms"].as_f64().unwrap();
        assert!(total > 0.0 && r["total_max_ms"].as_f64().unwrap() >= total);
        for k in [
            "csz_ms",
            "pyramid_ms",
            "ao_ms",
            "blur_h_ms",
            "blur_v_ms",
            "ns_per_px",
        ] {
            assert!(r[k].as_f64().unwrap() >= 0.0, "{k}");
        }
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
    assert!(text.contains("median of 1 frames"), "{text}");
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
