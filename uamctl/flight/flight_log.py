"""The flight recorder: one ULog (uamctl's topics and PX4's) and one .tlog per flight.

``uamctl fly``, ``uamctl demo``, ``replay --sitl`` and the studies' flight level record through
:class:`FlightRecorder`, so every log uamctl writes is the same kind of log. It is the flight
core's :class:`~uamctl.flight.core.RecordSink` (cycles, events, frames) and takes the other
records at their own rates (:class:`~uamctl.flight.core.FlightRecordHooks`): PX4's telemetry as
it arrives, PX4's state on every change, the link statistics once a second, every loop cycle's
timing, every arm cycle. uamctl's topics keep every sample; the PX4-named ones are written at
PX4's own logger intervals (:data:`uamctl.logs.px4_topics.LOGGER_INTERVAL_US`), as a PX4 log has them.

Each record is packed on the caller's (control) thread, straight into the ULog recorder's
preallocated byte ring (:class:`_Encoder`: one precompiled struct per topic of
:mod:`uamctl.logs.topics` and :mod:`uamctl.logs.px4_topics`, fields passed flat); the writer
thread only writes the ring's bytes to the file (:mod:`uamctl.logs.recorder`), so it never holds
the interpreter lock while the control thread waits for it. A full ring drops records, counted
and reported (a ULog dropout, :meth:`FlightRecorder.summary`). ``benchmarks/log_record.py``
measures what the control thread pays.

The log's clock is the companion's monotonic clock minus its value at the recorder's start
(info ``uam_clock_origin_s``); ``uam_link_stats.timesync_offset_s`` is PX4's boot clock minus
this log's clock, so PX4's time of a log sample is ``t_log + timesync_offset_s``.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uamctl.constants import G0_M_S2
from uamctl.control.types import LawStatus, PositionReference, Vec3
from uamctl.estimation.fusion import FusedState
from uamctl.flight.core import RecordSink
from uamctl.flight.manager import State
from uamctl.flight.types import (
    ArmRecord,
    CycleRecord,
    FrameDirection,
    RateSetpoint,
    SentSetpoint,
    SetpointKind,
    VehicleView,
)
from uamctl.link.telemetry import (
    AttitudeSample,
    BatterySample,
    ImuSample,
    PositionSample,
    RcSample,
    SystemStatus,
)
from uamctl.logs import px4_topics as P
from uamctl.logs import topics as T
from uamctl.logs.recorder import RecorderConfig, RecorderStats, TlogRecorder, ULogRecorder
from uamctl.logs.topic_schema import TopicSchema
from uamctl.logs.ulog_writer import ULogEncoder
from uamctl.mavlink import px4_modes
from uamctl.mavlink.framing import FrameSplitter, frame_length

_NAN3 = (math.nan, math.nan, math.nan)
NAV_STATE_UNKNOWN = 255
APP_STATES: tuple[str, ...] = tuple(s.value for s in State)
FLIGHT_TOPICS: tuple[TopicSchema, ...] = T.UAMCTL_TOPICS + P.PX4_TOPICS
MAV_STATE_CRITICAL = 5
MAV_LANDED_STATE_ON_GROUND, MAV_LANDED_STATE_LANDING = 1, 4

# Tags of the logged messages (ULog 'C'): what kind of decision or news a message is.
TAG_GENERAL, TAG_STATE, TAG_SAFETY, TAG_PX4, TAG_LINK, TAG_ARM, TAG_PREFLIGHT, TAG_RESULT = range(8)
TAG_NAMES = ("general", "state_machine", "safety", "px4", "link", "arm", "preflight", "result")
_SAFETY_WORDS = ("failsafe", "geofence", "fence", "tilt", "violation", "refused", "not finite", "crash", "tip-over",
                 "hold", "stop", "land", "takeover", "took over", "has control", "denied", "outcome")
_SAFETY_TRIGGERS = ("failsafe", "stale", "degraded", "violation", "geofence", "not finite", "crash", "vehicle_failure",
                    "stop", "pilot", "takeover", "lost")
_WARNING_WORDS = ("refused", "failsafe", "lost", "error", "denied", "fault", "not confirmed", "failed", "late",
                  "degraded", "skipped", "warn", "violation", "not finite", "crash")


def classify(text: str) -> tuple[int, str]:
    """(tag, level) of a flight message, from what it says (one table for every producer)."""
    low = text.lower()
    level = "WARNING" if any(w in low for w in _WARNING_WORDS) else "INFO"
    if low.startswith("flight: →"):   # a transition; one made by a safety rule is a safety decision
        return (TAG_SAFETY if any(w in low for w in _SAFETY_TRIGGERS) else TAG_STATE), level
    if low.startswith(("px4 says", "px4:", "connected to px4", "px4 heartbeat", "px4 refused")):
        return TAG_PX4, level
    if low.startswith("preflight"):
        return TAG_PREFLIGHT, level
    if low.startswith("result:"):
        return TAG_RESULT, "INFO" if "succeeded" in low else "ERROR"
    if low.startswith(("arm", "servo", "gripper")):
        return TAG_ARM, level
    if low.startswith(("stream", "link")):
        return TAG_LINK, level
    if any(w in low for w in _SAFETY_WORDS):
        return TAG_SAFETY, level
    return TAG_GENERAL, level


def config_parameters(config: object, prefix: str = "") -> dict[str, int | float]:
    """A declared config (nested frozen dataclasses) as ULog parameters: numeric leaves only,
    dotted names (``control.rate_hz``), bools as 0/1, tuples as ``name[i]``. Strings and other
    leaves are in the ``uamctl_config`` text (info-multiple) instead."""
    out: dict[str, int | float] = {}
    if not dataclasses.is_dataclass(config):
        return out
    for f in dataclasses.fields(config):
        v = getattr(config, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(v):
            out.update(config_parameters(v, key + "."))
        elif isinstance(v, bool):
            out[key] = int(v)
        elif isinstance(v, int) and -(2**31) <= v < 2**31:
            out[key] = v
        elif isinstance(v, float) and math.isfinite(v):
            out[key] = v
        elif isinstance(v, tuple) and all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            for i, x in enumerate(v):
                out[f"{key}[{i}]"] = float(x) if isinstance(x, float) else int(x)
    return out


def config_text(config: object) -> str:
    """Every leaf of a declared config as ``dotted.key = value`` lines (strings included)."""
    lines: list[str] = []

    def walk(obj: object, prefix: str) -> None:
        for f in dataclasses.fields(obj):  # type: ignore[arg-type]
            v = getattr(obj, f.name)
            if dataclasses.is_dataclass(v) and not isinstance(v, type):
                walk(v, f"{prefix}{f.name}.")
            else:
                lines.append(f"{prefix}{f.name} = {v!r}")

    if dataclasses.is_dataclass(config) and not isinstance(config, type):
        walk(config, "")
    return "\n".join(lines)


@dataclass(frozen=True, slots=True)
class LinkSnapshot:
    """The link's counters at one moment (the client's, since start), for ``uam_link_stats``."""

    time_s: float
    messages_in: int
    messages_out: int
    bad_frames: int
    lost_messages: int
    bytes_in: int
    refused: int
    heartbeat_age_s: float
    state_age_s: float
    timesync_offset_s: float   # PX4 clock − the companion's monotonic clock (NaN before a reply)
    timesync_rtt_s: float
    timesync_replies: int
    setpoints_sent: int
    streams: tuple[tuple[int, int, float], ...]   # (msg id, messages received since start, rate asked for)


def _quat_rotate(q: Sequence[float], v: Sequence[float]) -> tuple[float, float, float]:
    """Rotate body vector ``v`` into NED by ``q`` (w, x, y, z)."""
    w, x, y, z = q
    vx, vy, vz = v
    # v + 2w(u×v) + 2u×(u×v), u = (x, y, z)
    cx, cy, cz = y * vz - z * vy, z * vx - x * vz, x * vy - y * vx
    ccx, ccy, ccz = y * cz - z * cy, z * cx - x * cz, x * cy - y * cx
    return (vx + 2 * (w * cx + ccx), vy + 2 * (w * cy + ccy), vz + 2 * (w * cz + ccz))


def _euler(q: Sequence[float]) -> tuple[float, float, float]:
    w, x, y, z = q
    return (math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
            math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x)))),
            math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


def _finite(seq: Iterable[Any]) -> bool:
    return all(math.isfinite(v) for v in seq)


def _fit(values: Sequence[Any], n: int, fill: Any) -> tuple[Any, ...]:
    vals = tuple(values)[:n]
    return vals + (fill,) * (n - len(vals))


class _Encoder:
    """Records → ULog data messages, packed straight into the recorder's ring by the caller (the
    control thread: a precompiled struct per topic, fields passed flat, nothing built per record
    but the call's arguments). The PX4-named topics derived from a record (heading, acceleration,
    Euler angles, the NED thrust vector) are computed only when PX4's logger interval says the
    topic is due."""

    def __init__(self, rec: ULogRecorder, t0_s: float, app_states: list[str]) -> None:
        self.t0_s = t0_s
        self.app_states = app_states
        self._packers = {name: rec.packer(name) for name in rec.encoder.topics}
        pk = self._packers
        self._est, self._ref = pk[T.ESTIMATED_STATE.name].put, pk[T.REFERENCE.name].put
        self._pos_law, self._att_law = pk[T.POSITION_LAW.name].put, pk[T.ATTITUDE_LAW.name].put
        self._cmd, self._loop = pk[T.COMMAND.name].put, pk[T.LOOP_TIMING.name].put
        self._traj, self._lps = pk[P.TRAJECTORY_SETPOINT.name].put, pk[P.VEHICLE_LOCAL_POSITION_SETPOINT.name].put
        self._att_sp, self._rates_sp = pk[P.VEHICLE_ATTITUDE_SETPOINT.name].put, pk[P.VEHICLE_RATES_SETPOINT.name].put
        self._vlp, self._vatt = pk[P.VEHICLE_LOCAL_POSITION.name].put, pk[P.VEHICLE_ATTITUDE.name].put
        self._vangvel = pk[P.VEHICLE_ANGULAR_VELOCITY.name].put
        self._law_schemas = {T.POSITION_LAW.name: T.POSITION_LAW, T.ATTITUDE_LAW.name: T.ATTITUDE_LAW}
        # the usual law cycle's five uamctl topics in one pack (estimate, reference, both laws, command)
        block = rec.block((T.ESTIMATED_STATE.name, T.REFERENCE.name, T.POSITION_LAW.name, T.ATTITUDE_LAW.name,
                           T.COMMAND.name))
        self._block = block.put
        self._h_est, self._h_ref, self._h_pos, self._h_att, self._h_cmd = block.headers
        self.q: tuple[float, float, float, float] | None = None      # newest attitude (for heading, accel)
        self.specific_force_frd: tuple[float, float, float] | None = None
        self.discharged_mah = math.nan
        self.battery_remaining = math.nan
        self.view: VehicleView | None = None
        self.armed_time_us = 0
        self.takeoff_time_us = 0
        self.nav_state_timestamp_us = 0
        self._last_nav = -1
        self._last_streams: dict[int, tuple[float, int]] = {}
        # PX4's logger intervals: the next time each PX4-named topic is due (µs on the log's clock)
        self._interval = dict(P.LOGGER_INTERVAL_US)
        self._next_us: dict[str, int] = dict.fromkeys(self._interval, 0)
        self.telemetry: dict[type, Callable[[Any], None]] = {
            PositionSample: self.position, AttitudeSample: self.attitude, ImuSample: self.imu,
            SystemStatus: self.battery, BatterySample: self.consumed, RcSample: self.rc,
        }

    @property
    def written(self) -> dict[str, int]:
        return {name: p.written for name, p in self._packers.items()}

    def us(self, t_s: float) -> int:
        """µs on the log's clock; never 0 (a ULog timestamp 0 means "invalid" to PX4's tools)."""
        return max(1, round((t_s - self.t0_s) * 1e6)) if math.isfinite(t_s) else 1

    def _due(self, name: str, t_us: int) -> bool:
        """A PX4-named topic is written at PX4's logger interval (the data is in uamctl's own
        topic at every sample)."""
        if t_us < self._next_us[name]:
            return False
        self._next_us[name] = t_us + self._interval[name]
        return True

    # ---- control cycle ------------------------------------------------------------------------
    def cycle(self, r: CycleRecord) -> None:
        t = self.us(r.time_s)
        age = r.position_age_s
        pos_us = self.us(r.time_s - age) if math.isfinite(age) else t
        ref, laws, s = r.reference, r.laws, r.sent
        if (ref is not None and s is not None and laws is not None and type(laws[0]) is LawStatus
                and type(laws[1]) is LawStatus):
            self._law_cycle(r, t, pos_us, ref, laws[0], laws[1], s)
            return
        self._est(t, *r.position_ned_m, *r.velocity_ned_m_s, *r.acceleration_ned_m_s2, *r.q_wxyz,
                  *r.angular_velocity_frd_rad_s, pos_us, age, r.attitude_age_s, r.position_valid, r.attitude_valid)
        ref = r.reference
        if ref is not None:
            p, v, a = ref.position_ned_m, ref.velocity_ned_m_s, ref.acceleration_ned_m_s2
            yaw, yaw_rate = ref.yaw_rad, ref.yaw_rate_rad_s
            self._ref(t, *p, *v, *a, yaw, yaw_rate)
            if self._due(P.TRAJECTORY_SETPOINT.name, t):
                self._traj(t, *p, *v, *a, math.nan, math.nan, math.nan, yaw, yaw_rate)
            if self._due(P.VEHICLE_LOCAL_POSITION_SETPOINT.name, t):
                thrust = _NAN3
                s = r.sent
                if s is not None and s.kind is not SetpointKind.POSITION and _finite(s.q_wxyz):
                    thrust = _quat_rotate(s.q_wxyz, (0.0, 0.0, -s.thrust_norm))
                self._lps(t, p[0], p[1], p[2], v[0], v[1], v[2], *a, *thrust, yaw, yaw_rate)
        laws = r.laws
        if laws is not None:
            if laws[0] is not None:
                self._law(self._pos_law, T.POSITION_LAW.name, t, laws[0])
            if laws[1] is not None:
                self._law(self._att_law, T.ATTITUDE_LAW.name, t, laws[1])
        s = r.sent
        if s is not None:
            self.command(t, s)

    def _law_cycle(self, r: CycleRecord, t: int, pos_us: int, ref: PositionReference, a: LawStatus, b: LawStatus,
                   s: SentSetpoint) -> None:
        """A cycle in which both laws ran and a setpoint went out (the flight's usual cycle): its
        five uamctl records in one pack, then the PX4-named topics that are due."""
        p, v, acc = ref.position_ned_m, ref.velocity_ned_m_s, ref.acceleration_ned_m_s2
        yaw, yaw_rate = ref.yaw_rad, ref.yaw_rate_rad_s
        self._block(
            *self._h_est, t, *r.position_ned_m, *r.velocity_ned_m_s, *r.acceleration_ned_m_s2, *r.q_wxyz,
            *r.angular_velocity_frd_rad_s, pos_us, r.position_age_s, r.attitude_age_s, r.position_valid,
            r.attitude_valid,
            *self._h_ref, t, *p, *v, *acc, yaw, yaw_rate,
            *self._h_pos, t, *a.error, *a.error_rate, *a.sliding_variable, *a.integral, *a.adaptive_gain, *a.output,
            *a.saturated, *a.terminal_bounded, a.saturated_steps, a.updates,
            *self._h_att, t, *b.error, *b.error_rate, *b.sliding_variable, *b.integral, *b.adaptive_gain, *b.output,
            *b.saturated, *b.terminal_bounded, b.saturated_steps, b.updates,
            *self._h_cmd, t, *s.q_wxyz, *s.body_rate_frd_rad_s, s.thrust_norm, s.type_mask, _KIND_CODE[s.kind],
            s.message_id, *s.position_ned_m, *s.velocity_ned_m_s, s.yaw_rad, s.yaw_rate_rad_s, s.saturated,
            s.replaced_nonfinite)
        if self._due(P.TRAJECTORY_SETPOINT.name, t):
            self._traj(t, *p, *v, *acc, math.nan, math.nan, math.nan, yaw, yaw_rate)
        if self._due(P.VEHICLE_LOCAL_POSITION_SETPOINT.name, t):
            thrust = _NAN3
            if s.kind is not SetpointKind.POSITION and _finite(s.q_wxyz):
                thrust = _quat_rotate(s.q_wxyz, (0.0, 0.0, -s.thrust_norm))
            self._lps(t, p[0], p[1], p[2], v[0], v[1], v[2], *acc, *thrust, yaw, yaw_rate)
        if s.kind is not SetpointKind.POSITION:
            self._px4_setpoints(t, s)

    def _law(self, put: Callable[..., bool], name: str, t: int, s: Any) -> None:
        if type(s) is LawStatus:   # the laws' common status: its fields in the schema's order
            put(t, *s.error, *s.error_rate, *s.sliding_variable, *s.integral, *s.adaptive_gain, *s.output,
                *s.saturated, *s.terminal_bounded, s.saturated_steps, s.updates)
        else:                      # any other object with those attributes
            put(*self._law_schemas[name].flatten_object(t, s))

    def command(self, t: int, s: SentSetpoint) -> None:
        kind = s.kind
        thrust = s.thrust_norm
        self._cmd(t, *s.q_wxyz, *s.body_rate_frd_rad_s, thrust, s.type_mask, _KIND_CODE[kind], s.message_id,
                  *s.position_ned_m, *s.velocity_ned_m_s, s.yaw_rad, s.yaw_rate_rad_s, s.saturated,
                  s.replaced_nonfinite)
        if kind is not SetpointKind.POSITION:
            self._px4_setpoints(t, s)

    def _px4_setpoints(self, t: int, s: SentSetpoint) -> None:
        """vehicle_attitude_setpoint and vehicle_rates_setpoint of an attitude or rates setpoint, when due."""
        kind = s.kind
        thrust = s.thrust_norm
        if _finite(s.q_wxyz) and self._due(P.VEHICLE_ATTITUDE_SETPOINT.name, t):
            roll, pitch, yaw = _euler(s.q_wxyz)
            yaw_ff = s.yaw_rate_rad_s if math.isfinite(s.yaw_rate_rad_s) else 0.0
            self._att_sp(t, roll, pitch, yaw, yaw_ff, *s.q_wxyz, 0.0, 0.0, -thrust, False)
        if kind is SetpointKind.RATES and self._due(P.VEHICLE_RATES_SETPOINT.name, t):
            w = s.body_rate_frd_rad_s
            self._rates_sp(t, w[0], w[1], w[2], 0.0, 0.0, -thrust, False)

    def loop(self, now_s: float, dt_s: float, compute_s: float, jitter_s: float, overruns: int, cycle: int) -> None:
        self._loop(self.us(now_s), dt_s, compute_s, jitter_s, overruns, cycle)

    # ---- PX4's telemetry as it arrived ---------------------------------------------------------
    def position(self, s: PositionSample) -> None:
        t = self.us(s.received_s)
        if not self._due(P.VEHICLE_LOCAL_POSITION.name, t):
            return
        p, v = s.position_ned_m, s.velocity_ned_m_s
        ax = ay = az = math.nan
        if self.q is not None and self.specific_force_frd is not None:
            ax, ay, az = _quat_rotate(self.q, self.specific_force_frd)
            az += G0_M_S2
        heading = _euler(self.q)[2] if self.q is not None else math.nan
        ok = _finite(p) and _finite(v)
        self._vlp(t, self.us(s.sample_time_s), float(p[0]), float(p[1]), float(p[2]), float(v[0]), float(v[1]),
                  float(v[2]), ax, ay, az, heading, ok, ok, ok, ok)

    def attitude(self, s: AttitudeSample) -> None:
        q = s.q_wxyz
        self.q = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
        t = self.us(s.received_s)
        att_due = self._due(P.VEHICLE_ATTITUDE.name, t)
        rate_due = self._due(P.VEHICLE_ANGULAR_VELOCITY.name, t)
        if not (att_due or rate_due):
            return
        ts = self.us(s.sample_time_s)
        if att_due:
            self._vatt(t, ts, *self.q)
        if rate_due:
            w = s.angular_velocity_frd_rad_s
            self._vangvel(t, ts, float(w[0]), float(w[1]), float(w[2]))

    def imu(self, s: ImuSample) -> None:
        a = s.accel_frd_m_s2
        self.specific_force_frd = (float(a[0]), float(a[1]), float(a[2]))

    def consumed(self, s: BatterySample) -> None:
        self.discharged_mah = s.consumed_mah

    def battery(self, s: SystemStatus) -> None:
        v = s.battery_voltage_v
        t = self.us(s.received_s)
        if not self._due(P.BATTERY_STATUS.name, t):
            return
        self._packers[P.BATTERY_STATUS.name].put(t, v, s.battery_current_a, self.discharged_mah, s.battery_remaining,
                                                 math.isfinite(v))

    def rc(self, s: RcSample) -> None:
        t = self.us(s.received_s)
        ch = s.channels_us

        def norm(i: int, unipolar: bool = False) -> float:
            if i >= len(ch) or not 800 <= ch[i] <= 2200:
                return math.nan
            x = (ch[i] - 1500) / 500.0
            return (x + 1.0) / 2.0 if unipolar else max(-1.0, min(1.0, x))

        self._packers[P.INPUT_RC.name].put(t, s.rssi, *_fit([int(c) for c in ch], 18, 0), len(ch))
        self._packers[P.MANUAL_CONTROL_SETPOINT.name].put(t, norm(0), norm(1), norm(3), norm(2, True) * 2 - 1,
                                                          norm(4), norm(5), len(ch) >= 4)

    # ---- PX4's state, the app's state ---------------------------------------------------------
    def _app_index(self, state: str) -> int:
        if state not in self.app_states:
            if len(self.app_states) >= 254:
                return 254
            self.app_states.append(state)
        return self.app_states.index(state)

    def vehicle(self, v: VehicleView) -> None:
        prev = self.view
        self.view = v
        t = self.us(v.time_s)
        if v.armed and (prev is None or not prev.armed):
            self.armed_time_us = t
        if not v.armed:
            self.armed_time_us = self.takeoff_time_us = 0
        if v.armed and v.landed_state == 2 and self.takeoff_time_us == 0:   # MAV_LANDED_STATE_IN_AIR
            self.takeoff_time_us = t
        nav = self._nav_state(v)
        if nav != self._last_nav:
            self._last_nav = nav
            self.nav_state_timestamp_us = t
        arming = (P.ARMING_STATE_ARMED if v.armed else P.ARMING_STATE_DISARMED) if v.connected else 0
        px4_failsafe = v.system_status == MAV_STATE_CRITICAL
        app_failsafe = v.app_state in (State.FAILSAFE_HOLD.value, State.PX4_FAILSAFE.value)
        self._packers[T.MODE.name].put(t, nav, arming, self._app_index(v.app_state), px4_failsafe or app_failsafe,
                                       v.custom_mode & 0xFFFFFFFF, v.system_status & 0xFF, v.landed_state & 0xFF)
        self.vehicle_status(t)
        if prev is None or prev.landed_state != v.landed_state:
            self._packers[P.VEHICLE_LAND_DETECTED.name].put(
                t, v.landed_state in (MAV_LANDED_STATE_ON_GROUND, MAV_LANDED_STATE_LANDING),
                v.landed_state == MAV_LANDED_STATE_ON_GROUND)

    @staticmethod
    def _nav_state(v: VehicleView) -> int:
        if not v.connected:
            return NAV_STATE_UNKNOWN
        try:
            return int(px4_modes.nav_state_of_custom_mode(v.custom_mode))
        except ValueError:
            return NAV_STATE_UNKNOWN

    def vehicle_status(self, t: int) -> None:
        v = self.view
        assert v is not None
        arming = (P.ARMING_STATE_ARMED if v.armed else P.ARMING_STATE_DISARMED) if v.connected else 0
        failsafe = v.system_status == MAV_STATE_CRITICAL
        self._packers[P.VEHICLE_STATUS.name].put(
            t, self.armed_time_us, self.takeoff_time_us, self.nav_state_timestamp_us, arming, self._nav_state(v),
            P.VEHICLE_TYPE_ROTARY_WING, failsafe, False, False, False, False, P.MAV_TYPE_QUADROTOR,
            v.sysid & 0xFF, v.compid & 0xFF, v.prearm_ok)

    # ---- link, once a second ---------------------------------------------------------------
    def link(self, s: LinkSnapshot) -> None:
        t = self.us(s.time_s)
        ids, rates, expected = [], [], []
        for msg_id, count, asked in s.streams[:T.MAX_STREAMS]:
            last = self._last_streams.get(msg_id)
            rate = (count - last[1]) / (s.time_s - last[0]) if last is not None and s.time_s > last[0] else 0.0
            self._last_streams[msg_id] = (s.time_s, count)
            ids.append(msg_id)
            rates.append(rate)
            expected.append(asked)
        offset = s.timesync_offset_s + self.t0_s if math.isfinite(s.timesync_offset_s) else math.nan
        self._packers[T.LINK_STATS.name].put(
            t, s.messages_in, s.messages_out, s.bad_frames, s.lost_messages, s.bytes_in & 0xFFFFFFFF, s.refused,
            s.heartbeat_age_s, s.state_age_s, offset, s.timesync_rtt_s, s.timesync_replies, s.setpoints_sent,
            *_fit(ids, T.MAX_STREAMS, 0), *_fit(rates, T.MAX_STREAMS, 0.0), *_fit(expected, T.MAX_STREAMS, 0.0))
        if self.view is not None:   # PX4 logs vehicle_status at least once a second too
            self.vehicle_status(t)

    # ---- the arm ------------------------------------------------------------------------------
    def arm(self, a: ArmRecord) -> None:
        t = self.us(a.time_s)
        grip = -1 if a.gripper_closed is None else int(a.gripper_closed)
        self._packers[T.ARM_JOINTS.name].put(
            t, *_fit(a.joint_pos_rad, 3, math.nan), *_fit(a.joint_vel_rad_s, 3, math.nan),
            *_fit(a.goal_rad, 3, math.nan), a.gripper_pos_rad, grip, a.carried_kg,
            *(a.com_frd_m if a.com_frd_m is not None else _NAN3), a.fault)
        ids = _fit(a.servo_ids, 4, 0)
        self._packers[T.SERVO_STATUS.name].put(
            t, *ids, *(i in a.alert_ids and i != 0 for i in ids), *(i not in a.missing_ids and i != 0 for i in ids),
            *_fit(a.load_pct, 4, math.nan), *_fit(a.temperature_c, 4, math.nan), a.input_voltage_v, a.bus_cycles,
            a.bus_misses, a.timeouts)
        law = a.law
        if law is not None:
            def v3(name: str) -> tuple[float, ...]:
                return _fit(law.get(name, ()), 3, 0.0)
            self._packers[T.ARM_LAW.name].put(
                t, *v3("error"), *v3("error_rate"), *v3("sliding_variable"), *v3("integral"), *v3("adaptive_gain"),
                *v3("output_nm"), *_fit([bool(x) for x in law.get("saturated", ())], 3, False),
                *_fit([int(x) for x in a.pwm_tick], 3, 0), int(law["saturated_steps"][0]), int(law["updates"][0]))


_KIND_CODE = {SetpointKind.RATES: 0, SetpointKind.POSITION: 1, SetpointKind.ATTITUDE: 2}


class FlightRecorder:
    """Writes one flight's ULog (``ulog_path``) and .tlog (``tlog_path``; None: none).

    Create it before anything is flown (the files are created at once: an unwritable place
    fails here, not in flight); :meth:`start` writes the ULog's definitions (info, the config in
    force and PX4's parameters as ULog parameters) and starts the writer threads. Records given
    before :meth:`start` wait in the queue. ``also`` gets every cycle/event/frame too (the
    in-memory ``BufferedSink`` of the CLI's plots and CSV).
    """

    def __init__(self, ulog_path: str | os.PathLike[str], tlog_path: str | os.PathLike[str] | None, now_s: float, *,
                 also: RecordSink | None = None, info: Mapping[str, Any] | None = None,
                 config: object | None = None,
                 recorder: RecorderConfig | None = None, strict: bool = False) -> None:
        self.t0_s = now_s
        self.unix0_s = time.time()
        self.paths = tuple(Path(p) for p in (ulog_path, tlog_path) if p is not None)
        self.ulog_path = Path(ulog_path)
        self.app_states = list(APP_STATES)
        meta: dict[str, Any] = {"sys_name": "uamctl", "ver_sw": "uamctl", "uam_app_states": ",".join(self.app_states),
                                "uam_clock_origin_s": ("double", float(now_s)),
                                "uam_start_unix_us": ("uint64_t", int(self.unix0_s * 1e6)),
                                "time_ref_utc": 0, "uam_log_tags": ",".join(TAG_NAMES)}
        meta.update(info or {})
        self._config = config
        self.encoder = ULogEncoder(FLIGHT_TOPICS, start_timestamp_us=0, info=meta,
                                   info_multiple={"uamctl_config": config_text(config)} if config is not None else None,
                                   parameters=config_parameters(config) if config is not None else None)
        self.ulog = ULogRecorder(str(ulog_path), self.encoder, recorder, strict=strict)
        self._enc = _Encoder(self.ulog, now_s, self.app_states)
        self.tlog = TlogRecorder(str(tlog_path), recorder) if tlog_path is not None else None
        # what the link received, as it arrived (a serial read: any number of bytes) → whole
        # frames, one per .tlog record; what the client sends is whole frames already
        self._rx_frames = FrameSplitter()
        self.also = also
        self.started = False
        self.closed = False
        self.px4_parameters = 0

    # ---- lifecycle ---------------------------------------------------------------------------
    def start(self, px4_parameters: Mapping[str, int | float] | None = None) -> FlightRecorder:
        """Write the definitions (with PX4's parameters as read at start, if any) and start writing."""
        if self.started:
            return self
        if px4_parameters:
            params = {k: v for k, v in px4_parameters.items()
                      if isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)}
            self.encoder.add_parameters(params)
            self.px4_parameters = len(params)
        self.ulog.start()
        if self.tlog is not None:
            self.tlog.start()
        self.started = True
        return self

    def close(self, result: str = "") -> RecorderStats:
        """``result``: the flight's outcome, logged last (``uamctl log list`` shows it)."""
        if self.closed:
            return self.ulog.stats
        if result:
            self.event(time.monotonic(), f"result: {result}")
        self.start()
        self.closed = True
        if self.tlog is not None:
            self.tlog.close()
        return self.ulog.close()

    @property
    def topics_written(self) -> dict[str, int]:
        """Records packed per topic so far (dropped ones not counted)."""
        return dict(self._enc.written)

    def summary(self) -> str:
        """The end-of-flight line about the log: records written, and any dropped or rejected."""
        return self.ulog.stats.summary(f"flight log {self.ulog_path.name}")

    def stats_dict(self) -> dict[str, Any]:
        """The recorder's counts for a flight's result JSON (``flight_log``)."""
        st = self.ulog.stats
        return {"flight_log": {"path": str(self.ulog_path), "records_written": st.written,
                               "records_dropped": st.dropped, "records_rejected": st.rejected,
                               "write_errors": st.write_errors, "bytes_written": st.bytes_written,
                               "max_buffered_bytes": st.max_buffered_bytes, "buffer_bytes": st.buffer_bytes,
                               "last_error": st.last_error}}

    # ---- RecordSink ----------------------------------------------------------------------------
    # Each record is packed here, on the caller's (control) thread, into the recorder's ring; a
    # record the encoder cannot pack (a logging bug) is counted, never raised into the flight.
    def cycle(self, record: CycleRecord) -> None:
        if self.also is not None:
            self.also.cycle(record)
        try:
            self._enc.cycle(record)
        except Exception as exc:
            self.ulog.count_rejected(exc)

    def event(self, now_s: float, text: str) -> None:
        if self.also is not None:
            self.also.event(now_s, text)
        tag, level = classify(text)
        t = self._enc.us(now_s)
        # twice: untagged (L), which is what Flight Review's message table and pyulog's
        # ulog_messages show, and tagged (C) for the tools that sort by tag (uamctl's reader
        # folds the pair into one)
        self.ulog.event(t, text, level)
        self.ulog.event(t, text, level, tag)

    def frame(self, direction: FrameDirection, now_s: float, frame: bytes) -> None:
        if self.also is not None:
            self.also.frame(direction, now_s, frame)
        if self.tlog is None:
            return
        unix_us = int((self.unix0_s + (now_s - self.t0_s)) * 1e6)
        if direction is FrameDirection.RX and (self._rx_frames.buffer or frame_length(frame) != len(frame)):
            for f in self._rx_frames.feed(frame):   # a chunk of a byte stream: cut into whole frames
                self.tlog.record_frame(unix_us, f)
        else:   # one whole frame (what the transports hand over: frames the client accepted, or sent)
            self.tlog.record_frame(unix_us, frame)

    # ---- FlightRecordHooks -------------------------------------------------------------------
    def telemetry(self, sample: object) -> None:
        """A PX4 telemetry sample as it arrived (position, attitude, IMU, SYS_STATUS, battery, RC)."""
        encode = self._enc.telemetry.get(type(sample))
        if encode is None:
            self.ulog.count_rejected(TypeError(f"no ULog encoding for {type(sample).__name__}"))
            return
        try:
            encode(sample)
        except Exception as exc:
            self.ulog.count_rejected(exc)

    def vehicle(self, view: VehicleView) -> None:
        try:
            self._enc.vehicle(view)
        except Exception as exc:
            self.ulog.count_rejected(exc)

    def link(self, snapshot: LinkSnapshot) -> None:
        try:
            self._enc.link(snapshot)
        except Exception as exc:
            self.ulog.count_rejected(exc)

    def loop(self, now_s: float, dt_s: float, compute_s: float, jitter_s: float, overruns: int, cycle: int) -> None:
        try:
            self._enc.loop(now_s, dt_s, compute_s, jitter_s, overruns, cycle)
        except Exception as exc:
            self.ulog.count_rejected(exc)

    def arm(self, record: ArmRecord) -> None:
        try:
            self._enc.arm(record)
        except Exception as exc:
            self.ulog.count_rejected(exc)


def open_flight_recorder(log_dir: str | os.PathLike[str], now_s: float, *, also: RecordSink | None = None,
                         info: Mapping[str, Any] | None = None, config: object | None = None,
                         say: Callable[[str], None] | None = None) -> FlightRecorder:
    """A recorder on a new PX4-style name in ``log_dir`` (:func:`uamctl.logs.naming.new_log_paths`),
    said to the operator."""
    from uamctl.logs.naming import new_log_paths

    ulg, tlg = new_log_paths(log_dir)
    rec = FlightRecorder(ulg, tlg, now_s, also=also, info=info, config=config)
    if say is not None:
        say(f"logging to {ulg} (and {tlg.name})")
    return rec



def record_law_tick(rec: FlightRecorder, now_s: float, phase_s: float, est: FusedState,
                    ref: PositionReference | None, laws: tuple[LawStatus | None, LawStatus | None],
                    rates_frd_rad_s: Vec3, thrust_norm: float, attitude_target_q_wxyz: tuple[float, ...] | None,
                    saturated: bool = False) -> None:
    """One tick of a law flying without the flight core (the studies' flight level,
    ``uamctl.study.flight_sitl``): the estimate it used (also as PX4's estimate topics: in that
    harness it comes straight from the SITL's estimator), the reference, the laws' status, the
    body-rate setpoint it sent (SET_ATTITUDE_TARGET, type_mask 128)."""
    p, v, q, w, a = (tuple(float(x) for x in arr) for arr in (est.position_ned_m, est.velocity_ned_m_s, est.q_wxyz,
                                                                 est.angular_velocity_frd_rad_s,
                                                                 est.acceleration_ned_m_s2))
    sample_s = now_s - est.position_age_s
    rec.telemetry(PositionSample(sample_s, now_s, True, est.position_ned_m, est.velocity_ned_m_s, "estimator"))
    rec.telemetry(AttitudeSample(now_s - est.attitude_age_s, now_s, True, est.q_wxyz, est.angular_velocity_frd_rad_s,
                                 "estimator"))
    target = tuple(attitude_target_q_wxyz) if attitude_target_q_wxyz is not None else (math.nan,) * 4
    sent = SentSetpoint(82, 128, SetpointKind.RATES, target, rates_frd_rad_s, thrust_norm,  # type: ignore[arg-type]
                        saturated=saturated)
    rec.cycle(CycleRecord(now_s, State.MISSION.value, phase_s, ref.position_ned_m if ref is not None else _NAN3,
                          p, v, q, RateSetpoint(rates_frd_rad_s, thrust_norm, saturated), est.position_age_s,  # type: ignore[arg-type]
                          est.attitude_age_s, ref, laws, sent, a, w, bool(est.position_valid),  # type: ignore[arg-type]
                          bool(est.attitude_valid)))
