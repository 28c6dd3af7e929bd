//! Gait clock: mode sequence, exact switches, no drift over 100 s, timing vector, time to
//! impact, variable timing clamps, bad time input.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use fsm::{Fsm, FsmError, FsmOutput, GaitInput, GaitSettings, Mode, Side};

const TOL: f64 = 1e-9;

fn clock(settings: GaitSettings) -> Fsm {
    Fsm::new(settings).unwrap()
}

fn at(settings: GaitSettings, t: f64) -> FsmOutput {
    clock(settings).update(t, &GaitInput::NONE).unwrap()
}

#[test]
fn mode_sequence_with_exact_boundaries() {
    let s = GaitSettings::default();
    let mut fsm = clock(s);
    let offsets = [0.0, 0.3, 0.4, 0.7];
    for stride in 0..10 {
        for (i, mode) in Mode::CYCLE.iter().enumerate() {
            let t = stride as f64 * 0.8 + offsets[i];
            if t > 1e-6 {
                let before = fsm.update(t - 1e-6, &GaitInput::NONE).unwrap();
                assert_eq!(before.mode, mode.advance(-1), "just before t = {t}");
            }
            let out = fsm.update(t, &GaitInput::NONE).unwrap();
            assert_eq!(out.mode, *mode, "at t = {t}");
            assert!((out.mode_start - t).abs() < TOL);
            assert!(out.time_in_mode.abs() < TOL && out.phase.abs() < 1e-8);
        }
    }
}

#[test]
fn cycle_helpers() {
    assert_eq!(Mode::LeftStance.next(), Mode::LeftFlight);
    assert_eq!(Mode::RightFlight.next(), Mode::LeftStance);
    assert_eq!(Mode::LeftStance.advance(-1), Mode::RightFlight);
    assert_eq!(Mode::LeftStance.stance_side(), Some(Side::Left));
    assert_eq!(Mode::LeftFlight.stance_side(), None);
    assert_eq!(Mode::LeftStance.contacts(), [true, false]);
    assert_eq!(Mode::RightStance.swing_feet(), [true, false]);
    assert_eq!(Mode::LeftFlight.swing_feet(), [true, true]);
    assert_eq!(Mode::LeftFlight.next_stance_side(), Side::Right);
    assert_eq!(Mode::RightFlight.last_stance_side(), Side::Right);
    assert!(Mode::LeftStance.is_swing(Side::Right) && !Mode::LeftStance.is_swing(Side::Left));
}

/// Mode from the integer tick count: ticks of 0.5 ms, durations in ticks.
fn expected_mode(tick: u64, stance: u64, flight: u64) -> (Mode, u64) {
    let r = tick % (2 * (stance + flight));
    let stride_start = tick - r;
    let bounds = [0, stance, stance + flight, 2 * stance + flight];
    let c = (0..4).rev().find(|&c| r >= bounds[c]).unwrap();
    (Mode::CYCLE[c], stride_start + bounds[c])
}

#[test]
fn no_drift_over_100_seconds() {
    for (flight, flight_ticks) in [(0.10, 200), (0.09, 180)] {
        let s = GaitSettings { flight_duration: flight, ..GaitSettings::default() };
        let mut fsm = clock(s);
        for tick in 0..=200_000u64 {
            let t = tick as f64 * 0.0005;
            let out = fsm.update(t, &GaitInput::NONE).unwrap();
            let (mode, start) = expected_mode(tick, 600, flight_ticks);
            assert_eq!(out.mode, mode, "tick {tick}");
            assert!((out.mode_start - start as f64 * 0.0005).abs() < TOL, "tick {tick}");
        }
    }
}

#[test]
fn initial_mode_and_start_time() {
    // The authors' start-up: right flight from −0.1 s, so left stance begins at 0.
    let s = GaitSettings { initial_mode: Mode::RightFlight, start_time: -0.1, ..GaitSettings::default() };
    assert_eq!(at(s, -0.1).mode, Mode::RightFlight);
    assert_eq!(at(s, 0.0).mode, Mode::LeftStance);
    assert_eq!(at(s, 0.3).mode, Mode::LeftFlight);
    let s = GaitSettings { initial_mode: Mode::RightStance, start_time: 2.0, ..GaitSettings::default() };
    assert_eq!(at(s, 2.0).mode, Mode::RightStance);
    assert_eq!(at(s, 2.3).mode, Mode::RightFlight);
    assert_eq!(at(s, 2.4).mode, Mode::LeftStance);
    let out = at(s, 2.45);
    assert!((out.mode_start - 2.4).abs() < TOL && (out.time_in_mode - 0.05).abs() < TOL);
}

#[test]
fn time_to_impact_and_side() {
    let s = GaitSettings::default();
    for (t, dt, side) in [
        (0.0, 0.4, Side::Right),
        (0.1, 0.3, Side::Right),
        (0.35, 0.05, Side::Right),
        (0.5, 0.3, Side::Left),
        (0.75, 0.05, Side::Left),
        (80.75, 0.05, Side::Left),
    ] {
        let out = at(s, t);
        assert!((out.time_to_impact - dt).abs() < 1e-9, "t = {t}");
        assert_eq!(out.next_impact_side, side);
        assert!((out.next_impact_time - (t + dt)).abs() < 1e-9);
    }
}

#[test]
fn timing_vector() {
    let s = GaitSettings::default();
    let close = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).abs() < TOL && (a[1] - b[1]).abs() < TOL;
    // Left stance: last left swing ended now, right swing in progress.
    let out = at(s, 0.1);
    assert!(close(out.timing.stance, [0.0, 0.3]));
    assert!(close(out.timing.left, [-0.5, 0.0]));
    assert!(close(out.timing.right, [-0.1, 0.4]));
    // Left flight: the left swing began at 0.3 and ends at 0.3 + 2·0.1 + 0.3.
    let out = at(s, 0.35);
    assert!(close(out.timing.stance, [0.0, 0.3]));
    assert!(close(out.timing.left, [0.3, 0.8]));
    assert!(close(out.timing.right, [-0.1, 0.4]));
    // Right stance and right flight.
    let out = at(s, 0.5);
    assert!(close(out.timing.stance, [0.4, 0.7]));
    assert!(close(out.timing.left, [0.3, 0.8]));
    assert!(close(out.timing.right, [-0.1, 0.4]));
    let out = at(s, 0.75);
    assert!(close(out.timing.stance, [0.4, 0.7]));
    assert!(close(out.timing.right, [0.7, 1.2]));
    assert_eq!(out.timing.as_array()[4], out.timing.right[0]);
    assert_eq!(out.timing.swing(Side::Left), out.timing.left);
    assert!((at(s, 0.15).phase - 0.5).abs() < 1e-12);
}

#[test]
fn blend_around_nominal_impacts() {
    let s = GaitSettings::default();
    let out = at(s, 0.38);
    assert_eq!(out.blend.side, Side::Right);
    assert!((out.blend.impact_time - 0.4).abs() < TOL);
    assert!((out.blend.alpha - fsm::sigmoid(6.0)).abs() < 1e-9);
    let out = at(s, 0.41); // just after the right touchdown
    assert_eq!((out.mode, out.blend.side), (Mode::RightStance, Side::Right));
    assert!((out.blend.alpha - fsm::sigmoid(8.0)).abs() < 1e-9);
    assert_eq!(at(s, 0.2).blend.alpha, 0.0);
    assert_eq!(at(s, 0.6).blend.alpha, 0.0);
    let out = at(s, 0.79);
    assert_eq!(out.blend.side, Side::Left);
    assert!(out.blend.alpha > 0.99);
}

#[test]
fn bad_time_is_an_error_and_changes_nothing() {
    let mut fsm = clock(GaitSettings::default());
    let good = fsm.update(0.5, &GaitInput::NONE).unwrap();
    assert_eq!(fsm.update(f64::NAN, &GaitInput::NONE), Err(FsmError::NonFiniteTime));
    assert_eq!(fsm.update(f64::INFINITY, &GaitInput::NONE), Err(FsmError::NonFiniteTime));
    assert_eq!(fsm.update(0.4, &GaitInput::NONE), Err(FsmError::TimeWentBackwards { t: 0.4, last: 0.5 }));
    assert_eq!(fsm.last_output(), Some(&good));
    assert_eq!(fsm.update(0.5, &GaitInput::NONE), Ok(good), "same time again is fine");
    let mut late = clock(GaitSettings { start_time: 1.0, ..GaitSettings::default() });
    assert!(matches!(late.update(0.5, &GaitInput::NONE), Err(FsmError::BeforeStart { .. })));
}

#[test]
fn restart_on_detected_touchdown() {
    let mut fsm = clock(GaitSettings::default());
    fsm.update(0.37, &GaitInput::NONE).unwrap();
    fsm.restart(0.385, Mode::RightStance).unwrap();
    let out = fsm.update(0.385, &GaitInput::NONE).unwrap();
    assert_eq!(out.mode, Mode::RightStance);
    assert!((out.mode_start - 0.385).abs() < TOL && (out.mode_end - 0.685).abs() < TOL);
    assert!(fsm.restart(0.1, Mode::LeftStance).is_err());
}

/// Run a variable-timing clock with a constant input until `target` is entered; its duration.
fn entered_duration(settings: GaitSettings, target: Mode, input: GaitInput) -> f64 {
    let mut fsm = clock(GaitSettings { variable_timing: true, ..settings });
    for tick in 0..10_000 {
        let out = fsm.update(tick as f64 * 0.0005, &input).unwrap();
        if out.mode == target && tick > 0 && out.time_in_mode < 0.0005 {
            return out.mode_end - out.mode_start;
        }
    }
    panic!("never entered {target:?}");
}

#[test]
fn variable_timing_predictions_and_clamps() {
    let s = GaitSettings::default();
    let g = 9.81;
    let input = |z: f64, zd: f64| GaitInput { pelvis_height: z, pelvis_vertical_velocity: zd, ..GaitInput::NONE };
    // Stance: T_s·clamp(z/L0, 0.8, 1.2).
    assert!((entered_duration(s, Mode::RightStance, input(0.85 * 1.1, 0.0)) - 0.33).abs() < 1e-12);
    assert!((entered_duration(s, Mode::RightStance, input(2.0, 0.0)) - 0.36).abs() < 1e-12);
    assert!((entered_duration(s, Mode::RightStance, input(0.1, 0.0)) - 0.24).abs() < 1e-12);
    // Flight: ballistic time back to L0, clamped to T_f·[0.9, 1.1].
    let zd = g * 0.105 / 2.0; // from z = L0: T = 2ż/g = 0.105
    assert!((entered_duration(s, Mode::LeftFlight, input(0.85, zd)) - 0.105).abs() < 1e-12);
    assert!((entered_duration(s, Mode::LeftFlight, input(0.85, 5.0)) - 0.11).abs() < 1e-12);
    assert!((entered_duration(s, Mode::LeftFlight, input(0.75, -5.0)) - 0.09).abs() < 1e-12);
    // Discriminant ≤ 0 (below L0, not rising fast enough): 0.9·T_f.
    assert!((entered_duration(s, Mode::LeftFlight, input(0.75, 0.0)) - 0.09).abs() < 1e-12);
    // No measurement: nominal.
    assert!((entered_duration(s, Mode::LeftFlight, GaitInput::NONE) - 0.1).abs() < 1e-12);
    assert!((entered_duration(s, Mode::RightStance, GaitInput::NONE) - 0.3).abs() < 1e-12);
    // A landing height other than L0: from z = 0.95 down to 0.92, T = (ż + √(ż² + 2g·0.03))/g:
    // 0.101 s rising at 0.2 m/s (inside the bounds), 0.115 s at 0.3 m/s (clamped to 0.11).
    let land = |z: f64, zd: f64, h: f64| GaitInput { pelvis_height: z, pelvis_vertical_velocity: zd, landing_height: h, ..GaitInput::NONE };
    let ballistic = |z: f64, zd: f64, h: f64| (zd + (zd * zd + 2.0 * g * (z - h)).sqrt()) / g;
    let want = ballistic(0.95, 0.2, 0.92);
    assert!((0.09..0.11).contains(&want), "{want}");
    assert!((entered_duration(s, Mode::LeftFlight, land(0.95, 0.2, 0.92)) - want).abs() < 1e-12);
    assert!((entered_duration(s, Mode::LeftFlight, land(0.95, 0.3, 0.92)) - 0.11).abs() < 1e-12);
    // Lengthening only (`flight_shorten_limit = 0`): a short prediction is the nominal flight.
    let only_longer = GaitSettings { flight_shorten_limit: Some(0.0), ..s };
    assert!((entered_duration(only_longer, Mode::LeftFlight, land(0.95, 0.0, 0.92)) - 0.1).abs() < 1e-12);
    assert!((entered_duration(only_longer, Mode::LeftFlight, land(0.95, 0.3, 0.92)) - 0.11).abs() < 1e-12);
    assert!(ballistic(0.95, 0.0, 0.92) < 0.09);
    let bad = GaitSettings { flight_shorten_limit: Some(1.0), ..s };
    assert!(bad.validate().unwrap_err().to_string().contains("flight_shorten_limit"));
    // NaN landing height: L0 (0.85), from which this state's flight is past the bound.
    assert!((entered_duration(s, Mode::LeftFlight, land(0.95, 0.2, f64::NAN)) - 0.11).abs() < 1e-12);
    // The authors' 0.09 s flight: [0.081, 0.099].
    let a = GaitSettings::authors();
    assert!((entered_duration(a, Mode::LeftFlight, input(0.85, 5.0)) - 0.099).abs() < 1e-12);
    assert!((entered_duration(a, Mode::LeftFlight, input(0.75, 0.0)) - 0.081).abs() < 1e-12);
}

#[test]
fn variable_timing_with_nominal_input_matches_fixed_clock() {
    let s = GaitSettings::default();
    let nominal = GaitInput { pelvis_height: 0.85, pelvis_vertical_velocity: 9.81 * 0.1 / 2.0, ..GaitInput::NONE };
    let mut fixed = clock(s);
    let mut var = clock(GaitSettings { variable_timing: true, ..s });
    for tick in 0..40_000u64 {
        let t = tick as f64 * 0.0005;
        let a = fixed.update(t, &nominal).unwrap();
        let b = var.update(t, &nominal).unwrap();
        if (t - a.mode_start).abs() > 1e-6 && (a.mode_end - t).abs() > 1e-6 {
            assert_eq!(a.mode, b.mode, "t = {t}");
            assert!((a.next_impact_time - b.next_impact_time).abs() < 1e-9);
            for (x, y) in a.timing.as_array().iter().zip(b.timing.as_array()) {
                assert!((x - y).abs() < 1e-9, "t = {t}");
            }
        }
    }
}

#[test]
fn variable_timing_survives_a_time_gap() {
    let mut fsm = clock(GaitSettings { variable_timing: true, ..GaitSettings::default() });
    fsm.update(0.0, &GaitInput::NONE).unwrap();
    let out = fsm.update(100.0, &GaitInput::NONE).unwrap();
    assert!(out.mode_start <= 100.0 && out.mode_end > 100.0);
    assert!((0.0..=1.0).contains(&out.phase));
}

// ---------- Event-driven clock: touchdown timing and scheduled durations ----------

fn contact(left: bool, right: bool) -> GaitInput {
    GaitInput { contact: Some([left, right]), ..GaitInput::NONE }
}

#[test]
fn early_touchdown_ends_flight_within_one_tick() {
    let s =
        GaitSettings { touchdown: fsm::TouchdownSettings { end_flight_on_contact: true, ..Default::default() }, ..GaitSettings::default() };
    let mut fsm = clock(s);
    let dt = 0.001;
    // LS 0.30 s, then LF; the right foot (landing in RS) touches at 0.345 s, 55 ms before nominal.
    let mut entered = None;
    let mut at_360 = None;
    for k in 0..=400 {
        let t = k as f64 * dt;
        let right = t >= 0.345 - 1e-12;
        let out = fsm.update(t, &contact(t < 0.3, right)).unwrap();
        if k == 360 {
            at_360 = Some(out);
        }
        if out.mode == Mode::RightStance && entered.is_none() {
            entered = Some((t, out.mode_start));
        }
        if t < 0.345 - 1e-12 {
            assert_ne!(out.mode, Mode::RightStance, "t = {t}");
        }
    }
    let (t_seen, start) = entered.expect("right stance entered");
    assert!((t_seen - 0.345).abs() < 1e-9 && (start - 0.345).abs() < 1e-9, "{t_seen} {start}");
    // The stance keeps its nominal length from the actual touchdown, and α centres on it.
    let out = at_360.unwrap();
    assert!((out.mode_end - (0.345 + 0.30)).abs() < 1e-9);
    assert!((out.blend.impact_time - 0.345).abs() < 1e-9);
    // The same run with the rule off switches on time.
    let mut plain = clock(GaitSettings::default());
    assert_eq!(plain.update(0.346, &contact(false, true)).unwrap().mode, Mode::LeftFlight);
}

#[test]
fn contact_before_min_flight_does_not_end_it() {
    let td = fsm::TouchdownSettings { end_flight_on_contact: true, min_flight: 0.02, ..Default::default() };
    let mut fsm = clock(GaitSettings { touchdown: td, ..GaitSettings::default() });
    fsm.update(0.0, &contact(true, false)).unwrap();
    assert_eq!(fsm.update(0.31, &contact(true, true)).unwrap().mode, Mode::LeftFlight);
    let out = fsm.update(0.321, &contact(true, true)).unwrap();
    assert_eq!(out.mode, Mode::RightStance);
    assert!((out.mode_start - 0.321).abs() < 1e-9);
}

#[test]
fn late_touchdown_extends_flight_within_the_bound() {
    let td = fsm::TouchdownSettings { max_flight_extension: 0.03, ..Default::default() };
    let mut fsm = clock(GaitSettings { touchdown: td, ..GaitSettings::default() });
    let dt = 0.001;
    // Nominal touchdown 0.40 s; the right foot lands at 0.412 s: flight held until then.
    let mut start = None;
    for k in 0..=450 {
        let t = k as f64 * dt;
        let out = fsm.update(t, &contact(t < 0.3, t >= 0.412 - 1e-12)).unwrap();
        assert!(out.phase >= 0.0 && out.phase <= 1.0 && out.mode_end >= t - 1e-12, "t = {t}: {out:?}");
        if out.mode == Mode::RightStance && start.is_none() {
            start = Some(out.mode_start);
        }
    }
    assert!((start.unwrap() - 0.412).abs() < 1e-9, "{start:?}");
    // While held, `overdue` is the time past the planned touchdown; the swing's planned end
    // (next impact − overdue) stays at 0.40 s.
    let mut fsm = clock(GaitSettings { touchdown: td, ..GaitSettings::default() });
    for k in 0..=411 {
        let t = k as f64 * dt;
        let out = fsm.update(t, &contact(t < 0.3, false)).unwrap();
        let want = if t > 0.4 + 1e-9 { t - 0.4 } else { 0.0 };
        assert!((out.overdue - want).abs() < 1e-9, "t = {t}: overdue {}", out.overdue);
        if out.mode == Mode::LeftFlight {
            assert!((out.timing.right[1] - out.overdue - 0.4).abs() < 1e-9, "t = {t}: {out:?}");
        }
    }
    // Never touching: the flight ends at the bound, 30 ms late.
    let mut fsm = clock(GaitSettings { touchdown: td, ..GaitSettings::default() });
    let mut start = None;
    for k in 0..=450 {
        let t = k as f64 * dt;
        let out = fsm.update(t, &contact(t < 0.3, false)).unwrap();
        if out.mode == Mode::RightStance && start.is_none() {
            start = Some(out.mode_start);
        }
    }
    assert!((start.unwrap() - 0.43).abs() < 1e-9, "{start:?}");
}

#[test]
fn scheduled_durations_are_read_on_entering_each_mode() {
    let mut fsm = clock(GaitSettings { scheduled_durations: true, ..GaitSettings::default() });
    let sched = |ts: f64, tf: f64| GaitInput { stance_duration: ts, flight_duration: tf, ..GaitInput::NONE };
    // The first LS was planned with the settings (0.30 s); LF entered at 0.30 with 0.05 s.
    fsm.update(0.0, &sched(0.2, 0.05)).unwrap();
    let out = fsm.update(0.30, &sched(0.2, 0.05)).unwrap();
    assert_eq!(out.mode, Mode::LeftFlight);
    assert!((out.mode_end - 0.35).abs() < 1e-12);
    // RS entered at 0.35 with 0.22 s (a schedule that moved since).
    let out = fsm.update(0.35, &sched(0.22, 0.08)).unwrap();
    assert_eq!(out.mode, Mode::RightStance);
    assert!((out.mode_end - 0.57).abs() < 1e-12, "{out:?}");
    // Ignored without the flag; NaN falls back to the setting.
    let mut plain = clock(GaitSettings::default());
    assert!((plain.update(0.0, &sched(0.2, 0.05)).unwrap().mode_end - 0.30).abs() < 1e-12);
    let mut f = clock(GaitSettings { scheduled_durations: true, ..GaitSettings::default() });
    f.update(0.0, &GaitInput::NONE).unwrap();
    assert!((f.update(0.30, &GaitInput::NONE).unwrap().mode_end - 0.40).abs() < 1e-12);
    // restart_with plans the first mode from the input.
    f.restart_with(1.0, Mode::LeftStance, &sched(0.18, 0.03)).unwrap();
    let out = f.update(1.0, &sched(0.18, 0.03)).unwrap();
    assert!((out.mode_end - 1.18).abs() < 1e-12 && (out.next_impact_time - 1.21).abs() < 1e-12, "{out:?}");
}

#[test]
fn touchdown_settings_are_validated() {
    let bad = fsm::TouchdownSettings { max_flight_extension: -0.01, ..Default::default() };
    assert!(Fsm::new(GaitSettings { touchdown: bad, ..GaitSettings::default() }).is_err());
    let bad = fsm::TouchdownSettings { max_flight_extension: 0.5, ..Default::default() };
    assert!(Fsm::new(GaitSettings { touchdown: bad, ..GaitSettings::default() }).is_err());
}
