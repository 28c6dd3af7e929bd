"""cassie_control.logs: MCAP logs → numpy, on files written here by the Python mcap writer.

Loads logs.py by path, so it needs neither the Rust build nor the extension module.
Run: /work/main/.venv/bin/pytest tests/python/test_logs.py -q
"""
from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

ROOT = Path(__file__).resolve().parents[2]
_spec = importlib.util.spec_from_file_location(
    "cassie_control_logs", ROOT / "crates/pyo3-bindings/python/cassie_control/logs.py")
logs = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(logs)

TICK_SCHEMA = {"type": "object", "properties": {
    "tick": {"type": "integer"}, "mode": {"type": "integer"}, "alpha": {"type": "number"},
    "q": {"type": "array", "items": {"type": "number"}},
    "feet": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}},
    "gains": {"type": "object", "properties": {"kp": {"type": "number"}}}}}
SETTINGS_SCHEMA = {"type": "object", "properties": {"version": {"type": "integer"}}}
N = 300


def tick(k: int) -> dict:
    return {"tick": k, "mode": k % 4, "alpha": None if k == 7 else math.sin(0.01 * k),
            "q": [k + 0.125 * i for i in range(5)],
            "feet": [[f, 0.5 * k, -0.9] for f in range(4)],
            "gains": {"kp": 65.0}}


def write_log(path: Path, n: int = N, chunk_size: int = 4096) -> None:
    with open(path, "wb") as f:
        w = Writer(f, chunk_size=chunk_size)
        w.start()
        s_tick = w.register_schema("cassie.Tick", "jsonschema", json.dumps(TICK_SCHEMA).encode())
        s_set = w.register_schema("cassie.Settings", "jsonschema", json.dumps(SETTINGS_SCHEMA).encode())
        c_tick = w.register_channel("/controller/tick", "json", s_tick)
        c_set = w.register_channel("/controller/settings", "json", s_set)
        w.add_message(c_set, log_time=0, publish_time=0, sequence=0,
                      data=json.dumps({"version": 3}).encode())
        for k in range(n):
            t = 1_000_000 * k + 5  # ns
            w.add_message(c_tick, log_time=t, publish_time=t, sequence=k,
                          data=json.dumps(tick(k)).encode())
        w.finish()


@pytest.fixture
def log_file(tmp_path: Path) -> Path:
    path = tmp_path / "run.mcap"
    write_log(path)
    return path


def test_topics(log_file: Path) -> None:
    assert logs.topics(log_file) == ["/controller/tick", "/controller/settings"]


def test_values_round_trip(log_file: Path) -> None:
    data = logs.read(log_file)
    assert set(data) == {"/controller/tick", "/controller/settings"}
    t = data["/controller/tick"]
    np.testing.assert_array_equal(t["tick"], np.arange(N))
    assert t["tick"].dtype.kind == "i"
    np.testing.assert_array_equal(t["mode"], np.arange(N) % 4)
    assert t["q"].shape == (N, 5)
    np.testing.assert_array_equal(t["q"], np.arange(N)[:, None] + 0.125 * np.arange(5)[None, :])
    assert t["feet"].shape == (N, 4, 3)
    np.testing.assert_array_equal(t["feet"][:, :, 1], np.repeat(0.5 * np.arange(N)[:, None], 4, axis=1))
    # JSON null (the logger's NaN) → NaN; the rest exact.
    assert t["alpha"].dtype == np.float64 and np.isnan(t["alpha"][7])
    ok = np.arange(N) != 7
    np.testing.assert_array_equal(t["alpha"][ok], np.sin(0.01 * np.arange(N))[ok])
    np.testing.assert_array_equal(t["gains.kp"], np.full(N, 65.0))
    np.testing.assert_array_equal(t["log_time_ns"], 1_000_000 * np.arange(N) + 5)
    np.testing.assert_allclose(t["log_time"], 1e-3 * np.arange(N) + 5e-9, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(t["sequence"], np.arange(N))
    s = data["/controller/settings"]
    np.testing.assert_array_equal(s["version"], [3])
    np.testing.assert_array_equal(s["log_time"], [0.0])


def test_topic_filter(log_file: Path) -> None:
    data = logs.read(log_file, topics=["/controller/settings"])
    assert list(data) == ["/controller/settings"]


def test_cut_file_reads_its_prefix(tmp_path: Path) -> None:
    """A file cut mid-record (a killed logger) reads up to its last complete chunk."""
    full = tmp_path / "full.mcap"
    write_log(full, chunk_size=2048)
    raw = full.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[: len(raw) // 2])
    t = logs.read(cut)["/controller/tick"]
    n = len(t["tick"])
    assert 0 < n < N
    np.testing.assert_array_equal(t["tick"], np.arange(n))  # a contiguous prefix
    assert t["q"].shape == (n, 5)
    with pytest.raises(logs.LogReadError):
        logs.read(cut, strict=True)
    assert logs.topics(cut) == ["/controller/tick", "/controller/settings"]
