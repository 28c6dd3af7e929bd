"""``python -m cassie_control run``: Cassie running in MuJoCo under the Rust controller.

Prints one JSON line at the end: fell, time_to_fall, mean_speed, speed_error, flight_fraction
(share of strides with both feet off the ground for at least 50 ms), realtime_factor.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import tomllib
from pathlib import Path

from . import model_path, sim
from . import realism as R
from .cli import BadInput, finite_float, nonnegative_float, port, positive_float


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--speed", type=finite_float, default=1.0, help="sagittal speed command (m/s)")
    p.add_argument("--lateral", type=finite_float, default=0.0, help="lateral speed command (m/s, left +)")
    p.add_argument("--yaw-rate", type=finite_float, default=0.0, help="turning rate command (rad/s)")
    p.add_argument("--duration", type=positive_float, default=10.0, help="simulated time (s, > 0)")
    p.add_argument("--warmup", type=nonnegative_float, default=2.0,
                   help="speeds are averaged after this time from the run request (s)")
    p.add_argument("--stand", type=finite_float, default=1.0,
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
    p.add_argument("--video", type=Path, help="render an MP4 (headless: EGL is picked by itself; says which package is missing)")
    p.add_argument("--live", type=port, nargs="?", const=8765, metavar="PORT",
                   help="serve the log's channels live over Foxglove's WebSocket protocol on 127.0.0.1:PORT "
                        "(default 8765; 0 = any free port, printed); works with or without --log; the run is paced to "
                        "real time")
    p.add_argument("--live-rate", type=positive_float, default=50.0, metavar="HZ",
                   help="messages per second and channel sent live (default 50; the log keeps every tick)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--estimator", action="store_true",
                   help="the controller sees the state estimator (noisy simulated IMU + encoders), not the true state; "
                        "prints the estimation errors (JSON) to stderr")
    p.add_argument("--keyframe", default=None,
                   help="start from this keyframe of the model (default: stand, else its first, else a solved stand)")
    p.add_argument("--start-height", type=float, default=None, help="pelvis height to start at (m)")
    R.add_arguments(p)


def _read(option: str, path: Path) -> str:
    try:
        return path.read_text()
    except OSError as e:
        raise BadInput(f"{option} {path}: {e.strerror or e}") from e


def _joint_map(path: Path | None) -> dict[str, str] | None:
    if path is None:
        return None
    text = _read("--joint-map", path)
    try:
        table = tomllib.loads(text) if path.suffix == ".toml" else json.loads(text)
    except (tomllib.TOMLDecodeError, json.JSONDecodeError) as e:
        raise BadInput(f"--joint-map {path}: not valid {'TOML' if path.suffix == '.toml' else 'JSON'}: {e}") from e

    def names(v):
        return isinstance(v, str) or (isinstance(v, list) and all(isinstance(x, str) for x in v))
    if not isinstance(table, dict) or not all(names(v) or (isinstance(v, dict) and all(names(x) for x in v.values()))
                                              for v in table.values()):
        raise BadInput(f"--joint-map {path}: expected a table of names (and sub-tables [body], [geom], ... of names)")
    return table


def _check_inputs(args: argparse.Namespace, settings: str | None, joint_map: dict[str, str] | None) -> None:
    """Bad settings, model or joint map as :class:`BadInput` naming the option and file."""
    from . import Controller, SettingsError
    if settings is not None:
        try:
            Controller(settings=settings)
        except SettingsError as e:
            raise BadInput(f"--settings {args.settings}: {e}") from e
    if args.model is not None:
        import mujoco
        if not args.model.is_file():
            raise BadInput(f"--model {args.model}: no such file")
        try:  # parse only: names the model lacks are reported by simulate's model map
            mujoco.MjModel.from_xml_path(str(args.model))
        except ValueError as e:
            raise BadInput(f"--model {args.model}: MuJoCo cannot load it: {' '.join(str(e).split())}") from e
    elif joint_map is not None:
        raise BadInput("--joint-map needs --model")


class _Live:
    """``--live``: opens the controller's live server at its first tick and paces the run to real
    time from then on (an ``on_tick`` hook): a viewer sees the robot at its own speed, and a run
    that simulates faster than real time does not end before a client has subscribed."""

    #: Sleep only when the simulation is this far (s) ahead of the wall clock.
    AHEAD = 0.005

    def __init__(self, port: int, rate_hz: float):
        self.port, self.rate_hz, self.ctrl = port, rate_hz, None
        self.t0 = self.wall0 = 0.0

    def __call__(self, t, ctrl, d) -> None:
        if self.ctrl is None:
            self.ctrl = ctrl
            port = ctrl.open_live(self.port, self.rate_hz)
            print(f"live: ws://127.0.0.1:{port} (Foxglove: Open connection → Foxglove WebSocket; "
                  "layout docs/foxglove-layout.json)", file=sys.stderr, flush=True)
            self.t0, self.wall0 = t, time.monotonic()
            return
        ahead = (t - self.t0) - (time.monotonic() - self.wall0)
        if ahead > self.AHEAD:
            time.sleep(ahead)

    def close(self) -> None:
        if self.ctrl is not None:
            self.ctrl.close_live()


def main(args: argparse.Namespace) -> int:
    settings = _read("--settings", args.settings) if args.settings else None
    joint_map = _joint_map(args.joint_map)
    _check_inputs(args, settings, joint_map)
    hooks = []
    recorder = None
    if args.plot and not args.log:
        from .plots import Recorder
        recorder = Recorder()
        hooks.append(recorder)
    live = None
    if args.live is not None:
        live = _Live(args.live, args.live_rate)
        hooks.append(live)
    video = None
    if args.video:
        from .video import VideoWriter, VideoUnavailable
        try:
            video = VideoWriter(args.video, model_file=args.model or model_path("mjcf"))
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
        raise BadInput(str(e)) from e
    try:
        result = sim.simulate(duration=args.duration, speed=args.speed, lateral=args.lateral, yaw_rate=args.yaw_rate,
                              projection=False if args.no_projection else (True if args.projection else None),
                              settings=settings, model=args.model,
                              joint_map=joint_map, on_tick=on_tick if hooks else None,
                              progress=not args.quiet, log=args.log, observer=observer, warmup=args.warmup,
                              realism=realism, keyframe=args.keyframe, start_height=args.start_height,
                              stand=args.stand)
    except sim.ModelMapError as e:  # a name the model lacks
        where = f"--model {args.model or model_path('mjcf')}" + (f" with --joint-map {args.joint_map}" if args.joint_map else "")
        raise BadInput(f"{where}: {e.args[0] if e.args else e}") from e
    except ValueError as e:  # a bad setting or keyframe
        raise BadInput(str(e)) from e
    if live is not None:
        live.close()
    if observer is not None:
        print(f"estimator: {json.dumps(observer.summary())}", file=sys.stderr)
    if args.log:
        print(f"log: {args.log} ({result.log_dropped} records dropped)", file=sys.stderr)
    if video is not None:
        frames = video.close()
        if frames:
            print(f"video: {args.video} ({frames} frames)", file=sys.stderr)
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
