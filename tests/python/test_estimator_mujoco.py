"""cassie_control.Estimator fed by MuJoCo: the IMU site's sensors and the joint encoders, compared
with MuJoCo's true pelvis state.

Conventions checked here (and relied upon by the harness):

* ``imu_gyro`` and ``imu_accel`` are expressed in the ``imu`` site's frame, which sits at the
  IMU position (0.03155, 0, -0.07996) in the pelvis with the pelvis's orientation, i.e. the
  estimator's default ``imu_position_in_pelvis`` / ``imu_rotation_in_pelvis``.
* MuJoCo's accelerometer reports specific force (acceleration minus gravity, so +9.81 up when at
  rest), like a real IMU: exactly what the filter expects (checked in a test below).
* ``mj_step`` evaluates the sensors at the state *before* it integrates, so after a step
  ``sensordata`` belongs to the state read just before the step. The harness pairs them that way.
* MuJoCo's free joint has v = [linear velocity in world, angular velocity in the body frame], the
  model coordinates of ``cassie_control`` (q = [xyz, quat wxyz, 16 joints]).

The harness ``run_estimator(model, data, step, duration, ...)`` takes any stepping callback
(``step(model, data)`` must advance the simulation by exactly one ``mj_step``), so the issue's
20 s running test can reuse it with the running controller as the callback. Here the robot stands
(joint PD on the ``stand`` keyframe; it settles onto its springs and tips slowly forward, so the
window is the first ``STAND_WINDOW`` seconds; the feet touch down after ~58 ms as the springs load,
and as the robot tips the heels rise ~2.6 cm while the springs stay loaded: the rear point is then
not stationary, which is the main error source there), and a second scenario holds the pelvis on a weld to
a mocap body moved along a known sway/bob trajectory with the feet on the ground.

Run: /work/main/.venv/bin/pytest tests/python/test_estimator_mujoco.py -q -s  (prints the numbers)
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import mujoco
import numpy as np
import pytest

import cassie_control

DT = 0.0005
GYRO_NOISE = 0.002   # rad/s per sample (controller-spec §5)
ACCEL_NOISE = 0.04   # m/s² per sample
GYRO_BIAS = np.array([0.004, -0.003, 0.002])   # rad/s, constant
ACCEL_BIAS = np.array([0.06, -0.05, 0.08])     # m/s², constant
STAND_WINDOW = 0.6   # s: the PD-held robot starts tipping over after this

# Targets from issue 6.
MAX_VEL_RMS = 0.05         # m/s
MAX_TILT_RMS = np.deg2rad(0.5)
MAX_HEIGHT_RMS = 0.02      # m


def quat_to_rot(q: np.ndarray) -> np.ndarray:
    r = np.zeros(9)
    mujoco.mju_quat2Mat(r, np.asarray(q, dtype=float))
    return r.reshape(3, 3)


def roll_pitch_yaw(q: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (roll, pitch, yaw) of a wxyz quaternion."""
    w, x, y, z = q
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


@dataclass
class EstimatorRun:
    """Time series of one run (true and estimated q, v; contacts; statuses) and its error stats."""

    t: np.ndarray
    q_true: np.ndarray
    v_true: np.ndarray
    q_est: np.ndarray
    v_est: np.ndarray
    contacts: np.ndarray
    statuses: list = field(default_factory=list)

    def errors(self, window: tuple[float, float] | None = None) -> dict[str, float]:
        sel = np.ones(len(self.t), bool) if window is None else (self.t >= window[0]) & (self.t <= window[1])
        rms = lambda e: float(np.sqrt(np.mean(np.sum(np.atleast_2d(e.T).T ** 2, axis=1))))  # noqa: E731
        dv = self.v_est[sel, :3] - self.v_true[sel, :3]
        rpy_e = np.array([roll_pitch_yaw(q) for q in self.q_est[sel, 3:7]])
        rpy_t = np.array([roll_pitch_yaw(q) for q in self.q_true[sel, 3:7]])
        d_rpy = wrap(rpy_e - rpy_t)
        dz = self.q_est[sel, 2] - self.q_true[sel, 2]
        dxy = self.q_est[sel, :2] - self.q_true[sel, :2]
        return {
            "vel_rms": rms(dv),
            "vel_max": float(np.max(np.linalg.norm(dv, axis=1))),
            "roll_rms_deg": float(np.rad2deg(rms(d_rpy[:, 0]))),
            "pitch_rms_deg": float(np.rad2deg(rms(d_rpy[:, 1]))),
            "tilt_rms_deg": float(np.rad2deg(rms(d_rpy[:, :2]))),
            "height_rms": rms(dz),
            "yaw_drift_deg": float(np.rad2deg(d_rpy[-1, 2])),
            "xy_drift": float(np.linalg.norm(dxy[-1])),
            "duration": float(self.t[sel][-1] - self.t[sel][0]),
        }


def run_estimator(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    step: Callable[[mujoco.MjModel, mujoco.MjData], None],
    duration: float,
    estimator=None,
    rng: np.random.Generator | None = None,
    gyro_noise: float = 0.0,
    accel_noise: float = 0.0,
    gyro_bias=np.zeros(3),
    accel_bias=np.zeros(3),
    expected_contacts: Callable[[float], tuple[bool, bool]] | None = None,
) -> EstimatorRun:
    """Run ``step`` for ``duration`` s from the current ``data`` (reset the estimator to its true
    state first), feeding the estimator the IMU site sensors (plus white noise and a constant bias
    if given) and the 16 joint encoders. ``step(model, data)`` must do exactly one ``mj_step``."""
    est = estimator if estimator is not None else cassie_control.Estimator()
    rng = rng if rng is not None else np.random.default_rng(0)
    gyro_adr = model.sensor_adr[model.sensor("imu_gyro").id]
    accel_adr = model.sensor_adr[model.sensor("imu_accel").id]
    mujoco.mj_forward(model, data)
    est.reset(data.qpos.copy(), data.qvel.copy())
    n = int(round(duration / model.opt.timestep))
    out = {k: [] for k in ("t", "q_true", "v_true", "q_est", "v_est", "contacts")}
    statuses = []
    for _ in range(n):
        t, q, v = data.time, data.qpos.copy(), data.qvel.copy()
        step(model, data)  # sensordata now belongs to (t, q, v)
        gyro = data.sensordata[gyro_adr:gyro_adr + 3] + gyro_bias + gyro_noise * rng.standard_normal(3)
        accel = data.sensordata[accel_adr:accel_adr + 3] + accel_bias + accel_noise * rng.standard_normal(3)
        exp = expected_contacts(t) if expected_contacts is not None else None
        r = est.step(t, gyro, accel, q[7:], v[6:], exp)
        statuses.append(r["status"])
        for k, x in (("t", t), ("q_true", q), ("v_true", v), ("q_est", r["q"]), ("v_est", r["v"]), ("contacts", r["contacts"])):
            out[k].append(x)
    return EstimatorRun(**{k: np.array(x) for k, x in out.items()}, statuses=statuses)


# ------------------------------------------------------------------------------------- scenarios

def load_model(xml: str | None = None) -> tuple[mujoco.MjModel, mujoco.MjData]:
    m = mujoco.MjModel.from_xml_string(xml) if xml else mujoco.MjModel.from_xml_path(str(cassie_control.model_path("mjcf")))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    mujoco.mj_forward(m, d)
    return m, d


def pd_stand(model: mujoco.MjModel, kp: float = 400.0, kd: float = 10.0):
    """Stepping callback: motor PD holding the stand keyframe's motor angles, then mj_step."""
    q_ref = model.key("stand").qpos.copy()
    qa = np.array([model.jnt_qposadr[model.actuator_trnid[i, 0]] for i in range(model.nu)])
    va = np.array([model.jnt_dofadr[model.actuator_trnid[i, 0]] for i in range(model.nu)])

    def step(m, d):
        d.ctrl[:] = kp * (q_ref[qa] - d.qpos[qa]) - kd * d.qvel[va]
        mujoco.mj_step(m, d)

    return step


def welded_pelvis_xml() -> str:
    """The shipped MJCF plus a mocap body welded to the pelvis (softly, so the legs and springs
    carry the contact forces through the floor)."""
    xml = cassie_control.model_path("mjcf").read_text()
    assert xml.count("<worldbody>") == 1 and xml.count("<equality>") == 1
    xml = xml.replace("<worldbody>", '<worldbody>\n    <body name="pelvis_target" mocap="true"/>')
    # relpose: the pelvis coincides with the target (identity relative pose).
    weld = '<weld body1="pelvis_target" body2="pelvis" relpose="0 0 0 1 0 0 0" solref="0.02 1"/>'
    return xml.replace("<equality>", "<equality>\n    " + weld)


def mocap_trajectory(model: mujoco.MjModel, data: mujoco.MjData, amp=(0.01, 0.01, 0.02), freq=(0.5, 0.7, 0.9),
                     sink: float = 0.03, kp: float = 400.0):
    """Stepping callback: the mocap target sways in x/y and bobs in z about the stand pose,
    sinking by `sink` (m; negative lifts the feet off the floor) so the springs are loaded, the
    joints under PD; then mj_step. The weld drags the feet a little: with the defaults the rear
    points slide about 1.5 cm in x over the run (friction 0.8), which the filter cannot know."""
    pd = pd_stand(model, kp=kp, kd=kp / 40)
    p0 = data.qpos[:3].copy()
    bid = model.body("pelvis_target").mocapid[0]
    data.mocap_pos[bid] = p0
    data.mocap_quat[bid] = data.qpos[3:7]

    def step(m, d):
        t = d.time
        ramp = min(1.0, t / 0.5)
        off = np.array([a * np.sin(2 * np.pi * f * t) for a, f in zip(amp, freq)]) * ramp
        off[2] -= sink * ramp
        d.mocap_pos[bid] = p0 + off
        pd(m, d)

    return step


# ----------------------------------------------------------------------------------------- tests

def test_accelerometer_reports_specific_force_in_the_site_frame():
    m, d = load_model()
    # Free fall (lifted off the floor): specific force is zero, gravity is not "measured".
    d.qpos[2] += 1.0
    mujoco.mj_forward(m, d)
    assert np.linalg.norm(d.sensor("imu_accel").data) < 1e-6
    # The site is aligned with the pelvis.
    assert np.allclose(d.site("imu").xmat.reshape(3, 3), d.xmat[1].reshape(3, 3), atol=1e-12)
    # At rest on the floor (the PD-held robot tips over and lies still after ~2 s): the
    # accelerometer reads the gravity reaction R^T (0, 0, +9.81) in the site frame.
    m, d = load_model()
    step = pd_stand(m)
    for _ in range(int(2.5 / DT)):
        step(m, d)
    mujoco.mj_forward(m, d)
    r = d.site("imu").xmat.reshape(3, 3)
    assert np.linalg.norm(d.qvel[:6]) < 1e-2, "at rest"
    assert np.allclose(d.sensor("imu_accel").data, r.T @ np.array([0, 0, 9.81]), atol=0.05)
    assert np.allclose(d.sensor("imu_gyro").data, d.qvel[3:6], atol=1e-9), "gyro = body angular velocity"


@pytest.fixture(scope="module")
def stand_runs():
    runs = {}
    for label, noisy in (("exact", False), ("noisy", True)):
        m, d = load_model()
        kw = dict(rng=np.random.default_rng(1), gyro_noise=GYRO_NOISE, accel_noise=ACCEL_NOISE,
                  gyro_bias=GYRO_BIAS, accel_bias=ACCEL_BIAS) if noisy else {}
        runs[label] = run_estimator(m, d, pd_stand(m), STAND_WINDOW, **kw)
    return runs


@pytest.mark.parametrize("label", ["exact", "noisy"])
def test_standing_settle_within_targets(stand_runs, label):
    run = stand_runs[label]
    e = run.errors()
    print(f"\nstand ({label}, {e['duration']:.2f} s): " + ", ".join(f"{k} {v:.4g}" for k, v in e.items()))
    assert all(s in ("ok", "initialized") for s in run.statuses), set(run.statuses)
    assert run.contacts[-1].all(), "both feet detected in contact once the springs load"
    assert e["vel_rms"] <= MAX_VEL_RMS
    assert np.deg2rad(e["tilt_rms_deg"]) <= MAX_TILT_RMS
    assert e["height_rms"] <= MAX_HEIGHT_RMS
    assert np.all(np.isfinite(run.q_est)) and np.all(np.isfinite(run.v_est))


@pytest.fixture(scope="module")
def mocap_runs():
    xml = welded_pelvis_xml()
    runs = {}
    for label, noisy, sink in (("exact", False, 0.03), ("noisy", True, 0.03), ("airborne", False, -0.05)):
        m, d = load_model(xml)
        kw = dict(rng=np.random.default_rng(2), gyro_noise=GYRO_NOISE, accel_noise=ACCEL_NOISE,
                  gyro_bias=GYRO_BIAS, accel_bias=ACCEL_BIAS) if noisy else {}
        runs[label] = run_estimator(m, d, mocap_trajectory(m, d, sink=sink), 4.0, **kw)
    return runs


@pytest.mark.parametrize("label", ["exact", "noisy"])
def test_mocap_held_pelvis_trajectory_within_targets(mocap_runs, label):
    run = mocap_runs[label]
    e = run.errors()
    frac = run.contacts.mean(axis=0)
    print(f"\nmocap ({label}, {e['duration']:.2f} s, contact fraction {frac}): "
          + ", ".join(f"{k} {v:.4g}" for k, v in e.items()))
    # The trajectory really moves the pelvis (so the test is not vacuous), with touchdowns and
    # liftoffs as the springs load and unload at the bottom and top of the bob.
    assert np.ptp(run.q_true[:, 0]) > 0.015 and np.ptp(run.q_true[:, 2]) > 0.04
    assert np.all(frac > 0.3) and np.any(np.diff(run.contacts[:, 0].astype(int)) != 0)
    assert all(s in ("ok", "initialized") for s in run.statuses), set(run.statuses)
    assert e["vel_rms"] <= MAX_VEL_RMS
    assert np.deg2rad(e["tilt_rms_deg"]) <= MAX_TILT_RMS
    assert e["height_rms"] <= MAX_HEIGHT_RMS
    assert e["xy_drift"] <= 0.1 and abs(e["yaw_drift_deg"]) <= 1.0  # reported; loose sanity bounds


def test_airborne_imu_dead_reckoning_matches_mujoco(mocap_runs):
    """Feet off the floor: no contact, the filter integrates the exact IMU alone. Any error in the
    sensor frames, the accelerometer's sign convention or the sample/state pairing shows here."""
    run = mocap_runs["airborne"]
    e = run.errors()
    print("\nairborne (IMU only, exact sensors): " + ", ".join(f"{k} {v:.4g}" for k, v in e.items()))
    assert not run.contacts.any()
    assert e["vel_rms"] < 1e-3 and e["tilt_rms_deg"] < 1e-2 and e["height_rms"] < 1e-3 and e["xy_drift"] < 1e-3


def test_estimator_binding_shapes_and_errors():
    est = cassie_control.Estimator()
    m, d = load_model()
    est.reset(d.qpos.copy(), d.qvel.copy())
    r = est.step(0.0, np.zeros(3), np.array([0, 0, 9.81]), d.qpos[7:], d.qvel[6:])
    assert r["status"] == "initialized" and r["q"].shape == (23,) and r["v"].shape == (22,) and r["contacts"].shape == (2,)
    assert est.covariance().shape == (21, 21)
    with pytest.raises(cassie_control.ShapeError):
        est.step(0.001, np.zeros(4), np.zeros(3), d.qpos[7:], d.qvel[6:])
    with pytest.raises(cassie_control.ShapeError):
        est.reset(np.zeros(22), np.zeros(22))
    r = est.step(0.0005, np.array([np.nan, 0, 0]), np.zeros(3), d.qpos[7:], d.qvel[6:])
    assert r["status"] == "rejected_imu_non_finite_gyro" and np.all(np.isfinite(r["q"]))
    with pytest.raises(cassie_control.SettingsError):
        cassie_control.Estimator("encoder_noise_std = -1.0")
    assert cassie_control.Estimator("[ekf]\nmax_dt = 0.002") is not None
