"""Evaluate a gait (settings file plus overrides) over speeds and models, from standing, in the
hardware-like simulation: the successor of gait_search.py's stage 2, the tool the speed schedule
in config/controller.toml was tuned with.

Per (model, speed): fell / time to fall and why, mean speed over the last half of the run (after
the command ramp), strides with a flight phase, the peak rate of each motor joint from standing
on (the binary trips at 20 rad/s), and the longest run of ticks with a motor at its commanded
torque limit, and the speed integral's mean correction over the last half. One JSON line each,
then a table.

    .venv/bin/python benchmarks/gait_eval.py --speeds 0,1,2,3 --duration 20
    .venv/bin/python benchmarks/gait_eval.py --set gait.stance_duration=0.3 --models ours,menagerie
    .venv/bin/python benchmarks/gait_eval.py --speeds 2.5 --set "gait_schedule[2.5].rest_length=0.945"
    .venv/bin/python benchmarks/gait_eval.py --speeds 0.5,1,2 --stop-at 5,6.3,7.1,8   # stop, then stand

With ``--stop-at``, each run is asked to stand at each of those times (the stop sequence: ramp
down, settle, stand) and lasts ``--after`` seconds more; "stood" means it did not fall and ended
standing.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import tomllib
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from cassie_control import Controller
from cassie_control.metrics import longest_run
from cassie_control.realism import Realism
from cassie_control.sim import simulate
from cassie_control.trials import set_toml

ROOT = Path(__file__).resolve().parents[1]
MODELS = {
    "ours": (None, None),
    "menagerie": (ROOT.parent / "shared" / "reference" / "menagerie_cassie.xml", ROOT / "config" / "joint_maps" / "menagerie_cassie.toml"),
}
#: Motor joints' indices in v[6:] (per leg: roll, yaw, pitch, knee, toe).
MOTOR_V = [0, 1, 2, 3, 7, 8, 9, 10, 11, 15]
MOTOR_NAMES = [f"{j}_{s}" for s in ("left", "right") for j in ("roll", "yaw", "pitch", "knee", "toe")]
LIMITS = np.array([112.5, 112.5, 195.2, 195.2, 45.0] * 2)


def settings_text(path: str | None, overrides: list[str]) -> str:
    """The settings file (default: the shipped one) with ``TABLE.KEY=VALUE`` overrides; a speed
    schedule row is ``gait_schedule[SPEED].KEY=VALUE`` (``gait_schedule[*]``: every row; a value
    of a sign then a number, ``+0.02``, is added to the row's value)."""
    text = Path(path).read_text() if path else Controller.default_settings()
    for kv in overrides:
        key, value = kv.split("=", 1)
        row = re.fullmatch(r"gait_schedule\[(\*|[0-9.]+)\]\.([a-z_]+)", key)
        if row:
            text = edit_rows(text, [f"{row.group(1)}:{row.group(2)}={value}"])
            continue
        table, name = key.rsplit(".", 1)
        text = set_toml(text, table, name, value)
    return text


def edit_rows(text: str, edits: list[str]) -> str:
    """The settings text with ``[[gait_schedule]]`` rows edited: ``SPEED:KEY=VALUE`` (``*``: every
    row; a value of a sign then a number, ``+0.02``, is added to the row's value)."""
    head, *rows = re.split(r"^\[\[gait_schedule\]\][ \t]*$", text, flags=re.M)
    if edits and not rows:
        raise SystemExit("gait_schedule override: the settings have no [[gait_schedule]] rows")
    for e in edits:
        m = re.fullmatch(r"(\*|[0-9.]+):([a-z_]+)=(.+)", e)
        if not m:
            raise SystemExit(f"gait_schedule override {e!r}: expected gait_schedule[SPEED].KEY=VALUE")
        speed, key, value = m.groups()
        hit = False
        for i, r in enumerate(rows):
            if speed != "*" and float(re.search(r"^speed = ([0-9.]+)", r, re.M).group(1)) != float(speed):
                continue
            old = re.search(rf"^{key} = ([^#\n]*[^#\s])", r, re.M)  # the value, without a trailing comment
            if not old:
                raise SystemExit(f"gait_schedule override {e!r}: the row has no {key}")
            new = f"{float(old.group(1)) + float(value):.4f}" if re.fullmatch(r"[+-][0-9.]+", value) else value
            rows[i] = r[:old.start(1)] + new + r[old.end(1):]
            hit = True
        if not hit:
            raise SystemExit(f"gait_schedule override {e!r}: no row at that speed")
    return "[[gait_schedule]]".join([head, *rows])  # each row part starts with its newline


def evaluate(job: dict) -> dict:
    model, jm = MODELS[job["model"]]
    joint_map = tomllib.loads(Path(jm).read_text()) if jm else None
    rates, torques, vx, corr = [], [], [], []
    stop_at = job.get("stop_at")
    activity = [""]

    def hook(t, ctrl, d):
        if stop_at is not None and abs(t - stop_at) < 5e-4:
            ctrl.request_stand()
        activity[0] = ctrl.activity
        r = ctrl.record()
        rates.append(np.abs(r["v"][6:][MOTOR_V]))
        torques.append(np.abs(r["u"]))
        vx.append(r["v"][0])
        corr.append(r["speed_correction"][0])

    realism = Realism.ideal() if job["realism"] == "ideal" else Realism.hardware()
    res = simulate(duration=job["duration"], speed=job["speed"], settings=job["settings"], model=str(model) if model else None,
                   joint_map=joint_map, realism=realism, on_tick=hook, stand=job["stand"],
                   warmup=max(job["duration"] / 2 - job["stand"], 0.5))
    R = np.array(rates)
    U = np.array(torques)
    at = U >= LIMITS * 0.999
    return {
        "model": job["model"], "speed": job["speed"], "fell": res.fell, "time_to_fall": res.time_to_fall,
        "fall_reason": res.fall_reason, "mean_speed": round(res.mean_speed, 3),
        "strides": res.strides, "strides_with_flight": res.strides_with_flight,
        "peak_rate": {n: round(float(R[:, i].max()), 1) for i, n in enumerate(MOTOR_NAMES)} if len(R) else {},
        "max_rate": round(float(R.max()), 1) if len(R) else math.nan,
        "limit_run": int(max(longest_run(at[:, i]) for i in range(10))) if len(U) else 0,
        # The speed integral's sagittal correction, mean over the run's last half (m/s): what a
        # schedule's speed_feedforward column would supply at this speed.
        "correction": round(float(np.mean(corr[len(corr) // 2:])), 3) if corr else math.nan,
        "stop_at": stop_at, "stood": None if stop_at is None else bool(not res.fell and activity[0] == "standing"),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--settings", help="settings TOML (default: the shipped config/controller.toml)")
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE", help="override (TOML value)")
    ap.add_argument("--speeds", default="0,1,2,3")
    ap.add_argument("--models", default="ours")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--stand", type=float, default=1.0)
    ap.add_argument("--realism", choices=["hardware", "ideal"], default="hardware")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--stop-at", default="", help="comma-separated times (s) at which each run is asked to stand")
    ap.add_argument("--after", type=float, default=7.0, help="with --stop-at: seconds simulated after the stop request")
    a = ap.parse_args()
    text = settings_text(a.settings, a.set)
    stops = [float(x) for x in a.stop_at.split(",") if x.strip()] or [None]
    jobs = [{"model": m, "speed": float(s), "settings": text, "stand": a.stand, "realism": a.realism, "stop_at": ts,
             "duration": a.duration if ts is None else ts + a.after}
            for m in a.models.split(",") for s in a.speeds.split(",") for ts in stops]
    with ProcessPoolExecutor(a.workers) as pool:
        results = list(pool.map(evaluate, jobs))
    for r in results:
        print(json.dumps(r))
    if stops != [None]:
        print(f"{'model':10} {'cmd':>5}  stood after a stop at {', '.join(f'{x:g}' for x in stops)} s")
        for m in a.models.split(","):
            for sp in a.speeds.split(","):
                rs = [r for r in results if r["model"] == m and r["speed"] == float(sp)]
                print(f"{m:10} {float(sp):5.1f}  {sum(r['stood'] for r in rs)}/{len(rs)}  "
                      + " ".join("." if r["stood"] else "x" for r in rs))
        return
    print(f"{'model':10} {'cmd':>5} {'fell':>6} {'speed':>6} {'flight':>7} {'max rate':>8} {'limit run':>9}  worst joint")
    for r in results:
        worst = max(r["peak_rate"], key=r["peak_rate"].get) if r["peak_rate"] else "-"
        fell = f"{r['time_to_fall']:.2f}" if r["fell"] else "no"
        print(f"{r['model']:10} {r['speed']:5.1f} {fell:>6} {r['mean_speed']:6.2f} {r['strides_with_flight']:>3}/{r['strides']:<3} "
              f"{r['max_rate']:8.1f} {r['limit_run']:9d}  {worst}")


if __name__ == "__main__":
    main()
