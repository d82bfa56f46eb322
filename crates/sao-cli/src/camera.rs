//! The camera of a depth file on the command line: flags, a `--camera FILE.json`, a sidecar
//! `INPUT.json`, or a Middlebury `calib.txt`, each read into a
//! [`sao_scene::depth_input::CameraSpec`] (which holds the schema, the layering and the
//! checks, shared with the Python package) with warnings and errors said the command line's
//! way.
//!
//! The JSON form is one schema with the scene cameras of `compare`, `view` and
//! `sao_scene::Camera` (which add the pose `eye`, `target`, `up`): a scene camera read
//! here has its `fov_y_degrees` taken as `fovy` and its pose ignored, each with a warning on
//! stderr; [`read_scene_camera`] warns likewise of `fov_y_degrees` and of a depth file's
//! keys (`intrinsics`, `depth_scale`, ...), which a scene camera ignores.
//!

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use sao_scene::depth_input::{CameraError, CameraSpec, DepthCamera, DepthKind, Model, Spelling};

use crate::args::Far;
use crate::usage;

/// Camera and depth-meaning flags of `sao ao`.
#[derive(Debug, Clone, Default, Args)]
#[command(next_help_heading = "Camera and depth (what INPUT holds)")]
pub struct CameraArgs {
    /// What INPUT holds: window depth of a standard or reversed-Z projection, linear depth
    /// (metres along −z), distance along each pixel's ray (metres), or stereo disparity
    /// (pixels). Default window, or disparity with --calib.
    #[arg(long, value_name = "KIND", value_parser = depth_kinds())]
    pub depth: Option<DepthKind>,
    /// Multiply every input value by K first, e.g. 0.001 for millimetres, 0.0002 for TUM's
    /// 16-bit PNGs (value/5000 metres). Default 1.
    #[arg(long, allow_negative_numbers = true, value_name = "K")]
    pub depth_scale: Option<f64>,
    /// Perspective camera with this vertical field of view, degrees; the aspect is the
    /// image's.
    #[arg(long, allow_negative_numbers = true, value_name = "DEG", conflicts_with_all = ["intrinsics", "ortho_height", "calib"])]
    pub fovy: Option<f64>,
    /// Pinhole intrinsics in pixels, OpenCV convention (pixel (x, y) centred on (x, y)).
    #[arg(long, allow_hyphen_values = true, value_name = "FX,FY,CX,CY", value_parser = parse_intrinsics,
          conflicts_with_all = ["ortho_height", "calib"])]
    pub intrinsics: Option<[f64; 4]>,
    /// Orthographic camera whose view is M metres tall (width from the aspect).
    #[arg(
        long,
        allow_negative_numbers = true,
        value_name = "M",
        conflicts_with = "calib"
    )]
    pub ortho_height: Option<f64>,
    /// Near clip plane, metres. Needed for window depth; default 0.1 otherwise.
    #[arg(long, allow_negative_numbers = true, value_name = "M")]
    pub near: Option<f64>,
    /// Far clip plane, metres, or "inf". Needed for window depth; unused otherwise.
    #[arg(long, allow_hyphen_values = true, value_name = "M|inf")]
    pub far: Option<Far>,
    /// Camera JSON file holding any of the fields above, or a 4×4 matrix "matrix" (rows
    /// P[r][c]) with "clip": "zero-to-one" | "neg-one-to-one". Flags override it; it
    /// overrides a sidecar found next to each input (a.pfm.json, else a.json).
    /// Fields: fovy, intrinsics [fx,fy,cx,cy], ortho_height, matrix, clip, near, far,
    /// depth, depth_scale, baseline, doffs.
    #[arg(long, value_name = "FILE.json")]
    pub camera: Option<PathBuf>,
    /// Middlebury calib.txt: takes cam0's intrinsics, baseline (mm) and doffs, and implies
    /// --depth disparity.
    #[arg(long, value_name = "calib.txt")]
    pub calib: Option<PathBuf>,
    /// Stereo baseline, metres (disparity input).
    #[arg(long, allow_negative_numbers = true, value_name = "M")]
    pub baseline: Option<f64>,
    /// Disparity offset between the two cameras' principal points, pixels (disparity
    /// input). Default 0.
    #[arg(long, allow_negative_numbers = true, value_name = "PX")]
    pub doffs: Option<f64>,
}

fn depth_kinds() -> impl clap::builder::TypedValueParser<Value = DepthKind> {
    use clap::builder::TypedValueParser;
    // Every listed name parses, so the fallback is never taken.
    clap::builder::PossibleValuesParser::new(DepthKind::ALL.map(DepthKind::name))
        .map(|s| s.parse::<DepthKind>().unwrap_or(DepthKind::Window))
}

fn parse_intrinsics(s: &str) -> Result<[f64; 4], String> {
    let v = crate::args::parse_floats(s, 4)?;
    Ok([v[0], v[1], v[2], v[3]])
}

/// A camera description's error as a usage error that names the flags.
pub fn camera_error(e: &CameraError) -> anyhow::Error {
    usage(e.message(Spelling::Flags))
}

/// Prints each warning about camera file `path` on stderr, as `sao: warning: PATH: ...`.
fn warn(path: &Path, warnings: &[String]) {
    for w in warnings {
        eprintln!("sao: warning: {}: {w}", path.display());
    }
}

/// Parses `text`, a scene's camera JSON read from `path` (`sao_scene::Camera`'s form, the
/// same schema as a depth file's plus the pose); warnings about its keys go to stderr.
pub fn read_scene_camera(text: &str, path: &Path) -> anyhow::Result<sao_scene::Camera> {
    let (camera, warnings) = sao_scene::Camera::from_json_with_warnings(text)
        .with_context(|| format!("reading camera {}", path.display()))?;
    warn(path, &warnings);
    Ok(camera)
}

/// Reads a camera JSON file; warnings about its keys go to stderr.
pub fn read_camera_file(path: &Path) -> anyhow::Result<CameraSpec> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading camera {}", path.display()))?;
    let (spec, warnings) = CameraSpec::from_json_with_warnings(&text)
        .with_context(|| format!("reading camera {}", path.display()))?;
    warn(path, &warnings);
    Ok(spec)
}

/// Reads a Middlebury `calib.txt`.
pub fn read_calib(path: &Path) -> anyhow::Result<CameraSpec> {
    let ctx = || format!("reading calibration {}", path.display());
    let text = std::fs::read_to_string(path).with_context(ctx)?;
    CameraSpec::from_calib(&text).with_context(ctx)
}

/// The spec given by flags (not files).
pub fn from_flags(a: &CameraArgs) -> CameraSpec {
    let model = a
        .fovy
        .map(Model::Fovy)
        .or(a.intrinsics.map(Model::Intrinsics))
        .or(a.ortho_height.map(Model::Ortho));
    CameraSpec {
        model,
        near: a.near,
        far: a.far.map(|f| f.0),
        depth: a.depth,
        depth_scale: a.depth_scale,
        baseline: a.baseline,
        doffs: a.doffs,
        width: None,
        height: None,
    }
}

/// The camera of a `width`×`height` image from a merged spec; what is missing or
/// contradictory is a usage error naming the flags.
pub fn resolve(spec: &CameraSpec, width: usize, height: usize) -> anyhow::Result<DepthCamera> {
    spec.resolve(width, height).map_err(|e| camera_error(&e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct T {
        #[command(flatten)]
        c: CameraArgs,
    }

    fn flags(args: &[&str]) -> Result<CameraSpec, clap::Error> {
        let mut all = vec!["t"];
        all.extend_from_slice(args);
        Ok(from_flags(&T::try_parse_from(all)?.c))
    }

    #[test]
    fn every_camera_flag_parses() {
        let s = flags(&[
            "--fovy",
            "60",
            "--near",
            "0.5",
            "--far",
            "inf",
            "--depth",
            "window-reversed",
        ])
        .unwrap();
        assert_eq!(s.model, Some(Model::Fovy(60.0)));
        assert_eq!(
            (s.near, s.far, s.depth),
            (Some(0.5), Some(f64::INFINITY), Some(DepthKind::WindowReversed))
        );
        let s = flags(&[
            "--intrinsics",
            "525,525,319.5,239.5",
            "--depth",
            "linear",
            "--depth-scale",
            "0.0002",
        ])
        .unwrap();
        assert_eq!(s.model, Some(Model::Intrinsics([525.0, 525.0, 319.5, 239.5])));
        assert_eq!(s.depth_scale, Some(0.0002));
        let s = flags(&["--ortho-height", "4", "--baseline", "0.2", "--doffs", "3"]).unwrap();
        assert_eq!(
            (s.model, s.baseline, s.doffs),
            (Some(Model::Ortho(4.0)), Some(0.2), Some(3.0))
        );
        assert!(flags(&["--fovy", "60", "--intrinsics", "1,1,1,1"]).is_err());
        assert!(flags(&["--intrinsics", "1,1,1"]).is_err());
        assert!(flags(&["--far", "-3"]).is_err());
        assert!(flags(&["--depth", "inverse"]).is_err());
        assert!(flags(&["--camera", "c.json", "--calib", "calib.txt"]).is_ok());
    }

    #[test]
    fn errors_name_the_flags() {
        let fovy = CameraSpec {
            model: Some(Model::Fovy(60.0)),
            ..CameraSpec::default()
        };
        let e = resolve(&CameraSpec::default(), 8, 8).unwrap_err();
        assert!(e.to_string().starts_with("missing camera: give --fovy"), "{e}");
        let e = resolve(&fovy, 8, 8).unwrap_err();
        assert!(e.to_string().contains("--near M and --far"), "{e}");
        assert!(e.downcast_ref::<crate::UsageError>().is_some());
    }
}
