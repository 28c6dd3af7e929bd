//! OSC settings: weights, friction, solver tolerances, projection options. Plain data with
//! documented defaults (the authors' values, controller-spec §2–3), loadable from TOML.

use serde::Deserialize;

use crate::error::OscError;

/// Friction constraint on each contact point's force (λx, λy, λz) in the pelvis yaw frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FrictionModel {
    /// The authors' linear pyramid: λz ≥ 0, |λx| ≤ μλz, |λy| ≤ μλz (paper eq. 7).
    Pyramid,
    /// The exact cone ‖(λx, λy)‖ ≤ μλz as a second-order cone.
    Cone,
}

/// Shape of the projection blend α(t) is chosen by the FSM; here only what the OSC does with it.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProjectionSettings {
    /// Apply the impact-invariant projection (paper eq. 9–12). Default true.
    pub enabled: bool,
    /// Scale the contact and holonomic force regularisers by (1 + α) (spec §2.3). Default true.
    pub scale_force_regularisers: bool,
    /// Relative singular-value cut-off of the least-squares pseudo-inverse. Default 1e-6.
    pub rank_tolerance: f64,
}

impl Default for ProjectionSettings {
    fn default() -> Self {
        ProjectionSettings { enabled: true, scale_force_regularisers: true, rank_tolerance: 1e-6 }
    }
}

/// Weights of the QP cost (spec §2.3). Drake's ½xᵀQx convention: regularisers enter as ½·w.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct OscSettings {
    /// Friction coefficient μ. Default 0.6.
    pub mu: f64,
    /// Friction model. Default `Pyramid` (the authors').
    pub friction: FrictionModel,
    /// Weight of the soft-contact slack ‖ε‖² (½·w). Default 1e4.
    pub w_soft_contact: f64,
    /// Acceleration regulariser scale (½·w·W_accel). Default 1e-4.
    pub w_accel: f64,
    /// Per-dof acceleration weights in v order (dim 22). Default: base 0.01; per leg roll, yaw,
    /// pitch, knee 1, knee spring, ankle, heel spring 0.01, toe 1e-4.
    pub w_accel_per_dof: Vec<f64>,
    /// Input regulariser scale (½·w·W_u). Default 1e-6.
    pub w_input: f64,
    /// Input smoothing scale (½·w·W_u·‖u − u_prev‖²). Default 0.01.
    pub w_input_smoothing: f64,
    /// Per-motor input weights in motor order (left roll, yaw, pitch, knee, toe, then right).
    /// Default: the authors' intended per-leg values [1, 0.9, 0.5, 0.1, 1] for each leg.
    pub w_input_per_motor: Vec<f64>,
    /// Contact-force regulariser scale. Default 0.1.
    pub w_lambda_c: f64,
    /// Per-axis contact-force weights (x, y, z, yaw frame). Default [1, 0.001, 0.01].
    pub w_lambda_c_axes: [f64; 3],
    /// Holonomic-force regulariser (½·w‖λ_h‖²). Default 1e-4 (0.1 × 0.001).
    pub w_lambda_h: f64,
    /// Include spring and damper forces in the dynamics constraint (the authors do not; the
    /// springs are held rigid either way). Default true.
    pub include_passive_forces: bool,
    /// Joint-side torque limits per motor (N·m), motor order. Default: the authors'
    /// conservative [90, 60, 90, 195.2, 40] per leg (knee capped at the motor's 195.2).
    pub torque_limits: Vec<f64>,
    /// No-load joint speed of each motor (rad/s, joint side: rotor no-load speed / gear), motor
    /// order. Non-empty: the input box follows the motor's torque–speed curve each tick,
    /// |u| ≤ min(`torque_limits`, clamp(2·τ_peak·(1 − |q̇|/ω₀), `speed_limit_floor`·τ_peak, τ_peak))
    /// (Agility's motor model: full torque up to half the no-load speed, then linear to zero), so
    /// the QP never asks for torque the motor cannot give at that speed. Default empty (off).
    pub no_load_speed: Vec<f64>,
    /// Joint-side peak torque τ_peak of each motor's torque–speed curve (N·m), motor order.
    /// Default Agility's 112.5, 112.5, 195.2, 195.2, 45 per leg.
    pub peak_torque: Vec<f64>,
    /// Least box half-width the curve leaves, as a fraction of τ_peak (keeps the QP's box open
    /// beyond the no-load speed). Default 0.05.
    pub speed_limit_floor: f64,
    /// Solver iteration cap. Default 50.
    pub max_iter: u32,
    /// Absolute and relative duality-gap tolerance. Default 1e-7.
    pub tol_gap: f64,
    /// Feasibility tolerance. Default 1e-7.
    pub tol_feas: f64,
    /// Constraint screening: return the unconstrained minimiser when it satisfies every
    /// constraint, and in stance try the problem without the input box before the full one (both
    /// exact, see [`SolvePath`](crate::SolvePath)). Off: every update solves the full problem.
    /// Default true.
    pub screen_constraints: bool,
    /// Exact active-set warm path (pyramid friction only; with screening on): before calling
    /// Clarabel, solve the QP with the rows that were active at this mode's last accepted
    /// solution held as equalities (a Schur complement on the Cholesky of P that the screening
    /// already computes), and return that point if it passes the KKT checks of the full problem
    /// (every row feasible, every multiplier ≥ 0: then it is the convex QP's unique optimum),
    /// with [`SolvePath::ActiveSet`](crate::SolvePath::ActiveSet) and no solver call. Otherwise
    /// the screening's Clarabel paths run unchanged. Ignored for [`FrictionModel::Cone`] and with
    /// `screen_constraints` off. Default true.
    pub active_set: bool,
    /// Corrections of the warm path's working set before it gives up: each drops the most
    /// negative multiplier or adds the most violated row. At most 40 (the rows of the largest
    /// mode). Default 6: on the recorded 2 m/s states, the ticks that follow an unconstrained one
    /// (W empty) needed up to 5 (with 3, 2 of 560 ticks still went to Clarabel; with 6, none).
    pub active_set_max_changes: u32,
    /// Relative tolerance of the warm path's KKT checks (primal residual relative to
    /// 1 + |b′ᵢ| + Σ|aᵢⱼyⱼ|, multipliers relative to 1 + maxⱼ|zⱼ|). In (0, 1e-3]. Default 1e-9.
    pub active_set_tol: f64,
    /// Impact-invariant projection.
    pub projection: ProjectionSettings,
    /// Fallback when the QP fails: time constant (s) with which the last good input decays.
    /// Default 0.02 s.
    pub fallback_decay_tau: f64,
    /// After this many consecutive failed ticks the fallback becomes joint damping. Default 50.
    pub fallback_damping_after: u32,
    /// Damping gain of the damping fallback (N·m·s/rad). Default 5.
    pub damping_gain: f64,
}

impl Default for OscSettings {
    fn default() -> Self {
        let leg_accel = [1.0, 1.0, 1.0, 1.0, 0.01, 0.01, 0.01, 1e-4];
        let mut w_accel_per_dof = vec![0.01; 6];
        w_accel_per_dof.extend_from_slice(&leg_accel);
        w_accel_per_dof.extend_from_slice(&leg_accel);
        let leg_u = [1.0, 0.9, 0.5, 0.1, 1.0];
        let leg_lim = [90.0, 60.0, 90.0, 195.2, 40.0];
        OscSettings {
            mu: 0.6,
            friction: FrictionModel::Pyramid,
            w_soft_contact: 1e4,
            w_accel: 1e-4,
            w_accel_per_dof,
            w_input: 1e-6,
            w_input_smoothing: 0.01,
            w_input_per_motor: [leg_u, leg_u].concat(),
            w_lambda_c: 0.1,
            w_lambda_c_axes: [1.0, 0.001, 0.01],
            w_lambda_h: 1e-4,
            include_passive_forces: true,
            torque_limits: [leg_lim, leg_lim].concat(),
            no_load_speed: Vec::new(),
            peak_torque: [[112.5, 112.5, 195.2, 195.2, 45.0], [112.5, 112.5, 195.2, 195.2, 45.0]].concat(),
            speed_limit_floor: 0.05,
            max_iter: 50,
            tol_gap: 1e-7,
            tol_feas: 1e-7,
            screen_constraints: true,
            active_set: true,
            active_set_max_changes: 6,
            active_set_tol: 1e-9,
            projection: ProjectionSettings::default(),
            fallback_decay_tau: 0.02,
            fallback_damping_after: 50,
            damping_gain: 5.0,
        }
    }
}

fn positive(what: &'static str, x: f64) -> Result<(), OscError> {
    if x.is_finite() && x > 0.0 { Ok(()) } else { Err(OscError::Setting { what, reason: "must be finite and > 0" }) }
}

fn non_negative(what: &'static str, x: f64) -> Result<(), OscError> {
    if x.is_finite() && x >= 0.0 { Ok(()) } else { Err(OscError::Setting { what, reason: "must be finite and >= 0" }) }
}

impl OscSettings {
    /// Parses settings from a TOML table (missing fields take their defaults) and validates them.
    pub fn from_toml_str(text: &str) -> Result<OscSettings, OscError> {
        let s: OscSettings = toml::from_str(text).map_err(|e| OscError::Parse(e.to_string()))?;
        s.validate()?;
        Ok(s)
    }

    /// Checks every value's range and every vector's length.
    pub fn validate(&self) -> Result<(), OscError> {
        positive("mu", self.mu)?;
        positive("w_soft_contact", self.w_soft_contact)?;
        for (what, x) in [
            ("w_accel", self.w_accel),
            ("w_input", self.w_input),
            ("w_input_smoothing", self.w_input_smoothing),
            ("w_lambda_c", self.w_lambda_c),
            ("w_lambda_h", self.w_lambda_h),
            ("damping_gain", self.damping_gain),
        ] {
            non_negative(what, x)?;
        }
        positive("fallback_decay_tau", self.fallback_decay_tau)?;
        positive("tol_gap", self.tol_gap)?;
        positive("tol_feas", self.tol_feas)?;
        positive("projection.rank_tolerance", self.projection.rank_tolerance)?;
        if self.active_set_max_changes as usize > crate::active_set::M_MAX {
            return Err(OscError::Setting { what: "active_set_max_changes", reason: "must be <= 40" });
        }
        if !(self.active_set_tol.is_finite() && self.active_set_tol > 0.0 && self.active_set_tol <= 1e-3) {
            return Err(OscError::Setting { what: "active_set_tol", reason: "must be in (0, 1e-3]" });
        }
        if self.max_iter == 0 {
            return Err(OscError::Setting { what: "max_iter", reason: "must be >= 1" });
        }
        let check_len = |what: &'static str, v: &[f64], n: usize| {
            if v.len() != n {
                Err(OscError::Setting { what, reason: "has the wrong length" })
            } else if v.iter().any(|x| !x.is_finite() || *x < 0.0) {
                Err(OscError::Setting { what, reason: "entries must be finite and >= 0" })
            } else {
                Ok(())
            }
        };
        check_len("w_accel_per_dof", &self.w_accel_per_dof, dynamics::cassie::NV)?;
        check_len("w_input_per_motor", &self.w_input_per_motor, dynamics::cassie::NU)?;
        check_len("torque_limits", &self.torque_limits, dynamics::cassie::NU)?;
        check_len("w_lambda_c_axes", &self.w_lambda_c_axes, 3)?;
        check_len("peak_torque", &self.peak_torque, dynamics::cassie::NU)?;
        if !self.no_load_speed.is_empty() {
            check_len("no_load_speed", &self.no_load_speed, dynamics::cassie::NU)?;
            if self.no_load_speed.iter().chain(self.peak_torque.iter()).any(|&x| !(x.is_finite() && x > 0.0)) {
                return Err(OscError::Setting { what: "no_load_speed", reason: "entries (and peak_torque's) must be finite and > 0" });
            }
        }
        if !(self.speed_limit_floor.is_finite() && self.speed_limit_floor > 0.0 && self.speed_limit_floor <= 1.0) {
            return Err(OscError::Setting { what: "speed_limit_floor", reason: "must be in (0, 1]" });
        }
        if self.torque_limits.iter().any(|&x| x <= 0.0) {
            return Err(OscError::Setting { what: "torque_limits", reason: "entries must be > 0" });
        }
        Ok(())
    }
}
