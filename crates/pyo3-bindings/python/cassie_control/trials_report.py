"""Summaries, tables and plots of the trial campaign (``trials.py`` runs the trials).

A *cell* is (speed, sources, realism, state, gain factor, condition); a *group* is a cell without
its condition: the conditions of a group share their seeds, so each seed gives one pair per two
conditions. Paired comparisons use the exact two-sided sign test on the discordant pairs: for
falls, the seeds where only one of the two fell; for a continuous metric (e.g. the torque-change
p99), the seeds where it is lower with one than with the other (ties dropped).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from . import metrics as M
from . import sources as S

REFS = ("off", "nominal")
#: Issue 11: no motor at its torque limit for more than this many consecutive ticks.
LIMIT_RUN_BOUND = 50


def sign_test(b: int, c: int) -> float:
    """Exact two-sided sign (binomial, p = 1/2) test on b vs c discordant pairs."""
    n = b + c
    if n == 0:
        return 1.0
    k = min(b, c)
    return min(1.0, 2 * sum(math.comb(n, i) for i in range(k + 1)) / 2 ** n)


def group_key(r: dict) -> tuple:
    return (r["speed"], r["sources"], r.get("realism", ""), r.get("state", "true"), float(r.get("kd_scale", 1.0)))


def _mean(rs, key):
    xs = [r[key] for r in rs if r.get(key) is not None]
    return float(np.mean(xs)) if xs else None


def _max(rs, key):
    xs = [r[key] for r in rs if r.get(key) is not None]
    return float(np.max(xs)) if xs else None


def _paired_lower(a: dict, b: dict, key: str) -> tuple[int, int, int]:
    """(seeds where a's key < b's, seeds where >, pairs compared)."""
    lo = hi = n = 0
    for s in sorted(set(a) & set(b)):
        x, y = a[s].get(key), b[s].get(key)
        if x is None or y is None:
            continue
        n += 1
        lo += x < y
        hi += x > y
    return lo, hi, n


def summarise(rows: list[dict], order: list[str], refs: tuple[str, ...] = REFS) -> list[dict]:
    """Per cell: falls, time to fall, speed, touchdown offsets, Fig. 4 peaks, effort metrics and
    the paired tests against each of ``refs`` (default ``off`` and ``nominal``: falls, and the
    near-impact |Δu| p99), stored as ``vs_<ref>``."""
    by: dict[tuple, dict[int, dict]] = {}
    for r in rows:
        by.setdefault(group_key(r) + (r["condition"],), {})[r["seed"]] = r
    rank = {c: i for i, c in enumerate(order)}
    out = []
    for key, trials in sorted(by.items(), key=lambda kv: (kv[0][1], kv[0][2], kv[0][3], kv[0][4], kv[0][0], rank.get(kv[0][5], 99))):
        v, src, realism, state, kd, cond = key
        rs = list(trials.values())
        fell = [r for r in rs if r["fell"]]
        offs = [x for r in rs for x in r.get("td_offsets", [])]
        s = {"speed": v, "sources": src, "realism": realism, "state": state, "kd_scale": kd, "condition": cond,
             "n": len(rs), "falls": len(fell), "time_to_fall": _mean(fell, "time_to_fall"), "mean_speed": _mean(rs, "mean_speed"),
             "td_sd": float(np.std(offs)) if len(offs) > 1 else None, "td_mean": float(np.mean(offs)) if offs else None}
        for k in ("peak_foot_pred", "peak_pelvis_pred", "peak_foot_act", "peak_pelvis_act", "peak_foot_raw_pred",
                  "peak_pelvis_raw_pred", "peak_foot_raw_act", "peak_pelvis_raw_act", "du_impact_p99", "du_all_p99",
                  "limit_fraction", "vel_err_impact_max", "vel_err_impact_p99", "vel_err_rms", "du_impact_noswitch_p99"):
            s[k] = _mean(rs, k)
        for k in ("du_impact_max", "du_all_max", "limit_run_max", "peak_joint_rate"):
            s[k] = _max(rs, k)
        s["limit_run_over"] = sum(1 for r in rs if (r.get("limit_run_max") or 0) > LIMIT_RUN_BOUND)
        rated = [r for r in rs if r.get("peak_joint_rate") is not None]  # rows from before the metric have none
        s["rate_over"] = sum(1 for r in rated if r["peak_joint_rate"] > M.RATE_BOUND) if rated else None
        s["distinct"] = distinct_runs(rs)
        for ref in refs:
            other = by.get((v, src, realism, state, kd, ref))
            if ref == cond or other is None:
                continue
            seeds = sorted(set(trials) & set(other))
            b = sum(trials[k]["fell"] and not other[k]["fell"] for k in seeds)  # fell only with this condition
            c = sum(other[k]["fell"] and not trials[k]["fell"] for k in seeds)  # fell only with the reference
            lo, hi, n = _paired_lower(trials, other, "du_impact_p99")
            lo2, hi2, n2 = _paired_lower(trials, other, "du_impact_noswitch_p99")
            s[f"vs_{ref}"] = {"pairs": len(seeds), "only_this": b, "only_ref": c, "p": sign_test(b, c),
                              "du_lower": lo, "du_higher": hi, "du_pairs": n, "du_p": sign_test(lo, hi),
                              "dun_lower": lo2, "dun_higher": hi2, "dun_pairs": n2, "dun_p": sign_test(lo2, hi2)}
        out.append(s)
    return out


def distinct_runs(rows: list[dict]) -> int:
    """How many of a cell's trials differ in outcome (fall, time to fall, mean speed, longest run
    at a torque limit). A cell whose sources draw nothing on the true state (``payload``,
    ``contact``, ``none``) repeats one deterministic run under every seed: 1."""
    def outcome(r):
        return (bool(r["fell"]), r.get("time_to_fall"), round(float(r.get("mean_speed") or 0.0), 9), r.get("limit_run_max"))
    return len({outcome(r) for r in rows})


def _falls(s: dict) -> str:
    """"falls / N", and "(one distinct run)" when every trial of the cell came out the same."""
    text = f"{s['falls']} / {s['n']}"
    return text + " (one distinct run)" if s["n"] > 1 and s.get("distinct") == 1 else text


def _over(count, n) -> str:
    """"count / n", or "–" when the rows have no such metric."""
    return "–" if count is None else f"{count} / {n}"


def _f(x, fmt="{:.2f}", none="–"):
    return none if x is None else fmt.format(x)


def _where(s: dict) -> str:
    w = S.describe_all(S.parse(s["sources"]))
    extra = []
    if s.get("realism"):
        extra.append(s["realism"])
    extra.append({"est": "estimate", "robot": "estimate and its contacts"}.get(s.get("state"), "true state"))
    if float(s.get("kd_scale", 1.0)) != 1.0:
        extra.append(f"Kd ×{s['kd_scale']:g}")
    return f"{w} ({', '.join(extra)})"


def table(summary: list[dict]) -> str:
    """Falls, speed, the Fig. 4 peaks and touchdown timing per cell."""
    lines = ["| speed (m/s) | uncertainty (realism, state) | condition | falls / N | mean time to fall (s) | mean speed (m/s) | "
             "peak feedback ±w of predicted TD: swing foot, pelvis rot | same, of actual TD | TD actual − predicted: mean, s.d. (ms) | "
             "vs off: fell only with / only off, p |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for s in summary:
        vs = s.get("vs_off")
        cmp_ = "–" if vs is None else f"{vs['only_this']} / {vs['only_ref']}, p = {vs['p']:.3g}"
        if vs and vs["p"] < 0.05:
            cmp_ = f"**{cmp_}**"
        lines.append(f"| {s['speed']:.1f} | {_where(s)} | {s['condition']} | {_falls(s)} | "
                     f"{_f(s['time_to_fall'], '{:.1f}')} | {_f(s['mean_speed'])} | {_f(s['peak_foot_pred'], '{:.1f}')}, {_f(s['peak_pelvis_pred'], '{:.1f}')} | "
                     f"{_f(s['peak_foot_act'], '{:.1f}')}, {_f(s['peak_pelvis_act'], '{:.1f}')} | "
                     f"{_f(s['td_mean'] and s['td_mean'] * 1e3, '{:+.0f}')}, {_f(s['td_sd'] and s['td_sd'] * 1e3, '{:.0f}')} | {cmp_} |")
    return "\n".join(lines)


def effort_table(summary: list[dict]) -> str:
    """The paper's metrics per cell: torque change near impacts and overall ("max Δu": the largest
    per-tick change over the motors, metrics.torque_change; no "|" in a markdown cell), time at a
    torque limit, the longest run at a limit, the estimate's velocity error near impacts; "without
    mode switches" leaves out the tick of each gait-mode change and the one after it
    (metrics.effort_metrics)."""
    lines = ["| speed (m/s) | uncertainty (realism, state) | condition | N | max Δu p99 near TD (N·m/tick, mean) | "
             "same, without mode switches | "
             "max Δu near TD (max) | max Δu p99 all (mean) | time at a torque limit (%) | longest run at a limit (ticks, max) | "
             f"trials with a run > {LIMIT_RUN_BOUND} ticks | "
             f"peak motor-joint rate (rad/s, max) | trials over {M.RATE_BOUND:g} rad/s | "
             "‖v̂ − v‖ peak near TD (m/s, mean) | vs off: max Δu p99 lower / higher, p | same, without mode switches |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]

    def cmp(vs, key):
        if vs is None or f"{key}_p" not in vs:
            return "–"
        c = f"{vs[key + '_lower']} / {vs[key + '_higher']}, p = {vs[key + '_p']:.3g}"
        return f"**{c}**" if vs[key + "_p"] < 0.05 else c

    for s in summary:
        vs = s.get("vs_off")
        cmp_ = f"{cmp(vs, 'du')} | {cmp(vs, 'dun')}"
        lines.append(f"| {s['speed']:.1f} | {_where(s)} | {s['condition']} | {s['n']} | {_f(s['du_impact_p99'], '{:.1f}')} | "
                     f"{_f(s.get('du_impact_noswitch_p99'), '{:.1f}')} | "
                     f"{_f(s['du_impact_max'], '{:.1f}')} | {_f(s['du_all_p99'], '{:.1f}')} | "
                     f"{_f(s['limit_fraction'] and s['limit_fraction'] * 100, '{:.2f}')} | {_f(s['limit_run_max'], '{:.0f}')} | "
                     f"{s['limit_run_over']} / {s['n']} | "
                     f"{_f(s.get('peak_joint_rate'), '{:.1f}')} | {_over(s.get('rate_over'), s['n'])} | "
                     f"{_f(s['vel_err_impact_max'], '{:.3f}')} | {cmp_} |")
    return "\n".join(lines)


def verdicts(summary: list[dict]) -> list[str]:
    """One line per group: does the projection make running more robust?"""
    out = []
    groups: dict[tuple, list[dict]] = {}
    for s in summary:
        groups.setdefault((s["sources"], s["realism"], s["state"], s["kd_scale"], s["speed"]), []).append(s)
    for _, ss in sorted(groups.items()):
        off = next((s for s in ss if s["condition"] == "off"), None)
        if off is None:
            continue
        parts = []
        for s in ss:
            vs = s.get("vs_off")
            if not vs:
                continue
            word = ("less robust" if vs["only_this"] > vs["only_ref"] else "more robust") if vs["p"] < 0.05 else "no significant difference"
            if vs["p"] < 0.05:
                word = f"{s['condition']} {word} than off"
            parts.append(f"{s['condition']} {s['falls']}/{s['n']} vs off {off['falls']}/{off['n']}: {word} (p = {vs['p']:.2g})")
        out.append(f"- {off['speed']:.1f} m/s, {_where(off)}: " + "; ".join(parts))
    return out


def pooled(summary: list[dict], order: list[str], refs: tuple[str, ...] = REFS) -> list[str]:
    """Sign tests pooled over cells (the pairs are independent trials): per condition vs off (and
    vs nominal), per group without its speed, and over every cell."""
    groups: dict[tuple, list[int]] = {}
    for s in summary:
        for ref in refs:
            vs = s.get(f"vs_{ref}")
            if not vs:
                continue
            for key in ((ref, s["condition"], _where(s)), (ref, s["condition"], "every cell")):
                g = groups.setdefault(key, [0, 0, 0, 0])
                g[0] += vs["only_this"]
                g[1] += vs["only_ref"]
                g[2] += vs["pairs"]
                g[3] += 1
    rank = {c: i for i, c in enumerate(order)}
    out = []
    for (ref, cond, where), (b, c, n, k) in sorted(groups.items(), key=lambda kv: (refs.index(kv[0][0]), kv[0][2] == "every cell",
                                                                                    kv[0][2], rank.get(kv[0][1], 99))):
        p = sign_test(b, c)
        word = ("less robust" if b > c else "more robust") if p < 0.05 else "no significant difference"
        if p < 0.05:
            word = f"{cond} {word} than {ref}"
        out.append(f"- {cond} vs {ref}, {where} ({k} cells, {n} pairs): fell only with {cond} {b}, only with {ref} {c}, "
                   f"p = {p:.2g}: {word}")
    return out


# ------------------------------------------------------------------------------- gain margin
def gain_margin(summary: list[dict]) -> list[dict]:
    """Per (speed, sources, realism, state, condition): falls per gain factor, and the margin:
    the highest factor f such that no trial fell at f or at any smaller factor of the ladder
    (None: it fell already at the smallest)."""
    groups: dict[tuple, dict[float, dict]] = {}
    for s in summary:
        groups.setdefault((s["speed"], s["sources"], s["realism"], s["state"], s["condition"]), {})[s["kd_scale"]] = s
    out = []
    for (v, src, realism, state, cond), by_k in sorted(groups.items()):
        margin = None
        for k in sorted(by_k):
            if by_k[k]["falls"]:
                break
            margin = k
        out.append({"speed": v, "sources": src, "realism": realism, "state": state, "condition": cond,
                    "falls": {k: (by_k[k]["falls"], by_k[k]["n"]) for k in sorted(by_k)}, "margin": margin,
                    "du_impact_p99": {k: by_k[k]["du_impact_p99"] for k in sorted(by_k)}})
    return out


def gain_margin_table(gm: list[dict]) -> str:
    factors = sorted({k for g in gm for k in g["falls"]})
    head = " | ".join(f"×{k:g}" for k in factors)
    lines = [f"| speed (m/s) | uncertainty (realism, state) | condition | falls / N at Kd {head} | gain margin |",
             "|---|---|---|" + "---|" * (len(factors) + 1)]
    for g in gm:
        cells = " | ".join(f"{g['falls'][k][0]} / {g['falls'][k][1]}" if k in g["falls"] else "–" for k in factors)
        where = _where({"sources": g["sources"], "realism": g["realism"], "state": g["state"]})
        lines.append(f"| {g['speed']:.1f} | {where} | {g['condition']} | {cells} | {_f(g['margin'], '×{:g}', 'none')} |")
    return "\n".join(lines)


# ------------------------------------------------------------------------------- plots
def plot_falls(summary: list[dict], path: Path) -> Path | None:
    """Fraction fallen against the magnitude of each single source that has more than one."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    groups: dict[tuple, dict[str, list]] = {}
    for s in summary:
        srcs = S.parse(s["sources"])
        if len(srcs) != 1:
            continue
        (src, mag), = srcs
        groups.setdefault((src, s["speed"], s["realism"], s["state"]), {}).setdefault(s["condition"], []).append((mag, s["falls"] / s["n"]))
    groups = {k: v for k, v in groups.items() if any(len(x) > 1 for x in v.values())}
    if not groups:
        return None
    fig, axes = plt.subplots(1, len(groups), figsize=(5.5 * len(groups), 4), squeeze=False)
    for ax, ((src, v, realism, state), conds) in zip(axes[0], sorted(groups.items())):
        for c, pts in conds.items():
            pts = sorted(pts)
            ax.plot([p[0] for p in pts], [p[1] for p in pts], "o-", label=c)
        ax.set_xlabel(f"{src} magnitude ({S.SOURCES[src][1]})")
        ax.set_ylabel("fraction of trials that fell")
        ax.set_title(f"{v:.1f} m/s, {src} ({realism or 'default'}, {state})")
        ax.set_ylim(-0.05, 1.05)
        ax.legend(fontsize=8)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_traces(traces: dict[str, dict], path: Path, title: str, window: float) -> Path:
    """Fig. 4 style: applied feedback |Kd(ẏ_des − ẏ)| (projected when on) of the swing foot and the
    pelvis orientation, aligned on the actual touchdowns (grey: raw), per condition."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .metrics import touchdowns
    fig, axes = plt.subplots(2, max(1, len(traces)), figsize=(5 * max(1, len(traces)), 7), squeeze=False, sharey="row")
    for j, (cond, tr) in enumerate(traces.items()):
        t = np.array(tr["t"])
        tds = [x for f in touchdowns(t, np.array(tr["contact"], dtype=bool)) for x in f if x >= tr.get("warmup", 2.0)]
        for i, key in enumerate(("foot", "pelvis")):
            ax = axes[i, j]
            raw, app = np.array(tr[f"{key}_raw"], dtype=float), np.array(tr[key], dtype=float)
            for ti in tds:
                sel = np.abs(t - ti) <= 0.1
                ax.plot((t[sel] - ti) * 1e3, raw[sel], color="0.7", lw=0.6)
                ax.plot((t[sel] - ti) * 1e3, app[sel], color="C3", lw=0.8)
            ax.axvspan(-window * 1e3, window * 1e3, color="C0", alpha=0.08)
            ax.set_title(f"{cond}: {'swing foot' if key == 'foot' else 'pelvis orientation'}")
            ax.set_xlabel("time from actual touchdown (ms)")
            ax.set_ylabel("|Kd(ẏ_des − ẏ)| applied (red), raw (grey)")
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
