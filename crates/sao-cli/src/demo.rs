//! `sao demo` and `sao render`: a scene, its ray-cast depth, SAO, and ray-traced truth.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Args;
use sao_scene::{Camera, LoadOptions, Scene};

use crate::args::{BackendArgs, Far, SettingsArgs, SizeArgs, Vec3Arg};
use crate::backend::Factory;
use crate::scenes::{run_scene, SceneJob};
use crate::usage;

/// `sao demo`.
#[derive(Debug, Clone, Args)]
#[command(after_long_help = "\
Writes into DIR: depth.exr (window depth, channel Z), visibility.png (SAO, 1 = unoccluded),
shaded.png (sun with shadows + sky ambient × visibility), and at a quarter of the size
truth.png (ray-traced, 256 rays per pixel), error.png (|SAO − truth|, black 0 to white
≥ 0.5) and compare.png (SAO | truth | error). Prints the time of each step and pass, and
the mean absolute and RMS error against the truth. The truth, error and compare images are a
quarter of --size.")]
#[command(mut_arg("size", |a| a.default_value("1920x1080").required(false)))]
pub struct DemoArgs {
    /// Output directory (created if missing). `--out` is an older spelling.
    #[arg(short, long, alias = "out", value_name = "DIR", default_value = "out")]
    pub output: PathBuf,
    #[command(flatten)]
    pub size: SizeArgs,
    #[command(flatten)]
    pub backend: BackendArgs,
    #[command(flatten)]
    pub settings: SettingsArgs,
}

/// `sao render`.
#[derive(Debug, Clone, Args)]
#[command(after_long_help = "\
Example (Crytek Sponza, in centimetres, without its banner):
  sao render sponza.glb --eye 0,120,40 --target -1000,200,40 --fovy 75 \\
      --drop 16___Default --radius 100 --truth -o out/sponza
or in metres: add --scale 0.01 and use --eye 0,1.2,0.4 --target -10,2,0.4 --radius 1.")]
#[command(mut_arg("size", |a| a.default_value("1920x1080").required(false)))]
pub struct RenderArgs {
    /// Scene file: .gltf, .glb or .obj.
    #[arg(value_name = "SCENE")]
    pub scene: PathBuf,
    /// Eye position, scene units (after --scale).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub eye: Vec3Arg,
    /// Point looked at, scene units (after --scale).
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub target: Vec3Arg,
    /// Up direction. Default 0,1,0.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    pub up: Option<Vec3Arg>,
    /// Vertical field of view, degrees.
    #[arg(long, value_name = "DEG")]
    pub fovy: f64,
    #[command(flatten)]
    pub size: SizeArgs,
    /// Multiply the file's positions by K (e.g. 0.01 for centimetres to metres). Default 1.
    #[arg(long, value_name = "K", default_value_t = 1.0)]
    pub scale: f32,
    /// Near clip plane, scene units. Default: far / 10000.
    #[arg(long, value_name = "D")]
    pub near: Option<f64>,
    /// Far clip plane, scene units. Default: twice the distance to the scene's farthest corner.
    #[arg(long, value_name = "D")]
    pub far: Option<Far>,
    /// Leave out nodes, meshes, materials or OBJ groups with this exact name (repeatable).
    #[arg(long, value_name = "NAME", num_args = 1..)]
    pub drop: Vec<String>,
    /// Also ray-trace the truth (a quarter of the size) and write truth, error and compare.
    #[arg(long)]
    pub truth: bool,
    /// Output directory (created if missing).
    #[arg(short, long, value_name = "DIR")]
    pub output: PathBuf,
    #[command(flatten)]
    pub backend: BackendArgs,
    #[command(flatten)]
    pub settings: SettingsArgs,
}

/// Runs `sao demo`.
pub fn run_demo(a: DemoArgs) -> anyhow::Result<ExitCode> {
    let factory = Factory::new(a.backend.backend)?;
    let (scene, camera) = Scene::builtin();
    let job = SceneJob {
        scene: &scene,
        camera,
        size: a.size.size,
        settings: a.settings.settings()?,
        factory: &factory,
        out: &a.output,
        truth: true,
    };
    run_scene(&job, &mut std::io::stdout().lock())?;
    Ok(ExitCode::SUCCESS)
}

/// Runs `sao render`.
pub fn run_render(a: RenderArgs) -> anyhow::Result<ExitCode> {
    let settings = a.settings.settings()?;
    if !(a.scale.is_finite() && a.scale > 0.0) {
        return Err(usage(format!("--scale must be > 0, got {}", a.scale)));
    }
    let factory = Factory::new(a.backend.backend)?;
    let options = LoadOptions {
        scale: a.scale,
        exclude: a.drop.clone(),
    };
    let scene =
        Scene::load(&a.scene, &options).with_context(|| format!("loading scene {}", a.scene.display()))?;
    let (lo, hi) = scene
        .bounds()
        .ok_or_else(|| anyhow::anyhow!("scene {} has no triangles left to render", a.scene.display()))?;
    let eye = glam::DVec3::from_array(a.eye.0);
    let farthest = (0..8)
        .map(|i| {
            let c = glam::DVec3::new(
                if i & 1 == 0 { lo.x } else { hi.x } as f64,
                if i & 2 == 0 { lo.y } else { hi.y } as f64,
                if i & 4 == 0 { lo.z } else { hi.z } as f64,
            );
            (c - eye).length()
        })
        .fold(0.0, f64::max);
    let far = a.far.map_or(2.0 * farthest.max(1e-3), |f| f.0);
    let near = a.near.unwrap_or(far / 1e4);
    let mut camera = Camera {
        up: a.up.map_or([0.0, 1.0, 0.0], |u| u.0),
        near,
        far,
        ..Camera::look_at(a.eye.0, a.target.0, a.fovy)
    };
    if far.is_infinite() {
        camera.depth = sao_scene::DepthConvention::Infinite;
    }
    camera
        .validate()
        .map_err(|e| usage(format!("invalid camera: {e}")))?;
    let job = SceneJob {
        scene: &scene,
        camera,
        size: a.size.size,
        settings,
        factory: &factory,
        out: &a.output,
        truth: a.truth,
    };
    run_scene(&job, &mut std::io::stdout().lock())?;
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::Backend;
    use clap::Parser;

    #[derive(Debug, Parser)]
    #[allow(clippy::large_enum_variant)]
    enum T {
        Demo(DemoArgs),
        Render(RenderArgs),
    }

    #[test]
    fn demo_and_render_flags() {
        let T::Demo(d) = T::try_parse_from(["t", "demo"]).unwrap() else {
            panic!()
        };
        assert_eq!(
            (d.output.to_str(), d.size.size.to_string(), d.backend.backend),
            (Some("out"), "1920x1080".into(), Backend::Auto)
        );
        // -o/--output as every command spells it, and the older --out (hidden).
        for flag in ["-o", "--output", "--out"] {
            let T::Demo(d) =
                T::try_parse_from(["t", "demo", flag, "o", "--size", "64x36", "--backend", "cpu"]).unwrap()
            else {
                panic!()
            };
            assert_eq!(d.output.to_str(), Some("o"), "{flag}");
            assert_eq!((d.size.size.width, d.backend.backend), (64, Backend::Cpu));
        }
        let args = [
            "t", "render", "s.glb", "--eye", "-1,2,3", "--target", "0,0,-5", "--up", "0,0,1", "--fovy", "45",
            "--size", "32x16", "--scale", "0.01", "--near", "0.5", "--far", "inf", "--drop", "banner",
            "--drop", "plant", "--truth", "-o", "dir", "--radius", "2",
        ];
        let T::Render(r) = T::try_parse_from(args).unwrap() else {
            panic!()
        };
        assert_eq!(r.eye.0, [-1.0, 2.0, 3.0]);
        assert_eq!(r.up.unwrap().0, [0.0, 0.0, 1.0]);
        assert_eq!(r.drop, ["banner", "plant"]);
        assert!(r.truth && r.far.unwrap().0.is_infinite() && r.scale == 0.01);
        assert_eq!(r.settings.radius, Some(2.0));
        assert!(T::try_parse_from(["t", "render", "s.glb", "--eye", "0,0,0", "-o", "d"]).is_err());
    }
}
