//! Plain-data settings of the gait clock ([`GaitSettings`]) and of the whole crate
//! ([`FsmSettings`] = gait + references), loadable from TOML through `serde`.
//!
//! Defaults are the paper's values (Yang & Posa, Table I); the authors' code values are
//! options (`GaitSettings::authors`, `RaibertSettings::authors`). As in the estimator crate, no
//! builder derive is used (only `serde` may be added): public fields, `Default`, struct-update
//! syntax and `validate()`.

use serde::Deserialize;

use crate::Mode;
use crate::error::{FsmError, finite, non_negative, positive};
use crate::references::ReferenceSettings;

/// Shape of the impact blend α(t) (controller-spec §3).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BlendShape {
    /// The authors' code: before t_i α = σ((t − t_i + w)/τ), after σ((t_i − t + w)/τ), zero for
    /// |t − t_i| ≥ 1.5w. Default.
    #[default]
    Sigmoid,
    /// The paper's exponential: α = 1 − exp(−(w − |t − t_i|)/τ) for |t − t_i| < w, else 0
    /// (continuous, 0 at ±w, 1 − e^{−w/τ} at t_i).
    Exponential,
}

/// Settings of the impact blend α(t) of the projection window.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BlendSettings {
    /// Shape. Default [`BlendShape::Sigmoid`].
    pub shape: BlendShape,
    /// Half-width w of the projection window (s). Default 0.05 (paper Table I;
    /// `impact_threshold`).
    pub window: f64,
    /// Time constant τ of the blend edges (s). Default 0.005 (`impact_tau`).
    pub tau: f64,
}

impl Default for BlendSettings {
    fn default() -> Self {
        Self { shape: BlendShape::Sigmoid, window: 0.05, tau: 0.005 }
    }
}

impl BlendSettings {
    /// Check ranges: `window` and `tau` finite and > 0.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FsmError> {
        positive(self.window, "blend.window")?;
        positive(self.tau, "blend.tau")
    }
}

/// How sensed touchdowns move the event-driven clock's flight ends (all off: the paper's clock).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TouchdownSettings {
    /// A touchdown of the landing foot sensed in flight ends the flight at that update (the
    /// stance starts then). Default false.
    pub end_flight_on_contact: bool,
    /// A touchdown not sensed by the planned end of a flight holds the flight up to this long
    /// past it (s); 0 switches on time. Default 0.
    pub max_flight_extension: f64,
    /// Sensed contact ends a flight only after it has lasted this long (s): debounces the
    /// liftoff. Default 0.
    pub min_flight: f64,
}

impl Default for TouchdownSettings {
    fn default() -> Self {
        Self { end_flight_on_contact: false, max_flight_extension: 0.0, min_flight: 0.0 }
    }
}

impl TouchdownSettings {
    /// Whether any rule is on.
    #[must_use]
    pub fn any(&self) -> bool {
        self.end_flight_on_contact || self.max_flight_extension > 0.0
    }

    /// Check: the times finite and ≥ 0, the extension ≤ 0.2 s.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FsmError> {
        non_negative(self.max_flight_extension, "touchdown.max_flight_extension")?;
        non_negative(self.min_flight, "touchdown.min_flight")?;
        if self.max_flight_extension > 0.2 {
            return Err(FsmError::InvalidSetting { field: "touchdown.max_flight_extension", reason: "must be <= 0.2 s" });
        }
        Ok(())
    }
}

/// Settings of the gait clock [`crate::Fsm`].
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GaitSettings {
    /// Nominal stance duration T_s (s). Default 0.30 (paper Table I and the authors' code).
    pub stance_duration: f64,
    /// Nominal flight duration T_f (s). Default 0.10 (paper Table I; the authors' code uses 0.09,
    /// see [`GaitSettings::authors`]).
    pub flight_duration: f64,
    /// Mode entered at [`GaitSettings::start_time`]. Default [`Mode::LeftStance`].
    pub initial_mode: Mode,
    /// Time at which `initial_mode` begins (s, controller clock). Default 0.
    pub start_time: f64,
    /// Predict each stance/flight duration from the SLIP state on entering it (the authors'
    /// HEAD, controller-spec §1.2) instead of the paper's purely time-based clock. Default false.
    pub variable_timing: bool,
    /// SLIP rest length L0 used by the variable-timing predictions (m). Default 0.85.
    pub rest_length: f64,
    /// Variable timing: T_stance = T_s·clamp(z/L0, 1 − this, 1 + this). Default 0.2 (±20 %).
    pub stance_scale_limit: f64,
    /// Variable timing: T_flight ∈ T_f·[1 − this, 1 + this]. Default 0.1 (±10 %).
    pub flight_scale_limit: f64,
    /// Variable timing: the largest shortening of a flight, replacing `flight_scale_limit`'s
    /// lower side (T_flight ≥ T_f·(1 − this)); 0 lets the prediction only lengthen a flight
    /// (an early touchdown is left to `touchdown.end_flight_on_contact`). None: `flight_scale_limit`.
    pub flight_shorten_limit: Option<f64>,
    /// Gravity magnitude for the ballistic flight prediction (m/s²). Default 9.81.
    pub gravity: f64,
    /// Take each mode's nominal duration from [`crate::GaitInput`] (the controller's speed
    /// schedule and start ramp) instead of the two fixed ones. Default false.
    pub scheduled_durations: bool,
    /// Touchdown-timing rules. Default: off.
    pub touchdown: TouchdownSettings,
    /// Impact blend α(t).
    pub blend: BlendSettings,
}

impl Default for GaitSettings {
    fn default() -> Self {
        Self {
            stance_duration: 0.30,
            flight_duration: 0.10,
            initial_mode: Mode::LeftStance,
            start_time: 0.0,
            variable_timing: false,
            rest_length: 0.85,
            stance_scale_limit: 0.2,
            flight_scale_limit: 0.1,
            flight_shorten_limit: None,
            gravity: 9.81,
            scheduled_durations: false,
            touchdown: TouchdownSettings::default(),
            blend: BlendSettings::default(),
        }
    }
}

impl GaitSettings {
    /// The authors' code (DAIRLab HEAD): stance 0.30 s, flight 0.09 s, SLIP-predicted durations.
    /// Everything else as [`GaitSettings::default`].
    #[must_use]
    pub fn authors() -> Self {
        Self { flight_duration: 0.09, variable_timing: true, ..Self::default() }
    }

    /// Whether the clock is event-driven (durations fixed on entering each mode) rather than the
    /// paper's closed-form function of time.
    #[must_use]
    pub fn event_driven(&self) -> bool {
        self.variable_timing || self.scheduled_durations || self.touchdown.any()
    }

    /// Nominal stride period 2(T_s + T_f) (s).
    #[must_use]
    pub fn stride_period(&self) -> f64 {
        2.0 * (self.stance_duration + self.flight_duration)
    }

    /// Nominal duration of `mode` (s).
    #[must_use]
    pub fn nominal_duration(&self, mode: Mode) -> f64 {
        if mode.is_stance() { self.stance_duration } else { self.flight_duration }
    }

    /// Check ranges: durations, rest length, gravity > 0; start time finite; scale limits in
    /// [0, 1); blend settings valid.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FsmError> {
        positive(self.stance_duration, "stance_duration")?;
        positive(self.flight_duration, "flight_duration")?;
        finite(self.start_time, "start_time")?;
        positive(self.rest_length, "rest_length")?;
        positive(self.gravity, "gravity")?;
        let shorten = self.flight_shorten_limit.unwrap_or(self.flight_scale_limit);
        for (v, field) in [
            (self.stance_scale_limit, "stance_scale_limit"),
            (self.flight_scale_limit, "flight_scale_limit"),
            (shorten, "flight_shorten_limit"),
        ] {
            if !(v.is_finite() && (0.0..1.0).contains(&v)) {
                return Err(FsmError::InvalidSetting { field, reason: "must be in [0, 1)" });
            }
        }
        self.touchdown.validate()?;
        self.blend.validate()
    }
}

/// All settings of this crate: one `[gait]` and one `[references]` table in the robot's config
/// file.
#[derive(Clone, Copy, Debug, PartialEq, Default, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FsmSettings {
    /// The gait clock.
    pub gait: GaitSettings,
    /// The reference generators.
    pub references: ReferenceSettings,
}

impl FsmSettings {
    /// Validate both parts.
    ///
    /// # Errors
    /// [`FsmError::InvalidSetting`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FsmError> {
        self.gait.validate()?;
        self.references.validate()
    }
}
