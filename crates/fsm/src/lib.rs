//! Cassie's running gait clock and reference generators, after Yang & Posa, "Impact-Invariant
//! Running on the Cassie Bipedal Robot" (paper equation numbers in the item docs) and the
//! authors' DAIRLab code (`controller-spec.md` §1.2, §1.4–1.7, §3).
//!
//! # Design
//! This crate holds both the gait clock ([`Fsm`]: modes LS → LF → RS → RF, clocks, the 6-value
//! timing vector, the next nominal impact and the projection blend α(t)) and the reference
//! generators ([`references`]: Raibert footsteps, swing splines, SLIP, heading, toe, command
//! filter). Both are pure functions of time, of the robot's measured kinematics (passed in as
//! plain vectors) and of the command: they know no dynamics model and no QP. So `osc` stays a
//! generic QP over objectives and `dynamics` stays a model library. Data flow:
//!
//! ```text
//! estimator ──(pelvis state, foot positions)──▶ fsm ──(mode, clocks, α, references)──▶ osc
//! ```
//!
//! * Defaults are the paper's values (Table I: stance 0.30 s, flight 0.10 s, Raibert gains
//!   (0.3, 0.6), SLIP (Kp, Kd) = (65, 5), projection window 0.05 s); the authors' code values
//!   (flight 0.09 s with SLIP-predicted durations, Raibert (0.01, 0.3)) are options.
//! * Nothing allocates after construction (tested with a counting allocator); errors are
//!   `Copy` ([`FsmError`]) and leave the object unchanged.
//! * Frames: "yaw frame" = world rotated about z by the pelvis yaw; foot targets are relative to
//!   the pelvis origin in that frame. Units: s, m, rad.
//!
//! # Example
//! ```
//! use fsm::{Fsm, GaitInput, GaitSettings, Mode, Side};
//! let mut clock = Fsm::new(GaitSettings::default())?;
//! let out = clock.update(0.38, &GaitInput::NONE)?; // 20 ms before right touchdown
//! assert_eq!(out.mode, Mode::LeftFlight);
//! assert_eq!(out.next_impact_side, Side::Right);
//! assert!(out.blend.alpha > 0.99);
//! # Ok::<(), fsm::FsmError>(())
//! ```
#![warn(missing_docs)]

mod blend;
mod clock;
mod error;
mod mode;
pub mod references;
mod schedule;
mod sequence;
mod settings;

pub use blend::{alpha_at, sigmoid};
pub use clock::{Fsm, FsmOutput, GaitInput, GaitTiming, ImpactBlend, MAX_SWITCHES_PER_UPDATE, SWITCH_TOLERANCE};
pub use error::FsmError;
pub use mode::{Mode, Side};
pub use references::{
    Command, CommandFilter, CommandFilterSettings, CommandRejection, HeadingReference, HeadingSettings, HeadingTarget, RaibertSettings,
    ReferenceSettings, SlipSettings, SlipTargetKind, SwingEndCondition, SwingSample, SwingSettings, SwingTrajectory, ToeSettings,
    clamp_footstep, raibert_footstep, slip_length_target, slip_pelvis_target, toe_target, toe_target_rate, yaw_of,
};
pub use schedule::{GaitPoint, GaitSchedule, MAX_SCHEDULE_ROWS};
pub use sequence::{Activity, GaitRequest, SequenceOutput, SequenceSettings, Sequencer};
pub use settings::{BlendSettings, BlendShape, FsmSettings, GaitSettings, TouchdownSettings};
