//! Controller-facing output in the pelvis frame (MuJoCo free-joint convention) and the inverse
//! mapping for re-initialisation.

use nalgebra::{UnitQuaternion, Vector3};

use crate::Iekf;
use crate::error::EkfStatus;
use crate::state::MAX_CONTACTS;

/// Pelvis state, MuJoCo free-joint convention: qpos = [position, quat (w,x,y,z)],
/// qvel = [linear velocity in world, angular velocity in the pelvis (body) frame].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PelvisState {
    /// Pelvis origin in world (m).
    pub position: Vector3<f64>,
    /// Orientation world ← pelvis.
    pub orientation: UnitQuaternion<f64>,
    /// Pelvis-origin linear velocity, expressed in world (m/s).
    pub linear_velocity: Vector3<f64>,
    /// Pelvis angular velocity, expressed in the pelvis frame (rad/s).
    pub angular_velocity: Vector3<f64>,
}

impl PelvisState {
    /// `[x, y, z, qw, qx, qy, qz]` (MuJoCo free-joint qpos).
    pub fn qpos(&self) -> [f64; 7] {
        let q = self.orientation.quaternion();
        let p = &self.position;
        [p.x, p.y, p.z, q.w, q.i, q.j, q.k]
    }

    /// `[vx, vy, vz (world), wx, wy, wz (body)]` (MuJoCo free-joint qvel).
    pub fn qvel(&self) -> [f64; 6] {
        let (v, w) = (&self.linear_velocity, &self.angular_velocity);
        [v.x, v.y, v.z, w.x, w.y, w.z]
    }
}

/// Everything the controller reads from the estimator each tick (the covariance is available
/// by reference from [`Iekf::covariance`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EkfOutput {
    /// Pelvis pose and twist.
    pub pelvis: PelvisState,
    /// Which contacts are in the filter state.
    pub contacts: [bool; MAX_CONTACTS],
    /// Estimated gyro bias, IMU frame (rad/s).
    pub gyro_bias: Vector3<f64>,
    /// Estimated accelerometer bias, IMU frame (m/s²).
    pub accel_bias: Vector3<f64>,
}

impl Iekf {
    /// Pelvis state from the IMU estimate: R_wp = R·R_piᵀ, position = p − R_wp r_imu,
    /// ω_world = R ω_imu, v_pelvis = v + ω_world × (−R_wp r_imu), ω_body = R_wpᵀ ω_world.
    /// ω_imu is the last accepted gyro sample, bias-corrected if
    /// `EkfSettings::output_bias_corrected_gyro`.
    pub fn pelvis_state(&self) -> PelvisState {
        let x = &self.state;
        let w_imu = if self.settings.output_bias_corrected_gyro { self.last_gyro - x.gyro_bias } else { self.last_gyro };
        let r_wp = x.rotation * self.imu_rot_in_pelvis.transpose();
        let lever = r_wp * self.imu_in_pelvis; // pelvis → IMU, world frame
        let w_world = x.rotation * w_imu;
        let q_pi = UnitQuaternion::from_matrix(&self.imu_rot_in_pelvis);
        PelvisState {
            position: x.position + self.origin - lever,
            orientation: x.orientation * q_pi.inverse(),
            linear_velocity: x.velocity + w_world.cross(&(-lever)),
            angular_velocity: self.imu_rot_in_pelvis * w_imu,
        }
    }

    /// Pelvis state, contact flags and biases.
    pub fn output(&self) -> EkfOutput {
        EkfOutput {
            pelvis: self.pelvis_state(),
            contacts: self.state.active,
            gyro_bias: self.state.gyro_bias,
            accel_bias: self.state.accel_bias,
        }
    }

    /// Re-initialise from a known pelvis state (the inverse of [`Iekf::pelvis_state`]).
    /// Contacts are dropped, biases kept, P reset to P0.
    pub fn reset_from_pelvis(&mut self, pelvis: &PelvisState) -> EkfStatus {
        let q = pelvis.orientation.quaternion();
        let q_pi = UnitQuaternion::from_matrix(&self.imu_rot_in_pelvis);
        let q_imu = pelvis.orientation * q_pi;
        let lever = pelvis.orientation * self.imu_in_pelvis;
        let w_world = pelvis.orientation * pelvis.angular_velocity;
        let position = pelvis.position + lever;
        let velocity = pelvis.linear_velocity + w_world.cross(&lever);
        if !(q.coords.iter().chain(pelvis.angular_velocity.iter()).all(|v| v.is_finite())) {
            return crate::EkfStatus::RejectedPose(crate::PoseFault::NonFinite);
        }
        let qi = q_imu.quaternion();
        let status = self.reset([qi.w, qi.i, qi.j, qi.k], position, velocity);
        if status == EkfStatus::Ok {
            let w_imu = self.imu_rot_in_pelvis.transpose() * pelvis.angular_velocity;
            self.last_gyro = if self.settings.output_bias_corrected_gyro { w_imu + self.state.gyro_bias } else { w_imu };
        }
        status
    }
}
