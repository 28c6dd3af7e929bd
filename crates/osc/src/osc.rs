//! The operational space controller: one condensed QP per tick (paper eq. 4–8).
//!
//! The authors' QP has variables (v̇, u, λ_h, λ_c, ε). Given (u, λ_c), the dynamics
//! M v̇ + h̃ = B u + J_hᵀλ_h + J_cᵀλ_c (eq. 5, h̃ = h − τ_passive) and the holonomic constraint
//! J_h v̇ + J̇_h v = 0 (eq. 6) determine v̇ and λ_h uniquely, and the soft contact
//! J_c v̇ + J̇_c v = −ε determines ε. Substituting
//!   v̇ = A_x x + a₀,  λ_h = Λ x + λ₀,  x = [u; λ_c of the stance feet],
//! with S = J_h M⁻¹J_hᵀ, K = M⁻¹J_hᵀS⁻¹, W = M⁻¹[B, J_cᵀ]:
//!   A_x = W − K J_h W,  a₀ = −M⁻¹h̃ + K(J_h M⁻¹h̃ − J̇_h v),
//!   Λ = −S⁻¹J_h W,  λ₀ = S⁻¹(J_h M⁻¹h̃ − J̇_h v),
//! gives a QP in x alone whose optimum is the authors' (the eliminated equalities hold exactly).
//! The holonomic rows are the four springs held rigid (as the authors do) and the two achilles rods.

use dynamics::{Cassie, Data, compute_all_terms, mass_matrix_inverse, passive_forces, point_jacobian, point_jdot_v};
use nalgebra::{Cholesky, Matrix3, SMatrix, SVector, Vector3};

use crate::error::{OscError, QpStatus};
use crate::objective::{Evaluation, Reference, TrackingObjective, commanded_acceleration, evaluate, yaw_frame};
use crate::projection::Projection;
use crate::qp::{ModeProblem, SolvePath, Stance};
use crate::settings::OscSettings;
use crate::{NH, NU, NV, NX_MAX, NY_MAX};

/// One contact mode's condensed QP as the solver sees it: P (upper triangle, CSC values), q, A,
/// b and the cones (see [`Osc::problem_data`]).
pub type QpData<'a> = (&'a [f64], &'a [f64], &'a clarabel::algebra::CscMatrix<f64>, &'a [f64], &'a [clarabel::solver::SupportedConeT<f64>]);

/// Inputs of one OSC update.
#[derive(Debug, Clone, Copy)]
pub struct OscInput<'a> {
    /// Configuration (dim 23).
    pub q: &'a [f64],
    /// Velocity (dim 22).
    pub v: &'a [f64],
    /// Mode index into the objectives' [`ModeMask`](crate::objective::ModeMask): 0 LS, 1 LF,
    /// 2 RS, 3 RF, 4 standing (an index ≥ 5 activates nothing).
    pub mode: usize,
    /// Feet that carry contact forces.
    pub stance: Stance,
    /// One reference per objective, in the objectives' order.
    pub references: &'a [Reference],
    /// Projection blend α ∈ [0, 1] (eq. 12); 0 disables the projection this tick.
    pub alpha: f64,
    /// The foot whose touchdown the projection accounts for: 0 left, 1 right.
    pub impact_foot: Option<usize>,
    /// Control period (s), for the fallback's decay.
    pub dt: f64,
}

/// Which command was sent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Command {
    /// The QP's solution.
    Qp,
    /// The last good input, decaying toward zero.
    DecayingLastGood,
    /// Joint damping −K_d q̇ (after repeated failures).
    Damping,
}

/// Result of one update.
#[derive(Debug, Clone, Copy)]
pub struct OscOutput {
    /// Joint-side motor torques (N·m), motor order, within the torque limits.
    pub u: SVector<f64, NU>,
    /// The QP's outcome.
    pub status: QpStatus,
    /// Which command `u` is.
    pub command: Command,
    /// Solver iterations.
    pub iterations: u32,
}

/// Per-objective values of the last update, for logs and plots.
#[derive(Debug, Clone, Copy, Default)]
pub struct ObjectiveReport {
    /// Active this tick.
    pub active: bool,
    /// The evaluation (errors, rates, Jacobian) in the yaw frame.
    pub eval: Evaluation,
    /// Desired rate.
    pub ydot_des: Vector3<f64>,
    /// Raw velocity feedback s·Kd(ẏ_des − ẏ).
    pub feedback_raw: Vector3<f64>,
    /// Projected velocity feedback s·Kd(ẏ_des − ẏ − J_y v_proj) (eq. 11); computed whenever α > 0,
    /// also when the projection is not used in control.
    pub feedback_projected: Vector3<f64>,
    /// Commanded output acceleration ÿ_cmd (eq. 3).
    pub yddot_cmd: Vector3<f64>,
}

/// The full solution of the last successful QP.
#[derive(Debug, Clone, Copy)]
pub struct QpSolution {
    /// Generalized accelerations v̇ (dim 22).
    pub vdot: SVector<f64, NV>,
    /// Contact forces [left front, left rear, right front, right rear] × (x, y, z) in the yaw
    /// frame (N); zero for feet not in stance.
    pub lambda_c: SVector<f64, 12>,
    /// Holonomic forces (4 springs, 2 rods).
    pub lambda_h: SVector<f64, NH>,
    /// Contact slack ε of the stance feet's active rows.
    pub epsilon: SVector<f64, 10>,
}

/// The operational space controller and all its scratch memory.
pub struct Osc {
    settings: OscSettings,
    objectives: Vec<TrackingObjective>,
    problems: Vec<ModeProblem>,
    reports: Vec<ObjectiveReport>,
    projection: Projection,
    motor_v: [usize; NU],
    holonomic_v: [usize; 4],
    u_prev: SVector<f64, NU>,
    u_good: SVector<f64, NU>,
    failures: u32,
    /// This tick's input box half-widths (N·m): `torque_limits`, or the torque–speed curve.
    u_limits: SVector<f64, NU>,
    /// Per-motor factor in [0, 1] on the input box ([`Osc::set_input_scale`]); 1 by default.
    input_scale: SVector<f64, NU>,
    solution: QpSolution,
    // Per-tick scratch.
    m: SMatrix<f64, NV, NV>,
    h: SVector<f64, NV>,
    jc: [SMatrix<f64, 6, NV>; 2],
    jc_dv: [SVector<f64, 6>; 2],
    jh: SMatrix<f64, NH, NV>,
    jh_dv: SVector<f64, NH>,
    ax: SMatrix<f64, NV, NX_MAX>,
    a0: SVector<f64, NV>,
    lam: SMatrix<f64, NH, NX_MAX>,
    lam0: SVector<f64, NH>,
    x: SVector<f64, NX_MAX>,
    rows_j: SMatrix<f64, NY_MAX, NV>,
    rows_c: SVector<f64, NY_MAX>,
    rows_w: SVector<f64, NY_MAX>,
    scratch3: SMatrix<f64, 3, NV>,
}

impl Osc {
    /// Validates the settings and objectives and sets up one QP per contact mode.
    pub fn new(cassie: &Cassie, settings: OscSettings, objectives: Vec<TrackingObjective>) -> Result<Osc, OscError> {
        settings.validate()?;
        let model = &cassie.model;
        let rows: usize = objectives.iter().map(|o| o.kind.dim()).sum();
        if rows > NY_MAX {
            return Err(OscError::Capacity { rows, capacity: NY_MAX });
        }
        for o in &objectives {
            let bad = |reason: &str| OscError::Objective { name: o.name.clone(), reason: reason.to_string() };
            if o.kp.iter().chain(o.kd.iter()).chain(o.w.iter()).any(|x| !x.is_finite() || *x < 0.0) {
                return Err(bad("gains and weights must be finite and >= 0"));
            }
            let nb = model.bodies.len();
            let ok = match o.kind {
                crate::objective::ObjectiveKind::Translational { body, relative_to, .. } => {
                    body < nb && relative_to.is_none_or(|(b, _)| b < nb)
                }
                crate::objective::ObjectiveKind::Rotational { body } => body < nb,
                crate::objective::ObjectiveKind::Joint { v_index } => (6..NV).contains(&v_index),
                crate::objective::ObjectiveKind::Distance { body_a, body_b, .. } => body_a < nb && body_b < nb,
            };
            if !ok {
                return Err(bad("refers to a body or joint the model does not have"));
            }
        }
        let mut motor_v = [0; NU];
        for (k, m) in cassie.motors.iter().enumerate().take(NU) {
            motor_v[k] = m.v_index;
        }
        let holonomic_v = [cassie.knee_spring_v[0], cassie.heel_spring_v[0], cassie.knee_spring_v[1], cassie.heel_spring_v[1]];
        let problems = Stance::ALL.iter().map(|s| ModeProblem::new(*s, &settings)).collect::<Result<Vec<_>, _>>()?;
        let u_limits = SVector::from_iterator(settings.torque_limits.iter().copied());
        let n = objectives.len();
        Ok(Osc {
            settings,
            objectives,
            problems,
            reports: vec![ObjectiveReport::default(); n],
            projection: Projection::default(),
            motor_v,
            holonomic_v,
            u_prev: SVector::zeros(),
            u_limits,
            input_scale: SVector::repeat(1.0),
            u_good: SVector::zeros(),
            failures: 0,
            solution: QpSolution {
                vdot: SVector::zeros(),
                lambda_c: SVector::zeros(),
                lambda_h: SVector::zeros(),
                epsilon: SVector::zeros(),
            },
            m: SMatrix::zeros(),
            h: SVector::zeros(),
            jc: [SMatrix::zeros(); 2],
            jc_dv: [SVector::zeros(); 2],
            jh: SMatrix::zeros(),
            jh_dv: SVector::zeros(),
            ax: SMatrix::zeros(),
            a0: SVector::zeros(),
            lam: SMatrix::zeros(),
            lam0: SVector::zeros(),
            x: SVector::zeros(),
            rows_j: SMatrix::zeros(),
            rows_c: SVector::zeros(),
            rows_w: SVector::zeros(),
            scratch3: SMatrix::zeros(),
        })
    }

    /// The objectives, in reference order.
    pub fn objectives(&self) -> &[TrackingObjective] {
        &self.objectives
    }
    /// The settings.
    pub fn settings(&self) -> &OscSettings {
        &self.settings
    }
    /// Per-objective values of the last update.
    pub fn reports(&self) -> &[ObjectiveReport] {
        &self.reports
    }
    /// The last successful QP's full solution (v̇, λ_c, λ_h, ε).
    pub fn solution(&self) -> &QpSolution {
        &self.solution
    }
    /// The impulse fitted by the last projection and its velocity correction.
    pub fn projection(&self) -> &Projection {
        &self.projection
    }
    /// The exact problem data the solver saw in the last update of `stance`: P's upper triangle
    /// (CSC order, dense upper pattern), q, and the constraints A y + s = b, s ∈ cones, in the
    /// solver's variable y = x − x̄ (see [`qp_shift`](Self::qp_shift) and the [`qp`](crate::qp)
    /// module docs). The condensed problem in x itself is ½xᵀPx + (q − P x̄)ᵀx, A x + s = b + A x̄.
    pub fn problem_data(&self, stance: Stance) -> QpData<'_> {
        let pr = &self.problems[stance as usize];
        let (p, q, b) = pr.last_data();
        (p, q, &pr.a, b, &pr.cones)
    }
    /// The shift x̄ (dim `stance.nx()`) of the last solve of `stance`: the solver's variable is
    /// y = x − x̄, x̄ the minimiser of the condensed cost without constraints (zero if P was not
    /// positive definite).
    pub fn qp_shift(&self, stance: Stance) -> &[f64] {
        self.problems[stance as usize].shift()
    }
    /// How the last solve of `stance` found its answer (see [`OscSettings::screen_constraints`]).
    pub fn solve_path(&self, stance: Stance) -> SolvePath {
        self.problems[stance as usize].path()
    }
    /// The primal solution y of the last solve of `stance` in the solver's variable
    /// (x = y + x̄): Clarabel's, the active-set warm path's, or zero on the unconstrained path.
    pub fn solver_primal(&self, stance: Stance) -> &[f64] {
        self.problems[stance as usize].solver_primal()
    }
    /// The active-set warm path's working set W of `stance` (rows of the constraint matrix of
    /// [`problem_data`](Self::problem_data), strongest multiplier first): the rows active at the
    /// last accepted solution, tried first on the next solve. Empty when the path is off
    /// ([`OscSettings::active_set`]).
    pub fn active_set(&self, stance: Stance) -> &[usize] {
        self.problems[stance as usize].active_set()
    }
    /// Replaces the working set of `stance` that the next solve tries (for tests, or to seed it):
    /// a wrong guess costs time, not accuracy. An error names a row the problem does not have or
    /// a repeated row; with the path off this does nothing.
    pub fn set_active_set(&mut self, stance: Stance, rows: &[usize]) -> Result<(), OscError> {
        self.problems[stance as usize].set_active_set(rows)
    }
    /// The condensed QP's solution x = [u; λ_c of the stance feet] of the last solve of
    /// `stance`'s problem (dim `stance.nx()`), unclamped, whatever that solve's status.
    pub fn qp_primal(&self, stance: Stance) -> &[f64] {
        self.problems[stance as usize].primal()
    }
    /// Resets the smoothing memory and the fallback (e.g. after a restart).
    pub fn reset(&mut self) {
        self.u_prev.fill(0.0);
        self.u_good.fill(0.0);
        self.failures = 0;
    }

    /// One control tick: objectives, projection, QP data update, solve. Never panics; on any
    /// failure returns the fallback command and says why in `status`.
    pub fn update(&mut self, cassie: &Cassie, data: &mut Data, input: &OscInput<'_>) -> OscOutput {
        let (status, iterations) = self.solve_tick(cassie, data, input);
        let v_ok = input.v.len() == NV && input.v.iter().all(|x| x.is_finite());
        let (mut u, command) = if status.is_usable() {
            self.failures = 0;
            let u = self.x.fixed_rows::<NU>(0).into_owned();
            self.u_good = u;
            (u, Command::Qp)
        } else {
            self.failures = self.failures.saturating_add(1);
            if self.failures > self.settings.fallback_damping_after || !v_ok {
                let mut u = SVector::<f64, NU>::zeros();
                if v_ok {
                    for k in 0..NU {
                        u[k] = -self.settings.damping_gain * input.v[self.motor_v[k]];
                    }
                }
                (u, Command::Damping)
            } else {
                let dt = if input.dt.is_finite() && input.dt > 0.0 { input.dt } else { 1e-3 };
                self.u_good *= (-dt / self.settings.fallback_decay_tau).exp();
                (self.u_good, Command::DecayingLastGood)
            }
        };
        for k in 0..NU {
            let lim = self.u_limits[k];
            u[k] = if u[k].is_finite() { u[k].clamp(-lim, lim) } else { 0.0 };
        }
        self.u_prev = u;
        OscOutput { u, status, command, iterations }
    }

    /// This tick's input limits (N·m): `torque_limits`, capped by the torque–speed curve at the
    /// measured joint rates when `no_load_speed` is set (see [`OscSettings::no_load_speed`]).
    fn update_input_limits(&mut self, v: &[f64]) {
        let s = &self.settings;
        for k in 0..NU {
            let mut lim = s.torque_limits[k];
            if let (Some(w0), Some(&qd)) = (s.no_load_speed.get(k), v.get(self.motor_v[k])) {
                let peak = s.peak_torque[k];
                let curve =
                    if qd.is_finite() { (2.0 * peak * (1.0 - qd.abs() / w0)).clamp(s.speed_limit_floor * peak, peak) } else { peak };
                lim = lim.min(curve);
            }
            self.u_limits[k] = lim * self.input_scale[k];
        }
    }

    /// Scales each motor's input box (motor order) from the next update on, until set again:
    /// factors are clamped to [0, 1] (a non-finite one counts as 1). The box of a tick is then
    /// the torque limit (or torque–speed curve) times the factor, in the QP and in the final clamp.
    pub fn set_input_scale(&mut self, scale: &[f64; NU]) {
        for (k, &f) in scale.iter().enumerate() {
            self.input_scale[k] = if f.is_finite() { f.clamp(0.0, 1.0) } else { 1.0 };
        }
    }

    /// This tick's input box half-widths (N·m), motor order.
    pub fn input_limits(&self) -> &SVector<f64, NU> {
        &self.u_limits
    }

    fn solve_tick(&mut self, cassie: &Cassie, data: &mut Data, input: &OscInput<'_>) -> (QpStatus, u32) {
        self.update_input_limits(input.v);
        let model = &cassie.model;
        if input.references.len() != self.objectives.len()
            || input.mode >= crate::objective::MODE_COUNT
            || !(0.0..=1.0).contains(&input.alpha)
        {
            return (QpStatus::NanInput, 0);
        }
        if compute_all_terms(model, data, input.q, input.v).is_err() || passive_forces(model, data, input.q, input.v).is_err() {
            return (QpStatus::NanInput, 0);
        }
        for r in 0..NV {
            for c in 0..NV {
                self.m[(r, c)] = data.mass_matrix[(r, c)];
            }
            self.h[r] = data.nle[r] - if self.settings.include_passive_forces { data.passive_torque[r] } else { 0.0 };
        }
        let yaw_t: Matrix3<f64> = yaw_frame(&data.body_rotation[0]).transpose();
        if self.contact_rows(cassie, data, &yaw_t).is_err() {
            return (QpStatus::NanInput, 0);
        }
        self.holonomic_rows(data);
        // M⁻¹ from the tree-sparse factorisation (about 3× faster than a dense Cholesky inverse).
        let Ok(minv_d) = mass_matrix_inverse(model, data) else { return (QpStatus::NumericalError, 0) };
        let mut minv = SMatrix::<f64, NV, NV>::zeros();
        for c in 0..NV {
            for r in 0..NV {
                minv[(r, c)] = minv_d[(r, c)];
            }
        }
        let minv_jht = minv * self.jh.transpose();
        let Some(s_chol) = Cholesky::new(self.jh * minv_jht) else { return (QpStatus::NumericalError, 0) };
        let s_inv = s_chol.inverse();
        let k = minv_jht * s_inv;

        if self.evaluate_objectives(cassie, data, input, &yaw_t).is_err() {
            return (QpStatus::NanInput, 0);
        }
        self.project(input, &minv, &k);
        self.stack_rows(input);

        let minv_h = minv * self.h;
        let jh_minv_h = self.jh * minv_h;
        self.a0 = -minv_h + k * (jh_minv_h - self.jh_dv);
        self.lam0 = s_inv * (jh_minv_h - self.jh_dv);
        // Condensation (module docs) and the QP, at the mode's size.
        let (status, iters) = match input.stance {
            Stance::Flight => self.condense_and_solve::<{ NU }>(input, &minv, &k, &s_inv),
            Stance::Left | Stance::Right => self.condense_and_solve::<{ NU + 6 }>(input, &minv, &k, &s_inv),
            Stance::Double => self.condense_and_solve::<{ NU + 12 }>(input, &minv, &k, &s_inv),
        };
        if status.is_usable() {
            self.record_solution(input.stance);
        }
        (status, iters)
    }

    /// A_x, Λ, the cost (P, q) and the solve for a mode with `NX` = `stance.nx()` variables; the
    /// results are stored zero-padded in the `NX_MAX`-sized fields.
    fn condense_and_solve<const NX: usize>(
        &mut self,
        input: &OscInput<'_>,
        minv: &SMatrix<f64, NV, NV>,
        k: &SMatrix<f64, NV, NH>,
        s_inv: &SMatrix<f64, NH, NH>,
    ) -> (QpStatus, u32) {
        let stance = input.stance;
        if stance.nx() != NX {
            return (QpStatus::NumericalError, 0);
        }
        let mut w = SMatrix::<f64, NV, NX>::zeros();
        for (c, &iv) in self.motor_v.iter().enumerate() {
            w.set_column(c, &minv.column(iv));
        }
        let mut col = NU;
        for foot in 0..2 {
            if stance.feet()[foot] && col + 6 <= NX {
                let block = minv * self.jc[foot].transpose();
                w.fixed_columns_mut::<6>(col).copy_from(&block);
                col += 6;
            }
        }
        let jh_w = self.jh * w;
        let ax: SMatrix<f64, NV, NX> = w - k * jh_w;
        let lam: SMatrix<f64, NH, NX> = -(s_inv * jh_w);
        let (p, qv) = self.assemble_cost::<NX>(input, &ax, &lam);
        let mut x = SVector::<f64, NX>::zeros();
        self.problems[stance as usize].set_input_limits(&self.u_limits);
        let (status, iters) = self.problems[stance as usize].solve(&p, &qv, &mut x);
        self.ax.fill(0.0);
        self.lam.fill(0.0);
        self.x.fill(0.0);
        self.ax.fixed_columns_mut::<NX>(0).copy_from(&ax);
        self.lam.fixed_columns_mut::<NX>(0).copy_from(&lam);
        self.x.fixed_rows_mut::<NX>(0).copy_from(&x);
        (status, iters)
    }

    /// Contact rows of both feet (front and rear point, 3 rows each, yaw frame) and J̇v.
    fn contact_rows(&mut self, cassie: &Cassie, data: &Data, yaw_t: &Matrix3<f64>) -> Result<(), dynamics::StateError> {
        let model = &cassie.model;
        for foot in 0..2 {
            for (pi, cp) in cassie.contacts[foot].iter().enumerate() {
                point_jacobian(model, data, cp.body, &cp.point, &mut self.scratch3)?;
                let rows = yaw_t * self.scratch3;
                self.jc[foot].fixed_rows_mut::<3>(3 * pi).copy_from(&rows);
                let a = yaw_t * point_jdot_v(model, data, cp.body, &cp.point)?;
                self.jc_dv[foot].fixed_rows_mut::<3>(3 * pi).copy_from(&a);
            }
        }
        Ok(())
    }

    /// J_h: four unit rows holding the springs (v̇ = 0) and the two rods; J̇_h v.
    fn holonomic_rows(&mut self, data: &Data) {
        self.jh.fill(0.0);
        self.jh_dv.fill(0.0);
        for (r, &iv) in self.holonomic_v.iter().enumerate() {
            self.jh[(r, iv)] = 1.0;
        }
        for r in 0..2 {
            for c in 0..NV {
                self.jh[(4 + r, c)] = data.constraint_jacobian[(r, c)];
            }
            self.jh_dv[4 + r] = data.constraint_jdot_v[r];
        }
    }

    fn evaluate_objectives(
        &mut self,
        cassie: &Cassie,
        data: &Data,
        input: &OscInput<'_>,
        yaw_t: &Matrix3<f64>,
    ) -> Result<(), dynamics::StateError> {
        for (i, obj) in self.objectives.iter().enumerate() {
            let rep = &mut self.reports[i];
            rep.active = obj.active.get(input.mode).copied().unwrap_or(false);
            if !rep.active {
                continue;
            }
            let r = &input.references[i];
            evaluate(&cassie.model, data, input.q, input.v, &obj.kind, r, yaw_t, &mut self.scratch3, &mut rep.eval)?;
            rep.ydot_des = r.ydot;
        }
        Ok(())
    }

    /// The impact-invariant projection (eq. 9–12) of the flagged objectives' velocity errors.
    fn project(&mut self, input: &OscInput<'_>, minv: &SMatrix<f64, NV, NV>, k: &SMatrix<f64, NV, NH>) {
        self.projection.correction.fill(0.0);
        let Some(foot) = input.impact_foot.filter(|f| *f < 2) else { return };
        // Computed whenever α > 0, so logs show the projected feedback even when the projection
        // is not used in control (`settings.projection.enabled` decides that, in `stack_rows`).
        if input.alpha <= 0.0 {
            return;
        }
        // G = (I − K J_h) M⁻¹ J_cᵀ.
        let minv_jct = minv * self.jc[foot].transpose();
        let g = minv_jct - k * (self.jh * minv_jct);
        self.projection.a.fill(0.0);
        self.projection.e.fill(0.0);
        let mut row = 0;
        for (obj, rep) in self.objectives.iter().zip(self.reports.iter()) {
            if !rep.active || !obj.projected {
                continue;
            }
            for d in 0..rep.eval.dim {
                if row < NY_MAX {
                    let jrow = rep.eval.jacobian.row(d);
                    self.projection.a.set_row(row, &(jrow * g));
                    self.projection.e[row] = rep.ydot_des[d] - rep.eval.ydot[d];
                    row += 1;
                }
            }
        }
        if !self.projection.solve(&g, input.alpha, self.settings.projection.rank_tolerance) {
            self.projection.correction.fill(0.0);
        }
    }

    /// Commanded accelerations and the stacked rows J, c = J̇v − ÿ_cmd, w of the tracking cost.
    fn stack_rows(&mut self, input: &OscInput<'_>) {
        self.rows_j.fill(0.0);
        self.rows_c.fill(0.0);
        self.rows_w.fill(0.0);
        let corr = self.projection.correction;
        let mut row = 0;
        for (i, obj) in self.objectives.iter().enumerate() {
            let rep = &mut self.reports[i];
            if !rep.active {
                continue;
            }
            let r = &input.references[i];
            let ev = &rep.eval;
            let vel_corr = if obj.projected { ev.jacobian * corr } else { Vector3::zeros() };
            rep.feedback_raw = (obj.kd * r.gain_scale).component_mul(&(r.ydot - ev.ydot));
            rep.feedback_projected = (obj.kd * r.gain_scale).component_mul(&(r.ydot - ev.ydot - vel_corr));
            let used = if self.settings.projection.enabled { vel_corr } else { Vector3::zeros() };
            rep.yddot_cmd = commanded_acceleration(obj, r, ev, &used);
            for d in 0..ev.dim {
                if row >= NY_MAX {
                    break;
                }
                self.rows_j.set_row(row, &ev.jacobian.row(d));
                self.rows_c[row] = ev.jdot_v[d] - rep.yddot_cmd[d];
                self.rows_w[row] = obj.w[d] * r.weight_scale;
                row += 1;
            }
        }
    }

    /// P and q of the condensed QP (½xᵀPx + qᵀx) in `NX` variables, from the tracking rows and
    /// the regularisers, given v̇ = A_x x + a₀ and λ_h = Λx + λ₀.
    fn assemble_cost<const NX: usize>(
        &self,
        input: &OscInput<'_>,
        ax: &SMatrix<f64, NV, NX>,
        lam: &SMatrix<f64, NH, NX>,
    ) -> (SMatrix<f64, NX, NX>, SVector<f64, NX>) {
        let s = &self.settings;
        let scale = if s.projection.scale_force_regularisers { 1.0 + input.alpha } else { 1.0 };
        // Tracking: Σ (G x + c)ᵀ W (G x + c), G = J A_x, c = J a₀ + J̇v − ÿ_cmd.
        let g = self.rows_j * ax;
        let c = self.rows_j * self.a0 + self.rows_c;
        let mut wg = g;
        for r in 0..NY_MAX {
            let wr = self.rows_w[r];
            wg.row_mut(r).scale_mut(wr);
        }
        let mut p: SMatrix<f64, NX, NX> = (g.transpose() * wg) * 2.0;
        let mut qv: SVector<f64, NX> = (wg.transpose() * c) * 2.0;
        // Acceleration regulariser ½ v̇ᵀ(w W_a)v̇.
        let mut wa_ax = *ax;
        for r in 0..NV {
            let wr = s.w_accel * s.w_accel_per_dof[r];
            wa_ax.row_mut(r).scale_mut(wr);
        }
        p += ax.transpose() * wa_ax;
        qv += wa_ax.transpose() * self.a0;
        // Soft contact ½ w_s ‖J_c,act v̇ + J̇_c,act v‖²: front y, z and rear x, y, z per stance foot.
        for foot in 0..2 {
            if !input.stance.feet()[foot] {
                continue;
            }
            let gc: SMatrix<f64, 6, NX> = self.jc[foot] * ax;
            let cc: SVector<f64, 6> = self.jc[foot] * self.a0 + self.jc_dv[foot];
            let rows = gc.fixed_rows::<5>(1);
            p += rows.transpose() * rows * s.w_soft_contact;
            qv += rows.transpose() * cc.fixed_rows::<5>(1) * s.w_soft_contact;
        }
        // Inputs: ½ w_u uᵀW u + ½ w_s (u − u_prev)ᵀ W (u − u_prev).
        for k in 0..NU.min(NX) {
            let wk = s.w_input_per_motor[k];
            p[(k, k)] += (s.w_input + s.w_input_smoothing) * wk;
            qv[k] -= s.w_input_smoothing * wk * self.u_prev[k];
        }
        // Contact forces ½ (1+α) w_λ λᵀ diag λ.
        for j in NU..NX {
            p[(j, j)] += scale * s.w_lambda_c * s.w_lambda_c_axes[(j - NU) % 3];
        }
        // Holonomic forces ½ (1+α) w_h ‖Λx + λ₀‖².
        let wh = scale * s.w_lambda_h;
        p += lam.transpose() * lam * wh;
        qv += lam.transpose() * self.lam0 * wh;
        // Symmetrise against round-off.
        let p = (p + p.transpose()) * 0.5;
        (p, qv)
    }

    fn record_solution(&mut self, stance: Stance) {
        let sol = &mut self.solution;
        sol.vdot = self.ax * self.x + self.a0;
        sol.lambda_h = self.lam * self.x + self.lam0;
        sol.lambda_c.fill(0.0);
        sol.epsilon.fill(0.0);
        let mut col = NU;
        let mut eps_row = 0;
        for foot in 0..2 {
            if stance.feet()[foot] {
                for j in 0..6 {
                    sol.lambda_c[6 * foot + j] = self.x[col + j];
                }
                col += 6;
                for row in [1usize, 2, 3, 4, 5] {
                    sol.epsilon[eps_row] = -((self.jc[foot].row(row) * sol.vdot)[0] + self.jc_dv[foot][row]);
                    eps_row += 1;
                }
            }
        }
    }

    /// Contact rows of both feet from the last update: J_c (6 × 22 per foot, yaw frame) and J̇v.
    pub fn contact_jacobians(&self) -> (&[SMatrix<f64, 6, NV>; 2], &[SVector<f64, 6>; 2]) {
        (&self.jc, &self.jc_dv)
    }
    /// Holonomic rows from the last update: J_h (6 × 22) and J̇_h v.
    pub fn holonomic_jacobian(&self) -> (&SMatrix<f64, NH, NV>, &SVector<f64, NH>) {
        (&self.jh, &self.jh_dv)
    }
    /// Mass matrix and h̃ = h − τ_passive of the last update.
    pub fn dynamics_terms(&self) -> (&SMatrix<f64, NV, NV>, &SVector<f64, NV>) {
        (&self.m, &self.h)
    }
    /// Velocity indices of the motors (the columns of B).
    pub fn motor_indices(&self) -> &[usize; NU] {
        &self.motor_v
    }
    /// The stacked tracking rows of the last update: J (NY_MAX × 22), c = J̇v − ÿ_cmd, weights.
    pub fn tracking_rows(&self) -> (&SMatrix<f64, NY_MAX, NV>, &SVector<f64, NY_MAX>, &SVector<f64, NY_MAX>) {
        (&self.rows_j, &self.rows_c, &self.rows_w)
    }
    /// The input of the previous tick used by the smoothing term.
    pub fn previous_input(&self) -> &SVector<f64, NU> {
        &self.u_prev
    }
}
