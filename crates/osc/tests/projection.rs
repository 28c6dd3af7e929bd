//! The impact-invariant projection's defining property (paper eq. 9–11), and α = 0 is exactly the
//! unprojected controller.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use nalgebra::{SMatrix, SVector};
use osc::{OscSettings, Stance};

/// A velocity jump an impact on `foot` could cause: M⁻¹(J_cᵀΛ_c + J_hᵀΛ_h) with Λ_h chosen so
/// that J_h Δv = 0.
fn impulse_jump(osc: &osc::Osc, foot: usize, lam: &SVector<f64, 6>) -> SVector<f64, 22> {
    let (m, _) = osc.dynamics_terms();
    let (jc, _) = osc.contact_jacobians();
    let (jh, _) = osc.holonomic_jacobian();
    let minv = m.try_inverse().expect("M invertible");
    let dv_c = minv * jc[foot].transpose() * lam;
    let s = jh * minv * jh.transpose();
    let lam_h: SVector<f64, 6> = -(s.try_inverse().expect("S invertible") * (jh * dv_c));
    let dv = dv_c + minv * jh.transpose() * lam_h;
    assert!((jh * dv).amax() < 1e-9 * (1.0 + dv.amax()), "jump consistent with the closures");
    dv
}

fn projected_errors(osc: &osc::Osc) -> Vec<f64> {
    let mut out = Vec::new();
    for (obj, rep) in osc.objectives().iter().zip(osc.reports()) {
        if rep.active && obj.projected {
            for d in 0..rep.eval.dim {
                // Kd(ẏ_des − ẏ − J v_proj) / Kd: compare the projected velocity error itself.
                let kd = obj.kd[d];
                if kd > 0.0 {
                    out.push(rep.feedback_projected[d] / kd);
                }
            }
        }
    }
    out
}

fn raw_errors(osc: &osc::Osc) -> Vec<f64> {
    let mut out = Vec::new();
    for (obj, rep) in osc.objectives().iter().zip(osc.reports()) {
        if rep.active && obj.projected {
            for d in 0..rep.eval.dim {
                if obj.kd[d] > 0.0 {
                    out.push(rep.feedback_raw[d] / obj.kd[d]);
                }
            }
        }
    }
    out
}

#[test]
fn projected_error_is_invariant_to_impulsive_velocity_jumps() {
    let cassie = common::cassie();
    let mut osc = common::osc(&cassie, OscSettings::default());
    let mut data = common::data(&cassie);
    let mut rng = common::rng(50);
    for trial in 0..30 {
        let (q, mut v) = common::random_state(&cassie, &mut rng);
        // Put v on the constraint manifold J_h v = 0 (a real robot's velocity is).
        let refs = common::references(&mut rng);
        let (mode, stance, foot) = if trial % 2 == 0 { (1, Stance::Flight, 1) } else { (3, Stance::Flight, 0) };
        osc.update(&cassie, &mut data, &common::input(&q, &v, &refs, mode, stance, 1.0, Some(foot)));
        let (jh, _) = osc.holonomic_jacobian();
        let (m, _) = osc.dynamics_terms();
        let minv = m.try_inverse().unwrap();
        let vv = SVector::<f64, 22>::from_column_slice(&v);
        let s: SMatrix<f64, 6, 6> = jh * minv * jh.transpose();
        let vc = vv - minv * jh.transpose() * (s.try_inverse().unwrap() * (jh * vv));
        v.copy_from_slice(vc.as_slice());

        osc.update(&cassie, &mut data, &common::input(&q, &v, &refs, mode, stance, 1.0, Some(foot)));
        let before = projected_errors(&osc);
        let raw_before = raw_errors(&osc);
        let lam = SVector::<f64, 6>::from_iterator((0..6).map(|k| [20.0, -10.0, 80.0, 5.0, 15.0, 120.0][k] * (1.0 + 0.1 * trial as f64)));
        let dv = impulse_jump(&osc, foot, &lam);
        let v2: Vec<f64> = (0..22).map(|k| v[k] + dv[k]).collect();
        osc.update(&cassie, &mut data, &common::input(&q, &v2, &refs, mode, stance, 1.0, Some(foot)));
        let after = projected_errors(&osc);
        let raw_after = raw_errors(&osc);
        let change: f64 = before.iter().zip(&after).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        let raw_change: f64 = raw_before.iter().zip(&raw_after).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        assert!(change < 1e-9 * (1.0 + raw_change), "trial {trial}: projected error moved by {change} (raw by {raw_change})");
        assert!(raw_change > 1e-3, "the jump must change the raw error ({raw_change})");
    }
}

#[test]
fn alpha_zero_is_exactly_the_unprojected_controller() {
    let cassie = common::cassie();
    let mut with = common::osc(&cassie, OscSettings::default());
    let off = OscSettings { projection: osc::ProjectionSettings { enabled: false, ..Default::default() }, ..OscSettings::default() };
    let mut without = common::osc(&cassie, off);
    let mut data = common::data(&cassie);
    let mut rng = common::rng(51);
    for trial in 0..20 {
        let (q, v) = common::random_state(&cassie, &mut rng);
        let refs = common::references(&mut rng);
        let (mode, stance) = common::MODES[trial % 4];
        with.reset();
        without.reset();
        let a = with.update(&cassie, &mut data, &common::input(&q, &v, &refs, mode, stance, 0.0, Some(trial % 2)));
        let b = without.update(&cassie, &mut data, &common::input(&q, &v, &refs, mode, stance, 0.0, Some(trial % 2)));
        assert_eq!(a.u, b.u, "trial {trial}");
        with.reset();
        without.reset();
        // And α > 0 does change the command when the projection is on.
        let c = with.update(&cassie, &mut data, &common::input(&q, &v, &refs, mode, stance, 1.0, Some(trial % 2)));
        let d = without.update(&cassie, &mut data, &common::input(&q, &v, &refs, mode, stance, 1.0, Some(trial % 2)));
        assert!((c.u - d.u).amax() > 1e-9, "trial {trial}");
    }
}
