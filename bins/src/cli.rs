//! Command line (clap).

use cassie_io::CommandLimits;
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

/// Where the velocity command (and the re-arm) comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum CommandSourceKind {
    /// The radio sticks (scaled by --radio-scale); SA's rising edge re-arms.
    Radio,
    /// The operator command service `{shm-prefix}/command` (iceoryx2; e.g. `cassie-command`); a
    /// re-arm command re-arms. The radio's SA still kills (STO).
    Service,
}

/// Bounds of operator commands (shared by `cassie-control` and `cassie-command`).
#[derive(clap::Args, Debug, Clone)]
pub struct CommandLimitArgs {
    /// Accepted forward speed command range (m/s): MIN MAX (must contain 0).
    #[arg(long, num_args = 2, default_values_t = [-1.0, 2.0], allow_negative_numbers = true)]
    pub command_vx_range: Vec<f64>,
    /// Largest accepted |lateral speed| command (m/s).
    #[arg(long, default_value_t = 0.5)]
    pub command_vy_max: f64,
    /// Largest accepted |yaw rate| command (rad/s).
    #[arg(long, default_value_t = 1.0)]
    pub command_yaw_rate_max: f64,
}

impl CommandLimitArgs {
    /// The limits, checked.
    pub fn limits(&self) -> Result<CommandLimits, String> {
        let vx = match self.command_vx_range.as_slice() {
            [a, b] => [*a, *b],
            other => return Err(format!("--command-vx-range takes MIN MAX, got {other:?}")),
        };
        let l = CommandLimits { vx, vy_max: self.command_vy_max, yaw_rate_max: self.command_yaw_rate_max };
        l.validate().map_err(|e| e.to_string())?;
        Ok(l)
    }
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
    /// MCAP log file (the controller's ticks with Foxglove's 3D channels, per-packet records,
    /// safety events, timing).
    #[arg(long)]
    pub log: Option<PathBuf>,
    /// Serve the log's channels live over Foxglove's WebSocket protocol on 127.0.0.1:PORT
    /// (default 8765; 0 = any free port), from threads of their own (with or without --log).
    #[arg(long, num_args = 0..=1, default_missing_value = "8765", value_name = "PORT")]
    pub live: Option<u16>,
    /// Per-robot settings (TOML: joint calibration offsets; "none" = zeros).
    #[arg(long, default_value = "config/robot.toml")]
    pub robot_config: PathBuf,
    /// Velocity command and re-arm source.
    #[arg(long, value_enum, default_value = "radio")]
    pub command_source: CommandSourceKind,
    /// With --command-source service: no valid command for this long (ms) → velocity command 0
    /// (the controller keeps running in place; not a damping trip).
    #[arg(long, default_value_t = 500.0)]
    pub command_timeout_ms: f64,
    /// Command bounds (with --command-source service; a --speed/--lateral/--yaw-rate command is
    /// checked against them too).
    #[command(flatten)]
    pub command_limits: CommandLimitArgs,
    /// Constant sagittal speed command (m/s) instead of the radio sticks (not with
    /// --command-source service).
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
    /// `OutLimits::position_margin`). The MuJoCo model has the hardware's ranges (the toe's
    /// −140…−30° included), so the default also fits the bridge.
    #[arg(long, default_value_t = 0.2)]
    pub position_margin: f64,
    /// Stop after this many seconds (tests); otherwise run until SIGINT/SIGTERM.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Size of the control thread's real-time allocation pool (MiB; TLSF, faulted in and locked
    /// at start-up). The loop's only allocations (Clarabel's 404 B per solve, iceoryx2's 48 B per
    /// send) come from it; the exit summary's `rt` reports its use.
    #[arg(long, default_value_t = 8)]
    pub rt_pool_mib: usize,
    /// Do not `mlockall` the process (by default every page is locked in RAM at start-up; a
    /// failure is reported and the binary runs on).
    #[arg(long)]
    pub no_mlockall: bool,
    /// Publish the status for operators (`{shm-prefix}/status`: mode, damping reason, command,
    /// counters, latency) every this many ms, from a thread of its own; 0 turns it off.
    #[arg(long, default_value_t = 20.0)]
    pub status_period_ms: f64,
}

/// `cassie-command`: sends operator commands to a running `cassie-control --command-source
/// service` over `{shm-prefix}/command`. Streams the velocity command at --rate-hz until
/// SIGINT/SIGTERM or --duration (then sends one zero-velocity command), or sends once with
/// --once. --rearm sends a command without the request, then one with it (the edge the robot
/// needs after a latch); --damp asks the robot to damp (latched until re-armed). Prints a JSON
/// summary. --status sends nothing: it prints the robot's newest status (`{shm-prefix}/status`)
/// as one JSON line, or, with --duration, one line per status for that long.
#[derive(Parser, Debug, Clone)]
#[command(name = "cassie-command", version, about, long_about = None)]
pub struct CommandArgs {
    /// Service-name prefix (as the robot binary's --shm-prefix).
    #[arg(long, default_value = "cassie")]
    pub shm_prefix: String,
    /// Forward speed (m/s).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub speed: f64,
    /// Lateral speed (m/s, + left).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub lateral: f64,
    /// Yaw rate (rad/s, + counter-clockwise).
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub yaw_rate: f64,
    /// Request a re-arm (leave a latched damping).
    #[arg(long, conflicts_with = "damp")]
    pub rearm: bool,
    /// Request damping (latched until re-armed).
    #[arg(long)]
    pub damp: bool,
    /// Print the robot binary's status instead of sending (waits up to --wait-ms for one).
    #[arg(long, conflicts_with_all = ["rearm", "damp", "once"])]
    pub status: bool,
    /// Send once and exit (instead of streaming).
    #[arg(long)]
    pub once: bool,
    /// Streaming rate (Hz); keep it well above 1 / the robot's --command-timeout-ms.
    #[arg(long, default_value_t = 20.0)]
    pub rate_hz: f64,
    /// Stop streaming after this many seconds.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Wait this long (ms) for a robot binary to listen before giving up.
    #[arg(long, default_value_t = 2000.0)]
    pub wait_ms: f64,
    /// Keep the service open this long (ms) after the last send (iceoryx2 drops unread samples
    /// with their publisher; the robot reads commands every packet, 0.5 ms).
    #[arg(long, default_value_t = 200.0)]
    pub linger_ms: f64,
    /// Command bounds checked before sending (match the robot's).
    #[command(flatten)]
    pub command_limits: CommandLimitArgs,
}
