//! The running gait's references (paper §III–IV): SLIP pelvis target, Raibert footsteps and
//! swing splines, heading, toes and hip yaws, on the gait clock with the speed schedule and the
//! start ramp; and the projection window.

use fsm::{Command, FsmOutput, GaitInput, Mode, SequenceOutput, Side, SwingTrajectory, alpha_at, raibert_footstep};
use nalgebra::{Vector2, Vector3};
use osc::Stance;
use osc::cassie_objectives::{index, mode as osc_mode};

use crate::{Controller, Kinematics, Plan, ProjectionWindow, mode_index, ramp};

impl Controller {
    /// The running plan: the gait clock at `t`, fed this tick's scheduled durations, SLIP state
    /// and sensed contacts, then every objective's reference.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn running_plan(
        &mut self,
        t: f64,
        dt: f64,
        q: &[f64],
        v: &[f64],
        k: &Kinematics,
        cmd: &Command,
        contacts: Option<[bool; 2]>,
        seq: &SequenceOutput,
    ) -> Option<Plan> {
        let gp = self.gait_point(cmd.vx, seq.ramp);
        let mode_now = self.fsm.last_output().map_or(Mode::LeftStance, |o| o.mode);
        let stance_side = mode_now.stance_side().unwrap_or(mode_now.last_stance_side());
        let c = &self.cassie.contacts[stance_side.index()];
        let ground = 0.5
            * (dynamics::point_position(&self.data, c[0].body, &c[0].point).z
                + dynamics::point_position(&self.data, c[1].body, &c[1].point).z);
        // The landing foot's toe origin reaches its footstep `footstep_z` below the pelvis; the
        // stance foot gives the toe origin's height above its contact points.
        let footstep_z = gp.footstep_z.unwrap_or(self.settings.references.raibert.z);
        let clock_contacts = self.with_kinematic_touchdown(contacts, mode_now);
        let gait_in = GaitInput {
            pelvis_height: k.p_pelvis.z - ground,
            pelvis_vertical_velocity: v[2],
            stance_duration: gp.stance_duration,
            flight_duration: gp.flight_duration,
            contact: clock_contacts,
            landing_height: -(footstep_z + self.footstep_offset[mode_now.next_stance_side().index()])
                + (k.feet[stance_side.index()].z - ground),
        };
        let out = self.fsm.update(t, &gait_in).ok()?;
        // This tick's sensed touchdowns (a foot's contact rising), for the footstep adaptation
        // and the detected projection window.
        let touchdowns = contacts.map(|c| {
            let rising = [c[0] && !self.contact_last[0], c[1] && !self.contact_last[1]];
            self.contact_last = c;
            rising
        });
        self.adapt_footsteps(t, &out, touchdowns);

        // A stance foot not yet down (`controller.stance_contact_wait`): the QP keeps it swinging.
        let wait = self.settings.controller.stance_contact_wait;
        let mut waiting = [false; 2];
        for side in [Side::Left, Side::Right] {
            let i = side.index();
            if !out.mode.in_contact(side) {
                self.stance_contact_seen[i] = false;
                continue;
            }
            let down = contacts.map(|c| c[i]);
            self.stance_contact_seen[i] |= down.unwrap_or(true);
            waiting[i] = wait > 0.0 && !self.stance_contact_seen[i] && out.time_in_mode < wait && self.last_swing[i].is_some();
        }
        self.record.contact_wait = waiting;

        // Latch each foot's position relative to the pelvis during its own stance.
        for side in [Side::Left, Side::Right] {
            let i = side.index();
            if out.mode.in_contact(side) || !self.latched[i] {
                self.liftoff[i] = k.yaw_t * (k.feet[i] - k.p_pelvis);
                self.latched[i] = true;
            }
        }
        self.clear_references();
        let refs = &mut self.references;
        let comp = &self.settings.controller;
        // SLIP pelvis target relative to the stance toe. `leg_length` (eq. 13): the height that
        // keeps the sagittal leg length at L0 as the leg sweeps, z = √(L0² − Δx²), so the knee
        // does not extend and flex through the stance; `pelvis_relative_to_toe` (the authors'
        // code): a constant height L0.
        for side in [Side::Left, Side::Right] {
            let obj = if side == Side::Left { index::PELVIS_LEFT_STANCE } else { index::PELVIS_RIGHT_STANCE };
            let rel = k.yaw_t * (k.p_pelvis - k.feet[side.index()]);
            let rel_v = k.v_yaw.x; // the stance toe is at rest
            let lateral = -side.lateral_sign() * comp.pelvis_lateral_offset;
            let (z, zd) = match self.settings.references.slip.target {
                fsm::SlipTargetKind::PelvisRelativeToToe => (gp.rest_length, 0.0),
                fsm::SlipTargetKind::LegLength => {
                    let dx = rel.x.clamp(-0.6 * gp.rest_length, 0.6 * gp.rest_length);
                    let z = (gp.rest_length * gp.rest_length - dx * dx).sqrt();
                    (z, -dx * rel_v / z)
                }
            };
            refs[obj].y = Vector3::new(0.0, lateral, z);
            refs[obj].ydot = Vector3::new(0.0, 0.0, zd);
        }
        // Heading: roll and pitch level, yaw turning at the commanded rate.
        let heading = if self.settings.references.heading.hold {
            self.heading.held_target(&k.quat, cmd.yaw_rate, dt, &mut self.heading_yaw).ok()?
        } else {
            self.heading.target(&k.quat, cmd.yaw_rate).ok()?
        };
        refs[index::PELVIS_ROTATION].orientation = heading.orientation;
        refs[index::PELVIS_ROTATION].ydot = heading.angular_velocity;
        // Swing feet: Raibert footstep (eq. 15) and a 3-knot spline from the liftoff position.
        let v_world = Vector2::new(v[0], v[1]);
        let k_i = [gp.speed_integral_gain.unwrap_or(comp.speed_integral_gain[0]), comp.speed_integral_gain[1]];
        let lim = comp.speed_integral_limit;
        let cmd_v = Vector2::new(cmd.vx, cmd.vy);
        let ramping = self.filter.ramping();
        for a in 0..2 {
            // Anti-windup: while the filtered command ramps, the lag behind it is no steady error;
            // integrated without a bound it overshot the speed at the ramp's end (toe spin-up at
            // push-off). During ramps the correction is held within a fraction of the command.
            let err = cmd_v[a] - k.v_yaw[a];
            let bound = if ramping[a] { (comp.speed_integral_ramp_fraction * cmd_v[a].abs()).min(lim) } else { lim };
            self.speed_correction[a] = (self.speed_correction[a] + k_i[a] * err * dt).clamp(-bound, bound);
        }
        // The schedule's feedforward, along the command (none at a zero command).
        let direction = if cmd.vx == 0.0 { 0.0 } else { cmd.vx.signum() };
        let feedforward = Vector2::new(gp.speed_feedforward.unwrap_or(0.0) * direction, 0.0);
        let v_des = cmd_v + feedforward + self.speed_correction;
        let mut rs = self.settings.references;
        rs.raibert.gains = gp.raibert_gains;
        rs.raibert.stance_duration = gp.stance_duration;
        rs.swing.mid_height = gp.swing_height;
        for side in [Side::Left, Side::Right] {
            let i = side.index();
            let obj = if side == Side::Left { index::LEFT_FOOT } else { index::RIGHT_FOOT };
            if let (true, Some(traj)) = (waiting[i], self.last_swing[i]) {
                let s = traj.sample_past_touchdown(t, rs.swing.max_overdue_descent);
                refs[obj].y = s.position;
                refs[obj].ydot = s.velocity;
                refs[obj].yddot = s.acceleration;
                refs[obj].weight_scale = comp.swing_weight_ramp[1];
                refs[obj].gain_scale = comp.swing_gain_ramp[1];
                continue;
            }
            let [lift, mut touch] = out.timing.swing(side);
            // A late touchdown holding the flight: the spline keeps its planned touchdown and,
            // past it, descends on to meet the ground.
            let overdue = out.overdue > 0.0 && side == out.next_impact_side;
            if overdue {
                touch -= out.overdue;
            }
            rs.raibert.z = footstep_z + self.footstep_offset[i];
            let target = raibert_footstep(&v_world, k.yaw, &v_des, side, &rs.raibert);
            if let Ok(traj) = SwingTrajectory::from_footstep(lift, touch, &self.liftoff[i], &target, v[0], side, &rs.swing, &rs.raibert) {
                let s = if overdue && rs.swing.descend_when_overdue {
                    traj.sample_past_touchdown(t, rs.swing.max_overdue_descent)
                } else {
                    traj.sample(t)
                };
                refs[obj].y = s.position;
                refs[obj].ydot = s.velocity;
                refs[obj].yddot = s.acceleration;
                self.record.swing[i] = Some(traj); // for the log's 3D view (crates/viz)
                if !out.mode.in_contact(side) {
                    self.last_swing[i] = Some(traj);
                }
            } else {
                refs[obj].y = self.liftoff[i];
            }
            let span = (touch - lift).max(1e-3);
            refs[obj].weight_scale = ramp(comp.swing_weight_ramp, (t - lift) / span);
            refs[obj].gain_scale = ramp(comp.swing_gain_ramp, out.time_in_mode / span);
        }
        // Toes: keep the soles parallel to the ground.
        for side in [Side::Left, Side::Right] {
            self.flat_toe(q, v, side);
        }
        self.adapt_toes(q, &out);
        let refs = &mut self.references;
        // Hip yaw: zero when going straight. To turn at ω, each foot lands yawed by +ω·T_s/2
        // relative to the pelvis and the stance hip unwinds at −ω while the pelvis turns over it
        // (a hip yaw of +δ yaws the foot by +δ, both legs); the authors hold zero.
        let ts = gp.stance_duration;
        let omega = cmd.yaw_rate;
        for side in [Side::Left, Side::Right] {
            let obj = if side == Side::Left { index::LEFT_HIP_YAW } else { index::RIGHT_HIP_YAW };
            let (y, yd) = if out.mode.in_contact(side) { (omega * (0.5 * ts - out.time_in_mode), -omega) } else { (0.5 * omega * ts, 0.0) };
            refs[obj].y.x = y.clamp(-0.35, 0.35);
            refs[obj].ydot.x = yd;
        }

        // Projection window: on the clock's touchdowns (the actual one once sensed, with the
        // touchdown rules on) or on the contact sensing's.
        let (alpha, impact_foot) = match self.settings.controller.projection_window {
            ProjectionWindow::Nominal => (out.blend.alpha, Some(out.blend.side.index())),
            ProjectionWindow::Detected => {
                if let Some(td) = touchdowns {
                    for i in 0..2 {
                        if td[i] {
                            self.touchdown_detected[i] = t;
                        }
                    }
                }
                let i = if self.touchdown_detected[0] >= self.touchdown_detected[1] { 0 } else { 1 };
                let td = self.touchdown_detected[i];
                let a = if td.is_finite() && t >= td { alpha_at(t, td, &self.settings.gait.blend) } else { 0.0 };
                (a, Some(i))
            }
        };
        let alpha = if alpha.is_finite() { alpha.clamp(0.0, 1.0) } else { 0.0 };
        // Waiting for the stance foot: the flight before this stance, in the QP.
        let (stance, qp_mode) = match out.mode {
            Mode::LeftStance if waiting[0] => (Stance::Flight, Mode::RightFlight),
            Mode::RightStance if waiting[1] => (Stance::Flight, Mode::LeftFlight),
            Mode::LeftStance => (Stance::Left, out.mode),
            Mode::RightStance => (Stance::Right, out.mode),
            m => (Stance::Flight, m),
        };
        debug_assert!(mode_index(qp_mode) < osc_mode::STAND);
        // The stance toe's torque bound over the stance's first moments.
        let [from, over] = self.settings.controller.stance_toe_torque_ramp;
        let mut toe_scale = [1.0; 2];
        if let Some(side) = out.mode.stance_side()
            && over > 0.0
        {
            toe_scale[side.index()] = from + (1.0 - from) * (out.time_in_mode / over).clamp(0.0, 1.0);
        }
        Some(Plan { mode: out.mode, osc_mode: mode_index(qp_mode), stance, alpha, impact_foot, toe_scale })
    }

    /// Footstep depth adaptation (`controller.footstep_adaptation_gain`): at a foot's sensed
    /// touchdown (`touchdowns`: this tick's rising contacts) in its own stance, its lateness
    /// e = t − (the clock's planned end of the flight before that stance), outside the band, moves
    /// that foot's footstep height offset by −gain·e (at most `footstep_adaptation_max_step`)
    /// within the limits. A flight that contact ended early gives e < 0; a late landing, e > 0.
    /// With `footstep_adaptation_average` n > 1, e is the mean of the foot's last n latenesses
    /// (nothing moves until it has n).
    fn adapt_footsteps(&mut self, t: f64, out: &FsmOutput, touchdowns: Option<[bool; 2]>) {
        let Some(touchdowns) = touchdowns else {
            return;
        };
        let comp = &self.settings.controller;
        if !out.mode.is_stance() {
            self.planned_touchdown[out.next_impact_side.index()] = out.mode_end;
        }
        for side in [Side::Left, Side::Right] {
            let i = side.index();
            if touchdowns[i] && out.mode.in_contact(side) {
                let now = t - self.planned_touchdown[i];
                let lateness = if now.is_finite() && now.abs() < MAX_LATENESS {
                    let history = &mut self.lateness_history[i];
                    history.rotate_right(1);
                    history[0] = now;
                    let recent = &history[..comp.footstep_adaptation_average];
                    if recent.iter().all(|x| x.is_finite()) { recent.iter().sum::<f64>() / recent.len() as f64 } else { f64::NAN }
                } else {
                    f64::NAN
                };
                if comp.footstep_adaptation_gain > 0.0 && lateness.is_finite() {
                    let [early, late] = comp.footstep_adaptation_band;
                    let e = if lateness > late {
                        lateness - late
                    } else if lateness < early {
                        lateness - early
                    } else {
                        0.0
                    };
                    let [deepest, highest] = comp.footstep_adaptation_limit;
                    let step =
                        (comp.footstep_adaptation_gain * e).clamp(-comp.footstep_adaptation_max_step, comp.footstep_adaptation_max_step);
                    self.footstep_offset[i] = (self.footstep_offset[i] - step).clamp(deepest, highest);
                }
                self.planned_touchdown[i] = f64::NAN;
            }
        }
    }

    /// The contacts the gait clock reads (`controller.touchdown_height`): `contacts`, with the
    /// landing foot counted down in a flight once its lower contact point is within the height
    /// (m, world z) of the ground: the last stance foot's lower contact point on its stance's
    /// last tick. Sensed contacts only (`None` stays `None`); `mode_now`: last tick's.
    fn with_kinematic_touchdown(&mut self, contacts: Option<[bool; 2]>, mode_now: Mode) -> Option<[bool; 2]> {
        let h = self.settings.controller.touchdown_height;
        let mut c = contacts?;
        if h <= 0.0 {
            return Some(c);
        }
        let lower_point_z = |side: Side| {
            let [a, b] = self.cassie.contacts[side.index()].each_ref().map(|p| dynamics::point_position(&self.data, p.body, &p.point).z);
            a.min(b)
        };
        if let Some(side) = mode_now.stance_side() {
            self.stance_ground = lower_point_z(side);
        } else {
            let side = mode_now.next_stance_side();
            if lower_point_z(side) - self.stance_ground < h {
                c[side.index()] = true;
            }
        }
        Some(c)
    }

    /// Swing toe lead adaptation (`controller.toe_adaptation_gain`): while a foot swings, its toe
    /// target is the level-sole one plus the foot's offset. The sole's tilt e = level-sole target
    /// − toe angle = atan2(z_rear − z_front, horizontal length) (rad, + = tip down) is read on the
    /// first tick of its stance with its contact sensed (`stance_contact_seen`; the clock's stance
    /// start without sensed contacts), and the offset moves by gain·e, within
    /// ±`toe_adaptation_limit`: an integral action that lands the sole level.
    fn adapt_toes(&mut self, q: &[f64], out: &FsmOutput) {
        let comp = &self.settings.controller;
        let (gain, limit) = (comp.toe_adaptation_gain, comp.toe_adaptation_limit);
        if gain <= 0.0 {
            return; // the offsets stay 0
        }
        for side in [Side::Left, Side::Right] {
            let i = side.index();
            let obj = if side == Side::Left { index::LEFT_TOE } else { index::RIGHT_TOE };
            let osc::ObjectiveKind::Joint { v_index } = self.osc.objectives()[obj].kind else {
                continue;
            };
            let level = self.references[obj].y.x;
            if !out.mode.in_contact(side) {
                self.toe_landing_pending[i] = true;
                self.references[obj].y.x = level + self.toe_offset[i];
            } else if self.toe_landing_pending[i] && self.stance_contact_seen[i] {
                self.toe_landing_pending[i] = false;
                let tilt = level - q[v_index + 1];
                if tilt.is_finite() {
                    self.toe_offset[i] = (self.toe_offset[i] + gain * tilt).clamp(-limit, limit);
                }
            }
        }
    }
}

/// A touchdown more than this far (s) from the planned one is not the landing the clock planned
/// (a contact lost and found in stance, a stumble) and does not adapt the footstep.
const MAX_LATENESS: f64 = 0.1;
