//! numpy arrays in and out.
//!
//! Depth comes in as any 2-D array of real numbers (float32 or float64, integers such as a
//! sensor's uint16, C- or F-ordered, any strides) and is read as float32, as the file codecs
//! read it: a C-contiguous float32 array is used where it lies, anything else is converted
//! by numpy into a new C-contiguous float32 array first.

use numpy::{Element, PyArray1, PyArray2, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

/// `array` as a C-contiguous float32 H×W array, or a `ValueError` that says what it is.
pub fn depth<'py>(array: &Bound<'py, PyAny>) -> PyResult<PyReadonlyArray2<'py, f32>> {
    if let Ok(a) = array.cast::<PyArray2<f32>>() {
        if a.is_c_contiguous() {
            return check_size(a.readonly());
        }
    }
    let numpy = array.py().import("numpy")?;
    let a = numpy.call_method1("asarray", (array,)).map_err(|e| {
        PyTypeError::new_err(format!(
            "depth must be a numpy array or nested sequence of numbers: {e}"
        ))
    })?;
    let ndim: usize = a.getattr("ndim")?.extract()?;
    let shape: Vec<usize> = a.getattr("shape")?.extract()?;
    if ndim != 2 {
        return Err(PyValueError::new_err(format!(
            "depth must be a 2-D array (height, width), got {ndim} dimensions {shape:?}"
        )));
    }
    let kind: String = a.getattr("dtype")?.getattr("kind")?.extract()?;
    if !matches!(kind.as_str(), "f" | "i" | "u") {
        let dtype = a.getattr("dtype")?.str()?.to_string();
        return Err(PyValueError::new_err(format!(
            "depth must hold real numbers (float or integer), got dtype {dtype}"
        )));
    }
    let converted = numpy.call_method1("ascontiguousarray", (a, "float32"))?;
    check_size(converted.cast_into::<PyArray2<f32>>()?.readonly())
}

fn check_size(a: PyReadonlyArray2<'_, f32>) -> PyResult<PyReadonlyArray2<'_, f32>> {
    let s = a.shape();
    if s[0] == 0 || s[1] == 0 {
        return Err(PyValueError::new_err(format!(
            "depth is empty: shape ({}, {})",
            s[0], s[1]
        )));
    }
    Ok(a)
}

/// `(height, width)` of a 2-D array.
pub fn shape(a: &PyReadonlyArray2<'_, f32>) -> (usize, usize) {
    let s = a.shape();
    (s[0], s[1])
}

/// A mask of `shape` (height, width): true where the value is non-zero.
pub fn mask(array: &Bound<'_, PyAny>, shape: (usize, usize)) -> PyResult<Vec<bool>> {
    let numpy = array.py().import("numpy")?;
    let a = numpy.call_method1("asarray", (array,))?;
    let got: Vec<usize> = a.getattr("shape")?.extract()?;
    if got != [shape.0, shape.1] {
        return Err(PyValueError::new_err(format!(
            "mask has shape {got:?} but depth has ({}, {})",
            shape.0, shape.1
        )));
    }
    let flat = numpy.call_method1("ascontiguousarray", (a.call_method1("__ne__", (0,))?, "bool"))?;
    let flat = flat.cast_into::<PyArray2<bool>>()?;
    Ok(flat.readonly().as_slice()?.to_vec())
}

/// A new `height`×`width` numpy array holding `data` (row-major).
pub fn image<T: Element>(
    py: Python<'_>,
    data: Vec<T>,
    width: usize,
    height: usize,
) -> PyResult<Bound<'_, PyArray2<T>>> {
    PyArray1::from_vec(py, data).reshape([height, width])
}
