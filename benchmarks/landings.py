"""How each landing comes down: per stance after ``--after`` s, when the stance foot's first MuJoCo
contact came after the clock's stance start (ms; 0 when the sensed contact ended the flight), which
end of the sole touched first (front, rear, or both: flat), the swing toe's tracking error of its
level-sole target on the last tick before the stance (rad, the controller's `left_toe`/`right_toe`
objective: q − target), the sole's pitch on the first contact's tick (deg, the foot body's x axis
against the horizontal, less its pitch standing flat on the run's first tick; + = tip up), and
the stance toe's peak rate over the stance's first 80 ms (rad/s).
True state, the hardware-like simulation, from standing.

    .venv/bin/python benchmarks/landings.py --models ours,menagerie --speeds 2.5,3.0
    .venv/bin/python benchmarks/landings.py --speeds 3.0 --set "gait_schedule[3.0].footstep_z=-0.025"

One JSON line per (model, speed), then a table by first contact.
"""

from __future__ import annotations

import argparse
import json
import tomllib
from concurrent.futures import ProcessPoolExecutor

import mujoco
import numpy as np

from cassie_control.realism import Realism
from cassie_control.sim import simulate
from gait_eval import MODELS, MOTOR_V, settings_text

#: The toe motor joints' indices in v (left, right).
TOE_V = (6 + MOTOR_V[4], 6 + MOTOR_V[9])
FOOT_BODY = {"ours": ("toe_left", "toe_right"), "menagerie": ("left-foot", "right-foot")}
ENDS = {0: "none", 1: "front", 2: "rear", 3: "flat"}


def sole_end(m: mujoco.MjModel, d: mujoco.MjData, body: int) -> int:
    """Which end of the foot `body` touches anything: 0 none, 1 front only, 2 rear only, 3 both
    (contact positions along the body's x axis, about its origin)."""
    xs = []
    for k in range(d.ncon):
        con = d.contact[k]
        if body in (m.geom_bodyid[con.geom1], m.geom_bodyid[con.geom2]):
            xs.append(float((d.xmat[body].reshape(3, 3).T @ (con.pos - d.xpos[body]))[0]))
    if not xs:
        return 0
    return 3 if min(xs) < 0.0 < max(xs) else (1 if max(xs) > 0.0 else 2)


def run(job: dict) -> dict:
    model, jm = MODELS[job["model"]]
    joint_map = tomllib.loads(jm.read_text()) if jm else None
    rows: list[tuple] = []
    sim_model: list[mujoco.MjModel] = []  # the model the run compiled (seen by `perturb`)
    bodies: list[int] = []

    def keep_model(m, d, t):
        if not sim_model:
            sim_model.append(m)
            bodies.extend(mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, n) for n in FOOT_BODY[job["model"]])

    def on_tick(t, ctrl, d):
        if not sim_model:
            return  # the tick before the first step
        r = ctrl.record()
        o = r["objectives"]
        m = sim_model[0]
        pitch = [float(np.arcsin(np.clip(d.xmat[b][6], -1.0, 1.0))) for b in bodies]  # body x axis' world z
        rows.append((t, int(r["mode"]), int(r["activity"]), r["v"][TOE_V[0]], r["v"][TOE_V[1]],
                     sole_end(m, d, bodies[0]), sole_end(m, d, bodies[1]),
                     float(o["left_toe"]["values"][1][0]), float(o["right_toe"]["values"][1][0]), pitch[0], pitch[1]))

    res = simulate(duration=job["duration"], speed=job["speed"], settings=job["settings"], model=str(model) if model else None,
                   joint_map=joint_map, realism=Realism.hardware(), on_tick=on_tick, perturb=keep_model, stand=1.0)
    A = np.array(rows, dtype=float)
    T, mode = A[:, 0], A[:, 1].astype(int)
    flat = A[0, 9:11]  # each foot's pitch on the first tick, standing flat
    landings = []
    for i in range(1, len(T)):
        if mode[i] in (0, 2) and mode[i - 1] != mode[i] and T[i] > job["after"] and A[i, 2] == 2:
            side = 0 if mode[i] == 0 else 1
            j = i
            while j < min(len(T), i + 80) and A[j, 5 + side] == 0:
                j += 1
            late = (T[j] - T[i]) * 1e3 if j < min(len(T), i + 80) else float("nan")
            end = ENDS[int(A[min(j, len(T) - 1), 5 + side])]
            pitch = float(np.degrees(A[min(j, len(T) - 1), 9 + side] - flat[side]))
            landings.append({"late_ms": late, "end": end, "toe_error": A[i - 1, 7 + side], "pitch_deg": pitch,
                             "peak": float(np.abs(A[i:i + 80, 3 + side]).max())})
    return {"model": job["model"], "speed": job["speed"], "fell": res.fell, "time_to_fall": res.time_to_fall, "landings": landings}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--settings", help="settings TOML (default: the shipped config/controller.toml)")
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE", help="override, as gait_eval.py")
    ap.add_argument("--models", default="ours")
    ap.add_argument("--speeds", default="3.0")
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--after", type=float, default=8.0, help="count stances after this time (s)")
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    text = settings_text(a.settings, a.set)
    jobs = [{"model": m, "speed": float(s), "settings": text, "duration": a.duration, "after": a.after}
            for m in a.models.split(",") for s in a.speeds.split(",")]
    with ProcessPoolExecutor(a.workers) as pool:
        results = list(pool.map(run, jobs))
    print(f"{'model':10} {'speed':>5} {'first contact':>13} {'n':>3} {'late ms (med)':>13} {'toe err rad (med)':>17} "
          f"{'pitch deg (med)':>15} {'toe peak med / max':>18}")
    for r in results:
        print(json.dumps({k: v for k, v in r.items() if k != "landings"} | {"n": len(r["landings"])}))
        for end in ("flat", "front", "rear", "none"):
            ls = [x for x in r["landings"] if x["end"] == end]
            if not ls:
                continue
            late = np.nanmedian([x["late_ms"] for x in ls]) if any(np.isfinite(x["late_ms"]) for x in ls) else float("nan")
            peaks = [x["peak"] for x in ls]
            print(f"{r['model']:10} {r['speed']:5.2f} {end:>13} {len(ls):3d} {late:13.1f} "
                  f"{np.median([x['toe_error'] for x in ls]):17.3f} {np.median([x['pitch_deg'] for x in ls]):15.1f} "
                  f"{np.median(peaks):8.1f} / {max(peaks):5.1f}")
        over = [x for x in r["landings"] if x["peak"] > 16.0]
        print(f"{'':10} {'':5} {'over 16 rad/s':>13} {len(over):3d}")


if __name__ == "__main__":
    main()
