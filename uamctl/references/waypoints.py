"""Waypoint files: CSV ``t, x, y, z, yaw[, joint columns…]`` → a smooth reference.

Format (one header line, then one waypoint per line; blank lines and lines starting with ``#`` are
skipped but counted, so errors name the line in the file)::

    t,x,y,z,yaw,shoulder,elbow,wrist
    0,0,0,-2,0,0,1.45,-2.4
    4,2,0,-2,0,0,0.8,-1.2

``t`` in s (strictly increasing, at least two rows), ``x, y, z`` NED in m, ``yaw`` in rad (unwrapped
on load so a ±π crossing does not spin the vehicle), any further columns are joint angles in rad
named by the header. Every value must be a finite number; each error says file, line and column.

Interpolation, per column:

* ``"stop"`` (default): rest-to-rest quintic between consecutive waypoints. Velocity and
  acceleration are zero at each waypoint and the path between two waypoints is the straight
  segment (no overshoot near obstacles — the safe default for a manipulator).
* ``"spline"``: clamped cubic spline (zero velocity at the first and last waypoint): passes
  every waypoint without stopping, C² (continuous acceleration); may overshoot between points.

Before the first time the reference holds the first waypoint, after the last the last one.
"""

from __future__ import annotations

import bisect
import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

from uamctl.config.schema import ConfigError
from uamctl.control.types import PositionReference
from uamctl.references.base import quintic_blend

REQUIRED_COLUMNS = ("t", "x", "y", "z", "yaw")


class WaypointFileError(ConfigError):
    """A waypoint file is malformed (the user's to fix); the message names file and line."""


@dataclass(frozen=True, slots=True)
class WaypointSample:
    position: PositionReference
    joint_position_rad: tuple[float, ...]
    joint_velocity_rad_s: tuple[float, ...]
    joint_acceleration_rad_s2: tuple[float, ...]


class WaypointTrajectory:
    """A parsed, validated waypoint table; ``sample(t)`` for the position, ``sample_all(t)`` for all."""

    def __init__(
        self,
        times_s: list[float],
        columns: list[list[float]],
        joint_names: tuple[str, ...],
        interpolation: str = "stop",
    ) -> None:
        if interpolation not in ("stop", "spline"):
            raise ValueError(f"interpolation must be 'stop' or 'spline', not {interpolation!r}")
        if len(times_s) < 2:
            raise ValueError("need at least two waypoints")
        self.times_s = times_s
        self.joint_names = joint_names
        self.interpolation = interpolation
        self._cols = columns  # x, y, z, yaw(unwrapped), joints...
        self._spline = None
        if interpolation == "spline":
            from scipy.interpolate import CubicSpline

            sp = CubicSpline(times_s, list(zip(*columns, strict=True)), bc_type="clamped", axis=0)
            # Coefficients (4, segments, columns) evaluated with Horner in pure Python.
            self._spline = sp.c.tolist()

    @property
    def duration_s(self) -> float:
        return self.times_s[-1] - self.times_s[0]

    def _eval(self, t_s: float) -> tuple[list[float], list[float], list[float]]:
        ts = self.times_s
        n = len(self._cols)
        if t_s <= ts[0]:
            return [c[0] for c in self._cols], [0.0] * n, [0.0] * n
        if t_s >= ts[-1]:
            return [c[-1] for c in self._cols], [0.0] * n, [0.0] * n
        k = bisect.bisect_right(ts, t_s) - 1
        if self._spline is not None:
            c3, c2, c1, c0 = self._spline
            h = t_s - ts[k]
            pos = [((c3[k][j] * h + c2[k][j]) * h + c1[k][j]) * h + c0[k][j] for j in range(n)]
            vel = [(3.0 * c3[k][j] * h + 2.0 * c2[k][j]) * h + c1[k][j] for j in range(n)]
            acc = [6.0 * c3[k][j] * h + 2.0 * c2[k][j] for j in range(n)]
            return pos, vel, acc
        dur = ts[k + 1] - ts[k]
        s, ds, dds = quintic_blend((t_s - ts[k]) / dur)
        pos, vel, acc = [], [], []
        for c in self._cols:
            d = c[k + 1] - c[k]
            pos.append(c[k] + s * d)
            vel.append(ds / dur * d)
            acc.append(dds / (dur * dur) * d)
        return pos, vel, acc

    def sample(self, t_s: float) -> PositionReference:
        p, v, a = self._eval(t_s)
        return PositionReference((p[0], p[1], p[2]), (v[0], v[1], v[2]), (a[0], a[1], a[2]), p[3], v[3])

    def sample_all(self, t_s: float) -> WaypointSample:
        p, v, a = self._eval(t_s)
        return WaypointSample(
            PositionReference((p[0], p[1], p[2]), (v[0], v[1], v[2]), (a[0], a[1], a[2]), p[3], v[3]),
            tuple(p[4:]),
            tuple(v[4:]),
            tuple(a[4:]),
        )


def parse_waypoints(text: str, source: str = "<waypoints>", interpolation: str = "stop") -> WaypointTrajectory:
    """Parse and validate CSV text; raises ``WaypointFileError`` naming ``source`` and the line."""
    rows = list(csv.reader(io.StringIO(text)))
    header: list[str] | None = None
    header_line = 0
    times: list[float] = []
    values: list[list[float]] = []
    for lineno, row in enumerate(rows, start=1):
        cells = [c.strip() for c in row]
        if not cells or all(c == "" for c in cells) or cells[0].startswith("#"):
            continue
        if header is None:
            header = [c.lower() for c in cells]
            header_line = lineno
            if tuple(header[:5]) != REQUIRED_COLUMNS:
                raise WaypointFileError(
                    f"{source}:{lineno}: header must start with t,x,y,z,yaw (got {','.join(cells[:5])})"
                )
            extra = header[5:]
            if any(not name for name in extra):
                raise WaypointFileError(f"{source}:{lineno}: empty joint column name in the header")
            if len(set(extra)) != len(extra):
                raise WaypointFileError(f"{source}:{lineno}: duplicate joint column names")
            continue
        if len(cells) != len(header):
            raise WaypointFileError(
                f"{source}:{lineno}: expected {len(header)} values ({','.join(header)}), got {len(cells)}"
            )
        nums: list[float] = []
        for name, cell in zip(header, cells, strict=True):
            try:
                v = float(cell)
            except ValueError:
                raise WaypointFileError(f"{source}:{lineno}: column {name}: {cell!r} is not a number") from None
            if not math.isfinite(v):
                raise WaypointFileError(f"{source}:{lineno}: column {name}: {cell!r} is not finite")
            nums.append(v)
        if times and nums[0] <= times[-1]:
            raise WaypointFileError(
                f"{source}:{lineno}: t = {nums[0]} s does not increase (previous waypoint at {times[-1]} s)"
            )
        times.append(nums[0])
        values.append(nums[1:])
    if header is None:
        raise WaypointFileError(f"{source}: no header line (expected t,x,y,z,yaw[,joints...])")
    if len(times) < 2:
        raise WaypointFileError(f"{source}:{header_line}: need at least two waypoints, got {len(times)}")
    columns = [list(c) for c in zip(*values, strict=True)]
    yaw = columns[3]
    for i in range(1, len(yaw)):
        d = yaw[i] - yaw[i - 1]
        yaw[i] = yaw[i - 1] + (d + math.pi) % (2.0 * math.pi) - math.pi
    return WaypointTrajectory(times, columns, tuple(header[5:]), interpolation)


def load_waypoints(path: str | Path, interpolation: str = "stop") -> WaypointTrajectory:
    p = Path(path)
    try:
        text = p.read_text()
    except OSError as exc:
        raise WaypointFileError(f"{p}: cannot read waypoint file: {exc.strerror}") from None
    except UnicodeDecodeError:
        raise WaypointFileError(f"{p}: not a text file") from None
    return parse_waypoints(text, str(p), interpolation)
