"""What each hardware-like setting (issue 13, ``cassie_control.realism``) does to the shipped gait.

    .venv/bin/python benchmarks/realism.py ablation [--duration 5] [--speed 1.0]
    .venv/bin/python benchmarks/realism.py rates [--duration 6] [--speeds 0.5 1.0 2.0]

``ablation``: one run per setting switched on alone on top of ``Realism.ideal()``, plus ideal and
hardware: fell, time and reason of the fall, mean speed after 2 s, share at the torque limit.
``rates``: in the ideal harness, each motor's peak |q̇| after 2 s against the motor model's
no-load speed and the speed where its torque starts to drop (half of it), the share of ticks above
that, and the share of ticks where the commanded torque is above the curve.
"""

from __future__ import annotations

import argparse
import dataclasses
import json

import mujoco
import numpy as np

from cassie_control import model_path
from cassie_control.realism import Realism
from cassie_control.sim import motor_model_of, simulate

MOTOR_DOFS = [6, 7, 8, 9, 13, 14, 15, 16, 17, 21]  # qvel of the 10 motor joints in the shipped model


def ablation(duration: float, speed: float) -> None:
    ideal = Realism.ideal()
    cases = {
        "ideal": ideal,
        "contact 5 ms": dataclasses.replace(ideal, contact_timeconst=0.005),
        "contact 2 ms": dataclasses.replace(ideal, contact_timeconst=0.002),
        "motor model": dataclasses.replace(ideal, motor_model=True),
        "latency 1 tick": dataclasses.replace(ideal, latency_ticks=1),
        "latency 3 ticks": dataclasses.replace(ideal, latency_ticks=3),
        "encoders": dataclasses.replace(ideal, encoder_bits=True),
        "hardware": Realism.hardware(),
    }
    for name, realism in cases.items():
        r = simulate(duration=duration, speed=speed, realism=realism)
        print(json.dumps({"case": name, "fell": r.fell, "time_to_fall": r.time_to_fall, "fall_reason": r.fall_reason,
                          "mean_speed": round(r.mean_speed, 3), "torque_limited_fraction": round(r.torque_limited_fraction, 4)}),
              flush=True)


def rates(duration: float, speeds: list[float]) -> None:
    m = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    motors = motor_model_of(m)
    names = ["roll", "yaw", "pitch", "knee", "toe"]
    for speed in speeds:
        rows = []

        def on_tick(t, ctrl, d):
            rows.append((t, d.qvel[MOTOR_DOFS].copy(), d.ctrl[:10].copy()))

        r = simulate(duration=duration, speed=speed, realism=Realism.ideal(), on_tick=on_tick)
        t = np.array([x[0] for x in rows])
        qd = np.abs(np.array([x[1] for x in rows]))[t >= 2.0]
        u = np.abs(np.array([x[2] for x in rows]))[t >= 2.0]
        above = (qd > motors.no_load_speed / 2).mean(axis=0)
        over = (u > motors.limit(qd)).mean(axis=0)
        for k in range(5):  # both legs: the larger
            i, j = k, k + 5
            print(json.dumps({"speed": speed, "fell": r.fell, "motor": names[k],
                              "peak_rate": round(float(max(qd[:, i].max(), qd[:, j].max())), 2),
                              "no_load_speed": round(float(motors.no_load_speed[i]), 2),
                              "torque_drops_above": round(float(motors.no_load_speed[i] / 2), 2),
                              "share_above": round(float(max(above[i], above[j])), 3),
                              "share_command_over_curve": round(float(max(over[i], over[j])), 3)}), flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("what", choices=("ablation", "rates"))
    p.add_argument("--duration", type=float, default=None)
    p.add_argument("--speed", type=float, default=1.0)
    p.add_argument("--speeds", type=float, nargs="+", default=[0.5, 1.0, 2.0])
    a = p.parse_args()
    if a.what == "ablation":
        ablation(a.duration or 5.0, a.speed)
    else:
        rates(a.duration or 6.0, a.speeds)


if __name__ == "__main__":
    main()
