"""``python -m cassie_control trials``: does the impact-invariant projection make running more robust?

N seeded trials per cell: speed × composed uncertainty sources × realism × state (true or
estimated) × gain factor × controller condition. A trial is reproducible from its spec: each
source's randomness depends on (seed, source, magnitude) only (``sources.py``), and the estimator's
sensor noise on the seed, so the conditions of one seed see the same terrain, pushes, jitter,
model error and noise and are compared pairwise (exact two-sided sign test on the discordant
pairs, ``trials_report.py``). One JSON line per trial streams to ``--out`` as it finishes; the
tables are printed and written to a section of ``docs/experiments.md`` (``--section``; default
``trials-hardware``, ``trials`` for ``--realism ideal`` alone, ``gain-margin`` with
``--gain-margin``); plots go to ``--plots``.

Cells (campaign mode):
- ``--terrain M`` and ``--timing M`` at every ``--speeds`` with ``--conditions``;
- ``--sources LIST`` (comma-separated; each item composes sources with ``+``, e.g.
  ``terrain=0.03+timing=0.03``; ``mismatch`` expands to issue 11's model-mismatch set
  ``MISMATCH``) at every ``--speeds`` with ``--conditions``;
- ``--terrain-sweep``, ``--push``, ``--model-error`` at ``--sweep-speed`` with
  ``--sweep-conditions`` (0 or empty: none).

Sources (``sources.SOURCES``): ``terrain`` (m), ``timing`` (s), ``push`` (N), ``delay`` (s), ``payload`` (kg),
``mass`` (fraction: every link's mass and inertia), ``stiffness`` (fraction: every spring),
``contact`` (s: the foot/floor contact time constant), ``height`` (m: start pelvis height, feet kept
on the floor), ``loss`` (s: bursts of lost sensor samples, with the estimator), ``model``
(= ``mass`` + ``stiffness``), ``none``.

Other options:
- ``--state est,true,robot``: the controller sees the state estimator (``estimation.EstimatorObserver``,
  noisy IMU and encoders seeded by the trial's seed) or the true state. Default ``est``;
  ``--no-estimator`` is ``--state true``. With ``est`` the controller's foot contacts are still
  MuJoCo's; ``robot`` is the estimate with the estimator's spring-deflection contacts too, as the
  robot binary runs (``EstimatorObserver(feed_contacts=True)``).
- ``--realism LIST``: ``sim.Realism`` presets, ``hardware`` (default) or ``ideal``, each optionally
  with overrides, e.g. ``hardware+latency_ticks=0`` (fields of ``realism.Realism``). A ``contact``
  source overrides the realism's contact time constant.
- ``--gain-margin``: instead of the campaign, scale the Kd of the swing feet and the pelvis
  (``GAIN_OBJECTIVES``) by each of ``--gain-factors`` (default 1, 1.5, 2, 3, 4) at every
  ``--speeds`` × ``--sources`` (default ``none``) with ``--conditions`` (default ``off,nominal``);
  the gain margin of a condition is the highest factor with no fall at it or below
  (``trials_report.gain_margin``). Writes the ``gain-margin`` section by default.
- ``--define NAME:[BASE;]table.key=value;...``: a condition of its own (e.g. the controller
  before a change, by the settings that switch it off), and ``--refs`` (default ``off,nominal``):
  the conditions every other one is compared with, paired.
- ``--backend process|ray`` and ``--address``: where the trials run (``backends.py``); Ray is
  optional (``pip install ray==2.60.0``), local by default with ``--workers`` CPUs.
- ``--resume``: keep the trials already in ``--out`` (same spec and settings) and run only the rest.
- ``--model PATH`` and ``--joint-map PATH``: another Cassie MJCF and its name map (as for ``run``);
  every source finds its parts as the harness does (``modelmap``).
- ``--no-fig4``: skip the Fig. 4 trace runs (one seed per condition, traced, for the plot).
- ``--from-jsonl FILE``: re-render the tables, doc and plots from a trials file (the Fig. 4 trace
  runs are re-run).

Metrics per trial (``metrics.py``, definitions there): falls; |Δu| near touchdowns (p99, max) and
over the run; time at a torque limit and the longest run at a limit per motor; the Fig. 4
feedback peaks; with the estimator, the estimated-velocity error near touchdowns.

Conditions (``CONDITIONS``): projection ``off``; ``nominal`` (the paper's window on the FSM clock);
``detected`` (window on the touchdown detected from foot contact); ``detected_noscale`` (and the λ
regularisers not scaled by 1 + α); ``detected_feet`` (only the swing feet and pelvis projected);
``nominal_noscale``.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime as _dt
import hashlib
import json
import os
import re
import sys
import tomllib
from pathlib import Path

import numpy as np

from . import sources as S
from . import trials_report as TR
from .experiments import DOC, rewrite_section
from .trials_report import sign_test  # noqa: F401 (public name of the campaign's test)

#: Condition -> settings: (table, key, TOML value) applied to the default settings text.
CONDITIONS: dict[str, list[tuple[str, str, str]]] = {
    "off": [("osc.projection", "enabled", "false")],
    "nominal": [("osc.projection", "enabled", "true"), ("osc.projection", "scale_force_regularisers", "true"),
                ("controller", "projection_window", '"nominal"')],
    "detected": [("osc.projection", "enabled", "true"), ("osc.projection", "scale_force_regularisers", "true"),
                 ("controller", "projection_window", '"detected"')],
    "nominal_noscale": [("osc.projection", "enabled", "true"), ("osc.projection", "scale_force_regularisers", "false"),
                        ("controller", "projection_window", '"nominal"')],
    "detected_noscale": [("osc.projection", "enabled", "true"), ("osc.projection", "scale_force_regularisers", "false"),
                         ("controller", "projection_window", '"detected"')],
    "detected_feet": [("osc.projection", "enabled", "true"), ("osc.projection", "scale_force_regularisers", "true"),
                      ("controller", "projection_window", '"detected"')]
                     + [(f"objectives.{n}", "projected", "false") for n in ("left_toe", "right_toe", "hip_yaw_left", "hip_yaw_right")],
}
FEEDBACK = {"foot": ("left_foot", "right_foot"), "pelvis": ("pelvis_rot",)}
WARMUP = 2.0
#: Issue 11's model-mismatch set (``--sources mismatch``).
MISMATCH = ["payload=5", "mass=0.2", "stiffness=0.2", "contact=0.002", "contact=0.02", "height=0.05"]
#: The velocity gains the gain margin scales: the swing feet and the pelvis (stance translation
#: and orientation), with the Rust defaults (crates/osc/src/cassie_objectives.rs; a test checks
#: that writing these explicitly changes nothing) used where the settings do not override them.
GAIN_OBJECTIVES: dict[str, list[float]] = {
    "pelvis_trans_left_stance": [0.0, 10.0, 5.0], "pelvis_trans_right_stance": [0.0, 10.0, 5.0],
    "pelvis_rot": [10.0, 10.0, 5.0], "left_foot": [5.0, 5.0, 5.0], "right_foot": [5.0, 5.0, 5.0],
}
STATES = ("true", "est", "robot")
#: Fields of a trial spec; with the settings digest they are the trial's key (resume).
SPEC_KEYS = ("speed", "condition", "sources", "seed", "duration", "state", "kd_scale", "realism", "settings_sha", "model",
             "joint_map")


def set_toml(text: str, table: str, key: str, value: str) -> str:
    """``text`` with ``key = value`` in ``[table]`` (replacing the key's line, adding it under the
    table's header, or appending the table)."""
    lines = text.splitlines()
    head = f"[{table}]"
    try:
        start = next(i for i, l in enumerate(lines) if l.strip() == head)
    except StopIteration:
        return text.rstrip("\n") + f"\n\n{head}\n{key} = {value}\n"
    end = next((i for i in range(start + 1, len(lines)) if lines[i].lstrip().startswith("[")), len(lines))
    for i in range(start + 1, end):
        if re.match(rf"\s*{re.escape(key)}\s*=", lines[i]):
            lines[i] = f"{key} = {value}"
            return "\n".join(lines) + "\n"
    lines.insert(start + 1, f"{key} = {value}")
    return "\n".join(lines) + "\n"


#: Base settings text of this process's trials (``--settings``); None: the shipped settings.
_BASE_SETTINGS: str | None = None


def _set_base_settings(text: str | None) -> None:
    global _BASE_SETTINGS
    _BASE_SETTINGS = text


def _base(base: str | None) -> str:
    if base is None:
        base = _BASE_SETTINGS
    if base is None:
        from . import Controller
        base = Controller.default_settings()
    return base


def scaled_kd(base: str, factor: float) -> dict[str, list[float]]:
    """Kd of each ``GAIN_OBJECTIVES`` objective × ``factor``: the settings' override if it has
    one, else the Rust default."""
    objs = tomllib.loads(base).get("objectives", {})
    return {n: [float(x) * factor for x in (objs.get(n, {}).get("kd") or kd)] for n, kd in GAIN_OBJECTIVES.items()}


def settings_for(condition: str, base: str | None = None, kd_scale: float = 1.0) -> str:
    """The controller settings text of a condition (every projection setting explicit), on top of
    ``base`` (default: ``--settings`` if given, else the shipped settings), with the gain margin's
    velocity gains × ``kd_scale`` (written only when ≠ 1)."""
    text = _base(base)
    for table, key, value in CONDITIONS[condition]:
        if not _is_estimator(table):
            text = set_toml(text, table, key, value)
    if kd_scale != 1.0:
        for name, kd in scaled_kd(text, kd_scale).items():
            text = set_toml(text, f"objectives.{name}", "kd", "[" + ", ".join(f"{x!r}" for x in kd) + "]")
    return text


def _is_estimator(table: str) -> bool:
    return table == "estimator" or table.startswith("estimator.")


def estimator_settings_for(condition: str) -> str | None:
    """The estimator settings text of a condition: the harness's (``estimation.MUJOCO_SETTINGS``)
    with the condition's ``estimator.TABLE.key`` overrides, e.g. ``estimator.ekf.max_gap=0.005``;
    None when it has none (the observer's default)."""
    items = [(t, k, v) for t, k, v in CONDITIONS[condition] if _is_estimator(t)]
    if not items:
        return None
    from .estimation import MUJOCO_SETTINGS
    text = MUJOCO_SETTINGS
    for table, key, value in items:
        sub = table.partition(".")[2]
        if not sub:
            raise ValueError(f"condition {condition!r}: estimator settings need estimator.TABLE.key (top-level keys: estimator.main.key)")
        text = _set_top(text, key, value) if sub == "main" else set_toml(text, sub, key, value)
    return text


def _set_top(text: str, key: str, value: str) -> str:
    """``text`` with the top-level ``key = value`` (before the first table)."""
    lines = text.splitlines()
    end = next((i for i, l in enumerate(lines) if l.lstrip().startswith("[")), len(lines))
    for i in range(end):
        if re.match(rf"\s*{re.escape(key)}\s*=", lines[i]):
            lines[i] = f"{key} = {value}"
            return "\n".join(lines) + "\n"
    return "\n".join(lines[:end] + [f"{key} = {value}"] + lines[end:]) + "\n"


def settings_sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def parse_realism(label: str):
    """``"hardware"``, ``"ideal"``, or either with ``+field=value`` overrides -> ``realism.Realism``;
    ``""``: None (``simulate``'s default). A clear error names an unknown preset or field."""
    if not label:
        return None
    from . import realism as R
    preset, *overrides = label.split("+")
    if preset not in ("hardware", "ideal"):
        raise ValueError(f"unknown realism preset {preset!r} (hardware or ideal)")
    r = R.Realism.ideal() if preset == "ideal" else R.Realism.hardware()
    fields = {f.name: f for f in dataclasses.fields(r)}
    changes = {}
    for o in overrides:
        k, _, v = o.partition("=")
        if k not in fields:
            raise ValueError(f"unknown realism field {k!r} (one of {', '.join(fields)})")
        cur = getattr(r, k)
        if v.lower() in ("none", ""):
            changes[k] = None
        elif isinstance(cur, bool):
            if v.lower() not in ("true", "false", "on", "off"):
                raise ValueError(f"realism {k}: {v!r} is not a boolean")
            changes[k] = v.lower() in ("true", "on")
        elif isinstance(cur, int):
            changes[k] = int(v)
        elif k == "contact_solimp":
            changes[k] = tuple(float(x) for x in v.split(":"))
        else:
            changes[k] = float(v)
    return dataclasses.replace(r, **changes).validate()


def trial_key(spec: dict) -> str:
    """The identity of a trial (resume): its spec fields, including the settings digest."""
    return json.dumps({k: spec.get(k) for k in SPEC_KEYS}, sort_keys=True)


def make_spec(speed, condition, sources, seed, duration, state="est", kd_scale=1.0, realism="hardware",
              base: str | None = None, model: str = "", joint_map: str = "") -> dict:
    """A trial spec; ``model``/``joint_map``: paths of another Cassie MJCF and its name map ("":
    the shipped model)."""
    spec = {"speed": float(speed), "condition": condition, "sources": S.label(S.parse(sources) if isinstance(sources, str) else sources),
            "seed": int(seed), "duration": float(duration), "state": state, "kd_scale": float(kd_scale), "realism": realism}
    if model or joint_map:
        spec["model"], spec["joint_map"] = str(model), str(joint_map)
    spec["settings_sha"] = settings_sha(settings_for(condition, base, kd_scale) + (estimator_settings_for(condition) or ""))
    return spec


def run_trial(spec: dict, trace: bool = False) -> dict:
    """One trial (``make_spec``). Returns the spec, the ``simulate`` result (without wall-clock
    fields), the sources' draws and the metrics (``metrics.py``)."""
    import mujoco  # noqa: F401

    from . import metrics as M
    from . import sim

    seed, dur = int(spec["seed"]), float(spec["duration"])
    srcs = S.parse(spec["sources"])
    names = None
    if spec.get("joint_map"):
        from .run import _joint_map
        names = _joint_map(Path(spec["joint_map"]))
    built = S.build(srcs, seed, dur, path=spec.get("model") or None, joint_map=names)
    m = built.model
    realism = parse_realism(spec.get("realism", ""))
    if "contact" in dict(srcs) and realism is not None:
        realism = dataclasses.replace(realism, contact_timeconst=dict(srcs)["contact"]).validate(m.opt.timestep)
    if "delay" in dict(srcs):
        from .realism import Realism
        realism = S.with_delay(realism or Realism.hardware(), dict(srcs)["delay"])
    text = settings_for(spec["condition"], kd_scale=float(spec.get("kd_scale", 1.0)))
    window = float(tomllib.loads(text).get("gait", {}).get("blend", {}).get("window", 0.05))
    observer = None
    if spec.get("state", "true") in ("est", "robot"):
        from .estimation import EstimatorObserver
        est_text = estimator_settings_for(spec["condition"])
        observer = EstimatorObserver(noise=True, seed=int(np.random.default_rng([seed, 1000]).integers(2 ** 31)),
                                     feed_contacts=spec["state"] == "robot", lost=built.lost_samples,
                                     **({} if est_text is None else {"settings_toml": est_text}), **built.imu_biases())
    elif spec.get("state", "true") != "true":
        raise ValueError(f"unknown state {spec['state']!r} (one of {', '.join(STATES)})")
    elif "loss" in dict(srcs):
        raise ValueError("source 'loss' drops the estimator's sensor samples: it needs --state est or robot")
    elif biased := [n for n in S.IMU_BIAS_SOURCES if n in dict(srcs)]:
        raise ValueError(f"source {biased[0]!r} biases the estimator's IMU: it needs --state est or robot")
    sensor = sim.ContactSensor(m, names)
    n = int(round(dur / 1e-3))
    t_arr, mode, alpha = np.zeros(n), np.full(n, -1), np.zeros(n)
    contact = np.zeros((n, 2), dtype=bool)
    fb = {k: np.full(n, np.nan) for k in ("foot_raw", "foot", "pelvis_raw", "pelvis")}
    u_cmd, u_app, lim = np.zeros((n, 10)), np.zeros((n, 10)), np.zeros((n, 10))
    v_true, v_est = np.zeros((n, 3)), np.zeros((n, 3))
    pelvis_z = np.zeros(n)
    qdot = np.zeros((n, 10))  # motor-joint rates (true state), for the 16 rad/s bound
    st: dict = {"k": 0}

    def setup(ctrl):
        act = np.asarray(sim.actuator_map(m, ctrl.motor_names, names))
        st["act"], st["names"] = act, list(ctrl.motor_names)
        st["gear"] = m.actuator_gear[act, 0].astype(float)
        st["dof"] = np.array([m.jnt_dofadr[m.actuator_trnid[a, 0]] for a in act])
        free = [j for j in range(m.njnt) if m.jnt_type[j] == 0]
        st["base_v"] = int(m.jnt_dofadr[free[0]])
        st["base_q"] = int(m.jnt_qposadr[free[0]])
        try:
            from .realism import MotorModel
            st["motors"] = MotorModel.from_model(m, act)
        except ImportError:
            st["motors"] = None
        st["speed_limit"] = bool(realism is None or realism.motor_model) and st["motors"] is not None
        st["static"] = (st["motors"].torque_limit if st["motors"] is not None
                        else np.abs(m.actuator_ctrlrange[act]).min(axis=1) * st["gear"])

    def on_tick(t, ctrl, d):
        k = st["k"]
        if k == 0:
            setup(ctrl)
        st["k"] += 1
        r = ctrl.record()
        t_arr[k], mode[k], alpha[k] = t, r["mode"], r["alpha"]
        contact[k] = sensor.read(d)[0]
        u_cmd[k] = r["u"]
        u_app[k] = d.ctrl[st["act"]] * st["gear"]
        lim[k] = st["motors"].limit(d.qvel[st["dof"]]) if st["speed_limit"] else st["static"]
        v_true[k] = d.qvel[st["base_v"]:st["base_v"] + 3]
        pelvis_z[k] = d.qpos[st["base_q"] + 2]
        qdot[k] = d.qvel[st["dof"]]
        if observer is not None:
            v_est[k] = observer.v_est[:3]
        obj = r["objectives"]
        for key, names in FEEDBACK.items():
            raw = [np.linalg.norm(obj[nm]["values"][4]) for nm in names if obj[nm]["active"]]
            proj = [np.linalg.norm(obj[nm]["values"][5]) for nm in names if obj[nm]["active"]]
            if raw:
                fb[f"{key}_raw"][k], fb[key][k] = max(raw), max(proj)

    kwargs = {} if realism is None else {"realism": realism}
    res = sim.simulate(duration=dur, speed=float(spec["speed"]), settings=text, model=m, perturb=built.perturb,
                       controller_time_offset=built.clock_offset, on_tick=on_tick, observer=observer, joint_map=names,
                       **kwargs)
    k = st["k"]
    t_arr, mode, contact, alpha = t_arr[:k], mode[:k], contact[:k], alpha[:k]
    fb = {key: x[:k] for key, x in fb.items()}
    out = dict(spec)
    r = json.loads(res.json())
    r.pop("realtime_factor", None)
    out.update(r)
    out.update(built.draws)
    out.update(M.touchdown_metrics(t_arr, mode, contact, fb, WARMUP, window))
    tds = sorted(x for f in M.touchdowns(t_arr, contact) for x in f)
    out["window"] = window
    out.update(M.effort_metrics(t_arr, u_cmd[:k], lim[:k], tds, window, WARMUP, st.get("names"), u_applied=u_app[:k], mode=mode))
    out.update(M.rate_metrics(qdot[:k], st.get("names")))
    if observer is not None:
        out.update(M.velocity_error_metrics(t_arr, v_true[:k], v_est[:k], tds, window, WARMUP))
    if trace:
        out["trace"] = {"t": t_arr.tolist(), "mode": mode.tolist(), "alpha": alpha.tolist(), "warmup": WARMUP,
                        "contact": contact.tolist(), "pelvis_z": pelvis_z.tolist(), "v_true": v_true.tolist(),
                        "v_est": v_est.tolist() if observer is not None else None,
                        **{key: x.tolist() for key, x in fb.items()}}
    return out


def _expand(items: list[str]) -> list[str]:
    out = []
    for it in items:
        out += MISMATCH if it == "mismatch" else [it]
    return [S.label(S.parse(x)) for x in out]


def cells(args) -> list[dict]:
    """The trial specs of the campaign (or of the gain margin with ``--gain-margin``)."""
    specs = []
    base = getattr(args, "_base", None)

    def add(speed, sources, conds, factors=(1.0,)):
        for realism in args.realism:
            for state in args.state:
                for f in factors:
                    for c in conds:
                        for s in range(args.seed0, args.seed0 + args.n):
                            specs.append(make_spec(speed, c, sources, s, args.duration, state, f, realism, base,
                                                   str(args.model or ""), str(args.joint_map or "")))

    if args.gain_margin:
        for v in args.speeds:
            for src in _expand(args.sources or ["none"]):
                add(v, src, args.conditions, args.gain_factors)
        return specs
    for src, mag in (("terrain", args.terrain), ("timing", args.timing)):
        if mag:
            for v in args.speeds:
                add(v, f"{src}={mag:g}", args.conditions)
    for src in _expand(args.sources or []):
        for v in args.speeds:
            add(v, src, args.conditions)
    for mag in args.terrain_sweep:
        if mag != args.terrain or args.sweep_speed not in args.speeds:
            add(args.sweep_speed, f"terrain={mag:g}", args.sweep_conditions)
    for src, mag in (("push", args.push), ("model", args.model_error)):
        if mag:
            add(args.sweep_speed, f"{src}={mag:g}", args.sweep_conditions)
    return specs


def _floats(s: str) -> list[float]:
    return [float(x) for x in s.split(",") if x.strip()]


def _names(s: str) -> list[str]:
    """Condition names (checked in ``main``, after ``--define``)."""
    return [x.strip() for x in s.split(",") if x.strip()]


def define_condition(text: str) -> tuple[str, list[tuple[str, str, str]]]:
    """``NAME:[BASE;]table.key=value;...`` -> (NAME, settings list): a condition of its own, from
    an existing condition BASE (default: the base settings as they are) plus TOML overrides, e.g.
    ``legacy:off;gait.variable_timing=false``. A clear error for a bad form or unknown BASE."""
    name, sep, rest = text.partition(":")
    name = name.strip()
    if not sep or not re.fullmatch(r"[A-Za-z_][\w-]*", name):
        raise ValueError(f"--define {text!r}: expected NAME:[BASE;]table.key=value;...")
    items = [x.strip() for x in rest.split(";") if x.strip()]
    out: list[tuple[str, str, str]] = []
    if items and "=" not in items[0]:
        base = items.pop(0)
        if base not in CONDITIONS:
            raise ValueError(f"--define {name}: unknown base condition {base!r} (one of {', '.join(CONDITIONS)})")
        out += CONDITIONS[base]
    for it in items:
        path, eq, value = it.partition("=")
        table, dot, key = path.strip().rpartition(".")
        if not eq or not dot or not table or not key or not value.strip():
            raise ValueError(f"--define {name}: {it!r} is not table.key=value")
        out.append((table, key, value.strip()))
    return name, out


def _register(defined: list[tuple[str, list]]) -> None:
    for name, items in defined:
        CONDITIONS[name] = items


def _sources(s: str) -> list[str]:
    items = [x.strip() for x in s.split(",") if x.strip()]
    for it in items:
        if it != "mismatch":
            try:
                S.parse(it)
            except ValueError as e:
                raise argparse.ArgumentTypeError(str(e)) from None
    return items


def _states(s: str) -> list[str]:
    items = [x.strip() for x in s.split(",") if x.strip()]
    for it in items:
        if it not in STATES:
            raise argparse.ArgumentTypeError(f"unknown state {it!r} (one of {', '.join(STATES)})")
    return items


def _realisms(s: str) -> list[str]:
    items = [x.strip() for x in s.split(",") if x.strip()]
    for it in items:
        try:
            parse_realism(it)
        except (ValueError, ImportError) as e:
            raise argparse.ArgumentTypeError(str(e)) from None
    return items


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--n", type=int, default=16, help="seeds per cell")
    p.add_argument("--seed0", type=int, default=0, help="first seed")
    p.add_argument("--duration", type=float, default=8.0, help="simulated time per trial (s)")
    p.add_argument("--speeds", type=_floats, default=[0.5, 1.0, 1.5], help="speeds of the main cells (m/s)")
    p.add_argument("--conditions", type=_names, default=None,
                   help="controller conditions of the main cells (default off,nominal,detected,detected_noscale,"
                        "detected_feet; with --gain-margin off,nominal)")
    p.add_argument("--terrain", type=float, default=0.03, help="foothold height ± (m) of the main cells; 0: none")
    p.add_argument("--timing", type=float, default=0.03, help="FSM clock jitter ± (s) of the main cells; 0: none")
    p.add_argument("--sources", type=_sources, default=None,
                   help="more main cells: comma-separated composed sources, e.g. 'payload=5,terrain=0.02+timing=0.03'; "
                        f"'mismatch' = {','.join(MISMATCH)} (with --gain-margin: the cells' sources, default none)")
    p.add_argument("--terrain-sweep", type=_floats, default=[0.01, 0.02, 0.03, 0.04], help="terrain magnitudes (m) at --sweep-speed")
    p.add_argument("--push", type=float, default=60.0, help="push pulse force (N) at --sweep-speed; 0: none")
    p.add_argument("--model-error", type=float, default=0.2, help="mass/inertia/stiffness scale error at --sweep-speed; 0: none")
    p.add_argument("--sweep-speed", type=float, default=1.0, help="speed of the sweep cells (m/s)")
    p.add_argument("--sweep-conditions", type=_names, default=["off", "nominal", "detected"], help="conditions of the sweep cells")
    p.add_argument("--state", type=_states, default=["est"],
                   help="what the controller sees: est (the state estimator, default), true, or both: est,true")
    p.add_argument("--no-estimator", action="store_true", help="the true state only (= --state true)")
    p.add_argument("--realism", type=_realisms, default=["hardware"],
                   help="sim.Realism presets, comma-separated: hardware (default), ideal, each with optional "
                        "'+field=value' overrides, e.g. hardware+latency_ticks=0")
    p.add_argument("--define", action="append", default=[], metavar="NAME:[BASE;]table.key=value;...",
                   help="a condition of its own (repeatable): an existing condition BASE plus settings overrides, e.g. "
                        "'legacy:off;gait.variable_timing=false' (TOML values); estimator.TABLE.key (or "
                        "estimator.main.key for a top-level one) sets the estimator's, e.g. 'nogap:off;estimator.ekf.max_gap=0.005'")
    p.add_argument("--refs", type=_names, default=["off", "nominal"],
                   help="conditions every other one is compared with, paired (default off,nominal)")
    p.add_argument("--gain-margin", action="store_true",
                   help="run the gain margin instead of the campaign: Kd of swing feet and pelvis x --gain-factors")
    p.add_argument("--gain-factors", type=_floats, default=[1.0, 1.5, 2.0, 3.0, 4.0],
                   help="Kd factors of the gain margin (default 1,1.5,2,3,4)")
    p.add_argument("--settings", type=Path, default=None,
                   help="controller settings TOML the conditions are applied to (default: the shipped settings)")
    p.add_argument("--model", type=Path, default=None, help="another Cassie MJCF (default: the shipped model)")
    p.add_argument("--joint-map", type=Path, default=None, help="names of --model's joints, motors, bodies, ... (as for run)")
    p.add_argument("--backend", choices=("process", "ray"), default="process",
                   help="process pool (default) or Ray (local instance, or the cluster at --address)")
    p.add_argument("--address", default=None, help="Ray cluster address (with --backend ray), e.g. auto or ray://host:10001")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes, or CPUs of the local Ray instance")
    p.add_argument("--out", type=Path, default=Path("out/trials.jsonl"), help="JSONL of the trials, one line each as it finishes")
    p.add_argument("--resume", action="store_true", help="keep the trials already in --out and run only the missing ones")
    p.add_argument("--plots", type=Path, default=Path("out/trials"), help="folder of trials_falls.png, trials_fig4.png")
    p.add_argument("--doc", type=Path, default=DOC, help="markdown file whose --section is rewritten")
    p.add_argument("--section", default=None,
                   help="section of --doc to rewrite (default: gain-margin with --gain-margin, trials with --realism ideal "
                        "only (the earlier soft-contact campaign), else trials-hardware)")
    p.add_argument("--no-doc", action="store_true", help="do not touch the markdown file")
    p.add_argument("--no-fig4", action="store_true", help="skip the Fig. 4 trace runs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--from-jsonl", type=Path, default=None,
                   help="re-render the summary, doc and plots from this trials file instead of running the trials")


def command_line(args) -> str:
    f = lambda xs: ",".join(f"{x:g}" for x in xs)  # noqa: E731
    a = [f"--n {args.n}", f"--duration {args.duration:g}", f"--speeds {f(args.speeds)}", f"--conditions {','.join(args.conditions)}"]
    if args.gain_margin:
        a += ["--gain-margin", f"--gain-factors {f(args.gain_factors)}"]
        if args.sources:
            a.append(f"--sources '{','.join(args.sources)}'")
    else:
        a += [f"--terrain {args.terrain:g}", f"--timing {args.timing:g}"]
        if args.sources:
            a.append(f"--sources '{','.join(args.sources)}'")
        a += [f"--terrain-sweep {f(args.terrain_sweep) or ''}", f"--push {args.push:g}", f"--model-error {args.model_error:g}",
              f"--sweep-speed {args.sweep_speed:g}", f"--sweep-conditions {','.join(args.sweep_conditions)}"]
    a += [f"--state {','.join(args.state)}", f"--realism {','.join(args.realism)}"]
    for flag in ("settings", "model", "joint_map"):
        if getattr(args, flag, None) is not None:
            a.append(f"--{flag.replace('_', '-')} {getattr(args, flag)}")
    return "python -m cassie_control trials " + " ".join(a)


def _init_worker(base, defined=()):
    _set_base_settings(base)
    _register(list(defined))


def main(args: argparse.Namespace) -> int:
    from . import backends as B

    if args.no_estimator:
        args.state = ["true"]
    try:
        defined = [define_condition(x) for x in args.define]
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    _register(defined)
    if args.conditions is None:
        args.conditions = ["off", "nominal"] if args.gain_margin else ["off", "nominal", "detected", "detected_noscale", "detected_feet"]
    for n in args.conditions + args.sweep_conditions + args.refs:
        if n not in CONDITIONS:
            print(f"error: unknown condition {n!r} (one of {', '.join(CONDITIONS)}; --define adds one)", file=sys.stderr)
            return 2
    section = args.section or ("gain-margin" if args.gain_margin else "trials" if args.realism == ["ideal"] else "trials-hardware")
    base = None
    if getattr(args, "settings", None) is not None:
        from . import Controller
        base = args.settings.read_text()
        Controller(base)  # a clear error now, not in every worker
    _set_base_settings(base)
    from . import Controller
    for n in sorted(set(args.conditions + args.sweep_conditions)):
        try:
            Controller(settings_for(n, base))
        except Exception as e:  # noqa: BLE001 (the bindings' SettingsError): name the condition
            print(f"error: condition {n!r}: {e}", file=sys.stderr)
            return 2
    args._base = base
    if args.backend == "ray" and not B.ray_available():
        print(f"error: {B.RAY_HINT}", file=sys.stderr)
        return 2
    specs = cells(args)
    trace_conds = [c for c in ("off", "nominal", "detected") if c in args.conditions] or args.conditions[:2]
    trace_speed = args.sweep_speed if args.sweep_speed in args.speeds else args.speeds[0]
    trace_src = f"terrain={args.terrain or 0.03:g}"
    trace_specs = [] if (args.no_fig4 or args.gain_margin) else [
        make_spec(trace_speed, c, trace_src, args.seed0, min(args.duration, 6.0), args.state[0], 1.0, args.realism[0], base,
                  str(args.model or ""), str(args.joint_map or ""))
        for c in trace_conds]
    traces = {}
    with B.Backend(args.backend, args.workers, args.address, init=_init_worker, init_args=(base, defined)) as be:
        if args.from_jsonl is not None:
            rows = B.read_jsonl(args.from_jsonl)
            for r in rows:  # rows of the campaigns before composed sources
                if "sources" not in r:
                    r["sources"] = S.label([(r.pop("source"), r.pop("magnitude"))])
                    r.setdefault("state", "true")
        else:
            rows = B.stream(be, run_trial, specs, args.out, trial_key, resume=args.resume, progress=not args.no_progress)
        if trace_specs:
            for r in B.run_all(be, _trace_trial, trace_specs):
                traces[r["condition"]] = r["trace"]
    summary = TR.summarise(rows, list(CONDITIONS), tuple(args.refs))
    out_base = args.from_jsonl or args.out
    out_base.with_suffix(".summary.json").write_text(json.dumps(summary, indent=1))
    head = (f"Command: `{command_line(args)}` ({_dt.date.today().isoformat()}; {len(rows)} trials of {args.duration:g} s, "
            f"seeds {args.seed0}–{args.seed0 + args.n - 1} per cell, the same seeds in every condition: paired comparisons "
            "use the exact two-sided sign test on the discordant pairs). Metric definitions: "
            "`crates/pyo3-bindings/python/cassie_control/metrics.py`; TD: touchdown (actual = the foot's MuJoCo contact), "
            "w: the projection window's half-width.")
    if args.gain_margin:
        gm = TR.gain_margin(summary)
        body = [head, "", "Gain margin: Kd of " + ", ".join(GAIN_OBJECTIVES) + " × the factor; the margin is the highest "
                "factor with no fall at it or any smaller one.", "", TR.gain_margin_table(gm), "", TR.effort_table(summary), ""]
        (out_base.with_suffix(".gain_margin.json")).write_text(json.dumps(gm, indent=1, default=str))
        printed = [TR.gain_margin_table(gm)]
    else:
        falls_png = TR.plot_falls(summary, args.plots / "trials_falls.png")
        body = [head, "", TR.table(summary), "", "Effort and estimate near impacts:", "", TR.effort_table(summary), "",
                "Verdicts (projection conditions vs off, p < 0.05 = significant):", "", *TR.verdicts(summary), "",
                "Pooled over cells (same test on the summed discordant pairs):", "", *TR.pooled(summary, list(CONDITIONS), tuple(args.refs)), ""]
        if falls_png:
            body.append(f"Falls vs uncertainty magnitude: `{falls_png}`. ")
        if traces:
            window = next(iter(rows), {}).get("window", 0.05) if rows else 0.05
            fig4_png = TR.plot_traces({c: traces[c] for c in trace_conds if c in traces}, args.plots / "trials_fig4.png",
                                      f"{trace_speed:g} m/s, {S.describe_all(S.parse(trace_src))}, seed {args.seed0}", window)
            body.append(f"Fig. 4-style feedback traces, one seed, off vs on: `{fig4_png}`.")
        printed = [TR.table(summary), TR.effort_table(summary), *TR.verdicts(summary), *TR.pooled(summary, list(CONDITIONS), tuple(args.refs))]
    if not args.no_doc:
        rewrite_section(args.doc, section, "\n".join(body))
    print("\n".join(printed))
    return 0


def _trace_trial(spec: dict) -> dict:
    return run_trial(spec, trace=True)
