"""The robot binary (``bins/``, ``cassie-control``) against the MuJoCo bridge
(``python -m cassie_control bridge``), two processes over iceoryx2 shared memory, exactly as the
binary faces Cassie. Each test uses its own service prefix. Both processes get real-time priority
(``chrt -f 40``) when the machine allows it, each on its own core (``taskset``): on two shared
cores, without it the scheduler deschedules either for whole 4-10 ms slices.

* end to end: 10 s at 1.0 m/s, no fall, deadline misses (tick latency > 400 µs) below 1 % of
  the packets;
* what needs two processes and real time: watchdog → damping then resume, long silence →
  latched until re-armed, SIGINT/SIGTERM → damping, zero torque, readable log (the faults of one
  packet — NaN, out of range, bad bytes, IMU per field, sequence numbers, the kill switch, the
  trips, the QP and the estimator — are the deterministic matrix of
  ``cargo test -p cassie-control --test faults``, bins/README.md);
* re-runs: a falling run is re-run (up to 3 times) only when the bridge's own step timing shows
  that the simulator stalled shortly before the fall, never for a slow or silent controller; the
  end-to-end run uses the shipped restart rule (50 ms);
* radio-stick commands, restart of either process, and a short run over UDP on loopback;
* the operator command service (``--command-source service``): a bridge restart latches until a
  re-arm command (an invalid command and a radio SA edge in between change nothing), and the
  ``cassie-command`` CLI commands the speed;
* the status service (``StatusLink``, ``cassie-command --status``): running, the kill switch and
  the final shutdown status, consistent with the binary's own summary.

The binary runs with the default robot-out validation margin (0.2 rad): the model's joint ranges
are the hardware's.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
import uuid
from pathlib import Path

import numpy as np
import pytest

from cassie_control import logs

ROOT = Path(__file__).resolve().parents[2]
BINARY = ROOT / "target" / "release" / "cassie-control"
COMMAND_CLI = ROOT / "target" / "release" / "cassie-command"
#: Deadline misses allowed in the 10 s run, as a fraction of the packets.
MISS_BOUND = 0.01


@pytest.fixture(scope="module")
def binary() -> Path:
    cargo = shutil.which("cargo")
    if cargo is None:
        pytest.skip("cargo is not installed: cannot build the robot binary (bins/)")
    subprocess.run([cargo, "build", "--release", "-q", "-p", "cassie-control"], cwd=ROOT, check=True, timeout=1800)
    return BINARY


def _rt(cpu: int | None = None) -> list[str]:
    """Real-time priority (SCHED_FIFO 40) if allowed, on one CPU if given: the binary on CPU 0, the
    bridge on CPU 1 (two FIFO processes sharing a core exceed the kernel's RT budget,
    sched_rt_runtime_us = 95 %, and get throttled for ~100 ms)."""
    chrt, taskset = shutil.which("chrt"), shutil.which("taskset")
    prefix = [taskset, "-c", str(cpu)] if taskset and cpu is not None and (os.cpu_count() or 1) > cpu else []
    if chrt and subprocess.run([chrt, "-f", "40", "true"], capture_output=True).returncode == 0:
        return prefix + [chrt, "-f", "40"]
    return prefix


def run_pair(binary: Path, tmp: Path, bridge_args: list[str], bin_args: list[str] | None = None, duration: float = 3.0,
             signal_at: float | None = None, sig: int = signal.SIGINT):
    """Starts the binary, then the bridge for ``duration`` s; returns (bridge JSON, binary JSON,
    log dict, bridge record). With ``signal_at``, the binary runs without --duration and gets
    ``sig`` that many seconds after the bridge starts."""
    prefix = f"test_{uuid.uuid4().hex[:12]}"
    log = tmp / "robot.mcap"
    rec = tmp / "bridge.npz"
    cmd = _rt(0) + [str(binary), "--transport", "shm", "--shm-prefix", prefix, "--speed", "1.0", "--arm-on-connect",
                   "--log", str(log)]
    if signal_at is None:
        cmd += ["--duration", str(duration + 2.0)]
    cmd += bin_args or []
    robot = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        bridge_cmd = _rt(1) + [sys.executable, "-m", "cassie_control", "bridge", "--transport", "shm", "--shm-prefix", prefix,
                              "--duration", str(duration), "--record", str(rec)] + bridge_args
        bridge = subprocess.Popen(bridge_cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        if signal_at is not None:
            time.sleep(signal_at)
            robot.send_signal(sig)
        b_out, b_err = bridge.communicate(timeout=duration + 60)
        r_out, r_err = robot.communicate(timeout=30)
    finally:
        for p in (robot,):
            if p.poll() is None:
                p.kill()
    assert bridge.returncode == 0, b_err
    assert robot.returncode == 0, r_err
    b = json.loads(b_out.strip().splitlines()[-1])
    r = json.loads(r_out.strip().splitlines()[-1])
    return b, r, logs.read(log), dict(np.load(rec))


#: Runs of a falling test allowed when the simulator itself stalled (see _simulator_stalled).
ATTEMPTS = 3
#: A simulator stall counts for a fall that follows it within this long (s of simulated time):
#: damping through a stall (the watchdog, or the latched restart beyond 50 ms) drops Cassie within
#: about a second; a stall long before the fall says nothing about it.
STALL_WINDOW = 1.0


def _simulator_stalled(b: dict) -> bool:
    """The robot fell within STALL_WINDOW after a stall of the *bridge's own* step loop (a step
    ≥ 5 ms late by the bridge's clock, ``stall_times``): the machine stopped the simulator, so the
    binary saw a silence it must answer with damping, and the fall says nothing about the control
    stack. A controller that was slow or silent (the bridge's ``input_timeouts``) is never a
    reason to re-run: the machine and the controller cannot be told apart from that side."""
    if not b["fell"]:
        return False
    t = b["time_to_fall"]
    return any(t - STALL_WINDOW <= s <= t for s in b["stall_times"])


def _unless_simulator_stalled(attempt):
    """Runs ``attempt()`` (returning the bridge's JSON first) again, up to ATTEMPTS times, while the
    bridge reports a fall that followed its own stall; each such run is printed. Any other fall is
    returned at once (and fails the test)."""
    for k in range(ATTEMPTS):
        res = attempt()
        if not _simulator_stalled(res[0]):
            return res
        print(f"attempt {k + 1}: the simulator stalled (lags {res[0]['stall_lags']} s at {res[0]['stall_times']}) "
              f"before the fall: {json.dumps(res[0])}", file=sys.stderr)
    return res


def _events(log) -> list[tuple[float, str, str]]:
    s = log["/robot/safety"]
    return list(zip(s["t"].tolist(), list(s["event"]), list(s["reason"])))


def _opposes(tick, mask) -> bool:
    """Every torque of the selected records opposes (or is zero against) its joint velocity."""
    tau, vel = tick["torque"][mask], tick["motor_velocity"][mask]
    return bool(mask.any() and np.all(tau * vel <= 1e-9) and np.any(np.abs(tau) > 0))


def test_end_to_end_10s_at_1mps(binary, tmp_path):
    # The shipped restart rule (50 ms): a stall of the simulator process itself latches damping
    # and drops Cassie; only such a fall is re-run (the bridge's own step timing says so).
    b, r, log, rec = _unless_simulator_stalled(lambda: run_pair(binary, tmp_path, [], [], duration=10.0))
    print(json.dumps({"bridge": b, "binary": r}))
    assert not b["fell"], json.dumps({"bridge": b, "binary": r})
    assert b["mean_speed"] > 0.6, b
    lat = r["latency_us"]
    assert lat["n"] > 0.9 * 20000
    assert lat["deadline_misses"] <= MISS_BOUND * lat["n"], lat
    assert r["bad"] == 0 and r["final_reason"] == "shutdown", r
    assert r["log"]["dropped"] == 0
    assert len(log["/controller/tick"]["t"]) > 9000
    timing = log["/robot/timing"]
    assert bool(timing["final"][-1])


def test_watchdog_damps_then_resumes(binary, tmp_path):
    # 30 ms without robot-out: > the 5 ms watchdog, < the 50 ms restart gap.
    b, r, log, _ = run_pair(binary, tmp_path, ["--drop-at", "1.0", "--drop-for", "0.03"], duration=2.0)
    tick = log["/robot/tick"]
    wd = np.array([x == "watchdog" for x in tick["reason"]])
    assert r["watchdog"] > 0 and wd.sum() >= 10, r
    assert _opposes(tick, wd)
    ev = _events(log)
    i = next(k for k, e in enumerate(ev) if e[1] == "watchdog")
    assert any(e[1] == "running" for e in ev[i + 1:]), ev  # not latched: a short silence resumes


def test_long_silence_latches_until_rearm(binary, tmp_path):
    b, r, log, _ = run_pair(binary, tmp_path, ["--drop-at", "1.0", "--drop-for", "0.2", "--rearm-at", "1.8"], duration=2.2)
    ev = _events(log)
    restart = next(e for e in ev if e[2] == "peer_restart")
    # The binary's clock counts packets (the bridge's sequence numbers pause while it is silent).
    assert 0.95 <= restart[0] <= 1.3, ev
    running_after = [e[0] for e in ev if e[1] == "running" and e[0] > restart[0]]
    # Packets resume at bridge time 1.2, SA's edge comes at 1.8: 0.6 s of damping, not less.
    assert running_after and min(running_after) - restart[0] >= 0.55, ev


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signal_damps_zeroes_and_flushes(binary, tmp_path, sig):
    b, r, log, rec = run_pair(binary, tmp_path, [], duration=2.5, signal_at=1.5, sig=sig)
    assert r["ended_by"] == "signal", r
    names = [e[1] for e in _events(log)]
    assert names.index("shutdown_damping") < names.index("shutdown_zero"), names
    tick = log["/robot/tick"]
    shut = np.array([x == "shutdown" for x in tick["reason"]])
    assert _opposes(tick, shut)
    assert bool(log["/robot/timing"]["final"][-1])  # the final histogram reached the file
    # The bridge applied zero torque at the end (after the binary's zero packets).
    assert np.allclose(rec["u"][-10:], 0.0)


def _bridge(prefix: str, args: list[str], duration: float) -> dict:
    cmd = _rt(1) + [sys.executable, "-m", "cassie_control", "bridge", "--transport", "shm", "--shm-prefix", prefix,
                   "--duration", str(duration)] + args
    p = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=duration + 60)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout.strip().splitlines()[-1])


def test_radio_sticks_command_the_speed(binary, tmp_path):
    # No --speed on the binary: the command comes from the radio (channel 0 × 1.5 m/s).
    def attempt():
        prefix = f"test_{uuid.uuid4().hex[:12]}"
        log = tmp_path / f"robot_{prefix}.mcap"
        robot = subprocess.Popen(_rt(0) + [str(binary), "--shm-prefix", prefix, "--arm-on-connect",
                                          "--log", str(log), "--duration", "3.5"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
        b = _bridge(prefix, ["--speed", "0.75"], 2.0)
        robot.communicate(timeout=30)
        assert robot.returncode == 0
        return b, log

    b, log = _unless_simulator_stalled(attempt)
    tick = logs.read(log)["/robot/tick"]
    packets = np.array([s_ != "silence" for s_ in tick["seq"]])
    cmd = tick["command"][packets]
    assert len(cmd) > 3000
    assert np.allclose(cmd[:3000, 0], 0.75, atol=1e-6), cmd[:3000:500]
    assert not b["fell"], json.dumps(b)


def test_bridge_restart_needs_rearm(binary, tmp_path):
    prefix = f"test_{uuid.uuid4().hex[:12]}"
    log = tmp_path / "robot.mcap"
    robot = subprocess.Popen(_rt(0) + [str(binary), "--shm-prefix", prefix, "--speed", "1.0", "--arm-on-connect",
                                      "--log", str(log), "--duration", "6"],
                             cwd=ROOT, stdout=subprocess.PIPE, text=True)
    _bridge(prefix, [], 1.0)          # the first bridge stops (the robot stops talking)...
    time.sleep(0.3)
    _bridge(prefix, ["--rearm-at", "1.0"], 1.5)   # ...a new one starts; SA's edge at 1.0 s of its time
    out, _ = robot.communicate(timeout=30)
    assert robot.returncode == 0
    ev = _events(logs.read(log))
    restart = [e for e in ev if e[2] == "peer_restart"]
    assert restart, ev
    # Between the restart and the re-arm the binary damps (about 1 s of the new bridge's time).
    running = [e[0] for e in ev if e[1] == "running" and e[0] > restart[0][0]]
    assert running and min(running) - restart[0][0] >= 0.9, ev


def test_binary_restart_bridge_survives_and_new_binary_waits_for_arming(binary, tmp_path):
    prefix = f"test_{uuid.uuid4().hex[:12]}"
    base = _rt(0) + [str(binary), "--shm-prefix", prefix, "--speed", "1.0"]
    first = subprocess.Popen(base + ["--arm-on-connect", "--duration", "2.0"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    bridge = subprocess.Popen(_rt(1) + [sys.executable, "-m", "cassie_control", "bridge", "--transport", "shm",
                                       "--shm-prefix", prefix, "--duration", "3.5"],
                              cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out1, _ = first.communicate(timeout=30)
    # The second binary is started without --arm-on-connect: it must damp until SA's edge.
    second = subprocess.Popen(base + ["--duration", "1.0"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    out2, _ = second.communicate(timeout=30)
    b_out, b_err = bridge.communicate(timeout=60)
    assert first.returncode == 0 and second.returncode == 0 and bridge.returncode == 0, b_err
    r2 = json.loads(out2.strip().splitlines()[-1])
    b = json.loads(b_out.strip().splitlines()[-1])
    assert b["sim_time"] >= 3.4, b  # the bridge ran through
    assert r2["packets"] > 500, r2
    # Still damping at exit. A stall of the simulator of ≥ 50 ms during the second binary's second
    # (seen once in CI) latches peer_restart on top of not_armed: as disarmed, so also accepted.
    assert r2["final_reason"] in ("not_armed", "shutdown", "peer_restart") and r2["controller_ticks"] > 0, json.dumps({"binary": r2, "bridge": b})
    assert r2["damping_packets"] >= r2["packets"], r2  # never ran the controller's torques


def _free_udp_port() -> int:
    import socket
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_udp_loopback_end_to_end_short(binary, tmp_path):
    def attempt():
        robot_addr, ctrl_addr = f"127.0.0.1:{_free_udp_port()}", f"127.0.0.1:{_free_udp_port()}"
        robot = subprocess.Popen(_rt(0) + [str(binary), "--transport", "udp", "--udp-local", ctrl_addr, "--udp-robot",
                                           robot_addr, "--speed", "1.0", "--arm-on-connect", "--duration", "4"],
                                 cwd=ROOT, stdout=subprocess.PIPE, text=True)
        # _bridge starts with "--transport shm"; the later "--transport udp" wins (argparse).
        b = _bridge("unused", ["--transport", "udp", "--udp-local", robot_addr, "--udp-peer", ctrl_addr], 2.5)
        out, _ = robot.communicate(timeout=30)
        assert robot.returncode == 0
        return b, json.loads(out.strip().splitlines()[-1])

    b, r = _unless_simulator_stalled(attempt)
    assert not b["fell"], json.dumps({"bridge": b, "binary": r})
    assert r["packets"] > 4000 and r["bad"] == 0 and r["link"]["invalid"] == 0, r


def test_command_service_restart_needs_a_rearm_command(binary, tmp_path):
    prefix = f"test_{uuid.uuid4().hex[:12]}"
    log = tmp_path / "robot.mcap"
    robot = subprocess.Popen(_rt(0) + [str(binary), "--shm-prefix", prefix, "--command-source", "service", "--arm-on-connect",
                                      "--log", str(log), "--duration", "6"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    b1 = _bridge(prefix, ["--command-speed", "1.0"], 1.0)   # the first bridge stops...
    time.sleep(0.3)
    # ...a new one: an invalid command at 0.4 s, a radio SA edge at 0.5 s (not a re-arm with the
    # command source), the re-arm command at 1.0 s of its time.
    b2 = _bridge(prefix, ["--command-speed", "1.0", "--command-invalid-at", "0.4", "--rearm-at", "0.5",
                          "--command-rearm-at", "1.0"], 1.5)
    out, _ = robot.communicate(timeout=30)
    assert robot.returncode == 0
    r = json.loads(out.strip().splitlines()[-1])
    assert b1["commands"]["delivered"] >= 40 and b2["commands"]["sent"] >= 70, (b1, b2)
    k = r["commands"]
    assert k["rejected"] == 1 and k["last_rejected"] == "vx" and k["rearm_requests"] == 1 and k["accepted"] >= 100, k
    data = logs.read(log)
    ev = _events(data)
    restart = [e for e in ev if e[2] == "peer_restart"]
    assert restart, ev
    assert any(e[1] == "command_rejected" and e[2] == "vx" for e in ev), ev
    running = [e[0] for e in ev if e[1] == "running" and e[0] > restart[0][0]]
    # Damping from the restart to the re-arm command (about 1 s of the new bridge's time), and
    # not from SA's edge at 0.5 s.
    assert running and min(running) - restart[0][0] >= 0.9, ev
    rearm = next(e[0] for e in ev if e[1] == "command_rearm_request")
    assert abs(min(running) - rearm) < 0.01, (rearm, running)
    # The speed came from the service, and the invalid command was never applied.
    tick = data["/robot/tick"]
    cmd = tick["command"][np.array([s_ != "silence" for s_ in tick["seq"]])][:, 0]
    assert np.all(np.isfinite(cmd)) and np.max(cmd) == 1.0 and np.mean(cmd == 1.0) > 0.9, np.unique(cmd)


def test_operator_cli_commands_the_speed(binary, tmp_path):
    prefix = f"test_{uuid.uuid4().hex[:12]}"
    log = tmp_path / "robot.mcap"
    robot = subprocess.Popen(_rt(0) + [str(binary), "--shm-prefix", prefix, "--command-source", "service", "--arm-on-connect",
                                      "--log", str(log), "--duration", "4"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    cli = subprocess.Popen([str(COMMAND_CLI), "--shm-prefix", prefix, "--speed", "0.8", "--rate-hz", "50", "--duration", "3"],
                           cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    b = _bridge(prefix, [], 2.0)
    c_out, c_err = cli.communicate(timeout=30)
    robot.communicate(timeout=30)
    assert cli.returncode == 0 and robot.returncode == 0, c_err
    c = json.loads(c_out.strip().splitlines()[-1])
    assert c["sent"] >= 100 and c["delivered"] == c["sent"], c
    tick = logs.read(log)["/robot/tick"]
    cmd = tick["command"][np.array([s_ != "silence" for s_ in tick["seq"]])][:, 0]
    assert np.mean(np.isclose(cmd, 0.8)) > 0.9, np.unique(cmd)
    assert not b["fell"], b
    # A command the CLI must refuse (out of range) is not sent at all.
    bad = subprocess.run([str(COMMAND_CLI), "--shm-prefix", prefix, "--speed", "9", "--once", "--wait-ms", "10"],
                         capture_output=True, text=True, timeout=30)
    assert bad.returncode == 2 and "vx" in bad.stderr, bad.stderr


def test_bridge_reports_a_starved_controller(binary, tmp_path):
    # The binary stopped (SIGSTOP) for 40 ms: the bridge zeroes the input after 10 ms and says so
    # (a controller stall: never a reason to re-run).
    prefix = f"test_{uuid.uuid4().hex[:12]}"
    robot = subprocess.Popen(_rt(0) + [str(binary), "--shm-prefix", prefix, "--speed", "1.0", "--arm-on-connect",
                                      "--duration", "4"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    bridge = subprocess.Popen(_rt(1) + [sys.executable, "-m", "cassie_control", "bridge", "--transport", "shm",
                                       "--shm-prefix", prefix, "--duration", "2.0"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    time.sleep(1.2)
    robot.send_signal(signal.SIGSTOP)
    time.sleep(0.04)
    robot.send_signal(signal.SIGCONT)
    b = json.loads(bridge.communicate(timeout=60)[0].strip().splitlines()[-1])
    robot.communicate(timeout=30)
    assert b["input_timeouts"] >= 1 and 0.3 <= b["first_input_timeout_at"] <= 1.9, b
    assert 0.03 <= b["max_command_gap"] <= 0.3, b
    assert b["received"] > 3000, b


def test_status_service_reports_running_the_kill_switch_and_the_shutdown(binary, tmp_path):
    # An operator's view (StatusLink, and cassie-command --status) of a run with a 100 ms kill
    # switch at 1.0 s (SA back to 1 is the re-arm edge), ended by SIGINT while the bridge runs.
    from cassie_control import StatusLink
    prefix = f"test_{uuid.uuid4().hex[:12]}"
    link = StatusLink(prefix)
    robot = subprocess.Popen(_rt(0) + [str(binary), "--shm-prefix", prefix, "--speed", "1.0", "--arm-on-connect"],
                             cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    bridge = subprocess.Popen(_rt(1) + [sys.executable, "-m", "cassie_control", "bridge", "--shm-prefix", prefix,
                                       "--duration", "5.0", "--kill-at", "3.0", "--kill-for", "0.1"],
                              cwd=ROOT, stdout=subprocess.PIPE, text=True)
    seen, cli, interrupted = [], None, False
    t0 = time.monotonic()
    while bridge.poll() is None or robot.poll() is None:
        s = link.latest()
        if s is not None:
            seen.append(s)
        if cli is None and time.monotonic() - t0 > 0.8 and seen and seen[-1]["mode"] == "running":
            cli = subprocess.run([str(COMMAND_CLI), "--shm-prefix", prefix, "--status"], capture_output=True, text=True, timeout=30)
        if not interrupted and seen and seen[-1]["t"] > 4.2:
            robot.send_signal(signal.SIGINT)  # while the bridge still runs: the shutdown answers its packets
            interrupted = True
        if time.monotonic() - t0 > 60:
            robot.kill(), bridge.kill()
            pytest.fail(f"no exit within 60 s; last status {seen[-1] if seen else None}")
        time.sleep(0.003)
    r = json.loads(robot.stdout.read().strip().splitlines()[-1])
    s = link.latest()
    if s is not None:
        seen.append(s)
    assert len(seen) > 50 and all(b["seq"] > a["seq"] for a, b in zip(seen, seen[1:])), [x["seq"] for x in seen][:20]
    modes = [(x["t"], x["mode"], x["reason"]) for x in seen]
    kill = [t for t, m, why in modes if why == "kill_switch"]
    # At 3 s (the controller stands first, then ramps its first strides in: past them).
    assert kill and 2.95 <= kill[0] <= 3.2, modes[::10]
    assert any(m == "running" and t < kill[0] for t, m, _ in modes) and any(m == "running" and t > kill[-1] for t, m, _ in modes), modes[::10]
    running = [x for x in seen if x["mode"] == "running"]
    assert all(x["command"] == [1.0, 0.0, 0.0] and x["good"] for x in running), [x for x in running if x["command"] != [1.0, 0.0, 0.0] or not x["good"]][:3]
    last = seen[-1]
    # In the hardware-like bridge the gait does not recover from motors off mid-stride (0.03 to
    # 0.1 s, at 0, 0.5 and 1 m/s, tried 2026-12-17): the stance knee's 170 N·m drops to zero and
    # comes back, the legs ring, and a joint passes the 20 rad/s trip within 0.2 s of the re-arm.
    # That damping is the defined outcome; it must come after the release, never before.
    trips = [t for t, _, why in modes if why == "velocity_trip"]
    assert all(t > kill[-1] for t in trips), (trips, kill[-1])
    assert last["final"] and last["mode"] == "damping" and last["reason"] in ("shutdown", "velocity_trip"), last
    assert last["packets"] == r["packets"] and last["controller_ticks"] == r["controller_ticks"], (last, r)
    assert r["status"]["errors"] == 0 and r["status"]["published"] >= len(seen), r["status"]
    assert cli is not None and cli.returncode == 0, cli
    c = json.loads(cli.stdout.strip().splitlines()[-1])
    assert c["mode"] == "running" and c["packets"] > 0, c


def test_bridge_reports_its_own_stall(binary, tmp_path):
    # The bridge stopped (SIGSTOP) for 60 ms: its step loop reports the stall (what
    # _unless_simulator_stalled reads), and the binary answers the silence with its watchdog.
    prefix = f"test_{uuid.uuid4().hex[:12]}"
    robot = subprocess.Popen(_rt(0) + [str(binary), "--shm-prefix", prefix, "--speed", "0.5", "--arm-on-connect",
                                      "--duration", "4"], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    bridge = subprocess.Popen(_rt(1) + [sys.executable, "-m", "cassie_control", "bridge", "--transport", "shm",
                                       "--shm-prefix", prefix, "--duration", "2.0"], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    time.sleep(1.5)
    bridge.send_signal(signal.SIGSTOP)
    time.sleep(0.06)
    bridge.send_signal(signal.SIGCONT)
    b = json.loads(bridge.communicate(timeout=60)[0].strip().splitlines()[-1])
    r = json.loads(robot.communicate(timeout=30)[0].strip().splitlines()[-1])
    assert b["stalls"] >= 1 and max(b["stall_lags"]) >= 0.05, b
    assert r["watchdog"] > 0, r
