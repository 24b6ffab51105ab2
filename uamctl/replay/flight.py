"""What replay extracts from any log: signals on their own time bases, modes, and notes.

A :class:`Signal` is one logged quantity: strictly increasing times (s from the flight's time
origin) and an (N, k) float array, NaN where a component was not logged. Messy real timestamps
are cleaned once, here (:func:`clean_times`), with a note for each thing that was wrong:
zero timestamps (PX4 logs a few topics before their first sample), samples going back in time,
isolated samples far off the others (a stray clock), and gaps (dropouts).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

F64 = np.ndarray


@dataclass
class Signal:
    name: str
    t_s: F64                 # (N,) strictly increasing
    values: F64              # (N, k)
    columns: tuple[str, ...]

    def __len__(self) -> int:
        return int(self.t_s.size)

    def hold_at(self, t_s: F64) -> F64:
        """Zero-order hold (last sample at or before each t); NaN before the first sample."""
        idx = np.searchsorted(self.t_s, t_s, side="right") - 1
        out = np.full((t_s.size, self.values.shape[1]), np.nan)
        ok = idx >= 0
        out[ok] = self.values[idx[ok]]
        return out

    def interp_at(self, t_s: F64, max_gap_s: float) -> F64:
        """Linear interpolation, NaN outside the signal's span or across gaps > max_gap_s."""
        out = np.full((t_s.size, self.values.shape[1]), np.nan)
        if len(self) < 2:
            return out
        for j in range(self.values.shape[1]):
            out[:, j] = np.interp(t_s, self.t_s, self.values[:, j], left=np.nan, right=np.nan)
        hi = np.clip(np.searchsorted(self.t_s, t_s, side="left"), 1, len(self) - 1)
        gap = self.t_s[hi] - self.t_s[hi - 1]
        out[gap > max_gap_s] = np.nan
        return out


@dataclass(frozen=True, slots=True)
class ModeSegment:
    start_s: float
    end_s: float
    name: str
    armed: bool | None = None


@dataclass(frozen=True, slots=True)
class Gap:
    signal: str
    start_s: float
    duration_s: float


@dataclass
class FlightData:
    source: str                          # "px4-ulog" | "uamctl-ulog" | "px4-tlog" | "ardupilot-tlog" | ...
    path: str
    autopilot: str = ""
    vehicle_type: str = ""
    time_origin_us: int = 0              # raw timestamp of t = 0 in the log's own clock
    time_origin_is_unix: bool = False
    duration_s: float = 0.0
    position: Signal | None = None       # position_ned_m (3) + velocity_ned_m_s (3)
    acceleration: Signal | None = None   # measured acceleration NED (3)
    attitude: Signal | None = None       # q_wxyz (4)
    angular_velocity: Signal | None = None    # body FRD rad/s (3)
    angular_acceleration: Signal | None = None
    position_setpoint: Signal | None = None   # position (3), velocity (3), acceleration (3), yaw
    attitude_setpoint: Signal | None = None   # q_wxyz (4)
    rate_setpoint: Signal | None = None       # body rates (3)
    thrust_setpoint: Signal | None = None     # normalized collective thrust (1)
    autopilot_acceleration_cmd: Signal | None = None  # what the autopilot's own position loop asked (NED, 3)
    modes: list[ModeSegment] = field(default_factory=list)
    gaps: list[Gap] = field(default_factory=list)
    discontinuities_s: list[float] = field(default_factory=list)   # estimate jumps (EKF resets)
    notes: list[str] = field(default_factory=list)

    def armed_at(self, t_s: F64) -> F64:
        """True where the vehicle was armed, or where arming is unknown (no mode information)."""
        known = [m for m in self.modes if m.armed is not None]
        if not known:
            return np.ones(t_s.size, dtype=bool)
        out = np.zeros(t_s.size, dtype=bool)
        covered = np.zeros(t_s.size, dtype=bool)
        for m in known:
            sel = (t_s >= m.start_s) & (t_s < m.end_s)
            covered |= sel
            if m.armed:
                out |= sel
        # before the first mode message nothing is known: keep those samples
        return out | ~covered

    def note(self, text: str) -> None:
        if text not in self.notes:
            self.notes.append(text)


def clean_times(name: str, t_us: np.ndarray, flight: FlightData, *, stray_s: float = 3600.0) -> np.ndarray:
    """Boolean mask of the samples whose timestamps can be trusted (notes what was dropped)."""
    t = np.asarray(t_us).astype(np.int64)
    keep = t > 0
    zeros = int((~keep).sum())
    if zeros:
        flight.note(f"{name}: {zeros} sample(s) with timestamp 0 ignored")
    if keep.sum() >= 3:
        med = np.median(t[keep])
        # a stray clock: further from the median than the bulk of the log spans (and > stray_s)
        span = np.percentile(t[keep], 99) - np.percentile(t[keep], 1)
        stray = keep & (np.abs(t - med) > max(stray_s * 1e6, 2 * span))
        if stray.any():
            flight.note(f"{name}: {int(stray.sum())} sample(s) with stray timestamps (far from the rest) ignored")
            keep &= ~stray
    # strictly increasing: drop samples that do not advance past the last kept one
    idx = np.flatnonzero(keep)
    if idx.size:
        running = np.maximum.accumulate(t[idx])
        back = np.zeros(idx.size, dtype=bool)
        back[1:] = t[idx[1:]] <= running[:-1]
        if back.any():
            flight.note(f"{name}: {int(back.sum())} sample(s) going back in time (or repeated) ignored")
            keep[idx[back]] = False
    return keep


def find_gaps(sig: Signal, flight: FlightData, factor: float = 5.0, min_gap_s: float = 0.25) -> float:
    """Record gaps longer than ``factor`` × the median period (at least ``min_gap_s``); return the threshold."""
    if len(sig) < 3:
        return min_gap_s
    dt = np.diff(sig.t_s)
    threshold = max(factor * float(np.median(dt)), min_gap_s)
    for i in np.flatnonzero(dt > threshold):
        flight.gaps.append(Gap(sig.name, float(sig.t_s[i]), float(dt[i])))
    n = int((dt > threshold).sum())
    if n:
        longest = float(dt.max())
        flight.note(f"{sig.name}: {n} dropout(s), longest {longest:.2f} s (laws are reset across them)")
    return threshold


def find_jumps(sig: Signal, flight: FlightData, max_speed_m_s: float = 60.0, margin_m: float = 5.0) -> None:
    """Position samples that jump further than any vehicle can fly between them (an estimator
    reset or an origin change): recorded as discontinuities, where laws reset and metrics split."""
    if len(sig) < 2:
        return
    step = np.linalg.norm(np.diff(sig.values[:, :3], axis=0), axis=1)
    limit = max_speed_m_s * np.diff(sig.t_s) + margin_m
    idx = np.flatnonzero(step > limit)
    for i in idx:
        flight.discontinuities_s.append(float(sig.t_s[i + 1]))
    if idx.size:
        i = idx[0]
        flight.note(f"{sig.name}: position jumped {step[i]:.1f} m between two samples at t = {sig.t_s[i + 1]:.2f} s "
                    f"({idx.size} jump(s): estimator reset or new origin); laws reset and metrics split there")


def make_signal(name: str, t_us: np.ndarray, columns: dict[str, np.ndarray], flight: FlightData) -> Signal | None:
    """A signal from raw timestamps (µs in the log's clock) and named columns, cleaned."""
    if t_us is None or len(t_us) == 0:
        return None
    keep = clean_times(name, t_us, flight)
    if keep.sum() == 0:
        flight.note(f"{name}: no sample with a usable timestamp")
        return None
    t = (np.asarray(t_us).astype(np.int64)[keep] - flight.time_origin_us) / 1e6
    vals = np.column_stack([np.asarray(v, dtype=np.float64)[keep] for v in columns.values()])
    return Signal(name, t, vals, tuple(columns))
