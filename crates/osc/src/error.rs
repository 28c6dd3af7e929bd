//! Errors (set-up) and statuses (per tick) of the OSC.

use thiserror::Error;

/// Set-up errors: settings, objectives, solver construction.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum OscError {
    /// A setting is out of range.
    #[error("setting `{what}` {reason}")]
    Setting {
        /// Which setting.
        what: &'static str,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// Settings text could not be parsed.
    #[error("settings parse error: {0}")]
    Parse(String),
    /// An objective refers to something the model does not have, or has bad gains.
    #[error("objective `{name}`: {reason}")]
    Objective {
        /// The objective's name.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// Too many objectives or rows for the fixed-capacity workspace.
    #[error("too many tracking rows: {rows} > capacity {capacity}")]
    Capacity {
        /// Rows requested.
        rows: usize,
        /// Rows available.
        capacity: usize,
    },
    /// Clarabel refused the problem at set-up.
    #[error("QP set-up failed: {0}")]
    Solver(String),
}

/// Outcome of one OSC update. Anything but `Solved` means the returned command is the fallback.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStatus {
    /// Solved to tolerance.
    Solved,
    /// Solved to reduced accuracy (Clarabel's `AlmostSolved`); the solution is used.
    AlmostSolved,
    /// Iteration cap reached; fallback used.
    MaxIterations,
    /// Primal or dual infeasible; fallback used.
    Infeasible,
    /// Numerical error or insufficient progress in the solver; fallback used.
    NumericalError,
    /// NaN or infinite state, reference or problem data; the solver was not called; fallback used.
    NanInput,
}

impl QpStatus {
    /// Whether the QP's solution is used as the command.
    pub fn is_usable(self) -> bool {
        matches!(self, QpStatus::Solved | QpStatus::AlmostSolved)
    }
}
