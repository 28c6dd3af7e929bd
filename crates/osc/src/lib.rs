//! Operational space control for Cassie: one QP per 1 kHz tick in Clarabel, with the
//! impact-invariant projection of Yang & Posa (paper eq. 3–12).
//!
//! Data flow: `estimator` (state) → `fsm` (mode, α, references) → **osc** (torques) → motors.
//! - [`objective`]: the tracking objectives (translational, rotational, joint, distance/SLIP).
//! - [`projection`]: the impact-invariant projection of the velocity error.
//! - [`qp`]: one fixed-structure Clarabel problem per contact mode, updated in place, with exact
//!   constraint screening ([`SolvePath`]: no solver call when the unconstrained optimum is
//!   feasible; for the pyramid, an exact active-set warm path from the last tick's active rows).
//! - [`active_set`]: that warm path (equality-constrained QP on a working set, KKT-checked).
//! - [`osc`]: condensation of the authors' QP and the per-tick update with its fallback.
#![warn(missing_docs)]

pub mod active_set;
pub mod cassie_objectives;
pub mod error;
pub mod objective;
pub mod osc;
pub mod projection;
pub mod qp;
pub mod settings;

/// The solver crate, re-exported so users of [`Osc::problem_data`] can name its types.
pub use clarabel;
pub use error::{OscError, QpStatus};
pub use objective::{ObjectiveKind, Reference, TrackingObjective};
pub use osc::{Command, ObjectiveReport, Osc, OscInput, OscOutput, QpData, QpSolution};
pub use qp::{SolvePath, Stance};
pub use settings::{FrictionModel, OscSettings, ProjectionSettings};

/// Velocity dimension.
pub const NV: usize = dynamics::cassie::NV;
/// Number of motors.
pub const NU: usize = dynamics::cassie::NU;
/// Holonomic rows: 4 springs held rigid + 2 achilles rods.
pub const NH: usize = 6;
/// Largest QP: inputs + both feet's contact forces.
pub const NX_MAX: usize = NU + 12;
/// Capacity of stacked tracking rows.
pub const NY_MAX: usize = 24;
