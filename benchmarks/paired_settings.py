"""Paired comparison of two (or more) controller settings files over the same seeded trials.

Each input is the JSONL of one ``python -m cassie_control trials --settings FILE ... --no-doc``
campaign, run with the same cells and seeds (``--settings`` changes the controller, nothing
else). Trials pair on (speed, sources, realism, state, gain factor, condition, seed). Per cell:
falls in each file, the discordant pairs against the reference (the first file unless ``--ref``
names another), the exact two-sided sign test (``trials_report.sign_test``), and how many trials
held a motor at its torque limit for more than 50 consecutive ticks. Prints a markdown table;
``--condition`` keeps one controller condition (e.g. ``off``) of every input.

    .venv/bin/python benchmarks/paired_settings.py shipped=out/mm_shipped.jsonl bc09543=out/mm_bc09543.jsonl
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from cassie_control import backends as B
from cassie_control import trials_report as TR


def cell(r: dict) -> tuple:
    return TR.group_key(r) + (r["condition"],)


def over_bound(trials: dict[int, dict]) -> int:
    """Trials that held a motor at its torque limit for more than the bound's ticks."""
    return sum(1 for r in trials.values() if (r.get("limit_run_max") or 0) > TR.LIMIT_RUN_BOUND)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("inputs", nargs="+", metavar="NAME=FILE.jsonl")
    p.add_argument("--ref", help="name of the reference input (default: the first)")
    p.add_argument("--condition", help="compare only this controller condition (default: every one)")
    args = p.parse_args(argv)
    runs: dict[str, dict[tuple, dict[int, dict]]] = {}
    for item in args.inputs:
        name, sep, path = item.partition("=")
        if not sep or not name:
            p.error(f"{item!r}: expected NAME=FILE.jsonl")
        by: dict[tuple, dict[int, dict]] = {}
        for r in B.read_jsonl(Path(path)):
            if args.condition and r["condition"] != args.condition:
                continue
            by.setdefault(cell(r), {})[r["seed"]] = r
        if not by:
            p.error(f"{path}: no trials")
        runs[name] = by
    ref = args.ref or next(iter(runs))
    if ref not in runs:
        p.error(f"--ref {ref!r}: not one of {', '.join(runs)}")
    others = [n for n in runs if n != ref]
    head = ["speed (m/s)", "sources", "state", f"{ref}: falls / N", f"{ref}: runs > {TR.LIMIT_RUN_BOUND} ticks at a limit"]
    for n in others:
        head += [f"{n}: falls / N", f"{n}: runs > {TR.LIMIT_RUN_BOUND} ticks", f"{n} vs {ref}: fell only with {n} / only with {ref}, p"]
    head.insert(3, "condition")
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    missing = 0
    for key in sorted(runs[ref], key=lambda k: (k[1], k[0], k[3])):
        a = runs[ref][key]
        if not any(key in runs[n] for n in others):
            continue
        row = [f"{key[0]:g}", key[1], key[3], key[5], f"{sum(r['fell'] for r in a.values())} / {len(a)}", str(over_bound(a))]
        for n in others:
            b = runs[n].get(key, {})
            seeds = sorted(set(a) & set(b))
            missing += len(set(a) ^ set(b))
            only_b = sum(b[s]["fell"] and not a[s]["fell"] for s in seeds)
            only_a = sum(a[s]["fell"] and not b[s]["fell"] for s in seeds)
            row += [f"{sum(r['fell'] for r in b.values())} / {len(b)}", str(over_bound(b)), f"{only_b} / {only_a}, p = {TR.sign_test(only_b, only_a):.2g}"]
        print("| " + " | ".join(row) + " |")
    if missing:
        print(f"\n{missing} trials have no partner (different cells or seeds): they are not compared.", file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
