"""Per-trial metrics of the paper's claim, on plain arrays (one row per control tick).

The trial harness (``trials.py``) records, every control tick k (period 1 ms), the time ``t[k]``
(s, simulation time), the commanded motor torques ``u[k]`` (N·m, joint side, the controller's
output before the simulator's actuator model), the FSM mode, the true foot contacts (MuJoCo) and,
with the estimator in the loop, the true and estimated pelvis velocity. The functions here turn
those arrays into numbers; they know nothing about MuJoCo, so they are tested on synthetic arrays
with known answers (tests/python/test_metrics.py).

Definitions (each function's docstring repeats its own):

- **Touchdown** (actual): tick at which a foot's contact rises after at least ``min_off`` (30 ms)
  without contact; the first contact of the run counts if it follows 30 ms without (a foot that
  starts on the floor has no touchdown at t = 0).
- **Near an impact**: a tick k is near a touchdown at time t_td when |t[k] − t_td| ≤ w, with w the
  projection window's half-width (``[gait.blend] window``, default 0.05 s): the ticks inside the
  window the projection acts in, centred on the *actual* (contact-detected) touchdown, whatever
  the controller's window is centred on. Only touchdowns at or after ``warmup`` count.
- **Per-tick torque change** |Δu|[k] = max over motors i of |u[k, i] − u[k−1, i]| (N·m per 1 ms
  tick), defined for k ≥ 1. ``du_impact_p99`` / ``du_impact_max``: the 99th percentile (linear
  interpolation, numpy's default) and the maximum of |Δu| over the ticks near impacts;
  ``du_all_p99`` / ``du_all_max``: the same over every tick at or after ``warmup``.
  ``du_impact_noswitch_p99`` / ``_max``: as ``du_impact_*`` without the tick at which the
  controller's gait mode changes and the tick after it (given the mode per tick): the OSC's
  objectives and contact set switch there (the stance knee's torque steps by up to ~100 N·m at
  every liftoff and touchdown, with or without the projection), and with flights ended by the
  sensed touchdown the liftoff before a touchdown falls inside its window too.
- **At a torque limit**: motor i at tick k when the torque it delivers, |u_applied[k, i]|, is
  ≥ (1 − ``rel_tol``) · limit[k, i] (``rel_tol`` = 1e-3), with limit[k, i] the limit in force at
  that tick: the motor model's torque–speed limit at the motor's speed when the realism setting
  has it (``realism.MotorModel.limit``), else the actuator's ``ctrlrange`` (joint side). The
  delivered torque is the command after the actuation delay and the clip, read from ``d.ctrl``.
  ``limit_fraction``: the fraction of (tick, motor) pairs at a limit over the whole run;
  ``limit_fraction_motor``: per motor; ``limit_run_max_motor``: per motor, the longest run of
  consecutive ticks at its limit over the whole run (issue 11: ≤ 50 once standing);
  ``limit_run_max``: the largest of those.
- **Estimated-velocity error** e[k] = ‖v̂[k] − v[k]‖ (m/s), pelvis linear velocity in world, of
  the estimate the controller used at tick k against the true velocity at that tick.
  ``vel_err_impact_max``: mean over touchdowns of the largest e within ±w of each;
  ``vel_err_impact_p99``: p99 of e over the ticks near impacts; ``vel_err_rms``: RMS of e over the
  ticks at or after ``warmup``.
- **Joint rate**: |q̇[k, i]| (rad/s) of motor joint i (the joint the motor drives, joint side) at
  tick k, true state. ``peak_joint_rate``: its maximum over the motors and the whole run, from
  standing; ``peak_joint_rate_name``: that motor; ``rate_over_ticks``: ticks at which some motor
  joint turns faster than ``RATE_BOUND`` (issue 11: 16 rad/s, a 20 % margin below the robot
  binary's 20 rad/s velocity trip).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

#: A foot must have been off the floor this long (s) for a contact rise to count as a touchdown.
MIN_OFF = 0.03
#: Relative tolerance of "at the torque limit": |u| ≥ (1 − REL_TOL) · limit.
REL_TOL = 1e-3
#: Motor-joint rate bound (rad/s): issue 11's 16 rad/s, 20 % below the binary's 20 rad/s trip.
RATE_BOUND = 16.0


def touchdowns(t: np.ndarray, contact: np.ndarray, min_off: float = MIN_OFF) -> list[list[float]]:
    """Actual touchdown times (s) per foot: the tick at which ``contact[:, f]`` becomes true after
    at least ``min_off`` s of false (the interval measured from the first false tick to the rising
    tick). ``contact``: (n, feet) booleans."""
    t = np.asarray(t, float)
    contact = np.asarray(contact, bool)
    out: list[list[float]] = []
    for f in range(contact.shape[1]):
        tds, off_since = [], None
        for i in range(len(t)):
            if not contact[i, f]:
                off_since = t[i] if off_since is None else off_since
            else:
                if off_since is not None and t[i] - off_since >= min_off - 1e-12:
                    tds.append(float(t[i]))
                off_since = None
        out.append(tds)
    return out


def near_mask(t: np.ndarray, times: Sequence[float], window: float, warmup: float = 0.0) -> np.ndarray:
    """Ticks within ±``window`` s of any of ``times`` (only times ≥ ``warmup`` count)."""
    t = np.asarray(t, float)
    mask = np.zeros(len(t), bool)
    for ti in times:
        if ti >= warmup:
            mask |= np.abs(t - ti) <= window + 1e-12
    return mask


def torque_change(u: np.ndarray) -> np.ndarray:
    """|Δu|[k] = max_i |u[k, i] − u[k−1, i]| (same units as u per tick); NaN at k = 0."""
    u = np.asarray(u, float)
    out = np.full(len(u), np.nan)
    if len(u) > 1:
        out[1:] = np.max(np.abs(np.diff(u, axis=0)), axis=1)
    return out


def _stats(x: np.ndarray) -> tuple[float | None, float | None]:
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None, None
    return float(np.percentile(x, 99)), float(np.max(x))


def run_lengths(flags: np.ndarray) -> list[int]:
    """Lengths of the runs of consecutive true values in a 1-D boolean array, in order."""
    lengths, run = [], 0
    for f in np.asarray(flags, bool):
        if f:
            run += 1
        elif run:
            lengths.append(run)
            run = 0
    return lengths + [run] if run else lengths


def longest_run(flags: np.ndarray) -> int:
    """Longest run of consecutive true values in a 1-D boolean array."""
    return max(run_lengths(flags), default=0)


def at_limit(u: np.ndarray, limits, rel_tol: float = REL_TOL) -> np.ndarray:
    """(n, motors) booleans: |u[k, i]| ≥ (1 − rel_tol) · limit (N·m). ``limits``: one per motor
    (motors,), or the limit in force at each tick (n, motors) (e.g. a torque–speed limit); ≥ 0.
    A limit of 0 (a motor beyond its no-load speed) counts as at the limit."""
    u = np.asarray(u, float)
    lim = np.asarray(limits, float)
    if lim.shape not in ((u.shape[1],), u.shape) or np.any(~(lim >= 0)):
        raise ValueError(f"torque limits must be non-negative, of shape ({u.shape[1]},) or {u.shape}; got {lim.shape}")
    return np.abs(u) >= (1.0 - rel_tol) * lim


def effort_metrics(t: np.ndarray, u: np.ndarray, limits, tds: Sequence[float], window: float,
                   warmup: float, motor_names: Sequence[str] | None = None, u_applied: np.ndarray | None = None,
                   mode: np.ndarray | None = None) -> dict:
    """Torque-change and torque-limit metrics (module docstring): ``du_impact_p99``,
    ``du_impact_max``, ``du_all_p99``, ``du_all_max`` (N·m per tick, of the command ``u``),
    ``impact_ticks``, ``limit_fraction``, ``limit_fraction_motor``, ``limit_run_max_motor``
    (ticks, dict by motor name), ``limit_run_max``, ``limit_run_max_name``: of ``u_applied``
    (the torque the motors delivered, after any delay and torque–speed clip) if given, else of
    ``u``, against ``limits`` (see ``at_limit``). With ``mode`` (the gait mode per tick) also
    ``du_impact_noswitch_p99`` and ``du_impact_noswitch_max``."""
    t = np.asarray(t, float)
    u = np.asarray(u, float)
    du = torque_change(u)
    near = near_mask(t, tds, window, warmup)
    after = t >= warmup - 1e-12
    out: dict = {}
    out["du_impact_p99"], out["du_impact_max"] = _stats(du[near])
    out["du_all_p99"], out["du_all_max"] = _stats(du[after])
    out["impact_ticks"] = int(near.sum())
    if mode is not None:
        mode = np.asarray(mode)
        switch = np.zeros(len(t), bool)
        if len(t) > 1:
            changed = mode[1:] != mode[:-1]
            switch[1:] |= changed
            switch[2:] |= changed[:-1]
        out["du_impact_noswitch_p99"], out["du_impact_noswitch_max"] = _stats(du[near & ~switch])
    names = list(motor_names) if motor_names is not None else [str(i) for i in range(u.shape[1])]
    if len(u):
        lim = at_limit(u if u_applied is None else u_applied, limits)
        runs = [longest_run(lim[:, i]) for i in range(u.shape[1])]
        out["limit_fraction"] = float(lim.mean())
        out["limit_fraction_motor"] = {n: round(float(x), 5) for n, x in zip(names, lim.mean(axis=0))}
        out["limit_run_max_motor"] = dict(zip(names, runs))
        i = int(np.argmax(runs))
        out["limit_run_max"], out["limit_run_max_name"] = int(runs[i]), names[i]
    else:
        out.update(limit_fraction=None, limit_fraction_motor={}, limit_run_max_motor={}, limit_run_max=0,
                   limit_run_max_name=None)
    return out


def velocity_error_metrics(t: np.ndarray, v_true: np.ndarray, v_est: np.ndarray, tds: Sequence[float], window: float,
                           warmup: float) -> dict:
    """Estimated-velocity error (module docstring): ``vel_err_impact_max`` (mean over touchdowns
    ≥ warmup of the largest ‖v̂ − v‖ within ±window), ``vel_err_impact_p99``, ``vel_err_rms``
    (m/s). ``v_true``, ``v_est``: (n, 3) pelvis linear velocity in world."""
    t = np.asarray(t, float)
    e = np.linalg.norm(np.asarray(v_est, float) - np.asarray(v_true, float), axis=1)
    peaks = []
    for ti in tds:
        if ti < warmup:
            continue
        sel = np.abs(t - ti) <= window + 1e-12
        if sel.any():
            peaks.append(float(e[sel].max()))
    near = near_mask(t, tds, window, warmup)
    after = t >= warmup - 1e-12
    return {"vel_err_impact_max": float(np.mean(peaks)) if peaks else None,
            "vel_err_impact_p99": _stats(e[near])[0],
            "vel_err_rms": float(np.sqrt(np.mean(e[after] ** 2))) if after.any() else None}


def feedback_peaks(t: np.ndarray, times: Sequence[float], series: np.ndarray, window: float, warmup: float) -> float | None:
    """Mean over ``times`` ≥ ``warmup`` of the largest finite value of ``series`` within ±window
    (the Fig. 4 peak of a feedback norm around each touchdown); None without any."""
    t = np.asarray(t, float)
    series = np.asarray(series, float)
    vals = []
    for ti in times:
        if ti < warmup:
            continue
        s = series[np.abs(t - ti) <= window + 1e-12]
        s = s[np.isfinite(s)]
        if s.size:
            vals.append(float(s.max()))
    return float(np.mean(vals)) if vals else None


def touchdown_metrics(t, mode, contact, fb, warmup: float, window: float) -> dict:
    """Predicted touchdowns (mode enters LS = 0 / RS = 2), actual ones (``touchdowns``), actual −
    predicted per foot (nearest prediction, within 0.2 s), and the Fig. 4 peaks
    (``feedback_peaks``) of the applied and raw feedback per group (``fb``: ``foot``,
    ``foot_raw``, ``pelvis``, ``pelvis_raw``) around predicted and actual touchdowns."""
    t = np.asarray(t, float)
    mode = np.asarray(mode)
    pred: list[list[float]] = [[], []]
    for i in range(1, len(mode)):
        if mode[i] != mode[i - 1] and mode[i] in (0, 2):
            pred[0 if mode[i] == 0 else 1].append(float(t[i]))
    act = touchdowns(t, contact)
    dts = []
    for f in range(2):
        p = np.array(pred[f])
        for ta in act[f]:
            if ta >= warmup and p.size:
                j = int(np.argmin(np.abs(p - ta)))
                if abs(p[j] - ta) < 0.2:
                    dts.append(ta - p[j])
    all_pred = sorted(pred[0] + pred[1])
    all_act = sorted(act[0] + act[1])
    out = {"touchdowns_predicted": int(sum(x >= warmup for x in all_pred)),
           "touchdowns_actual": int(sum(x >= warmup for x in all_act)),
           "td_offset_mean": float(np.mean(dts)) if dts else None,
           "td_offset_sd": float(np.std(dts)) if len(dts) > 1 else None,
           "td_offsets": [round(float(x), 4) for x in dts]}
    for key in ("foot", "pelvis"):
        for at, times in (("pred", all_pred), ("act", all_act)):
            out[f"peak_{key}_{at}"] = feedback_peaks(t, times, fb[key], window, warmup)
            out[f"peak_{key}_raw_{at}"] = feedback_peaks(t, times, fb[f"{key}_raw"], window, warmup)
    return out


def rate_metrics(qdot: np.ndarray, motor_names: Sequence[str] | None = None, bound: float = RATE_BOUND) -> dict:
    """Motor-joint rate metrics (module docstring) of ``qdot`` ((n, motors), rad/s, one row per
    tick): ``peak_joint_rate`` (rad/s), ``peak_joint_rate_name``, ``rate_over_ticks`` (ticks with
    some |q̇| > ``bound``). Non-finite rates count as over the bound and as the peak (inf)."""
    q = np.abs(np.asarray(qdot, float))
    if q.ndim != 2:
        raise ValueError(f"qdot must be (ticks, motors); got shape {q.shape}")
    names = list(motor_names) if motor_names is not None else [str(i) for i in range(q.shape[1])]
    if len(names) != q.shape[1]:
        raise ValueError(f"{len(names)} motor names for {q.shape[1]} columns")
    if not len(q):
        return {"peak_joint_rate": 0.0, "peak_joint_rate_name": None, "rate_over_ticks": 0}
    q = np.where(np.isfinite(q), q, np.inf)
    i, j = np.unravel_index(int(np.argmax(q)), q.shape)
    return {"peak_joint_rate": float(q[i, j]), "peak_joint_rate_name": names[j],
            "rate_over_ticks": int(np.count_nonzero((q > bound).any(axis=1)))}
