//! `sao demo`, `sao render` and `sao compare`: scenes, ray-cast depth and truth.

use crate::setup;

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
