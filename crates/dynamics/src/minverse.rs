//! The inverse mass matrix M⁻¹(q) from the tree-sparse factorisation M = LᵀL
//! (Featherstone, *Rigid Body Dynamics Algorithms*, §6.5, the "LTL" factorisation).
//!
//! Ordering the velocity coordinates so that every dof's parent dof has a lower index (true of
//! the model's depth-first order, the floating base's six dofs forming a chain), the factor L
//! has no fill-in: row k is non-zero only at k and its ancestors. L⁻¹ has the same sparsity, and
//! M⁻¹ = L⁻¹L⁻ᵀ sums only over the common ancestors of each pair. For Cassie (22 dofs, two legs
//! of 8 below a 6-dof base) that is about a third of the multiply-adds of a dense Cholesky
//! inverse.

use nalgebra::DMatrix;

use crate::data::Data;
use crate::error::StateError;
use crate::model::Model;

/// Marks "no parent" in [`Data::dof_parent`].
pub(crate) const NO_PARENT: usize = usize::MAX;

/// Parent of each velocity coordinate in the kinematic tree (`NO_PARENT` for the first base
/// dof): within a joint the previous dof, else the parent body's last dof.
pub(crate) fn dof_parents(model: &Model) -> Vec<usize> {
    let mut parent = vec![NO_PARENT; model.nv];
    for b in &model.bodies {
        let nv = b.joint.nv();
        for k in 0..nv {
            let iv = b.idx_v + k;
            if iv >= model.nv {
                continue;
            }
            parent[iv] = if k > 0 {
                iv - 1
            } else {
                b.parent.map_or(NO_PARENT, |p| {
                    let pb = &model.bodies[p];
                    pb.idx_v + pb.joint.nv() - 1
                })
            };
        }
    }
    parent
}

/// M⁻¹ (dim nv × nv) of the mass matrix in `data.mass_matrix` (compute it first, e.g. with
/// [`crba`](crate::crba) or [`compute_all_terms`](crate::compute_all_terms)). Writes
/// `data.mass_matrix_inverse`; no allocation. Fails with [`StateError::NotPositiveDefinite`] if
/// a pivot is not positive (M is not positive definite, or holds NaN).
pub fn mass_matrix_inverse<'a>(model: &Model, data: &'a mut Data) -> Result<&'a DMatrix<f64>, StateError> {
    let n = model.nv;
    if !data.fits(model) {
        return Err(StateError::Length { what: "data", expected: n, got: data.nv });
    }
    let parent = &data.dof_parent;
    let h = &mut data.factor;
    h.copy_from(&data.mass_matrix);
    // M = LᵀL in place (lower triangle of h), leaves first.
    for k in (0..n).rev() {
        let d = h[(k, k)];
        if !d.is_finite() || d <= 0.0 {
            return Err(StateError::NotPositiveDefinite { dof: k });
        }
        let a = d.sqrt();
        h[(k, k)] = a;
        let mut i = parent[k];
        while i != NO_PARENT {
            h[(k, i)] /= a;
            i = parent[i];
        }
        let mut i = parent[k];
        while i != NO_PARENT {
            let lki = h[(k, i)];
            let mut j = i;
            while j != NO_PARENT {
                h[(i, j)] -= lki * h[(k, j)];
                j = parent[j];
            }
            i = parent[i];
        }
    }
    // X = L⁻¹, row by row from the root: X[k][j] = (δ_kj − Σ_{m ∈ anc(k)} L[k][m] X[m][j]) / L[k][k]
    // for j on k's path to the root (X[m][j] ≠ 0 only for j an ancestor of m or m itself).
    let x = &mut data.factor_inverse;
    x.fill(0.0);
    for k in 0..n {
        let lkk = h[(k, k)];
        x[(k, k)] = 1.0 / lkk;
        let mut j = parent[k];
        while j != NO_PARENT {
            let mut s = 0.0;
            let mut m = parent[k];
            while m != NO_PARENT && m >= j {
                s += h[(k, m)] * x[(m, j)];
                m = parent[m];
            }
            x[(k, j)] = -s / lkk;
            j = parent[j];
        }
    }
    // M⁻¹ = X Xᵀ: (i, j) = Σ_k X[i][k] X[j][k] over k on both paths (k ≤ min(i, j)).
    let minv = &mut data.mass_matrix_inverse;
    for i in 0..n {
        for j in 0..=i {
            let mut s = 0.0;
            let mut k = j;
            while k != NO_PARENT {
                s += x[(i, k)] * x[(j, k)];
                k = parent[k];
            }
            minv[(i, j)] = s;
            minv[(j, i)] = s;
        }
    }
    Ok(&data.mass_matrix_inverse)
}
