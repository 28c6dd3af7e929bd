"""The robot binary's estimate against the bridge's true state: per time window, the pelvis height
error (estimate − truth) and the horizontal position error, in mm.

    RECORD=1 LOG=1 RUNS=1 DURATION=60 SPEEDS="2.5" ROBOT_ARGS="--command-vx-range -1 3" \\
        bins/scripts/latency.sh out/est NAME=target/release/cassie-control
    .venv/bin/python bins/scripts/estimate_error.py out/est/NAME_2.5_1.mcap out/est/NAME_2.5_1.npz

The MCAP's `/controller/tick` q (the estimate the controller used) and the bridge's `--record` pelvis
position (MuJoCo's) have different clocks: the offset is found in two steps, the forward position
(10 ms grid, ±5 s: both start at the same point) and then, within ±0.5 s of it, the pelvis height
(1 ms grid: the bounce of each stride is centimetres, the height error millimetres).
"""

from __future__ import annotations

import argparse
import json

import numpy as np
from mcap.reader import make_reader


def controller_ticks(path: str) -> tuple[np.ndarray, np.ndarray]:
    t, p = [], []
    with open(path, "rb") as f:
        for _, _, message in make_reader(f).iter_messages(topics=["/controller/tick"]):
            d = json.loads(message.data)
            t.append(d["t"])
            p.append(d["q"][:3])
    return np.array(t), np.array(p)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("mcap")
    ap.add_argument("npz")
    ap.add_argument("--window", type=float, default=10.0, help="window length (s)")
    args = ap.parse_args(argv)
    t_est, p_est = controller_ticks(args.mcap)
    rec = np.load(args.npz)
    t_true, p_true = rec["t"], rec["pelvis"]
    moving = np.linalg.norm(np.gradient(p_true[:, :2], t_true, axis=0), axis=1) > 0.2
    if moving.sum() < 100:
        raise SystemExit("the robot does not move in the record: no horizontal signal to align the clocks on")
    tm = t_true[moving]
    def align(offsets, axis):
        best = (np.inf, 0.0)
        for off in offsets:
            ok = (tm + off >= t_est[0]) & (tm + off <= t_est[-1])
            if ok.sum() < 100:
                continue
            e = np.interp(tm[ok] + off, t_est, p_est[:, axis]) - p_true[moving][ok, axis]
            cost = float(np.median(np.abs(e)))
            if cost < best[0]:
                best = (cost, off)
        return best[1]

    coarse = align(np.arange(-5.0, 5.0, 0.01), 0)
    off = align(np.arange(coarse - 0.5, coarse + 0.5, 0.001), 2)
    ok = (t_true + off >= t_est[0]) & (t_true + off <= t_est[-1])
    tt, pt = t_true[ok], p_true[ok]
    pe = np.column_stack([np.interp(tt + off, t_est, p_est[:, k]) for k in range(3)])
    dz = 1e3 * (pe[:, 2] - pt[:, 2])
    dxy = 1e3 * np.linalg.norm(pe[:, :2] - pt[:, :2], axis=1)
    dist = np.linalg.norm(pt[:, :2] - pt[0, :2], axis=1)
    print(json.dumps({"mcap": args.mcap, "clock_offset_s": round(off, 3)}))
    print("| window (s) | distance at its end (m) | height error mean / RMS / max (mm) | horizontal error at its end (mm) |")
    print("|---|---|---|---|")
    for a in np.arange(tt[0], tt[-1], args.window):
        m = (tt >= a) & (tt < a + args.window)
        if m.any():
            e = dz[m]
            print(f"| {a - tt[0]:.0f}–{a - tt[0] + args.window:.0f} | {dist[m][-1]:.0f} | "
                  f"{e.mean():.1f} / {np.sqrt((e ** 2).mean()):.1f} / {np.abs(e).max():.1f} | {dxy[m][-1]:.0f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
