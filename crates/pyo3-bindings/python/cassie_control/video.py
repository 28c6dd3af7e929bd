"""``--video``: an MP4 of the run, rendered offscreen by MuJoCo with a tracking camera, a floor
grid and a sky.

The encoder is ``imageio`` with ``imageio-ffmpeg`` (pinned in ``requirements.txt``; the ffmpeg
binary comes inside the wheel). Rendering needs an OpenGL platform: with no display,
:func:`pick_gl_backend` (called when the package is imported, before MuJoCo is) sets
``MUJOCO_GL=egl`` when libEGL is installed, else ``osmesa`` when libOSMesa is; without either,
``VideoWriter`` raises :class:`VideoUnavailable` naming the Debian packages to install
(``apt-get install -y libegl1 libgl1``) and the run goes on without video.
"""

from __future__ import annotations

import ctypes.util
import os
import sys
from pathlib import Path

#: The Debian packages that give MuJoCo an EGL platform (software rendering through Mesa).
EGL_PACKAGES = "libegl1 libgl1"


def pick_gl_backend(environ=os.environ) -> str | None:
    """Chooses ``MUJOCO_GL`` for a machine without a display, unless it is set already or MuJoCo
    is imported (it reads the variable at import). Returns the backend chosen (or None)."""
    if "MUJOCO_GL" in environ or "mujoco" in sys.modules or not sys.platform.startswith("linux"):
        return None
    if environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"):
        return None  # GLFW on the display
    for backend, lib in (("egl", "EGL"), ("osmesa", "OSMesa")):
        if ctypes.util.find_library(lib):
            environ["MUJOCO_GL"] = backend
            return backend
    return None


class VideoUnavailable(RuntimeError):
    """Offscreen rendering or MP4 encoding is not available on this machine."""


def _gl_hint() -> str:
    gl = os.environ.get("MUJOCO_GL", "(unset)")
    if not ctypes.util.find_library("EGL"):
        return (f"MUJOCO_GL={gl}, and libEGL is not installed: apt-get install -y {EGL_PACKAGES} "
                "(scripts/setup does this when run as root)")
    return (f"MUJOCO_GL={gl}; headless machines render with MUJOCO_GL=egl (libEGL is installed), set before "
            "MuJoCo is imported (importing cassie_control first sets it)")


def render_model(model_file: str | Path | None, fallback):
    """The model to render: ``model_file`` with a sky box and a checker grid on the floor (added
    with ``MjSpec``; same joints, so the simulation's qpos applies), or ``fallback`` (the
    simulation's own ``MjModel``) when that cannot be built."""
    import mujoco
    if model_file is None:
        return fallback
    try:
        spec = mujoco.MjSpec.from_file(str(model_file))
        spec.add_texture(name="viz_sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                         rgb1=[0.55, 0.7, 0.9], rgb2=[0.1, 0.15, 0.25], width=256, height=1536)
        floors = [g for g in spec.geoms if g.name == "floor"]
        if floors:
            spec.add_texture(name="viz_grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                             rgb1=[0.32, 0.36, 0.4], rgb2=[0.25, 0.28, 0.32], mark=mujoco.mjtMark.mjMARK_EDGE,
                             markrgb=[0.85, 0.85, 0.85], width=256, height=256)
            mat = spec.add_material(name="viz_grid", texrepeat=[2, 2], texuniform=True)
            mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "viz_grid"
            for g in floors:
                g.material = "viz_grid"
                g.rgba = [1, 1, 1, 1]
        m = spec.compile()
    except Exception as e:  # noqa: BLE001 (any spec error: render the plain model)
        print(f"--video: plain scene ({' '.join(str(e).split())})", file=sys.stderr)
        return fallback
    return m if (m.nq, m.nv) == (fallback.nq, fallback.nv) else fallback


class VideoWriter:
    """Renders a frame every ``1/fps`` s of simulated time (called as an ``on_tick`` hook).

    ``model_file``: the MJCF the simulation runs (for the sky and grid; None: the plain model).
    """

    def __init__(self, path: str | Path, fps: int = 30, width: int = 640, height: int = 480,
                 model_file: str | Path | None = None):
        try:
            import imageio.v2 as imageio  # noqa: F401
            import imageio_ffmpeg  # noqa: F401
        except ImportError as e:
            raise VideoUnavailable(f"no MP4 encoder ({e.name} is not installed): "
                                   "pip install -r requirements.txt (imageio, imageio-ffmpeg)") from e
        self.path = Path(path)
        self.fps, self.width, self.height = fps, width, height
        self.model_file = model_file
        self.renderer = None
        self.writer = None
        self.frames = 0
        self.next_t = 0.0
        self.disabled = False

    def _open(self, m):
        import imageio.v2 as imageio
        import mujoco
        self.m = render_model(self.model_file, m)
        self.d = mujoco.MjData(self.m)
        try:
            self.renderer = mujoco.Renderer(self.m, self.height, self.width)
        except Exception as e:  # mujoco raises several kinds when no GL context can be made
            raise VideoUnavailable(f"no OpenGL platform for offscreen rendering ({' '.join(str(e).split())}); "
                                   f"{_gl_hint()}") from e
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.writer = imageio.get_writer(self.path, fps=self.fps, codec="libx264", quality=7, macro_block_size=16)
        free = [j for j in range(m.njnt) if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        self.camera = mujoco.MjvCamera()
        self.camera.type = mujoco.mjtCamera.mjCAMERA_TRACKING
        self.camera.trackbodyid = int(m.jnt_bodyid[free[0]]) if free else 0
        self.camera.distance, self.camera.elevation, self.camera.azimuth = 3.2, -12.0, 100.0

    def __call__(self, t, controller, d) -> None:
        if self.disabled or t + 1e-9 < self.next_t:
            return
        self.next_t += 1.0 / self.fps
        if self.renderer is None:
            try:
                self._open(d.model)
            except VideoUnavailable as e:
                print(f"--video: {e}; continuing without video", file=sys.stderr)
                self.disabled = True
                return
        import mujoco
        self.d.qpos[:] = d.qpos
        self.d.mocap_pos[:] = d.mocap_pos
        self.d.mocap_quat[:] = d.mocap_quat
        mujoco.mj_forward(self.m, self.d)  # positions, subtree CoM (the tracking camera), lights
        self.renderer.update_scene(self.d, camera=self.camera)
        # Software rendering (Mesa via EGL) of a 640×480 frame: ~90 ms without shadows and
        # reflections, ~440 ms with both (the shadow map dominates; measured 2026-12-17).
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_SHADOW] = False
        self.renderer.scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = False
        self.writer.append_data(self.renderer.render())
        self.frames += 1

    def close(self) -> int:
        """Finishes the file; returns the number of frames written."""
        if self.writer is not None:
            self.writer.close()
            self.writer = None
        if self.renderer is not None:
            self.renderer.close()
            self.renderer = None
        return self.frames
