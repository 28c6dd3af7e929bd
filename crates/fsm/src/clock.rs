//! The gait clock [`Fsm`]: mode, clocks, timing vector, next impact and α(t) from the time.

use crate::blend::alpha_at;
use crate::error::FsmError;
use crate::settings::GaitSettings;
use crate::{Mode, Side};

/// Times within this distance (s) before a nominal switch already count as the new mode, so a
/// clock that lands on a switch up to rounding (e.g. `k as f64 * 0.0005`) switches exactly there.
pub const SWITCH_TOLERANCE: f64 = 1e-9;

/// With variable timing, at most this many switches are replayed in one update; after a longer
/// time gap the current mode is restarted at the new time.
pub const MAX_SWITCHES_PER_UPDATE: usize = 16;

/// What the event-driven clock reads each update (ignored by the paper's fixed clock): measured
/// kinematics for the SLIP predictions, the sensed foot contacts for touchdown timing, and the
/// nominal durations of the speed schedule and start ramp.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitInput {
    /// Pelvis-origin height above the stance ground (m): pelvis z minus the mean z of the stance
    /// foot's two contact points, in world.
    pub pelvis_height: f64,
    /// Pelvis vertical velocity ż in world (m/s, up positive).
    pub pelvis_vertical_velocity: f64,
    /// Nominal stance duration for a stance entered now (s); NaN: `settings.stance_duration`.
    /// Read only with `scheduled_durations`.
    pub stance_duration: f64,
    /// Nominal flight duration for a flight entered now (s); NaN: `settings.flight_duration`.
    /// Read only with `scheduled_durations`.
    pub flight_duration: f64,
    /// Sensed foot contact [left, right] (`None`: not sensed). Read by the touchdown rules.
    pub contact: Option<[bool; 2]>,
    /// Pelvis-origin height above the ground at which the landing foot meets it (m): the
    /// variable-timing flight ends when the ballistic pelvis falls back to it. NaN:
    /// `settings.rest_length` (the authors' L0).
    pub landing_height: f64,
}

impl GaitInput {
    /// "No measurement" (NaN, no contact): durations fall back to the nominal ones and the
    /// touchdown rules do nothing.
    pub const NONE: GaitInput = GaitInput {
        pelvis_height: f64::NAN,
        pelvis_vertical_velocity: f64::NAN,
        stance_duration: f64::NAN,
        flight_duration: f64::NAN,
        contact: None,
        landing_height: f64::NAN,
    };
}

/// The 6-value timing vector of the authors' scheduler (controller-spec §1.2), all in s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaitTiming {
    /// [start, end] of the current stance, or of the most recent one in a flight.
    pub stance: [f64; 2],
    /// [liftoff, touchdown] of the left foot's current swing, or of its last one in left stance.
    /// Touchdown = liftoff + 2T_f + T_s with the durations known or predicted so far.
    pub left: [f64; 2],
    /// Same for the right foot.
    pub right: [f64; 2],
}

impl GaitTiming {
    /// `[stance_t0, stance_tf, left_t0, left_tf, right_t0, right_tf]`.
    #[must_use]
    pub fn as_array(&self) -> [f64; 6] {
        [self.stance[0], self.stance[1], self.left[0], self.left[1], self.right[0], self.right[1]]
    }

    /// [liftoff, touchdown] of `side`'s current or last swing.
    #[must_use]
    pub fn swing(&self, side: Side) -> [f64; 2] {
        match side {
            Side::Left => self.left,
            Side::Right => self.right,
        }
    }
}

/// α(t) of the projection window and the impact it refers to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImpactBlend {
    /// Blend α ∈ [0, 1] (see [`crate::alpha_at`]).
    pub alpha: f64,
    /// The nominal impact nearest to t: the start of the last or of the next stance (s).
    pub impact_time: f64,
    /// The foot that lands at `impact_time`: the projection's contact mode.
    pub side: Side,
}

/// Output of one [`Fsm::update`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FsmOutput {
    /// The time of this update (s).
    pub t: f64,
    /// Current mode.
    pub mode: Mode,
    /// Start time of the current mode (s).
    pub mode_start: f64,
    /// Nominal (or predicted) end of the current mode (s).
    pub mode_end: f64,
    /// t − `mode_start` (s, ≥ 0).
    pub time_in_mode: f64,
    /// `time_in_mode` / (`mode_end` − `mode_start`), in [0, 1].
    pub phase: f64,
    /// Stance and per-foot swing intervals.
    pub timing: GaitTiming,
    /// Time of the next nominal touchdown, i.e. of entering the next LS or RS (s).
    pub next_impact_time: f64,
    /// `next_impact_time` − t (s, > 0).
    pub time_to_impact: f64,
    /// The foot that lands at `next_impact_time`.
    pub next_impact_side: Side,
    /// Blend around the nearest nominal impact (last or next).
    pub blend: ImpactBlend,
    /// How long (s, ≥ 0) a late touchdown has held the current flight past its planned end
    /// (`touchdown.max_flight_extension`); 0 otherwise. The landing foot's swing then ends at
    /// `next_impact_time − overdue`, its planned touchdown.
    pub overdue: f64,
}

/// Time-based running gait clock, LS → LF → RS → RF (paper Table I timing; controller-spec §1.2).
///
/// * Fixed timing (default, the paper's): the mode is a pure function of t, computed from the
///   stride count and the offsets in the stride, never by accumulating steps, so it does not drift
///   over long runs and a jump in t is handled in O(1).
/// * Event-driven (any of `variable_timing`, `scheduled_durations`, `touchdown`): each mode's
///   duration is fixed on entering it: the nominal one (from [`GaitInput`] with
///   `scheduled_durations`), scaled by the SLIP prediction with `variable_timing`. With
///   `touchdown.end_flight_on_contact` a sensed touchdown of the landing foot ends the flight at
///   that update; with `touchdown.max_flight_extension` > 0 a touchdown not sensed by the planned
///   end holds the flight until contact or the bound. The projection's α then follows the
///   actual touchdown (the stance start) and the predicted next one.
/// * Variable timing (the authors' HEAD): on entering a stance,
///   T = T_s·clamp(z/L0, 1 ∓ 0.2); on entering a flight, the ballistic time to fall back to L0,
///   T = (ż + √(ż² − 2g(L0 − z)))/g clamped to T_f·[0.9, 1.1] (0.9·T_f if the discriminant is
///   ≤ 0). Switch times are sums of these durations.
///
/// No heap allocation anywhere (tested).
///
/// # Example
/// ```
/// use fsm::{Fsm, GaitInput, GaitSettings, Mode};
/// let mut clock = Fsm::new(GaitSettings::default())?;
/// let out = clock.update(0.35, &GaitInput::NONE)?;
/// assert_eq!(out.mode, Mode::LeftFlight);
/// assert!((out.time_to_impact - 0.05).abs() < 1e-12);
/// # Ok::<(), fsm::FsmError>(())
/// ```
#[derive(Clone, Debug)]
pub struct Fsm {
    settings: GaitSettings,
    last_t: f64,
    last: Option<FsmOutput>,
    /// Variable timing: current mode.
    mode: Mode,
    /// Variable timing: `starts[k]` = start of the mode k switches back (0 = current).
    starts: [f64; 4],
    /// Variable timing: duration of the current mode (s).
    duration: f64,
    /// Variable timing: [stance, flight] durations assumed for modes not yet entered (the last
    /// ones predicted).
    predicted: [f64; 2],
    /// Event-driven clock: the current mode's planned duration before any touchdown extension (s).
    planned: f64,
}

impl Fsm {
    /// A clock whose `settings.initial_mode` begins at `settings.start_time`.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] if `settings.validate()` fails.
    pub fn new(settings: GaitSettings) -> Result<Self, FsmError> {
        settings.validate()?;
        let mut fsm = Self {
            settings,
            last_t: f64::NEG_INFINITY,
            last: None,
            mode: settings.initial_mode,
            starts: [settings.start_time; 4],
            duration: settings.nominal_duration(settings.initial_mode),
            predicted: [settings.stance_duration, settings.flight_duration],
            planned: settings.nominal_duration(settings.initial_mode),
        };
        fsm.reset_schedule();
        Ok(fsm)
    }

    /// The settings in use.
    #[must_use]
    pub fn settings(&self) -> &GaitSettings {
        &self.settings
    }

    /// The last successful output, if any (to hold after an `Err`).
    #[must_use]
    pub fn last_output(&self) -> Option<&FsmOutput> {
        self.last.as_ref()
    }

    /// Restart the gait: `mode` begins at `t` (e.g. on a detected touchdown). Later updates must
    /// not be earlier than the last one.
    ///
    /// # Errors
    /// [`FsmError::NonFiniteTime`] or [`FsmError::TimeWentBackwards`]; the clock is unchanged.
    pub fn restart(&mut self, t: f64, mode: Mode) -> Result<(), FsmError> {
        self.check_time(t)?;
        self.settings.start_time = t;
        self.settings.initial_mode = mode;
        self.reset_schedule();
        Ok(())
    }

    /// Restart the gait like [`Fsm::restart`], with `input`'s scheduled durations (and SLIP
    /// prediction, if on) for the first mode, as if it had just been entered.
    ///
    /// # Errors
    /// As [`Fsm::restart`]; the clock is unchanged.
    pub fn restart_with(&mut self, t: f64, mode: Mode, input: &GaitInput) -> Result<(), FsmError> {
        self.restart(t, mode)?;
        if self.settings.event_driven() {
            self.duration = self.predict(mode, input);
            self.planned = self.duration;
            let nominal = [self.nominal(Mode::LeftStance, input), self.nominal(Mode::LeftFlight, input)];
            self.predicted = nominal;
            self.predicted[usize::from(!mode.is_stance())] = self.duration;
        }
        Ok(())
    }

    /// Advance the clock to `t` (s) and evaluate it. `input` is used only with variable timing,
    /// at the ticks where a new mode is entered. Calling again with the same `t` is allowed.
    ///
    /// # Errors
    /// [`FsmError::NonFiniteTime`], [`FsmError::TimeWentBackwards`] or [`FsmError::BeforeStart`];
    /// the clock is unchanged (hold [`Fsm::last_output`]).
    pub fn update(&mut self, t: f64, input: &GaitInput) -> Result<FsmOutput, FsmError> {
        self.check_time(t)?;
        if t < self.settings.start_time {
            return Err(FsmError::BeforeStart { t, start: self.settings.start_time });
        }
        self.last_t = t;
        let (mode, starts) = if self.settings.event_driven() { self.advance_variable(t, input) } else { self.fixed_schedule(t) };
        let mut out = self.output(t, mode, &starts);
        if self.settings.event_driven() && !mode.is_stance() {
            out.overdue = (t - (self.starts[0] + self.planned)).max(0.0);
        }
        self.last = Some(out);
        Ok(out)
    }

    fn check_time(&self, t: f64) -> Result<(), FsmError> {
        if !t.is_finite() {
            return Err(FsmError::NonFiniteTime);
        }
        if t < self.last_t {
            return Err(FsmError::TimeWentBackwards { t, last: self.last_t });
        }
        Ok(())
    }

    /// Variable-timing history from the settings: the initial mode at the start time, earlier
    /// modes extrapolated back with nominal durations.
    fn reset_schedule(&mut self) {
        let s = &self.settings;
        self.mode = s.initial_mode;
        self.duration = s.nominal_duration(s.initial_mode);
        self.planned = self.duration;
        self.predicted = [s.stance_duration, s.flight_duration];
        self.starts[0] = s.start_time;
        for k in 1..4 {
            self.starts[k] = self.starts[k - 1] - s.nominal_duration(s.initial_mode.advance(-(k as i64)));
        }
    }

    /// Offset (s) of the start of `mode` in a stride that begins with left stance.
    fn offset(&self, mode: Mode) -> f64 {
        let (ts, tf) = (self.settings.stance_duration, self.settings.flight_duration);
        match mode {
            Mode::LeftStance => 0.0,
            Mode::LeftFlight => ts,
            Mode::RightStance => ts + tf,
            Mode::RightFlight => 2.0 * ts + tf,
        }
    }

    /// Fixed timing: the current mode and the starts of the modes −3..=3 switches away, in closed
    /// form from t.
    fn fixed_schedule(&self, t: f64) -> (Mode, [f64; 7]) {
        let s = &self.settings;
        let period = s.stride_period();
        let m0 = self.offset(s.initial_mode);
        let u = (t - s.start_time) + m0;
        let k = ((u + SWITCH_TOLERANCE) / period).floor();
        let r = u - k * period;
        let mut c = 0usize;
        for (i, mode) in Mode::CYCLE.iter().enumerate().skip(1) {
            if self.offset(*mode) <= r + SWITCH_TOLERANCE {
                c = i;
            }
        }
        let mode = Mode::CYCLE[c];
        let mut starts = [0.0; 7];
        for (idx, start) in starts.iter_mut().enumerate() {
            let n = c as i64 + idx as i64 - 3;
            let stride = k + n.div_euclid(4) as f64;
            let slot = Mode::CYCLE[n.rem_euclid(4) as usize];
            *start = s.start_time + (stride * period + self.offset(slot) - m0);
        }
        (mode, starts)
    }

    /// Event-driven clock: replay the switches up to t, predicting each new mode's duration; a
    /// touchdown sensed in flight ends it at once, a late one extends it within the bound.
    fn advance_variable(&mut self, t: f64, input: &GaitInput) -> (Mode, [f64; 7]) {
        let td = self.settings.touchdown;
        let mut switches = 0;
        loop {
            if switches == MAX_SWITCHES_PER_UPDATE {
                // Time gap: restart the current mode now.
                self.starts[0] = t;
                break;
            }
            let end = self.starts[0] + self.duration;
            let flight = !self.mode.is_stance();
            let landed = input.contact.is_some_and(|c| c[self.mode.next_stance_side().index()]);
            let extending = flight && t + SWITCH_TOLERANCE >= self.starts[0] + self.planned;
            let early = flight && landed && (td.end_flight_on_contact || extending) && t - self.starts[0] >= td.min_flight;
            let switch_at = if early {
                t
            } else if t + SWITCH_TOLERANCE >= end {
                let limit = self.starts[0] + self.planned + td.max_flight_extension;
                if flight && input.contact.is_some() && !landed && td.max_flight_extension > 0.0 {
                    if t + SWITCH_TOLERANCE < limit {
                        // Late touchdown: hold the flight until contact or the bound.
                        self.duration = t - self.starts[0];
                        break;
                    }
                    limit
                } else {
                    end
                }
            } else {
                break;
            };
            self.starts = [switch_at, self.starts[0], self.starts[1], self.starts[2]];
            self.mode = self.mode.next();
            self.duration = self.predict(self.mode, input);
            self.planned = self.duration;
            self.predicted[usize::from(!self.mode.is_stance())] = self.duration;
            switches += 1;
            if early {
                break;
            }
        }
        let mut starts = [0.0; 7];
        for k in 0..4 {
            starts[3 - k] = self.starts[k];
        }
        starts[4] = self.starts[0] + self.duration;
        for j in 5..7 {
            let m = self.mode.advance(j as i64 - 4);
            starts[j] = starts[j - 1] + self.predicted[usize::from(!m.is_stance())];
        }
        (self.mode, starts)
    }

    /// Nominal duration (s) of `mode` entered now: the scheduled one if given, else the setting.
    fn nominal(&self, mode: Mode, input: &GaitInput) -> f64 {
        let s = &self.settings;
        let scheduled = if mode.is_stance() { input.stance_duration } else { input.flight_duration };
        if s.scheduled_durations && scheduled.is_finite() && scheduled > 0.0 { scheduled } else { s.nominal_duration(mode) }
    }

    /// Predicted duration (s) of `mode` entered now (controller-spec §1.2): a stance T_s·clamp(z/L0,
    /// 1 ± `stance_scale_limit`); a flight the ballistic time until the pelvis falls back to
    /// `input.landing_height` (else L0), clamped to T_f·[1 − `flight_shorten_limit`, 1 +
    /// `flight_scale_limit`].
    fn predict(&self, mode: Mode, input: &GaitInput) -> f64 {
        let s = &self.settings;
        let nominal = self.nominal(mode, input);
        if !s.variable_timing {
            return nominal;
        }
        let z = input.pelvis_height;
        let zd = input.pelvis_vertical_velocity;
        if mode.is_stance() {
            if !z.is_finite() {
                return nominal;
            }
            let a = s.stance_scale_limit;
            nominal * (z / s.rest_length).clamp(1.0 - a, 1.0 + a)
        } else {
            if !(z.is_finite() && zd.is_finite()) {
                return nominal;
            }
            let b = s.flight_scale_limit;
            let (lo, hi) = ((1.0 - s.flight_shorten_limit.unwrap_or(b)) * nominal, (1.0 + b) * nominal);
            let land = if input.landing_height.is_finite() { input.landing_height } else { s.rest_length };
            let disc = zd * zd - 2.0 * s.gravity * (land - z);
            if disc <= 0.0 { lo } else { ((zd + disc.sqrt()) / s.gravity).clamp(lo, hi) }
        }
    }

    /// Build the output from the mode and `starts[j + 3]` = start of the mode j switches away.
    fn output(&self, t: f64, mode: Mode, starts: &[f64; 7]) -> FsmOutput {
        let at = |j: i64| starts[(j + 3) as usize];
        let (mode_start, mode_end) = (at(0), at(1));
        let time_in_mode = (t - mode_start).max(0.0);
        let length = mode_end - mode_start;
        let phase = if length > 0.0 { (time_in_mode / length).clamp(0.0, 1.0) } else { 1.0 };
        let c = mode.cycle_index() as i64;
        let stance = if mode.is_stance() { [at(0), at(1)] } else { [at(-1), at(0)] };
        // Each foot's swing starts with the flight after its own stance (LF for left, RF for
        // right) and ends 3 switches later, when that foot's next stance begins.
        let swing = |flight: Mode| {
            let j = -(c - flight.cycle_index() as i64).rem_euclid(4);
            [at(j), at(j + 3)]
        };
        let timing = GaitTiming { stance, left: swing(Mode::LeftFlight), right: swing(Mode::RightFlight) };
        let next_j = if mode.is_stance() { 2 } else { 1 };
        let next_impact_time = at(next_j);
        let next_impact_side = mode.next_stance_side();
        let last_impact_time = if mode.is_stance() { at(0) } else { at(-1) };
        let blend_impact = if (t - last_impact_time).abs() <= (next_impact_time - t).abs() {
            (last_impact_time, mode.last_stance_side())
        } else {
            (next_impact_time, next_impact_side)
        };
        FsmOutput {
            t,
            mode,
            mode_start,
            mode_end,
            time_in_mode,
            phase,
            timing,
            next_impact_time,
            time_to_impact: next_impact_time - t,
            next_impact_side,
            blend: ImpactBlend {
                alpha: alpha_at(t, blend_impact.0, &self.settings.blend),
                impact_time: blend_impact.0,
                side: blend_impact.1,
            },
            overdue: 0.0,
        }
    }
}
