#![doc = include_str!("../README.md")]
//! The library: everything `cassie-control` runs, testable without a process.
//!
//! * [`robot::Robot`]: one robot-out packet → heel solve ([`heel`]) → estimator (2 kHz) →
//!   controller (1 kHz, every second packet) → supervisor ([`safety`]) → clamp → user-in.
//! * [`run`]: the loop over any `cassie_io::ControllerTransport` and the shutdown sequence.
//! * [`command`]: velocity commands and requests from the operator's command service.
//! * [`robot_config`]: the per-robot settings file (joint calibration offsets).
//! * [`timing`]: the latency histogram; [`records`]: the MCAP channels.
//! * [`status`]: the status for operators (`{prefix}/status`), published off the control thread.
//! * [`live`]: the log's channels (with Foxglove's 3D ones) to the file and/or `--live`.
#![warn(missing_docs)]

pub mod cli;
pub mod command;
pub mod heel;
pub mod imu;
pub mod live;
pub mod panic_guard;
pub mod records;
pub mod robot;
pub mod robot_config;
pub mod rt;
pub mod run;
pub mod safety;
pub mod status;
pub mod timing;
