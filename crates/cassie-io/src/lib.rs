#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod command;
pub mod diagnostic;
pub mod model;
pub mod seq;
pub mod status;
pub mod transport;
pub mod types;
pub mod validate;
pub mod wire;

pub use command::{CommandError, CommandField, CommandLimits, CommandLimitsError, CommandMsg, validate_command};
pub use model::{Imu, JointOffsetError, JointOffsets, JointState, TorqueError};
pub use seq::{HeaderInfo, HeaderState, PacketHeader, SeqStatus};
pub use status::StatusMsg;
pub use transport::command::{CommandPublisher, CommandReceiver, CommandSender, CommandStats, CommandSubscriber};
pub use transport::mock::{MockController, MockRobot};
pub use transport::shm::{RobotInMsg, RobotOutMsg, ShmController, ShmRobot, ShmSettings};
pub use transport::status::{StatusPublisher, StatusSubscriber};
pub use transport::udp::{UdpController, UdpRobot, UdpSettings};
pub use transport::{ControllerTransport, LinkStats, Received, RobotTransport, SetupError, TransportError};
pub use types::*;
pub use validate::{DecodeError, Field, ImuCheck, OutLimits, validate_flags, validate_imu, validate_out};
pub use wire::{CASSIE_OUT_PACKED_LEN, CASSIE_USER_IN_PACKED_LEN};
