"""The robot binary's ``--live``: against the MuJoCo bridge (shared memory, loopback), a Foxglove
WebSocket client subscribed to every advertised channel receives at least one message on each:
the controller's tick and 3D channels and the binary's own (/robot/tick, /robot/safety,
/robot/timing); the log written alongside has the same channels.

Run: .venv/bin/pytest tests/python/test_live_binary.py -q
"""
from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

import pytest

from cassie_control import logs

ROOT = Path(__file__).resolve().parents[2]
BINARY = ROOT / "target" / "release" / "cassie-control"
CHANNELS = {"/controller/tick", "/tf", "/controller/scene", "/robot_description", "/robot/tick", "/robot/safety", "/robot/timing"}


@pytest.fixture(scope="module")
def binary() -> Path:
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.skip("cargo is not installed: cannot build the robot binary (bins/)")
    subprocess.run([cargo, "build", "--release", "-q", "-p", "cassie-control"], cwd=ROOT, check=True, timeout=1800)
    return BINARY


def test_binary_live_serves_every_channel(binary, tmp_path):
    ws_client = pytest.importorskip("websockets.sync.client")
    prefix = f"test_live_{uuid.uuid4().hex[:10]}"
    log = tmp_path / "robot.mcap"
    robot = subprocess.Popen([str(binary), "--transport", "shm", "--shm-prefix", prefix, "--speed", "0.5", "--arm-on-connect",
                              "--log", str(log), "--live", "0", "--duration", "12"],
                             cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    port: list[int] = []
    ready = threading.Event()

    def watch():
        for line in robot.stderr:
            m = re.search(r"live on ws://127\.0\.0\.1:(\d+)", line)
            if m and not port:
                port.append(int(m.group(1)))
                ready.set()
        ready.set()

    threading.Thread(target=watch, daemon=True).start()
    bridge = None
    try:
        assert ready.wait(60) and port, "the binary printed no live address"
        bridge = subprocess.Popen([sys.executable, "-m", "cassie_control", "bridge", "--transport", "shm", "--shm-prefix", prefix,
                                   "--duration", "8"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        got: set[str] = set()
        topics: dict[int, str] = {}
        with ws_client.connect(f"ws://127.0.0.1:{port[0]}", subprotocols=["foxglove.sdk.v1"], open_timeout=20) as ws:
            deadline = time.monotonic() + 30
            while got != CHANNELS and time.monotonic() < deadline:
                try:
                    msg = ws.recv(timeout=1.0)
                except TimeoutError:
                    continue
                if isinstance(msg, str):
                    op = json.loads(msg)
                    if op.get("op") == "advertise":
                        subs = []
                        for c in op["channels"]:
                            topics[len(topics) + 1] = c["topic"]
                            subs.append({"id": len(topics), "channelId": c["id"]})
                        ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif msg[0] == 1:
                    got.add(topics[int.from_bytes(msg[1:5], "little")])
        assert set(topics.values()) == CHANNELS
        assert got == CHANNELS
    finally:
        if bridge is not None:
            bridge.communicate(timeout=120)
        robot.wait(timeout=60)  # stderr is read by the watcher thread
        out = robot.stdout.read()
    assert robot.returncode == 0
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["log"] == {"dropped": 0}
    assert set(logs.topics(log)) == CHANNELS
