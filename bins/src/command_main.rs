//! `cassie-command`: the operator's command sender for `cassie-control --command-source
//! service`. See `cassie-command --help`.

use cassie_io::{CommandMsg, CommandPublisher, CommandSender, ShmSettings, StatusSubscriber, validate_command};
use cassie_robot::cli::CommandArgs;
use cassie_robot::status::status_json;
use clap::Parser;
use std::io::Write as _;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Sends and counts.
struct Sender {
    publisher: CommandPublisher,
    sent: u64,
    delivered: u64,
    first_seq: Option<u64>,
    last_seq: u64,
}

impl Sender {
    fn send(&mut self, make: impl Fn(u64) -> CommandMsg) -> Result<(), String> {
        let c = make(self.publisher.next_seq());
        let n = self.publisher.send_command(&c).map_err(|e| e.to_string())?;
        self.sent += 1;
        self.delivered += n as u64;
        self.first_seq.get_or_insert(c.seq);
        self.last_seq = c.seq;
        Ok(())
    }
}

fn run(args: &CommandArgs, stop: &AtomicBool) -> Result<Sender, String> {
    let limits = args.command_limits.limits()?;
    let (vx, vy, w) = (args.speed, args.lateral, args.yaw_rate);
    let mut probe = CommandMsg::velocity(0, vx, vy, w);
    if args.rearm {
        probe = probe.with_rearm();
    }
    if args.damp {
        probe = probe.with_damp();
    }
    validate_command(&probe, &limits).map_err(|e| format!("refusing to send: {e}"))?;
    if !(args.rate_hz.is_finite() && args.rate_hz > 0.0) {
        return Err(format!("--rate-hz must be > 0, got {}", args.rate_hz));
    }
    let settings = ShmSettings::with_prefix(args.shm_prefix.clone());
    let publisher = CommandPublisher::new(&settings).map_err(|e| format!("command service: {e}"))?;
    let t0 = Instant::now();
    while publisher.receivers() == 0 {
        if t0.elapsed().as_secs_f64() * 1e3 > args.wait_ms || stop.load(Ordering::Relaxed) {
            return Err(format!("no robot binary listens on {} (waited {} ms)", settings.command_name(), args.wait_ms));
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let mut s = Sender { publisher, sent: 0, delivered: 0, first_seq: None, last_seq: 0 };
    let plain = move |seq| CommandMsg::velocity(seq, vx, vy, w);
    if args.rearm {
        // The robot re-arms on a request that follows a command without it (an edge).
        s.send(plain)?;
        s.send(|seq| plain(seq).with_rearm())?;
    } else if args.damp {
        s.send(|seq| plain(seq).with_damp())?;
    } else {
        s.send(plain)?;
    }
    if !args.once {
        let period = Duration::from_secs_f64(1.0 / args.rate_hz);
        let start = Instant::now();
        let mut next = start + period;
        while !stop.load(Ordering::Relaxed) && args.duration.is_none_or(|d| start.elapsed().as_secs_f64() < d) {
            let now = Instant::now();
            if now < next {
                std::thread::sleep((next - now).min(Duration::from_millis(10)));
                continue;
            }
            next += period;
            s.send(plain)?;
        }
        // Leaving: an explicit stop rather than waiting for the robot's timeout.
        s.send(|seq| CommandMsg::velocity(seq, 0.0, 0.0, 0.0))?;
    }
    std::thread::sleep(Duration::from_secs_f64(args.linger_ms.max(0.0) * 1e-3));
    Ok(s)
}

/// `--status`: prints the newest status (one line), or every new one for --duration s; returns
/// how many were printed.
fn watch(args: &CommandArgs, stop: &AtomicBool) -> Result<u64, String> {
    let settings = ShmSettings::with_prefix(args.shm_prefix.clone());
    let mut sub = StatusSubscriber::new(&settings).map_err(|e| format!("status service: {e}"))?;
    let t0 = Instant::now();
    let mut printed = 0u64;
    loop {
        if let Some(s) = sub.latest().map_err(|e| e.to_string())? {
            // A closed stdout (`| head`) ends the watch quietly.
            if writeln!(std::io::stdout().lock(), "{}", status_json(&s)).is_err() {
                return Ok(printed);
            }
            printed += 1;
            if args.duration.is_none() {
                return Ok(printed);
            }
        }
        let waited = t0.elapsed().as_secs_f64();
        if stop.load(Ordering::Relaxed) || args.duration.is_some_and(|d| waited >= d) {
            break;
        }
        if printed == 0 && args.duration.is_none() && waited * 1e3 > args.wait_ms {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    if printed == 0 {
        return Err(format!(
            "no status on {} (waited {:.0} ms): no robot binary publishing",
            settings.status_name(),
            t0.elapsed().as_secs_f64() * 1e3
        ));
    }
    Ok(printed)
}

fn main() -> ExitCode {
    let args = CommandArgs::parse();
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        if let Err(e) = signal_hook::flag::register(sig, Arc::clone(&stop)) {
            eprintln!("cassie-command: cannot install the signal handler: {e}");
            return ExitCode::FAILURE;
        }
    }
    if args.status {
        return match watch(&args, &stop) {
            Ok(_) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("cassie-command: {e}");
                ExitCode::from(2)
            }
        };
    }
    match run(&args, &stop) {
        Ok(s) => {
            println!(
                "{{\"sent\":{},\"delivered\":{},\"first_seq\":{},\"last_seq\":{}}}",
                s.sent,
                s.delivered,
                s.first_seq.unwrap_or(0),
                s.last_seq
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("cassie-command: {e}");
            ExitCode::from(2)
        }
    }
}
