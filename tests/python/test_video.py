"""``run --video``: a short clip rendered offscreen, read back: its frame count, frames that are not
constant and change as Cassie moves, a sky above the floor. Run as a new process without
``MUJOCO_GL`` and without a display, so the package must pick the GL backend itself (EGL).

Skipped, with the reason the command gives, on a machine without an OpenGL platform.
Run: .venv/bin/pytest tests/python/test_video.py -q
"""
from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest


def test_clip_frames(tmp_path):
    imageio = pytest.importorskip("imageio.v2")
    path = tmp_path / "clip.mp4"
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    p = subprocess.run([sys.executable, "-m", "cassie_control", "run", "--duration", "0.5", "--quiet", "--video", str(path)],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=600)
    assert p.returncode == 0, p.stderr
    if not path.exists():
        reason = [line for line in p.stderr.splitlines() if "--video" in line]
        pytest.skip(reason[0] if reason else p.stderr[-300:])
    assert "video: " in p.stderr and "(15 frames)" in p.stderr, p.stderr  # 0.5 s at 30 fps of simulated time
    frames = [np.asarray(f, dtype=float) for f in imageio.get_reader(path)]
    assert len(frames) == 15
    assert all(f.shape == (480, 640, 3) for f in frames)
    assert all(f.std() > 10 for f in frames), "a frame is (nearly) one colour"
    # Cassie moves: consecutive frames differ (beyond the encoder's noise).
    diffs = [np.abs(a - b).mean() for a, b in zip(frames, frames[1:])]
    assert max(diffs) > 0.5, diffs
    # A sky (the gradient box: bright and bluish), not the black background.
    sky = frames[0][:40].reshape(-1, 3).mean(axis=0)
    assert sky.mean() > 60 and sky[2] > sky[0], sky
    # A floor grid: the lower half is not flat grey (the checker's two tones and its lines).
    floor = frames[0][300:].mean(axis=2)
    assert floor.std() > 8, floor.std()
