//! Python bindings of cassie-control: the `cassie_control._native` extension module.
//!
//! Names mirror the Rust API one to one. Arrays are numpy `float64` in and out; wrong shapes and
//! unknown names raise exceptions rooted in `cassie_control.CassieControlError`. For offline use
//! (experiments, tests); Python is never inside the robot's control loop.

mod controller_py;
mod dynamics_py;
mod errors;
mod estimator_py;
mod io_py;
mod osc_py;

use pyo3::prelude::*;

use errors::{CassieControlError, ModelError, SettingsError, ShapeError, UnknownNameError};

/// The `cassie_control._native` module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<dynamics_py::Dynamics>()?;
    controller_py::register(m)?;
    estimator_py::register(m)?;
    io_py::register(m)?;
    osc_py::register(m)?;
    m.add("CassieControlError", m.py().get_type::<CassieControlError>())?;
    m.add("ShapeError", m.py().get_type::<ShapeError>())?;
    m.add("UnknownNameError", m.py().get_type::<UnknownNameError>())?;
    m.add("ModelError", m.py().get_type::<ModelError>())?;
    m.add("SettingsError", m.py().get_type::<SettingsError>())?;
    Ok(())
}
