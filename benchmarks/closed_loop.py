"""Closed-loop speed: MuJoCo (2 kHz) + the Rust controller (1 kHz) through the Python bindings,
one process on one core. Prints the median real-time factor of ``--runs`` 10 s runs at 1 m/s.

    .venv/bin/python benchmarks/closed_loop.py [--runs 3] [--duration 10]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics

from cassie_control.sim import simulate


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--duration", type=float, default=10.0)
    args = ap.parse_args()
    os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})  # one core
    factors = [simulate(duration=args.duration, speed=1.0).realtime_factor for _ in range(args.runs)]
    print(json.dumps({"realtime_factor_median": statistics.median(factors), "runs": factors,
                      "load_average": os.getloadavg()}))


if __name__ == "__main__":
    main()
