//! `cassie_control.Estimator`: the state estimator of `crates/estimator` (contact-aided InEKF,
//! spring contact detection, leg kinematics), one `step` per 2 kHz sensor sample.

use estimator::{EstimatorSettings, SensorSample, StateEstimator};
use nalgebra::Vector3;
use numpy::{PyArray1, PyArray2, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{ModelError, SettingsError, ShapeError, vec_of};

/// The state estimator: `reset(q, v)`, `step(t, gyro, accel, joint_position, joint_velocity,
/// expected_contacts=None)` → dict(q (23,), v (22,), contacts (2,) bool, touchdown (2,) bool, status str),
/// `covariance()` → (21, 21). Coordinates as `Dynamics` (q = [pelvis xyz, quat wxyz, 16 joints],
/// v = [linear velocity world, angular velocity pelvis frame, 16 rates]); IMU in its own frame.
#[pyclass(module = "cassie_control")]
pub struct Estimator {
    inner: StateEstimator,
}

fn array<const N: usize>(name: &str, a: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<[f64; N]> {
    let v = vec_of(name, a, N)?;
    let mut out = [0.0; N];
    out.copy_from_slice(&v);
    Ok(out)
}

fn vec3(name: &str, a: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<Vector3<f64>> {
    Ok(Vector3::from(array::<3>(name, a)?))
}

#[pymethods]
impl Estimator {
    /// `settings_toml`: TOML text (`encoder_noise_std` at the top, the filter's fields under
    /// `[ekf]`, contact detection under `[ekf.contact]`); None = the defaults (controller-spec §5).
    /// Raises `SettingsError` naming what is wrong.
    #[new]
    #[pyo3(signature = (settings_toml=None))]
    fn new(settings_toml: Option<&str>) -> PyResult<Self> {
        let settings = match settings_toml {
            Some(text) => EstimatorSettings::from_toml_str(text).map_err(|e| SettingsError::new_err(e.to_string()))?,
            None => EstimatorSettings::default(),
        };
        let cassie = dynamics::Cassie::shipped().map_err(|e| ModelError::new_err(e.to_string()))?;
        let inner = StateEstimator::new(&cassie, settings).map_err(|e| SettingsError::new_err(e.to_string()))?;
        Ok(Estimator { inner })
    }

    /// Re-initialise at a known state: q (23,), v (22,) in the model's coordinates. Contacts are
    /// dropped, biases kept, covariance reset; the next `step` sets the time base. Raises
    /// `ShapeError` on a wrong shape, a non-finite value or a non-unit quaternion.
    fn reset(&mut self, q: PyReadonlyArrayDyn<'_, f64>, v: PyReadonlyArrayDyn<'_, f64>) -> PyResult<()> {
        let q = array::<23>("q", &q)?;
        let v = array::<22>("v", &v)?;
        let status = self.inner.reset(&q, &v);
        if status.is_ok() { Ok(()) } else { Err(ShapeError::new_err(format!("reset rejected: {}", status.as_str()))) }
    }

    /// One tick: time `t` (s), `gyro` (3,) rad/s and `accel` (3,) m/s² specific force in the IMU
    /// frame, `joint_position`/`joint_velocity` (16,) in model order, optional FSM
    /// `expected_contacts` (left, right). Bad values (NaN, bad dt) do not raise: they are reported
    /// in `status` ("ok", "initialized", "rejected_dt_too_large", …) and the output stays finite.
    #[pyo3(signature = (t, gyro, accel, joint_position, joint_velocity, expected_contacts=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        gyro: PyReadonlyArrayDyn<'py, f64>,
        accel: PyReadonlyArrayDyn<'py, f64>,
        joint_position: PyReadonlyArrayDyn<'py, f64>,
        joint_velocity: PyReadonlyArrayDyn<'py, f64>,
        expected_contacts: Option<(bool, bool)>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let sample = SensorSample {
            t,
            gyro: vec3("gyro", &gyro)?,
            accel: vec3("accel", &accel)?,
            joint_position: array::<16>("joint_position", &joint_position)?,
            joint_velocity: array::<16>("joint_velocity", &joint_velocity)?,
        };
        let out = self.inner.step(&sample, expected_contacts.map(|(l, r)| [l, r]));
        let d = PyDict::new(py);
        d.set_item("q", PyArray1::from_slice(py, &out.q))?;
        d.set_item("v", PyArray1::from_slice(py, &out.v))?;
        d.set_item("contacts", PyArray1::from_slice(py, &out.contacts))?;
        d.set_item("touchdown", PyArray1::from_slice(py, &out.touchdown))?;
        d.set_item("status", out.status.as_str())?;
        Ok(d)
    }

    /// The filter's error-state covariance (21, 21): order [rotation, velocity, position,
    /// left contact, right contact, gyro bias, accel bias] (right-invariant error, world frame);
    /// rows and columns of a foot not in contact are zero.
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let p = self.inner.covariance();
        let rows: Vec<Vec<f64>> = (0..p.nrows()).map(|r| (0..p.ncols()).map(|c| p[(r, c)]).collect()).collect();
        PyArray2::from_vec2(py, &rows).map_err(|e| ShapeError::new_err(e.to_string()))
    }

    /// Estimated (gyro bias (3,) rad/s, accel bias (3,) m/s²), IMU frame.
    fn biases<'py>(&self, py: Python<'py>) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let s = self.inner.imu_state();
        (PyArray1::from_slice(py, s.gyro_bias.as_slice()), PyArray1::from_slice(py, s.accel_bias.as_slice()))
    }
}

/// Adds this module's classes and functions to `cassie_control._native`.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Estimator>()?;
    Ok(())
}
