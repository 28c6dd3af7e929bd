"""The OSC's QP, re-solved by independent solvers on the exact data the Rust solver saw.

``cassie_control._native.osc_problem_data(seed, friction)`` runs one ``Osc::update`` per contact
mode (flight, left, right, double) on a perturbed standing state and returns the data Clarabel
saw (½yᵀPy + qᵀy, A y + s = b, s ∈ cones, in the solver's shifted variable y = x − x̄) and its
solution. Linear-pyramid problems are re-solved with OSQP (l ≤ Ax ≤ u: Clarabel's
A y + s = b, s ≥ 0 is −∞ ≤ A y ≤ b); cone problems, which OSQP cannot express, with Clarabel's
Python package. Each is solved twice: in y as the solver saw it, and un-shifted in x
(q_x = q − P x̄, b_x = b + A x̄), so the shift itself is checked too.

Run: /work/main/.venv/bin/pytest tests/python/test_osc_solvers.py -q
"""
from __future__ import annotations

import numpy as np
import pytest
import scipy.sparse as sp

from cassie_control import _native

SEEDS = range(24)
TOL = 3e-5  # agreement relative to max |x| (at least 1); 1.7e-5 seen on a flat double-stance optimum (cost equal to 3e-9)


def _matrices(prob):
    n = prob["nx"]
    p_upper = sp.csc_matrix((prob["P_data"], prob["P_indices"], prob["P_indptr"]), shape=(n, n))
    a = sp.csc_matrix((prob["A_data"], prob["A_indices"], prob["A_indptr"]), shape=tuple(prob["A_shape"]))
    return p_upper, a


def _unshifted(prob):
    """The same problem in x = y + x̄: q_x = q − P x̄, b_x = b + A x̄."""
    p_upper, a = _matrices(prob)
    p_full = p_upper + sp.triu(p_upper, 1).T
    xbar = prob["shift"]
    return prob["q"] - p_full @ xbar, prob["b"] + a @ xbar


def solve_osqp(p_upper, q, a, b):
    import osqp

    solver = osqp.OSQP()
    solver.setup(P=sp.csc_matrix(p_upper), q=q, A=sp.csc_matrix(a), l=np.full(len(b), -np.inf), u=b,
                 eps_abs=1e-9, eps_rel=1e-9, polishing=True, max_iter=200000, verbose=False)
    res = solver.solve()
    # OSQP (first order) reports "solved inaccurate", or runs out of iterations, on some stance
    # problems' stiff P (eigenvalues 1e-4 … 1e6) even at 1e-9; its best iterate is still a
    # referee for "no better point exists" (see the tests).
    assert res.info.status in ("solved", "solved inaccurate", "maximum iterations reached"), res.info.status
    return res.x


def solve_clarabel(p_upper, q, a, b, cones):
    import clarabel

    kinds = {"zero": clarabel.ZeroConeT, "nonnegative": clarabel.NonnegativeConeT,
             "second_order": clarabel.SecondOrderConeT}
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    settings.max_iter = 400
    solver = clarabel.DefaultSolver(sp.csc_matrix(p_upper), q, sp.csc_matrix(a), b,
                                    [kinds[k](n) for k, n in cones], settings)
    sol = solver.solve()
    assert str(sol.status) in ("Solved", "AlmostSolved"), sol.status
    return np.array(sol.x)


def solve_clarabel_tight(p_upper, q, a, b, cones):
    """Python Clarabel with its own equilibration off and a static regulariser of 1e-12: a
    different path to the same optimum, for the points where the defaults stop short."""
    import clarabel

    kinds = {"zero": clarabel.ZeroConeT, "nonnegative": clarabel.NonnegativeConeT,
             "second_order": clarabel.SecondOrderConeT}
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-12
    settings.tol_ktratio = 1e-10
    settings.max_iter = 400
    settings.equilibrate_enable = False
    settings.static_regularization_constant = 1e-12
    solver = clarabel.DefaultSolver(sp.csc_matrix(p_upper), q, sp.csc_matrix(a), b,
                                    [kinds[k](n) for k, n in cones], settings)
    sol = solver.solve()
    assert str(sol.status) in ("Solved", "AlmostSolved"), sol.status
    return np.array(sol.x)


def _rel(a, b):
    return np.max(np.abs(a - b)) / max(1.0, np.max(np.abs(b)))


# The cone problems are exported at tol 1e-9 instead of the shipped 1e-7: at 1e-7 the worst
# double-stance cone solutions agree to only 1.9e-5 (points on the cone's surface converge more
# slowly, and Python Clarabel itself ends some at AlmostSolved); at 1e-9 they agree to 3e-6.
# The pyramid problems agree to 1.8e-6 at the shipped tolerance.
CASES = {"pyramid": None, "cone": 1e-9}


@pytest.fixture(scope="module", params=list(CASES))
def problems(request):
    friction = request.param
    return friction, [p for seed in SEEDS for p in _native.osc_problem_data(seed, friction, CASES[friction])]


def test_every_mode_is_exported_and_solved(problems):
    friction, probs = problems
    assert len(probs) == 4 * len(SEEDS)
    assert {p["stance"] for p in probs} == {"flight", "left", "right", "double"}
    for p in probs:
        # At the shipped tolerance every solve must be Solved; the cone's tightened 1e-9 may end
        # at AlmostSolved (Clarabel's reduced tolerances), which the controller also uses.
        ok = ("Solved",) if CASES[friction] is None else ("Solved", "AlmostSolved")
        assert p["status"] in ok, (p["stance"], p["status"])
        assert p["nx"] == {"flight": 10, "left": 16, "right": 16, "double": 22}[p["stance"]]
        np.testing.assert_allclose(p["x"], p["y"] + p["shift"], rtol=0, atol=1e-9)
        kinds = {k for k, _ in p["cones"]}
        assert ("second_order" in kinds) == (friction == "cone" and p["stance"] != "flight")
        # The solution is not trivially zero.
        assert np.max(np.abs(p["x"][:10])) > 1.0


def _cost(p_upper, q, x):
    p_full = p_upper + sp.triu(p_upper, 1).T
    return 0.5 * x @ (p_full @ x) + q @ x


def test_independent_solver_agrees(problems):
    """On the exact data (shifted form), the optimum agrees to TOL relative to max(1, max |x|).

    Where an independent solver disagrees by more than TOL, its point must cost more than ours
    (it stopped short: OSQP on the stiffest stance problems, Python Clarabel on a few double-stance
    cone points), and a second independent solver must agree with ours to TOL; at most 3 of the
    96 problems per friction model may need that second opinion."""
    friction, probs = problems
    worst, second_opinions = 0.0, []
    for p in probs:
        p_upper, a = _matrices(p)
        if friction == "pyramid":
            y = solve_osqp(p_upper, p["q"], a, p["b"])
        else:
            y = solve_clarabel(p_upper, p["q"], a, p["b"], p["cones"])
        scale = max(1.0, np.max(np.abs(p["x"])))
        err = np.max(np.abs(y - p["y"])) / scale
        if err > TOL:
            ours, theirs = _cost(p_upper, p["q"], p["y"]), _cost(p_upper, p["q"], y)
            # Within the solvers' tolerances (gap 1e-7): 3.3e-9 relative was seen in double stance.
            assert theirs >= ours - 1e-8 * max(1.0, abs(theirs)), (p["stance"], "an independent point costs less", ours, theirs)
            if friction == "pyramid":
                y2 = solve_clarabel(p_upper, p["q"], a, p["b"], p["cones"])
            else:
                y2 = solve_clarabel_tight(p_upper, p["q"], a, p["b"], p["cones"])
            err2 = np.max(np.abs(y2 - p["y"])) / scale
            second_opinions.append((p["stance"], err, err2))
            assert err2 < TOL, (p["stance"], err, err2)
            err = err2
        if err > worst:
            print(f"{friction} {p['stance']}: {err:.2e} (scale {scale:.1f})")
        worst = max(worst, err)
    print(f"{friction}: worst relative disagreement {worst:.2e} over {len(probs)} problems; second opinions {second_opinions}")
    assert worst < TOL
    assert len(second_opinions) <= 3, second_opinions


def test_unshifted_problem_has_the_same_optimum(problems):
    """In x = y + x̄ (q_x = q − P x̄, b_x = b + A x̄) our x is feasible and no independent solution
    beats it. (Agreement of the points themselves is poor here: this unshifted form is the
    ill-conditioned one the shift exists to avoid; see crates/osc/src/qp.rs.)"""
    friction, probs = problems
    for p in probs:
        p_upper, a = _matrices(p)
        q_x, b_x = _unshifted(p)
        if friction == "pyramid":
            x = solve_osqp(p_upper, q_x, a, b_x)
        else:
            x = solve_clarabel(p_upper, q_x, a, b_x, p["cones"])
        ours = _cost(p_upper, q_x, p["x"])
        theirs = _cost(p_upper, q_x, x)
        scale = max(1.0, abs(theirs))
        assert ours <= theirs + 1e-7 * scale, (p["stance"], ours, theirs)
        slack = b_x - a @ p["x"]
        n_nonneg = sum(n for k, n in p["cones"] if k == "nonnegative")  # the first rows
        assert np.min(slack[:n_nonneg]) > -1e-6 * max(1.0, np.max(np.abs(p["x"])))


def test_constraint_screening_returns_the_same_optimum(problems):
    """With the OSC's constraint screening on (the shipped setting), every mode's answer equals
    the full problem's independent optimum: the unconstrained minimiser when it is feasible, else
    the problem without the input box, else the full one."""
    friction, probs = problems
    screened = [p for seed in SEEDS for p in _native.osc_problem_data(seed, friction, CASES[friction], screen_constraints=True)]
    assert [p["stance"] for p in screened] == [p["stance"] for p in probs]
    paths = {}
    for full, scr in zip(probs, screened):
        assert all(p["path"] == "full" for p in (full,))
        paths[scr["path"]] = paths.get(scr["path"], 0) + 1
        scale = max(1.0, np.max(np.abs(full["x"])))
        assert np.max(np.abs(scr["x"] - full["x"])) / scale < TOL, (scr["stance"], scr["path"])
        if scr["path"] == "unconstrained":
            assert scr["iterations"] == 0
            np.testing.assert_array_equal(scr["x"], scr["shift"])
    print(f"{friction}: screening paths {paths}")
    assert paths.get("unconstrained", 0) > 0


def test_check_can_fail():
    """A perturbed cost (q moved by 1 % of P's diagonal times the solution's scale) moves the
    independent optimum far beyond TOL, so the agreement above is not vacuous."""
    probs = _native.osc_problem_data(3, "pyramid")
    for p in probs:
        p_upper, a = _matrices(p)
        scale = max(1.0, np.max(np.abs(p["x"])))
        q = p["q"].copy()
        q[0] += 0.01 * p_upper[0, 0] * scale
        y = solve_osqp(p_upper, q, a, p["b"])
        assert np.max(np.abs(y - p["y"])) / scale > 100 * TOL, p["stance"]
