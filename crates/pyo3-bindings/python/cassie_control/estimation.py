"""The state estimator in the loop: ``EstimatorObserver`` for ``sim.simulate(observer=...)``.

The observer runs ``cassie_control.Estimator`` (contact-aided InEKF, crates/estimator) at the
simulation rate (2 kHz) from MuJoCo's IMU site sensors (``imu_gyro``, ``imu_accel``) with seeded
white noise and a constant bias, and from the 16 joint encoders (optionally noisy); it is
initialised from the true state at ``start`` and hands the latest estimate to the controller at
every control tick (1 kHz). Alongside, it accumulates the true-vs-estimated errors; ``summary()``
returns them as a dict.

Timing: ``mj_step`` evaluates the sensors at the state *before* it integrates, so after a step
``sensordata`` belongs to the state read before the step. ``sim_step`` (called by ``simulate``
after every ``mj_step``) pairs the sensors with the encoders of that state (saved at the previous
call), i.e. the estimate the controller sees at a control tick is that of the sample 0.5 ms
earlier, as on the robot where the estimator runs on the last sensor packet.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from . import Estimator, config_path

#: Per-sample IMU noise std (rad/s, m/s²) at 2 kHz: the filter's own noise model (controller-spec §5).
GYRO_STD = 0.002
ACCEL_STD = 0.04
#: Constant biases (rad/s, m/s²), IMU frame: about a consumer-grade MEMS IMU after start-up calibration.
GYRO_BIAS = (0.004, -0.003, 0.002)
ACCEL_BIAS = (0.06, -0.05, 0.08)
#: Joint encoder noise std (rad) and joint-rate noise std (rad/s). Cassie's encoders resolve
#: well under a milliradian; the filter assumes 0.017 rad (the authors' conservative value).
ENCODER_STD = 0.001
ENCODER_RATE_STD = 0.02

#: Estimator settings for the MuJoCo model (the Rust defaults are the authors' hardware values).
#: Contact thresholds: our model's springs ring in swing (knee to -0.08 rad, heel to -0.05 rad,
#: 1st percentile -0.036/-0.026) while stance compresses them to about -0.11/-0.09 (median), so the
#: authors' -0.015/-0.01 flagged 5-15 ms "contacts" of the swing foot 5-28 cm above the floor,
#: and the rear point moves fast (0.2-0.5 m/s) while the spring deflection is small (touchdown,
#: push-off). Height is unobservable (IMU + kinematics), and the rear point rises 1-5 mm per
#: stance (the foot rolls), so the height drifted ~4 cm/s; the flat-ground prior measures each new
#: contact's height: the rear site is at z = -5 +- 6 mm at touchdown in this model (soft contact).
#: The estimator settings for our MuJoCo model, shipped as ``config/estimator.toml`` (why each
#: value differs from the authors' is written there).
MUJOCO_SETTINGS = config_path("estimator.toml").read_text()


def roll_pitch_yaw(q: np.ndarray) -> np.ndarray:
    """ZYX Euler angles (roll, pitch, yaw) of a wxyz quaternion."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.array([roll, pitch, yaw])


def _wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


class EstimatorObserver:
    """The controller sees the estimator's output instead of the true state.

    ``noise``: add white noise and the constant biases to the IMU and noise to the encoders
    (False: exact sensors). ``settings_toml``: the estimator's settings (default ``MUJOCO_SETTINGS``;
    None = the Rust defaults, the authors' values).
    ``record``: keep the per-sample time series (``series()``) for tests and plots.
    ``error_from``: errors are accumulated from this time on (s; the estimator runs from 0).
    ``feed_estimate``: False runs the estimator alongside but hands the TRUE state to the
    controller (the open-loop experiment).
    ``feed_contacts``: the controller's foot contacts (touchdown ends flight, standing, the
    ``detected`` window) are the estimator's touchdown detector's (spring deflections, the
    ``[touchdown]`` settings), as on the robot binary (``sensed_contacts()``); False (default):
    MuJoCo's foot contacts, as without an estimator.
    ``lost``: intervals [t0, t1) (s) of lost packets (the trials' ``loss`` source): in them the
    estimator gets no sample and the controller does not tick (``link_lost``); the motors keep
    its last command.
    """

    def __init__(self, noise: bool = True, seed: int = 0, gyro_std: float = GYRO_STD, accel_std: float = ACCEL_STD,
                 gyro_bias=GYRO_BIAS, accel_bias=ACCEL_BIAS, encoder_std: float = ENCODER_STD,
                 encoder_rate_std: float = ENCODER_RATE_STD, settings_toml: str | None = MUJOCO_SETTINGS,
                 feed_estimate: bool = True, record: bool = False, error_from: float = 0.0,
                 feed_contacts: bool = False, lost=()):
        self.noise = noise
        self.lost = [(float(a), float(b)) for a, b in lost]
        self.seed = seed
        self.gyro_std = gyro_std if noise else 0.0
        self.accel_std = accel_std if noise else 0.0
        self.gyro_bias = np.asarray(gyro_bias, float) if noise else np.zeros(3)
        self.accel_bias = np.asarray(accel_bias, float) if noise else np.zeros(3)
        self.encoder_std = encoder_std if noise else 0.0
        self.encoder_rate_std = encoder_rate_std if noise else 0.0
        self.settings_toml = settings_toml
        self.feed_estimate = feed_estimate
        self.feed_contacts = feed_contacts
        self.record = record
        self.error_from = error_from
        self.est = None
        self.model_map = None  # set by bind() (sim.simulate): the run's ModelMap
        self.encoders = None  # set by bind(): realism.Encoders, or None for exact encoders

    # ------------------------------------------------------------------ the simulate() protocol
    def bind(self, model_map, encoders=None) -> None:
        """Called by ``simulate`` before ``start``: the model's names (IMU site, gyro and
        accelerometer, the 16 joints with the spring joints, the feet) and the encoder grid."""
        self.model_map = model_map
        self.encoders = encoders

    def start(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        from .modelmap import ModelMap

        self.rng = np.random.default_rng(self.seed)
        self.est = Estimator(self.settings_toml)
        mm = self.model_map or ModelMap(m)
        if mm.gyro_adr is None:
            mm.require_imu(m)
        self.jm = mm.joints
        self.gyro_adr, self.accel_adr = mm.gyro_adr, mm.accel_adr
        self.feet = [set(gs) for gs in mm.contacts.feet]  # every geom of each foot body
        self.q_true = np.zeros(23)
        self.v_true = np.zeros(22)
        self.jm.state(d, self.q_true, self.v_true)
        self.t_true = float(d.time)
        self.est.reset(self.q_true.copy(), self.v_true.copy())
        self.q_est = self.q_true.copy()
        self.v_est = self.v_true.copy()
        self.contacts = np.zeros(2, bool)
        self.touchdown = np.zeros(2, bool)
        self.statuses: dict[str, int] = {}
        self._n = 0
        self._sq = np.zeros(5)  # sums of squares: |dv|², roll², pitch², dz², |dxy_v|² unused
        self._max_dv = 0.0
        self._contact_agree = 0
        self._contact_true = np.zeros(2)
        self._contact_est = np.zeros(2)
        self._first = None  # (q_true, q_est) at error_from, for drift
        self._last = None
        self._series = {k: [] for k in ("t", "q_true", "v_true", "q_est", "v_est", "contacts", "true_contacts")}
        self._true_feet = np.zeros(2, bool)

    def sim_step(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        """After each ``mj_step``: ``sensordata`` belongs to the state saved at the previous call."""
        q, v, t = self.q_true, self.v_true, self.t_true
        if any(a <= t < b for a, b in self.lost):
            # A lost sample: the estimator gets nothing, its estimate is held until the next one.
            self.statuses["lost"] = self.statuses.get("lost", 0) + 1
            q_next, v_next = np.zeros(23), np.zeros(22)
            self.jm.state(d, q_next, v_next)
            self.q_true, self.v_true, self.t_true = q_next, v_next, float(d.time)
            return
        gyro = d.sensordata[self.gyro_adr:self.gyro_adr + 3] + self.gyro_bias
        accel = d.sensordata[self.accel_adr:self.accel_adr + 3] + self.accel_bias
        jp, jv = q[7:], v[6:]
        if self.encoders is not None:
            jp = self.encoders.quantise(jp.copy())
        if self.noise:
            r = self.rng.standard_normal(38)
            gyro = gyro + self.gyro_std * r[:3]
            accel = accel + self.accel_std * r[3:6]
            jp = jp + self.encoder_std * r[6:22]
            jv = jv + self.encoder_rate_std * r[22:38]
        out = self.est.step(t, gyro, accel, jp, jv)
        self.q_est, self.v_est, self.contacts = out["q"], out["v"], out["contacts"]
        self.touchdown = out["touchdown"]
        s = out["status"]
        self.statuses[s] = self.statuses.get(s, 0) + 1
        if t >= self.error_from - 1e-12:
            # True foot contacts of the saved state: those of this step's forward pass.
            feet = [False, False]
            for i in range(d.ncon):
                g1, g2 = d.contact[i].geom1, d.contact[i].geom2
                for k in (0, 1):
                    if g1 in self.feet[k] or g2 in self.feet[k]:
                        feet[k] = True
            self._true_feet = np.array(feet)
            self._accumulate(t, q, v, out)
        # The state after this step, paired with the sensors of the next one.
        q_next, v_next = np.zeros(23), np.zeros(22)
        self.jm.state(d, q_next, v_next)
        self.q_true, self.v_true, self.t_true = q_next, v_next, float(d.time)

    def link_lost(self, t: float) -> bool:
        """Whether the control tick at ``t`` falls in a burst of lost samples (``lost``): the robot's
        packet never reached the controller, so ``simulate`` skips the tick and the motors keep
        their last command."""
        return any(a <= t < b for a, b in self.lost)

    def sensed_contacts(self):
        """The contacts the controller gets (``simulate`` asks after ``observe``): the estimator's
        touchdown flags [left, right] with ``feed_contacts``, else None (MuJoCo's)."""
        if not (self.feed_contacts and self.feed_estimate):
            return None
        return bool(self.touchdown[0]), bool(self.touchdown[1])

    def observe(self, m, d, t, q, v):
        if not self.feed_estimate:
            return q, v
        return self.q_est.copy(), self.v_est.copy()

    # ------------------------------------------------------------------------------- errors
    def _accumulate(self, t, q, v, out) -> None:
        qe, ve = out["q"], out["v"]
        dv = ve[:3] - v[:3]
        rpy_e, rpy_t = roll_pitch_yaw(qe[3:7]), roll_pitch_yaw(q[3:7])
        d_rpy = _wrap(rpy_e - rpy_t)
        dz = qe[2] - q[2]
        n2 = float(dv @ dv)
        self._sq += (n2, d_rpy[0] ** 2, d_rpy[1] ** 2, dz * dz, 0.0)
        self._max_dv = max(self._max_dv, math.sqrt(n2))
        self._n += 1
        self._contact_true += self._true_feet
        self._contact_est += out["contacts"]
        self._contact_agree += int(np.all(self._true_feet == out["contacts"]))
        if self._first is None:
            self._first = (t, q[:2].copy(), rpy_t[2], qe[:2].copy(), rpy_e[2])
        self._last = (t, q[:2].copy(), rpy_t[2], qe[:2].copy(), rpy_e[2])
        if self.record:
            for k, x in (("t", t), ("q_true", q), ("v_true", v), ("q_est", qe), ("v_est", ve),
                         ("contacts", out["contacts"]), ("true_contacts", self._true_feet)):
                self._series[k].append(np.copy(x))

    def series(self) -> dict[str, np.ndarray]:
        """Per-sample time series (only with ``record=True``)."""
        return {k: np.array(x) for k, x in self._series.items()}

    def summary(self) -> dict:
        """RMS errors (pelvis world velocity m/s, roll/pitch deg, height m), the drifts of yaw (deg)
        and horizontal position (m) over the window (unobservable), the contact-flag agreement
        with MuJoCo's foot contacts, the estimated biases and the estimator's statuses."""
        n = max(self._n, 1)
        rms = np.sqrt(self._sq / n)
        out = {
            "samples": self._n,
            "vel_rms": float(rms[0]),
            "vel_max": float(self._max_dv),
            "roll_rms_deg": float(np.rad2deg(rms[1])),
            "pitch_rms_deg": float(np.rad2deg(rms[2])),
            "tilt_rms_deg": float(np.rad2deg(math.hypot(rms[1], rms[2]))),
            "height_rms": float(rms[3]),
        }
        if self._first is not None:
            t0, xy0, yaw0, xye0, yawe0 = self._first
            t1, xy1, yaw1, xye1, yawe1 = self._last
            err0, err1 = xye0 - xy0, xye1 - xy1
            out.update({
                "window": float(t1 - t0),
                "distance": float(np.linalg.norm(xy1 - xy0)),
                "xy_drift": float(np.linalg.norm(err1 - err0)),
                "yaw_drift_deg": float(np.rad2deg(_wrap((yawe1 - yaw1) - (yawe0 - yaw0)))),
            })
        out["contact_agreement"] = float(self._contact_agree / n)
        out["contact_fraction_true"] = (self._contact_true / n).tolist()
        out["contact_fraction_est"] = (self._contact_est / n).tolist()
        if self.est is not None:
            bg, ba = self.est.biases()
            out["gyro_bias_est"] = np.round(bg, 5).tolist()
            out["accel_bias_est"] = np.round(ba, 4).tolist()
        out["gyro_bias_true"] = self.gyro_bias.tolist()
        out["accel_bias_true"] = self.accel_bias.tolist()
        out["statuses"] = dict(self.statuses)
        return out
