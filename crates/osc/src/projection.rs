//! The impact-invariant projection (paper eq. 9–12, spec §3).
//!
//! With J_c the incoming stance foot's contact rows (both points, 3 rows each) and J_h the
//! holonomic rows, an impulse changes the velocity by Δv = M⁻¹(J_cᵀλ_c + J_hᵀλ_h) with
//! J_h(v + Δv) = 0. For a state on the constraint manifold (J_h v = 0) this is
//! Δv = G λ_c with G = (I − M⁻¹J_hᵀ(J_h M⁻¹J_hᵀ)⁻¹J_h) M⁻¹J_cᵀ: the holonomic rows are eliminated
//! exactly instead of being stacked into J_λ. The projection finds the impulse that best explains
//! the stacked velocity error e = ẏ_des − ẏ of the projected objectives,
//! λ* = argmin ‖J_y G λ − e‖ (minimum-norm pseudo-inverse), and the controller uses the error
//! e − α J_y G λ* (eq. 11), i.e. the velocity correction v_proj = α G λ* (eq. 12 blends by α).

use nalgebra::{SMatrix, SVector};

use crate::{NV, NY_MAX};

/// Scratch and result of one projection.
pub struct Projection {
    /// J_y G for the projected rows (unused rows zero).
    pub a: SMatrix<f64, NY_MAX, 6>,
    /// Stacked velocity errors of the projected rows.
    pub e: SVector<f64, NY_MAX>,
    /// The fitted impulse λ* (N·s, yaw frame; front then rear point).
    pub impulse: SVector<f64, 6>,
    /// Velocity correction v_proj = α G λ* (dim nv).
    pub correction: SVector<f64, NV>,
}

impl Default for Projection {
    fn default() -> Self {
        Projection { a: SMatrix::zeros(), e: SVector::zeros(), impulse: SVector::zeros(), correction: SVector::zeros() }
    }
}

impl Projection {
    /// Solves the least-squares problem for the rows loaded in `a` and `e` and sets the
    /// correction α G λ*. Singular values below `rank_tol` × the largest are cut. Returns false
    /// (and a zero correction) if the data is not finite.
    pub fn solve(&mut self, g: &SMatrix<f64, NV, 6>, alpha: f64, rank_tol: f64) -> bool {
        self.correction.fill(0.0);
        self.impulse.fill(0.0);
        if !self.a.iter().chain(self.e.iter()).all(|x| x.is_finite()) || !alpha.is_finite() {
            return false;
        }
        // Minimum-norm least squares by the eigen-decomposition of the 6 × 6 normal matrix
        // AᵀA = V diag(σ²) Vᵀ: λ = Σ_{σ_i > tol σ_max} v_i v_iᵀ Aᵀe / σ_i². A has rank 5 for a line
        // foot (the internal force between its two points moves nothing), so the cut is needed.
        let ata = self.a.transpose() * self.a;
        let ate = self.a.transpose() * self.e;
        let eig = ata.symmetric_eigen();
        let smax2 = eig.eigenvalues.max();
        if smax2 <= 0.0 {
            return true;
        }
        let cut = (rank_tol * rank_tol) * smax2;
        let mut l = SVector::<f64, 6>::zeros();
        for i in 0..6 {
            let s2 = eig.eigenvalues[i];
            if s2 > cut {
                let vi = eig.eigenvectors.column(i);
                l += vi * (vi.dot(&ate) / s2);
            }
        }
        self.impulse = l;
        self.correction = g * l * alpha;
        true
    }
}
