"""``python -m cassie_control bridge``: MuJoCo plays Cassie for the robot binary.

The bridge steps MuJoCo in real time (2 kHz physics, sleeping to the wall clock), publishes
robot-out after every step through the same transport the robot uses (``RobotLink``: iceoryx2
shared memory or Agility's UDP, built with cassie-io's conversions) and applies the newest
torques it received. Like Agility's simulator it waits for the controller's first packet before it
starts the clock, zeroes the input after 10 ms without commands, and treats radio channel 8
(SA) ≠ 1 as STO (zero torque). Only what the robot measures is sent (no heel-spring angle).

Fault injection (times in s of simulated time, all optional): ``--drop-at/--drop-for`` (publish
nothing), ``--nan-at/--nan-for`` (NaN gyro: invalid packets), ``--repeat-at/--repeat-for``
(repeated sequence number), ``--kill-at/--kill-for`` (SA = 0, then back to 1: a re-arm edge),
``--rearm-at`` (SA 0 for 20 ms then 1), ``--stop-at`` (the bridge exits: peer stop).

Realism (issue 13, ``cassie_control.realism``; default ``--realism hardware``): the contact time
constant, the motors' torque–speed limits (applied at every step to the torques received), the
actuation delay (``--latency-ticks`` × 2 steps, after STO as in Agility's simulator) and the
encoder grid of the joint positions sent; ``--realism ideal`` is the bridge before issue 13.

Operator (for ``cassie-control --command-source service``): ``--command-speed V`` streams the
velocity command V m/s every 20 ms of simulated time through the command service
(``CommandLink`` on ``--shm-prefix``); ``--command-rearm-at T`` sends one re-arm request at T (the
stream before it is the "without request" half of the robot's edge rule);
``--command-invalid-at T`` sends one invalid command (NaN speed) at T; ``--command-damp-at T`` a
damp request.

Prints one JSON line at exit: fell, time_to_fall, mean_speed (after 2 s), packets, received
(controller packets), max_command_gap (longest silence of the controller, s of simulated time) and its end
(max_command_gap_at),
input_timeouts (times the input was zeroed for it) and first_input_timeout_at, overruns (steps more than 1 ms late; the clock then resynchronises, so the
simulation falls behind the wall clock by the stalls instead of bursting), max_lag (longest), stalls (steps at least
STALL_LAG = 5 ms late: the simulator itself stalled, long enough for the binary's watchdog) and stall_times (when, s of
simulated time, the first 50) and stall_lags (how late, s). ``--record FILE.npz`` keeps the time series
(t, pelvis position, applied torques, motor velocities, true heel-spring angles).
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import signal
import time
from pathlib import Path

import mujoco
import numpy as np

from . import model_path
from ._native import CommandLink, RobotLink
from . import realism as R
from .modelmap import JOINTS, ModelMap
from .sim import FALL_HEIGHT, SIM_DT, _MOTOR_Q, initial_state

#: Motor (actuator) names in Agility's motor order.
MOTORS = [f"{j}_{side}_motor" for side in ("left", "right") for j in ("hip_roll", "hip_yaw", "hip_pitch", "knee", "toe")]
#: Agility's simulator zeroes the input after this long without commands (s).
INPUT_TIMEOUT = 0.010
#: A step this late (s of wall clock) is a stall of the simulator itself: the binary saw a silence
#: as long as its watchdog (5 ms). Reported so that tests tell such stalls from the controller's.
STALL_LAG = 0.005
#: Period of the operator's velocity command stream (s of simulated time).
COMMAND_PERIOD = 0.020


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--transport", choices=("shm", "udp"), default="shm")
    p.add_argument("--shm-prefix", default="cassie", help="iceoryx2 service prefix (unique per test)")
    p.add_argument("--udp-local", default="127.0.0.1:25000", help="robot address to bind (udp)")
    p.add_argument("--udp-peer", default="127.0.0.1:25001", help="controller address (udp)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time to run (s)")
    p.add_argument("--speed", type=float, default=None,
                   help="radio left stick (channel 0) set to speed / --radio-scale (with the binary on radio commands)")
    p.add_argument("--radio-scale", type=float, default=1.5, help="the binary's full-stick speed (m/s)")
    p.add_argument("--start-timeout", type=float, default=30.0, help="wait this long for the controller's first packet (s)")
    p.add_argument("--record", type=Path, help="write the time series to this .npz")
    for name in ("drop", "nan", "repeat", "kill"):
        p.add_argument(f"--{name}-at", type=float, default=None)
        p.add_argument(f"--{name}-for", type=float, default=0.1)
    p.add_argument("--rearm-at", type=float, default=None)
    p.add_argument("--stop-at", type=float, default=None)
    p.add_argument("--command-speed", type=float, default=None,
                   help="stream this speed command (m/s) through the command service (the binary on --command-source service)")
    for name in ("rearm", "invalid", "damp"):
        p.add_argument(f"--command-{name}-at", type=float, default=None)
    R.add_arguments(p)


def _within(t: float, at: float | None, dur: float) -> bool:
    return at is not None and at <= t < at + dur


class _Operator:
    """The operator's command stream and one-shot requests (``--command-*``), in simulated time."""

    def __init__(self, args: argparse.Namespace):
        self.speed = args.command_speed
        self.once = {k: getattr(args, f"command_{k}_at") for k in ("rearm", "invalid", "damp")}
        active = self.speed is not None or any(v is not None for v in self.once.values())
        self.link = CommandLink(args.shm_prefix) if active else None
        self.next_t = 0.0
        self.sent = 0

    def step(self, t: float) -> None:
        if self.link is None:
            return
        v = self.speed or 0.0
        for kind, at in self.once.items():
            if at is not None and t >= at:
                self.once[kind] = None
                if kind == "invalid":
                    self.link.send(vx=math.nan, check=False)
                else:
                    self.link.send(vx=v, rearm=kind == "rearm", damp=kind == "damp")
                self.sent += 1
        if self.speed is not None and t >= self.next_t:
            self.link.send(vx=v)
            self.sent += 1
            self.next_t = t + COMMAND_PERIOD

    def stats(self) -> dict | None:
        return None if self.link is None else {"sent": self.sent, **self.link.stats()}


def main(args: argparse.Namespace) -> int:
    try:
        realism = R.from_args(args)
    except ValueError as e:
        print(json.dumps({"error": str(e)}))
        return 2
    m = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    try:
        R.apply_contact(m, realism)
    except ValueError as e:
        print(json.dumps({"error": str(e)}))
        return 2
    d = mujoco.MjData(m)
    mm = ModelMap(m, None, MOTORS, need_imu=True)
    initial_state(m, d, mm)
    jm, act, sensor = mm.joints, mm.act, mm.contacts
    gyro_adr, accel_adr = mm.gyro_adr, mm.accel_adr
    # The robot's actuation (issue 13): the delay counts 1 ms ticks, i.e. 2 physics steps here
    # (the bridge plays the robot at 2 kHz); the motor model acts at every step.
    motors = R.MotorModel.from_model(m, act)
    actuation = R.Actuation(realism, motors, commands_per_tick=int(round(1e-3 / SIM_DT)))
    encoders = R.Encoders(JOINTS, [JOINTS[i] for i in _MOTOR_Q], motors.gear) if realism.encoder_bits else None
    link = RobotLink(args.transport, prefix=args.shm_prefix, local=args.udp_local, peer=args.udp_peer)
    operator = _Operator(args)

    stop = {"now": False}
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.__setitem__("now", True))

    q, v = np.zeros(23), np.zeros(22)
    radio = np.zeros(16)
    radio[8] = 1.0
    if args.speed is not None:
        radio[0] = max(-1.0, min(1.0, args.speed / args.radio_scale))
    u = np.zeros(10)

    # Before the clock starts: publish the initial state until the controller answers.
    jm.state(d, q, v)
    if encoders is not None:
        encoders.quantise(q[7:])
    gyro = d.sensordata[gyro_adr:gyro_adr + 3].copy()
    accel = d.sensordata[accel_adr:accel_adr + 3].copy()
    t_wait = time.perf_counter()
    first = None
    while first is None:
        link.send_out(q, v, gyro, accel, radio=radio)
        first = link.recv_user_in(0.0005)
        if stop["now"] or time.perf_counter() - t_wait > args.start_timeout:
            print(json.dumps({"error": "no controller", "waited": time.perf_counter() - t_wait}))
            return 2
    u[:] = first

    n_steps = int(round(args.duration / SIM_DT))
    rec = {k: [] for k in ("t", "pelvis", "u", "motor_velocity", "heel")} if args.record else None
    fell_at = None
    overruns = 0
    max_lag = 0.0
    max_lag_at = None
    stalls, stall_times, stall_lags = 0, [], []
    received = 1
    # Agility's input timeout, counted in simulated time: a stall of the bridge itself pauses the
    # simulation (and the packets the controller answers), so it is no silence of the controller.
    last_cmd_t = 0.0
    max_cmd_gap, max_cmd_gap_at = 0.0, None
    input_timeouts = 0
    first_input_timeout_at = None
    timed_out = False
    sent = 0
    xs = []
    wall0 = wall_start = time.perf_counter()
    k = 0
    gc.disable()  # no collector pauses inside the real-time loop (it makes little cyclic garbage)
    for k in range(n_steps):
        if stop["now"]:
            break
        t = k * SIM_DT
        if args.stop_at is not None and t >= args.stop_at:
            break
        operator.step(t)
        got = link.recv_user_in(0.0)
        if got is not None:
            u[:] = got
            received += 1
            if t - last_cmd_t > max_cmd_gap:
                max_cmd_gap, max_cmd_gap_at = t - last_cmd_t, t
            last_cmd_t = t
            timed_out = False
        elif t - last_cmd_t > INPUT_TIMEOUT + 1e-9:
            u[:] = 0.0
            if not timed_out:
                timed_out = True
                input_timeouts += 1
                if first_input_timeout_at is None:
                    first_input_timeout_at = t
        radio[8] = 1.0
        if _within(t, args.kill_at, args.kill_for) or _within(t, args.rearm_at, 0.02):
            radio[8] = 0.0
        applied = u if radio[8] == 1.0 else np.zeros(10)
        # Agility's torque delay line (STO acts before it, as in Agility's simulator), then the
        # motors' torque-speed limit at this step's speeds: the same path as sim.simulate's.
        actuation.command(applied)
        applied = actuation.torque(d.qvel[mm.motor_dof])
        d.ctrl[act] = mm.ctrl_of(applied)
        jm.state(d, q, v)  # the state this step's sensors belong to
        if encoders is not None:
            encoders.quantise(q[7:])
        mujoco.mj_step(m, d)
        gyro = d.sensordata[gyro_adr:gyro_adr + 3].copy()
        accel = d.sensordata[accel_adr:accel_adr + 3].copy()
        if _within(t, args.nan_at, args.nan_for):
            gyro[:] = np.nan
        if not _within(t, args.drop_at, args.drop_for):
            link.send_out(q, v, gyro, accel, radio=radio, repeat_header=_within(t, args.repeat_at, args.repeat_for))
            sent += 1
        feet, other = sensor.read(d)
        z = float(d.xpos[jm.base_body][2])
        if fell_at is None and (z < FALL_HEIGHT or other or not np.all(np.isfinite(d.qpos))):
            fell_at = t
        if t >= 2.0:
            xs.append(float(d.qvel[jm.base_v]))
        if rec is not None and k % 2 == 0:
            rec["t"].append(t)
            rec["pelvis"].append(d.xpos[jm.base_body].copy())
            rec["u"].append(applied.copy())
            rec["motor_velocity"].append(v[6:][[0, 1, 2, 3, 7, 8, 9, 10, 11, 15]].copy())
            rec["heel"].append(q[[13, 21]].copy())  # true heel springs (not sent), for checks
        # Real time: sleep until this step's wall-clock slot ends.
        due = wall0 + (k + 1) * SIM_DT
        lag = time.perf_counter() - due
        if lag < 0:
            time.sleep(-lag)
        elif lag > 0.001:
            # Behind (descheduled): resynchronise rather than run fast. A burst of packets is
            # nothing a robot does, and the controller (newest-only) would see it as lost packets.
            overruns += 1
            if lag > max_lag:
                max_lag, max_lag_at = lag, t
            if lag >= STALL_LAG:
                stalls += 1
                if len(stall_times) < 50:
                    stall_times.append(t)
                    stall_lags.append(lag)
            wall0 += lag
    wall = time.perf_counter() - wall_start
    gc.enable()
    sim_time = (k + 1) * SIM_DT
    if rec is not None:
        args.record.parent.mkdir(parents=True, exist_ok=True)
        np.savez(args.record, **{k_: np.array(v_) for k_, v_ in rec.items()})
    out = {
        "fell": fell_at is not None,
        "time_to_fall": fell_at,
        "mean_speed": float(np.mean(xs)) if xs else 0.0,
        "sim_time": sim_time,
        "realtime_factor": sim_time / wall if wall > 0 else math.inf,
        "packets": sent,
        "received": received,
        "max_command_gap": max_cmd_gap,
        "max_command_gap_at": max_cmd_gap_at,
        "input_timeouts": input_timeouts,
        "first_input_timeout_at": first_input_timeout_at,
        "overruns": overruns,
        "max_lag": max_lag,
        "max_lag_at": max_lag_at,
        "stalls": stalls,
        "stall_times": stall_times,
        "stall_lags": stall_lags,
        "link": link.stats(),
        "commands": operator.stats(),
        "realism": realism.describe(),
    }
    print(json.dumps(out), flush=True)
    return 0
