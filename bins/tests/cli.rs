//! Command-line parsing of both binaries (clap's own consistency checks included).
#![allow(clippy::expect_used, clippy::unwrap_used)]

use cassie_robot::cli::{Args, CommandArgs, CommandSourceKind};
use clap::{CommandFactory, Parser};

#[test]
fn clap_definitions_are_consistent() {
    Args::command().debug_assert();
    CommandArgs::command().debug_assert();
}

#[test]
fn robot_defaults_keep_the_radio_and_the_shipped_files() {
    let a = Args::try_parse_from(["cassie-control"]).unwrap();
    assert_eq!(a.command_source, CommandSourceKind::Radio);
    assert_eq!(a.robot_config.to_str(), Some("config/robot.toml"));
    assert_eq!(a.position_margin, 0.2);
    let l = a.command_limits.limits().unwrap();
    assert_eq!((l.vx, l.vy_max, l.yaw_rate_max), ([-1.0, 2.0], 0.5, 1.0));
    assert_eq!(a.command_timeout_ms, 500.0);
}

#[test]
fn service_source_and_limits_parse_and_are_checked() {
    let a = Args::try_parse_from([
        "cassie-control",
        "--command-source",
        "service",
        "--command-vx-range",
        "-0.5",
        "1.5",
        "--command-timeout-ms",
        "250",
    ])
    .unwrap();
    assert_eq!(a.command_source, CommandSourceKind::Service);
    assert_eq!(a.command_limits.limits().unwrap().vx, [-0.5, 1.5]);
    assert!(Args::try_parse_from(["cassie-control", "--command-source", "joystick"]).is_err());
    let bad = Args::try_parse_from(["cassie-control", "--command-vx-range", "0.5", "1.5"]).unwrap();
    assert!(bad.command_limits.limits().unwrap_err().contains("vx"), "a range without 0 is refused");
}

#[test]
fn the_operator_cli_parses_rearm_damp_and_negative_speeds() {
    let c = CommandArgs::try_parse_from(["cassie-command", "--speed", "-0.5", "--rearm", "--once"]).unwrap();
    assert!(c.rearm && c.once && !c.damp);
    assert_eq!(c.speed, -0.5);
    assert!(CommandArgs::try_parse_from(["cassie-command", "--rearm", "--damp"]).is_err(), "re-arm and damp exclude each other");
    let c = CommandArgs::try_parse_from(["cassie-command", "--shm-prefix", "x", "--rate-hz", "50", "--duration", "2"]).unwrap();
    assert_eq!((c.shm_prefix.as_str(), c.rate_hz, c.duration), ("x", 50.0, Some(2.0)));
}
