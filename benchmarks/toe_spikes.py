"""The toe-rate spike after touchdown: per stance, the peak |toe rate| in its first 60 ms, and the
swing toe's tracking error on the tick before (the sole's tilt from level when it lands), their
correlation, and how many peaks pass the toe motor's no-load speed; and when the clock starts each
stance, how high the landing foot still is above the floor and how long until it touches
(MuJoCo's contact; our model's foot geoms).

One run from standing in the hardware-like simulation (true state, or with ``--estimate`` the
InEKF's estimate) per settings variant; prints one
line per variant with the median, p90 and max of the per-touchdown peaks over the touchdowns after
3 s, and the mean and s.d. of the landing error. The robot binary damps at 20 rad/s on any joint.

    .venv/bin/python benchmarks/toe_spikes.py --speed 2.5 --duration 60
    .venv/bin/python benchmarks/toe_spikes.py --speed 3.0 --set references.toe.track_rate=true
    .venv/bin/python benchmarks/toe_spikes.py --speed 2.5 --estimate   # the InEKF in the loop
    .venv/bin/python benchmarks/toe_spikes.py --speed 3.0 --estimate --robot-contacts --seed 1  # as the binary
    .venv/bin/python benchmarks/toe_spikes.py --speed 2.5 --variant "references.heading.hold=false;objectives.pelvis_rot.kp=[150.0,200.0,0.0]"
"""

from __future__ import annotations

import argparse
import dataclasses
import json

import mujoco
import numpy as np

from cassie_control.estimation import EstimatorObserver
from cassie_control.realism import Realism
from cassie_control.sim import simulate
from gait_eval import settings_text

#: Stance modes of the tick record (left stance, right stance) and the side whose toe lands.
STANCE = {0: 0, 2: 1}
AFTER = 0.06  # s after touchdown over which the peak is taken
TOE_NO_LOAD = 5500 / 50 * 2 * np.pi / 60  # rad/s, joint side: the toe rotor's no-load speed / gear


def _foot_low_z(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> float:
    """Lowest world z of a capsule foot geom (m)."""
    axis = d.geom_xmat[g].reshape(3, 3)[:, 2] * m.geom_size[g][1]
    return float(min(d.geom_xpos[g][2] + axis[2], d.geom_xpos[g][2] - axis[2]) - m.geom_size[g][0])


def measure(speed: float, duration: float, text: str, estimate: bool = False, seed: int = 0,
            latency_ticks: int | None = None, robot_contacts: bool = False) -> dict:
    rows = []
    feet = []  # per tick: (left low z, right low z, left touching, right touching)
    dof: dict[str, int] = {}
    geoms: list[int] = []

    def on_tick(t, c, d):
        if not dof:
            for n in ("toe_left", "toe_right"):
                dof[n] = int(d.model.jnt_dofadr[mujoco.mj_name2id(d.model, mujoco.mjtObj.mjOBJ_JOINT, n)])
            geoms.extend(mujoco.mj_name2id(d.model, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{n}") for n in ("left", "right"))
        if min(geoms) >= 0:
            touching = [False, False]
            for k in range(d.ncon):
                for side in (0, 1):
                    touching[side] |= geoms[side] in (d.contact[k].geom1, d.contact[k].geom2)
            feet.append((_foot_low_z(d.model, d, geoms[0]), _foot_low_z(d.model, d, geoms[1]), *touching))
        r = c.record()
        o = r["objectives"]
        rows.append((t, r["mode"], d.qvel[dof["toe_left"]], d.qvel[dof["toe_right"]],
                     o["left_toe"]["values"][1][0], o["right_toe"]["values"][1][0]))

    observer = EstimatorObserver(noise=True, seed=seed, feed_contacts=robot_contacts) if estimate else None
    realism = Realism.hardware() if latency_ticks is None else dataclasses.replace(Realism.hardware(), latency_ticks=latency_ticks)
    res = json.loads(simulate(duration=duration, speed=speed, settings=text, on_tick=on_tick, observer=observer,
                              realism=realism).json())
    a = np.array(rows)
    t, mode = a[:, 0], a[:, 1].astype(int)
    ticks = int(round(AFTER / np.median(np.diff(t))))
    f = np.array(feet) if feet else None
    peaks, errs, above, late = [], [], [], []
    for i in range(1, len(a)):
        if mode[i] != mode[i - 1] and mode[i] in STANCE and t[i] > 3.0:
            side = STANCE[mode[i]]
            peaks.append(float(np.max(np.abs(a[i:i + ticks, 2 + side]))))
            errs.append(float(a[i - 1, 4 + side]))
            if f is not None and i + ticks <= len(f):
                above.append(float(f[i, side]))
                down = np.flatnonzero(f[i:i + ticks, 2 + side])
                late.append(float(t[i + down[0]] - t[i]) if len(down) else AFTER)
    p = np.array(peaks)
    landing = {}
    if above:
        h, dl = 1e3 * np.array(above), 1e3 * np.array(late)
        # At the clock's stance start: the landing foot's height above the floor (mm) and the wait
        # until it touches (ms; 0 if already down, 60 if not within 60 ms).
        landing = {"above_floor_mm_median": round(float(np.median(h)), 1), "above_floor_mm_p90": round(float(np.percentile(h, 90)), 1),
                   "touch_after_ms_median": round(float(np.median(dl)), 1), "touch_after_ms_p90": round(float(np.percentile(dl, 90)), 1),
                   "touch_after_ms_max": round(float(dl.max()), 1)}
    return {"fell": res["fell"], "time_to_fall": res["time_to_fall"], "mean_speed": round(res["mean_speed"], 3),
            "touchdowns": len(p), "peak_median": round(float(np.median(p)), 1) if len(p) else None,
            "peak_p90": round(float(np.percentile(p, 90)), 1) if len(p) else None,
            "peak_max": round(float(p.max()), 1) if len(p) else None,
            "landing_error_mean": round(float(np.mean(errs)), 3) if errs else None,
            "landing_error_sd": round(float(np.std(errs)), 3) if errs else None,
            # Does a more tilted landing give a larger spike? (Pearson r over the touchdowns.)
            "r_landing_error_peak": round(float(np.corrcoef(np.abs(errs), p)[0, 1]), 2) if len(p) > 2 else None,
            # Touchdowns whose spike passes the toe motor's no-load speed, where the motor model
            # (Agility's, both directions) gives no torque at all: nothing brakes the toe there.
            "peaks_over_no_load": int(np.sum(p > TOE_NO_LOAD)), **landing}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speed", type=float, default=2.5)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE", help="override of every variant")
    ap.add_argument("--estimate", action="store_true",
                    help="the controller runs on the InEKF's estimate (simulated sensors with noise), as on the robot")
    ap.add_argument("--seed", type=int, default=0, help="the sensor noise's seed with --estimate")
    ap.add_argument("--robot-contacts", action="store_true",
                    help="with --estimate: the controller's foot contacts are the estimator's touchdown detector's, as on the robot binary")
    ap.add_argument("--latency-ticks", type=int, default=None,
                    help="actuation delay in 1 ms ticks (default: Realism.hardware()'s 3, Agility's simulator)")
    ap.add_argument("--variant", action="append", default=[], metavar="K=V;K=V",
                    help="a variant: ';'-separated overrides (repeatable; default: the shipped settings only)")
    args = ap.parse_args(argv)
    if args.robot_contacts and not args.estimate:
        ap.error("--robot-contacts needs --estimate (the detector is the estimator's)")
    variants = [""] + args.variant
    for v in variants:
        items = args.set + [x for x in v.split(";") if x]
        out = measure(args.speed, args.duration, settings_text(None, items), args.estimate, args.seed, args.latency_ticks,
                      args.robot_contacts)
        state = ("robot contacts" if args.robot_contacts else "estimate") if args.estimate else "true"
        print(json.dumps({"speed": args.speed, "state": state,
                          "latency_ticks": args.latency_ticks if args.latency_ticks is not None else Realism.hardware().latency_ticks,
                          "variant": v or "shipped", **out}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
