"""Uncertainty for the trial campaign: uneven terrain, model error, pushes, FSM clock jitter.

Every source is seeded (a ``numpy.random.Generator``) so a trial is reproducible from its seed.

- ``build_model(terrain=True, mass_scale=1, inertia_scale=1, stiffness_scale=1)``: the shipped
  MJCF edited at load time with ``mujoco.MjSpec`` (``models/cassie/cassie.xml`` is not touched).
  With terrain, each foot stands on its own foothold: a plane on a mocap body (geoms
  ``terrain_left`` / ``terrain_right``, which the contact sensor and fall detector count as floor),
  and only that foot collides with it; the other bodies still collide with the flat ``floor``.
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

import mujoco
import numpy as np

from . import model_path

#: Contact bits: the flat floor touches non-foot bodies only; each foothold touches its foot only.
_FLOOR_BIT, _LEFT_BIT, _RIGHT_BIT = 2, 4, 8
#: Spring joints whose stiffness the model-error source scales.
SPRINGS = [f"{j}_{s}" for s in ("left", "right") for j in ("knee_joint", "ankle_spring_joint")]


def build_model(terrain: bool = True, mass_scale: float = 1.0, inertia_scale: float = 1.0,
                stiffness_scale: float = 1.0) -> mujoco.MjModel:
    """The Cassie model with per-foot mocap footholds (if ``terrain``) and scaled pelvis mass,
    pelvis inertia and spring stiffness."""
    spec = mujoco.MjSpec.from_file(str(model_path("mjcf")))
    if terrain:
        spec.geom("floor").contype = _FLOOR_BIT
        for side, bit in (("left", _LEFT_BIT), ("right", _RIGHT_BIT)):
            spec.geom(f"foot_{side}").conaffinity = bit
            body = spec.worldbody.add_body(name=f"terrain_{side}_body", mocap=True, pos=[0, 0, 0])
            body.add_geom(name=f"terrain_{side}", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05],
                          contype=bit, conaffinity=0, condim=3, friction=[0.8, 0.005, 0.0001],
                          rgba=[0.5, 0.6, 0.5, 0.3] if side == "left" else [0.6, 0.5, 0.5, 0.3])
    m = spec.compile()
    pelvis = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
    m.body_mass[pelvis] *= mass_scale
    m.body_inertia[pelvis] *= inertia_scale
    for j in SPRINGS:
        m.jnt_stiffness[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, j)] *= stiffness_scale
    return m


class Footholds:
    """Redraws each foot's foothold height (uniform in ±magnitude, m) once per swing after ``start`` s."""

    def __init__(self, m: mujoco.MjModel, rng: np.random.Generator, magnitude: float, start: float = 1.0,
                 clearance: float = 0.02):
        self.rng, self.magnitude, self.start, self.clearance = rng, magnitude, start, clearance
        self.feet = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f"foot_{s}") for s in ("left", "right")]
        self.mocap = [m.body_mocapid[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"terrain_{s}_body")]
                      for s in ("left", "right")]
        self.radius = float(m.geom_size[self.feet[0]][0])
        self.down = [True, True]  # the foot has been near its foothold since the last redraw
        self.heights: list[tuple[float, int, float]] = []  # (t, foot, height)

    def __call__(self, m: mujoco.MjModel, d: mujoco.MjData, t: float) -> None:
        if t < self.start or self.magnitude <= 0:
            return
        for k in range(2):
            z = d.geom_xpos[self.feet[k]][2] - self.radius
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
        self.body = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "pelvis")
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
