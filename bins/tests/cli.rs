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

#[test]
fn status_excludes_sending_and_the_period_defaults_to_20_ms() {
    assert_eq!(Args::try_parse_from(["cassie-control"]).unwrap().status_period_ms, 20.0);
    assert!(CommandArgs::try_parse_from(["cassie-command", "--status"]).unwrap().status);
    for send in ["--rearm", "--damp", "--once"] {
        assert!(CommandArgs::try_parse_from(["cassie-command", "--status", send]).is_err(), "--status with {send}");
    }
}

#[test]
fn status_without_a_robot_binary_is_a_clear_error() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cassie-command"))
        .args(["--shm-prefix", &format!("cassie_control_test/{}/no_robot", std::process::id()), "--status", "--wait-ms", "50"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("no status on") && err.contains("no robot binary publishing"), "{err}");
    assert!(out.stdout.is_empty());
}

#[test]
fn a_negative_status_period_is_refused() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_cassie-control"))
        .args(["--shm-prefix", &format!("cassie_control_test/{}/neg", std::process::id()), "--status-period-ms=-1", "--duration", "0.1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("--status-period-ms must be ≥ 0, got -1"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
