//! Settings: defaults, TOML loading, validate() errors.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use fsm::{BlendShape, Fsm, FsmError, FsmSettings, GaitSettings, Mode, RaibertSettings, SlipTargetKind, SwingEndCondition, SwingSettings};

#[test]
fn defaults_are_the_papers() {
    let s = FsmSettings::default();
    s.validate().unwrap();
    assert_eq!((s.gait.stance_duration, s.gait.flight_duration), (0.30, 0.10));
    assert!(!s.gait.variable_timing);
    assert_eq!((s.gait.blend.window, s.gait.blend.tau, s.gait.blend.shape), (0.05, 0.005, BlendShape::Sigmoid));
    assert_eq!(s.references.raibert.gains, [0.3, 0.6]);
    assert_eq!((s.references.slip.kp, s.references.slip.kd, s.references.slip.rest_length), (65.0, 5.0, 0.85));
    assert_eq!(s.references.command.max_linear_accel, 0.5);
    let a = GaitSettings::authors();
    assert_eq!((a.stance_duration, a.flight_duration, a.variable_timing), (0.30, 0.09, true));
    assert_eq!(RaibertSettings::authors().gains, [0.01, 0.3]);
}

#[test]
fn full_settings_from_toml() {
    let text = r#"
        [gait]
        flight_duration = 0.09
        initial_mode = "right_flight"
        start_time = -0.1
        variable_timing = true
        [gait.blend]
        shape = "exponential"
        window = 0.025

        [references.raibert]
        gains = [0.01, 0.3]
        [references.swing]
        end_condition = "natural"
        mid_height = 0.25
        [references.slip]
        target = "pelvis_relative_to_toe"
        rest_length = 0.9
        [references.command]
        max_linear_accel = 1.0
    "#;
    let s: FsmSettings = toml::from_str(text).unwrap();
    s.validate().unwrap();
    assert_eq!(s.gait.stance_duration, 0.30, "unset fields keep defaults");
    assert_eq!((s.gait.flight_duration, s.gait.initial_mode, s.gait.start_time), (0.09, Mode::RightFlight, -0.1));
    assert_eq!((s.gait.blend.shape, s.gait.blend.window, s.gait.blend.tau), (BlendShape::Exponential, 0.025, 0.005));
    assert_eq!(s.references.raibert.gains, [0.01, 0.3]);
    assert_eq!(s.references.swing.end_condition, SwingEndCondition::Natural);
    assert_eq!(s.references.swing.mid_height, 0.25);
    assert_eq!(s.references.slip.target, SlipTargetKind::PelvisRelativeToToe);
    assert_eq!(s.references.command.max_linear_accel, 1.0);
    let mut clock = Fsm::new(s.gait).unwrap();
    assert_eq!(clock.update(-0.05, &fsm::GaitInput::NONE).unwrap().mode, Mode::RightFlight);
}

#[test]
fn gait_settings_alone_and_unknown_fields() {
    let g: GaitSettings = toml::from_str("stance_duration = 0.28").unwrap();
    assert_eq!((g.stance_duration, g.flight_duration), (0.28, 0.10));
    assert!(toml::from_str::<GaitSettings>("stance_time = 0.3").is_err());
    assert!(toml::from_str::<GaitSettings>("initial_mode = \"double_stance\"").is_err());
}

fn field_of(r: Result<(), FsmError>) -> &'static str {
    match r {
        Err(FsmError::InvalidSetting { field, .. }) => field,
        other => panic!("expected InvalidSetting, got {other:?}"),
    }
}

#[test]
fn validate_rejects_bad_values() {
    let d = GaitSettings::default();
    let cases: [(GaitSettings, &str); 9] = [
        (GaitSettings { stance_duration: -0.3, ..d }, "stance_duration"),
        (GaitSettings { stance_duration: f64::NAN, ..d }, "stance_duration"),
        (GaitSettings { flight_duration: 0.0, ..d }, "flight_duration"),
        (GaitSettings { start_time: f64::INFINITY, ..d }, "start_time"),
        (GaitSettings { stance_scale_limit: 1.0, ..d }, "stance_scale_limit"),
        (GaitSettings { blend: fsm::BlendSettings { window: 0.0, ..d.blend }, ..d }, "blend.window"),
        (GaitSettings { blend: fsm::BlendSettings { window: -0.05, ..d.blend }, ..d }, "blend.window"),
        (GaitSettings { blend: fsm::BlendSettings { tau: f64::NAN, ..d.blend }, ..d }, "blend.tau"),
        (GaitSettings { rest_length: 0.0, ..d }, "rest_length"),
    ];
    for (s, field) in cases {
        assert_eq!(field_of(s.validate()), field);
        assert!(Fsm::new(s).is_err());
    }
    // NaN straight from TOML.
    let g: GaitSettings = toml::from_str("flight_duration = nan").unwrap();
    assert_eq!(field_of(g.validate()), "flight_duration");
    // References.
    let mut s = FsmSettings::default();
    s.references.raibert.x_limits = [0.4, -0.4];
    assert_eq!(field_of(s.validate()), "raibert.x_limits");
    let mut s = FsmSettings::default();
    s.references.swing = SwingSettings { mid_time_fraction: 1.0, ..SwingSettings::default() };
    assert_eq!(field_of(s.validate()), "swing.mid_time_fraction");
    let mut s = FsmSettings::default();
    s.references.command.max_linear_accel = 0.0;
    assert_eq!(field_of(s.validate()), "command.max_linear_accel");
    assert!(fsm::CommandFilter::new(s.references.command).is_err());
}
