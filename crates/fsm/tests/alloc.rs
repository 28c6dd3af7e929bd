//! Zero heap allocations in 10 000 calls of `Fsm::update` (fixed and variable timing) and of
//! every reference generator. A counting global allocator; the only test in this binary.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::hint::black_box;

use fsm::{
    Command, CommandFilter, CommandFilterSettings, Fsm, GaitInput, GaitSettings, HeadingReference, HeadingSettings, RaibertSettings,
    SlipSettings, SwingSettings, SwingTrajectory, alpha_at, raibert_footstep, slip_length_target, slip_pelvis_target, toe_target,
};
use nalgebra::{UnitQuaternion, Vector2, Vector3};

#[global_allocator]
static GLOBAL: alloc_counter::CountingAllocator = alloc_counter::CountingAllocator;

#[test]
fn ten_thousand_ticks_allocate_nothing() {
    let mut fixed = Fsm::new(GaitSettings::default()).unwrap();
    let mut variable = Fsm::new(GaitSettings::authors()).unwrap();
    let mut filter = CommandFilter::new(CommandFilterSettings::default()).unwrap();
    let heading = HeadingReference::new(HeadingSettings::default()).unwrap();
    let (raibert, swing, slip) = (RaibertSettings::default(), SwingSettings::default(), SlipSettings::default());
    let blend = GaitSettings::default().blend;

    // The counter works: one armed Vec allocation is seen.
    alloc_counter::arm();
    let probe = black_box(vec![1u8; 16]);
    alloc_counter::disarm();
    drop(probe);
    assert_eq!(alloc_counter::take(), 1);

    let mut acc = 0.0;
    alloc_counter::arm();
    for i in 0..10_000u32 {
        let t = f64::from(i) * 0.0005;
        let input =
            GaitInput { pelvis_height: 0.85 + 0.05 * (t * 7.0).sin(), pelvis_vertical_velocity: (t * 5.0).cos(), ..GaitInput::NONE };
        let a = fixed.update(t, &input).unwrap();
        let b = variable.update(t, &input).unwrap();
        // Error paths must not allocate either.
        let e = fixed.update(f64::NAN, &input).is_err() && fixed.update(t - 1.0, &input).is_err();
        let cmd = filter.update(0.0005, &Command { vx: 1.0, vy: 0.1, yaw_rate: 0.5 }).unwrap();
        let side = a.mode.next_stance_side();
        let v = Vector2::new(0.8 + 0.1 * (t * 3.0).sin(), 0.05);
        let target = raibert_footstep(&v, 0.2, &Vector2::new(cmd.vx, cmd.vy), side, &raibert);
        let [t0, tf] = a.timing.swing(side);
        let traj = SwingTrajectory::from_footstep(
            t0,
            tf,
            &Vector3::new(-0.2, side.lateral_sign() * 0.1, -0.85),
            &target,
            v.x,
            side,
            &swing,
            &raibert,
        )
        .unwrap();
        let sample = traj.sample(t);
        let q = UnitQuaternion::from_euler_angles(0.01, 0.02, 0.1 * t);
        let h = heading.target(&q, cmd.yaw_rate).unwrap();
        let toe = toe_target(-1.6, &Vector3::new(-0.1, 0.0, 0.01), &Vector3::new(0.07, 0.0, 0.0));
        let alpha = alpha_at(t, b.next_impact_time - 0.01, &blend);
        let slip_y = slip_pelvis_target(side, &slip).y + slip_length_target(&slip);
        acc += sample.position.z + h.yaw + toe + alpha + slip_y + b.blend.alpha + f64::from(u8::from(e));
    }
    alloc_counter::disarm();
    black_box(acc);
    assert_eq!(alloc_counter::count(), 0, "heap allocations on the hot path");
}
