//! The standing/starting/running/stopping/settling sequence.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use fsm::{Activity, GaitRequest, Mode, SequenceSettings, Sequencer};

#[test]
fn run_request_shifts_weight_then_runs_and_the_ramp_steps_per_stance() {
    let s = SequenceSettings::default();
    let mut q = Sequencer::new(s).unwrap();
    assert_eq!(q.update(0.0, false, 0.0, None, None).activity, Activity::Standing);
    q.request(GaitRequest::Run);
    let out = q.update(0.001, false, 0.0, None, None);
    assert_eq!((out.activity, out.changed), (Activity::Starting, true));
    assert_eq!(q.update(0.2, false, 0.0, None, None).activity, Activity::Starting);
    let out = q.update(0.302, false, 0.0, None, None);
    assert_eq!((out.activity, out.ramp), (Activity::Running, 0.0));
    // Each stance entered steps the ramp by 1/6; flights do not.
    let modes = [Mode::LeftStance, Mode::LeftFlight, Mode::RightStance, Mode::RightFlight, Mode::LeftStance];
    let mut ramps = Vec::new();
    for (k, m) in modes.iter().enumerate() {
        ramps.push(q.update(0.4 + 0.1 * k as f64, false, 0.0, Some(*m), None).ramp);
    }
    assert_eq!(ramps[0], 0.0);
    assert!((ramps[2] - 1.0 / 6.0).abs() < 1e-12 && (ramps[4] - 2.0 / 6.0).abs() < 1e-12, "{ramps:?}");
}

#[test]
fn stopping_ramps_down_then_settles_at_a_slow_touchdown_then_stands() {
    let s = SequenceSettings { ramp_steps: 2, ..SequenceSettings::default() };
    let mut q = Sequencer::running(s).unwrap();
    q.update(0.0, false, 0.0, Some(Mode::LeftStance), None);
    q.request(GaitRequest::Stand);
    assert_eq!(q.update(0.1, false, 1.0, Some(Mode::LeftStance), None).activity, Activity::Stopping);
    // Ramp 1 → 0.5 → 0 on two stances, then a slow touchdown settles on that foot.
    let mut t = 0.2;
    let mut last = None;
    for m in [Mode::LeftFlight, Mode::RightStance, Mode::RightFlight, Mode::LeftStance, Mode::LeftFlight, Mode::RightStance] {
        last = Some(q.update(t, false, 0.1, Some(m), None));
        t += 0.1;
    }
    let out = last.unwrap();
    assert_eq!(out.activity, Activity::Settling);
    assert_eq!(out.settle_side, fsm::Side::Right);
    // The other (left) foot's contact ends settling once min_settle has passed.
    let t_settle = t - 0.1;
    assert_eq!(q.update(t_settle + 0.05, false, 0.0, None, Some([true, true])).activity, Activity::Settling);
    assert_eq!(q.update(t_settle + 0.16, false, 0.0, None, Some([true, true])).activity, Activity::Standing);
}

#[test]
fn a_fast_robot_keeps_stepping_until_slow() {
    let s = SequenceSettings { ramp_steps: 1, ..SequenceSettings::default() };
    let mut q = Sequencer::running(s).unwrap();
    q.update(0.0, false, 2.0, Some(Mode::LeftStance), None);
    q.request(GaitRequest::Stand);
    let mut t = 0.1;
    for _ in 0..10 {
        for m in [Mode::LeftFlight, Mode::RightStance, Mode::RightFlight, Mode::LeftStance] {
            assert_eq!(q.update(t, false, 2.0, Some(m), None).activity, Activity::Stopping);
            t += 0.1;
        }
    }
}

#[test]
fn settings_are_validated() {
    assert!(Sequencer::new(SequenceSettings { shift_duration: 0.0, ..Default::default() }).is_err());
    assert!(Sequencer::new(SequenceSettings { min_settle: 1.0, settle_duration: 0.5, ..Default::default() }).is_err());
    assert!(Sequencer::new(SequenceSettings { first_flight_duration: f64::NAN, ..Default::default() }).is_err());
}
