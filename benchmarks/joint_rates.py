"""Peak joint rates in MuJoCo running, against the robot binary's velocity trip (20 rad/s).

For each settings file and speed: one run of ``--duration`` s (speed command ramped as usual), the
largest |q̇| of each measured joint after ``--after`` s, over both legs, and the largest of all;
the mean forward speed after 2 s (achieved) and over the last 5 s (the steady state).
The trip in the binary reads the same joints (motors, knee shin and tarsus from the encoders).

    .venv/bin/python benchmarks/joint_rates.py --settings config/controller.toml benchmarks/candidates/fast.toml
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from cassie_control.sim import simulate
from cassie_control.trials import set_toml

#: Joints per leg in v[6:] (MuJoCo order), and which of them the robot measures.
JOINTS = ["hip_roll", "hip_yaw", "hip_pitch", "knee", "knee_spring", "tarsus", "heel_spring", "toe"]
MEASURED = [True, True, True, True, True, True, False, True]


def peaks(settings: Path, speed: float, duration: float, after: float, overrides: list[str]) -> dict:
    text = settings.read_text()
    for o in overrides:
        key, value = o.split("=", 1)
        table, name = key.rsplit(".", 1)
        text = set_toml(text, table, name, value)
    peak = np.zeros(16)
    late = []

    def on_tick(t, _c, d):
        if t > after:
            np.maximum(peak, np.abs(d.qvel[6:22]), out=peak)
        if t > duration - 5.0:
            late.append(float(d.qvel[0]))

    r = simulate(duration=duration, speed=speed, settings=text, on_tick=on_tick)
    per_joint = {n: round(float(max(peak[i], peak[8 + i])), 2) for i, n in enumerate(JOINTS) if MEASURED[i]}
    return {"settings": str(settings) + "".join(f" {o}" for o in overrides), "speed": speed, "fell": r.fell, "achieved": round(r.mean_speed, 3),
            "last_5s": round(float(np.mean(late)), 3) if late else None,
            "max": max(per_joint.values()), "peak_rad_s": per_joint}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--settings", type=Path, nargs="+", default=[Path("config/controller.toml")])
    ap.add_argument("--speeds", default="1.0,2.0,2.5")
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--after", type=float, default=8.0,
                    help="ignore the start before this time (s): the command ramp (0.5 m/s²) and the strides after it")
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                    help="override a setting in every file, e.g. 'objectives.left_toe.kd=[25.0, 0.0, 0.0]'")
    args = ap.parse_args()
    rows = []
    for s in args.settings:
        for v in (float(x) for x in args.speeds.split(",")):
            rows.append(peaks(s, v, args.duration, args.after, args.set))
            print(json.dumps(rows[-1]), flush=True)
    names = [n for n, m in zip(JOINTS, MEASURED) if m]
    print("\n| settings | command (m/s) | fell | achieved (m/s) | last 5 s (m/s) | " + " | ".join(names) + " |")
    print("|---|---|---|---|---|" + "---|" * len(names))
    for r in rows:
        rates = " | ".join("–" if r["fell"] else f"{r['peak_rad_s'][n]:.1f}" for n in names)
        late = "–" if r["fell"] or r["last_5s"] is None else f"{r['last_5s']:.3f}"
        print(f"| `{r['settings']}` | {r['speed']:g} | {'yes' if r['fell'] else 'no'} | {r['achieved']:.2f} | {late} | {rates} |")


if __name__ == "__main__":
    main()
