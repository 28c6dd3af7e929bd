//! `cassie_control.Estimator`: the contact-aided InEKF of `crates/estimator`.

use pyo3::prelude::*;

/// Adds this module's classes and functions to `cassie_control._native`.
pub(crate) fn register(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
