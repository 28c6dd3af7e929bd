"""End-to-end: Cassie runs in MuJoCo under the Rust controller (issue 4's acceptance, shortened)."""

from __future__ import annotations

import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from cassie_control import logs, model_path
from cassie_control.realism import Realism
from cassie_control.sim import FALL_HEIGHT, simulate

# Realism.ideal(): the shipped gait falls under the hardware-like default (issue 13, notes/realism.md)
IDEAL = Realism.ideal()


@pytest.fixture(scope="module")
def run_1ms(tmp_path_factory):
    path = tmp_path_factory.mktemp("run") / "run.mcap"
    return simulate(duration=8.0, speed=1.0, log=path, realism=IDEAL), path


def test_runs_at_one_meter_per_second_with_flight_every_stride(run_1ms):
    r, _ = run_1ms
    assert not r.fell, r
    assert r.strides >= 6
    assert r.strides_with_flight == r.strides, r  # both feet off the ground ≥ 50 ms in every stride
    assert abs(r.mean_speed - 1.0) <= 0.15, r
    assert r.qp_failures == 0


def test_the_end_of_the_speed_ramp_keeps_joint_rates_far_from_the_trip(run_1ms):
    # The 1 m/s command ramps until 2.0 s. With the speed integral unbounded during the ramp, the
    # overshoot at its end spun the stance toe up to 12.8 rad/s at push-off (20.2 on the binary
    # after a simulator stall: the 20 rad/s velocity trip). Bounded, the toe stays below 7 rad/s.
    _, path = run_1ms
    tick = logs.read(path)["/controller/tick"]
    after = tick["t"] > 1.5
    v = np.abs(tick["v"][after][:, 6:22])
    toe = v[:, [7, 15]].max()
    measured = np.delete(v, [6, 14], axis=1).max()  # all but the heel springs (not measured)
    assert toe < 9.0, toe
    assert measured < 15.0, measured


def test_log_has_every_tick_and_is_consistent(run_1ms):
    r, path = run_1ms
    assert r.log_dropped == 0
    tick = logs.read(path)["/controller/tick"]
    t = tick["t"]
    assert len(t) == 8000
    assert np.allclose(np.diff(t), 1e-3)
    assert tick["q"].shape == (8000, 23) and tick["u"].shape == (8000, 10)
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
    r = simulate(duration=4.0, speed=0.5, perturb=push, realism=IDEAL)
    assert r.fell and r.time_to_fall is not None and 1.0 < r.time_to_fall < 4.0, r


def test_cli_prints_metrics_and_writes_log_and_plot(tmp_path):
    log, png = tmp_path / "r.mcap", tmp_path / "r.png"
    out = subprocess.run([sys.executable, "-m", "cassie_control", "run", "--duration", "2.5", "--speed", "0.5", "--realism", "ideal",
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

