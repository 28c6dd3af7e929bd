//! Command filter: rate limit, then first-order low-pass (controller-spec §1.7).

use serde::Deserialize;

use crate::error::{FsmError, interval, non_negative, positive};

/// A velocity command in the pelvis yaw frame.
#[derive(Clone, Copy, Debug, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Command {
    /// Sagittal velocity (m/s).
    pub vx: f64,
    /// Lateral velocity (m/s).
    pub vy: f64,
    /// Yaw rate (rad/s).
    pub yaw_rate: f64,
}

/// Why [`CommandFilter::update`] refused a raw command (it then keeps ramping toward the last
/// accepted one). `axis` is `"vx"`, `"vy"` or `"yaw_rate"`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CommandRejection {
    /// The axis is NaN or ±inf.
    NonFinite {
        /// The offending axis.
        axis: &'static str,
    },
    /// The axis is outside its supported range ([`CommandFilterSettings`]'s `*_range`).
    OutOfRange {
        /// The offending axis.
        axis: &'static str,
        /// The rejected value (m/s or rad/s).
        value: f64,
        /// The supported range.
        range: [f64; 2],
    },
}

impl std::fmt::Display for CommandRejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            CommandRejection::NonFinite { axis } => write!(f, "command {axis} is not finite"),
            CommandRejection::OutOfRange { axis, value, range } => {
                write!(f, "command {axis} = {value} is outside the supported range [{}, {}]", range[0], range[1])
            }
        }
    }
}

/// Settings of [`CommandFilter`].
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CommandFilterSettings {
    /// Largest rate of change of vx (m/s²). Default 0.5 (the prototype: a speed step saturates
    /// the stance knee; a 0.5–1 m/s² ramp fixed it).
    pub max_linear_accel: f64,
    /// Largest rate of change of vy (m/s²); `None` uses `max_linear_accel`. Default `None`.
    pub max_lateral_accel: Option<f64>,
    /// Largest rate of change of the yaw rate (rad/s²). Default 1.
    pub max_yaw_accel: f64,
    /// Low-pass time constant of (vx, vy) (s), α = dt/(dt + τ). Default 0.099: α = 0.01 at
    /// dt = 1 ms, the authors' `target_vel_filter_alpha`.
    pub lowpass_tau: f64,
    /// Low-pass time constant of the yaw rate (s). Default 0 (unfiltered, as the authors).
    pub yaw_lowpass_tau: f64,
    /// Supported sagittal speed commands [min, max] (m/s); others are rejected. Default
    /// [−1.0, 3.5]: the range the gait is tested over (docs/experiments.md, speed table).
    pub vx_range: [f64; 2],
    /// Supported lateral speed commands (m/s). Default [−0.5, 0.5].
    pub vy_range: [f64; 2],
    /// Supported yaw-rate commands (rad/s). Default [−1.0, 1.0].
    pub yaw_rate_range: [f64; 2],
}

impl Default for CommandFilterSettings {
    fn default() -> Self {
        Self {
            max_linear_accel: 0.5,
            max_lateral_accel: None,
            max_yaw_accel: 1.0,
            lowpass_tau: 0.099,
            yaw_lowpass_tau: 0.0,
            vx_range: [-1.0, 3.5],
            vy_range: [-0.5, 0.5],
            yaw_rate_range: [-1.0, 1.0],
        }
    }
}

impl CommandFilterSettings {
    /// Check: accelerations > 0, time constants ≥ 0, ranges finite intervals containing 0.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FsmError> {
        positive(self.max_linear_accel, "command.max_linear_accel")?;
        if let Some(a) = self.max_lateral_accel {
            positive(a, "command.max_lateral_accel")?;
        }
        positive(self.max_yaw_accel, "command.max_yaw_accel")?;
        non_negative(self.lowpass_tau, "command.lowpass_tau")?;
        non_negative(self.yaw_lowpass_tau, "command.yaw_lowpass_tau")?;
        for (r, field) in
            [(self.vx_range, "command.vx_range"), (self.vy_range, "command.vy_range"), (self.yaw_rate_range, "command.yaw_rate_range")]
        {
            interval(r, field)?;
            if !(r[0] <= 0.0 && 0.0 <= r[1]) {
                return Err(FsmError::InvalidSetting { field, reason: "must contain 0 (the command at start-up)" });
            }
        }
        Ok(())
    }

    /// `None` if `command` is finite and within the supported ranges, else the first reason.
    #[must_use]
    pub fn check(&self, command: &Command) -> Option<CommandRejection> {
        for (axis, value, range) in
            [("vx", command.vx, self.vx_range), ("vy", command.vy, self.vy_range), ("yaw_rate", command.yaw_rate, self.yaw_rate_range)]
        {
            if !value.is_finite() {
                return Some(CommandRejection::NonFinite { axis });
            }
            if value < range[0] || value > range[1] {
                return Some(CommandRejection::OutOfRange { axis, value, range });
            }
        }
        None
    }
}

/// Rate-limits the command (per axis, |Δ| ≤ a_max·dt), then low-passes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CommandFilter {
    settings: CommandFilterSettings,
    limited: Command,
    output: Command,
    raw: Command,
    rejected: Option<CommandRejection>,
}

fn step_toward(from: f64, to: f64, max_step: f64) -> f64 {
    from + (to - from).clamp(-max_step, max_step)
}

fn lowpass(y: f64, u: f64, dt: f64, tau: f64) -> f64 {
    y + dt / (dt + tau) * (u - y)
}

impl CommandFilter {
    /// A filter starting at zero command.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] if `settings.validate()` fails.
    pub fn new(settings: CommandFilterSettings) -> Result<Self, FsmError> {
        settings.validate()?;
        Ok(Self { settings, limited: Command::default(), output: Command::default(), raw: Command::default(), rejected: None })
    }

    /// Set the filter state to `command` (no ramp).
    ///
    /// # Errors
    /// [`FsmError::NonFiniteInput`] if it is not finite or outside the supported ranges; the
    /// filter is unchanged.
    pub fn reset(&mut self, command: &Command) -> Result<(), FsmError> {
        if self.settings.check(command).is_some() {
            return Err(FsmError::NonFiniteInput("command"));
        }
        self.rejected = None;
        self.limited = *command;
        self.output = *command;
        self.raw = *command;
        Ok(())
    }

    /// Whether the rate limiter is still moving toward the last raw command, per axis (vx, vy):
    /// a ramp in progress (the low-pass's tail after it is not counted).
    #[must_use]
    pub fn ramping(&self) -> [bool; 2] {
        [self.limited.vx != self.raw.vx, self.limited.vy != self.raw.vy]
    }

    /// Why the raw command of the last [`CommandFilter::update`] was refused (`None`: accepted).
    #[must_use]
    pub fn rejection(&self) -> Option<CommandRejection> {
        self.rejected
    }

    /// The raw command the filter is ramping toward: the last accepted one.
    #[must_use]
    pub fn target(&self) -> Command {
        self.raw
    }

    /// The last filtered command.
    #[must_use]
    pub fn output(&self) -> Command {
        self.output
    }

    /// Advance by `dt` (s) toward the raw `command`; returns the filtered command. A command that
    /// is not finite or outside the supported ranges is operator input gone wrong, not state: it
    /// is refused ([`CommandFilter::rejection`] says why) and the filter keeps ramping toward the
    /// last accepted command, so the gait goes on.
    ///
    /// # Errors
    /// [`FsmError::InvalidTimeStep`]; the filter is unchanged (hold [`CommandFilter::output`]).
    pub fn update(&mut self, dt: f64, command: &Command) -> Result<Command, FsmError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(FsmError::InvalidTimeStep);
        }
        self.rejected = self.settings.check(command);
        let s = &self.settings;
        if self.rejected.is_none() {
            self.raw = *command;
        }
        let command = &self.raw;
        let lin = s.max_linear_accel * dt;
        self.limited = Command {
            vx: step_toward(self.limited.vx, command.vx, lin),
            vy: step_toward(self.limited.vy, command.vy, s.max_lateral_accel.map_or(lin, |a| a * dt)),
            yaw_rate: step_toward(self.limited.yaw_rate, command.yaw_rate, s.max_yaw_accel * dt),
        };
        self.output = Command {
            vx: lowpass(self.output.vx, self.limited.vx, dt, s.lowpass_tau),
            vy: lowpass(self.output.vy, self.limited.vy, dt, s.lowpass_tau),
            yaw_rate: lowpass(self.output.yaw_rate, self.limited.yaw_rate, dt, s.yaw_lowpass_tau),
        };
        Ok(self.output)
    }
}
