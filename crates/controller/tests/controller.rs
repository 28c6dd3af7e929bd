//! The controller's settings, its behaviour on bad input, and its allocation count.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use common::{held_pose_settings, stand, without_line};
use controller::{Controller, ControllerSettings, DEFAULT_SETTINGS};
use fsm::{Activity, Command, Mode};
use osc::QpStatus;

#[global_allocator]
static GLOBAL: alloc_counter::CountingAllocator = alloc_counter::CountingAllocator;

#[test]
fn shipped_settings_load_and_bad_settings_are_named() {
    let s = ControllerSettings::from_toml_str(DEFAULT_SETTINGS).expect("shipped settings");
    assert_eq!(s.gait.stance_duration, 0.25); // tuned from the paper's 0.30 (config/controller.toml says why)
    assert_eq!(s.gait.flight_duration, 0.10);
    assert_eq!(s.references.raibert.gains, [0.3, 0.6]);
    for (bad, needle) in [
        ("[gait]\nstance_duration = -0.3\n", "stance_duration"),
        ("[osc]\nmu = 0.0\n", "mu"),
        ("[controller]\ndt = 0.5\n", "dt"),
        ("[objectives.no_such]\nkp = [1.0]\n", "no_such"),
        ("[objectives.left_foot]\nkp = [1.0, 2.0, 3.0, 4.0]\n", "left_foot"),
        ("[nonsense]\nx = 1\n", "nonsense"),
    ] {
        let err = ControllerSettings::from_toml_str(bad)
            .and_then(|s| {
                dynamics::Cassie::shipped()
                    .map_err(|e| controller::ControllerError::Setting(e.to_string()))
                    .and_then(|c| Controller::new(c, s))
                    .map(|_| ())
                    .and(Ok(ControllerSettings::default()))
            })
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(err.contains(needle), "{bad:?} gave {err:?}");
    }
}

#[test]
fn controller_stands_then_runs_on_request_with_ramped_first_flights() {
    let mut c = Controller::shipped().expect("controller");
    let (q, v) = stand();
    let mut seen = Vec::new();
    let mut flights = Vec::new();
    let mut flight_start = 0.0;
    for k in 0..1800 {
        let t = k as f64 * 1e-3;
        if k == 200 {
            c.request(fsm::GaitRequest::Run);
        }
        let (u, info) = c.step(t, &q, &v, Command::default(), None);
        assert!(info.status.is_usable(), "tick {k}: {:?}", info.status);
        assert!(u.iter().all(|x| x.is_finite()));
        if k < 200 {
            assert_eq!(info.activity, Activity::Standing, "tick {k}");
            assert_eq!(c.record().mode, 4, "standing is the double-support mode");
        }
        let key = (info.activity, info.mode);
        if seen.last() != Some(&key) {
            if matches!(seen.last(), Some((Activity::Running, m)) if !m.is_stance()) {
                flights.push(t - flight_start);
            }
            if info.activity == Activity::Running && !info.mode.is_stance() {
                flight_start = t;
            }
            seen.push(key);
        }
    }
    // Standing, the 0.3 s weight shift, then the gait from left stance.
    assert_eq!(
        &seen[..4],
        &[
            (Activity::Standing, Mode::LeftStance),
            (Activity::Starting, Mode::LeftStance),
            (Activity::Running, Mode::LeftStance),
            (Activity::Running, Mode::LeftFlight)
        ]
    );
    // The first flights ramp up from 0.03 s toward the gait's 0.10 s (6 steps), never shrinking.
    assert!((flights[0] - 0.03).abs() < 1.5e-3, "{flights:?}");
    assert!(flights.windows(2).all(|w| w[1] >= w[0] - 1e-9), "{flights:?}");
    assert!(flights.len() >= 3 && flights[2] > flights[0] + 0.01, "{flights:?}");
}

#[test]
fn stand_request_stops_and_settles_back_to_standing() {
    // Open loop on the stand pose (the state does not move), so speed is 0 and contacts as sensed.
    let mut c = Controller::shipped().expect("controller");
    let (q, v) = stand();
    c.request(fsm::GaitRequest::Run);
    let mut acts = Vec::new();
    for k in 0..6000 {
        if k == 1500 {
            c.request(fsm::GaitRequest::Stand);
        }
        let (_, info) = c.step(k as f64 * 1e-3, &q, &v, Command::default(), Some([true, true]));
        assert!(info.status.is_usable(), "tick {k}: {:?}", info.status);
        if acts.last() != Some(&info.activity) {
            acts.push(info.activity);
        }
    }
    assert_eq!(acts, vec![Activity::Starting, Activity::Running, Activity::Stopping, Activity::Settling, Activity::Standing]);
}

#[test]
fn a_velocity_command_starts_running_and_a_stand_request_needs_it_back_at_zero() {
    let mut c = Controller::shipped().expect("controller");
    let (q, v) = stand();
    let go = Command { vx: 0.5, vy: 0.0, yaw_rate: 0.0 };
    let (_, info) = c.step(0.0, &q, &v, Command::default(), None);
    assert_eq!(info.activity, Activity::Standing);
    let (_, info) = c.step(0.001, &q, &v, go, None);
    assert_eq!(info.activity, Activity::Starting);
    // Standing again on request while the stick is still held: it stays standing until the
    // command has been zero once.
    c.request(fsm::GaitRequest::Stand);
    let (_, info) = c.step(0.002, &q, &v, go, None);
    assert_eq!(info.activity, Activity::Standing);
    let (_, info) = c.step(0.003, &q, &v, go, None);
    assert_eq!(info.activity, Activity::Standing);
    c.step(0.004, &q, &v, Command::default(), None);
    let (_, info) = c.step(0.005, &q, &v, go, None);
    assert_eq!(info.activity, Activity::Starting);
}

#[test]
fn nan_state_falls_back_and_recovers() {
    let mut c = Controller::shipped().expect("controller");
    let (q, v) = stand();
    let (good, _) = c.step(0.0, &q, &v, Command::default(), None);
    let mut bad_q = q.clone();
    bad_q[12] = f64::NAN;
    let (u, info) = c.step(0.001, &bad_q, &v, Command::default(), None);
    assert_eq!(info.status, QpStatus::NanInput);
    assert!(u.iter().all(|x| x.is_finite()));
    assert!(u.iter().zip(good.iter()).all(|(a, b)| a.abs() <= b.abs() + 1e-12), "fallback decays the last good input");
    let (_, info) = c.step(0.002, &q, &v, Command::default(), None);
    assert!(info.status.is_usable());
    // Wrong lengths: no panic, fallback.
    let (_, info) = c.step(0.003, &q[..20], &v, Command::default(), None);
    assert_eq!(info.status, QpStatus::NanInput);
    // Time going backwards is an unusable tick, not a panic.
    let (_, info) = c.step(0.0015, &q, &v, Command::default(), None);
    assert_eq!(info.status, QpStatus::NanInput);
}

#[test]
fn a_tick_allocates_only_inside_clarabel() {
    ticks_allocate_only_inside_clarabel(Controller::shipped().expect("controller"));
    // The same with the actuation-delay compensation on (its prediction is on the stack).
    let text =
        without_line(DEFAULT_SETTINGS, "delay_compensation").replacen("[controller]\n", "[controller]\ndelay_compensation = 0.003\n", 1);
    let settings = ControllerSettings::from_toml_str(&text).expect("settings");
    assert_eq!(settings.controller.delay_compensation, 0.003);
    ticks_allocate_only_inside_clarabel(Controller::new(dynamics::Cassie::shipped().expect("model"), settings).expect("controller"));
}

fn ticks_allocate_only_inside_clarabel(mut c: Controller) {
    let (q, v) = stand();
    c.request(fsm::GaitRequest::Run);
    // Warm up through every mode: each mode's solver allocates on its first solve.
    for k in 0..900 {
        c.step(k as f64 * 1e-3, &q, &v, Command { vx: 0.5, vy: 0.0, yaw_rate: 0.1 }, Some([true, false]));
    }
    let n = 1000;
    alloc_counter::reset();
    alloc_counter::arm();
    let (mut solver_calls, mut warm) = (0, 0);
    for k in 900..900 + n {
        let (_, info) = c.step(k as f64 * 1e-3, &q, &v, Command { vx: 0.5, vy: 0.0, yaw_rate: 0.1 }, Some([k % 300 < 150, k % 300 >= 150]));
        solver_calls += info.qp_path.solver_calls() as usize;
        warm += usize::from(info.qp_path == osc::SolvePath::ActiveSet);
    }
    alloc_counter::disarm();
    // Clarabel 0.11.1's solve() allocates exactly once per call (its timers; docs/benchmarks.md);
    // constraint screening skips the solver on some ticks, and the active-set warm path (which
    // allocates nothing) returns the constrained optimum on most of the others.
    assert!(solver_calls + warm > 0, "no tick had an active constraint");
    assert_eq!(alloc_counter::count(), solver_calls, "{solver_calls} solver calls, {warm} warm-path ticks");
}

#[test]
fn bad_commands_are_refused_and_the_gait_goes_on() {
    let mut c = Controller::shipped().expect("controller");
    let (q, v) = stand();
    let ok = Command { vx: 0.5, vy: 0.0, yaw_rate: 0.0 };
    for k in 0..50 {
        let (_, info) = c.step(k as f64 * 1e-3, &q, &v, ok, None);
        assert_eq!(info.command_rejection, None);
    }
    for (k, bad) in
        [Command { vx: f64::NAN, ..ok }, Command { vx: 50.0, ..ok }, Command { yaw_rate: f64::INFINITY, ..ok }].iter().enumerate()
    {
        let (u, info) = c.step((50 + k) as f64 * 1e-3, &q, &v, *bad, None);
        assert!(info.status.is_usable(), "{bad:?}: {:?}", info.status);
        assert_eq!(info.command, osc::Command::Qp);
        assert!(u.iter().all(|x| x.is_finite()));
        assert!(info.command_rejection.is_some(), "{bad:?}");
    }
    // The filtered command kept ramping toward 0.5 m/s, not 50 or NaN.
    let vx = c.record().command[0];
    assert!(vx.is_finite() && vx > 0.0 && vx < 0.5, "{vx}");
}

/// The speed integral (`controller.speed_integral_*`), seen in the tick record: with the robot
/// held still under a forward command the error is the whole command, so the correction is held
/// within `speed_integral_ramp_fraction` × the command while the command ramps, then
/// grows at gain × error and stops at `speed_integral_limit`.
#[test]
fn the_speed_integral_is_bounded_while_ramping_and_saturates_at_its_limit() {
    let kept: Vec<&str> =
        DEFAULT_SETTINGS.lines().filter(|l| !l.starts_with("speed_integral_gain") && !l.starts_with("speed_integral_limit")).collect();
    let text =
        kept.join("\n").replacen("[controller]\n", "[controller]\nspeed_integral_gain = [2.0, 0.0]\nspeed_integral_limit = 0.25\n", 1);
    assert!(text.contains("speed_integral_limit = 0.25"), "the shipped file has no [controller] table");
    let settings = ControllerSettings::from_toml_str(&text).expect("settings");
    let mut c = Controller::new(dynamics::Cassie::shipped().expect("model"), settings).expect("controller");
    let (q, v) = stand();
    let go = Command { vx: 0.5, vy: 0.0, yaw_rate: 0.0 };
    let mut ramp_ticks = 0;
    let mut last = 0.0;
    for k in 0..2600 {
        c.step(k as f64 * 1e-3, &q, &v, go, None);
        let r = c.record();
        let (cmd, corr) = (r.command[0], r.speed_correction[0]);
        assert!(corr.is_finite() && (0.0..=0.25 + 1e-12).contains(&corr), "tick {k}: correction {corr}");
        // The record's command is low-passed after the rate limiter: below 0.4 the limiter (the
        // ramp the bound follows) is still moving.
        if cmd < 0.4 {
            assert!(corr <= 0.1 * cmd + 1e-12, "tick {k}: {corr} above 10 % of the ramping command {cmd}");
            ramp_ticks += usize::from(corr > 0.0);
        }
        last = corr;
    }
    assert!(ramp_ticks > 100, "the correction never acted during the ramp ({ramp_ticks} ticks)");
    assert_eq!(last, 0.25, "the correction did not saturate at speed_integral_limit");
}

/// Slope (m/s per s) of the speed correction over ticks 2200–2500, and the mean
/// commanded speed there, with the robot held on the stand pose under a 0.5 m/s command.
fn speed_correction_slope(text: &str) -> (f64, f64) {
    let settings = ControllerSettings::from_toml_str(text).expect("settings");
    let mut c = Controller::new(dynamics::Cassie::shipped().expect("model"), settings).expect("controller");
    let (q, v) = stand();
    let go = Command { vx: 0.5, vy: 0.0, yaw_rate: 0.0 };
    let (mut c0, mut c1, mut cmd) = (0.0, 0.0, 0.0);
    for k in 0..=2500 {
        c.step(k as f64 * 1e-3, &q, &v, go, None);
        let r = c.record();
        if k == 2200 {
            c0 = r.speed_correction[0];
        }
        if k >= 2200 {
            cmd += r.command[0] / 301.0;
        }
        c1 = r.speed_correction[0];
    }
    ((c1 - c0) / 0.3, cmd)
}

/// The schedule's `speed_integral_gain` column, where given, is the sagittal gain: the correction
/// grows at the row's gain × the error (the whole command, the robot held still), and at the
/// controller's `speed_integral_gain[0]` without the column.
#[test]
fn the_schedules_speed_integral_gain_is_the_integrals_gain() {
    // Without the delay compensation the held robot's speed is 0: the error is the command.
    let base = without_line(&without_line(DEFAULT_SETTINGS, "speed_integral_gain"), "delay_compensation").replacen(
        "[controller]\n",
        "[controller]\nspeed_integral_gain = [1.0, 0.0]\ndelay_compensation = 0.0\n",
        1,
    );
    let (slope, cmd) = speed_correction_slope(&base);
    assert!(cmd > 0.45 && (slope - cmd).abs() < 0.02 * cmd, "without the column: slope {slope}, command {cmd}");
    let rows = base.matches("swing_height = ").count();
    assert!(rows >= 2, "the shipped schedule has {rows} rows");
    let with = base.replace("swing_height = ", "speed_integral_gain = 0.25\nswing_height = ");
    let (slope, cmd) = speed_correction_slope(&with);
    assert!((slope - 0.25 * cmd).abs() < 0.02 * 0.25 * cmd, "with the column at 0.25: slope {slope}, command {cmd}");
    let bad = with.replacen("speed_integral_gain = 0.25\n", "", 1);
    let err = ControllerSettings::from_toml_str(&bad).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.contains("speed_integral_gain"), "{err}");
}

/// A controller on the settings `text`, asked to run, and the stand pose it is held at.
fn running_on_stand(text: &str) -> (Controller, Vec<f64>, Vec<f64>) {
    let settings = ControllerSettings::from_toml_str(text).expect("settings");
    let mut c = Controller::new(dynamics::Cassie::shipped().expect("model"), settings).expect("controller");
    c.request(fsm::GaitRequest::Run);
    let (q, v) = stand();
    (c, q, v)
}

/// The swing splines' footstep knots x (m, pelvis yaw frame) over 2 s of a 0.3 m/s command on the
/// held stand pose, without the speed integral or the delay compensation, with the schedule's
/// `speed_feedforward` column at `ff` in every row, or left out.
fn footstep_knots_x(ff: Option<f64>) -> Vec<f64> {
    let base = without_line(&without_line(DEFAULT_SETTINGS, "speed_integral_gain"), "delay_compensation").replacen(
        "[controller]\n",
        "[controller]\nspeed_integral_gain = [0.0, 0.0]\ndelay_compensation = 0.0\n",
        1,
    );
    let text = match ff {
        Some(f) => base.replace("swing_height = ", &format!("speed_feedforward = {f}\nswing_height = ")),
        None => base,
    };
    let (mut c, q, v) = running_on_stand(&text);
    let mut xs = Vec::new();
    for k in 0..2000 {
        c.step(k as f64 * 1e-3, &q, &v, Command { vx: 0.3, vy: 0.0, yaw_rate: 0.0 }, None);
        xs.extend(c.record().swing.iter().flatten().map(|s| s.knots()[2].x));
    }
    xs
}

/// The schedule's `speed_feedforward` is added to the velocity the Raibert footstep sees: with
/// the robot held still the footstep moves back by the Raibert speed gain × the feedforward
/// (eq. 15), tick for tick; a column missing from a row is named.
#[test]
fn the_schedules_speed_feedforward_moves_the_footstep_by_the_raibert_gain() {
    let without = footstep_knots_x(None);
    let with = footstep_knots_x(Some(0.2));
    assert!(without.len() > 500 && with.len() == without.len(), "the gait swings: {} {}", without.len(), with.len());
    let k_v = 0.3; // the shipped schedule's Raibert speed gain in every row
    let moved = with.iter().zip(&without).filter(|(a, b)| (*a - *b + k_v * 0.2).abs() < 1e-9).count();
    assert!(moved > with.len() * 9 / 10, "{moved} of {} footsteps moved by -k_v x 0.2", with.len());
    let text = DEFAULT_SETTINGS.replace("swing_height = ", "speed_feedforward = 0.2\nswing_height = ");
    let bad = text.replacen("speed_feedforward = 0.2\n", "", 1);
    let err = ControllerSettings::from_toml_str(&bad).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.contains("speed_feedforward"), "{err}");
    let bad = text.replacen("speed_feedforward = 0.2", "speed_feedforward = -0.1", 1);
    let err = ControllerSettings::from_toml_str(&bad).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.contains("speed_feedforward"), "{err}");
}

/// The Raibert setting's z, and the swing splines' target heights (m, relative to the pelvis)
/// over 1.5 s of running on the stand pose, with the shipped schedule's `footstep_z` column set
/// to `z` in every row, or removed (`None`: the Raibert setting's z).
fn swing_target_heights(z: Option<f64>) -> (f64, Vec<f64>) {
    let text = without_line(DEFAULT_SETTINGS, "footstep_z");
    let text = match z {
        Some(z) => text.replace("[[gait_schedule]]\n", &format!("[[gait_schedule]]\nfootstep_z = {z}\n")),
        None => text,
    };
    let settings = ControllerSettings::from_toml_str(&text).expect("settings");
    let raibert_z = settings.references.raibert.z;
    let mut c = Controller::new(dynamics::Cassie::shipped().expect("model"), settings).expect("controller");
    let (q, v) = stand();
    c.request(fsm::GaitRequest::Run);
    let mut heights = Vec::new();
    for k in 0..1500 {
        c.step(k as f64 * 1e-3, &q, &v, Command::default(), None);
        heights.extend(c.record().swing.iter().flatten().map(|s| s.knots()[2].z));
    }
    (raibert_z, heights)
}

#[test]
fn the_schedules_footstep_height_is_the_swing_targets() {
    let (raibert_z, without) = swing_target_heights(None);
    assert!(without.len() > 500, "the gait swings");
    assert!(without.iter().all(|z| (z - raibert_z).abs() < 1e-12), "without the column: the Raibert z");
    let (_, with) = swing_target_heights(Some(-0.93));
    assert!(with.len() == without.len() && with.iter().all(|z| (z + 0.93).abs() < 1e-12));
}

/// Per running tick of 2 s on the held stand pose: (mode, time in the mode, contact_wait, the QP's
/// vertical contact force on each foot), with each foot's contact sensed only from `late` s into
/// its own stance, and `controller.stance_contact_wait` = `wait`.
fn late_contact_ticks(wait: f64, late: f64) -> Vec<(Mode, f64, [bool; 2], [f64; 2])> {
    let text = without_line(DEFAULT_SETTINGS, "delay_compensation").replacen(
        "[controller]\n",
        &format!("[controller]\ndelay_compensation = 0.0\nstance_contact_wait = {wait}\n"),
        1,
    );
    let (mut c, q, v) = running_on_stand(&text);
    let mut ticks = Vec::new();
    run_with_late_contacts(&mut c, &q, &v, 2000, Some(late), |c, mode, since| {
        let r = c.record();
        let fz = [r.contact_forces[2] + r.contact_forces[5], r.contact_forces[8] + r.contact_forces[11]];
        ticks.push((mode, since, r.contact_wait, fz));
    });
    ticks
}

/// Steps `c` on the held pose (`q`, `v`) for `n` ticks of 1 ms with a zero command. With `late`,
/// the contacts are sensed: both feet while not running, and each stance foot only `late` s into
/// its stance; `None` gives no contacts. Calls `each(c, mode, time in the mode)` on every running
/// tick.
fn run_with_late_contacts(
    c: &mut Controller,
    q: &[f64],
    v: &[f64],
    n: usize,
    late: Option<f64>,
    mut each: impl FnMut(&Controller, Mode, f64),
) {
    let (mut mode, mut since) = (Mode::LeftStance, 0.0);
    let mut contacts = late.map(|_| [true, true]);
    for k in 0..n {
        let t = k as f64 * 1e-3;
        let (_, info) = c.step(t, q, v, Command::default(), contacts);
        if info.mode != mode {
            (mode, since) = (info.mode, t);
        }
        if info.activity == Activity::Running {
            each(c, info.mode, t - since);
        }
        // Next tick's sensing: a stance foot is sensed down only `late` s into its stance.
        contacts = late.map(|late| {
            let down = t + 1e-3 - since >= late - 1e-9;
            match info.activity {
                Activity::Running => [info.mode == Mode::LeftStance && down, info.mode == Mode::RightStance && down],
                _ => [true, true],
            }
        });
    }
}

/// `controller.stance_contact_wait`: while a stance foot's contact is not yet sensed (here, 10 ms
/// into each stance) and within the wait, the QP puts no force on it (the flight's objectives,
/// the foot swinging on); once sensed, or past the wait, it is the stance foot again. Off, the
/// QP pushes on the airborne foot from the stance's first tick.
#[test]
fn a_stance_foot_not_yet_down_is_kept_swinging_within_the_wait() {
    let stance = |m: Mode| match m {
        Mode::LeftStance => Some(0),
        Mode::RightStance => Some(1),
        _ => None,
    };
    for (wait, held_until) in [(0.03, 0.010), (0.005, 0.005)] {
        let ticks = late_contact_ticks(wait, 0.010);
        let in_stance: Vec<_> = ticks.iter().filter_map(|(m, s, w, f)| stance(*m).map(|i| (*s, w[i], f[i]))).collect();
        assert!(in_stance.len() > 500, "the gait has stances: {}", in_stance.len());
        for (s, waiting, fz) in &in_stance {
            if *s < held_until - 1e-9 {
                assert!(*waiting && fz.abs() < 1e-9, "wait {wait}: {s} s into the stance: waiting {waiting}, force {fz} N");
            } else if *s > held_until + 1.5e-3 {
                assert!(!*waiting, "wait {wait}: {s} s into the stance still waiting");
            }
        }
        assert!(in_stance.iter().any(|(s, _, fz)| *s > 0.05 && *fz > 50.0), "wait {wait}: the stance foot carries the robot later");
    }
    let off = late_contact_ticks(0.0, 0.010);
    assert!(off.iter().all(|(_, _, w, _)| !w[0] && !w[1]));
    let early: Vec<f64> = off.iter().filter_map(|(m, s, _, f)| stance(*m).filter(|_| *s < 0.005).map(|i| f[i])).collect();
    assert!(!early.is_empty() && early.iter().any(|f| *f > 1.0), "off: the QP pushes on the airborne stance foot");
    let bad = DEFAULT_SETTINGS.replacen("[controller]\n", "[controller]\nstance_contact_wait = 0.5\n", 1);
    let err = ControllerSettings::from_toml_str(&bad).err().map(|e| e.to_string()).unwrap_or_default();
    assert!(err.contains("stance_contact_wait"), "{err}");
}

/// Per running tick on the held stand pose over 1.5 s: (mode, time in the mode, the toe motors'
/// input bounds [left, right], the toe torques), with `controller.stance_toe_torque_ramp` = `ramp`.
fn toe_bounds(ramp: &str) -> Vec<(Mode, f64, [f64; 2], [f64; 2])> {
    let text = DEFAULT_SETTINGS.replacen("[controller]\n", &format!("[controller]\nstance_toe_torque_ramp = {ramp}\n"), 1);
    let (mut c, q, v) = running_on_stand(&text);
    let mut out = Vec::new();
    let (mut mode, mut since) = (Mode::LeftStance, 0.0);
    for k in 0..1500 {
        let t = k as f64 * 1e-3;
        let (u, info) = c.step(t, &q, &v, Command::default(), None);
        if info.activity != Activity::Running {
            (mode, since) = (info.mode, t + 1e-3); // the clock starts with the run
            continue;
        }
        if info.mode != mode {
            (mode, since) = (info.mode, t);
        }
        {
            let lim = c.osc().input_limits();
            out.push((info.mode, t - since, [lim[4], lim[9]], [u[4], u[9]]));
        }
    }
    out
}

/// `controller.stance_toe_torque_ramp`: the stance toe's bound is the fraction of its limit at
/// the stance's start and rises linearly to all of it over the duration; the swing toe's, and
/// every bound with the ramp off, is the limit; the torque sent stays within the bound.
#[test]
fn the_stance_toes_torque_bound_ramps_in() {
    let off = toe_bounds("[1.0, 0.0]");
    let on = toe_bounds("[0.2, 0.02]");
    assert!(on.len() == off.len() && on.len() > 500);
    let mut ramped = 0;
    for ((mode, s, lim, u), (_, _, lim0, _)) in on.iter().zip(&off) {
        for i in 0..2 {
            let stance = matches!((mode, i), (Mode::LeftStance, 0) | (Mode::RightStance, 1));
            let want = if stance { 0.2 + 0.8 * (s / 0.02).min(1.0) } else { 1.0 };
            // (the clock's time in the stance is this test's to within a tick)
            let tol = if stance { 0.8 * 1e-3 / 0.02 + 1e-9 } else { 1e-9 };
            assert!(
                (lim[i] - want * lim0[i]).abs() <= tol * lim0[i],
                "{mode:?} {s} s, toe {i}: bound {} against {} x {}",
                lim[i],
                want,
                lim0[i]
            );
            assert!(!stance || *s > 0.018 || lim[i] < lim0[i] - 1e-9, "{mode:?} {s} s: the stance toe's bound is not lowered");
            assert!(u[i].abs() <= lim[i] + 1e-9, "toe {i} torque {} over its bound {}", u[i], lim[i]);
            ramped += usize::from(stance && *s < 0.02);
        }
    }
    assert!(ramped > 20, "{ramped} ramped ticks");
    for bad in ["[1.5, 0.02]", "[0.2, -0.01]", "[0.2, 0.5]"] {
        let text = DEFAULT_SETTINGS.replacen("[controller]\n", &format!("[controller]\nstance_toe_torque_ramp = {bad}\n"), 1);
        let err = ControllerSettings::from_toml_str(&text).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("stance_toe_torque_ramp"), "{bad}: {err}");
    }
}

/// Per running tick on the stand pose with both toes turned 0.05 rad tip up, with
/// `controller.toe_adaptation_gain` = `gain` (limit 0.025 rad) and each stance foot's contact
/// sensed `late` s into its stance (None: no contacts given): (mode, time in the mode, the toe
/// offsets, the toe objectives' targets [left, right]).
fn toe_adaptation_ticks(gain: f64, late: Option<f64>) -> Vec<(Mode, f64, [f64; 2], [f64; 2])> {
    use osc::cassie_objectives::index;
    let text = without_line(&without_line(&held_pose_settings(), "delay_compensation"), "toe_adaptation_gain").replacen(
        "[controller]\n",
        &format!("[controller]\ndelay_compensation = 0.0\ntoe_adaptation_gain = {gain}\ntoe_adaptation_limit = 0.025\n"),
        1,
    );
    let (mut c, mut q, v) = running_on_stand(&text);
    let toe_q = [index::LEFT_TOE, index::RIGHT_TOE].map(|o| match c.osc().objectives()[o].kind {
        osc::ObjectiveKind::Joint { v_index } => v_index + 1,
        _ => panic!("the toe objectives are joint objectives"),
    });
    for i in toe_q {
        q[i] += 0.05;
    }
    let mut ticks = Vec::new();
    run_with_late_contacts(&mut c, &q, &v, 3500, late, |c, mode, since| {
        let r = c.record();
        ticks.push((mode, since, r.toe_offset, [r.objectives[index::LEFT_TOE].y_des[0], r.objectives[index::RIGHT_TOE].y_des[0]]));
    });
    ticks
}

/// `controller.toe_adaptation_gain`: on the held pose every landing's sole is tilted the same
/// (the toes turned tip up: a tilt of about −0.05 rad), so each foot's offset moves by gain × that
/// tilt once per landing, on the first tick of its stance with the contact sensed (the stance's
/// first tick without sensed contacts, 10 ms into it when sensed 10 ms late), and stops at the
/// limit; while the foot swings its toe target is the level-sole one (the target with the gain
/// off) plus the offset.
#[test]
fn the_swing_toe_offset_integrates_the_soles_tilt_at_each_landing() {
    let stance_of = |m: Mode| match m {
        Mode::LeftStance => Some(0),
        Mode::RightStance => Some(1),
        _ => None,
    };
    let off = toe_adaptation_ticks(0.0, None);
    assert!(off.iter().all(|(_, _, o, _)| *o == [0.0, 0.0]), "gain 0: no offset");
    for (late, step_at) in [(None, 0.0), (Some(0.010), 0.010)] {
        let on = toe_adaptation_ticks(0.2, late);
        assert_eq!(on.len(), off.len());
        let mut steps = [Vec::new(), Vec::new()];
        for (k, ((mode, s, o, y), (mode_off, _, _, y_off))) in on.iter().zip(&off).enumerate() {
            assert_eq!(mode, mode_off, "the clock runs alike");
            let prev = if k > 0 { on[k - 1].2 } else { [0.0; 2] };
            for i in 0..2 {
                let side = if i == 0 { fsm::Side::Left } else { fsm::Side::Right };
                if !mode.in_contact(side) {
                    assert!(
                        (y[i] - y_off[i] - o[i]).abs() < 1e-9,
                        "{mode:?}: toe {i} target {} against level {} + offset {}",
                        y[i],
                        y_off[i],
                        o[i]
                    );
                }
                if o[i] != prev[i] {
                    assert_eq!(stance_of(*mode), Some(i), "toe {i}'s offset moved outside its stance ({mode:?})");
                    assert!((s - step_at).abs() < 1.5e-3, "toe {i}'s offset moved {s} s into its stance, not at {step_at}");
                    steps[i].push(o[i] - prev[i]);
                }
            }
        }
        for i in 0..2 {
            let st = &steps[i];
            let landings = on.windows(2).filter(|w| w[0].0 != w[1].0 && stance_of(w[1].0) == Some(i)).count();
            // Tip up: a tilt of about -0.05 rad, the same at every landing, until the limit.
            assert!(st.len() == 3 && landings > 3, "toe {i}: {} steps {st:?} in {landings} landings", st.len());
            assert!(st[0] < -0.2 * 0.04 && st[0] > -0.2 * 0.06 && (st[1] - st[0]).abs() < 1e-9, "toe {i}: steps {st:?}");
            let final_offset = on.last().map(|t| t.2[i]).unwrap_or_default();
            assert!((final_offset + 0.025).abs() < 1e-12, "toe {i}: offset {final_offset}, not held at the limit");
        }
    }
    for bad in ["toe_adaptation_gain = 1.5", "toe_adaptation_gain = -0.1", "toe_adaptation_limit = 0.0", "toe_adaptation_limit = 0.5"] {
        let key = bad.split(' ').next().unwrap_or_default();
        let text = without_line(DEFAULT_SETTINGS, key).replacen("[controller]\n", &format!("[controller]\n{bad}\n"), 1);
        let err = ControllerSettings::from_toml_str(&text).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains(key) && err.contains("must be"), "{bad}: {err}");
    }
}

/// The flights' durations (s) over 3.5 s of running on the held stand pose, with
/// `controller.touchdown_height` = `height` and every contact sensed up (`sensed` false: no
/// contacts given), the last flight left out (it may be cut off).
fn flight_durations(height: f64, sensed: bool) -> Vec<f64> {
    let text = without_line(DEFAULT_SETTINGS, "touchdown_height").replacen(
        "[controller]\n",
        &format!("[controller]\ntouchdown_height = {height}\n"),
        1,
    );
    let (mut c, q, v) = running_on_stand(&text);
    let (mut flights, mut start) = (Vec::new(), None);
    for k in 0..3500 {
        let t = k as f64 * 1e-3;
        let (_, info) = c.step(t, &q, &v, Command::default(), sensed.then_some([false, false]));
        let flight = info.activity == Activity::Running && !info.mode.is_stance();
        match (flight, start) {
            (true, None) => start = Some(t),
            (false, Some(t0)) => {
                flights.push(t - t0);
                start = None;
            }
            _ => {}
        }
    }
    flights
}

/// `controller.touchdown_height`: on the held stand pose both feet stay at the ground's height,
/// so with sensed contacts (here never up) the landing foot counts as down at once and every
/// flight ends at `gait.touchdown.min_flight` (20 ms); off, or without sensed contacts, the
/// flights take the clock's time (the start ramp's 30 ms, then the schedule's ~0.1 s).
#[test]
fn a_landing_foot_at_the_grounds_height_ends_the_flight() {
    let on = flight_durations(0.01, true);
    assert!(on.len() >= 6, "{} flights", on.len());
    for d in &on {
        assert!((d - 0.02).abs() < 1.5e-3, "flight of {d} s with the foot at the ground's height: {on:?}");
    }
    for off in [flight_durations(0.0, true), flight_durations(0.01, false)] {
        assert!(off.len() >= 4 && off.iter().all(|d| *d > 0.025), "off: {off:?}");
        assert!(off.iter().any(|d| *d > 0.06), "off: no flight of the schedule's length: {off:?}");
    }
    for bad in ["-0.01", "0.2"] {
        let text = without_line(DEFAULT_SETTINGS, "touchdown_height").replacen(
            "[controller]\n",
            &format!("[controller]\ntouchdown_height = {bad}\n"),
            1,
        );
        let err = ControllerSettings::from_toml_str(&text).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains("touchdown_height") && err.contains("must be"), "{bad}: {err}");
    }
}

/// Each flight tick's (time in the flight, landing foot's swing-target z, its footstep knot z),
/// with flights held 30 ms past their plan by a touchdown that is never sensed.
fn overdue_flight_targets(descend: bool) -> Vec<Vec<(f64, f64, f64)>> {
    use osc::cassie_objectives::index;
    let text = held_pose_settings().replace("max_flight_extension = 0.0", "max_flight_extension = 0.03");
    let text = format!("{text}\n[references.swing]\ndescend_when_overdue = {descend}\n");
    let settings = ControllerSettings::from_toml_str(&text).expect("settings");
    assert_eq!(settings.references.swing.descend_when_overdue, descend);
    let mut c = Controller::new(dynamics::Cassie::shipped().expect("model"), settings).expect("controller");
    let (q, v) = stand();
    c.request(fsm::GaitRequest::Run);
    let mut flights: Vec<Vec<(f64, f64, f64)>> = Vec::new();
    let (mut last_mode, mut start) = (Mode::LeftStance, 0.0);
    let mut contacts = None;
    for k in 0..2500 {
        let t = k as f64 * 1e-3;
        let (_, info) = c.step(t, &q, &v, Command::default(), contacts);
        // Standing sees both feet down; running, only the stance foot: no landing is sensed.
        contacts = Some(match info.activity {
            Activity::Running => [info.mode == Mode::LeftStance, info.mode == Mode::RightStance],
            _ => [true, true],
        });
        if info.activity != Activity::Running {
            continue;
        }
        let landing = match info.mode {
            Mode::LeftFlight => 1,
            Mode::RightFlight => 0,
            _ => {
                last_mode = info.mode;
                continue;
            }
        };
        if info.mode != last_mode {
            flights.push(Vec::new());
            start = t;
        }
        last_mode = info.mode;
        let obj = if landing == 0 { index::LEFT_FOOT } else { index::RIGHT_FOOT };
        let footstep = c.record().swing[landing].expect("the landing foot swings").knots()[2].z;
        flights.last_mut().expect("a flight").push((t - start, c.references()[obj].y.z, footstep));
    }
    flights
}

#[test]
fn an_overdue_landing_foot_descends_past_its_footstep_and_stops_without_the_setting() {
    let on = overdue_flight_targets(true);
    let off = overdue_flight_targets(false);
    // The ramped first flights and then the schedule's 0.10 s, each held 30 ms past it.
    assert!(on.len() >= 4 && on.len() == off.len(), "{} flights, {}", on.len(), off.len());
    let last = on.len() - 1; // the last flight may be cut off by the end of the run
    for (f, (a, b)) in on.iter().zip(&off).enumerate().take(last) {
        let planned = a.len() as f64 * 1e-3 - 0.03;
        assert!((a.len() as i64 - b.len() as i64).abs() <= 1, "flight {f}: the same clock with and without");
        let overdue: Vec<_> = a.iter().filter(|(s, ..)| *s > planned + 2e-3).collect();
        assert!(overdue.len() >= 25, "flight {f}: held {} ticks past its plan of {planned:.3} s", overdue.len());
        // With the setting: below the footstep and still going down, at most 5 cm below it.
        for w in overdue.windows(2) {
            let (&&(_, z0, knot), &&(_, z1, _)) = (&w[0], &w[1]);
            assert!(z0 < knot - 1e-4 && z0 >= knot - 0.05 - 1e-9, "flight {f}: {z0} against the footstep {knot}");
            assert!(z1 <= z0 + 1e-12, "flight {f}: the target rose from {z0} to {z1}");
        }
        assert!(overdue.last().is_some_and(|(_, z, knot)| *z < knot - 0.02), "flight {f}: it went on down");
        // Without it: held at the footstep.
        for (s, z, knot) in b.iter().filter(|(s, ..)| *s > planned + 2e-3) {
            assert!((z - knot).abs() < 1e-12, "flight {f} at {s:.3} s: {z} against the footstep {knot}");
        }
    }
}

/// Runs on the stand pose, `extra` added to the shipped `[controller]` table, with each landing
/// sensed `late` s after the clock starts its stance (or, with `late` < 0, |late| s into the
/// flight before it, which ends that flight), and returns per sensed touchdown (foot, footstep
/// offset after it), and every swing tick's (foot, knot z, offset of that foot).
#[allow(clippy::type_complexity)]
fn adapted_footsteps(extra: &str, late: f64, ticks: usize) -> (Vec<(usize, f64)>, Vec<(usize, f64, f64)>) {
    let (tds, knots) = adapted_footsteps_alternating(extra, [late, late], ticks);
    (tds.into_iter().map(|(i, o, _)| (i, o)).collect(), knots)
}

/// (foot, footstep offset after the landing, the lateness imposed on it).
type Landing = (usize, f64, f64);

/// As [`adapted_footsteps`], each foot's landing in its n-th stance `late[n % 2]` after the stance starts (or,
/// with negative values, ending the flight that long in). Touchdowns: (foot, offset after it, the
/// lateness imposed).
fn adapted_footsteps_alternating(extra: &str, late: [f64; 2], ticks: usize) -> (Vec<Landing>, Vec<(usize, f64, f64)>) {
    let text =
        without_line(&held_pose_settings(), "footstep_adaptation_gain").replacen("[controller]\n", &format!("[controller]\n{extra}"), 1);
    let settings = ControllerSettings::from_toml_str(&text).expect("settings");
    let mut c = Controller::new(dynamics::Cassie::shipped().expect("model"), settings).expect("controller");
    let (q, v) = stand();
    c.request(fsm::GaitRequest::Run);
    let (mut mode, mut mode_start, mut running) = (Mode::LeftStance, 0.0, false);
    let (mut touchdowns, mut knots) = (Vec::new(), Vec::new());
    let mut last = [true; 2];
    let mut landings = [0usize; 2];
    for k in 0..ticks {
        let t = k as f64 * 1e-3;
        let since = t - mode_start;
        let sensed = if !running {
            [true, true]
        } else if late[0] >= 0.0 {
            [mode == Mode::LeftStance && since >= late[landings[0] % 2], mode == Mode::RightStance && since >= late[landings[1] % 2]]
        } else {
            let late = late[0];
            let land = |stance: Mode, flight: Mode| mode == stance || (mode == flight && since >= -late);
            [land(Mode::LeftStance, Mode::RightFlight), land(Mode::RightStance, Mode::LeftFlight)]
        };
        let (_, info) = c.step(t, &q, &v, Command::default(), Some(sensed));
        let r = c.record();
        if running {
            for i in 0..2 {
                if sensed[i] && !last[i] {
                    touchdowns.push((i, r.footstep_offset[i], late[landings[i] % 2]));
                }
                if let Some(s) = r.swing[i] {
                    knots.push((i, s.knots()[2].z, r.footstep_offset[i]));
                }
            }
        }
        last = sensed;
        if info.mode != mode {
            mode_start = t;
            match info.mode {
                Mode::LeftStance => landings[0] += 1,
                Mode::RightStance => landings[1] += 1,
                _ => {}
            }
        }
        mode = info.mode;
        running = info.activity == Activity::Running;
    }
    (touchdowns, knots)
}

#[test]
fn footstep_adaptation_aims_a_late_foot_deeper_and_an_early_one_higher_within_its_limits() {
    let z = ControllerSettings::from_toml_str(DEFAULT_SETTINGS).expect("settings").gait_schedule[0].footstep_z.expect("footstep_z");
    let on = "footstep_adaptation_gain = 0.5\nfootstep_adaptation_band = [0.0, 0.012]\nfootstep_adaptation_limit = [-0.02, 0.005]\nfootstep_adaptation_max_step = 0.05\n";
    // Landings 30 ms late: each moves that foot's offset by −0.5 · (0.030 − 0.012) = −9 mm (±1 tick
    // of lateness, 0.5 mm), down to the −20 mm limit.
    let (tds, knots) = adapted_footsteps(on, 0.03, 3000);
    assert!(tds.len() >= 8, "{} touchdowns", tds.len());
    for foot in 0..2 {
        let offsets: Vec<f64> = tds.iter().filter(|(i, _)| *i == foot).map(|(_, o)| *o).collect();
        for (n, o) in offsets.iter().enumerate() {
            let want = (-0.009 * (n + 1) as f64).max(-0.02);
            assert!((o - want).abs() <= 0.0005 * (n + 1) as f64 + 1e-12, "foot {foot}, touchdown {n}: offset {o}, want {want}");
        }
        assert!(offsets.last().is_some_and(|o| (o + 0.02).abs() < 1e-12), "foot {foot} ends at the limit: {offsets:?}");
    }
    // With at most 2 mm per touchdown: −2 mm each.
    let (tds, _) = adapted_footsteps(&on.replace("max_step = 0.05", "max_step = 0.002"), 0.03, 3000);
    for foot in 0..2 {
        let offsets: Vec<f64> = tds.iter().filter(|(i, _)| *i == foot).map(|(_, o)| *o).collect();
        assert!(offsets.len() >= 3, "foot {foot}: {offsets:?}");
        for (n, o) in offsets.iter().enumerate() {
            assert!((o + 0.002 * (n + 1) as f64).abs() < 1e-12, "foot {foot}, touchdown {n}: offset {o}");
        }
    }
    // Each swing aims at the schedule's footstep plus its foot's offset.
    assert!(knots.iter().all(|(_, knot, o)| (knot - (z + o)).abs() < 1e-12));
    assert!(knots.iter().any(|(_, _, o)| *o < -0.019), "the targets moved");
    // Inside the band nothing moves; without the gain nothing moves.
    let (tds, _) = adapted_footsteps(on, 0.008, 2000);
    assert!(tds.len() >= 4 && tds.iter().all(|(_, o)| *o == 0.0), "{tds:?}");
    let (tds, _) = adapted_footsteps("", 0.03, 2000);
    assert!(tds.len() >= 4 && tds.iter().all(|(_, o)| *o == 0.0), "{tds:?}");
    // Landings that end the flight 25 ms in: the start ramp's first 30 ms flight gives
    // +0.5 · 0.005, then the 0.10 s flights (75 ms early) hold it at the +5 mm limit.
    let (tds, _) = adapted_footsteps(on, -0.025, 2000);
    assert!(tds.len() >= 4, "{} touchdowns", tds.len());
    assert!(tds[0].1 > 0.0 && tds[2..].iter().all(|(_, o)| (o - 0.005).abs() < 1e-12), "{tds:?}");
    // Landings alternating 30 ms late and on time: each landing alone, every late one moves the
    // offset −0.5 · (0.030 − 0.012) = −9 mm and the on-time ones hold it; averaged over 2, each
    // landing from the second on moves it by −0.5 · (0.015 − 0.012) = −1.5 mm.
    let on_avg = on.replace("max_step = 0.05", "max_step = 0.05\nfootstep_adaptation_average = 2");
    for (text, n_avg) in [(on.to_string(), 1), (on_avg, 2)] {
        let (tds, _) = adapted_footsteps_alternating(&text, [0.03, 0.0], 3000);
        for foot in 0..2 {
            let mine: Vec<(f64, f64)> = tds.iter().filter(|(i, _, _)| *i == foot).map(|(_, o, l)| (*o, *l)).collect();
            assert!(mine.len() >= 4 && mine.iter().any(|(_, l)| *l > 0.0), "foot {foot}: {mine:?}");
            let mut want = 0.0_f64;
            for n in 0..mine.len() {
                if n + 1 >= n_avg {
                    let mean = mine[n + 1 - n_avg..=n].iter().map(|(_, l)| l).sum::<f64>() / n_avg as f64;
                    want = (want - 0.5 * (mean - 0.012).max(0.0)).max(-0.02);
                }
                let o = mine[n].0;
                assert!((o - want).abs() <= 0.0005 * (n + 1) as f64 + 1e-12, "{text:?} foot {foot}, landing {n}: offset {o}, want {want}");
            }
            if n_avg == 2 {
                assert!((mine[2].0 - (-0.003)).abs() < 0.001, "averaged: −1.5 mm per landing, {mine:?}");
            }
        }
    }
    // Bad settings are named.
    for (bad, needle) in [
        ("[controller]\nfootstep_adaptation_average = 0\n", "footstep_adaptation_average"),
        ("[controller]\nfootstep_adaptation_average = 9\n", "footstep_adaptation_average"),
        ("[controller]\nfootstep_adaptation_gain = -0.1\n", "footstep_adaptation_gain"),
        ("[controller]\nfootstep_adaptation_band = [0.02, 0.01]\n", "footstep_adaptation_band"),
        ("[controller]\nfootstep_adaptation_limit = [0.0, -0.02]\n", "footstep_adaptation_limit"),
        ("[controller]\nfootstep_adaptation_max_step = 0.0\n", "footstep_adaptation_max_step"),
    ] {
        let err = ControllerSettings::from_toml_str(bad).err().map(|e| e.to_string()).unwrap_or_default();
        assert!(err.contains(needle), "{bad:?} gave {err:?}");
    }
}
