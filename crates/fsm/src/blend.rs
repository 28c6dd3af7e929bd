//! The impact blend α(t) ∈ [0, 1] of the impact-invariant projection (controller-spec §3):
//! α weighs the velocity correction v_proj = α·M⁻¹J_λᵀλ near an impact at t_i.

use crate::settings::{BlendSettings, BlendShape};

/// Logistic function σ(x) = 1/(1 + e^{−x}); saturates to exactly 0 or 1 without NaN.
#[must_use]
pub fn sigmoid(x: f64) -> f64 {
    1.0 / (1.0 + (-x).exp())
}

/// α(t) around an impact at `t_impact` (both s, same clock). The impact may be the clock's
/// nominal touchdown or an externally detected one.
///
/// * [`BlendShape::Sigmoid`]: for t < t_i, α = σ((t − t_i + w)/τ); for t ≥ t_i,
///   α = σ((t_i − t + w)/τ); α = 0 where |t − t_i| ≥ 1.5w. With w = 0.05 s, τ = 5 ms:
///   0.0067 just inside ±75 ms, 0.5 at ±50 ms, 0.88 at ±40 ms, > 0.993 inside ±25 ms. Both
///   branches equal σ(w/τ) at t_i; at the window edge α steps from σ(−5) = 0.0067 to 0 (by
///   design of the authors' code).
/// * [`BlendShape::Exponential`]: α = 1 − exp(−(w − |t − t_i|)/τ) for |t − t_i| < w, else 0.
///
/// Returns 0 (no projection) if `t` or `t_impact` is not finite.
///
/// # Example
/// ```
/// let s = fsm::BlendSettings::default();
/// assert!((fsm::alpha_at(0.95, 1.0, &s) - 0.5).abs() < 1e-12);
/// assert_eq!(fsm::alpha_at(0.9, 1.0, &s), 0.0);
/// ```
#[must_use]
pub fn alpha_at(t: f64, t_impact: f64, settings: &BlendSettings) -> f64 {
    let dt = t - t_impact;
    if !dt.is_finite() {
        return 0.0;
    }
    let w = settings.window;
    let tau = settings.tau;
    let a = dt.abs();
    match settings.shape {
        BlendShape::Sigmoid => {
            if a < 1.5 * w {
                // Before: (t − t_i + w)/τ = (w − |dt|)/τ; after: (t_i − t + w)/τ = (w − |dt|)/τ.
                sigmoid((w - a) / tau)
            } else {
                0.0
            }
        }
        BlendShape::Exponential => {
            if a < w {
                1.0 - (-(w - a) / tau).exp()
            } else {
                0.0
            }
        }
    }
}
