"""How a MuJoCo model of Cassie maps onto the controller: joints, actuators, feet, floor, IMU.

``ModelMap(m, names)`` reads a model as it is (issue 12): the 16 controller joints by name, the 10
motors with their own ``gear`` (joint torque τ becomes ``ctrl = τ / gear``), the feet as every
geom of the two foot bodies (by default the bodies of the two toe joints), the floor as every geom
of the world body plus geoms named ``terrain*``, the IMU site and its gyro/accelerometer sensors.
Anything missing is a ``ModelMapError`` naming it (the ``run`` command exits with code 2).

``names`` (the ``--joint-map`` file): top-level strings map joints and actuators, ``{our name:
model name}`` (the old flat form). Optional sub-tables map other objects: ``[body]`` (``toe_left``,
``toe_right``: the foot bodies), ``[geom]`` (``foot_left``, ``foot_right``, ``floor``: a name or a
list of names, replacing the body/world rule), ``[site]`` (``imu``), ``[sensor]`` (``imu_gyro``,
``imu_accel``), and ``[joint]``/``[actuator]`` (the same as top level, when names would clash).
"""

from __future__ import annotations

from typing import Sequence

import mujoco
import numpy as np

#: The model's joint names in the controller's order (q[7:], v[6:]).
JOINTS = [f"{j}_{side}" for side in ("left", "right") for j in (
    "hip_roll", "hip_yaw", "hip_pitch", "knee", "knee_joint", "ankle_joint", "ankle_spring_joint", "toe")]
#: Motor (actuator) names in the controller's (Agility's) motor order, and their joints.
MOTORS = [f"{j}_{side}_motor" for side in ("left", "right") for j in ("hip_roll", "hip_yaw", "hip_pitch", "knee", "toe")]
MOTOR_JOINTS = [n[: -len("_motor")] for n in MOTORS]
_OBJ = mujoco.mjtObj


class ModelMapError(KeyError):
    """A joint, actuator, body, geom, site, sensor or keyframe the harness needs is missing."""

    def __str__(self) -> str:  # KeyError would print the repr of the message
        return str(self.args[0]) if self.args else "model map error"


def _section(names: dict | None, kind: str) -> dict:
    names = names or {}
    sec = names.get(kind, {})
    return sec if isinstance(sec, dict) else {}


def _lookup(names: dict | None, kind: str, ours: str, top_level: bool = False):
    """The model's name for ``ours`` (the kind's sub-table first, then the flat top level)."""
    sec = _section(names, kind)
    if ours in sec:
        return sec[ours]
    if top_level and names and isinstance(names.get(ours), str):
        return names[ours]
    return ours


def _id(m: mujoco.MjModel, obj, name: str, what: str, ours: str) -> int:
    i = mujoco.mj_name2id(m, obj, name)
    if i < 0:
        hint = "" if name == ours else f" (controller {what} {ours!r})"
        raise ModelMapError(f"{what} {name!r}{hint} not in the model; map it in --joint-map")
    return i


class JointMap:
    """Maps a MuJoCo model's joints onto the controller's order (q[7:], v[6:])."""

    def __init__(self, m: mujoco.MjModel, names: dict | None = None):
        self.qpos = np.zeros(16, dtype=int)
        self.qvel = np.zeros(16, dtype=int)
        self.ids = np.zeros(16, dtype=int)
        for k, j in enumerate(JOINTS):
            name = _lookup(names, "joint", j, top_level=True)
            jid = _id(m, _OBJ.mjOBJ_JOINT, name, "joint", j)
            if int(m.jnt_type[jid]) not in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
                raise ModelMapError(f"joint {name!r} (controller joint {j!r}) is not a hinge")
            self.ids[k] = jid
            self.qpos[k] = m.jnt_qposadr[jid]
            self.qvel[k] = m.jnt_dofadr[jid]
        free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        if not free:
            raise ModelMapError("the model has no free joint for the pelvis")
        self.base_q = m.jnt_qposadr[free[0]]
        self.base_v = m.jnt_dofadr[free[0]]
        self.base_body = m.jnt_bodyid[free[0]]

    def state(self, d: mujoco.MjData, q: np.ndarray, v: np.ndarray) -> None:
        q[:7] = d.qpos[self.base_q:self.base_q + 7]
        q[7:] = d.qpos[self.qpos]
        v[:6] = d.qvel[self.base_v:self.base_v + 6]
        v[6:] = d.qvel[self.qvel]


def actuator_map(m: mujoco.MjModel, motor_names: Sequence[str], names: dict | None = None) -> np.ndarray:
    """Index of each controller motor in the model's actuators (by name)."""
    out = []
    for n in motor_names:
        name = _lookup(names, "actuator", n, top_level=True)
        out.append(_id(m, _OBJ.mjOBJ_ACTUATOR, name, "actuator", n))
    return np.array(out, dtype=int)


def _geoms_by_name(m: mujoco.MjModel, value, what: str) -> list[int]:
    value = [value] if isinstance(value, str) else list(value)
    return [_id(m, _OBJ.mjOBJ_GEOM, g, "geom", what) for g in value]


def foot_geoms(m: mujoco.MjModel, names: dict | None = None, joints: JointMap | None = None) -> list[list[int]]:
    """Per foot (left, right): every contact-capable geom of the foot body. The foot body is
    ``[body] toe_left/right`` if mapped, else a body named ``toe_left/right``, else the body of the
    (mapped) toe joint. ``[geom] foot_left/right`` replaces the rule by names."""
    out = []
    for side in ("left", "right"):
        geoms = _section(names, "geom").get(f"foot_{side}")
        if geoms is not None:
            out.append(_geoms_by_name(m, geoms, f"foot_{side}"))
            continue
        mapped = _section(names, "body").get(f"toe_{side}")
        if mapped is not None:
            body = _id(m, _OBJ.mjOBJ_BODY, mapped, "body", f"toe_{side}")
        else:
            body = mujoco.mj_name2id(m, _OBJ.mjOBJ_BODY, f"toe_{side}")
            if body < 0:
                jm = joints or JointMap(m, names)
                body = int(m.jnt_bodyid[jm.ids[JOINTS.index(f"toe_{side}")]])
        found = [g for g in range(m.ngeom) if m.geom_bodyid[g] == body
                 and (m.geom_contype[g] != 0 or m.geom_conaffinity[g] != 0)]
        if not found:
            bname = mujoco.mj_id2name(m, _OBJ.mjOBJ_BODY, body)
            raise ModelMapError(f"foot body {bname!r} ({side}) has no geom that can touch the floor")
        out.append(found)
    return out


def floor_geoms(m: mujoco.MjModel, names: dict | None = None) -> set[int]:
    """Every geom of the world body, plus geoms named ``terrain*`` (or ``[geom] floor``)."""
    mapped = _section(names, "geom").get("floor")
    if mapped is not None:
        floor = set(_geoms_by_name(m, mapped, "floor"))
    else:
        floor = {g for g in range(m.ngeom) if m.geom_bodyid[g] == 0}
    floor |= {g for g in range(m.ngeom) if (mujoco.mj_id2name(m, _OBJ.mjOBJ_GEOM, g) or "").startswith("terrain")}
    if not floor:
        raise ModelMapError("the model has no floor: no geom on the world body and none named terrain*")
    return floor


class ContactSensor:
    """Which feet touch the floor, and whether anything else does (and what: ``last_other``)."""

    def __init__(self, m: mujoco.MjModel, names: dict | None = None, joints: JointMap | None = None):
        self.terrain = floor_geoms(m, names)
        self.feet = foot_geoms(m, names, joints)
        self._foot = {g: k for k, gs in enumerate(self.feet) for g in gs}
        self.last_other: int | None = None  # geom id of the last non-foot contact

    def read(self, d: mujoco.MjData) -> tuple[list[bool], bool]:
        feet = [False, False]
        other = False
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = c.geom1, c.geom2
            if g1 in self.terrain or g2 in self.terrain:
                g = g2 if g1 in self.terrain else g1
                k = self._foot.get(g)
                if k is not None:
                    feet[k] = True
                elif g not in self.terrain:
                    other = True
                    self.last_other = int(g)
        return feet, other


class ModelMap:
    """Everything the harness reads from a model: joints, actuators (with gears), feet, floor and
    the IMU. Built once; ``ModelMapError`` names the first thing missing."""

    def __init__(self, m: mujoco.MjModel, names: dict | None = None, motor_names: Sequence[str] = MOTORS,
                 need_imu: bool = False):
        self.names = names or {}
        self.joints = JointMap(m, names)
        self.act = actuator_map(m, motor_names, names)
        self.act_gear = m.actuator_gear[self.act, 0].astype(float)
        for a, g in zip(self.act, self.act_gear):
            if int(m.actuator_trntype[a]) != int(mujoco.mjtTrn.mjTRN_JOINT) or g <= 0:
                raise ModelMapError(f"actuator {mujoco.mj_id2name(m, _OBJ.mjOBJ_ACTUATOR, a)!r} must drive a joint "
                                    f"with a positive gear")
        # The speed of each motor's joint (the actuator's own transmission).
        self.motor_dof = m.jnt_dofadr[m.actuator_trnid[self.act, 0]].astype(int)
        self.contacts = ContactSensor(m, names, self.joints)
        self.imu_site = self.gyro_adr = self.accel_adr = None
        if need_imu:
            self.require_imu(m)

    def require_imu(self, m: mujoco.MjModel) -> None:
        """The IMU site and its gyro/accelerometer (for the estimator observer and the bridge)."""
        site = _lookup(self.names, "site", "imu")
        self.imu_site = _id(m, _OBJ.mjOBJ_SITE, site, "site", "imu")
        adr = {}
        for ours, typ in (("imu_gyro", mujoco.mjtSensor.mjSENS_GYRO), ("imu_accel", mujoco.mjtSensor.mjSENS_ACCELEROMETER)):
            name = _lookup(self.names, "sensor", ours)
            sid = _id(m, _OBJ.mjOBJ_SENSOR, name, "sensor", ours)
            if int(m.sensor_type[sid]) != int(typ) or m.sensor_dim[sid] != 3:
                raise ModelMapError(f"sensor {name!r} (controller sensor {ours!r}) is not a 3-axis {typ.name}")
            adr[ours] = int(m.sensor_adr[sid])
        self.gyro_adr, self.accel_adr = adr["imu_gyro"], adr["imu_accel"]

    def ctrl_of(self, tau: np.ndarray) -> np.ndarray:
        """Joint-side torques (N·m) → the actuators' controls (τ / gear)."""
        return tau / self.act_gear


def keyframe_id(m: mujoco.MjModel, keyframe: str | None) -> int:
    """``keyframe`` by name (ModelMapError if absent); None: ``stand`` if present, else the
    first keyframe, else −1 (no keyframe: solve a standing pose)."""
    if keyframe is not None:
        k = mujoco.mj_name2id(m, _OBJ.mjOBJ_KEY, keyframe)
        if k < 0:
            have = [mujoco.mj_id2name(m, _OBJ.mjOBJ_KEY, i) for i in range(m.nkey)]
            raise ModelMapError(f"keyframe {keyframe!r} not in the model (it has {have})")
        return k
    k = mujoco.mj_name2id(m, _OBJ.mjOBJ_KEY, "stand")
    return k if k >= 0 else (0 if m.nkey > 0 else -1)


def _lowest_foot_point(m: mujoco.MjModel, d: mujoco.MjData, feet: list[list[int]]) -> float:
    """Lowest world z of the foot geoms (capsules and spheres exact, others by bounding radius)."""
    low = np.inf
    for g in (g for gs in feet for g in gs):
        c, r, typ = d.geom_xpos[g], m.geom_size[g, 0], int(m.geom_type[g])
        if typ in (int(mujoco.mjtGeom.mjGEOM_CAPSULE), int(mujoco.mjtGeom.mjGEOM_CYLINDER)):
            axis = d.geom_xmat[g].reshape(3, 3)[:, 2] * m.geom_size[g, 1]
            z = min(c[2] + axis[2], c[2] - axis[2]) - r
        elif typ == int(mujoco.mjtGeom.mjGEOM_SPHERE):
            z = c[2] - r
        else:
            z = c[2] - m.geom_rbound[g]
        low = min(low, z)
    return float(low)


def stand_pose(m: mujoco.MjModel, d: mujoco.MjData, mm: ModelMap, joint_angles: np.ndarray) -> None:
    """A standing pose for a model without a keyframe, from our own kinematics: the 16 joint
    angles of cassie.toml's ``stand`` (solved by generate.py on our model), the model's other
    dofs (e.g. rods as bodies) solved by Gauss–Newton so its equality constraints close, pelvis
    level and lowered until the lowest foot point is at z = 0."""
    jm = mm.joints
    d.qpos[:] = m.qpos0
    d.qvel[:] = 0.0
    d.qpos[jm.base_q:jm.base_q + 7] = (0.0, 0.0, 1.5, 1.0, 0.0, 0.0, 0.0)
    d.qpos[jm.qpos] = joint_angles
    taken = set(range(jm.base_v, jm.base_v + 6)) | set(int(i) for i in jm.qvel)
    free = [i for i in range(m.nv) if i not in taken]
    if m.neq and free:
        def residual() -> np.ndarray:
            mujoco.mj_forward(m, d)
            rows = d.efc_type[:d.nefc] == mujoco.mjtConstraint.mjCNSTR_EQUALITY
            return d.efc_pos[:d.nefc][rows].copy()

        for _ in range(30):
            r = residual()
            if r.size == 0 or np.abs(r).max() < 1e-10:
                break
            jac = np.zeros((r.size, len(free)))
            q0 = d.qpos.copy()
            for k, i in enumerate(free):
                dv = np.zeros(m.nv)
                dv[i] = 1e-7
                mujoco.mj_integratePos(m, d.qpos, dv, 1.0)
                jac[:, k] = (residual() - r) / 1e-7
                d.qpos[:] = q0
            # rcond cuts the null directions (a ball-joint rod spinning about its own axis moves
            # no endpoint): with the default cut, the finite-difference noise in those singular
            # values (~1e-9) gave steps of 1e8 rad that stalled the solve 2 cm from closed.
            step = np.linalg.lstsq(jac, -r, rcond=1e-6)[0]
            dv = np.zeros(m.nv)
            dv[free] = step
            mujoco.mj_integratePos(m, d.qpos, dv, 1.0)
    mujoco.mj_forward(m, d)
    d.qpos[jm.base_q + 2] -= _lowest_foot_point(m, d, mm.contacts.feet)
    mujoco.mj_forward(m, d)


def initial_state(m: mujoco.MjModel, d: mujoco.MjData, mm: ModelMap, keyframe: str | None = None,
                  start_height: float | None = None) -> str:
    """Resets ``d`` to the start of a run; returns what was used (keyframe name or "stand_pose").
    ``keyframe``: by name (error if absent), None: ``stand``, else the first, else our stand
    pose. ``start_height``: the pelvis height (m, world z of the free joint) to start at."""
    import tomllib

    from . import model_path

    k = keyframe_id(m, keyframe)
    if k >= 0:
        mujoco.mj_resetDataKeyframe(m, d, k)
        used = mujoco.mj_id2name(m, _OBJ.mjOBJ_KEY, k) or f"keyframe {k}"
    else:
        mujoco.mj_resetData(m, d)
        table = tomllib.loads(model_path("table").read_text())
        stand_pose(m, d, mm, np.asarray(table["keyframe"]["stand"]["qpos"][7:], float))
        used = "stand_pose"
    if start_height is not None:
        if not np.isfinite(start_height) or start_height <= 0:
            raise ValueError(f"start_height must be a positive height (m), got {start_height!r}")
        d.qpos[mm.joints.base_q + 2] = start_height
    mujoco.mj_forward(m, d)
    return used
