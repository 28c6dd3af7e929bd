//! Contact-aided right-invariant EKF for Cassie's pelvis state, after Hartley, Ghaffari, Eustice
//! and Grizzle, "Contact-aided invariant extended Kalman filtering for robot state estimation",
//! IJRR 2020, with the settings of Yang & Posa's running controller (controller-spec §5).
//!
//! * State X = (R, v, p, d_1, d_2) ∈ SE_{2+K}(3) of the IMU (world frame), K ≤ 2 active contact
//!   points (rear point of each foot), and biases θ = (b_g, b_a) in the IMU frame.
//! * Error convention: X_true = Exp(ξ)·X̂ (right-invariant), b_true = b̂ + ζ; error-state order
//!   [rot, vel, pos, contact_1, contact_2, gyro bias, accel bias] (indices in [`state`]).
//! * Fixed-size storage: no heap allocation after [`Iekf::new`] (tested).
//! * [`StateEstimator`] is what the controller runs at 2 kHz: it owns the [`Iekf`], a
//!   [`ContactDetector`] (knee- and heel-spring deflections) and [`LegKinematics`] (rear contact
//!   point relative to the IMU and its encoder-noise covariance, through `dynamics`), and maps one
//!   [`SensorSample`] to an [`EstimatorOutput`] in the model's coordinates (q dim 23, v dim 22).
//!
//! # Example
//! ```
//! use estimator::{ContactMeasurement, EkfSettings, EkfStatus, Iekf};
//! use nalgebra::{Matrix3, Vector3};
//! let mut ekf = Iekf::new(EkfSettings::default())?;
//! let status = ekf.propagate(&Vector3::zeros(), &Vector3::new(0.0, 0.0, 9.81), 0.0005);
//! assert_eq!(status, EkfStatus::Ok);
//! let foot = ContactMeasurement { in_contact: true, p_rel: Vector3::new(0.0, 0.1, -0.9), cov: Matrix3::identity() * 1e-6 };
//! assert_eq!(ekf.correct(&[foot, ContactMeasurement::NONE]), EkfStatus::Ok);
//! assert_eq!(ekf.contact_flags(), [true, false]);
//! # Ok::<(), estimator::EstimatorError>(())
//! ```
#![warn(missing_docs)]

mod contact;
mod correct;
mod ekf;
mod error;
mod estimator;
mod legs;
pub mod lie;
mod output;
mod propagate;
mod settings;
pub mod state;

pub use contact::ContactDetector;
pub use correct::ContactMeasurement;
pub use ekf::Iekf;
pub use error::{DtFault, EkfStatus, EstimatorError, ImuFault, MeasurementFault, PoseFault};
pub use estimator::{EstimatorOutput, EstimatorSettings, EstimatorStatus, SensorSample, StateEstimator};
pub use legs::{FootKinematics, LegJacobian, LegKinematics, LegKinematicsFault, NQ, NUM_JOINTS, NV};
pub use output::{EkfOutput, PelvisState};
pub use propagate::{error_dynamics_matrix, transition_matrix};
pub use settings::{ContactFusion, ContactSettings, EkfSettings};
pub use state::{Covariance, ErrorVector, ImuState, MAX_CONTACTS};
