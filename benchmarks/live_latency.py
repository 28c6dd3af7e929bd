"""Tick latency of the robot binary with and without ``--live`` (Foxglove's WebSocket server, with
a client subscribed to every channel), against the MuJoCo bridge over shared memory.

Alternates runs with and without the live view (both with ``--log``), each ``--duration`` s, the
binary on CPU 0 and the bridge on CPU 1 under SCHED_FIFO 40 when allowed (as in
docs/benchmarks.md), and prints one line per run and a Markdown table.

    cargo build --release -p cassie-control
    .venv/bin/python benchmarks/live_latency.py --runs 3 --duration 20
"""
from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import threading
import time
import uuid
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BINARY = ROOT / "target" / "release" / "cassie-control"


def rt(cpu: int) -> list[str]:
    chrt, taskset = shutil.which("chrt"), shutil.which("taskset")
    prefix = [taskset, "-c", str(cpu)] if taskset and (os.cpu_count() or 1) > cpu else []
    if chrt and subprocess.run([chrt, "-f", "40", "true"], capture_output=True).returncode == 0:
        return prefix + [chrt, "-f", "40"]
    return prefix


def subscribe_all(port: int, stop: threading.Event, counts: dict) -> None:
    """A Foxglove client that subscribes to every advertised channel and counts messages."""
    from websockets.sync.client import connect
    with connect(f"ws://127.0.0.1:{port}", subprotocols=["foxglove.sdk.v1"], open_timeout=20) as ws:
        while not stop.is_set():
            try:
                msg = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except Exception:  # noqa: BLE001 (the server went away at the end of the run)
                return
            if isinstance(msg, str):
                op = json.loads(msg)
                if op.get("op") == "advertise":
                    subs = [{"id": k + 1, "channelId": c["id"]} for k, c in enumerate(op["channels"])]
                    ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
            else:
                counts["messages"] = counts.get("messages", 0) + 1


def run(live: bool, duration: float, out: Path) -> dict:
    prefix = f"bench_{uuid.uuid4().hex[:10]}"
    cmd = rt(0) + [str(BINARY), "--transport", "shm", "--shm-prefix", prefix, "--speed", "1.0", "--arm-on-connect",
                   "--log", str(out / f"{prefix}.mcap"), "--duration", str(duration + 1.0)]
    if live:
        cmd += ["--live", "0"]
    robot = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    stop, counts = threading.Event(), {}
    client = None
    if live:
        for line in robot.stderr:
            m = re.search(r"live on ws://127\.0\.0\.1:(\d+)", line)
            if m:
                client = threading.Thread(target=subscribe_all, args=(int(m.group(1)), stop, counts), daemon=True)
                client.start()
                break
    bridge = subprocess.run(rt(1) + [sys.executable, "-m", "cassie_control", "bridge", "--transport", "shm",
                                     "--shm-prefix", prefix, "--duration", str(duration)],
                            cwd=ROOT, capture_output=True, text=True, timeout=duration + 120)
    r_out, r_err = robot.communicate(timeout=60)
    stop.set()
    if client is not None:
        client.join(timeout=5)
    if robot.returncode != 0 or bridge.returncode != 0:
        raise SystemExit(f"run failed: robot {robot.returncode} {r_err[-500:]} bridge {bridge.returncode} {bridge.stderr[-500:]}")
    summary = json.loads(r_out.strip().splitlines()[-1])
    lat = summary["latency_us"]
    return {"live": live, "packets": summary["packets"], "median": lat["median"], "p99": lat["p99"], "p999": lat["p999"],
            "max": lat["max"], "misses": lat["deadline_misses"], "client_messages": counts.get("messages", 0)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="runs each way (alternating)")
    ap.add_argument("--duration", type=float, default=20.0, help="bridge time per run (s)")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "bench_live", help="folder of the runs' logs")
    args = ap.parse_args()
    if not BINARY.is_file():
        raise SystemExit(f"{BINARY} missing: cargo build --release -p cassie-control")
    args.out.mkdir(parents=True, exist_ok=True)
    rows = []
    for k in range(2 * args.runs):
        row = run(live=k % 2 == 0, duration=args.duration, out=args.out)
        rows.append(row)
        print(json.dumps(row), flush=True)
        time.sleep(1.0)
    print("\n| live | packets | median | p99 | p99.9 | max | > 400 µs | client messages |\n|---|---|---|---|---|---|---|---|")
    for live in (True, False):
        rs = [r for r in rows if r["live"] == live]
        cell = lambda key, fmt: " / ".join(fmt.format(r[key]) for r in rs)  # noqa: E731
        print(f"| {'on' if live else 'off'} ({len(rs)} runs) | {cell('packets', '{}')} | {cell('median', '{:.0f}')} µs | "
              f"{cell('p99', '{:.0f}')} µs | {cell('p999', '{:.0f}')} µs | {cell('max', '{:.0f}')} µs | {cell('misses', '{}')} | "
              f"{cell('client_messages', '{}')} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
