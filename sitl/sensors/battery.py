"""Flight battery: terminal voltage from open-circuit voltage and internal resistance, current
from the rotors' shaft power, coulomb counting.

* Open-circuit voltage per cell vs state of charge: the typical LiPo discharge curve (piecewise
  linear, 4.20 V full, 3.27 V empty, the flat 3.7-3.9 V plateau in between), times ``cells``.
* Terminal voltage ``V = cells·OCV(soc) - I·R_internal`` (``battery.internal_resistance_ohm``).
* Current ``I = (Σ Qᵢ·ωᵢ / η + P_avionics) / V``: each rotor's shaft power is its drag torque
  ``Q = (kQ/kT)·T`` times its speed (the same rotor model the physics uses), ``η`` the motor+ESC
  efficiency; ``P_avionics`` the Pixhawk, companion and servo idle draw. The servos' motor current
  is not included (a few watts against ~300 W in hover).
* ``remaining`` is what PX4's battery estimator reports: coulomb counting when a capacity is
  configured (``BAT1_CAPACITY`` > 0), else PX4's voltage-based estimate between ``BAT1_V_EMPTY`` and
  ``BAT1_V_CHARGED`` per cell, load-compensated with the internal resistance.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sitl.types import BatteryState, TruthState
from uamctl.config.schema import param
from uamctl.model.vehicle import Vehicle

# LiPo open-circuit voltage per cell (V) vs state of charge (typical hobby-LiPo discharge table)
_SOC = np.array([0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
_OCV = np.array([3.27, 3.61, 3.69, 3.73, 3.77, 3.79, 3.82, 3.87, 3.92, 4.00, 4.08, 4.20])


_SOC_L, _OCV_L = _SOC.tolist(), _OCV.tolist()


def cell_ocv_v(soc: float) -> float:
    """Open-circuit voltage of one LiPo cell at state of charge ``soc`` (0..1, clipped)."""
    if soc <= 0.0:
        return _OCV_L[0]
    if soc >= 1.0:
        return _OCV_L[-1]
    for i in range(1, len(_SOC_L)):
        if soc <= _SOC_L[i]:
            s0, s1 = _SOC_L[i - 1], _SOC_L[i]
            return _OCV_L[i - 1] + (_OCV_L[i] - _OCV_L[i - 1]) * (soc - s0) / (s1 - s0)
    return _OCV_L[-1]


@dataclass(frozen=True, slots=True, kw_only=True)
class BatteryConfig:
    initial_soc: float = param(1.0, unit="", lo=0.0, hi=1.0, doc="state of charge at boot")
    propulsion_efficiency: float = param(0.75, unit="", lo=0.1, hi=1.0, doc="motor + ESC efficiency from electrical to shaft power")
    avionics_power_w: float = param(8.0, unit="W", lo=0.0, hi=200.0, doc="constant draw of autopilot, companion, servos at rest")
    v_empty_cell_v: float = param(3.6, unit="V", lo=2.5, hi=4.0, doc="PX4 BAT1_V_EMPTY used for the voltage-based remaining")
    v_charged_cell_v: float = param(4.05, unit="V", lo=3.0, hi=5.0, doc="PX4 BAT1_V_CHARGED used for the voltage-based remaining")
    px4_capacity_mah: float = param(-1.0, unit="mAh", lo=-1.0, hi=100000.0, doc="PX4 BAT1_CAPACITY (-1 = unknown: voltage-based remaining)")


class Battery:
    """``update(truth, now_s) -> BatteryState``; integrates the charge drawn since the last call."""

    def __init__(self, vehicle: Vehicle, config: BatteryConfig) -> None:
        self.config = config
        self._cells = vehicle.battery.cells
        self._capacity_mah = vehicle.battery.capacity_mah
        self._r_ohm = vehicle.battery.internal_resistance_ohm
        self._ratio_m = vehicle.rotors.drag_torque_ratio_m
        self.reset()

    def reset(self) -> None:
        self._discharged_mah = (1.0 - self.config.initial_soc) * self._capacity_mah
        self._last_s: float | None = None
        self._current_a = 0.0

    @property
    def soc(self) -> float:
        return max(0.0, 1.0 - self._discharged_mah / self._capacity_mah)

    def update(self, truth: TruthState, now_s: float) -> BatteryState:
        c = self.config
        if self._last_s is not None and now_s > self._last_s:
            # the current found at the last update flowed over [last, now]
            self._discharged_mah += self._current_a * (now_s - self._last_s) / 3.6
        self._last_s = now_s
        ocv = self._cells * cell_ocv_v(self.soc)
        shaft_w = self._ratio_m * sum(t * w for t, w in zip(truth.rotor_thrust_n.tolist(), truth.rotor_speed_rad_s.tolist(), strict=True))
        power_w = shaft_w / c.propulsion_efficiency + c.avionics_power_w
        # P = V·I with V = OCV - I·R: the physical root of R·I² - OCV·I + P = 0
        disc = ocv * ocv - 4.0 * self._r_ohm * power_w
        if self._r_ohm > 0.0:
            current = (ocv - math.sqrt(max(disc, 0.0))) / (2.0 * self._r_ohm)
        else:
            current = power_w / ocv
        self._current_a = float(current)
        voltage = ocv - self._current_a * self._r_ohm
        return BatteryState(now_s, voltage, self._current_a, self._remaining(voltage), self._discharged_mah)

    def _remaining(self, voltage_v: float) -> float:
        c = self.config
        if c.px4_capacity_mah > 0.0:
            return float(min(max(1.0 - self._discharged_mah / c.px4_capacity_mah, 0.0), 1.0))
        cell = (voltage_v + self._current_a * self._r_ohm) / self._cells
        return float(min(max((cell - c.v_empty_cell_v) / (c.v_charged_cell_v - c.v_empty_cell_v), 0.0), 1.0))
