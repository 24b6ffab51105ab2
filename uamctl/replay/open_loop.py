"""Run flight laws open-loop over logged states: what would this law have commanded here?

Only armed stretches are replayed (when the log says when the vehicle was armed): on the
ground a flight law's output means nothing. The law sees exactly what it would have seen in flight — the logged state and the logged
reference at each state sample — and its command is recorded beside what the vehicle did. It
does not fly: the states are the logged ones whatever the law says (use ``--sitl`` for that).

Rules: the reference is the last setpoint at or before each state sample (zero-order hold, as
the autopilot held it), and is not used once it is older than ``max_setpoint_age_s``. A
setpoint component PX4 left NaN (axis not position-controlled) is replaced by the measured value,
i.e. zero error on that axis. ``dt`` is the time between state samples; across a dropout
(> ``max_gap_s``) or a stretch without a reference the law is reset (integral terms restart,
as the flight glue does on a mode change). A law that raises or returns a non-finite command
on some sample gets NaN there and a note; the replay goes on.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uamctl.control.types import (
    AttitudeReference,
    AttitudeState,
    PositionReference,
    TranslationalState,
)
from uamctl.replay.flight import FlightData


@dataclass
class LawRun:
    kind: str                    # "position" | "attitude"
    name: str
    t_s: np.ndarray              # state samples where the law ran
    command: np.ndarray          # (N, 3): NED acceleration (m/s²) or body angular acceleration (rad/s²)
    saturated: np.ndarray        # (N, 3) bool
    error: np.ndarray            # (N, 3) the law's own error (status().error)
    sliding_variable: np.ndarray
    resets: int = 0
    failures: int = 0
    notes: list[str] = field(default_factory=list)

    @property
    def saturation_fraction(self) -> float:
        if not self.saturated.size:
            return 0.0
        return float(self.saturated.any(axis=1).mean())


def _empty(kind: str, name: str, note: str) -> LawRun:
    z = np.zeros((0, 3))
    return LawRun(kind, name, np.zeros(0), z, z.astype(bool), z, z, notes=[note])


def _fill(ref: np.ndarray, measured: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(ref), ref, measured)


def _grid(t_s: np.ndarray, rate_hz: float) -> np.ndarray:
    return np.arange(t_s[0], t_s[-1] + 0.5 / rate_hz, 1.0 / rate_hz)


def _mask_breaks(t_grid: np.ndarray, t_samples: np.ndarray, breaks_s: Sequence[float], values: np.ndarray) -> None:
    """NaN the interpolated points between the last sample before a discontinuity and it."""
    for b in breaks_s:
        j = int(np.searchsorted(t_samples, b, side="left"))
        if 0 < j < t_samples.size:
            values[(t_grid > t_samples[j - 1]) & (t_grid < t_samples[j])] = np.nan


def run_position_law(name: str, law: Any, flight: FlightData, *, max_gap_s: float = 0.5,
                     max_setpoint_age_s: float = 1.0, rate_hz: float | None = None) -> LawRun:
    """``rate_hz`` None: one update per logged state sample; else at that rate on linearly
    interpolated states (never across a dropout or an estimator jump)."""
    pos, sp = flight.position, flight.position_setpoint
    if pos is None or len(pos) < 2:
        return _empty("position", name, f"{name}: no logged position/velocity: not replayed")
    if sp is None or len(sp) == 0:
        return _empty("position", name, f"{name}: no logged position setpoint to track: not replayed")
    if rate_hz is None:
        t, states = pos.t_s, pos.values
    else:
        t = _grid(pos.t_s, rate_hz)
        states = pos.interp_at(t, max_gap_s)
        _mask_breaks(t, pos.t_s, flight.discontinuities_s, states)
    held = sp.hold_at(t)
    idx = np.searchsorted(sp.t_s, t, side="right") - 1
    age = np.where(idx >= 0, t - sp.t_s[np.clip(idx, 0, None)], np.inf)
    have_ref = (age <= max_setpoint_age_s) & np.isfinite(held[:, :3]).any(axis=1) & flight.armed_at(t)
    have_ref &= np.isfinite(states[:, :6]).all(axis=1)
    meas_p, meas_v = states[:, :3], states[:, 3:6]
    ref_p = _fill(held[:, 0:3], meas_p)
    ref_v = _fill(held[:, 3:6], np.where(np.isfinite(held[:, 0:3]), 0.0, meas_v))
    ref_a = np.nan_to_num(held[:, 6:9], nan=0.0)
    yaw = np.nan_to_num(held[:, 9], nan=0.0)
    return _run("position", name, law, t, have_ref, max_gap_s, flight.discontinuities_s,
                lambda k: (TranslationalState(tuple(meas_p[k]), tuple(meas_v[k])),
                           PositionReference(tuple(ref_p[k]), tuple(ref_v[k]), tuple(ref_a[k]), float(yaw[k]))),
                lambda cmd: cmd.acceleration_ned_m_s2)


def _interp_quaternions(att: Any, t: np.ndarray, max_gap_s: float) -> np.ndarray:
    """Normalised linear interpolation of (w, x, y, z), signs aligned first (q and −q agree)."""
    q = att.values.copy()
    for k in range(1, q.shape[0]):
        if np.dot(q[k], q[k - 1]) < 0:
            q[k] = -q[k]
    from uamctl.replay.flight import Signal

    out = Signal("q", att.t_s, q, att.columns).interp_at(t, max_gap_s)
    norm = np.linalg.norm(out, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return out / norm


def run_attitude_law(name: str, law: Any, flight: FlightData, *, max_gap_s: float = 0.25,
                     max_setpoint_age_s: float = 0.5, rate_hz: float | None = None) -> LawRun:
    """``rate_hz`` as in :func:`run_position_law`."""
    att, w, sp = flight.attitude, flight.angular_velocity, flight.attitude_setpoint
    if att is None or w is None or len(att) < 2:
        return _empty("attitude", name, f"{name}: no logged attitude and body rates: not replayed")
    if sp is None or len(sp) == 0:
        return _empty("attitude", name, f"{name}: no logged attitude setpoint to track: not replayed")
    if rate_hz is None:
        t = att.t_s
        q = att.values
        same = len(w) == len(att) and np.array_equal(w.t_s, att.t_s)
        rates = w.values if same else w.interp_at(t, max_gap_s)
    else:
        t = _grid(att.t_s, rate_hz)
        q = _interp_quaternions(att, t, max_gap_s)
        rates = w.interp_at(t, max_gap_s)
    held = sp.hold_at(t)
    idx = np.searchsorted(sp.t_s, t, side="right") - 1
    age = np.where(idx >= 0, t - sp.t_s[np.clip(idx, 0, None)], np.inf)
    ok = (age <= max_setpoint_age_s) & np.isfinite(held).all(axis=1) & np.isfinite(rates).all(axis=1) & np.isfinite(q).all(axis=1)
    ok &= np.linalg.norm(held, axis=1) > 0.5   # an all-zero quaternion is "no setpoint"
    ok &= flight.armed_at(t)
    return _run("attitude", name, law, t, ok, max_gap_s, (),
                lambda k: (AttitudeState(tuple(q[k]), tuple(rates[k])), AttitudeReference(tuple(held[k]))),
                lambda cmd: cmd.angular_acceleration_frd_rad_s2)


def _run(kind: str, name: str, law: Any, t: np.ndarray, ok: np.ndarray, max_gap_s: float,
         breaks_s: Sequence[float], inputs: Callable[[int], tuple[Any, Any]], output: Callable[[Any], Any]) -> LawRun:
    n = t.size
    cmd = np.full((n, 3), np.nan)
    sat = np.zeros((n, 3), dtype=bool)
    err = np.full((n, 3), np.nan)
    sv = np.full((n, 3), np.nan)
    run = LawRun(kind, name, t, cmd, sat, err, sv)
    nominal_dt = float(np.median(np.diff(t))) if n > 1 else 0.01
    law.reset()
    active = False
    first_failure = ""
    brk = np.zeros(n, dtype=bool)
    for b in breaks_s:
        j = int(np.searchsorted(t, b, side="left"))
        if j < n:
            brk[j] = True
    for k in range(n):
        if not ok[k]:
            active = False
            continue
        if not active or brk[k] or t[k] - t[k - 1] > max_gap_s:
            if k:
                law.reset()
                run.resets += 1
            dt = nominal_dt
            active = True
        else:
            dt = t[k] - t[k - 1]
        state, ref = inputs(k)
        try:
            c = law.update(state, ref, dt)
            u = output(c)
            st = law.status()
        except (ValueError, ArithmeticError, TypeError) as exc:
            run.failures += 1
            first_failure = first_failure or f"{type(exc).__name__}: {exc}"
            law.reset()
            active = False
            continue
        if not all(math.isfinite(x) for x in u):
            run.failures += 1
            first_failure = first_failure or "non-finite command"
            law.reset()
            active = False
            continue
        cmd[k] = u
        sat[k] = getattr(c, "saturated", (False, False, False))
        err[k] = st.error
        sv[k] = st.sliding_variable
    ran = int(np.isfinite(cmd[:, 0]).sum())
    if ran == 0:
        run.notes.append(f"{name}: no sample had both a state and a reference: nothing replayed")
    if run.failures:
        run.notes.append(f"{name}: failed on {run.failures} sample(s) (first: {first_failure}); NaN there, law reset")
    return run
