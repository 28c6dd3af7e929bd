//! Command line (clap).

use clap::{Parser, ValueEnum};
use std::net::SocketAddr;
use std::path::PathBuf;

/// Transport to the robot.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum TransportKind {
    /// iceoryx2 shared memory (services `{shm-prefix}/robot_out`, `{shm-prefix}/robot_in`).
    Shm,
    /// Agility's UDP protocol.
    Udp,
}

/// Cassie's running controller on the robot (or on the MuJoCo bridge): robot-out at 2 kHz in,
/// user-in torques out, with watchdog, damping and clamps. Prints a JSON summary at exit.
#[derive(Parser, Debug, Clone)]
#[command(name = "cassie-control", version, about, long_about = None)]
pub struct Args {
    /// Transport.
    #[arg(long, value_enum, default_value = "shm")]
    pub transport: TransportKind,
    /// Service-name prefix for --transport shm.
    #[arg(long, default_value = "cassie")]
    pub shm_prefix: String,
    /// Local address to bind for --transport udp.
    #[arg(long, default_value = "10.10.10.100:25001")]
    pub udp_local: SocketAddr,
    /// The robot's address for --transport udp (the only accepted source).
    #[arg(long, default_value = "10.10.10.3:25000")]
    pub udp_robot: SocketAddr,
    /// Controller settings (TOML).
    #[arg(long, default_value = "config/controller.toml")]
    pub settings: PathBuf,
    /// Estimator settings (TOML; the shipped file holds the MuJoCo model's values; "none" = the
    /// crate's hardware defaults).
    #[arg(long, default_value = "config/estimator.toml")]
    pub estimator_settings: PathBuf,
    /// MCAP log file (the controller's ticks, per-packet records, safety events, timing).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Constant sagittal speed command (m/s) instead of the radio sticks.
    #[arg(long)]
    pub speed: Option<f64>,
    /// Constant lateral speed (m/s), with --speed.
    #[arg(long, default_value_t = 0.0)]
    pub lateral: f64,
    /// Constant yaw rate (rad/s), with --speed.
    #[arg(long, default_value_t = 0.0)]
    pub yaw_rate: f64,
    /// Radio scaling: full stick = this speed (m/s), lateral (m/s), yaw rate (rad/s).
    #[arg(long, num_args = 3, default_values_t = [1.5, 0.3, 0.5])]
    pub radio_scale: Vec<f64>,
    /// Watchdog: no fresh robot-out for this long (ms) → damping.
    #[arg(long, default_value_t = 5.0)]
    pub watchdog_ms: f64,
    /// Joint-rate trip level (rad/s) → damping (latched).
    #[arg(long, default_value_t = 20.0)]
    pub velocity_trip: f64,
    /// Damping gain (N·m·s/rad).
    #[arg(long, default_value_t = 5.0)]
    pub damping_gain: f64,
    /// Consecutive bad packets handled by the decaying fallback before damping.
    #[arg(long, default_value_t = 20)]
    pub bad_data_limit: u32,
    /// A silence this long (ms) is a peer restart (damping until re-armed).
    #[arg(long, default_value_t = 50.0)]
    pub restart_gap_ms: f64,
    /// Arm on the first connection (otherwise the radio's SA switch must go to 1 while running).
    #[arg(long)]
    pub arm_on_connect: bool,
    /// Latency deadline (µs) for the miss count.
    #[arg(long, default_value_t = 400.0)]
    pub deadline_us: f64,
    /// Accepted margin (rad) beyond Agility's joint ranges when validating robot-out (cassie-io's
    /// `OutLimits::position_margin`). The MuJoCo model's toe range (−2.8…0 rad) is wider than the
    /// hardware's (−140°…−30°) and the controller uses it at push-off: use 0.4 with the bridge.
    #[arg(long, default_value_t = 0.2)]
    pub position_margin: f64,
    /// Stop after this many seconds (tests); otherwise run until SIGINT/SIGTERM.
    #[arg(long)]
    pub duration: Option<f64>,
}
