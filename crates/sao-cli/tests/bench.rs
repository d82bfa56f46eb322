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
    let out = s
        .sao(&["bench", "--backend", "gpu", "--sizes", "64x36"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("GPU backend not built in yet"));
}
