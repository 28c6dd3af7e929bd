//! Reference generators: Raibert footstep, swing spline, SLIP, heading, toe, command filter.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use fsm::{
    Command, CommandFilter, CommandFilterSettings, FsmError, HeadingReference, HeadingSettings, RaibertSettings, Side, SlipSettings,
    SwingEndCondition, SwingSettings, SwingTrajectory, raibert_footstep, slip_length_target, slip_pelvis_target, toe_target,
    toe_target_rate,
};
use nalgebra::{UnitQuaternion, Vector2, Vector3};

fn close3(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64) -> bool {
    (a - b).amax() < tol
}

// ---------- Raibert (eq. 15) ----------

#[test]
fn raibert_zero_speed_gives_neutral_point() {
    let s = RaibertSettings::default();
    let z = Vector2::zeros();
    assert_eq!(raibert_footstep(&z, 0.7, &z, Side::Left, &s), Vector3::new(0.0, 0.04, -0.875));
    assert_eq!(raibert_footstep(&z, 0.7, &z, Side::Right, &s), Vector3::new(0.0, -0.04, -0.875));
}

#[test]
fn raibert_law_and_yaw_frame() {
    let s = RaibertSettings::default();
    // Running at the commanded 1 m/s: neutral point ½·0.3·1.
    let p = raibert_footstep(&Vector2::new(1.0, 0.0), 0.0, &Vector2::new(1.0, 0.0), Side::Left, &s);
    assert!(close3(&p, &Vector3::new(0.15, 0.04, -0.875), 1e-12));
    // 0.2 m/s too slow: step back by k_x·0.2 less than neutral.
    let p = raibert_footstep(&Vector2::new(0.8, 0.0), 0.0, &Vector2::new(1.0, 0.0), Side::Left, &s);
    assert!((p.x - (0.12 - 0.06)).abs() < 1e-12);
    // Lateral: ½·0.3·0.1 + 0.6·0.1 + 0.04.
    let p = raibert_footstep(&Vector2::new(0.0, 0.1), 0.0, &Vector2::zeros(), Side::Left, &s);
    assert!((p.y - (0.015 + 0.06 + 0.04)).abs() < 1e-12);
    // Same body velocity seen with a yawed pelvis: same footstep.
    let yaw = 1.1f64;
    let vb = Vector2::new(0.5, 0.05);
    let vw = Vector2::new(yaw.cos() * vb.x - yaw.sin() * vb.y, yaw.sin() * vb.x + yaw.cos() * vb.y);
    let a = raibert_footstep(&vw, yaw, &Vector2::new(0.3, 0.0), Side::Right, &s);
    let b = raibert_footstep(&vb, 0.0, &Vector2::new(0.3, 0.0), Side::Right, &s);
    assert!(close3(&a, &b, 1e-12));
    // The authors' gains.
    let s = RaibertSettings::authors();
    let p = raibert_footstep(&Vector2::new(1.0, 0.0), 0.0, &Vector2::zeros(), Side::Left, &s);
    assert!((p.x - 0.16).abs() < 1e-12);
}

#[test]
fn raibert_clamps() {
    let s = RaibertSettings::default();
    let fast = Vector2::new(5.0, 3.0);
    let z = Vector2::zeros();
    let l = raibert_footstep(&fast, 0.0, &z, Side::Left, &s);
    let r = raibert_footstep(&fast, 0.0, &z, Side::Right, &s);
    assert_eq!((l.x, l.y), (0.4, 0.2));
    assert_eq!((r.x, r.y), (0.4, -0.04));
    let l = raibert_footstep(&-fast, 0.0, &z, Side::Left, &s);
    let r = raibert_footstep(&-fast, 0.0, &z, Side::Right, &s);
    assert_eq!((l.x, l.y), (-0.4, 0.04));
    assert_eq!((r.x, r.y), (-0.4, -0.2));
}

// ---------- Swing spline ----------

fn swing(end: SwingEndCondition) -> SwingTrajectory {
    let settings = SwingSettings { end_condition: end, ..SwingSettings::default() };
    SwingTrajectory::from_footstep(
        1.0,
        1.5,
        &Vector3::new(-0.2, 0.12, -0.85),
        &Vector3::new(0.25, 0.1, -0.875),
        1.0,
        Side::Left,
        &settings,
        &RaibertSettings::default(),
    )
    .unwrap()
}

#[test]
fn swing_mid_knot_and_knots_are_interpolated() {
    for end in [SwingEndCondition::NotAKnot, SwingEndCondition::Natural] {
        let traj = swing(end);
        let [t0, t1, t2] = traj.times();
        assert!((t1 - 1.3).abs() < 1e-12);
        let [y0, y1, y2] = traj.knots();
        let expected_mid = y0 + (y2 - y0) * 0.8 + Vector3::new(0.0, 0.0, 0.3);
        assert!(close3(&y1, &expected_mid, 1e-12));
        for (t, y) in [(t0, y0), (t1, y1), (t2, y2)] {
            assert!(close3(&traj.sample(t).position, &y, 1e-12), "{end:?} at {t}");
        }
    }
    // Lift scale clamp(v_x/2.5, 1, 1.4).
    let lift = |vx: f64| {
        let t = SwingTrajectory::from_footstep(
            0.0,
            1.0,
            &Vector3::new(0.0, 0.1, -0.8),
            &Vector3::new(0.0, 0.1, -0.8),
            vx,
            Side::Left,
            &SwingSettings::default(),
            &RaibertSettings::default(),
        )
        .unwrap();
        t.knots()[1].z + 0.8
    };
    assert!((lift(0.0) - 0.30).abs() < 1e-12);
    assert!((lift(3.0) - 0.36).abs() < 1e-12);
    assert!((lift(9.0) - 0.42).abs() < 1e-12);
}

#[test]
fn swing_is_c2_at_the_mid_knot_and_derivatives_match_finite_differences() {
    for end in [SwingEndCondition::NotAKnot, SwingEndCondition::Natural] {
        let traj = swing(end);
        let t1 = traj.times()[1];
        let e = 1e-7;
        let (a, b) = (traj.sample(t1 - e), traj.sample(t1 + e));
        assert!(close3(&a.position, &b.position, 1e-6));
        assert!(close3(&a.velocity, &b.velocity, 1e-5), "C1 {end:?}");
        assert!(close3(&a.acceleration, &b.acceleration, 1e-4), "C2 {end:?}");
        let h = 1e-5;
        for i in 1..100 {
            let t = 1.0 + 0.005 * i as f64;
            let s = traj.sample(t);
            let fd_v = (traj.sample(t + h).position - traj.sample(t - h).position) / (2.0 * h);
            let fd_a = (traj.sample(t + h).velocity - traj.sample(t - h).velocity) / (2.0 * h);
            assert!(close3(&s.velocity, &fd_v, 1e-6), "{end:?} v at {t}");
            // Jerk jumps at the mid knot (natural ends), so the central difference of v is O(h)
            // off there; check a away from it (C² at the knot is checked above).
            if (t - t1).abs() > 2.0 * h {
                assert!(close3(&s.acceleration, &fd_a, 1e-4), "{end:?} a at {t}");
            }
        }
    }
    // Not-a-knot with 3 knots is one quadratic: constant acceleration.
    let q = swing(SwingEndCondition::NotAKnot);
    assert!(close3(&q.sample(1.05).acceleration, &q.sample(1.45).acceleration, 1e-9));
    // Natural: zero acceleration at the ends.
    let n = swing(SwingEndCondition::Natural);
    assert!(n.sample(1.0 + 1e-9).acceleration.amax() < 1e-5);
    assert!(n.sample(1.5 - 1e-9).acceleration.amax() < 1e-5);
}

#[test]
fn swing_is_clamped_outside_and_rejects_bad_input() {
    let traj = swing(SwingEndCondition::NotAKnot);
    let [y0, _, y2] = traj.knots();
    for (t, y) in [(0.0, y0), (1.0, y0), (1.5, y2), (9.0, y2)] {
        let s = traj.sample(t);
        assert_eq!(s.position, y);
        assert_eq!(s.velocity, Vector3::zeros());
        assert_eq!(s.acceleration, Vector3::zeros());
    }
    assert!(traj.sample(f64::NAN).position.x.is_nan());
    let k = [Vector3::zeros(); 3];
    assert!(matches!(SwingTrajectory::new([1.0, 1.0, 1.0], k, SwingEndCondition::NotAKnot), Err(FsmError::EmptySwingInterval { .. })));
    let mut bad = k;
    bad[1].y = f64::NAN;
    assert!(SwingTrajectory::new([0.0, 0.5, 1.0], bad, SwingEndCondition::Natural).is_err());
}

#[test]
fn an_overdue_swing_descends_at_its_touchdown_velocity_within_the_bound() {
    for end in [SwingEndCondition::NotAKnot, SwingEndCondition::Natural] {
        let traj = swing(end);
        let y2 = traj.knots()[2];
        // The end velocity is the one-sided finite difference of the spline at t2.
        let h = 1e-6;
        let fd = (traj.sample(1.5 - 1e-9).position - traj.sample(1.5 - h).position) / (h - 1e-9);
        assert!(close3(&traj.end_velocity(), &fd, 1e-5), "{end:?}: {} vs {fd}", traj.end_velocity());
        let vz = traj.end_velocity().z;
        assert!(vz < -0.5, "the swing comes down at touchdown: {vz}");
        // Before t2 it is the spline itself; 10 ms past it, 10 ms further down at vz.
        assert_eq!(traj.sample_past_touchdown(1.3, 0.05), traj.sample(1.3));
        let s = traj.sample_past_touchdown(1.51, 0.05);
        assert!(close3(&s.position, &Vector3::new(y2.x, y2.y, y2.z + 0.01 * vz), 1e-12));
        assert_eq!(s.velocity, Vector3::new(0.0, 0.0, vz));
        // Position continuous at t2; held 0.05 m below the footstep once that far down.
        assert!(close3(&traj.sample_past_touchdown(1.5 + 1e-9, 0.05).position, &y2, 1e-8));
        let deep = traj.sample_past_touchdown(2.0, 0.05);
        assert!(close3(&deep.position, &Vector3::new(y2.x, y2.y, y2.z - 0.05), 1e-12));
        assert_eq!(deep.velocity, Vector3::zeros());
    }
    let bad = SwingSettings { max_overdue_descent: -0.01, ..SwingSettings::default() };
    assert!(matches!(bad.validate(), Err(FsmError::InvalidSetting { field: "swing.max_overdue_descent", .. })));
    let bad = SwingSettings { max_overdue_descent: 0.5, ..SwingSettings::default() };
    assert!(bad.validate().is_err());
}

#[test]
fn swing_mid_knot_and_target_are_clamped() {
    let traj = SwingTrajectory::from_footstep(
        0.0,
        0.5,
        &Vector3::new(0.0, -0.05, -0.85), // a right foot that crossed under the pelvis
        &Vector3::new(0.9, -0.5, -0.875),
        0.0,
        Side::Right,
        &SwingSettings::default(),
        &RaibertSettings::default(),
    )
    .unwrap();
    let [_, y1, y2] = traj.knots();
    assert_eq!((y2.x, y2.y), (0.4, -0.2));
    assert_eq!(y1.x, 0.4); // 0.72 clamped
    assert_eq!(y1.y, -0.2); // −0.41 clamped
}

// ---------- SLIP, heading, toe ----------

#[test]
fn slip_targets() {
    let s = SlipSettings::default();
    assert_eq!(slip_length_target(&s), 0.85);
    assert_eq!((s.kp, s.kd), (65.0, 5.0));
    assert_eq!(slip_pelvis_target(Side::Left, &s), Vector3::new(0.0, -0.1, 0.85));
    assert_eq!(slip_pelvis_target(Side::Right, &s), Vector3::new(0.0, 0.1, 0.85));
}

#[test]
fn heading_target_is_yaw_ahead_with_zero_roll_pitch() {
    let h = HeadingReference::new(HeadingSettings::default()).unwrap();
    let pelvis = UnitQuaternion::from_euler_angles(0.1, -0.05, 0.3);
    let target = h.target(&pelvis, 1.0).unwrap();
    let (roll, pitch, yaw) = target.orientation.euler_angles();
    assert!(roll.abs() < 1e-12 && pitch.abs() < 1e-12);
    assert!((yaw - 0.4).abs() < 1e-9, "{yaw}");
    assert_eq!(target.angular_velocity, Vector3::new(0.0, 0.0, 1.0));
    assert!((fsm::yaw_of(&pelvis) - 0.3).abs() < 0.02); // yaw of the x-axis under roll/pitch
    assert!(h.target(&pelvis, f64::NAN).is_err());
}

/// Cassie's foot in the sagittal plane (models/cassie: toe joint axis = world −y at zero hip
/// roll/yaw, contact points front (−0.0457, 0.112, 0), rear (0.088, 0, 0) in the toe frame).
/// `theta` = summed leg pitch angles (hip pitch + knee + ankle + toe); level at ≈ −0.874 rad.
fn foot_points(theta: f64, heading: f64) -> (Vector3<f64>, Vector3<f64>) {
    let local = |p: [f64; 2]| {
        let (s, c) = theta.sin_cos();
        let (x, y) = (c * p[0] - s * p[1], s * p[0] + c * p[1]);
        // Thigh frame: x → world −z, y → world +x; then yaw the whole leg by `heading`.
        let (sh, ch) = heading.sin_cos();
        Vector3::new(ch * y, sh * y, -x) + Vector3::new(0.3, -0.1, 0.05)
    };
    (local([0.088, 0.0]), local([-0.0457, 0.112]))
}

#[test]
fn toe_target_levels_a_tilted_foot() {
    let q_level_sum = (0.112f64).atan2(0.1337) - std::f64::consts::FRAC_PI_2; // Δ along −x
    let (rear, front) = foot_points(q_level_sum, 0.0);
    assert!((rear.z - front.z).abs() < 1e-12 && rear.x < front.x, "level, rear behind");
    for tilt in [-0.4, -0.1, 0.05, 0.3] {
        for heading in [0.0, 0.7] {
            let q_toe = -1.68 + tilt;
            let (rear, front) = foot_points(q_level_sum + tilt, heading);
            let target = toe_target(q_toe, &rear, &front);
            let (rear, front) = foot_points(q_level_sum + tilt + (target - q_toe), heading);
            assert!((rear.z - front.z).abs() < 1e-12, "tilt {tilt}: sole not level");
            assert!((target - (-1.68)).abs() < 1e-12);
        }
    }
    // Front low (Δz > 0) → larger target, which raises the front.
    let (rear, front) = foot_points(q_level_sum - 0.2, 0.0);
    assert!(rear.z > front.z && toe_target(0.0, &rear, &front) > 0.0);
}

// ---------- Command filter ----------

#[test]
fn command_filter_rate_limits_then_low_passes() {
    let mut f = CommandFilter::new(CommandFilterSettings { yaw_rate_range: [-3.0, 3.0], ..Default::default() }).unwrap();
    let step = Command { vx: 1.0, vy: -0.3, yaw_rate: 2.0 };
    let dt = 0.001;
    let mut prev = f.output();
    for i in 1..=6000 {
        let out = f.update(dt, &step).unwrap();
        assert!((out.vx - prev.vx).abs() <= 0.5 * dt + 1e-12, "tick {i}");
        assert!((out.vy - prev.vy).abs() <= 0.5 * dt + 1e-12);
        assert!((out.yaw_rate - prev.yaw_rate).abs() <= 1.0 * dt + 1e-12);
        if i == 1000 {
            // Ramp at 0.5 m/s² reached 0.5; the low-pass lags behind by ≈ a·τ.
            assert!(out.vx < 0.5 && out.vx > 0.5 - 0.5 * 0.1 - 0.01, "{}", out.vx);
            // Yaw rate: ramp only (unfiltered by default).
            assert!((out.yaw_rate - 1.0).abs() < 1e-9);
        }
        prev = out;
    }
    assert!((prev.vx - 1.0).abs() < 1e-6 && (prev.vy + 0.3).abs() < 1e-6 && (prev.yaw_rate - 2.0).abs() < 1e-9);
    // Bad input: error, state held.
    assert_eq!(f.update(0.0, &step), Err(FsmError::InvalidTimeStep));
    // A bad command is refused, the filter holds its course toward the last accepted one.
    let out = f.update(dt, &Command { vx: f64::NAN, ..step }).unwrap();
    assert_eq!(f.rejection(), Some(fsm::CommandRejection::NonFinite { axis: "vx" }));
    assert!((out.vx - prev.vx).abs() < 1e-9 && f.target() == step);
    f.reset(&Command::default()).unwrap();
    assert_eq!(f.output(), Command::default());
}

#[test]
fn out_of_range_commands_are_refused_and_the_ramp_goes_on_toward_the_last_accepted_one() {
    let mut f = CommandFilter::new(CommandFilterSettings { lowpass_tau: 0.0, ..Default::default() }).unwrap();
    let good = Command { vx: 1.0, vy: 0.0, yaw_rate: 0.0 };
    for _ in 0..100 {
        f.update(1e-3, &good).unwrap();
    }
    assert_eq!(f.rejection(), None);
    let v100 = f.output().vx;
    assert!((v100 - 0.05).abs() < 1e-9, "{v100}");
    // 50 m/s, an infinite yaw rate, a lateral beyond range: each refused, the ramp continues at 0.5 m/s².
    for (k, bad) in
        [Command { vx: 50.0, ..good }, Command { yaw_rate: f64::INFINITY, ..good }, Command { vy: 0.9, ..good }].iter().enumerate()
    {
        let out = f.update(1e-3, bad).unwrap();
        assert!(f.rejection().is_some(), "{bad:?}");
        assert!((out.vx - (v100 + 0.0005 * (k as f64 + 1.0))).abs() < 1e-9, "{out:?}");
        assert_eq!(f.target(), good);
    }
    assert!(matches!(f.rejection(), Some(fsm::CommandRejection::OutOfRange { axis: "vy", .. })));
    assert!(f.rejection().unwrap().to_string().contains("vy = 0.9"));
    // The next good command is accepted again.
    f.update(1e-3, &Command { vx: 2.0, ..good }).unwrap();
    assert_eq!(f.rejection(), None);
    assert_eq!(f.target().vx, 2.0);
    // Ranges must contain 0 and be intervals.
    assert!(CommandFilter::new(CommandFilterSettings { vx_range: [0.5, 3.0], ..Default::default() }).is_err());
    assert!(CommandFilter::new(CommandFilterSettings { vy_range: [0.5, -0.5], ..Default::default() }).is_err());
    assert!(f.reset(&Command { vx: 50.0, ..good }).is_err());
}

#[test]
fn lateral_rate_limit_is_separate_when_set() {
    let s = fsm::CommandFilterSettings {
        max_linear_accel: 0.5,
        max_lateral_accel: Some(0.2),
        lowpass_tau: 0.0,
        vy_range: [-1.0, 1.0],
        ..Default::default()
    };
    let mut f = fsm::CommandFilter::new(s).unwrap();
    let mut out = fsm::Command::default();
    for _ in 0..1000 {
        out = f.update(1e-3, &fsm::Command { vx: 1.0, vy: -1.0, yaw_rate: 0.0 }).unwrap();
    }
    assert!((out.vx - 0.5).abs() < 1e-9, "{out:?}");
    assert!((out.vy + 0.2).abs() < 1e-9, "{out:?}");
    let bad = fsm::CommandFilterSettings { max_lateral_accel: Some(0.0), ..Default::default() };
    assert!(fsm::CommandFilter::new(bad).is_err());
}

#[test]
fn ramping_is_the_rate_limiter_moving_not_the_lowpass_tail() {
    // 0.5 m/s² toward 1 m/s (vx) and 0.2 m/s² toward 0.1 m/s (vy): vy's ramp ends at 0.5 s, vx's
    // at 2.0 s; the default low-pass (τ = 0.099 s) still moves the output after both.
    let s = CommandFilterSettings { max_lateral_accel: Some(0.2), ..Default::default() };
    let mut f = CommandFilter::new(s).unwrap();
    let raw = Command { vx: 1.0, vy: 0.1, yaw_rate: 0.0 };
    let mut seen = Vec::new();
    for k in 1..=2100 {
        f.update(1e-3, &raw).unwrap();
        if [499, 501, 1999, 2001].contains(&k) {
            seen.push((k, f.ramping()));
        }
    }
    assert_eq!(seen, [(499, [true, true]), (501, [true, false]), (1999, [true, false]), (2001, [false, false])]);
    assert!(f.output().vx < 1.0 - 1e-3, "the low-pass tail is still there: {}", f.output().vx);
    f.reset(&Command::default()).unwrap();
    assert_eq!(f.ramping(), [false, false]);
}

/// The toe target's rate against a central difference of the target along a tilting, yawing,
/// rolling and moving foot, with the toe joint moving too.
#[test]
fn toe_target_rate_is_the_targets_time_derivative() {
    let points = |t: f64| {
        let rot = UnitQuaternion::from_euler_angles(0.2 * (3.0 * t).sin(), -0.9 + 1.5 * t, 0.4 * t);
        let c = Vector3::new(2.0 * t, 0.3 * t * t, 0.1 * (5.0 * t).cos());
        (rot * Vector3::new(-0.07, 0.0, 0.02) + c, rot * Vector3::new(0.1, 0.01, -0.01) + c)
    };
    let q_toe = |t: f64| -1.6 + 0.8 * (2.0 * t).sin();
    let target = |t: f64| {
        let (rear, front) = points(t);
        toe_target(q_toe(t), &rear, &front)
    };
    for t in [0.0, 0.13, 0.4, 0.77] {
        let h = 1e-6;
        let (rear_p, front_p) = points(t + h);
        let (rear_m, front_m) = points(t - h);
        let (rear, front) = points(t);
        let qd = (q_toe(t + h) - q_toe(t - h)) / (2.0 * h);
        let rate = toe_target_rate(qd, &rear, &front, &((rear_p - rear_m) / (2.0 * h)), &((front_p - front_m) / (2.0 * h)));
        let fd = (target(t + 1e-5) - target(t - 1e-5)) / 2e-5;
        assert!((rate - fd).abs() < 1e-6 * (1.0 + fd.abs()), "t {t}: rate {rate}, difference {fd}");
        assert!(rate.abs() > 0.1, "t {t}: the test moves the target");
    }
    // The foot still and the toe still: no rate; coincident points: NaN.
    let (rear, front) = points(0.3);
    assert_eq!(toe_target_rate(0.0, &rear, &front, &Vector3::zeros(), &Vector3::zeros()), 0.0);
    assert!(toe_target_rate(0.0, &rear, &rear, &Vector3::zeros(), &Vector3::zeros()).is_nan());
}

/// The held heading integrates the commanded yaw rate, stays within `max_hold_error` of a pelvis
/// that does not follow, starts from the pelvis yaw and wraps across ±π.
#[test]
fn held_heading_integrates_the_command_within_its_bound() {
    let h = HeadingReference::new(HeadingSettings { hold: true, max_hold_error: 0.3, ..Default::default() }).unwrap();
    let yawed = |y: f64| UnitQuaternion::from_axis_angle(&Vector3::z_axis(), y);
    let mut held = f64::NAN;
    let t0 = h.held_target(&yawed(0.5), 1.0, 0.001, &mut held).unwrap();
    assert_eq!(held, 0.5, "starts from the pelvis yaw");
    assert_eq!(t0.angular_velocity, Vector3::new(0.0, 0.0, 1.0));
    // A pelvis that follows the command exactly: the held heading stays on it.
    for k in 1..=1000 {
        let y = 0.5 + 0.001 * f64::from(k);
        let t = h.held_target(&yawed(y), 1.0, 0.001, &mut held).unwrap();
        assert!((held - y).abs() < 1e-9 && (t.yaw - y).abs() < 1e-9, "tick {k}: held {held}, pelvis {y}");
    }
    // A pelvis stuck at 1.5: the held heading runs 0.3 ahead and stops there.
    for _ in 0..2000 {
        h.held_target(&yawed(1.5), 1.0, 0.001, &mut held).unwrap();
    }
    assert!((held - 1.8).abs() < 1e-9, "{held}");
    // A pelvis that drifts with no command: the target stays where the heading was.
    let mut held = f64::NAN;
    h.held_target(&yawed(0.0), 0.0, 0.001, &mut held).unwrap();
    let t = h.held_target(&yawed(0.05), 0.0, 0.001, &mut held).unwrap();
    assert!(held.abs() < 1e-12 && t.yaw.abs() < 1e-12, "{held}");
    // Across ±π: the error is the short way round.
    let mut held = 3.1;
    let t = h.held_target(&yawed(-3.1), 0.0, 0.001, &mut held).unwrap();
    let err = (t.orientation.inverse() * yawed(-3.1)).angle();
    assert!((err - (std::f64::consts::TAU - 6.2)).abs() < 1e-9, "{err}");
    assert!(h.held_target(&yawed(0.0), 0.0, f64::NAN, &mut held).is_err());
    assert!(HeadingSettings { max_hold_error: -1.0, ..Default::default() }.validate().is_err());
}
