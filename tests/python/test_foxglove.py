"""Cassie in Foxglove from a MuJoCo run: the recorded MCAP's channels (schemas, encodings, one
transform message per tick, frames = the URDF's links, the URDF as a topic and an attachment),
the shipped layout's fields, ``run --live`` over Foxglove's WebSocket protocol (loopback), and
``plot`` with the robot binary's safety events.

Run: .venv/bin/pytest tests/python/test_foxglove.py -q
"""
from __future__ import annotations

import json
import re
import subprocess
import sys
import threading
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
from mcap.reader import make_reader

import cassie_control as cc
from cassie_control import logs, plots, sim

ROOT = Path(__file__).resolve().parents[2]
CHANNELS = {
    "/controller/tick": ("cassie.ControllerTick", "jsonschema", "json"),
    "/tf": ("foxglove.FrameTransforms", "protobuf", "protobuf"),
    "/controller/scene": ("foxglove.SceneUpdate", "protobuf", "protobuf"),
    "/robot_description": ("std_msgs/String", "jsonschema", "json"),
}


def links() -> list[str]:
    return [l.get("name") for l in ET.parse(cc.model_path("urdf")).getroot().findall("link")]


@pytest.fixture(scope="module")
def run_log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("fox") / "run.mcap"
    r = sim.simulate(duration=0.4, speed=1.0, log=path)
    assert not r.fell
    return path


def test_channels_schemas_encodings_and_counts(run_log):
    with open(run_log, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        channels = {c.topic: (summary.schemas[c.schema_id].name, summary.schemas[c.schema_id].encoding, c.message_encoding)
                    for c in summary.channels.values()}
        assert channels == CHANNELS
        by_topic: dict[str, list] = {t: [] for t in CHANNELS}
        for _schema, channel, message in reader.iter_messages():
            by_topic[channel.topic].append(message)
        attachments = list(reader.iter_attachments())
    ticks = [m.log_time for m in by_topic["/controller/tick"]]
    assert len(ticks) == 400
    # One transform message per tick, at the tick's time; a scene every 10 ms.
    assert [m.log_time for m in by_topic["/tf"]] == ticks
    scenes = [m.log_time for m in by_topic["/controller/scene"]]
    gaps = [b - a for a, b in zip(scenes, scenes[1:])]
    assert set(scenes) <= set(ticks) and scenes[0] == ticks[0]
    assert all(10_000_000 - 1_000 <= g <= 11_000_000 for g in gaps), gaps  # (t·1e9 truncated: ±1 ns)
    # Each transform message names every URDF link exactly once as a child frame (protobuf
    # field 3, length-delimited: tag byte 0x1a, length, UTF-8 name) and the root's parent `world`.
    names = links()
    assert len(names) == 19
    for m in by_topic["/tf"][::37]:
        for n in names:
            assert m.data.count(b"\x1a" + bytes([len(n)]) + n.encode()) == 1, n
        assert m.data.count(b"\x12\x05world") == 1  # field 2, parent_frame_id
    urdf = cc.model_path("urdf").read_text()
    assert [json.loads(m.data)["data"] for m in by_topic["/robot_description"]] == [urdf]
    assert [(a.name, a.media_type, a.data.decode()) for a in attachments] == [("cassie.urdf", "application/xml", urdf)]


def layout_fields() -> list[str]:
    layout = json.loads((ROOT / "docs/foxglove-layout.json").read_text())
    paths = [p["value"] for c in layout["configById"].values() for p in c.get("paths", [])]
    assert paths, "the layout has plots"
    return paths


def test_layout_plots_fields_that_exist(run_log):
    tick = logs.read(run_log, topics=["/controller/tick"])["/controller/tick"]
    layout = json.loads((ROOT / "docs/foxglove-layout.json").read_text())
    urdf = layout["configById"]["3D!cassie"]["layers"]["urdf"]
    assert (urdf["sourceType"], urdf["topic"]) == ("topic", "/robot_description")
    for path in layout_fields():
        m = re.fullmatch(r"/controller/tick\.([\w.]+?)(?:\[(\d+)\])?", path)
        assert m, path
        field, index = m.group(1), m.group(2)
        assert field in tick, path
        if index is not None:
            assert int(index) < tick[field].shape[1], path


def test_live_run_serves_every_channel():
    websockets = pytest.importorskip("websockets.sync.client")
    proc = subprocess.Popen([sys.executable, "-m", "cassie_control", "run", "--duration", "8", "--quiet", "--live", "0"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    port: list[int] = []
    ready = threading.Event()

    def watch():
        for line in proc.stderr:
            m = re.search(r"live: ws://127\.0\.0\.1:(\d+)", line)
            if m and not port:
                port.append(int(m.group(1)))
                ready.set()
        ready.set()

    threading.Thread(target=watch, daemon=True).start()
    try:
        assert ready.wait(120) and port, "the run printed no live address"
        opened = time.monotonic()
        got: set[str] = set()
        topics: dict[int, str] = {}
        with websockets.connect(f"ws://127.0.0.1:{port[0]}", subprotocols=["foxglove.sdk.v1"], open_timeout=20) as ws:
            deadline = time.monotonic() + 60
            while got != set(CHANNELS) and time.monotonic() < deadline:
                try:
                    msg = ws.recv(timeout=1.0)
                except TimeoutError:
                    continue
                if isinstance(msg, str):
                    op = json.loads(msg)
                    if op.get("op") == "advertise":
                        subs = []
                        for c in op["channels"]:
                            sub = len(topics) + 1
                            topics[sub] = c["topic"]
                            assert (c["schemaName"], c["encoding"]) == (CHANNELS[c["topic"]][0], CHANNELS[c["topic"]][2])
                            subs.append({"id": sub, "channelId": c["id"]})
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif msg[0] == 1:  # message data: opcode, subscription id (u32 LE), timestamp, payload
                    got.add(topics[int.from_bytes(msg[1:5], "little")])
        assert got == set(CHANNELS)
    finally:
        proc.wait(timeout=300)
    # Paced to real time from the first tick: 8 s simulated take at least ~8 s (sleeping can only
    # lengthen it, whatever the machine; without pacing a fast machine ends the run in ~1.5 s).
    assert time.monotonic() - opened > 7.0
    assert proc.returncode == 0
    assert json.loads(proc.stdout.read().strip().splitlines()[-1])["fell"] is False


def test_plot_marks_the_binarys_safety_events(run_log, tmp_path):
    """A log shaped like the robot binary's: the controller's ticks plus /robot/safety."""
    from mcap.writer import Writer
    path = tmp_path / "robot.mcap"
    with open(run_log, "rb") as src, open(path, "wb") as f:
        w = Writer(f)
        w.start()
        s_tick = w.register_schema("cassie.ControllerTick", "jsonschema", b"{}")
        c_tick = w.register_channel("/controller/tick", "json", s_tick)
        s_safe = w.register_schema("cassie.SafetyEvent", "jsonschema", b"{}")
        c_safe = w.register_channel("/robot/safety", "json", s_safe)
        for _s, ch, m in make_reader(src).iter_messages(topics=["/controller/tick"]):
            w.add_message(c_tick, log_time=m.log_time, publish_time=m.log_time, data=m.data)
        for t, event, reason in ((0.1, "armed", ""), (0.3, "damping", "velocity_trip")):
            w.add_message(c_safe, log_time=int(t * 1e9), publish_time=int(t * 1e9),
                          data=json.dumps({"t": t, "event": event, "reason": reason}).encode())
        w.finish()
    assert plots.safety_events(logs.read(path)) == [(0.1, "armed"), (0.3, "damping: velocity_trip")]
    out = tmp_path / "robot.png"
    p = subprocess.run([sys.executable, "-m", "cassie_control", "plot", str(path), "--out", str(out)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "400 ticks, 2 safety events" in p.stderr
    assert out.stat().st_size > 20_000
