"""Replay a log: load it, extract the flight, run laws open-loop, compute metrics, plot.

``load_flight(path)`` recognises a ULog by its magic and anything else as a tlog; every problem
with the file becomes a :class:`ReplayError` with a message for the user (never a traceback),
and every problem *in* the data becomes a note in the result with the most useful result the
data allow (see :mod:`uamctl.replay.flight`).
"""

from __future__ import annotations

import functools
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uamctl.replay.flight import FlightData, Signal
from uamctl.replay.metrics import attitude_error, axis_metrics, effort
from uamctl.replay.open_loop import LawRun, run_attitude_law, run_position_law

GAP_POSITION_S = 0.5
GAP_ATTITUDE_S = 0.25


class ReplayError(ValueError):
    """The log cannot be replayed at all (unreadable, not a log, no usable data)."""


@dataclass(frozen=True, slots=True)
class LawSpec:
    kind: str                       # "position" | "attitude"
    name: str
    factory: Callable[[], Any]      # a fresh law object


def resolve_laws(names: Sequence[str]) -> list[LawSpec]:
    """``gftsmc``, ``iohtc``, ``pid`` (both kinds), or ``position:NAME`` / ``attitude:NAME``."""
    from uamctl.config.schema import ConfigError
    from uamctl.control.registry import (
        ATTITUDE_LAWS,
        POSITION_LAWS,
        make_attitude_law,
        make_position_law,
    )

    specs: list[LawSpec] = []
    for raw in names:
        kind, _, name = raw.rpartition(":")
        kinds = [kind] if kind else [k for k, table in (("position", POSITION_LAWS), ("attitude", ATTITUDE_LAWS)) if name in table]
        if not kinds or any(k not in ("position", "attitude") for k in kinds):
            raise ConfigError(f"unknown law {raw!r}: position laws {', '.join(POSITION_LAWS)}; attitude laws "
                              f"{', '.join(ATTITUDE_LAWS)} (prefix with position: or attitude: when a name is both)")
        for k in kinds:
            table, make = (POSITION_LAWS, make_position_law) if k == "position" else (ATTITUDE_LAWS, make_attitude_law)
            if name not in table:
                raise ConfigError(f"unknown {k} law {name!r} (known: {', '.join(table)})")
            specs.append(LawSpec(k, name, functools.partial(make, name)))
    return specs


def load_flight(path: str | os.PathLike[str]) -> FlightData:
    from uamctl.logs.tlog import read_tlog
    from uamctl.logs.ulog_reader import ULogFormatError, read_ulog
    from uamctl.replay.extract_tlog import from_tlog
    from uamctl.replay.extract_ulog import from_ulog

    p = os.fspath(path)
    try:
        with open(p, "rb") as fh:
            head = fh.read(7)
    except OSError as exc:
        raise ReplayError(f"{p}: cannot read: {exc.strerror}") from None
    if not head:
        raise ReplayError(f"{p}: empty file")
    if head[:7] == b"ULog\x01\x12\x35"[: len(head)] and len(head) == 7:
        try:
            return from_ulog(read_ulog(p))
        except ULogFormatError as exc:
            raise ReplayError(str(exc)) from None
    try:
        return from_tlog(read_tlog(p))
    except ValueError as exc:
        raise ReplayError(f"{p}: neither a ULog nor a MAVLink tlog ({exc})") from None


@dataclass
class ReplayResult:
    flight: FlightData
    position_error: Signal | None = None        # measured − setpoint, NED (m)
    attitude_error: Signal | None = None        # rotation vector body → desired (rad)
    measured_acceleration: Signal | None = None
    measured_angular_acceleration: Signal | None = None
    tracking: dict[str, Any] = field(default_factory=dict)
    vehicle_effort: dict[str, Any] = field(default_factory=dict)
    laws: list[LawRun] = field(default_factory=list)
    law_summaries: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        f = self.flight
        return _clean({
            "log": f.path, "source": f.source, "autopilot": f.autopilot, "vehicle_type": f.vehicle_type,
            "duration_s": f.duration_s, "time_origin_us": f.time_origin_us, "time_origin_is_unix": f.time_origin_is_unix,
            "samples": {name: (len(s) if s is not None else 0) for name, s in (
                ("position", f.position), ("attitude", f.attitude), ("angular_velocity", f.angular_velocity),
                ("position_setpoint", f.position_setpoint), ("attitude_setpoint", f.attitude_setpoint))},
            "modes": [{"start_s": m.start_s, "end_s": m.end_s, "mode": m.name, "armed": m.armed} for m in f.modes],
            "dropouts": [{"signal": g.signal, "start_s": g.start_s, "duration_s": g.duration_s} for g in f.gaps],
            "tracking": self.tracking, "vehicle_effort": self.vehicle_effort,
            "laws": self.law_summaries, "notes": f.notes + self.notes,
        })


def _clean(x: Any) -> Any:
    """JSON-safe: non-finite floats become None (JSON has no NaN)."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    return x


def _derivative(sig: Signal, cols: slice, max_gap_s: float, name: str, breaks_s: Sequence[float] = ()) -> Signal | None:
    if sig is None or len(sig) < 3:
        return None
    v = sig.values[:, cols]
    d = np.full_like(v, np.nan)
    from uamctl.replay.metrics import stretches

    for part in stretches(sig.t_s, np.isfinite(v).all(axis=1), max_gap_s, breaks_s):
        if part.size >= 3:
            for j in range(v.shape[1]):
                d[part, j] = np.gradient(v[part, j], sig.t_s[part])
    return Signal(name, sig.t_s, d, tuple(f"d{c}" for c in sig.columns[cols]))


def _per_axis(t: np.ndarray, e: np.ndarray, axes: Sequence[str], gap: float, breaks_s: Sequence[float] = ()) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for j, a in enumerate(axes):
        am = axis_metrics(t, e[:, j], gap, breaks_s)
        out[a] = am.as_dict() if am else None
    return out


def _gap(sig: Signal | None, base_s: float) -> float:
    """Dropout threshold for a signal: ``base_s`` or 3 sample periods if it is logged slowly."""
    if sig is None or len(sig) < 3:
        return base_s
    return max(base_s, 3.0 * float(np.median(np.diff(sig.t_s))))


def replay(flight: FlightData, laws: Sequence[LawSpec] = (), *, law_rate_hz: float | None = None) -> ReplayResult:
    """Metrics of the logged flight and the laws open loop (``law_rate_hz``: see open_loop)."""
    r = ReplayResult(flight)
    f = flight
    gap_p = _gap(f.position, GAP_POSITION_S)
    gap_a = _gap(f.attitude, GAP_ATTITUDE_S)
    brk = f.discontinuities_s
    # --- tracking of the flown flight -------------------------------------------------------
    if f.position is not None and f.position_setpoint is not None and len(f.position):
        sp = f.position_setpoint.hold_at(f.position.t_s)
        e = f.position.values[:, :3] - sp[:, :3]
        e[~f.armed_at(f.position.t_s)] = np.nan
        r.position_error = Signal("position_error", f.position.t_s, e, ("ex", "ey", "ez"))
        r.tracking["position_m"] = _per_axis(f.position.t_s, e, ("x", "y", "z"), gap_p, brk)
        norm = np.linalg.norm(e, axis=1)
        am = axis_metrics(f.position.t_s, norm, gap_p, brk)
        r.tracking["position_m"]["norm"] = am.as_dict() if am else None
        r.tracking["position_rms_by_mode_m"] = _by_mode(f, f.position.t_s, norm)
    if f.attitude is not None and f.attitude_setpoint is not None and len(f.attitude):
        sp = f.attitude_setpoint.hold_at(f.attitude.t_s)
        e = attitude_error(f.attitude.values, sp)
        e[~f.armed_at(f.attitude.t_s)] = np.nan
        r.attitude_error = Signal("attitude_error", f.attitude.t_s, e, ("roll", "pitch", "yaw"))
        r.tracking["attitude_rad"] = _per_axis(f.attitude.t_s, e, ("roll", "pitch", "yaw"), gap_a)
        ang = np.linalg.norm(e, axis=1)
        am = axis_metrics(f.attitude.t_s, ang, gap_a)
        r.tracking["attitude_rad"]["angle"] = am.as_dict() if am else None
        r.tracking["attitude_rms_by_mode_rad"] = _by_mode(f, f.attitude.t_s, ang)
    if f.position is not None and len(f.position):
        disarmed = ~f.armed_at(f.position.t_s)
        if disarmed.any():
            r.notes.append(f"{100 * disarmed.mean():.0f} % of the position samples were logged disarmed: "
                           "left out of tracking metrics and law replay")
    # --- what the vehicle did ---------------------------------------------------------------------
    if f.acceleration is not None:
        r.measured_acceleration = f.acceleration
    elif f.position is not None:
        r.measured_acceleration = _derivative(f.position, slice(3, 6), gap_p, "acceleration (differentiated velocity)", brk)
        if r.measured_acceleration is not None:
            r.notes.append("measured acceleration not logged: differentiated from the logged velocity")
    if f.angular_acceleration is not None:
        r.measured_angular_acceleration = f.angular_acceleration
    elif f.angular_velocity is not None:
        r.measured_angular_acceleration = _derivative(f.angular_velocity, slice(0, 3), gap_a,
                                                      "angular acceleration (differentiated rates)")
    for key, sig, base in (("autopilot_acceleration_cmd_ned_m_s2", f.autopilot_acceleration_cmd, GAP_POSITION_S),
                           ("rate_setpoint_frd_rad_s", f.rate_setpoint, GAP_ATTITUDE_S),
                           ("thrust_setpoint_norm", f.thrust_setpoint, GAP_ATTITUDE_S)):
        if sig is not None and len(sig):
            r.vehicle_effort[key] = effort(sig.t_s, sig.values, _gap(sig, base))
    # --- laws, open loop ---------------------------------------------------------------------
    for spec in laws:
        law = spec.factory()
        if spec.kind == "position":
            run = run_position_law(spec.name, law, f, max_gap_s=gap_p, max_setpoint_age_s=max(1.0, gap_p),
                                   rate_hz=law_rate_hz)
            measured, gap = r.measured_acceleration, gap_p
            other = f.autopilot_acceleration_cmd
        else:
            run = run_attitude_law(spec.name, law, f, max_gap_s=gap_a, max_setpoint_age_s=max(0.5, gap_a),
                                   rate_hz=law_rate_hz)
            measured, gap, other = r.measured_angular_acceleration, gap_a, None
        if law_rate_hz is not None and run.t_s.size:
            run.notes.append(f"{spec.name}: run at {law_rate_hz:g} Hz on linearly interpolated logged states")
        r.laws.append(run)
        r.law_summaries.append(_law_summary(run, measured, other, gap))
    return r


def _by_mode(f: FlightData, t: np.ndarray, err: np.ndarray) -> dict[str, float | None]:
    out: dict[str, list[float]] = {}
    for seg in f.modes:
        sel = (t >= seg.start_s) & (t < seg.end_s) & np.isfinite(err)
        if sel.any():
            out.setdefault(seg.name, []).extend(err[sel].tolist())
    return {k: float(np.sqrt(np.mean(np.square(v)))) for k, v in out.items()}


def _law_summary(run: LawRun, measured: Signal | None, other: Signal | None, gap: float) -> dict[str, Any]:
    unit = "m/s^2 (NED acceleration)" if run.kind == "position" else "rad/s^2 (body angular acceleration)"
    ran = np.isfinite(run.command).all(axis=1) if run.command.size else np.zeros(0, bool)
    s: dict[str, Any] = {"law": run.name, "kind": run.kind, "command_unit": unit, "samples": int(ran.sum()),
                         "resets": run.resets, "failures": run.failures,
                         "saturation_fraction": run.saturation_fraction if ran.any() else None, "notes": run.notes}
    if ran.sum() >= 2:
        s["effort"] = effort(run.t_s, run.command, gap)
        for label, sig in (("vs_measured", measured), ("vs_autopilot_command", other)):
            if sig is None or len(sig) < 2:
                continue
            ref = sig.interp_at(run.t_s, gap) if not np.array_equal(sig.t_s, run.t_s) else sig.values[:, :3]
            d = run.command - ref[:, :3]
            ok = np.isfinite(d).all(axis=1)
            if ok.sum():
                s[f"rms_difference_{label}"] = [float(x) for x in np.sqrt(np.mean(d[ok] ** 2, axis=0))]
    return s


def write_json(result: ReplayResult, path: str | os.PathLike[str]) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(result.to_dict(), fh, indent=2, allow_nan=False)
        fh.write("\n")
