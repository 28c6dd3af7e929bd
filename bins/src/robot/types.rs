//! The plain data around [`super::Robot`]: its configuration, inputs, log channels and counters.

use crate::command::CommandSettings;
use crate::records::{RobotTick, SafetyEvent, Timing};
use crate::safety::SafetySettings;
use cassie_io::{CassieOut, HeaderInfo, JointOffsets, OutLimits, Received};
use controller::TickRecord;
use mcap_log::{Channel, MultiLogger};

/// Where the speed command comes from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CommandSource {
    /// A constant (vx, vy m/s, yaw rate rad/s).
    Constant([f64; 3]),
    /// The radio sticks: vx = ch0 (LV)·max[0], vy = ch1 (LH)·max[1], yaw rate = ch3 (RH)·max[2].
    Radio([f64; 3]),
    /// The operator's command service (see [`crate::command`]); commands are read from the
    /// receiver given to [`Robot::set_command_receiver`].
    Service(CommandSettings),
}

/// A received packet, good or not.
// Passed by value once per packet on the stack; boxing the large variant would allocate.
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Copy, Debug)]
pub enum Incoming {
    /// Valid payload (its sequence status may still be bad).
    Valid(Received<CassieOut>),
    /// Payload failed validation: header info and the error.
    Invalid(HeaderInfo, cassie_io::DecodeError),
}

/// The log channels.
pub struct Logs {
    /// The controller's ticks.
    pub tick: Channel<TickRecord>,
    /// One record per packet.
    pub robot: Channel<RobotTick>,
    /// Safety transitions.
    pub safety: Channel<SafetyEvent>,
    /// Timing summaries.
    pub timing: Channel<Timing>,
    /// The logger (finished at exit).
    pub logger: MultiLogger,
}

/// Counters reported at exit.
#[derive(Clone, Copy, Debug, Default)]
pub struct Counters {
    /// Packets processed.
    pub packets: u64,
    /// Packets judged bad (invalid, repeated/stale, estimator or heel failure).
    pub bad: u64,
    /// Invalid payloads.
    pub invalid: u64,
    /// Repeated or stale sequence numbers.
    pub seq_bad: u64,
    /// Estimator steps not ok.
    pub estimator_bad: u64,
    /// Estimator steps that propagated across a gap of lost packets (`EstimatorStatus::BridgedGap`,
    /// up to `ekf.max_gap`): good, but counted for the operator.
    pub estimator_bridged: u64,
    /// Controller ticks.
    pub controller_ticks: u64,
    /// Controller ticks whose command was not the QP's.
    pub qp_fallback: u64,
    /// Torques changed by the final clamp.
    pub clamped: u64,
    /// Watchdog expiries.
    pub watchdog: u64,
    /// Packets sent while damping.
    pub damping_packets: u64,
    /// Command-service receive errors other than invalid commands.
    pub command_errors: u64,
    /// Packets whose gyro or accelerometer was clipped or held ([`crate::imu`]).
    pub imu_repaired: u64,
    /// Controller ticks whose velocity command the controller refused (`StepInfo::command_rejection`).
    pub controller_command_rejections: u64,
}

/// Static configuration of [`Robot`].
#[derive(Clone, Copy, Debug)]
pub struct RobotConfig {
    /// Safety settings.
    pub safety: SafetySettings,
    /// Command source.
    pub command: CommandSource,
    /// Latency deadline (ns).
    pub deadline_ns: u64,
    /// Per-robot joint calibration offsets (rad), applied to every robot-out packet.
    pub offsets: JointOffsets,
    /// The IMU's bounds for [`cassie_io::validate_imu`] (the transports should use the same
    /// limits with `imu_per_field` set, so that a bad IMU field reaches [`crate::imu`]).
    pub out_limits: OutLimits,
}
