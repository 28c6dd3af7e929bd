//! Validity per field, not per packet: the IMU's fields are judged one by one
//! ([`cassie_io::validate_imu`]), and a bad IMU field spoils only the IMU sample, never the
//! encoders of the same packet.
//!
//! * A finite reading beyond the sensor bound (an accelerometer passing 160 m/s² at an impact) is
//!   **clipped** to the bound, direction kept: that is what a real IMU does when it saturates.
//! * A non-finite reading is **skipped**: the last good reading of that vector is held.
//! * Either way the packet stays good (the estimator propagates on the clipped or held value and
//!   corrects with the encoders), for at most `bad_limit` packets in a row; beyond that the
//!   packet counts as bad data (the fallback, then damping).
//! * The orientation is read only to initialise the estimator: a bad one blocks initialisation.
//!
//! [`FieldCounts`] counts bad fields by their C name for the exit summary. No heap.

use cassie_io::{DecodeError, ImuCheck, OutLimits};

/// Consecutive packets with a clipped or held IMU vector tolerated as good data. Default 40
/// (20 ms): longer than an impact's accelerometer spike (a few ms at 2 m/s), short enough that
/// a dead IMU reaches the fallback quickly.
pub const IMU_BAD_LIMIT: u32 = 40;

/// What [`ImuGuard::apply`] made of one packet's IMU.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ImuSample {
    /// Gyro to give the estimator (rad/s, IMU frame).
    pub gyro: [f64; 3],
    /// Accelerometer to give the estimator (m/s², IMU frame, gravity included).
    pub accel: [f64; 3],
    /// The gyro was clipped or held.
    pub gyro_bad: bool,
    /// The accelerometer was clipped or held.
    pub accel_bad: bool,
    /// The orientation passed its check.
    pub orientation_ok: bool,
    /// The sample may be used (a good or repaired reading, within `bad_limit` bad packets).
    pub usable: bool,
}

/// The IMU repair state: last good readings and the run of repaired packets.
#[derive(Clone, Copy, Debug)]
pub struct ImuGuard {
    last_gyro: Option<[f64; 3]>,
    last_accel: Option<[f64; 3]>,
    bad_run: u32,
    max_gyro: f64,
    max_accel: f64,
    bad_limit: u32,
}

/// Scales `x` to norm `max` (slightly inside, so that a `norm > max` check downstream passes).
fn clip(x: [f64; 3], max: f64) -> [f64; 3] {
    let n = (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt();
    let k = max * (1.0 - 1e-9) / n;
    if n > 0.0 && k < 1.0 { x.map(|c| c * k) } else { x }
}

fn repair(x: [f64; 3], check: &Result<(), DecodeError>, last: &mut Option<[f64; 3]>, max: f64) -> Option<([f64; 3], bool)> {
    match check {
        Ok(()) => {
            *last = Some(x);
            Some((x, false))
        }
        Err(DecodeError::OutOfRange { .. }) if x.iter().all(|c| c.is_finite()) => Some((clip(x, max), true)),
        Err(_) => last.map(|l| (l, true)),
    }
}

impl ImuGuard {
    /// Bounds: the smaller of the validation limits and the estimator's own (rad/s, m/s²).
    pub fn new(limits: &OutLimits, estimator_max_gyro: f64, estimator_max_accel: f64, bad_limit: u32) -> Self {
        Self {
            last_gyro: None,
            last_accel: None,
            bad_run: 0,
            max_gyro: limits.max_gyro.min(estimator_max_gyro),
            max_accel: limits.max_accel.min(estimator_max_accel),
            bad_limit,
        }
    }

    /// Judges one packet's IMU (`gyro`, `accel` as received, `check` from
    /// [`cassie_io::validate_imu`]).
    pub fn apply(&mut self, gyro: [f64; 3], accel: [f64; 3], check: &ImuCheck) -> ImuSample {
        let g = repair(gyro, &check.gyro, &mut self.last_gyro, self.max_gyro);
        let a = repair(accel, &check.accel, &mut self.last_accel, self.max_accel);
        let gyro_bad = g.is_none_or(|g| g.1);
        let accel_bad = a.is_none_or(|a| a.1);
        self.bad_run = if gyro_bad || accel_bad { self.bad_run.saturating_add(1) } else { 0 };
        let usable = g.is_some() && a.is_some() && self.bad_run <= self.bad_limit;
        ImuSample {
            gyro: g.map_or([0.0; 3], |g| g.0),
            accel: a.map_or([0.0; 3], |a| a.0),
            gyro_bad,
            accel_bad,
            orientation_ok: check.orientation.is_ok(),
            usable,
        }
    }

    /// Consecutive packets with a repaired IMU vector.
    pub fn bad_run(&self) -> u32 {
        self.bad_run
    }
}

/// Distinct field names counted by [`FieldCounts`]; further names go to `other`.
pub const FIELD_SLOTS: usize = 32;

/// Bad fields counted by name (C spelling, e.g. `pelvis.vectorNav.linearAcceleration`): fixed
/// capacity, no heap.
#[derive(Clone, Copy, Debug)]
pub struct FieldCounts {
    names: [&'static str; FIELD_SLOTS],
    counts: [u64; FIELD_SLOTS],
    len: usize,
    /// Counts of names beyond the capacity.
    pub other: u64,
}

impl Default for FieldCounts {
    fn default() -> Self {
        Self { names: [""; FIELD_SLOTS], counts: [0; FIELD_SLOTS], len: 0, other: 0 }
    }
}

impl FieldCounts {
    /// Counts one bad `name`.
    pub fn add(&mut self, name: &'static str) {
        if let Some(i) = self.names[..self.len].iter().position(|n| *n == name) {
            self.counts[i] += 1;
        } else if self.len < FIELD_SLOTS {
            self.names[self.len] = name;
            self.counts[self.len] = 1;
            self.len += 1;
        } else {
            self.other += 1;
        }
    }

    /// The count of `name` (0 if never bad).
    pub fn get(&self, name: &str) -> u64 {
        self.names[..self.len].iter().position(|n| *n == name).map_or(0, |i| self.counts[i])
    }

    /// (name, count) in order of first appearance.
    pub fn iter(&self) -> impl Iterator<Item = (&'static str, u64)> + '_ {
        self.names[..self.len].iter().copied().zip(self.counts[..self.len].iter().copied())
    }

    /// As a JSON object (`{"name":count,...}`; allocates: for the exit summary).
    pub fn to_json(&self) -> String {
        let mut s = String::from("{");
        for (k, (n, c)) in self.iter().enumerate() {
            if k > 0 {
                s.push(',');
            }
            s.push_str(&format!("\"{n}\":{c}"));
        }
        if self.other > 0 {
            s.push_str(&format!("{}\"other\":{}", if self.len > 0 { "," } else { "" }, self.other));
        }
        s.push('}');
        s
    }
}
