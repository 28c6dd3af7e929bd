//! One fixed-structure Clarabel problem per contact mode, set up once and updated in place.
//!
//! The condensed QP (see [`crate::osc`]) has variables x = [u (10); λ of each stance foot
//! (6 per foot: front and rear point, x y z in the yaw frame)]. Its cost Hessian is dense and its
//! constraints (input box, friction) are constant, so each tick only P and q change.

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
        .iterative_refinement_max_iter(3)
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
        Ok(ModeProblem { nx, solver, p_values, q_values, a, b, cones })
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
        for k in 0..n {
            self.q_values[k] = q[k];
        }
        if self.p_values.iter().chain(self.q_values.iter()).any(|v| !v.is_finite()) {
            return (QpStatus::NanInput, 0);
        }
        if self.solver.update_P(&self.p_values).is_err() || self.solver.update_q(&self.q_values).is_err() {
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
            x[k] = sol.x[k];
        }
        if status.is_usable() && x.iter().any(|v| !v.is_finite()) {
            return (QpStatus::NumericalError, sol.iterations);
        }
        (status, sol.iterations)
    }

    /// The P values last loaded (upper triangle, CSC order) and q: the exact data the solver saw.
    pub fn last_data(&self) -> (&[f64], &[f64]) {
        (&self.p_values, &self.q_values)
    }
}
