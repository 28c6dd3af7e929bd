"""The Python API of cassie_control: shapes, errors, model loading, names.

Run: /work/main/.venv/bin/pytest tests/python -q
"""
from __future__ import annotations

import re
from pathlib import Path

import mujoco
import numpy as np
import pytest

import cassie_control as cc
from cassie_control import CassieControlError, Dynamics, ModelError, ShapeError, UnknownNameError


@pytest.fixture(scope="module")
def dyn():
    return Dynamics()


@pytest.fixture(scope="module")
def state(dyn):
    rng = np.random.default_rng(5)
    return dyn.keyframe("stand"), rng.uniform(-1, 1, 22), rng.uniform(-1, 1, 22)


def calls(dyn, q, v, a, p=np.zeros(3)):
    """Every state-taking method, as (name, thunk)."""
    return [
        ("mass_matrix", lambda: dyn.mass_matrix(q)),
        ("bias", lambda: dyn.bias(q, v)),
        ("gravity", lambda: dyn.gravity(q)),
        ("rnea", lambda: dyn.rnea(q, v, a)),
        ("passive", lambda: dyn.passive(q, v)),
        ("body_pose", lambda: dyn.body_pose("pelvis", q)),
        ("point_jacobian", lambda: dyn.point_jacobian("toe_left", p, q)),
        ("point_jdot_v", lambda: dyn.point_jdot_v("toe_left", p, q, v)),
        ("loop_closure", lambda: dyn.loop_closure(q)),
        ("loop_closure_jdot_v", lambda: dyn.loop_closure_jdot_v(q, v)),
        ("center_of_mass", lambda: dyn.center_of_mass(q)),
    ]


def test_exception_hierarchy():
    for exc in (ShapeError, UnknownNameError, ModelError):
        assert issubclass(exc, CassieControlError)
        assert exc is not CassieControlError
    assert issubclass(CassieControlError, Exception)
    assert not issubclass(ShapeError, UnknownNameError) and not issubclass(ModelError, ShapeError)


def test_good_state_works_with_expected_shapes(dyn, state):
    q, v, a = state
    assert (dyn.nq, dyn.nv) == (23, 22)
    shapes = {"mass_matrix": (22, 22), "bias": (22,), "gravity": (22,), "rnea": (22,), "passive": (22,),
              "point_jacobian": (3, 22), "point_jdot_v": (3,), "loop_closure_jdot_v": (2,),
              "center_of_mass": (3,)}
    for name, f in calls(dyn, q, v, a):
        out = f()
        if name in shapes:
            assert np.shape(out) == shapes[name], name
            assert np.all(np.isfinite(out)), name
    pos, rot = dyn.body_pose("pelvis", q)
    assert pos.shape == (3,) and rot.shape == (3, 3)
    phi, jh = dyn.loop_closure(q)
    assert phi.shape == (2,) and jh.shape == (2, 22)


@pytest.mark.parametrize("bad", ["q22", "q24", "q2d_row", "q2d_col", "q_empty"])
def test_wrong_q_shape_raises_shape_error(dyn, state, bad):
    q, v, a = state
    wrong = {"q22": q[:22], "q24": np.r_[q, 0.0], "q2d_row": q.reshape(1, 23), "q2d_col": q.reshape(23, 1),
             "q_empty": np.zeros(0)}[bad]
    for name, f in calls(dyn, wrong, v, a):
        with pytest.raises(ShapeError, match=r"q must have shape \(23,\)"):
            f()
        with pytest.raises(CassieControlError):  # catchable through the base class too
            f()


def test_wrong_v_a_point_shapes_raise_shape_error(dyn, state):
    q, v, a = state
    for bad_v in (v[:21], np.r_[v, 0.0], v.reshape(2, 11), np.zeros(23)):
        for name in ("bias", "passive", "point_jdot_v", "loop_closure_jdot_v", "rnea"):
            with pytest.raises(ShapeError, match="v must have shape"):
                dict(calls(dyn, q, bad_v, a))[name]()
    with pytest.raises(ShapeError, match=r"\(22,\)"):
        dyn.rnea(q, v, a[:21])
    for bad_p in (np.zeros(2), np.zeros(4), np.zeros((1, 3))):
        with pytest.raises(ShapeError, match=r"point must have shape \(3,\)"):
            dyn.point_jacobian("pelvis", bad_p, q)
        with pytest.raises(ShapeError, match=r"point must have shape \(3,\)"):
            dyn.point_jdot_v("pelvis", bad_p, q, v)


@pytest.mark.parametrize("index", [0, 3, 6, 7, 22])
@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf])
def test_non_finite_q_raises_shape_error(dyn, state, index, value):
    q, v, a = state
    bad = q.copy()
    bad[index] = value
    for name, f in calls(dyn, bad, v, a):
        with pytest.raises(ShapeError, match=rf"q\[{index}\] is not finite"):
            f()


def test_non_finite_v_raises_shape_error(dyn, state):
    q, v, a = state
    bad = v.copy()
    bad[4] = np.nan
    with pytest.raises(ShapeError, match=r"v\[4\] is not finite"):
        dyn.bias(q, bad)


def test_zero_quaternion_raises_shape_error(dyn, state):
    q, _, _ = state
    bad = q.copy()
    bad[3:7] = 0.0
    with pytest.raises(ShapeError, match="quaternion"):
        dyn.mass_matrix(bad)


def test_an_error_does_not_poison_the_next_call(dyn, state):
    q, v, _ = state
    before = dyn.bias(q, v)
    with pytest.raises(ShapeError):
        dyn.bias(np.full(23, np.nan), v)
    np.testing.assert_array_equal(dyn.bias(q, v), before)


def test_unknown_names_raise_unknown_name_error(dyn, state):
    q, v, _ = state
    for f in (lambda: dyn.body_pose("no_such_body", q),
              lambda: dyn.point_jacobian("no_such_body", np.zeros(3), q),
              lambda: dyn.point_jdot_v("no_such_body", np.zeros(3), q, v)):
        with pytest.raises(UnknownNameError, match="no_such_body"):
            f()
    with pytest.raises(UnknownNameError):
        dyn.body_pose("Pelvis", q)  # names are case-sensitive
    with pytest.raises(UnknownNameError, match="nope"):
        dyn.keyframe("nope")
    with pytest.raises(CassieControlError):
        dyn.body_pose("", q)


def test_frames_include_links_contacts_and_imu(dyn, state):
    q, _, _ = state
    names = dyn.frame_names
    for n in ("pelvis", "toe_left", "knee_spring_right", "toe_front_left", "toe_rear_left",
              "toe_front_right", "toe_rear_right", "imu"):
        assert n in names
        dyn.body_pose(n, q)
    assert len(set(names)) == len(names)


# --- malformed URDFs -------------------------------------------------------------------------

SHIPPED = cc.model_path("urdf").read_text()


def _joint_block(text: str, joint: str) -> tuple[int, int]:
    start = text.index(f'<joint name="{joint}"')
    return start, text.index("</joint>", start) + len("</joint>")


def _replace_in_joint(text: str, joint: str, old: str, new: str) -> str:
    s, e = _joint_block(text, joint)
    block = text[s:e]
    assert old in block, (joint, old)
    return text[:s] + block.replace(old, new, 1) + text[e:]


def _zero_axis(text: str) -> str:
    s, e = _joint_block(text, "hip_yaw_left")
    block = re.sub(r'<axis xyz="[^"]*"/>', '<axis xyz="0 0 0"/>', text[s:e])
    assert '<axis xyz="0 0 0"/>' in block
    return text[:s] + block + text[e:]


BAD_URDFS = {
    # name: (text, regex the message must match)
    "missing_parent": (_replace_in_joint(SHIPPED, "hip_pitch_left", '<parent link="hip_left"/>',
                                         '<parent link="no_such_link"/>'),
                       r"hip_pitch_left.*no_such_link.*not defined"),
    "cycle": (SHIPPED.replace("</robot>", '<joint name="loop" type="fixed"><origin xyz="0 0 0"/>'
                              '<parent link="toe_left"/><child link="pelvis"/></joint></robot>'),
              r"cycle"),
    "planar_joint": (_replace_in_joint(SHIPPED, "hip_yaw_left", 'type="revolute"', 'type="planar"'),
                     r"hip_yaw_left.*planar"),
    "zero_axis": (_zero_axis(SHIPPED), r"hip_yaw_left.*axis"),
    "negative_mass": (SHIPPED.replace('<mass value="1.171"/>', '<mass value="-1.171"/>', 1),
                      r"hip_left.*mass.*-1\.171"),
    "not_xml": ("<robot><link", r"parse error"),
    "empty": ("", r"parse error"),
}


def test_bad_urdf_texts_differ_from_the_shipped_one():
    for name, (text, _) in BAD_URDFS.items():
        assert text != SHIPPED, name


def test_shipped_urdf_copy_loads(tmp_path):
    path = tmp_path / "copy.urdf"
    path.write_text(SHIPPED)
    d = Dynamics(str(path))
    assert d.total_mass == pytest.approx(Dynamics().total_mass, abs=0)
    d2 = Dynamics(path)  # a pathlib.Path works too
    assert d2.joint_names == d.joint_names


@pytest.mark.parametrize("case", sorted(BAD_URDFS))
def test_malformed_urdf_raises_model_error(tmp_path, case):
    text, message = BAD_URDFS[case]
    path = tmp_path / f"{case}.urdf"
    path.write_text(text)
    with pytest.raises(ModelError, match=message):
        Dynamics(str(path))


def test_missing_urdf_file_raises_model_error(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(ModelError, match=re.escape(str(missing))):
        Dynamics(str(missing))
    with pytest.raises(ModelError):
        Dynamics(str(tmp_path))  # a directory


# --- model_path and names ---------------------------------------------------------------------

@pytest.mark.parametrize("kind,suffix", [("urdf", ".urdf"), ("mjcf", ".xml"), ("table", ".toml")])
def test_model_path_returns_existing_files(kind, suffix):
    path = cc.model_path(kind)
    assert isinstance(path, Path) and path.is_file() and path.suffix == suffix
    assert path.stat().st_size > 1000


def test_model_path_default_is_mjcf():
    assert cc.model_path() == cc.model_path("mjcf")


@pytest.mark.parametrize("kind", ["sdf", "URDF", "", "xml"])
def test_model_path_unknown_kind_raises_value_error(kind):
    with pytest.raises(ValueError, match="kind"):
        cc.model_path(kind)


def test_joint_names_match_mujoco_order(dyn):
    m = mujoco.MjModel.from_xml_path(str(cc.model_path("mjcf")))
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)
             if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_FREE]
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert len(names) == 16
    assert dyn.joint_names == names
    # and the velocity index of each joint matches MuJoCo's dof address
    assert [int(m.jnt_dofadr[j]) for j in range(1, m.njnt)] == list(range(6, 22))


def test_errors_survive_pickling_across_processes():
    """A worker's error reaches the parent of a process pool (trials, gait_eval) as itself: its
    class is importable under its own module name, so pickle can rebuild it."""
    import pickle
    from concurrent.futures import ProcessPoolExecutor

    for cls in (cc.CassieControlError, cc.SettingsError, cc.ShapeError,
                cc.ModelError, cc.UnknownNameError):
        assert cls.__module__ == "cassie_control._native"
        e = pickle.loads(pickle.dumps(cls("what is wrong")))
        assert type(e) is cls and str(e) == "what is wrong"
    with ProcessPoolExecutor(1) as pool:
        with pytest.raises(cc.SettingsError, match="footstep_z"):
            pool.submit(cc.Controller, "[[gait_schedule]]\nspeed = 0.0\nstance_duration = 0.25\n"
                        "flight_duration = 0.1\nraibert_gains = [0.3, 0.6]\nrest_length = 0.9\n"
                        "swing_height = 0.15\nfootstep_z = 0.3\n").result()
