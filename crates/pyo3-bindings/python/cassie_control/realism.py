"""Hardware-like simulation settings: ``Realism``, passed to ``sim.simulate`` and the bridge.

Four effects, each a setting (``Realism.hardware()`` is the default, ``Realism.ideal()`` the
idealised harness the project used before issue 13):

- **Contact stiffness.** The ``solref`` time constant (s) and damping ratio, and optionally the
  ``solimp``, of every contact-capable geom (feet, floor, ``terrain*``, the other collision
  bodies), set in the compiled model at load time so trials can vary it on any MJCF.
- **Motor model.** Each motor's torque–speed limit, from Agility's simulator
  (agilityrobotics/cassie-mujoco-sim, ``src/cassiemujoco.c``, ``motor()``; the same code is in
  osudrl/cassie-mujoco-sim): with ω the rotor speed, ω₀ the rotor's no-load speed (the
  actuator's ``user`` value in rpm in Agility's and Menagerie's ``cassie.xml``) and τ_max the rotor
  torque limit (``ctrlrange``), the limit is ``τ_lim = clamp(2 τ_max (1 − |ω|/ω₀), 0, τ_max)``:
  full torque up to half the no-load speed, then linear down to zero at the no-load speed, and
  the command is clipped to it by magnitude (in both directions: like Agility's, the model does
  not distinguish braking from driving). On the joint side (ω = gear · q̇) this is the same
  curve with τ_max × gear and ω₀ / gear. Agility evaluates the limit when the command arrives;
  here it is evaluated at every physics step (0.5 ms) at the current speed (the back-EMF acts
  at the speed the rotor has when the torque is applied).
- **Actuation latency.** Agility's simulator delays the motor torque by ``TORQUE_DELAY_CYCLES``
  = 6 cycles of 0.5 ms (3 ms) in a delay line that starts at zero. Here ``latency_ticks`` counts
  1 ms control ticks: the torque computed at tick k is applied from tick k + N (the delay line
  starts at zero torque, as Agility's).
- **Encoder quantisation.** Agility's sensor table (the ``user`` value of the ``actuatorpos`` /
  ``jointpos`` sensors = encoder bits per revolution; ``drive_encoder``/``joint_encoder`` in
  ``cassiemujoco.c`` truncate toward zero): hip roll, hip yaw, hip pitch and knee motors 13 bits
  at the rotor, the toe motor 18 bits at the rotor (the joint-side step is 2π / 2^bits / gear),
  the knee spring (shin) and the tarsus joint encoders 18 bits at the joint. The heel spring has
  no encoder on the robot: it is left exact. Only the positions the controller (or the estimator
  observer) sees are quantised; velocities stay exact (the drives filter them).

Numbers (``python -m cassie_control.realism`` prints this table from ``cassie.toml``):
joint-side no-load speed ω₀/gear and the speed where the torque limit starts to drop (half of it)
— hip roll/yaw 12.15 / 6.07 rad/s, hip pitch and knee 8.51 / 4.25 rad/s, toe 11.52 / 5.76 rad/s.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import tomllib
from typing import Sequence

import mujoco
import numpy as np

from . import model_path

#: Per controller joint (sim.JOINTS order, one leg): (encoder bits, measured at the rotor).
#: None: no encoder (the heel spring). From Agility's cassie.xml sensor table.
ENCODERS_PER_LEG = {
    "hip_roll": (13, True), "hip_yaw": (13, True), "hip_pitch": (13, True), "knee": (13, True),
    "knee_joint": (18, False), "ankle_joint": (18, False), "ankle_spring_joint": None, "toe": (18, True),
}


@dataclasses.dataclass(frozen=True)
class Realism:
    """How hardware-like the simulation is. ``Realism()`` equals ``Realism.hardware()``.

    ``contact_timeconst``: solref time constant of every contact (s); None keeps the model's own.
    MuJoCo needs it ≥ 2 × timestep (0.001 s at 0.5 ms). ``contact_dampratio``: solref damping
    ratio (1 = critical). ``contact_solimp``: five solimp numbers, or None for the model's own.
    ``motor_model``: apply the torque–speed limit. ``latency_ticks``: actuation delay in 1 ms
    control ticks. ``encoder_bits``: quantise the joint positions the controller sees.
    """

    #: Agility's simulator and MuJoCo Menagerie both use solref 0.005 1 (a ~5 ms contact).
    contact_timeconst: float | None = 0.005
    #: Critically damped, as in both.
    contact_dampratio: float = 1.0
    #: MuJoCo's default solimp (both models keep it).
    contact_solimp: tuple[float, float, float, float, float] | None = None
    #: The motors' back-EMF limit is a property of every real motor.
    motor_model: bool = True
    #: Agility's simulator models a 3 ms torque delay (6 cycles at 2 kHz).
    latency_ticks: int = 3
    #: The robot's encoders are digital (13 or 18 bits).
    encoder_bits: bool = True

    @classmethod
    def hardware(cls) -> "Realism":
        """The most faithful values (the defaults; why each is written on its field)."""
        return cls()

    @classmethod
    def ideal(cls) -> "Realism":
        """The idealised harness before issue 13: MuJoCo's default 0.02 s contact, ideal
        actuators (joint-side torque clipped at ± effort only), no delay, exact encoders."""
        return cls(contact_timeconst=0.02, contact_dampratio=1.0, contact_solimp=None,
                   motor_model=False, latency_ticks=0, encoder_bits=False)

    def validate(self, timestep: float | None = None) -> "Realism":
        """Raises ``ValueError`` naming the bad field; ``timestep``: the model's (s)."""
        tc = self.contact_timeconst
        if tc is not None:
            if not (isinstance(tc, (int, float)) and math.isfinite(tc) and tc > 0):
                raise ValueError(f"Realism.contact_timeconst must be a positive time (s), got {tc!r}")
            if timestep is not None and tc < 2 * timestep - 1e-15:
                raise ValueError(f"Realism.contact_timeconst {tc} s is below MuJoCo's minimum 2 × timestep = "
                                 f"{2 * timestep} s")
        if not (math.isfinite(self.contact_dampratio) and self.contact_dampratio > 0):
            raise ValueError(f"Realism.contact_dampratio must be positive, got {self.contact_dampratio!r}")
        if self.contact_solimp is not None and len(self.contact_solimp) != 5:
            raise ValueError(f"Realism.contact_solimp needs 5 numbers, got {self.contact_solimp!r}")
        if not (isinstance(self.latency_ticks, int) and 0 <= self.latency_ticks <= 1000):
            raise ValueError(f"Realism.latency_ticks must be an integer in 0..1000, got {self.latency_ticks!r}")
        return self

    def describe(self) -> dict:
        return dataclasses.asdict(self)


# ------------------------------------------------------------------------------- contact
def contact_geoms(m: mujoco.MjModel) -> np.ndarray:
    """Every geom that can take part in a contact (contype or conaffinity nonzero)."""
    return np.flatnonzero((m.geom_contype != 0) | (m.geom_conaffinity != 0))


def apply_contact(m: mujoco.MjModel, realism: Realism) -> None:
    """Writes the contact solref/solimp into the compiled model (all contact-capable geoms, so
    the mix of a pair is that value whatever the pair). No-op for None."""
    realism.validate(m.opt.timestep)
    geoms = contact_geoms(m)
    if realism.contact_timeconst is not None:
        m.geom_solref[geoms] = (realism.contact_timeconst, realism.contact_dampratio)
    if realism.contact_solimp is not None:
        m.geom_solimp[geoms] = realism.contact_solimp


# ------------------------------------------------------------------------------- motors
def _motor_table() -> list[dict]:
    return tomllib.loads(model_path("table").read_text())["motor"]


@dataclasses.dataclass
class MotorModel:
    """Torque–speed limits of the controller's motors, joint side (see the module doc).

    ``gear``: the physical gear ratio (rotor turns per joint turn); ``torque_limit``: τ_max × gear
    (N·m, joint side); ``no_load_speed``: ω₀ / gear (rad/s, joint side). ``act_gear``: the model's
    ``actuator_gear`` (ctrl = joint torque / act_gear).
    """

    gear: np.ndarray
    torque_limit: np.ndarray
    no_load_speed: np.ndarray
    act_gear: np.ndarray

    @classmethod
    def from_model(cls, m: mujoco.MjModel, act: Sequence[int]) -> "MotorModel":
        """From the model's actuators ``act`` (controller order): torque limit = ctrlrange × gear;
        no-load speed from the actuator's ``user`` (rpm at the rotor, Agility's and Menagerie's
        convention) if it has one, else from cassie.toml's motors (the physical Cassie)."""
        act = np.asarray(act, dtype=int)
        table = _motor_table()
        if len(table) != len(act):
            raise ValueError(f"{len(act)} actuators but {len(table)} motors in cassie.toml")
        act_gear = m.actuator_gear[act, 0].astype(float)
        if np.any(act_gear <= 0):
            bad = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in act[act_gear <= 0]]
            raise ValueError(f"actuators with a non-positive gear: {bad}")
        hi = np.where(m.actuator_ctrllimited[act] != 0, np.abs(m.actuator_ctrlrange[act]).min(axis=1), np.inf)
        limit = hi * act_gear
        phys_gear = np.array([t["gear_ratio"] for t in table], dtype=float)
        no_load = np.array([t["max_speed"] / t["gear_ratio"] for t in table], dtype=float)
        if m.nuser_actuator > 0:
            user = m.actuator_user[act, 0]
            has = (user > 0) & (act_gear > 1)
            no_load = np.where(has, user * 2 * math.pi / 60 / np.maximum(act_gear, 1e-12), no_load)
            phys_gear = np.where(has, act_gear, phys_gear)
        table_limit = np.array([t["effort"] for t in table], dtype=float)
        limit = np.where(np.isfinite(limit), limit, table_limit)
        return cls(gear=phys_gear, torque_limit=limit, no_load_speed=no_load, act_gear=act_gear)

    def limit(self, qdot: np.ndarray) -> np.ndarray:
        """Joint-side torque limit (N·m) at joint speeds ``qdot`` (rad/s)."""
        return np.clip(2.0 * self.torque_limit * (1.0 - np.abs(qdot) / self.no_load_speed), 0.0, self.torque_limit)

    def apply(self, tau: np.ndarray, qdot: np.ndarray) -> np.ndarray:
        """The joint-side torque the motors deliver for the command ``tau`` at speeds ``qdot``."""
        lim = self.limit(qdot)
        return np.clip(tau, -lim, lim)

    def table(self) -> list[dict]:
        return [{"gear": float(g), "torque_limit": float(t), "no_load_speed": float(w), "knee_of_curve": float(w / 2)}
                for g, t, w in zip(self.gear, self.torque_limit, self.no_load_speed)]


# ------------------------------------------------------------------------------- encoders
class Encoders:
    """Quantises the 16 joint positions (controller order) to Agility's encoder grid."""

    def __init__(self, joints: Sequence[str], motor_joints: Sequence[str], gears: Sequence[float]):
        gear_of = dict(zip(motor_joints, gears))
        step = np.zeros(len(joints))
        for k, j in enumerate(joints):
            base = j.rsplit("_", 1)[0]
            enc = ENCODERS_PER_LEG[base]
            if enc is None:
                continue
            bits, rotor = enc
            step[k] = 2 * math.pi / (1 << bits) / (gear_of[j] if rotor else 1.0)
        self.step = step  # joint-side resolution (rad); 0: exact
        self._has = step > 0

    def quantise(self, angles: np.ndarray) -> np.ndarray:
        """Truncated toward zero to the grid, as Agility's simulator does (in place, returned)."""
        s = self.step[self._has]
        angles[self._has] = np.trunc(angles[self._has] / s) * s
        return angles


class Actuation:
    """The harness's actuation path: delay line (control ticks), then the motor model per step.

    ``limited_steps / steps``: share of (motor, physics step) pairs whose command was at or beyond
    the limit in force (the speed-dependent one with the motor model, else ± torque_limit)."""

    def __init__(self, realism: Realism, motors: MotorModel, n: int = 10, commands_per_tick: int = 1):
        """``commands_per_tick``: how often ``command`` is called per 1 ms tick (the bridge
        passes its newest torques at every 0.5 ms step: 2), so the delay stays in ticks."""
        self.motors = motors
        self.speed_limit = realism.motor_model
        self.delay = [np.zeros(n) for _ in range(realism.latency_ticks * commands_per_tick)]
        self.commanded = np.zeros(n)
        self.applied = np.zeros(n)  # joint side, the last physics step
        self.limit = motors.torque_limit.copy()  # the limit of the last physics step (N·m)
        self.limited_steps = 0
        self.steps = 0

    def command(self, u: np.ndarray) -> None:
        """The controller's joint-side torques of this tick (or step, see ``commands_per_tick``);
        the delayed ones become current."""
        if self.delay:
            self.delay.append(np.array(u, dtype=float))
            self.commanded = self.delay.pop(0)
        else:
            self.commanded = np.array(u, dtype=float)

    def torque(self, qdot: np.ndarray) -> np.ndarray:
        """Joint-side torques for this physics step at motor joint speeds ``qdot``."""
        lim = self.motors.limit(qdot) if self.speed_limit else self.motors.torque_limit
        self.limit = lim
        self.applied = np.clip(self.commanded, -lim, lim)
        self.limited_steps += int(np.count_nonzero(np.abs(self.commanded) >= lim - 1e-9))
        self.steps += 1
        return self.applied

    @property
    def limited_fraction(self) -> float:
        return self.limited_steps / (self.steps * len(self.applied)) if self.steps else 0.0


# ------------------------------------------------------------------------------- CLI
def add_arguments(p: argparse.ArgumentParser) -> None:
    """``--realism {hardware,ideal}`` and per-setting overrides (run and bridge)."""
    g = p.add_argument_group("realism (issue 13; default: hardware)")
    g.add_argument("--realism", choices=("hardware", "ideal"), default="hardware",
                   help="hardware: 5 ms contact, motor torque-speed limits, 3 ms delay, 13/18-bit encoders; "
                        "ideal: 20 ms contact, ideal motors, no delay, exact encoders")
    g.add_argument("--contact-timeconst", type=float, default=None, help="contact solref time constant (s, >= 0.001)")
    g.add_argument("--latency-ticks", type=int, default=None, help="actuation delay (1 ms ticks)")
    g.add_argument("--motor-model", choices=("on", "off"), default=None, help="motor torque-speed limit")
    g.add_argument("--encoders", choices=("quantised", "exact"), default=None, help="encoder quantisation")


def from_args(args: argparse.Namespace) -> Realism:
    base = Realism.ideal() if getattr(args, "realism", "hardware") == "ideal" else Realism.hardware()
    changes = {}
    if getattr(args, "contact_timeconst", None) is not None:
        changes["contact_timeconst"] = args.contact_timeconst
    if getattr(args, "latency_ticks", None) is not None:
        changes["latency_ticks"] = args.latency_ticks
    if getattr(args, "motor_model", None) is not None:
        changes["motor_model"] = args.motor_model == "on"
    if getattr(args, "encoders", None) is not None:
        changes["encoder_bits"] = args.encoders == "quantised"
    return dataclasses.replace(base, **changes).validate()


def main() -> None:
    """Prints the motor table of the shipped model (joint side)."""
    import json

    from .sim import motor_model_of
    m = mujoco.MjModel.from_xml_path(str(model_path("mjcf")))
    for name, row in zip([t["name"] for t in _motor_table()], motor_model_of(m).table()):
        print(json.dumps({"motor": name, **{k: round(v, 4) for k, v in row.items()}}))


if __name__ == "__main__":
    main()
