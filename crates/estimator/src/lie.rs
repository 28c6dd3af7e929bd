//! Lie-group helpers for SO(3) and SE_{2+K}(3) (Hartley et al. 2020, §III and Appendix).
//!
//! Conventions: `skew(a) b = a × b`; `so3_exp` is Rodrigues' formula; the SE_{2+K}(3)
//! exponential of ξ = (φ, ρ_v, ρ_p, ρ_d1, …) is `[Exp(φ), J_l(φ)ρ_v, J_l(φ)ρ_p, …]`
//! with `J_l` the left Jacobian of SO(3) (Hartley et al. 2020, eq. (13)–(14)).

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};

/// Angles below this use Taylor series (rad).
const SMALL_ANGLE: f64 = 1e-5;

/// The skew-symmetric matrix `[a]×`, so that `skew(a) * b == a.cross(&b)`.
#[inline]
pub fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

/// SO(3) exponential `Exp(φ)` (Rodrigues), φ in rad (axis × angle).
pub fn so3_exp(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = phi.norm_squared();
    let theta = theta2.sqrt();
    let k = skew(phi);
    let (a, b) =
        if theta < SMALL_ANGLE { (1.0 - theta2 / 6.0, 0.5 - theta2 / 24.0) } else { (theta.sin() / theta, (1.0 - theta.cos()) / theta2) };
    Matrix3::identity() + k * a + k * k * b
}

/// Left Jacobian of SO(3), `J_l(φ) = Σ (φ×)^n / (n+1)!`.
pub fn so3_left_jacobian(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = phi.norm_squared();
    let theta = theta2.sqrt();
    let k = skew(phi);
    let (a, b) = if theta < SMALL_ANGLE {
        (0.5 - theta2 / 24.0, 1.0 / 6.0 - theta2 / 120.0)
    } else {
        ((1.0 - theta.cos()) / theta2, (theta - theta.sin()) / (theta2 * theta))
    };
    Matrix3::identity() + k * a + k * k * b
}

/// Inverse of the left Jacobian of SO(3); valid for |φ| < 2π.
pub fn so3_left_jacobian_inv(phi: &Vector3<f64>) -> Matrix3<f64> {
    let theta2 = phi.norm_squared();
    let theta = theta2.sqrt();
    let k = skew(phi);
    let b = if theta < SMALL_ANGLE {
        1.0 / 12.0 + theta2 / 720.0
    } else {
        let half = 0.5 * theta;
        (1.0 - half * half.cos() / half.sin()) / theta2
    };
    Matrix3::identity() - k * 0.5 + k * k * b
}

/// SO(3) logarithm `Log(R)` (rad, axis × angle). `r` must be a rotation matrix.
/// Goes through the quaternion (Shepperd's method), so it is accurate for tiny angles, where
/// the `acos(trace)` form loses half the digits.
pub fn so3_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let q = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(*r));
    let (w, v) = if q.w < 0.0 { (-q.w, -q.imag()) } else { (q.w, q.imag()) };
    let n = v.norm();
    if n < 1e-12 { v * (2.0 / w) } else { v * (2.0 * n.atan2(w) / n) }
}
