//! The controller's settings: one TOML file with a table per part (`config/controller.toml`).

use std::collections::BTreeMap;

use serde::Deserialize;

use crate::ControllerError;

/// Gains of one tracking objective, overriding the authors' defaults. Per-axis vectors of 3 (or
/// 1 for joint and distance objectives).
#[derive(Debug, Clone, Default, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObjectiveGains {
    /// Proportional gains per axis (1/s²).
    pub kp: Option<Vec<f64>>,
    /// Derivative gains per axis (1/s).
    pub kd: Option<Vec<f64>>,
    /// Weights per axis.
    pub w: Option<Vec<f64>>,
    /// Whether the objective's velocity error is projected (eq. 11).
    pub projected: Option<bool>,
}

/// Where the projection window is centred.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProjectionWindow {
    /// On the FSM's nominal touchdown (the paper).
    Nominal,
    /// On the touchdown detected from contact sensing, while it is within the window (else off).
    Detected,
}

/// Options of the composition itself.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompositionSettings {
    /// Swing-foot weight multiplier: linear from `[0]` to `[1]` over the swing (spec §1.3).
    /// Default [0.5, 4.0].
    pub swing_weight_ramp: [f64; 2],
    /// Swing-foot Kp/Kd multiplier: linear from `[0]` to `[1]` over 0.48 s since the last mode
    /// switch (spec §1.3). Default [0.5, 1.5].
    pub swing_gain_ramp: [f64; 2],
    /// Pelvis target relative to the stance toe: lateral offset (m), + to the left of a right
    /// stance foot. Default 0.1 (the authors').
    pub pelvis_lateral_offset: f64,
    /// Pelvis height (SLIP rest length) target relative to the stance toe (m). Default 0.85.
    pub rest_length: f64,
    /// Projection window source. Default `nominal`.
    pub projection_window: ProjectionWindow,
    /// Control period (s), used for the command filter and fallback decay. Default 0.001.
    pub dt: f64,
    /// Integral gain (1/s) on the (sagittal, lateral) speed error, added to the velocity command
    /// the Raibert footstep sees: v_des' = v_des + k_i ∫(v_des − v) dt. It closes the steady-state
    /// speed gap of the Raibert law (~20 % at 1 m/s without it); bounded during command ramps
    /// (`speed_integral_ramp_fraction`). Default [0, 0] (the paper has none).
    pub speed_integral_gain: [f64; 2],
    /// Bound of the integral's contribution (m/s). Default 1.0.
    pub speed_integral_limit: f64,
    /// While the command filter's rate limiter ramps, the integral's contribution is held within this fraction
    /// of the command (the Raibert law's steady gap is ~20 % of the speed). Default 0.1: with 1.0
    /// (no bound) or 0.25 the toe spun up to 12.8 rad/s at push-off after the 1 m/s ramp in MuJoCo,
    /// with 0.1 it stays at 6.7 (docs/experiments.md, "Speed integral during ramps").
    pub speed_integral_ramp_fraction: f64,
    /// Actuation-delay compensation τ (s): each tick's torque acts about τ after the state it is
    /// computed from (Agility's simulator delays it 3 ms), so the controller runs on the state
    /// predicted τ ahead, q ⊕ (v + ½ v̇ τ) τ and v + v̇ τ, with v̇ the previous tick's QP
    /// accelerations (zero after a tick without a usable QP). 0 = off. Default 0.
    pub delay_compensation: f64,
    /// Footstep depth adaptation (m/s): at each sensed touchdown of a foot, its footstep target's
    /// height offset (added to the schedule's `footstep_z`, m, negative = deeper) moves by
    /// −gain·e, e the touchdown's lateness (sensed contact − the clock's planned flight end, s)
    /// outside `footstep_adaptation_band`. An integral action on each foot's touchdown timing:
    /// a foot that lands late is aimed deeper, one that lands early higher, within
    /// `footstep_adaptation_limit`. 0 = off (no offset). Default 0.
    pub footstep_adaptation_gain: f64,
    /// Lateness band [early, late] (s) inside which the offset is held. Default [0, 0.012]: the
    /// estimator's touchdown detector senses a landing 8–14 ms late.
    pub footstep_adaptation_band: [f64; 2],
    /// Bounds [deepest, highest] (m) of the offset. Default [−0.02, 0].
    pub footstep_adaptation_limit: [f64; 2],
    /// The most one touchdown moves the offset (m), so that a single stumble does not re-aim every
    /// step after it. Default 0.002.
    pub footstep_adaptation_max_step: f64,
    /// e is the mean lateness of the foot's last this many touchdowns (1 to
    /// [`MAX_ADAPTATION_AVERAGE`]). On the estimate, each foot's landings alternate late and on
    /// time from stride to stride (lag-1 autocorrelation −0.2 to −0.8 at 2.5 m/s on both models);
    /// with 1 the offset answers each late one. Default 1.
    pub footstep_adaptation_average: usize,
    /// Longest wait (s) for the stance foot's sensed contact at the start of its stance. The
    /// clock may start a stance before the foot is down (a late landing); until the foot's
    /// contact is sensed, or this long into the stance, the QP keeps that foot as a swing foot
    /// (the flight's objectives and no contact forces; the foot goes on down its swing spline
    /// past the touchdown, `references.swing.max_overdue_descent`) while the clock runs on.
    /// Without it the QP holds the airborne foot as a contact and its toe turns the sole
    /// tip-down, so the foot lands on one end and slaps flat. Needs sensed contacts (the
    /// harness's, or the estimator's); 0 = off. Default 0.
    pub stance_contact_wait: f64,
    /// [start fraction, duration (s)]: the stance toe motor's torque bound starts each stance
    /// at this fraction of its limit and rises linearly to the whole of it over the duration
    /// (the clock's time in the stance). The QP holds the landing foot as flat on the ground; one
    /// that lands on its heel or its tip is turned flat by the toe torque that assumption asks
    /// for, in a few ms. [1, 0] = off. Default [1, 0].
    pub stance_toe_torque_ramp: [f64; 2],
    /// Swing toe lead adaptation (per touchdown): each foot's swing-toe target offset (rad, added
    /// to the level-sole target while the foot swings) moves by gain·e at each landing, e the
    /// sole's tilt (rad, + = tip down: level-sole target − toe angle) on the first tick of the
    /// stance with the foot's contact sensed (the clock's stance start without sensed contacts).
    /// An integral action on the sole's tilt at landing, which the swing toe's tracking lag and
    /// the late landings set differently on each model, within ±`toe_adaptation_limit`.
    /// 0 = off. Default 0.
    pub toe_adaptation_gain: f64,
    /// Bound (rad, > 0) on the toe offset of `toe_adaptation_gain`. Default 0.1.
    pub toe_adaptation_limit: f64,
    /// Kinematic touchdown (m, [0, 0.05]): in a flight, the gait clock counts the landing foot
    /// as down once its lower contact point is within this height of the ground (the last
    /// stance foot's lower contact point), as well as when its contact is sensed. The
    /// estimator's spring-deflection flag comes 3–8 ms after the contact; the kinematics see it
    /// as the foot arrives. Only with sensed contacts (`gait.touchdown` rules); 0 = off.
    /// Default 0.
    pub touchdown_height: f64,
}

/// The most touchdowns `footstep_adaptation_average` can span.
pub const MAX_ADAPTATION_AVERAGE: usize = 8;

impl Default for CompositionSettings {
    fn default() -> Self {
        CompositionSettings {
            swing_weight_ramp: [0.5, 4.0],
            swing_gain_ramp: [0.5, 1.5],
            pelvis_lateral_offset: 0.1,
            rest_length: 0.85,
            projection_window: ProjectionWindow::Nominal,
            dt: 1e-3,
            speed_integral_gain: [0.0, 0.0],
            speed_integral_limit: 1.0,
            speed_integral_ramp_fraction: 0.1,
            delay_compensation: 0.0,
            footstep_adaptation_gain: 0.0,
            footstep_adaptation_band: [0.0, 0.012],
            footstep_adaptation_limit: [-0.02, 0.0],
            footstep_adaptation_max_step: 0.002,
            footstep_adaptation_average: 1,
            stance_contact_wait: 0.0,
            stance_toe_torque_ramp: [1.0, 0.0],
            toe_adaptation_gain: 0.0,
            toe_adaptation_limit: 0.1,
            touchdown_height: 0.0,
        }
    }
}

/// Standing: where the pelvis is held over the feet.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StandSettings {
    /// Pelvis-origin height above the toe origins while standing (m). Default 0.90 (the `stand`
    /// keyframe's 0.946 m pelvis over 0.044 m toe origins is 0.902).
    pub height: f64,
    /// Pelvis-origin target ahead of the toe origins' midpoint (m, yaw frame). Default 0.03: the
    /// `stand` keyframe's 0.032 m, which puts the centre of mass over the middle of the feet.
    pub x_offset: f64,
    /// Lateral distance between the toe origins when a stop sets the feet down (m). Default 0.26
    /// (the `stand` keyframe's 0.261).
    pub width: f64,
    /// Start running at the first tick (the gait from t = 0, no standing): for experiments that
    /// predate standing. Default false.
    pub start_running: bool,
}

impl Default for StandSettings {
    fn default() -> Self {
        StandSettings { height: 0.90, x_offset: 0.03, width: 0.26, start_running: false }
    }
}

/// Every setting of the running controller.
#[derive(Debug, Clone, PartialEq, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerSettings {
    /// The gait clock.
    pub gait: fsm::GaitSettings,
    /// Footsteps, swing, SLIP, heading, command filter.
    pub references: fsm::ReferenceSettings,
    /// The QP.
    pub osc: osc::OscSettings,
    /// Gain overrides keyed by objective name (see `osc::cassie_objectives`).
    pub objectives: BTreeMap<String, ObjectiveGains>,
    /// The composition.
    pub controller: CompositionSettings,
    /// Standing, starting and stopping.
    pub sequence: fsm::SequenceSettings,
    /// Standing.
    pub stand: StandSettings,
    /// The speed-scheduled gait (`[[gait_schedule]]` rows, increasing speed). Empty: the fixed
    /// `[gait]` durations, `[references.raibert]` gains, `controller.rest_length` and
    /// `[references.swing]` height at every speed.
    pub gait_schedule: Vec<fsm::GaitPoint>,
}

impl ControllerSettings {
    /// Parses and validates a TOML text; missing tables and fields take their defaults.
    pub fn from_toml_str(text: &str) -> Result<ControllerSettings, ControllerError> {
        let s: ControllerSettings = toml::from_str(text).map_err(|e| ControllerError::Parse(e.to_string()))?;
        s.validate()?;
        Ok(s)
    }

    /// Reads and validates a TOML file.
    pub fn from_file(path: &std::path::Path) -> Result<ControllerSettings, ControllerError> {
        let text = std::fs::read_to_string(path).map_err(|e| ControllerError::Io(format!("{}: {e}", path.display())))?;
        ControllerSettings::from_toml_str(&text)
    }

    /// Checks every part.
    pub fn validate(&self) -> Result<(), ControllerError> {
        self.gait.validate().map_err(|e| ControllerError::Setting(format!("gait: {e}")))?;
        self.references.validate().map_err(|e| ControllerError::Setting(format!("references: {e}")))?;
        self.osc.validate().map_err(|e| ControllerError::Setting(format!("osc: {e}")))?;
        self.sequence.validate().map_err(|e| ControllerError::Setting(format!("sequence: {e}")))?;
        if !self.gait_schedule.is_empty() {
            fsm::GaitSchedule::new(&self.gait_schedule).map_err(|e| ControllerError::Setting(e.to_string()))?;
        }
        let st = &self.stand;
        if !(st.height.is_finite() && st.height > 0.5 && st.height < 1.1) {
            return Err(ControllerError::Setting("stand.height must be in (0.5, 1.1) m".into()));
        }
        if !(st.width.is_finite() && st.width > 0.1 && st.width < 0.5) {
            return Err(ControllerError::Setting("stand.width must be in (0.1, 0.5) m".into()));
        }
        if !(st.x_offset.is_finite() && st.x_offset.abs() < 0.2) {
            return Err(ControllerError::Setting("stand.x_offset must be within ±0.2 m".into()));
        }
        let c = &self.controller;
        let finite = |x: f64| x.is_finite();
        if !(c.swing_weight_ramp.iter().chain(c.swing_gain_ramp.iter()).all(|x| finite(*x) && *x >= 0.0)) {
            return Err(ControllerError::Setting("controller.swing_*_ramp must be finite and >= 0".into()));
        }
        if !(finite(c.dt) && c.dt > 0.0 && c.dt <= 0.01) {
            return Err(ControllerError::Setting("controller.dt must be in (0, 0.01] s".into()));
        }
        if !(finite(c.rest_length) && c.rest_length > 0.3 && c.rest_length < 1.5) {
            return Err(ControllerError::Setting("controller.rest_length must be in (0.3, 1.5) m".into()));
        }
        if !(c.speed_integral_gain.iter().all(|x| finite(*x) && *x >= 0.0)
            && finite(c.speed_integral_limit)
            && c.speed_integral_limit >= 0.0
            && finite(c.speed_integral_ramp_fraction)
            && c.speed_integral_ramp_fraction >= 0.0)
        {
            return Err(ControllerError::Setting("controller.speed_integral_* must be finite and >= 0".into()));
        }
        if !(finite(c.delay_compensation) && (0.0..=0.02).contains(&c.delay_compensation)) {
            return Err(ControllerError::Setting(format!(
                "controller.delay_compensation must be in [0, 0.02] s, got {}",
                c.delay_compensation
            )));
        }
        if !(finite(c.footstep_adaptation_gain) && (0.0..=1.0).contains(&c.footstep_adaptation_gain)) {
            return Err(ControllerError::Setting(format!(
                "controller.footstep_adaptation_gain must be in [0, 1] m/s, got {}",
                c.footstep_adaptation_gain
            )));
        }
        if !(finite(c.stance_contact_wait) && (0.0..=0.1).contains(&c.stance_contact_wait)) {
            return Err(ControllerError::Setting(format!(
                "controller.stance_contact_wait must be in [0, 0.1] s, got {}",
                c.stance_contact_wait
            )));
        }
        let [from, over] = c.stance_toe_torque_ramp;
        if !(finite(from) && finite(over) && (0.0..=1.0).contains(&from) && (0.0..=0.2).contains(&over)) {
            return Err(ControllerError::Setting(format!(
                "controller.stance_toe_torque_ramp must be [fraction in [0, 1], duration in [0, 0.2] s], got [{from}, {over}]"
            )));
        }
        if !(finite(c.toe_adaptation_gain) && (0.0..=1.0).contains(&c.toe_adaptation_gain)) {
            return Err(ControllerError::Setting(format!(
                "controller.toe_adaptation_gain must be in [0, 1], got {}",
                c.toe_adaptation_gain
            )));
        }
        if !(finite(c.toe_adaptation_limit) && c.toe_adaptation_limit > 0.0 && c.toe_adaptation_limit <= 0.3) {
            return Err(ControllerError::Setting(format!(
                "controller.toe_adaptation_limit must be in (0, 0.3] rad, got {}",
                c.toe_adaptation_limit
            )));
        }
        if !(finite(c.touchdown_height) && (0.0..=0.05).contains(&c.touchdown_height)) {
            return Err(ControllerError::Setting(format!(
                "controller.touchdown_height must be in [0, 0.05] m, got {}",
                c.touchdown_height
            )));
        }
        let [early, late] = c.footstep_adaptation_band;
        if !(finite(early) && finite(late) && early <= late && early.abs() <= 0.1 && late.abs() <= 0.1) {
            return Err(ControllerError::Setting(format!(
                "controller.footstep_adaptation_band must be [early, late] with early <= late, within ±0.1 s, got [{early}, {late}]"
            )));
        }
        let [deepest, highest] = c.footstep_adaptation_limit;
        if !(finite(deepest) && finite(highest) && deepest <= highest && deepest >= -0.1 && highest <= 0.1) {
            return Err(ControllerError::Setting(format!(
                "controller.footstep_adaptation_limit must be [deepest, highest] with deepest <= highest, within ±0.1 m, got [{deepest}, {highest}]"
            )));
        }
        if !(1..=MAX_ADAPTATION_AVERAGE).contains(&c.footstep_adaptation_average) {
            return Err(ControllerError::Setting(format!(
                "controller.footstep_adaptation_average must be 1 to {MAX_ADAPTATION_AVERAGE} touchdowns, got {}",
                c.footstep_adaptation_average
            )));
        }
        if !(finite(c.footstep_adaptation_max_step) && c.footstep_adaptation_max_step > 0.0 && c.footstep_adaptation_max_step <= 0.05) {
            return Err(ControllerError::Setting(format!(
                "controller.footstep_adaptation_max_step must be in (0, 0.05] m, got {}",
                c.footstep_adaptation_max_step
            )));
        }
        if !finite(c.pelvis_lateral_offset) {
            return Err(ControllerError::Setting("controller.pelvis_lateral_offset must be finite".into()));
        }
        for (name, g) in &self.objectives {
            for v in [&g.kp, &g.kd, &g.w].into_iter().flatten() {
                if v.is_empty() || v.len() > 3 || v.iter().any(|x| !x.is_finite() || *x < 0.0) {
                    return Err(ControllerError::Setting(format!("objectives.{name}: gains need 1–3 finite values >= 0")));
                }
            }
        }
        Ok(())
    }
}
