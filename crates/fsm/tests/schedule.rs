//! The speed-scheduled gait table: interpolation, ends, validation.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use fsm::{GaitPoint, GaitSchedule};

fn row(speed: f64, ts: f64, tf: f64, l0: f64) -> GaitPoint {
    GaitPoint {
        speed,
        stance_duration: ts,
        flight_duration: tf,
        raibert_gains: [0.3, 0.6],
        rest_length: l0,
        swing_height: 0.1,
        footstep_z: None,
        speed_integral_gain: None,
        speed_feedforward: None,
    }
}

#[test]
fn interpolates_linearly_between_rows_and_holds_the_ends() {
    let s = GaitSchedule::new(&[row(0.0, 0.30, 0.08, 0.85), row(2.0, 0.22, 0.10, 0.88), row(3.0, 0.20, 0.11, 0.90)]).unwrap();
    let p = s.at(1.0);
    assert!((p.stance_duration - 0.26).abs() < 1e-12 && (p.flight_duration - 0.09).abs() < 1e-12 && (p.rest_length - 0.865).abs() < 1e-12);
    let p = s.at(2.5);
    assert!((p.stance_duration - 0.21).abs() < 1e-12 && (p.flight_duration - 0.105).abs() < 1e-12);
    // Beyond the table: the end rows; negative speeds use |v|; NaN gives the first row.
    assert_eq!(s.at(5.0).stance_duration, 0.20);
    assert_eq!(s.at(-1.0).stance_duration, s.at(1.0).stance_duration);
    assert_eq!(s.at(f64::NAN).stance_duration, 0.30);
    assert_eq!(s.rows().len(), 3);
}

#[test]
fn bad_tables_are_named() {
    let err = |rows: &[GaitPoint]| GaitSchedule::new(rows).unwrap_err().to_string();
    assert!(err(&[]).contains("rows"));
    assert!(err(&[row(1.0, 0.3, 0.1, 0.85), row(0.5, 0.3, 0.1, 0.85)]).contains("increasing"));
    assert!(err(&[row(0.0, -0.3, 0.1, 0.85)]).contains("stance_duration"));
    assert!(err(&[row(0.0, 0.3, 0.5, 0.85)]).contains("flight_duration"));
    assert!(err(&[GaitPoint { swing_height: f64::NAN, ..row(0.0, 0.3, 0.1, 0.85) }]).contains("swing_height"));
    assert!(err(&vec![row(0.0, 0.3, 0.1, 0.85); 13]).contains("rows"));
}

#[test]
fn footstep_heights_interpolate_and_must_be_in_every_row() {
    let z = |speed, z| GaitPoint { footstep_z: Some(z), ..row(speed, 0.25, 0.1, 0.9) };
    let s = GaitSchedule::new(&[z(0.0, -0.875), z(2.0, -0.875), z(2.5, -0.90)]).unwrap();
    assert_eq!(s.at(1.0).footstep_z, Some(-0.875));
    assert!((s.at(2.25).footstep_z.unwrap() + 0.8875).abs() < 1e-12);
    assert_eq!(s.at(9.0).footstep_z, Some(-0.90));
    // Left out everywhere: None (the Raibert setting's z applies).
    assert_eq!(GaitSchedule::new(&[row(0.0, 0.3, 0.1, 0.85), row(1.0, 0.3, 0.1, 0.85)]).unwrap().at(0.5).footstep_z, None);
    let err = |rows: &[GaitPoint]| GaitSchedule::new(rows).unwrap_err().to_string();
    assert!(err(&[z(0.0, -0.875), row(1.0, 0.3, 0.1, 0.85)]).contains("every row or in none"));
    for bad in [f64::NAN, 0.1, -1.5] {
        assert!(err(&[z(0.0, bad)]).contains("footstep_z"), "{bad}");
    }
}

#[test]
fn speed_integral_gains_interpolate_and_must_be_in_every_row() {
    let k = |speed, k| GaitPoint { speed_integral_gain: Some(k), ..row(speed, 0.25, 0.1, 0.9) };
    let s = GaitSchedule::new(&[k(0.0, 0.5), k(2.0, 0.5), k(2.5, 0.25), k(3.0, 0.5)]).unwrap();
    assert_eq!(s.at(1.0).speed_integral_gain, Some(0.5));
    assert!((s.at(2.25).speed_integral_gain.unwrap() - 0.375).abs() < 1e-12);
    assert!((s.at(2.75).speed_integral_gain.unwrap() - 0.375).abs() < 1e-12);
    assert_eq!(s.at(9.0).speed_integral_gain, Some(0.5));
    assert_eq!(GaitSchedule::new(&[row(0.0, 0.3, 0.1, 0.85)]).unwrap().at(0.5).speed_integral_gain, None);
    let err = |rows: &[GaitPoint]| GaitSchedule::new(rows).unwrap_err().to_string();
    assert!(err(&[k(0.0, 0.5), row(1.0, 0.3, 0.1, 0.85)]).contains("every row or in none"));
    for bad in [f64::NAN, -0.1, 11.0] {
        assert!(err(&[k(0.0, bad)]).contains("speed_integral_gain"), "{bad}");
    }
}

#[test]
fn speed_feedforwards_interpolate_and_must_be_in_every_row_within_bounds() {
    let f = |speed, f| GaitPoint { speed_feedforward: Some(f), ..row(speed, 0.25, 0.1, 0.9) };
    let s = GaitSchedule::new(&[f(0.0, 0.0), f(2.0, 0.6), f(3.0, 1.2)]).unwrap();
    assert!((s.at(1.0).speed_feedforward.unwrap() - 0.3).abs() < 1e-12);
    assert!((s.at(2.5).speed_feedforward.unwrap() - 0.9).abs() < 1e-12);
    assert_eq!(s.at(-3.5).speed_feedforward, Some(1.2));
    assert_eq!(GaitSchedule::new(&[row(0.0, 0.3, 0.1, 0.85)]).unwrap().at(0.5).speed_feedforward, None);
    let err = |rows: &[GaitPoint]| GaitSchedule::new(rows).unwrap_err().to_string();
    assert!(err(&[f(0.0, 0.0), row(1.0, 0.3, 0.1, 0.85)]).contains("every row or in none"));
    for bad in [f64::NAN, -0.1, 2.5] {
        assert!(err(&[f(0.0, bad)]).contains("speed_feedforward"), "{bad}");
    }
}
