"""State estimation during running (issue 6): the open-loop 20 s run (controller on the true
state, the estimator on noisy simulated IMU + encoders alongside) and the closed-loop 30 s run
(controller on the estimate), both at 1.0 m/s (``--speed``); rewrites the ``estimation`` section
of docs/experiments.md (only that section; ``--no-write`` just prints it).

    .venv/bin/python benchmarks/estimation.py [--open-duration 20] [--closed-duration 30] [--seed 0]
    .venv/bin/python benchmarks/estimation.py --speed 2.5 --estimator-settings FILE --no-write
"""

from __future__ import annotations

import argparse
import datetime
import re
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

DOC = Path(__file__).resolve().parents[1] / "docs" / "experiments.md"
START, END = "<!-- estimation:start -->", "<!-- estimation:end -->"


def run(closed: bool, duration: float, seed: int, speed: float = 1.0, settings: str | None = None):
    from cassie_control.estimation import MUJOCO_SETTINGS, EstimatorObserver
    from cassie_control.sim import simulate

    obs = EstimatorObserver(noise=True, seed=seed, feed_estimate=closed, settings_toml=settings or MUJOCO_SETTINGS)
    r = simulate(duration=duration, speed=speed, observer=obs)
    return r, obs.summary()


def section(args, open_run, closed_run) -> str:
    from cassie_control import estimation as e

    cmd = "python benchmarks/estimation.py" + "".join(
        f" --{k} {v}" for k, v in (("open-duration", args.open_duration), ("closed-duration", args.closed_duration),
                                    ("seed", args.seed))) + (f" --speed {args.speed}" if args.speed != 1.0 else "") + (
        f" --estimator-settings {args.estimator_settings}" if args.estimator_settings else "")
    rows = []
    for label, (r, s) in (("open loop (true state to the controller)", open_run),
                          ("closed loop (estimate to the controller)", closed_run)):
        rows.append(f"| {label} | {s['window']:.1f} | {'yes' if r.fell else 'no'} | {r.mean_speed:.3f} | "
                    f"{s['vel_rms']:.4f} | {s['roll_rms_deg']:.3f} / {s['pitch_rms_deg']:.3f} | "
                    f"{100 * s['height_rms']:.2f} | {s['yaw_drift_deg']:+.2f} | {s['xy_drift']:.3f} / {s['distance']:.1f} | "
                    f"{s['contact_agreement']:.2f} |")
    s_open = open_run[1]
    return "\n".join([
        START,
        f"Command: `{cmd}` ({datetime.date.today().isoformat()}; speed {args.speed:g} m/s from the stand keyframe, MuJoCo 2 kHz, "
        "controller 1 kHz, the estimator at 2 kHz through `cassie_control.estimation.EstimatorObserver`; errors over the "
        "whole run, every 2 kHz sample, estimate vs MuJoCo's state at the same instant).",
        "",
        f"Sensors: IMU site `imu` with white noise {e.GYRO_STD} rad/s and {e.ACCEL_STD} m/s² per sample and constant biases "
        f"gyro {list(e.GYRO_BIAS)} rad/s, accel {list(e.ACCEL_BIAS)} m/s²; encoders +{e.ENCODER_STD} rad, rates "
        f"+{e.ENCODER_RATE_STD} rad/s white noise. Estimator settings `estimation.MUJOCO_SETTINGS`: contact thresholds "
        "knee −0.1 / heel −0.07 rad with 0.02 rad release margin (the authors' −0.015/−0.01 fire on the springs' "
        "ringing in swing), flat-ground prior at touchdown (height −5 ± 6 mm of the rear point).",
        "",
        "Targets (issue 6): velocity RMS ≤ 0.05 m/s, roll/pitch RMS ≤ 0.5°, height RMS ≤ 2 cm; yaw and horizontal "
        "position are unobservable (drift reported).",
        "",
        "| run | s | fell | mean speed (m/s) | pelvis velocity RMS (m/s) | roll / pitch RMS (°) | height RMS (cm) "
        "| yaw drift (°) | horizontal drift (m) / distance (m) | contact agreement |",
        "|---|---|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        f"Estimated biases after the open-loop run: gyro {s_open['gyro_bias_est']} (true {s_open['gyro_bias_true']}), "
        f"accel {s_open['accel_bias_est']} (true {s_open['accel_bias_true']}). The horizontal accelerometer bias is "
        "barely observable when running straight (it trades against tilt: 0.06 m/s² ≈ 0.35°), which sets the pitch "
        "error floor. Without the flat-ground prior the height drifts ~4 cm/s (the foot rolls, the rear contact "
        "point rises 1–5 mm per stance); with the authors' thresholds swing-leg spring ringing gives spurious "
        "contacts (velocity RMS 0.05–0.06 m/s, height 10 cm after 4 s).",
        END,
    ])


def replace_section(text: str, new: str) -> str:
    pat = re.compile(re.escape(START) + ".*?" + re.escape(END), re.S)
    if pat.search(text):
        return pat.sub(lambda _: new, text)
    return text.rstrip("\n") + "\n\n## State estimation (issue 6)\n\n" + new + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--open-duration", type=float, default=20.0)
    ap.add_argument("--closed-duration", type=float, default=30.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--speed", type=float, default=1.0, help="commanded speed (m/s)")
    ap.add_argument("--estimator-settings", type=Path, help="estimator TOML (default config/estimator.toml)")
    ap.add_argument("--no-write", action="store_true", help="print the section, do not touch docs/experiments.md")
    args = ap.parse_args()
    settings = args.estimator_settings.read_text() if args.estimator_settings else None
    with ProcessPoolExecutor(2) as pool:
        fo = pool.submit(run, False, args.open_duration, args.seed, args.speed, settings)
        fc = pool.submit(run, True, args.closed_duration, args.seed, args.speed, settings)
        open_run, closed_run = fo.result(), fc.result()
    new = section(args, open_run, closed_run)
    print(new)
    if not args.no_write:
        DOC.write_text(replace_section(DOC.read_text(), new))  # re-read right before writing
        print(f"wrote {DOC}", file=sys.stderr)
    return 1 if closed_run[0].fell else 0


if __name__ == "__main__":
    sys.exit(main())
