"""Each hardware-like simulation setting (issue 13) takes effect in MuJoCo.

Motor model: a joint driven by a saturated command follows Agility's torque–speed curve (MuJoCo's
own applied joint torque, ``qfrc_actuator``) and never exceeds the no-load speed, while the ideal
actuator spins far past it. Contact: a dropped body settles on the floor in a time that scales
with the solref time constant, and every contact of Cassie standing carries the set solref.
Encoders: the positions the controller sees lie on Agility's grid. Latency: a step command
reaches the joint N ticks later.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from cassie_control import model_path
from cassie_control.modelmap import JOINTS, MOTORS, ModelMap
from cassie_control.realism import Actuation, Encoders, MotorModel, Realism, apply_contact
from cassie_control.sim import CONTROL_DT, apply_actuation, simulate

MENAGERIE = Path(__file__).resolve().parents[3] / "shared" / "reference" / "menagerie_cassie.xml"
MENAGERIE_MAP = Path(__file__).resolve().parents[2] / "config" / "joint_maps" / "menagerie_cassie.toml"


def _floating(m: mujoco.MjModel, d: mujoco.MjData, mm: ModelMap) -> None:
    """No gravity, pelvis 1 m above the floor: the legs move freely."""
    m.opt.gravity[:] = 0.0
    d.qpos[mm.joints.base_q + 2] += 1.0
    mujoco.mj_forward(m, d)


def _drive(model: mujoco.MjModel, names: dict | None, motor: int, command: float, realism: Realism, ticks: int):
    """Commands ``command`` N·m (joint side) on one motor for ``ticks`` ms; returns per physics
    step the joint speed and MuJoCo's applied joint torque (qfrc_actuator) at that joint."""
    m = model
    d = mujoco.MjData(m)
    mm = ModelMap(m, names)
    k = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand")
    mujoco.mj_resetDataKeyframe(m, d, k if k >= 0 else 0)
    _floating(m, d, mm)
    act = Actuation(realism, MotorModel.from_model(m, mm.act))
    dof = mm.motor_dof[motor]
    speed, torque = [], []
    u = np.zeros(10)
    u[motor] = command
    for _ in range(ticks):
        act.command(u)
        for _ in range(2):
            apply_actuation(d, mm, act)
            w = d.qvel[dof]
            mujoco.mj_step(m, d)
            speed.append(w)
            torque.append(d.qfrc_actuator[dof])  # MuJoCo's applied torque of this step (its forward pass)
    return np.array(speed), np.array(torque), act.motors


@pytest.mark.parametrize("motor", [4, 3])  # toe (gear 50, 5500 rpm), knee (gear 16, 1300 rpm)
def test_motor_model_follows_agilitys_torque_speed_curve(motor):
    m = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    # Command the full torque in the direction that opens the joint's range the most.
    jid = m.actuator_trnid[motor, 0]
    lo, hi = m.jnt_range[jid]
    sign = 1.0 if hi - m.key_qpos[0, m.jnt_qposadr[jid]] > m.key_qpos[0, m.jnt_qposadr[jid]] - lo else -1.0
    no_delay = dataclasses.replace(Realism.hardware(), latency_ticks=0)
    speed, torque, motors = _drive(m, None, motor, sign * 500.0, no_delay, ticks=40)
    w0, tmax = motors.no_load_speed[motor], motors.torque_limit[motor]
    curve = np.clip(2 * tmax * (1 - np.abs(speed) / w0), 0, tmax)
    # The applied torque is the curve at the speed of each step (the command saturates it).
    assert np.allclose(np.abs(torque), curve, atol=1e-9, rtol=1e-9)
    assert np.abs(speed).max() < w0          # the no-load speed is never reached
    assert np.abs(speed).max() > 0.5 * w0    # but the joint gets onto the falling part of the curve
    assert np.any(np.abs(torque) < 0.9 * tmax)
    # The ideal actuator keeps the full torque and spins past the no-load speed.
    m2 = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    speed_i, torque_i, _ = _drive(m2, None, motor, sign * 500.0, Realism.ideal(), ticks=40)
    assert np.allclose(np.abs(torque_i), tmax)
    assert np.abs(speed_i).max() > 1.5 * w0


def test_joint_side_no_load_speeds_are_agilitys():
    """rpm at the rotor / gear: the numbers the gait must live with (knee 1300 rpm / 16)."""
    m = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    mm = ModelMap(m)
    motors = MotorModel.from_model(m, mm.act)
    rpm = np.array([2900, 2900, 1300, 1300, 5500] * 2)
    gear = np.array([25, 25, 16, 16, 50] * 2)
    assert np.allclose(motors.no_load_speed, rpm * 2 * math.pi / 60 / gear, rtol=1e-5)
    assert np.allclose(motors.torque_limit, np.array([4.5, 4.5, 12.2, 12.2, 0.9] * 2) * gear)
    assert np.allclose(motors.limit(motors.no_load_speed / 2), motors.torque_limit)
    assert np.allclose(motors.limit(0.75 * motors.no_load_speed), motors.torque_limit / 2)


@pytest.mark.skipif(not MENAGERIE.is_file(), reason=f"{MENAGERIE} absent (the shared reference copy of Menagerie's Cassie)")
def test_motor_model_on_menageries_gears():
    """The same curve through Menagerie's actuators (gear 50, ctrlrange ±0.9 at the rotor, user = rpm)."""
    import tomllib
    names = tomllib.loads(MENAGERIE_MAP.read_text())
    m = mujoco.MjModel.from_xml_path(str(MENAGERIE))
    speed, torque, motors = _drive(m, names, 4, -500.0, dataclasses.replace(Realism.hardware(), latency_ticks=0), ticks=40)
    assert motors.no_load_speed[4] == pytest.approx(5500 * 2 * math.pi / 60 / 50)
    curve = np.clip(2 * 45.0 * (1 - np.abs(speed) / motors.no_load_speed[4]), 0, 45.0)
    assert np.allclose(np.abs(torque), curve, atol=1e-6)
    assert np.abs(speed).max() < motors.no_load_speed[4]


def _drop_settling_time(timeconst: float) -> float:
    """A 1 kg capsule foot dropped from 5 mm onto the floor: time from the first contact until
    the vertical speed stays within 2 % of the impact speed."""
    spec = mujoco.MjSpec()
    spec.option.timestep = 0.0005
    spec.worldbody.add_geom(type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1, 1, 0.1], name="floor")
    body = spec.worldbody.add_body(pos=[0, 0, 0.02 + 0.005], name="foot")
    body.add_freejoint()
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[0.02, 0.06, 0], quat=[0.7071068, 0, 0.7071068, 0], mass=1.0)
    m = spec.compile()
    apply_contact(m, Realism(contact_timeconst=timeconst))
    assert np.all(m.geom_solref == (timeconst, 1.0))
    d = mujoco.MjData(m)
    t_contact, v_impact, vz = None, None, []
    for _ in range(400):
        mujoco.mj_step(m, d)
        if t_contact is None and d.ncon:
            t_contact, v_impact = d.time, abs(d.qvel[2])
        if t_contact is not None:
            vz.append(abs(d.qvel[2]))
    vz = np.array(vz)
    moving = np.flatnonzero(vz > 0.02 * v_impact)
    return (moving[-1] + 1) * m.opt.timestep


def test_contact_time_constant_sets_the_settling_time():
    t2, t5, t20 = (_drop_settling_time(tc) for tc in (0.002, 0.005, 0.02))
    assert t2 < t5 < t20
    assert 2.5 < t20 / t5 < 6.0, (t5, t20)   # scales with the time constant (4×)
    assert t5 < 0.03, t5


def test_every_contact_of_cassie_carries_the_setting():
    m = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    for tc in (0.002, 0.02):
        apply_contact(m, Realism(contact_timeconst=tc))
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, 0)
        d.qpos[2] -= 0.002  # 2 mm into the floor: the four foot contacts are active
        mujoco.mj_forward(m, d)
        assert d.ncon >= 2
        assert all(tuple(d.contact[i].solref) == (tc, 1.0) for i in range(d.ncon))
    with pytest.raises(ValueError, match="2 × timestep"):
        apply_contact(m, Realism(contact_timeconst=0.0008))


def test_the_shipped_model_has_agilitys_contact():
    m = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    geoms = [g for g in range(m.ngeom) if m.geom_contype[g] or m.geom_conaffinity[g]]
    assert np.all(m.geom_solref[geoms] == (0.005, 1.0))


class _Seen:
    """Observer that records the positions the controller is given."""

    def __init__(self):
        self.q, self.true = [], []

    def start(self, m, d):
        self.jm = ModelMap(m).joints

    def observe(self, m, d, t, q, v):
        self.q.append(q.copy())
        self.true.append(d.qpos[self.jm.qpos].copy())
        return q, v


def test_encoders_put_positions_on_agilitys_grid():
    m = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    gears = MotorModel.from_model(m, ModelMap(m).act).gear
    enc = Encoders(JOINTS, [n[:-6] for n in MOTORS], gears)
    step = dict(zip(JOINTS, enc.step))
    assert step["knee_left"] == pytest.approx(2 * math.pi / 2 ** 13 / 16)
    assert step["toe_right"] == pytest.approx(2 * math.pi / 2 ** 18 / 50)
    assert step["ankle_joint_left"] == pytest.approx(2 * math.pi / 2 ** 18)
    assert step["ankle_spring_joint_left"] == 0.0  # no heel-spring encoder on the robot
    obs = _Seen()
    simulate(duration=0.2, speed=0.0, observer=obs, realism=dataclasses.replace(Realism.ideal(), encoder_bits=True))
    seen, true = np.array(obs.q)[:, 7:], np.array(obs.true)
    has = enc.step > 0
    counts = seen[:, has] / enc.step[has]
    assert np.allclose(counts, np.round(counts), rtol=0, atol=1e-6)   # on the grid
    raw = true[:, has] / enc.step[has]
    assert not np.allclose(raw, np.round(raw), rtol=0, atol=1e-2)    # the true positions are not
    err = np.abs(seen - true)[:, has]
    assert np.all(err < enc.step[has] + 1e-15) and err.max() > 0     # within one count (truncation)
    assert np.all(np.abs(seen[:, has]) <= np.abs(true[:, has]))       # toward zero, as Agility's
    assert np.array_equal(seen[:, ~has], true[:, ~has])              # heel springs exact
    # Off: the controller sees the true positions.
    obs = _Seen()
    simulate(duration=0.05, speed=0.0, observer=obs, realism=Realism.ideal())
    assert np.array_equal(np.array(obs.q)[:, 7:], np.array(obs.true))


@pytest.mark.parametrize("n", [0, 1, 3])
def test_latency_delays_a_step_by_n_ticks(n):
    m = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    d = mujoco.MjData(m)
    mm = ModelMap(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    _floating(m, d, mm)
    act = Actuation(dataclasses.replace(Realism.ideal(), latency_ticks=n), MotorModel.from_model(m, mm.act))
    dof = mm.motor_dof[2]
    first = None
    for tick in range(10):
        u = np.zeros(10)
        if tick >= 4:
            u[2] = 20.0  # hip pitch step at tick 4
        act.command(u)
        apply_actuation(d, mm, act)
        mujoco.mj_step(m, d)
        if first is None and abs(d.qfrc_actuator[dof]) > 0:
            first = tick
    assert first == 4 + n
    assert CONTROL_DT * n == pytest.approx(n * 1e-3)


def test_realism_validates_its_fields():
    with pytest.raises(ValueError, match="latency_ticks"):
        Realism(latency_ticks=-1).validate()
    with pytest.raises(ValueError, match="contact_timeconst"):
        Realism(contact_timeconst=-0.01).validate()
    assert Realism() == Realism.hardware()
    ideal = Realism.ideal()
    assert (ideal.contact_timeconst, ideal.motor_model, ideal.latency_ticks, ideal.encoder_bits) == (0.02, False, 0, False)


def test_bridge_actuation_counts_the_delay_in_ticks_at_two_commands_per_tick():
    """The bridge passes its newest torques at every 0.5 ms step: 3 ticks = 6 steps."""
    m = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    mm = ModelMap(m)
    act = Actuation(Realism.hardware(), MotorModel.from_model(m, mm.act), commands_per_tick=2)
    out = []
    for step in range(12):
        act.command(np.full(10, 10.0 if step >= 2 else 0.0))
        out.append(act.torque(np.zeros(10))[0])
    assert out.index(10.0) == 2 + 2 * Realism.hardware().latency_ticks
    # At speed the same path applies the motor curve (knee at 6 rad/s: 2·195.2·(1 − 6/8.5085)).
    act = Actuation(dataclasses.replace(Realism.hardware(), latency_ticks=0), act.motors, commands_per_tick=2)
    act.command(np.full(10, 500.0))
    knee = act.torque(np.array([0, 0, 0, 6.0, 0, 0, 0, 0, 0, 0]))[3]
    assert knee == pytest.approx(2 * 195.2 * (1 - 6.0 / act.motors.no_load_speed[3]))
