"""Closed-loop speed: MuJoCo (2 kHz) + the Rust controller (1 kHz) through the Python bindings,
one process on one core. Prints the median real-time factor of ``--runs`` runs at ``--speed``,
and each run's mean speed (the controller's behaviour, to compare settings).

    .venv/bin/python benchmarks/closed_loop.py [--runs 3] [--duration 10] [--speed 1.0] [--no-screening]

``--no-screening`` turns the OSC's constraint screening off (every tick solves the full QP).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics

from cassie_control import Controller
from cassie_control.sim import simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--no-screening", action="store_true")
    args = ap.parse_args()
    settings = Controller.default_settings()
    if args.no_screening:
        settings = settings.replace("[osc]\n", "[osc]\nscreen_constraints = false\n", 1)
        Controller(settings)  # fails loudly if the settings text did not take
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    runs = [simulate(duration=args.duration, speed=args.speed, settings=settings) for _ in range(args.runs)]
    factors = [r.realtime_factor for r in runs]
    print(json.dumps({"realtime_factor_median": statistics.median(factors), "runs": factors,
                      "mean_speed": [round(r.mean_speed, 4) for r in runs], "fell": [r.fell for r in runs],
                      "screening": not args.no_screening, "load_average": os.getloadavg()}))


if __name__ == "__main__":
    main()
