"""Turning a law's motor torque into what the servos accept: voltage, Goal PWM, Goal Position.

* Voltage: ``v = u / (Kt n / R)`` (seed 003 eq. 8, :mod:`uamctl.model.arm_plant`), clamped to the
  supply ±Vm: the one actuator limit of every arm law (``saturated`` flags it).
* Goal PWM: ``v`` in Goal PWM ticks (±885 = ±Vm), :func:`uamctl.model.servo_motor.voltage_to_pwm_tick`.
* Goal Position (position mode, the servo runs its own PID): the servo's P loop makes
  ``PWM = K_PP · (goal − present)`` with ``K_PP = Position P Gain / 128`` (XL430 e-Manual,
  Position PID Gain(80-84); default P = 800, I = D = 0), in PWM ticks per position tick. So the
  torque ``u`` at standstill needs ``goal = q + u / k_pos`` with
  ``k_pos = K_PP · (4096 / 2π) · (Vm / 885) · (Kt n / R)`` N·m/rad (≈ 6.4 N·m/rad for the
  default XL430). This reproduces the law's torque only quasi-statically (the servo adds its own
  damping and its velocity/acceleration profile); it is the mode to use when PWM mode is not
  available, not a substitute for it.

A non-finite raw torque (a bug upstream or a model evaluated far outside its domain) becomes zero
torque with ``valid=False``: never a non-finite number on the bus.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from uamctl.config.schema import param
from uamctl.control.arm.types import FloatArray, JointCommand
from uamctl.model.arm_plant import ServoArm
from uamctl.model.servo_motor import PWM_LIMIT_TICK

TICKS_PER_REV = 4096


@dataclass(frozen=True, slots=True, kw_only=True)
class ServoOutputOptions:
    position_p_gain: int = param(800, unit="", lo=1, hi=16383, doc="Dynamixel Position P Gain(84) the servos run in position mode (XL430 default 800)")


class ServoOutput:
    """Shared last stage of every arm law (pure: no I/O)."""

    def __init__(self, arm: ServoArm, options: ServoOutputOptions | None = None) -> None:
        self.options = options or ServoOutputOptions()
        self.torque_per_volt_nm_v = arm.torque_per_volt_nm_v
        self.supply_v = arm.supply_v
        self.torque_limit_nm = arm.torque_limit_nm
        self.lower_rad = arm.lower_rad
        self.upper_rad = arm.upper_rad
        k_pp = self.options.position_p_gain / 128.0
        self.position_stiffness_nm_rad = (
            k_pp * TICKS_PER_REV / (2.0 * math.pi) * arm.supply_v / PWM_LIMIT_TICK * arm.torque_per_volt_nm_v
        )
        self._zero = np.zeros(arm.n_joints)

    def command(self, torque_nm: ArrayLike, position_rad: FloatArray) -> JointCommand:
        raw = np.asarray(torque_nm, dtype=float)
        valid = bool(np.isfinite(raw).all())
        if not valid:
            raw = self._zero
        lim = self.torque_limit_nm
        u = np.minimum(np.maximum(raw, -lim), lim)
        saturated = np.abs(raw) >= lim
        volts = u / self.torque_per_volt_nm_v
        pwm = tuple(np.rint(volts * (PWM_LIMIT_TICK / self.supply_v)).astype(int).tolist())
        q = np.asarray(position_rad, dtype=float)
        if not np.isfinite(q).all():
            q = np.clip(np.nan_to_num(q, nan=0.0), self.lower_rad, self.upper_rad)
        goal = np.minimum(np.maximum(q + u / self.position_stiffness_nm_rad, self.lower_rad), self.upper_rad)
        return JointCommand(u, volts, pwm, goal, saturated, valid)
