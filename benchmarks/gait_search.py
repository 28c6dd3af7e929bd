"""Random search over gait parameters in MuJoCo, to find settings that run faster.

Stage 1 samples ``--n`` parameter sets uniformly in RANGES (seeded) and keeps those that run
``--filter-duration`` s at ``--filter-speed`` m/s without a fall; stage 2 runs each survivor through
the speed-table commands (30 s each) and prints one JSON line per survivor: its parameters, the
settings-file changes, and per command (fell, time to fall, mean speed, strides with flight).

    .venv/bin/python benchmarks/gait_search.py --seed 7 --n 70

(2026-12-13, not shipped: of this command's 6 survivors, {rest_length 0.875, flight 0.105,
stance 0.235, Raibert [0.25, 0.75], pelvis z Kd 8.5} (rounded, command ramp kept at 0.5 m/s²) ran
every speed-table command up to 2.5 m/s for 30 s, and without the projection fell in 6 of the 176
trials of the campaign against 16 for the shipped gait (`python -m cassie_control trials --settings
FILE --no-doc`, same seeds). It is kept as `benchmarks/candidates/fast.toml` and was not adopted because its toe
passes the robot binary's 20 rad/s velocity trip at toe-off (34.5 rad/s at 2.0 m/s,
`benchmarks/joint_rates.py`; the shipped gait stays below 8.3 rad/s once running), a 30 ms sensor
dropout tripped it in `tests/python/test_bridge.py::test_watchdog_damps_then_resumes`, and
because the estimator's contact detection, tuned on the shipped gait, loses accuracy on it
(velocity RMS 0.050 / 0.070 m/s open / closed loop against 0.040 / 0.053). Robustness is not part
of the search: check candidates with `python -m cassie_control trials --settings FILE --no-doc`.)
"""

from __future__ import annotations

import argparse
import json
import random
from multiprocessing import Pool

from cassie_control import Controller
from cassie_control.sim import simulate
from cassie_control.trials import set_toml

#: Sampled parameters: (settings table, key, formatter) and their ranges.
RANGES = {
    "rest": (0.85, 0.92), "flight": (0.09, 0.12), "stance": (0.23, 0.27), "rk0": (0.25, 0.4),
    "rk1": (0.5, 0.75), "acc": (0.3, 0.5), "zkp": (95.0, 135.0), "zkd": (4.0, 9.0),
}
COMMANDS = [(0, 0, 0), (0.5, 0, 0), (1.0, 0, 0), (1.5, 0, 0), (2.0, 0, 0), (2.5, 0, 0), (3.0, 0, 0),
            (0.5, -0.3, 0), (0.5, 0.3, 0), (1.0, 0, 0.5), (1.0, 0, -0.5)]


def settings(p: dict) -> str:
    """The shipped settings with the parameters `p` set."""
    s = Controller.default_settings()
    s = set_toml(s, "controller", "rest_length", f"{p['rest']}")
    s = set_toml(s, "gait", "flight_duration", f"{p['flight']}")
    s = set_toml(s, "gait", "stance_duration", f"{p['stance']}")
    s = set_toml(s, "references.raibert", "gains", f"[{p['rk0']}, {p['rk1']}]")
    s = set_toml(s, "references.command", "max_linear_accel", f"{p['acc']}")
    for side in ("left", "right"):
        s = set_toml(s, f"objectives.pelvis_trans_{side}_stance", "kp", f"[0.0, 40.0, {p['zkp']}]")
        s = set_toml(s, f"objectives.pelvis_trans_{side}_stance", "kd", f"[0.0, 10.0, {p['zkd']}]")
    return s


def stage1(job):
    p, speed, duration = job
    r = simulate(duration=duration, speed=speed, settings=settings(p), warmup=min(15.0, duration / 2))
    return p, r.fell


def stage2(p):
    out = []
    for vx, vy, wz in COMMANDS:
        r = simulate(duration=30.0, speed=vx, lateral=vy, yaw_rate=wz, settings=settings(p))
        out.append({"command": [vx, vy, wz], "fell": r.fell, "time_to_fall": r.time_to_fall,
                    "speed": round(r.mean_speed, 3), "flight": f"{r.strides_with_flight}/{r.strides}"})
    return p, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--n", type=int, default=70)
    ap.add_argument("--filter-speed", type=float, default=2.5)
    ap.add_argument("--filter-duration", type=float, default=25.0)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    rng = random.Random(args.seed)
    cands = [{k: round(rng.uniform(*RANGES[k]), 3) for k in RANGES} for _ in range(args.n)]
    with Pool(args.workers) as pool:
        survivors = [p for p, fell in pool.imap(stage1, [(c, args.filter_speed, args.filter_duration) for c in cands]) if not fell]
        print(f"# {len(survivors)} of {len(cands)} ran {args.filter_duration:g} s at {args.filter_speed:g} m/s", flush=True)
        for p, out in pool.imap(stage2, survivors):
            print(json.dumps({"params": p, "falls": sum(o["fell"] for o in out), "runs": out}), flush=True)


if __name__ == "__main__":
    main()
