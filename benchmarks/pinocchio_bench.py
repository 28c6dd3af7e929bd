"""Pinocchio 4.1 (PyPI ``pin``) on OUR Cassie URDF: speed anchor and second dynamics oracle.

    .venv/bin/python benchmarks/pinocchio_bench.py [--states 200] [--seed 0] [--calls 2000]
                                                   [--no-cxx] [--cxx-batches 51] [--cxx-iters 2000]

What it does
1. Oracle: builds Pinocchio's model from ``model_path("urdf")`` with a free flyer, sets the
   armature from MuJoCo's ``dof_armature``, and compares on random states
   (``cassie_control.crosscheck.random_states``) Pinocchio's mass matrix and nonlinear effects with
   MuJoCo's ``mj_fullM`` / ``qfrc_bias`` after converting coordinates (below).
2. Python-call timings: median over ``--calls`` individual calls of ``pin.crba``, ``pin.nle``,
   ``pin.rnea``, ``pin.computeJointJacobians`` and the per-control-tick set, timed one call at a time
   with ``time.perf_counter_ns`` from Python. These include the Python/boost-python call overhead
   and numpy conversion of the result.
3. Pure C++ timings: hands the same Pinocchio model (frames, armature) to a small C++ program as
   a boost binary archive (``Model.saveToBinary``; the URDF parser headers are not in the
   wheels), writes that program, compiles it with g++ against the Pinocchio, Eigen
   and Boost headers and libraries shipped in the venv's ``cmeel.prefix`` (needs PyPI
   ``cmeel-eigen`` for the Eigen headers), and times tight C++ loops: each of ``--cxx-batches``
   batches runs ``--cxx-iters`` calls cycling over 64 random states; the per-call time of a
   batch is its wall time / iterations; the median over batches is reported. The program uses
   ``PINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION``, i.e. it calls the same precompiled double-precision
   algorithms in ``libpinocchio_default.so`` that the Python bindings call (the PyPI build; not
   recompiled with -march=native). The binary is cached under ``~/.cache/cassie-control``.

Per-control-tick set: crba (LOCAL convention, the Python default, and symmetrising M) + nonLinearEffects + computeJointJacobians +
updateFramePlacements + 9 frame Jacobians (LOCAL_WORLD_ALIGNED): the 4 contact points
(toe_front/rear_left/right), the 4 achilles-rod end points (thigh and heel-spring sites) and the
pelvis.

Coordinates. MuJoCo: q = [p (world), quat (w x y z), joints], v = [ṗ (world), ω (body),
rates]. Pinocchio's free flyer: q = [p, quat (x y z w), joints], v = [Rᵀṗ (body), ω (body),
rates]. So v_mj = T v_pin with T = blockdiag(R, I, I) and, from the kinetic energy and the
equations of motion, M_mj = T⁻ᵀ M_pin T⁻¹ = B M_pin Bᵀ with B = blockdiag(R, I, I), and
h_pin = Tᵀ (h_mj + M_mj Ṫ v_pin) with Ṫ v_pin = [ω_world × ṗ; 0].

Output: progress on stderr; on stdout a markdown snippet (tables of the oracle errors and the
timings in µs, and the CPU model).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin

import cassie_control
from cassie_control import crosscheck

CONTACTS = ("toe_front_left", "toe_rear_left", "toe_front_right", "toe_rear_right")
ROD_POINTS = ("achilles_thigh_left", "achilles_heel_left", "achilles_thigh_right", "achilles_heel_right")
TICK_FRAMES = CONTACTS + ROD_POINTS + ("pelvis",)


def log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def cpu_model() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except (OSError, subprocess.CalledProcessError):
        pass
    return platform.processor() or "unknown"


# --- model -------------------------------------------------------------------------------------

def site_frames(m) -> list[tuple[str, str, np.ndarray, np.ndarray]]:
    """(site name, parent body name, position, rotation) in the body frame, for the tick sites."""
    out = []
    for name in CONTACTS + ROD_POINTS:
        s = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, name)
        body = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, int(m.site_bodyid[s]))
        rot = np.zeros(9)
        mujoco.mju_quat2Mat(rot, m.site_quat[s])
        out.append((name, body, np.array(m.site_pos[s]), rot.reshape(3, 3)))
    return out


def build_pinocchio(m):
    """Pinocchio model of our URDF + free flyer, armature from MuJoCo, frames at the tick sites."""
    model = pin.buildModelFromUrdf(str(cassie_control.model_path("urdf")), pin.JointModelFreeFlyer())
    mj_joints = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j) for j in range(1, m.njnt)]
    pin_joints = [model.names[j] for j in range(2, model.njoints)]
    if pin_joints != mj_joints:
        raise RuntimeError(f"joint order differs: Pinocchio {pin_joints} vs MuJoCo {mj_joints}")
    model.armature = np.array(m.dof_armature)
    for name, body, pos, rot in site_frames(m):
        parent = model.getFrameId(body, pin.FrameType.BODY)
        f = model.frames[parent]
        placement = f.placement * pin.SE3(rot, pos)
        model.addFrame(pin.Frame(name, f.parentJoint, parent, placement, pin.FrameType.OP_FRAME))
    return model


def to_pinocchio(q_mj: np.ndarray, v_mj: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """MuJoCo (q, v) → Pinocchio (q, v) and the pelvis rotation R (body → world)."""
    w, x, y, z = q_mj[3:7]
    q = np.concatenate([q_mj[0:3], [x, y, z, w], q_mj[7:]])
    R = pin.Quaternion(w, x, y, z).toRotationMatrix()
    v = v_mj.copy()
    v[0:3] = R.T @ v_mj[0:3]
    return q, v, R


def oracle(model, m, d, n_states: int, seed: int) -> dict[str, crosscheck.Stat]:
    data = model.createData()
    nv = model.nv
    stats = {k: crosscheck.Stat(k) for k in ("mass matrix (crba)", "bias (nle)")}
    M_mj = np.zeros((nv, nv))
    for k, (q_mj, v_mj, _) in enumerate(crosscheck.random_states(m, n_states, seed)):
        d.qpos[:] = q_mj
        d.qvel[:] = v_mj
        mujoco.mj_forward(m, d)
        mujoco.mj_fullM(m, d, M_mj)
        q, v, R = to_pinocchio(q_mj, v_mj)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        B = np.eye(nv)
        B[0:3, 0:3] = R
        stats["mass matrix (crba)"].add(B @ M @ B.T, M_mj, f"state {k}")
        # h_pin = T^T (h_mj + M_mj Tdot v_pin), Tdot v_pin = [ω_world × ṗ_world; 0]
        tdot_v = np.zeros(nv)
        tdot_v[0:3] = np.cross(R @ v_mj[3:6], v_mj[0:3])
        h_ref = B.T @ (d.qfrc_bias + M_mj @ tdot_v)  # T = B here
        stats["bias (nle)"].add(pin.nonLinearEffects(model, data, q, v), h_ref, f"state {k}")
    return stats


# --- Python-call timings -----------------------------------------------------------------------

def python_timings(model, states, calls: int) -> dict[str, float]:
    data = model.createData()
    nv = model.nv
    fids = [model.getFrameId(n, pin.FrameType.BODY if n == "pelvis" else pin.FrameType.OP_FRAME)
            for n in TICK_FRAMES]
    rf = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def tick(q, v, a):
        pin.crba(model, data, q)  # not symmetrised here (numpy would add ~10 µs); C++ does it
        pin.nonLinearEffects(model, data, q, v)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        for f in fids:
            pin.getFrameJacobian(model, data, f, rf)

    ops = {
        "crba": lambda q, v, a: pin.crba(model, data, q),
        "crba (WORLD convention)": lambda q, v, a: pin.crba(model, data, q, pin.Convention.WORLD),
        "nonLinearEffects": lambda q, v, a: pin.nonLinearEffects(model, data, q, v),
        "rnea": lambda q, v, a: pin.rnea(model, data, q, v, a),
        "computeJointJacobians": lambda q, v, a: pin.computeJointJacobians(model, data, q),
        "control tick set": tick,
    }
    out = {}
    n = len(states)
    for name, op in ops.items():
        for i in range(min(200, calls)):  # warm up
            op(*states[i % n])
        samples = []
        for i in range(calls):
            q, v, a = states[i % n]
            t0 = time.perf_counter_ns()
            op(q, v, a)
            samples.append(time.perf_counter_ns() - t0)
        out[name] = statistics.median(samples) / 1e3
    assert nv == 22
    return out


# --- C++ timings -------------------------------------------------------------------------------

CXX_SOURCE = r"""
// Generated by benchmarks/pinocchio_bench.py: tight C++ loops over Pinocchio algorithms.
#include <pinocchio/multibody.hpp>
#include <pinocchio/serialization.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

namespace pin = pinocchio;

int main(int argc, char** argv) {
  // argv: MODEL (boost binary archive written by pin.Model.saveToBinary, frames and armature
  // included) BATCHES ITERS FRAME... (tick frames; "pelvis" is the BODY frame, others OP_FRAME)
  if (argc < 5) { std::fprintf(stderr, "usage: bench MODEL BATCHES ITERS FRAME...\n"); return 2; }
  pin::Model model;
  model.loadFromBinary(argv[1]);
  std::vector<pin::FrameIndex> fids;
  for (int i = 4; i < argc; ++i) {
    const std::string n = argv[i];
    fids.push_back(model.getFrameId(n, n == "pelvis" ? pin::BODY : pin::OP_FRAME));
    if (fids.back() >= model.frames.size()) { std::fprintf(stderr, "no frame %s\n", argv[i]); return 2; }
  }
  pin::Data data(model);
  const int batches = std::atoi(argv[2]), iters = std::atoi(argv[3]);

  std::mt19937_64 gen(42);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const int NS = 64;
  std::vector<Eigen::VectorXd> qs, vs, as;
  for (int k = 0; k < NS; ++k) {
    Eigen::VectorXd q = pin::neutral(model);
    q.head<3>() << 2 * u(gen), 2 * u(gen), 2 * u(gen);
    Eigen::Vector4d quat(u(gen), u(gen), u(gen), u(gen)); quat.normalize();
    q.segment<4>(3) = quat;
    for (int i = 7; i < model.nq; ++i) {
      const double lo = model.lowerPositionLimit[i], hi = model.upperPositionLimit[i];
      q[i] = lo + (hi - lo) * 0.5 * (u(gen) + 1.0);
    }
    Eigen::VectorXd v(model.nv), a(model.nv);
    for (int i = 0; i < model.nv; ++i) { v[i] = 2 * u(gen); a[i] = 5 * u(gen); }
    qs.push_back(q); vs.push_back(v); as.push_back(a);
  }
  Eigen::Matrix<double, 6, Eigen::Dynamic> J(6, model.nv);
  double sink = 0.0;
  auto bench = [&](const char* label, const std::function<void(int)>& op) {
    for (int i = 0; i < iters; ++i) op(i % NS);  // warm up
    std::vector<double> per_call;
    for (int b = 0; b < batches; ++b) {
      const auto t0 = std::chrono::steady_clock::now();
      for (int i = 0; i < iters; ++i) op(i % NS);
      const auto t1 = std::chrono::steady_clock::now();
      per_call.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count() / iters);
    }
    std::sort(per_call.begin(), per_call.end());
    std::printf("{\"name\": \"%s\", \"median_us\": %.6f, \"min_us\": %.6f, \"max_us\": %.6f}\n", label,
                per_call[per_call.size() / 2], per_call.front(), per_call.back());
  };
  bench("crba", [&](int k) { pin::crba(model, data, qs[k], pin::Convention::LOCAL); sink += data.M(0, 0); });
  bench("crba (WORLD convention)", [&](int k) { pin::crba(model, data, qs[k], pin::Convention::WORLD); sink += data.M(0, 0); });
  bench("nonLinearEffects", [&](int k) { pin::nonLinearEffects(model, data, qs[k], vs[k]); sink += data.nle[0]; });
  bench("rnea", [&](int k) { pin::rnea(model, data, qs[k], vs[k], as[k]); sink += data.tau[0]; });
  bench("computeJointJacobians", [&](int k) { pin::computeJointJacobians(model, data, qs[k]); sink += data.J(0, 6); });
  bench("control tick set", [&](int k) {
    pin::crba(model, data, qs[k], pin::Convention::LOCAL);
    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
    pin::nonLinearEffects(model, data, qs[k], vs[k]);
    pin::computeJointJacobians(model, data, qs[k]);
    pin::updateFramePlacements(model, data);
    for (auto f : fids) {
      J.setZero();
      pin::getFrameJacobian(model, data, f, pin::LOCAL_WORLD_ALIGNED, J);
      sink += J(0, 0);
    }
  });
  std::fprintf(stderr, "sink %g\n", sink);
  return 0;
}
"""


def cmeel_prefix() -> Path:
    import cmeel  # noqa: F401  (ships with the pin wheel)

    for p in map(Path, sys.path):
        if (p / "cmeel.prefix").is_dir():
            return p / "cmeel.prefix"
    raise FileNotFoundError("cmeel.prefix not found on sys.path")


def build_cxx() -> Path:
    prefix = cmeel_prefix()
    inc = prefix / "include"
    if not (inc / "eigen3" / "Eigen" / "Core").is_file():
        raise FileNotFoundError(f"Eigen headers not in {inc / 'eigen3'}: pip install cmeel-eigen")
    cxx = shutil.which("g++") or shutil.which("c++")
    if cxx is None:
        raise FileNotFoundError("no C++ compiler (g++) on PATH")
    flags = ["-O3", "-DNDEBUG", "-std=c++17", "-Wno-deprecated-declarations",
             "-DPINOCCHIO_ENABLE_TEMPLATE_INSTANTIATION",
             "-DBOOST_MPL_LIMIT_LIST_SIZE=30", "-DBOOST_MPL_LIMIT_VECTOR_SIZE=30",
             "-DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS",
             f"-I{inc}", f"-I{inc / 'eigen3'}"]
    libs = [f"-L{prefix / 'lib'}", f"-Wl,-rpath,{prefix / 'lib'}",
            "-lpinocchio_default", "-lboost_serialization"]
    key = hashlib.sha256((CXX_SOURCE + " ".join(flags + libs)).encode()).hexdigest()[:16]
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "cassie-control" / "pinocchio_bench"
    exe = cache / f"bench-{key}"
    if exe.is_file():
        return exe
    cache.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "bench.cpp"
        src.write_text(CXX_SOURCE)
        log(f"compiling the C++ benchmark ({cxx}, takes about a minute) ...")
        t0 = time.time()
        proc = subprocess.run([cxx, *flags, str(src), "-o", str(Path(tmp) / "bench"), *libs],
                              capture_output=True, text=True)
        if proc.returncode != 0:
            log(proc.stderr[-4000:])
            proc.check_returncode()
        log(f"  compiled in {time.time() - t0:.0f} s")
        shutil.move(str(Path(tmp) / "bench"), exe)
    return exe


def cxx_timings(model, batches: int, iters: int) -> dict[str, dict]:
    """Runs the compiled loops on ``model`` (handed over as a boost binary archive)."""
    exe = build_cxx()
    with tempfile.TemporaryDirectory() as tmp:
        archive = Path(tmp) / "cassie.pinocchio.bin"
        model.saveToBinary(str(archive))
        out = subprocess.run([str(exe), str(archive), str(batches), str(iters), *TICK_FRAMES],
                             capture_output=True, text=True, check=True).stdout
    rows = [json.loads(line) for line in out.splitlines() if line.startswith("{")]
    return {r["name"]: r for r in rows}


# --- main --------------------------------------------------------------------------------------

def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--states", type=int, default=200, help="random states for the oracle check")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--calls", type=int, default=2000, help="Python calls timed per operation")
    ap.add_argument("--no-cxx", action="store_true", help="skip the compiled C++ timing")
    ap.add_argument("--cxx-batches", type=int, default=51)
    ap.add_argument("--cxx-iters", type=int, default=2000)
    args = ap.parse_args(argv)

    m, d = crosscheck.load_mujoco()
    model = build_pinocchio(m)
    log(f"Pinocchio {pin.__version__}: nq={model.nq} nv={model.nv} njoints={model.njoints}")

    log(f"oracle check on {args.states} states ...")
    stats = oracle(model, m, d, args.states, args.seed)

    states = []
    for q_mj, v_mj, a in crosscheck.random_states(m, 64, args.seed + 1):
        q, v, _ = to_pinocchio(q_mj, v_mj)
        states.append((q, v, a))
    log(f"Python-call timings ({args.calls} calls each) ...")
    py = python_timings(model, states, args.calls)

    cxx, cxx_note = {}, ""
    if not args.no_cxx:
        try:
            cxx = cxx_timings(model, args.cxx_batches, args.cxx_iters)
        except (OSError, subprocess.CalledProcessError) as e:
            cxx_note = f"C++ timing unavailable: {e}"
            log(cxx_note)

    cpu = cpu_model()
    lines = [
        f"### Pinocchio {pin.__version__} on cassie.urdf (free flyer, nv = {model.nv})",
        "",
        f"CPU: {cpu} ({os.cpu_count()} logical cores; other jobs may share them). "
        f"Python {platform.python_version()}.",
        "",
        f"Second oracle, {args.states} random states (seed {args.seed}), Pinocchio converted to MuJoCo "
        "coordinates vs MuJoCo 4 (armature from `dof_armature`):",
        "",
        "| quantity | max abs err | max rel err | tol | result |",
        "|---|---|---|---|---|",
    ]
    for s in stats.values():
        lines.append(f"| {s.name} | {s.max_abs:.2e} | {s.max_rel:.2e} | {s.tol:.0e} | {'pass' if s.passed else 'FAIL'} |")
    lines += [
        "",
        "Timings, median µs per call. *Python call*: one `pin.*` call timed from Python "
        f"(`perf_counter_ns`, {args.calls} calls; includes binding overhead). *C++*: tight loop in a "
        f"compiled program calling the same `libpinocchio_default` ({args.cxx_batches} batches × "
        f"{args.cxx_iters} calls, median of batch means).",
        "",
        "| operation | Python call (µs) | C++ (µs) |",
        "|---|---|---|",
    ]
    for name, t in py.items():
        c = f"{cxx[name]['median_us']:.2f}" if name in cxx else "n/a"
        lines.append(f"| {name} | {t:.2f} | {c} |")
    lines += ["", "Control tick set = crba (+ symmetrising M in C++ only) + nonLinearEffects + computeJointJacobians + "
              "updateFramePlacements + 9 LOCAL_WORLD_ALIGNED frame Jacobians (4 contact points, 4 rod "
              "ends, pelvis)."]
    if cxx_note:
        lines += ["", cxx_note]
    print("\n".join(lines))
    return 0 if all(s.passed for s in stats.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
