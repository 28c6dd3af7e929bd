//! Conversions between Agility's structs and the model's coordinates.
//!
//! The model (MuJoCo free-joint convention) has q (23) = [pelvis position (world, m),
//! quaternion w x y z, 16 joint angles] and v (22) = [linear velocity (world), angular velocity
//! (body), 16 joint rates]. Joints per leg, left first ([`joint`]): hip roll, hip yaw, hip pitch,
//! knee, knee spring (`knee_joint_*`, Agility's shin), ankle (`ankle_joint_*`, tarsus), heel spring
//! (`ankle_spring_joint_*`), toe. Motors: left roll, yaw, pitch, knee, toe, then right — the same
//! order as Agility's `torque[10]`.
//!
//! Signs and offsets (spec §4): Agility reports every angle joint side with MuJoCo's qpos zeros and
//! signs, for both legs (the legs share joint axes, so a mirrored pose flips hip roll and yaw), so
//! the mapping is the identity: no sign flip, no offset, no gear ratio. Per-robot calibration
//! offsets (DAIR's `joint_offset_yaml`; the robot binary's `config/robot.toml`) are a validated
//! [`JointOffsets`], applied by [`CassieOut::joint_state_with_offsets`]: q = measured + offset.
//! **The heel spring is not measured**: its slot is 0 here, flagged by [`MEASURED`]; the estimator
//! solves it from the four-bar (or reads it in simulation).

use crate::types::{CassieOut, CassieUserIn};

/// Number of model joints (excluding the floating base).
pub const NUM_JOINTS: usize = 16;
/// Number of motors.
pub const NUM_MOTORS: usize = 10;
/// Model q dimension.
pub const NQ: usize = 23;
/// Model v dimension.
pub const NV: usize = 22;
/// First joint entry in q (after position and quaternion).
pub const Q_JOINT_START: usize = 7;
/// First joint entry in v (after linear and angular velocity).
pub const V_JOINT_START: usize = 6;

/// Joint indices within one leg's block of 8; add [`joint::PER_LEG`] for the right leg.
pub mod joint {
    /// Hip roll.
    pub const HIP_ROLL: usize = 0;
    /// Hip yaw.
    pub const HIP_YAW: usize = 1;
    /// Hip pitch.
    pub const HIP_PITCH: usize = 2;
    /// Knee (motor).
    pub const KNEE: usize = 3;
    /// Knee spring (`knee_joint_*`, Agility's `shinJoint`).
    pub const KNEE_SPRING: usize = 4;
    /// Ankle (`ankle_joint_*`, Agility's `tarsusJoint`).
    pub const ANKLE: usize = 5;
    /// Heel spring (`ankle_spring_joint_*`), not measured on the robot.
    pub const HEEL_SPRING: usize = 6;
    /// Toe (`toe_*`, driven by the foot motor).
    pub const TOE: usize = 7;
    /// Joints per leg.
    pub const PER_LEG: usize = 8;
}

/// Model joint index (0..16) of each motor, in motor order.
pub const MOTOR_JOINT: [usize; NUM_MOTORS] = [0, 1, 2, 3, 7, 8, 9, 10, 11, 15];
/// Gear ratio per motor of one leg (roll, yaw, pitch, knee, foot): 25, 25, 16, 16, 50.
pub const GEAR_RATIO: [f64; 5] = [25.0, 25.0, 16.0, 16.0, 50.0];
/// Joint-side torque limit per motor of one leg (N·m), Agility's `torqueLimit` (spec §4).
pub const TORQUE_LIMIT: [f64; 5] = [140.63, 140.63, 216.16, 216.16, 45.14];
/// Whether each model joint is measured by the robot (false for both heel springs).
pub const MEASURED: [bool; NUM_JOINTS] = {
    let mut m = [true; NUM_JOINTS];
    m[joint::HEEL_SPRING] = false;
    m[joint::PER_LEG + joint::HEEL_SPRING] = false;
    m
};
/// IMU (VectorNav) position in the pelvis frame (m); its axes are the pelvis axes.
pub const IMU_POSITION_IN_PELVIS: [f64; 3] = [0.03155, 0.0, -0.07996];

/// Model joint names in model order (the names of `cassie.urdf` / `cassie.xml`).
pub const JOINT_NAMES: [&str; NUM_JOINTS] = [
    "hip_roll_left",
    "hip_yaw_left",
    "hip_pitch_left",
    "knee_left",
    "knee_joint_left",
    "ankle_joint_left",
    "ankle_spring_joint_left",
    "toe_left",
    "hip_roll_right",
    "hip_yaw_right",
    "hip_pitch_right",
    "knee_right",
    "knee_joint_right",
    "ankle_joint_right",
    "ankle_spring_joint_right",
    "toe_right",
];

/// Largest accepted |calibration offset| (rad), ≈ 17°: an encoder re-mounted by a tooth or two
/// is a few degrees; anything near this is a wrong unit (degrees) or a wrong joint.
pub const MAX_JOINT_OFFSET: f64 = 0.3;

/// Per-robot encoder calibration offsets (rad), model order: the model angle is the measured
/// angle plus the offset. Built only through [`JointOffsets::new`] (validated) or
/// [`JointOffsets::ZERO`] (the default: no correction).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointOffsets([f64; NUM_JOINTS]);

/// Why offsets were refused by [`JointOffsets::new`]. Joints are named as in [`JOINT_NAMES`].
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum JointOffsetError {
    /// Not one value per model joint.
    #[error("expected {expected} joint offsets (model order, hip_roll_left … toe_right), got {got}")]
    WrongLength {
        /// [`NUM_JOINTS`].
        expected: usize,
        /// Values given.
        got: usize,
    },
    /// An offset is NaN or ±inf.
    #[error("joint offset of {joint} is not finite ({value})")]
    NonFinite {
        /// The joint.
        joint: &'static str,
        /// Its value.
        value: f64,
    },
    /// |offset| above [`MAX_JOINT_OFFSET`].
    #[error("joint offset of {joint} = {value} rad exceeds ±{max} rad (degrees given as radians?)")]
    TooLarge {
        /// The joint.
        joint: &'static str,
        /// Its value (rad).
        value: f64,
        /// The bound (rad).
        max: f64,
    },
    /// A non-zero offset on a joint the robot does not measure (the heel springs).
    #[error("joint offset of {joint} = {value} rad: the robot does not measure that joint (must be 0)")]
    Unmeasured {
        /// The joint.
        joint: &'static str,
        /// Its value (rad).
        value: f64,
    },
}

impl JointOffsets {
    /// No correction.
    pub const ZERO: Self = Self([0.0; NUM_JOINTS]);

    /// Offsets (rad) in model order: exactly [`NUM_JOINTS`] values, each finite, within
    /// ±[`MAX_JOINT_OFFSET`], and 0 on the unmeasured heel springs.
    ///
    /// ```
    /// # use cassie_io::model::*;
    /// let mut v = [0.0; NUM_JOINTS];
    /// v[joint::KNEE] = 0.02;
    /// assert_eq!(JointOffsets::new(&v)?.as_array()[joint::KNEE], 0.02);
    /// v[joint::PER_LEG + joint::TOE] = 5.0; // degrees, by mistake
    /// assert!(matches!(JointOffsets::new(&v), Err(JointOffsetError::TooLarge { joint: "toe_right", .. })));
    /// # Ok::<(), JointOffsetError>(())
    /// ```
    pub fn new(values: &[f64]) -> Result<Self, JointOffsetError> {
        if values.len() != NUM_JOINTS {
            return Err(JointOffsetError::WrongLength { expected: NUM_JOINTS, got: values.len() });
        }
        let mut out = [0.0; NUM_JOINTS];
        for (i, (&value, slot)) in values.iter().zip(out.iter_mut()).enumerate() {
            let joint = JOINT_NAMES[i];
            if !value.is_finite() {
                return Err(JointOffsetError::NonFinite { joint, value });
            }
            if value.abs() > MAX_JOINT_OFFSET {
                return Err(JointOffsetError::TooLarge { joint, value, max: MAX_JOINT_OFFSET });
            }
            if !MEASURED[i] && value != 0.0 {
                return Err(JointOffsetError::Unmeasured { joint, value });
            }
            *slot = value;
        }
        Ok(Self(out))
    }

    /// The offsets (rad), model order.
    pub fn as_array(&self) -> &[f64; NUM_JOINTS] {
        &self.0
    }
}

/// Joint-side torque limit of motor `i` (motor order).
pub fn torque_limit(i: usize) -> f64 {
    TORQUE_LIMIT[i % 5]
}

/// Joint angles and rates in model order (rad, rad/s); heel springs 0 (see [`MEASURED`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointState {
    /// Joint angles (rad), model order.
    pub position: [f64; NUM_JOINTS],
    /// Joint rates (rad/s), model order.
    pub velocity: [f64; NUM_JOINTS],
}

/// The IMU reading, in the frames the estimator expects.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Imu {
    /// Angular velocity (rad/s), IMU = pelvis frame.
    pub gyro: [f64; 3],
    /// Specific force (m/s²), IMU frame, gravity included (+9.81 on z when level at rest).
    pub accel: [f64; 3],
    /// Orientation quaternion [w, x, y, z], pelvis relative to a z-up world (yaw reference of
    /// the hardware undocumented).
    pub orientation_wxyz: [f64; 4],
}

impl CassieOut {
    /// Joint state in model order: motors for roll, yaw, pitch, knee and toe (the foot motor's
    /// encoder is finer than the foot joint encoder), joint encoders for knee spring (shin) and
    /// ankle (tarsus); heel spring 0.
    pub fn joint_state(&self) -> JointState {
        let mut js = JointState::default();
        for (k, leg) in [&self.left_leg, &self.right_leg].into_iter().enumerate() {
            let o = k * joint::PER_LEG;
            let d = leg.drives();
            for (m, idx) in [joint::HIP_ROLL, joint::HIP_YAW, joint::HIP_PITCH, joint::KNEE, joint::TOE].into_iter().enumerate() {
                js.position[o + idx] = d[m].position;
                js.velocity[o + idx] = d[m].velocity;
            }
            js.position[o + joint::KNEE_SPRING] = leg.shin_joint.position;
            js.velocity[o + joint::KNEE_SPRING] = leg.shin_joint.velocity;
            js.position[o + joint::ANKLE] = leg.tarsus_joint.position;
            js.velocity[o + joint::ANKLE] = leg.tarsus_joint.velocity;
        }
        js
    }

    /// [`CassieOut::joint_state`] with per-robot calibration: position = measured + offset (rad),
    /// model order; velocities unchanged. With [`JointOffsets::ZERO`] it equals `joint_state()`.
    pub fn joint_state_with_offsets(&self, offsets: &JointOffsets) -> JointState {
        let mut js = self.joint_state();
        js.position.iter_mut().zip(offsets.as_array()).for_each(|(p, o)| *p += o);
        js
    }

    /// Inverse of [`CassieOut::joint_state_with_offsets`] for simulators playing a miscalibrated
    /// robot: writes `js` (model angles) as the encoders would read them (model − offset).
    pub fn set_joint_state_with_offsets(&mut self, js: &JointState, offsets: &JointOffsets) {
        let mut raw = *js;
        raw.position.iter_mut().zip(offsets.as_array()).for_each(|(p, o)| *p -= o);
        self.set_joint_state(&raw);
    }

    /// Writes the 16 joint entries of q (`q[7..23]`) and v (`v[6..22]`); the floating base is
    /// left untouched (the estimator's job), as are the heel-spring entries.
    pub fn write_joints_to_qv(&self, q: &mut [f64; NQ], v: &mut [f64; NV]) {
        let js = self.joint_state();
        for i in (0..NUM_JOINTS).filter(|&i| MEASURED[i]) {
            q[Q_JOINT_START + i] = js.position[i];
            v[V_JOINT_START + i] = js.velocity[i];
        }
    }

    /// Inverse of [`CassieOut::joint_state`] for simulators and mocks: writes motors and joint
    /// encoders (the toe goes to both the foot motor and `footJoint`); heel springs are ignored.
    pub fn set_joint_state(&mut self, js: &JointState) {
        for (k, leg) in [&mut self.left_leg, &mut self.right_leg].into_iter().enumerate() {
            let o = k * joint::PER_LEG;
            let idx = [joint::HIP_ROLL, joint::HIP_YAW, joint::HIP_PITCH, joint::KNEE, joint::TOE];
            for (d, i) in leg.drives_mut().into_iter().zip(idx) {
                d.position = js.position[o + i];
                d.velocity = js.velocity[o + i];
            }
            leg.shin_joint.position = js.position[o + joint::KNEE_SPRING];
            leg.shin_joint.velocity = js.velocity[o + joint::KNEE_SPRING];
            leg.tarsus_joint.position = js.position[o + joint::ANKLE];
            leg.tarsus_joint.velocity = js.velocity[o + joint::ANKLE];
            leg.foot_joint.position = js.position[o + joint::TOE];
            leg.foot_joint.velocity = js.velocity[o + joint::TOE];
        }
    }

    /// The IMU reading (copies `pelvis.vectorNav`; frames unchanged, see [`Imu`]).
    pub fn imu(&self) -> Imu {
        let v = &self.pelvis.vector_nav;
        Imu { gyro: v.angular_velocity, accel: v.linear_acceleration, orientation_wxyz: v.orientation }
    }

    /// Writes an IMU reading into `pelvis.vectorNav` (simulators and mocks).
    pub fn set_imu(&mut self, imu: &Imu) {
        let v = &mut self.pelvis.vector_nav;
        v.angular_velocity = imu.gyro;
        v.linear_acceleration = imu.accel;
        v.orientation = imu.orientation_wxyz;
    }
}

/// Why a torque command was refused by [`CassieUserIn::from_motor_torques`].
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum TorqueError {
    /// A torque is NaN or ±inf.
    #[error("torque[{index}] is not finite ({value})")]
    NonFinite {
        /// Motor index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A torque exceeds the joint-side limit.
    #[error("torque[{index}] = {value} N·m exceeds the limit ±{limit} N·m")]
    OverLimit {
        /// Motor index.
        index: usize,
        /// Its value (N·m).
        value: f64,
        /// The limit (N·m).
        limit: f64,
    },
}

/// Gathers the 10 actuated entries (motor order) of a 16-joint generalized force (model order).
pub fn motor_torques_from_joint_forces(tau: &[f64; NUM_JOINTS]) -> [f64; NUM_MOTORS] {
    MOTOR_JOINT.map(|j| tau[j])
}

/// Converts motor-side (rotor) torques to joint-side torques: τ_joint = gear · τ_motor.
pub fn motor_side_to_joint_side(tau_motor: &[f64; NUM_MOTORS]) -> [f64; NUM_MOTORS] {
    let mut out = *tau_motor;
    out.iter_mut().enumerate().for_each(|(i, t)| *t *= GEAR_RATIO[i % 5]);
    out
}

/// Converts joint-side torques to motor-side torques: τ_motor = τ_joint / gear.
pub fn joint_side_to_motor_side(tau_joint: &[f64; NUM_MOTORS]) -> [f64; NUM_MOTORS] {
    let mut out = *tau_joint;
    out.iter_mut().enumerate().for_each(|(i, t)| *t /= GEAR_RATIO[i % 5]);
    out
}

impl CassieUserIn {
    /// Command from joint-side torques in motor order (N·m; `cassie_user_in_t` is joint side, so
    /// no gear ratio). Refuses NaN/inf and |τ| above [`TORQUE_LIMIT`]. Telemetry zero.
    pub fn from_motor_torques(tau: &[f64; NUM_MOTORS]) -> Result<Self, TorqueError> {
        for (index, &value) in tau.iter().enumerate() {
            if !value.is_finite() {
                return Err(TorqueError::NonFinite { index, value });
            }
            let limit = torque_limit(index);
            if value.abs() > limit {
                return Err(TorqueError::OverLimit { index, value, limit });
            }
        }
        Ok(Self::from_motor_torques_unchecked(tau))
    }

    /// As [`CassieUserIn::from_motor_torques`], but NaN/inf become 0 and magnitudes are clamped
    /// to [`TORQUE_LIMIT`].
    pub fn from_motor_torques_clamped(tau: &[f64; NUM_MOTORS]) -> Self {
        let mut u = Self::from_motor_torques_unchecked(tau);
        for (i, t) in u.torque.iter_mut().enumerate() {
            let l = torque_limit(i);
            *t = if t.is_finite() { t.clamp(-l, l) } else { 0.0 };
        }
        u
    }

    /// Command from joint-side torques in motor order, copied as is.
    pub fn from_motor_torques_unchecked(tau: &[f64; NUM_MOTORS]) -> Self {
        Self { torque: *tau, telemetry: [0; 9] }
    }

    /// The command as a 16-joint generalized force in model order (zero on unactuated joints).
    pub fn joint_forces(&self) -> [f64; NUM_JOINTS] {
        let mut tau = [0.0; NUM_JOINTS];
        MOTOR_JOINT.iter().zip(&self.torque).for_each(|(&j, &t)| tau[j] = t);
        tau
    }
}
