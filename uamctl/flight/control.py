"""Controllers the flight core calls each cycle: state + reference → a setpoint for PX4.

* :class:`Px4PositionController` — SET_POSITION_TARGET_LOCAL_NED for PX4's own position control
  (``control.mode = "px4_position"``).
* :class:`LawController` — uamctl's laws (``control.mode = "laws"``): position law → acceleration
  → thrust + attitude (``uamctl.control.thrust``) → attitude law → body rates
  (``uamctl.control.rate_command``) → SET_ATTITUDE_TARGET (type_mask 128).

The glue duties of style.md §2 live here: clamp ``dt``, reset on (re-)entry, guard non-finite
output, apply the safety clamps (thrust and rate limits) before the command leaves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from uamctl.control.types import PositionReference
from uamctl.estimation.fusion import FusedState
from uamctl.flight.safety import SafetyConfig


@dataclass(frozen=True, slots=True)
class Setpoint:
    """``kind`` "rates": body rates (FRD, rad/s) + normalized thrust; "position": NED target."""

    kind: str
    rates_frd_rad_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    thrust_norm: float = 0.0
    position_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    velocity_ned_m_s: tuple[float, float, float] | None = None
    yaw_rad: float = 0.0
    saturated: bool = False
    replaced_nonfinite: bool = False


def yaw_of(q: np.ndarray) -> float:
    w, x, y, z = q
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@dataclass
class ControlStats:
    updates: int = 0
    saturated: int = 0
    nonfinite_replaced: int = 0
    status: dict[str, float] = field(default_factory=dict)


class Px4PositionController:
    kind = "position"

    def __init__(self) -> None:
        self.stats = ControlStats()

    def reset(self) -> None:
        pass

    def idle(self, state: FusedState) -> Setpoint:
        p = state.position_ned_m
        return Setpoint("position", position_ned_m=(float(p[0]), float(p[1]), float(p[2])), yaw_rad=yaw_of(state.q_wxyz))

    def update(self, state: FusedState, ref: PositionReference, dt_s: float) -> Setpoint:
        self.stats.updates += 1
        return Setpoint("position", position_ned_m=ref.position_ned_m, velocity_ned_m_s=ref.velocity_ned_m_s,
                        yaw_rad=ref.yaw_rad)


def clamp_rates(sp: Setpoint, safety: SafetyConfig, in_flight: bool) -> Setpoint:
    """Apply rate and thrust limits; replace non-finite numbers by a safe level command."""
    rates = sp.rates_frd_rad_s
    thrust = sp.thrust_norm
    replaced = False
    if not all(math.isfinite(r) for r in rates):
        rates, replaced = (0.0, 0.0, 0.0), True
    if not math.isfinite(thrust):
        thrust, replaced = (safety.min_thrust_norm if in_flight else 0.0), True
    lim = safety.max_rate_command_rad_s
    clamped = tuple(min(max(r, -lim), lim) for r in rates)
    lo = safety.min_thrust_norm if in_flight else 0.0
    t = min(max(thrust, lo), safety.max_thrust_norm)
    sat = sp.saturated or clamped != tuple(rates) or t != thrust
    return Setpoint("rates", clamped, t, saturated=sat, replaced_nonfinite=replaced or sp.replaced_nonfinite)  # type: ignore[arg-type]
