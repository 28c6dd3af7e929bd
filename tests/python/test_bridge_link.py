"""``cassie_control.RobotLink`` (the robot end of a cassie-io link, used by the bridge) and
``cassie_control.CommandLink`` (an operator's end of the command service): argument errors raise
the package's exceptions; shared-memory links can be opened and used on their own."""

from __future__ import annotations

import uuid

import numpy as np
import pytest

from cassie_control import CommandLink, RobotLink, SettingsError, ShapeError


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


def test_command_link_validates_and_counts():
    link = CommandLink(prefix=f"test_cmd_{uuid.uuid4().hex[:12]}")
    assert link.receivers() == 0
    s1 = link.send(vx=1.0)
    s2 = link.send(vx=0.5, rearm=True)
    assert s2 > s1, "sequence numbers increase"
    assert link.send(vx=0.0, seq=7) == 7
    assert link.stats() == {"sent": 3, "delivered": 0}  # nobody listening
    with pytest.raises(SettingsError, match="vx"):
        link.send(vx=float("nan"))
    with pytest.raises(SettingsError, match="yaw_rate"):
        link.send(yaw_rate=3.0)
    with pytest.raises(SettingsError, match="re-arm and damp"):
        link.send(rearm=True, damp=True)
    link.send(vx=float("nan"), check=False)  # fault injection passes
    assert link.stats()["sent"] == 4
