"""Peak motor-joint rates and safety events of robot-binary runs, from their MCAP logs.

    .venv/bin/python bins/scripts/peak_rates.py out/bin60/*.mcap

One line per log: the peak |rate| of each motor joint (rad/s, `/robot/tick` motor_velocity, every
packet), the largest and its joint, the time the controller ran, and the safety events other than
running/shutdown (a velocity trip shows up here).
"""

from __future__ import annotations

import json
import sys

import numpy as np
from mcap.reader import make_reader

NAMES = [f"{j}_{s}" for s in ("left", "right") for j in ("roll", "yaw", "pitch", "knee", "toe")]


def summarise(path: str) -> dict:
    rates, events, t_end = [], [], 0.0
    with open(path, "rb") as f:
        for _, channel, message in make_reader(f).iter_messages(topics=["/robot/tick", "/robot/safety"]):
            d = json.loads(message.data)
            if channel.topic == "/robot/tick":
                if d["mode"] == 0:  # running
                    rates.append(np.abs(d["motor_velocity"]))
                t_end = d["t"]
            elif d["event"] not in ("running", "shutdown_damping", "shutdown_zero"):
                events.append(f"{d['event']}@{d['t']:.2f}")
    r = np.array(rates) if rates else np.zeros((1, 10))
    peak = r.max(axis=0)
    return {"log": path, "t": round(t_end, 2), "max_rate": round(float(peak.max()), 1), "joint": NAMES[int(peak.argmax())],
            "toe_peak": round(float(max(peak[4], peak[9])), 1), "peak": {n: round(float(p), 1) for n, p in zip(NAMES, peak)},
            "events": events}


if __name__ == "__main__":
    for p in sys.argv[1:]:
        print(json.dumps(summarise(p)), flush=True)
