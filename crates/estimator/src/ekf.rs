//! The right-invariant EKF: construction, reset, IMU propagation and accessors.

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

use crate::error::{DtFault, EkfStatus, ImuFault, PoseFault};
use crate::lie::skew;
use crate::propagate::{NoiseVariances, propagate_covariance};
use crate::state::{ACCEL_BIAS, CONTACT, Covariance, GYRO_BIAS, ImuState, MAX_CONTACTS, POS, ROT, VEL};
use crate::{EkfSettings, EstimatorError};

/// Contact-aided right-invariant EKF on SE_{2+K}(3) × R⁶ (Hartley et al. 2020), K ≤ 2.
///
/// All storage is fixed-size: after [`Iekf::new`] no method allocates.
///
/// The state is kept in a frame translated from the world by [`Iekf::origin`] (see
/// `EkfSettings::recenter_distance`); [`Iekf::state`], [`Iekf::covariance`] and the outputs are
/// in the world frame, [`Iekf::local_state`] and [`Iekf::local_covariance`] in the filter's.
#[derive(Clone, Debug)]
pub struct Iekf {
    pub(crate) settings: EkfSettings,
    pub(crate) noise: NoiseVariances,
    pub(crate) gravity: Vector3<f64>,
    /// IMU position in the pelvis frame (m).
    pub(crate) imu_in_pelvis: Vector3<f64>,
    /// Rotation pelvis ← IMU.
    pub(crate) imu_rot_in_pelvis: Matrix3<f64>,
    /// State in the filter's frame: world positions minus `origin`.
    pub(crate) state: ImuState,
    /// Error covariance in the filter's frame.
    pub(crate) cov: Covariance,
    /// World position of the filter frame's origin (m; horizontal, z = 0).
    pub(crate) origin: Vector3<f64>,
    /// Last accepted gyro sample (rad/s, IMU frame), for the output's angular velocity.
    pub(crate) last_gyro: Vector3<f64>,
}

/// The covariance of the right-invariant error after the frame's origin moves by `c` (positions
/// become p − c): ξ_p' = ξ_p − [c]× ξ_R and the same for each active contact, all else unchanged
/// (ξ' = Ad_G ξ for the translation G, exact). P' = T P Tᵀ with T = I − [c]× in the (position,
/// rotation) and (active contact, rotation) blocks: T applied by 3-row blocks to P, then to the
/// transpose of T P (P is symmetric).
pub(crate) fn translate_covariance(p: &Covariance, active: &[bool; MAX_CONTACTS], c: &Vector3<f64>) -> Covariance {
    let cx = skew(c);
    let apply_t = |m: &mut Covariance| {
        let rot_rows = m.fixed_rows::<3>(ROT).into_owned();
        let moved = std::iter::once(POS).chain((0..MAX_CONTACTS).filter(|&i| active[i]).map(|i| CONTACT[i]));
        for start in moved {
            let r = m.fixed_rows::<3>(start) - cx * rot_rows;
            m.fixed_rows_mut::<3>(start).copy_from(&r);
        }
    };
    let mut out = *p;
    apply_t(&mut out); // T P
    out.transpose_mut(); // P Tᵀ
    apply_t(&mut out); // T P Tᵀ
    (out + out.transpose()) * 0.5
}

/// Build a unit quaternion from (w, x, y, z), rejecting non-finite or non-unit input.
pub(crate) fn unit_quaternion_wxyz(q: [f64; 4]) -> Result<UnitQuaternion<f64>, PoseFault> {
    if !q.iter().all(|x| x.is_finite()) {
        return Err(PoseFault::NonFinite);
    }
    let quat = Quaternion::new(q[0], q[1], q[2], q[3]);
    if (quat.norm() - 1.0).abs() > 1e-6 {
        return Err(PoseFault::NonUnitQuaternion);
    }
    Ok(UnitQuaternion::new_normalize(quat))
}

impl Iekf {
    /// A filter at the identity pose (IMU at the world origin, at rest), with P = P0.
    pub fn new(settings: EkfSettings) -> Result<Self, EstimatorError> {
        settings.validate()?;
        let q_pi = unit_quaternion_wxyz(settings.imu_rotation_in_pelvis).map_err(|_| EstimatorError::InvalidSetting {
            field: "imu_rotation_in_pelvis",
            reason: "must be a unit quaternion (w, x, y, z)",
        })?;
        let sq = |x: f64| x * x;
        let noise = NoiseVariances {
            gyro: sq(settings.gyro_noise_std),
            accel: sq(settings.accel_noise_std),
            gyro_bias: sq(settings.gyro_bias_noise_std),
            accel_bias: sq(settings.accel_bias_noise_std),
            contact: sq(settings.contact_noise_std),
        };
        let state = ImuState::new(UnitQuaternion::identity(), Vector3::zeros(), Vector3::zeros());
        let mut ekf = Self {
            settings,
            noise,
            gravity: Vector3::from(settings.gravity),
            imu_in_pelvis: Vector3::from(settings.imu_position_in_pelvis),
            imu_rot_in_pelvis: q_pi.to_rotation_matrix().into_inner(),
            state,
            cov: Covariance::zeros(),
            origin: Vector3::zeros(),
            last_gyro: Vector3::zeros(),
        };
        ekf.cov = ekf.initial_covariance();
        Ok(ekf)
    }

    /// P0 = blkdiag(rot, vel, pos, [no contacts], b_g, b_a) from the settings.
    pub fn initial_covariance(&self) -> Covariance {
        let s = &self.settings;
        let mut p = Covariance::zeros();
        for (start, var) in
            [(ROT, s.p0_rotation), (VEL, s.p0_velocity), (POS, s.p0_position), (GYRO_BIAS, s.p0_gyro_bias), (ACCEL_BIAS, s.p0_accel_bias)]
        {
            for k in start..start + 3 {
                p[(k, k)] = var;
            }
        }
        p
    }

    /// Re-initialise at a known IMU pose: orientation (w, x, y, z) world ← IMU, position and
    /// velocity in world (m, m/s). Contacts are dropped, biases kept, P reset to P0 (with
    /// `recenter_distance` > 0, in a frame whose origin is under the IMU: the prior's rotation
    /// error turns about the robot). A non-finite or non-unit input is rejected and leaves the
    /// filter unchanged.
    pub fn reset(&mut self, orientation_wxyz: [f64; 4], position: Vector3<f64>, velocity: Vector3<f64>) -> EkfStatus {
        let q = match unit_quaternion_wxyz(orientation_wxyz) {
            Ok(q) => q,
            Err(f) => return EkfStatus::RejectedPose(f),
        };
        if !(position.iter().chain(velocity.iter()).all(|x| x.is_finite())) {
            return EkfStatus::RejectedPose(PoseFault::NonFinite);
        }
        let mut st = ImuState::new(q, position, velocity);
        st.gyro_bias = self.state.gyro_bias;
        st.accel_bias = self.state.accel_bias;
        self.state = st;
        // P0 is the prior of the error in the filter's frame: with a moving frame, one under the
        // IMU (not moved there from the world's, which would add the lever of the distance).
        self.cov = self.initial_covariance();
        self.origin = Vector3::zeros();
        if self.settings.recenter_distance > 0.0 {
            self.origin = Vector3::new(position.x, position.y, 0.0);
            self.state.translate(&(-self.origin));
        }
        EkfStatus::Ok
    }

    /// Replace the whole state and covariance, both in the world frame (for tests, tools and warm
    /// starts); the filter's frame is reset to the world's. Rows/columns of inactive contacts in
    /// `cov` are zeroed. Rejects non-finite input.
    pub fn set_state(&mut self, state: ImuState, cov: Covariance) -> EkfStatus {
        if !state.is_finite() || !cov.iter().all(|x| x.is_finite()) {
            return EkfStatus::RejectedPose(PoseFault::NonFinite);
        }
        let mut st = state;
        st.set_orientation(state.orientation);
        self.state = st;
        self.cov = cov;
        self.origin = Vector3::zeros();
        for i in 0..crate::MAX_CONTACTS {
            if !st.active[i] {
                self.state.contacts[i] = Vector3::zeros();
                crate::correct::zero_contact_block(&mut self.cov, i);
            }
        }
        EkfStatus::Ok
    }

    fn check_imu(&self, gyro: &Vector3<f64>, accel: &Vector3<f64>, dt: f64) -> Result<(), EkfStatus> {
        if !dt.is_finite() {
            return Err(EkfStatus::RejectedDt(DtFault::NonFinite));
        }
        if dt <= 0.0 {
            return Err(EkfStatus::RejectedDt(DtFault::NonPositive));
        }
        if dt > self.settings.max_dt {
            return Err(EkfStatus::RejectedDt(DtFault::TooLarge));
        }
        if !gyro.iter().all(|x| x.is_finite()) {
            return Err(EkfStatus::RejectedImu(ImuFault::NonFiniteGyro));
        }
        if !accel.iter().all(|x| x.is_finite()) {
            return Err(EkfStatus::RejectedImu(ImuFault::NonFiniteAccel));
        }
        if gyro.norm() > self.settings.max_gyro {
            return Err(EkfStatus::RejectedImu(ImuFault::GyroOutOfRange));
        }
        if accel.norm() > self.settings.max_accel {
            return Err(EkfStatus::RejectedImu(ImuFault::AccelOutOfRange));
        }
        Ok(())
    }

    /// Propagate with one IMU sample held over `dt` (s): gyro ω (rad/s) and specific force a
    /// (m/s²), both in the IMU frame. Bias-corrected (Hartley et al. 2020, eqs. (20), (41)):
    /// R⁺ = R Exp((ω−b_g)dt), v⁺ = v + (R(a−b_a)+g)dt, p⁺ = p + v dt + ½(R(a−b_a)+g)dt²,
    /// contacts and biases constant; P⁺ = Φ(P + Q̄ dt)Φᵀ.
    pub fn propagate(&mut self, gyro: &Vector3<f64>, accel: &Vector3<f64>, dt: f64) -> EkfStatus {
        if let Err(s) = self.check_imu(gyro, accel, dt) {
            return s;
        }
        let x = &self.state;
        let cov = propagate_covariance(&self.cov, x, &self.gravity, &self.noise, dt);
        let w = gyro - x.gyro_bias;
        let acc_world = x.rotation * (accel - x.accel_bias) + self.gravity;
        let mut next = *x;
        let mut q = x.orientation * UnitQuaternion::from_scaled_axis(w * dt);
        q.renormalize_fast();
        next.set_orientation(q);
        next.velocity = x.velocity + acc_world * dt;
        next.position = x.position + x.velocity * dt + acc_world * (0.5 * dt * dt);
        if !next.is_finite() || !cov.iter().all(|v| v.is_finite()) {
            return EkfStatus::NumericalFailure;
        }
        self.state = next;
        self.cov = cov;
        self.last_gyro = *gyro;
        let d = self.settings.recenter_distance;
        if d > 0.0 && self.state.position.xy().norm_squared() > d * d {
            self.recenter();
        }
        EkfStatus::Ok
    }

    /// Move the filter's frame origin to the point under the IMU (horizontal only): positions and
    /// active contacts shift by −c, the covariance by [`translate_covariance`], the origin by +c.
    /// The estimate in the world frame is unchanged; what changes is which point the rotation
    /// error turns about, which the flat-ground prior's truncated update and the covariance's
    /// conditioning depend on. Called by [`Iekf::propagate`] past `recenter_distance`.
    pub fn recenter(&mut self) {
        let c = Vector3::new(self.state.position.x, self.state.position.y, 0.0);
        self.shift_origin(&c);
    }

    fn shift_origin(&mut self, c: &Vector3<f64>) {
        self.cov = translate_covariance(&self.cov, &self.state.active, c);
        self.state.translate(&(-c));
        self.origin += c;
    }

    /// The current estimate in the world frame.
    pub fn state(&self) -> ImuState {
        let mut x = self.state;
        x.translate(&self.origin);
        x
    }

    /// The estimate in the filter's frame (world positions minus [`Iekf::origin`]).
    pub fn local_state(&self) -> &ImuState {
        &self.state
    }

    /// World position of the filter frame's origin (m; z = 0).
    pub fn origin(&self) -> Vector3<f64> {
        self.origin
    }

    /// The error-state covariance in the world frame (21×21, order of [`crate::state`]; the
    /// right-invariant error of [`Iekf::state`]); inactive contacts' rows and columns are zero.
    pub fn covariance(&self) -> Covariance {
        translate_covariance(&self.cov, &self.state.active, &(-self.origin))
    }

    /// The error-state covariance in the filter's frame (of [`Iekf::local_state`]).
    pub fn local_covariance(&self) -> &Covariance {
        &self.cov
    }

    /// The settings the filter was built with.
    pub fn settings(&self) -> &EkfSettings {
        &self.settings
    }

    /// Gravity in world (m/s²).
    pub fn gravity(&self) -> &Vector3<f64> {
        &self.gravity
    }

    /// Which contacts are currently in the state.
    pub fn contact_flags(&self) -> [bool; crate::MAX_CONTACTS] {
        self.state.active
    }
}
