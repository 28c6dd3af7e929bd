"""The MuJoCo harness: Cassie on ``models/cassie/cassie.xml`` at 2 kHz, the Rust controller at 1 kHz.

``simulate(...)`` is the one loop every command uses (``run``, ``trials``, ``bridge``); it returns a
``Result`` with the metrics of the run. "Fell" means the pelvis dropped below ``FALL_HEIGHT`` or a
body other than the two feet touched the floor.
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from pathlib import Path
from typing import Callable, Sequence

import mujoco
import numpy as np

from . import Controller, model_path
from .modelmap import (JOINTS, MOTORS, ContactSensor, JointMap, ModelMap, ModelMapError,  # noqa: F401 (re-exported)
                       actuator_map, initial_state)
from .realism import Actuation, Encoders, MotorModel, Realism, apply_contact

#: Pelvis height (m) below which the robot has fallen.
FALL_HEIGHT = 0.55
#: Simulation and control periods (s).
SIM_DT = 0.0005
CONTROL_DT = 0.001


@dataclasses.dataclass
class Result:
    """Metrics of one run (the JSON line of ``python -m cassie_control run``)."""

    fell: bool
    time_to_fall: float | None
    mean_speed: float
    speed_error: float
    flight_fraction: float
    realtime_factor: float
    duration: float
    command: tuple[float, float, float]
    mean_lateral_speed: float = 0.0
    mean_yaw_rate: float = 0.0
    strides: int = 0
    strides_with_flight: int = 0
    qp_failures: int = 0
    log_dropped: int = 0
    #: Why the run counts as a fall: "pelvis below 0.55 m", "body 'x' touched the floor", "non-finite state".
    fall_reason: str | None = None
    #: Share of (motor, physics step) pairs at the torque limit in force (the motor model's
    #: speed-dependent one, or ± the actuator limit without it).
    torque_limited_fraction: float = 0.0
    #: The start used: a keyframe's name, or "stand_pose" (solved; the model has no keyframe).
    keyframe: str | None = None

    def json(self) -> str:
        return json.dumps(dataclasses.asdict(self))


def with_projection(settings: str, on: bool) -> str:
    """The settings text with ``[osc.projection] enabled`` set to ``on`` (added if absent)."""
    import re
    value = "true" if on else "false"
    section = re.search(r"^\[osc\.projection\][^\[]*", settings, flags=re.M)
    if section is None:
        return settings + f"\n[osc.projection]\nenabled = {value}\n"
    body = section.group(0)
    if re.search(r"^enabled\s*=", body, flags=re.M):
        body = re.sub(r"^enabled\s*=\s*\w+", f"enabled = {value}", body, count=1, flags=re.M)
    else:
        body = body.replace("[osc.projection]", f"[osc.projection]\nenabled = {value}", 1)
    return settings[:section.start()] + body + settings[section.end():]


#: Controller joint index (q[7:]) of each motor, in motor order.
_MOTOR_Q = [JOINTS.index(n[: -len("_motor")]) for n in MOTORS]


def _fall_reason(m: mujoco.MjModel, d: mujoco.MjData, jm: JointMap, sensor: ContactSensor) -> str:
    if not np.all(np.isfinite(d.qpos)):
        return "non-finite state"
    _, other = sensor.read(d)
    if other and sensor.last_other is not None:
        body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.geom_bodyid[sensor.last_other]))
        return f"body {body!r} touched the floor"
    return f"pelvis below {FALL_HEIGHT} m (z = {d.xpos[jm.base_body][2]:.3f})"


def _body_z_world(w: float, x: float, y: float, z: float) -> np.ndarray:
    """World z axis in the body frame (third row of R): ω_body · this = world yaw rate."""
    return np.array([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])


def motor_model_of(m: mujoco.MjModel, names: dict | None = None) -> MotorModel:
    """The motor model of a model's 10 motors (controller order; see ``realism.MotorModel``)."""
    return MotorModel.from_model(m, actuator_map(m, MOTORS, names))


def apply_actuation(d: mujoco.MjData, mm: ModelMap, actuation: Actuation) -> None:
    """Before a physics step: the torques ``actuation`` delivers at the current motor speeds,
    written as the model's controls (τ / gear per actuator)."""
    d.ctrl[mm.act] = mm.ctrl_of(actuation.torque(d.qvel[mm.motor_dof]))


def _strides_with_flight(air, left_down, t_from: float, min_flight: float = 0.05) -> tuple[int, int]:
    """Strides (left touchdown to left touchdown, a touchdown as in ``metrics.touchdowns``) that
    start after ``t_from`` s, and how many of them hold a both-feet-off interval of at least
    ``min_flight`` s."""
    from .metrics import longest_run, touchdowns
    air = np.asarray(air, dtype=bool)
    down = np.asarray(left_down, dtype=bool)
    t = np.arange(len(down)) * CONTROL_DT
    starts = [int(round(x / CONTROL_DT)) for x in touchdowns(t, down[:, None])[0] if x >= t_from]
    with_flight = sum(longest_run(air[a:b]) * CONTROL_DT >= min_flight for a, b in zip(starts, starts[1:]))
    return max(len(starts) - 1, 0), int(with_flight)


def simulate(duration: float = 10.0, speed: float = 1.0, lateral: float = 0.0, yaw_rate: float = 0.0,
             projection: bool | None = None, settings: str | None = None, model: str | Path | mujoco.MjModel | None = None,
             joint_map: dict | None = None, on_tick: Callable | None = None,
             progress: bool = False, warmup: float = 2.0, keyframe: str | None = None,
             perturb: Callable[[mujoco.MjModel, mujoco.MjData, float], None] | None = None,
             stop_on_fall: bool = True, log: str | Path | None = None,
             observer: Callable | None = None, controller_time_offset: float | Callable[[float], float] = 0.0,
             realism: Realism | None = None, start_height: float | None = None, stand: float = 1.0) -> Result:
    """Runs Cassie for ``duration`` s at the command (speed, lateral m/s, yaw rate rad/s).

    ``projection``: force the impact-invariant projection on or off (None: as in the settings).
    ``realism``: the hardware-like settings (``realism.Realism``; None = ``Realism.hardware()``:
    5 ms contact, motor torque–speed limits, 3 ms actuation delay, quantised encoders;
    ``Realism.ideal()`` is the idealised harness used before issue 13). The contact setting is
    written into ``m.geom_solref`` of the model this run compiles (a passed ``MjModel`` is changed
    in place).

    ``on_tick(t, controller, d)`` is called after every control tick (logging, plots);
    ``perturb(m, d, t)`` before every simulation step (terrain, pushes). Metrics of speed are taken
    after ``warmup`` s. ``log``: write every tick to this MCAP file (from Rust, off the loop).
    ``observer``: an object with ``start(m, d)`` and ``observe(m, d, t, q, v) -> (q, v)`` that
    replaces the true state the controller sees (e.g. the state estimator fed by simulated
    sensors; it is called every control tick with the state the encoders give, which it may
    ignore); if it has ``bind(model_map, encoders)`` that is called first with the run's
    ``ModelMap`` and ``realism.Encoders`` (None when exact); if it has ``sensed_contacts()`` and that
    returns a (left, right) pair, the controller gets those foot contacts instead of MuJoCo's; if
    it has ``link_lost(t)`` and that is true, the tick at t is lost (no controller step; the motors
    keep the last command).
    ``controller_time_offset``: added to the time the controller sees (shifts the FSM clock
    against the real touchdowns); a function of t gives a time-varying offset (a constant one is
    absorbed by the controller, whose clock starts at its first tick). ``model``: a path, or an
    already compiled ``MjModel`` (e.g. built with ``mujoco.MjSpec``; geoms named ``terrain*``
    count as floor for the contact sensor and the fall detector). ``joint_map``: names of the
    model's joints, actuators, bodies, geoms, site and sensors (``modelmap``). ``keyframe``: the
    start (None: ``stand``, else the model's first keyframe, else a standing pose from our
    kinematics); ``start_height``: the pelvis height to start at (m).
    ``stand``: the controller stands (double support) for this long (s), then is asked to run
    and gets the command; ``warmup`` counts from then. A negative value never asks it to run
    (it stands the whole time, the command held at zero).
    """
    realism = (realism or Realism.hardware())
    m = model if isinstance(model, mujoco.MjModel) else mujoco.MjModel.from_xml_path(str(model or model_path("mjcf")))
    apply_contact(m, realism)
    d = mujoco.MjData(m)
    text = settings if settings is not None else Controller.default_settings()
    if projection is not None:
        text = with_projection(text, projection)
    ctrl = Controller(settings=text)
    mm = ModelMap(m, joint_map, ctrl.motor_names, need_imu=observer is not None and hasattr(observer, "bind"))
    keyframe_used = initial_state(m, d, mm, keyframe, start_height)
    if log is not None:
        Path(log).parent.mkdir(parents=True, exist_ok=True)
        ctrl.open_log(str(log))
    jm, act, sensor = mm.joints, mm.act, mm.contacts
    actuation = Actuation(realism, MotorModel.from_model(m, act))
    encoders = Encoders(JOINTS, [JOINTS[i] for i in _MOTOR_Q], actuation.motors.gear) if realism.encoder_bits else None
    q = np.zeros(23)
    v = np.zeros(22)
    q_enc = np.zeros(23)
    steps_per_tick = int(round(CONTROL_DT / m.opt.timestep))
    n_ticks = int(round(duration / CONTROL_DT))
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n_ticks, unit="tick", mininterval=0.5, leave=False)
    fell_at = None
    fall_reason = None
    xs: list[tuple[float, float, float]] = []
    ts: list[float] = []
    air = []  # per tick: both feet off the ground
    left_down = []  # per tick: the left foot on the ground
    failures = 0
    wall0 = time.perf_counter()
    u = np.zeros(10)
    if observer is not None:
        if hasattr(observer, "bind"):
            observer.bind(mm, encoders)
        observer.start(m, d)
    k = 0
    run_at = stand if stand >= 0 else math.inf
    measure_from = run_at + warmup
    command = (speed, lateral, yaw_rate)
    for k in range(n_ticks):
        t = k * CONTROL_DT
        if abs(t - run_at) < 0.5 * CONTROL_DT:
            ctrl.request_run()
        jm.state(d, q, v)
        feet, other = sensor.read(d)
        if observer is not None and hasattr(observer, "link_lost") and observer.link_lost(t):
            # The robot's packet never reached the controller: no tick, and the motors keep the
            # last command they got (as the bridge and the robot do).
            actuation.command(u)
        else:
            q_enc[:] = q
            if encoders is not None:
                encoders.quantise(q_enc[7:])
            q_c, v_c = (q_enc, v) if observer is None else observer.observe(m, d, t, q_enc, v)
            sensed = observer.sensed_contacts() if hasattr(observer, "sensed_contacts") else None
            contacts = (feet[0], feet[1]) if sensed is None else sensed
            t_c = t + (controller_time_offset(t) if callable(controller_time_offset) else controller_time_offset)
            u = ctrl.step(t_c, q_c, v_c, command if t >= run_at - 0.5 * CONTROL_DT else (0.0, 0.0, 0.0), contacts=contacts)
            if ctrl.last_status() not in ("solved", "almost_solved"):
                failures += 1
            actuation.command(u)
        apply_actuation(d, mm, actuation)
        if on_tick is not None:
            on_tick(t, ctrl, d)
        for s_ in range(steps_per_tick):
            if s_ > 0:
                apply_actuation(d, mm, actuation)  # the motor model at this step's speeds
            if perturb is not None:
                perturb(m, d, d.time)
            mujoco.mj_step(m, d)
            if observer is not None and hasattr(observer, "sim_step"):
                observer.sim_step(m, d)  # e.g. the 2 kHz state estimator (cassie_control.estimation)
        pelvis = d.xpos[jm.base_body]
        if fell_at is None and (pelvis[2] < FALL_HEIGHT or other or not np.all(np.isfinite(d.qpos))):
            fell_at = t
            fall_reason = _fall_reason(m, d, jm, sensor)
            if stop_on_fall:
                break
        if t >= measure_from:
            # Pelvis velocity in its heading (yaw) frame, and the yaw rate (world z).
            w, x, y, z = d.qpos[jm.base_q + 3:jm.base_q + 7]
            yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
            vw = d.qvel[jm.base_v:jm.base_v + 3]
            c, s_ = math.cos(yaw), math.sin(yaw)
            xs.append((c * vw[0] + s_ * vw[1], -s_ * vw[0] + c * vw[1], d.qvel[jm.base_v + 3:jm.base_v + 6] @ _body_z_world(w, x, y, z)))
            ts.append(t)
        air.append(not (feet[0] or feet[1]))
        left_down.append(feet[0])
        if bar is not None and k % 200 == 0:
            bar.update(200)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - wall0
    log_stats = ctrl.close_log() if log is not None else {}
    sim_time = (k + 1) * CONTROL_DT
    vel = np.array(xs, dtype=float) if xs else np.zeros((1, 3))
    mean_v = vel.mean(axis=0)  # (sagittal, lateral) in the heading frame, yaw rate
    air = np.array(air, dtype=bool)
    n_stride, with_flight = _strides_with_flight(air, left_down, measure_from)
    mean_speed = float(mean_v[0])
    return Result(
        fell=fell_at is not None,
        time_to_fall=fell_at,
        mean_speed=mean_speed,
        speed_error=float(mean_speed - speed),
        flight_fraction=float(with_flight / n_stride) if n_stride else 0.0,
        realtime_factor=float(sim_time / wall) if wall > 0 else math.inf,
        duration=float(sim_time),
        command=(speed, lateral, yaw_rate),
        mean_lateral_speed=float(mean_v[1]),
        mean_yaw_rate=float(mean_v[2]),
        strides=n_stride,
        strides_with_flight=int(with_flight),
        qp_failures=failures,
        log_dropped=int(log_stats.get("dropped", 0)),
        fall_reason=fall_reason,
        torque_limited_fraction=float(actuation.limited_fraction),
        keyframe=keyframe_used,
    )
