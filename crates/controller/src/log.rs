//! The tick record as an MCAP channel (`/controller/tick`, JSON), written by `mcap-log`'s writer
//! thread: the tick only copies the record into a preallocated queue.

use mcap_log::{JsonObject, LogRecord};
use osc::cassie_objectives::index;

use crate::record::TickRecord;

/// Objective names in record order (`osc::cassie_objectives::index`).
pub const OBJECTIVE_NAMES: [&str; index::COUNT] = [
    "pelvis_trans_left_stance",
    "pelvis_trans_right_stance",
    "pelvis_rot",
    "left_foot",
    "right_foot",
    "left_toe",
    "right_toe",
    "hip_yaw_left",
    "hip_yaw_right",
    "pelvis_stand",
];

const SCHEMA: &str = r#"{
  "title": "cassie.ControllerTick",
  "description": "One 1 kHz tick of the running controller. Objective values are in the pelvis yaw frame; unused axes are 0.",
  "type": "object",
  "properties": {
    "t": {"type": "number", "description": "time (s)"},
    "q": {"type": "array", "items": {"type": "number"}, "description": "configuration (23): pelvis pos, quat wxyz, 16 joints"},
    "v": {"type": "array", "items": {"type": "number"}, "description": "velocity (22): pelvis lin (world), ang (body), 16 rates"},
    "command": {"type": "array", "items": {"type": "number"}, "description": "filtered command vx, vy (m/s), yaw rate (rad/s)"},
    "mode": {"type": "integer", "description": "0 LS, 1 LF, 2 RS, 3 RF, 4 standing (double support)"},
    "activity": {"type": "integer", "description": "0 standing, 1 starting, 2 running, 3 stopping, 4 settling"},
    "ramp": {"type": "number", "description": "start ramp of the first strides, 0..1"},
    "speed_correction": {"type": "array", "items": {"type": "number"}, "description": "speed integral's correction to the footstep's velocity command, sagittal and lateral (m/s, yaw frame)"},
    "footstep_offset": {"type": "array", "items": {"type": "number"}, "description": "footstep height offset learned from each foot's touchdown timing, left and right (m, negative = deeper)"},
    "toe_offset": {"type": "array", "items": {"type": "number"}, "description": "swing toe target offset learned from each sole's tilt at its sensed landings, left and right (rad)"},
    "alpha": {"type": "number", "description": "projection blend"},
    "impact_foot": {"type": "integer", "description": "0 left, 1 right, -1 none"},
    "u": {"type": "array", "items": {"type": "number"}, "description": "motor torques (N m), motor order"},
    "qp_status": {"type": "integer", "description": "0 solved, 1 almost, 2 max iter, 3 infeasible, 4 numerical, 5 NaN input"},
    "command_kind": {"type": "integer", "description": "0 QP, 1 decaying last good, 2 damping"},
    "iterations": {"type": "integer", "description": "QP solver iterations (summed over solver calls)"},
    "qp_path": {"type": "integer", "description": "0 unconstrained optimum (no solver call), 1 without input limits, 2 full, 3 without limits then full, 4 active-set warm path (no solver call)"},
    "solve_time": {"type": "number", "description": "OSC update wall time (s)"},
    "contact_wait": {"type": "array", "items": {"type": "number"}, "description": "per foot (left, right): 1 while its stance has begun on the clock without its contact sensed and the QP keeps it swinging (controller.stance_contact_wait)"},
    "contact_forces": {"type": "array", "items": {"type": "number"}, "description": "QP contact forces (N, yaw frame): left front, left rear, right front, right rear x (x, y, z)"},
    "swing_times": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}, "description": "swing spline knot times (s) [left, right] x 3; null: none"},
    "swing_knots": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}, "description": "swing spline knots (m, yaw frame, relative to the pelvis): left liftoff, mid, target, then right; null: none"},
    "objectives": {"type": "object", "additionalProperties": {
      "type": "object",
      "properties": {
        "active": {"type": "boolean"},
        "y_des": {"type": "array", "items": {"type": "number"}},
        "error": {"type": "array", "items": {"type": "number"}},
        "ydot": {"type": "array", "items": {"type": "number"}},
        "ydot_des": {"type": "array", "items": {"type": "number"}},
        "feedback_raw": {"type": "array", "items": {"type": "number"}},
        "feedback_projected": {"type": "array", "items": {"type": "number"}},
        "yddot_cmd": {"type": "array", "items": {"type": "number"}}
      }}}
  }
}"#;

impl LogRecord for TickRecord {
    const TOPIC: &'static str = "/controller/tick";
    const SCHEMA_NAME: &'static str = "cassie.ControllerTick";

    fn json_schema() -> &'static str {
        SCHEMA
    }

    fn write_json(&self, out: &mut Vec<u8>) {
        let mut o = JsonObject::new(out);
        o.f64("t", self.t)
            .f64s("q", &self.q)
            .f64s("v", &self.v)
            .f64s("command", &self.command)
            .u64("mode", u64::from(self.mode))
            .u64("activity", u64::from(self.activity))
            .f64("ramp", self.ramp)
            .f64s("speed_correction", &self.speed_correction)
            .f64s("footstep_offset", &self.footstep_offset)
            .f64s("toe_offset", &self.toe_offset)
            .f64("alpha", self.alpha)
            .i64("impact_foot", i64::from(self.impact_foot))
            .f64s("u", &self.u)
            .u64("qp_status", u64::from(self.qp_status))
            .u64("command_kind", u64::from(self.command_kind))
            .u64("iterations", u64::from(self.iterations))
            .u64("qp_path", u64::from(self.qp_path))
            .f64("solve_time", self.solve_time)
            .f64s("contact_wait", &self.contact_wait.map(|w| if w { 1.0 } else { 0.0 }))
            .f64s("contact_forces", &self.contact_forces);
        let mut times = [[f64::NAN; 3]; 2];
        let mut knots = [[f64::NAN; 3]; 6];
        for (k, s) in self.swing.iter().enumerate() {
            if let Some(s) = s {
                times[k] = s.times();
                for (j, p) in s.knots().iter().enumerate() {
                    knots[3 * k + j] = [p.x, p.y, p.z];
                }
            }
        }
        o.f64_rows("swing_times", &times).f64_rows("swing_knots", &knots);
        o.end();
        // Re-open the object to append the nested objectives (JsonObject writes flat objects).
        out.pop();
        out.extend_from_slice(b",\"objectives\":{");
        for (k, (name, r)) in OBJECTIVE_NAMES.iter().zip(self.objectives.iter()).enumerate() {
            if k > 0 {
                out.push(b',');
            }
            out.push(b'"');
            out.extend_from_slice(name.as_bytes());
            out.extend_from_slice(b"\":");
            let mut e = JsonObject::new(out);
            e.bool("active", r.active)
                .f64s("y_des", &r.y_des)
                .f64s("error", &r.error)
                .f64s("ydot", &r.ydot)
                .f64s("ydot_des", &r.ydot_des)
                .f64s("feedback_raw", &r.feedback_raw)
                .f64s("feedback_projected", &r.feedback_projected)
                .f64s("yddot_cmd", &r.yddot_cmd);
            e.end();
        }
        out.extend_from_slice(b"}}");
    }
}
