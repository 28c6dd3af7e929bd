"""Uncertainty for the trial campaign: uneven terrain, pushes, FSM clock jitter (the model-mismatch
sources are in ``sources.py``, which composes all of them).

Every source is seeded (a ``numpy.random.Generator``) so a trial is reproducible from its seed.

- ``build_model(terrain=True, path=None, joint_map=None)``: the MJCF (default the shipped one)
  edited at load time with ``mujoco.MjSpec`` (the file is not touched). With terrain, each foot
  stands on its own foothold: a plane on a mocap body (geoms ``terrain_left`` / ``terrain_right``,
  which the contact sensor and fall detector count as floor), and only that foot collides with it;
  the other bodies still collide with the flat floor (the world body's geoms). Feet and floor are
  found as the harness finds them (``modelmap.foot_geoms`` / ``floor_geoms``: by body, not by geom
  name), so any Cassie MJCF the harness accepts works, with its ``--joint-map``.
- ``Footholds``: a ``perturb`` hook that redraws a foot's foothold height, uniform in
  ±magnitude, once per swing (when the foot is clear above every possible height).
- ``Pushes``: force pulses on the pelvis (``d.xfrc_applied``), random direction in the plane.
- ``ClockJitter``: a time-varying FSM clock offset (piecewise linear, knots every ``knot`` s,
  uniform in ±magnitude), monotonic for magnitude < knot / 2. A constant offset would be absorbed by
  the controller (its clock starts at its first tick), so the jitter is what moves the predicted
  touchdowns against the real ones.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np

from . import model_path

#: Contact bits of the footholds: each foothold touches its own foot only.
_LEFT_BIT, _RIGHT_BIT = 4, 8
#: The controller joints whose bodies are the feet (``modelmap.JOINTS``).
FOOT_JOINTS = ("toe_left", "toe_right")


def foot_geoms(m: mujoco.MjModel, joint_map: dict | None = None) -> list[list[int]]:
    """Per foot (left, right), the contact-capable geoms of the foot body (``modelmap.foot_geoms``:
    the toe joint's body unless ``joint_map`` maps it otherwise)."""
    from .modelmap import foot_geoms as _feet
    return _feet(m, joint_map)


def ground_geoms(m: mujoco.MjModel, joint_map: dict | None = None) -> list[int]:
    """The floor (``modelmap.floor_geoms``: the world body's geoms and every ``terrain*`` geom)."""
    from .modelmap import floor_geoms
    return sorted(floor_geoms(m, joint_map))


def lowest_point(m: mujoco.MjModel, d: mujoco.MjData, g: int) -> float:
    """World z (m) of the lowest point of geom ``g`` (exact for spheres, capsules and boxes; the
    bounding sphere otherwise)."""
    z = float(d.geom_xpos[g][2])
    R = d.geom_xmat[g].reshape(3, 3)
    size = m.geom_size[g]
    typ = m.geom_type[g]
    if typ == mujoco.mjtGeom.mjGEOM_SPHERE:
        return z - size[0]
    if typ == mujoco.mjtGeom.mjGEOM_CAPSULE:
        return z - abs(R[2, 2]) * size[1] - size[0]
    if typ == mujoco.mjtGeom.mjGEOM_BOX:
        return z - float(np.abs(R[2]) @ size)
    return z - float(m.geom_rbound[g])


def build_spec(terrain: bool = True, path: str | Path | None = None) -> mujoco.MjSpec:
    """The MJCF at ``path`` (default the shipped model) as an ``MjSpec``, with the two mocap
    foothold bodies if ``terrain`` (their collision bits are set by ``build_model``)."""
    spec = mujoco.MjSpec.from_file(str(path or model_path("mjcf")))
    if terrain:
        floors = [g for g in spec.worldbody.geoms if g.type == mujoco.mjtGeom.mjGEOM_PLANE]
        ref = floors[0] if floors else None
        for side, bit in (("left", _LEFT_BIT), ("right", _RIGHT_BIT)):
            body = spec.worldbody.add_body(name=f"terrain_{side}_body", mocap=True, pos=[0, 0, 0])
            g = body.add_geom(name=f"terrain_{side}", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                              contype=bit, conaffinity=0, condim=3,
                              rgba=[0.5, 0.6, 0.5, 0.3] if side == "left" else [0.6, 0.5, 0.5, 0.3])
            if ref is not None:  # the floor's own contact parameters
                g.friction, g.solref, g.solimp = list(ref.friction), list(ref.solref), list(ref.solimp)
    return spec


def build_model(terrain: bool = True, path: str | Path | None = None, joint_map: dict | None = None) -> mujoco.MjModel:
    """The compiled model; with ``terrain``, each foot (found by ``foot_geoms``) collides only
    with its own foothold, and the floor (the world body's other geoms) no longer with the feet."""
    m = build_spec(terrain, path).compile()
    if terrain:
        feet = foot_geoms(m, joint_map)
        holds = {mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"terrain_{s}") for s in ("left", "right")}
        for g in ground_geoms(m, joint_map):
            if g not in holds:
                m.geom_contype[g] &= ~(_LEFT_BIT | _RIGHT_BIT)
                m.geom_conaffinity[g] &= ~(_LEFT_BIT | _RIGHT_BIT)
        for gs, bit in zip(feet, (_LEFT_BIT, _RIGHT_BIT)):
            for g in gs:
                m.geom_contype[g], m.geom_conaffinity[g] = 0, bit
    return m


class Footholds:
    """Redraws each foot's foothold height (uniform in ±magnitude, m) once per swing after ``start`` s."""

    def __init__(self, m: mujoco.MjModel, rng: np.random.Generator, magnitude: float, start: float = 1.0,
                 clearance: float = 0.02, joint_map: dict | None = None):
        self.rng, self.magnitude, self.start, self.clearance = rng, magnitude, start, clearance
        self.feet = foot_geoms(m, joint_map)
        self.mocap = [m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"terrain_{s}_body")]
                      for s in ("left", "right")]
        self.down = [True, True]  # the foot has been near its foothold since the last redraw
        self.heights: list[tuple[float, int, float]] = []  # (t, foot, height)

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData, t: float) -> None:
        if t < self.start or self.magnitude <= 0:
            return
        for k in range(2):
            z = min(lowest_point(m, d, g) for g in self.feet[k])
            h = d.mocap_pos[self.mocap[k]][2]
            if not self.down[k]:
                self.down[k] = z - h < self.clearance
            elif z > self.magnitude + self.clearance:  # clear of any height it may be given
                new = float(self.rng.uniform(-self.magnitude, self.magnitude))
                d.mocap_pos[self.mocap[k]][2] = new
                self.heights.append((t, k, new))
                self.down[k] = False


class Pushes:
    """Horizontal force pulses of ``magnitude`` N on the pelvis, ``width`` s long, one every
    0.5–1.5 s (uniform) after ``start`` s, in a uniformly random direction."""

    def __init__(self, m: mujoco.MjModel, rng: np.random.Generator, magnitude: float, start: float = 2.0,
                 width: float = 0.1):
        self.rng, self.magnitude, self.width = rng, magnitude, width
        free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if not free:
            raise KeyError("the model has no free joint for the pelvis")
        self.body = int(m.jnt_bodyid[free[0]])  # the pelvis: the floating base's body
        self.next = start + float(rng.uniform(0.0, 0.5))
        self.until = -1.0
        self.force = np.zeros(3)

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData, t: float) -> None:
        if self.magnitude <= 0:
            return
        if t >= self.next:
            a = float(self.rng.uniform(0, 2 * math.pi))
            self.force = self.magnitude * np.array([math.cos(a), math.sin(a), 0.0])
            self.until = t + self.width
            self.next = t + float(self.rng.uniform(0.5, 1.5))
        d.xfrc_applied[self.body, :3] = self.force if t < self.until else 0.0


class ClockJitter:
    """FSM clock offset δ(t): 0 before ``start``, then linear between knots every ``knot`` s with
    values uniform in ±magnitude (s). The controller sees t + δ(t)."""

    def __init__(self, rng: np.random.Generator, magnitude: float, duration: float, start: float = 2.0,
                 knot: float = 0.2):
        if magnitude >= knot / 2:
            raise ValueError(f"clock jitter {magnitude} s must be < knot/2 = {knot / 2} s (monotonic clock)")
        n = int(math.ceil(max(0.0, duration - start) / knot)) + 2
        self.t = start + knot * np.arange(n)
        self.v = rng.uniform(-magnitude, magnitude, n) if magnitude > 0 else np.zeros(n)
        self.v[0] = 0.0

    def __call__(self, t: float) -> float:
        return float(np.interp(t, self.t, self.v, left=0.0))


class Chain:
    """Several ``perturb`` hooks in order."""

    def __init__(self, *hooks):
        self.hooks = [h for h in hooks if h is not None]

    def __call__(self, m, d, t):
        for h in self.hooks:
            h(m, d, t)
