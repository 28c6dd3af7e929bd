//! Standing (double support: the pelvis held over the feet), the weight shift that starts a
//! run, and the settling step that ends one.

use fsm::{Activity, Mode, SequenceOutput, Side, SwingTrajectory, toe_target, toe_target_rate};
use nalgebra::{UnitQuaternion, Vector2, Vector3};
use osc::cassie_objectives::{index, mode as osc_mode};
use osc::{Reference, Stance};

use crate::{Controller, Kinematics, Plan, lerp, mode_index};

/// Time over which the pelvis target moves from where it is to the standing target when standing
/// begins after a stop (s).
const STAND_BLEND: f64 = 0.5;

/// Farthest fore or aft of the pelvis that settling sets the other foot down (m).
const SETTLE_REACH: f64 = 0.3;

impl Controller {
    pub(crate) fn clear_references(&mut self) {
        for r in self.references.iter_mut() {
            *r = Reference::default();
        }
    }

    /// `side`'s toe objective: the sole parallel to the ground, and with
    /// `references.toe.track_rate` the toe rate that keeps it so (the velocity-level kinematics
    /// of this tick are in `self.data`).
    pub(crate) fn flat_toe(&mut self, q: &[f64], v: &[f64], side: Side) {
        let toe_obj = if side == Side::Left { index::LEFT_TOE } else { index::RIGHT_TOE };
        let cp = &self.cassie.contacts[side.index()];
        let front = dynamics::point_position(&self.data, cp[0].body, &cp[0].point);
        let rear = dynamics::point_position(&self.data, cp[1].body, &cp[1].point);
        if let osc::ObjectiveKind::Joint { v_index } = self.osc.objectives()[toe_obj].kind {
            self.references[toe_obj].y.x = toe_target(q[v_index + 1], &rear, &front);
            let rate = || {
                let m = &self.cassie.model;
                let v_rear = dynamics::point_velocity(m, &self.data, cp[1].body, &cp[1].point).ok()?;
                let v_front = dynamics::point_velocity(m, &self.data, cp[0].body, &cp[0].point).ok()?;
                Some(toe_target_rate(v[v_index], &rear, &front, &v_rear, &v_front)).filter(|r| r.is_finite())
            };
            let track = self.settings.references.toe.track_rate;
            self.references[toe_obj].ydot.x = if track { rate().unwrap_or(0.0) } else { 0.0 };
        }
    }

    /// Pelvis level, yaw held (zero yaw rate).
    fn hold_heading(&mut self, quat: &UnitQuaternion<f64>) -> Option<()> {
        self.heading_yaw = f64::NAN; // a held running heading starts again from the next run's yaw
        let heading = self.heading.target(quat, 0.0).ok()?;
        self.references[index::PELVIS_ROTATION].orientation = heading.orientation;
        self.references[index::PELVIS_ROTATION].ydot = heading.angular_velocity;
        Some(())
    }

    /// Standing, and the start's weight shift: double support, `pelvis_stand` (pelvis minus left
    /// toe, yaw frame) at the feet's midpoint and `stand.height`; while starting, moving linearly
    /// over `sequence.shift_duration` to where the first left stance holds it (lateral offset,
    /// the first stride's pelvis height).
    pub(crate) fn standing_plan(&mut self, _q: &[f64], k: &Kinematics, seq: &SequenceOutput) -> Option<Plan> {
        for i in 0..2 {
            self.liftoff[i] = k.yaw_t * (k.feet[i] - k.p_pelvis);
            self.latched[i] = true;
        }
        self.speed_correction = Vector2::zeros();
        self.clear_references();
        let st = self.settings.stand;
        let d = k.yaw_t * (k.feet[1] - k.feet[0]);
        let stand = Vector3::new(0.5 * d.x + st.x_offset, 0.5 * d.y, 0.5 * d.z + st.height);
        if seq.changed && seq.activity == Activity::Standing {
            // Entered from settling (or a cancelled start): blend from where the pelvis is.
            self.stand_from = k.yaw_t * (k.p_pelvis - k.feet[0]);
        }
        let target = if seq.activity == Activity::Starting {
            let first = self.gait_point(0.0, 0.0);
            let s = seq.time_in_activity / self.settings.sequence.shift_duration;
            Vector3::new(stand.x, lerp(stand.y, -self.settings.controller.pelvis_lateral_offset, s), lerp(stand.z, first.rest_length, s))
        } else if self.stand_from.iter().all(|x| x.is_finite()) && seq.time_in_activity < STAND_BLEND {
            self.stand_from.lerp(&stand, seq.time_in_activity / STAND_BLEND)
        } else {
            stand
        };
        self.references[index::PELVIS_STAND].y = target;
        // The pelvis yaw is held where standing began. The running heading (the pelvis's own
        // yaw, zero rate) only damps yaw: in double support a yaw drift twists the feet on the
        // ground until they slip.
        self.heading_yaw = f64::NAN;
        if seq.changed || !self.stand_yaw.is_finite() {
            self.stand_yaw = self.heading.target(&k.quat, 0.0).ok()?.yaw;
        }
        self.references[index::PELVIS_ROTATION].orientation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), self.stand_yaw);
        self.references[index::PELVIS_ROTATION].ydot = Vector3::zeros();
        Some(Plan {
            mode: Mode::LeftStance,
            osc_mode: osc_mode::STAND,
            stance: Stance::Double,
            alpha: 0.0,
            impact_foot: None,
            toe_scale: [1.0; 2],
        })
    }

    /// Settling: single stance on the last touchdown's foot while the other foot is set down
    /// beside it (a low spline over 80 % of `sequence.settle_duration`) and the pelvis rises to
    /// the standing height.
    pub(crate) fn settling_plan(&mut self, t: f64, q: &[f64], v: &[f64], k: &Kinematics, seq: &SequenceOutput) -> Option<Plan> {
        let s = seq.settle_side;
        let o = s.other();
        let (si, oi) = (s.index(), o.index());
        if seq.changed {
            self.settle_from = k.yaw_t * (k.feet[oi] - k.p_pelvis);
            self.settle_t0 = t;
        }
        self.liftoff[si] = k.yaw_t * (k.feet[si] - k.p_pelvis);
        self.speed_correction = Vector2::zeros();
        self.clear_references();
        let comp = &self.settings.controller;
        let st = self.settings.stand;
        let seq_s = self.settings.sequence;
        let progress = seq.time_in_activity / seq_s.settle_duration;
        let from = self.gait_point(0.0, 0.0).rest_length.min(comp.rest_length);
        let (pelvis_obj, lateral) = if s == Side::Left { (index::PELVIS_LEFT_STANCE, -1.0) } else { (index::PELVIS_RIGHT_STANCE, 1.0) };
        self.references[pelvis_obj].y = Vector3::new(0.0, lateral * comp.pelvis_lateral_offset, lerp(from, st.height, progress));
        // The other foot: at the standing width from the stance foot, on the ground, and fore or
        // aft of it so that the feet's midpoint lies `stand.x_offset` behind the pelvis, where
        // standing holds it. A stop leaves the pelvis behind its last footstep (the step that
        // braked it); a foot set down beside that one would put the centre of mass at the rear
        // edge of the support and standing would tip backwards.
        let stance_rel = self.liftoff[si];
        let side_sign = if o == Side::Left { 1.0 } else { -1.0 };
        let x = (-2.0 * st.x_offset - stance_rel.x).clamp(-SETTLE_REACH, SETTLE_REACH);
        let target = Vector3::new(x, stance_rel.y + side_sign * st.width, stance_rel.z);
        let mut swing = self.settings.references.swing;
        swing.mid_height = 0.05;
        swing.lift_scale_limits = [1.0, 1.0];
        let foot_obj = if o == Side::Left { index::LEFT_FOOT } else { index::RIGHT_FOOT };
        let touch = self.settle_t0 + 0.8 * seq_s.settle_duration;
        let from_pos = self.settle_from;
        if let Ok(traj) =
            SwingTrajectory::from_footstep(self.settle_t0, touch, &from_pos, &target, v[0], o, &swing, &self.settings.references.raibert)
        {
            let sample = traj.sample(t.min(touch));
            self.references[foot_obj].y = sample.position;
            if t < touch {
                self.references[foot_obj].ydot = sample.velocity;
                self.references[foot_obj].yddot = sample.acceleration;
            }
        } else {
            self.references[foot_obj].y = target;
        }
        self.flat_toe(q, v, o);
        self.hold_heading(&k.quat)?;
        let mode = if s == Side::Left { Mode::LeftStance } else { Mode::RightStance };
        let stance = if s == Side::Left { Stance::Left } else { Stance::Right };
        Some(Plan { mode, osc_mode: mode_index(mode), stance, alpha: 0.0, impact_foot: None, toe_scale: [1.0; 2] })
    }
}
