//! `sao compare`: SAO variants against ray-traced truth.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

/// `sao compare`.
#[derive(Debug, Clone, Args)]
pub struct CompareArgs {
    /// Scenes: "builtin", a shared scene name, or a .gltf/.glb/.obj file.
    #[arg(required = true, value_name = "SCENE")]
    pub scenes: Vec<String>,
    /// Write the results as CSV to FILE.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Write the results as JSON to FILE.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
}

/// Runs `sao compare`.
pub fn run(_a: CompareArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("sao compare is not available yet: it needs the scene API of sao-scene")
}
