"""One PX4 MAVLink instance (one per link), sans-IO: bytes and SITL time in, bytes out.

``Px4MavlinkServer`` is what PX4's ``mavlink`` module is for one ``mavlink start`` line: it
decodes what the link delivers, routes commands and setpoints into the flight stack
(:class:`sitl.px4.interface.FlightStack`), answers the protocol requests PX4 answers itself
(message intervals, REQUEST_MESSAGE, PARAM_*, TIMESYNC, PING, MISSION_REQUEST_LIST, FTP), and
emits the stream set of its link mode scaled to its link budget. It reads no clock and does no
I/O; the transport calls:

    server.receive_data(data, now_s)     # bytes from the link
    server.data_to_send() / datagrams_to_send()
    server.next_deadline()                # SITL time of the next stream / heartbeat / param burst
    server.handle_timer(now_s)

Rules (PX4 ``mavlink_receiver.cpp`` / ``mavlink_main.cpp``; docs/px4-behaviour.md, sections given):
- Identity MAV_SYS_ID / compid 1, MAVLink 2 only. HEARTBEAT constant 1 Hz (§2).
- COMMAND_LONG/INT must target (own sysid, own compid or 0), except REQUEST_AUTOPILOT_CAPABILITIES
  and REQUEST_PROTOCOL_VERSION which accept target_system 0; others are ignored without an ACK;
  commands from our own sysid/compid are ignored (§7). COMMAND_LONG with param5 or param6 equal
  to INT32_MAX (a COMMAND_INT mix-up) is DENIED.
- Every COMMAND_LONG/INT received is executed and answered, retries included, as PX4 does: it
  keeps no ACK cache (``Commander::handle_command`` runs each ``vehicle_command``; commands are
  designed to be idempotent, mavlink.io guide "Redundancy and Message/Command De-duplication").
  MAVSDK's retries carry an incremented ``confirmation``; PX4 does not look at it, and neither
  does this server. A user who retries an arm 0.9 s after a denial gets the checks run again,
  not the old answer.
- SET_MESSAGE_INTERVAL / GET_MESSAGE_INTERVAL / REQUEST_MESSAGE per §8.
- Garbage from the wire is counted in ``stats`` (and the codec's ``stats``), never raised.
"""

from __future__ import annotations

import math
import struct
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from pymavlink.dialects.v20 import common as M

from sitl.mavlink_server import param_protocol as pp
from sitl.mavlink_server import telemetry as tm
from sitl.mavlink_server.log_protocol import MAX_BYTES_BURST, LogHandler
from sitl.mavlink_server.setpoints import (
    Decoded,
    decode_attitude_target,
    decode_position_target_local_ned,
)
from sitl.mavlink_server.streams import (
    HEARTBEAT_HZ,
    STATUSTEXT_HZ,
    STREAMABLE,
    LinkMode,
    StreamState,
    default_rates,
    rate_multiplier,
)
from sitl.px4.interface import (
    FlightStack,
    ManualControl,
    MavResult,
    OffboardControlMode,
    Severity,
    VehicleCommand,
)
from uamctl.mavlink.codec import MavCodec, SigningConfig
from uamctl.mavlink.px4_modes import custom_mode_of

INT32_MAX_F = float(np.float32(2**31 - 1))
# PX4 v1.16.0 release: major 1, minor 16, patch 0, FIRMWARE_VERSION_TYPE_OFFICIAL.
PX4_FLIGHT_SW_VERSION = (1 << 24) | (16 << 16) | (0 << 8) | M.FIRMWARE_VERSION_TYPE_OFFICIAL
PX4_CAPABILITIES = (
    M.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_INT
    | M.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
    | M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    | M.MAV_PROTOCOL_CAPABILITY_FTP
    | M.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
    | M.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
    | M.MAV_PROTOCOL_CAPABILITY_FLIGHT_TERMINATION
    | M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
    | M.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
)
# Legacy request commands PX4 maps onto REQUEST_MESSAGE (docs/px4-behaviour.md §8).
LEGACY_REQUESTS: dict[int, int] = {
    M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES: M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
    M.MAV_CMD_REQUEST_PROTOCOL_VERSION: 300,
    M.MAV_CMD_GET_HOME_POSITION: M.MAVLINK_MSG_ID_HOME_POSITION,
    M.MAV_CMD_REQUEST_FLIGHT_INFORMATION: M.MAVLINK_MSG_ID_FLIGHT_INFORMATION,
    M.MAV_CMD_REQUEST_STORAGE_INFORMATION: M.MAVLINK_MSG_ID_STORAGE_INFORMATION,
}
_MAVLINK_MODULE_COMMANDS = frozenset(
    {M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAV_CMD_GET_MESSAGE_INTERVAL, M.MAV_CMD_REQUEST_MESSAGE, *LEGACY_REQUESTS}
)
_BROADCAST_TARGET_OK = frozenset({M.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, M.MAV_CMD_REQUEST_PROTOCOL_VERSION})
# MAVLink FTP opcodes / errors (the SITL has no file system: every file request is FileNotFound).
_FTP_ACK, _FTP_NAK = 128, 129
_FTP_TERMINATE, _FTP_RESET = 1, 2
_FTP_ERR_UNKNOWN_COMMAND, _FTP_ERR_FILE_NOT_FOUND = 7, 10
_FTP_FILE_OPS = frozenset({3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15})

STATUSTEXT_CHUNK = 50
RC_INPUT_FRESH_S = 0.1
"""RC input older than this is not streamed (the receiver stopped delivering: RC off or lost)."""
# Streams built from the flight stack's StatusView / ControllerView (the others only read the
# telemetry samples, so the views are not built for them).
_NEEDS_STACK_VIEWS = frozenset({
    M.MAVLINK_MSG_ID_ATTITUDE_TARGET, M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED, M.MAVLINK_MSG_ID_SYS_STATUS,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, M.MAVLINK_MSG_ID_HOME_POSITION, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    M.MAVLINK_MSG_ID_VFR_HUD, M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS, M.MAVLINK_MSG_ID_HEARTBEAT,
})


@dataclass(frozen=True, slots=True)
class ServerConfig:
    mode: LinkMode = LinkMode.ONBOARD
    # Link budget in bytes/s (PX4 ``-r``/``MAV_x_RATE``; None = unlimited, e.g. PX4 SITL's UDP at 4 MB/s).
    datarate_b_s: float | None = None
    flow_control: bool = False
    system_id: int = 1
    component_id: int = 1
    # Wall-clock time (UNIX s) that SITL time 0 corresponds to: only the signing timestamp uses it.
    unix_time_at_boot_s: float = 1_767_225_600.0
    signing_key: bytes | None = None
    signing_link_id: int = 0
    # Accept SETUP_SIGNING (PX4 v1.17+/main behaviour, docs/px4-behaviour.md §13); PX4 <= 1.16 ignores it.
    accept_setup_signing: bool = True
    param_burst: int = 16           # PARAM_VALUEs per burst while streaming the list
    param_burst_period_s: float = 0.01
    name: str = "api"


@dataclass(slots=True)
class ServerStats:
    messages_handled: int = 0
    unknown_messages: int = 0
    unknown_by_id: dict[int, int] = field(default_factory=dict)
    commands: int = 0
    commands_ignored_target: int = 0
    commands_retried: int = 0       # copies with confirmation > 0 (executed like the first)
    setpoints_accepted: int = 0
    setpoints_ignored_target: int = 0
    setpoints_rejected: int = 0
    setpoints_non_finite: int = 0
    rejected_by_reason: dict[str, int] = field(default_factory=dict)
    param_errors: int = 0
    ignored_other_system: int = 0
    handler_errors: int = 0
    last_handler_error: str = ""


class Px4MavlinkServer:
    """One PX4 MAVLink instance. See the module docstring for the rules it implements."""

    def __init__(
        self,
        stack: FlightStack,
        params: pp.ParamBackend,
        telemetry: tm.VehicleTelemetry,
        config: ServerConfig | None = None,
        now_s: float = 0.0,
        statustext_sink: Callable[[Severity, str], None] | None = None,
        signing_sink: Callable[[bytes | None], None] | None = None,
        setpoint_sink: Callable[[OffboardControlMode, object, float], None] | None = None,
        log_root: str | None = None,
    ) -> None:
        self.config = config or ServerConfig()
        self.stack = stack
        self.params = params
        self.telemetry = telemetry
        self.stats = ServerStats()
        self.sysid = self.config.system_id
        self.compid = self.config.component_id
        self._signing_key = self.config.signing_key
        self.codec = self._make_codec(self._signing_key)
        self._out: list[bytes] = []
        self._statustext: deque[tuple[int, str]] = deque(maxlen=64)
        self._statustext_id = 0
        self._statustext_sink = statustext_sink
        self._signing_sink = signing_sink
        # uORB subscribers of what mavlink_receiver publishes on an accepted setpoint (the logger)
        self._setpoint_sink = setpoint_sink
        # the log handler (LOG_REQUEST_*), reading the logger's directory; its byte budget
        self.logs = LogHandler(log_root)
        self._log_budget = 0.0
        self._log_budget_t: float | None = None
        self.components_seen: set[tuple[int, int]] = set()
        self._rates: dict[int, float] = default_rates(self.config.mode)
        self._streams: dict[int, StreamState] = {}
        self._rate_mult = 1.0
        self._heartbeat_due_s = now_s
        self._statustext_due_s = now_s
        self._param_index: int | None = None   # None idle, -1 = hash next, else next index
        self._param_due_s = math.inf
        self._setting_param: str | None = None
        self._announce: list[str] = []
        self._rc_input: ManualControl | None = None
        self._rc_input_s = -math.inf
        self._rebuild_streams(now_s)
        self._handlers: dict[int, Callable[[M.MAVLink_message, float], None]] = {
            M.MAVLINK_MSG_ID_HEARTBEAT: self._on_heartbeat,
            M.MAVLINK_MSG_ID_COMMAND_LONG: self._on_command_long,
            M.MAVLINK_MSG_ID_COMMAND_INT: self._on_command_int,
            M.MAVLINK_MSG_ID_SET_MODE: self._on_set_mode,
            M.MAVLINK_MSG_ID_SET_ATTITUDE_TARGET: self._on_set_attitude_target,
            M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED: self._on_set_position_target_local_ned,
            M.MAVLINK_MSG_ID_MANUAL_CONTROL: self._on_manual_control,
            M.MAVLINK_MSG_ID_PARAM_REQUEST_LIST: self._on_param_request_list,
            M.MAVLINK_MSG_ID_PARAM_REQUEST_READ: self._on_param_request_read,
            M.MAVLINK_MSG_ID_PARAM_SET: self._on_param_set,
            M.MAVLINK_MSG_ID_TIMESYNC: self._on_timesync,
            M.MAVLINK_MSG_ID_PING: self._on_ping,
            M.MAVLINK_MSG_ID_MISSION_REQUEST_LIST: self._on_mission_request_list,
            M.MAVLINK_MSG_ID_MISSION_CLEAR_ALL: self._on_mission_clear_all,
            M.MAVLINK_MSG_ID_MISSION_COUNT: self._on_mission_count,
            M.MAVLINK_MSG_ID_SETUP_SIGNING: self._on_setup_signing,
            M.MAVLINK_MSG_ID_FILE_TRANSFER_PROTOCOL: self._on_ftp,
            M.MAVLINK_MSG_ID_LOG_REQUEST_LIST: self._on_log_request_list,
            M.MAVLINK_MSG_ID_LOG_REQUEST_DATA: self._on_log_request_data,
            M.MAVLINK_MSG_ID_LOG_REQUEST_END: self._on_log_request_end,
            M.MAVLINK_MSG_ID_LOG_ERASE: self._on_log_erase,
        }

    # ----------------------------------------------------------------- transport-facing API
    def receive_data(self, data: bytes, now_s: float) -> None:
        for msg in self.codec.decode(data, self._unix(now_s)):
            self._dispatch(msg, now_s)

    def data_to_send(self) -> bytes:
        out = b"".join(self._out)
        self._out.clear()
        return out

    def datagrams_to_send(self) -> list[bytes]:
        out = self._out
        self._out = []
        return out

    def next_deadline(self) -> float:
        due = min(self._heartbeat_due_s, self._param_due_s)
        if self._announce or self.logs.active:
            return -math.inf
        if self._statustext:
            due = min(due, self._statustext_due_s)
        for s in self._streams.values():
            if s.next_due_s < due:
                due = s.next_due_s
        return due

    def handle_timer(self, now_s: float) -> None:
        if now_s >= self._heartbeat_due_s:
            self._send(self._heartbeat(), now_s)
            self._heartbeat_due_s += 1.0 / HEARTBEAT_HZ
            if self._heartbeat_due_s <= now_s:
                self._heartbeat_due_s = now_s + 1.0 / HEARTBEAT_HZ
        if self._statustext and now_s >= self._statustext_due_s:
            while self._statustext:
                sev, text = self._statustext.popleft()
                self._emit_statustext(sev, text, now_s)
            self._statustext_due_s = now_s + 1.0 / STATUSTEXT_HZ
        elif not self._statustext and self._statustext_due_s < now_s:
            self._statustext_due_s = now_s
        if now_s >= self._param_due_s:
            self._param_burst(now_s)
        if self._announce:
            names = self.params.names()
            index = {n: i for i, n in enumerate(names)} if len(self._announce) > 1 else None
            for name in self._announce:
                i = index[name] if index is not None else list(names).index(name)
                self._send(self._param_value(name, i, len(names)), now_s)
            self._announce.clear()
        if self.logs.active:
            self._send_logs(now_s)
        status = cv = None
        for s in self._streams.values():
            if now_s < s.next_due_s:
                continue
            if s.msg_id in _NEEDS_STACK_VIEWS and status is None:
                status = self.stack.status()
                cv = self.stack.controller_view()
            msg = self._build(s.msg_id, now_s, status, cv)
            if msg is not None:
                self._send(msg, now_s)
            interval = 1.0 / (s.rate_hz * self._rate_mult)
            s.next_due_s += interval
            if s.next_due_s <= now_s:
                s.next_due_s = now_s + interval

    def announce_param(self, name: str) -> None:
        """A parameter changed (on another link or inside the SITL): send its PARAM_VALUE.

        The link whose PARAM_SET caused the change answers with its own echo instead.
        """
        if name != self._setting_param and name not in self._announce:
            self._announce.append(name)

    def queue_statustext(self, severity: Severity | int, text: str) -> None:
        """Queue a STATUSTEXT on this link (the 20 Hz STATUSTEXT stream sends it)."""
        self._statustext.append((int(severity), text))

    @property
    def rate_multiplier(self) -> float:
        return self._rate_mult

    def stream_rates_hz(self) -> dict[int, float]:
        """Effective rates (nominal x link multiplier) of the streams now configured."""
        return {i: r * self._rate_mult for i, r in self._rates.items()}

    # ----------------------------------------------------------------- internals
    def _unix(self, now_s: float) -> float | None:
        return self.config.unix_time_at_boot_s + now_s if self._signing_key is not None else None

    def _make_codec(self, key: bytes | None) -> MavCodec:
        signing = SigningConfig(secret_key=key, link_id=self.config.signing_link_id) if key else None
        return MavCodec(self.config.system_id, self.config.component_id, signing)

    def _send(self, msg: M.MAVLink_message, now_s: float) -> None:
        self._out.append(self.codec.encode(msg, self._unix(now_s)))

    def _rebuild_streams(self, now_s: float) -> None:
        # PX4's streams count in the link budget by get_size(), 0 while their topic was never
        # published: RC_CHANNELS only once an RC receiver delivered input_rc
        budgeted = {k: v for k, v in self._rates.items() if k != M.MAVLINK_MSG_ID_RC_CHANNELS or self._rc_input is not None}
        self._rate_mult = rate_multiplier(budgeted, self.config.datarate_b_s, flow_control=self.config.flow_control)
        old = self._streams
        self._streams = {}
        for msg_id, hz in self._rates.items():
            if hz <= 0:
                continue
            prev = old.get(msg_id)
            due = prev.next_due_s if prev is not None else now_s
            self._streams[msg_id] = StreamState(msg_id, hz, min(due, now_s + 1.0 / (hz * self._rate_mult)))

    def _param(self, name: str, default: float) -> float:
        try:
            return float(self.params.get(name))
        except (KeyError, ValueError, TypeError):
            return default

    def _dispatch(self, msg: M.MAVLink_message, now_s: float) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if src == (self.sysid, self.compid):
            return  # our own messages echoed back (PX4 ignores them)
        self.components_seen.add(src)
        handler = self._handlers.get(msg.get_msgId())
        if handler is None:
            self.stats.unknown_messages += 1
            mid = msg.get_msgId()
            self.stats.unknown_by_id[mid] = self.stats.unknown_by_id.get(mid, 0) + 1
            return
        self.stats.messages_handled += 1
        try:
            handler(msg, now_s)
        except Exception as exc:
            # Wire input must never stop the simulation, even when it exposes a bug behind the
            # handler (ours or the flight stack's): count it and say so on the link, loudly.
            self.stats.handler_errors += 1
            self.stats.last_handler_error = f"{msg.get_type()}: {type(exc).__name__}: {exc}"
            self._statustexts([(Severity.CRITICAL, f"SITL internal error on {msg.get_type()}: {type(exc).__name__}")])

    def _reject(self, reason: str) -> None:
        self.stats.rejected_by_reason[reason] = self.stats.rejected_by_reason.get(reason, 0) + 1

    # ----------------------------------------------------------------- heartbeat / statustext
    def _heartbeat(self) -> M.MAVLink_message:
        st = self.stack.status()
        base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if st.armed:
            base |= M.MAV_MODE_FLAG_SAFETY_ARMED
        if st.control_manual_enabled:
            base |= M.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if st.control_attitude_enabled:
            base |= M.MAV_MODE_FLAG_STABILIZE_ENABLED
        if st.control_auto_enabled:
            base |= M.MAV_MODE_FLAG_AUTO_ENABLED | M.MAV_MODE_FLAG_GUIDED_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
        if st.termination:
            system_status = M.MAV_STATE_FLIGHT_TERMINATION
        elif st.armed:
            system_status = M.MAV_STATE_CRITICAL if st.failsafe else M.MAV_STATE_ACTIVE
        elif st.calibrating:
            system_status = M.MAV_STATE_CALIBRATING
        elif st.prearm_ok:
            system_status = M.MAV_STATE_STANDBY
        else:
            system_status = M.MAV_STATE_UNINIT
        mav_type = int(self._param("MAV_TYPE", 2))
        return M.MAVLink_heartbeat_message(
            mav_type, M.MAV_AUTOPILOT_PX4, base, custom_mode_of(st.nav_state), system_status, 3
        )

    def _emit_statustext(self, severity: int, text: str, now_s: float) -> None:
        raw = text.encode("ascii", errors="replace")
        if len(raw) <= STATUSTEXT_CHUNK:
            self._send(M.MAVLink_statustext_message(severity, raw, 0, 0), now_s)
            return
        self._statustext_id = self._statustext_id % 65535 + 1
        chunks = [raw[i : i + STATUSTEXT_CHUNK] for i in range(0, len(raw), STATUSTEXT_CHUNK)]
        for seq, chunk in enumerate(chunks[:255]):
            self._send(M.MAVLink_statustext_message(severity, chunk, self._statustext_id, seq), now_s)

    def _statustexts(self, messages: tuple[tuple[Severity, str], ...] | list[tuple[Severity, str]]) -> None:
        for sev, text in messages:
            if self._statustext_sink is not None:
                self._statustext_sink(sev, text)
            else:
                self.queue_statustext(sev, text)

    # ----------------------------------------------------------------- streams
    def _build(self, msg_id: int, now_s: float, status, cv) -> M.MAVLink_message | None:
        tel = self.telemetry
        est = tel.estimate
        if msg_id == M.MAVLINK_MSG_ID_ATTITUDE:
            return tm.attitude(now_s, est)
        if msg_id == M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION:
            return tm.attitude_quaternion(now_s, est)
        if msg_id == M.MAVLINK_MSG_ID_HIGHRES_IMU:
            return tm.highres_imu(now_s, tel.imu, est)
        if msg_id == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
            return tm.local_position_ned(now_s, est)
        if msg_id == M.MAVLINK_MSG_ID_ODOMETRY:
            return tm.odometry(now_s, est)
        if msg_id == M.MAVLINK_MSG_ID_TIMESYNC:
            return M.MAVLink_timesync_message(0, int(now_s * 1e9))
        if msg_id == M.MAVLINK_MSG_ID_ATTITUDE_TARGET:
            return tm.attitude_target(now_s, cv)
        if msg_id == M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED:
            return tm.position_target_local_ned(now_s, cv)
        if msg_id == M.MAVLINK_MSG_ID_SYS_STATUS:
            return tm.sys_status(status, tel, 0, self.codec.stats.bad_frames & 0xFFFF)
        if msg_id == M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE:
            return tm.extended_sys_state(status)
        if msg_id == M.MAVLINK_MSG_ID_ESTIMATOR_STATUS:
            return tm.estimator_status(now_s, est)
        if msg_id == M.MAVLINK_MSG_ID_BATTERY_STATUS:
            return tm.battery_status(tel)
        if msg_id == M.MAVLINK_MSG_ID_HOME_POSITION:
            return tm.home_position(status, est)
        if msg_id == M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            return tm.global_position_int(now_s, est, self._home_alt(status, est))
        if msg_id == M.MAVLINK_MSG_ID_GPS_RAW_INT:
            return tm.gps_raw_int(now_s, est)
        if msg_id == M.MAVLINK_MSG_ID_VFR_HUD:
            return tm.vfr_hud(est, cv)
        if msg_id == M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS:
            return tm.actuator_output_status(now_s, cv)
        if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
            return self._heartbeat()
        if msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION:
            return self._autopilot_version()
        if msg_id == M.MAVLINK_MSG_ID_RC_CHANNELS:
            rc = self._rc_input
            if rc is None or now_s - self._rc_input_s > RC_INPUT_FRESH_S:
                return None   # no receiver delivering: PX4 sends RC_CHANNELS only on input_rc updates
            return tm.rc_channels(now_s, rc)
        return None

    def on_rc_input(self, sticks: ManualControl, now_s: float) -> None:
        """The RC receiver's newest sticks (the SITL's safety pilot, ``Simulator.set_rc``): what
        ``input_rc`` carries, streamed as RC_CHANNELS."""
        first = self._rc_input is None
        self._rc_input = sticks
        self._rc_input_s = now_s
        if first:
            self._rebuild_streams(now_s)   # input_rc advertised: RC_CHANNELS now in the budget

    def _home_alt(self, status, est) -> float:
        if est is None:
            return 0.0
        if status.home_set and status.home_position_ned_m is not None:
            return est.ref_alt_m - float(status.home_position_ned_m[2])
        return est.ref_alt_m

    def _autopilot_version(self) -> M.MAVLink_message:
        uid = 0x5349544C00000000 + (self.sysid - 1)
        return M.MAVLink_autopilot_version_message(
            PX4_CAPABILITIES, PX4_FLIGHT_SW_VERSION, 0, 0, 0,
            [0] * 8, [0] * 8, [0] * 8, 0, 0, uid, [0] * 18,
        )

    # ----------------------------------------------------------------- commands
    def _target_ok(self, command: int, target_system: int, target_component: int) -> bool:
        if command in _BROADCAST_TARGET_OK:
            return target_system in (0, self.sysid)
        return target_system == self.sysid and target_component in (self.compid, 0)

    def _on_command_long(self, msg: M.MAVLink_message, now_s: float) -> None:
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self._command(msg, msg.command, params, msg.target_system, msg.target_component, now_s, is_long=True)

    def _on_command_int(self, msg: M.MAVLink_message, now_s: float) -> None:
        global_frames = (M.MAV_FRAME_GLOBAL, M.MAV_FRAME_GLOBAL_RELATIVE_ALT, M.MAV_FRAME_GLOBAL_INT,
                         M.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, M.MAV_FRAME_GLOBAL_TERRAIN_ALT,
                         M.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT)
        scale = 1e-7 if msg.frame in global_frames else 1.0
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x * scale, msg.y * scale, msg.z)
        self._command(msg, msg.command, params, msg.target_system, msg.target_component, now_s, is_long=False)

    def _command(self, msg, command: int, params: tuple[float, ...], ts: int, tc: int, now_s: float, is_long: bool) -> None:
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        if not self._target_ok(command, ts, tc):
            self.stats.commands_ignored_target += 1
            return
        self.stats.commands += 1
        if is_long and (params[4] == INT32_MAX_F or params[5] == INT32_MAX_F):
            self._ack(command, MavResult.DENIED, src, now_s)
            return
        if command in _MAVLINK_MODULE_COMMANDS:
            # Answered by the MAVLink module itself and idempotent: a retry is answered in full
            # (the requested message again), as PX4 does.
            self._ack(command, self._mavlink_command(command, params, now_s), src, now_s)
            return
        if getattr(msg, "confirmation", 0):
            self.stats.commands_retried += 1
        p1, p2, p3, p4, p5, p6, p7 = params
        vc = VehicleCommand(command, p1, p2, p3, p4, p5, p6, p7, source_system=src[0], source_component=src[1],
                            from_external=True)
        result = self.stack.handle_command(vc, now_s)
        self._statustexts(result.messages)
        self._ack(command, result.result, src, now_s)

    def _ack(self, command: int, result: int, src: tuple[int, int], now_s: float) -> None:
        self._send(M.MAVLink_command_ack_message(command, int(result), 0, 0, src[0], src[1]), now_s)

    def _mavlink_command(self, command: int, params: tuple[float, ...], now_s: float) -> MavResult:
        if command == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            return self._set_message_interval(params, now_s)
        if command == M.MAV_CMD_GET_MESSAGE_INTERVAL:
            if not math.isfinite(params[0]):
                return MavResult.FAILED
            msg_id = int(round(params[0]))
            if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT:
                interval = int(1e6 / HEARTBEAT_HZ)
            elif msg_id in self._streams:
                interval = int(round(1e6 / self._streams[msg_id].rate_hz))
            else:
                interval = -1
            self._send(M.MAVLink_message_interval_message(msg_id & 0xFFFF, interval), now_s)
            return MavResult.ACCEPTED
        legacy = LEGACY_REQUESTS.get(command)
        if legacy is not None:
            return self._request_message(legacy, now_s)
        if not math.isfinite(params[0]):
            return MavResult.DENIED
        return self._request_message(int(round(params[0])), now_s)

    def _set_message_interval(self, params: tuple[float, ...], now_s: float) -> MavResult:
        p1, p2, p3, p4, _p5, _p6, p7 = params
        for extra in (p3, p4, p7):
            if not (math.isnan(extra) or extra == 0.0):
                return MavResult.FAILED
        if not (math.isfinite(p1) and math.isfinite(p2)):
            return MavResult.FAILED
        msg_id = int(round(p1))
        if msg_id == M.MAVLINK_MSG_ID_HEARTBEAT or msg_id not in STREAMABLE:
            return MavResult.FAILED
        if p2 < 0:
            self._rates.pop(msg_id, None)
        elif p2 == 0:
            default = default_rates(self.config.mode).get(msg_id)
            if default is None:
                self._rates.pop(msg_id, None)
            else:
                self._rates[msg_id] = default
        else:
            self._rates[msg_id] = 1e6 / p2
            self._streams.pop(msg_id, None)  # restart its phase: first message at now
        self._rebuild_streams(now_s)
        return MavResult.ACCEPTED

    def _request_message(self, msg_id: int, now_s: float) -> MavResult:
        status = self.stack.status()
        cv = self.stack.controller_view()
        if msg_id == M.MAVLINK_MSG_ID_AUTOPILOT_VERSION or msg_id == M.MAVLINK_MSG_ID_HEARTBEAT or msg_id in STREAMABLE:
            msg = self._build(msg_id, now_s, status, cv)
            if msg is None:
                return MavResult.DENIED
            self._send(msg, now_s)
            return MavResult.ACCEPTED
        return MavResult.DENIED

    def _on_set_mode(self, msg: M.MAVLink_message, now_s: float) -> None:
        if msg.target_system != self.sysid:
            self.stats.commands_ignored_target += 1
            return
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        main = (msg.custom_mode >> 16) & 0xFF
        sub = (msg.custom_mode >> 24) & 0xFF
        vc = VehicleCommand(M.MAV_CMD_DO_SET_MODE, float(msg.base_mode), float(main), float(sub),
                            source_system=src[0], source_component=src[1])
        result = self.stack.handle_command(vc, now_s)
        self._statustexts(result.messages)
        self._ack(M.MAV_CMD_DO_SET_MODE, result.result, src, now_s)

    # ----------------------------------------------------------------- setpoints / RC / GCS
    def _setpoint_target_ok(self, msg) -> bool:
        if int(self._param("MAV_FWDEXTSP", 1)) != 1:
            return False
        return msg.target_system in (self.sysid, 0) and msg.target_component in (self.compid, 0)

    def _deliver(self, res, now_s: float) -> None:
        if isinstance(res, Decoded):
            self.stats.setpoints_accepted += 1
            self.stack.on_offboard_setpoint(res.ocm, res.setpoint, now_s)
            if self._setpoint_sink is not None:
                self._setpoint_sink(res.ocm, res.setpoint, now_s)
            return
        self.stats.setpoints_rejected += 1
        if res.non_finite:
            self.stats.setpoints_non_finite += 1
        self._reject(res.reason)
        if res.statustext:
            self._statustexts([(Severity.ERROR, res.statustext)])

    def _on_set_attitude_target(self, msg: M.MAVLink_message, now_s: float) -> None:
        if not self._setpoint_target_ok(msg):
            self.stats.setpoints_ignored_target += 1
            return
        thrust_body = getattr(msg, "thrust_body", None) or (0.0, 0.0, 0.0)
        res = decode_attitude_target(
            msg.type_mask, msg.q, (msg.body_roll_rate, msg.body_pitch_rate, msg.body_yaw_rate),
            msg.thrust, thrust_body, int(self._param("MAV_TYPE", 2)), now_s,
        )
        self._deliver(res, now_s)

    def _on_set_position_target_local_ned(self, msg: M.MAVLink_message, now_s: float) -> None:
        if not self._setpoint_target_ok(msg):
            self.stats.setpoints_ignored_target += 1
            return
        est = self.telemetry.estimate
        res = decode_position_target_local_ned(
            msg.coordinate_frame, msg.type_mask, (msg.x, msg.y, msg.z), (msg.vx, msg.vy, msg.vz),
            (msg.afx, msg.afy, msg.afz), msg.yaw, msg.yaw_rate,
            est.q_wxyz if est is not None else None, now_s,
        )
        self._deliver(res, now_s)

    def _on_manual_control(self, msg: M.MAVLink_message, now_s: float) -> None:
        if msg.target != self.sysid:
            self.stats.ignored_other_system += 1
            return
        def axis(v: int) -> float:
            return max(-1.0, min(1.0, v / 1000.0))
        manual = ManualControl(
            time_s=now_s, roll=axis(msg.y), pitch=axis(msg.x), yaw=axis(msg.r),
            throttle=max(0.0, min(1.0, msg.z / 1000.0)),
        )
        self.stack.on_manual_control(manual, now_s)

    def _on_heartbeat(self, msg: M.MAVLink_message, now_s: float) -> None:
        self.stack.on_gcs_heartbeat(msg.get_srcSystem(), msg.type, now_s)

    # ----------------------------------------------------------------- params
    def _param_value(self, name: str, index: int, count: int) -> M.MAVLink_message:
        is_int = int(self.params.type_of(name)) == pp.MAV_PARAM_TYPE_INT32
        value, ptype = pp.encode_value(self.params.get(name), is_int)
        return M.MAVLink_param_value_message(name.encode("ascii"), value, ptype, count, index)

    def _on_param_request_list(self, msg: M.MAVLink_message, now_s: float) -> None:
        if msg.target_system != self.sysid or msg.target_component not in (self.compid, 0):
            self.stats.param_errors += 1
            return
        self._param_index = -1 if int(self._param("MAV_HASH_CHK_EN", 1)) else 0
        self._param_due_s = now_s
        self._param_burst(now_s)

    def _param_burst(self, now_s: float) -> None:
        names = self.params.names()
        count = len(names)
        for _ in range(self.config.param_burst):
            idx = self._param_index
            if idx is None or idx >= count:
                self._param_index = None
                self._param_due_s = math.inf
                return
            if idx == -1:
                value = pp.uint_to_float_bytewise(self.params.hash_check())
                self._send(M.MAVLink_param_value_message(pp.HASH_CHECK_NAME.encode(), value, pp.MAV_PARAM_TYPE_UINT32, count, pp.HASH_CHECK_INDEX), now_s)
            else:
                self._send(self._param_value(names[idx], idx, count), now_s)
            self._param_index = idx + 1
        self._param_due_s = now_s + self.config.param_burst_period_s

    def _on_param_request_read(self, msg: M.MAVLink_message, now_s: float) -> None:
        if msg.target_system != self.sysid or msg.target_component not in (self.compid, 0):
            self.stats.param_errors += 1
            return
        names = self.params.names()
        if msg.param_index >= 0:
            if msg.param_index >= len(names):
                self.stats.param_errors += 1
                return
            name = names[msg.param_index]
            index = msg.param_index
        else:
            name = pp.param_id_str(msg.param_id)
            if name == pp.HASH_CHECK_NAME:
                value = pp.uint_to_float_bytewise(self.params.hash_check())
                self._send(M.MAVLink_param_value_message(name.encode(), value, pp.MAV_PARAM_TYPE_UINT32, len(names), pp.HASH_CHECK_INDEX), now_s)
                return
            try:
                index = list(names).index(name)
            except ValueError:
                self.stats.param_errors += 1
                self._statustexts([(Severity.ERROR, f"[pm] unknown param: {name}")])
                return
        self._send(self._param_value(name, index, len(names)), now_s)

    def _on_param_set(self, msg: M.MAVLink_message, now_s: float) -> None:
        if msg.target_system != self.sysid or msg.target_component not in (self.compid, 0):
            self.stats.param_errors += 1
            return
        name = pp.param_id_str(msg.param_id)
        names = self.params.names()
        try:
            index = list(names).index(name)
        except ValueError:
            self.stats.param_errors += 1
            self._statustexts([(Severity.ERROR, f"[pm] unknown param: {name}")])
            return
        self._setting_param = name
        try:
            result = self.params.set(name, pp.decode_set_value(msg.param_value, msg.param_type), msg.param_type)
        finally:
            self._setting_param = None
        if not result.ok:
            # PX4 answers a refused PARAM_SET with a text only; the client's retry times out.
            self.stats.param_errors += 1
            self._statustexts([(Severity.INFO, result.message)])
            return
        self._send(self._param_value(name, index, len(names)), now_s)

    # ----------------------------------------------------------------- small protocols
    def _on_timesync(self, msg: M.MAVLink_message, now_s: float) -> None:
        if msg.tc1 == 0:
            self._send(M.MAVLink_timesync_message(int(now_s * 1e9), msg.ts1), now_s)

    def _on_ping(self, msg: M.MAVLink_message, now_s: float) -> None:
        if msg.target_system == 0 and msg.target_component == 0:
            self._send(M.MAVLink_ping_message(msg.time_usec, msg.seq, msg.get_srcSystem(), msg.get_srcComponent()), now_s)

    def _mission_target_ok(self, msg) -> bool:
        return msg.target_system == self.sysid and msg.target_component in (self.compid, 0)

    def _on_mission_request_list(self, msg: M.MAVLink_message, now_s: float) -> None:
        if self._mission_target_ok(msg):
            self._send(M.MAVLink_mission_count_message(msg.get_srcSystem(), msg.get_srcComponent(), 0, msg.mission_type), now_s)

    def _on_mission_clear_all(self, msg: M.MAVLink_message, now_s: float) -> None:
        if self._mission_target_ok(msg):
            self._send(M.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(), M.MAV_MISSION_ACCEPTED, msg.mission_type), now_s)

    def _on_mission_count(self, msg: M.MAVLink_message, now_s: float) -> None:
        # This SITL flies offboard only: a mission upload is refused (PX4 would accept it).
        if self._mission_target_ok(msg):
            result = M.MAV_MISSION_ACCEPTED if msg.count == 0 else M.MAV_MISSION_UNSUPPORTED
            self._send(M.MAVLink_mission_ack_message(msg.get_srcSystem(), msg.get_srcComponent(), result, msg.mission_type), now_s)

    def _on_ftp(self, msg: M.MAVLink_message, now_s: float) -> None:
        if msg.target_system not in (0, self.sysid) or msg.target_component not in (0, self.compid):
            return
        payload = bytes(msg.payload)
        seq, session, opcode = struct.unpack_from("<HBB", payload, 0)
        if opcode in (_FTP_TERMINATE, _FTP_RESET):
            reply_op, size, data = _FTP_ACK, 0, b""
        else:
            err = _FTP_ERR_FILE_NOT_FOUND if opcode in _FTP_FILE_OPS else _FTP_ERR_UNKNOWN_COMMAND
            reply_op, size, data = _FTP_NAK, 1, bytes([err])
        body = struct.pack("<HBBBBBBI", (seq + 1) & 0xFFFF, session, reply_op, size, opcode, 0, 0, 0) + data
        body = body.ljust(251, b"\x00")
        self._send(M.MAVLink_file_transfer_protocol_message(0, msg.get_srcSystem(), msg.get_srcComponent(), list(body)), now_s)

    # ----------------------------------------------------------------- log download
    def _on_log_request_list(self, msg: M.MAVLink_message, now_s: float) -> None:
        self.logs.request_list(msg.start, msg.end)

    def _on_log_request_data(self, msg: M.MAVLink_message, now_s: float) -> None:
        self.logs.request_data(msg.id, msg.ofs, msg.count)

    def _on_log_request_end(self, msg: M.MAVLink_message, now_s: float) -> None:
        self.logs.request_end()

    def _on_log_erase(self, msg: M.MAVLink_message, now_s: float) -> None:
        self.logs.erase()

    def _send_logs(self, now_s: float) -> None:
        """PX4 fills the link's free transmit buffer (<= 256 KiB a pass): here the link budget."""
        rate = self.config.datarate_b_s
        if rate is None:
            budget = float(MAX_BYTES_BURST)
        else:
            last = self._log_budget_t
            self._log_budget = min(self._log_budget + rate * (now_s - last if last is not None else 0.004),
                                   float(MAX_BYTES_BURST))
            budget = self._log_budget
        self._log_budget_t = now_s
        sent = 0
        for m in self.logs.produce(int(budget)):
            frame = self.codec.encode(m, self._unix(now_s))
            self._out.append(frame)
            sent += len(frame)
        if rate is not None:
            self._log_budget = max(0.0, self._log_budget - sent)
        if not self.logs.active:
            self._log_budget_t = None

    def _on_setup_signing(self, msg: M.MAVLink_message, now_s: float) -> None:
        if not self.config.accept_setup_signing or msg.target_system != self.sysid:
            return
        if self.stack.status().armed:
            self._statustexts([(Severity.WARNING, "Signing key change rejected while armed")])
            return
        key = bytes(msg.secret_key)
        if self._signing_key is not None and not getattr(msg, "_signed", False):
            return  # change/disable must be signed with the current key
        new_key = None if (not any(key) and msg.initial_timestamp == 0) else key
        # PX4 keeps one key for the whole autopilot: it applies to every link.
        if self._signing_sink is not None:
            self._signing_sink(new_key)
        else:
            self.set_signing_key(new_key)

    def set_signing_key(self, key: bytes | None) -> None:
        """Sign (and require signatures) with ``key`` from now on; ``None`` turns signing off."""
        self._signing_key = key
        self.codec = self._make_codec(key)
