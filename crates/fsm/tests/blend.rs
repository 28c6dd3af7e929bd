//! Impact blend α(t): values, window, symmetry, continuity, exponential option.
#![allow(clippy::unwrap_used)]

use fsm::{BlendSettings, BlendShape, alpha_at};

const TI: f64 = 1.234;

#[test]
fn sigmoid_reference_values() {
    let s = BlendSettings::default();
    for sign in [-1.0, 1.0] {
        let a = |d: f64| alpha_at(TI + sign * d, TI, &s);
        assert!((a(0.07499) - 0.0067).abs() < 1e-4, "{}", a(0.07499));
        assert_eq!(a(0.07501), 0.0);
        assert_eq!(a(0.075 + 1e-9), 0.0);
        assert_eq!(a(0.2), 0.0);
        assert!((a(0.05) - 0.5).abs() < 1e-9);
        assert!((a(0.04) - 0.88).abs() < 1e-3);
        for i in 0..=250 {
            assert!(a(i as f64 * 1e-4) > 0.9933, "inside ±25 ms");
        }
    }
}

#[test]
fn sigmoid_is_symmetric_and_continuous_inside_the_window() {
    let s = BlendSettings::default();
    let h = 1e-6;
    let mut prev = alpha_at(TI - 0.0749, TI, &s);
    let mut d = -0.0749 + h;
    while d < 0.0749 {
        let a = alpha_at(TI + d, TI, &s);
        assert!((a - alpha_at(TI - d, TI, &s)).abs() < 1e-12, "symmetry at {d}");
        // Largest slope of σ(x/τ) is 1/(4τ) = 50 /s.
        assert!((a - prev).abs() <= 50.0 * h + 1e-9, "jump at {d}");
        assert!((0.0..=1.0).contains(&a));
        prev = a;
        d += h;
    }
    // Both branches meet at the impact.
    assert!((alpha_at(TI - 1e-12, TI, &s) - alpha_at(TI, TI, &s)).abs() < 1e-9);
}

#[test]
fn exponential_option() {
    let s = BlendSettings { shape: BlendShape::Exponential, ..BlendSettings::default() };
    assert!((alpha_at(TI, TI, &s) - (1.0 - (-10.0f64).exp())).abs() < 1e-12);
    assert_eq!(alpha_at(TI + 0.05, TI, &s), 0.0);
    assert_eq!(alpha_at(TI - 0.06, TI, &s), 0.0);
    assert!(alpha_at(TI - 0.0499999, TI, &s) < 1e-4, "continuous at the window edge");
    assert!((alpha_at(TI - 0.03, TI, &s) - alpha_at(TI + 0.03, TI, &s)).abs() < 1e-12);
    assert!((alpha_at(TI + 0.045, TI, &s) - (1.0 - (-1.0f64).exp())).abs() < 1e-9);
}

#[test]
fn non_finite_times_give_zero() {
    let s = BlendSettings::default();
    assert_eq!(alpha_at(f64::NAN, TI, &s), 0.0);
    assert_eq!(alpha_at(TI, f64::INFINITY, &s), 0.0);
    assert_eq!(fsm::sigmoid(-1e6), 0.0);
    assert_eq!(fsm::sigmoid(1e6), 1.0);
}
