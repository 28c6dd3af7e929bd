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

#: Pelvis height (m) below which the robot has fallen.
FALL_HEIGHT = 0.55
#: Simulation and control periods (s).
SIM_DT = 0.0005
CONTROL_DT = 0.001
#: The model's joint names in the controller's order (q[7:], v[6:]).
JOINTS = [f"{j}_{side}" for side in ("left", "right") for j in (
    "hip_roll", "hip_yaw", "hip_pitch", "knee", "knee_joint", "ankle_joint", "ankle_spring_joint", "toe")]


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


def _body_z_world(w: float, x: float, y: float, z: float) -> np.ndarray:
    """World z axis in the body frame (third row of R): ω_body · this = world yaw rate."""
    return np.array([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])


class JointMap:
    """Maps a MuJoCo model's joints and actuators onto the controller's order."""

    def __init__(self, m: mujoco.MjModel, names: dict[str, str] | None = None):
        names = names or {}
        self.qpos = np.zeros(16, dtype=int)
        self.qvel = np.zeros(16, dtype=int)
        for k, j in enumerate(JOINTS):
            jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, names.get(j, j))
            if jid < 0:
                raise KeyError(f"joint {names.get(j, j)!r} (controller joint {j!r}) not in the model")
            self.qpos[k] = m.jnt_qposadr[jid]
            self.qvel[k] = m.jnt_dofadr[jid]
        free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if not free:
            raise KeyError("the model has no free joint for the pelvis")
        self.base_q = m.jnt_qposadr[free[0]]
        self.base_v = m.jnt_dofadr[free[0]]
        self.base_body = m.jnt_bodyid[free[0]]

    def state(self, d: mujoco.MjData, q: np.ndarray, v: np.ndarray) -> None:
        q[:7] = d.qpos[self.base_q:self.base_q + 7]
        q[7:] = d.qpos[self.qpos]
        v[:6] = d.qvel[self.base_v:self.base_v + 6]
        v[6:] = d.qvel[self.qvel]


def actuator_map(m: mujoco.MjModel, motor_names: Sequence[str], names: dict[str, str] | None = None) -> np.ndarray:
    """Index of each controller motor in the model's actuators (by name)."""
    names = names or {}
    out = []
    for n in motor_names:
        aid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, names.get(n, n))
        if aid < 0:
            raise KeyError(f"actuator {names.get(n, n)!r} not in the model")
        out.append(aid)
    return np.array(out)


class ContactSensor:
    """Which feet touch the floor, and whether anything else does."""

    def __init__(self, m: mujoco.MjModel):
        self.floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self.feet = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{s}") for s in ("left", "right")]
        # The floor, plus every geom whose name starts with "terrain" (e.g. mocap footholds).
        self.terrain: set[int] = {self.floor} | {
            g for g in range(m.ngeom) if (mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, g) or "").startswith("terrain")}

    def read(self, d: mujoco.MjData) -> tuple[list[bool], bool]:
        feet = [False, False]
        other = False
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = c.geom1, c.geom2
            if g1 in self.terrain or g2 in self.terrain:
                g = g2 if g1 in self.terrain else g1
                if g == self.feet[0]:
                    feet[0] = True
                elif g == self.feet[1]:
                    feet[1] = True
                else:
                    other = True
        return feet, other


def simulate(duration: float = 10.0, speed: float = 1.0, lateral: float = 0.0, yaw_rate: float = 0.0,
             projection: bool | None = None, settings: str | None = None, model: str | Path | mujoco.MjModel | None = None,
             joint_map: dict[str, str] | None = None, on_tick: Callable | None = None,
             progress: bool = False, warmup: float = 2.0, keyframe: str = "stand",
             perturb: Callable[[mujoco.MjModel, mujoco.MjData, float], None] | None = None,
             stop_on_fall: bool = True, log: str | Path | None = None,
             observer: Callable | None = None, controller_time_offset: float | Callable[[float], float] = 0.0) -> Result:
    """Runs Cassie for ``duration`` s at the command (speed, lateral m/s, yaw rate rad/s).

    ``projection``: force the impact-invariant projection on or off (None: as in the settings).

    ``on_tick(t, controller, d)`` is called after every control tick (logging, plots);
    ``perturb(m, d, t)`` before every simulation step (terrain, pushes). Metrics of speed are taken
    after ``warmup`` s. ``log``: write every tick to this MCAP file (from Rust, off the loop).
    ``observer``: an object with ``start(m, d)`` and ``observe(m, d, t, q, v) -> (q, v)`` that
    replaces the true state the controller sees (e.g. the state estimator fed by simulated
    sensors; it is called every control tick with the true state, which it may ignore).
    ``controller_time_offset``: added to the time the controller sees (shifts the FSM clock
    against the real touchdowns); a function of t gives a time-varying offset (a constant one is
    absorbed by the controller, whose clock starts at its first tick). ``model``: a path, or an
    already compiled ``MjModel`` (e.g. built with ``mujoco.MjSpec``; geoms named ``terrain*``
    count as floor for the contact sensor and the fall detector).
    """
    m = model if isinstance(model, mujoco.MjModel) else mujoco.MjModel.from_xml_path(str(model or model_path("mjcf")))
    d = mujoco.MjData(m)
    key = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_KEY, keyframe)
    if key >= 0:
        mujoco.mj_resetDataKeyframe(m, d, key)
    mujoco.mj_forward(m, d)
    text = settings if settings is not None else Controller.default_settings()
    if projection is not None:
        text = with_projection(text, projection)
    ctrl = Controller(settings=text)
    if log is not None:
        Path(log).parent.mkdir(parents=True, exist_ok=True)
        ctrl.open_log(str(log))
    jm = JointMap(m, joint_map)
    act = actuator_map(m, ctrl.motor_names, joint_map)
    sensor = ContactSensor(m)
    q = np.zeros(23)
    v = np.zeros(22)
    steps_per_tick = int(round(CONTROL_DT / m.opt.timestep))
    n_ticks = int(round(duration / CONTROL_DT))
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=n_ticks, unit="tick", mininterval=0.5, leave=False)
    fell_at = None
    xs: list[tuple[float, float, float]] = []
    ts: list[float] = []
    air = []  # per tick: both feet off the ground
    failures = 0
    wall0 = time.perf_counter()
    u = np.zeros(10)
    if observer is not None:
        observer.start(m, d)
    for k in range(n_ticks):
        t = k * CONTROL_DT
        jm.state(d, q, v)
        feet, other = sensor.read(d)
        q_c, v_c = (q, v) if observer is None else observer.observe(m, d, t, q, v)
        u = ctrl.step(t + (controller_time_offset(t) if callable(controller_time_offset) else controller_time_offset), q_c, v_c, (speed, lateral, yaw_rate), contacts=(feet[0], feet[1]))
        if ctrl.last_status() not in ("solved", "almost_solved"):
            failures += 1
        d.ctrl[act] = u
        if on_tick is not None:
            on_tick(t, ctrl, d)
        for _ in range(steps_per_tick):
            if perturb is not None:
                perturb(m, d, d.time)
            mujoco.mj_step(m, d)
            if observer is not None and hasattr(observer, "sim_step"):
                observer.sim_step(m, d)  # e.g. the 2 kHz state estimator (cassie_control.estimation)
        pelvis = d.xpos[jm.base_body]
        if fell_at is None and (pelvis[2] < FALL_HEIGHT or other or not np.all(np.isfinite(d.qpos))):
            fell_at = t
            if stop_on_fall:
                break
        if t >= warmup:
            # Pelvis velocity in its heading (yaw) frame, and the yaw rate (world z).
            w, x, y, z = d.qpos[jm.base_q + 3:jm.base_q + 7]
            yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
            vw = d.qvel[jm.base_v:jm.base_v + 3]
            c, s_ = math.cos(yaw), math.sin(yaw)
            xs.append((c * vw[0] + s_ * vw[1], -s_ * vw[0] + c * vw[1], d.qvel[jm.base_v + 3:jm.base_v + 6] @ _body_z_world(w, x, y, z)))
            ts.append(t)
        air.append(not (feet[0] or feet[1]))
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
    # Strides after the warm-up, cut at the nominal touchdowns of the left foot.
    import tomllib
    gait = tomllib.loads(text).get("gait", {})
    stride = 2 * (gait.get("stance_duration", 0.30) + gait.get("flight_duration", 0.10))  # LS+LF+RS+RF (s)
    first = int(math.ceil(warmup / stride))
    n_stride = max(0, int(len(air) * CONTROL_DT / stride) - first)
    with_flight = 0
    for s in range(first, first + n_stride):
        seg = air[int(s * stride / CONTROL_DT):int((s + 1) * stride / CONTROL_DT)]
        best = run = 0  # longest both-feet-off interval in this stride
        for a in seg:
            run = run + 1 if a else 0
            best = max(best, run)
        with_flight += best * CONTROL_DT >= 0.05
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
    )
