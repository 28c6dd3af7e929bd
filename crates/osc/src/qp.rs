//! One fixed-structure Clarabel problem per contact mode, set up once and updated in place.
//!
//! The condensed QP (see [`crate::osc`]) has variables x = [u (10); λ of each stance foot
//! (6 per foot: front and rear point, x y z in the yaw frame)]. Its cost Hessian is dense and its
//! constraints (input box, friction) are constant, so each tick only P and q change.
//!
//! **Shifted variable.** The condensed Hessian is badly conditioned (eigenvalues from ~1e-4, the
//! internal-force and input regularisers, to ~1e6, the soft-contact term through the light feet's
//! M⁻¹) and its q is large (‖q‖ ~ 5e5), so Clarabel's relative stopping tests (dual residual
//! relative to ‖q‖) accept points whose λ_c is off by ~1 % of its size. The solver therefore sees
//! the same problem in y = x − x̄, with x̄ = −P⁻¹q the unconstrained minimiser (one Cholesky of
//! P): ½yᵀPy (q = 0) subject to A y + s = b − A x̄. Same optimum, exactly; the stopping tests then
//! act on absolute quantities, and the solution agrees with the authors' full QP to ~1e-7
//! (tests/condensed_vs_full.rs) in fewer iterations. If P is not positive definite (a zero
//! regulariser in the settings), x̄ = 0 and the solver sees the unshifted problem.
//!
//! **No equilibration.** Clarabel computes its Ruiz scaling once at set-up and re-applies it to
//! every update; at set-up P is a placeholder identity, so that scaling would fit the wrong matrix.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use crate::NU;
use crate::active_set::ActiveSet;
use crate::error::{OscError, QpStatus};
use crate::settings::{FrictionModel, OscSettings};

/// Which feet carry contact forces in the QP.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stance {
    /// No contact (flight).
    Flight = 0,
    /// Left foot only.
    Left = 1,
    /// Right foot only.
    Right = 2,
    /// Both feet (standing, start-up).
    Double = 3,
}

impl Stance {
    /// Feet in contact: [left, right].
    pub fn feet(self) -> [bool; 2] {
        match self {
            Stance::Flight => [false, false],
            Stance::Left => [true, false],
            Stance::Right => [false, true],
            Stance::Double => [true, true],
        }
    }
    /// Number of decision variables of this mode's QP.
    pub fn nx(self) -> usize {
        NU + 6 * self.feet().iter().filter(|f| **f).count()
    }
    /// All four, in index order.
    pub const ALL: [Stance; 4] = [Stance::Flight, Stance::Left, Stance::Right, Stance::Double];
}

/// How one update's QP was solved (constraint screening, see
/// [`OscSettings::screen_constraints`](crate::OscSettings::screen_constraints)). Every path
/// returns the optimum of the full problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolvePath {
    /// The unconstrained minimiser satisfied every constraint: no solver call.
    Unconstrained = 0,
    /// The problem without the input box was solved and its solution satisfied the box: one
    /// (smaller) solver call.
    WithoutInputLimits = 1,
    /// The full problem was solved: one solver call.
    Full = 2,
    /// The problem without the box was solved, violated it, and the full problem was solved:
    /// two solver calls.
    WithoutInputLimitsThenFull = 3,
    /// The active-set warm path (pyramid friction, [`OscSettings::active_set`]): the problem
    /// with the last solution's active rows held as equalities passed the full problem's KKT
    /// checks, so it is the optimum: no solver call.
    ActiveSet = 4,
}

impl SolvePath {
    /// Number of Clarabel solves on this path.
    pub fn solver_calls(self) -> u32 {
        match self {
            SolvePath::Unconstrained | SolvePath::ActiveSet => 0,
            SolvePath::WithoutInputLimits | SolvePath::Full => 1,
            SolvePath::WithoutInputLimitsThenFull => 2,
        }
    }
    /// Every path, in [`code`](Self::code) order.
    pub const ALL: [SolvePath; 5] = [
        SolvePath::Unconstrained,
        SolvePath::WithoutInputLimits,
        SolvePath::Full,
        SolvePath::WithoutInputLimitsThenFull,
        SolvePath::ActiveSet,
    ];
    /// A small code for logs: 0 unconstrained, 1 without input limits, 2 full, 3 both, 4 active
    /// set.
    pub fn code(self) -> u8 {
        self as u8
    }
    /// The path of a log code, if it is one.
    pub fn from_code(code: u8) -> Option<SolvePath> {
        SolvePath::ALL.get(usize::from(code)).copied()
    }
    /// A snake_case name for exports and tables.
    pub fn name(self) -> &'static str {
        match self {
            SolvePath::Unconstrained => "unconstrained",
            SolvePath::WithoutInputLimits => "without_input_limits",
            SolvePath::Full => "full",
            SolvePath::WithoutInputLimitsThenFull => "without_input_limits_then_full",
            SolvePath::ActiveSet => "active_set",
        }
    }
}

/// A mode's solver and the value buffers that feed it.
pub(crate) struct ModeProblem {
    pub nx: usize,
    /// The full problem, and (stance modes) the same problem without the input box.
    solver: DefaultSolver<f64>,
    relaxed: Option<DefaultSolver<f64>>,
    /// The relaxed problem's b (the friction rows of `b_values`).
    b_relaxed: Vec<f64>,
    /// Upper-triangular P values in CSC order (column-major, rows 0..=c of each column c).
    p_values: Vec<f64>,
    q_values: Vec<f64>,
    /// The shift x̄ of the last solve (solver variable y = x − x̄) and the shifted b it saw.
    shift: Vec<f64>,
    b_values: Vec<f64>,
    /// The last solution x = y + x̄, and the solver's y.
    x_values: Vec<f64>,
    y_values: Vec<f64>,
    /// Constraint screening on (see [`ModeProblem::solve`]) and the last solve's path.
    screen: bool,
    path: SolvePath,
    /// The active-set warm path and its working set (pyramid friction with screening and
    /// `active_set` on; see [`crate::active_set`]).
    warm: Option<ActiveSet>,
    /// The problem's constraint matrix and right-hand side (fixed), kept for export and checks.
    pub a: CscMatrix<f64>,
    pub b: Vec<f64>,
    pub cones: Vec<SupportedConeT<f64>>,
}

fn solver_settings(s: &OscSettings) -> Result<DefaultSettings<f64>, OscError> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .input_sparse_dropzeros(false)
        .max_iter(s.max_iter)
        .tol_gap_abs(s.tol_gap)
        .tol_gap_rel(s.tol_gap)
        .tol_feas(s.tol_feas)
        .iterative_refinement_enable(false)
        .equilibrate_enable(false)
        .static_regularization_constant(1e-10)
        .build()
        .map_err(|e| OscError::Solver(e.to_string()))
}

/// Dense upper-triangular sparsity pattern of an n × n matrix.
fn dense_upper(n: usize, values: Vec<f64>) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(n + 1);
    let mut rowval = Vec::with_capacity(n * (n + 1) / 2);
    colptr.push(0);
    for c in 0..n {
        for r in 0..=c {
            rowval.push(r);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(n, n, colptr, rowval, values)
}

/// Constraints A x + s = b, s ∈ cones, of a mode: the input box (2·NU rows, first) if `with_box`,
/// then the friction rows of each contact point.
fn constraints(stance: Stance, s: &OscSettings, with_box: bool) -> (CscMatrix<f64>, Vec<f64>, Vec<SupportedConeT<f64>>) {
    let nx = stance.nx();
    let npoints = 2 * stance.feet().iter().filter(|f| **f).count();
    let (mut ri, mut ci, mut vals, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut row = 0;
    if with_box {
        // Input box: u ≤ u_max and −u ≤ u_max.
        for k in 0..NU {
            for sign in [1.0, -1.0] {
                ri.push(row);
                ci.push(k);
                vals.push(sign);
                b.push(s.torque_limits[k]);
                row += 1;
            }
        }
    }
    let n_box = row;
    let mut cones = Vec::new();
    let mu = s.mu;
    match s.friction {
        FrictionModel::Pyramid => {
            for p in 0..npoints {
                let base = NU + 3 * p;
                // −λz ≤ 0; ±λx − μλz ≤ 0; ±λy − μλz ≤ 0.
                let rows: [&[(usize, f64)]; 5] =
                    [&[(2, -1.0)], &[(0, 1.0), (2, -mu)], &[(0, -1.0), (2, -mu)], &[(1, 1.0), (2, -mu)], &[(1, -1.0), (2, -mu)]];
                for entries in rows {
                    for &(axis, v) in entries {
                        ri.push(row);
                        ci.push(base + axis);
                        vals.push(v);
                    }
                    b.push(0.0);
                    row += 1;
                }
            }
            if row > 0 {
                cones.push(SupportedConeT::NonnegativeConeT(row));
            }
        }
        FrictionModel::Cone => {
            if n_box > 0 {
                cones.push(SupportedConeT::NonnegativeConeT(n_box));
            }
            for p in 0..npoints {
                let base = NU + 3 * p;
                // s = (μλz, λx, λy) ∈ SOC(3).
                for (axis, v) in [(2, -mu), (0, -1.0), (1, -1.0)] {
                    ri.push(row);
                    ci.push(base + axis);
                    vals.push(v);
                    b.push(0.0);
                    row += 1;
                }
                cones.push(SupportedConeT::SecondOrderConeT(3));
            }
        }
    }
    (CscMatrix::new_from_triplets(row, nx, ri, ci, vals), b, cones)
}

/// Whether the slack `s` lies in `cones` (non-negative orthant and second-order cones (t, x)
/// with ‖x‖ ≤ t), in cone order.
fn in_cones(cones: &[SupportedConeT<f64>], s: &[f64]) -> bool {
    let mut row = 0;
    for cone in cones {
        match cone {
            SupportedConeT::NonnegativeConeT(m) => {
                if s[row..row + m].iter().any(|v| *v < 0.0) {
                    return false;
                }
                row += m;
            }
            SupportedConeT::SecondOrderConeT(m) => {
                let t = s[row];
                let norm = s[row + 1..row + m].iter().map(|v| v * v).sum::<f64>().sqrt();
                if norm > t {
                    return false;
                }
                row += m;
            }
            _ => return false,
        }
    }
    true
}

/// x = y + x̄ into the kept copy `x_values` and the caller's `x`.
fn store_solution<const NX: usize>(y: &[f64], shift: &[f64], x_values: &mut [f64], x: &mut nalgebra::SVector<f64, NX>) {
    for k in 0..x_values.len() {
        x_values[k] = y[k] + shift[k];
        x[k] = x_values[k];
    }
}

fn status_of(s: SolverStatus) -> QpStatus {
    match s {
        SolverStatus::Solved => QpStatus::Solved,
        SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
        SolverStatus::PrimalInfeasible
        | SolverStatus::DualInfeasible
        | SolverStatus::AlmostPrimalInfeasible
        | SolverStatus::AlmostDualInfeasible => QpStatus::Infeasible,
        _ => QpStatus::NumericalError,
    }
}

impl ModeProblem {
    pub fn new(stance: Stance, s: &OscSettings) -> Result<ModeProblem, OscError> {
        let nx = stance.nx();
        let (a, b, cones) = constraints(stance, s, true);
        // Set up with an identity Hessian; every tick overwrites P and q.
        let mut p_values = vec![0.0; nx * (nx + 1) / 2];
        let mut idx = 0;
        for c in 0..nx {
            for r in 0..=c {
                p_values[idx] = if r == c { 1.0 } else { 0.0 };
                idx += 1;
            }
        }
        let p = dense_upper(nx, p_values.clone());
        let q_values = vec![0.0; nx];
        let settings = solver_settings(s)?;
        let mut solver =
            DefaultSolver::new(&p, &q_values, &a, &b, &cones, settings.clone()).map_err(|e| OscError::Solver(e.to_string()))?;
        // Stance modes also get the problem without the input box (screening, see `solve`).
        let mut relaxed = if nx > NU && s.screen_constraints {
            let (a_r, b_r, cones_r) = constraints(stance, s, false);
            Some(DefaultSolver::new(&p, &q_values, &a_r, &b_r, &cones_r, settings).map_err(|e| OscError::Solver(e.to_string()))?)
        } else {
            None
        };
        // One solve of each at set-up: a solver's first solve allocates more than the later ones
        // (its timer maps), and that belongs to start-up, not to the control loop.
        solver.solve();
        if let Some(r) = relaxed.as_mut() {
            r.solve();
        }
        let b_values = b.clone();
        let warm = if s.screen_constraints && s.active_set && s.friction == FrictionModel::Pyramid {
            Some(ActiveSet::new(&a, s.active_set_max_changes, s.active_set_tol)?)
        } else {
            None
        };
        Ok(ModeProblem {
            nx,
            solver,
            relaxed,
            b_relaxed: b[2 * NU..].to_vec(),
            p_values,
            q_values,
            shift: vec![0.0; nx],
            b_values,
            x_values: vec![0.0; nx],
            y_values: vec![0.0; nx],
            screen: s.screen_constraints,
            path: SolvePath::Full,
            warm,
            a,
            b,
            cones,
        })
    }

    /// Solves the mode's QP ½xᵀPx + qᵀx subject to its constraints, with `p` and `q` of this
    /// mode's size (`NX` must equal [`Stance::nx`]). Returns the status and the solver iterations
    /// (summed over solver calls) and writes x into `x`.
    ///
    /// Constraint screening (when enabled), exact because the problem is convex with P ≻ 0: a
    /// minimiser of the problem with fewer constraints that satisfies the omitted ones is the
    /// full problem's optimum. So (1) if the unconstrained minimiser x̄ = −P⁻¹q satisfies every
    /// constraint it is returned without calling the solver; (2) in stance, if x̄ satisfies the
    /// input box, the problem with friction constraints only is solved, and its solution is
    /// returned if it satisfies the box; (3) otherwise the full problem is solved. Between (1)
    /// and (2), for the pyramid model, the active-set warm path ([`crate::active_set`]) returns
    /// the equality-constrained solution on the last solution's active rows if it passes the full
    /// problem's KKT checks; W is then updated from whichever path returned.
    pub fn solve<const NX: usize>(
        &mut self,
        p: &nalgebra::SMatrix<f64, NX, NX>,
        q: &nalgebra::SVector<f64, NX>,
        x: &mut nalgebra::SVector<f64, NX>,
    ) -> (QpStatus, u32) {
        let n = self.nx;
        x.fill(0.0);
        self.path = SolvePath::Full;
        if n != NX {
            return (QpStatus::NumericalError, 0);
        }
        let mut idx = 0;
        for c in 0..n {
            for r in 0..=c {
                self.p_values[idx] = p[(r, c)];
                idx += 1;
            }
        }
        if p.iter().chain(q.iter()).any(|v| !v.is_finite()) {
            return (QpStatus::NanInput, 0);
        }
        // Shift to the unconstrained minimiser (module docs).
        self.shift.fill(0.0);
        let chol = nalgebra::Cholesky::new(*p);
        let definite = chol.is_some();
        if let Some(chol) = chol.as_ref() {
            let xbar = chol.solve(&(-q));
            self.shift.copy_from_slice(xbar.as_slice());
        }
        for k in 0..n {
            self.q_values[k] = q[k] + (0..n).map(|j| p[(k, j)] * self.shift[j]).sum::<f64>();
        }
        self.b_values.copy_from_slice(&self.b);
        for j in 0..n {
            for idx in self.a.colptr[j]..self.a.colptr[j + 1] {
                self.b_values[self.a.rowval[idx]] -= self.a.nzval[idx] * self.shift[j];
            }
        }
        if self.q_values.iter().chain(self.b_values.iter()).chain(self.shift.iter()).any(|v| !v.is_finite()) {
            return (QpStatus::NanInput, 0);
        }
        let screen = self.screen && definite;
        // (1) With y = 0 the slack is s = b − A x̄ = b_values.
        if screen && in_cones(&self.cones, &self.b_values) {
            self.path = SolvePath::Unconstrained;
            self.y_values.fill(0.0);
            store_solution(&self.y_values, &self.shift, &mut self.x_values, x);
            if let Some(w) = self.warm.as_mut() {
                w.clear();
            }
            return (QpStatus::Solved, 0);
        }
        // (1b) The active-set warm path (pyramid): exact when it returns.
        if screen
            && let (Some(w), Some(chol)) = (self.warm.as_mut(), chol.as_ref())
            && w.solve(chol.l_dirty(), &self.b_values, &mut self.y_values)
        {
            self.path = SolvePath::ActiveSet;
            store_solution(&self.y_values, &self.shift, &mut self.x_values, x);
            return (QpStatus::Solved, 0);
        }
        // (2) Friction only, if x̄ is inside the input box.
        let n_box = 2 * NU;
        let mut iterations = 0;
        if screen
            && self.b_values[..n_box].iter().all(|s| *s >= 0.0)
            && let Some(relaxed) = self.relaxed.as_mut()
        {
            self.b_relaxed.copy_from_slice(&self.b_values[n_box..]);
            if relaxed.update_P(&self.p_values).is_ok()
                && relaxed.update_q(&self.q_values).is_ok()
                && relaxed.update_b(&self.b_relaxed).is_ok()
            {
                relaxed.solve();
                let sol = &relaxed.solution;
                iterations = sol.iterations;
                self.path = SolvePath::WithoutInputLimitsThenFull;
                let status = status_of(sol.status);
                // The box holds at y iff b_box − A_box y ≥ 0 row by row (rows +u_k, −u_k).
                let inside = (0..NU).all(|k| sol.x[k] <= self.b_values[2 * k] && -sol.x[k] <= self.b_values[2 * k + 1]);
                if status.is_usable() && inside && sol.x.iter().all(|v| v.is_finite()) {
                    if let Some(w) = self.warm.as_mut() {
                        w.set_from_solution(&sol.s, &sol.z, n_box);
                    }
                    self.path = SolvePath::WithoutInputLimits;
                    self.y_values.copy_from_slice(&sol.x[..n]);
                    store_solution(&self.y_values, &self.shift, &mut self.x_values, x);
                    return (status, iterations);
                }
            }
        }
        // (3) The full problem.
        if self.solver.update_P(&self.p_values).is_err()
            || self.solver.update_q(&self.q_values).is_err()
            || self.solver.update_b(&self.b_values).is_err()
        {
            return (QpStatus::NumericalError, iterations);
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        let status = status_of(sol.status);
        iterations += sol.iterations;
        self.y_values.copy_from_slice(&sol.x[..n]);
        store_solution(&self.y_values, &self.shift, &mut self.x_values, x);
        if status.is_usable() && x.iter().any(|v| !v.is_finite()) {
            return (QpStatus::NumericalError, iterations);
        }
        if let Some(w) = self.warm.as_mut() {
            if status.is_usable() {
                w.set_from_solution(&sol.s, &sol.z, 0);
            } else {
                w.clear();
            }
        }
        (status, iterations)
    }

    /// Set the input box to |u_k| ≤ `limits[k]` (N·m) for the next solves (rows 2k, 2k + 1 of b).
    pub fn set_input_limits(&mut self, limits: &nalgebra::SVector<f64, NU>) {
        if self.b.len() >= 2 * NU {
            for k in 0..NU {
                self.b[2 * k] = limits[k];
                self.b[2 * k + 1] = limits[k];
            }
        }
    }

    /// How the last solve found its answer.
    pub fn path(&self) -> SolvePath {
        self.path
    }

    /// The P values last loaded (upper triangle, CSC order), q and b: the exact data the solver
    /// saw (in the shifted variable y = x − x̄).
    pub fn last_data(&self) -> (&[f64], &[f64], &[f64]) {
        (&self.p_values, &self.q_values, &self.b_values)
    }

    /// The shift x̄ of the last solve.
    pub fn shift(&self) -> &[f64] {
        &self.shift
    }

    /// The last solution x = y + x̄ (dim nx), whatever its status.
    pub fn primal(&self) -> &[f64] {
        &self.x_values
    }

    /// The last primal solution y in the shifted variable (dim nx): Clarabel's, the warm
    /// path's, or zero on the unconstrained path.
    pub fn solver_primal(&self) -> &[f64] {
        &self.y_values
    }

    /// The warm path's working set W (rows of [`a`](Self::a)); empty when the path is off.
    pub fn active_set(&self) -> &[usize] {
        self.warm.as_ref().map_or(&[], |w| w.working_set())
    }

    /// Replaces the warm path's working set (for tests and seeding). An error names a bad row;
    /// with the path off it does nothing.
    pub fn set_active_set(&mut self, rows: &[usize]) -> Result<(), OscError> {
        self.warm.as_mut().map_or(Ok(()), |w| w.set(rows))
    }
}
