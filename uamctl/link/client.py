"""The companion's MAVLink client core: sans-IO, time passed in, events out.

Drive it like this (the asyncio transport in ``transport.py`` does exactly this and nothing more)::

    client.receive_data(bytes_from_wire, now_s)     # -> decodes, updates state, queues events
    for frame in client.data_to_send(): write(frame)
    for event in client.events(): react(event)
    call client.handle_timer(now_s) at client.next_deadline()

Rules of the core:
- We are an onboard controller: HEARTBEAT at ``heartbeat_period_s`` with MAV_TYPE_ONBOARD_CONTROLLER,
  MAV_AUTOPILOT_INVALID, from (vehicle sysid, onboard compid). PX4 only ACKs components it has
  seen (PX4 ``mavlink_main.cpp``; docs/px4-behaviour.md §7), so the first heartbeat goes out on the first timer.
- PX4 is the component (target_system, target_component). Only its HEARTBEAT makes us connected;
  ``heartbeat_timeout_s`` of silence makes us lost. Messages from anyone else are counted and
  otherwise ignored (a GCS on the same link must not be mistaken for the autopilot), and so is a
  HEARTBEAT with PX4's ids but a GCS/onboard-computer type or no autopilot.
- Two ways in: ``receive_data`` for a byte stream (serial), ``receive_datagram`` for UDP. A
  datagram is parsed on its own (nothing carries over to the next one), and when its source
  address is given the peer is locked: datagrams are trusted only from the address that sent
  the autopilot's first HEARTBEAT (a signed one on a signed link); the others are counted and
  dropped unparsed. The lock is released when PX4 is lost (its address may change when it
  comes back).
- On a signed link nothing unsigned is trusted: PX4 signs everything it sends once signing is on
  (PX4 docs/en/mavlink/message_signing.md), so an unsigned HEARTBEAT is a spoof.
- Received work is bounded (``budget.py``): beyond ``receive_datagrams_per_s`` /
  ``receive_bytes_per_s`` the input is dropped before parsing and counted.
- Counters of all of it: ``link_stats()``, a frozen :class:`LinkStats`.
- Every requested stream gets one SET_MESSAGE_INTERVAL once connected, re-sent if the stream
  still has not arrived after ``stream_rerequest_s``.
- Setpoints are refused (ValueError, our own bug) if any number is not finite: nothing
  non-finite is ever written to the wire (each setpoint frame checks its every number before it
  builds the message; other frames go through ``MavCodec.encode_checked``).
- Garbage from the wire never raises: it is a counted bad frame (``codec.stats``).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from pymavlink.dialects.v20 import common as mavlink

from uamctl.link.budget import ReceiveBudget
from uamctl.link.commands import CommandTracker
from uamctl.link.config import LinkConfig
from uamctl.link.events import (
    CommandFinished,
    Connected,
    ConnectionLost,
    LinkDegraded,
    LinkEvent,
    StatusText,
    StreamLate,
    StreamRecovered,
    Telemetry,
    VehicleStateChanged,
)
from uamctl.link.streams import StreamMonitor
from uamctl.link.telemetry import (
    AttitudeSample,
    BatterySample,
    EstimatorFlags,
    ImuSample,
    LandedStateSample,
    PositionSample,
    RcSample,
    SystemStatus,
)
from uamctl.link.timesync import TimesyncEstimator
from uamctl.mavlink import px4_modes
from uamctl.mavlink.codec import MavCodec, Packer, SigningConfig

MAV_CMD_DO_SET_MODE = 176
MAV_CMD_COMPONENT_ARM_DISARM = 400
MAV_CMD_SET_MESSAGE_INTERVAL = 511
FORCE_MAGIC = 21196
MAX_STREAM_REREQUESTS = 3  # a stream PX4 does not have (e.g. no ESTIMATOR_STATUS) stays late
ATTITUDE_TARGET_RATES_ONLY = 128     # ATTITUDE_IGNORE: body rates + thrust
ATTITUDE_TARGET_ATTITUDE_YAW_FF = 3  # ROLL_RATE_IGNORE | PITCH_RATE_IGNORE: attitude + yaw-rate feed-forward + thrust
POSITION_TARGET_POSITION_YAW = 0b0000_1101_1111_1000  # 3576: ignore V, A, yaw rate (use x,y,z,yaw)
POSITION_TARGET_POS_VEL_YAW = 0b0000_1101_1100_0000   # 3520: ignore A, yaw rate
ESTIMATOR_NEEDED_POS = mavlink.ESTIMATOR_POS_HORIZ_REL | mavlink.ESTIMATOR_POS_VERT_ABS
ESTIMATOR_NEEDED_VEL = mavlink.ESTIMATOR_VELOCITY_HORIZ | mavlink.ESTIMATOR_VELOCITY_VERT

_MSG_ID = {
    name: getattr(mavlink, f"MAVLINK_MSG_ID_{name}")
    for name in (
        "HEARTBEAT", "COMMAND_ACK", "STATUSTEXT", "TIMESYNC", "LOCAL_POSITION_NED", "ODOMETRY",
        "ATTITUDE_QUATERNION", "HIGHRES_IMU", "SYS_STATUS", "EXTENDED_SYS_STATE", "ESTIMATOR_STATUS",
        "BATTERY_STATUS", "RC_CHANNELS",
    )
}


def message_id(name: str) -> int:
    value = getattr(mavlink, f"MAVLINK_MSG_ID_{name.upper()}", None)
    if value is None:
        raise ValueError(f"unknown MAVLink message {name!r}")
    return int(value)


def _finite(values: Sequence[float], what: str) -> None:
    for v in values:
        if not math.isfinite(v):
            raise ValueError(f"{what}: non-finite value {v!r} refused before the wire")


def _quat_rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
    return r @ v


# HEARTBEAT types that are never an autopilot, even with the autopilot's ids (MAV_TYPE).
_NOT_AUTOPILOT_TYPES = frozenset({mavlink.MAV_TYPE_GCS, mavlink.MAV_TYPE_ONBOARD_CONTROLLER})
_RECORD_BACKLOG = 4096   # accepted frames kept for the .tlog until the transport drains them

Address = tuple[str, int]


def _is_autopilot(heartbeat: mavlink.MAVLink_message) -> bool:
    return heartbeat.autopilot != mavlink.MAV_AUTOPILOT_INVALID and heartbeat.type not in _NOT_AUTOPILOT_TYPES


@dataclass(frozen=True, slots=True)
class LinkStats:
    """Everything the link received and what became of it (a snapshot; counts since start)."""

    bytes_in: int
    datagrams_in: int            # UDP datagrams, or serial reads
    accepted: int                # messages from the autopilot that passed every check
    wrong_peer: int              # datagrams from an address other than the locked autopilot's
    before_lock: int             # datagrams before the autopilot's HEARTBEATs locked the peer
    wrong_sysid: int             # valid frames from another system/component
    not_autopilot: int           # HEARTBEATs with the autopilot's ids but a GCS/onboard type
    unsigned: int                # unsigned frames on a signed link
    bad_signature: int
    old_timestamp: int           # genuinely signed frames replayed (timestamp not newer)
    bad_crc: int
    unknown_id: int
    malformed: int
    partial: int                 # datagrams ending inside a frame
    skipped_bytes: int           # bytes that could not start a frame
    over_budget_datagrams: int   # receives dropped unparsed by the receive budget
    over_budget_bytes: int
    record_overflow: int         # accepted frames the .tlog backlog could not keep
    messages_out: int
    setpoints_sent: int
    peer: Address | None         # the locked autopilot address (UDP), None before the lock


class MavlinkClient:
    def __init__(self, config: LinkConfig, now_s: float, signing: SigningConfig | None = None,
                 unix_time_s: float | None = None) -> None:
        self.config = config
        if signing is not None:
            # PX4 signs everything it sends once signing is on: nothing unsigned is trusted.
            signing = replace(signing, allow_unsigned=frozenset())
        self.codec = MavCodec(config.system_id, config.component_id, signing)
        self._msg = self.codec._mav  # generated message constructors (encode goes through codec)
        # the setpoints' frames, packed without message objects (MavCodec.encode_packed)
        self._attitude_target = Packer(mavlink.MAVLink_set_attitude_target_message)
        self._position_target = Packer(mavlink.MAVLink_set_position_target_local_ned_message)
        self._boot_s = now_s
        # offset from our monotonic clock to unix time, for signing timestamps only
        self._unix_offset_s = (unix_time_s - now_s) if unix_time_s is not None else None
        self._out: list[bytes] = []
        self._events: deque[LinkEvent] = deque()
        self._commands = CommandTracker(config.command_timeout_s, config.command_retries,
                                        config.in_progress_timeout_s, config.statustext_window_s)
        self.timesync = TimesyncEstimator()
        self.streams = StreamMonitor(config.stream_late_factor, config.stream_min_late_s, config.stream_rate_window_s,
                                     config.stream_stale_s)
        self._stream_requests = []
        for req in config.streams:
            mid = message_id(req.name)
            self._stream_requests.append((req, mid))
            if req.rate_hz > 0:
                self.streams.add(req.name, mid, req.rate_hz, req.required)
        self._streams_requested = False
        self._rerequests = 0
        self._next_heartbeat_s = now_s
        self._next_timesync_s = now_s
        self._next_rerequest_s = math.inf
        self._pending_ts1: deque[int] = deque(maxlen=32)
        # PX4 state from its HEARTBEAT
        self.connected = False
        self.last_heartbeat_s = -math.inf
        self.armed = False
        self.custom_mode = 0
        self.base_mode = 0
        self.system_status = 0
        self.degraded = False
        self.foreign_messages = 0
        self.setpoints_sent = 0
        self.setpoints_refused = 0
        self.lost_messages = 0        # gaps in the autopilot's sequence numbers (MAVLink seq, modulo 256)
        self._last_seq = -1
        self._statustext_chunks: dict[int, list[str]] = {}
        self.budget = ReceiveBudget(config.receive_datagrams_per_s, config.receive_bytes_per_s, config.receive_burst_s)
        self.peer: Address | None = None
        self._datagrams_in = 0
        self._accepted = 0
        self._wrong_peer = 0
        self._before_lock = 0
        self._not_autopilot = 0
        self._record: deque[tuple[float, bytes]] = deque()
        self._record_overflow = 0

    # ---- properties -------------------------------------------------------------------------
    @property
    def mode_name(self) -> str:
        return px4_modes.mode_name(self.custom_mode) if self.connected else "UNKNOWN"

    @property
    def in_offboard(self) -> bool:
        return self.connected and px4_modes.unpack(self.custom_mode)[0] == px4_modes.MainMode.OFFBOARD

    def time_boot_ms(self, now_s: float) -> int:
        return int((now_s - self._boot_s) * 1000.0) & 0xFFFFFFFF

    # ---- sans-IO surface --------------------------------------------------------------------
    def data_to_send(self) -> list[bytes]:
        out, self._out = self._out, []
        return out

    def events(self) -> list[LinkEvent]:
        out = list(self._events)
        self._events.clear()
        return out

    def next_deadline(self) -> float:
        t = min(self._next_heartbeat_s, self._next_timesync_s if self.connected else math.inf,
                self._commands.next_deadline(), self._next_rerequest_s)
        if self.connected:
            t = min(t, self.last_heartbeat_s + self.config.heartbeat_timeout_s, self.streams.next_deadline())
        return t

    def handle_timer(self, now_s: float) -> None:
        if now_s >= self._next_heartbeat_s:
            self._send(self._msg.heartbeat_encode(
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavlink.MAV_AUTOPILOT_INVALID, 0, 0,
                mavlink.MAV_STATE_ACTIVE), now_s)
            self._next_heartbeat_s = max(self._next_heartbeat_s + self.config.heartbeat_period_s, now_s)
        if self.connected and now_s - self.last_heartbeat_s >= self.config.heartbeat_timeout_s:
            self.connected = False
            self.peer = None  # PX4 may come back from another address
            self._events.append(ConnectionLost(now_s, now_s - self.last_heartbeat_s))
        if self.connected and now_s >= self._next_timesync_s:
            ts1 = int(now_s * 1e9)
            self._pending_ts1.append(ts1)
            self._send(self._msg.timesync_encode(0, ts1), now_s)
            self._next_timesync_s = now_s + self.config.timesync_period_s
        if now_s >= self._next_rerequest_s:
            self._rerequest_missing_streams(now_s)
        self._service_commands(now_s)
        self._check_streams(now_s)

    def receive_data(self, data: bytes, now_s: float) -> None:
        """Bytes from a stream (serial): frames may span reads."""
        self._datagrams_in += 1
        if not self.budget.take(len(data), now_s, datagram=False):
            return  # a gap in the stream: the parser resynchronises on the next frame
        for msg in self.codec.decode(data, self._unix(now_s)):
            self._handle(msg, now_s)
        self._check_streams(now_s)

    def receive_datagram(self, data: bytes, now_s: float, source: Address | None = None) -> bool:
        """One UDP datagram (whole frames) from ``source`` (None: the socket is connected).

        Returns False when it was dropped unparsed (wrong peer, over budget).
        """
        self._datagrams_in += 1
        if self.peer is not None and source is not None and source != self.peer:
            self._wrong_peer += 1
            return False
        if not self.budget.take(len(data), now_s):
            return False
        msgs = self.codec.decode_datagram(data, self._unix(now_s))
        if self.peer is None and source is not None and not self._lock_peer(source, msgs):
            self._before_lock += 1
            return True
        for msg in msgs:
            self._handle(msg, now_s)
        self._check_streams(now_s)
        return True

    def _lock_peer(self, source: Address, msgs: list[mavlink.MAVLink_message]) -> bool:
        """Lock on the first autopilot HEARTBEAT (on a signed link: the first genuinely signed one).

        On an unsigned link whoever sends an autopilot HEARTBEAT first wins the lock, as far as
        the datagrams can tell (PX4 sends first: it streams to the companion's port from boot);
        after it, datagrams from other addresses are counted and dropped unparsed. Signing is
        what proves the sender.
        """
        if not any(self._is_autopilot_heartbeat(m) for m in msgs):
            return False
        self.peer = source
        return True

    def accepted_frames(self) -> list[tuple[float, bytes]]:
        """(receive time, raw frame) of every frame that passed the codec (CRC, signature) from the
        locked peer since the last call: for the .tlog and the GCS forwarding, never raw bytes."""
        out = list(self._record)
        self._record.clear()
        return out

    def link_stats(self) -> LinkStats:
        c = self.codec.stats
        return LinkStats(
            bytes_in=c.bytes_in, datagrams_in=self._datagrams_in, accepted=self._accepted,
            wrong_peer=self._wrong_peer, before_lock=self._before_lock, wrong_sysid=self.foreign_messages,
            not_autopilot=self._not_autopilot, unsigned=c.unsigned,
            bad_signature=c.bad_signatures, old_timestamp=c.old_timestamps, bad_crc=c.bad_crc,
            unknown_id=c.unknown_id, malformed=c.malformed, partial=c.partial, skipped_bytes=c.skipped_bytes,
            over_budget_datagrams=self.budget.dropped_datagrams, over_budget_bytes=self.budget.dropped_bytes,
            record_overflow=self._record_overflow, messages_out=c.messages_out,
            setpoints_sent=self.setpoints_sent, peer=self.peer)

    def _is_autopilot_heartbeat(self, msg: mavlink.MAVLink_message) -> bool:
        # (on a signed link the codec has already refused anything unsigned)
        return (msg.get_msgId() == _MSG_ID["HEARTBEAT"] and msg.get_srcSystem() == self.config.target_system
                and msg.get_srcComponent() == self.config.target_component and _is_autopilot(msg))

    # ---- commands ---------------------------------------------------------------------------
    def send_command(self, command: int, params: Sequence[float], now_s: float) -> int:
        """Queue a COMMAND_LONG to PX4; its outcome arrives as a CommandFinished with this ticket."""
        p = tuple(params) + (0.0,) * (7 - len(params))
        _finite(p, f"command {command}")
        ticket, _ = self._commands.submit(command, p)
        self._service_commands(now_s)
        return ticket

    def request_mode(self, custom_mode: int, now_s: float) -> int:
        main, sub = px4_modes.unpack(custom_mode)
        return self.send_command(MAV_CMD_DO_SET_MODE, (mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, main, sub), now_s)

    def arm(self, now_s: float) -> int:
        return self.send_command(MAV_CMD_COMPONENT_ARM_DISARM, (1.0, 0.0), now_s)

    def disarm(self, now_s: float, force: bool = False) -> int:
        """Disarm; ``force`` (21196) disarms in flight: only for an emergency the user asked for."""
        return self.send_command(MAV_CMD_COMPONENT_ARM_DISARM, (0.0, FORCE_MAGIC if force else 0.0), now_s)

    def _service_commands(self, now_s: float) -> None:
        send, done = self._commands.due(now_s)
        for pending in send:
            confirmation = self._commands.mark_sent(pending, now_s) & 0xFF
            self._send(self._msg.command_long_encode(
                self.config.target_system, self.config.target_component, pending.command,
                confirmation, *pending.params), now_s)
        for ev in done:
            self._command_finished(ev)

    def _command_finished(self, ev: CommandFinished) -> None:
        self._events.append(ev)

    # ---- streams ----------------------------------------------------------------------------
    def _request_streams(self, now_s: float, only_missing: bool = False) -> None:
        for req, mid in self._stream_requests:
            state = self.streams.streams.get(mid)
            if only_missing and (state is None or state.count > 0):
                continue
            interval_us = -1.0 if req.rate_hz < 0 else (0.0 if req.rate_hz == 0 else 1e6 / req.rate_hz)
            self.send_command(MAV_CMD_SET_MESSAGE_INTERVAL, (mid, interval_us, 0, 0, 0, 0, 0), now_s)
            self.streams.mark_requested(mid, now_s)
        self._next_rerequest_s = now_s + self.config.stream_rerequest_s

    def _rerequest_missing_streams(self, now_s: float) -> None:
        missing = [s for s in self.streams.streams.values() if s.count == 0]
        self._rerequests += 1
        if missing and self.connected and self._rerequests <= MAX_STREAM_REREQUESTS:
            self._request_streams(now_s, only_missing=True)
        else:
            self._next_rerequest_s = math.inf

    def _check_streams(self, now_s: float) -> None:
        if not self.connected:
            return
        became_late, recovered = self.streams.check(now_s)
        for s in became_late:
            self._events.append(StreamLate(now_s, s.name, s.age_s(now_s), s.expected_hz,
                                           s.measured_hz(now_s, self.streams.window_s)))
        for s in recovered:
            self._events.append(StreamRecovered(now_s, s.name))
        late = self.streams.stale_required()
        if bool(late) != self.degraded:
            self.degraded = bool(late)
            self._events.append(LinkDegraded(now_s, self.degraded, late))

    # ---- setpoints --------------------------------------------------------------------------
    def attitude_rate_frame(self, now_s: float, rates_frd_rad_s: Sequence[float], thrust_norm: float) -> bytes:
        """Encode SET_ATTITUDE_TARGET (type_mask 128: body rates + collective thrust 0..1)."""
        r0, r1, r2 = (float(v) for v in rates_frd_rad_s)
        _finite((r0, r1, r2, thrust_norm), "SET_ATTITUDE_TARGET")
        if not 0.0 <= thrust_norm <= 1.0:
            raise ValueError(f"SET_ATTITUDE_TARGET: thrust {thrust_norm} outside 0..1")
        # every float here passed _finite or is a literal: encode_checked's field walk would repeat it
        return self.codec.encode_packed(self._attitude_target, (
            self.time_boot_ms(now_s), 1.0, 0.0, 0.0, 0.0, r0, r1, r2, float(thrust_norm),
            self.config.target_system, self.config.target_component, ATTITUDE_TARGET_RATES_ONLY), self._unix(now_s))

    def attitude_target_frame(self, now_s: float, q_wxyz: Sequence[float], thrust_norm: float,
                              yaw_rate_ff_rad_s: float = 0.0) -> bytes:
        """Encode SET_ATTITUDE_TARGET (type_mask 3: attitude q (NED → body FRD) + yaw-rate
        feed-forward + collective thrust 0..1; PX4's attitude controller closes the loop)."""
        q = tuple(float(v) for v in q_wxyz)
        _finite((*q, yaw_rate_ff_rad_s, thrust_norm), "SET_ATTITUDE_TARGET")
        if not 0.0 <= thrust_norm <= 1.0:
            raise ValueError(f"SET_ATTITUDE_TARGET: thrust {thrust_norm} outside 0..1")
        if abs(math.fsum(v * v for v in q) - 1.0) > 1e-3:
            raise ValueError(f"SET_ATTITUDE_TARGET: quaternion {q} not unit")
        # every float here passed _finite or is a literal: encode_checked's field walk would repeat it
        return self.codec.encode_packed(self._attitude_target, (
            self.time_boot_ms(now_s), *q, 0.0, 0.0, float(yaw_rate_ff_rad_s), float(thrust_norm),
            self.config.target_system, self.config.target_component, ATTITUDE_TARGET_ATTITUDE_YAW_FF),
            self._unix(now_s))

    def position_target_frame(self, now_s: float, position_ned_m: Sequence[float], yaw_rad: float,
                              velocity_ned_m_s: Sequence[float] | None = None) -> bytes:
        """Encode SET_POSITION_TARGET_LOCAL_NED (frame LOCAL_NED) for PX4's own position control."""
        x, y, z = (float(v) for v in position_ned_m)
        if velocity_ned_m_s is None:
            vx = vy = vz = 0.0
            mask = POSITION_TARGET_POSITION_YAW
        else:
            vx, vy, vz = (float(v) for v in velocity_ned_m_s)
            mask = POSITION_TARGET_POS_VEL_YAW
        _finite((x, y, z, vx, vy, vz, yaw_rad), "SET_POSITION_TARGET_LOCAL_NED")
        # every float here passed _finite or is a literal: encode_checked's field walk would repeat it
        return self.codec.encode_packed(self._position_target, (
            self.time_boot_ms(now_s), x, y, z, vx, vy, vz, 0.0, 0.0, 0.0, float(yaw_rad), 0.0, mask,
            self.config.target_system, self.config.target_component, mavlink.MAV_FRAME_LOCAL_NED), self._unix(now_s))

    def send_statustext(self, now_s: float, text: str, severity: int = mavlink.MAV_SEVERITY_NOTICE) -> None:
        """A STATUSTEXT from the companion (PX4 forwards it to its other links with MAV_x_FORWARD;
        ``fly --forward`` copies it to the ground stations): 50 characters, longer text cut."""
        data = text.encode("utf-8", "replace")[:50]
        self._send(self._msg.statustext_encode(severity, data), now_s)

    def send_attitude_rate(self, now_s: float, rates_frd_rad_s: Sequence[float], thrust_norm: float) -> None:
        self._queue_setpoint(self.attitude_rate_frame(now_s, rates_frd_rad_s, thrust_norm))

    def send_attitude_target(self, now_s: float, q_wxyz: Sequence[float], thrust_norm: float,
                             yaw_rate_ff_rad_s: float = 0.0) -> None:
        self._queue_setpoint(self.attitude_target_frame(now_s, q_wxyz, thrust_norm, yaw_rate_ff_rad_s))

    def send_position_target(self, now_s: float, position_ned_m: Sequence[float], yaw_rad: float,
                             velocity_ned_m_s: Sequence[float] | None = None) -> None:
        self._queue_setpoint(self.position_target_frame(now_s, position_ned_m, yaw_rad, velocity_ned_m_s))

    def _queue_setpoint(self, frame: bytes) -> None:
        self._out.append(frame)
        self.setpoints_sent += 1

    # ---- receive ----------------------------------------------------------------------------
    def _unix(self, now_s: float) -> float | None:
        return None if self._unix_offset_s is None else now_s + self._unix_offset_s

    def _send(self, msg: mavlink.MAVLink_message, now_s: float) -> None:
        self._out.append(self.codec.encode(msg, self._unix(now_s)))

    def _px4_time_s(self, remote_s: float, now_s: float) -> tuple[float, bool]:
        if self.timesync.valid:
            local = self.timesync.to_local_s(remote_s)
            # a stamp from the future (offset drift, PX4 reboot) is clamped to the receive time
            return min(local, now_s), True
        return now_s, False

    def _handle(self, msg: mavlink.MAVLink_message, now_s: float) -> None:
        self._keep_for_record(msg, now_s)
        src_sys, src_comp = msg.get_srcSystem(), msg.get_srcComponent()
        if src_sys != self.config.target_system or src_comp != self.config.target_component:
            self.foreign_messages += 1
            return
        seq = msg.get_seq()
        if self._last_seq >= 0:
            self.lost_messages += (seq - self._last_seq - 1) % 256
        self._last_seq = seq
        mid = msg.get_msgId()
        if mid == _MSG_ID["HEARTBEAT"]:
            if not _is_autopilot(msg):
                self._not_autopilot += 1  # another component using the autopilot's ids: not PX4
                return
            self._accepted += 1
            self._on_heartbeat(msg, now_s)
            return
        self._accepted += 1
        self.streams.on_message(mid, now_s)
        if mid == _MSG_ID["COMMAND_ACK"]:
            if self._ack_is_for_us(msg):
                for ev in self._commands.on_ack(msg.command, msg.result, now_s):
                    self._command_finished(ev)
                self._service_commands(now_s)
        elif mid == _MSG_ID["STATUSTEXT"]:
            self._on_statustext(msg, now_s)
        elif mid == _MSG_ID["TIMESYNC"]:
            self._on_timesync(msg, now_s)
        elif mid == _MSG_ID["LOCAL_POSITION_NED"]:
            t, synced = self._px4_time_s(msg.time_boot_ms * 1e-3, now_s)
            self._events.append(Telemetry(PositionSample(
                t, now_s, synced, np.array([msg.x, msg.y, msg.z], dtype=float),
                np.array([msg.vx, msg.vy, msg.vz], dtype=float), "LOCAL_POSITION_NED")))
        elif mid == _MSG_ID["ATTITUDE_QUATERNION"]:
            t, synced = self._px4_time_s(msg.time_boot_ms * 1e-3, now_s)
            q = np.array([msg.q1, msg.q2, msg.q3, msg.q4], dtype=float)
            self._events.append(Telemetry(AttitudeSample(
                t, now_s, synced, q, np.array([msg.rollspeed, msg.pitchspeed, msg.yawspeed], dtype=float),
                "ATTITUDE_QUATERNION")))
        elif mid == _MSG_ID["HIGHRES_IMU"]:
            t, synced = self._px4_time_s(msg.time_usec * 1e-6, now_s)
            self._events.append(Telemetry(ImuSample(
                t, now_s, synced, np.array([msg.xacc, msg.yacc, msg.zacc], dtype=float),
                np.array([msg.xgyro, msg.ygyro, msg.zgyro], dtype=float))))
        elif mid == _MSG_ID["ODOMETRY"]:
            self._on_odometry(msg, now_s)
        elif mid == _MSG_ID["SYS_STATUS"]:
            health = msg.onboard_control_sensors_health
            v = msg.voltage_battery
            self._events.append(Telemetry(SystemStatus(
                now_s, bool(health & mavlink.MAV_SYS_STATUS_PREARM_CHECK), msg.onboard_control_sensors_present,
                health, math.nan if v == 0xFFFF else v * 1e-3,
                math.nan if msg.battery_remaining < 0 else msg.battery_remaining / 100.0,
                math.nan if msg.current_battery < 0 else msg.current_battery * 1e-2)))
        elif mid == _MSG_ID["BATTERY_STATUS"]:
            c = msg.current_consumed
            self._events.append(Telemetry(BatterySample(now_s, math.nan if c < 0 else float(c), int(msg.id))))
        elif mid == _MSG_ID["RC_CHANNELS"]:
            n = max(0, min(int(msg.chancount), 18))
            chans = tuple(int(getattr(msg, f"chan{i + 1}_raw")) for i in range(n))
            self._events.append(Telemetry(RcSample(now_s, chans, int(msg.rssi))))
        elif mid == _MSG_ID["EXTENDED_SYS_STATE"]:
            self._events.append(Telemetry(LandedStateSample(now_s, int(msg.landed_state))))
        elif mid == _MSG_ID["ESTIMATOR_STATUS"]:
            f = int(msg.flags)
            self._events.append(Telemetry(EstimatorFlags(
                now_s, f, bool(f & mavlink.ESTIMATOR_ATTITUDE),
                (f & ESTIMATOR_NEEDED_VEL) == ESTIMATOR_NEEDED_VEL,
                (f & ESTIMATOR_NEEDED_POS) == ESTIMATOR_NEEDED_POS)))

    def _ack_is_for_us(self, msg: mavlink.MAVLink_message) -> bool:
        ts = getattr(msg, "target_system", 0) or 0
        tc = getattr(msg, "target_component", 0) or 0
        return ts in (0, self.config.system_id) and tc in (0, self.config.component_id)

    def _keep_for_record(self, msg: mavlink.MAVLink_message, now_s: float) -> None:
        if len(self._record) >= _RECORD_BACKLOG:
            self._record.popleft()
            self._record_overflow += 1
        self._record.append((now_s, bytes(msg.get_msgbuf())))

    def _on_heartbeat(self, msg: mavlink.MAVLink_message, now_s: float) -> None:
        was_connected = self.connected
        prev_mode = self.mode_name
        prev_armed = self.armed
        self.last_heartbeat_s = now_s
        armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
        changed = (not was_connected or armed != self.armed or msg.custom_mode != self.custom_mode
                   or msg.system_status != self.system_status)
        self.armed, self.custom_mode = armed, int(msg.custom_mode)
        self.base_mode, self.system_status = int(msg.base_mode), int(msg.system_status)
        if not was_connected:
            self.connected = True
            self._events.append(Connected(now_s, msg.get_srcSystem(), msg.get_srcComponent(), self.peer))
            self._next_timesync_s = now_s
            if not self._streams_requested:
                self._streams_requested = True
                self._request_streams(now_s)
            self.handle_timer(now_s)
        if changed:
            self._events.append(VehicleStateChanged(
                now_s, armed, self.custom_mode, self.mode_name, self.system_status,
                prev_mode if was_connected else "UNKNOWN", prev_armed))

    def _on_statustext(self, msg: mavlink.MAVLink_message, now_s: float) -> None:
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode("utf-8", "replace")
        text = text.rstrip("\x00")
        chunk_id = getattr(msg, "id", 0) or 0
        if chunk_id:
            parts = self._statustext_chunks.setdefault(chunk_id, [])
            parts.append(text)
            if len(text) >= 50 and len(parts) < 8:
                return  # more chunks follow (a full 50-char chunk means "continued")
            text = "".join(self._statustext_chunks.pop(chunk_id))
        self._events.append(StatusText(now_s, int(msg.severity), text))
        self._commands.note_statustext(now_s, int(msg.severity), text)
        for ev in self._commands.on_statustext(now_s):
            self._command_finished(ev)
        self._service_commands(now_s)

    def _on_timesync(self, msg: mavlink.MAVLink_message, now_s: float) -> None:
        now_ns = int(now_s * 1e9)
        if msg.tc1 == 0:
            # PX4 asks for our time: answer so its own offset estimate works too
            self._send(self._msg.timesync_encode(now_ns, msg.ts1), now_s)
            return
        if msg.ts1 in self._pending_ts1:
            self._pending_ts1.remove(msg.ts1)
            self.timesync.on_reply(int(msg.tc1), int(msg.ts1), now_ns)

    def _on_odometry(self, msg: mavlink.MAVLink_message, now_s: float) -> None:
        if msg.frame_id not in (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_FRD):
            return
        t, synced = self._px4_time_s(msg.time_usec * 1e-6, now_s)
        q = np.array(msg.q, dtype=float)
        vel = np.array([msg.vx, msg.vy, msg.vz], dtype=float)
        if msg.child_frame_id in (mavlink.MAV_FRAME_BODY_FRD, mavlink.MAV_FRAME_BODY_NED):
            vel = _quat_rotate(q, vel)
        pos = np.array([msg.x, msg.y, msg.z], dtype=float)
        if np.all(np.isfinite(pos)) and np.all(np.isfinite(vel)):
            self._events.append(Telemetry(PositionSample(t, now_s, synced, pos, vel, "ODOMETRY")))
        rates = np.array([msg.rollspeed, msg.pitchspeed, msg.yawspeed], dtype=float)
        if np.all(np.isfinite(q)) and np.all(np.isfinite(rates)):
            self._events.append(Telemetry(AttitudeSample(t, now_s, synced, q, rates, "ODOMETRY")))
