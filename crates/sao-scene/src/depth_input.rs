//! What a depth file's values mean and the camera that took them: the camera JSON (one
//! schema with the scene cameras of [`crate::Camera`]), a Middlebury `calib.txt`, the
//! layering of those sources, and the conversion of raw values into what `sao` reads.
//!
//! `sao ao` and the Python package both go through here, so that a file, a flag and a
//! keyword argument mean the same thing and are checked the same way. Messages name what
//! the user typed: [`Spelling::Flags`] for the command line (`--depth-scale`),
//! [`Spelling::Keys`] for the JSON keys and keyword arguments (`depth_scale`).
//!
//! The JSON form (every field optional; at most one of `fovy`, `intrinsics`,
//! `ortho_height`, `matrix`):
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
//!
//! A scene camera's `fov_y_degrees` is read as `fovy` and its pose (`eye`, `target`, `up`)
//! is ignored, each with a warning that [`CameraSpec::from_json_with_warnings`] returns.
//!
//! ```
//! use sao_scene::depth_input::{CameraSpec, DepthKind};
//! let (spec, _) = CameraSpec::from_json_with_warnings(r#"{"fovy": 60, "depth": "linear"}"#)?;
//! let camera = spec.resolve(640, 480)?;
//! assert_eq!(camera.depth, DepthKind::Linear);
//! let values = camera.convert(&[2.0; 640 * 480], 640, None)?;
//! assert_eq!(values[0], 2.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use glam::{DMat4, DVec4};
use sao::quantisation::{detect_inverse_step, detect_step, DepthStep};
use serde::Deserialize;

/// What the values of a depth file mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DepthKind {
    /// Window depth in [0, 1] of a standard projection (1 = far, the clear value).
    Window,
    /// Window depth of a reversed-Z projection (0 = far, the clear value).
    WindowReversed,
    /// Metres along the view axis (−z); 0 = no measurement.
    Linear,
    /// Metres from the eye along each pixel's ray; 0 = no measurement.
    Distance,
    /// Stereo disparity in pixels: depth = baseline·fx / (disparity + doffs); inf = unknown.
    Disparity,
}

impl DepthKind {
    /// Every kind, in the order the help lists them.
    pub const ALL: [DepthKind; 5] = [
        DepthKind::Window,
        DepthKind::WindowReversed,
        DepthKind::Linear,
        DepthKind::Distance,
        DepthKind::Disparity,
    ];

    /// The name as `--depth`, `"depth"` and `depth_kind=` spell it.
    pub fn name(self) -> &'static str {
        match self {
            DepthKind::Window => "window",
            DepthKind::WindowReversed => "window-reversed",
            DepthKind::Linear => "linear",
            DepthKind::Distance => "distance",
            DepthKind::Disparity => "disparity",
        }
    }

    /// Window depth (standard or reversed), whose values are not metres.
    pub fn is_window(self) -> bool {
        matches!(self, DepthKind::Window | DepthKind::WindowReversed)
    }
}

impl fmt::Display for DepthKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for DepthKind {
    type Err = String;

    fn from_str(s: &str) -> Result<DepthKind, String> {
        DepthKind::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| {
            let names: Vec<&str> = DepthKind::ALL.iter().map(|k| k.name()).collect();
            format!("unknown depth kind {s:?} (expected {})", names.join(", "))
        })
    }
}

/// The clip-depth convention of a full projection matrix.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Clip {
    /// Direct3D, Vulkan, Metal, wgpu.
    #[default]
    ZeroToOne,
    /// OpenGL.
    NegOneToOne,
}

impl FromStr for Clip {
    type Err = String;

    fn from_str(s: &str) -> Result<Clip, String> {
        match s {
            "zero-to-one" => Ok(Clip::ZeroToOne),
            "neg-one-to-one" => Ok(Clip::NegOneToOne),
            _ => Err(format!(
                "unknown clip {s:?} (expected zero-to-one or neg-one-to-one)"
            )),
        }
    }
}

/// How pixels map to rays.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Model {
    /// Vertical field of view, degrees; the aspect is the image's.
    Fovy(f64),
    /// fx, fy, cx, cy in pixels (OpenCV: pixel (x, y) centred on (x, y)).
    Intrinsics([f64; 4]),
    /// Orthographic view height, metres.
    Ortho(f64),
    /// A full matrix, rows `P[r][c]`.
    Matrix([[f64; 4]; 4], Clip),
}

/// How messages spell what the user set.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Spelling {
    /// JSON keys and keyword arguments: `depth_scale`, `near`.
    #[default]
    Keys,
    /// Command-line flags: `--depth-scale`, `--near M`.
    Flags,
}

impl Spelling {
    /// `key` (a JSON key, `snake_case`) as this spelling writes it.
    fn name(self, key: &str) -> String {
        match self {
            Spelling::Keys => key.to_string(),
            Spelling::Flags => format!("--{}", key.replace('_', "-")),
        }
    }
}

/// A camera description that is missing, contradictory or out of range: the user's to fix.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}", self.message(Spelling::Keys))]
pub struct CameraError(Problem);

#[derive(Debug, Clone, PartialEq)]
enum Problem {
    /// A file's text is wrong (JSON or calib.txt); the message is the whole story.
    File(String),
    NoModel,
    NoClipPlanes(DepthKind),
    NotPositive {
        key: &'static str,
        value: f64,
        unit: &'static str,
    },
    NotFinite {
        key: &'static str,
        value: f64,
    },
    Projection(sao::ProjectionError),
    OrthoInfiniteFar,
    MatrixKind {
        depth: DepthKind,
        reversed: bool,
    },
    DisparityNotPerspective,
    NoBaseline,
    StepOfWindowDepth,
    FillWindowDepth,
    /// The camera's intrinsics are for images of another size.
    SizeMismatch {
        camera: String,
        image: (usize, usize),
    },
}

impl CameraError {
    fn file(message: impl Into<String>) -> CameraError {
        CameraError(Problem::File(message.into()))
    }

    /// The message, naming settings as `spelling` writes them.
    pub fn message(&self, spelling: Spelling) -> String {
        let n = |key: &str| spelling.name(key);
        match &self.0 {
            Problem::File(m) => m.clone(),
            Problem::NoModel => match spelling {
                Spelling::Keys => "missing camera: give fovy, intrinsics, ortho_height or matrix".to_string(),
                Spelling::Flags => "missing camera: give --fovy, --intrinsics, --ortho-height or \
                                    --camera FILE.json (or a sidecar INPUT.json)"
                    .to_string(),
            },
            Problem::NoClipPlanes(depth) => match spelling {
                Spelling::Keys => format!("missing camera: {depth} depth needs the clip planes near and far"),
                Spelling::Flags => {
                    format!("missing camera: {depth} depth needs the clip planes --near M and --far M|inf")
                }
            },
            Problem::NotPositive { key, value, unit } => {
                format!("{} must be > 0{unit}, got {value}", n(key))
            }
            Problem::NotFinite { key, value } => format!("{} must be finite, got {value}", n(key)),
            Problem::Projection(e) => format!("invalid camera: {e}"),
            Problem::OrthoInfiniteFar => {
                format!(
                    "invalid camera: an orthographic camera needs a finite {}",
                    n("far")
                )
            }
            Problem::MatrixKind { depth, reversed } => format!(
                "{} {depth} but the camera matrix is {}",
                match spelling {
                    Spelling::Keys => "depth kind",
                    Spelling::Flags => "--depth",
                },
                if *reversed {
                    "reversed-Z (use window-reversed)"
                } else {
                    "standard (use window)"
                }
            ),
            Problem::DisparityNotPerspective => "disparity input needs a perspective camera".to_string(),
            Problem::NoBaseline => match spelling {
                Spelling::Keys => "missing camera: disparity input needs baseline (metres)".to_string(),
                Spelling::Flags => {
                    "missing camera: disparity input needs --baseline M (or --calib)".to_string()
                }
            },
            Problem::FillWindowDepth => format!(
                "{} fill applies to linear, distance and disparity depth: window depth's clear value is background",
                n("holes")
            ),
            Problem::SizeMismatch { camera, image } => format!(
                "the camera is for {camera} images but the depth map is {}x{}: intrinsics in pixels \
                 hold at one resolution (Middlebury ships a calib.txt for each; use the one beside \
                 this map)",
                image.0, image.1
            ),
            Problem::StepOfWindowDepth => format!(
                "{} applies to linear, distance and disparity depth, not window depth",
                n("depth_step")
            ),
        }
    }
}

/// One source's camera description; every field optional so that sources can be layered
/// (sidecar, then `--camera`, then flags).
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
    /// Disparity offset between the two cameras' principal points, pixels.
    pub doffs: Option<f64>,
    /// The image width the model is for (a calib.txt's `width=`): intrinsics in pixels hold
    /// at one resolution, so an image of another width is an error.
    pub width: Option<usize>,
    /// The image height the model is for (a calib.txt's `height=`), as `width`.
    pub height: Option<usize>,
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
    clip: Option<Clip>,
    near: Option<f64>,
    far: Option<serde_json::Value>,
    depth: Option<DepthKind>,
    depth_scale: Option<f64>,
    baseline: Option<f64>,
    doffs: Option<f64>,
}

/// Whole-number linear depth with a median above this many metres, and no scale given, is
/// most likely millimetres ([`CameraSpec::value_warning`]).
pub const WHOLE_METRES_WARNING: f32 = 100.0;

/// Disparity whose depths have a median beyond this many metres most likely has its baseline
/// in millimetres ([`CameraSpec::value_warning`]).
pub const FAR_MEDIAN_WARNING: f64 = 1000.0;

/// Window depth with at least this fraction of its values at the other Z convention's clear
/// value, and none at its own, most likely is that convention ([`CameraSpec::value_warning`]).
pub const CLEAR_VALUE_WARNING: f64 = 0.01;

/// The median of `values` (NaN-free), or `None` where there are none.
fn median(mut values: Vec<f64>) -> Option<f64> {
    values.sort_unstable_by(f64::total_cmp);
    values.get(values.len() / 2).copied()
}

/// An even sample of about 4096 of `raw`, for [`CameraSpec::value_warning`]'s medians.
fn warning_sample(raw: &[f32]) -> impl Iterator<Item = f32> + '_ {
    raw.iter().step_by((raw.len() / 4096).max(1)).copied()
}

/// [`CameraSpec::value_warning`] for window depth of `kind` whose values are `raw` times
/// `scale` (16-bit window depth: 1/65535).
fn clear_value_warning(kind: DepthKind, raw: &[f32], scale: f64, spelling: Spelling) -> Option<String> {
    let reversed = kind == DepthKind::WindowReversed;
    let (own, other) = if reversed { (0.0, 1.0) } else { (1.0, 0.0) };
    let mut at_other = 0usize;
    for &v in raw {
        // As `DepthCamera::convert` scales them, rounded to f32.
        let v = (v as f64 * scale) as f32;
        if v == own {
            // A buffer with its own clear value (its sky, usually in the first rows) is
            // read right: no need to look further.
            return None;
        }
        at_other += (v == other) as usize;
    }
    let share = at_other as f64 / raw.len().max(1) as f64;
    if share < CLEAR_VALUE_WARNING {
        return None;
    }
    let (convention, fix) = if reversed {
        ("standard", "window")
    } else {
        ("reversed-Z", "window-reversed")
    };
    let give = match spelling {
        Spelling::Keys => format!("depth kind \"{fix}\""),
        Spelling::Flags => format!("--depth {fix}"),
    };
    Some(format!(
        "{:.0} % of the values are exactly {other}, the clear value of {convention} depth, and none is \
         {own}: if the buffer is {convention}, give {give}",
        100.0 * share
    ))
}

/// Parses a far plane: metres > 0, or `inf`.
pub fn parse_far(s: &str) -> Result<f64, String> {
    if s.eq_ignore_ascii_case("inf") || s.eq_ignore_ascii_case("infinity") {
        return Ok(f64::INFINITY);
    }
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("{s:?} is not a distance > 0 in metres or \"inf\"")),
    }
}

impl CameraSpec {
    /// Parses the JSON form (see the module docs), and says which keys of a scene camera it
    /// met, one sentence each.
    pub fn from_json_with_warnings(text: &str) -> Result<(CameraSpec, Vec<String>), CameraError> {
        let j: CameraJson =
            serde_json::from_str(text).map_err(|e| CameraError::file(format!("invalid camera JSON: {e}")))?;
        let mut warnings = Vec::new();
        let mut models = Vec::new();
        let fovy = match (j.fovy, j.fov_y_degrees) {
            (Some(_), Some(_)) => {
                return Err(CameraError::file("give \"fovy\" or \"fov_y_degrees\", not both"))
            }
            (Some(v), None) => Some(v),
            (None, Some(v)) => {
                warnings
                    .push("\"fov_y_degrees\" is read as \"fovy\", the key of the one camera schema".into());
                Some(v)
            }
            (None, None) => None,
        };
        let pose: Vec<String> = [("eye", &j.eye), ("target", &j.target), ("up", &j.up)]
            .into_iter()
            .filter(|(_, v)| v.is_some())
            .map(|(k, _)| format!("\"{k}\""))
            .collect();
        if !pose.is_empty() {
            warnings.push(format!(
                "{} ignored: a depth file's camera has no pose",
                pose.join(", ")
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
            return Err(CameraError::file("\"clip\" is only meaningful with \"matrix\""));
        }
        if models.len() > 1 {
            return Err(CameraError::file(
                "give only one of \"fovy\", \"intrinsics\", \"ortho_height\", \"matrix\"",
            ));
        }
        let far = match j.far {
            None => None,
            Some(serde_json::Value::Number(n)) => n.as_f64(),
            Some(serde_json::Value::String(s)) => {
                Some(parse_far(&s).map_err(|e| CameraError::file(format!("\"far\": {e}")))?)
            }
            Some(other) => {
                return Err(CameraError::file(format!(
                    "\"far\" must be a number or \"inf\", got {other}"
                )))
            }
        };
        let spec = CameraSpec {
            model: models.pop(),
            near: j.near,
            far,
            depth: j.depth,
            depth_scale: j.depth_scale,
            baseline: j.baseline,
            doffs: j.doffs,
            width: None,
            height: None,
        };
        Ok((spec, warnings))
    }

    /// Parses a Middlebury `calib.txt`: cam0's intrinsics, the baseline (mm, made metres),
    /// doffs, and the image size they are for where it says (`width=`, `height=`); the depth
    /// kind becomes disparity.
    pub fn from_calib(text: &str) -> Result<CameraSpec, CameraError> {
        let value = |key: &str| -> Option<&str> {
            text.lines().find_map(|l| {
                let (k, v) = l.split_once('=')?;
                (k.trim() == key).then_some(v.trim())
            })
        };
        let number = |key: &str| -> Result<f64, CameraError> {
            let v = value(key).ok_or_else(|| CameraError::file(format!("no {key}= line")))?;
            v.parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| CameraError::file(format!("{key}= {v:?} is not a number")))
        };
        let cam = value("cam0").ok_or_else(|| CameraError::file("no cam0= line"))?;
        let not_matrix = || CameraError::file(format!("cam0= {cam:?} is not a 3×3 matrix"));
        let nums: Vec<f64> = cam
            .trim_matches(|c| c == '[' || c == ']')
            .split([' ', ';', '\t'])
            .filter(|t| !t.is_empty())
            .map(|t| t.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| not_matrix())?;
        if nums.len() != 9 {
            return Err(not_matrix());
        }
        let size = |key: &str| -> Result<Option<usize>, CameraError> {
            value(key)
                .map(|v| {
                    v.parse::<usize>().ok().filter(|&n| n > 0).ok_or_else(|| {
                        CameraError::file(format!("{key}= {v:?} is not a whole number of pixels"))
                    })
                })
                .transpose()
        };
        Ok(CameraSpec {
            model: Some(Model::Intrinsics([nums[0], nums[4], nums[2], nums[5]])),
            depth: Some(DepthKind::Disparity),
            baseline: Some(number("baseline")? * 0.001),
            doffs: Some(number("doffs")?),
            width: size("width")?,
            height: size("height")?,
            ..CameraSpec::default()
        })
    }

    /// A warning where the file's values `raw` look like another kind or unit than they are
    /// read as; `None` otherwise, and the values are used as given either way:
    /// - linear or distance depth that looks like millimetres read as metres: no
    ///   `depth_scale` given, every measured value of an even sample a whole number, and
    ///   their median over [`WHOLE_METRES_WARNING`] (a 16-bit sensor storing metres would
    ///   resolve no finer than a metre);
    /// - window depth that looks like the other Z convention: at least
    ///   [`CLEAR_VALUE_WARNING`] of the values exactly at the other convention's clear value
    ///   (0 for reversed-Z, 1 for standard), and none at its own. Geometry exactly on the near
    ///   plane is rare; an engine's cleared background is not;
    /// - disparity whose depths come out at a median over [`FAR_MEDIAN_WARNING`] metres with
    ///   intrinsics given: most likely a baseline in millimetres (as calib.txt writes it).
    pub fn value_warning(&self, raw: &[f32], spelling: Spelling) -> Option<String> {
        match self.depth.unwrap_or(DepthKind::Window) {
            DepthKind::Linear | DepthKind::Distance => self.unit_warning(raw, spelling),
            kind @ (DepthKind::Window | DepthKind::WindowReversed) => {
                clear_value_warning(kind, raw, self.depth_scale.unwrap_or(1.0), spelling)
            }
            DepthKind::Disparity => self.baseline_warning(raw, spelling),
        }
    }

    fn baseline_warning(&self, raw: &[f32], spelling: Spelling) -> Option<String> {
        let (Some(Model::Intrinsics([fx, ..])), Some(baseline)) = (self.model, self.baseline) else {
            return None;
        };
        let (scale, doffs) = (self.depth_scale.unwrap_or(1.0), self.doffs.unwrap_or(0.0));
        let depths = warning_sample(raw)
            .map(|d| d as f64 * scale + doffs)
            .filter(|d| d.is_finite() && *d > 0.0)
            .map(|d| baseline * fx / d)
            .collect();
        let median = median(depths)?;
        (median > FAR_MEDIAN_WARNING).then(|| {
            format!(
                "the depths come out at a median of {median:.0} m: {} takes metres (calib.txt's \
                 baseline= is millimetres, which reading the file converts)",
                spelling.name("baseline")
            )
        })
    }

    fn unit_warning(&self, raw: &[f32], spelling: Spelling) -> Option<String> {
        if self.depth_scale.is_some() {
            return None;
        }
        let sample: Vec<f64> = warning_sample(raw)
            .filter(|v| v.is_finite() && *v > 0.0)
            .map(f64::from)
            .collect();
        if sample.iter().any(|v| v.fract() != 0.0) {
            return None;
        }
        let median = median(sample)? as f32;
        (median > WHOLE_METRES_WARNING).then(|| {
            format!(
                "the values are whole numbers with a median of {median}, read as metres: if they are \
                 millimetres give {} 0.001 (TUM's 16-bit PNGs, value/5000 metres: 0.0002)",
                spelling.name("depth_scale")
            )
        })
    }

    /// `self` with every field that `over` sets replaced by `over`'s.
    pub fn overridden_by(&self, over: &CameraSpec) -> CameraSpec {
        let sized = if over.model.is_some() { over } else { self };
        CameraSpec {
            model: over.model.or(self.model),
            near: over.near.or(self.near),
            far: over.far.or(self.far),
            depth: over.depth.or(self.depth),
            depth_scale: over.depth_scale.or(self.depth_scale),
            baseline: over.baseline.or(self.baseline),
            doffs: over.doffs.or(self.doffs),
            // The size belongs to the model it came with.
            width: sized.width,
            height: sized.height,
        }
    }

    /// The camera of a `width`×`height` image: the projection and how values become depth.
    /// Missing pieces take their defaults (window depth, scale 1, near 0.1 and far ∞ for
    /// metric depth); what is still missing or contradictory is an error.
    pub fn resolve(&self, width: usize, height: usize) -> Result<DepthCamera, CameraError> {
        let err = |p| Err(CameraError(p));
        let differs = |said: Option<usize>, is: usize| said.is_some_and(|n| n != is);
        if differs(self.width, width) || differs(self.height, height) {
            let dim = |n: Option<usize>| n.map_or("?".to_string(), |n| n.to_string());
            return err(Problem::SizeMismatch {
                camera: format!("{}x{}", dim(self.width), dim(self.height)),
                image: (width, height),
            });
        }
        let depth = self.depth.unwrap_or(DepthKind::Window);
        let window = depth.is_window();
        let reversed = depth == DepthKind::WindowReversed;
        let depth_scale = self.depth_scale.unwrap_or(1.0);
        if !(depth_scale.is_finite() && depth_scale > 0.0) {
            return err(Problem::NotPositive {
                key: "depth_scale",
                value: depth_scale,
                unit: "",
            });
        }
        let Some(model) = self.model else {
            return err(Problem::NoModel);
        };
        let (near, far) = if window && !matches!(model, Model::Matrix(..)) {
            match (self.near, self.far) {
                (Some(n), Some(f)) => (n, f),
                _ => return err(Problem::NoClipPlanes(depth)),
            }
        } else {
            (self.near.unwrap_or(0.1), self.far.unwrap_or(f64::INFINITY))
        };
        let (w, h) = (width as f64, height as f64);
        let aspect = w / h;
        let bad = |e| CameraError(Problem::Projection(e));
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
                    (self.near.unwrap_or(0.0), self.far.unwrap_or(1e6))
                };
                if far.is_infinite() {
                    return err(Problem::OrthoInfiniteFar);
                }
                sao::Projection::orthographic(height_m, aspect, near, far, reversed).map_err(bad)?
            }
            Model::Matrix(rows, clip) => {
                let col = |c: usize| DVec4::new(rows[0][c], rows[1][c], rows[2][c], rows[3][c]);
                let m = DMat4::from_cols(col(0), col(1), col(2), col(3));
                let clip = match clip {
                    Clip::ZeroToOne => sao::ClipDepth::ZeroToOne,
                    Clip::NegOneToOne => sao::ClipDepth::NegOneToOne,
                };
                let p = sao::Projection::from_matrix_f64(m, clip).map_err(bad)?;
                if window && p.is_reversed() != reversed {
                    return err(Problem::MatrixKind {
                        depth,
                        reversed: p.is_reversed(),
                    });
                }
                p
            }
        };
        let disparity = if depth == DepthKind::Disparity {
            if projection.kind() != sao::ProjectionKind::Perspective {
                return err(Problem::DisparityNotPerspective);
            }
            let Some(baseline) = self.baseline else {
                return err(Problem::NoBaseline);
            };
            if !(baseline.is_finite() && baseline > 0.0) {
                return err(Problem::NotPositive {
                    key: "baseline",
                    value: baseline,
                    unit: " metres",
                });
            }
            let doffs = self.doffs.unwrap_or(0.0);
            if !doffs.is_finite() {
                return err(Problem::NotFinite {
                    key: "doffs",
                    value: doffs,
                });
            }
            // fx in pixels from the matrix: P[0][0] = 2·fx/W.
            let fx = projection.entry(0, 0) * w / 2.0;
            Some(Disparity { baseline, fx, doffs })
        } else {
            None
        };
        Ok(DepthCamera {
            projection,
            depth,
            depth_scale,
            disparity,
        })
    }
}

/// The sidecar camera of depth file `input`: `INPUT.json` (e.g. `a.pfm.json`), else `a.json`,
/// if present.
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

/// A stereo pair's geometry: depth = `baseline·fx / (disparity + doffs)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Disparity {
    /// Baseline, metres.
    pub baseline: f64,
    /// Focal length, pixels.
    pub fx: f64,
    /// Disparity offset, pixels.
    pub doffs: f64,
}

/// A resolved camera: everything needed to turn a file's values into what `sao` reads.
#[derive(Debug, Clone, Copy)]
pub struct DepthCamera {
    /// The projection, for the image's size.
    pub projection: sao::Projection,
    /// What the (scaled) values are.
    pub depth: DepthKind,
    /// Multiplier of the raw values.
    pub depth_scale: f64,
    /// Disparity input's stereo geometry.
    pub disparity: Option<Disparity>,
}

/// A depth value that no camera can read: the data's fault.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DepthValueError {
    /// NaN in window depth, where it has no meaning.
    #[error("window depth at pixel ({x}, {y}) is NaN")]
    WindowNan {
        /// Column.
        x: usize,
        /// Row.
        y: usize,
    },
    /// A negative depth, distance or disparity.
    #[error("{} at pixel ({x}, {y}) is negative: {raw}", noun(*kind))]
    Negative {
        /// What the values are.
        kind: DepthKind,
        /// Column.
        x: usize,
        /// Row.
        y: usize,
        /// The file's value.
        raw: f32,
    },
    /// A disparity at or below −doffs, which puts the point behind the camera.
    #[error("disparity at pixel ({x}, {y}) is {raw}: disparity + doffs must be > 0")]
    BehindCamera {
        /// Column.
        x: usize,
        /// Row.
        y: usize,
        /// The file's value.
        raw: f32,
    },
    /// The mask and the depth are not the same size.
    #[error("mask has {mask} pixels but the depth map has {depth}")]
    MaskSize {
        /// Mask pixels.
        mask: usize,
        /// Depth pixels.
        depth: usize,
    },
}

/// How messages name a kind's values: "disparity", "linear depth".
fn noun(kind: DepthKind) -> String {
    match kind {
        DepthKind::Disparity => "disparity".to_string(),
        _ => format!("{kind} depth"),
    }
}

/// What quantisation to assume of a file's values.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum StepChoice {
    /// Find the step in the data (`sao::quantisation::detect_step`).
    #[default]
    Auto,
    /// Continuous data: nothing to condition.
    None,
    /// This step, in the file's own units (before the scale).
    Step(f64),
}

impl FromStr for StepChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<StepChoice, String> {
        match s {
            "auto" => Ok(StepChoice::Auto),
            "none" => Ok(StepChoice::None),
            _ => match s.parse::<f64>() {
                Ok(v) if v.is_finite() && v > 0.0 => Ok(StepChoice::Step(v)),
                _ => Err(format!("expected auto, none or a step > 0, got {s:?}")),
            },
        }
    }
}

/// What to do with holes (0, NaN or +inf in metric depth, and masked pixels).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Holes {
    /// Background: infinitely far, occluding nothing (SAO's reading of no measurement).
    #[default]
    Background,
    /// Filled from their neighbours for the taps only (`sao::holes`); the output still
    /// shows them as no data.
    Fill,
}

impl FromStr for Holes {
    type Err = String;

    fn from_str(s: &str) -> Result<Holes, String> {
        match s {
            "background" => Ok(Holes::Background),
            "fill" => Ok(Holes::Fill),
            _ => Err(format!("expected background or fill, got {s:?}")),
        }
    }
}

/// What can go wrong between a file's values and the depth `sao` reads.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    /// The description of the input is at fault (the user's to fix).
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// A value is at fault (the data's).
    #[error(transparent)]
    Value(#[from] DepthValueError),
    /// The library refused the depth.
    #[error(transparent)]
    Depth(#[from] sao::DepthError),
}

/// A file's values made ready for `sao`: converted, conditioned and filled as asked.
#[derive(Debug, Clone)]
pub struct Prepared {
    /// What `sao` reads, as [`Prepared::format`].
    pub values: Vec<f32>,
    /// How to read [`Prepared::values`].
    pub format: sao::DepthFormat,
    /// The quantisation used, if any.
    pub step: Option<FileStep>,
    /// Holes filled for the taps (with [`Holes::Fill`]).
    pub filled: usize,
    /// The converted values before filling, where holes were filled.
    unfilled: Option<Vec<f32>>,
}

impl Prepared {
    /// Shows the filled holes as no data again (visibility 1, as SAO gives background).
    pub fn finish(&self, visibility: &mut [f32]) {
        if let Some(before) = &self.unfilled {
            sao::holes::mark_holes(before, visibility, 1.0);
        }
    }
}

/// The quantisation chosen for a file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FileStep {
    /// The step in the file's own units, or with `inverse` in their reciprocal's.
    pub raw: f64,
    /// The step is one of 1/value: depth from a sensor that quantises disparity
    /// (`sao::quantisation::detect_inverse_step`).
    pub inverse: bool,
    /// Whether it was found in the data (rather than given).
    pub found: bool,
    /// The library's form of it, for `sao::quantisation::condition_depth`.
    pub step: DepthStep,
}

impl DepthCamera {
    /// The form `sao` reads the converted values as.
    pub fn depth_format(&self) -> sao::DepthFormat {
        match self.depth {
            DepthKind::Window | DepthKind::WindowReversed => sao::DepthFormat::Window,
            DepthKind::Linear | DepthKind::Disparity => sao::DepthFormat::Linear,
            DepthKind::Distance => sao::DepthFormat::Distance,
        }
    }

    /// Scales and converts a file's values (row-major, `width` wide) into what `sao` reads
    /// as [`DepthCamera::depth_format`]. NaN is "no measurement" (background) in metric
    /// depth and an error in window depth; unknown disparity (+inf) is background; pixels
    /// where `mask` is `false` become background.
    pub fn convert(
        &self,
        raw: &[f32],
        width: usize,
        mask: Option<&[bool]>,
    ) -> Result<Vec<f32>, DepthValueError> {
        if let Some(m) = mask {
            if m.len() != raw.len() {
                return Err(DepthValueError::MaskSize {
                    mask: m.len(),
                    depth: raw.len(),
                });
            }
        }
        let format = self.depth_format();
        let background = match format {
            sao::DepthFormat::Window => self.projection.clear_depth(),
            _ => 0.0,
        };
        let width = width.max(1);
        let mut out = Vec::with_capacity(raw.len());
        for (i, &value) in raw.iter().enumerate() {
            let (x, y) = (i % width, i / width);
            if value.is_nan() {
                if format == sao::DepthFormat::Window {
                    return Err(DepthValueError::WindowNan { x, y });
                }
                out.push(background);
                continue;
            }
            let v = value as f64 * self.depth_scale;
            let v = match self.disparity {
                Some(d) => {
                    if v.is_infinite() && v > 0.0 {
                        0.0 // unknown disparity: no measurement
                    } else if v < 0.0 {
                        return Err(DepthValueError::Negative {
                            kind: self.depth,
                            x,
                            y,
                            raw: value,
                        });
                    } else if v + d.doffs <= 0.0 {
                        return Err(DepthValueError::BehindCamera { x, y, raw: value });
                    } else {
                        d.baseline * d.fx / (v + d.doffs)
                    }
                }
                None => {
                    if v < 0.0 && format != sao::DepthFormat::Window {
                        return Err(DepthValueError::Negative {
                            kind: self.depth,
                            x,
                            y,
                            raw: value,
                        });
                    }
                    v
                }
            };
            let keep = mask.is_none_or(|m| m[i]);
            out.push(if keep { v as f32 } else { background });
        }
        Ok(out)
    }

    /// Everything between a file's values `raw` (`width × height`) and `sao`: conversion
    /// ([`DepthCamera::convert`]), conditioning of quantised depth ([`DepthCamera::step`],
    /// `sao::quantisation::condition_depth`) and, with [`Holes::Fill`], hole filling
    /// (`sao::holes::fill_holes`; window depth's clear value is background, not a hole, so
    /// filling it is an error). What `sao ao` and the Python package run.
    pub fn prepare(
        &self,
        raw: &[f32],
        (width, height): (usize, usize),
        mask: Option<&[bool]>,
        step: StepChoice,
        holes: Holes,
    ) -> Result<Prepared, InputError> {
        let mut values = self.convert(raw, width, mask)?;
        let step = self.step(step, raw)?;
        if let Some(s) = &step {
            let mut conditioned = vec![0.0f32; values.len()];
            sao::quantisation::condition_depth(&values, width, height, &s.step, &mut conditioned)?;
            values = conditioned;
        }
        let (mut filled, mut unfilled) = (0, None);
        if holes == Holes::Fill {
            if self.depth.is_window() {
                return Err(CameraError(Problem::FillWindowDepth).into());
            }
            let mut out = vec![0.0f32; values.len()];
            filled = sao::holes::fill_holes(&values, width, height, &mut out)?;
            unfilled = Some(std::mem::replace(&mut values, out));
        }
        Ok(Prepared {
            values,
            format: self.depth_format(),
            step,
            filled,
            unfilled,
        })
    }

    /// The quantisation `choice` gives the file values `raw`, or `None` when there is
    /// nothing to condition (continuous data, window depth under `Auto`). `Auto` looks for
    /// a step in the values, then (linear and distance depth) for one in their reciprocals.
    /// A step given for window depth is an error: its precision is the float's, not a step.
    pub fn step(&self, choice: StepChoice, raw: &[f32]) -> Result<Option<FileStep>, CameraError> {
        let (step, found) = match choice {
            StepChoice::None => return Ok(None),
            StepChoice::Auto if self.depth.is_window() => return Ok(None),
            StepChoice::Step(_) if self.depth.is_window() => {
                return Err(CameraError(Problem::StepOfWindowDepth))
            }
            StepChoice::Auto => match detect_step(raw) {
                Some(step) => (step as f64, true),
                None if self.depth == DepthKind::Disparity => return Ok(None),
                // 1/z = 1/(scale·v): the reciprocal's step in 1/metres, as a disparity step
                // with f·B = 1.
                None => {
                    return Ok(detect_inverse_step(raw).map(|step| FileStep {
                        raw: step as f64,
                        inverse: true,
                        found: true,
                        step: DepthStep::Disparity {
                            pixels: (step as f64 / self.depth_scale) as f32,
                            focal_baseline: 1.0,
                        },
                    }))
                }
            },
            StepChoice::Step(step) => (step, false),
        };
        let scaled = (step * self.depth_scale) as f32;
        let library = match self.disparity {
            Some(d) => DepthStep::Disparity {
                pixels: scaled,
                focal_baseline: (d.baseline * d.fx) as f32,
            },
            None => DepthStep::Linear { metres: scaled },
        };
        Ok(Some(FileStep {
            raw: step,
            inverse: false,
            found,
            step: library,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(json: &str) -> CameraSpec {
        CameraSpec::from_json_with_warnings(json).unwrap().0
    }

    #[test]
    fn json_form_and_layering() {
        let s = spec(r#"{"intrinsics": [500, 500, 31.5, 23.5], "far": "inf", "depth": "distance"}"#);
        assert_eq!(s.far, Some(f64::INFINITY));
        assert_eq!(s.depth, Some(DepthKind::Distance));
        let m =
            spec(r#"{"matrix": [[1,0,0,0],[0,1,0,0],[0,0,-1,-0.1],[0,0,-1,0]], "clip": "neg-one-to-one"}"#);
        assert!(matches!(m.model, Some(Model::Matrix(_, Clip::NegOneToOne))));
        assert!(CameraSpec::from_json_with_warnings(r#"{"fovy": 60, "ortho_height": 3}"#).is_err());
        assert!(CameraSpec::from_json_with_warnings(r#"{"fov": 60}"#).is_err());
        let (_, warnings) =
            CameraSpec::from_json_with_warnings(r#"{"fov_y_degrees": 50, "eye": [0, 0, 1]}"#).unwrap();
        assert_eq!(warnings.len(), 2, "{warnings:?}");
        let over = CameraSpec {
            model: Some(Model::Fovy(40.0)),
            ..CameraSpec::default()
        };
        let merged = s.overridden_by(&over);
        assert_eq!(merged.model, Some(Model::Fovy(40.0)));
        assert_eq!(merged.depth, Some(DepthKind::Distance));
    }

    #[test]
    fn whole_numbers_far_away_without_a_scale_are_warned_about() {
        let linear = CameraSpec {
            model: Some(Model::Fovy(60.0)),
            depth: Some(DepthKind::Linear),
            ..CameraSpec::default()
        };
        // A 16-bit sensor's millimetres, with holes.
        let mm: Vec<f32> = (0..1000)
            .map(|i| if i % 7 == 0 { 0.0 } else { 800.0 + i as f32 })
            .collect();
        let w = linear.value_warning(&mm, Spelling::Flags).unwrap();
        assert!(
            w.contains("median of 1300") && w.contains("--depth-scale 0.001"),
            "{w}"
        );
        assert!(linear
            .value_warning(&mm, Spelling::Keys)
            .unwrap()
            .contains("depth_scale 0.001"));
        // A scale given, metres, fractions, or window depth: nothing to say.
        let scaled = CameraSpec {
            depth_scale: Some(1.0),
            ..linear.clone()
        };
        assert_eq!(scaled.value_warning(&mm, Spelling::Flags), None);
        let metres: Vec<f32> = (0..1000).map(|i| (1 + i % 9) as f32).collect();
        assert_eq!(linear.value_warning(&metres, Spelling::Flags), None);
        let fractions: Vec<f32> = mm.iter().map(|v| v + 0.5).collect();
        assert_eq!(linear.value_warning(&fractions, Spelling::Flags), None);
        let window = CameraSpec {
            depth: None,
            ..linear.clone()
        };
        let no_holes: Vec<f32> = mm.iter().map(|v| v.max(1.0)).collect();
        assert_eq!(window.value_warning(&no_holes, Spelling::Flags), None);
    }

    #[test]
    fn a_baseline_in_millimetres_is_warned_about() {
        // Middlebury's Adirondack: fx 1038, doffs 53.3, disparities of 8–65 px, depths of
        // 1.5–3 m with the baseline in metres and a thousand times that in millimetres.
        let metres = CameraSpec {
            model: Some(Model::Intrinsics([1038.018, 1038.018, 322.0, 243.4])),
            depth: Some(DepthKind::Disparity),
            baseline: Some(0.176252),
            doffs: Some(53.271),
            ..CameraSpec::default()
        };
        let millimetres = CameraSpec {
            baseline: Some(176.252),
            ..metres.clone()
        };
        let disparity: Vec<f32> = (0..1000)
            .map(|i| {
                if i % 9 == 0 {
                    f32::INFINITY
                } else {
                    8.0 + (i % 57) as f32
                }
            })
            .collect();
        assert_eq!(metres.value_warning(&disparity, Spelling::Flags), None);
        let w = millimetres.value_warning(&disparity, Spelling::Flags).unwrap();
        assert!(
            w.starts_with("the depths come out at a median of 2") && w.contains(": --baseline takes metres"),
            "{w}"
        );
    }

    #[test]
    fn window_depth_of_the_other_convention_is_warned_about() {
        let standard = CameraSpec {
            model: Some(Model::Fovy(60.0)),
            near: Some(0.1),
            far: Some(100.0),
            ..CameraSpec::default()
        };
        let reversed = CameraSpec {
            depth: Some(DepthKind::WindowReversed),
            ..standard.clone()
        };
        // A reversed-Z buffer: a fifth of it the cleared background, 0.
        let reversed_z: Vec<f32> = (0..1000)
            .map(|i| if i % 5 == 0 { 0.0 } else { 0.3 + 0.0005 * i as f32 })
            .collect();
        let w = standard.value_warning(&reversed_z, Spelling::Flags).unwrap();
        assert_eq!(
            w,
            "20 % of the values are exactly 0, the clear value of reversed-Z depth, and none is 1: \
             if the buffer is reversed-Z, give --depth window-reversed"
        );
        assert!(standard
            .value_warning(&reversed_z, Spelling::Keys)
            .unwrap()
            .ends_with("give depth kind \"window-reversed\""));
        assert_eq!(reversed.value_warning(&reversed_z, Spelling::Flags), None);
        // A standard buffer read as reversed: the mirror image.
        let standard_z: Vec<f32> = reversed_z.iter().map(|v| 1.0 - v).collect();
        assert!(reversed
            .value_warning(&standard_z, Spelling::Flags)
            .unwrap()
            .contains("give --depth window"));
        assert_eq!(standard.value_warning(&standard_z, Spelling::Flags), None);
        // Its own clear value somewhere, or few pixels at the other: nothing to say.
        let mut both = reversed_z.clone();
        both[1] = 1.0;
        assert_eq!(standard.value_warning(&both, Spelling::Flags), None);
        let few: Vec<f32> = (0..1000).map(|i| if i == 0 { 0.0 } else { 0.5 }).collect();
        assert_eq!(standard.value_warning(&few, Spelling::Flags), None);
        // 16-bit window depth, scaled by 1/65535: its far plane, 65535, is the clear value 1.
        let sixteen = CameraSpec {
            depth_scale: Some(1.0 / 65535.0),
            ..standard.clone()
        };
        let raw: Vec<f32> = (0..1000).map(|i| [0.0, 65535.0, 30000.0][i % 3]).collect();
        assert_eq!(sixteen.value_warning(&raw, Spelling::Flags), None);
        let no_far: Vec<f32> = raw.iter().map(|&v| v.min(60000.0)).collect();
        assert!(sixteen.value_warning(&no_far, Spelling::Flags).is_some());
    }

    #[test]
    fn calib_txt() {
        let text = "cam0=[1758.23 0 953.34; 0 1758.23 552.29; 0 0 1]\ncam1=[1758.23 0 953.34; 0 1758.23 552.29; 0 0 1]\n\
                    doffs=0\nbaseline=111.53\nwidth=1920\n";
        let s = CameraSpec::from_calib(text).unwrap();
        assert_eq!(
            s.model,
            Some(Model::Intrinsics([1758.23, 1758.23, 953.34, 552.29]))
        );
        assert_eq!(s.depth, Some(DepthKind::Disparity));
        assert!((s.baseline.unwrap() - 0.11153).abs() < 1e-12);
        let e = CameraSpec::from_calib("cam0=[1 2 3]\nbaseline=1\ndoffs=0").unwrap_err();
        assert!(e.to_string().contains("3×3"), "{e}");
        assert_eq!(
            CameraSpec::from_calib("cam0=[1 0 0; 0 1 0; 0 0 1]\ndoffs=0")
                .unwrap_err()
                .to_string(),
            "no baseline= line"
        );
        // The size it gives is the only one its intrinsics fit: a quarter-size map with the
        // full-size calib.txt is an error, not a camera four times too long.
        assert_eq!((s.width, s.height), (Some(1920), None));
        assert!(s.resolve(1920, 1080).is_ok());
        let e = s.resolve(480, 270).unwrap_err();
        assert_eq!(
            e.to_string(),
            "the camera is for 1920x? images but the depth map is 480x270: intrinsics in pixels \
             hold at one resolution (Middlebury ships a calib.txt for each; use the one beside \
             this map)"
        );
        let sized = CameraSpec::from_calib(&format!("{text}height=1080\n")).unwrap();
        assert!(sized.resolve(1920, 1081).is_err());
        // Intrinsics given over it bring no size of their own.
        let over = CameraSpec {
            model: Some(Model::Intrinsics([500.0, 500.0, 240.0, 135.0])),
            ..CameraSpec::default()
        };
        assert!(sized.overridden_by(&over).resolve(480, 270).is_ok());
        let e = CameraSpec::from_calib(&format!("{text}height=0\n")).unwrap_err();
        assert_eq!(e.to_string(), "height= \"0\" is not a whole number of pixels");
    }

    #[test]
    fn resolution_checks_what_is_missing_in_either_spelling() {
        let e = CameraSpec::default().resolve(8, 8).unwrap_err();
        assert!(e.to_string().starts_with("missing camera: give fovy"), "{e}");
        assert!(e.message(Spelling::Flags).contains("--fovy"), "{e}");
        let fovy = CameraSpec {
            model: Some(Model::Fovy(60.0)),
            ..CameraSpec::default()
        };
        let e = fovy.resolve(8, 8).unwrap_err();
        assert!(e.message(Spelling::Flags).contains("--near M and --far"), "{e}");
        assert!(e.to_string().contains("near and far"), "{e}");
        let linear = CameraSpec {
            depth: Some(DepthKind::Linear),
            ..fovy.clone()
        };
        assert!(linear.resolve(8, 8).is_ok());
        let scaled = CameraSpec {
            depth_scale: Some(-1.0),
            ..linear.clone()
        };
        let e = scaled.resolve(8, 8).unwrap_err();
        assert_eq!(e.to_string(), "depth_scale must be > 0, got -1");
        assert_eq!(e.message(Spelling::Flags), "--depth-scale must be > 0, got -1");
        let reversed = CameraSpec {
            depth: Some(DepthKind::WindowReversed),
            near: Some(0.1),
            far: Some(50.0),
            ..fovy.clone()
        };
        let r = reversed.resolve(8, 8).unwrap();
        assert!(r.projection.is_reversed());
        assert_eq!(r.projection.clear_depth(), 0.0);
        let disp = CameraSpec {
            model: Some(Model::Intrinsics([1000.0, 1000.0, 4.0, 4.0])),
            depth: Some(DepthKind::Disparity),
            baseline: Some(0.2),
            ..CameraSpec::default()
        };
        let d = disp.resolve(8, 8).unwrap().disparity.unwrap();
        assert!((d.baseline - 0.2).abs() < 1e-12 && (d.fx - 1000.0).abs() < 1e-9 && d.doffs == 0.0);
        let m = spec(r#"{"matrix": [[1,0,0,0],[0,1,0,0],[0,0,-1,-0.1],[0,0,-1,0]]}"#);
        let e = reversed.overridden_by(&m).resolve(8, 8).unwrap_err();
        assert!(e.to_string().contains("standard (use window)"), "{e}");
    }

    fn camera(depth: DepthKind, scale: f64, disparity: Option<Disparity>) -> DepthCamera {
        DepthCamera {
            projection: sao::Projection::perspective(1.0, 1.0, 0.1, 10.0).unwrap(),
            depth,
            depth_scale: scale,
            disparity,
        }
    }

    #[test]
    fn values_are_scaled_converted_and_checked() {
        let c = camera(DepthKind::Linear, 0.001, None);
        assert_eq!(c.convert(&[1000.0, 0.0], 2, None).unwrap(), [1.0, 0.0]);
        let stereo = Disparity {
            baseline: 0.5,
            fx: 100.0,
            doffs: 10.0,
        };
        let d = camera(DepthKind::Disparity, 1.0, Some(stereo));
        assert_eq!(d.convert(&[10.0, f32::INFINITY], 2, None).unwrap(), [2.5, 0.0]);
        // NaN: no measurement in metric depth, an error in window depth.
        let linear = camera(DepthKind::Linear, 1.0, None);
        assert_eq!(linear.convert(&[1.0, f32::NAN], 2, None).unwrap(), [1.0, 0.0]);
        assert_eq!(d.convert(&[1.0, f32::NAN], 2, None).unwrap()[1], 0.0);
        let window = camera(DepthKind::Window, 1.0, None);
        let e = window.convert(&[0.5, f32::NAN], 2, None).unwrap_err();
        assert_eq!(e.to_string(), "window depth at pixel (1, 0) is NaN");
        let e = camera(DepthKind::Distance, 1.0, None)
            .convert(&[-2.0], 1, None)
            .unwrap_err();
        assert_eq!(e.to_string(), "distance depth at pixel (0, 0) is negative: -2");
        let e = d.convert(&[1.0, 1.0, -3.0], 2, None).unwrap_err();
        assert_eq!(e.to_string(), "disparity at pixel (0, 1) is negative: -3");
        let e = d.convert(&[-10.0], 1, None);
        assert!(e.is_err());
        let behind = camera(
            DepthKind::Disparity,
            1.0,
            Some(Disparity {
                doffs: -20.0,
                ..stereo
            }),
        );
        let e = behind.convert(&[10.0], 1, None).unwrap_err();
        assert!(e.to_string().contains("disparity + doffs must be > 0"), "{e}");
        assert_eq!(
            window.convert(&[0.5, 0.5], 2, Some(&[false, true])).unwrap(),
            [1.0, 0.5]
        );
        assert!(window.convert(&[0.5, 0.5], 2, Some(&[true])).is_err());
    }

    #[test]
    fn steps_follow_the_kind() {
        let window = camera(DepthKind::Window, 1.0, None);
        assert_eq!(window.step(StepChoice::Auto, &[0.5]).unwrap(), None);
        let e = window.step(StepChoice::Step(1.0), &[0.5]).unwrap_err();
        assert_eq!(
            e.message(Spelling::Flags),
            "--depth-step applies to linear, distance and disparity depth, not window depth"
        );
        let linear = camera(DepthKind::Linear, 0.001, None);
        let raw: Vec<f32> = (1000..1100).map(|v| v as f32).collect();
        let s = linear.step(StepChoice::Auto, &raw).unwrap().unwrap();
        assert_eq!((s.raw, s.found), (1.0, true));
        assert_eq!(s.step, DepthStep::Linear { metres: 0.001 });
        assert_eq!(linear.step(StepChoice::None, &raw).unwrap(), None);
        assert_eq!("0.25".parse::<StepChoice>().unwrap(), StepChoice::Step(0.25));
        assert!("-1".parse::<StepChoice>().is_err());
    }
}
