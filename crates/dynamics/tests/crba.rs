//! Mass matrix: symmetry, positive definiteness, columns against RNEA, armature.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use dynamics::{Data, crba, rnea};
use nalgebra::DMatrix;

#[test]
fn mass_matrix_columns_equal_rnea_with_unit_accelerations() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let mut rng = common::rng(1);
    let zero = vec![0.0; model.nv];
    for _ in 0..50 {
        let (q, _) = common::random_state(model, &mut rng);
        let m = crba(model, &mut data, &q).unwrap().clone();
        let g = rnea(model, &mut data, &q, &zero, &zero).unwrap().clone();
        for k in 0..model.nv {
            let mut a = zero.clone();
            a[k] = 1.0;
            let tau = rnea(model, &mut data, &q, &zero, &a).unwrap();
            for r in 0..model.nv {
                let expected = tau[r] - g[r] + if r == k { model.dof[k].armature } else { 0.0 };
                assert!((m[(r, k)] - expected).abs() < 1e-10, "M[{r},{k}] = {} vs RNEA {}", m[(r, k)], expected);
            }
        }
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite() {
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let mut rng = common::rng(2);
    for _ in 0..100 {
        let (q, _) = common::random_state(model, &mut rng);
        let m: DMatrix<f64> = crba(model, &mut data, &q).unwrap().clone();
        assert!((&m - m.transpose()).amax() < 1e-14);
        let eig = m.symmetric_eigenvalues();
        assert!(eig.min() > 0.0, "smallest eigenvalue {}", eig.min());
        // The base translation block is the total mass times identity.
        for k in 0..3 {
            assert!((m[(k, k)] - model.total_mass()).abs() < 1e-12);
        }
    }
}

#[test]
fn armature_adds_exactly_to_the_diagonal() {
    let cassie = common::cassie();
    let mut bare = cassie.model.clone();
    for d in bare.dof.iter_mut() {
        d.armature = 0.0;
    }
    let mut data = Data::new(&cassie.model);
    let mut data_bare = Data::new(&bare);
    let (q, _) = common::random_state(&bare, &mut common::rng(3));
    let m = crba(&cassie.model, &mut data, &q).unwrap().clone();
    let m0 = crba(&bare, &mut data_bare, &q).unwrap().clone();
    let diff = m - m0;
    let mut armature_sum = 0.0;
    for r in 0..22 {
        for c in 0..22 {
            let expected = if r == c { cassie.model.dof[r].armature } else { 0.0 };
            assert!((diff[(r, c)] - expected).abs() < 1e-14);
        }
        armature_sum += cassie.model.dof[r].armature;
    }
    // Five motor joints per leg: 2 × (0.038125 + 0.038125 + 0.09344 + 0.09344 + 0.01225).
    assert!((armature_sum - 2.0 * (0.038125 * 2.0 + 0.09344 * 2.0 + 0.01225)).abs() < 1e-12, "{armature_sum}");
}

/// The tree-sparse M⁻¹ (LTL factorisation) is the inverse: M·M⁻¹ = I and it equals a dense
/// Cholesky inverse, on random states; a matrix that is not positive definite is refused.
#[test]
fn mass_matrix_inverse_is_the_inverse() {
    use dynamics::{StateError, mass_matrix_inverse};
    let cassie = common::cassie();
    let model = &cassie.model;
    let mut data = Data::new(model);
    let mut rng = common::rng(12);
    let n = model.nv;
    for _ in 0..50 {
        let (q, _) = common::random_state(model, &mut rng);
        let m = crba(model, &mut data, &q).unwrap().clone();
        let minv = mass_matrix_inverse(model, &mut data).unwrap().clone();
        let eye = &m * &minv;
        let dense = m.clone().cholesky().unwrap().inverse();
        let scale = dense.amax();
        for r in 0..n {
            for c in 0..n {
                let e = if r == c { 1.0 } else { 0.0 };
                assert!((eye[(r, c)] - e).abs() < 1e-10, "(M M⁻¹)[{r},{c}] = {}", eye[(r, c)]);
                assert!((minv[(r, c)] - dense[(r, c)]).abs() < 1e-11 * scale, "M⁻¹[{r},{c}] {} vs {}", minv[(r, c)], dense[(r, c)]);
            }
        }
        // An exactly symmetric result.
        assert_eq!(minv, minv.transpose());
    }
    // A zeroed diagonal entry: not positive definite.
    data.mass_matrix[(20, 20)] = -1.0;
    assert!(matches!(mass_matrix_inverse(model, &mut data), Err(StateError::NotPositiveDefinite { dof: 20 })));
    data.mass_matrix[(20, 20)] = f64::NAN;
    assert!(matches!(mass_matrix_inverse(model, &mut data), Err(StateError::NotPositiveDefinite { .. })));
}
