//! Standing, starting and stopping around the running gait: the [`Sequencer`] decides what the
//! robot does at the top level ([`Activity`]) and how far the first strides have ramped toward
//! the gait's flight time and pelvis drop.
//!
//! ```text
//! Standing ──run──▶ Starting (double-support weight shift) ──▶ Running ──stand──▶ Stopping
//!    ▲                                                          ▲  │run               │ ramp 0, slow
//!    └──────────── Settling (swing foot set down beside) ◀──────┼──┘                  ▼
//!                                                               └──────────── (next stance)
//! ```

use serde::Deserialize;

use crate::error::{FsmError, non_negative, positive};
use crate::{Mode, Side};

/// What the robot is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Activity {
    /// Double support, pelvis height and orientation held. The start-up activity.
    #[default]
    Standing = 0,
    /// Double support, the pelvis moving to where the first left stance starts.
    Starting = 1,
    /// The running gait (its first strides ramped, see [`SequenceOutput::ramp`]).
    Running = 2,
    /// Running at zero command while the ramp goes back down.
    Stopping = 3,
    /// Single stance after the last touchdown, the other foot set down beside it.
    Settling = 4,
}

impl Activity {
    /// Name for logs and status ("standing", …).
    #[must_use]
    pub const fn as_str(self) -> &'static str {
        match self {
            Activity::Standing => "standing",
            Activity::Starting => "starting",
            Activity::Running => "running",
            Activity::Stopping => "stopping",
            Activity::Settling => "settling",
        }
    }

    /// Whether the gait clock (LS, LF, RS, RF) drives the controller.
    #[must_use]
    pub const fn is_gait(self) -> bool {
        matches!(self, Activity::Running | Activity::Stopping)
    }
}

/// An operator's request.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GaitRequest {
    /// Start running (from standing), or keep running (cancels a stop).
    Run,
    /// Stop and stand (from any speed).
    Stand,
}

/// Settings of the [`Sequencer`].
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SequenceSettings {
    /// A command above `command_threshold` while standing starts running (the robot's radio
    /// sticks). Default true.
    pub start_on_command: bool,
    /// |vx|, |vy| (m/s) or |yaw rate| (rad/s) above which a command counts as non-zero. Default 0.05.
    pub command_threshold: f64,
    /// Duration of the double-support weight shift before the first step (s). Default 0.3.
    pub shift_duration: f64,
    /// Stances over which the first strides ramp to the gait's flight time and pelvis drop
    /// (and back down when stopping). Default 6 (three strides).
    pub ramp_steps: u32,
    /// Flight duration of the first step (s), ramped up to the gait's. Default 0.03.
    pub first_flight_duration: f64,
    /// Stopping settles at a touchdown once the ramp is down and |v| is below this (m/s). Default 0.25.
    pub stop_speed: f64,
    /// Most time spent settling before standing (s). Default 0.4.
    pub settle_duration: f64,
    /// Least time spent settling; then the other foot's sensed contact ends it (s). Default 0.15.
    pub min_settle: f64,
}

impl Default for SequenceSettings {
    fn default() -> Self {
        Self {
            start_on_command: true,
            command_threshold: 0.05,
            shift_duration: 0.3,
            ramp_steps: 6,
            first_flight_duration: 0.03,
            stop_speed: 0.25,
            settle_duration: 0.4,
            min_settle: 0.15,
        }
    }
}

impl SequenceSettings {
    /// Check ranges.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FsmError> {
        positive(self.command_threshold, "sequence.command_threshold")?;
        positive(self.shift_duration, "sequence.shift_duration")?;
        positive(self.first_flight_duration, "sequence.first_flight_duration")?;
        non_negative(self.stop_speed, "sequence.stop_speed")?;
        positive(self.settle_duration, "sequence.settle_duration")?;
        non_negative(self.min_settle, "sequence.min_settle")?;
        if self.min_settle > self.settle_duration {
            return Err(FsmError::InvalidSetting { field: "sequence.min_settle", reason: "must be <= settle_duration" });
        }
        if self.ramp_steps > 1000 {
            return Err(FsmError::InvalidSetting { field: "sequence.ramp_steps", reason: "must be <= 1000" });
        }
        Ok(())
    }
}

/// What one [`Sequencer::update`] decided.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SequenceOutput {
    /// The activity now.
    pub activity: Activity,
    /// Time since the activity began (s).
    pub time_in_activity: f64,
    /// The activity changed at this update (log it).
    pub changed: bool,
    /// Start ramp ∈ [0, 1]: 0 at the first step, 1 once the gait's values hold.
    pub ramp: f64,
    /// While settling: the stance foot.
    pub settle_side: Side,
}

/// The top-level sequence (see the module docs). No allocation; pure function of its inputs.
#[derive(Clone, Copy, Debug)]
pub struct Sequencer {
    settings: SequenceSettings,
    activity: Activity,
    since: f64,
    ramp: f64,
    pending: Option<GaitRequest>,
    /// After a stand request, a command must return to zero before it can start running again.
    hold_for_zero: bool,
    settle_side: Side,
    last_mode: Option<Mode>,
}

impl Sequencer {
    /// A sequencer standing at `t` = −∞ (its first update keeps it standing).
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] if `settings.validate()` fails.
    pub fn new(settings: SequenceSettings) -> Result<Self, FsmError> {
        settings.validate()?;
        Ok(Self {
            settings,
            activity: Activity::Standing,
            since: f64::NAN,
            ramp: 0.0,
            pending: None,
            hold_for_zero: false,
            settle_side: Side::Left,
            last_mode: None,
        })
    }

    /// A sequencer already running with the ramp done (the gait from t = 0, as before standing existed).
    ///
    /// # Errors
    /// As [`Sequencer::new`].
    pub fn running(settings: SequenceSettings) -> Result<Self, FsmError> {
        let mut s = Self::new(settings)?;
        s.activity = Activity::Running;
        s.ramp = 1.0;
        Ok(s)
    }

    /// The settings.
    #[must_use]
    pub fn settings(&self) -> &SequenceSettings {
        &self.settings
    }

    /// The current activity.
    #[must_use]
    pub fn activity(&self) -> Activity {
        self.activity
    }

    /// Queue an operator request; it takes effect at the next update.
    pub fn request(&mut self, request: GaitRequest) {
        self.pending = Some(request);
    }

    fn enter(&mut self, activity: Activity, t: f64) {
        self.activity = activity;
        self.since = t;
    }

    /// Advance at time `t` (s). `command_active`: the raw command is above the threshold;
    /// `speed`: measured sagittal speed in the yaw frame (m/s); `mode`: the gait clock's mode
    /// this tick while the gait runs (its changes step the ramp); `contact`: sensed feet.
    pub fn update(&mut self, t: f64, command_active: bool, speed: f64, mode: Option<Mode>, contact: Option<[bool; 2]>) -> SequenceOutput {
        let before = self.activity;
        if self.since.is_nan() {
            self.since = t;
        }
        if !command_active {
            self.hold_for_zero = false;
        }
        let s = self.settings;
        let request = self.pending.take();
        if request == Some(GaitRequest::Stand) {
            self.hold_for_zero = self.hold_for_zero || command_active;
        }
        let stance_entered = match (mode, self.last_mode) {
            (Some(m), Some(last)) if m != last && m.is_stance() => m.stance_side(),
            _ => None,
        };
        self.last_mode = if self.activity.is_gait() { mode } else { None };
        let step = if s.ramp_steps == 0 { 1.0 } else { 1.0 / f64::from(s.ramp_steps) };
        match self.activity {
            Activity::Standing => {
                let by_command = s.start_on_command && command_active && !self.hold_for_zero;
                if request == Some(GaitRequest::Run) || (by_command && request != Some(GaitRequest::Stand)) {
                    self.enter(Activity::Starting, t);
                    self.ramp = 0.0;
                }
            }
            Activity::Starting => {
                if request == Some(GaitRequest::Stand) {
                    self.enter(Activity::Standing, t);
                } else if t - self.since >= s.shift_duration {
                    self.enter(Activity::Running, t);
                    self.last_mode = None;
                }
            }
            Activity::Running => {
                if request == Some(GaitRequest::Stand) {
                    self.enter(Activity::Stopping, t);
                } else if stance_entered.is_some() {
                    self.ramp = (self.ramp + step).min(1.0);
                }
            }
            Activity::Stopping => {
                if request == Some(GaitRequest::Run) {
                    self.enter(Activity::Running, t);
                } else if let Some(side) = stance_entered {
                    if self.ramp <= 0.0 && speed.abs() < s.stop_speed {
                        self.settle_side = side;
                        self.enter(Activity::Settling, t);
                    } else {
                        self.ramp = (self.ramp - step).max(0.0);
                    }
                }
            }
            Activity::Settling => {
                let other = self.settle_side.other().index();
                let dt = t - self.since;
                let down = contact.is_some_and(|c| c[other]) && dt >= s.min_settle;
                if request == Some(GaitRequest::Run) {
                    self.enter(Activity::Starting, t);
                } else if down || dt >= s.settle_duration {
                    self.enter(Activity::Standing, t);
                }
            }
        }
        SequenceOutput {
            activity: self.activity,
            time_in_activity: (t - self.since).max(0.0),
            changed: self.activity != before,
            ramp: self.ramp,
            settle_side: self.settle_side,
        }
    }
}
