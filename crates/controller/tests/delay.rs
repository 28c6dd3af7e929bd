//! The actuation-delay compensation (`controller.delay_compensation`): the state it predicts,
//! checked against an independent fine integration, and its settings check.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use common::{stand, without_line};
use controller::{Controller, ControllerSettings, DEFAULT_SETTINGS};
use dynamics::cassie::{NQ, NV};
use fsm::Command;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

fn with_compensation(tau: &str) -> Result<Controller, controller::ControllerError> {
    let text = without_line(DEFAULT_SETTINGS, "delay_compensation").replacen(
        "[controller]\n",
        &format!("[controller]\ndelay_compensation = {tau}\n"),
        1,
    );
    assert!(text.contains("delay_compensation"), "the shipped file has no [controller] table");
    let settings = ControllerSettings::from_toml_str(&text)?;
    Controller::new(dynamics::Cassie::shipped().expect("model"), settings)
}

/// A velocity with every coordinate moving: the base translating and turning about all three
/// body axes, every joint turning.
fn moving_velocity() -> Vec<f64> {
    (0..NV).map(|k| 0.3 * ((k as f64) * 0.7).sin() + if (3..6).contains(&k) { 1.5 } else { 0.0 }).collect()
}

/// Integrates q̇ = v(t), v(t) = v + a t (base rate in the body frame) over τ in `n` small steps.
fn fine_integration(c: &Controller, q: &[f64], v: &[f64], a: &[f64], tau: f64, n: usize) -> [f64; NQ] {
    let h = tau / n as f64;
    let mut x = [0.0; NQ];
    x.copy_from_slice(q);
    let mut next = [0.0; NQ];
    for i in 0..n {
        let tm = (i as f64 + 0.5) * h;
        let vm: Vec<f64> = (0..NV).map(|k| v[k] + a[k] * tm).collect();
        dynamics::integrate(&c.cassie().model, &x, &vm, h, &mut next).expect("integrate");
        x = next;
    }
    x
}

fn quat(q: &[f64]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[4], q[5], q[6]))
}

#[test]
fn the_prediction_is_the_state_tau_ahead_at_the_last_qp_accelerations() {
    let tau = 0.003;
    let mut c = with_compensation("0.003").expect("controller");
    let (q, v0) = stand();
    for k in 0..300 {
        c.step(k as f64 * 1e-3, &q, &v0, Command::default(), Some([true, true]));
    }
    let v = moving_velocity();
    let (u, info) = c.step(0.3, &q, &v, Command::default(), Some([true, true]));
    assert!(info.status.is_usable() && u.iter().all(|x| x.is_finite()), "{:?}", info.status);
    // The record keeps the state as given, not the prediction.
    assert_eq!(c.record().q.as_slice(), q.as_slice());
    assert_eq!(c.record().v.as_slice(), v.as_slice());

    let a: Vec<f64> = c.osc().solution().vdot.iter().copied().collect();
    assert!(a.iter().any(|x| x.abs() > 1.0), "the QP's accelerations are all near zero: {a:?}");
    let (mut qp, mut vp) = ([0.0; NQ], [0.0; NV]);
    assert!(c.predict(&q, &v, tau, &mut qp, &mut vp));
    for k in 0..NV {
        assert!((vp[k] - (v[k] + a[k] * tau)).abs() < 1e-12, "v[{k}]");
    }
    let fine = fine_integration(&c, &q, &v, &a, tau, 1000);
    for k in (0..3).chain(7..NQ) {
        assert!((qp[k] - fine[k]).abs() < 1e-9, "q[{k}]: {} against {}", qp[k], fine[k]);
    }
    // The base orientation differs from the fine integration by the rate and acceleration's
    // commutator only, O(τ³ |ω| |ω̇|).
    let angle = quat(&qp).angle_to(&quat(&fine));
    assert!(angle < 1e-6, "orientation off by {angle} rad");
    // And the prediction did move: a 1.5 rad/s turn for 3 ms.
    assert!(quat(&qp).angle_to(&quat(&q)) > 0.004);
}

#[test]
fn before_any_qp_the_prediction_is_at_constant_velocity() {
    let c = with_compensation("0.003").expect("controller");
    let (q, _) = stand();
    let mut v = vec![0.0; NV];
    v[5] = 2.0; // yaw rate about the body z axis (the stand pose is level)
    v[0] = 1.0;
    v[10] = -3.0;
    let tau = 0.01;
    let (mut qp, mut vp) = ([0.0; NQ], [0.0; NV]);
    assert!(c.predict(&q, &v, tau, &mut qp, &mut vp));
    assert_eq!(vp.as_slice(), v.as_slice());
    assert!((qp[0] - (q[0] + 0.01)).abs() < 1e-15);
    let turned = quat(&q).inverse() * quat(&qp);
    let expected = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.02);
    assert!(turned.angle_to(&expected) < 1e-12, "{turned:?}");
    // Bad input: no prediction rather than a panic.
    let mut nan = v.clone();
    nan[3] = f64::NAN;
    assert!(!c.predict(&q, &nan, tau, &mut qp, &mut vp));
    assert!(!c.predict(&q, &v[..21], tau, &mut qp, &mut vp));
    assert!(!c.predict(&q[..22], &v, tau, &mut qp, &mut vp));
}

#[test]
fn a_bad_delay_compensation_is_named() {
    for bad in ["-0.001", "0.05", "nan", "inf"] {
        let err = with_compensation(bad).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("delay_compensation"), "{bad}: {err:?}");
    }
    assert!(with_compensation("0.0").is_ok());
    assert!(with_compensation("0.02").is_ok());
}

/// With the compensation on, the controller is exactly the uncompensated one run on the
/// predicted states: fed the predictions of the compensated controller, an uncompensated one
/// gives the same torques on every tick, and they differ from the torques on the given state.
#[test]
fn the_compensated_controller_runs_on_the_predicted_state() {
    let tau = 0.003;
    let (q, _) = stand();
    let mut on = with_compensation("0.003").expect("controller");
    let mut off = with_compensation("0.0").expect("controller");
    let mut plain = with_compensation("0.0").expect("controller");
    on.request(fsm::GaitRequest::Run);
    off.request(fsm::GaitRequest::Run);
    plain.request(fsm::GaitRequest::Run);
    let base = moving_velocity();
    let (mut qp, mut vp) = ([0.0; NQ], [0.0; NV]);
    let mut largest = 0.0_f64;
    for k in 0..800 {
        let t = k as f64 * 1e-3;
        let v: Vec<f64> = base.iter().map(|x| 0.2 * x * (7.0 * t).sin()).collect();
        let contacts = Some([k % 300 < 170, k % 300 >= 150]);
        let cmd = Command { vx: 0.5, vy: 0.0, yaw_rate: 0.0 };
        assert!(on.predict(&q, &v, tau, &mut qp, &mut vp), "tick {k}");
        let (u_on, i_on) = on.step(t, &q, &v, cmd, contacts);
        let (u_off, i_off) = off.step(t, &qp, &vp, cmd, contacts);
        let (u_plain, _) = plain.step(t, &q, &v, cmd, contacts);
        assert_eq!(u_on, u_off, "tick {k}");
        assert_eq!((i_on.mode, i_on.status), (i_off.mode, i_off.status), "tick {k}");
        largest = largest.max(u_on.iter().zip(u_plain.iter()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max));
    }
    assert!(largest > 1.0, "the prediction never moved the torques (largest difference {largest} N·m)");
}
