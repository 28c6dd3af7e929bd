"""How close the gait runs to the motors' torque limits, with and without a payload.

One run from standing per (model, speed, payload) in the hardware-like simulation (true state).
Per run: the applied torque of each motor against the limit in force (the torque–speed curve at
the joint's speed, `realism.MotorModel`), after `--after` s: the stance knees' |u| median, p95
and max (N·m), and per motor the longest run of ticks at its limit (`metrics.at_limit`) and the
number of runs longer than issue 11's bound (`trials_report.LIMIT_RUN_BOUND`, 50 ticks). One JSON line per run.

    .venv/bin/python benchmarks/torque_margin.py --speeds 0,2 --payloads 0,5
    .venv/bin/python benchmarks/torque_margin.py --speeds 2 --payloads 5 --set "gait_schedule[*].rest_length=+0.02"
    .venv/bin/python benchmarks/torque_margin.py --models menagerie --speeds 2 --payloads 5

``--set`` takes ``gait_eval.settings_text``'s overrides, among them a speed-schedule row:
``gait_schedule[SPEED].KEY=VALUE``.
"""

from __future__ import annotations

import argparse
import json
import tomllib
from pathlib import Path

import numpy as np

from cassie_control import metrics, sim, sources
from cassie_control.realism import MotorModel
from cassie_control.trials_report import LIMIT_RUN_BOUND
from gait_eval import MODELS, settings_text


def measure(model: str, speed: float, payload: float, text: str, duration: float, after: float) -> dict:
    path, jm = MODELS[model]
    joint_map = tomllib.loads(Path(jm).read_text()) if jm else None
    # The trial harness's own model path: the payload edit, then mj_setConst (without it the
    # contact solver's per-body scaling stays that of the unloaded model).
    m = sources.build([("payload", payload)] if payload else [], 0, duration, path=path, joint_map=joint_map).model
    st: dict = {}
    rows = []

    def on_tick(t, c, d):
        if not st:
            act = np.asarray(sim.actuator_map(m, c.motor_names, joint_map))
            st.update(act=act, gear=m.actuator_gear[act, 0], names=list(c.motor_names),
                      dof=np.array([m.jnt_dofadr[m.actuator_trnid[a, 0]] for a in act]), motors=MotorModel.from_model(m, act))
        qd = d.qvel[st["dof"]]
        rows.append((t, *(d.ctrl[st["act"]] * st["gear"]), *st["motors"].limit(qd)))

    res = json.loads(sim.simulate(duration=duration, speed=speed, settings=text, model=m, joint_map=joint_map,
                                  on_tick=on_tick).json())
    a = np.array(rows)
    keep = a[:, 0] >= after
    n = len(st["names"])
    u, lim = a[keep, 1:1 + n], a[keep, 1 + n:1 + 2 * n]
    at = metrics.at_limit(u, lim)
    knees = [i for i, name in enumerate(st["names"]) if "knee" in name]
    runs = {}
    for i, name in enumerate(st["names"]):
        lengths = metrics.run_lengths(at[:, i])
        runs[name] = (max(lengths, default=0), sum(x > LIMIT_RUN_BOUND for x in lengths))
    worst = max(runs, key=lambda k: runs[k][0])
    ku = np.abs(u[:, knees])
    return {"model": model, "speed": speed, "payload_kg": payload, "fell": res["fell"], "time_to_fall": res["time_to_fall"],
            "knee_u_median": round(float(np.median(ku)), 1), "knee_u_p95": round(float(np.percentile(ku, 95)), 1),
            "knee_u_max": round(float(ku.max()), 1), "limit_run_max": runs[worst][0], "limit_run_motor": worst,
            "runs_over_50": int(sum(r[1] for r in runs.values()))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settings", default=None, help="settings TOML (default: the shipped config/controller.toml)")
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE")
    ap.add_argument("--models", default="ours")
    ap.add_argument("--speeds", default="0,2")
    ap.add_argument("--payloads", default="0,5", help="kg added to the pelvis")
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--after", type=float, default=3.0, help="s from the start: the standing start and weight shift excluded")
    args = ap.parse_args(argv)
    text = settings_text(args.settings, args.set)
    for model in args.models.split(","):
        for speed in (float(x) for x in args.speeds.split(",")):
            for kg in (float(x) for x in args.payloads.split(",")):
                print(json.dumps(measure(model, speed, kg, text, args.duration, args.after)), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
