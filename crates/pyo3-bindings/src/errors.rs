//! The exception tree and array helpers shared by every binding.

use nalgebra::DMatrix;
use numpy::{PyArray2, PyReadonlyArrayDyn};
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

create_exception!(cassie_control._native, CassieControlError, PyException, "Base class of every cassie_control error.");
create_exception!(cassie_control._native, ShapeError, CassieControlError, "An array has the wrong shape or holds NaN.");
create_exception!(cassie_control._native, UnknownNameError, CassieControlError, "A body, frame or joint name is not in the model.");
create_exception!(cassie_control._native, ModelError, CassieControlError, "A model file is malformed.");
create_exception!(cassie_control._native, SettingsError, CassieControlError, "A settings file or value is invalid.");

pub(crate) fn state_err(e: dynamics::StateError) -> PyErr {
    ShapeError::new_err(e.to_string())
}

pub(crate) fn vec_of(name: &str, a: &PyReadonlyArrayDyn<'_, f64>, n: usize) -> PyResult<Vec<f64>> {
    let view = a.as_array();
    if view.ndim() != 1 || view.len() != n {
        return Err(ShapeError::new_err(format!("{name} must have shape ({n},), got {:?}", view.shape())));
    }
    Ok(view.iter().copied().collect())
}

pub(crate) fn mat_to_py<'py>(py: Python<'py>, m: &DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    let rows: Vec<Vec<f64>> = (0..m.nrows()).map(|r| (0..m.ncols()).map(|c| m[(r, c)]).collect()).collect();
    // Shapes are consistent by construction.
    PyArray2::from_vec2(py, &rows).unwrap_or_else(|_| PyArray2::zeros(py, [m.nrows(), m.ncols()], false))
}
