//! `cassie_control.Controller`: the running controller of `crates/controller`.

use controller::{ControllerSettings, DEFAULT_SETTINGS, TickRecord};
use dynamics::Cassie;
use numpy::{PyArray1, PyArray2, PyReadonlyArrayDyn};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{ModelError, SettingsError, vec_of};

/// The running controller: `step(t, q, v, command)` → motor torques (10,), motor order.
#[pyclass(module = "cassie_control", unsendable)]
pub struct Controller {
    inner: controller::Controller,
    log: Option<mcap_log::Logger<TickRecord>>,
    live: Option<mcap_log::Logger<TickRecord>>,
    last_rejection: Option<String>,
}

fn status_name(s: osc::QpStatus) -> &'static str {
    match s {
        osc::QpStatus::Solved => "solved",
        osc::QpStatus::AlmostSolved => "almost_solved",
        osc::QpStatus::MaxIterations => "max_iterations",
        osc::QpStatus::Infeasible => "infeasible",
        osc::QpStatus::NumericalError => "numerical_error",
        osc::QpStatus::NanInput => "nan_input",
    }
}

#[pymethods]
impl Controller {
    /// `settings`: TOML text (defaults: the shipped `config/controller.toml`); `settings_path`:
    /// a TOML file instead. Raises `SettingsError` naming what is wrong.
    #[new]
    #[pyo3(signature = (settings=None, settings_path=None))]
    fn new(settings: Option<&str>, settings_path: Option<std::path::PathBuf>) -> PyResult<Self> {
        let s = match (settings, settings_path) {
            (Some(_), Some(_)) => return Err(SettingsError::new_err("give settings or settings_path, not both")),
            (Some(text), None) => ControllerSettings::from_toml_str(text),
            (None, Some(p)) => ControllerSettings::from_file(&p),
            (None, None) => ControllerSettings::from_toml_str(DEFAULT_SETTINGS),
        }
        .map_err(|e| SettingsError::new_err(e.to_string()))?;
        let cassie = Cassie::shipped().map_err(|e| ModelError::new_err(e.to_string()))?;
        let inner = controller::Controller::new(cassie, s).map_err(|e| SettingsError::new_err(e.to_string()))?;
        Ok(Controller { inner, log: None, live: None, last_rejection: None })
    }

    /// The shipped default settings (TOML text).
    #[staticmethod]
    fn default_settings() -> &'static str {
        DEFAULT_SETTINGS
    }

    /// Motor names in torque order.
    #[getter]
    fn motor_names(&self) -> Vec<String> {
        self.inner.cassie().motors.iter().map(|m| m.name.clone()).collect()
    }

    /// Velocity index of each motor's joint (into v; q index is +1).
    #[getter]
    fn motor_v_indices(&self) -> Vec<usize> {
        self.inner.cassie().motors.iter().map(|m| m.v_index).collect()
    }

    /// Objective names in record order.
    #[getter]
    fn objective_names(&self) -> Vec<String> {
        self.inner.osc().objectives().iter().map(|o| o.name.clone()).collect()
    }

    /// One tick: returns the torques (10,) and leaves the tick's record for `record()`.
    #[pyo3(signature = (t, q, v, command=(0.0, 0.0, 0.0), contacts=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: PyReadonlyArrayDyn<'py, f64>,
        v: PyReadonlyArrayDyn<'py, f64>,
        command: (f64, f64, f64),
        contacts: Option<(bool, bool)>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vec_of("q", &q, 23)?;
        let v = vec_of("v", &v, 22)?;
        let cmd = fsm::Command { vx: command.0, vy: command.1, yaw_rate: command.2 };
        let (u, info) = self.inner.step(t, &q, &v, cmd, contacts.map(|(l, r)| [l, r]));
        self.last_rejection = info.command_rejection.map(|r| r.to_string());
        let t_ns = if t.is_finite() && t >= 0.0 { (t * 1e9) as u64 } else { 0 };
        for log in self.log.iter().chain(self.live.iter()) {
            log.log(t_ns, self.inner.record());
        }
        Ok(PyArray1::from_slice(py, &u))
    }

    /// Starts writing every tick's record to an MCAP file from a writer thread (the tick only
    /// copies into a preallocated queue): `/controller/tick` (JSON) and Foxglove's 3D channels
    /// `/tf`, `/controller/scene`, `/robot_description`, the URDF attached (crate `viz`).
    fn open_log(&mut self, path: std::path::PathBuf) -> PyResult<()> {
        if self.log.is_some() {
            return Err(SettingsError::new_err("a log is already open; close_log() first"));
        }
        let encoder = viz::TickEncoder::new().map_err(|e| ModelError::new_err(e.to_string()))?;
        let logger = mcap_log::Logger::with_encoder(Some(&path), mcap_log::LoggerSettings::default(), None, encoder)
            .map_err(|e| SettingsError::new_err(format!("cannot open log {}: {e}", path.display())))?;
        self.log = Some(logger);
        Ok(())
    }

    /// Serves the log's channels live over Foxglove's WebSocket protocol on 127.0.0.1:`port`
    /// (0: any free port), `rate_hz` messages per second and channel; returns the port. The
    /// server runs on its own thread; the tick only copies into a preallocated queue.
    #[pyo3(signature = (port=8765, rate_hz=50.0))]
    fn open_live(&mut self, port: u16, rate_hz: f64) -> PyResult<u16> {
        if self.live.is_some() {
            return Err(SettingsError::new_err("a live server is already open; close_live() first"));
        }
        let settings = viz::LiveSettings { port, rate_hz, ..viz::LiveSettings::default() };
        let tap = viz::LiveTap::start(settings, None).map_err(|e| SettingsError::new_err(e.to_string()))?;
        let port = tap.port();
        let encoder = viz::TickEncoder::new().map_err(|e| ModelError::new_err(e.to_string()))?;
        let logger = mcap_log::Logger::with_encoder(None, mcap_log::LoggerSettings::default(), Some(Box::new(tap)), encoder)
            .map_err(|e| SettingsError::new_err(format!("live server: {e}")))?;
        self.live = Some(logger);
        Ok(port)
    }

    /// Stops the live server (after sending what is queued).
    fn close_live(&mut self) -> PyResult<()> {
        if let Some(live) = self.live.take() {
            live.finish().map_err(|e| SettingsError::new_err(format!("live server: {e}")))?;
        }
        Ok(())
    }

    /// Finishes the log; returns {"written": n, "dropped": n}.
    fn close_log<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        if let Some(log) = self.log.take() {
            let stats = log.finish().map_err(|e| SettingsError::new_err(format!("finishing the log: {e}")))?;
            d.set_item("written", stats.written)?;
            d.set_item("dropped", stats.dropped)?;
        }
        Ok(d)
    }

    /// The last tick's record as a dict of numbers and numpy arrays.
    fn record<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        record_dict(py, self.inner.record(), self.inner.osc())
    }

    /// The last tick's OSC input, for replaying it (e.g. the OSC benchmark's recorded states):
    /// q, v, mode (0 LS, 1 LF, 2 RS, 3 RF), alpha, impact_foot (−1 none) and the references,
    /// one row per objective: y (3), ẏ (3), ÿ (3), orientation quaternion (w, x, y, z),
    /// weight scale, gain scale.
    fn osc_input<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = self.inner.record();
        let d = PyDict::new(py);
        d.set_item("q", r.q.to_vec())?;
        d.set_item("v", r.v.to_vec())?;
        d.set_item("mode", r.mode)?;
        d.set_item("alpha", r.alpha)?;
        d.set_item("impact_foot", r.impact_foot)?;
        let refs: Vec<Vec<f64>> = self
            .inner
            .references()
            .iter()
            .map(|x| {
                let o = x.orientation.quaternion();
                let mut row: Vec<f64> = x.y.iter().chain(x.ydot.iter()).chain(x.yddot.iter()).copied().collect();
                row.extend_from_slice(&[o.w, o.i, o.j, o.k, x.weight_scale, x.gain_scale]);
                row
            })
            .collect();
        d.set_item("references", refs)?;
        Ok(d)
    }

    /// Status of the last QP: "solved", "almost_solved", "max_iterations", "infeasible",
    /// "numerical_error" or "nan_input".
    fn last_status(&self) -> &'static str {
        let r = self.inner.record();
        [
            osc::QpStatus::Solved,
            osc::QpStatus::AlmostSolved,
            osc::QpStatus::MaxIterations,
            osc::QpStatus::Infeasible,
            osc::QpStatus::NumericalError,
            osc::QpStatus::NanInput,
        ]
        .get(r.qp_status as usize)
        .map_or("nan_input", |s| status_name(*s))
    }

    /// Ask the controller to run: from standing it shifts its weight, then starts the gait
    /// (takes effect at the next step).
    fn request_run(&mut self) {
        self.inner.request(fsm::GaitRequest::Run);
    }

    /// Ask the controller to stop running and stand (from any speed).
    fn request_stand(&mut self) {
        self.inner.request(fsm::GaitRequest::Stand);
    }

    /// What the robot is doing: "standing", "starting", "running", "stopping" or "settling".
    #[getter]
    fn activity(&self) -> &'static str {
        self.inner.activity().as_str()
    }

    /// Why the last step's velocity command was refused (None: accepted). A refused command is
    /// not used: the gait goes on toward the last accepted one.
    #[getter]
    fn command_rejection(&self) -> Option<String> {
        self.last_rejection.clone()
    }

    /// Starts the gait anew at the next step.
    fn reset(&mut self) -> PyResult<()> {
        self.inner.reset().map_err(|e| SettingsError::new_err(e.to_string()))
    }
}

fn record_dict<'py>(py: Python<'py>, r: &TickRecord, osc: &osc::Osc) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("t", r.t)?;
    d.set_item("q", PyArray1::from_slice(py, &r.q))?;
    d.set_item("v", PyArray1::from_slice(py, &r.v))?;
    d.set_item("command", PyArray1::from_slice(py, &r.command))?;
    d.set_item("mode", r.mode)?;
    d.set_item("activity", r.activity)?;
    d.set_item("ramp", r.ramp)?;
    d.set_item("speed_correction", PyArray1::from_slice(py, &r.speed_correction))?;
    d.set_item("footstep_offset", PyArray1::from_slice(py, &r.footstep_offset))?;
    d.set_item("toe_offset", PyArray1::from_slice(py, &r.toe_offset))?;
    d.set_item("alpha", r.alpha)?;
    d.set_item("impact_foot", r.impact_foot)?;
    d.set_item("u", PyArray1::from_slice(py, &r.u))?;
    d.set_item("qp_status", r.qp_status)?;
    d.set_item("command_kind", r.command_kind)?;
    d.set_item("iterations", r.iterations)?;
    d.set_item("qp_path", r.qp_path)?;
    d.set_item("solve_time", r.solve_time)?;
    d.set_item("contact_wait", (r.contact_wait[0], r.contact_wait[1]))?;
    let objs = PyDict::new(py);
    for (o, rec) in osc.objectives().iter().zip(r.objectives.iter()) {
        let e = PyDict::new(py);
        e.set_item("active", rec.active)?;
        let rows = vec![
            rec.y_des.to_vec(),
            rec.error.to_vec(),
            rec.ydot.to_vec(),
            rec.ydot_des.to_vec(),
            rec.feedback_raw.to_vec(),
            rec.feedback_projected.to_vec(),
            rec.yddot_cmd.to_vec(),
        ];
        let arr = PyArray2::from_vec2(py, &rows).map_err(|e| SettingsError::new_err(e.to_string()))?;
        e.set_item("values", arr)?;
        objs.set_item(&o.name, e)?;
    }
    d.set_item("objectives", objs)?;
    d.set_item("objective_fields", vec!["y_des", "error", "ydot", "ydot_des", "feedback_raw", "feedback_projected", "yddot_cmd"])?;
    Ok(d)
}

/// Adds this module's classes and functions to `cassie_control._native`.
pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Controller>()?;
    Ok(())
}
