//! The exact active-set warm path of a mode's QP, for the pyramid friction model (every
//! constraint linear; see [`OscSettings::active_set`](crate::OscSettings::active_set)).
//!
//! **What is computed.** In the solver's shifted variable y = x − x̄ the QP is
//! min ½yᵀPy subject to A y ≤ b′ (b′ = b − A x̄, P ≻ 0, P = L Lᵀ already factored for x̄). For a
//! working set W of rows held as equalities, the equality-constrained problem
//! min ½yᵀPy s.t. A_W y = b′_W has the KKT system P y + A_Wᵀ z = 0, A_W y = b′_W, solved here
//! through the Schur complement: with V = L⁻¹A_Wᵀ, S = A_W P⁻¹ A_Wᵀ = VᵀV = R Rᵀ,
//! z = −S⁻¹ b′_W and y = −L⁻ᵀ V z. R is built row by row and a row of W whose column of V lies
//! (to a relative pivot of [`PIVOT_TOL`]) in the span of the earlier ones is dropped from W, so
//! a degenerate W (an unloaded contact point has all 5 of its pyramid rows active on 3
//! variables) keeps an independent subset.
//!
//! **Why it is exact.** The point y then satisfies stationarity by construction. It is accepted
//! only if every row is primal feasible (A y ≤ b′ + tol), the rows of W hold with equality (to
//! tol: complementarity, since the rows outside W have z = 0) and every multiplier of W is
//! ≥ −tol. Those are the KKT conditions of the convex QP, whose optimum is unique (P ≻ 0): an
//! accepted point is the optimum, to the tolerance of the checks, not an approximation of it.
//! If a check fails, up to `active_set_max_changes` corrections are made (drop the most
//! negative multiplier, else add the most violated row) and the checks repeated; if they still
//! fail the caller falls through to Clarabel, so a wrong W costs time, never accuracy.
//!
//! Every buffer has a fixed maximum size ([`M_MAX`] rows, [`NX_MAX`] variables) and is set up
//! once: a solve does not allocate.

use clarabel::algebra::CscMatrix;
use nalgebra::SMatrix;

use crate::error::OscError;
use crate::{NU, NX_MAX};

/// Most constraint rows of any mode: the input box (2·NU) and 5 pyramid rows on each of the 4
/// contact points of double stance.
pub const M_MAX: usize = 2 * NU + 20;

/// A row of W is kept only if its column of V = L⁻¹A_Wᵀ has a component orthogonal to the
/// earlier columns of squared norm above this fraction of its own (else W is rank deficient and
/// the row is dropped).
pub const PIVOT_TOL: f64 = 1e-10;

/// One mode's constraint rows (fixed), the working set W and the solve's scratch.
pub(crate) struct ActiveSet {
    n: usize,
    m: usize,
    /// Row r of A: `len[r]` (1 or 2) (column, value) entries.
    entries: Vec<[(usize, f64); 2]>,
    len: Vec<usize>,
    /// 1 / ‖a_r‖, to rank violations by distance.
    inv_norm: Vec<f64>,
    /// The working set W: the first `nw` entries, strongest first.
    w: [usize; M_MAX],
    nw: usize,
    in_w: [bool; M_MAX],
    max_changes: u32,
    tol: f64,
    /// Scratch: V's columns, R (lower, S = R Rᵀ), the multipliers and a column.
    v: [[f64; NX_MAX]; NX_MAX],
    r: [[f64; NX_MAX]; NX_MAX],
    z: [f64; NX_MAX],
    col: [f64; NX_MAX],
}

/// Solves L x = rhs in place (L lower triangular, the first `n` rows and columns).
fn forward<const NX: usize>(l: &SMatrix<f64, NX, NX>, n: usize, x: &mut [f64]) {
    for i in 0..n {
        let mut s = x[i];
        for j in 0..i {
            s -= l[(i, j)] * x[j];
        }
        x[i] = s / l[(i, i)];
    }
}

/// Solves Lᵀ x = rhs in place.
fn backward_t<const NX: usize>(l: &SMatrix<f64, NX, NX>, n: usize, x: &mut [f64]) {
    for i in (0..n).rev() {
        let mut s = x[i];
        for j in i + 1..n {
            s -= l[(j, i)] * x[j];
        }
        x[i] = s / l[(i, i)];
    }
}

impl ActiveSet {
    /// The rows of A (n columns); each must have one or two entries.
    pub fn new(a: &CscMatrix<f64>, max_changes: u32, tol: f64) -> Result<ActiveSet, OscError> {
        let (m, n) = (a.m, a.n);
        let capacity = |rows| OscError::Capacity { rows, capacity: M_MAX };
        if m > M_MAX || n > NX_MAX {
            return Err(capacity(m.max(n)));
        }
        let mut entries = vec![[(0, 0.0); 2]; m];
        let mut len = vec![0; m];
        for c in 0..n {
            for k in a.colptr[c]..a.colptr[c + 1] {
                let r = a.rowval[k];
                if len[r] >= 2 {
                    return Err(OscError::Solver("active set: a constraint row with more than two entries".into()));
                }
                entries[r][len[r]] = (c, a.nzval[k]);
                len[r] += 1;
            }
        }
        let mut inv_norm = vec![0.0; m];
        for r in 0..m {
            let norm = entries[r][..len[r]].iter().map(|(_, v)| v * v).sum::<f64>().sqrt();
            if norm.is_nan() || norm <= 0.0 {
                return Err(OscError::Solver("active set: an empty constraint row".into()));
            }
            inv_norm[r] = 1.0 / norm;
        }
        Ok(ActiveSet {
            n,
            m,
            entries,
            len,
            inv_norm,
            w: [0; M_MAX],
            nw: 0,
            in_w: [false; M_MAX],
            max_changes,
            tol,
            v: [[0.0; NX_MAX]; NX_MAX],
            r: [[0.0; NX_MAX]; NX_MAX],
            z: [0.0; NX_MAX],
            col: [0.0; NX_MAX],
        })
    }

    /// The working set W (row indices of A, strongest first).
    pub fn working_set(&self) -> &[usize] {
        &self.w[..self.nw]
    }

    /// Empties W (the last accepted solution had no active row, or there was none).
    pub fn clear(&mut self) {
        self.nw = 0;
    }

    /// Sets W to `rows` (each < the number of rows, no repeats, at most [`M_MAX`]).
    pub fn set(&mut self, rows: &[usize]) -> Result<(), OscError> {
        let bad = |reason| Err(OscError::Setting { what: "active set guess", reason });
        if rows.len() > M_MAX {
            return bad("has more rows than the problem");
        }
        let mut seen = [false; M_MAX];
        for &r in rows {
            if r >= self.m {
                return bad("names a row the problem does not have");
            }
            if seen[r] {
                return bad("repeats a row");
            }
            seen[r] = true;
        }
        self.w[..rows.len()].copy_from_slice(rows);
        self.nw = rows.len();
        Ok(())
    }

    /// W from an interior-point solution: the rows (of a problem whose row i is this problem's
    /// row `offset + i`) whose multiplier z_i exceeds their slack s_i, largest multiplier first.
    pub fn set_from_solution(&mut self, s: &[f64], z: &[f64], offset: usize) {
        self.nw = 0;
        for (i, (si, zi)) in s.iter().zip(z).enumerate() {
            if zi > si && offset + i < self.m && self.nw < M_MAX {
                self.w[self.nw] = offset + i;
                self.nw += 1;
            }
        }
        self.w[..self.nw].sort_unstable_by(|&a, &b| z[b - offset].total_cmp(&z[a - offset]));
    }

    /// Row r of A times y.
    fn row_dot(&self, r: usize, y: &[f64]) -> (f64, f64) {
        let (mut dot, mut abs) = (0.0, 0.0);
        for &(c, v) in &self.entries[r][..self.len[r]] {
            dot += v * y[c];
            abs += (v * y[c]).abs();
        }
        (dot, abs)
    }

    /// Builds V and R for W, dropping the rows that are (numerically) dependent on earlier
    /// ones; returns |W| afterwards.
    fn factor<const NX: usize>(&mut self, l: &SMatrix<f64, NX, NX>) -> usize {
        let n = self.n;
        let mut k = 0;
        for idx in 0..self.nw {
            if k == n {
                break;
            }
            let row = self.w[idx];
            self.col[..n].fill(0.0);
            for &(c, v) in &self.entries[row][..self.len[row]] {
                self.col[c] = v;
            }
            forward(l, n, &mut self.col[..n]);
            let vv: f64 = self.col[..n].iter().map(|x| x * x).sum();
            // t = R⁻¹ (Vᵀ v), row k of R.
            let mut tt = 0.0;
            for j in 0..k {
                let mut g: f64 = (0..n).map(|i| self.v[j][i] * self.col[i]).sum();
                for i in 0..j {
                    g -= self.r[j][i] * self.r[k][i];
                }
                let t = g / self.r[j][j];
                self.r[k][j] = t;
                tt += t * t;
            }
            let d = vv - tt;
            if d.is_nan() || d <= PIVOT_TOL * vv {
                continue;
            }
            self.r[k][k] = d.sqrt();
            self.v[k][..n].copy_from_slice(&self.col[..n]);
            self.w[k] = row;
            k += 1;
        }
        self.nw = k;
        k
    }

    /// The equality-constrained solution for W into `y` and its multipliers into `z`.
    fn solve_eqp<const NX: usize>(&mut self, l: &SMatrix<f64, NX, NX>, b: &[f64], y: &mut [f64]) {
        let (n, k) = (self.n, self.nw);
        // R Rᵀ z = −b_W.
        for i in 0..k {
            let mut s = -b[self.w[i]];
            for j in 0..i {
                s -= self.r[i][j] * self.z[j];
            }
            self.z[i] = s / self.r[i][i];
        }
        for i in (0..k).rev() {
            let mut s = self.z[i];
            for j in i + 1..k {
                s -= self.r[j][i] * self.z[j];
            }
            self.z[i] = s / self.r[i][i];
        }
        // y = −L⁻ᵀ V z.
        for (i, yi) in y.iter_mut().enumerate().take(n) {
            *yi = -(0..k).map(|j| self.v[j][i] * self.z[j]).sum::<f64>();
        }
        backward_t(l, n, &mut y[..n]);
    }

    /// Tries W and up to `max_changes` corrections of it (module docs). `l` is the lower
    /// Cholesky factor of P (only its lower triangle is read), `b` the shifted right-hand side
    /// b′ (one entry per row). Returns true with the optimum in `y` (dim n) and W updated to its
    /// active rows, or false (W then holds the last tried set; `y` is scratch).
    pub fn solve<const NX: usize>(&mut self, l: &SMatrix<f64, NX, NX>, b: &[f64], y: &mut [f64]) -> bool {
        let (n, m) = (self.n, self.m);
        if n != NX || b.len() != m || y.len() != n {
            return false;
        }
        let mut changes = 0;
        loop {
            let k = self.factor(l);
            self.solve_eqp(l, b, y);
            if y.iter().any(|v| !v.is_finite()) {
                return false;
            }
            // Dual feasibility: the most negative multiplier, relative to the largest.
            let zmax = self.z[..k].iter().fold(0.0f64, |a, z| a.max(z.abs()));
            let (mut jmin, mut zmin) = (0, 0.0);
            for j in 0..k {
                if self.z[j] < zmin {
                    (jmin, zmin) = (j, self.z[j]);
                }
            }
            if zmin < -self.tol * (1.0 + zmax) {
                if changes >= self.max_changes {
                    return false;
                }
                self.w.copy_within(jmin + 1..k, jmin);
                self.nw = k - 1;
                changes += 1;
                continue;
            }
            // Primal feasibility of every row, equality on W.
            self.in_w[..m].fill(false);
            for &r in &self.w[..k] {
                self.in_w[r] = true;
            }
            let (mut worst, mut worst_row) = (0.0, None);
            for r in 0..m {
                let (ay, abs) = self.row_dot(r, y);
                let res = ay - b[r];
                let tol = self.tol * (1.0 + b[r].abs() + abs);
                if self.in_w[r] {
                    if res.abs() > tol {
                        return false;
                    }
                } else if res > tol && res * self.inv_norm[r] > worst {
                    (worst, worst_row) = (res * self.inv_norm[r], Some(r));
                }
            }
            let Some(row) = worst_row else { return true };
            if changes >= self.max_changes || k >= M_MAX {
                return false;
            }
            self.w[k] = row;
            self.nw = k + 1;
            changes += 1;
        }
    }
}
