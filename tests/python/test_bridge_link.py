"""``cassie_control.RobotLink`` (the robot end of a cassie-io link, used by the bridge): argument
errors raise the package's exceptions; a shared-memory link can be opened and used on its own."""

from __future__ import annotations

import uuid

import numpy as np
import pytest

from cassie_control import RobotLink, SettingsError, ShapeError


def test_bad_transport_and_address_raise_settings_error():
    with pytest.raises(SettingsError):
        RobotLink("can")
    with pytest.raises(SettingsError):
        RobotLink("udp", local="not an address")


def test_shm_link_sends_and_checks_shapes():
    link = RobotLink("shm", prefix=f"test_link_{uuid.uuid4().hex[:12]}")
    q = np.zeros(23)
    q[3] = 1.0
    link.send_out(q, np.zeros(22), np.zeros(3), np.array([0.0, 0.0, 9.81]))
    link.send_out(q, np.zeros(22), np.zeros(3), np.zeros(3), radio=np.zeros(16), repeat_header=True)
    assert link.stats()["sent"] == 2
    assert link.recv_user_in(0.0) is None  # nobody answers
    with pytest.raises(ShapeError):
        link.send_out(np.zeros(5), np.zeros(22), np.zeros(3), np.zeros(3))
    with pytest.raises(ShapeError):
        link.send_out(q, np.zeros(22), np.zeros(3), np.zeros(3), radio=np.zeros(8))
