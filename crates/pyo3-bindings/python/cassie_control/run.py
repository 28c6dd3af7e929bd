"""``python -m cassie_control run``: Cassie running in MuJoCo under the Rust controller.

Prints one JSON line at the end: fell, time_to_fall, mean_speed, speed_error, flight_fraction
(share of strides with both feet off the ground for at least 50 ms), realtime_factor.
"""

from __future__ import annotations

import argparse
import json
import sys
import tomllib
from pathlib import Path

from . import realism as R
from . import sim


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--speed", type=float, default=1.0, help="sagittal speed command (m/s)")
    p.add_argument("--lateral", type=float, default=0.0, help="lateral speed command (m/s, left +)")
    p.add_argument("--yaw-rate", type=float, default=0.0, help="turning rate command (rad/s)")
    p.add_argument("--duration", type=float, default=10.0, help="simulated time (s)")
    p.add_argument("--warmup", type=float, default=2.0, help="speeds are averaged after this time from the run request (s)")
    p.add_argument("--stand", type=float, default=1.0,
                   help="stand this long (s) before asking the controller to run and giving it the command; "
                        "negative: stand the whole run")
    p.add_argument("--no-projection", action="store_true", help="turn the impact-invariant projection off")
    p.add_argument("--projection", action="store_true", help="turn the impact-invariant projection on")
    p.add_argument("--settings", type=Path, help="controller settings TOML (default: config/controller.toml)")
    p.add_argument("--model", type=Path, help="another MJCF of Cassie (default: models/cassie/cassie.xml)")
    p.add_argument("--joint-map", type=Path,
                   help="TOML or JSON table {controller name: model name} for joints and actuators of --model")
    p.add_argument("--log", type=Path, help="write every controller tick to this MCAP file")
    p.add_argument("--plot", type=Path, help="write tracking, torque and Fig. 4 feedback plots to this PNG")
    p.add_argument("--video", type=Path, help="render an MP4 (needs an OpenGL platform, e.g. MUJOCO_GL=egl)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--estimator", action="store_true",
                   help="the controller sees the state estimator (noisy simulated IMU + encoders), not the true state; "
                        "prints the estimation errors (JSON) to stderr")
    p.add_argument("--keyframe", default=None,
                   help="start from this keyframe of the model (default: stand, else its first, else a solved stand)")
    p.add_argument("--start-height", type=float, default=None, help="pelvis height to start at (m)")
    R.add_arguments(p)


def _joint_map(path: Path | None) -> dict[str, str] | None:
    if path is None:
        return None
    text = path.read_text()
    table = tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
    def names(v):
        return isinstance(v, str) or (isinstance(v, list) and all(isinstance(x, str) for x in v))
    if not all(names(v) or (isinstance(v, dict) and all(names(x) for x in v.values())) for v in table.values()):
        raise SystemExit(f"--joint-map {path}: expected a table of names (and sub-tables [body], [geom], ... of names)")
    return table


def main(args: argparse.Namespace) -> int:
    settings = args.settings.read_text() if args.settings else None
    hooks = []
    recorder = None
    if args.plot and not args.log:
        from .plots import Recorder
        recorder = Recorder()
        hooks.append(recorder)
    video = None
    if args.video:
        from .video import VideoWriter, VideoUnavailable
        try:
            video = VideoWriter(args.video)
            hooks.append(video)
        except VideoUnavailable as e:
            print(f"--video: {e}; continuing without video", file=sys.stderr)

    def on_tick(t, ctrl, d):
        for h in hooks:
            h(t, ctrl, d)

    observer = None
    if args.estimator:
        from .estimation import EstimatorObserver
        observer = EstimatorObserver(noise=True)
    try:
        realism = R.from_args(args)
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    try:
        result = sim.simulate(duration=args.duration, speed=args.speed, lateral=args.lateral, yaw_rate=args.yaw_rate,
                              projection=False if args.no_projection else (True if args.projection else None),
                              settings=settings, model=args.model,
                              joint_map=_joint_map(args.joint_map), on_tick=on_tick if hooks else None,
                              progress=not args.quiet, log=args.log, observer=observer, warmup=args.warmup,
                              realism=realism, keyframe=args.keyframe, start_height=args.start_height,
                              stand=args.stand)
    except (sim.ModelMapError, ValueError) as e:  # a name the model lacks, a bad setting: exit code 2
        print(f"error: {e}", file=sys.stderr)
        return 2
    if observer is not None:
        print(f"estimator: {json.dumps(observer.summary())}", file=sys.stderr)
    if args.log:
        print(f"log: {args.log} ({result.log_dropped} records dropped)", file=sys.stderr)
    if video is not None:
        video.close()
    if args.plot:
        from .plots import arrays_from_log, feedback_merit, plot_run
        arrays = arrays_from_log(args.log) if args.log else recorder.arrays()
        if arrays:
            proj = "off" if args.no_projection else ("on" if args.projection else "as configured")
            title = f"command {args.speed} m/s, projection {proj}"
            plot_run(arrays, args.plot, title=title)
            print(f"plot: {args.plot}; feedback near impacts: {json.dumps(feedback_merit(arrays))}", file=sys.stderr)
    print(result.json())
    return 0
