"""End-to-end: Cassie runs in MuJoCo under the Rust controller (issue 4's acceptance, shortened), in
the hardware-like simulation (5 ms contact, motor torque–speed limits, 3 ms delay, quantised
encoders), from standing (issue 11)."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from cassie_control import logs, model_path
from cassie_control.metrics import longest_run
from cassie_control.realism import Realism
from cassie_control.sim import FALL_HEIGHT, simulate

IDEAL = Realism.ideal()
#: Joint-rate bound of issue 11: the robot binary trips at 20 rad/s; keep a 20 % margin.
RATE_BOUND = 16.0


@pytest.fixture(scope="module")
def run_1ms(tmp_path_factory):
    # Stands 1 s, shifts its weight 0.3 s, then runs; the 1 m/s command ramps until 3.3 s.
    path = tmp_path_factory.mktemp("run") / "run.mcap"
    return simulate(duration=9.0, speed=1.0, log=path), path


def test_runs_at_one_meter_per_second_with_flight_every_stride(run_1ms):
    r, _ = run_1ms
    assert not r.fell, r
    assert r.strides >= 6
    assert r.strides_with_flight == r.strides, r  # both feet off the ground ≥ 50 ms in every stride
    assert abs(r.mean_speed - 1.0) <= 0.15, r
    assert r.qp_failures == 0


def test_joint_rates_stay_within_the_trip_margin_from_standing_on(run_1ms):
    # Issue 11: every measured joint at or below 16 rad/s, including the start (the old start from
    # the keyframe drove the knee to 18.1 rad/s), and no motor at its torque limit for more than
    # 50 consecutive ticks once standing (the old first stance held the knee at 195 N m for 250).
    _, path = run_1ms
    tick = logs.read(path)["/controller/tick"]
    v = np.abs(tick["v"][:, 6:22])
    measured = np.delete(v, [6, 14], axis=1).max()  # all but the heel springs (not measured)
    assert measured <= RATE_BOUND, measured
    at_limit = np.abs(tick["u"]) >= np.array([90, 60, 90, 195.2, 40] * 2) * 0.999
    longest = max(longest_run(at_limit[:, k]) for k in range(10))
    assert longest <= 50, longest


def test_starts_from_standing_and_logs_each_transition(run_1ms):
    _, path = run_1ms
    tick = logs.read(path)["/controller/tick"]
    act = tick["activity"].astype(int)
    t = tick["t"]
    # Standing (0) until the run request at 1 s, the weight shift (1) for 0.3 s, then running (2).
    assert np.all(act[t < 0.999] == 0) and np.all(tick["mode"][t < 0.999] == 4)
    assert np.all(act[(t > 1.001) & (t < 1.299)] == 1)
    assert np.all(act[t > 1.302] == 2)
    # While standing the pelvis holds its height within 2 cm.
    z = tick["q"][:, 2][t < 0.999]
    assert z.max() - z.min() < 0.02, (z.min(), z.max())
    # The first flights ramp up: the first LF is the sequence's 0.03 s.
    m = tick["mode"].astype(int)
    run = t > 1.3
    lf = np.flatnonzero(run & (m == 1))
    first = lf[: np.argmax(np.diff(lf) > 1) + 1] if np.any(np.diff(lf) > 1) else lf
    assert abs(len(first) * 1e-3 - 0.03) <= 0.0015, len(first)


def test_stop_request_ramps_down_settles_and_stands():
    acts = []

    def hook(t, ctrl, d):
        if abs(t - 5.0) < 5e-4:
            ctrl.request_stand()
        if not acts or acts[-1] != ctrl.activity:
            acts.append(ctrl.activity)

    r = simulate(duration=12.0, speed=0.5, on_tick=hook, stop_on_fall=True)
    assert acts == ["standing", "starting", "running", "stopping", "settling", "standing"], acts
    # It stands on after the stop (about 4 s of standing here): the settling foot is set down so
    # that the feet's midpoint lies under the pelvis, and the standing yaw is held.
    assert not r.fell, r


def test_log_has_every_tick_and_is_consistent(run_1ms):
    r, path = run_1ms
    assert r.log_dropped == 0
    tick = logs.read(path)["/controller/tick"]
    t = tick["t"]
    assert len(t) == 9000
    assert np.allclose(np.diff(t), 1e-3)
    assert tick["q"].shape == (9000, 23) and tick["u"].shape == (9000, 10)
    # Torques within the joint-side limits; α in [0, 1] and nonzero only near nominal touchdowns.
    assert np.all(np.abs(tick["u"]) <= np.array([90, 60, 90, 195.2, 40] * 2) + 1e-9)
    assert 0.0 <= tick["alpha"].min() and tick["alpha"].max() <= 1.0
    # The mode cycles LS → LF → RS → RF.
    m = tick["mode"].astype(int)
    changes = m[1:][m[1:] != m[:-1]]
    assert set(np.diff(changes) % 4) == {1}
    # The projected feedback is the raw one outside the window (α = 0).
    off = tick["alpha"] == 0.0
    raw = tick["objectives.left_foot.feedback_raw"][off]
    proj = tick["objectives.left_foot.feedback_projected"][off]
    assert np.allclose(raw, proj)


def test_fall_is_detected_under_a_large_push():
    def push(m, d, t):
        if 1.0 <= t < 1.3:
            d.xfrc_applied[1, 1] = 600.0  # N, sideways on the pelvis
        else:
            d.xfrc_applied[1, :] = 0.0
    r = simulate(duration=4.0, speed=0.5, perturb=push, stand=0.0)
    assert r.fell and r.time_to_fall is not None and 1.0 < r.time_to_fall < 4.0, r


def test_cli_prints_metrics_and_writes_log_and_plot(tmp_path):
    log, png = tmp_path / "r.mcap", tmp_path / "r.png"
    out = subprocess.run([sys.executable, "-m", "cassie_control", "run", "--duration", "2.5", "--speed", "0.5",
                          "--log", str(log), "--plot", str(png), "--quiet"], capture_output=True, text=True, check=True)
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert set(result) >= {"fell", "time_to_fall", "mean_speed", "speed_error", "flight_fraction", "realtime_factor"}
    assert result["fell"] is False
    assert log.stat().st_size > 0 and png.stat().st_size > 10_000


def test_another_mjcf_through_a_joint_map(tmp_path):
    xml = model_path("mjcf").read_text()
    renamed = xml.replace('name="knee_left"', 'name="L_knee"').replace('joint="knee_left"', 'joint="L_knee"')
    (tmp_path / "cassie.xml").write_text(renamed)
    # The MJCF's relative include paths (none) and assets (none) make a copy loadable as is.
    with pytest.raises(KeyError, match="knee_left"):
        simulate(duration=0.1, model=tmp_path / "cassie.xml")
    r = simulate(duration=1.0, speed=0.0, model=tmp_path / "cassie.xml", joint_map={"knee_left": "L_knee"},
                 realism=IDEAL)
    assert not r.fell



def test_toe_track_rate_feeds_the_levelling_rate_forward():
    """With ``references.toe.track_rate`` the swing toe's desired velocity is the time derivative
    of its levelling target (checked against the target's difference over the ticks), and without
    it the desired velocity is 0."""
    from cassie_control import Controller
    from cassie_control.trials import set_toml

    def swing_toe(track: bool):
        text = set_toml(Controller.default_settings(), "references.toe", "track_rate", "true" if track else "false")
        # On the measured state: the delay compensation's prediction moves the target by v̇·τ
        # terms that the finite difference below would count as error.
        text = set_toml(text, "controller", "delay_compensation", "0.0")
        rows = []

        def on_tick(t, c, d):
            r = c.record()
            o = r["objectives"]["right_toe"]
            if c.activity == "running" and o["active"]:
                rows.append((t, o["values"][0][0], o["values"][3][0]))
        simulate(duration=3.0, speed=1.0, settings=text, on_tick=on_tick)
        return np.array(rows)

    on = swing_toe(True)
    contiguous = np.diff(on[:, 0]) < 1.5e-3
    fd = np.diff(on[:, 1]) / np.diff(on[:, 0])
    mid = 0.5 * (on[1:, 2] + on[:-1, 2])
    err = np.abs(fd - mid)[contiguous]
    assert np.max(np.abs(mid[contiguous])) > 1.0, "the target moves during swing"
    assert np.median(err) < 0.05 * np.median(np.abs(mid[contiguous])) + 0.05, (np.median(err), np.median(np.abs(mid)))
    off = swing_toe(False)
    assert np.all(off[:, 2] == 0.0)
