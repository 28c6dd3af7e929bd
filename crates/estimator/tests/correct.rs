//! Correction: H by finite differences, the block-structured Joseph update against a dense
//! textbook update, contact augmentation (touchdown) and marginalisation (liftoff).
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod common;

use common::{p_rel, sample_covariance, sample_state};
use estimator::state::{CONTACT, POS};
use estimator::{ContactMeasurement, Covariance, EkfSettings, EkfStatus, ErrorVector, Iekf};
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

fn meas_cov() -> Matrix3<f64> {
    Matrix3::new(2e-5, 1e-6, 0.0, 1e-6, 1e-5, -2e-6, 0.0, -2e-6, 3e-5)
}

/// The innovation z(ξ) = R̂ p_rel(Exp(ξ)X̂) − (d̂ − p̂) has Jacobian −I at ξ_p, +I at ξ_d, 0 elsewhere.
#[test]
fn measurement_jacobian_by_finite_differences() {
    let x_hat = sample_state(0.4);
    let h = 1e-6;
    for i in 0..2 {
        for k in 0..21 {
            let mut e = ErrorVector::zeros();
            e[k] = h;
            let mut x = x_hat;
            x.retract(&e);
            let z = x_hat.rotation * p_rel(&x, &x.contacts[i]) - (x_hat.contacts[i] - x_hat.position);
            let col = z / h;
            let mut expected = Vector3::zeros();
            if (POS..POS + 3).contains(&k) {
                expected[k - POS] = -1.0;
            }
            if (CONTACT[i]..CONTACT[i] + 3).contains(&k) {
                expected[k - CONTACT[i]] = 1.0;
            }
            assert!((col - expected).amax() < 1e-5, "contact {i}, column {k}: {col:?}");
        }
    }
}

fn dense(p: &Covariance) -> DMatrix<f64> {
    DMatrix::from_column_slice(21, 21, p.as_slice())
}

/// Both feet in contact: the filter's update equals the dense Joseph form with a dense H.
#[test]
fn joseph_update_matches_dense_textbook() {
    let mut ekf = Iekf::new(EkfSettings::default()).unwrap();
    let x = sample_state(1.1);
    let p = sample_covariance(0.6);
    assert_eq!(ekf.set_state(x, p), EkfStatus::Ok);
    let offs = [Vector3::new(0.01, -0.02, 0.005), Vector3::new(-0.003, 0.004, 0.01)];
    let feet = [0, 1].map(|i| ContactMeasurement { in_contact: true, p_rel: p_rel(&x, &x.contacts[i]) + offs[i], cov: meas_cov() });
    assert_eq!(ekf.correct(&feet), EkfStatus::Ok);
    let mut h = DMatrix::<f64>::zeros(6, 21);
    let mut n = DMatrix::<f64>::zeros(6, 6);
    let mut z = DVector::<f64>::zeros(6);
    for i in 0..2 {
        for k in 0..3 {
            h[(3 * i + k, POS + k)] = -1.0;
            h[(3 * i + k, CONTACT[i] + k)] = 1.0;
        }
        n.view_mut((3 * i, 3 * i), (3, 3)).copy_from(&(x.rotation * meas_cov() * x.rotation.transpose()));
        z.rows_mut(3 * i, 3).copy_from(&(x.rotation * feet[i].p_rel - (x.contacts[i] - x.position)));
    }
    let pd = dense(&p);
    let s = &h * &pd * h.transpose() + &n;
    let k = &pd * h.transpose() * s.try_inverse().unwrap();
    let ikh = DMatrix::<f64>::identity(21, 21) - &k * &h;
    let p_exp = &ikh * &pd * ikh.transpose() + &k * &n * k.transpose();
    let got = dense(&ekf.covariance());
    assert!((&got - &p_exp).amax() < 1e-14, "{}", (&got - &p_exp).amax());
    let delta = ErrorVector::from_column_slice((&k * &z).as_slice());
    let mut x_exp = x;
    x_exp.retract(&delta);
    let st = ekf.state();
    assert!((st.position - x_exp.position).amax() < 1e-14);
    assert!((st.velocity - x_exp.velocity).amax() < 1e-14);
    assert!((st.rotation - x_exp.rotation).amax() < 1e-14);
    assert!((st.gyro_bias - x_exp.gyro_bias).amax() < 1e-14);
    assert!((st.accel_bias - x_exp.accel_bias).amax() < 1e-14);
}

/// Touchdown adds d = p + R p_rel with P_dd = P_pp + R cov Rᵀ and P_d· = P_p·; a second
/// touchdown is correlated with the first through the position block.
#[test]
fn touchdown_augments_contact() {
    let mut ekf = Iekf::new(EkfSettings::default()).unwrap();
    let mut x = sample_state(0.7);
    x.active = [false, false];
    assert_eq!(ekf.set_state(x, sample_covariance(0.3)), EkfStatus::Ok);
    let p_before = ekf.covariance();
    let rel = Vector3::new(0.05, 0.12, -0.88);
    let foot = ContactMeasurement { in_contact: true, p_rel: rel, cov: meas_cov() };
    assert_eq!(ekf.correct(&[ContactMeasurement::NONE, foot]), EkfStatus::Ok);
    assert_eq!(ekf.contact_flags(), [false, true]);
    let st = ekf.state();
    assert!((st.contacts[1] - (x.position + x.rotation * rel)).amax() < 1e-15);
    assert_eq!((st.position, st.rotation, st.velocity), (x.position, x.rotation, x.velocity));
    let p = ekf.covariance();
    let c = CONTACT[1];
    let n = x.rotation * meas_cov() * x.rotation.transpose();
    assert!((p.fixed_view::<3, 3>(c, c) - p_before.fixed_view::<3, 3>(POS, POS) - n).amax() < 1e-15);
    for j in (0..21).filter(|j| !(c..c + 3).contains(j)) {
        for r in 0..3 {
            assert_eq!(p[(c + r, j)], p_before[(POS + r, j)]);
            assert_eq!(p[(j, c + r)], p_before[(j, POS + r)]);
        }
    }
    assert_eq!(p.fixed_rows::<3>(CONTACT[0]).amax(), 0.0);
    assert_eq!(p, p.transpose());
}

/// Liftoff marginalises the contact: its rows/columns become zero and every other entry of P
/// and of the state is bit-identical.
#[test]
fn liftoff_removes_contact_and_keeps_other_blocks() {
    let mut ekf = Iekf::new(EkfSettings::default()).unwrap();
    let x = sample_state(-0.4);
    assert_eq!(ekf.set_state(x, sample_covariance(1.3)), EkfStatus::Ok);
    let p_before = ekf.covariance();
    // Foot 0 lifts off, foot 1 is not in contact either: no update, only marginalisation.
    assert_eq!(ekf.correct(&[ContactMeasurement::NONE; 2]), EkfStatus::Ok);
    assert_eq!(ekf.contact_flags(), [false, false]);
    let p = ekf.covariance();
    for i in 0..21 {
        for j in 0..21 {
            let in_contact = |k: usize| k >= CONTACT[0] && k < CONTACT[1] + 3;
            let expected = if in_contact(i) || in_contact(j) { 0.0 } else { p_before[(i, j)] };
            assert_eq!(p[(i, j)], expected, "({i},{j})");
        }
    }
    let st = ekf.state();
    assert_eq!((st.position, st.rotation, st.gyro_bias), (x.position, x.rotation, x.gyro_bias));
    // One foot lifts off while the other stays: the result equals marginalising first, then
    // updating with the remaining foot alone.
    let mut a = Iekf::new(EkfSettings::default()).unwrap();
    let mut b = a.clone();
    assert_eq!(a.set_state(x, p_before), EkfStatus::Ok);
    let foot1 = ContactMeasurement { in_contact: true, p_rel: p_rel(&x, &x.contacts[1]) + Vector3::new(0.01, 0.0, -0.01), cov: meas_cov() };
    assert_eq!(a.correct(&[ContactMeasurement::NONE, foot1]), EkfStatus::Ok);
    let mut x1 = x;
    x1.active = [false, true];
    assert_eq!(b.set_state(x1, p_before), EkfStatus::Ok);
    assert_eq!(b.correct(&[ContactMeasurement::NONE, foot1]), EkfStatus::Ok);
    assert_eq!(a.covariance(), b.covariance());
    assert_eq!(a.state(), b.state());
}

/// The flat-ground prior (`ground_height_std > 0`): on touchdown, after the augmentation, one
/// scalar update of the new contact's height, rotation and biases not corrected (Schmidt), the
/// rotation column of H dropped. Checked against a dense Joseph update whose H is taken by finite
/// differences of d_z(Exp(ξ)X̂) (rotation columns zeroed); off (the default) changes nothing.
#[test]
fn ground_prior_on_touchdown_matches_dense_scalar_update() {
    let (height, std) = (0.02, 0.005);
    let on = EkfSettings { ground_height_std: std, ground_height: height, ..EkfSettings::default() };
    let mut x = sample_state(0.7);
    x.active = [false, false];
    let rel = Vector3::new(0.05, 0.12, -0.88);
    let foot = ContactMeasurement { in_contact: true, p_rel: rel, cov: meas_cov() };
    // Reference: the augmentation alone (prior off), then the dense update.
    let mut off = Iekf::new(EkfSettings::default()).unwrap();
    assert_eq!(off.set_state(x, sample_covariance(0.3)), EkfStatus::Ok);
    assert_eq!(off.correct(&[ContactMeasurement::NONE, foot]), EkfStatus::Ok);
    let (xa, pa) = (off.state(), off.covariance());
    assert!((xa.contacts[1] - (x.position + x.rotation * rel)).amax() < 1e-15, "off: plain augmentation");
    let mut h = DVector::<f64>::zeros(21);
    for j in 0..21 {
        let e = 1e-7;
        let (mut xp, mut xm) = (xa, xa);
        let mut d = ErrorVector::zeros();
        d[j] = e;
        xp.retract(&d);
        xm.retract(&(-d));
        h[j] = (xp.contacts[1].z - xm.contacts[1].z) / (2.0 * e);
    }
    for j in 0..3 {
        h[j] = 0.0; // the rotation column is left out of H (translation-only residual)
    }
    let p = dense(&pa);
    let s = (h.transpose() * &p * &h)[(0, 0)] + std * std;
    let mut k = &p * &h / s;
    for j in (0..3).chain(15..21) {
        k[j] = 0.0; // rotation and biases are consider states (Schmidt update)
    }
    let delta = &k * (height - xa.contacts[1].z);
    let i_kh = DMatrix::<f64>::identity(21, 21) - &k * h.transpose();
    let p_ref = &i_kh * &p * i_kh.transpose() + &k * k.transpose() * (std * std);
    let mut x_ref = xa;
    x_ref.retract(&ErrorVector::from_iterator(delta.iter().copied()));

    let mut ekf = Iekf::new(on).unwrap();
    assert_eq!(ekf.set_state(x, sample_covariance(0.3)), EkfStatus::Ok);
    assert_eq!(ekf.correct(&[ContactMeasurement::NONE, foot]), EkfStatus::Ok);
    let (xg, pg) = (ekf.state(), ekf.covariance());
    assert!((xg.contacts[1] - x_ref.contacts[1]).amax() < 1e-9);
    assert!((xg.position - x_ref.position).amax() < 1e-9 && (xg.rotation - xa.rotation).amax() < 1e-14, "rotation untouched");
    assert!((dense(&pg) - p_ref).amax() < 1e-9 * p.amax().max(1.0));
    assert_eq!(pg.fixed_rows::<3>(CONTACT[0]).amax(), 0.0, "the inactive contact stays out");
    // The new contact's height moved toward the ground, and its error variance shrank.
    let cz = CONTACT[1] + 2;
    assert!((xg.contacts[1].z - height).abs() < (xa.contacts[1].z - height).abs());
    assert!(pg[(cz, cz)] < pa[(cz, cz)]);
    // A contact already in the state is not measured again (only touchdowns are).
    let before = (ekf.state(), ekf.covariance());
    let mut again = ekf.clone();
    let mut plain = Iekf::new(EkfSettings::default()).unwrap();
    assert_eq!(plain.set_state(before.0, before.1), EkfStatus::Ok);
    let foot2 = ContactMeasurement { p_rel: p_rel(&before.0, &before.0.contacts[1]) + Vector3::new(0.0, 0.0, 0.003), ..foot };
    assert_eq!(again.correct(&[ContactMeasurement::NONE, foot2]), EkfStatus::Ok);
    assert_eq!(plain.correct(&[ContactMeasurement::NONE, foot2]), EkfStatus::Ok);
    assert!((again.state().position - plain.state().position).amax() < 1e-15);
    assert!(EkfSettings::from_toml_str("ground_height_std = -1.0").is_err());
}
