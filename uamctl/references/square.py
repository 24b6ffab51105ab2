"""Seed 000's square: 2 m side at 2 m altitude, corners blended so the derivatives are smooth.

Corners visited in order (x0, y0) → (x0 + L, y0) → (x0 + L, y0 + L) → (x0, y0 + L) → back, each side
a rest-to-rest quintic (``base.quintic_blend``) of ``side_time_s``: the path stays exactly on the
square (no corner cutting, which matters next to objects) and position, velocity and acceleration
are continuous everywhere, velocity and acceleration zero at each corner. An optional climb from
``start_position_ned_m`` to the first corner precedes the square (seed 000's flight: climb to 2 m
then fly the square). Before t = 0 and after the last lap the reference holds still.
"""

from __future__ import annotations

from dataclasses import dataclass

from uamctl.config.schema import param
from uamctl.control.types import PositionReference
from uamctl.references.base import quintic_blend


@dataclass(frozen=True, slots=True, kw_only=True)
class SquareParams:
    side_m: float = param(2.0, unit="m", lo=0.01, hi=1000.0, doc="side length (seed 000: 2 m)")
    altitude_m: float = param(2.0, unit="m", lo=0.0, hi=1000.0, doc="altitude above the NED origin (seed 000: 2 m)")
    origin_ne_m: tuple[float, float] = param((0.0, 0.0), unit="m", lo=-1e4, hi=1e4, doc="first corner (north, east)")
    side_time_s: float = param(6.0, unit="s", lo=0.1, hi=1e4, doc="time per side (rest to rest)")
    laps: int = param(1, lo=1, hi=1000, doc="number of laps")
    climb_time_s: float = param(0.0, unit="s", lo=0.0, hi=1e4, doc="climb from start_position_ned_m to the first corner first (0 = none)")
    start_position_ned_m: tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="m", lo=-1e4, hi=1e4, doc="where the climb starts")
    yaw_rad: float = param(0.0, unit="rad", lo=-3.1416, hi=3.1416, doc="heading held along the square")


class SquareTrajectory:
    def __init__(self, params: SquareParams | None = None) -> None:
        p = self.params = params or SquareParams()
        x0, y0 = p.origin_ne_m
        z = -p.altitude_m
        L = p.side_m
        corners = [(x0, y0, z), (x0 + L, y0, z), (x0 + L, y0 + L, z), (x0, y0 + L, z)]
        segs: list[tuple[float, tuple[float, float, float], tuple[float, float, float]]] = []
        if p.climb_time_s > 0.0:
            segs.append((p.climb_time_s, p.start_position_ned_m, corners[0]))
        for _ in range(p.laps):
            for i in range(4):
                segs.append((p.side_time_s, corners[i], corners[(i + 1) % 4]))
        self._segments = segs
        self.duration_s = sum(s[0] for s in segs)

    def sample(self, t_s: float) -> PositionReference:
        p = self.params
        segs = self._segments
        if t_s <= 0.0:
            return PositionReference(segs[0][1], yaw_rad=p.yaw_rad)
        t = t_s
        for dur, a, b in segs:
            if t < dur:
                s, ds, dds = quintic_blend(t / dur)
                d = (b[0] - a[0], b[1] - a[1], b[2] - a[2])
                k1, k2 = ds / dur, dds / (dur * dur)
                return PositionReference(
                    (a[0] + s * d[0], a[1] + s * d[1], a[2] + s * d[2]),
                    (k1 * d[0], k1 * d[1], k1 * d[2]),
                    (k2 * d[0], k2 * d[1], k2 * d[2]),
                    p.yaw_rad,
                    0.0,
                )
            t -= dur
        return PositionReference(segs[-1][2], yaw_rad=p.yaw_rad)
