//! Covariance propagation with the right-invariant error dynamics
//! (Hartley et al. 2020, §IV-C and §V-A, eqs. (41)–(45) for the IMU-bias augmentation).
//!
//! With X_true = Exp(ξ)·X̂ and b_true = b̂ + ζ, the error obeys d/dt [ξ; ζ] = A [ξ; ζ] + noise with
//!
//! ```text
//!        ξ_R   ξ_v  ξ_p  ξ_d | ζ_g        ζ_a
//! ξ_R  [  0     0    0    0  | -R          0 ]
//! ξ_v  [ [g]×   0    0    0  | -[v]×R     -R ]
//! ξ_p  [  0     I    0    0  | -[p]×R      0 ]
//! ξ_d  [  0     0    0    0  | -[d]×R      0 ]
//! ζ    [  0     0    0    0  |  0          0 ]
//! ```
//!
//! The left 15×15 part G is state-independent (the invariance property); the bias columns are
//! −Adj_X̂ restricted to the (ω, a) inputs, so they depend on the estimate. G³ = 0 and the bias
//! block is constant over a step, so Φ = exp(A dt) has the closed form
//! `Φ11 = I + G dt + G² dt²/2`, `Φ12 = (I dt + G dt²/2 + G² dt³/6) B`, `Φ22 = I`.
//! The process noise is `Q_d = Φ Q̄ Φᵀ dt`, with `Q̄ = blkdiag(Adj_X̂ Q_x Adj_X̂ᵀ, Q_θ)`, so
//! `P⁺ = Φ (P + Q̄ dt) Φᵀ`. Both Φ products are applied by blocks, never as dense 21×21 products.

use nalgebra::{Matrix3, SMatrix, Vector3};

use crate::lie::skew;
use crate::state::{ACCEL_BIAS, CONTACT, Covariance, DIM, GYRO_BIAS, ImuState, MAX_CONTACTS, POS, ROT, VEL};

type Rows3 = SMatrix<f64, 3, DIM>;

/// Continuous noise variances used by the propagation (std² of `EkfSettings`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct NoiseVariances {
    pub gyro: f64,
    pub accel: f64,
    pub gyro_bias: f64,
    pub accel_bias: f64,
    pub contact: f64,
}

/// The state-dependent factors of Φ for one step.
struct PhiFactors {
    dt: f64,
    gx: Matrix3<f64>,
    r: Matrix3<f64>,
    vx: Matrix3<f64>,
    px: Matrix3<f64>,
    dx: [Option<Matrix3<f64>>; MAX_CONTACTS],
}

impl PhiFactors {
    fn new(x: &ImuState, g: &Vector3<f64>, dt: f64) -> Self {
        let mut dx = [None; MAX_CONTACTS];
        for i in 0..MAX_CONTACTS {
            if x.active[i] {
                dx[i] = Some(skew(&x.contacts[i]));
            }
        }
        Self { dt, gx: skew(g), r: x.rotation, vx: skew(&x.velocity), px: skew(&x.position), dx }
    }
}

/// `m ← Φ m` for a 21×21 `m`, using only 3×21 block-row operations.
fn apply_phi_left(m: &mut Covariance, f: &PhiFactors) {
    let dt = f.dt;
    let (h2, h3) = (0.5 * dt * dt, dt * dt * dt / 6.0);
    let m_r: Rows3 = m.fixed_rows::<3>(ROT).into_owned();
    let m_v: Rows3 = m.fixed_rows::<3>(VEL).into_owned();
    let m_p: Rows3 = m.fixed_rows::<3>(POS).into_owned();
    // Y = B · m_bias (15 rows); B = -[R 0; [v]×R R; [p]×R 0; [d]×R 0].
    let t: Rows3 = f.r * m.fixed_rows::<3>(GYRO_BIAS);
    let u: Rows3 = f.r * m.fixed_rows::<3>(ACCEL_BIAS);
    let y_r = -t;
    let y_v = -(f.vx * t) - u;
    let y_p = -(f.px * t);
    let gy_r = f.gx * y_r;
    let gm_r = f.gx * m_r;
    let mut rows_r = m.fixed_rows_mut::<3>(ROT);
    rows_r += y_r * dt;
    let new_v = m_v + gm_r * dt + y_v * dt + gy_r * h2;
    m.fixed_rows_mut::<3>(VEL).copy_from(&new_v);
    let new_p = m_p + m_v * dt + gm_r * h2 + y_p * dt + y_v * h2 + gy_r * h3;
    m.fixed_rows_mut::<3>(POS).copy_from(&new_p);
    for i in 0..MAX_CONTACTS {
        if let Some(dx) = &f.dx[i] {
            let y_d = -(dx * t);
            let mut rows_d = m.fixed_rows_mut::<3>(CONTACT[i]);
            rows_d += y_d * dt;
        }
    }
}

/// `p ← p + Q̄ dt` with Q̄ = blkdiag(Adj_X Q_x Adj_Xᵀ, Q_θ) (Hartley et al. 2020, eq. (45)).
///
/// Adj_X Q_x Adj_Xᵀ = σ_g² L Lᵀ + blkdiag(0, σ_a² I, 0, σ_d² I, …) with L = [I; [v]×; [p]×; [d_i]×].
fn add_process_noise(p: &mut Covariance, x: &ImuState, q: &NoiseVariances, dt: f64) {
    let mut l = SMatrix::<f64, 15, 3>::zeros();
    l.fixed_view_mut::<3, 3>(ROT, 0).fill_with_identity();
    l.fixed_view_mut::<3, 3>(VEL, 0).copy_from(&skew(&x.velocity));
    l.fixed_view_mut::<3, 3>(POS, 0).copy_from(&skew(&x.position));
    for i in 0..MAX_CONTACTS {
        if x.active[i] {
            l.fixed_view_mut::<3, 3>(CONTACT[i], 0).copy_from(&skew(&x.contacts[i]));
        }
    }
    let llt = l * l.transpose();
    let mut top = p.fixed_view_mut::<15, 15>(0, 0);
    top += llt * (q.gyro * dt);
    let mut add_diag = |start: usize, var: f64| {
        for k in start..start + 3 {
            p[(k, k)] += var * dt;
        }
    };
    add_diag(VEL, q.accel);
    for i in 0..MAX_CONTACTS {
        if x.active[i] {
            add_diag(CONTACT[i], q.contact);
        }
    }
    add_diag(GYRO_BIAS, q.gyro_bias);
    add_diag(ACCEL_BIAS, q.accel_bias);
}

/// Covariance after one step: `Φ (P + Q̄ dt) Φᵀ`, symmetrised. `x` is the estimate at the
/// start of the step.
pub(crate) fn propagate_covariance(p: &Covariance, x: &ImuState, g: &Vector3<f64>, q: &NoiseVariances, dt: f64) -> Covariance {
    let f = PhiFactors::new(x, g, dt);
    let mut m = *p;
    add_process_noise(&mut m, x, q, dt);
    apply_phi_left(&mut m, &f); // Φ (P + Q̄dt)
    m.transpose_mut(); // (P + Q̄dt) Φᵀ (symmetric P)
    apply_phi_left(&mut m, &f); // Φ (P + Q̄dt) Φᵀ
    let mut out = m;
    for i in 0..DIM {
        for j in (i + 1)..DIM {
            let s = 0.5 * (m[(i, j)] + m[(j, i)]);
            out[(i, j)] = s;
            out[(j, i)] = s;
        }
    }
    out
}

/// The discrete transition matrix Φ = exp(A dt) at estimate `x` (dense; for tests and tools).
#[must_use]
pub fn transition_matrix(x: &ImuState, g: &Vector3<f64>, dt: f64) -> Covariance {
    let mut m = Covariance::identity();
    apply_phi_left(&mut m, &PhiFactors::new(x, g, dt));
    m
}

/// The linearised right-invariant error dynamics A at estimate `x` (dense; for tests and tools).
/// Rows and columns of inactive contacts are zero.
#[must_use]
pub fn error_dynamics_matrix(x: &ImuState, g: &Vector3<f64>) -> Covariance {
    let mut a = Covariance::zeros();
    let r = x.rotation;
    a.fixed_view_mut::<3, 3>(VEL, ROT).copy_from(&skew(g));
    a.fixed_view_mut::<3, 3>(POS, VEL).fill_with_identity();
    a.fixed_view_mut::<3, 3>(ROT, GYRO_BIAS).copy_from(&(-r));
    a.fixed_view_mut::<3, 3>(VEL, GYRO_BIAS).copy_from(&(-skew(&x.velocity) * r));
    a.fixed_view_mut::<3, 3>(VEL, ACCEL_BIAS).copy_from(&(-r));
    a.fixed_view_mut::<3, 3>(POS, GYRO_BIAS).copy_from(&(-skew(&x.position) * r));
    for i in 0..MAX_CONTACTS {
        if x.active[i] {
            let blk = -skew(&x.contacts[i]) * r;
            a.fixed_view_mut::<3, 3>(CONTACT[i], GYRO_BIAS).copy_from(&blk);
        }
    }
    a
}
