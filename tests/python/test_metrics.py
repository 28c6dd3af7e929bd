"""The trial metrics (cassie_control.metrics) on synthetic arrays with known answers."""

import numpy as np
import pytest

from cassie_control import metrics as M

DT = 1e-3


def _t(n):
    return np.arange(n) * DT


def test_touchdowns_need_30_ms_off():
    t = _t(200)
    c = np.ones((200, 2), bool)
    c[50:70, 0] = False  # 20 ms off: not a touchdown
    c[100:130, 0] = False  # 30 ms off: touchdown at 0.130
    c[:40, 1] = False  # starts off the floor for 40 ms: touchdown at 0.040
    left, right = M.touchdowns(t, c)
    assert left == [pytest.approx(0.130)]
    assert right == [pytest.approx(0.040)]


def test_near_mask_is_the_closed_window_around_touchdowns_after_warmup():
    t = _t(1000)
    mask = M.near_mask(t, [0.1, 0.5], window=0.05, warmup=0.2)
    # 0.1 is before the warm-up; 0.45..0.55 inclusive = 101 ticks.
    assert mask.sum() == 101
    assert mask[450] and mask[550] and not mask[449] and not mask[551] and not mask[100]


def test_torque_change_is_the_largest_motor_step_per_tick():
    u = np.zeros((5, 3))
    u[2] = [1.0, -4.0, 0.5]
    u[3] = [1.0, -4.0, 2.5]
    du = M.torque_change(u)
    assert np.isnan(du[0])
    assert du[1:].tolist() == [0.0, 4.0, 2.0, 4.0]


def test_longest_run_and_at_limit():
    assert M.longest_run(np.array([0, 1, 1, 0, 1, 1, 1, 0], bool)) == 3
    assert M.longest_run(np.zeros(4, bool)) == 0
    u = np.array([[10.0, -5.0], [9.995, -4.0], [9.0, -5.0]])
    lim = M.at_limit(u, [10.0, 5.0])
    # 9.995 is within the 0.1 % tolerance of 10; -5 is at its limit by magnitude.
    assert lim.tolist() == [[True, True], [True, False], [False, True]]
    # A per-tick limit (torque-speed curve): 0 means saturated.
    lim_t = M.at_limit(np.zeros((2, 2)), np.array([[1.0, 0.0], [1.0, 1.0]]))
    assert lim_t.tolist() == [[False, True], [False, False]]
    with pytest.raises(ValueError, match="non-negative"):
        M.at_limit(u, [10.0, -1.0])


def test_effort_metrics_known_answers():
    n = 3000
    t = _t(n)
    u = np.zeros((n, 2))
    # A ramp of 0.1 N·m per tick everywhere (|Δu| = 0.1), with a 5 N·m step at 2.5 s.
    u[:, 0] = 0.1 * np.arange(n)
    u[2500:, 1] = 5.0
    limits = np.array([1e9, 5.0])  # motor 1 sits at its limit from 2.5 s: 500 ticks in a row
    e = M.effort_metrics(t, u, limits, tds=[1.0, 2.5], window=0.05, warmup=2.0, motor_names=["a", "b"])
    assert e["impact_ticks"] == 101  # only the touchdown at 2.5 s is after the warm-up
    assert e["du_impact_max"] == pytest.approx(5.0)
    assert e["du_all_max"] == pytest.approx(5.0)
    # 101 near-impact ticks, one of them 5: the p99 interpolates between 0.1 and 5.
    x = np.full(101, 0.1)
    x[50] = 5.0
    assert e["du_impact_p99"] == pytest.approx(np.percentile(x, 99))
    assert e["du_all_p99"] == pytest.approx(0.1)
    assert e["limit_run_max_motor"] == {"a": 0, "b": 500}
    assert e["limit_run_max"] == 500 and e["limit_run_max_name"] == "b"
    assert e["limit_fraction"] == pytest.approx(500 / (2 * n))
    # Limits judged on the delivered torque when given (e.g. a delay line that starts at zero).
    e2 = M.effort_metrics(t, u, limits, [2.5], 0.05, 2.0, ["a", "b"], u_applied=np.zeros((n, 2)))
    assert e2["limit_run_max"] == 0 and e2["du_impact_max"] == pytest.approx(5.0)
    # The 5 N·m step at a gait-mode switch (tick 2500): left out of the "noswitch" figures, with the
    # tick after it; a step 20 ticks later, not at a switch, stays in.
    mode = np.zeros(n, int)
    mode[2500:] = 1
    u3 = u.copy()
    u3[2520:, 1] += 3.0
    e3 = M.effort_metrics(t, u3, limits, [2.5], 0.05, 2.0, ["a", "b"], mode=mode)
    assert e3["du_impact_max"] == pytest.approx(5.0)
    assert e3["du_impact_noswitch_max"] == pytest.approx(3.0)
    y = np.full(99, 0.1)
    y[69] = 3.0
    assert e3["du_impact_noswitch_p99"] == pytest.approx(np.percentile(y, 99))
    assert "du_impact_noswitch_p99" not in e


def test_velocity_error_near_impacts():
    n = 3000
    t = _t(n)
    v = np.zeros((n, 3))
    v_est = np.zeros((n, 3))
    v_est[:, 0] = 0.01  # 1 cm/s everywhere
    v_est[2510, :] = [0.3, 0.4, 0.0]  # a 0.5 m/s spike 10 ms after the touchdown at 2.5 s
    v_est[2700, 0] = 1.0  # a spike outside the window
    e = M.velocity_error_metrics(t, v, v_est, tds=[2.5, 1.0], window=0.05, warmup=2.0)
    assert e["vel_err_impact_max"] == pytest.approx(0.5)
    after = np.full(1000, 0.01)
    after[510] = 0.5
    after[700] = 1.0
    assert e["vel_err_rms"] == pytest.approx(np.sqrt(np.mean(after ** 2)))


def test_feedback_peaks_and_touchdown_offsets():
    n = 3000
    t = _t(n)
    mode = np.full(n, 1)
    mode[2400:2700] = 0  # LS entered at 2.4 s (predicted left touchdown)
    contact = np.zeros((n, 2), bool)
    contact[2420:2700, 0] = True  # actual left touchdown 20 ms late
    series = np.zeros(n)
    series[2430] = 7.0
    fb = {"foot": series, "foot_raw": 2 * series, "pelvis": series, "pelvis_raw": series}
    out = M.touchdown_metrics(t, mode, contact, fb, warmup=2.0, window=0.05)
    assert out["touchdowns_predicted"] == 1 and out["touchdowns_actual"] == 1
    assert out["td_offset_mean"] == pytest.approx(0.020)
    assert out["peak_foot_act"] == pytest.approx(7.0) and out["peak_foot_raw_act"] == pytest.approx(14.0)
    assert out["peak_foot_pred"] == pytest.approx(7.0)  # 2.43 is within ±50 ms of 2.40


def test_rate_metrics_known_answers():
    q = np.zeros((100, 3))
    q[10, 1] = -17.0  # over the bound, the peak (sign ignored)
    q[20:25, 2] = 16.5  # five more ticks over
    q[30, 0] = 16.0  # at the bound: not over
    r = M.rate_metrics(q, ["a", "b", "c"])
    assert r == {"peak_joint_rate": 17.0, "peak_joint_rate_name": "b", "rate_over_ticks": 6}
    assert M.rate_metrics(q, ["a", "b", "c"], bound=16.9)["rate_over_ticks"] == 1
    q[50, 0] = np.nan  # a non-finite rate is the worst case, never hidden
    r = M.rate_metrics(q, ["a", "b", "c"])
    assert r["peak_joint_rate"] == np.inf and r["peak_joint_rate_name"] == "a" and r["rate_over_ticks"] == 7
    assert M.rate_metrics(np.zeros((0, 3)))["peak_joint_rate"] == 0.0
    with pytest.raises(ValueError, match="2 motor names for 3 columns"):
        M.rate_metrics(q, ["a", "b"])
    with pytest.raises(ValueError, match="ticks, motors"):
        M.rate_metrics(np.zeros(5))
