//! `sao demo` and `sao render`: a scene, its ray-cast depth, SAO, and ray-traced truth.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;

use crate::args::{SettingsArgs, Size, Vec3Arg};
use crate::backend::Backend;

/// `sao demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Frame size in pixels (truth, error and compare images are a quarter of it).
    #[arg(long, value_name = "WxH", default_value = "1920x1080")]
    pub size: Size,
    /// Which implementation runs the passes.
    #[arg(long, value_enum, default_value_t, value_name = "NAME")]
    pub backend: Backend,
}

/// `sao render`.
#[derive(Debug, Clone, Args)]
pub struct RenderArgs {
    /// Scene file: .gltf, .glb or .obj.
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// Eye position, scene units.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub eye: Vec3Arg,
    /// Point looked at, scene units.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub target: Vec3Arg,
    /// Up direction. Default 0,1,0.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub up: Option<Vec3Arg>,
    /// Vertical field of view, degrees.
    #[arg(long, value_name = "DEG")]
    pub fovy: f64,
    /// Frame size in pixels.
    #[arg(long, value_name = "WxH", default_value = "1920x1080")]
    pub size: Size,
    /// Leave out nodes, meshes, materials or OBJ groups with this exact name (repeatable).
    #[arg(long, value_name = "NAME", num_args = 1..)]
    pub drop: Vec<String>,
    /// Also ray-trace the truth (a quarter of the size) and write truth, error and compare.
    #[arg(long)]
    pub truth: bool,
    /// Output directory.
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    /// Which implementation runs the passes.
    #[arg(long, value_enum, default_value_t, value_name = "NAME")]
    pub backend: Backend,
    #[command(flatten)]
    pub settings: SettingsArgs,
}

/// Runs `sao demo`.
pub fn run_demo(_a: DemoArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("sao demo is not available yet: it needs the scene API of sao-scene")
}

/// Runs `sao render`.
pub fn run_render(_a: RenderArgs) -> anyhow::Result<ExitCode> {
    anyhow::bail!("sao render is not available yet: it needs the scene API of sao-scene")
}
