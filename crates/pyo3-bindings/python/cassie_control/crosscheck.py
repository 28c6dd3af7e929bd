"""Cross-check of cassie_control's Rust dynamics against MuJoCo, on random states.

``python -m cassie_control crosscheck [--states N] [--seed S]`` prints a table and exits
non-zero when a quantity fails; ``tests/python/test_dynamics_vs_mujoco.py`` runs the same
:func:`run` and asserts on each row. The comparison logic lives only here.

States: seeded ``numpy.random.Generator``; joint angles uniform in MuJoCo's ``jnt_range``,
pelvis position uniform in ±2 m, a uniformly random unit quaternion, all 22 velocities uniform
in ±2, accelerations (for inverse dynamics only) uniform in ±5. The random joint angles do not
satisfy the rod closures; that does not matter for any of the comparisons.

Error measure per quantity: for each state, ``max|ours − mujoco| / max(1, max|mujoco|)``;
the table reports the worst state (relative) and the worst absolute error. Pass if the
relative error is ≤ the tolerance (1e-9 for every quantity).

MuJoCo references (all computed by MuJoCo from ``cassie.xml``, independent of our code):

==========================  =====================================================================
quantity                    MuJoCo reference
==========================  =====================================================================
total mass                  ``sum(body_mass)``
mass matrix                 ``mj_fullM`` after ``mj_forward``
bias h(q,v)                 ``qfrc_bias``
gravity g(q)                ``qfrc_bias`` of a second ``mj_forward`` at qvel = 0
inverse dynamics            ``mj_rne(flg_acc=1)`` with qacc = a, plus ``dof_armature·a``
                            (``mj_rne`` leaves armature out; our rnea includes it)
passive                     ``qfrc_passive``
body pose                   ``xpos``, ``xmat`` of all 19 bodies
frame (site) pose           ``site_xpos``, ``site_xmat`` of imu and the 4 contact sites
point Jacobian              ``mj_jac`` at 4 points per body (origin, COM, 2 fixed random points)
site Jacobian               ``mj_jacSite`` of all 9 sites (imu, contacts, rod ends)
point / site J̇·v            MuJoCo's own acceleration recursion: after ``mj_forward`` set
                            qacc = 0, call ``mj_rnePostConstraint`` (fills ``cacc``) and read
                            ``mj_objectAcceleration`` of the body frame (``mjOBJ_XBODY``; classical acceleration, world frame) with
                            gravity removed (MuJoCo seeds the world's cacc with −gravity); for a
                            body point r: a_o + α×r + ω×(ω×r) with ω from ``mj_objectVelocity``
rod residual                ``ten_length − 0.5012``
rod Jacobian                ``ten_J`` (sparse in MuJoCo 4: scattered with ``ten_J_rowadr``,
                            ``ten_J_rownnz``, ``ten_J_colind``)
rod J̇·v                     L̈ at qacc = 0 from the two rod sites' MuJoCo velocities and
                            accelerations (above): u·Δa + (|Δv|² − (u·Δv)²)/L
centre of mass              ``subtree_com[0]``
==========================  =====================================================================
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from typing import Iterable, Sequence

import numpy as np

TOL = 1e-9
ROD_LENGTH = 0.5012  # m, the achilles rod; our residual is L − ROD_LENGTH
CONTACT_SITES = ("toe_front_left", "toe_rear_left", "toe_front_right", "toe_rear_right")
FRAME_SITES = ("imu",) + CONTACT_SITES  # sites that are named frames in cassie_control
RODS = (("achilles_thigh_left", "achilles_heel_left"), ("achilles_thigh_right", "achilles_heel_right"))

# Row names, in table order (the pytest file parametrizes over these).
QUANTITIES = (
    "total mass",
    "mass matrix M(q)",
    "bias h(q,v)",
    "gravity g(q)",
    "inverse dynamics M a + h",
    "passive (springs+dampers)",
    "body position",
    "body rotation",
    "frame (site) position",
    "frame (site) rotation",
    "point Jacobian (mj_jac)",
    "site Jacobian (mj_jacSite)",
    "point Jdot*v (cacc)",
    "site Jdot*v (cacc)",
    "rod residual",
    "rod Jacobian (ten_J)",
    "rod Jdot*v",
    "centre of mass",
)


@dataclass
class Stat:
    """Running worst-case error of one quantity."""

    name: str
    tol: float = TOL
    max_abs: float = 0.0
    max_rel: float = 0.0
    count: int = 0  # number of compared arrays
    max_ref: float = 0.0  # largest |MuJoCo value| seen (shows the comparison is not vacuous)
    worst: str = ""  # where the worst relative error was seen

    def add(self, ours, ref, where: str = "") -> None:
        ours = np.asarray(ours, dtype=float)
        ref = np.asarray(ref, dtype=float)
        if ours.shape != ref.shape:
            raise ValueError(f"{self.name}: shape {ours.shape} vs MuJoCo {ref.shape} ({where})")
        err = float(np.max(np.abs(ours - ref))) if ours.size else 0.0
        if not np.isfinite(err):
            err = float("inf")
        scale = max(1.0, float(np.max(np.abs(ref))) if ref.size else 1.0)
        rel = err / scale
        self.count += 1
        self.max_abs = max(self.max_abs, err)
        self.max_ref = max(self.max_ref, float(np.max(np.abs(ref))) if ref.size else 0.0)
        if rel > self.max_rel or self.count == 1:
            self.max_rel = max(self.max_rel, rel)
            self.worst = where

    @property
    def passed(self) -> bool:
        return self.count > 0 and self.max_rel <= self.tol


@dataclass
class Report:
    n_states: int
    seed: int
    stats: dict[str, Stat] = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(s.passed for s in self.stats.values())

    def table(self) -> str:
        head = f"{'quantity':<28} {'n':>6} {'max |mujoco|':>12} {'max abs err':>12} {'max rel err':>12} {'tol':>8}  result"
        lines = [f"cassie_control vs MuJoCo: {self.n_states} random states, seed {self.seed}", head,
                 "-" * len(head)]
        for s in self.stats.values():
            lines.append(f"{s.name:<28} {s.count:>6} {s.max_ref:>12.3e} {s.max_abs:>12.3e} {s.max_rel:>12.3e} {s.tol:>8.0e}  "
                         f"{'pass' if s.passed else 'FAIL  (worst: ' + s.worst + ')'}")
        lines.append(f"overall: {'PASS' if self.passed else 'FAIL'}")
        return "\n".join(lines)


def load_mujoco(path=None):
    """MuJoCo model and data of the shipped MJCF (or ``path``)."""
    import mujoco

    from . import model_path

    m = mujoco.MjModel.from_xml_path(str(path or model_path("mjcf")))
    return m, mujoco.MjData(m)


def random_states(m, n: int, seed: int) -> Iterable[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``n`` random (q, v, a) triples, reproducible from ``seed`` (see module docstring)."""
    import mujoco

    rng = np.random.default_rng(seed)
    hinges = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
    lo = np.array([m.jnt_range[j, 0] for j in hinges])
    hi = np.array([m.jnt_range[j, 1] for j in hinges])
    adr = np.array([m.jnt_qposadr[j] for j in hinges])
    for _ in range(n):
        q = np.zeros(m.nq)
        q[0:3] = rng.uniform(-2.0, 2.0, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[adr] = rng.uniform(lo, hi)
        v = rng.uniform(-2.0, 2.0, m.nv)
        a = rng.uniform(-5.0, 5.0, m.nv)
        yield q, v, a


def _body_points(m, seed: int) -> dict[int, list[np.ndarray]]:
    """Per body (not world): its origin, its COM and two fixed random points (in its frame)."""
    rng = np.random.default_rng(seed + 7919)
    return {b: [np.zeros(3), m.body_ipos[b].copy(), rng.uniform(-0.2, 0.2, 3), rng.uniform(-0.2, 0.2, 3)]
            for b in range(1, m.nbody)}


def _dense_tendon_jacobian(m, d) -> np.ndarray:
    """``ten_J`` as a dense (ntendon, nv) array (MuJoCo 4 stores it sparse when nnz < size)."""
    ten_j = np.asarray(d.ten_J)
    if not hasattr(m, "ten_J_rownnz"):  # MuJoCo 3: dense
        return ten_j.reshape(m.ntendon, m.nv).copy()
    dense = np.zeros((m.ntendon, m.nv))
    flat = ten_j.ravel()
    for t in range(m.ntendon):
        adr, nnz = int(m.ten_J_rowadr[t]), int(m.ten_J_rownnz[t])
        dense[t, m.ten_J_colind[adr:adr + nnz]] = flat[adr:adr + nnz]
    return dense


def run(n_states: int = 200, seed: int = 0, dyn=None, mj=None) -> Report:
    """Compare ``dyn`` (default: ``Dynamics()``) with MuJoCo on ``n_states`` random states."""
    import mujoco

    from . import Dynamics

    dyn = dyn if dyn is not None else Dynamics()
    m, d = mj if mj is not None else load_mujoco()
    d0 = mujoco.MjData(m)  # zero-velocity copy for g(q)
    obj = mujoco.mjtObj
    nv = m.nv
    stats = {name: Stat(name) for name in QUANTITIES}
    body_names = [mujoco.mj_id2name(m, obj.mjOBJ_BODY, b) for b in range(1, m.nbody)]
    site_names = [mujoco.mj_id2name(m, obj.mjOBJ_SITE, s) for s in range(m.nsite)]
    points = _body_points(m, seed)
    gravity = np.array(m.opt.gravity)
    rod_sites = [(mujoco.mj_name2id(m, obj.mjOBJ_SITE, a), mujoco.mj_name2id(m, obj.mjOBJ_SITE, b))
                 for a, b in RODS]
    rod_tendons = [mujoco.mj_name2id(m, obj.mjOBJ_TENDON, n) for n in ("achilles_left", "achilles_right")]

    stats["total mass"].add(dyn.total_mass, float(np.sum(m.body_mass)), "model")

    M = np.zeros((nv, nv))
    jacp = np.zeros((3, nv))
    acc6 = np.zeros(6)
    vel6 = np.zeros(6)
    res = np.zeros(nv)

    for k, (q, v, a) in enumerate(random_states(m, n_states, seed)):
        d.qpos[:] = q
        d.qvel[:] = v
        mujoco.mj_forward(m, d)
        d0.qpos[:] = q
        d0.qvel[:] = 0.0
        mujoco.mj_forward(m, d0)
        st = f"state {k}"

        mujoco.mj_fullM(m, d, M)
        stats["mass matrix M(q)"].add(dyn.mass_matrix(q), M, st)
        stats["bias h(q,v)"].add(dyn.bias(q, v), d.qfrc_bias, st)
        stats["gravity g(q)"].add(dyn.gravity(q), d0.qfrc_bias, st)
        stats["passive (springs+dampers)"].add(dyn.passive(q, v), d.qfrc_passive, st)
        stats["centre of mass"].add(dyn.center_of_mass(q), d.subtree_com[0], st)

        for b, name in enumerate(body_names, start=1):
            pos, rot = dyn.body_pose(name, q)
            stats["body position"].add(pos, d.xpos[b], f"{st} {name}")
            stats["body rotation"].add(rot, d.xmat[b].reshape(3, 3), f"{st} {name}")
            for i, p in enumerate(points[b]):
                mujoco.mj_jac(m, d, jacp, None, d.xpos[b] + d.xmat[b].reshape(3, 3) @ p, b)
                stats["point Jacobian (mj_jac)"].add(dyn.point_jacobian(name, p, q), jacp, f"{st} {name} p{i}")
        for s, name in enumerate(site_names):
            if name in FRAME_SITES:
                pos, rot = dyn.body_pose(name, q)
                stats["frame (site) position"].add(pos, d.site_xpos[s], f"{st} {name}")
                stats["frame (site) rotation"].add(rot, d.site_xmat[s].reshape(3, 3), f"{st} {name}")
                ours = dyn.point_jacobian(name, np.zeros(3), q)
            else:  # rod ends: a point on their body
                body = body_names[m.site_bodyid[s] - 1]
                ours = dyn.point_jacobian(body, _site_in_body(m, s), q)
            mujoco.mj_jacSite(m, d, jacp, None, s)
            stats["site Jacobian (mj_jacSite)"].add(ours, jacp, f"{st} {name}")

        phi, jh = dyn.loop_closure(q)
        stats["rod residual"].add(phi, d.ten_length[rod_tendons] - ROD_LENGTH, st)
        stats["rod Jacobian (ten_J)"].add(jh, _dense_tendon_jacobian(m, d)[rod_tendons], st)
        stats["inverse dynamics M a + h"].add(dyn.rnea(q, v, a), _mj_inverse_dynamics(m, d, a, res), st)

        # J̇·v: MuJoCo's acceleration recursion with qacc = 0 (overwrites d.qacc: do it last).
        d.qacc[:] = 0.0
        mujoco.mj_rnePostConstraint(m, d)
        for b, name in enumerate(body_names, start=1):
            mujoco.mj_objectAcceleration(m, d, obj.mjOBJ_XBODY, b, acc6, 0)
            mujoco.mj_objectVelocity(m, d, obj.mjOBJ_XBODY, b, vel6, 0)
            alpha, a_o, omega = acc6[:3].copy(), acc6[3:] + gravity, vel6[:3].copy()
            rot = d.xmat[b].reshape(3, 3)
            for i, p in enumerate(points[b]):
                r = rot @ p
                ref = a_o + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))
                stats["point Jdot*v (cacc)"].add(dyn.point_jdot_v(name, p, q, v), ref, f"{st} {name} p{i}")
        site_acc = {}
        site_vel = {}
        for s, name in enumerate(site_names):
            mujoco.mj_objectAcceleration(m, d, obj.mjOBJ_SITE, s, acc6, 0)
            mujoco.mj_objectVelocity(m, d, obj.mjOBJ_SITE, s, vel6, 0)
            site_acc[s] = acc6[3:] + gravity
            site_vel[s] = vel6[3:].copy()
            if name in FRAME_SITES:
                ours = dyn.point_jdot_v(name, np.zeros(3), q, v)
            else:
                ours = dyn.point_jdot_v(body_names[m.site_bodyid[s] - 1], _site_in_body(m, s), q, v)
            stats["site Jdot*v (cacc)"].add(ours, site_acc[s], f"{st} {name}")
        ref = []
        for s1, s2 in rod_sites:
            dp = d.site_xpos[s2] - d.site_xpos[s1]
            dv = site_vel[s2] - site_vel[s1]
            da = site_acc[s2] - site_acc[s1]
            length = np.linalg.norm(dp)
            u = dp / length
            ref.append(u @ da + (dv @ dv - (u @ dv) ** 2) / length)
        stats["rod Jdot*v"].add(dyn.loop_closure_jdot_v(q, v), np.array(ref), st)

    return Report(n_states, seed, stats)


def _site_in_body(m, s) -> np.ndarray:
    """A site's position in its body's frame."""
    return np.array(m.site_pos[s])


def _mj_inverse_dynamics(m, d, a, res) -> np.ndarray:
    """M(q) a + h(q, v) with armature, by MuJoCo's RNE (``mj_rne`` omits armature)."""
    import mujoco

    d.qacc[:] = a
    mujoco.mj_rne(m, d, 1, res)
    return res + m.dof_armature * a


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--states", type=int, default=200, help="number of random states (default 200)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the numpy Generator (default 0)")
    parser.add_argument("--urdf", default=None,
                        help="load our dynamics from this URDF instead of the shipped model (MuJoCo keeps cassie.xml)")


def main(args: argparse.Namespace) -> int:
    if args.states < 1:
        print("crosscheck: --states must be at least 1", file=sys.stderr)
        return 2
    from . import Dynamics, ModelError

    try:
        dyn = Dynamics(args.urdf) if args.urdf else None
    except ModelError as e:
        print(f"crosscheck: {e}", file=sys.stderr)
        return 2
    report = run(args.states, args.seed, dyn=dyn)
    print(report.table())
    return 0 if report.passed else 1


def cli(argv: Sequence[str] | None = None) -> int:
    """Stand-alone entry (``python -m cassie_control.crosscheck``)."""
    parser = argparse.ArgumentParser(prog="python -m cassie_control crosscheck", description=__doc__.split("\n")[0])
    add_arguments(parser)
    return main(parser.parse_args(argv))


if __name__ == "__main__":
    sys.exit(cli())
