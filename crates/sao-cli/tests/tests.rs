//! Integration tests: run the `sao` binary as a user would.
//!
//! One module per subcommand, plus `bad_input` for every error a user can meet. Each test
//! gets its own temporary directory from [`setup`]. Sizes are small to keep CI quick.

use std::path::{Path, PathBuf};

use assert_cmd::Command;
use sao_scene::formats::{self, DepthMap, Limits, PngDepth, WriteOptions};

mod ao;
mod bad_input;
mod bench;
mod scenes;
mod view;

/// A test's scratch directory and a `sao` command that runs in it.
pub struct Setup {
    /// Removed when dropped.
    pub dir: tempfile::TempDir,
}

impl Setup {
    /// The directory.
    pub fn path(&self) -> &Path {
        self.dir.path()
    }

    /// `sao` with `args`, run in the directory.
    pub fn sao(&self, args: &[&str]) -> Command {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_sao"));
        cmd.current_dir(self.path())
            .args(args)
            .env_remove("RUST_BACKTRACE");
        cmd
    }

    /// A path inside the directory.
    pub fn join(&self, name: &str) -> PathBuf {
        self.path().join(name)
    }

    /// Names of the files in the directory (and nothing deeper), sorted.
    pub fn files(&self) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(self.path())
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }
}

/// A fresh directory for test `name`.
pub fn setup(name: &str) -> Setup {
    Setup {
        dir: tempfile::Builder::new()
            .prefix(&format!("sao-{name}-"))
            .tempdir()
            .unwrap(),
    }
}

/// Linear depth (metres) of a wall 4 m away with a box 0.5 m in front of it in the middle:
/// the wall around the box is occluded near its edges.
pub fn box_scene(width: usize, height: usize) -> Vec<f32> {
    let mut v = vec![4.0f32; width * height];
    for y in height / 3..2 * height / 3 {
        for x in width / 3..2 * width / 3 {
            v[y * width + x] = 3.5;
        }
    }
    v
}

/// Writes a depth map in the format of `name`'s extension.
pub fn write_depth(path: &Path, width: usize, height: usize, data: Vec<f32>) {
    let img = DepthMap::new(width, height, data).unwrap();
    let options = WriteOptions {
        png_depth: PngDepth::Sixteen,
        ..WriteOptions::default()
    };
    formats::write(path, &img, &options).unwrap();
}

/// Reads a visibility image and checks its size and that every value is in [0, 1].
pub fn read_visibility(path: &Path, width: usize, height: usize) -> Vec<f32> {
    let img = match formats::read(path, &Limits::default()) {
        Ok(img) => img,
        Err(formats::FormatError::Unsupported { .. }) => {
            // An 8-bit PNG: read it as a mask-like image through `image`.
            let g = image::open(path).unwrap().to_luma8();
            DepthMap::new(
                g.width() as usize,
                g.height() as usize,
                g.pixels().map(|p| p.0[0] as f32 / 255.0).collect(),
            )
            .unwrap()
        }
        Err(e) => panic!("{}: {e}", path.display()),
    };
    assert_eq!((img.width, img.height), (width, height), "{}", path.display());
    let scale = if path.extension().is_some_and(|e| e == "png") && img.data.iter().any(|&v| v > 1.0) {
        1.0 / 65535.0
    } else {
        1.0
    };
    let v: Vec<f32> = img.data.iter().map(|x| x * scale).collect();
    assert!(
        v.iter().all(|x| (0.0..=1.0).contains(x)),
        "{}: values outside [0, 1]",
        path.display()
    );
    v
}

/// Standard error of a finished command, as text.
pub fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}
