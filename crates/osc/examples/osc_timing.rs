//! Per-update OSC times on the recorded running states (crates/osc/benches/running_states.jsonl),
//! with the shipped controller's settings: the median and tails per FSM mode, and how often each
//! constraint-screening path was taken. The states are replayed in time order, `--repeats` times.
//! `--no-active-set` turns the active-set warm path off (screening stays on).
//!
//! `cargo run --release -p osc --example osc_timing -- [--repeats N] [--no-screening] [--no-active-set]`

#[path = "../benches/recorded.rs"]
mod recorded;

use dynamics::Data;
use std::time::Instant;

fn quantile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[k.min(sorted.len() - 1)]
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let repeats: usize =
        args.iter().position(|a| a == "--repeats").and_then(|k| args.get(k + 1)).and_then(|a| a.parse().ok()).unwrap_or(20);
    let screen = !args.iter().any(|a| a == "--no-screening");
    let active_set = !args.iter().any(|a| a == "--no-active-set");
    let states = recorded::load()?;
    let (cassie, osc) = recorded::shipped_osc(screen)?;
    let settings = osc::OscSettings { active_set, ..osc.settings().clone() };
    let mut osc = osc::Osc::new(&cassie, settings, osc.objectives().to_vec())?;
    let mut data = Data::new(&cassie.model);
    let mut speeds: Vec<f64> = states.iter().map(|s| s.speed).collect();
    speeds.dedup();
    let on_off = |b: bool| if b { "on" } else { "off" };
    println!(
        "constraint screening {}, active-set warm path {}; {repeats} replays of each run's recorded states",
        on_off(screen),
        on_off(screen && active_set)
    );
    println!("| speed | mode | updates | median µs | p90 µs | p99 µs | max µs | no solver | active set | without limits | full | both |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for speed in speeds {
        let run: Vec<&recorded::State> = states.iter().filter(|s| s.speed == speed).collect();
        let mut times: [Vec<f64>; 4] = Default::default();
        let mut paths = [[0usize; osc::SolvePath::ALL.len()]; 4];
        // One untimed pass warms caches and every mode's solver.
        for s in &run {
            osc.update(&cassie, &mut data, &s.input());
        }
        for _ in 0..repeats {
            for s in &run {
                let input = s.input();
                let t0 = Instant::now();
                let out = osc.update(&cassie, &mut data, &input);
                let dt = t0.elapsed().as_secs_f64() * 1e6;
                if !out.status.is_usable() {
                    return Err(format!("{speed} m/s: QP status {:?}", out.status).into());
                }
                times[s.mode].push(dt);
                paths[s.mode][usize::from(osc.solve_path(s.stance()).code())] += 1;
            }
        }
        for (mode, name) in recorded::MODE_NAMES.iter().enumerate() {
            let t = &mut times[mode];
            if t.is_empty() {
                continue;
            }
            t.sort_by(f64::total_cmp);
            let n = t.len() as f64;
            let pct = |c: usize| format!("{:.0} %", 100.0 * c as f64 / n);
            println!(
                "| {speed:.1} | {name} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {} | {} | {} | {} | {} |",
                t.len(),
                quantile(t, 0.5),
                quantile(t, 0.9),
                quantile(t, 0.99),
                t[t.len() - 1],
                pct(paths[mode][0]),
                pct(paths[mode][4]),
                pct(paths[mode][1]),
                pct(paths[mode][2]),
                pct(paths[mode][3])
            );
        }
    }
    Ok(())
}
