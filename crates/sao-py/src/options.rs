//! Keyword arguments into the library's settings and camera description.
//!
//! The names are the camera JSON's keys and `sao::Settings`' fields as `sao ao` spells its
//! flags (`blur_radius` for `--blur-radius`); `depth_kind` is the JSON's `depth`. The checks
//! are the library's ([`sao::Settings::validate`], [`CameraSpec::resolve`]), so a keyword
//! and a flag fail the same way.

use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};
use sao_scene::depth_input::{CameraSpec, Clip, DepthKind, Model, StepChoice};

/// Which keywords belong to which group.
pub const SETTINGS_KEYS: [&str; 14] = [
    "preset",
    "radius",
    "samples",
    "falloff",
    "bias",
    "intensity",
    "blur_radius",
    "blur_stride",
    "sharpness",
    "key_far",
    "guard_band",
    "mip",
    "quad_filter",
    "half_res",
];

/// Keywords that describe the camera and what the depth values are.
pub const CAMERA_KEYS: [&str; 12] = [
    "fovy",
    "intrinsics",
    "ortho_height",
    "matrix",
    "clip",
    "near",
    "far",
    "depth_kind",
    "depth_scale",
    "baseline",
    "doffs",
    "camera_size",
];

/// Keywords about one input: its mask, its quantisation and its holes.
pub const INPUT_KEYS: [&str; 3] = ["mask", "depth_step", "holes"];

/// A function's keyword arguments, taken one by one; `None` values count as not given.
pub struct Kwargs<'py> {
    function: &'static str,
    items: Vec<(String, Bound<'py, PyAny>)>,
}

impl<'py> Kwargs<'py> {
    /// The keywords of `function` (for messages), minus those set to `None`.
    pub fn new(function: &'static str, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Kwargs<'py>> {
        let mut items = Vec::new();
        if let Some(d) = kwargs {
            for (k, v) in d.iter() {
                let key: String = k.extract()?;
                if !v.is_none() {
                    items.push((key, v));
                }
            }
        }
        Ok(Kwargs { function, items })
    }

    /// Removes and returns `key`'s value.
    pub fn take(&mut self, key: &str) -> Option<Bound<'py, PyAny>> {
        let i = self.items.iter().position(|(k, _)| k == key)?;
        Some(self.items.remove(i).1)
    }

    fn typed<T: for<'a> FromPyObject<'a, 'py>>(&mut self, key: &str, what: &str) -> PyResult<Option<T>> {
        match self.take(key) {
            None => Ok(None),
            Some(v) => v.extract::<T>().map(Some).map_err(|_| {
                let type_name = v
                    .get_type()
                    .name()
                    .map(|n| n.to_string())
                    .unwrap_or_else(|_| "?".into());
                PyTypeError::new_err(format!("{key} must be {what}, got {type_name}"))
            }),
        }
    }

    /// A number.
    pub fn f64(&mut self, key: &str) -> PyResult<Option<f64>> {
        self.typed(key, "a number")
    }

    /// A whole number ≥ 0.
    pub fn u32(&mut self, key: &str) -> PyResult<Option<u32>> {
        match self.take(key) {
            None => Ok(None),
            Some(v) => {
                if v.is_instance_of::<pyo3::types::PyBool>() {
                    return Err(PyTypeError::new_err(format!(
                        "{key} must be a whole number, got bool"
                    )));
                }
                let n: i64 = v
                    .extract()
                    .map_err(|_| PyTypeError::new_err(format!("{key} must be a whole number")))?;
                u32::try_from(n)
                    .map(Some)
                    .map_err(|_| PyValueError::new_err(format!("{key} must be a whole number ≥ 0, got {n}")))
            }
        }
    }

    /// `True` or `False`.
    pub fn bool(&mut self, key: &str) -> PyResult<Option<bool>> {
        self.typed(key, "True or False")
    }

    /// A string.
    pub fn string(&mut self, key: &str) -> PyResult<Option<String>> {
        self.typed(key, "a string")
    }

    /// Refuses what is left, as Python refuses an unknown keyword.
    pub fn finish(self) -> PyResult<()> {
        match self.items.first() {
            None => Ok(()),
            Some((k, _)) => Err(PyTypeError::new_err(format!(
                "{}() got an unexpected keyword argument '{k}'",
                self.function
            ))),
        }
    }
}

/// `sao::Settings` from the settings keywords (the preset's values where not given).
pub fn settings(kw: &mut Kwargs<'_>) -> PyResult<sao::Settings> {
    let preset = match kw.string("preset")?.as_deref() {
        None | Some("pc") => sao::Preset::Pc,
        Some("console") => sao::Preset::Console,
        Some("high") => sao::Preset::High,
        Some("future") => sao::Preset::Future,
        Some("accurate") => sao::Preset::Accurate,
        Some(other) => {
            return Err(PyValueError::new_err(format!(
                "unknown preset {other:?} (expected console, pc, high, future or accurate)"
            )))
        }
    };
    let mut s = sao::Settings::from_preset(preset);
    let f32_of = |v: f64| v as f32;
    if let Some(v) = kw.f64("radius")? {
        s.radius = f32_of(v);
    }
    if let Some(v) = kw.f64("bias")? {
        s.bias = f32_of(v);
    }
    if let Some(v) = kw.f64("intensity")? {
        s.intensity = f32_of(v);
    }
    if let Some(v) = kw.u32("samples")? {
        s.samples = v;
    }
    if let Some(f) = kw.string("falloff")? {
        s.falloff = match f.to_ascii_lowercase().as_str() {
            "a" => sao::Falloff::A,
            "b" => sao::Falloff::B,
            "c" => sao::Falloff::C,
            "d" => sao::Falloff::D,
            _ => {
                return Err(PyValueError::new_err(format!(
                    "unknown falloff {f:?} (expected a, b, c or d)"
                )))
            }
        };
    }
    if let Some(v) = kw.u32("blur_radius")? {
        s.blur_radius = v;
    }
    if let Some(v) = kw.u32("blur_stride")? {
        s.blur_stride = v;
    }
    if let Some(v) = kw.f64("sharpness")? {
        s.sharpness = f32_of(v);
    }
    if let Some(v) = kw.f64("key_far")? {
        if !(v.is_finite() && v > 0.0) {
            return Err(PyValueError::new_err(format!(
                "key_far must be > 0 metres, got {v}"
            )));
        }
        s.key_far_z = -f32_of(v);
    }
    if let Some(v) = kw.u32("guard_band")? {
        s.guard_band = v;
    }
    if let Some(v) = kw.bool("mip")? {
        s.use_mip = v;
    }
    if let Some(v) = kw.bool("quad_filter")? {
        s.quad_filter = v;
    }
    if let Some(v) = kw.bool("half_res")? {
        s.half_resolution = v;
    }
    s.validate().map_err(|e| settings_error(&e))?;
    Ok(s)
}

/// A settings error naming the keyword ("blur_radius must be in 0..=6, got 9").
pub fn settings_error(e: &sao::SettingsError) -> PyErr {
    let message = match e.name {
        "key_far_z" => format!(
            "key_far must be > 0 metres, got {}",
            e.value.strip_prefix('-').unwrap_or(&e.value)
        ),
        name if SETTINGS_KEYS.contains(&name) => format!("{name} must be {}, got {}", e.requirement, e.value),
        _ => format!("invalid settings: {e}"),
    };
    PyValueError::new_err(message)
}

/// `n` numbers from a sequence or array.
fn numbers(key: &str, v: &Bound<'_, PyAny>, n: usize) -> PyResult<Vec<f64>> {
    let bad = || PyValueError::new_err(format!("{key} must be {n} numbers"));
    let numpy = v.py().import("numpy")?;
    let flat = numpy
        .call_method1("asarray", (v, "float64"))
        .map_err(|_| bad())?
        .call_method0("ravel")?;
    let values: Vec<f64> = flat.call_method0("tolist")?.extract().map_err(|_| bad())?;
    if values.len() != n {
        return Err(bad());
    }
    Ok(values)
}

/// The camera description from the camera keywords.
pub fn camera(kw: &mut Kwargs<'_>) -> PyResult<CameraSpec> {
    let mut models = Vec::new();
    if let Some(v) = kw.f64("fovy")? {
        models.push(Model::Fovy(v));
    }
    if let Some(v) = kw.take("intrinsics") {
        let k = numbers("intrinsics", &v, 4)?;
        models.push(Model::Intrinsics([k[0], k[1], k[2], k[3]]));
    }
    if let Some(v) = kw.f64("ortho_height")? {
        models.push(Model::Ortho(v));
    }
    let clip = match kw.string("clip")? {
        None => None,
        Some(c) => Some(c.parse::<Clip>().map_err(PyValueError::new_err)?),
    };
    if let Some(v) = kw.take("matrix") {
        let m = numbers("matrix", &v, 16).map_err(|_| PyValueError::new_err("matrix must be 4×4 numbers"))?;
        let rows = [0, 1, 2, 3].map(|r| [m[4 * r], m[4 * r + 1], m[4 * r + 2], m[4 * r + 3]]);
        models.push(Model::Matrix(rows, clip.unwrap_or_default()));
    } else if clip.is_some() {
        return Err(PyValueError::new_err("clip is only meaningful with matrix"));
    }
    if models.len() > 1 {
        return Err(PyValueError::new_err(
            "give only one of fovy, intrinsics, ortho_height, matrix",
        ));
    }
    let far = match kw.take("far") {
        None => None,
        Some(v) if v.is_instance_of::<PyString>() => {
            let s: String = v.extract()?;
            Some(
                sao_scene::depth_input::parse_far(&s)
                    .map_err(|e| PyValueError::new_err(format!("far: {e}")))?,
            )
        }
        Some(v) => Some(
            v.extract::<f64>()
                .map_err(|_| PyTypeError::new_err("far must be a number or \"inf\""))?,
        ),
    };
    let depth = match kw.string("depth_kind")? {
        None => None,
        Some(k) => Some(k.parse::<DepthKind>().map_err(PyValueError::new_err)?),
    };
    let size = match kw.take("camera_size") {
        None => None,
        Some(v) => {
            let bad = || PyValueError::new_err("camera_size must be (width, height), two whole numbers > 0");
            let wh = numbers("camera_size", &v, 2).map_err(|_| bad())?;
            if !wh
                .iter()
                .all(|&n| n >= 1.0 && n.fract() == 0.0 && n <= u32::MAX as f64)
            {
                return Err(bad());
            }
            Some([wh[0] as usize, wh[1] as usize])
        }
    };
    Ok(CameraSpec {
        model: models.pop(),
        near: kw.f64("near")?,
        far,
        depth,
        depth_scale: kw.f64("depth_scale")?,
        baseline: kw.f64("baseline")?,
        doffs: kw.f64("doffs")?,
        width: size.map(|s| s[0]),
        height: size.map(|s| s[1]),
    })
}

/// `depth_step`: `"auto"` (the default), `"none"` or a step > 0 in the input's units.
pub fn depth_step(kw: &mut Kwargs<'_>) -> PyResult<StepChoice> {
    match kw.take("depth_step") {
        None => Ok(StepChoice::Auto),
        Some(v) if v.is_instance_of::<PyString>() => {
            let s: String = v.extract()?;
            s.parse::<StepChoice>()
                .map_err(|e| PyValueError::new_err(format!("depth_step: {e}")))
        }
        Some(v) => {
            let step: f64 = v
                .extract()
                .map_err(|_| PyTypeError::new_err("depth_step must be \"auto\", \"none\" or a number"))?;
            if step.is_finite() && step > 0.0 {
                Ok(StepChoice::Step(step))
            } else {
                Err(PyValueError::new_err(format!(
                    "depth_step must be > 0, got {step}"
                )))
            }
        }
    }
}

/// A camera description as keyword arguments: what `read_camera` and `read_calib` return.
pub fn camera_kwargs<'py>(py: Python<'py>, spec: &CameraSpec) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match spec.model {
        Some(Model::Fovy(v)) => d.set_item("fovy", v)?,
        Some(Model::Intrinsics(k)) => d.set_item("intrinsics", k.to_vec())?,
        Some(Model::Ortho(v)) => d.set_item("ortho_height", v)?,
        Some(Model::Matrix(rows, clip)) => {
            d.set_item("matrix", rows.map(|r| r.to_vec()).to_vec())?;
            d.set_item(
                "clip",
                match clip {
                    Clip::ZeroToOne => "zero-to-one",
                    Clip::NegOneToOne => "neg-one-to-one",
                },
            )?;
        }
        None => {}
    }
    let numbers = [
        ("near", spec.near),
        ("far", spec.far),
        ("depth_scale", spec.depth_scale),
        ("baseline", spec.baseline),
        ("doffs", spec.doffs),
    ];
    for (k, v) in numbers {
        if let Some(v) = v {
            d.set_item(k, v)?;
        }
    }
    if let Some(k) = spec.depth {
        d.set_item("depth_kind", k.name())?;
    }
    if let (Some(w), Some(h)) = (spec.width, spec.height) {
        d.set_item("camera_size", (w, h))?;
    }
    Ok(d)
}
