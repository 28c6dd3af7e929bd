"""How early the spring-deflection contact rules see a touchdown, against MuJoCo's foot contact.

One run from standing per speed in the hardware-like simulation (true state, the shipped gait).
For the estimator's two detectors (the filter's ``[ekf.contact]`` and the gait's ``[touchdown]``
of ``config/estimator.toml``, or the thresholds given) it prints, over the touchdowns after 4 s:
the knee- and heel-spring deflections on the landing tick, the most negative deflections in swing
(from 60 ms after liftoff to the tick before landing: where a threshold would give a false
touchdown), and each detector's delay after MuJoCo's first foot contact (ms: median, p90, max;
"missed": not flagged within 150 ms) and its false touchdowns in swing. A touchdown is the first
contact after 50 ms off the ground (not a bounce).

    .venv/bin/python benchmarks/touchdown_detection.py --speeds 1,2,2.5,3
    .venv/bin/python benchmarks/touchdown_detection.py --speeds 2.5 --touchdown -0.04,-0.015
"""

from __future__ import annotations

import argparse
import tomllib
from pathlib import Path

import numpy as np

from cassie_control.sim import ContactSensor, simulate

ROOT = Path(__file__).resolve().parents[1]
#: Spring joints in the controller's q (7 + joint index; modelmap.JOINTS order per leg).
KNEE_SPRING = (7 + 4, 15 + 4)
HEEL_SPRING = (7 + 6, 15 + 6)
SWING_FROM = 0.06  # s after liftoff: the springs ring right after it
AIR = 0.05  # s off the ground before a contact that counts as a touchdown
WINDOW = 0.15  # s after the touchdown in which a detector must flag it (else: missed)


def thresholds(text: str) -> dict[str, tuple[float, float]]:
    est = tomllib.loads(text)
    c = est.get("ekf", {}).get("contact", {})
    t = est.get("touchdown", {})
    return {"filter": (c.get("knee_threshold", -0.015), c.get("heel_threshold", -0.01)),
            "touchdown": (t.get("knee_threshold", -0.015), t.get("heel_threshold", -0.01))}


def measure(speed: float, duration: float, rules: dict[str, tuple[float, float]]) -> dict:
    rows = []
    sensor: dict = {}

    def on_tick(t, c, d):
        if "s" not in sensor:
            sensor["s"] = ContactSensor(d.model)
        q = c.record()["q"]
        feet = sensor["s"].read(d)[0]
        rows.append([t, q[KNEE_SPRING[0]], q[HEEL_SPRING[0]], q[KNEE_SPRING[1]], q[HEEL_SPRING[1]], feet[0], feet[1]])

    res = simulate(duration=duration, speed=speed, on_tick=on_tick)
    a = np.array(rows)
    t = a[:, 0]
    dt = float(np.median(np.diff(t)))
    out = {"speed": speed, "fell": res.fell, "landing": [], "swing_min": [], "rules": {}}
    delays = {k: [] for k in rules}
    missed = {k: 0 for k in rules}
    false = {k: 0 for k in rules}
    n_td = 0
    for side in (0, 1):
        knee, heel, down = a[:, 1 + 2 * side], a[:, 2 + 2 * side], a[:, 5 + side] > 0.5
        on = {k: (knee < kt) & (heel < ht) for k, (kt, ht) in rules.items()}
        lifts = [i for i in range(1, len(a)) if down[i - 1] and not down[i]]
        air = int(round(AIR / dt))
        for i in range(air, len(a)):
            # A touchdown: the first contact after at least AIR s off the ground (not a bounce).
            if not down[i] or down[i - air:i].any() or t[i] < 4.0:
                continue
            before = [j for j in lifts if j < i]
            if not before or before[-1] + int(round(SWING_FROM / dt)) >= i:
                continue
            n_td += 1
            swing = slice(before[-1] + int(round(SWING_FROM / dt)), i)
            out["landing"].append((knee[i], heel[i]))
            out["swing_min"].append((knee[swing].min(), heel[swing].min()))
            end = min(len(a), i + int(round(WINDOW / dt)))
            for k in rules:
                hit = np.flatnonzero(on[k][i:end])
                if hit.size:
                    delays[k].append(hit[0] * dt * 1e3)
                else:
                    missed[k] += 1
                false[k] += int(on[k][swing].any())
    out["touchdowns"] = n_td
    for k in rules:
        d = np.array(delays[k]) if delays[k] else np.array([np.nan])
        out["rules"][k] = {"thresholds": rules[k], "delay_median_ms": float(np.median(d)), "delay_p90_ms": float(np.percentile(d, 90)),
                           "delay_max_ms": float(d.max()), "missed": missed[k], "false_in_swing": false[k]}
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--speeds", default="1,2,2.5,3")
    p.add_argument("--duration", type=float, default=12.0)
    p.add_argument("--estimator-settings", type=Path, default=ROOT / "config" / "estimator.toml")
    p.add_argument("--touchdown", help="knee,heel thresholds (rad) of the touchdown rule instead of the file's")
    a = p.parse_args(argv)
    rules = thresholds(a.estimator_settings.read_text())
    if a.touchdown:
        kt, ht = (float(x) for x in a.touchdown.split(","))
        rules["touchdown"] = (kt, ht)
    print("| speed (m/s) | touchdowns | knee, heel on the landing tick (mean, rad) | most negative in swing: knee, heel (rad) | rule (knee, heel) | delay after MuJoCo's contact: median, p90, max (ms) | missed | false in swing |")
    print("|---|---|---|---|---|---|---|---|")
    for s in (float(x) for x in a.speeds.split(",")):
        r = measure(s, a.duration, rules)
        land, sw = np.array(r["landing"]), np.array(r["swing_min"])
        for k, v in r["rules"].items():
            print(f"| {s:.1f} | {r['touchdowns']} | {land[:, 0].mean():.3f}, {land[:, 1].mean():.3f} | {sw[:, 0].min():.3f}, {sw[:, 1].min():.3f} | "
                  f"{k} ({v['thresholds'][0]}, {v['thresholds'][1]}) | {v['delay_median_ms']:.0f}, {v['delay_p90_ms']:.0f}, {v['delay_max_ms']:.0f} | "
                  f"{v['missed']} | {v['false_in_swing']} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
