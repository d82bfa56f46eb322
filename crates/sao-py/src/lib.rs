//! `import sao`: Scalable Ambient Obscurance on numpy depth maps.
//!
//! A thin layer over the `sao` crate (the passes) and `sao_scene` (the depth-file codecs
//! and [`sao_scene::depth_input`], which turns a camera description and a file's values into
//! what `sao` reads, the same code `sao ao` runs). Everything here is argument handling:
//! numpy arrays in and out, keyword arguments into settings (`options`), and errors into
//! Python's exceptions. The GIL is released while a frame runs.
//!
//! The Python API is documented in `sao.pyi` beside this crate (the stub editors read).

mod arrays;
mod options;

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::PyArray2;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;
use sao_scene::depth_input::{CameraSpec, DepthCamera, Holes, Spelling, StepChoice};
use sao_scene::formats::{self, DepthMap, FormatError, Limits, PngDepth, WriteOptions};

use crate::options::{Kwargs, CAMERA_KEYS, INPUT_KEYS, SETTINGS_KEYS};

/// A library error as `ValueError`: the input or the settings are at fault.
fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// A file error as `OSError` (`FileNotFoundError` for a missing file), naming the file.
fn file_error(what: &str, path: &std::path::Path, e: FormatError) -> PyErr {
    let message = format!("{what} {}: {e}", path.display());
    match e {
        FormatError::Io(io) if io.kind() == std::io::ErrorKind::NotFound => {
            PyFileNotFoundError::new_err(message)
        }
        _ => PyOSError::new_err(message),
    }
}

/// One frame's camera and input options, taken from keyword arguments.
struct Input {
    camera: CameraSpec,
    step: StepChoice,
    holes: Holes,
    mask: Option<Vec<bool>>,
}

impl Input {
    fn take(kw: &mut Kwargs<'_>, shape: (usize, usize)) -> PyResult<Input> {
        let camera = options::camera(kw)?;
        let step = options::depth_step(kw)?;
        let holes = match kw.string("holes")? {
            None => Holes::Background,
            Some(h) => h
                .parse::<Holes>()
                .map_err(|e| PyValueError::new_err(format!("holes: {e}")))?,
        };
        let mask = match kw.take("mask") {
            None => None,
            Some(m) => Some(arrays::mask(&m, shape)?),
        };
        Ok(Input {
            camera,
            step,
            holes,
            mask,
        })
    }

    /// A `UserWarning` where the values look like another unit or Z convention than they are
    /// read as: millimetres read as metres, reversed-Z read as standard (`CameraSpec::value_warning`).
    fn warn_values(&self, py: Python<'_>, raw: &[f32]) -> PyResult<()> {
        if let Some(w) = self.camera.value_warning(raw, Spelling::Keys) {
            py.import("warnings")?.call_method1("warn", (w,))?;
        }
        Ok(())
    }
}

/// The visibility of depth `raw` (row-major, `width`×`height`, the file's values) as `sao
/// ao` computes it: `sao_scene::depth_input`'s preparation, then the passes.
fn frame(sao: &mut sao::Sao, raw: &[f32], width: usize, height: usize, input: &Input) -> PyResult<Vec<f32>> {
    let camera: DepthCamera = input.camera.resolve(width, height).map_err(value_error)?;
    let prepared = camera
        .prepare(
            raw,
            (width, height),
            input.mask.as_deref(),
            input.step,
            input.holes,
        )
        .map_err(value_error)?;
    let image =
        sao::DepthImage::new(&prepared.values, width, height, prepared.format).map_err(value_error)?;
    let mut visibility = sao
        .compute(&image, &camera.projection)
        .map_err(value_error)?
        .to_vec();
    prepared.finish(&mut visibility);
    Ok(visibility)
}

/// A reusable SAO context: `Sao(**settings)`, then `.compute(depth, **camera)` per frame.
#[pyclass(name = "Sao", module = "sao", frozen)]
struct PySao {
    inner: Mutex<sao::Sao>,
}

impl PySao {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, sao::Sao>> {
        self.inner
            .lock()
            .map_err(|_| PyRuntimeError::new_err("a frame on this context panicked; make a new Sao"))
    }
}

#[pymethods]
impl PySao {
    #[new]
    #[pyo3(signature = (**settings))]
    fn new(settings: Option<&Bound<'_, PyDict>>) -> PyResult<PySao> {
        let mut kw = Kwargs::new("Sao", settings)?;
        let s = options::settings(&mut kw)?;
        kw.finish()?;
        let sao = sao::Sao::new(s).map_err(|e| options::settings_error(&e))?;
        Ok(PySao {
            inner: Mutex::new(sao),
        })
    }

    /// Visibility of `depth` (H×W), float32, 1 = unoccluded.
    #[pyo3(signature = (depth, **camera))]
    fn compute<'py>(
        &self,
        py: Python<'py>,
        depth: &Bound<'py, PyAny>,
        camera: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let depth = arrays::depth(depth)?;
        let (height, width) = arrays::shape(&depth);
        let mut kw = Kwargs::new("compute", camera)?;
        let input = Input::take(&mut kw, (height, width))?;
        kw.finish()?;
        let raw = depth.as_slice()?;
        input.warn_values(py, raw)?;
        let visibility = py.detach(|| frame(&mut *self.lock()?, raw, width, height, &input))?;
        arrays::image(py, visibility, width, height)
    }

    /// Per-pass wall-clock times of the last frame, milliseconds.
    fn timings<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let t = self.lock()?.timings();
        let d = PyDict::new(py);
        for (name, time) in [
            ("csz", t.csz),
            ("pyramid", t.pyramid),
            ("obscurance", t.obscurance),
            ("blur_h", t.blur_h),
            ("blur_v", t.blur_v),
            ("upsample", t.upsample),
            ("temporal", t.temporal),
            ("condition", t.condition),
            ("total", t.total()),
        ] {
            d.set_item(name, time.as_secs_f64() * 1e3)?;
        }
        Ok(d)
    }

    /// Camera-space z of the last frame (metres, negative in front of the camera), H×W.
    fn csz<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let sao = self.lock()?;
        let (w, h) = sao.size();
        arrays::image(py, sao.z().to_vec(), w, h)
    }

    /// The obscurance pass's 8-bit visibility before the blurs, at the working size.
    fn raw_visibility<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let sao = self.lock()?;
        let (w, h) = sao.working_size();
        arrays::image(py, sao.raw_visibility().to_vec(), w, h)
    }

    /// The blur's packed 16-bit depth keys (65535: background), at the working size.
    fn keys<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u16>>> {
        let sao = self.lock()?;
        let (w, h) = sao.working_size();
        arrays::image(py, sao.keys().to_vec(), w, h)
    }

    /// 8-bit visibility after the horizontal blur, at the working size.
    fn blurred_h<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let sao = self.lock()?;
        let (w, h) = sao.working_size();
        arrays::image(py, sao.blurred_h().to_vec(), w, h)
    }

    /// The last frame's visibility, float32 H×W (what `compute` returned).
    fn visibility<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f32>>> {
        let sao = self.lock()?;
        let (w, h) = sao.size();
        arrays::image(py, sao.visibility().to_vec(), w, h)
    }

    /// The last frame's visibility as 8-bit, round(255·v).
    fn visibility_u8<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<u8>>> {
        let sao = self.lock()?;
        let (w, h) = sao.size();
        arrays::image(py, sao.visibility_u8().to_vec(), w, h)
    }

    /// The instruction set the passes run on (`sao::IsaKind::name`).
    #[getter]
    fn isa(&self) -> PyResult<String> {
        Ok(self.lock()?.isa().name().to_string())
    }

    fn __repr__(&self) -> PyResult<String> {
        let sao = self.lock()?;
        let s = sao.settings();
        Ok(format!(
            "sao.Sao(radius={}, samples={}, isa={:?})",
            s.radius,
            s.samples,
            sao.isa().name()
        ))
    }
}

/// Visibility of `depth` (H×W): settings, camera and input keywords in one call.
#[pyfunction]
#[pyo3(signature = (depth, **kwargs))]
fn ao<'py>(
    py: Python<'py>,
    depth: &Bound<'py, PyAny>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let depth = arrays::depth(depth)?;
    let (height, width) = arrays::shape(&depth);
    let mut kw = Kwargs::new("ao", kwargs)?;
    let settings = options::settings(&mut kw)?;
    let input = Input::take(&mut kw, (height, width))?;
    kw.finish()?;
    let raw = depth.as_slice()?;
    input.warn_values(py, raw)?;
    let visibility = py.detach(|| {
        let mut sao = sao::Sao::new(settings).map_err(|e| options::settings_error(&e))?;
        frame(&mut sao, raw, width, height, &input)
    })?;
    arrays::image(py, visibility, width, height)
}

/// The decoders' size limits, or none (`no_limits=True`).
fn limits(no_limits: bool) -> Limits {
    if no_limits {
        Limits::no_limits()
    } else {
        Limits::default()
    }
}

/// Reads a depth map (.exr, .pfm, 16-bit .png, .npy) as float32 H×W, the file's values.
#[pyfunction]
#[pyo3(signature = (path, *, no_limits = false))]
fn read_depth<'py>(py: Python<'py>, path: PathBuf, no_limits: bool) -> PyResult<Bound<'py, PyArray2<f32>>> {
    let limits = limits(no_limits);
    let map = py
        .detach(|| formats::read(&path, &limits))
        .map_err(|e| file_error("reading depth map", &path, e))?;
    arrays::image(py, map.data, map.width, map.height)
}

/// Reads an 8- or 16-bit PNG mask as a bool H×W array: true where non-zero.
#[pyfunction]
#[pyo3(signature = (path, *, no_limits = false))]
fn read_mask<'py>(py: Python<'py>, path: PathBuf, no_limits: bool) -> PyResult<Bound<'py, PyArray2<bool>>> {
    let limits = limits(no_limits);
    let mask = py
        .detach(|| formats::read_mask(&path, &limits))
        .map_err(|e| file_error("reading mask", &path, e))?;
    arrays::image(py, mask.keep, mask.width, mask.height)
}

/// Writes a visibility image (format by extension), atomically.
#[pyfunction]
#[pyo3(signature = (path, visibility, *, png16 = false))]
fn write_visibility(
    py: Python<'_>,
    path: PathBuf,
    visibility: &Bound<'_, PyAny>,
    png16: bool,
) -> PyResult<()> {
    let array = arrays::depth(visibility)
        .map_err(|e| PyValueError::new_err(e.to_string().replacen("depth", "visibility", 1)))?;
    let (height, width) = arrays::shape(&array);
    let map = DepthMap::new(width, height, array.as_slice()?.to_vec()).map_err(value_error)?;
    let options = WriteOptions {
        png_depth: if png16 { PngDepth::Sixteen } else { PngDepth::Eight },
        exr_channel: "Y".into(),
    };
    py.detach(|| formats::write(&path, &map, &options))
        .map_err(|e| match e {
            FormatError::UnknownExtension(_) => value_error(format!("{}: {e}", path.display())),
            e => file_error("writing", &path, e),
        })
}

/// A camera JSON file as keyword arguments for `ao` / `Sao.compute`.
#[pyfunction]
fn read_camera<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let text = std::fs::read_to_string(&path)
        .map_err(|e| file_error("reading camera", &path, FormatError::Io(e)))?;
    let (spec, warnings) = CameraSpec::from_json_with_warnings(&text)
        .map_err(|e| value_error(format!("reading camera {}: {e}", path.display())))?;
    if !warnings.is_empty() {
        let warn = py.import("warnings")?;
        for w in warnings {
            warn.call_method1("warn", (format!("{}: {w}", path.display()),))?;
        }
    }
    options::camera_kwargs(py, &spec)
}

/// A Middlebury `calib.txt` as keyword arguments (intrinsics, disparity, baseline, doffs,
/// and the size they are for where it says).
#[pyfunction]
fn read_calib<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyDict>> {
    let text = std::fs::read_to_string(&path)
        .map_err(|e| file_error("reading calibration", &path, FormatError::Io(e)))?;
    let spec = CameraSpec::from_calib(&text)
        .map_err(|e| value_error(format!("reading calibration {}: {e}", path.display())))?;
    options::camera_kwargs(py, &spec)
}

/// The module.
#[pymodule]
#[pyo3(name = "sao")]
fn sao_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySao>()?;
    m.add_function(wrap_pyfunction!(ao, m)?)?;
    m.add_function(wrap_pyfunction!(read_depth, m)?)?;
    m.add_function(wrap_pyfunction!(read_mask, m)?)?;
    m.add_function(wrap_pyfunction!(write_visibility, m)?)?;
    m.add_function(wrap_pyfunction!(read_camera, m)?)?;
    m.add_function(wrap_pyfunction!(read_calib, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("SETTINGS_KEYWORDS", SETTINGS_KEYS.to_vec())?;
    m.add("CAMERA_KEYWORDS", CAMERA_KEYS.to_vec())?;
    m.add("INPUT_KEYWORDS", INPUT_KEYS.to_vec())?;
    Ok(())
}
