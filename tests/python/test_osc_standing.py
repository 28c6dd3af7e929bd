"""The OSC's static case in MuJoCo: Cassie in double support with zero tracking error is held
still by the QP's torques (issue 3's known-answer test)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

import cassie_control as cc
from cassie_control.sim import JointMap, actuator_map


@pytest.fixture(scope="module")
def settled():
    """MuJoCo at the stand keyframe, the standing OSC in the loop (1 kHz) for 2 s."""
    m = mujoco.MjModel.from_xml_path(str(cc.model_path("mjcf")))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, "stand"))
    mujoco.mj_forward(m, d)
    jm = JointMap(m)
    q, v = np.zeros(23), np.zeros(22)
    jm.state(d, q, v)
    stander = cc.OscStander(q)
    act = actuator_map(m, cc.Controller().motor_names)
    z0 = float(d.qpos[2])
    for k in range(4000):
        if k % 2 == 0:
            jm.state(d, q, v)
            d.ctrl[act] = stander.torques(q, v)
        mujoco.mj_step(m, d)
    return m, d, jm, stander, act, z0


def test_standing_osc_holds_cassie_still(settled):
    m, d, jm, stander, act, z0 = settled
    assert abs(d.qpos[2] - z0) < 0.01          # pelvis height kept within 1 cm of the keyframe
    assert np.abs(d.qvel).max() < 0.02         # at rest: every rate below 0.02 (m/s, rad/s)


def test_one_step_accelerations_are_small_and_match_the_qp(settled):
    m, d, jm, stander, act, _ = settled
    q, v = np.zeros(23), np.zeros(22)
    jm.state(d, q, v)
    d.ctrl[act] = stander.torques(q, v)
    mujoco.mj_forward(m, d)
    qacc = d.qacc.copy()
    # Zero v̇ within tolerance: MuJoCo's soft contacts and rod equality are not the QP's rigid
    # ones, so a residual of a few cm/s² remains; gravity alone would be 9.81 m/s².
    assert np.abs(qacc[:6]).max() < 0.1
    assert np.abs(stander.vdot()).max() < 0.1
    # The test can fail: without the torques the robot falls.
    d.ctrl[:] = 0.0
    mujoco.mj_forward(m, d)
    assert np.abs(d.qacc[:6]).max() > 5.0
