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
mod running;
mod settings;
mod standing;

use dynamics::cassie::{NQ, NV};
use dynamics::{Cassie, Data, forward_kinematics_vel, integrate, point_position};
use fsm::{
    Activity, Command, CommandFilter, Fsm, GaitInput, GaitPoint, GaitRequest, GaitSchedule, HeadingReference, Mode, SequenceOutput,
    Sequencer, Side,
};
use nalgebra::{Matrix3, UnitQuaternion, Vector2, Vector3};
use osc::cassie_objectives::{index, running_objectives};
use osc::{Osc, OscInput, QpStatus, Reference, Stance};
use thiserror::Error;

pub use log::OBJECTIVE_NAMES;
pub use record::{ObjectiveRecord, TickRecord};
pub use settings::{CompositionSettings, ControllerSettings, MAX_ADAPTATION_AVERAGE, ObjectiveGains, ProjectionWindow, StandSettings};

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
    /// What the robot is doing (standing, starting, running, stopping, settling).
    pub activity: Activity,
    /// Gait mode (while not running: the stance side, left stance when standing).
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
    /// The gait clock has been restarted for the current run.
    fsm_started: bool,
    sequencer: Sequencer,
    sequence: SequenceOutput,
    schedule: Option<GaitSchedule>,
    command_rejection: Option<fsm::CommandRejection>,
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
    /// Per foot: its last swing spline of a flight or of the other foot's stance (for
    /// `controller.stance_contact_wait`), and whether its contact has been sensed in its
    /// current stance.
    last_swing: [Option<fsm::SwingTrajectory>; 2],
    stance_contact_seen: [bool; 2],
    /// Integral of the (sagittal, lateral) speed error in the yaw frame, times the gain (m/s).
    speed_correction: Vector2<f64>,
    /// Per foot: the footstep height offset of `controller.footstep_adaptation_gain` (m) and the
    /// planned end of the flight before its stance (s).
    footstep_offset: [f64; 2],
    planned_touchdown: [f64; 2],
    /// Per foot: the lateness of its last touchdowns (s, newest first; NaN: none yet).
    lateness_history: [[f64; MAX_ADAPTATION_AVERAGE]; 2],
    /// Per foot: the swing toe's target offset of `controller.toe_adaptation_gain` (rad), and
    /// whether its landing's tilt is still to be read (it has swung since its last reading).
    toe_offset: [f64; 2],
    toe_landing_pending: [bool; 2],
    /// The last stance foot's lower contact point's height (m, world; NaN: no stance yet), for
    /// `controller.touchdown_height`.
    stance_ground: f64,
    /// Settling: the other foot (minus pelvis, yaw frame) and the time when settling began.
    settle_from: Vector3<f64>,
    settle_t0: f64,
    /// Standing after a stop: the pelvis (minus left toe, yaw frame) when it began (NaN: none).
    stand_from: Vector3<f64>,
    /// Standing: the pelvis yaw it holds (rad, world; latched when standing begins, NaN: none).
    stand_yaw: f64,
    /// Running with `references.heading.hold`: the held heading (rad, world; NaN: none yet).
    heading_yaw: f64,
    /// The previous tick's QP gave usable accelerations (`osc.solution().vdot`), for the
    /// delay compensation's prediction.
    vdot_usable: bool,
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

/// One tick's plan for the OSC.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Plan {
    /// Gait mode reported (the stance side when not running).
    mode: Mode,
    /// Objectives' mode index (`osc::cassie_objectives::mode`).
    osc_mode: usize,
    stance: Stance,
    alpha: f64,
    impact_foot: Option<usize>,
    /// Factor on each toe motor's torque bound [left, right] (`controller.stance_toe_torque_ramp`).
    toe_scale: [f64; 2],
}

/// Kinematics every plan uses, from this tick's forward kinematics.
pub(crate) struct Kinematics {
    quat: UnitQuaternion<f64>,
    yaw: f64,
    /// World → yaw frame.
    yaw_t: Matrix3<f64>,
    p_pelvis: Vector3<f64>,
    /// Toe origins (world).
    feet: [Vector3<f64>; 2],
    /// Pelvis velocity in the yaw frame (x forward, y left).
    v_yaw: Vector2<f64>,
}

fn lerp(a: f64, b: f64, s: f64) -> f64 {
    a + (b - a) * s.clamp(0.0, 1.0)
}

/// The toe motors' indices in motor order (roll, yaw, pitch, knee, toe per leg).
const TOE_MOTOR: [usize; 2] = [4, 9];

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
        // The controller gives the clock each mode's nominal duration (speed schedule, start ramp).
        let gait = fsm::GaitSettings { scheduled_durations: true, ..settings.gait };
        let fsm = Fsm::new(gait).map_err(|e| ControllerError::Fsm(e.to_string()))?;
        let sequencer = Self::new_sequencer(&settings)?;
        let schedule = if settings.gait_schedule.is_empty() {
            None
        } else {
            Some(GaitSchedule::new(&settings.gait_schedule).map_err(|e| ControllerError::Setting(e.to_string()))?)
        };
        let filter = CommandFilter::new(settings.references.command).map_err(|e| ControllerError::Fsm(e.to_string()))?;
        let heading = HeadingReference::new(settings.references.heading).map_err(|e| ControllerError::Fsm(e.to_string()))?;
        let data = Data::new(&cassie.model);
        Ok(Controller {
            cassie,
            data,
            settings,
            fsm,
            fsm_started: false,
            sequence: SequenceOutput {
                activity: sequencer.activity(),
                time_in_activity: 0.0,
                changed: false,
                ramp: 0.0,
                settle_side: Side::Left,
            },
            sequencer,
            schedule,
            command_rejection: None,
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
            last_swing: [None; 2],
            stance_contact_seen: [false; 2],
            speed_correction: Vector2::zeros(),
            footstep_offset: [0.0; 2],
            planned_touchdown: [f64::NAN; 2],
            lateness_history: [[f64::NAN; MAX_ADAPTATION_AVERAGE]; 2],
            toe_offset: [0.0; 2],
            toe_landing_pending: [false; 2],
            stance_ground: f64::NAN,
            settle_from: Vector3::zeros(),
            settle_t0: 0.0,
            stand_from: Vector3::repeat(f64::NAN),
            stand_yaw: f64::NAN,
            heading_yaw: f64::NAN,
            vdot_usable: false,
            record: TickRecord::default(),
        })
    }

    fn new_sequencer(settings: &ControllerSettings) -> Result<Sequencer, ControllerError> {
        let s = if settings.stand.start_running { Sequencer::running(settings.sequence) } else { Sequencer::new(settings.sequence) };
        s.map_err(|e| ControllerError::Setting(format!("sequence: {e}")))
    }

    /// Ask to run (from standing, after the weight shift) or to stop and stand; takes effect at
    /// the next [`Controller::step`].
    pub fn request(&mut self, request: GaitRequest) {
        self.sequencer.request(request);
    }

    /// What the robot is doing now.
    pub fn activity(&self) -> Activity {
        self.sequencer.activity()
    }

    /// The last tick's sequence output (activity, ramp).
    pub fn sequence(&self) -> &SequenceOutput {
        &self.sequence
    }

    /// The gait's values at filtered command speed `vx` (m/s) and start ramp `ramp` ∈ [0, 1]:
    /// the schedule's row (or the fixed settings), with the first strides' flight time and
    /// pelvis drop ramped in from standing.
    pub fn gait_point(&self, vx: f64, ramp: f64) -> GaitPoint {
        let s = &self.settings;
        let gp = self.schedule.as_ref().map_or(
            GaitPoint {
                speed: vx.abs(),
                stance_duration: s.gait.stance_duration,
                flight_duration: s.gait.flight_duration,
                raibert_gains: s.references.raibert.gains,
                rest_length: s.controller.rest_length,
                swing_height: s.references.swing.mid_height,
                footstep_z: None,
                speed_integral_gain: None,
                speed_feedforward: None,
            },
            |sch| sch.at(vx),
        );
        let seq = &s.sequence;
        GaitPoint {
            flight_duration: lerp(seq.first_flight_duration.min(gp.flight_duration), gp.flight_duration, ramp),
            rest_length: lerp(s.stand.height.max(gp.rest_length), gp.rest_length, ramp),
            ..gp
        }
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
    /// With `controller.delay_compensation` τ > 0 the plan and the QP use the state predicted τ
    /// ahead ([`Controller::predict`]); the record keeps the state as given.
    pub fn step(&mut self, t: f64, q: &[f64], v: &[f64], command: Command, contacts: Option<[bool; 2]>) -> ([f64; 10], StepInfo) {
        let (q_given, v_given) = (q, v);
        let (mut q_ahead, mut v_ahead) = ([0.0; NQ], [0.0; NV]);
        let tau = self.settings.controller.delay_compensation;
        let (q, v) = if tau > 0.0 && self.predict(q, v, tau, &mut q_ahead, &mut v_ahead) { (&q_ahead[..], &v_ahead[..]) } else { (q, v) };
        let t0 = *self.t_start.get_or_insert(t);
        let dt = if self.record.t > 0.0 || t > t0 { (t - self.t_last).clamp(0.0, 0.01) } else { self.settings.controller.dt };
        let backwards = t.is_nan() || t < self.t_last;
        self.t_last = if backwards { self.t_last } else { t };
        let tf = t - t0;
        self.record.swing = [None; 2]; // set by the running plan (the log's 3D view, crates/viz)
        // Time that goes backwards (or is not finite) makes the tick unusable, not a panic.
        let plan = if backwards { None } else { self.prepare(tf, dt, q, v, &command, contacts) };
        let p = plan.unwrap_or(Plan {
            mode: Mode::LeftStance,
            osc_mode: 0,
            stance: Stance::Left,
            alpha: 0.0,
            impact_foot: None,
            toe_scale: [1.0; 2],
        });
        let (mode, alpha, impact_foot, stance) = (p.mode, p.alpha, p.impact_foot, p.stance);
        let input = OscInput {
            q,
            v,
            mode: p.osc_mode,
            stance,
            references: &self.references,
            alpha: if plan.is_some() { alpha } else { 0.0 },
            impact_foot,
            dt: self.settings.controller.dt,
        };
        let mut scale = [1.0; dynamics::cassie::NU];
        (scale[TOE_MOTOR[0]], scale[TOE_MOTOR[1]]) = (p.toe_scale[0], p.toe_scale[1]);
        self.osc.set_input_scale(&scale);
        let started = std::time::Instant::now();
        let out = self.osc.update(&self.cassie, &mut self.data, &input);
        let solve_time = started.elapsed().as_secs_f64();
        let status = if plan.is_some() { out.status } else { QpStatus::NanInput };
        self.vdot_usable = plan.is_some() && out.command == osc::Command::Qp;
        let mut u = [0.0; 10];
        u.copy_from_slice(out.u.as_slice());
        let qp_path = self.osc.solve_path(stance);
        let info = StepInfo {
            activity: self.sequencer.activity(),
            mode,
            alpha,
            status,
            command: out.command,
            iterations: out.iterations,
            qp_path,
            command_rejection: self.command_rejection,
        };
        self.record.fill(t, q_given, v_given, &self.filter.output(), &info, impact_foot, &u, solve_time, &self.osc, &self.references);
        self.record.ramp = self.sequence.ramp;
        self.record.speed_correction = [self.speed_correction.x, self.speed_correction.y];
        self.record.footstep_offset = self.footstep_offset;
        self.record.toe_offset = self.toe_offset;
        (u, info)
    }

    /// The state `tau` s ahead of (q, v) at the previous tick's QP accelerations v̇ (zero if that
    /// tick had no usable QP): q ⊕ (v + ½ v̇ τ) τ (base orientation on the right, body frame, as
    /// [`dynamics::integrate`]) into `q_out`, v + v̇ τ into `v_out`. False, with the outputs
    /// unspecified, if the state has the wrong length, is not finite or has a zero quaternion.
    pub fn predict(&self, q: &[f64], v: &[f64], tau: f64, q_out: &mut [f64; NQ], v_out: &mut [f64; NV]) -> bool {
        if v.len() != NV || !v.iter().all(|x| x.is_finite()) || !tau.is_finite() {
            return false;
        }
        let vdot = &self.osc.solution().vdot;
        let use_vdot = self.vdot_usable && vdot.iter().all(|x| x.is_finite());
        let mut v_mid = [0.0; NV];
        for k in 0..NV {
            let a = if use_vdot { vdot[k] } else { 0.0 };
            v_mid[k] = v[k] + 0.5 * a * tau;
            v_out[k] = v[k] + a * tau;
        }
        integrate(&self.cassie.model, q, &v_mid, tau, q_out).is_ok() && q_out.iter().all(|x| x.is_finite())
    }

    /// The plan of this tick (activity, gait clock, references); `None` if the state is
    /// unusable (the OSC then reports NaN input and falls back).
    fn prepare(&mut self, t: f64, dt: f64, q: &[f64], v: &[f64], command: &Command, contacts: Option<[bool; 2]>) -> Option<Plan> {
        forward_kinematics_vel(&self.cassie.model, &mut self.data, q, v).ok()?;
        let k = self.kinematics(v)?;
        // The sequence: standing, starting, running, stopping, settling.
        let cs = &self.settings.references.command;
        self.command_rejection = cs.check(command);
        let accepted = self.command_rejection.is_none();
        let th = self.settings.sequence.command_threshold;
        let active = accepted && (command.vx.abs() > th || command.vy.abs() > th || command.yaw_rate.abs() > th);
        let gait_mode = if self.sequencer.activity().is_gait() { self.fsm.last_output().map(|o| o.mode) } else { None };
        let seq = self.sequencer.update(t, active, k.v_yaw.x, gait_mode, contacts);
        self.sequence = seq;
        // The command drives the gait only while starting or running; otherwise it ramps to zero.
        let drive = matches!(seq.activity, Activity::Starting | Activity::Running);
        let effective = if drive { *command } else { Command::default() };
        let cmd = self.filter.update(dt.max(1e-6), &effective).ok()?;
        if !seq.activity.is_gait() {
            self.fsm_started = false;
        }
        match seq.activity {
            Activity::Standing | Activity::Starting => self.standing_plan(q, &k, &seq),
            Activity::Settling => self.settling_plan(t, q, v, &k, &seq),
            Activity::Running | Activity::Stopping => {
                if seq.changed && seq.activity == Activity::Running && !self.fsm_started {
                    let gp = self.gait_point(cmd.vx, seq.ramp);
                    let input = GaitInput { stance_duration: gp.stance_duration, flight_duration: gp.flight_duration, ..GaitInput::NONE };
                    self.fsm.restart_with(t, Mode::LeftStance, &input).ok()?;
                    self.fsm_started = true;
                }
                self.running_plan(t, dt, q, v, &k, &cmd, contacts, &seq)
            }
        }
    }

    /// Pelvis pose, yaw frame, toe positions and the pelvis velocity in the yaw frame.
    fn kinematics(&self, v: &[f64]) -> Option<Kinematics> {
        let r_pelvis = self.data.body_rotation[0];
        let p_pelvis = self.data.body_position[0];
        let quat = UnitQuaternion::from_matrix(&r_pelvis);
        let yaw = fsm::yaw_of(&quat);
        if !yaw.is_finite() || v.len() < 2 {
            return None;
        }
        let yaw_r = *nalgebra::Rotation3::from_axis_angle(&Vector3::z_axis(), yaw).matrix();
        let yaw_t: Matrix3<f64> = yaw_r.transpose();
        let feet = [
            point_position(&self.data, self.cassie.toe_bodies[0], &Vector3::zeros()),
            point_position(&self.data, self.cassie.toe_bodies[1], &Vector3::zeros()),
        ];
        let v_yaw = Vector2::new(yaw_t[(0, 0)] * v[0] + yaw_t[(0, 1)] * v[1], yaw_t[(1, 0)] * v[0] + yaw_t[(1, 1)] * v[1]);
        Some(Kinematics { quat, yaw, yaw_t, p_pelvis, feet, v_yaw })
    }

    /// Forgets the clock, filters and fallback state: the next step starts the gait anew.
    pub fn reset(&mut self) -> Result<(), ControllerError> {
        self.fsm = Fsm::new(fsm::GaitSettings { scheduled_durations: true, ..self.settings.gait })
            .map_err(|e| ControllerError::Fsm(e.to_string()))?;
        self.fsm_started = false;
        self.sequencer = Self::new_sequencer(&self.settings)?;
        self.filter = CommandFilter::new(self.settings.references.command).map_err(|e| ControllerError::Fsm(e.to_string()))?;
        self.osc.reset();
        self.t_start = None;
        self.latched = [false; 2];
        self.touchdown_detected = [f64::NEG_INFINITY; 2];
        self.speed_correction = Vector2::zeros();
        self.footstep_offset = [0.0; 2];
        self.planned_touchdown = [f64::NAN; 2];
        self.lateness_history = [[f64::NAN; MAX_ADAPTATION_AVERAGE]; 2];
        self.toe_offset = [0.0; 2];
        self.toe_landing_pending = [false; 2];
        self.stance_ground = f64::NAN;
        self.contact_last = [true; 2];
        self.stand_from = Vector3::repeat(f64::NAN);
        self.stand_yaw = f64::NAN;
        self.heading_yaw = f64::NAN;
        self.vdot_usable = false;
        self.record = TickRecord::default();
        Ok(())
    }
}
