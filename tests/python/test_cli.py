"""``python -m cassie_control``: bad input is one ``error:`` line naming what is wrong, exit 2, no
traceback (``--debug`` gives it); and ``plot`` on a log.

Run: .venv/bin/pytest tests/python/test_cli.py -q
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def cli(*args: str, cwd: Path | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "cassie_control", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=300)


def assert_bad_input(p: subprocess.CompletedProcess, *names: str) -> str:
    """Exit 2, stderr exactly one line ``error: ...`` containing each of ``names``, no traceback."""
    lines = p.stderr.strip().splitlines()
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert len(lines) == 1 and lines[0].startswith("error: "), p.stderr
    assert "Traceback" not in p.stderr
    for n in names:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def test_invalid_settings_file(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[gait]\nstance_duration = -0.25\n")
    line = assert_bad_input(cli("run", "--duration", "0.1", "--settings", str(bad)), "--settings", str(bad))
    assert "stance_duration" in line or "gait" in line


def test_settings_file_that_does_not_parse(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[gait\nstance = ")
    assert_bad_input(cli("run", "--duration", "0.1", "--settings", str(bad)), "--settings", str(bad))


def test_missing_settings_file(tmp_path):
    assert_bad_input(cli("run", "--settings", str(tmp_path / "nope.toml")), "nope.toml")


def test_missing_model_file(tmp_path):
    assert_bad_input(cli("run", "--duration", "0.1", "--model", str(tmp_path / "nope.xml")), "--model", "nope.xml")


def test_model_that_mujoco_rejects(tmp_path):
    bad = tmp_path / "bad.xml"
    bad.write_text("<mujoco><worldbody><geom type='sphere'/></worldbody>")  # not closed
    assert_bad_input(cli("run", "--duration", "0.1", "--model", str(bad)), "--model", "bad.xml")


def test_model_without_our_joints(tmp_path):
    m = tmp_path / "ball.xml"
    m.write_text("<mujoco><worldbody><body><freejoint/><geom type='sphere' size='0.1'/></body></worldbody></mujoco>")
    assert_bad_input(cli("run", "--duration", "0.1", "--model", str(m)), "--model", "hip_roll_left")


def test_bad_joint_map_toml(tmp_path):
    jm = tmp_path / "map.toml"
    jm.write_text("hip_roll_left = \n")
    assert_bad_input(cli("run", "--duration", "0.1", "--model", str(ROOT / "models/cassie/cassie.xml"),
                         "--joint-map", str(jm)), "--joint-map", "map.toml", "TOML")


def test_joint_map_that_is_not_a_table_of_names(tmp_path):
    jm = tmp_path / "map.toml"
    jm.write_text("hip_roll_left = 3\n")
    assert_bad_input(cli("run", "--model", str(ROOT / "models/cassie/cassie.xml"), "--joint-map", str(jm)),
                     "--joint-map", "table of names")


@pytest.mark.parametrize("option,value,what", [
    ("--duration", "-1", "--duration"), ("--duration", "0", "--duration"), ("--duration", "nan", "--duration"),
    ("--speed", "nan", "--speed"), ("--speed", "inf", "--speed"), ("--yaw-rate", "abc", "--yaw-rate"),
    ("--warmup", "-2", "--warmup"), ("--live", "70000", "--live"),
])
def test_bad_option_values(option, value, what):
    assert_bad_input(cli("run", option, value), what, value)


def test_unknown_option_and_command():
    assert_bad_input(cli("run", "--sped", "1"), "--sped")
    assert_bad_input(cli("fly"), "fly")


def test_debug_gives_the_traceback(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[gait\n")
    p = cli("--debug", "run", "--settings", str(bad))
    assert p.returncode != 0 and "Traceback" in p.stderr


def test_plot_of_a_log_without_ticks(tmp_path):
    from mcap.writer import Writer
    path = tmp_path / "other.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        w.start()
        s = w.register_schema("x", "jsonschema", b"{}")
        c = w.register_channel("/other", "json", s)
        w.add_message(c, log_time=0, publish_time=0, data=b"{}")
        w.finish()
    assert_bad_input(cli("plot", str(path)), "/controller/tick", "/other")
    assert_bad_input(cli("plot", str(tmp_path / "none.mcap")), "none.mcap")
    (tmp_path / "junk.mcap").write_bytes(b"not an mcap file at all")
    assert_bad_input(cli("plot", str(tmp_path / "junk.mcap")), "junk.mcap")
