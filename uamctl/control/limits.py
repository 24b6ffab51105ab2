"""Acceleration limits shared by every position law: the law saturates as its actuator does.

A multicopter's translational "actuator" is the tilted thrust vector: horizontal acceleration is
bounded by the tilt limit, upward acceleration by the thrust headroom, downward by the minimum
thrust. The position laws clamp their output here (horizontal by norm, so the direction is kept)
and report it; ``uamctl.control.thrust`` then applies the exact tilt/thrust limits.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uamctl.config.schema import param


@dataclass(frozen=True, slots=True, kw_only=True)
class AccelerationLimits:
    horizontal_m_s2: float = param(
        7.0, unit="m/s²", lo=0.1, hi=30.0,
        doc="max horizontal acceleration (norm); 7 m/s² ≈ 35° tilt at hover",
    )
    up_m_s2: float = param(
        5.0, unit="m/s²", lo=0.1, hi=30.0,
        doc="max upward acceleration (thrust headroom; the UAM with arm has T/W ≈ 2)",
    )
    down_m_s2: float = param(
        4.0, unit="m/s²", lo=0.1, hi=9.0,
        doc="max downward acceleration (must stay below g: thrust never reaches zero)",
    )


def limit_acceleration(
    ax: float, ay: float, az: float, lim: AccelerationLimits
) -> tuple[float, float, float, bool, bool]:
    """Clamp a NED acceleration: (ax, ay, az, horizontal_saturated, vertical_saturated).

    A NaN component is replaced by 0, an infinite one saturates in its direction; both are
    reported saturated (a law must never emit a non-finite number).
    """
    hsat = vsat = False
    if not (math.isfinite(ax) and math.isfinite(ay)):
        # ±inf keeps its direction (it saturates below); NaN has none and becomes 0
        ax = 0.0 if ax != ax else math.copysign(1e300, ax) if math.isinf(ax) else ax
        ay = 0.0 if ay != ay else math.copysign(1e300, ay) if math.isinf(ay) else ay
        hsat = True
    if not math.isfinite(az):
        az = 0.0 if az != az else math.copysign(1e300, az)
        vsat = True
    n = math.hypot(ax, ay)  # no overflow for huge finite components
    h = lim.horizontal_m_s2
    if n > h:
        k = h / n
        ax *= k
        ay *= k
        hsat = True
    if az < -lim.up_m_s2:
        az = -lim.up_m_s2
        vsat = True
    elif az > lim.down_m_s2:
        az = lim.down_m_s2
        vsat = True
    return ax, ay, az, hsat, vsat
