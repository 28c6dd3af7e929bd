//! Shared fixture: tick records of the real controller standing on the shipped keyframe.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic

use controller::{Controller, ControllerSettings, DEFAULT_SETTINGS, TickRecord};
use dynamics::Cassie;

/// `n` records of the controller stepped at 1 kHz on the "stand" keyframe, its joints swept a
/// little so that the links move, both feet in contact for the first half, the left one only after.
/// Where the controller planned no right swing (it starts standing), the second half's records get
/// a right swing spline over [t − 0.05, t + 0.25] s, so the scene's spline path is exercised.
pub fn records(n: usize) -> Vec<TickRecord> {
    let cassie = Cassie::shipped().expect("shipped model");
    let q0 = cassie.keyframe("stand").expect("stand keyframe").to_vec();
    let settings = ControllerSettings::from_toml_str(DEFAULT_SETTINGS).expect("settings");
    let mut ctrl = Controller::new(cassie, settings).expect("controller");
    let v = vec![0.0; 22];
    (0..n)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let mut q = q0.clone();
            q[0] = 0.2 * t;
            for j in 7..23 {
                q[j] += 0.05 * (t * 7.0 + j as f64).sin();
            }
            let contacts = if k < n / 2 { [true, true] } else { [true, false] };
            ctrl.step(t, &q, &v, fsm::Command { vx: 0.5, vy: 0.0, yaw_rate: 0.0 }, Some(contacts));
            let mut r = *ctrl.record();
            if k >= n / 2 && r.swing[1].is_none() {
                let (lift, target) = (nalgebra::Vector3::new(-0.1, -0.1, -0.9), nalgebra::Vector3::new(0.15, -0.1, -0.9));
                r.swing[1] = fsm::SwingTrajectory::from_footstep(
                    t - 0.05,
                    t + 0.25,
                    &lift,
                    &target,
                    0.5,
                    fsm::Side::Right,
                    &fsm::SwingSettings::default(),
                    &fsm::RaibertSettings::default(),
                )
                .ok();
            }
            r
        })
        .collect()
}
