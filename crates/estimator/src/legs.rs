//! Leg kinematics for the correction: each foot's rear contact point relative to the IMU, in the
//! IMU frame, from the 16 joint angles through `dynamics` (controller-spec §5 "Correction"), and
//! its covariance J·(σ_enc² I₁₆)·Jᵀ mapped from encoder noise.
//!
//! The relative position does not depend on the pelvis pose, so forward kinematics is evaluated
//! at the identity base pose (pelvis frame = world frame). The IMU is fixed in the pelvis, so the
//! Jacobian of p_rel with respect to the joints is R_piᵀ times the joint columns of the contact
//! point's world Jacobian.

use dynamics::{Cassie, Data, Model};
use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::correct::ContactMeasurement;
use crate::state::MAX_CONTACTS;

/// Number of actuated and passive joints (the configuration after the 7 floating-base entries).
pub const NUM_JOINTS: usize = 16;
/// Configuration dimension of the Cassie model (7 floating base + 16 joints).
pub const NQ: usize = 7 + NUM_JOINTS;
/// Velocity dimension of the Cassie model (6 floating base + 16 joints).
pub const NV: usize = 6 + NUM_JOINTS;

/// Jacobian of a contact point's relative position with respect to the 16 joint angles (m/rad).
pub type LegJacobian = SMatrix<f64, 3, NUM_JOINTS>;

/// One foot's rear contact point relative to the IMU.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootKinematics {
    /// Rear contact point minus IMU origin, expressed in the IMU frame (m).
    pub p_rel: Vector3<f64>,
    /// ∂p_rel/∂(joint angles), IMU frame (3 × 16, m/rad).
    pub jacobian: LegJacobian,
    /// Covariance of `p_rel` from encoder noise, J·(σ_enc² I)·Jᵀ (m², IMU frame).
    pub cov: Matrix3<f64>,
}

impl FootKinematics {
    fn zero() -> Self {
        Self { p_rel: Vector3::zeros(), jacobian: LegJacobian::zeros(), cov: Matrix3::zeros() }
    }
}

/// Leg kinematics of Cassie with preallocated scratch: [`LegKinematics::update`] never allocates.
#[derive(Clone, Debug)]
pub struct LegKinematics {
    model: Model,
    data: Data,
    /// Rear contact point per foot: (body, point in the body frame).
    rear: [(usize, Vector3<f64>); MAX_CONTACTS],
    imu_frame: usize,
    encoder_variance: f64,
    /// q at the identity base pose; joints are written into `q[7..]`.
    q: [f64; NQ],
    /// Scratch full point Jacobian (3 × 22, world = pelvis axes).
    full_jacobian: SMatrix<f64, 3, NV>,
    feet: [FootKinematics; MAX_CONTACTS],
}

/// What went wrong in [`LegKinematics::update`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LegKinematicsFault {
    /// Joint angle `index` (0..16) is NaN or ±inf.
    NonFiniteJoint(usize),
    /// The dynamics crate rejected the configuration (should not happen for finite input).
    Kinematics,
}

impl LegKinematics {
    /// Leg kinematics of `cassie` (its rear contact points `contacts[foot][1]` and IMU frame), with
    /// encoder noise std `encoder_noise_std` (rad, ≥ 0; the authors' value is 0.017).
    pub fn new(cassie: &Cassie, encoder_noise_std: f64) -> Result<Self, crate::EstimatorError> {
        if !(encoder_noise_std.is_finite() && encoder_noise_std >= 0.0) {
            return Err(crate::EstimatorError::InvalidSetting { field: "encoder_noise_std", reason: "must be finite and >= 0" });
        }
        if cassie.model.nq != NQ || cassie.model.nv != NV {
            return Err(crate::EstimatorError::InvalidSetting { field: "model", reason: "Cassie model must have nq = 23, nv = 22" });
        }
        let model = cassie.model.clone();
        let data = Data::new(&model);
        let rear = [0, 1].map(|f| (cassie.contacts[f][1].body, cassie.contacts[f][1].point));
        let mut q = [0.0; NQ];
        q[3] = 1.0;
        Ok(Self {
            model,
            data,
            rear,
            imu_frame: cassie.imu_frame,
            encoder_variance: encoder_noise_std * encoder_noise_std,
            q,
            full_jacobian: SMatrix::zeros(),
            feet: [FootKinematics::zero(); MAX_CONTACTS],
        })
    }

    /// Leg kinematics of the shipped Cassie model.
    pub fn shipped(encoder_noise_std: f64) -> Result<Self, crate::EstimatorError> {
        let cassie = Cassie::shipped()
            .map_err(|_| crate::EstimatorError::InvalidSetting { field: "model", reason: "the shipped Cassie model failed to build" })?;
        Self::new(&cassie, encoder_noise_std)
    }

    /// Encoder noise std (rad).
    pub fn encoder_noise_std(&self) -> f64 {
        self.encoder_variance.sqrt()
    }

    /// Recompute both feet from the 16 joint angles (rad, model order). On error the previous
    /// result is kept. Allocation-free.
    pub fn update(&mut self, joint_position: &[f64; NUM_JOINTS]) -> Result<&[FootKinematics; MAX_CONTACTS], LegKinematicsFault> {
        if let Some(i) = joint_position.iter().position(|x| !x.is_finite()) {
            return Err(LegKinematicsFault::NonFiniteJoint(i));
        }
        self.q[7..].copy_from_slice(joint_position);
        dynamics::forward_kinematics(&self.model, &mut self.data, &self.q).map_err(|_| LegKinematicsFault::Kinematics)?;
        let (r_imu, p_imu) =
            dynamics::frame_placement(&self.model, &self.data, self.imu_frame).map_err(|_| LegKinematicsFault::Kinematics)?;
        let r_t = r_imu.transpose();
        for (f, &(body, point)) in self.rear.iter().enumerate() {
            let p = dynamics::point_position(&self.data, body, &point);
            dynamics::point_jacobian(&self.model, &self.data, body, &point, &mut self.full_jacobian)
                .map_err(|_| LegKinematicsFault::Kinematics)?;
            let foot = &mut self.feet[f];
            foot.p_rel = r_t * (p - p_imu);
            foot.jacobian = r_t * self.full_jacobian.fixed_columns::<NUM_JOINTS>(6);
            let jjt = foot.jacobian * foot.jacobian.transpose();
            foot.cov = (jjt + jjt.transpose()) * (0.5 * self.encoder_variance);
        }
        Ok(&self.feet)
    }

    /// The last result of [`LegKinematics::update`] (zeros before the first).
    pub fn feet(&self) -> &[FootKinematics; MAX_CONTACTS] {
        &self.feet
    }

    /// Contact measurements for [`crate::Iekf::correct`] from the last update and contact flags.
    pub fn measurements(&self, in_contact: [bool; MAX_CONTACTS]) -> [ContactMeasurement; MAX_CONTACTS] {
        [0, 1].map(|f| ContactMeasurement { in_contact: in_contact[f], p_rel: self.feet[f].p_rel, cov: self.feet[f].cov })
    }
}
