//! The filter's state: X ∈ SE_{2+K}(3) and the biases θ, plus error-state indices.

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};

/// Maximum number of contact points (one per foot: the rear contact point).
pub const MAX_CONTACTS: usize = 2;
/// Error-state dimension with all contacts active: 3 (rot) + 3 (vel) + 3 (pos) + 3K + 6 (biases).
pub const DIM: usize = 21;
/// Error-state index of the rotation block ξ_R (rad).
pub const ROT: usize = 0;
/// Error-state index of the velocity block ξ_v (m/s).
pub const VEL: usize = 3;
/// Error-state index of the position block ξ_p (m).
pub const POS: usize = 6;
/// Error-state index of contact `i`'s block: `CONTACT[i]` (m).
pub const CONTACT: [usize; MAX_CONTACTS] = [9, 12];
/// Error-state index of the gyro-bias block ζ_g (rad/s).
pub const GYRO_BIAS: usize = 15;
/// Error-state index of the accelerometer-bias block ζ_a (m/s²).
pub const ACCEL_BIAS: usize = 18;

/// Error-state covariance (21×21). Rows/columns of an inactive contact are zero.
pub type Covariance = SMatrix<f64, DIM, DIM>;
/// Error-state vector [ξ_R, ξ_v, ξ_p, ξ_d1, ξ_d2, ζ_g, ζ_a].
pub type ErrorVector = SVector<f64, DIM>;

/// Estimated state. X = (R, v, p, d_1, d_2) is an element of SE_{2+K}(3) (only active contacts
/// belong to the group), θ = (b_g, b_a). The error convention (Hartley et al. 2020, right-invariant):
/// X_true = Exp(ξ)·X̂, b_true = b̂ + ζ, with [ξ; ζ] ~ N(0, P).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuState {
    /// Orientation of the IMU frame in world (world ← IMU).
    pub orientation: UnitQuaternion<f64>,
    /// The same orientation as a rotation matrix (kept in sync with `orientation`).
    pub rotation: Matrix3<f64>,
    /// IMU velocity, expressed in world (m/s).
    pub velocity: Vector3<f64>,
    /// IMU position, expressed in world (m).
    pub position: Vector3<f64>,
    /// Contact-point positions, expressed in world (m); meaningful only where `active`.
    pub contacts: [Vector3<f64>; MAX_CONTACTS],
    /// Whether contact `i` is part of the state.
    pub active: [bool; MAX_CONTACTS],
    /// Gyro bias, IMU frame (rad/s).
    pub gyro_bias: Vector3<f64>,
    /// Accelerometer bias, IMU frame (m/s²).
    pub accel_bias: Vector3<f64>,
}

impl ImuState {
    /// A state at the given pose and velocity, no contacts, zero biases.
    pub fn new(orientation: UnitQuaternion<f64>, position: Vector3<f64>, velocity: Vector3<f64>) -> Self {
        Self {
            orientation,
            rotation: orientation.to_rotation_matrix().into_inner(),
            velocity,
            position,
            contacts: [Vector3::zeros(); MAX_CONTACTS],
            active: [false; MAX_CONTACTS],
            gyro_bias: Vector3::zeros(),
            accel_bias: Vector3::zeros(),
        }
    }

    /// True if every number in the state is finite.
    pub fn is_finite(&self) -> bool {
        let q = self.orientation.quaternion();
        q.coords.iter().all(|x| x.is_finite())
            && self.rotation.iter().all(|x| x.is_finite())
            && self.velocity.iter().all(|x| x.is_finite())
            && self.position.iter().all(|x| x.is_finite())
            && self.contacts.iter().all(|c| c.iter().all(|x| x.is_finite()))
            && self.gyro_bias.iter().all(|x| x.is_finite())
            && self.accel_bias.iter().all(|x| x.is_finite())
    }

    /// Set the orientation and refresh the cached rotation matrix.
    pub fn set_orientation(&mut self, q: UnitQuaternion<f64>) {
        self.orientation = q;
        self.rotation = q.to_rotation_matrix().into_inner();
    }

    /// Move the position and the active contacts by `d` (m, world axes): the same estimate
    /// expressed in a frame whose origin is at −d.
    pub fn translate(&mut self, d: &Vector3<f64>) {
        self.position += d;
        for i in 0..MAX_CONTACTS {
            if self.active[i] {
                self.contacts[i] += d;
            }
        }
    }

    /// Apply a correction δ on the left: X⁺ = Exp(δ_ξ)·X, θ⁺ = θ + δ_ζ
    /// (Hartley et al. 2020, eq. (30)). Inactive contacts are left untouched.
    pub fn retract(&mut self, delta: &ErrorVector) {
        let phi: Vector3<f64> = delta.fixed_rows::<3>(ROT).into_owned();
        let d_r = crate::lie::so3_exp(&phi);
        let jl = crate::lie::so3_left_jacobian(&phi);
        let dq = UnitQuaternion::from_scaled_axis(phi);
        let mut q = dq * self.orientation;
        q.renormalize_fast();
        self.set_orientation(q);
        self.velocity = d_r * self.velocity + jl * delta.fixed_rows::<3>(VEL);
        self.position = d_r * self.position + jl * delta.fixed_rows::<3>(POS);
        for i in 0..MAX_CONTACTS {
            if self.active[i] {
                self.contacts[i] = d_r * self.contacts[i] + jl * delta.fixed_rows::<3>(CONTACT[i]);
            }
        }
        self.gyro_bias += delta.fixed_rows::<3>(GYRO_BIAS);
        self.accel_bias += delta.fixed_rows::<3>(ACCEL_BIAS);
    }

    /// The right-invariant error of `self` (estimate) against `truth`:
    /// [ξ; ζ] with Exp(ξ) = X_true·X̂⁻¹ and ζ = b_true − b̂. Contacts inactive in `self` give 0.
    pub fn error_to(&self, truth: &ImuState) -> ErrorVector {
        let eta_r = truth.rotation * self.rotation.transpose();
        let phi = crate::lie::so3_log(&eta_r);
        let jinv = crate::lie::so3_left_jacobian_inv(&phi);
        let mut e = ErrorVector::zeros();
        e.fixed_rows_mut::<3>(ROT).copy_from(&phi);
        e.fixed_rows_mut::<3>(VEL).copy_from(&(jinv * (truth.velocity - eta_r * self.velocity)));
        e.fixed_rows_mut::<3>(POS).copy_from(&(jinv * (truth.position - eta_r * self.position)));
        for i in 0..MAX_CONTACTS {
            if self.active[i] {
                let r = jinv * (truth.contacts[i] - eta_r * self.contacts[i]);
                e.fixed_rows_mut::<3>(CONTACT[i]).copy_from(&r);
            }
        }
        e.fixed_rows_mut::<3>(GYRO_BIAS).copy_from(&(truth.gyro_bias - self.gyro_bias));
        e.fixed_rows_mut::<3>(ACCEL_BIAS).copy_from(&(truth.accel_bias - self.accel_bias));
        e
    }
}
