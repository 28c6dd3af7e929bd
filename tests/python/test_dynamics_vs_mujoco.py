"""cassie_control's Rust dynamics vs MuJoCo on random states.

The comparisons themselves live in ``cassie_control.crosscheck`` (also behind
``python -m cassie_control crosscheck``); this file runs them on 200 states and asserts each
quantity, checks the state sampler, and checks that the comparison catches a wrong model.
See the crosscheck module docstring for which MuJoCo quantity each row is compared with
(J̇·v: MuJoCo's own acceleration recursion, ``cacc`` after ``mj_rnePostConstraint`` at qacc = 0).

Run: /work/main/.venv/bin/pytest tests/python -q
"""
from __future__ import annotations

import mujoco
import numpy as np
import pytest

import cassie_control
from cassie_control import crosscheck

N_STATES = 200
SEED = 20261213
#: Relative tolerance of every row: the measured worst (1.8e-14) × ~50. The crosscheck's own
#: pass/fail tolerance (1e-9) stays the CLI's.
REL_TOL = 1e-12


@pytest.fixture(scope="module")
def mj():
    return crosscheck.load_mujoco()


@pytest.fixture(scope="module")
def report(mj):
    return crosscheck.run(N_STATES, SEED, mj=mj)


def test_report_covers_every_quantity_on_all_states(report):
    assert report.n_states == N_STATES
    assert list(report.stats) == list(crosscheck.QUANTITIES)
    for name, stat in report.stats.items():
        expected = 1 if name == "total mass" else N_STATES
        assert stat.count >= expected, f"{name}: only {stat.count} comparisons"


@pytest.mark.parametrize("name", crosscheck.QUANTITIES)
def test_quantity_matches_mujoco(report, name):
    stat = report.stats[name]
    # The MuJoCo side must be non-trivial, or a zero-vs-zero comparison would pass vacuously.
    assert stat.max_ref > 1e-3, f"{name}: MuJoCo reference is ~0 ({stat.max_ref})"
    assert stat.passed, (f"{name}: max rel err {stat.max_rel:.3e} > {stat.tol:.0e} "
                         f"(max abs {stat.max_abs:.3e}, worst at {stat.worst})")
    # What is measured, with margin: the worst row is J̇·v at 1.8e-14 (2026-12-17, `python -m
    # cassie_control crosscheck --states 200 --seed 20261213`), the others 0 to 4e-15.
    assert stat.max_rel <= REL_TOL, (f"{name}: max rel err {stat.max_rel:.3e} > {REL_TOL:.0e} "
                                     f"(max abs {stat.max_abs:.3e}, worst at {stat.worst})")


def test_random_states_follow_the_spec(mj):
    m, _ = mj
    hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    assert len(hinges) == 16
    states = list(crosscheck.random_states(m, 300, SEED))
    qs = np.array([q for q, _, _ in states])
    vs = np.array([v for _, v, _ in states])
    assert qs.shape == (300, 23) and vs.shape == (300, 22)
    assert np.all(np.abs(qs[:, :3]) <= 2.0)
    np.testing.assert_allclose(np.linalg.norm(qs[:, 3:7], axis=1), 1.0, atol=1e-14)
    for j in hinges:
        col = qs[:, m.jnt_qposadr[j]]
        lo, hi = m.jnt_range[j]
        assert np.all((col >= lo) & (col <= hi)), mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        assert col.max() - col.min() > 0.8 * (hi - lo)  # really spread over the range
    assert np.all(np.abs(vs) <= 2.0) and vs.std() > 0.5
    assert np.any(qs[:, 3] < 0)  # whole quaternion sphere, not only w > 0
    # Reproducible from the seed, different for another seed.
    again = list(crosscheck.random_states(m, 3, SEED))
    other = list(crosscheck.random_states(m, 3, SEED + 1))
    for (q1, v1, a1), (q2, v2, a2), (q3, _, _) in zip(states[:3], again, other):
        np.testing.assert_array_equal(q1, q2)
        np.testing.assert_array_equal(v1, v2)
        np.testing.assert_array_equal(a1, a2)
        assert not np.array_equal(q1, q3)


def test_stat_flags_an_error_above_tolerance():
    s = crosscheck.Stat("x")
    s.add(np.array([1.0, 2.0]), np.array([1.0, 2.0]), "exact")
    assert s.passed
    s.add(np.array([5.0, 1.0 + 2e-8]), np.array([5.0, 1.0]), "off")  # 2e-8 / scale 5 = 4e-9
    assert not s.passed and s.worst == "off"
    assert s.max_abs == pytest.approx(2e-8, rel=1e-6) and s.max_rel == pytest.approx(4e-9, rel=1e-6)
    nan = crosscheck.Stat("nan")
    nan.add(np.array([np.nan]), np.array([0.0]))
    assert not nan.passed
    assert not crosscheck.Stat("empty").passed  # nothing compared is not a pass


def test_crosscheck_catches_a_wrong_model(tmp_path, mj):
    """A 1 g heavier pelvis must fail the inertial rows and leave the kinematic rows passing."""
    text = cassie_control.model_path("urdf").read_text()
    assert text.count('<mass value="10.33"/>') == 1
    bad = tmp_path / "heavy_pelvis.urdf"
    bad.write_text(text.replace('<mass value="10.33"/>', '<mass value="10.331"/>'))
    rep = crosscheck.run(3, SEED, dyn=cassie_control.Dynamics(str(bad)), mj=mj)
    for name in ("total mass", "mass matrix M(q)", "bias h(q,v)", "gravity g(q)", "centre of mass",
                 "inverse dynamics M a + h"):
        assert not rep.stats[name].passed, name
    for name in ("body position", "body rotation", "point Jacobian (mj_jac)", "rod Jacobian (ten_J)",
                 "point Jdot*v (cacc)", "rod Jdot*v", "passive (springs+dampers)"):
        assert rep.stats[name].passed, name
    assert not rep.passed


def _cli(*args):
    import subprocess
    import sys

    return subprocess.run([sys.executable, "-m", "cassie_control", *args], capture_output=True, text=True,
                          timeout=300)


def test_cli_crosscheck_passes_and_prints_the_table():
    r = _cli("crosscheck", "--states", "3", "--seed", "1")
    assert r.returncode == 0, r.stdout + r.stderr
    assert "3 random states, seed 1" in r.stdout and "overall: PASS" in r.stdout
    for name in crosscheck.QUANTITIES:
        assert name in r.stdout


def test_cli_crosscheck_exits_non_zero_on_a_wrong_model(tmp_path):
    text = cassie_control.model_path("urdf").read_text()
    bad = tmp_path / "heavy_pelvis.urdf"
    bad.write_text(text.replace('<mass value="10.33"/>', '<mass value="10.331"/>'))
    r = _cli("crosscheck", "--states", "2", "--urdf", str(bad))
    assert r.returncode == 1, r.stdout + r.stderr
    assert "FAIL" in r.stdout and "overall: FAIL" in r.stdout
    r = _cli("crosscheck", "--states", "0")
    assert r.returncode == 2
    r = _cli("no_such_command")
    assert r.returncode == 2 and "invalid choice" in r.stderr
