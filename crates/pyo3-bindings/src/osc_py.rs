//! OSC problem export for independent-solver checks, and a standing-torque helper (`crates/osc`).
//!
//! - `osc_problem_data(seed, friction="pyramid")`: for a seed, the shipped model, the authors'
//!   running objectives, a perturbed standing state and references (as `crates/osc/tests/common`),
//!   one `Osc::update` per contact mode; returns, per mode, the exact data the solver saw and
//!   Clarabel's solution.
//! - `osc_standing_torques(q, friction="pyramid")`: double stance, zero velocity, references equal
//!   to the current outputs (zero tracking error): the QP's inputs.

use dynamics::{Cassie, Data};
use nalgebra::{UnitQuaternion, Vector3};
use numpy::{PyArray1, PyReadonlyArrayDyn};
use osc::cassie_objectives::{index, running_objectives};
use osc::clarabel::solver::SupportedConeT;
use osc::{FrictionModel, Osc, OscInput, OscSettings, Reference, Stance};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::{CassieControlError, ModelError, SettingsError, vec_of};

/// SplitMix64: a small reproducible generator (no `rand` dependency in the bindings).
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [lo, hi).
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

fn friction_of(name: &str) -> PyResult<FrictionModel> {
    match name {
        "pyramid" => Ok(FrictionModel::Pyramid),
        "cone" => Ok(FrictionModel::Cone),
        _ => Err(SettingsError::new_err(format!("friction must be \"pyramid\" or \"cone\", got {name:?}"))),
    }
}

fn build(friction: FrictionModel) -> PyResult<(Cassie, Osc, Data)> {
    build_with(friction, None, true)
}

fn build_with(friction: FrictionModel, tol: Option<f64>, screen_constraints: bool) -> PyResult<(Cassie, Osc, Data)> {
    let cassie = Cassie::shipped().map_err(|e| ModelError::new_err(e.to_string()))?;
    let objectives = running_objectives(&cassie).map_err(|e| SettingsError::new_err(e.to_string()))?;
    let mut settings = OscSettings { friction, screen_constraints, ..OscSettings::default() };
    if let Some(t) = tol {
        settings.tol_gap = t;
        settings.tol_feas = t;
    }
    let osc = Osc::new(&cassie, settings, objectives).map_err(|e| SettingsError::new_err(e.to_string()))?;
    let data = Data::new(&cassie.model);
    Ok((cassie, osc, data))
}

/// A perturbation of the stand keyframe (joint offsets ±0.1 rad, tilt ±0.1 rad, any heading,
/// velocities ±0.5) and references near the outputs, as in `crates/osc/tests/common`.
fn random_case(cassie: &Cassie, rng: &mut SplitMix) -> PyResult<(Vec<f64>, Vec<f64>, Vec<Reference>)> {
    let mut q = cassie.keyframe("stand").ok_or_else(|| ModelError::new_err("no `stand` keyframe"))?.to_vec();
    for k in 7..23 {
        q[k] += rng.uniform(-0.1, 0.1);
    }
    let tilt = UnitQuaternion::from_euler_angles(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-3.0, 3.0));
    q[3] = tilt.w;
    q[4] = tilt.i;
    q[5] = tilt.j;
    q[6] = tilt.k;
    let v = (0..22).map(|_| rng.uniform(-0.5, 0.5)).collect();
    let mut refs = osc::cassie_objectives::standing_references();
    for r in refs.iter_mut() {
        r.ydot = Vector3::new(rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2), rng.uniform(-0.2, 0.2));
    }
    Ok((q, v, refs))
}

fn stance_name(s: Stance) -> &'static str {
    match s {
        Stance::Flight => "flight",
        Stance::Left => "left",
        Stance::Right => "right",
        Stance::Double => "double",
    }
}

fn arr<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// The exact data of `stance`'s last solve and its solution, as a dict of numpy arrays.
fn export<'py>(py: Python<'py>, osc: &Osc, stance: Stance) -> PyResult<Bound<'py, PyDict>> {
    let (p, q, a, b, cones) = osc.problem_data(stance);
    let nx = q.len();
    let d = PyDict::new(py);
    d.set_item("stance", stance_name(stance))?;
    d.set_item("nx", nx)?;
    // P: dense upper-triangular pattern, CSC order (column c holds rows 0..=c).
    let mut p_indptr = vec![0usize];
    let mut p_indices = Vec::with_capacity(p.len());
    for c in 0..nx {
        p_indices.extend(0..=c);
        p_indptr.push(p_indices.len());
    }
    d.set_item("P_data", arr(py, p))?;
    d.set_item("P_indices", p_indices)?;
    d.set_item("P_indptr", p_indptr)?;
    d.set_item("q", arr(py, q))?;
    d.set_item("A_data", arr(py, &a.nzval))?;
    d.set_item("A_indices", a.rowval.clone())?;
    d.set_item("A_indptr", a.colptr.clone())?;
    d.set_item("A_shape", (a.m, a.n))?;
    d.set_item("b", arr(py, b))?;
    let cone_list = PyList::empty(py);
    for c in cones {
        let (kind, dim) = match c {
            SupportedConeT::ZeroConeT(n) => ("zero", *n),
            SupportedConeT::NonnegativeConeT(n) => ("nonnegative", *n),
            SupportedConeT::SecondOrderConeT(n) => ("second_order", *n),
            _ => return Err(CassieControlError::new_err("unexpected cone type in the OSC problem")),
        };
        cone_list.append((kind, dim))?;
    }
    d.set_item("cones", cone_list)?;
    // Clarabel's solution in the solver's variable y, the shift x̄ and x = y + x̄ = [u; λ_c].
    d.set_item("y", arr(py, osc.solver_primal(stance)))?;
    d.set_item("shift", arr(py, osc.qp_shift(stance)))?;
    d.set_item("x", arr(py, osc.qp_primal(stance)))?;
    Ok(d)
}

/// For `seed`: one `Osc::update` per contact mode (flight, left, right, double) on a perturbed
/// standing state, each returned as a dict: the exact problem data the solver saw (`P_data`,
/// `P_indices`, `P_indptr`: P's upper triangle, CSC, dense upper pattern; `q`; `A_data`,
/// `A_indices`, `A_indptr`, `A_shape`: A in CSC; `b`; `cones`: list of (kind, dim) with kind in
/// "zero", "nonnegative", "second_order", in row order; Clarabel's form A y + s = b, s ∈ cones,
/// cost ½yᵀPy + qᵀy), Clarabel's solution `y`, the shift `shift` and `x` = y + shift = [u; λ_c],
/// plus `status`, `iterations`, `u` (the command), `mode`, `alpha`, and `path` (how the QP was
/// solved: "unconstrained", "active_set", "without_input_limits", "full",
/// "without_input_limits_then_full").
/// `tol` overrides the shipped `tol_gap` and `tol_feas` (1e-7). `screen_constraints` (default
/// False, so that every problem reaches Clarabel and the data is what it solved) turns the
/// OSC's constraint screening on.
#[pyfunction]
#[pyo3(signature = (seed, friction = "pyramid", tol = None, screen_constraints = false))]
fn osc_problem_data<'py>(
    py: Python<'py>,
    seed: u64,
    friction: &str,
    tol: Option<f64>,
    screen_constraints: bool,
) -> PyResult<Bound<'py, PyList>> {
    let (cassie, mut osc, mut data) = build_with(friction_of(friction)?, tol, screen_constraints)?;
    let mut rng = SplitMix(seed);
    let out = PyList::empty(py);
    for (mode, stance, alpha, impact) in
        [(1, Stance::Flight, 0.5, Some(0)), (0, Stance::Left, 0.0, None), (2, Stance::Right, 1.0, Some(1)), (0, Stance::Double, 0.0, None)]
    {
        let (q, v, refs) = random_case(&cassie, &mut rng)?;
        let input = OscInput { q: &q, v: &v, mode, stance, references: &refs, alpha, impact_foot: impact, dt: 1e-3 };
        let res = osc.update(&cassie, &mut data, &input);
        let d = export(py, &osc, stance)?;
        d.set_item("status", format!("{:?}", res.status))?;
        d.set_item("iterations", res.iterations)?;
        d.set_item("path", osc.solve_path(stance).name())?;
        d.set_item("u", arr(py, res.u.as_slice()))?;
        d.set_item("mode", mode)?;
        d.set_item("alpha", alpha)?;
        out.append(d)?;
    }
    Ok(out)
}

/// References equal to the outputs at `q` (zero tracking error, zero desired velocity) for the
/// double-stance objectives: two probe updates (left and right stance masks) evaluate every
/// objective; with y_des = 0 the position error is −y.
fn standing_references(cassie: &Cassie, osc: &mut Osc, data: &mut Data, q: &[f64]) -> PyResult<Vec<Reference>> {
    let v = vec![0.0; 22];
    let mut refs = vec![Reference::default(); index::COUNT];
    let mut outputs = vec![None; index::COUNT];
    for mode in [0, 2] {
        let probe = OscInput { q, v: &v, mode, stance: Stance::Double, references: &refs, alpha: 0.0, impact_foot: None, dt: 1e-3 };
        if osc.update(cassie, data, &probe).status == osc::QpStatus::NanInput {
            return Err(crate::errors::ShapeError::new_err("q is not a valid configuration"));
        }
        for (i, rep) in osc.reports().iter().enumerate() {
            if rep.active && outputs[i].is_none() {
                outputs[i] = Some(-rep.eval.position_error);
            }
        }
    }
    let pelvis = cassie.model.body_index("pelvis").ok_or_else(|| ModelError::new_err("no pelvis body"))?;
    for (i, r) in refs.iter_mut().enumerate() {
        r.y = outputs[i].unwrap_or_else(Vector3::zeros);
        r.orientation = UnitQuaternion::from_matrix(&data.body_rotation[pelvis]);
    }
    osc.reset();
    Ok(refs)
}

/// Double stance at `q` (dim 23) and `v` (dim 22, our coordinates; default zero) with references equal to the current outputs
/// (zero tracking error, zero desired rates and accelerations; with v ≠ 0 the Kd terms damp it): `Osc::update` (FSM mode left
/// stance, so the right-foot objective is active too, asking for zero acceleration), repeated
/// until u_prev of the smoothing term equals the answer (a fixed point).
/// Returns a dict: `u` (joint-side motor torques, N·m, motor order = the MJCF's actuator order),
/// `motor_names`, `lambda_c` (12: left front, left rear, right front, right rear, x y z yaw frame),
/// `vdot` (22), `status`, `iterations`.
#[pyfunction]
#[pyo3(signature = (q, v = None, friction = "pyramid"))]
fn osc_standing_torques<'py>(
    py: Python<'py>,
    q: PyReadonlyArrayDyn<'py, f64>,
    v: Option<PyReadonlyArrayDyn<'py, f64>>,
    friction: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let q = vec_of("q", &q, 23)?;
    let v = match v {
        Some(v) => vec_of("v", &v, 22)?,
        None => vec![0.0; 22],
    };
    let (cassie, mut osc, mut data) = build(friction_of(friction)?)?;
    let refs = standing_references(&cassie, &mut osc, &mut data, &q)?;
    // Repeat until the smoothing term's u_prev is the QP's own answer (a fixed point), so the
    // result does not depend on the probes' inputs.
    let input = OscInput { q: &q, v: &v, mode: 0, stance: Stance::Double, references: &refs, alpha: 0.0, impact_foot: None, dt: 1e-3 };
    let mut res = osc.update(&cassie, &mut data, &input);
    for _ in 0..200 {
        let prev = res.u;
        res = osc.update(&cassie, &mut data, &input);
        if (res.u - prev).amax() < 1e-10 {
            break;
        }
    }
    let sol = osc.solution();
    let d = PyDict::new(py);
    d.set_item("u", arr(py, res.u.as_slice()))?;
    d.set_item("motor_names", cassie.motors.iter().map(|m| m.name.clone()).collect::<Vec<_>>())?;
    d.set_item("lambda_c", arr(py, sol.lambda_c.as_slice()))?;
    d.set_item("vdot", arr(py, sol.vdot.as_slice()))?;
    d.set_item("status", format!("{:?}", res.status))?;
    d.set_item("iterations", res.iterations)?;
    let max_err = osc.reports().iter().filter(|r| r.active).map(|r| r.eval.position_error.amax()).fold(0.0, f64::max);
    d.set_item("max_position_error", max_err)?;
    Ok(d)
}

/// Adds this module's classes and functions to `cassie_control._native`.
/// A standing controller: the OSC in double stance holding the outputs (pelvis pose relative to
/// the left toe, feet relative to the pelvis, toes, hip yaws) of a reference configuration, with
/// zero desired velocity. Stateful (one QP workspace); for the standing test in MuJoCo.
#[pyclass(module = "cassie_control", unsendable)]
pub struct OscStander {
    cassie: Cassie,
    osc: Osc,
    data: Data,
    refs: Vec<Reference>,
}

#[pymethods]
impl OscStander {
    /// Targets are the outputs at `q_ref` (23,).
    #[new]
    fn new(q_ref: PyReadonlyArrayDyn<'_, f64>) -> PyResult<Self> {
        let q = vec_of("q_ref", &q_ref, 23)?;
        let (cassie, mut osc, mut data) = build(FrictionModel::Pyramid)?;
        let refs = standing_references(&cassie, &mut osc, &mut data, &q)?;
        Ok(OscStander { cassie, osc, data, refs })
    }

    /// Motor torques (10,) for the state (q, v); raises if the QP did not solve.
    fn torques<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArrayDyn<'py, f64>,
        v: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vec_of("q", &q, 23)?;
        let v = vec_of("v", &v, 22)?;
        let input =
            OscInput { q: &q, v: &v, mode: 0, stance: Stance::Double, references: &self.refs, alpha: 0.0, impact_foot: None, dt: 1e-3 };
        let out = self.osc.update(&self.cassie, &mut self.data, &input);
        if !out.status.is_usable() {
            return Err(CassieControlError::new_err(format!("QP failed: {:?}", out.status)));
        }
        Ok(arr(py, out.u.as_slice()))
    }

    /// The last QP's generalized accelerations v̇ (22,).
    fn vdot<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        arr(py, self.osc.solution().vdot.as_slice())
    }
}

pub(crate) fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<OscStander>()?;
    m.add_function(wrap_pyfunction!(osc_problem_data, m)?)?;
    m.add_function(wrap_pyfunction!(osc_standing_torques, m)?)?;
    Ok(())
}
