//! The 2 kHz state estimator: IMU propagation, spring-deflection contact detection, leg-kinematics
//! correction, output in the model's coordinates (controller-spec §5).

use dynamics::Cassie;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use serde::Deserialize;

use crate::error::{DtFault, EkfStatus, ImuFault, PoseFault};
use crate::legs::{LegKinematics, NQ, NUM_JOINTS, NV};
use crate::state::{Covariance, MAX_CONTACTS};
use crate::{ContactDetector, ContactFusion, ContactSettings, EkfSettings, EstimatorError, Iekf, ImuState, PelvisState};

/// Settings of [`StateEstimator`]: the filter's plus the encoder noise.
///
/// TOML layout: `encoder_noise_std = 0.017` at the top, the filter's fields under `[ekf]`
/// (and `[ekf.contact]`), the gait's touchdown detector under `[touchdown]`; every missing field
/// takes its default.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EstimatorSettings {
    /// Joint-encoder noise std (rad), mapped into the contact measurement's covariance through
    /// the leg Jacobian. Default 0.017 (the authors' 0.000289 rad² variance).
    pub encoder_noise_std: f64,
    /// The filter and contact-detection settings.
    pub ekf: EkfSettings,
    /// The touchdown detector for the gait ([`EstimatorOutput::touchdown`]): the same
    /// spring-deflection rule as `ekf.contact`, with its own thresholds. The filter needs its
    /// contacts certain (a false one corrupts the estimate), the gait clock needs a touchdown
    /// early (a sensed touchdown ends the flight), so this one can sit much nearer the swing
    /// deflections. Default: `ekf.contact`'s defaults (the authors' thresholds).
    pub touchdown: ContactSettings,
    /// Double support held (samples; 0 = off, the default): once the touchdown detector has
    /// sensed both feet for this many consecutive samples, both feet are the filter's contacts,
    /// and each stays one while its touchdown flag holds. Standing at half the weight per leg
    /// deflects the springs less than thresholds set for running stances (config/estimator.toml's
    /// `ekf.contact`), so the filter had no contact while the robot stood and its estimate ran on
    /// the IMU alone: 4 m of height error after 10 s standing in MuJoCo (docs/experiments.md,
    /// "Standing on the estimate"). A running gait has no double support, so this does not act
    /// in it.
    pub standing_contact_samples: u32,
}

impl Default for EstimatorSettings {
    fn default() -> Self {
        Self { encoder_noise_std: 0.017, ekf: EkfSettings::default(), touchdown: ContactSettings::default(), standing_contact_samples: 0 }
    }
}

impl EstimatorSettings {
    /// Parse settings from a TOML table (see the type's doc for the layout).
    ///
    /// # Example
    /// ```
    /// let s = estimator::EstimatorSettings::from_toml_str("encoder_noise_std = 0.01\n[ekf]\nmax_dt = 0.002")?;
    /// assert_eq!((s.encoder_noise_std, s.ekf.max_dt), (0.01, 0.002));
    /// # Ok::<(), estimator::EstimatorError>(())
    /// ```
    pub fn from_toml_str(text: &str) -> Result<Self, EstimatorError> {
        let s: Self = toml::from_str(text)?;
        s.validate()?;
        Ok(s)
    }

    /// Check every field's range.
    pub fn validate(&self) -> Result<(), EstimatorError> {
        if !(self.encoder_noise_std.is_finite() && self.encoder_noise_std >= 0.0) {
            return Err(EstimatorError::InvalidSetting { field: "encoder_noise_std", reason: "must be finite and >= 0" });
        }
        self.ekf.validate()?;
        self.touchdown.validate_as(["touchdown.knee_threshold", "touchdown.heel_threshold", "touchdown.release_margin"])
    }
}

/// One sensor sample, as read from the robot (or the simulator) at one tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SensorSample {
    /// Time stamp (s), strictly increasing.
    pub t: f64,
    /// Gyro, IMU frame (rad/s).
    pub gyro: Vector3<f64>,
    /// Accelerometer specific force (acceleration minus gravity), IMU frame (m/s²).
    pub accel: Vector3<f64>,
    /// The 16 joint angles in model order (rad), springs included.
    pub joint_position: [f64; NUM_JOINTS],
    /// The 16 joint rates in model order (rad/s).
    pub joint_velocity: [f64; NUM_JOINTS],
}

/// Outcome of one [`StateEstimator::step`]. Anything but `Ok` and `Initialized` means part of the
/// step was skipped; the output is still finite (the last good values where needed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EstimatorStatus {
    /// Propagated and corrected.
    Ok,
    /// First sample after construction or reset: the time base was set, nothing propagated.
    Initialized,
    /// Propagated over a gap longer than `max_dt` (lost samples; at most `max_gap`) on the last
    /// IMU sample, then corrected: usable, but less certain.
    BridgedGap,
    /// The time stamp was non-finite, repeated, backwards or more than `max_gap` after the
    /// previous one: the filter state is unchanged. For a finite stamp the time base restarts at
    /// this sample.
    RejectedDt(DtFault),
    /// The IMU sample was non-finite or out of range: state and time base unchanged.
    RejectedImu(ImuFault),
    /// A joint angle (index 0..16) or rate was non-finite: propagated, not corrected; the
    /// output's joints are the last good encoder values.
    RejectedEncoders(usize),
    /// Propagated, but the correction was rejected by the filter (its status is attached).
    CorrectionRejected(EkfStatus),
    /// The propagation failed numerically; state unchanged.
    PropagationFailed(EkfStatus),
    /// The reset pose was rejected; state unchanged.
    RejectedPose(PoseFault),
}

impl EstimatorStatus {
    /// A short snake_case name (for logs and the Python binding), without allocating.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Ok => "ok",
            Self::Initialized => "initialized",
            Self::BridgedGap => "bridged_gap",
            Self::RejectedDt(DtFault::NonFinite) => "rejected_dt_non_finite",
            Self::RejectedDt(DtFault::NonPositive) => "rejected_dt_non_positive",
            Self::RejectedDt(DtFault::TooLarge) => "rejected_dt_too_large",
            Self::RejectedImu(ImuFault::NonFiniteGyro) => "rejected_imu_non_finite_gyro",
            Self::RejectedImu(ImuFault::NonFiniteAccel) => "rejected_imu_non_finite_accel",
            Self::RejectedImu(ImuFault::GyroOutOfRange) => "rejected_imu_gyro_out_of_range",
            Self::RejectedImu(ImuFault::AccelOutOfRange) => "rejected_imu_accel_out_of_range",
            Self::RejectedEncoders(_) => "rejected_encoders",
            Self::CorrectionRejected(EkfStatus::NumericalFailure) => "correction_numerical_failure",
            Self::CorrectionRejected(_) => "correction_rejected_measurement",
            Self::PropagationFailed(_) => "propagation_numerical_failure",
            Self::RejectedPose(PoseFault::NonFinite) => "rejected_pose_non_finite",
            Self::RejectedPose(PoseFault::NonUnitQuaternion) => "rejected_pose_non_unit_quaternion",
        }
    }

    /// True for `Ok`, `Initialized` and `BridgedGap` (a usable estimate).
    pub fn is_ok(&self) -> bool {
        matches!(self, Self::Ok | Self::Initialized | Self::BridgedGap)
    }
}

/// The estimate after one step, in the model's coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorOutput {
    /// q = [pelvis position (world, m), pelvis quaternion (w, x, y, z) world ← pelvis, 16 joint
    /// angles] (dim 23); the pelvis from the filter, the joints from the encoders.
    pub q: [f64; NQ],
    /// v = [pelvis linear velocity (world, m/s), pelvis angular velocity (pelvis frame, rad/s),
    /// 16 joint rates] (dim 22).
    pub v: [f64; NV],
    /// Which feet are in the filter's state (in contact).
    pub contacts: [bool; MAX_CONTACTS],
    /// Which feet the touchdown detector ([`EstimatorSettings::touchdown`]) senses on the
    /// ground: the gait clock's contact signal (earlier than `contacts`, less certain).
    pub touchdown: [bool; MAX_CONTACTS],
    /// What happened in this step.
    pub status: EstimatorStatus,
}

/// The double-support latch of [`EstimatorSettings::standing_contact_samples`].
#[derive(Clone, Copy, Debug, Default)]
struct StandingContact {
    /// Consecutive samples with both touchdown flags up.
    both: u32,
    /// Feet held as contacts since the double support.
    latched: [bool; MAX_CONTACTS],
}

impl StandingContact {
    /// The filter's contacts: `sensed`, or latched by a double support of `needed` samples
    /// (0 = never) and not yet released by the foot's touchdown flag.
    fn update(&mut self, sensed: [bool; MAX_CONTACTS], touchdown: [bool; MAX_CONTACTS], needed: u32) -> [bool; MAX_CONTACTS] {
        if needed == 0 {
            return sensed;
        }
        self.both = if touchdown.iter().all(|&t| t) { self.both.saturating_add(1) } else { 0 };
        let mut out = sensed;
        for i in 0..MAX_CONTACTS {
            self.latched[i] = touchdown[i] && (self.latched[i] || self.both >= needed);
            out[i] |= self.latched[i];
        }
        out
    }
}

/// The last accepted IMU sample and its time (the zero-order hold for the next propagation).
#[derive(Clone, Copy, Debug)]
struct HeldImu {
    t: f64,
    gyro: Vector3<f64>,
    accel: Vector3<f64>,
}

/// Cassie's state estimator: [`Iekf`] + [`ContactDetector`] + [`LegKinematics`], one
/// [`StateEstimator::step`] per 2 kHz sensor sample. Allocation-free after construction.
///
/// Propagation over [t_prev, t] uses the previous accepted IMU sample (the authors' zero-order
/// hold, controller-spec §5; it matches a semi-implicit simulator step exactly); the correction
/// uses the current sample's encoders; the output's angular velocity uses the current gyro.
///
/// # Example
/// ```
/// use estimator::{SensorSample, StateEstimator, EstimatorSettings, EstimatorStatus};
/// use nalgebra::Vector3;
/// let mut est = StateEstimator::shipped(EstimatorSettings::default())?;
/// let cassie = dynamics::Cassie::shipped()?;
/// let stand = cassie.keyframe("stand").unwrap();
/// let mut q = [0.0; 23];
/// q.copy_from_slice(stand);
/// est.reset(&q, &[0.0; 22]);
/// let mut joints = [0.0; 16];
/// joints.copy_from_slice(&stand[7..]);
/// let s = SensorSample { t: 0.0, gyro: Vector3::zeros(), accel: Vector3::new(0.0, 0.0, 9.81), joint_position: joints, joint_velocity: [0.0; 16] };
/// assert_eq!(est.step(&s, None).status, EstimatorStatus::Initialized);
/// let out = est.step(&SensorSample { t: 0.0005, ..s }, None);
/// assert_eq!(out.status, EstimatorStatus::Ok);
/// assert!((out.q[2] - stand[2]).abs() < 1e-6);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct StateEstimator {
    settings: EstimatorSettings,
    ekf: Iekf,
    detector: ContactDetector,
    touchdown: ContactDetector,
    legs: LegKinematics,
    knee_spring: [usize; MAX_CONTACTS],
    heel_spring: [usize; MAX_CONTACTS],
    standing: StandingContact,
    held: Option<HeldImu>,
    joint_position: [f64; NUM_JOINTS],
    joint_velocity: [f64; NUM_JOINTS],
    output: EstimatorOutput,
}

impl StateEstimator {
    /// An estimator for `cassie` (contact points, IMU frame, spring indices from the model).
    /// The filter starts at the identity pose; call [`StateEstimator::reset`] with a known pose.
    pub fn new(cassie: &Cassie, settings: EstimatorSettings) -> Result<Self, EstimatorError> {
        settings.validate()?;
        let ekf = Iekf::new(settings.ekf)?;
        let detector = ContactDetector::new(settings.ekf.contact)?;
        let touchdown = ContactDetector::new(settings.touchdown)?;
        let legs = LegKinematics::new(cassie, settings.encoder_noise_std)?;
        // Spring velocity indices → indices into the 16 joints (the base has 6 dofs).
        let spring = |idx: [usize; 2]| -> Result<[usize; 2], EstimatorError> {
            let joint = |v: usize| {
                v.checked_sub(6)
                    .filter(|&j| j < NUM_JOINTS)
                    .ok_or(EstimatorError::InvalidSetting { field: "model", reason: "spring velocity index outside the 16 joints" })
            };
            Ok([joint(idx[0])?, joint(idx[1])?])
        };
        let knee_spring = spring(cassie.knee_spring_v)?;
        let heel_spring = spring(cassie.heel_spring_v)?;
        let mut est = Self {
            settings,
            ekf,
            detector,
            touchdown,
            legs,
            knee_spring,
            heel_spring,
            standing: StandingContact::default(),
            held: None,
            joint_position: [0.0; NUM_JOINTS],
            joint_velocity: [0.0; NUM_JOINTS],
            output: EstimatorOutput {
                q: [0.0; NQ],
                v: [0.0; NV],
                contacts: [false; MAX_CONTACTS],
                touchdown: [false; MAX_CONTACTS],
                status: EstimatorStatus::Initialized,
            },
        };
        est.refresh_output(EstimatorStatus::Initialized);
        Ok(est)
    }

    /// An estimator for the shipped Cassie model.
    pub fn shipped(settings: EstimatorSettings) -> Result<Self, EstimatorError> {
        let cassie = Cassie::shipped()
            .map_err(|_| EstimatorError::InvalidSetting { field: "model", reason: "the shipped Cassie model failed to build" })?;
        Self::new(&cassie, settings)
    }

    /// Re-initialise from a known state in the model's coordinates (q dim 23, v dim 22, as in
    /// [`EstimatorOutput`]): pelvis pose and twist into the filter (contacts dropped, biases kept,
    /// P = P0), joints into the output, contact detector cleared; the next sample sets the time
    /// base. A non-finite or non-unit-quaternion input is rejected and changes nothing.
    pub fn reset(&mut self, q: &[f64; NQ], v: &[f64; NV]) -> EstimatorStatus {
        if !q.iter().chain(v.iter()).all(|x| x.is_finite()) {
            return EstimatorStatus::RejectedPose(PoseFault::NonFinite);
        }
        let quat = Quaternion::new(q[3], q[4], q[5], q[6]);
        if (quat.norm() - 1.0).abs() > 1e-6 {
            return EstimatorStatus::RejectedPose(PoseFault::NonUnitQuaternion);
        }
        let pelvis = PelvisState {
            position: Vector3::new(q[0], q[1], q[2]),
            orientation: UnitQuaternion::new_normalize(quat),
            linear_velocity: Vector3::new(v[0], v[1], v[2]),
            angular_velocity: Vector3::new(v[3], v[4], v[5]),
        };
        match self.ekf.reset_from_pelvis(&pelvis) {
            EkfStatus::Ok => {}
            EkfStatus::RejectedPose(f) => return EstimatorStatus::RejectedPose(f),
            _ => return EstimatorStatus::RejectedPose(PoseFault::NonFinite),
        }
        self.detector.reset();
        self.touchdown.reset();
        self.standing = StandingContact::default();
        self.held = None;
        self.joint_position.copy_from_slice(&q[7..]);
        self.joint_velocity.copy_from_slice(&v[6..]);
        self.refresh_output(EstimatorStatus::Initialized);
        EstimatorStatus::Initialized
    }

    fn check_imu(&self, s: &SensorSample) -> Result<(), ImuFault> {
        let e = &self.settings.ekf;
        if !s.gyro.iter().all(|x| x.is_finite()) {
            Err(ImuFault::NonFiniteGyro)
        } else if !s.accel.iter().all(|x| x.is_finite()) {
            Err(ImuFault::NonFiniteAccel)
        } else if s.gyro.norm() > e.max_gyro {
            Err(ImuFault::GyroOutOfRange)
        } else if s.accel.norm() > e.max_accel {
            Err(ImuFault::AccelOutOfRange)
        } else {
            Ok(())
        }
    }

    /// One tick. `expected_contacts` is the gait FSM's expected contact per foot (used only by the
    /// fusion modes of `ContactSettings::fusion`); `None` = no FSM information, the sensed flags
    /// are used as they are in every mode. Never panics; the output is always finite.
    /// Allocation-free.
    pub fn step(&mut self, s: &SensorSample, expected_contacts: Option<[bool; MAX_CONTACTS]>) -> EstimatorOutput {
        // Without FSM input, pick the neutral element of the fusion (true for AND, false for OR).
        let neutral = self.settings.ekf.contact.fusion == ContactFusion::SensedAndExpected;
        let status = self.step_inner(s, expected_contacts.unwrap_or([neutral; MAX_CONTACTS]));
        self.refresh_output(status);
        self.output
    }

    fn step_inner(&mut self, s: &SensorSample, expected: [bool; MAX_CONTACTS]) -> EstimatorStatus {
        if !s.t.is_finite() {
            return EstimatorStatus::RejectedDt(DtFault::NonFinite);
        }
        if let Err(f) = self.check_imu(s) {
            return EstimatorStatus::RejectedImu(f);
        }
        let now = HeldImu { t: s.t, gyro: s.gyro, accel: s.accel };
        let Some(prev) = self.held else {
            self.held = Some(now);
            self.ekf.last_gyro = s.gyro;
            self.take_encoders(s);
            return EstimatorStatus::Initialized;
        };
        let dt = s.t - prev.t;
        let (max_dt, max_gap) = (self.settings.ekf.max_dt, self.settings.ekf.max_gap.max(self.settings.ekf.max_dt));
        if dt <= 0.0 || dt > max_gap {
            self.held = Some(now); // restart the time base here; the state is held
            return EstimatorStatus::RejectedDt(if dt <= 0.0 { DtFault::NonPositive } else { DtFault::TooLarge });
        }
        // A gap of lost samples is bridged on the last IMU sample, in steps of at most max_dt.
        let steps = (dt / max_dt).ceil().max(1.0);
        let h = dt / steps;
        for _ in 0..steps as u32 {
            match self.ekf.propagate(&prev.gyro, &prev.accel, h) {
                EkfStatus::Ok => {}
                other => return EstimatorStatus::PropagationFailed(other),
            }
        }
        self.held = Some(now);
        self.ekf.last_gyro = s.gyro; // output ω at the current sample
        if let Some(i) = self.take_encoders(s) {
            return EstimatorStatus::RejectedEncoders(i);
        }
        let knee = self.knee_spring.map(|j| s.joint_position[j]);
        let heel = self.heel_spring.map(|j| s.joint_position[j]);
        let sensed = self.detector.update(knee, heel, expected);
        let touchdown = self.touchdown.update(knee, heel, [false; MAX_CONTACTS]);
        let flags = self.standing.update(sensed, touchdown, self.settings.standing_contact_samples);
        if self.legs.update(&s.joint_position).is_err() {
            return EstimatorStatus::RejectedEncoders(0);
        }
        match self.ekf.correct(&self.legs.measurements(flags)) {
            EkfStatus::Ok if dt > max_dt => EstimatorStatus::BridgedGap,
            EkfStatus::Ok => EstimatorStatus::Ok,
            other => EstimatorStatus::CorrectionRejected(other),
        }
    }

    /// Copy finite encoder values into the output; returns the first bad index otherwise.
    fn take_encoders(&mut self, s: &SensorSample) -> Option<usize> {
        let bad = s.joint_position.iter().chain(s.joint_velocity.iter()).position(|x| !x.is_finite());
        if let Some(i) = bad {
            return Some(i % NUM_JOINTS);
        }
        self.joint_position = s.joint_position;
        self.joint_velocity = s.joint_velocity;
        None
    }

    fn refresh_output(&mut self, status: EstimatorStatus) {
        let pelvis = self.ekf.pelvis_state();
        let o = &mut self.output;
        o.q[..7].copy_from_slice(&pelvis.qpos());
        o.q[7..].copy_from_slice(&self.joint_position);
        o.v[..6].copy_from_slice(&pelvis.qvel());
        o.v[6..].copy_from_slice(&self.joint_velocity);
        o.contacts = self.ekf.contact_flags();
        o.touchdown = self.touchdown.sensed();
        o.status = status;
    }

    /// The last output.
    pub fn output(&self) -> &EstimatorOutput {
        &self.output
    }

    /// The filter's error-state covariance (21×21, order of [`crate::state`]), world frame.
    pub fn covariance(&self) -> Covariance {
        self.ekf.covariance()
    }

    /// The filter's IMU state (pose, velocity, contacts, biases), world frame.
    pub fn imu_state(&self) -> ImuState {
        self.ekf.state()
    }

    /// The filter.
    pub fn ekf(&self) -> &Iekf {
        &self.ekf
    }

    /// The leg kinematics (the last contact-point measurements).
    pub fn legs(&self) -> &LegKinematics {
        &self.legs
    }

    /// The contact detector (sensed and fused flags).
    pub fn contact_detector(&self) -> &ContactDetector {
        &self.detector
    }

    /// The settings the estimator was built with.
    pub fn settings(&self) -> &EstimatorSettings {
        &self.settings
    }
}
