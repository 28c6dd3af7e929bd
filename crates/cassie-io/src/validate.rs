//! Value checks applied by `decode`: every float finite, encoders within their ranges (plus a
//! margin), IMU within the sensor's plausible range. Errors name the field in Agility's C
//! spelling (`leftLeg.kneeDrive.position`).

use crate::types::{CassieOut, CassieUserIn, ElmoOut, FLAG_NAMES, LegOut};
use core::fmt;

/// A field of `cassie_out_t` / `cassie_user_in_t`, spelled as in Agility's C headers, with the
/// array index where the field is an array.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Field {
    /// Dotted C path, e.g. `pelvis.vectorNav.orientation`.
    pub name: &'static str,
    /// Element index for array fields.
    pub index: Option<u8>,
}

impl Field {
    const fn scalar(name: &'static str) -> Self {
        Self { name, index: None }
    }
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.index {
            Some(i) => write!(f, "{}[{i}]", self.name),
            None => f.write_str(self.name),
        }
    }
}

/// Why a packet was rejected.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum DecodeError {
    /// The buffer is not exactly the packed length.
    #[error("wrong packet length: expected {expected} bytes, got {got}")]
    WrongLength {
        /// Expected length (bytes).
        expected: usize,
        /// Received length (bytes).
        got: usize,
    },
    /// A float is NaN or ±inf.
    #[error("{field} is not finite ({value})")]
    NonFinite {
        /// The offending field.
        field: Field,
        /// Its value.
        value: f64,
    },
    /// A C `bool` field ([`crate::types::Flag`]) holds a byte other than 0 or 1.
    #[error("{field} is a bool but holds the byte {value:#04x} (only 0 or 1 are valid)")]
    BadFlag {
        /// The offending field.
        field: Field,
        /// The byte found.
        value: u8,
    },
    /// A value is outside its plausible range.
    #[error("{field} = {value} is outside [{min}, {max}]")]
    OutOfRange {
        /// The offending field.
        field: Field,
        /// Its value (for vectors: the norm).
        value: f64,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
}

const DEG: f64 = core::f64::consts::PI / 180.0;

/// Motor (joint-side) position ranges (rad), Agility motor order, from OSU `cassie.xml` joint
/// ranges (spec §4): roll −15…22.5° (right mirrored: −22.5…15°), yaw ±22.5°, pitch −50…80°,
/// knee −164…−37°, foot −140…−30°.
pub const MOTOR_RANGE: [[f64; 2]; 10] = [
    [-15.0 * DEG, 22.5 * DEG],
    [-22.5 * DEG, 22.5 * DEG],
    [-50.0 * DEG, 80.0 * DEG],
    [-164.0 * DEG, -37.0 * DEG],
    [-140.0 * DEG, -30.0 * DEG],
    [-22.5 * DEG, 15.0 * DEG],
    [-22.5 * DEG, 22.5 * DEG],
    [-50.0 * DEG, 80.0 * DEG],
    [-164.0 * DEG, -37.0 * DEG],
    [-140.0 * DEG, -30.0 * DEG],
];

/// Joint-encoder position ranges (rad), order shin, tarsus, foot (same for both legs):
/// shin (knee spring) ±20°, tarsus 50…170°, foot −140…−30°.
pub const JOINT_RANGE: [[f64; 2]; 3] = [[-20.0 * DEG, 20.0 * DEG], [50.0 * DEG, 170.0 * DEG], [-140.0 * DEG, -30.0 * DEG]];

/// Thresholds for [`validate_out`]. Plain data; [`OutLimits::default`] gives the values below.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutLimits {
    /// Added on both sides of [`MOTOR_RANGE`] and [`JOINT_RANGE`] (rad). Default 0.2 (≈ 11°):
    /// hard stops sit a little outside the model ranges.
    pub position_margin: f64,
    /// Largest plausible |velocity| of any motor or joint encoder (rad/s). Default 100: a sensor
    /// plausibility bound, far above the safety layer's 20 rad/s trip.
    pub max_velocity: f64,
    /// Largest plausible gyro norm (rad/s). Default 35 (the estimator's `max_gyro`).
    pub max_gyro: f64,
    /// Largest plausible accelerometer norm (m/s²). Default 160 (the estimator's `max_accel`).
    pub max_accel: f64,
    /// Allowed | |q| − 1 | of the orientation quaternion. Default 0.1.
    pub quat_norm_tolerance: f64,
    /// Judge the IMU per field: [`validate_out`] (hence the transports) leaves the IMU's fields
    /// out, and the receiver checks them with [`validate_imu`], so that a saturated
    /// accelerometer does not throw away the encoders of the same packet. Default false (a bad
    /// IMU field rejects the packet); the robot binary sets it.
    pub imu_per_field: bool,
}

impl Default for OutLimits {
    fn default() -> Self {
        Self { position_margin: 0.2, max_velocity: 100.0, max_gyro: 35.0, max_accel: 160.0, quat_norm_tolerance: 0.1, imu_per_field: false }
    }
}

macro_rules! drive_names {
    ($l:literal, $d:literal) => {
        [
            concat!($l, ".", $d, ".position"),
            concat!($l, ".", $d, ".velocity"),
            concat!($l, ".", $d, ".torque"),
            concat!($l, ".", $d, ".driveTemperature"),
            concat!($l, ".", $d, ".dcLinkVoltage"),
            concat!($l, ".", $d, ".torqueLimit"),
            concat!($l, ".", $d, ".gearRatio"),
        ]
    };
}

macro_rules! leg_names {
    ($l:literal) => {
        LegNames {
            drives: [
                drive_names!($l, "hipRollDrive"),
                drive_names!($l, "hipYawDrive"),
                drive_names!($l, "hipPitchDrive"),
                drive_names!($l, "kneeDrive"),
                drive_names!($l, "footDrive"),
            ],
            joints: [
                [concat!($l, ".shinJoint.position"), concat!($l, ".shinJoint.velocity")],
                [concat!($l, ".tarsusJoint.position"), concat!($l, ".tarsusJoint.velocity")],
                [concat!($l, ".footJoint.position"), concat!($l, ".footJoint.velocity")],
            ],
        }
    };
}

struct LegNames {
    drives: [[&'static str; 7]; 5],
    joints: [[&'static str; 2]; 3],
}

const LEGS: [LegNames; 2] = [leg_names!("leftLeg"), leg_names!("rightLeg")];

fn finite(field: Field, value: f64) -> Result<(), DecodeError> {
    if value.is_finite() { Ok(()) } else { Err(DecodeError::NonFinite { field, value }) }
}

fn finite_all(name: &'static str, xs: &[f64]) -> Result<(), DecodeError> {
    for (i, &x) in xs.iter().enumerate() {
        finite(Field { name, index: Some(i as u8) }, x)?;
    }
    Ok(())
}

fn within(field: Field, value: f64, min: f64, max: f64) -> Result<(), DecodeError> {
    if (min..=max).contains(&value) { Ok(()) } else { Err(DecodeError::OutOfRange { field, value, min, max }) }
}

fn norm(xs: &[f64]) -> f64 {
    xs.iter().map(|x| x * x).sum::<f64>().sqrt()
}

fn elmo_values(d: &ElmoOut) -> [f64; 7] {
    [d.position, d.velocity, d.torque, d.drive_temperature, d.dc_link_voltage, d.torque_limit, d.gear_ratio]
}

fn check_leg(leg: &LegOut, names: &LegNames, motor_range: &[[f64; 2]], lim: &OutLimits) -> Result<(), DecodeError> {
    let m = lim.position_margin;
    for ((d, n), r) in leg.drives().into_iter().zip(&names.drives).zip(motor_range) {
        let vals = elmo_values(d);
        for (&v, &name) in vals.iter().zip(n) {
            finite(Field::scalar(name), v)?;
        }
        within(Field::scalar(n[0]), d.position, r[0] - m, r[1] + m)?;
        within(Field::scalar(n[1]), d.velocity, -lim.max_velocity, lim.max_velocity)?;
    }
    for ((j, n), r) in leg.joints().into_iter().zip(&names.joints).zip(&JOINT_RANGE) {
        finite(Field::scalar(n[0]), j.position)?;
        finite(Field::scalar(n[1]), j.velocity)?;
        within(Field::scalar(n[0]), j.position, r[0] - m, r[1] + m)?;
        within(Field::scalar(n[1]), j.velocity, -lim.max_velocity, lim.max_velocity)?;
    }
    Ok(())
}

/// Checks every float of `out` for NaN/inf, motor and joint-encoder positions against
/// [`MOTOR_RANGE`]/[`JOINT_RANGE`] ± margin, velocities, gyro and accelerometer norms and the
/// quaternion norm, and every [`crate::types::Flag`] byte. Returns the first failure.
/// With [`OutLimits::imu_per_field`] the IMU's fields ([`validate_imu`]) are left out.
/// Allocation-free.
pub fn validate_out(out: &CassieOut, lim: &OutLimits) -> Result<(), DecodeError> {
    validate_flags(out)?;
    let p = &out.pelvis;
    let t = &p.target_pc;
    finite(Field::scalar("pelvis.targetPc.taskExecutionTime"), t.task_execution_time)?;
    finite(Field::scalar("pelvis.targetPc.cpuTemperature"), t.cpu_temperature)?;
    let b = &p.battery;
    finite(Field::scalar("pelvis.battery.stateOfCharge"), b.state_of_charge)?;
    finite_all("pelvis.battery.voltage", &b.voltage)?;
    finite(Field::scalar("pelvis.battery.current"), b.current)?;
    finite_all("pelvis.battery.temperature", &b.temperature)?;
    finite_all("pelvis.radio.channel", &p.radio.channel)?;
    finite(Field::scalar("pelvis.vtmTemperature"), p.vtm_temperature)?;
    if !lim.imu_per_field {
        validate_imu(out, lim).first()?;
    }
    check_leg(&out.left_leg, &LEGS[0], &MOTOR_RANGE[..5], lim)?;
    check_leg(&out.right_leg, &LEGS[1], &MOTOR_RANGE[5..], lim)?;
    Ok(())
}

/// The verdict on each of the IMU's (`pelvis.vectorNav`) fields, from [`validate_imu`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuCheck {
    /// `angularVelocity`: finite, norm ≤ [`OutLimits::max_gyro`].
    pub gyro: Result<(), DecodeError>,
    /// `linearAcceleration`: finite, norm ≤ [`OutLimits::max_accel`].
    pub accel: Result<(), DecodeError>,
    /// `orientation`: finite, | |q| − 1 | ≤ [`OutLimits::quat_norm_tolerance`].
    pub orientation: Result<(), DecodeError>,
    /// `pressure`, `temperature`, `magneticField`: finite (nothing downstream reads them).
    pub aux: Result<(), DecodeError>,
}

impl ImuCheck {
    /// The first failure, in the order gyro, accel, orientation, aux.
    pub fn first(&self) -> Result<(), DecodeError> {
        self.gyro?;
        self.accel?;
        self.orientation?;
        self.aux
    }
    /// Every field is good.
    pub fn all_ok(&self) -> bool {
        self.first().is_ok()
    }
}

/// Checks the IMU's fields one by one ([`ImuCheck`]): a bad gyro says nothing about the
/// accelerometer, and no IMU field says anything about the encoders. Allocation-free.
pub fn validate_imu(out: &CassieOut, lim: &OutLimits) -> ImuCheck {
    let v = &out.pelvis.vector_nav;
    let gyro = finite_all("pelvis.vectorNav.angularVelocity", &v.angular_velocity)
        .and_then(|()| within(Field::scalar("pelvis.vectorNav.angularVelocity"), norm(&v.angular_velocity), 0.0, lim.max_gyro));
    let accel = finite_all("pelvis.vectorNav.linearAcceleration", &v.linear_acceleration)
        .and_then(|()| within(Field::scalar("pelvis.vectorNav.linearAcceleration"), norm(&v.linear_acceleration), 0.0, lim.max_accel));
    let tol = lim.quat_norm_tolerance;
    let orientation = finite_all("pelvis.vectorNav.orientation", &v.orientation)
        .and_then(|()| within(Field::scalar("pelvis.vectorNav.orientation"), norm(&v.orientation), 1.0 - tol, 1.0 + tol));
    let aux = finite(Field::scalar("pelvis.vectorNav.pressure"), v.pressure)
        .and_then(|()| finite(Field::scalar("pelvis.vectorNav.temperature"), v.temperature))
        .and_then(|()| finite_all("pelvis.vectorNav.magneticField", &v.magnetic_field));
    ImuCheck { gyro, accel, orientation, aux }
}

/// Checks that every [`crate::types::Flag`] of `out` is 0 or 1 (else [`DecodeError::BadFlag`]).
pub fn validate_flags(out: &CassieOut) -> Result<(), DecodeError> {
    for (&value, &name) in out.flags().iter().zip(&FLAG_NAMES) {
        if value > 1 {
            return Err(DecodeError::BadFlag { field: Field::scalar(name), value });
        }
    }
    Ok(())
}

/// Checks that every torque of `u` is finite. Magnitudes are not checked here: the robot's core
/// clamps to `torqueLimit`, and the controller side clamps with
/// [`CassieUserIn::from_motor_torques_clamped`].
pub fn validate_user_in(u: &CassieUserIn) -> Result<(), DecodeError> {
    finite_all("torque", &u.torque)
}
