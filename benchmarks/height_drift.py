"""The estimated pelvis height's error against the distance run: one run from standing with the
controller on the InEKF's estimate and the estimator's touchdown detector (as on the robot binary),
then per time window the distance from the start and the height error (estimate − truth): mean,
RMS and max, in mm.

    .venv/bin/python benchmarks/height_drift.py --speed 2.5 --duration 100
    .venv/bin/python benchmarks/height_drift.py --speed 0 --stand 10 --duration 10 --window 1
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from pathlib import Path

from cassie_control.estimation import MUJOCO_SETTINGS, EstimatorObserver
from cassie_control.sim import simulate


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=2.5)
    ap.add_argument("--duration", type=float, default=100.0)
    ap.add_argument("--seed", type=int, default=1, help="the sensor noise's seed")
    ap.add_argument("--window", type=float, default=10.0, help="window length (s)")
    ap.add_argument("--stand", type=float, default=1.0, help="standing time before the command (s); "
                    "a value >= --duration stands the whole run")
    ap.add_argument("--estimator-settings", type=Path, help="estimator TOML (default config/estimator.toml)")
    args = ap.parse_args(argv)
    settings = args.estimator_settings.read_text() if args.estimator_settings else MUJOCO_SETTINGS
    obs = EstimatorObserver(noise=True, seed=args.seed, feed_contacts=True, record=True, settings_toml=settings)
    res = simulate(duration=args.duration, speed=args.speed, observer=obs, stand=args.stand)
    s = obs.series()
    t, q_true, q_est = s["t"], s["q_true"], s["q_est"]
    dz = 1e3 * (q_est[:, 2] - q_true[:, 2])
    dist = np.linalg.norm(q_true[:, :2] - q_true[0, :2], axis=1)
    print(json.dumps({"speed": args.speed, "seed": args.seed, "fell": res.fell, "time_to_fall": res.time_to_fall}))
    print("| window (s) | distance at its end (m) | height error mean / RMS / max (mm) |")
    print("|---|---|---|")
    for a in np.arange(0.0, t[-1], args.window):
        m = (t >= a) & (t < a + args.window)
        if m.any():
            e = dz[m]
            print(f"| {a:.0f}–{a + args.window:.0f} | {dist[m][-1]:.0f} | {e.mean():.1f} / {np.sqrt((e ** 2).mean()):.1f} / {np.abs(e).max():.1f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
