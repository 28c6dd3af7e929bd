"""The state estimator during running (issue 6): open loop (the controller on the true state, the
estimator fed with the noisy simulated IMU + encoders alongside) and closed loop (the controller
on the estimate). ``cassie_control.estimation.EstimatorObserver`` runs the estimator at 2 kHz.

The 20 s open-loop run takes ~8 s of wall time; the closed loop is 8 s in the suite (the 30 s
experiment is ``benchmarks/estimation.py``, recorded in docs/experiments.md).
Run: .venv/bin/pytest tests/python/test_estimator_running.py -q -s  (prints the numbers)
"""
from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from cassie_control.estimation import EstimatorObserver
from cassie_control.realism import Realism
from cassie_control.sim import simulate

# The hardware-like default (5 ms contact, motor limits, 3 ms delay, quantised encoders): the gait is
# tuned there (issue 11); IDEAL stays for the sanity check of exact sensors.
IDEAL = Realism.ideal()

MAX_VEL_RMS = 0.05     # m/s (issue 6)
MAX_ANGLE_RMS = 0.5    # deg, roll and pitch each
MAX_HEIGHT_RMS = 0.02  # m


def _show(label, r, s):
    keys = ("vel_rms", "vel_max", "roll_rms_deg", "pitch_rms_deg", "height_rms", "yaw_drift_deg", "xy_drift",
            "distance", "contact_agreement")
    print(f"\n{label}: fell {r.fell}, mean speed {r.mean_speed:.3f}; " + ", ".join(f"{k} {s[k]:.4g}" for k in keys))


@pytest.fixture(scope="module")
def open_loop():
    obs = EstimatorObserver(noise=True, seed=0, feed_estimate=False)
    r = simulate(duration=20.0, speed=1.0, observer=obs)
    return r, obs.summary()


def test_open_loop_20s_running_within_targets(open_loop):
    r, s = open_loop
    _show("open loop 20 s", r, s)
    assert not r.fell, r
    assert s["samples"] == 40000 and set(s["statuses"]) <= {"ok", "initialized"}, s["statuses"]
    assert s["vel_rms"] <= MAX_VEL_RMS
    assert s["roll_rms_deg"] <= MAX_ANGLE_RMS and s["pitch_rms_deg"] <= MAX_ANGLE_RMS
    assert s["height_rms"] <= MAX_HEIGHT_RMS
    # Unobservable: reported, loose sanity bounds (about 0.5 % of the distance and 2°/20 s seen).
    assert s["distance"] > 15.0
    assert s["xy_drift"] <= 0.05 * s["distance"]
    assert abs(s["yaw_drift_deg"]) <= 5.0
    # Spring contact detection agrees with MuJoCo's foot contacts most of the time (it flags
    # the deep part of stance only, by design: see estimation.MUJOCO_SETTINGS).
    assert s["contact_agreement"] >= 0.7


def test_closed_loop_runs_on_the_estimate():
    # Errors over the whole run, the 1 s stand included (its contacts come from the double-support
    # latch, `standing_contact_samples`).
    obs = EstimatorObserver(noise=True, seed=1)
    r = simulate(duration=10.0, speed=1.0, observer=obs)
    s = obs.summary()
    _show("closed loop 10 s", r, s)
    assert not r.fell, r
    assert abs(r.mean_speed - 1.0) <= 0.15, r
    assert r.strides_with_flight == r.strides and r.qp_failures == 0, r
    assert s["vel_rms"] <= MAX_VEL_RMS and s["height_rms"] <= MAX_HEIGHT_RMS


def test_standing_on_the_estimate_holds_its_height():
    """Standing 5 s with the controller on the estimate: at half the weight per leg the springs stay
    above the running contact thresholds, and only the double-support latch gives the filter its
    contacts. Without it (`standing_contact_samples = 0`) the height ran 0.8 m off by 5 s."""
    obs = EstimatorObserver(noise=True, seed=1, record=True)
    r = simulate(duration=5.0, speed=0.0, observer=obs, stand=-1.0)
    s = obs.series()
    dz = np.abs(s["q_est"][:, 2] - s["q_true"][:, 2])
    assert not r.fell, r
    assert s["contacts"][s["t"] > 1.0].all(), "both feet are contacts while standing"
    assert dz.max() < 0.03, dz.max()


def test_exact_sensors_give_smaller_errors_than_noisy():
    """Sanity of the harness: without noise and bias the errors drop (they are then the model's:
    foot rolling and slip against a stationary contact point)."""
    obs = EstimatorObserver(noise=False, feed_estimate=False)
    simulate(duration=3.0, speed=1.0, observer=obs, realism=IDEAL)
    s = obs.summary()
    assert s["gyro_bias_true"] == [0.0, 0.0, 0.0]
    assert s["vel_rms"] <= MAX_VEL_RMS and s["roll_rms_deg"] <= 0.3 and s["pitch_rms_deg"] <= 0.3
    assert s["height_rms"] <= 0.01


def test_cli_estimator_flag_prints_the_summary():
    p = subprocess.run([sys.executable, "-m", "cassie_control", "run", "--estimator", "--duration", "1.0", "--quiet"],
                       capture_output=True, text=True, timeout=120)
    assert p.returncode == 0, p.stderr
    line = next(ln for ln in p.stderr.splitlines() if ln.startswith("estimator: "))
    s = json.loads(line[len("estimator: "):])
    # One second of standing, in contact by the double-support latch.
    assert s["samples"] == 2000 and s["vel_rms"] < MAX_VEL_RMS
    assert json.loads(p.stdout.strip().splitlines()[-1])["fell"] is False


class _ContactsAlwaysOn:
    """Passes the true state through and reports both feet in contact on every tick."""

    def start(self, m, d):
        pass

    def observe(self, m, d, t, q, v):
        return q, v

    def sensed_contacts(self):
        return True, True


def _flight_ticks(modes):
    """Lengths (ticks) of the flight modes (1, 3) of a mode sequence, the first and last cut off."""
    runs, n = [], 0
    for a, b in zip(modes, modes[1:]):
        n = n + 1 if a in (1, 3) else 0
        if a in (1, 3) and b != a:
            runs.append(n)
    return runs[1:]


def test_sensed_contacts_of_the_observer_reach_the_controller():
    # A contact reported in flight ends the flight after min_flight (config: 20 ms): with both feet
    # always reported down every flight lasts 20 ticks; with MuJoCo's contacts, once the start's
    # ramp is over, until the foot lands (the schedule's flight is 0.10 s at 1 m/s).
    def flights(observer):
        modes = []
        simulate(duration=6.0, speed=1.0, observer=observer, on_tick=lambda t, c, d: modes.append(c.record()["mode"]),
                 stop_on_fall=False)
        return _flight_ticks(modes)[6:]  # after the start's ramped first flights

    forced = flights(_ContactsAlwaysOn())
    real = flights(None)
    assert len(forced) > 6 and len(real) > 6, (forced, real)
    assert max(forced) <= 21, forced
    assert min(real) > 40, real
    # The estimator observer hands its contacts over only with feed_contacts (as the robot binary).
    assert EstimatorObserver(feed_contacts=False).sensed_contacts() is None
    obs = EstimatorObserver(feed_contacts=True)
    obs.contacts, obs.touchdown = [False, False], [True, False]
    assert obs.sensed_contacts() == (True, False)
