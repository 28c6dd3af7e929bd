//! A fixed-size, `Copy` record of one tick: what the logs and plots need.

use fsm::{Command, SwingTrajectory};
use osc::{Osc, Reference};

use crate::StepInfo;

/// One objective's values in one tick (yaw frame; unused axes zero).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ObjectiveRecord {
    /// Active in this mode.
    pub active: bool,
    /// Desired output y_des.
    pub y_des: [f64; 3],
    /// Position error y_des − y (for rotations, the rotation-vector error).
    pub error: [f64; 3],
    /// Measured rate ẏ.
    pub ydot: [f64; 3],
    /// Desired rate ẏ_des.
    pub ydot_des: [f64; 3],
    /// Raw velocity feedback s·Kd(ẏ_des − ẏ).
    pub feedback_raw: [f64; 3],
    /// Projected velocity feedback s·Kd(ẏ_des − ẏ − J v_proj) (eq. 11).
    pub feedback_projected: [f64; 3],
    /// Commanded acceleration ÿ_cmd (eq. 3).
    pub yddot_cmd: [f64; 3],
}

/// Everything about one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickRecord {
    /// Time (s).
    pub t: f64,
    /// Configuration.
    pub q: [f64; 23],
    /// Velocity.
    pub v: [f64; 22],
    /// Filtered command (vx, vy, yaw rate).
    pub command: [f64; 3],
    /// Mode of the objectives: 0 LS, 1 LF, 2 RS, 3 RF, 4 standing (double support).
    pub mode: u8,
    /// Activity: 0 standing, 1 starting, 2 running, 3 stopping, 4 settling.
    pub activity: u8,
    /// Start ramp of the first strides ∈ [0, 1].
    pub ramp: f64,
    /// The speed integral's correction added to the (sagittal, lateral) velocity command that
    /// the Raibert footstep sees (m/s, yaw frame; `controller.speed_integral_gain`).
    pub speed_correction: [f64; 2],
    /// Per foot [left, right], the footstep height offset learned from its touchdowns' timing
    /// (m, negative = deeper; `controller.footstep_adaptation_gain`).
    pub footstep_offset: [f64; 2],
    /// Per foot [left, right], the swing toe's target offset learned from the sole's tilt at its
    /// sensed landings (rad; `controller.toe_adaptation_gain`).
    pub toe_offset: [f64; 2],
    /// Projection blend α.
    pub alpha: f64,
    /// Foot of the projection's impact: 0 left, 1 right, −1 none.
    pub impact_foot: i8,
    /// Motor torques sent (N·m).
    pub u: [f64; 10],
    /// QP status: 0 solved, 1 almost solved, 2 max iterations, 3 infeasible, 4 numerical error,
    /// 5 NaN input.
    pub qp_status: u8,
    /// Command kind: 0 QP, 1 decaying last good, 2 damping.
    pub command_kind: u8,
    /// QP iterations (summed over solver calls).
    pub iterations: u32,
    /// How the QP was solved (`osc::SolvePath::code`): 0 unconstrained optimum (no solver
    /// call), 1 without the input limits, 2 full problem, 3 without the limits then full, 4 the
    /// active-set warm path (no solver call).
    pub qp_path: u8,
    /// Wall time of the OSC update (s).
    pub solve_time: f64,
    /// Per objective, in `osc::cassie_objectives::index` order.
    pub objectives: [ObjectiveRecord; osc::cassie_objectives::index::COUNT],
    /// The QP's contact forces [left front, left rear, right front, right rear] × (x, y, z), in
    /// the pelvis yaw frame (N); zero for feet not in stance.
    pub contact_forces: [f64; 12],
    /// The swing-foot splines [left, right] of this tick (liftoff, mid and target knots relative
    /// to the pelvis, in the pelvis yaw frame; the target is the Raibert footstep), if planned.
    pub swing: [Option<SwingTrajectory>; 2],
    /// Per foot [left, right]: its stance has begun on the clock but its contact is not yet
    /// sensed, and the QP keeps it swinging (`controller.stance_contact_wait`).
    pub contact_wait: [bool; 2],
}

impl Default for TickRecord {
    fn default() -> Self {
        TickRecord {
            t: 0.0,
            q: [0.0; 23],
            v: [0.0; 22],
            command: [0.0; 3],
            mode: 0,
            activity: 0,
            ramp: 0.0,
            speed_correction: [0.0; 2],
            footstep_offset: [0.0; 2],
            toe_offset: [0.0; 2],
            alpha: 0.0,
            impact_foot: -1,
            u: [0.0; 10],
            qp_status: 0,
            command_kind: 0,
            iterations: 0,
            qp_path: 2,
            solve_time: 0.0,
            contact_wait: [false; 2],
            objectives: [ObjectiveRecord::default(); osc::cassie_objectives::index::COUNT],
            contact_forces: [0.0; 12],
            swing: [None; 2],
        }
    }
}

impl TickRecord {
    /// Clarabel solves this tick made (from `qp_path`: 0, 1 or 2).
    pub fn qp_path_solver_calls(&self) -> usize {
        osc::SolvePath::from_code(self.qp_path).map_or(1, |p| p.solver_calls() as usize)
    }
}

fn arr(v: &nalgebra::Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl TickRecord {
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn fill(
        &mut self,
        t: f64,
        q: &[f64],
        v: &[f64],
        cmd: &Command,
        info: &StepInfo,
        impact_foot: Option<usize>,
        u: &[f64; 10],
        solve_time: f64,
        osc: &Osc,
        refs: &[Reference],
    ) {
        self.t = t;
        if q.len() == 23 {
            self.q.copy_from_slice(q);
        }
        if v.len() == 22 {
            self.v.copy_from_slice(v);
        }
        self.command = [cmd.vx, cmd.vy, cmd.yaw_rate];
        self.activity = info.activity as u8;
        self.mode = match info.activity {
            fsm::Activity::Standing | fsm::Activity::Starting => osc::cassie_objectives::mode::STAND as u8,
            _ => crate::mode_index(info.mode) as u8,
        };
        self.alpha = info.alpha;
        self.impact_foot = impact_foot.map_or(-1, |k| k as i8);
        self.u = *u;
        self.qp_status = match info.status {
            osc::QpStatus::Solved => 0,
            osc::QpStatus::AlmostSolved => 1,
            osc::QpStatus::MaxIterations => 2,
            osc::QpStatus::Infeasible => 3,
            osc::QpStatus::NumericalError => 4,
            osc::QpStatus::NanInput => 5,
        };
        self.command_kind = match info.command {
            osc::Command::Qp => 0,
            osc::Command::DecayingLastGood => 1,
            osc::Command::Damping => 2,
        };
        self.iterations = info.iterations;
        self.qp_path = info.qp_path.code();
        self.solve_time = solve_time;
        self.contact_forces.copy_from_slice(osc.solution().lambda_c.as_slice());
        for (k, (rep, r)) in osc.reports().iter().zip(refs).enumerate().take(self.objectives.len()) {
            let o = &mut self.objectives[k];
            if !rep.active {
                *o = ObjectiveRecord::default();
                continue;
            }
            o.active = true;
            o.y_des = arr(&r.y);
            o.error = arr(&rep.eval.position_error);
            o.ydot = arr(&rep.eval.ydot);
            o.ydot_des = arr(&rep.ydot_des);
            o.feedback_raw = arr(&rep.feedback_raw);
            o.feedback_projected = arr(&rep.feedback_projected);
            o.yddot_cmd = arr(&rep.yddot_cmd);
        }
    }
}
