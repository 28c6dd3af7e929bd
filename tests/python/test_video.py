"""``--video``: a short clip rendered offscreen (EGL when there is no display), read back: its frame
count, frames that are not constant and change as Cassie moves, a sky above the floor.

Skipped, with the reason, on a machine without an OpenGL platform.
Run: .venv/bin/pytest tests/python/test_video.py -q
"""
from __future__ import annotations

import numpy as np
import pytest

import cassie_control as cc
from cassie_control import sim
from cassie_control.video import VideoUnavailable, VideoWriter


def test_clip_frames(tmp_path, capsys):
    imageio = pytest.importorskip("imageio.v2")
    path = tmp_path / "clip.mp4"
    try:
        video = VideoWriter(path, fps=20, width=320, height=240, model_file=cc.model_path("mjcf"))
    except VideoUnavailable as e:
        pytest.skip(f"no MP4 encoder: {e}")
    sim.simulate(duration=0.5, speed=1.0, on_tick=video)
    if video.disabled:
        pytest.skip(f"no OpenGL platform: {capsys.readouterr().err.strip()}")
    assert video.close() == 10  # 0.5 s at 20 frames per second of simulated time
    frames = [np.asarray(f, dtype=float) for f in imageio.get_reader(path)]
    assert len(frames) == 10
    assert all(f.shape == (240, 320, 3) for f in frames)
    assert all(f.std() > 10 for f in frames), "a frame is (nearly) one colour"
    # Cassie moves: consecutive frames differ (beyond the encoder's noise).
    diffs = [np.abs(a - b).mean() for a, b in zip(frames, frames[1:])]
    assert max(diffs) > 1.0, diffs
    # A sky (the gradient box, bluish and bright), not the black background.
    sky = frames[0][:20].reshape(-1, 3).mean(axis=0)
    assert sky.mean() > 60 and sky[2] > sky[0], sky
