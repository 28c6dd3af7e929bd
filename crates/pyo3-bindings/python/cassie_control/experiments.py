"""``python -m cassie_control speed-table``: commanded vs achieved speed over the gait's range.

Runs every condition (sagittal speeds, lateral, turning) with the projection on and off, in a
process pool over the machine's cores, writes one JSON line per run to ``--out`` and rewrites the
``speed-table`` section of ``docs/experiments.md`` (between its markers) with the table, the
command and the date. Also writes the Fig. 4 reproduction (``--fig4``) from a logged 1 m/s run.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import re
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

SPEEDS = [0.0, 0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5]
EXTRA = [(0.5, 0.3, 0.0), (0.5, -0.3, 0.0), (1.0, 0.0, 0.5), (1.0, 0.0, -0.5)]
DOC = Path(__file__).resolve().parents[4] / "docs" / "experiments.md"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--duration", type=float, default=30.0, help="simulated time per run (s)")
    p.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    p.add_argument("--out", type=Path, default=Path("out/speed_table.jsonl"))
    p.add_argument("--doc", type=Path, default=DOC, help="markdown file whose speed-table section is rewritten")
    p.add_argument("--fig4", type=Path, help="Fig. 4 PNG (1 m/s, logged run; default docs/fig4.png, or beside --out "
                                             "with --no-doc, so a trial run never replaces the documented figure)")
    p.add_argument("--no-doc", action="store_true", help="do not touch the markdown file")
    p.add_argument("--settings", type=Path, help="controller settings TOML (default: the shipped config/controller.toml)")
    p.add_argument("--projection", choices=["both", "on", "off"], default="both",
                   help="rows with the projection on, off, or both (default both)")


def _run(cond: tuple[float, float, float, bool], duration: float, settings: str | None = None) -> dict:
    from .sim import simulate
    speed, lateral, yaw, proj = cond
    # Averaged after the command ramp (0.5 m/s² from standing) and 2 s more.
    warmup = max(abs(speed), abs(lateral) / 0.2 * 0.5) / 0.5 + 2.0
    r = simulate(duration=duration, speed=speed, lateral=lateral, yaw_rate=yaw, projection=proj, settings=settings, warmup=warmup)
    d = json.loads(r.json())
    d["projection"] = proj
    return d


def conditions(projection: str = "both") -> list[tuple[float, float, float, bool]]:
    base = [(s, 0.0, 0.0) for s in SPEEDS] + EXTRA
    flags = {"both": (True, False), "on": (True,), "off": (False,)}[projection]
    return [(s, l, y, p) for (s, l, y) in base for p in flags]


def table(rows: list[dict]) -> str:
    def key(r):
        c = r["command"]
        return (c[2] != 0, c[1] != 0, c[1], c[0], not r["projection"])
    lines = ["| command vx, vy (m/s), yaw rate (rad/s) | projection | fell (s) | achieved vx | achieved vy | achieved yaw rate | strides with flight |",
             "|---|---|---|---|---|---|---|"]
    for r in sorted(rows, key=key):
        c = r["command"]
        fell = f"**fell at {r['time_to_fall']:.1f}**" if r["fell"] else "no"
        lines.append(f"| {c[0]:.1f}, {c[1]:+.1f}, {c[2]:.1f} | {'on' if r['projection'] else 'off'} | {fell} | "
                     f"{r['mean_speed']:.2f} | {r['mean_lateral_speed']:+.2f} | {r['mean_yaw_rate']:+.2f} | "
                     f"{r['strides_with_flight']}/{r['strides']} |")
    return "\n".join(lines)


def rewrite_section(doc: Path, name: str, body: str) -> None:
    start, end = f"<!-- {name}:start -->", f"<!-- {name}:end -->"
    text = doc.read_text() if doc.exists() else "# Experiments\n"
    block = f"{start}\n{body}\n{end}"
    if start in text and end in text:
        text = re.sub(re.escape(start) + ".*?" + re.escape(end), lambda _: block, text, flags=re.S)
    else:
        text = text.rstrip() + "\n\n" + block + "\n"
    doc.parent.mkdir(parents=True, exist_ok=True)
    doc.write_text(text)


def fig4(path: Path, duration: float = 10.0, settings: str | None = None) -> dict:
    """Logged 1 m/s runs with the projection on; the figure and the figure of merit."""
    import tempfile
    from .plots import arrays_from_log, feedback_merit, plot_fig4
    from .sim import simulate
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / "fig4.mcap"
        simulate(duration=duration, speed=1.0, log=log, settings=settings, projection=True)
        arrays = arrays_from_log(log)
    plot_fig4(arrays, path)
    return feedback_merit(arrays)


def main(args: argparse.Namespace) -> int:
    conds = conditions(args.projection)
    rows = []
    args.out.parent.mkdir(parents=True, exist_ok=True)
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover
        tqdm = None
    with ProcessPoolExecutor(max_workers=args.workers) as pool, args.out.open("w") as f:
        settings = args.settings.read_text() if args.settings else None
        futs = [pool.submit(_run, c, args.duration, settings) for c in conds]
        it = as_completed(futs)
        if tqdm is not None:
            it = tqdm(it, total=len(futs), unit="run")
        for fut in it:
            r = fut.result()
            rows.append(r)
            f.write(json.dumps(r) + "\n")
    if args.fig4 is None:
        args.fig4 = args.out.with_suffix(".fig4.png") if args.no_doc else Path("docs/fig4.png")
    merit = fig4(args.fig4, settings=args.settings.read_text() if args.settings else None)
    flags = f" --settings {args.settings}" if args.settings else ""
    if args.projection != "both":
        flags += f" --projection {args.projection}"
    body = [f"Command: `python -m cassie_control speed-table --duration {args.duration:g}{flags}` "
            f"({_dt.date.today().isoformat()}; {args.duration:g} s per run in the hardware-like simulation, from standing "
            "(1 s standing, 0.3 s weight shift, then the command ramped at 0.5 m/s²), speeds averaged from the end of "
            "the ramp plus 2 s; settings: " + (f"`{args.settings}`" if args.settings else "the shipped `config/controller.toml`") + ").", "", table(rows), "",
            f"Fig. 4 reproduction (`{args.fig4}`, 1.0 m/s, 10 s, projection on): peak and RMS of "
            "|Kd(ẏ_des − ẏ)| within ±50 ms of nominal touchdowns, raw vs projected:", "",
            "| objective | raw peak | projected peak | raw RMS | projected RMS |", "|---|---|---|---|---|"]
    for n, m in merit.items():
        body.append(f"| {n} | {m['raw_peak']:.2f} | {m['projected_peak']:.2f} | {m['raw_rms']:.2f} | {m['projected_rms']:.2f} |")
    if not args.no_doc:
        rewrite_section(args.doc, "speed-table", "\n".join(body))
    print(table(rows))
    print(json.dumps(merit))
    return 0
