"""Stride-to-stride patterns of a trial: each foot's landing lateness and the flight apex, and on
the estimate the spectrum of the velocity estimate's error.

One trial of the trial harness per (seed, condition): `trials.run_trial` with its trace, so a seed
is the same run as in `python -m cassie_control trials` (the hardware-like simulation, no
uncertainty source). Over the steps after `--after` s:

- lateness of each landing: the foot's touchdown (`metrics.touchdowns`, MuJoCo contact) minus the
  clock's start of its stance (ms); its mean, s.d. and lag-1 autocorrelation over that foot's landings (negative: the foot
  lands late and on time in turn);
- apex: the pelvis's highest z in each flight (true state); its s.d. and autocorrelation at lags
  1–4 steps;
- with the estimator (`--state est` or `robot`): the velocity estimate's error, forward (x) and
  vertical (z), in a band ±0.2 Hz about a quarter of the step rate and about the step rate (rms,
  m/s), its mean (x, y, z), and the strongest frequency of the forward error between 0.2 and 8 Hz.

One JSON line per trial.

    .venv/bin/python benchmarks/stride_pattern.py --speed 2.5 --seeds 0,1,2,3 --state robot
    .venv/bin/python benchmarks/stride_pattern.py --speed 2.5 --seeds 0,1,2,3 --state true
    .venv/bin/python benchmarks/stride_pattern.py --speed 2.5 --seeds 1 --state robot --conditions off,fixed \\
        --define 'fixed:off;estimator.ekf.recenter_distance=0.0'
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from cassie_control import metrics, trials

#: Stance modes of the tick record and the foot that lands in each.
STANCE = {0: 0, 2: 1}


def autocorrelation(x: np.ndarray, lag: int) -> float:
    """Sample autocorrelation of `x` at `lag` (NaN if too short)."""
    y = x - x.mean()
    if len(y) <= lag + 2 or not np.any(y):
        return float("nan")
    return float((y[:-lag] * y[lag:]).mean() / (y * y).mean())


def band_rms(x: np.ndarray, rate: float, lo: float, hi: float) -> float:
    """rms of `x` (mean removed) between `lo` and `hi` Hz, from its FFT."""
    y = x - x.mean()
    spec = np.fft.rfft(y)
    f = np.fft.rfftfreq(len(y), 1.0 / rate)
    keep = (f >= lo) & (f <= hi)
    return float(np.sqrt(2.0 * (np.abs(spec[keep]) ** 2).sum()) / len(y))


def analyse(tr: dict, after: float) -> dict:
    t, mode = np.asarray(tr["t"]), np.asarray(tr["mode"])
    contact, pz = np.asarray(tr["contact"], dtype=bool), np.asarray(tr["pelvis_z"])
    n = int(np.flatnonzero(t > 0)[-1]) + 1 if np.any(t > 0) else 0  # ticks run (a fall ends it)
    t, mode, contact, pz = t[:n], mode[:n], contact[:n], pz[:n]
    starts = [k for k in range(1, len(t)) if mode[k] != mode[k - 1] and int(mode[k]) in STANCE]
    landed = [np.asarray(x) for x in metrics.touchdowns(t, contact)]
    late: dict[int, list[float]] = {0: [], 1: []}
    apex = []
    for j, k in enumerate(starts[1:], 1):
        if t[k] < after:
            continue
        side = STANCE[int(mode[k])]
        end = starts[j + 1] if j + 1 < len(starts) else len(t)
        k0 = max(starts[j - 1], k - 60)
        # The landing: the foot's first touchdown from 60 ms before its stance to the next one.
        td = landed[side][(landed[side] >= t[k0]) & (landed[side] <= t[end - 1])]
        if len(td):
            late[side].append(1e3 * (td[0] - t[k]))
        apex.append(pz[starts[j - 1]:k].max())
    out: dict = {"steps": len(apex)}
    if len(apex) > 4:
        a = np.asarray(apex)
        out["apex_sd_mm"] = round(1e3 * float(a.std()), 2)
        out["apex_autocorrelation"] = [round(autocorrelation(a, lag), 2) for lag in (1, 2, 3, 4)]
    for side, name in ((0, "left"), (1, "right")):
        x = np.asarray(late[side])
        if len(x) > 3:
            out[f"lateness_{name}_ms"] = [round(float(x.mean()), 1), round(float(x.std()), 1), round(autocorrelation(x, 1), 2)]
    if tr.get("v_est") is not None and len(starts) > 4:
        keep = t >= after
        err = (np.asarray(tr["v_est"])[:n] - np.asarray(tr["v_true"])[:n])[keep]
        rate = 1.0 / float(np.median(np.diff(t)))
        step = 1.0 / float(np.median(np.diff(t[[k for k in starts if t[k] >= after]])))
        out["step_rate_hz"] = round(step, 3)
        out["v_error_mean"] = [round(float(x), 4) for x in err.mean(axis=0)]
        for axis, name in ((0, "x"), (2, "z")):
            out[f"v_error_{name}_quarter_step"] = round(band_rms(err[:, axis], rate, step / 4 - 0.2, step / 4 + 0.2), 5)
            out[f"v_error_{name}_step"] = round(band_rms(err[:, axis], rate, step - 0.2, step + 0.2), 5)
        y = err[:, 0] - err[:, 0].mean()
        f = np.fft.rfftfreq(len(y), 1.0 / rate)
        spec = np.abs(np.fft.rfft(y * np.hanning(len(y))))
        sel = (f > 0.2) & (f < 8.0)
        out["v_error_x_peak_hz"] = round(float(f[sel][np.argmax(spec[sel])]), 2)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--speed", type=float, default=2.5)
    ap.add_argument("--seeds", default="0,1", help="trial seeds")
    ap.add_argument("--duration", type=float, default=20.0, help="s, standing included")
    ap.add_argument("--after", type=float, default=8.0, help="s: the steps after the command's ramp")
    ap.add_argument("--state", default="robot", choices=trials.STATES)
    ap.add_argument("--conditions", default="off")
    ap.add_argument("--define", action="append", default=[], help="as for `trials --define`")
    ap.add_argument("--model", default="", help="another Cassie MJCF (as for `trials --model`)")
    ap.add_argument("--joint-map", default="")
    args = ap.parse_args()
    for text in args.define:
        name, items = trials.define_condition(text)
        trials.CONDITIONS[name] = items
    for cond in [c.strip() for c in args.conditions.split(",") if c.strip()]:
        for seed in [int(s) for s in args.seeds.split(",") if s.strip()]:
            spec = trials.make_spec(args.speed, cond, "none", seed, args.duration, state=args.state,
                                    model=args.model, joint_map=args.joint_map)
            res = trials.run_trial(spec, trace=True)
            row = {"speed": args.speed, "seed": seed, "condition": cond, "state": args.state,
                   "model": args.model or "ours", "fell": bool(res.get("fell")), **analyse(res["trace"], args.after)}
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
