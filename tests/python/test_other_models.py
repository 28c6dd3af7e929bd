"""``--model`` on Cassie models of other labs (issue 12): MuJoCo Menagerie's, and one built to
differ from ours the way Menagerie's does (gears with motor-side ctrlrange, unnamed foot geoms,
achilles rods as bodies with ball joints closed by ``connect``, no ``stand`` keyframe).

Menagerie's file is read where it is (``../shared/reference/menagerie_cassie.xml``), never copied.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cassie_control import model_path
from cassie_control.modelmap import JOINTS, MOTORS, ModelMap, ModelMapError, initial_state
from cassie_control.realism import MotorModel, Realism
from cassie_control.sim import simulate

ROOT = Path(__file__).resolve().parents[2]
MENAGERIE = ROOT.parent / "shared" / "reference" / "menagerie_cassie.xml"
MAP = ROOT / "config" / "joint_maps" / "menagerie_cassie.toml"
needs_menagerie = pytest.mark.skipif(not MENAGERIE.is_file(), reason=f"{MENAGERIE} absent (shared reference copy)")
GEARS = np.array([25, 25, 16, 16, 50] * 2, dtype=float)
IDEAL = Realism.ideal()  # no delay, no speed limit: the applied torque must equal the command


class _Torques:
    """on_tick hook: the controller's joint-side torques and MuJoCo's applied joint torques."""

    def __init__(self, m, names):
        self.mm = ModelMap(m, names)
        self.u, self.applied, self.feet, self.other = [], [], [], []

    def __call__(self, t, ctrl, d):
        self.u.append(np.array(ctrl.record()["u"]))
        # qfrc_actuator of the last physics step's forward pass holds the previous tick's ctrl:
        # recompute with this tick's ctrl.
        mujoco.mj_fwdActuation(self.m, d)
        self.applied.append(d.qfrc_actuator[self.mm.motor_dof].copy())
        f, o = self.mm.contacts.read(d)
        self.feet.append(f)
        self.other.append(o)


def _run(model, names, duration, speed=0.0, **kw):
    m = mujoco.MjModel.from_xml_path(str(model)) if not isinstance(model, mujoco.MjModel) else model
    hook = _Torques(m, names)
    hook.m = m
    r = simulate(duration=duration, speed=speed, model=m, joint_map=names, on_tick=hook, realism=IDEAL, **kw)
    return r, hook


# ------------------------------------------------------------------------ Menagerie's Cassie
@needs_menagerie
def test_menagerie_mapping_gears_feet_keyframe():
    names = tomllib.loads(MAP.read_text())
    m = mujoco.MjModel.from_xml_path(str(MENAGERIE))
    assert m.nv == 32  # rods as bodies: the map reads only our 16 joints
    mm = ModelMap(m, names, need_imu=True)
    assert np.array_equal(mm.act_gear, GEARS)
    assert np.allclose(mm.ctrl_of(GEARS * 1.0), 1.0)
    motors = MotorModel.from_model(m, mm.act)
    assert np.allclose(motors.torque_limit, np.array([4.5, 4.5, 12.2, 12.2, 0.9] * 2) * GEARS)
    assert np.allclose(motors.no_load_speed, np.array([2900, 2900, 1300, 1300, 5500] * 2) * 2 * np.pi / 60 / GEARS)
    for side, geoms in zip(("left", "right"), mm.contacts.feet):
        assert len(geoms) == 1 and m.body(m.geom_bodyid[geoms[0]]).name == f"{side}-foot"
        assert m.geom(geoms[0]).name == ""  # unnamed in Menagerie's file: found by body
    d = mujoco.MjData(m)
    assert initial_state(m, d, mm) == "home"


@needs_menagerie
def test_menagerie_runs_from_home_with_torques_folded_through_the_gears():
    names = tomllib.loads(MAP.read_text())
    r, hook = _run(MENAGERIE, names, duration=0.5)
    assert r.keyframe == "home" and not r.fell, r
    u, applied = np.array(hook.u), np.array(hook.applied)
    # Joint-side torque = ctrl × gear: what the controller asked is what reaches the joints.
    assert np.abs(u).max() > 5.0
    assert np.allclose(applied, u, atol=1e-9)
    feet = np.array(hook.feet)
    assert feet[:50].all()           # both feet on the floor from the start (found by body)
    assert not any(hook.other)


@needs_menagerie
def test_menagerie_cli_runs_without_edits_and_names_what_is_missing(tmp_path):
    base = [sys.executable, "-m", "cassie_control", "run", "--model", str(MENAGERIE), "--quiet", "--duration", "0.3",
            "--speed", "0", "--realism", "ideal"]
    p = subprocess.run(base + ["--joint-map", str(MAP)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    out = json.loads(p.stdout.strip().splitlines()[-1])
    assert out["fell"] is False and out["keyframe"] == "home"
    # Without the map: exit code 2, naming the joint; never a silent 'fell at 0.0'.
    p = subprocess.run(base, capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "hip_roll_left" in p.stderr and not p.stdout.strip()
    p = subprocess.run(base + ["--joint-map", str(MAP), "--keyframe", "stand"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "keyframe 'stand'" in p.stderr and "home" in p.stderr
    bad = tomllib.loads(MAP.read_text())
    bad["knee_right_motor"] = "right-knee-motor"
    broken = tmp_path / "map.json"
    broken.write_text(json.dumps(bad))
    p = subprocess.run(base + ["--joint-map", str(broken)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "actuator 'right-knee-motor'" in p.stderr
    # The estimator's sensors: a map without the IMU sensor names fails naming the sensor.
    del bad["sensor"]
    bad["knee_right_motor"] = "right-knee"
    broken.write_text(json.dumps(bad))
    p = subprocess.run(base + ["--joint-map", str(broken), "--estimator"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "sensor 'imu_gyro'" in p.stderr


@needs_menagerie
def test_estimator_observer_reads_menageries_imu_and_springs():
    from cassie_control.estimation import EstimatorObserver
    names = tomllib.loads(MAP.read_text())
    obs = EstimatorObserver(noise=False, feed_estimate=False)
    r = simulate(duration=0.5, speed=0.0, model=MENAGERIE, joint_map=names, observer=obs, realism=IDEAL)
    assert not r.fell
    s = obs.summary()
    assert s["samples"] > 900 and s["vel_rms"] < 0.05 and s["tilt_rms_deg"] < 0.5, s
    # Its unnamed foot geoms are found by body (by name they would never touch: 0.0).
    assert min(s["contact_fraction_true"]) > 0.3, s


# ------------------------------------------------------------ a model that differs like Menagerie's
def _like_menagerie() -> tuple[mujoco.MjModel, dict]:
    """Our MJCF, changed as Menagerie's differs: renamed joints and motors, gears 25/25/16/16/50
    with ctrlrange on the motor side and no-load rpm in ``user``, foot geoms unnamed, each achilles
    rod a body on the thigh with a ball joint closed by a site ``connect`` to the heel spring
    (instead of a tendon equality), and the keyframe ``home`` instead of ``stand``."""
    ours = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    d0 = mujoco.MjData(ours)
    mujoco.mj_resetDataKeyframe(ours, d0, 0)
    mujoco.mj_forward(ours, d0)
    table = tomllib.loads(model_path("table").read_text())
    spec = mujoco.MjSpec.from_file(str(model_path("mjcf")))
    names: dict = {}
    for j in JOINTS:
        spec.joint(j).name = "J-" + j
        names[j] = "J-" + j
    rpm = {m_["name"]: m_["max_speed"] * 60 / (2 * np.pi) for m_ in table["motor"]}
    for k, a in enumerate(MOTORS):
        act = spec.actuator(a)
        g = GEARS[k]
        act.gear[0] = g
        act.ctrlrange = act.ctrlrange / g
        act.userdata = [rpm[a]]
        act.name = "A-" + a
        act.target = "J-" + a[: -len("_motor")]
        names[a] = "A-" + a
    for side in ("left", "right"):
        spec.geom(f"foot_{side}").name = ""
    rod_quats = {}
    for side in ("left", "right"):
        # Rod pivot on the thigh at the achilles site; at stand it points at the heel site.
        thigh = ours.body(f"thigh_{side}").id
        pa = ours.site(f"achilles_thigh_{side}").pos.copy()
        pb_w = d0.site_xpos[ours.site(f"achilles_heel_{side}").id]
        pb = d0.xmat[thigh].reshape(3, 3).T @ (pb_w - d0.xpos[thigh])
        u = (pb - pa) / np.linalg.norm(pb - pa)
        quat = np.zeros(4)
        mujoco.mju_quatZ2Vec(quat, u)  # rotates z onto u; the rod lies along its z axis
        rod_quats[side] = quat
        body = spec.body(f"thigh_{side}").add_body(name=f"rod_{side}", pos=pa)
        body.add_joint(type=mujoco.mjtJoint.mjJNT_BALL, name=f"rod_{side}", damping=0.01)
        body.mass, body.inertia = 1e-3, [1e-6, 1e-6, 1e-8]
        body.explicitinertial = True
        body.add_site(name=f"rod_tip_{side}", pos=[0, 0, table["loop_closure"][0]["length"]])
        eq = spec.add_equality(type=mujoco.mjtEq.mjEQ_CONNECT, objtype=mujoco.mjtObj.mjOBJ_SITE,
                               name1=f"rod_tip_{side}", name2=f"achilles_heel_{side}")
        eq.solref, eq.solimp = [0.001, 1.0], [0.99, 0.999, 0.001, 0.5, 2.0]
    for eq in list(spec.equalities):
        if eq.type == mujoco.mjtEq.mjEQ_TENDON:
            spec.delete(eq)
    stand = np.array(spec.keys[0].qpos)
    spec.delete(spec.keys[0])
    m = spec.compile()
    d = mujoco.MjData(m)
    qpos = m.qpos0.copy()
    qpos[:7] = stand[:7]
    for k, j in enumerate(JOINTS):
        qpos[m.jnt_qposadr[m.joint("J-" + j).id]] = stand[7 + k]
    for side in ("left", "right"):
        qpos[m.jnt_qposadr[m.joint(f"rod_{side}").id]:][:4] = rod_quats[side]
    spec.add_key(name="home", qpos=qpos)
    m = spec.compile()
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    rows = d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert np.abs(d.efc_pos[:d.nefc][rows]).max() < 1e-9  # the rods close at home
    return m, names


def test_a_model_that_differs_like_menageries_runs_like_ours():
    m, names = _like_menagerie()
    assert m.nv == 28 and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand") < 0
    with pytest.raises(ModelMapError, match="J-hip_roll_left|hip_roll_left"):
        ModelMap(m, None)
    r, hook = _run(m, names, duration=1.0)
    assert r.keyframe == "home" and not r.fell, r
    assert np.allclose(np.array(hook.applied), np.array(hook.u), atol=1e-9)  # τ = ctrl × gear
    assert np.array(hook.feet)[:20].any(axis=0).all() and not any(hook.other)  # unnamed feet found by body
    # The same run on our own model: the pelvis moves the same way (the rods are the same loop).
    ref, _ = _run(model_path("mjcf"), None, duration=1.0)
    assert not ref.fell
    # Compare the pelvis at the end of both runs.
    zs = []
    for model, nm in ((m, names), (mujoco.MjModel.from_xml_path(str(model_path("mjcf"))), None)):
        d_end = {}

        def grab(t, ctrl, d, d_end=d_end):
            d_end["z"] = float(d.qpos[2])
        simulate(duration=1.0, speed=0.0, model=model, joint_map=nm, on_tick=grab, realism=IDEAL)
        zs.append(d_end["z"])
    assert abs(zs[0] - zs[1]) < 0.005, zs


def test_a_model_without_keyframe_starts_from_our_stand_pose():
    m, names = _like_menagerie()
    spec_free = mujoco.MjSpec.from_file(str(model_path("mjcf")))
    spec_free.delete(spec_free.keys[0])
    m2 = spec_free.compile()
    d = mujoco.MjData(m2)
    mm = ModelMap(m2)
    assert initial_state(m2, d, mm) == "stand_pose"
    stand = np.array(tomllib.loads(model_path("table").read_text())["keyframe"]["stand"]["qpos"])
    assert np.allclose(d.qpos[7:], stand[7:]) and abs(d.qpos[2] - stand[2]) < 1e-6  # feet just on the floor
    # And with the rods as bodies: Gauss-Newton closes the connects.
    spec = m  # noqa: F841 (the compiled model with a key; rebuild without it)
    d3 = mujoco.MjData(m)
    mm3 = ModelMap(m, names)
    from cassie_control.modelmap import stand_pose
    stand_pose(m, d3, mm3, stand[7:])
    rows = d3.efc_type[:d3.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
    assert np.abs(d3.efc_pos[:d3.nefc][rows]).max() < 1e-5  # m: closed to a few µm (finite-difference Gauss-Newton)
    assert abs(d3.qpos[2] - stand[2]) < 1e-6
    with pytest.raises(ValueError, match="start_height"):
        initial_state(m2, d, mm, start_height=-1.0)
    assert initial_state(m2, d, mm, start_height=1.2) == "stand_pose" and d.qpos[2] == 1.2


def test_bodies_and_geoms_map_by_name_and_missing_ones_are_named():
    m, names = _like_menagerie()
    feet_by_joint = ModelMap(m, names).contacts.feet
    # The foot bodies: by the toe joints' bodies, or mapped explicitly; foot geoms by name too.
    named = dict(names, body={"toe_left": "toe_left", "toe_right": "toe_right"})
    assert ModelMap(m, named).contacts.feet == feet_by_joint
    with pytest.raises(ModelMapError, match="body 'left-foot'"):
        ModelMap(m, dict(names, body={"toe_left": "left-foot"}))
    with pytest.raises(ModelMapError, match="geom 'nope'"):
        ModelMap(m, dict(names, geom={"floor": "nope"}))
    spec_floor = dict(names, geom={"floor": ["floor"]})
    assert ModelMap(m, spec_floor).contacts.terrain == {m.geom("floor").id}
    # A foot body with no geom that can touch the floor is an error, not a robot that never lands.
    pelvis_foot = dict(names, body={"toe_left": "yaw_left"})
    with pytest.raises(ModelMapError, match="yaw_left"):
        ModelMap(m, pelvis_foot)
    with pytest.raises(ModelMapError, match="site 'imu2'"):
        ModelMap(m, dict(names, site={"imu": "imu2"}), need_imu=True)
