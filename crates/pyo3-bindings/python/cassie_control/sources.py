"""Composable uncertainty sources of the trial campaign.

A trial applies a list of ``(source, magnitude)`` pairs (any number, any order; the list is kept
sorted by name). Each source draws its randomness from its own generator seeded by
``(seed, source id, magnitude)`` only, so the same seed gives the same terrain, pushes, jitter or
model error whatever else the trial composes and whatever the controller condition: conditions pair
exactly. ``build(sources, seed, duration)`` returns the compiled model, the ``perturb`` hook, the
FSM clock offset and the draws (recorded in the trial's JSON line).

Sources (``SOURCES``; magnitude units in brackets):

- ``none``: nothing.
- ``terrain`` [m]: foothold height uniform in ±magnitude, redrawn once per swing (``terrain.Footholds``).
- ``timing`` [s]: FSM clock jitter, piecewise linear with knots every 0.2 s uniform in ±magnitude
  (``terrain.ClockJitter``).
- ``push`` [N]: horizontal force pulses of this size on the pelvis, 0.1 s long, every 0.5–1.5 s.
- ``payload`` [kg]: a point mass added to the pelvis (the floating base's body) at a point drawn
  uniformly in the box ±``PAYLOAD_BOX`` about the pelvis's centre of mass (a payload is never
  mounted exactly there): the body's mass, centre of mass and rotational inertia (parallel axes)
  change with it, so each seed is a different loaded robot.
- ``mass`` [fraction]: every body's mass and rotational inertia scaled by its own factor, uniform in
  1 ± magnitude (the same factor for a body's mass and inertia, so the body stays physical).
- ``stiffness`` [fraction]: every spring joint's stiffness (knee and heel springs, ``SPRINGS``)
  scaled by its own factor, uniform in 1 ± magnitude.
- ``contact`` [s]: the foot/floor contact time constant: ``solref = (magnitude, 1)`` (critically
  damped) on every foot geom, floor plane and foothold, so every foot contact has it.
  Deterministic. MuJoCo needs it ≥ 2 × timestep (0.001 s at 0.5 ms).
- ``height`` [m]: start pelvis height shifted by δz uniform in ±magnitude, with the feet still flat
  on the floor where the ``stand`` keyframe puts them: hip pitch, knee, tarsus and toe of both
  legs are re-solved (Gauss–Newton) for the feet's pose and the rods' lengths; the keyframe is
  edited in the compiled model.
- ``delay`` [s]: actuation delay added to the run's ``realism.Realism`` (Agility's 3 ms in
  ``hardware``), in whole 1 ms control ticks. Deterministic. Not a model edit: the trial harness
  applies it with ``with_delay``. At 2.5 m/s the gait falls at +2 ms (docs/experiments.md,
  "Actuation delay").
- ``loss`` [s]: bursts of lost packets, each this long, starting every 2–6 s (uniform) from 1–5 s
  on: in a burst the state estimator gets no sample, the controller does not tick and the motors
  keep its last command (the robot link drops packets: bursts of 9–13 ms, a few a minute, in the
  binary's runs against the bridge). Needs the estimator (``--state est`` or ``robot``).
- ``accel_bias`` [m/s²]: the simulated IMU's constant accelerometer bias, each axis (IMU frame)
  uniform in ±magnitude, in place of ``estimation.ACCEL_BIAS`` (the same bias in every trial
  otherwise). The horizontal bias is barely observable when running straight and tilts the
  estimate (0.06 m/s² ≈ 6 mrad of pitch), which moves one foot's estimated height against the
  other's. Needs the estimator (``--state est`` or ``robot``).
- ``gyro_bias`` [rad/s]: the same for the gyro's constant bias (in place of ``estimation.GYRO_BIAS``).
  Needs the estimator.
- ``model`` [fraction]: the earlier campaigns' composite, kept as shorthand: ``mass`` and
  ``stiffness`` at the same magnitude.

Every edit finds its parts by structure (the free joint's body, the toe joints' bodies, the world
body's planes, the controller's joint names) rather than by geom name, so any Cassie MJCF the
harness accepts works.
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Iterable, Sequence

import mujoco
import numpy as np

from . import terrain as T

#: Source name -> (fixed id for seeding, unit). Ids never change: they seed the draws.
SOURCES: dict[str, tuple[int, str]] = {
    "none": (0, ""), "terrain": (1, "m"), "timing": (2, "s"), "push": (3, "N"), "model": (4, "×"),
    "payload": (5, "kg"), "mass": (6, "×"), "stiffness": (7, "×"), "contact": (8, "s"), "height": (9, "m"),
    "delay": (10, "s"), "loss": (11, "s"), "accel_bias": (12, "m/s²"), "gyro_bias": (13, "rad/s"),
}
#: Sources that bias the estimator's simulated IMU (named as ``EstimatorObserver``'s arguments).
IMU_BIAS_SOURCES = ("accel_bias", "gyro_bias")
#: The control period the ``delay`` source counts in (s).
TICK = 1e-3
#: Half-widths (m) of the box about the pelvis's centre of mass, in the pelvis frame, where the
#: ``payload`` source puts its point mass.
PAYLOAD_BOX = (0.05, 0.05, 0.05)
#: Spring joints (the controller's names) whose stiffness ``stiffness`` scales.
SPRINGS = [f"{j}_{s}" for s in ("left", "right") for j in ("knee_joint", "ankle_spring_joint")]


def parse(text: str) -> list[tuple[str, float]]:
    """``"terrain=0.03+timing=0.03"`` (or ``none``) -> sorted ``[(name, magnitude)]``; a clear
    error naming an unknown source or a bad magnitude."""
    out = []
    for part in text.replace(" ", "").split("+"):
        if not part:
            continue
        name, _, mag = part.partition("=")
        if name not in SOURCES:
            raise ValueError(f"unknown source {name!r} (one of {', '.join(SOURCES)})")
        try:
            value = float(mag) if mag else 0.0
        except ValueError:
            raise ValueError(f"source {name!r}: magnitude {mag!r} is not a number") from None
        if name != "none" and not (value > 0 and np.isfinite(value)):
            raise ValueError(f"source {name!r}: magnitude must be > 0, got {mag!r}")
        if name == "delay":
            delay_ticks(value)
        out.append((name, value))
    return normalise(out)


def normalise(sources: Iterable[Sequence]) -> list[tuple[str, float]]:
    """Sorted by name, ``none`` dropped when other sources are present, duplicates refused."""
    out = sorted((str(n), float(m)) for n, m in sources)
    names = [n for n, _ in out]
    if len(set(names)) != len(names):
        raise ValueError(f"a source appears twice in {out}")
    real = [(n, m) for n, m in out if n != "none"]
    return real or [("none", 0.0)]


def label(sources: Sequence[Sequence]) -> str:
    """The canonical text of a source list (``parse`` reads it back)."""
    return "+".join(n if n == "none" else f"{n}={m:g}" for n, m in normalise(sources))


def describe(name: str, mag: float) -> str:
    """Human-readable magnitude."""
    return {
        "none": lambda: "none",
        "terrain": lambda: f"terrain ±{mag * 100:g} cm",
        "timing": lambda: f"timing ±{mag * 1000:g} ms",
        "push": lambda: f"push {mag:g} N",
        "model": lambda: f"model ×(1 ± {mag:g})",
        "payload": lambda: f"payload +{mag:g} kg",
        "mass": lambda: f"mass ×(1 ± {mag:g})",
        "stiffness": lambda: f"springs ×(1 ± {mag:g})",
        "contact": lambda: f"contact τ {mag * 1000:g} ms",
        "height": lambda: f"start height ±{mag * 100:g} cm",
        "delay": lambda: f"delay +{mag * 1000:g} ms",
        "loss": lambda: f"sample loss {mag * 1000:g} ms bursts",
        "accel_bias": lambda: f"accelerometer bias ±{mag:g} m/s²",
        "gyro_bias": lambda: f"gyro bias ±{mag:g} rad/s",
    }[name]()


def delay_ticks(seconds: float) -> int:
    """The ``delay`` source's magnitude in control ticks; a clear error unless it is a whole,
    positive number of ``TICK``."""
    ticks = int(round(seconds / TICK))
    if ticks < 1 or abs(ticks * TICK - seconds) > 1e-9:
        raise ValueError(f"source 'delay': magnitude must be a whole number of {TICK * 1e3:g} ms control ticks, got {seconds!r} s")
    return ticks


def with_delay(realism, seconds: float):
    """``realism`` (a ``realism.Realism``) with ``seconds`` more actuation delay (``delay`` source)."""
    return dataclasses.replace(realism, latency_ticks=realism.latency_ticks + delay_ticks(seconds)).validate()


def describe_all(sources: Sequence[Sequence]) -> str:
    return " + ".join(describe(n, m) for n, m in normalise(sources))


def rng(seed: int, source: str, magnitude: float) -> np.random.Generator:
    """The generator of one source in one trial: seeded by (seed, source id, magnitude in µunits)."""
    return np.random.default_rng([int(seed), SOURCES[source][0], int(round(magnitude * 1e6))])


@dataclasses.dataclass
class Built:
    """A trial's model and hooks."""

    model: mujoco.MjModel
    perturb: Callable | None
    clock_offset: float | Callable[[float], float]
    draws: dict
    #: Intervals [t0, t1) (s) in which the estimator gets no sensor sample (``loss``).
    lost_samples: list = dataclasses.field(default_factory=list)

    def imu_biases(self) -> dict:
        """The simulated IMU's drawn biases (``accel_bias`` m/s², ``gyro_bias`` rad/s, IMU frame)
        as ``EstimatorObserver`` keyword arguments; the sources not composed are left out."""
        return {k: self.draws[k] for k in IMU_BIAS_SOURCES if k in self.draws}


def _free_body(m: mujoco.MjModel) -> int:
    free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
    if not free:
        raise KeyError("the model has no free joint for the pelvis")
    return int(m.jnt_bodyid[free[0]])


def _joint(m: mujoco.MjModel, name: str, joint_map: dict | None) -> int:
    """Id of the controller joint ``name`` in the model (``modelmap`` names; ModelMapError if absent)."""
    from .modelmap import JOINTS, JointMap
    return int(JointMap(m, joint_map).ids[JOINTS.index(name)])


def _point_inertia(d: np.ndarray) -> np.ndarray:
    """The inertia of a unit point mass at ``d`` about the origin: |d|² E − d dᵀ."""
    return float(d @ d) * np.eye(3) - np.outer(d, d)


def apply_payload(m: mujoco.MjModel, gen: np.random.Generator, kg: float) -> dict:
    """Adds a point mass of ``kg`` to the pelvis body at ``r`` from its centre of mass, r uniform
    in ±``PAYLOAD_BOX`` (pelvis frame). The body's mass, centre of mass (``body_ipos``) and
    principal inertia (``body_inertia``, ``body_iquat``) become those of the combined body."""
    b = _free_body(m)
    r = gen.uniform(-1.0, 1.0, 3) * np.asarray(PAYLOAD_BOX)
    M, c = float(m.body_mass[b]), m.body_ipos[b].copy()
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, m.body_iquat[b])
    R = R.reshape(3, 3)
    inertia = R @ np.diag(m.body_inertia[b]) @ R.T  # about c, pelvis frame
    p = c + r
    total = M + kg
    c_new = (M * c + kg * p) / total
    inertia = inertia + M * _point_inertia(c - c_new) + kg * _point_inertia(p - c_new)
    principal, axes = np.linalg.eigh(inertia)
    if np.linalg.det(axes) < 0:
        axes[:, 0] = -axes[:, 0]
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, axes.reshape(-1))
    m.body_mass[b] = total
    m.body_ipos[b] = c_new
    m.body_inertia[b] = principal
    m.body_iquat[b] = q
    return {"payload_kg": float(kg), "payload_offset": [round(float(x), 9) for x in r], "pelvis_mass": float(total)}


def apply_mass(m: mujoco.MjModel, gen: np.random.Generator, mag: float) -> dict:
    """Every body's (id ≥ 1) mass and inertia × its own U(1 − mag, 1 + mag)."""
    s = gen.uniform(1 - mag, 1 + mag, m.nbody - 1)
    m.body_mass[1:] *= s
    m.body_inertia[1:] *= s[:, None]
    return {"mass_scales": [round(float(x), 6) for x in s]}


def apply_stiffness(m: mujoco.MjModel, gen: np.random.Generator, mag: float, joint_map: dict | None = None) -> dict:
    """Every spring joint's stiffness × its own U(1 − mag, 1 + mag)."""
    s = gen.uniform(1 - mag, 1 + mag, len(SPRINGS))
    for j, x in zip(SPRINGS, s):
        m.jnt_stiffness[_joint(m, j, joint_map)] *= x
    return {"stiffness_scales": [round(float(x), 6) for x in s]}


def apply_contact(m: mujoco.MjModel, tau: float, joint_map: dict | None = None) -> dict:
    """Foot/floor contacts get ``solref = (tau, 1)``: set on the foot geoms, the floor planes and
    the footholds (MuJoCo mixes the two geoms' solref; equal values give that value)."""
    if tau < 2 * m.opt.timestep and not (m.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_REFSAFE):
        raise ValueError(f"contact time constant {tau} s is below 2 × timestep = {2 * m.opt.timestep} s "
                         "(MuJoCo would clamp it)")
    gs = [g for feet in T.foot_geoms(m, joint_map) for g in feet] + T.ground_geoms(m, joint_map)
    for g in gs:
        m.geom_solref[g] = (tau, 1.0)
    return {"contact_tau": float(tau)}


#: Controller joints the ``height`` source leaves as they are (the rest of each leg is re-solved).
HEIGHT_FIXED = [f"{j}_{s}" for s in ("left", "right") for j in ("hip_roll", "hip_yaw", "knee_joint", "ankle_spring_joint")]


def _height_residual(m, d, feet, target, eq_rows, eq_target):
    mujoco.mj_fwdPosition(m, d)
    r = []
    for body, (p0, q0) in zip(feet, target):
        r.extend(d.xpos[body] - p0)
        q_now, dq = np.zeros(4), np.zeros(3)
        mujoco.mju_mat2Quat(q_now, d.xmat[body])
        mujoco.mju_subQuat(dq, q_now, q0)
        r.extend(0.1 * dq)  # 0.1 m per rad: comparable with the position residual
    r.extend(d.efc_pos[eq_rows] - eq_target)
    return np.array(r)


def apply_height(m: mujoco.MjModel, gen: np.random.Generator, mag: float, joint_map: dict | None = None) -> dict:
    """Start pelvis height + δz, δz ~ U(−mag, mag): the start keyframe's (``stand``, else the
    model's first) pelvis moved up by δz and the legs re-solved (Gauss–Newton on every dof except
    the pelvis, hip roll and yaw and the two springs: hip pitch, knee, tarsus, toe and any rod or
    crank joint the model has) so each foot body keeps its keyframe pose and every equality
    constraint (the rods: tendon or connect) its keyframe residual. The keyframe is edited in the
    compiled model. Raises if the model has no keyframe or the solve leaves > 1 mm of residual."""
    from .modelmap import JOINTS, JointMap, keyframe_id

    dz = float(gen.uniform(-mag, mag))
    key = keyframe_id(m, None)
    if key < 0:
        raise KeyError("the height source needs a start keyframe in the model (stand, or any)")
    jm = JointMap(m, joint_map)
    d = mujoco.MjData(m)
    d.qpos[:] = m.key_qpos[key]
    mujoco.mj_fwdPosition(m, d)
    feet = [int(m.jnt_bodyid[jm.ids[JOINTS.index(j)]]) for j in T.FOOT_JOINTS]
    target = []
    for b in feet:
        q0 = np.zeros(4)
        mujoco.mju_mat2Quat(q0, d.xmat[b])
        target.append((d.xpos[b].copy(), q0))
    eq_rows = np.flatnonzero(d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY)
    eq_target = d.efc_pos[eq_rows].copy()
    fixed = {int(m.jnt_dofadr[jm.ids[JOINTS.index(j)]]) for j in HEIGHT_FIXED}
    fixed |= set(range(int(jm.base_v), int(jm.base_v) + 6))
    free_dofs = [i for i in range(m.nv) if i not in fixed]
    q_start = d.qpos.copy()
    q_start[jm.base_q + 2] += dz
    x = np.zeros(len(free_dofs))

    def at(xv):
        dq = np.zeros(m.nv)
        dq[free_dofs] = xv
        q = q_start.copy()
        mujoco.mj_integratePos(m, q, dq, 1.0)
        d.qpos[:] = q
        return _height_residual(m, d, feet, target, eq_rows, eq_target)

    for _ in range(30):
        r = at(x)
        if np.max(np.abs(r)) < 1e-9:
            break
        J = np.zeros((len(r), len(x)))
        h = 1e-6
        for i in range(len(x)):
            xi = x.copy()
            xi[i] += h
            J[:, i] = (at(xi) - r) / h
        x = x - np.linalg.lstsq(J, r, rcond=None)[0]
    r = at(x)
    if np.max(np.abs(r)) > 1e-3:
        raise ValueError(f"start height {dz:+.3f} m: the legs cannot keep the feet and rods "
                         f"(residual {np.max(np.abs(r)):.2g})")
    m.key_qpos[key] = d.qpos
    return {"start_dz": round(dz, 6), "start_height": float(d.qpos[jm.base_q + 2])}


def build(sources: Sequence[Sequence], seed: int, duration: float, path=None, joint_map: dict | None = None) -> Built:
    """The trial's model, ``perturb`` hook, clock offset and draws for the composed ``sources``."""
    srcs = normalise(sources)
    names = dict(srcs)
    if "model" in names:  # shorthand: mass and stiffness at the same magnitude
        mag = names.pop("model")
        for n in ("mass", "stiffness"):
            if n in names:
                raise ValueError(f"'model' already includes {n!r}")
        expanded = [("mass", mag), ("stiffness", mag)]
    else:
        expanded = []
    items = sorted([(n, m) for n, m in names.items() if n != "none"] + expanded)
    m = T.build_model(terrain="terrain" in names, path=path, joint_map=joint_map)
    draws: dict = {}
    hooks, offset = [], 0.0
    for name, mag in items:
        gen = rng(seed, name, mag)  # "model=x" draws exactly as "mass=x+stiffness=x"
        if name == "payload":
            draws.update(apply_payload(m, gen, mag))
        elif name == "mass":
            draws.update(apply_mass(m, gen, mag))
        elif name == "stiffness":
            draws.update(apply_stiffness(m, gen, mag, joint_map))
        elif name == "contact":
            draws.update(apply_contact(m, mag, joint_map))
        elif name == "height":
            draws.update(apply_height(m, gen, mag, joint_map))
        elif name == "terrain":
            hooks.append(T.Footholds(m, gen, mag, joint_map=joint_map))
        elif name == "push":
            hooks.append(T.Pushes(m, gen, mag))
        elif name == "timing":
            offset = T.ClockJitter(gen, mag, duration)
        elif name == "delay":
            draws["extra_delay_s"] = mag  # applied to the run's Realism by the caller (with_delay)
        elif name == "loss":
            lost = loss_bursts(gen, mag, duration)
            draws["loss_bursts"] = len(lost)
        elif name == "accel_bias":
            draws["accel_bias"] = [round(float(x), 4) for x in gen.uniform(-mag, mag, 3)]
        elif name == "gyro_bias":
            draws["gyro_bias"] = [round(float(x), 6) for x in gen.uniform(-mag, mag, 3)]
    mujoco.mj_setConst(m, mujoco.MjData(m))  # subtree masses etc. after the mass edits
    perturb = None if not hooks else hooks[0] if len(hooks) == 1 else T.Chain(*hooks)
    return Built(m, perturb, offset, draws, lost if "loss" in names else [])


def loss_bursts(gen: np.random.Generator, length: float, duration: float) -> list[tuple[float, float]]:
    """The ``loss`` source's bursts [t0, t0 + length): the first after 1–5 s, then every 2–6 s."""
    out, t = [], 1.0 + float(gen.uniform(0.0, 4.0))
    while t < duration:
        out.append((round(t, 6), round(t + length, 6)))
        t += length + float(gen.uniform(2.0, 6.0))
    return out
