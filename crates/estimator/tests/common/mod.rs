//! Shared fixtures for the estimator's integration tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use estimator::{ContactMeasurement, Covariance, Iekf, ImuState, lie};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// ZYX Euler angles (roll φ, pitch θ, yaw ψ) → R = Rz(ψ) Ry(θ) Rx(φ).
pub fn rot_zyx(e: &Vector3<f64>) -> Matrix3<f64> {
    UnitQuaternion::from_euler_angles(e.x, e.y, e.z).to_rotation_matrix().into_inner()
}

/// Body angular velocity for ZYX Euler angles `e` with rates `de`.
pub fn body_rate_zyx(e: &Vector3<f64>, de: &Vector3<f64>) -> Vector3<f64> {
    let (sphi, cphi) = e.x.sin_cos();
    let (sth, cth) = e.y.sin_cos();
    Vector3::new(de.x - de.z * sth, de.y * cphi + de.z * cth * sphi, -de.y * sphi + de.z * cth * cphi)
}

/// An analytic sinusoidal trajectory of the IMU: position, velocity, acceleration (world),
/// Euler angles and rates.
pub struct Sinusoid;

impl Sinusoid {
    /// (p, v, acc) in world at time t.
    pub fn translation(t: f64) -> (Vector3<f64>, Vector3<f64>, Vector3<f64>) {
        let amp = Vector3::new(0.3, 0.2, 0.05);
        let w = Vector3::new(1.1, 0.7, 2.0);
        let ph = Vector3::new(0.0, 0.5, 0.0);
        let mut p = Vector3::new(0.0, 0.0, 0.9);
        let mut v = Vector3::zeros();
        let mut a = Vector3::zeros();
        for k in 0..3 {
            let arg = w[k] * t + ph[k];
            p[k] += amp[k] * arg.sin();
            v[k] = amp[k] * w[k] * arg.cos();
            a[k] = -amp[k] * w[k] * w[k] * arg.sin();
        }
        (p, v, a)
    }

    /// (Euler angles, Euler rates) at time t.
    pub fn euler(t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let amp = Vector3::new(0.1, 0.15, 0.4);
        let w = Vector3::new(1.3, 0.9, 0.5);
        let e = Vector3::new(amp.x * (w.x * t).sin(), amp.y * (w.y * t).sin(), amp.z * (w.z * t).sin());
        let de = Vector3::new(amp.x * w.x * (w.x * t).cos(), amp.y * w.y * (w.y * t).cos(), amp.z * w.z * (w.z * t).cos());
        (e, de)
    }

    /// True state (no contacts, zero biases) at time t.
    pub fn state(t: f64) -> ImuState {
        let (p, v, _) = Self::translation(t);
        let (e, _) = Self::euler(t);
        ImuState::new(UnitQuaternion::from_euler_angles(e.x, e.y, e.z), p, v)
    }

    /// Exact IMU readings (gyro, specific force) in the IMU frame at time t.
    pub fn imu(t: f64, g: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let (_, _, acc) = Self::translation(t);
        let (e, de) = Self::euler(t);
        let r = rot_zyx(&e);
        (body_rate_zyx(&e, &de), r.transpose() * (acc - g))
    }
}

/// Truth integration with the filter's discrete model and true (bias- and noise-free) inputs.
pub fn truth_step(x: &mut ImuState, w: &Vector3<f64>, a: &Vector3<f64>, g: &Vector3<f64>, dt: f64) {
    let acc = x.rotation * a + g;
    let q = x.orientation * UnitQuaternion::from_scaled_axis(w * dt);
    x.position += x.velocity * dt + acc * (0.5 * dt * dt);
    x.velocity += acc * dt;
    x.set_orientation(q);
}

/// Exact relative contact position Rᵀ(d − p), IMU frame.
pub fn p_rel(x: &ImuState, d: &Vector3<f64>) -> Vector3<f64> {
    x.rotation.transpose() * (d - x.position)
}

/// A measurement of world point `d` from state `x`, with covariance `cov`, noise `n`.
pub fn measure(x: &ImuState, d: &Vector3<f64>, cov: Matrix3<f64>, n: Vector3<f64>) -> ContactMeasurement {
    ContactMeasurement { in_contact: true, p_rel: p_rel(x, d) + n, cov }
}

/// A generic state with both contacts active and nonzero biases.
pub fn sample_state(seed: f64) -> ImuState {
    let mut x = ImuState::new(
        UnitQuaternion::from_euler_angles(0.3 * seed, -0.2 + seed, 1.0 - 0.5 * seed),
        Vector3::new(1.0 + seed, -2.0, 0.9 * seed),
        Vector3::new(0.5, -0.3 * seed, 0.2),
    );
    x.contacts = [x.position + Vector3::new(0.1, 0.13 + 0.1 * seed, -0.9), x.position + Vector3::new(-0.1, -0.13, -0.85 + 0.05 * seed)];
    x.active = [true, true];
    x.gyro_bias = Vector3::new(0.01, -0.02, 0.005 * seed);
    x.accel_bias = Vector3::new(-0.05, 0.03 * seed, 0.1);
    x
}

/// A symmetric positive-definite covariance with cross terms (inactive contacts zeroed later).
pub fn sample_covariance(seed: f64) -> Covariance {
    let mut l = Covariance::zeros();
    for i in 0..21 {
        for j in 0..=i {
            l[(i, j)] = if i == j { 0.01 + 0.001 * i as f64 } else { 1e-3 * ((i * 7 + j * 3) as f64 * seed).sin() };
        }
    }
    l * l.transpose()
}

/// Every bit of the filter's state and covariance, for bit-identity checks.
pub fn fingerprint(ekf: &Iekf) -> Vec<u64> {
    let x = ekf.state();
    let mut out: Vec<u64> = Vec::new();
    out.extend(x.orientation.quaternion().coords.iter().map(|v| v.to_bits()));
    out.extend(x.rotation.iter().map(|v| v.to_bits()));
    for v in [&x.velocity, &x.position, &x.contacts[0], &x.contacts[1], &x.gyro_bias, &x.accel_bias] {
        out.extend(v.iter().map(|v| v.to_bits()));
    }
    out.extend(x.active.iter().map(|&b| b as u64));
    out.extend(ekf.covariance().iter().map(|v| v.to_bits()));
    out
}

/// Orientation error angle (rad) between two rotation matrices.
pub fn angle_between(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    lie::so3_log(&(a * b.transpose())).norm()
}
