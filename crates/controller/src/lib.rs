//! Cassie's running controller (Yang & Posa): each 1 ms tick, the gait clock and reference
//! generators of [`fsm`] produce the modes, the projection blend α and every objective's target,
//! and [`osc`] turns them into motor torques through one QP with the impact-invariant projection.
//!
//! Data flow: state (true or estimated) → [`fsm::Fsm`] (mode, timing, α) → references (SLIP
//! pelvis target, Raibert footstep and swing spline, heading, toes, hip yaw) → [`osc::Osc`] →
//! torques. Everything is allocated in [`Controller::new`]; [`Controller::step`] never allocates
//! (besides the one allocation per solve inside Clarabel's timers, see `docs/benchmarks.md`).
#![warn(missing_docs)]

mod log;
mod record;
mod settings;

use dynamics::{Cassie, Data, forward_kinematics_vel, point_position};
use fsm::{Command, CommandFilter, Fsm, GaitInput, HeadingReference, Mode, Side, SwingTrajectory, alpha_at, raibert_footstep, toe_target};
use nalgebra::{Matrix3, UnitQuaternion, Vector2, Vector3};
use osc::cassie_objectives::{index, running_objectives};
use osc::{Osc, OscInput, QpStatus, Reference, Stance};
use thiserror::Error;

pub use log::OBJECTIVE_NAMES;
pub use record::{ObjectiveRecord, TickRecord};
pub use settings::{CompositionSettings, ControllerSettings, ObjectiveGains, ProjectionWindow};

/// The shipped default settings (`config/controller.toml`).
pub const DEFAULT_SETTINGS: &str = include_str!("../../../config/controller.toml");

/// Set-up errors of the controller. Per-tick problems are statuses, never errors.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ControllerError {
    /// The settings text is not valid TOML for these settings.
    #[error("settings parse error: {0}")]
    Parse(String),
    /// A settings file could not be read.
    #[error("cannot read settings: {0}")]
    Io(String),
    /// A setting is out of range.
    #[error("invalid setting: {0}")]
    Setting(String),
    /// The OSC could not be set up.
    #[error("osc: {0}")]
    Osc(#[from] osc::OscError),
    /// The gait clock could not be set up.
    #[error("fsm: {0}")]
    Fsm(String),
}

/// What one tick did, besides the torques.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepInfo {
    /// Gait mode.
    pub mode: Mode,
    /// Projection blend α used.
    pub alpha: f64,
    /// QP outcome.
    pub status: QpStatus,
    /// Which command was sent.
    pub command: osc::Command,
    /// QP iterations (summed over solver calls).
    pub iterations: u32,
    /// How the QP was solved (constraint screening).
    pub qp_path: osc::SolvePath,
    /// Why the velocity command of this tick was refused (`None`: accepted). A refused command
    /// is not used: the gait goes on toward the last accepted one.
    pub command_rejection: Option<fsm::CommandRejection>,
}

/// The running controller. See the crate docs.
pub struct Controller {
    cassie: Cassie,
    data: Data,
    settings: ControllerSettings,
    fsm: Fsm,
    filter: CommandFilter,
    heading: HeadingReference,
    osc: Osc,
    references: Vec<Reference>,
    /// Foot minus pelvis in the yaw frame, latched during each foot's own stance.
    liftoff: [Vector3<f64>; 2],
    latched: [bool; 2],
    t_start: Option<f64>,
    t_last: f64,
    contact_last: [bool; 2],
    touchdown_detected: [f64; 2],
    /// Integral of the (sagittal, lateral) speed error in the yaw frame, times the gain (m/s).
    speed_correction: Vector2<f64>,
    record: TickRecord,
}

/// The FSM mode as the objectives' mode-mask index (and the record's `mode`): 0 LS, 1 LF, 2 RS, 3 RF.
pub(crate) fn mode_index(mode: Mode) -> usize {
    match mode {
        Mode::LeftStance => 0,
        Mode::LeftFlight => 1,
        Mode::RightStance => 2,
        Mode::RightFlight => 3,
    }
}

fn ramp(r: [f64; 2], s: f64) -> f64 {
    let s = if s.is_finite() { s.clamp(0.0, 1.0) } else { 0.0 };
    r[0] + (r[1] - r[0]) * s
}

fn apply_gains(obj: &mut osc::TrackingObjective, g: &ObjectiveGains) {
    let set = |dst: &mut Vector3<f64>, src: &Option<Vec<f64>>| {
        if let Some(v) = src {
            for (k, x) in v.iter().enumerate().take(3) {
                dst[k] = *x;
            }
        }
    };
    set(&mut obj.kp, &g.kp);
    set(&mut obj.kd, &g.kd);
    set(&mut obj.w, &g.w);
    if let Some(p) = g.projected {
        obj.projected = p;
    }
}

impl Controller {
    /// Builds the controller for `cassie` with `settings` (validated).
    pub fn new(cassie: Cassie, settings: ControllerSettings) -> Result<Controller, ControllerError> {
        settings.validate()?;
        let mut objectives = running_objectives(&cassie)?;
        for (name, g) in &settings.objectives {
            let obj = objectives
                .iter_mut()
                .find(|o| &o.name == name)
                .ok_or_else(|| ControllerError::Setting(format!("objectives.{name}: no such objective")))?;
            apply_gains(obj, g);
        }
        let osc = Osc::new(&cassie, settings.osc.clone(), objectives)?;
        let fsm = Fsm::new(settings.gait).map_err(|e| ControllerError::Fsm(e.to_string()))?;
        let filter = CommandFilter::new(settings.references.command).map_err(|e| ControllerError::Fsm(e.to_string()))?;
        let heading = HeadingReference::new(settings.references.heading).map_err(|e| ControllerError::Fsm(e.to_string()))?;
        let data = Data::new(&cassie.model);
        Ok(Controller {
            cassie,
            data,
            settings,
            fsm,
            filter,
            heading,
            osc,
            references: vec![Reference::default(); index::COUNT],
            liftoff: [Vector3::new(0.0, 0.12, -0.85), Vector3::new(0.0, -0.12, -0.85)],
            latched: [false; 2],
            t_start: None,
            t_last: 0.0,
            contact_last: [true; 2],
            touchdown_detected: [f64::NEG_INFINITY; 2],
            speed_correction: Vector2::zeros(),
            record: TickRecord::default(),
        })
    }

    /// The shipped model with the shipped settings.
    pub fn shipped() -> Result<Controller, ControllerError> {
        let cassie = Cassie::shipped().map_err(|e| ControllerError::Setting(format!("model: {e}")))?;
        Controller::new(cassie, ControllerSettings::from_toml_str(DEFAULT_SETTINGS)?)
    }

    /// The model.
    pub fn cassie(&self) -> &Cassie {
        &self.cassie
    }
    /// The settings.
    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }
    /// The OSC (objectives, reports, last solution).
    pub fn osc(&self) -> &Osc {
        &self.osc
    }
    /// The references of the last tick, in `osc::cassie_objectives::index` order (with the
    /// record's q, v, mode, α and impact foot they are the last OSC input).
    pub fn references(&self) -> &[Reference] {
        &self.references
    }
    /// Everything about the last tick, for logs.
    pub fn record(&self) -> &TickRecord {
        &self.record
    }

    /// One control tick at time `t` (s) with state (q, v) and command (vx, vy forward/left in the
    /// yaw frame, m/s; yaw rate, rad/s). `contacts`, if given, are the sensed foot contacts
    /// [left, right] (used by the `detected` projection window). Returns joint-side motor torques
    /// (N·m, motor order: left roll, yaw, pitch, knee, toe, then right), always within the limits.
    pub fn step(&mut self, t: f64, q: &[f64], v: &[f64], command: Command, contacts: Option<[bool; 2]>) -> ([f64; 10], StepInfo) {
        let t0 = *self.t_start.get_or_insert(t);
        let dt = if self.record.t > 0.0 || t > t0 { (t - self.t_last).clamp(0.0, 0.01) } else { self.settings.controller.dt };
        self.t_last = t;
        let tf = t - t0;
        let ok = self.prepare(tf, dt, q, v, &command, contacts);
        let (mode, alpha, impact_foot) = ok.unwrap_or((Mode::LeftStance, 0.0, None));
        let stance = match mode {
            Mode::LeftStance => Stance::Left,
            Mode::RightStance => Stance::Right,
            _ => Stance::Flight,
        };
        let input = OscInput {
            q,
            v,
            mode: mode_index(mode),
            stance,
            references: &self.references,
            alpha: if ok.is_some() { alpha } else { 0.0 },
            impact_foot,
            dt: self.settings.controller.dt,
        };
        let started = std::time::Instant::now();
        let out = self.osc.update(&self.cassie, &mut self.data, &input);
        let solve_time = started.elapsed().as_secs_f64();
        let status = if ok.is_some() { out.status } else { QpStatus::NanInput };
        let mut u = [0.0; 10];
        u.copy_from_slice(out.u.as_slice());
        let qp_path = self.osc.solve_path(stance);
        let info = StepInfo {
            mode,
            alpha,
            status,
            command: out.command,
            iterations: out.iterations,
            qp_path,
            command_rejection: self.filter.rejection(),
        };
        self.record.fill(t, q, v, &self.filter.output(), &info, impact_foot, &u, solve_time, &self.osc, &self.references);
        (u, info)
    }

    /// Gait clock and references for this tick; `None` if the state is unusable (the OSC then
    /// reports NaN input and falls back).
    fn prepare(
        &mut self,
        t: f64,
        dt: f64,
        q: &[f64],
        v: &[f64],
        command: &Command,
        contacts: Option<[bool; 2]>,
    ) -> Option<(Mode, f64, Option<usize>)> {
        let model = &self.cassie.model;
        forward_kinematics_vel(model, &mut self.data, q, v).ok()?;
        let cmd = self.filter.update(dt.max(1e-6), command).ok()?;
        let r_pelvis = self.data.body_rotation[0];
        let p_pelvis = self.data.body_position[0];
        let quat = UnitQuaternion::from_matrix(&r_pelvis);
        let yaw = fsm::yaw_of(&quat);
        let yaw_r = *nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw).matrix();
        let yaw_t: Matrix3<f64> = yaw_r.transpose();
        let feet = [
            point_position(&self.data, self.cassie.toe_bodies[0], &Vector3::zeros()),
            point_position(&self.data, self.cassie.toe_bodies[1], &Vector3::zeros()),
        ];
        let mode_now = self.fsm.last_output().map_or(self.settings.gait.initial_mode, |o| o.mode);
        let stance_side = mode_now.stance_side().unwrap_or(mode_now.last_stance_side());
        let c = &self.cassie.contacts[stance_side.index()];
        let ground = 0.5 * (point_position(&self.data, c[0].body, &c[0].point).z + point_position(&self.data, c[1].body, &c[1].point).z);
        let gait_in = GaitInput { pelvis_height: p_pelvis.z - ground, pelvis_vertical_velocity: v[2], contact: contacts, ..GaitInput::NONE };
        let out = self.fsm.update(t, &gait_in).ok()?;

        // Latch each foot's position relative to the pelvis during its own stance.
        for side in [Side::Left, Side::Right] {
            let k = side.index();
            if out.mode.in_contact(side) || !self.latched[k] {
                self.liftoff[k] = yaw_t * (feet[k] - p_pelvis);
                self.latched[k] = true;
            }
        }
        let refs = &mut self.references;
        for r in refs.iter_mut() {
            *r = Reference::default();
        }
        let comp = &self.settings.controller;
        // SLIP-inspired pelvis target relative to the stance toe (eq. 13 with a constant L).
        refs[index::PELVIS_LEFT_STANCE].y = Vector3::new(0.0, -comp.pelvis_lateral_offset, comp.rest_length);
        refs[index::PELVIS_RIGHT_STANCE].y = Vector3::new(0.0, comp.pelvis_lateral_offset, comp.rest_length);
        // Heading: roll and pitch level, yaw turning at the commanded rate.
        let heading = self.heading.target(&quat, cmd.yaw_rate).ok()?;
        refs[index::PELVIS_ROTATION].orientation = heading.orientation;
        refs[index::PELVIS_ROTATION].ydot = heading.angular_velocity;
        // Swing feet: Raibert footstep (eq. 15) and a 3-knot spline from the liftoff position.
        let v_world = Vector2::new(v[0], v[1]);
        let v_yaw = Vector2::new(yaw_t[(0, 0)] * v[0] + yaw_t[(0, 1)] * v[1], yaw_t[(1, 0)] * v[0] + yaw_t[(1, 1)] * v[1]);
        let k_i = comp.speed_integral_gain;
        let lim = comp.speed_integral_limit;
        let cmd_v = Vector2::new(cmd.vx, cmd.vy);
        let ramping = self.filter.ramping();
        for a in 0..2 {
            // Anti-windup: while the filtered command ramps, the lag behind it is no steady error;
            // integrated without a bound it overshot the speed at the ramp's end (toe spin-up at
            // push-off). During ramps the correction is held within a fraction of the command.
            let err = cmd_v[a] - v_yaw[a];
            let bound = if ramping[a] { (comp.speed_integral_ramp_fraction * cmd_v[a].abs()).min(lim) } else { lim };
            self.speed_correction[a] = (self.speed_correction[a] + k_i[a] * err * dt).clamp(-bound, bound);
        }
        let v_des = Vector2::new(cmd.vx, cmd.vy) + self.speed_correction;
        let rs = &self.settings.references;
        for side in [Side::Left, Side::Right] {
            let k = side.index();
            let obj = if side == Side::Left { index::LEFT_FOOT } else { index::RIGHT_FOOT };
            let [lift, touch] = out.timing.swing(side);
            let target = raibert_footstep(&v_world, yaw, &v_des, side, &rs.raibert);
            if let Ok(traj) = SwingTrajectory::from_footstep(lift, touch, &self.liftoff[k], &target, v[0], side, &rs.swing, &rs.raibert) {
                let s = traj.sample(t);
                refs[obj].y = s.position;
                refs[obj].ydot = s.velocity;
                refs[obj].yddot = s.acceleration;
            } else {
                refs[obj].y = self.liftoff[k];
            }
            let span = (touch - lift).max(1e-3);
            refs[obj].weight_scale = ramp(comp.swing_weight_ramp, (t - lift) / span);
            refs[obj].gain_scale = ramp(comp.swing_gain_ramp, out.time_in_mode / span);
            // Toe: keep the sole parallel to the ground.
            let toe_obj = if side == Side::Left { index::LEFT_TOE } else { index::RIGHT_TOE };
            let cp = &self.cassie.contacts[k];
            let front = point_position(&self.data, cp[0].body, &cp[0].point);
            let rear = point_position(&self.data, cp[1].body, &cp[1].point);
            let toe_v = self.osc.objectives()[toe_obj].kind;
            if let osc::ObjectiveKind::Joint { v_index } = toe_v {
                refs[toe_obj].y.x = toe_target(q[v_index + 1], &rear, &front);
            }
        }
        // Hip yaw: zero when going straight. To turn at ω, each foot lands yawed by +ω·T_s/2
        // relative to the pelvis and the stance hip unwinds at −ω while the pelvis turns over it
        // (a hip yaw of +δ yaws the foot by +δ, both legs); the authors hold zero.
        let ts = self.settings.gait.stance_duration;
        let omega = cmd.yaw_rate;
        for side in [Side::Left, Side::Right] {
            let obj = if side == Side::Left { index::LEFT_HIP_YAW } else { index::RIGHT_HIP_YAW };
            let (y, yd) = if out.mode.in_contact(side) { (omega * (0.5 * ts - out.time_in_mode), -omega) } else { (0.5 * omega * ts, 0.0) };
            refs[obj].y.x = y.clamp(-0.35, 0.35);
            refs[obj].ydot.x = yd;
        }

        // Projection window.
        let (alpha, impact_foot) = match comp.projection_window {
            ProjectionWindow::Nominal => (out.blend.alpha, Some(out.blend.side.index())),
            ProjectionWindow::Detected => {
                if let Some(c) = contacts {
                    for k in 0..2 {
                        if c[k] && !self.contact_last[k] {
                            self.touchdown_detected[k] = t;
                        }
                    }
                    self.contact_last = c;
                }
                let k = if self.touchdown_detected[0] >= self.touchdown_detected[1] { 0 } else { 1 };
                let td = self.touchdown_detected[k];
                let a = if td.is_finite() && t >= td { alpha_at(t, td, &self.settings.gait.blend) } else { 0.0 };
                (a, Some(k))
            }
        };
        let alpha = if alpha.is_finite() { alpha.clamp(0.0, 1.0) } else { 0.0 };
        Some((out.mode, alpha, impact_foot))
    }

    /// Forgets the clock, filters and fallback state: the next step starts the gait anew.
    pub fn reset(&mut self) -> Result<(), ControllerError> {
        self.fsm = Fsm::new(self.settings.gait).map_err(|e| ControllerError::Fsm(e.to_string()))?;
        self.filter = CommandFilter::new(self.settings.references.command).map_err(|e| ControllerError::Fsm(e.to_string()))?;
        self.osc.reset();
        self.t_start = None;
        self.latched = [false; 2];
        self.touchdown_detected = [f64::NEG_INFINITY; 2];
        self.speed_correction = Vector2::zeros();
        self.record = TickRecord::default();
        Ok(())
    }
}
