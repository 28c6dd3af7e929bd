//! `cassie_control.Controller`: the running controller of `crates/controller`.

use pyo3::prelude::*;

/// Adds this module's classes and functions to `cassie_control._native`.
pub(crate) fn register(_m: &Bound<'_, PyModule>) -> PyResult<()> {
    Ok(())
}
