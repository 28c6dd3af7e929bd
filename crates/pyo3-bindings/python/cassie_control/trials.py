"""``python -m cassie_control trials``: does the impact-invariant projection make running more robust?

N seeded trials per cell (speed × uncertainty source and magnitude × controller condition), in a
process pool over the cores. A trial is reproducible from its seed: its randomness depends on
(seed, source, magnitude) only, so the conditions of one seed see the same terrain, pushes, clock
jitter or model error and can be compared pairwise (exact two-sided sign test on the discordant
pairs). One JSON line per trial goes to ``--out``; the summary table is printed and written to the
``trials`` section of ``docs/experiments.md``; plots go to ``--plots``.

Sources (``terrain.py``): ``terrain`` (foothold height ±m, redrawn per step), ``timing`` (FSM clock
jitter ±s), ``push`` (pelvis force pulses, N), ``model`` (pelvis mass/inertia and spring stiffness
scaled by 1 ± m), ``none``. Sensor noise is not a source: no estimator observer exists for
``simulate`` yet.

Conditions (``CONDITIONS``): projection ``off``; ``nominal`` (the paper's window on the FSM clock);
``detected`` (window on the touchdown detected from foot contact); ``detected_noscale`` (and the λ
regularisers not scaled by 1 + α); ``detected_feet`` (only the swing feet and pelvis projected);
``nominal_noscale``.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import math
import os
import re
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

import numpy as np

from .experiments import DOC, rewrite_section

SOURCES = ["none", "terrain", "timing", "push", "model"]
UNITS = {"none": "", "terrain": "m", "timing": "s", "push": "N", "model": "×"}
PROJECTED_NAMES = ["pelvis_trans_left_stance", "pelvis_trans_right_stance", "pelvis_rot", "left_foot",
                   "right_foot", "left_toe", "right_toe", "hip_yaw_left", "hip_yaw_right"]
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
WINDOW = 0.05
WARMUP = 2.0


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


def settings_for(condition: str, base: str | None = None) -> str:
    """The controller settings text of a condition (every projection setting explicit), on top of
    ``base`` (default: ``--settings`` if given, else the shipped settings)."""
    if base is None:
        base = _BASE_SETTINGS
    if base is None:
        from . import Controller
        base = Controller.default_settings()
    text = base
    for table, key, value in CONDITIONS[condition]:
        text = set_toml(text, table, key, value)
    return text


def _rng(seed: int, source: str, magnitude: float) -> np.random.Generator:
    return np.random.default_rng([int(seed), SOURCES.index(source), int(round(magnitude * 1e6))])


def run_trial(spec: dict, trace: bool = False) -> dict:
    """One trial: ``spec`` = speed, condition, source, magnitude, seed, duration. Returns the spec,
    the ``simulate`` metrics (without wall-clock ones) and the touchdown/feedback metrics."""
    import mujoco  # noqa: F401
    from . import terrain as T
    from .sim import ContactSensor, simulate

    source, mag, seed, dur = spec["source"], float(spec["magnitude"]), int(spec["seed"]), float(spec["duration"])
    rng = _rng(seed, source, mag)
    scales = {}
    if source == "model":
        s_mass, s_k = (float(x) for x in rng.uniform(1 - mag, 1 + mag, 2))
        scales = {"mass_scale": s_mass, "inertia_scale": s_mass, "stiffness_scale": s_k}
    m = T.build_model(terrain=source == "terrain", **scales)
    perturb, offset = None, 0.0
    if source == "terrain":
        perturb = T.Footholds(m, rng, mag)
    elif source == "push":
        perturb = T.Pushes(m, rng, mag)
    elif source == "timing":
        offset = T.ClockJitter(rng, mag, dur)
    sensor = ContactSensor(m)
    n = int(round(dur / 1e-3))
    t_arr, mode = np.zeros(n), np.full(n, -1)
    contact = np.zeros((n, 2), dtype=bool)
    fb = {k: np.full(n, np.nan) for k in ("foot_raw", "foot", "pelvis_raw", "pelvis")}
    alpha = np.zeros(n)
    count = [0]

    def on_tick(t, ctrl, d):
        k = count[0]
        count[0] += 1
        r = ctrl.record()
        t_arr[k], mode[k], alpha[k] = t, r["mode"], r["alpha"]
        contact[k] = sensor.read(d)[0]
        obj = r["objectives"]
        for key, names in FEEDBACK.items():
            raw = [np.linalg.norm(obj[nm]["values"][4]) for nm in names if obj[nm]["active"]]
            proj = [np.linalg.norm(obj[nm]["values"][5]) for nm in names if obj[nm]["active"]]
            if raw:
                fb[f"{key}_raw"][k], fb[key][k] = max(raw), max(proj)

    res = simulate(duration=dur, speed=float(spec["speed"]), settings=settings_for(spec["condition"]), model=m,
                   perturb=perturb, controller_time_offset=offset, on_tick=on_tick)
    k = count[0]
    t_arr, mode, contact, alpha = t_arr[:k], mode[:k], contact[:k], alpha[:k]
    fb = {key: v[:k] for key, v in fb.items()}
    out = dict(spec)
    r = json.loads(res.json())
    r.pop("realtime_factor", None)
    out.update(r)
    out.update(touchdown_metrics(t_arr, mode, contact, fb))
    if source == "model":
        out.update(scales)
    if trace:
        out["trace"] = {"t": t_arr.tolist(), "mode": mode.tolist(), "alpha": alpha.tolist(),
                        "contact": contact.tolist(), **{key: v.tolist() for key, v in fb.items()}}
    return out


def touchdown_metrics(t, mode, contact, fb, warmup: float = WARMUP, window: float = WINDOW) -> dict:
    """Predicted touchdowns (mode enters LS/RS), actual ones (a foot's contact rises after ≥ 30 ms
    without), actual − predicted per foot (nearest, within 0.2 s), and the mean over touchdowns of
    the applied (projected) feedback's peak within ±window of each, per group (feet, pelvis)."""
    pred = [[], []]
    for i in range(1, len(mode)):
        if mode[i] != mode[i - 1] and mode[i] in (0, 2):
            pred[0 if mode[i] == 0 else 1].append(float(t[i]))
    act = [[], []]
    for f in range(2):
        off_since = None
        for i in range(len(t)):
            if not contact[i, f]:
                off_since = t[i] if off_since is None else off_since
            else:
                if off_since is not None and t[i] - off_since >= 0.03:
                    act[f].append(float(t[i]))
                off_since = None
    dts = []
    for f in range(2):
        p = np.array(pred[f])
        for ta in act[f]:
            if ta >= warmup and p.size:
                j = int(np.argmin(np.abs(p - ta)))
                if abs(p[j] - ta) < 0.2:
                    dts.append(ta - p[j])

    def peaks(times, series):
        vals = []
        for ti in times:
            if ti < warmup:
                continue
            sel = np.abs(t - ti) <= window
            s = series[sel]
            s = s[np.isfinite(s)]
            if s.size:
                vals.append(float(s.max()))
        return float(np.mean(vals)) if vals else None

    all_pred = sorted(pred[0] + pred[1])
    all_act = sorted(act[0] + act[1])
    out = {"touchdowns_predicted": int(sum(x >= warmup for x in all_pred)), "touchdowns_actual": int(sum(x >= warmup for x in all_act)),
           "td_offset_mean": float(np.mean(dts)) if dts else None, "td_offset_sd": float(np.std(dts)) if len(dts) > 1 else None,
           "td_offsets": [round(float(x), 4) for x in dts]}
    for key in ("foot", "pelvis"):
        for at, times in (("pred", all_pred), ("act", all_act)):
            out[f"peak_{key}_{at}"] = peaks(times, fb[key])
            out[f"peak_{key}_raw_{at}"] = peaks(times, fb[f"{key}_raw"])
    return out


def sign_test(b: int, c: int) -> float:
    """Exact two-sided sign (binomial, p = 1/2) test on b vs c discordant pairs."""
    n = b + c
    if n == 0:
        return 1.0
    k = min(b, c)
    return min(1.0, 2 * sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n)


def cells(args) -> list[dict]:
    """The campaign's trial specs."""
    specs = []
    n, dur = args.n, args.duration

    def add(speed, source, mag, conds):
        for c in conds:
            for s in range(args.seed0, args.seed0 + n):
                specs.append({"speed": speed, "condition": c, "source": source, "magnitude": mag, "seed": s, "duration": dur})

    for src, mag in (("terrain", args.terrain), ("timing", args.timing)):
        if mag:
            for v in args.speeds:
                add(v, src, mag, args.conditions)
    for mag in args.terrain_sweep:
        if mag != args.terrain or args.sweep_speed not in args.speeds:
            add(args.sweep_speed, "terrain", mag, args.sweep_conditions)
    for src, mag in (("push", args.push), ("model", args.model_error)):
        if mag:
            add(args.sweep_speed, src, mag, args.sweep_conditions)
    return specs


def summarise(rows: list[dict]) -> list[dict]:
    """Per cell (speed, source, magnitude, condition): falls, time to fall, speed, peaks, spread,
    and the paired sign test against ``off`` (and ``nominal`` for the others)."""
    by = {}
    for r in rows:
        by.setdefault((r["speed"], r["source"], r["magnitude"], r["condition"]), {})[r["seed"]] = r
    out = []
    for (v, src, mag, cond), trials in sorted(by.items(), key=lambda kv: (kv[0][1], kv[0][2], kv[0][0], list(CONDITIONS).index(kv[0][3]))):
        rs = list(trials.values())
        fell = [r for r in rs if r["fell"]]

        def mean(key, of=rs):
            xs = [r[key] for r in of if r.get(key) is not None]
            return float(np.mean(xs)) if xs else None

        offs = [x for r in rs for x in r["td_offsets"]]
        s = {"speed": v, "source": src, "magnitude": mag, "condition": cond, "n": len(rs), "falls": len(fell),
             "time_to_fall": mean("time_to_fall", fell), "mean_speed": mean("mean_speed"),
             "td_sd": float(np.std(offs)) if len(offs) > 1 else None, "td_mean": float(np.mean(offs)) if offs else None}
        for key in ("peak_foot_pred", "peak_pelvis_pred", "peak_foot_act", "peak_pelvis_act",
                    "peak_foot_raw_pred", "peak_pelvis_raw_pred", "peak_foot_raw_act", "peak_pelvis_raw_act"):
            s[key] = mean(key)
        for ref in ("off", "nominal"):
            other = by.get((v, src, mag, ref))
            if ref == cond or other is None:
                continue
            seeds = sorted(set(trials) & set(other))
            b = sum(trials[k]["fell"] and not other[k]["fell"] for k in seeds)  # fell only with this condition
            c = sum(other[k]["fell"] and not trials[k]["fell"] for k in seeds)  # fell only with the reference
            s[f"vs_{ref}"] = {"pairs": len(seeds), "only_this": b, "only_ref": c, "p": sign_test(b, c)}
        out.append(s)
    return out


def _f(x, fmt="{:.2f}", none="–"):
    return none if x is None else fmt.format(x)


def _mag(src, mag):
    if src == "terrain":
        return f"±{mag * 100:g} cm"
    if src == "timing":
        return f"±{mag * 1000:g} ms"
    if src == "push":
        return f"{mag:g} N"
    if src == "model":
        return f"×(1 ± {mag:g})"
    return "–"


def table(summary: list[dict]) -> str:
    lines = ["| speed (m/s) | uncertainty | condition | falls / N | mean time to fall (s) | mean speed (m/s) | "
             "peak feedback ±50 ms of predicted TD: swing foot, pelvis rot | same, of actual TD | TD actual − predicted: mean, s.d. (ms) | "
             "vs off: fell only with / only off, p |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        vs = s.get("vs_off")
        cmp_ = "–" if vs is None else f"{vs['only_this']} / {vs['only_ref']}, p = {vs['p']:.3g}"
        if vs and vs["p"] < 0.05:
            cmp_ = f"**{cmp_}**"
        lines.append(f"| {s['speed']:.1f} | {s['source']} {_mag(s['source'], s['magnitude'])} | {s['condition']} | {s['falls']} / {s['n']} | "
                     f"{_f(s['time_to_fall'], '{:.1f}')} | {_f(s['mean_speed'])} | {_f(s['peak_foot_pred'], '{:.1f}')}, {_f(s['peak_pelvis_pred'], '{:.1f}')} | "
                     f"{_f(s['peak_foot_act'], '{:.1f}')}, {_f(s['peak_pelvis_act'], '{:.1f}')} | "
                     f"{_f(s['td_mean'] and s['td_mean'] * 1e3, '{:+.0f}')}, {_f(s['td_sd'] and s['td_sd'] * 1e3, '{:.0f}')} | {cmp_} |")
    return "\n".join(lines)


def verdicts(summary: list[dict]) -> list[str]:
    """One line per (speed, source, magnitude): does the projection make running more robust?"""
    out = []
    groups = {}
    for s in summary:
        groups.setdefault((s["source"], s["magnitude"], s["speed"]), []).append(s)
    for (src, mag, v), ss in sorted(groups.items()):
        off = next((s for s in ss if s["condition"] == "off"), None)
        if off is None:
            continue
        parts = []
        for s in ss:
            vs = s.get("vs_off")
            if not vs:
                continue
            word = ("less robust" if vs["only_this"] > vs["only_ref"] else "more robust") if vs["p"] < 0.05 else "no significant difference"
            parts.append(f"{s['condition']} {s['falls']}/{s['n']} vs off {off['falls']}/{off['n']}: {word} (p = {vs['p']:.2g})")
        out.append(f"- {v:.1f} m/s, {src} {_mag(src, mag)}: " + "; ".join(parts))
    return out


def pooled(summary: list[dict]) -> list[str]:
    """Sign tests pooled over cells (the pairs are independent trials): per condition vs off (and vs
    nominal), per (source, magnitude) over speeds, and over every cell."""
    groups: dict[tuple, list[int]] = {}
    for s in summary:
        for ref in ("off", "nominal"):
            vs = s.get(f"vs_{ref}")
            if not vs:
                continue
            for key in ((ref, s["condition"], s["source"], s["magnitude"]), (ref, s["condition"], "all", None)):
                g = groups.setdefault(key, [0, 0, 0, 0])
                g[0] += vs["only_this"]
                g[1] += vs["only_ref"]
                g[2] += vs["pairs"]
                g[3] += 1
    out = []
    order = lambda kv: (kv[0][0] != "off", kv[0][2] == "all", kv[0][2], kv[0][3] or 0, list(CONDITIONS).index(kv[0][1]))
    for (ref, cond, src, mag), (b, c, n, k) in sorted(groups.items(), key=order):
        where = "every cell" if src == "all" else f"{src} {_mag(src, mag)}"
        p = sign_test(b, c)
        word = ("less robust" if b > c else "more robust") if p < 0.05 else "no significant difference"
        out.append(f"- {cond} vs {ref}, {where} ({k} cells, {n} pairs): fell only with {cond} {b}, only with {ref} {c}, "
                   f"p = {p:.2g}: {word}")
    return out


def plot_falls(summary: list[dict], path: Path) -> Path | None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    groups = {}
    for s in summary:
        groups.setdefault((s["source"], s["speed"]), {}).setdefault(s["condition"], []).append((s["magnitude"], s["falls"] / s["n"]))
    groups = {k: v for k, v in groups.items() if any(len(x) > 1 for x in v.values())}
    if not groups:
        return None
    fig, axes = plt.subplots(1, len(groups), figsize=(5.5 * len(groups), 4), squeeze=False)
    for ax, ((src, v), conds) in zip(axes[0], sorted(groups.items())):
        for c, pts in conds.items():
            pts = sorted(pts)
            ax.plot([p[0] * (100 if src == "terrain" else 1000 if src == "timing" else 1) for p in pts], [p[1] for p in pts], "o-", label=c)
        ax.set_xlabel(f"{src} magnitude ({'cm' if src == 'terrain' else 'ms' if src == 'timing' else UNITS[src]})")
        ax.set_ylabel("fraction of trials that fell")
        ax.set_title(f"{v:.1f} m/s, {src}")
        ax.set_ylim(-0.05, 1.05)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_traces(traces: dict[str, dict], path: Path, title: str) -> Path:
    """Fig. 4 style: applied feedback |Kd(ẏ_des − ẏ)| (projected when on) of the swing foot and the
    pelvis orientation, aligned on the actual touchdowns (grey: raw), per condition."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, len(traces), figsize=(5 * len(traces), 7), squeeze=False, sharey="row")
    for j, (cond, tr) in enumerate(traces.items()):
        t = np.array(tr["t"])
        contact = np.array(tr["contact"], dtype=bool)
        tds = []
        for f in range(2):
            rise = np.flatnonzero(contact[1:, f] & ~contact[:-1, f]) + 1
            tds += [t[i] for i in rise if t[i] >= WARMUP]
        for i, key in enumerate(("foot", "pelvis")):
            ax = axes[i, j]
            raw, app = np.array(tr[f"{key}_raw"], dtype=float), np.array(tr[key], dtype=float)
            for ti in tds:
                sel = np.abs(t - ti) <= 0.1
                ax.plot((t[sel] - ti) * 1e3, raw[sel], color="0.7", lw=0.6)
                ax.plot((t[sel] - ti) * 1e3, app[sel], color="C3", lw=0.8)
            ax.axvspan(-50, 50, color="C0", alpha=0.08)
            ax.set_title(f"{cond}: {'swing foot' if key == 'foot' else 'pelvis orientation'}")
            ax.set_xlabel("time from actual touchdown (ms)")
            ax.set_ylabel("|Kd(ẏ_des − ẏ)| applied (red), raw (grey)")
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def _floats(s: str) -> list[float]:
    return [float(x) for x in s.split(",") if x.strip()]


def _names(s: str) -> list[str]:
    names = [x.strip() for x in s.split(",") if x.strip()]
    for n in names:
        if n not in CONDITIONS:
            raise argparse.ArgumentTypeError(f"unknown condition {n!r} (one of {', '.join(CONDITIONS)})")
    return names


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--n", type=int, default=16, help="seeds per cell")
    p.add_argument("--seed0", type=int, default=0, help="first seed")
    p.add_argument("--duration", type=float, default=8.0, help="simulated time per trial (s)")
    p.add_argument("--speeds", type=_floats, default=[0.5, 1.0, 1.5], help="speeds of the main cells (m/s)")
    p.add_argument("--conditions", type=_names, default=["off", "nominal", "detected", "detected_noscale", "detected_feet"])
    p.add_argument("--terrain", type=float, default=0.03, help="foothold height ± (m) of the main cells; 0: none")
    p.add_argument("--timing", type=float, default=0.03, help="FSM clock jitter ± (s) of the main cells; 0: none")
    p.add_argument("--terrain-sweep", type=_floats, default=[0.01, 0.02, 0.03, 0.04], help="terrain magnitudes (m) at --sweep-speed")
    p.add_argument("--push", type=float, default=60.0, help="push pulse force (N) at --sweep-speed; 0: none")
    p.add_argument("--model-error", type=float, default=0.2, help="mass/inertia/stiffness scale error at --sweep-speed; 0: none")
    p.add_argument("--sweep-speed", type=float, default=1.0)
    p.add_argument("--sweep-conditions", type=_names, default=["off", "nominal", "detected"])
    p.add_argument("--settings", type=Path, default=None,
                   help="controller settings TOML the conditions are applied to (default: the shipped settings)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", type=Path, default=Path("out/trials.jsonl"))
    p.add_argument("--plots", type=Path, default=Path("out/trials"), help="folder of trials_falls.png, trials_fig4.png")
    p.add_argument("--doc", type=Path, default=DOC)
    p.add_argument("--no-doc", action="store_true", help="do not touch the markdown file")
    p.add_argument("--no-progress", action="store_true")
    p.add_argument("--from-jsonl", type=Path, default=None,
                   help="re-render the summary, doc and plots from this trials file instead of running the trials "
                        "(the Fig. 4 trace runs are re-run)")


def command_line(args) -> str:
    a = [f"--n {args.n}", f"--duration {args.duration:g}", f"--speeds {','.join(f'{x:g}' for x in args.speeds)}",
         f"--conditions {','.join(args.conditions)}", f"--terrain {args.terrain:g}", f"--timing {args.timing:g}",
         f"--terrain-sweep {','.join(f'{x:g}' for x in args.terrain_sweep)}", f"--push {args.push:g}",
         f"--model-error {args.model_error:g}", f"--sweep-speed {args.sweep_speed:g}",
         f"--sweep-conditions {','.join(args.sweep_conditions)}"]
    if getattr(args, "settings", None) is not None:
        a.append(f"--settings {args.settings}")
    return "python -m cassie_control trials " + " ".join(a)


def main(args: argparse.Namespace) -> int:
    specs = cells(args)
    trace_conds = [c for c in ("off", "nominal", "detected") if c in args.conditions] or args.conditions[:2]
    trace_speed = args.sweep_speed if args.sweep_speed in args.speeds else args.speeds[0]
    trace_specs = [{"speed": trace_speed, "condition": c, "source": "terrain", "magnitude": args.terrain or 0.03,
                    "seed": args.seed0, "duration": min(args.duration, 6.0)} for c in trace_conds]
    rows, traces = [], {}
    if args.from_jsonl is not None:
        rows = [json.loads(line) for line in args.from_jsonl.read_text().splitlines() if line.strip()]
        specs = []
        args.out = args.from_jsonl
    args.out.parent.mkdir(parents=True, exist_ok=True)
    base = None
    if getattr(args, "settings", None) is not None:
        from . import Controller
        base = args.settings.read_text()
        Controller(base)  # a clear error now, not in every worker
    _set_base_settings(base)
    with ProcessPoolExecutor(max_workers=args.workers, initializer=_set_base_settings, initargs=(base,)) as pool, (open(os.devnull, "w") if args.from_jsonl else args.out.open("w")) as f:
        futs = {pool.submit(run_trial, s): False for s in specs}
        futs.update({pool.submit(run_trial, s, True): True for s in trace_specs})
        it = as_completed(futs)
        if not args.no_progress:
            from tqdm import tqdm
            it = tqdm(it, total=len(futs), unit="trial", mininterval=1.0)
        for fut in it:
            r = fut.result()
            if futs[fut]:
                traces[r["condition"]] = r["trace"]
                continue
            rows.append(r)
            f.write(json.dumps(r) + "\n")
    summary = summarise(rows)
    falls_png = plot_falls(summary, args.plots / "trials_falls.png")
    fig4_png = plot_traces({c: traces[c] for c in trace_conds if c in traces}, args.plots / "trials_fig4.png",
                           f"{trace_speed:g} m/s, terrain {_mag('terrain', args.terrain or 0.03)}, seed {args.seed0}")
    (args.out.with_suffix(".summary.json")).write_text(json.dumps(summary, indent=1))
    body = [f"Command: `{command_line(args)}` ({_dt.date.today().isoformat()}; {len(rows)} trials of "
            f"{args.duration:g} s, seeds {args.seed0}–{args.seed0 + args.n - 1} per cell, the same seeds in every "
            "condition: paired comparisons use the exact two-sided sign test on the discordant pairs). "
            "Peaks: mean over touchdowns after 2 s of the largest applied |Kd(ẏ_des − ẏ)| (the projected one "
            "when the projection is on) within ±50 ms; TD: touchdown; predicted = the FSM's stance entry, "
            "actual = the foot's MuJoCo contact. Sensor noise is not a source (no estimator observer yet).", "",
            table(summary), "", "Verdicts (projection conditions vs off, p < 0.05 = significant):", "", *verdicts(summary), "",
            "Pooled over cells (same test on the summed discordant pairs):", "", *pooled(summary), ""]
    if falls_png:
        body.append(f"Falls vs uncertainty magnitude: `{falls_png}`. ")
    body.append(f"Fig. 4-style feedback traces, one seed, off vs on: `{fig4_png}`.")
    if not args.no_doc:
        rewrite_section(args.doc, "trials", "\n".join(body))
    print(table(summary))
    print("\n".join(verdicts(summary)))
    print("\n".join(pooled(summary)))
    return 0
