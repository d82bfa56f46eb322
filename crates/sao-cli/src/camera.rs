//! The camera of a depth file: flags, a `--camera FILE.json`, a sidecar `INPUT.json`, or a
//! Middlebury `calib.txt`, merged and turned into a `sao::Projection`.
//!
//! The JSON form (every field optional; at most one of `fovy`, `intrinsics`,
//! `ortho_height`, `matrix`). It is one schema with the scene cameras of `compare`, `view`
//! and `sao_scene::Camera` (which add the pose `eye`, `target`, `up`): a scene camera read
//! here has its `fov_y_degrees` taken as `fovy` and its pose ignored, each with a warning on
//! stderr; [`read_scene_camera`] warns likewise of `fov_y_degrees` and of a depth file's
//! keys (`intrinsics`, `depth_scale`, ...), which a scene camera ignores.
//!
//! ```json
//! {
//!   "fovy": 60,                          // vertical field of view, degrees
//!   "intrinsics": [525, 525, 319.5, 239.5], // fx, fy, cx, cy in pixels (OpenCV)
//!   "ortho_height": 10,                  // orthographic view height, metres
//!   "matrix": [[1.3,0,0,0],[0,1.7,0,0],[0,0,-1,-0.1],[0,0,-1,0]], // P[row][col]
//!   "clip": "zero-to-one",               // or "neg-one-to-one" (OpenGL), for "matrix"
//!   "near": 0.1, "far": 100,             // metres; far may be "inf"
//!   "depth": "linear",                   // window | window-reversed | linear | distance | disparity
//!   "depth_scale": 0.0002,               // multiplies the file's values
//!   "baseline": 0.176252, "doffs": 53.271 // disparity: metres, pixels
//! }
//! ```

use std::path::{Path, PathBuf};

use anyhow::Context;
use clap::Args;
use glam::{DMat4, DVec4};
use serde::Deserialize;

use crate::args::{DepthKind, Far};
use crate::usage;

/// Camera and depth-meaning flags of `sao ao`.
#[derive(Debug, Clone, Default, Args)]
#[command(next_help_heading = "Camera and depth (what INPUT holds)")]
pub struct CameraArgs {
    /// What INPUT holds: window depth of a standard or reversed-Z projection, linear depth
    /// (metres along −z), distance along each pixel's ray (metres), or stereo disparity
    /// (pixels). Default window, or disparity with --calib.
    #[arg(long, value_enum, value_name = "KIND")]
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

fn parse_intrinsics(s: &str) -> Result<[f64; 4], String> {
    let v = crate::args::parse_floats(s, 4)?;
    Ok([v[0], v[1], v[2], v[3]])
}

/// Clip-depth convention of a matrix in JSON.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ClipArg {
    /// Direct3D, Vulkan, Metal, wgpu.
    #[default]
    ZeroToOne,
    /// OpenGL.
    NegOneToOne,
}

/// How pixels map to rays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// Vertical field of view, degrees.
    Fovy(f64),
    /// fx, fy, cx, cy.
    Intrinsics([f64; 4]),
    /// Orthographic view height, metres.
    Ortho(f64),
    /// A full matrix, rows `P[r][c]`.
    Matrix([[f64; 4]; 4], ClipArg),
}

/// One source's camera description; every field optional so sources can be layered.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CameraSpec {
    /// Projection model.
    pub model: Option<Model>,
    /// Near plane, metres.
    pub near: Option<f64>,
    /// Far plane, metres (may be infinite).
    pub far: Option<f64>,
    /// What the file holds.
    pub depth: Option<DepthKind>,
    /// Multiplier of the raw values.
    pub depth_scale: Option<f64>,
    /// Stereo baseline, metres.
    pub baseline: Option<f64>,
    /// Disparity offset, pixels.
    pub doffs: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CameraJson {
    fovy: Option<f64>,
    /// A scene camera's older name of `fovy`.
    fov_y_degrees: Option<f64>,
    /// A scene camera's pose: meaningless for a depth file, read only to be ignored.
    eye: Option<serde_json::Value>,
    target: Option<serde_json::Value>,
    up: Option<serde_json::Value>,
    intrinsics: Option<[f64; 4]>,
    ortho_height: Option<f64>,
    matrix: Option<[[f64; 4]; 4]>,
    clip: Option<ClipArg>,
    near: Option<f64>,
    far: Option<serde_json::Value>,
    depth: Option<DepthKind>,
    depth_scale: Option<f64>,
    baseline: Option<f64>,
    doffs: Option<f64>,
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

impl CameraSpec {
    /// Parses the JSON form (see the module docs).
    #[cfg(test)]
    pub fn from_json(text: &str) -> anyhow::Result<CameraSpec> {
        CameraSpec::from_json_with_warnings(text).map(|(spec, _)| spec)
    }

    /// Parses the JSON form, and says which keys of a scene camera it met (see the module
    /// docs), one sentence each.
    pub fn from_json_with_warnings(text: &str) -> anyhow::Result<(CameraSpec, Vec<String>)> {
        let j: CameraJson = serde_json::from_str(text).context("invalid camera JSON")?;
        let mut warnings = Vec::new();
        let mut models = Vec::new();
        let fovy = match (j.fovy, j.fov_y_degrees) {
            (Some(_), Some(_)) => anyhow::bail!("give \"fovy\" or \"fov_y_degrees\", not both"),
            (Some(v), None) => Some(v),
            (None, Some(v)) => {
                warnings
                    .push("\"fov_y_degrees\" is read as \"fovy\", the key of the one camera schema".into());
                Some(v)
            }
            (None, None) => None,
        };
        let pose: Vec<&str> = [("eye", &j.eye), ("target", &j.target), ("up", &j.up)]
            .into_iter()
            .filter_map(|(k, v)| v.is_some().then_some(k))
            .collect();
        if !pose.is_empty() {
            warnings.push(format!(
                "{} ignored: a depth file's camera has no pose",
                pose.iter()
                    .map(|k| format!("\"{k}\""))
                    .collect::<Vec<_>>()
                    .join(", ")
            ));
        }
        if let Some(v) = fovy {
            models.push(Model::Fovy(v));
        }
        if let Some(v) = j.intrinsics {
            models.push(Model::Intrinsics(v));
        }
        if let Some(v) = j.ortho_height {
            models.push(Model::Ortho(v));
        }
        if let Some(m) = j.matrix {
            models.push(Model::Matrix(m, j.clip.unwrap_or_default()));
        } else if j.clip.is_some() {
            anyhow::bail!("\"clip\" is only meaningful with \"matrix\"");
        }
        if models.len() > 1 {
            anyhow::bail!("give only one of \"fovy\", \"intrinsics\", \"ortho_height\", \"matrix\"");
        }
        let far = match j.far {
            None => None,
            Some(serde_json::Value::Number(n)) => n.as_f64(),
            Some(serde_json::Value::String(s)) => {
                Some(s.parse::<Far>().map_err(|e| anyhow::anyhow!("\"far\": {e}"))?.0)
            }
            Some(other) => anyhow::bail!("\"far\" must be a number or \"inf\", got {other}"),
        };
        let spec = CameraSpec {
            model: models.pop(),
            near: j.near,
            far,
            depth: j.depth,
            depth_scale: j.depth_scale,
            baseline: j.baseline,
            doffs: j.doffs,
        };
        Ok((spec, warnings))
    }

    /// Reads a camera JSON file; warnings about its keys go to stderr.
    pub fn from_file(path: &Path) -> anyhow::Result<CameraSpec> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading camera {}", path.display()))?;
        let (spec, warnings) = CameraSpec::from_json_with_warnings(&text)
            .with_context(|| format!("reading camera {}", path.display()))?;
        warn(path, &warnings);
        Ok(spec)
    }

    /// A Middlebury `calib.txt`: cam0's intrinsics, baseline (mm, made metres), doffs.
    pub fn from_calib(path: &Path) -> anyhow::Result<CameraSpec> {
        let ctx = || format!("reading calibration {}", path.display());
        let text = std::fs::read_to_string(path).with_context(ctx)?;
        let value = |key: &str| -> Option<&str> {
            text.lines().find_map(|l| {
                let (k, v) = l.split_once('=')?;
                (k.trim() == key).then_some(v.trim())
            })
        };
        let number = |key: &str| -> anyhow::Result<f64> {
            let v = value(key).ok_or_else(|| anyhow::anyhow!("no {key}= line"))?;
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| anyhow::anyhow!("{key}= {v:?} is not a number"))
        };
        let parse = || -> anyhow::Result<CameraSpec> {
            let cam = value("cam0").ok_or_else(|| anyhow::anyhow!("no cam0= line"))?;
            let nums: Vec<f64> = cam
                .trim_matches(|c| c == '[' || c == ']')
                .split([' ', ';', '\t'])
                .filter(|t| !t.is_empty())
                .map(|t| t.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|_| anyhow::anyhow!("cam0= {cam:?} is not a 3×3 matrix"))?;
            if nums.len() != 9 {
                anyhow::bail!("cam0= {cam:?} is not a 3×3 matrix");
            }
            Ok(CameraSpec {
                model: Some(Model::Intrinsics([nums[0], nums[4], nums[2], nums[5]])),
                depth: Some(DepthKind::Disparity),
                baseline: Some(number("baseline")? * 0.001),
                doffs: Some(number("doffs")?),
                ..CameraSpec::default()
            })
        };
        parse().with_context(ctx)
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
        }
    }

    /// `self` with every field that `over` sets replaced by `over`'s.
    pub fn overridden_by(&self, over: &CameraSpec) -> CameraSpec {
        CameraSpec {
            model: over.model.or(self.model),
            near: over.near.or(self.near),
            far: over.far.or(self.far),
            depth: over.depth.or(self.depth),
            depth_scale: over.depth_scale.or(self.depth_scale),
            baseline: over.baseline.or(self.baseline),
            doffs: over.doffs.or(self.doffs),
        }
    }
}

/// The sidecar of `input`: `INPUT.json` (e.g. `a.pfm.json`), else `a.json`, if present.
pub fn sidecar(input: &Path) -> Option<PathBuf> {
    let mut full = input.as_os_str().to_owned();
    full.push(".json");
    let full = PathBuf::from(full);
    if full.is_file() {
        return Some(full);
    }
    let stem = input.with_extension("json");
    (stem != input && stem.is_file()).then_some(stem)
}

/// Everything needed to turn a file's values into what `sao` reads.
#[derive(Debug, Clone, Copy)]
pub struct Resolved {
    /// The projection, for the image's size.
    pub projection: sao::Projection,
    /// What the (scaled) values are.
    pub depth: DepthKind,
    /// Multiplier of the raw values.
    pub depth_scale: f64,
    /// Disparity input: depth = `baseline·fx / (disparity + doffs)`.
    pub disparity: Option<(f64, f64, f64)>,
}

/// Builds the projection of a `width`×`height` image from a merged spec; what is missing
/// or contradictory is a usage error.
pub fn resolve(spec: &CameraSpec, width: usize, height: usize) -> anyhow::Result<Resolved> {
    let depth = spec.depth.unwrap_or(DepthKind::Window);
    let window = matches!(depth, DepthKind::Window | DepthKind::WindowReversed);
    let reversed = depth == DepthKind::WindowReversed;
    let depth_scale = spec.depth_scale.unwrap_or(1.0);
    if !(depth_scale.is_finite() && depth_scale > 0.0) {
        return Err(usage(format!("--depth-scale must be > 0, got {depth_scale}")));
    }
    let model = spec.model.ok_or_else(|| {
        usage("missing camera: give --fovy, --intrinsics, --ortho-height or --camera FILE.json (or a sidecar INPUT.json)")
    })?;
    let (near, far) = if window && !matches!(model, Model::Matrix(..)) {
        match (spec.near, spec.far) {
            (Some(n), Some(f)) => (n, f),
            _ => {
                return Err(usage(format!(
                    "missing camera: {} depth needs the clip planes --near M and --far M|inf",
                    depth.name()
                )))
            }
        }
    } else {
        (spec.near.unwrap_or(0.1), spec.far.unwrap_or(f64::INFINITY))
    };
    let (w, h) = (width as f64, height as f64);
    let aspect = w / h;
    let bad = |e: sao::ProjectionError| usage(format!("invalid camera: {e}"));
    let projection = match model {
        Model::Fovy(deg) => {
            let fovy = deg.to_radians();
            match (far.is_infinite(), reversed) {
                (false, false) => sao::Projection::perspective(fovy, aspect, near, far),
                (false, true) => sao::Projection::perspective_reversed(fovy, aspect, near, far),
                (true, false) => sao::Projection::perspective_infinite(fovy, aspect, near),
                (true, true) => sao::Projection::perspective_infinite_reversed(fovy, aspect, near),
            }
            .map_err(bad)?
        }
        Model::Intrinsics([fx, fy, cx, cy]) => {
            let k = sao::Intrinsics {
                fx,
                fy,
                cx,
                cy,
                width: width as u32,
                height: height as u32,
            };
            sao::Projection::from_intrinsics(&k, near, far, reversed).map_err(bad)?
        }
        Model::Ortho(height_m) => {
            let (near, far) = if window {
                (near, far)
            } else {
                (spec.near.unwrap_or(0.0), spec.far.unwrap_or(1e6))
            };
            if far.is_infinite() {
                return Err(usage(
                    "invalid camera: an orthographic camera needs a finite --far",
                ));
            }
            sao::Projection::orthographic(height_m, aspect, near, far, reversed).map_err(bad)?
        }
        Model::Matrix(rows, clip) => {
            let col = |c: usize| DVec4::new(rows[0][c], rows[1][c], rows[2][c], rows[3][c]);
            let m = DMat4::from_cols(col(0), col(1), col(2), col(3));
            let clip = match clip {
                ClipArg::ZeroToOne => sao::ClipDepth::ZeroToOne,
                ClipArg::NegOneToOne => sao::ClipDepth::NegOneToOne,
            };
            let p = sao::Projection::from_matrix_f64(m, clip).map_err(bad)?;
            if window && p.is_reversed() != reversed {
                return Err(usage(format!(
                    "--depth {} but the camera matrix is {}",
                    depth.name(),
                    if p.is_reversed() {
                        "reversed-Z (use window-reversed)"
                    } else {
                        "standard (use window)"
                    }
                )));
            }
            p
        }
    };
    let disparity = if depth == DepthKind::Disparity {
        if projection.kind() != sao::ProjectionKind::Perspective {
            return Err(usage("disparity input needs a perspective camera"));
        }
        let baseline = spec
            .baseline
            .ok_or_else(|| usage("missing camera: disparity input needs --baseline M (or --calib)"))?;
        if !(baseline.is_finite() && baseline > 0.0) {
            return Err(usage(format!("--baseline must be > 0 metres, got {baseline}")));
        }
        let doffs = spec.doffs.unwrap_or(0.0);
        if !doffs.is_finite() {
            return Err(usage(format!("--doffs must be finite, got {doffs}")));
        }
        // fx in pixels from the matrix: P[0][0] = 2·fx/W.
        let fx = projection.entry(0, 0) * w / 2.0;
        Some((baseline, fx, doffs))
    } else {
        None
    };
    Ok(Resolved {
        projection,
        depth,
        depth_scale,
        disparity,
    })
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
        Ok(CameraSpec::from_flags(&T::try_parse_from(all)?.c))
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
    fn json_form_and_layering() {
        let s = CameraSpec::from_json(
            r#"{"intrinsics": [500, 500, 31.5, 23.5], "far": "inf", "depth": "distance"}"#,
        )
        .unwrap();
        assert_eq!(s.far, Some(f64::INFINITY));
        assert_eq!(s.depth, Some(DepthKind::Distance));
        let m = CameraSpec::from_json(
            r#"{"matrix": [[1,0,0,0],[0,1,0,0],[0,0,-1,-0.1],[0,0,-1,0]], "clip": "neg-one-to-one"}"#,
        )
        .unwrap();
        assert!(matches!(m.model, Some(Model::Matrix(_, ClipArg::NegOneToOne))));
        assert!(CameraSpec::from_json(r#"{"fovy": 60, "ortho_height": 3}"#).is_err());
        assert!(CameraSpec::from_json(r#"{"fov": 60}"#).is_err());
        let over = CameraSpec {
            model: Some(Model::Fovy(40.0)),
            ..CameraSpec::default()
        };
        let merged = s.overridden_by(&over);
        assert_eq!(merged.model, Some(Model::Fovy(40.0)));
        assert_eq!(merged.depth, Some(DepthKind::Distance));
    }

    #[test]
    fn resolution_checks_what_is_missing() {
        let e = resolve(&CameraSpec::default(), 8, 8).unwrap_err();
        assert!(e.to_string().starts_with("missing camera"), "{e}");
        let fovy = CameraSpec {
            model: Some(Model::Fovy(60.0)),
            ..CameraSpec::default()
        };
        let e = resolve(&fovy, 8, 8).unwrap_err();
        assert!(e.to_string().contains("--near M and --far"), "{e}");
        let linear = CameraSpec {
            depth: Some(DepthKind::Linear),
            ..fovy.clone()
        };
        assert!(resolve(&linear, 8, 8).is_ok());
        let reversed = CameraSpec {
            depth: Some(DepthKind::WindowReversed),
            near: Some(0.1),
            far: Some(50.0),
            ..fovy.clone()
        };
        let r = resolve(&reversed, 8, 8).unwrap();
        assert!(r.projection.is_reversed());
        assert_eq!(r.projection.clear_depth(), 0.0);
        let disp = CameraSpec {
            model: Some(Model::Intrinsics([1000.0, 1000.0, 4.0, 4.0])),
            depth: Some(DepthKind::Disparity),
            baseline: Some(0.2),
            ..CameraSpec::default()
        };
        let r = resolve(&disp, 8, 8).unwrap();
        let (b, fx, d) = r.disparity.unwrap();
        assert!((b - 0.2).abs() < 1e-12 && (fx - 1000.0).abs() < 1e-9 && d == 0.0);
        let m =
            CameraSpec::from_json(r#"{"matrix": [[1,0,0,0],[0,1,0,0],[0,0,-1,-0.1],[0,0,-1,0]]}"#).unwrap();
        let e = resolve(&reversed.overridden_by(&m), 8, 8).unwrap_err();
        assert!(e.to_string().contains("standard (use window)"), "{e}");
    }
}
