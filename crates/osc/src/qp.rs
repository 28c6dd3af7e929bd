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

use crate::error::{OscError, QpStatus};
use crate::settings::{FrictionModel, OscSettings};
use crate::{NU, NX_MAX};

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

/// A mode's solver and the value buffers that feed it.
pub(crate) struct ModeProblem {
    pub nx: usize,
    solver: DefaultSolver<f64>,
    /// Upper-triangular P values in CSC order (column-major, rows 0..=c of each column c).
    p_values: Vec<f64>,
    q_values: Vec<f64>,
    /// The shift x̄ of the last solve (solver variable y = x − x̄) and the shifted b it saw.
    shift: Vec<f64>,
    b_values: Vec<f64>,
    /// The last solution x = y + x̄.
    x_values: Vec<f64>,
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

impl ModeProblem {
    pub fn new(stance: Stance, s: &OscSettings) -> Result<ModeProblem, OscError> {
        let nx = stance.nx();
        let npoints = 2 * stance.feet().iter().filter(|f| **f).count();
        let (mut ri, mut ci, mut vals, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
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
                cones.push(SupportedConeT::NonnegativeConeT(2 * NU + 5 * npoints));
            }
            FrictionModel::Cone => {
                cones.push(SupportedConeT::NonnegativeConeT(2 * NU));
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
        let a = CscMatrix::new_from_triplets(row, nx, ri, ci, vals);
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
        let solver = DefaultSolver::new(&p, &q_values, &a, &b, &cones, solver_settings(s)?).map_err(|e| OscError::Solver(e.to_string()))?;
        let b_values = b.clone();
        Ok(ModeProblem { nx, solver, p_values, q_values, shift: vec![0.0; nx], b_values, x_values: vec![0.0; nx], a, b, cones })
    }

    /// Loads the upper triangle of the leading nx × nx block of `p` and the first nx entries of
    /// `q`, solves, and writes the primal solution into `x`. Returns the status and iterations.
    pub fn solve(
        &mut self,
        p: &nalgebra::SMatrix<f64, NX_MAX, NX_MAX>,
        q: &nalgebra::SVector<f64, NX_MAX>,
        x: &mut nalgebra::SVector<f64, NX_MAX>,
    ) -> (QpStatus, u32) {
        let n = self.nx;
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
        // Shift to the unconstrained minimiser (module docs). The padding block of smaller modes
        // is the identity with q = 0 there, so the full-size factorisation serves every mode.
        self.shift.fill(0.0);
        if let Some(chol) = nalgebra::Cholesky::new(*p) {
            let xbar = chol.solve(&(-q));
            for k in 0..n {
                self.shift[k] = xbar[k];
            }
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
        if self.solver.update_P(&self.p_values).is_err()
            || self.solver.update_q(&self.q_values).is_err()
            || self.solver.update_b(&self.b_values).is_err()
        {
            return (QpStatus::NumericalError, 0);
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        let status = match sol.status {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
            SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible => QpStatus::Infeasible,
            _ => QpStatus::NumericalError,
        };
        x.fill(0.0);
        for k in 0..n {
            x[k] = sol.x[k] + self.shift[k];
            self.x_values[k] = x[k];
        }
        if status.is_usable() && x.iter().any(|v| !v.is_finite()) {
            return (QpStatus::NumericalError, sol.iterations);
        }
        (status, sol.iterations)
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

    /// The solver's own last primal solution y (dim nx).
    pub fn solver_primal(&self) -> &[f64] {
        &self.solver.solution.x
    }
}
