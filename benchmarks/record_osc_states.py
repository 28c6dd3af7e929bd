"""Records OSC inputs from simulated running, for `cargo bench -p osc` and the OSC timing example.

Runs the shipped controller in MuJoCo at each speed and, after a warm-up, keeps every
``--every``-th tick's OSC input (state, mode, α, impact foot, references) over ``--seconds``:

    .venv/bin/python benchmarks/record_osc_states.py     # writes crates/osc/benches/running_states.jsonl

One JSON object per line: speed, t, q, v, mode, alpha, impact_foot, references (see
``Controller.osc_input``). Floats keep 12 significant digits.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from cassie_control import sim

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--speeds", type=float, nargs="+", default=[1.0, 2.0])
    ap.add_argument("--warmup", type=float, default=10.0, help="seconds before recording starts")
    ap.add_argument("--seconds", type=float, default=1.4, help="seconds recorded (two strides)")
    ap.add_argument("--every", type=int, default=5, help="keep every N-th control tick")
    ap.add_argument("--out", type=Path, default=ROOT / "crates/osc/benches/running_states.jsonl")
    args = ap.parse_args()

    def g(x: float) -> float:
        return float(f"{x:.12g}")

    lines = []
    for speed in args.speeds:
        tick = [0]

        def on_tick(t, controller, d, speed=speed):
            if t < args.warmup:
                return
            tick[0] += 1
            if tick[0] % args.every:
                return
            x = controller.osc_input()
            lines.append(json.dumps({
                "speed": speed, "t": g(t), "q": [g(v) for v in x["q"]], "v": [g(v) for v in x["v"]],
                "mode": int(x["mode"]), "alpha": g(x["alpha"]), "impact_foot": int(x["impact_foot"]),
                "references": [[g(v) for v in row] for row in x["references"]],
            }, separators=(",", ":")))

        res = sim.simulate(duration=args.warmup + args.seconds, speed=speed, on_tick=on_tick)
        if res.fell:
            raise SystemExit(f"fell at {speed} m/s: not a running state")
        print(f"{speed} m/s: {sum(1 for l in lines if json.loads(l)['speed'] == speed)} states, mean speed {res.mean_speed:.2f}")
    args.out.write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out} ({args.out.stat().st_size / 1e3:.0f} kB)")


if __name__ == "__main__":
    main()
