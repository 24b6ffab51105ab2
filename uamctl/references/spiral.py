"""Seed 000's spiral: a climbing circle, with the angular and climb rates ramped in smoothly.

``θ̇(t) = ω·S(t/T_r)`` and ``ż = −v_c·S(t/T_r)`` with S the quintic blend, so the reference starts at
rest at ``start_position_ned_m`` (no velocity step at t = 0) and position, velocity, acceleration
are continuous. Centre = start − (R, 0, 0). The paper's spiral parameters were lost in extraction;
the defaults (R = 1 m, ω = 0.5 rad/s, climb 0.1 m/s from 2 m) are of the same scale as its square.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uamctl.config.schema import param
from uamctl.control.types import PositionReference
from uamctl.references.base import quintic_blend, quintic_blend_integral


@dataclass(frozen=True, slots=True, kw_only=True)
class SpiralParams:
    radius_m: float = param(1.0, unit="m", lo=0.01, hi=1000.0, doc="circle radius R")
    angular_rate_rad_s: float = param(0.5, unit="rad/s", lo=-10.0, hi=10.0, doc="ω (positive = clockwise seen from above in NED)")
    climb_rate_m_s: float = param(0.1, unit="m/s", lo=-5.0, hi=5.0, doc="v_c (positive = up)")
    ramp_time_s: float = param(4.0, unit="s", lo=0.01, hi=1000.0, doc="T_r: time to reach full rates")
    start_position_ned_m: tuple[float, float, float] = param((0.0, 0.0, -2.0), unit="m", lo=-1e4, hi=1e4, doc="start point")
    yaw_rad: float = param(0.0, unit="rad", lo=-3.1416, hi=3.1416, doc="heading held")


class SpiralTrajectory:
    def __init__(self, params: SpiralParams | None = None) -> None:
        self.params = params or SpiralParams()

    def sample(self, t_s: float) -> PositionReference:
        p = self.params
        tr = p.ramp_time_s
        u = t_s / tr if t_s > 0.0 else 0.0
        S, dS, _ = quintic_blend(u)
        integ = tr * quintic_blend_integral(u)
        w, vc, R = p.angular_rate_rad_s, p.climb_rate_m_s, p.radius_m
        th, dth, ddth = w * integ, w * S, w * dS / tr
        c, s = math.cos(th), math.sin(th)
        x0, y0, z0 = p.start_position_ned_m
        cx = x0 - R
        return PositionReference(
            (cx + R * c, y0 + R * s, z0 - vc * integ),
            (-R * s * dth, R * c * dth, -vc * S),
            (-R * s * ddth - R * c * dth * dth, R * c * ddth - R * s * dth * dth, -vc * dS / tr),
            p.yaw_rad,
            0.0,
        )
