"""Another lab's Cassie against ours (issue 12): our ``Dynamics`` at the other model's joint angles.

    .venv/bin/python benchmarks/other_model.py [--model ../shared/reference/menagerie_cassie.xml]
        [--joint-map config/joint_maps/menagerie_cassie.toml] [--samples 200] [--seed 0]

At the model's own keyframe and at ``--samples`` random joint angles (uniform in the model's
ranges, springs ±0.1 rad), with the pelvis at the same pose: the foot body frames (ours ``toe_*``,
theirs the mapped toe joints' bodies: position and rotation), and the four sole points (ours the
``toe_front/rear_*`` frames; theirs the ends of the foot capsule's axis moved one capsule radius
toward the sole, in the foot's plane). Prints max and RMS differences (mm, deg), the total masses
and the masses per leg body, as JSON lines.
"""

from __future__ import annotations

import argparse
import json
import tomllib
from pathlib import Path

import mujoco
import numpy as np

import cassie_control as cc
from cassie_control.modelmap import JOINTS, ModelMap

ROOT = Path(__file__).resolve().parents[1]


def their_sole_points(m: mujoco.MjModel, geom: int) -> tuple[np.ndarray, np.ndarray]:
    """(front, rear) of a foot capsule's sole line, in its body frame: the axis ends moved one
    radius along the in-plane normal that points away from the body origin."""
    # fromto is compiled into pos/quat/size: axis = local z of the geom.
    r, half = m.geom_size[geom, 0], m.geom_size[geom, 1]
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, m.geom_quat[geom])
    rot = rot.reshape(3, 3)
    c, axis = m.geom_pos[geom], rot[:, 2]
    a, b = c - half * axis, c + half * axis
    n = np.array([-axis[1], axis[0], 0.0])
    n /= np.linalg.norm(n)
    if n @ (-c) > 0:  # toward the origin: flip, the sole is on the far side
        n = -n
    pa, pb = a + r * n, b + r * n
    return (pa, pb) if pa[1] > pb[1] else (pb, pa)  # front: the larger y (toe frame, as ours)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", type=Path, default=ROOT.parent / "shared" / "reference" / "menagerie_cassie.xml")
    ap.add_argument("--joint-map", type=Path, default=ROOT / "config" / "joint_maps" / "menagerie_cassie.toml")
    ap.add_argument("--samples", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args()
    names = tomllib.loads(a.joint_map.read_text())
    m = mujoco.MjModel.from_xml_path(str(a.model))
    d = mujoco.MjData(m)
    mm = ModelMap(m, names)
    dyn = cc.Dynamics()
    feet = [mm.contacts.feet[k][0] for k in range(2)]
    foot_body = [int(m.geom_bodyid[g]) for g in feet]
    soles = [their_sole_points(m, g) for g in feet]
    rng = np.random.default_rng(a.seed)
    lo, hi = m.jnt_range[mm.joints.ids, 0], m.jnt_range[mm.joints.ids, 1]
    limited = m.jnt_limited[mm.joints.ids].astype(bool)
    configs = []
    if m.nkey:
        configs.append(("keyframe", m.key_qpos[0].copy()))
    for _ in range(a.samples):
        qpos = (m.key_qpos[0] if m.nkey else m.qpos0).copy()
        x = np.where(limited, rng.uniform(lo, hi), rng.uniform(-0.1, 0.1, 16))
        qpos[mm.joints.qpos] = x
        configs.append(("random", qpos))
    frame_err, rot_err, sole_err = [], [], []
    key_rows = {}
    for kind, qpos in configs:
        d.qpos[:] = qpos
        mujoco.mj_kinematics(m, d)
        q = np.zeros(23)
        q[:7] = qpos[mm.joints.base_q:mm.joints.base_q + 7]
        q[7:] = qpos[mm.joints.qpos]
        for k, side in enumerate(("left", "right")):
            p_ours, r_ours = dyn.body_pose(f"toe_{side}", q)
            b = foot_body[k]
            p_th, r_th = d.xpos[b], d.xmat[b].reshape(3, 3)
            frame_err.append(np.linalg.norm(p_ours - p_th))
            cosang = np.clip((np.trace(r_ours.T @ r_th) - 1) / 2, -1, 1)
            rot_err.append(np.degrees(np.arccos(cosang)))
            for j, kind_pt in enumerate(("front", "rear")):
                ours = dyn.body_pose(f"toe_{kind_pt}_{side}", q)[0]
                theirs = p_th + r_th @ soles[k][j]
                sole_err.append(np.linalg.norm(ours - theirs))
                if kind == "keyframe":
                    key_rows[f"{kind_pt}_{side}"] = {"ours": np.round(ours, 4).tolist(), "theirs": np.round(theirs, 4).tolist(),
                                                     "diff_mm": round(1e3 * float(np.linalg.norm(ours - theirs)), 2)}
    def stats(x, scale):
        x = np.asarray(x) * scale
        return {"max": float(f"{x.max():.4g}"), "rms": float(f"{np.sqrt(np.mean(x ** 2)):.4g}")}
    print(json.dumps({"model": str(a.model), "configurations": len(configs), "seed": a.seed,
                      "foot_frame_position_mm": stats(frame_err, 1e3), "foot_frame_rotation_deg": stats(rot_err, 1.0),
                      "sole_points_mm": stats(sole_err, 1e3)}))
    if key_rows:
        print(json.dumps({"keyframe": mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_KEY, 0), "sole_points": key_rows}))
    mass_theirs = float(m.body_subtreemass[0])
    print(json.dumps({"total_mass_ours": dyn.total_mass, "total_mass_theirs": round(mass_theirs, 4),
                      "difference_kg": round(mass_theirs - dyn.total_mass, 4)}))
    radius = [float(m.geom_size[g, 0]) for g in feet]
    print(json.dumps({"foot_capsule_radius_theirs": radius, "foot_capsule_radius_ours": 0.01}))


if __name__ == "__main__":
    main()
