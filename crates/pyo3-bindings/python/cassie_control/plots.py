"""Plots of a run from its log arrays (``cassie_control.logs.read`` or ``Recorder.arrays()``), and
the ``python -m cassie_control plot LOG.mcap`` command for any controller log (a Python run's or
the robot binary's: its safety events, ``/robot/safety``, are marked on the time axis).

Arrays: ``t`` (n,), ``mode`` (n,), ``alpha`` (n,), ``u`` (n, 10), ``q`` (n, 23), ``v`` (n, 22) and,
per objective name, ``<name>.<field>`` (n, 3) for the fields of ``Controller.record()``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

MOTORS = ["roll L", "yaw L", "pitch L", "knee L", "toe L", "roll R", "yaw R", "pitch R", "knee R", "toe R"]


def impact_times(arrays: dict) -> np.ndarray:
    """Nominal touchdowns: ticks where the mode enters a stance (0 = LS, 2 = RS)."""
    mode = np.asarray(arrays["mode"])
    t = np.asarray(arrays["t"])
    entered = (mode[1:] != mode[:-1]) & np.isin(mode[1:], (0, 2))
    return t[1:][entered]


def feedback_merit(arrays: dict, names=("left_foot", "right_foot", "pelvis_rot"), window=0.05, at=None,
                   warmup: float = 2.0) -> dict:
    """Peak and RMS of |Kd(ẏ_des − ẏ)| within ±window of impacts (nominal ones unless ``at`` gives
    others) after ``warmup`` s, raw vs projected, per objective (active ticks only)."""
    t = np.asarray(arrays["t"])
    impacts = impact_times(arrays) if at is None else np.asarray(at)
    impacts = impacts[impacts >= warmup]
    near = np.zeros_like(t, dtype=bool)
    for ti in impacts:
        near |= np.abs(t - ti) <= window
    out = {}
    for n in names:
        sel = near & np.asarray(arrays[f"{n}.active"]).astype(bool)
        raw = np.linalg.norm(np.asarray(arrays[f"{n}.feedback_raw"]), axis=1)[sel]
        proj = np.linalg.norm(np.asarray(arrays[f"{n}.feedback_projected"]), axis=1)[sel]
        if raw.size == 0:
            continue
        out[n] = {"raw_peak": float(raw.max()), "projected_peak": float(proj.max()),
                  "raw_rms": float(np.sqrt(np.mean(raw ** 2))), "projected_rms": float(np.sqrt(np.mean(proj ** 2)))}
    return out


def plot_run(arrays: dict, path: str | Path, title: str = "", events: list[tuple[float, str]] | None = None) -> Path:
    """Tracking errors, torques, and the Fig. 4-style feedback around impacts, in one PNG.
    ``events``: (time s, label) marked on every panel (the robot binary's safety events)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(arrays["t"])
    fig, ax = plt.subplots(4, 1, figsize=(11, 12), sharex=False)
    q = np.asarray(arrays["q"])
    v = np.asarray(arrays["v"])
    ax[0].plot(t, v[:, 0], label="pelvis vx (world)")
    ax[0].plot(t, np.asarray(arrays["command"])[:, 0], "--", label="vx command (filtered)")
    ax[0].plot(t, q[:, 2], label="pelvis z")
    ax[0].set_ylabel("m/s, m")
    ax[0].legend(loc="upper left", fontsize=8)
    ax[0].set_title(title or "Cassie running")
    for n, lab in (("pelvis_trans_left_stance", "pelvis z err (LS)"), ("pelvis_trans_right_stance", "pelvis z err (RS)")):
        e = np.asarray(arrays[f"{n}.error"])[:, 2]
        act = np.asarray(arrays[f"{n}.active"]).astype(bool)
        ax[1].plot(t[act], e[act], ".", ms=1, label=lab)
    for n in ("left_foot", "right_foot"):
        e = np.linalg.norm(np.asarray(arrays[f"{n}.error"]), axis=1)
        act = np.asarray(arrays[f"{n}.active"]).astype(bool)
        ax[1].plot(t[act], e[act], ".", ms=1, label=f"|{n} err|")
    ax[1].set_ylabel("tracking error (m)")
    ax[1].legend(loc="upper left", fontsize=8, markerscale=8)
    u = np.asarray(arrays["u"])
    for k in range(u.shape[1]):
        ax[2].plot(t, u[:, k], lw=0.6, label=MOTORS[k])
    ax[2].set_ylabel("torque (N·m)")
    ax[2].legend(loc="upper left", fontsize=7, ncol=5)
    # Fig. 4: swing-foot velocity feedback around impacts, raw vs projected.
    impacts = impact_times(arrays)
    for n, c in (("left_foot", "C0"), ("right_foot", "C1"), ("pelvis_rot", "C2")):
        raw = np.linalg.norm(np.asarray(arrays[f"{n}.feedback_raw"]), axis=1)
        proj = np.linalg.norm(np.asarray(arrays[f"{n}.feedback_projected"]), axis=1)
        ax[3].plot(t, raw, color=c, lw=0.5, alpha=0.5, label=f"{n} raw")
        ax[3].plot(t, proj, color=c, lw=1.0, label=f"{n} projected")
    for ti in impacts:
        ax[3].axvline(ti, color="k", lw=0.3)
    ax[3].plot(t, np.asarray(arrays["alpha"]) * 10, "k:", lw=0.8, label="10·α")
    if impacts.size:
        mid = impacts[len(impacts) // 2]
        ax[3].set_xlim(mid - 0.6, mid + 0.6)
    ax[3].set_ylabel("|Kd(ẏ_des − ẏ)|")
    ax[3].set_xlabel("t (s)")
    ax[3].legend(loc="upper left", fontsize=7, ncol=3)
    for te, label in events or []:
        for a in ax:
            a.axvline(te, color="C3", lw=1.0, ls="--", alpha=0.8)
        ax[0].annotate(label, (te, 1.0), xycoords=("data", "axes fraction"), rotation=90, va="top", ha="right",
                       fontsize=7, color="C3", xytext=(-2, -2), textcoords="offset points")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def arrays_from_log(path) -> dict:
    """The plot arrays of a controller MCAP log (``cassie_control.logs.read``)."""
    from . import logs
    tick = logs.read(path)["/controller/tick"]
    out = {}
    for k, v in tick.items():
        out[k[len("objectives."):] if k.startswith("objectives.") else k] = v
    return out


class Recorder:
    """Collects ``Controller.record()`` every tick into arrays (in memory)."""

    def __init__(self):
        self.rows: list[dict] = []

    def __call__(self, t, controller, d) -> None:
        self.rows.append(controller.record())

    def arrays(self) -> dict:
        if not self.rows:
            return {}
        out = {k: np.array([r[k] for r in self.rows]) for k in ("t", "q", "v", "command", "mode", "alpha", "u", "qp_status", "iterations", "solve_time")}
        fields = self.rows[0]["objective_fields"]
        for name in self.rows[0]["objectives"]:
            vals = np.array([r["objectives"][name]["values"] for r in self.rows])  # (n, fields, 3)
            out[f"{name}.active"] = np.array([r["objectives"][name]["active"] for r in self.rows])
            for i, f in enumerate(fields):
                out[f"{name}.{f}"] = vals[:, i, :]
        return out


def plot_fig4(arrays: dict, path: str | Path, window: float = 0.1, warmup: float = 2.0) -> Path:
    """The paper's Fig. 4: velocity feedback Kd(ẏ_des − ẏ) of the swing foot and the pelvis
    orientation around each nominal touchdown, raw vs projected, aligned on the touchdown."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.asarray(arrays["t"])
    impacts = impact_times(arrays)
    impacts = impacts[(impacts >= warmup) & (impacts <= t[-1] - window)]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharey=False)
    for ax, names, title in ((axes[0], ("left_foot", "right_foot"), "swing feet"), (axes[1], ("pelvis_rot",), "pelvis orientation")):
        for ti in impacts:
            sel = np.abs(t - ti) <= window
            for n in names:
                act = np.asarray(arrays[f"{n}.active"]).astype(bool) & sel
                raw = np.linalg.norm(np.asarray(arrays[f"{n}.feedback_raw"]), axis=1)
                proj = np.linalg.norm(np.asarray(arrays[f"{n}.feedback_projected"]), axis=1)
                ax.plot((t[act] - ti) * 1e3, raw[act], color="0.6", lw=0.7)
                ax.plot((t[act] - ti) * 1e3, proj[act], color="C3", lw=0.9)
        ax.axvspan(-50, 50, color="C0", alpha=0.08)
        ax.set_title(f"{title}: raw (grey) vs projected (red)")
        ax.set_xlabel("time from nominal touchdown (ms)")
        ax.set_ylabel("|Kd(ẏ_des − ẏ)|")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


# ------------------------------------------------------------------ python -m cassie_control plot
def safety_events(data: dict) -> list[tuple[float, str]]:
    """(t, "event: reason") of the robot binary's ``/robot/safety`` channel (empty if none)."""
    safety = data.get("/robot/safety")
    if not safety:
        return []
    t = np.asarray(safety.get("t", safety["log_time"]), dtype=float)
    events = [str(e) for e in safety.get("event", [])]
    reasons = [str(r) for r in safety.get("reason", [""] * len(events))]
    return [(float(ti), f"{e}: {r}" if r else e) for ti, e, r in zip(t, events, reasons)]


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("log", type=Path, help="an MCAP log (python -m cassie_control run --log, or cassie-control --log)")
    p.add_argument("--out", type=Path, help="PNG to write (default: the log's name with .png)")
    p.add_argument("--title", default="", help="figure title (default: the log's name)")


def main(args: argparse.Namespace) -> int:
    import sys
    from . import logs
    from .cli import BadInput
    if not args.log.is_file():
        raise BadInput(f"{args.log}: no such log file")
    try:
        data = logs.read(args.log)
    except logs.LogReadError as e:
        raise BadInput(f"{args.log}: {e}") from e
    if not data:
        raise BadInput(f"{args.log}: no controller messages (not an MCAP log of cassie-control?)")
    tick = data.get("/controller/tick")
    if not tick or "q" not in tick:
        raise BadInput(f"{args.log}: no /controller/tick channel (topics: {', '.join(sorted(data)) or 'none'}); "
                       "the controller never ran?")
    arrays = {(k[len("objectives."):] if k.startswith("objectives.") else k): v for k, v in tick.items()}
    events = safety_events(data)
    out = args.out or args.log.with_suffix(".png")
    plot_run(arrays, out, title=args.title or args.log.name, events=events)
    print(f"plot: {out} ({len(arrays['t'])} ticks, {len(events)} safety events)", file=sys.stderr)
    return 0
