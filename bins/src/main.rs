//! `cassie-control`: the robot binary. See `cassie-control --help` and the library docs.

use cassie_io::{CommandSubscriber, JointOffsets, ShmController, ShmSettings, UdpController, UdpSettings};
use cassie_robot::cli::{Args, CommandSourceKind, TransportKind};
use cassie_robot::command::CommandSettings;
use cassie_robot::robot::{CommandSource, Robot, RobotConfig};
use cassie_robot::robot_config::RobotSettings;
use cassie_robot::run::{LoopSettings, LoopStats, run};
use cassie_robot::safety::{RearmSource, SafetySettings};
use cassie_robot::status::{StatusSlot, StatusStats, StatusThread};
use clap::Parser;
use controller::{Controller, ControllerSettings};
use estimator::{EstimatorSettings, StateEstimator};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

/// The robot-out checks: the transports leave the IMU to the robot stack, which judges it per
/// field (`cassie_robot::imu`).
fn out_limits(args: &Args) -> cassie_io::OutLimits {
    cassie_io::OutLimits { position_margin: args.position_margin, imu_per_field: true, ..cassie_io::OutLimits::default() }
}

fn build(args: &Args) -> Result<Robot, String> {
    let settings = ControllerSettings::from_file(&args.settings).map_err(|e| format!("{}: {e}", args.settings.display()))?;
    let cassie = dynamics::Cassie::shipped().map_err(|e| format!("model: {e}"))?;
    let est_settings = match Some(&args.estimator_settings).filter(|p| p.as_os_str() != "none") {
        Some(p) => {
            let text = std::fs::read_to_string(p).map_err(|e| format!("{}: {e}", p.display()))?;
            EstimatorSettings::from_toml_str(&text).map_err(|e| format!("{}: {e}", p.display()))?
        }
        None => EstimatorSettings::default(),
    };
    let estimator = StateEstimator::new(&cassie, est_settings).map_err(|e| format!("estimator: {e}"))?;
    let controller = Controller::new(cassie, settings).map_err(|e| format!("controller: {e}"))?;
    let safety = SafetySettings {
        velocity_trip: args.velocity_trip,
        damping_gain: args.damping_gain,
        watchdog_s: args.watchdog_ms * 1e-3,
        restart_gap_s: args.restart_gap_ms * 1e-3,
        bad_data_limit: args.bad_data_limit,
        arm_on_connect: args.arm_on_connect,
        rearm_source: match args.command_source {
            CommandSourceKind::Radio => RearmSource::Radio,
            CommandSourceKind::Service => RearmSource::Command,
        },
        ..SafetySettings::default()
    };
    let command = match (args.command_source, args.speed) {
        (CommandSourceKind::Service, Some(_)) => return Err("--speed and --command-source service exclude each other".into()),
        (CommandSourceKind::Service, None) => {
            let limits = args.command_limits.limits()?;
            if !(args.command_timeout_ms.is_finite() && args.command_timeout_ms > 0.0) {
                return Err(format!("--command-timeout-ms must be > 0, got {}", args.command_timeout_ms));
            }
            CommandSource::Service(CommandSettings { limits, timeout_s: args.command_timeout_ms * 1e-3 })
        }
        (CommandSourceKind::Radio, Some(vx)) => {
            // The same check as an operator's command: a typo such as `--speed 50` is refused here.
            let limits = args.command_limits.limits()?;
            cassie_io::validate_command(&cassie_io::CommandMsg::velocity(0, vx, args.lateral, args.yaw_rate), &limits).map_err(|e| {
                format!("--speed/--lateral/--yaw-rate: {e} (bounds: --command-vx-range, --command-vy-max, --command-yaw-rate-max)")
            })?;
            CommandSource::Constant([vx, args.lateral, args.yaw_rate])
        }
        (CommandSourceKind::Radio, None) => CommandSource::Radio([args.radio_scale[0], args.radio_scale[1], args.radio_scale[2]]),
    };
    let offsets = match Some(&args.robot_config).filter(|p| p.as_os_str() != "none") {
        Some(p) => RobotSettings::from_file(p).map_err(|e| format!("{}: {e}", p.display()))?.joint_offsets,
        None => JointOffsets::ZERO,
    };
    let logs = cassie_robot::live::open_logs(args.log.as_deref(), args.live)?;
    let cfg = RobotConfig { safety, command, deadline_ns: (args.deadline_us * 1000.0) as u64, offsets, out_limits: out_limits(args) };
    let mut robot = Robot::new(controller, estimator, cfg, logs);
    if let CommandSource::Service(s) = command {
        let settings = ShmSettings::with_prefix(args.shm_prefix.clone());
        let rx = CommandSubscriber::new(&settings, s.limits).map_err(|e| format!("command service: {e}"))?;
        eprintln!("cassie-control: commands from {}", settings.command_name());
        robot.set_command_receiver(Box::new(rx));
    }
    Ok(robot)
}

fn summary(
    robot: &Robot,
    stats: &LoopStats,
    link: cassie_io::LinkStats,
    log: Option<Result<u64, String>>,
    status: Option<StatusStats>,
    rt: &str,
) -> String {
    let s = robot.histogram.summary();
    let c = robot.counters;
    let k = robot.commands.counters;
    let log = match log {
        None => "null".to_string(),
        Some(Ok(d)) => format!("{{\"dropped\":{d}}}"),
        Some(Err(e)) => format!("{{\"error\":{e:?}}}"),
    };
    let status = status.map_or("null".to_string(), |s| {
        format!("{{\"published\":{},\"errors\":{},\"normal_policy\":{}}}", s.published, s.errors, s.normal_policy)
    });
    format!(
        "{{\"ended_by\":\"{}\",\"latency_us\":{{\"n\":{},\"median\":{:.2},\"p99\":{:.2},\"p999\":{:.2},\"max\":{:.2},\"deadline\":{:.0},\"deadline_misses\":{}}},\
\"packets\":{},\"bad\":{},\"invalid\":{},\"seq_bad\":{},\"estimator_bad\":{},\"estimator_bridged\":{},\"controller_ticks\":{},\"qp_fallback\":{},\"clamped\":{},\
\"watchdog\":{},\"damping_packets\":{},\"transport_errors\":{},\"link\":{{\"received\":{},\"lost\":{},\"superseded\":{},\"invalid\":{},\"repeated\":{},\"stale\":{}}},\
\"controller_command_rejections\":{},\"commands\":{{\"accepted\":{},\"rejected\":{},\"stale\":{},\"timeouts\":{},\"rearm_requests\":{},\"damp_requests\":{},\"errors\":{},\"last_rejected\":\"{}\"}},\
\"last_invalid\":\"{}\",\"bad_fields\":{},\"imu_repaired\":{},\"events\":{},\"final_reason\":\"{}\",\"t\":{:.4},\"log\":{},\"status\":{},\"rt\":{}}}",
        stats.ended_by,
        s.n,
        s.median_us,
        s.p99_us,
        s.p999_us,
        s.max_us,
        s.deadline_us,
        s.deadline_misses,
        c.packets,
        c.bad,
        c.invalid,
        c.seq_bad,
        c.estimator_bad,
        c.estimator_bridged,
        c.controller_ticks,
        c.qp_fallback,
        c.clamped,
        c.watchdog,
        c.damping_packets,
        stats.transport_errors,
        link.received,
        link.lost,
        link.superseded,
        link.invalid,
        link.repeated,
        link.stale,
        c.controller_command_rejections,
        k.accepted,
        k.rejected,
        k.stale,
        k.timeouts,
        k.rearm_requests,
        k.damp_requests,
        c.command_errors,
        robot.commands.last_rejected,
        robot.last_invalid,
        robot.bad_fields.to_json(),
        c.imu_repaired,
        robot.events.total,
        robot.supervisor.damping().map_or("", |r| r.as_str()),
        robot.time(),
        log,
        status,
        rt
    )
}

/// Every allocation of the loop's thread comes from the real-time pool (`cassie_robot::rt`).
#[global_allocator]
static ALLOC: cassie_robot::rt::RtAllocator<std::alloc::System> = cassie_robot::rt::RtAllocator::new(std::alloc::System);

fn rt_json() -> String {
    cassie_robot::rt::stats().to_json()
}

/// Real-time set-up of the loop's thread (this one): the pool, `mlockall`, the stack pre-faulted.
fn rt_setup(args: &Args) -> Result<(), String> {
    if args.rt_pool_mib == 0 {
        return Err("--rt-pool-mib must be ≥ 1".into());
    }
    cassie_robot::rt::init_pool(args.rt_pool_mib << 20);
    if !args.no_mlockall
        && let Err(e) = cassie_robot::rt::lock_memory()
    {
        eprintln!("cassie-control: warning: {e} (pages may be swapped or faulted in the loop; run with CAP_IPC_LOCK)");
    }
    cassie_robot::rt::prefault_stack();
    Ok(())
}

fn main() -> ExitCode {
    let args = Args::parse();
    // A panic on any thread ends the loop through the damping sequence (exit code 3).
    cassie_robot::panic_guard::install();
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        if let Err(e) = signal_hook::flag::register(sig, Arc::clone(&stop)) {
            eprintln!("cassie-control: cannot install the signal handler: {e}");
            return ExitCode::FAILURE;
        }
    }
    if !(args.status_period_ms.is_finite() && args.status_period_ms >= 0.0) {
        eprintln!("cassie-control: --status-period-ms must be ≥ 0, got {}", args.status_period_ms);
        return ExitCode::FAILURE;
    }
    let mut robot = match build(&args) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("cassie-control: {e}");
            return ExitCode::FAILURE;
        }
    };
    let status = match args.status_period_ms {
        0.0 => None,
        p => {
            let slot = StatusSlot::new();
            let settings = ShmSettings::with_prefix(args.shm_prefix.clone());
            match StatusThread::spawn(&settings, slot.clone(), Duration::from_secs_f64(p * 1e-3)) {
                Ok(t) => {
                    robot.set_status_slot(slot.clone());
                    Some((slot, t))
                }
                Err(e) => {
                    eprintln!("cassie-control: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
    };
    let ls = LoopSettings { duration: args.duration.map(Duration::from_secs_f64), ..LoopSettings::default() };
    if let Err(e) = rt_setup(&args) {
        eprintln!("cassie-control: {e}");
        return ExitCode::FAILURE;
    }
    let limits = out_limits(&args);
    let (stats, link) = match args.transport {
        TransportKind::Shm => match ShmController::new(&ShmSettings::with_prefix(args.shm_prefix.clone())) {
            Ok(mut l) => {
                l.set_limits(limits);
                eprintln!("cassie-control: shm services {}/robot_out, {}/robot_in; running", args.shm_prefix, args.shm_prefix);
                cassie_robot::rt::enter();
                let s = run(&mut robot, &mut l, &ls, &stop);
                cassie_robot::rt::leave();
                (s, cassie_io::ControllerTransport::stats(&l))
            }
            Err(e) => {
                eprintln!("cassie-control: shared memory: {e}");
                return ExitCode::FAILURE;
            }
        },
        TransportKind::Udp => {
            let us = UdpSettings { local: args.udp_local, peer: args.udp_robot, source: None };
            match UdpController::new(&us) {
                Ok(mut l) => {
                    l.set_limits(limits);
                    eprintln!("cassie-control: udp {} ↔ {}; running", args.udp_local, args.udp_robot);
                    cassie_robot::rt::enter();
                    let s = run(&mut robot, &mut l, &ls, &stop);
                    cassie_robot::rt::leave();
                    (s, cassie_io::ControllerTransport::stats(&l))
                }
                Err(e) => {
                    eprintln!("cassie-control: udp: {e}");
                    return ExitCode::FAILURE;
                }
            }
        }
    };
    let status = status.map(|(slot, thread)| {
        slot.mark_final();
        thread.finish()
    });
    let log = robot.finish_log();
    println!("{}", summary(&robot, &stats, link, log, status, &rt_json()));
    ExitCode::from(cassie_robot::run::exit_code(&stats))
}
