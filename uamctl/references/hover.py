"""Hover: hold a point and a heading."""

from __future__ import annotations

from dataclasses import dataclass

from uamctl.config.schema import param
from uamctl.control.types import PositionReference


@dataclass(frozen=True, slots=True, kw_only=True)
class HoverParams:
    position_ned_m: tuple[float, float, float] = param((0.0, 0.0, -2.0), unit="m", lo=-1e4, hi=1e4, doc="hover point (NED; z = −altitude)")
    yaw_rad: float = param(0.0, unit="rad", lo=-3.1416, hi=3.1416, doc="heading")


class HoverTrajectory:
    def __init__(self, params: HoverParams | None = None) -> None:
        self.params = params or HoverParams()
        self._ref = PositionReference(self.params.position_ned_m, yaw_rad=self.params.yaw_rad)

    def sample(self, t_s: float) -> PositionReference:
        return self._ref
