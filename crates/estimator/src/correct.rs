//! Correction from leg kinematics, contact augmentation (touchdown) and marginalisation
//! (liftoff) (Hartley et al. 2020, §V-B "right-invariant observation", §V-D augmentation).
//!
//! Measurement of contact i: `p_rel = Rᵀ(d_i − p) + n`, n ~ N(0, cov), in the IMU frame — the
//! form Y = X⁻¹b + V. With X_true = Exp(ξ)X̂ the innovation
//! `z = R̂ p_rel − (d̂_i − p̂) = η_Rᵀ(ξ_d − ξ_p) + R̂ n ≈ H ξ + R̂ n`, where H has exactly two
//! nonzero 3×3 blocks per contact, −I at ξ_p and +I at ξ_{d_i}, and no state dependence.
//! So P Hᵀ is a column difference of P, S = H P Hᵀ + N a 3K×3K matrix, and the Joseph update
//! costs two 21×3K×21 products.

use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

use crate::Iekf;
use crate::ekf::translate_covariance;
use crate::error::{EkfStatus, MeasurementFault};
use crate::state::{CONTACT, Covariance, DIM, ErrorVector, GYRO_BIAS, ImuState, MAX_CONTACTS, POS, ROT, VEL};

/// One foot's leg-kinematics input to [`Iekf::correct`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactMeasurement {
    /// Whether the foot is in contact (e.g. from [`crate::ContactDetector`]).
    pub in_contact: bool,
    /// Contact point (rear point of the foot) relative to the IMU, expressed in the IMU frame (m).
    pub p_rel: Vector3<f64>,
    /// Covariance of `p_rel` (m²), IMU frame; typically J·(0.017² I)·Jᵀ from the leg Jacobian.
    pub cov: Matrix3<f64>,
}

impl ContactMeasurement {
    /// A foot not in contact (its position and covariance are ignored).
    pub const NONE: Self =
        Self { in_contact: false, p_rel: Vector3::new(0.0, 0.0, 0.0), cov: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0) };

    fn check(&self, foot: usize, max_dist: f64) -> Result<(), MeasurementFault> {
        if !self.p_rel.iter().all(|x| x.is_finite()) {
            return Err(MeasurementFault::NonFinitePosition(foot));
        }
        if self.p_rel.norm() > max_dist {
            return Err(MeasurementFault::OutOfRange(foot));
        }
        if !self.cov.iter().all(|x| x.is_finite()) {
            return Err(MeasurementFault::NonFiniteCovariance(foot));
        }
        if (0..3).any(|k| self.cov[(k, k)] < 0.0) {
            return Err(MeasurementFault::NegativeVariance(foot));
        }
        Ok(())
    }
}

/// Zero the rows and columns of contact `i` (marginalisation of a Gaussian).
pub(crate) fn zero_contact_block(p: &mut Covariance, i: usize) {
    p.fixed_rows_mut::<3>(CONTACT[i]).fill(0.0);
    p.fixed_columns_mut::<3>(CONTACT[i]).fill(0.0);
}

/// Add contact `i` at d = p + R p_rel. Its error is ξ_d = ξ_p − R̂ n, so
/// P_{d,·} = P_{p,·} and P_{dd} = P_{pp} + R̂ cov R̂ᵀ (Hartley et al. 2020, eq. (52)).
pub(crate) fn augment_contact(x: &mut ImuState, p: &mut Covariance, i: usize, m: &ContactMeasurement) {
    let c = CONTACT[i];
    x.contacts[i] = x.position + x.rotation * m.p_rel;
    x.active[i] = true;
    let row: SMatrix<f64, 3, DIM> = p.fixed_rows::<3>(POS).into_owned();
    p.fixed_rows_mut::<3>(c).copy_from(&row);
    let col: SMatrix<f64, DIM, 3> = p.fixed_columns::<3>(POS).into_owned();
    p.fixed_columns_mut::<3>(c).copy_from(&col);
    let n = sym(&(x.rotation * sym(&m.cov) * x.rotation.transpose()));
    let blk = p.fixed_view::<3, 3>(POS, POS) + n;
    p.fixed_view_mut::<3, 3>(c, c).copy_from(&blk);
}

fn sym(m: &Matrix3<f64>) -> Matrix3<f64> {
    (m + m.transpose()) * 0.5
}

/// Stacked Kalman update for `M = 3·n` rows, contacts `slots[..n]`. Returns δ and the Joseph
/// covariance `(I−KH)P(I−KH)ᵀ + KNKᵀ`, or `None` if S is not positive definite.
fn kalman_update<const M: usize>(
    x: &ImuState,
    p: &Covariance,
    slots: &[usize],
    meas: &[ContactMeasurement; MAX_CONTACTS],
) -> Option<(ErrorVector, Covariance)> {
    let mut c = SMatrix::<f64, DIM, M>::zeros(); // P Hᵀ
    let mut z = SVector::<f64, M>::zeros();
    let mut n = SMatrix::<f64, M, M>::zeros();
    for (k, &i) in slots.iter().enumerate() {
        let col = p.fixed_columns::<3>(CONTACT[i]) - p.fixed_columns::<3>(POS);
        c.fixed_columns_mut::<3>(3 * k).copy_from(&col);
        let zi = x.rotation * meas[i].p_rel - (x.contacts[i] - x.position);
        z.fixed_rows_mut::<3>(3 * k).copy_from(&zi);
        let ni = x.rotation * sym(&meas[i].cov) * x.rotation.transpose();
        n.fixed_view_mut::<3, 3>(3 * k, 3 * k).copy_from(&ni);
    }
    let mut hc = SMatrix::<f64, M, M>::zeros(); // H P Hᵀ
    for (k, &i) in slots.iter().enumerate() {
        let rows = c.fixed_rows::<3>(CONTACT[i]) - c.fixed_rows::<3>(POS);
        hc.fixed_rows_mut::<3>(3 * k).copy_from(&rows);
    }
    let s = n + (hc + hc.transpose()) * 0.5;
    let chol = s.cholesky()?;
    let kt: SMatrix<f64, M, DIM> = chol.solve(&c.transpose()); // Kᵀ = S⁻¹ (P Hᵀ)ᵀ
    let k = kt.transpose();
    let delta = k * z;
    let mut p1 = *p;
    p1.gemm(-1.0, &k, &c.transpose(), 1.0); // (I − KH) P
    let mut d = SMatrix::<f64, DIM, M>::zeros(); // P1 Hᵀ
    for (j, &i) in slots.iter().enumerate() {
        let col = p1.fixed_columns::<3>(CONTACT[i]) - p1.fixed_columns::<3>(POS);
        d.fixed_columns_mut::<3>(3 * j).copy_from(&col);
    }
    let kn_minus_d = k * n - d;
    p1.gemm(1.0, &kn_minus_d, &kt, 1.0); // P1 − P1HᵀKᵀ + KNKᵀ
    let out = (p1 + p1.transpose()) * 0.5;
    Some((delta, out))
}

/// Scalar Kalman update of a measurement `z ≈ H ξ + n`, n ~ N(0, r), H given by its nonzero
/// entries (index, value), correcting only the error-state entries `VEL..CONTACT_END` (a
/// Schmidt "consider" update: the gain's rotation and bias rows are zero). Joseph form
/// `(I−KH)P(I−KH)ᵀ + KrKᵀ = P − K cᵀ − c Kᵀ + s K Kᵀ` (c = P Hᵀ, s = H P Hᵀ + r), valid for
/// any gain. Returns false (nothing changed) if s is not positive.
fn scalar_update(x: &mut ImuState, p: &mut Covariance, h: &[(usize, f64)], z: f64, r: f64) -> bool {
    let mut c = ErrorVector::zeros();
    for &(j, hj) in h {
        c += p.column(j) * hj;
    }
    let s = h.iter().map(|&(j, hj)| hj * c[j]).sum::<f64>() + r;
    if !(s.is_finite() && s > 0.0) {
        return false;
    }
    let mut k = c / s;
    k.rows_mut(ROT, VEL - ROT).fill(0.0);
    k.rows_mut(GYRO_BIAS, DIM - GYRO_BIAS).fill(0.0);
    x.retract(&(k * z));
    let kc = k * c.transpose();
    let mut p1 = *p - kc - kc.transpose();
    p1.ger(s, &k, &k, 1.0);
    *p = (p1 + p1.transpose()) * 0.5;
    true
}

/// Flat-ground prior on contact `i` (active): its world height is `height` ± `std`. With
/// X_true = Exp(ξ)X̂, d_true ≈ d̂ + ξ_R × d̂ + ξ_d, so the innovation `height − d̂_z` has
/// H = [d̂_y, −d̂_x, 0] at ξ_R and e_z at ξ_{d_i}; only the latter is used (see below). The rotation and the biases are not corrected
/// by it (consider states): far from the origin the rotation column is large (|d̂| m/rad), and
/// the prior's error (where the rolling foot's rear point really is at touchdown, ±1 cm, not
/// white over strides) leaked into roll/pitch — MuJoCo running: tilt RMS 0.40° → 0.53–0.76°
/// with a full update. Tilt is observable from the IMU and leg kinematics already.
fn ground_update(x: &mut ImuState, p: &mut Covariance, i: usize, height: f64, std: f64) -> bool {
    let d = x.contacts[i];
    // The rotation column is left out of H (the residual is taken as translation error): with it,
    // the filter explains ever more of the residual by the tilt error it cannot correct here as the
    // robot moves away from the origin, and the height drifted again (closed loop: −5 cm at 27 m).
    let h = [(CONTACT[i] + 2, 1.0)];
    scalar_update(x, p, &h, height - d.z, std * std)
}

impl Iekf {
    /// Correct with leg kinematics and manage contacts, in this order: feet that lifted off are
    /// marginalised out; feet that stay in contact give one stacked right-invariant update
    /// (Joseph form); feet that touched down are augmented at p + R p_rel (no leg update from
    /// them this tick) and, if `ground_height_std > 0`, their height is measured as
    /// `ground_height` (the flat-ground prior). Any invalid in-contact measurement rejects the whole call, state unchanged.
    pub fn correct(&mut self, feet: &[ContactMeasurement; MAX_CONTACTS]) -> EkfStatus {
        for (i, m) in feet.iter().enumerate() {
            if m.in_contact
                && let Err(f) = m.check(i, self.settings.max_contact_distance)
            {
                return EkfStatus::RejectedMeasurement(f);
            }
        }
        let mut x = self.state;
        let mut p = self.cov;
        let mut slots = [0usize; MAX_CONTACTS];
        let mut n = 0;
        for i in 0..MAX_CONTACTS {
            if x.active[i] && !feet[i].in_contact {
                x.active[i] = false;
                x.contacts[i] = Vector3::zeros();
                zero_contact_block(&mut p, i);
            } else if x.active[i] {
                slots[n] = i;
                n += 1;
            }
        }
        let upd = match n {
            1 => kalman_update::<3>(&x, &p, &slots[..1], feet),
            2 => kalman_update::<6>(&x, &p, &slots[..2], feet),
            _ => None,
        };
        if n > 0 {
            let Some((delta, p_new)) = upd else {
                return EkfStatus::NumericalFailure;
            };
            x.retract(&delta);
            p = p_new;
        }
        let mut shift = Vector3::zeros();
        for i in 0..MAX_CONTACTS {
            if !x.active[i] && feet[i].in_contact {
                augment_contact(&mut x, &mut p, i, &feet[i]);
                let g = self.settings.ground_height_std;
                if g > 0.0 {
                    if self.settings.ground_prior_at_contact {
                        // Origin under the new contact: the prior's rotation column vanishes.
                        let c = Vector3::new(x.contacts[i].x, x.contacts[i].y, 0.0);
                        p = translate_covariance(&p, &x.active, &c);
                        x.translate(&(-c));
                        shift += c;
                    }
                    if !ground_update(&mut x, &mut p, i, self.settings.ground_height, g) {
                        return EkfStatus::NumericalFailure;
                    }
                }
            }
        }
        if !x.is_finite() || !p.iter().all(|v| v.is_finite()) {
            return EkfStatus::NumericalFailure;
        }
        self.state = x;
        self.cov = p;
        self.origin += shift;
        EkfStatus::Ok
    }
}
