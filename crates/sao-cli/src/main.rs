//! `sao`: Scalable Ambient Obscurance on the command line.
//!
//! Glue only: this crate parses arguments, builds `sao::Settings` and projections, calls
//! `sao` (the algorithm), `sao-scene` (scenes, ray-cast depth, truth, metrics, depth files)
//! and, through [`backend`], the GPU backend, and writes the results. Computing belongs in
//! those crates.
//!
//! Exit codes, the same for every subcommand: 0 on success (and when stdout is a closed
//! pipe), 1 when a file or its data is at fault, 2 for a usage error (bad flag, missing
//! camera, unknown extension), and 3 only from `compare`, when it ran but a row is over
//! `--max-mae` ([`compare::EXIT_OVER_MAX_MAE`]): a threshold is an answer, not an error.

mod ao;
mod args;
mod backend;
mod bench;
mod camera;
mod compare;
mod demo;
mod output;
mod scenes;
mod view;

use std::io;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// A usage error: the command line itself is at fault (exit code 2).
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// A usage error as an `anyhow::Error`.
pub fn usage(message: impl Into<String>) -> anyhow::Error {
    anyhow::Error::new(UsageError(message.into()))
}

/// Scalable Ambient Obscurance (McGuire, Mara and Luebke, HPG 2012).
///
/// Visibility images are 1 where a point is unoccluded and 0 where fully occluded: multiply
/// ambient light by them. Distances are metres unless a scene's file says otherwise.
#[derive(Debug, Parser)]
#[command(name = "sao", version, about, long_about = None, propagate_version = true)]
#[command(after_help = "\
Exit codes: 0 success, 1 a file or its data at fault, 2 a usage error, 3 `compare` over
--max-mae.")]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render the built-in scene, run SAO and compare it with ray-traced truth.
    Demo(demo::DemoArgs),
    /// Compute ambient obscurance for depth files (EXR, PFM, PNG16, NPY).
    Ao(ao::AoArgs),
    /// What `demo` does, for a scene file (.gltf, .glb, .obj) and a camera.
    Render(demo::RenderArgs),
    /// Measure SAO variants against ray-traced truth on scenes; prints a Markdown table.
    Compare(compare::CompareArgs),
    /// Time every pass on the built-in scene at several sizes and radii.
    Bench(bench::BenchArgs),
    /// A scene rasterised on the GPU with SAO, in a window with every setting on a panel.
    View(view::ViewArgs),
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Demo(a) => demo::run_demo(a),
        Command::Ao(a) => ao::run(a),
        Command::Render(a) => demo::run_render(a),
        Command::Compare(a) => compare::run(a),
        Command::Bench(a) => bench::run(a),
        Command::View(a) => view::run(a),
    }
}

/// True when the error is a write to a closed pipe (`sao bench | head`).
fn is_broken_pipe(err: &anyhow::Error) -> bool {
    err.chain().any(|e| {
        e.downcast_ref::<io::Error>()
            .is_some_and(|io| io.kind() == io::ErrorKind::BrokenPipe)
    })
}

fn main() -> ExitCode {
    // A bug must still end in one line, not a backtrace.
    std::panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "unknown panic".into());
        let at = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        eprintln!("sao: internal error: {msg}{at} (please report it)");
    }));
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        Err(e) => {
            // --help and --version are not errors; clap prints them itself.
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return ExitCode::from(code);
        }
    };
    match run(cli) {
        Ok(code) => code,
        Err(err) if is_broken_pipe(&err) => ExitCode::SUCCESS,
        Err(err) => {
            eprintln!("sao: {err:#}");
            if err.chain().any(|e| e.downcast_ref::<UsageError>().is_some()) {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn subcommands_parse() {
        for args in [
            &["sao", "demo"][..],
            &["sao", "demo", "-o", "d"],
            &["sao", "demo", "--output", "d"],
            &["sao", "demo", "--out", "d"],
            &["sao", "ao", "a.pfm", "-o", "b.png", "--fovy", "60"],
            &["sao", "bench", "--json"],
            &["sao", "compare", "builtin"],
            &[
                "sao", "render", "s.obj", "--eye", "0,1,2", "--target", "0,0,0", "--fovy", "50", "-o", "out",
            ],
        ] {
            Cli::try_parse_from(args).unwrap_or_else(|e| panic!("{args:?}: {e}"));
        }
        assert!(Cli::try_parse_from(["sao", "frobnicate"]).is_err());
        assert!(Cli::try_parse_from(["sao"]).is_err());
    }

    #[test]
    fn usage_errors_are_found_in_the_chain() {
        let e = usage("bad").context("while parsing");
        assert!(e.chain().any(|e| e.downcast_ref::<UsageError>().is_some()));
        let pipe = anyhow::Error::new(io::Error::from(io::ErrorKind::BrokenPipe)).context("writing");
        assert!(is_broken_pipe(&pipe));
    }
}
