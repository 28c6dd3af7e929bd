//! A robot thread publishes robot-out at 2 kHz over iceoryx2 for 0.5 s; the controller answers
//! each packet with damping torques (τ = −2·q̇, clamped). Prints both ends' counters.
//!
//! `cargo run --release -p cassie-io --example shm_loopback`
use cassie_io::model::{self, JointState};
use cassie_io::*;
use std::time::{Duration, Instant};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let settings = ShmSettings::with_prefix(format!("cassie_io_example/{}", std::process::id()));
    let mut controller = ShmController::new(&settings)?;
    let robot_settings = settings.clone();
    let robot = std::thread::spawn(move || -> Result<LinkStats, TransportError> {
        let Ok(mut robot) = ShmRobot::new(&robot_settings) else { return Ok(LinkStats::default()) };
        let mut out = CassieOut::sim_default();
        let mut js = JointState::default();
        for b in [0, model::joint::PER_LEG] {
            js.position[b + model::joint::KNEE] = -1.2;
            js.position[b + model::joint::ANKLE] = 1.4;
            js.position[b + model::joint::TOE] = -1.6;
            js.velocity[b + model::joint::HIP_PITCH] = 0.5;
        }
        out.set_joint_state(&js);
        let start = Instant::now();
        for k in 0..1000u32 {
            robot.send_out(&out)?;
            while start.elapsed() < Duration::from_micros(500 * u64::from(k + 1)) {
                let _ = robot.recv_user_in()?;
            }
        }
        Ok(robot.stats())
    });
    let mut answered = 0;
    while let Some(m) = controller.recv_out_timeout(Duration::from_millis(100))? {
        let v = m.msg.joint_state().velocity;
        let tau: [f64; model::NUM_JOINTS] = v.map(|x| -2.0 * x);
        let u = CassieUserIn::from_motor_torques_clamped(&model::motor_torques_from_joint_forces(&tau));
        controller.send_user_in(&u)?;
        answered += 1;
    }
    let robot_stats = robot.join().map_err(|_| "robot thread panicked")??;
    println!("controller answered {answered} packets; controller {:?}", controller.stats());
    println!("robot {robot_stats:?}");
    Ok(())
}
