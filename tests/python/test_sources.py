"""Composable uncertainty sources (cassie_control.sources): each edit takes effect as stated, draws
depend on (seed, source, magnitude) only, and nothing depends on our geom names."""

import mujoco
import numpy as np
import pytest

from cassie_control import model_path
from cassie_control import sources as S
from cassie_control import terrain as T


def _nominal():
    return T.build_model(terrain=False)


def test_parse_label_roundtrip_and_errors():
    assert S.parse("timing=0.03+terrain=0.02") == [("terrain", 0.02), ("timing", 0.03)]
    assert S.label(S.parse("timing=0.03+terrain=0.02")) == "terrain=0.02+timing=0.03"
    assert S.parse("none") == [("none", 0.0)]
    with pytest.raises(ValueError, match="unknown source 'wind'"):
        S.parse("wind=3")
    with pytest.raises(ValueError, match="magnitude must be > 0"):
        S.parse("payload=-5")
    with pytest.raises(ValueError, match="twice"):
        S.parse("mass=0.1+mass=0.2")


def test_delay_counts_whole_control_ticks_on_top_of_the_realism():
    from cassie_control.realism import Realism
    assert S.parse("delay=0.002+timing=0.03") == [("delay", 0.002), ("timing", 0.03)]
    assert S.label(S.parse("delay=0.002")) == "delay=0.002"
    with pytest.raises(ValueError, match="whole number of 1 ms control ticks"):
        S.parse("delay=0.0015")
    hw = Realism.hardware()
    assert S.with_delay(hw, 0.002).latency_ticks == hw.latency_ticks + 2
    assert S.with_delay(Realism.ideal(), 0.001).latency_ticks == 1
    assert S.build(S.parse("delay=0.002"), 0, 1.0).draws == {"extra_delay_s": 0.002}


def _inertia_about_body_origin(m, b):
    """The body's rotational inertia about its frame's origin (pelvis frame), from its mass,
    centre of mass and principal inertia."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, m.body_iquat[b])
    R = R.reshape(3, 3)
    c = m.body_ipos[b]
    return R @ np.diag(m.body_inertia[b]) @ R.T + m.body_mass[b] * (c @ c * np.eye(3) - np.outer(c, c))


def test_payload_is_a_point_mass_on_the_pelvis_placed_by_the_seed():
    """The loaded pelvis is the nominal pelvis plus a point mass at the drawn offset: its mass,
    centre of mass and inertia about the body origin add up (a reference point other than the one
    the edit used), MuJoCo's own subtree centre of mass agrees, and seeds place it differently
    within the box."""
    m0 = _nominal()
    pelvis = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
    offsets = []
    for seed in (0, 1):
        b = S.build(S.parse("payload=5"), seed=seed, duration=1.0)
        m, r = b.model, np.array(b.draws["payload_offset"])
        offsets.append(r)
        assert np.all(np.abs(r) <= np.array(S.PAYLOAD_BOX)) and np.linalg.norm(r) > 1e-3
        assert b.model.body_mass.sum() == pytest.approx(m0.body_mass.sum() + 5.0)
        assert m.body_mass[pelvis] == pytest.approx(m0.body_mass[pelvis] + 5.0)
        assert b.model.body_subtreemass[0] == pytest.approx(m0.body_subtreemass[0] + 5.0)  # mj_setConst ran
        p = m0.body_ipos[pelvis] + r
        expected = _inertia_about_body_origin(m0, pelvis) + 5.0 * (p @ p * np.eye(3) - np.outer(p, p))
        np.testing.assert_allclose(_inertia_about_body_origin(m, pelvis), expected, atol=1e-9)
        assert np.all(m.body_inertia[pelvis] > 0)
        d0, d = mujoco.MjData(m0), mujoco.MjData(m)
        d0.qpos[:] = d.qpos[:] = m0.key_qpos[0]
        mujoco.mj_forward(m0, d0)
        mujoco.mj_forward(m, d)
        moved = d.subtree_com[0] * m.body_subtreemass[0] - d0.subtree_com[0] * m0.body_subtreemass[0]
        np.testing.assert_allclose(moved, 5.0 * (d0.xpos[pelvis] + d0.xmat[pelvis].reshape(3, 3) @ p), atol=1e-9)
    assert np.linalg.norm(offsets[0] - offsets[1]) > 1e-3


def test_mass_and_stiffness_scales_are_per_part_within_bounds_and_composable():
    m0 = _nominal()
    a = S.build(S.parse("mass=0.2"), seed=4, duration=1.0)
    s = np.array(a.draws["mass_scales"])
    assert s.shape == (m0.nbody - 1,) and np.all(np.abs(s - 1) <= 0.2) and np.std(s) > 0.01
    np.testing.assert_allclose(a.model.body_mass[1:], m0.body_mass[1:] * s, rtol=1e-6)
    np.testing.assert_allclose(a.model.body_inertia[1:], m0.body_inertia[1:] * s[:, None], rtol=1e-6)
    k = S.build(S.parse("stiffness=0.2"), seed=4, duration=1.0)
    ks = k.draws["stiffness_scales"]
    for j, x in zip(S.SPRINGS, ks):
        jid = mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_JOINT, j)
        assert k.model.jnt_stiffness[jid] == pytest.approx(m0.jnt_stiffness[jid] * x, rel=1e-6)
    # Composition does not change any source's draws (conditions and cells pair exactly) ...
    both = S.build(S.parse("stiffness=0.2+mass=0.2+timing=0.03"), seed=4, duration=1.0)
    assert both.draws["mass_scales"] == a.draws["mass_scales"] and both.draws["stiffness_scales"] == ks
    # ... and 'model' is mass + stiffness at one magnitude; another seed draws otherwise.
    assert S.build(S.parse("model=0.2"), seed=4, duration=1.0).draws == both.draws
    assert S.build(S.parse("mass=0.2"), seed=5, duration=1.0).draws["mass_scales"] != a.draws["mass_scales"]


def test_contact_time_constant_on_every_foot_and_floor_geom():
    b = S.build(S.parse("contact=0.004+terrain=0.02"), seed=0, duration=1.0)
    m = b.model
    gs = [g for f in T.foot_geoms(m) for g in f] + T.ground_geoms(m)
    assert len(T.ground_geoms(m)) == 3  # floor + two footholds
    np.testing.assert_allclose(m.geom_solref[gs], [[0.004, 1.0]] * len(gs))
    with pytest.raises(ValueError, match="2 × timestep"):
        S.build(S.parse("contact=0.0005"), seed=0, duration=1.0)


def test_start_height_keeps_feet_and_rods():
    m0 = _nominal()
    b = S.build(S.parse("height=0.05"), seed=2, duration=1.0)
    dz = b.draws["start_dz"]
    assert 0.005 < abs(dz) <= 0.05
    d0, d1 = mujoco.MjData(m0), mujoco.MjData(b.model)
    d0.qpos[:] = m0.key_qpos[0]
    d1.qpos[:] = b.model.key_qpos[0]
    mujoco.mj_forward(m0, d0)
    mujoco.mj_forward(b.model, d1)
    assert d1.qpos[2] - d0.qpos[2] == pytest.approx(dz, abs=1e-6)  # the draw is recorded to 1 µm
    for j in T.FOOT_JOINTS:
        body = m0.jnt_bodyid[mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_JOINT, j)]
        np.testing.assert_allclose(d1.xpos[body], d0.xpos[body], atol=1e-4)
        np.testing.assert_allclose(d1.xmat[body], d0.xmat[body], atol=1e-3)
    np.testing.assert_allclose(d1.ten_length, d0.ten_length, atol=1e-5)  # rods keep their length


def test_disturbance_draws_depend_on_seed_source_and_magnitude_only():
    def heights(srcs, seed):
        b = S.build(S.parse(srcs), seed=seed, duration=4.0)
        hook = b.perturb if isinstance(b.perturb, T.Footholds) else next(h for h in b.perturb.hooks if isinstance(h, T.Footholds))
        return [hook.rng.uniform() for _ in range(3)]

    assert heights("terrain=0.02", 1) == heights("terrain=0.02+push=60", 1)
    assert heights("terrain=0.02", 1) != heights("terrain=0.02", 2)
    j1 = S.build(S.parse("timing=0.03"), seed=1, duration=4.0).clock_offset
    j2 = S.build(S.parse("timing=0.03+mass=0.1"), seed=1, duration=4.0).clock_offset
    assert [j1(x) for x in (2.1, 3.3)] == [j2(x) for x in (2.1, 3.3)] and j1(3.3) != 0.0


def test_feet_found_by_body_not_by_geom_name(tmp_path):
    """A model whose foot geoms and floor have other names still gets its footholds, contact
    time constant and the foothold's foot height."""
    spec = mujoco.MjSpec.from_file(str(model_path("mjcf")))
    for g in spec.geoms:
        if g.name in ("foot_left", "foot_right", "floor"):
            g.name = "x_" + g.name
    path = tmp_path / "renamed.xml"
    path.write_text(spec.to_xml())
    m = T.build_model(terrain=True, path=path)
    feet = T.foot_geoms(m)
    assert [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, f[0]) for f in feet] == ["x_foot_left", "x_foot_right"]
    # Each foot collides only with its own foothold.
    left, right = (mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"terrain_{s}") for s in ("left", "right"))
    assert m.geom_contype[left] & m.geom_conaffinity[feet[0][0]] and not m.geom_contype[left] & m.geom_conaffinity[feet[1][0]]
    assert m.geom_contype[right] & m.geom_conaffinity[feet[1][0]]
    floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "x_floor")
    assert not (m.geom_contype[floor] & m.geom_conaffinity[feet[0][0]]) and not (m.geom_contype[feet[0][0]] & m.geom_conaffinity[floor])
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, 0)
    mujoco.mj_forward(m, d)
    hook = T.Footholds(m, np.random.default_rng(0), 0.02)
    z = min(T.lowest_point(m, d, g) for g in hook.feet[0])
    assert abs(z) < 0.01  # standing: the sole is at the floor


def test_every_source_on_menageries_cassie():
    """Another lab's model (connect-equality rods, a ball-jointed achilles rod, unnamed foot geoms,
    a 'home' keyframe): every source applies, and the start height keeps feet and rods."""
    from pathlib import Path

    from cassie_control.run import _joint_map
    root = Path(__file__).resolve().parents[2]
    xml = root.parent / "shared" / "reference" / "menagerie_cassie.xml"
    if not xml.exists():
        pytest.skip(f"{xml} not present")
    names = _joint_map(root / "config" / "joint_maps" / "menagerie_cassie.toml")
    m0 = mujoco.MjModel.from_xml_path(str(xml))
    b = S.build(S.parse("terrain=0.02+payload=5+mass=0.2+stiffness=0.2+contact=0.004+height=0.05"), 3, 1.0,
                path=xml, joint_map=names)
    m = b.model
    assert len(b.draws["stiffness_scales"]) == 4 and b.draws["payload_kg"] == 5.0
    ref = T.build_model(True, xml, names)  # with the two foothold bodies
    assert m.body_mass.sum() == pytest.approx((ref.body_mass[1:] * b.draws["mass_scales"]).sum() + 5.0)
    feet = T.foot_geoms(m, names)
    gs = feet[0] + feet[1]
    np.testing.assert_allclose(m.geom_solref[gs], np.tile([0.004, 1.0], (len(gs), 1)))
    d0, d1 = mujoco.MjData(m0), mujoco.MjData(m)
    d0.qpos[:], d1.qpos[:] = m0.key_qpos[0], m.key_qpos[0]
    mujoco.mj_forward(m0, d0)
    mujoco.mj_forward(m, d1)
    assert d1.qpos[2] - d0.qpos[2] == pytest.approx(b.draws["start_dz"], abs=1e-6)
    for j in ("left-foot", "right-foot"):
        body = m0.jnt_bodyid[mujoco.mj_name2id(m0, mujoco.mjtObj.mjOBJ_JOINT, j)]
        np.testing.assert_allclose(d1.xpos[body], d0.xpos[body], atol=1e-4)
    eq0 = d0.efc_pos[d0.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY]
    eq1 = d1.efc_pos[d1.efc_type == mujoco.mjtConstraint.mjCNSTR_EQUALITY]
    assert len(eq1) == len(eq0) == 12 and np.max(np.abs(eq1 - eq0)) < 1e-4  # 4 connect rods, kept closed


def test_loss_bursts_are_seeded_and_spaced():
    b = S.build(S.parse("loss=0.009"), 3, 30.0)
    lost = b.lost_samples
    assert b.draws == {"loss_bursts": len(lost)} and 4 <= len(lost) <= 15
    assert all(abs((t1 - t0) - 0.009) < 1e-9 for t0, t1 in lost)
    assert 1.0 <= lost[0][0] <= 5.0
    gaps = np.diff([t0 for t0, _ in lost])
    assert np.all(gaps >= 2.009 - 1e-9) and np.all(gaps <= 6.009 + 1e-9)
    assert S.build(S.parse("loss=0.009"), 3, 30.0).lost_samples == lost
    assert S.build(S.parse("loss=0.009"), 4, 30.0).lost_samples != lost
    assert S.build(S.parse("none"), 3, 30.0).lost_samples == []


def test_lost_samples_reach_the_estimator_as_a_bridged_gap():
    """A 20 ms burst of lost packets while standing: the estimator gets nothing for its 40
    physics steps and the controller skips 20 ticks; the next sample is propagated across the gap
    (status bridged_gap), so the estimate stays on the robot."""
    from cassie_control.estimation import EstimatorObserver
    from cassie_control.sim import simulate
    obs = EstimatorObserver(noise=False, seed=0, lost=[(1.2, 1.22)], record=False)
    ticks = []
    res = simulate(duration=1.6, speed=0.0, observer=obs, on_tick=lambda t, c, d: ticks.append((t, c.record()["t"])))
    assert not res.fell
    # The controller does not tick in the burst: its record stays at 1.199 s for 20 ticks.
    silent = [(t, tr) for t, tr in ticks if tr < t - 1e-9]
    assert len(silent) == 20 and all(abs(tr - 1.199) < 1e-9 for _, tr in silent), silent
    assert obs.statuses.get("lost") == 40, obs.statuses
    assert obs.statuses.get("bridged_gap") == 1, obs.statuses
    assert abs(obs.q_est[2] - obs.q_true[2]) < 0.01


def test_accel_bias_is_drawn_per_seed_within_its_bound():
    b = S.build(S.parse("accel_bias=0.08"), 3, 10.0)
    assert len(b.draws["accel_bias"]) == 3 and all(abs(x) <= 0.08 for x in b.draws["accel_bias"])
    assert max(abs(x) for x in b.draws["accel_bias"]) > 0.0
    assert b.draws == b.imu_biases() == {"accel_bias": b.draws["accel_bias"]}
    assert S.build(S.parse("accel_bias=0.08"), 3, 10.0).imu_biases().get("accel_bias") == b.draws["accel_bias"]
    assert S.build(S.parse("accel_bias=0.08"), 4, 10.0).imu_biases().get("accel_bias") != b.draws["accel_bias"]
    # Composed with another source, the same seed draws the same bias.
    assert S.build(S.parse("accel_bias=0.08+timing=0.03"), 3, 10.0).imu_biases().get("accel_bias") == b.draws["accel_bias"]
    assert S.build(S.parse("none"), 3, 10.0).imu_biases().get("accel_bias") is None
    assert S.describe("accel_bias", 0.08) == "accelerometer bias ±0.08 m/s²"


def test_gyro_bias_is_drawn_per_seed_apart_from_the_accelerometers():
    b = S.build(S.parse("gyro_bias=0.005+accel_bias=0.08"), 3, 10.0)
    assert len(b.draws["gyro_bias"]) == 3 and all(abs(x) <= 0.005 for x in b.draws["gyro_bias"])
    assert max(abs(x) for x in b.draws["gyro_bias"]) > 0.0
    assert b.imu_biases() == {"accel_bias": b.draws["accel_bias"], "gyro_bias": b.draws["gyro_bias"]}
    # Each source draws from its own generator: adding the gyro's leaves the accelerometer's.
    assert b.draws["accel_bias"] == S.build(S.parse("accel_bias=0.08"), 3, 10.0).imu_biases().get("accel_bias")
    assert S.build(S.parse("gyro_bias=0.005"), 4, 10.0).imu_biases().get("gyro_bias") != S.build(S.parse("gyro_bias=0.005"), 3, 10.0).imu_biases().get("gyro_bias")
    assert S.build(S.parse("accel_bias=0.08"), 3, 10.0).imu_biases().get("gyro_bias") is None
