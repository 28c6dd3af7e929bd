"""Where the estimate puts the landing foot when the clock starts its stance: one run from standing
on the InEKF's estimate with the estimator's touchdown detector (as on the robot binary), simulated
IMU noise and constant biases. Per stance after ``--after`` s: the landing foot's lower contact
point over the last stance foot's (on the clock's last stance tick), in the estimate and in the
truth, and their difference split into the base's share (estimated base, true joints) and the
joints' share (true base, estimated joints), and how much the estimated pelvis height's error
changed between the two ticks. Also the estimate's tilt error (pitch about the
heading's lateral axis, roll about its forward axis; rotation vector of R_est R_trueᵀ, mrad).

The kinematic touchdown (`controller.touchdown_height`) compares exactly those two heights in the
estimate, so a tilt error of ε rad moves it by about ε × the feet's fore-aft spacing.

    .venv/bin/python benchmarks/landing_height.py --speed 2.75
    .venv/bin/python benchmarks/landing_height.py --speed 2.75 --accel-bias=-0.06,0.05,0.08
"""

from __future__ import annotations

import argparse
import json
import tomllib

import mujoco
import numpy as np

from cassie_control import Dynamics, model_path
from cassie_control.estimation import ACCEL_BIAS, GYRO_BIAS, MUJOCO_SETTINGS, EstimatorObserver
from cassie_control.sim import simulate
from gait_eval import settings_text

#: Stance modes of the clock and their foot (0 left, 1 right).
STANCE_SIDE = {0: 0, 2: 1}


def contact_points() -> dict[int, list[tuple[str, np.ndarray]]]:
    """Each foot's contact points (body, point in the body frame) from the model's table."""
    table = tomllib.loads(model_path("table").read_text())
    pts: dict[int, list[tuple[str, np.ndarray]]] = {0: [], 1: []}
    for c in table["contact"]:
        pts[0 if c["foot"] == "left" else 1].append((c["body"], np.asarray(c["point"], float)))
    return pts


def tilt_errors(q_est: np.ndarray, q_true: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per sample, the estimate's orientation error (the world rotation vector of R_est R_trueᵀ)
    about the true heading's lateral axis (pitch) and forward axis (roll), rad."""
    pitch, roll = np.empty(len(q_est)), np.empty(len(q_est))
    local, rot = np.zeros(3), np.zeros(9)
    for n, (qe, qt) in enumerate(zip(q_est, q_true)):
        mujoco.mju_subQuat(local, qe[3:7], qt[3:7])  # qt ⊗ exp(local) = qe
        mujoco.mju_quat2Mat(rot, qt[3:7])
        r = rot.reshape(3, 3)
        err = r @ local
        fwd = r[:2, 0] / np.linalg.norm(r[:2, 0])
        pitch[n] = -fwd[1] * err[0] + fwd[0] * err[1]
        roll[n] = fwd[0] * err[0] + fwd[1] * err[1]
    return pitch, roll


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--speed", type=float, default=2.75)
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--after", type=float, default=8.0, help="count stances after this time (s)")
    ap.add_argument("--seed", type=int, default=1, help="the sensor noise's seed")
    ap.add_argument("--accel-bias", default=",".join(map(str, ACCEL_BIAS)), help="IMU accelerometer bias (m/s², IMU frame)")
    ap.add_argument("--gyro-bias", default=",".join(map(str, GYRO_BIAS)), help="IMU gyro bias (rad/s, IMU frame)")
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE", help="controller override, as gait_eval.py")
    a = ap.parse_args(argv)
    accel_bias = [float(x) for x in a.accel_bias.split(",")]
    gyro_bias = [float(x) for x in a.gyro_bias.split(",")]
    if len(accel_bias) != 3 or len(gyro_bias) != 3:
        raise SystemExit("--accel-bias and --gyro-bias take three comma-separated numbers")
    dyn = Dynamics()
    pts = contact_points()

    def lower(q: np.ndarray, side: int) -> float:
        zs = []
        for body, r in pts[side]:
            p, rot = dyn.body_pose(body, q)
            zs.append(float((np.asarray(p) + np.asarray(rot) @ r)[2]))
        return min(zs)

    obs = EstimatorObserver(noise=True, seed=a.seed, feed_contacts=True, record=True, settings_toml=MUJOCO_SETTINGS,
                            accel_bias=accel_bias, gyro_bias=gyro_bias)
    modes: list[tuple[float, int]] = []
    res = simulate(duration=a.duration, speed=a.speed, settings=settings_text(None, a.set), observer=obs, stand=1.0,
                   on_tick=lambda t, ctrl, d: modes.append((t, int(ctrl.record()["mode"]))))
    s = obs.series()
    ts, qt, qe = s["t"], s["q_true"], s["q_est"]
    at = lambda t: min(int(np.searchsorted(ts, t - 1e-9)), len(ts) - 1)
    T = np.array([m[0] for m in modes])
    mode = np.array([m[1] for m in modes])
    rows = []
    ground = None
    for i in range(1, len(T)):
        if T[i] < a.after:
            continue
        if mode[i - 1] in STANCE_SIDE and mode[i] != mode[i - 1]:
            ground = (at(T[i - 1]), STANCE_SIDE[mode[i - 1]])
        if mode[i] in STANCE_SIDE and mode[i - 1] != mode[i] and ground is not None:
            k, side = at(T[i]), STANCE_SIDE[mode[i]]
            g, gs = ground

            def over(q_land: np.ndarray, q_ground: np.ndarray) -> float:
                return 1e3 * (lower(q_land, side) - lower(q_ground, gs))

            mix = lambda base, joints: np.concatenate([base[:7], joints[7:]])
            true = over(qt[k], qt[g])
            rows.append({
                "estimate_mm": over(qe[k], qe[g]), "truth_mm": true,
                "base_share_mm": over(mix(qe[k], qt[k]), mix(qe[g], qt[g])) - true,
                "joint_share_mm": over(mix(qt[k], qe[k]), mix(qt[g], qe[g])) - true,
                "pelvis_z_error_change_mm": 1e3 * ((qe[k, 2] - qt[k, 2]) - (qe[g, 2] - qt[g, 2])),
            })
    m = ts > a.after
    pitch, roll = (1e3 * e for e in tilt_errors(qe[m], qt[m]))
    pct = lambda x: {"median": round(float(np.median(x)), 2), "p10": round(float(np.percentile(x, 10)), 2),
                     "p90": round(float(np.percentile(x, 90)), 2)}
    out = {"speed": a.speed, "seed": a.seed, "accel_bias": accel_bias, "gyro_bias": gyro_bias, "fell": res.fell,
           "time_to_fall": res.time_to_fall, "stances": len(rows), "pitch_error_mrad": pct(pitch), "roll_error_mrad": pct(roll)}
    for key in ("estimate_mm", "truth_mm", "base_share_mm", "joint_share_mm", "pelvis_z_error_change_mm"):
        if rows:
            out[key] = pct([r[key] for r in rows])
    if "estimate_mm" in out:
        out["estimate_minus_truth_mm"] = pct([r["estimate_mm"] - r["truth_mm"] for r in rows])
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
