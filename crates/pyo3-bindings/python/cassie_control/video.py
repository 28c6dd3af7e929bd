"""``--video``: an MP4 of the run, rendered offscreen by MuJoCo.

Needs an OpenGL platform (headless: ``apt-get install -y libegl1 libgl1`` and ``MUJOCO_GL=egl``)
and an MP4 encoder (``pip install imageio[ffmpeg]``). Without them ``VideoWriter`` raises
``VideoUnavailable`` with what is missing, and the run goes on without video.
"""

from __future__ import annotations

import os
from pathlib import Path


class VideoUnavailable(RuntimeError):
    """Offscreen rendering or MP4 encoding is not available on this machine."""


class VideoWriter:
    """Renders a frame every ``1/fps`` s of simulated time (called as an ``on_tick`` hook)."""

    def __init__(self, path: str | Path, fps: int = 30, width: int = 640, height: int = 480):
        try:
            import imageio.v2 as imageio  # noqa: F401
        except ImportError as e:
            raise VideoUnavailable("no MP4 encoder: pip install 'imageio[ffmpeg]'") from e
        self.path = Path(path)
        self.fps, self.width, self.height = fps, width, height
        self.renderer = None
        self.writer = None
        self.next_t = 0.0
        self.disabled = False

    def _open(self, m):
        import imageio.v2 as imageio
        import mujoco
        try:
            self.renderer = mujoco.Renderer(m, self.height, self.width)
        except Exception as e:  # mujoco raises several kinds when no GL context can be made
            gl = os.environ.get("MUJOCO_GL", "(unset)")
            raise VideoUnavailable(f"no OpenGL platform for offscreen rendering (MUJOCO_GL={gl}: {e}); "
                                   "headless machines: apt-get install -y libegl1 libgl1 and MUJOCO_GL=egl") from e
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = imageio.get_writer(self.path, fps=self.fps)
        self.camera = mujoco.MjvCamera()
        self.camera.distance, self.camera.elevation, self.camera.azimuth = 3.0, -15.0, 90.0

    def __call__(self, t, controller, d) -> None:
        if self.disabled or t + 1e-9 < self.next_t:
            return
        self.next_t += 1.0 / self.fps
        if self.renderer is None:
            try:
                self._open(d.model)
            except VideoUnavailable as e:
                import sys
                print(f"--video: {e}; continuing without video", file=sys.stderr)
                self.disabled = True
                return
        self.camera.lookat[:] = d.qpos[:3]
        self.renderer.update_scene(d, camera=self.camera)
        self.writer.append_data(self.renderer.render())

    def close(self) -> None:
        if self.writer is not None:
            self.writer.close()
