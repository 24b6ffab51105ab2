"""Protocol tests of the PX4 MAVLink server against a fake flight stack, time advanced by hand."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as M

from sitl.mavlink_server import LinkMode, ServerConfig
from sitl.mavlink_server import param_protocol as pp
from sitl.mavlink_server.streams import ONBOARD_RATES_HZ, datarate_bytes_s, frame_size_bytes
from sitl.px4.interface import (
    AttitudeSetpoint,
    ManualControl,
    MavResult,
    RatesSetpoint,
    TrajectorySetpoint,
)
from uamctl.mavlink.px4_modes import NavState

NAN = float("nan")


def crc_x25(data: bytes, crc: int = 0xFFFF) -> int:
    """CRC-16/MCRF4XX as the MAVLink spec defines it (written from the spec, not pymavlink)."""
    for b in data:
        tmp = b ^ (crc & 0xFF)
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


def cmd_long(command, p=(NAN,) * 7, ts=1, tc=1, confirmation=0):
    return M.MAVLink_command_long_message(ts, tc, command, confirmation, *p)


def of_type(msgs, name):
    return [m for m in msgs if m.get_type() == name]


def statustexts(msgs):
    """STATUSTEXT texts with MAVLink 2 chunks (same id, chunk_seq 0..n) joined."""
    out, chunks = [], {}
    for m in of_type(msgs, "STATUSTEXT"):
        if m.id == 0:
            out.append((m.severity, m.text))
        else:
            chunks.setdefault(m.id, []).append((m.chunk_seq, m.severity, m.text))
    for parts in chunks.values():
        parts.sort()
        out.append((parts[0][1], "".join(p[2] for p in parts)))
    return out


# ------------------------------------------------------------------ heartbeat
def test_heartbeat_bytes_match_hand_built_frame(make_rig):
    rig = make_rig(nav_state=NavState.OFFBOARD, armed=True, attitude_enabled=False, auto_enabled=False)
    rig.server.handle_timer(0.0)
    frame = rig.server.datagrams_to_send()[0]
    payload = struct.pack("<IBBBBB", 6 << 16, 2, 12, 1 | 128, 4, 3)
    header = bytes([0xFD, len(payload), 0, 0, 0, 1, 1, 0, 0, 0])
    crc = crc_x25(header[1:] + payload + bytes([50]))   # HEARTBEAT crc_extra = 50
    assert frame == header + payload + struct.pack("<H", crc)


@pytest.mark.parametrize(
    ("nav", "armed", "att", "auto", "failsafe", "base", "custom", "status"),
    [
        (NavState.OFFBOARD, True, False, False, False, 129, 393216, 4),
        (NavState.OFFBOARD, True, True, False, False, 145, 393216, 4),
        (NavState.AUTO_LOITER, True, True, True, True, 157, 50593792, 5),
        (NavState.AUTO_LOITER, False, True, True, False, 29, 50593792, 3),
    ],
)
def test_heartbeat_fields_per_px4_rules(make_rig, nav, armed, att, auto, failsafe, base, custom, status):
    rig = make_rig(nav_state=nav, armed=armed, attitude_enabled=att, auto_enabled=auto, failsafe=failsafe)
    hb = of_type(rig.run(0.5), "HEARTBEAT")[0]
    assert (hb.type, hb.autopilot, hb.base_mode, hb.custom_mode, hb.system_status) == (2, 12, base, custom, status)
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == 1


def test_heartbeat_unarmable_is_uninit(make_rig):
    rig = make_rig(prearm_ok=False)
    assert of_type(rig.run(0.1), "HEARTBEAT")[0].system_status == M.MAV_STATE_UNINIT


def test_heartbeat_exactly_1hz_and_onboard_rates(make_rig):
    rig = make_rig()
    msgs = rig.run(10.0)   # [0, 10): t = 0 .. 9.99
    counts = {}
    for m in msgs:
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    assert counts["HEARTBEAT"] == 10
    expected = {"ATTITUDE": 1000, "HIGHRES_IMU": 500, "ATTITUDE_QUATERNION": 500, "LOCAL_POSITION_NED": 300,
                "ODOMETRY": 300, "GLOBAL_POSITION_INT": 500, "TIMESYNC": 100, "ATTITUDE_TARGET": 100,
                "POSITION_TARGET_LOCAL_NED": 100, "SYS_STATUS": 50, "EXTENDED_SYS_STATE": 50,
                "ESTIMATOR_STATUS": 10, "BATTERY_STATUS": 5, "HOME_POSITION": 5, "GPS_RAW_INT": 80}
    for name, n in expected.items():
        assert abs(counts.get(name, 0) - n) <= 1, (name, counts.get(name))
    assert "ACTUATOR_OUTPUT_STATUS" not in counts


def test_normal_mode_rates(make_rig):
    rig = make_rig(ServerConfig(mode=LinkMode.NORMAL))
    counts = {}
    for m in rig.run(10.0):
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    assert abs(counts["ATTITUDE"] - 150) <= 1
    assert abs(counts["LOCAL_POSITION_NED"] - 10) <= 1
    assert "HIGHRES_IMU" not in counts and "ODOMETRY" not in counts and "TIMESYNC" not in counts


def test_link_budget_scaling_57600_vs_921600(make_rig):
    fast = make_rig(ServerConfig(datarate_b_s=datarate_bytes_s(0, 921600)))
    slow = make_rig(ServerConfig(datarate_b_s=datarate_bytes_s(0, 57600)))
    # RC_CHANNELS counts only once an RC receiver delivered (PX4's get_size() is 0 before)
    nominal = sum(frame_size_bytes(i) * hz for i, hz in ONBOARD_RATES_HZ.items() if i != M.MAVLINK_MSG_ID_RC_CHANNELS)
    const = frame_size_bytes(M.MAVLINK_MSG_ID_HEARTBEAT) * 1.0
    assert fast.server.rate_multiplier == pytest.approx(1.0)   # 46080 B/s > nominal
    assert nominal < 46080
    assert slow.server.rate_multiplier == pytest.approx((2880 - const) / nominal)
    # And what goes on the wire over 10 s fits the 2880 B/s budget.
    sent = 0
    end = 10.0
    while slow.server.next_deadline() < end:
        slow.now = slow.server.next_deadline()
        slow.server.handle_timer(slow.now)
        sent += len(slow.server.data_to_send())
    assert 0.8 * 2880 * 10 < sent < 1.02 * 2880 * 10
    slow.server.on_rc_input(ManualControl(slow.now, 0.0, 0.0, 0.0, 0.0), slow.now)
    rc = frame_size_bytes(M.MAVLINK_MSG_ID_RC_CHANNELS) * 20.0
    assert slow.server.rate_multiplier == pytest.approx((2880 - const) / (nominal + rc))


def test_rc_channels_stream_only_while_the_receiver_delivers(make_rig):
    """PX4 streams RC_CHANNELS (Onboard set, 20 Hz) from input_rc, so only while an RC receiver
    delivers: the SITL's safety pilot's sticks in PX4's default channel map, µs."""
    rig = make_rig()
    assert not [m for m in rig.run(1.0) if m.get_type() == "RC_CHANNELS"]   # no RC: none
    got = []
    for _ in range(100):   # 2 s of a 50 Hz receiver: roll right, throttle a quarter, yaw left
        rig.server.on_rc_input(ManualControl(rig.now, 0.5, 0.0, -1.0, 0.25), rig.now)
        got += [m for m in rig.run(0.02) if m.get_type() == "RC_CHANNELS"]
    assert abs(len(got) - 40) <= 1
    m = got[-1]
    assert m.chancount == 8 and (m.chan1_raw, m.chan2_raw, m.chan3_raw, m.chan4_raw) == (1750, 1500, 1250, 1000)
    assert m.chan5_raw == 1500 and m.chan9_raw == m.chan18_raw == 65535 and m.rssi == 255
    rig.run(0.15)   # the receiver falls silent: its last input stays fresh for 0.1 s
    assert not [m for m in rig.run(1.0) if m.get_type() == "RC_CHANNELS"]


# ------------------------------------------------------------------ commands
def test_arm_accepted_ack_to_source(make_rig):
    rig = make_rig()
    acks = of_type(rig.send(cmd_long(400, (1, 0, NAN, NAN, NAN, NAN, NAN))), "COMMAND_ACK")
    assert [(a.command, a.result, a.target_system, a.target_component) for a in acks] == [(400, 0, 245, 190)]
    assert rig.stack.armed


def test_arm_denied_statustext(make_rig):
    rig = make_rig(next_result=MavResult.TEMPORARILY_REJECTED)
    out = rig.send(cmd_long(400, (1, 0, NAN, NAN, NAN, NAN, NAN)))
    assert of_type(out, "COMMAND_ACK")[0].result == 1
    assert statustexts(rig.run(0.1)) == [(2, "Arming denied: Resolve system health failures first")]


@pytest.mark.parametrize(("ts", "tc"), [(2, 1), (0, 1), (1, 2), (1, 195)])
def test_commands_for_others_ignored_without_ack(make_rig, ts, tc):
    rig = make_rig()
    assert rig.send(cmd_long(400, (1, 0, NAN, NAN, NAN, NAN, NAN), ts=ts, tc=tc)) == []
    assert rig.stack.commands == [] and rig.server.stats.commands_ignored_target == 1


def test_broadcast_compid_accepted_and_capabilities_broadcast_sysid(make_rig):
    rig = make_rig()
    assert of_type(rig.send(cmd_long(400, (1, 0) + (NAN,) * 5, tc=0)), "COMMAND_ACK")[0].result == 0
    out = rig.send(cmd_long(520, (1,) + (NAN,) * 6, ts=0, tc=0))
    av = of_type(out, "AUTOPILOT_VERSION")[0]
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
    assert av.capabilities & M.MAV_PROTOCOL_CAPABILITY_MAVLINK2
    assert of_type(out, "COMMAND_ACK")[0].result == 0


def test_every_command_copy_executed_no_stale_ack(make_rig):
    """PX4 executes every COMMAND_LONG it receives: an arm retried 0.9 s after a denial (same
    params, confirmation 0 or MAVSDK's incremented one) is checked again, not answered from a cache."""
    rig = make_rig()
    p = (1, 0, NAN, NAN, NAN, NAN, NAN)
    rig.stack.next_result = MavResult.TEMPORARILY_REJECTED
    a1 = of_type(rig.send(cmd_long(400, p)), "COMMAND_ACK")
    rig.stack.next_result = MavResult.ACCEPTED       # the health failure got resolved
    a2 = of_type(rig.send(cmd_long(400, p), dt=0.9), "COMMAND_ACK")
    a3 = of_type(rig.send(cmd_long(400, p, confirmation=1), dt=0.1), "COMMAND_ACK")
    assert [a.result for a in a1 + a2 + a3] == [MavResult.TEMPORARILY_REJECTED, MavResult.ACCEPTED, MavResult.ACCEPTED]
    assert len(rig.stack.commands) == 3 and rig.stack.armed
    assert rig.server.stats.commands_retried == 1


def test_int32_max_params_denied(make_rig):
    rig = make_rig()
    p = (0, 0, 0, 0, float(2**31 - 1), 0, 0)
    assert of_type(rig.send(cmd_long(176, p)), "COMMAND_ACK")[0].result == MavResult.DENIED
    assert rig.stack.commands == []


def test_nan_params_reach_stack_as_nan(make_rig):
    rig = make_rig()
    rig.send(cmd_long(176, (1, 6, 0, NAN, NAN, NAN, NAN)))
    c = rig.stack.commands[0]
    assert (c.command, c.param1, c.param2, c.param3) == (176, 1, 6, 0) and math.isnan(c.param4)


def test_set_mode_becomes_do_set_mode(make_rig):
    rig = make_rig()
    out = rig.send(M.MAVLink_set_mode_message(1, 1, 6 << 16))
    c = rig.stack.commands[0]
    assert (c.command, c.param1, c.param2, c.param3) == (176, 1, 6, 0)
    assert of_type(out, "COMMAND_ACK")[0].command == 176
    rig.send(M.MAVLink_set_mode_message(1, 1, (4 << 16) | (3 << 24)))
    assert (rig.stack.commands[1].param2, rig.stack.commands[1].param3) == (4, 3)


def test_command_int_routed(make_rig):
    rig = make_rig()
    out = rig.send(M.MAVLink_command_int_message(1, 1, 0, 400, 0, 0, 1, 0, 0, 0, 0, 0, 0))
    assert of_type(out, "COMMAND_ACK")[0].result == 0 and rig.stack.armed


# ------------------------------------------------------------------ message intervals
def test_set_message_interval_rules(make_rig):
    rig = make_rig()
    ack = lambda out: of_type(out, "COMMAND_ACK")[0].result  # noqa: E731
    assert ack(rig.send(cmd_long(511, (0, 1e5, 0, 0, 0, 0, 0)))) == MavResult.FAILED       # HEARTBEAT
    assert ack(rig.send(cmd_long(511, (9999, 1e5, 0, 0, 0, 0, 0)))) == MavResult.FAILED    # unknown id
    assert ack(rig.send(cmd_long(511, (30, 1e5, 1, 0, 0, 0, 0)))) == MavResult.FAILED      # p3 != 0
    assert ack(rig.send(cmd_long(511, (30, 1e5, 0, 0, 0, 0, 2)))) == MavResult.FAILED      # p7 != 0
    assert ack(rig.send(cmd_long(511, (30, 1e5, NAN, NAN, NAN, NAN, NAN)))) == MavResult.ACCEPTED
    assert rig.server.stream_rates_hz()[30] == pytest.approx(10.0)
    assert ack(rig.send(cmd_long(511, (375, 2e4, 0, 0, 0, 0, 0)))) == MavResult.ACCEPTED  # ACTUATOR_OUTPUT_STATUS 50 Hz
    assert ack(rig.send(cmd_long(511, (31, -1, 0, 0, 0, 0, 0)))) == MavResult.ACCEPTED   # stop
    counts = {}
    for m in rig.run(2.0):
        counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    assert abs(counts["ATTITUDE"] - 20) <= 1
    assert abs(counts["ACTUATOR_OUTPUT_STATUS"] - 100) <= 1
    assert "ATTITUDE_QUATERNION" not in counts
    assert ack(rig.send(cmd_long(511, (30, 0, 0, 0, 0, 0, 0)))) == MavResult.ACCEPTED    # reset to default
    assert rig.server.stream_rates_hz()[30] == pytest.approx(100.0)


def test_actuator_output_status_pwm(make_rig):
    rig = make_rig(armed=True)
    out = rig.send(cmd_long(512, (375,) + (NAN,) * 6))
    aos = of_type(out, "ACTUATOR_OUTPUT_STATUS")[0]
    assert aos.active == 0b1111 and list(aos.actuator[:4]) == [1500.0] * 4
    assert [m.get_type() for m in out] == ["ACTUATOR_OUTPUT_STATUS", "COMMAND_ACK"]


def test_get_message_interval(make_rig):
    rig = make_rig()
    out = rig.send(cmd_long(510, (30,) + (NAN,) * 6))
    mi = of_type(out, "MESSAGE_INTERVAL")[0]
    assert (mi.message_id, mi.interval_us) == (30, 10000)
    mi = of_type(rig.send(cmd_long(510, (0,) + (NAN,) * 6)), "MESSAGE_INTERVAL")[0]
    assert mi.interval_us == 1000000
    mi = of_type(rig.send(cmd_long(510, (375,) + (NAN,) * 6)), "MESSAGE_INTERVAL")[0]
    assert mi.interval_us == -1


def test_request_message_home_and_denied(make_rig):
    rig = make_rig()
    out = rig.send(cmd_long(512, (242,) + (NAN,) * 6))
    home = of_type(out, "HOME_POSITION")[0]
    assert home.latitude == 473977420 and home.longitude == 85455940 and home.altitude == 489400
    assert of_type(rig.send(cmd_long(512, (9999,) + (NAN,) * 6)), "COMMAND_ACK")[0].result == MavResult.DENIED


# ------------------------------------------------------------------ params
def _param_values(msgs):
    return of_type(msgs, "PARAM_VALUE")


def test_param_request_list_hash_first_then_all(make_rig):
    rig = make_rig()
    first = rig.send(M.MAVLink_param_request_list_message(1, 1))
    pv = _param_values(first + rig.run(1.0))
    assert pv[0].param_id == "_HASH_CHECK" and pv[0].param_index == 65535 and pv[0].param_type == 5
    names = [p.param_id for p in pv[1:]]
    assert names == sorted(rig.params.values)
    assert all(p.param_count == len(names) for p in pv)
    # The hash against a table-driven CRC-32 written here from the polynomial.
    table = []
    for i in range(256):
        c = i
        for _ in range(8):
            c = (c >> 1) ^ 0xEDB88320 if c & 1 else c >> 1
        table.append(c)
    crc = 0
    for n in names:
        raw = n.encode() + (struct.pack("<i", rig.params.get(n)) if rig.params.type_of(n) == 6 else struct.pack("<f", rig.params.get(n)))
        for b in raw:
            crc = table[(crc ^ b) & 0xFF] ^ (crc >> 8)
    assert struct.unpack("<I", struct.pack("<f", pv[0].param_value))[0] == crc


def test_param_int32_bytewise(make_rig):
    rig = make_rig()
    out = _param_values(rig.send(M.MAVLink_param_request_read_message(1, 1, b"SYS_AUTOSTART", -1)))[0]
    assert out.param_type == 6
    assert struct.pack("<f", out.param_value) == struct.pack("<i", 10040)
    out = _param_values(rig.send(M.MAVLink_param_request_read_message(1, 1, b"CAL_ACC0_ID", -1)))[0]
    assert struct.pack("<f", out.param_value) == b"\xff\xff\xff\xff"
    out = _param_values(rig.send(M.MAVLink_param_request_read_message(1, 0, b"", 3)))[0]
    assert out.param_id == sorted(rig.params.values)[3] and out.param_index == 3


def test_param_read_target_rules(make_rig):
    rig = make_rig()
    assert rig.send(M.MAVLink_param_request_read_message(0, 1, b"MAV_TYPE", -1)) == []
    assert rig.send(M.MAVLink_param_request_read_message(1, 5, b"MAV_TYPE", -1)) == []
    assert rig.send(M.MAVLink_param_request_read_message(1, 1, b"NO_SUCH", -1)) == []
    assert rig.server.stats.param_errors == 3


def test_param_set_type_check_and_echo(make_rig):
    rig = make_rig()
    v = struct.unpack("<f", struct.pack("<i", 5))[0]
    echo = _param_values(rig.send(M.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", v, 6)))[0]
    assert rig.params.values["COM_OBL_RC_ACT"] == 5 and struct.pack("<f", echo.param_value) == struct.pack("<i", 5)
    # Wrong type: refused, nothing echoed, a STATUSTEXT.
    assert _param_values(rig.send(M.MAVLink_param_set_message(1, 1, b"COM_OBL_RC_ACT", 3.0, 9))) == []
    assert rig.params.values["COM_OBL_RC_ACT"] == 5
    assert statustexts(rig.run(0.1)) == [(6, "[pm] param types mismatch param: COM_OBL_RC_ACT")]
    echo = _param_values(rig.send(M.MAVLink_param_set_message(1, 1, b"MPC_THR_HOVER", 0.42, 9)))[0]
    assert echo.param_value == pytest.approx(0.42) and echo.param_type == 9
    # Refused by the store: no echo, the store's text, old value kept.
    assert _param_values(rig.send(M.MAVLink_param_set_message(1, 1, b"MPC_THR_HOVER", 0.95, 9))) == []
    assert rig.params.values["MPC_THR_HOVER"] == pytest.approx(0.42)
    assert (6, "[pm] invalid value for param: MPC_THR_HOVER") in statustexts(rig.run(0.1))


def test_bytewise_helpers_roundtrip():
    for v in (0, 1, -1, 10040, 2**31 - 1, -(2**31)):
        assert pp.float_to_int_bytewise(pp.int_to_float_bytewise(v)) == v


# ------------------------------------------------------------------ setpoints
def _att(mask, q=(1, 0, 0, 0), rates=(0.1, 0.2, 0.3), thrust=0.6, ts=1, tc=1):
    return M.MAVLink_set_attitude_target_message(0, ts, tc, mask, list(q), *rates, thrust)


def test_rate_setpoint_mavsdk_style(make_rig):
    rig = make_rig()
    rig.send(_att(128, q=(0, 0, 0, 0)))
    ocm, sp = rig.stack.setpoints[0]
    assert isinstance(sp, RatesSetpoint) and ocm.body_rate and not ocm.attitude
    np.testing.assert_allclose(sp.rates_frd_rad_s, [0.1, 0.2, 0.3], rtol=1e-6)
    np.testing.assert_allclose(sp.thrust_body, [0, 0, -0.6], rtol=1e-6)


def test_rate_setpoint_throttle_ignore_gives_zero_thrust_and_yaw_ignore_nan(make_rig):
    rig = make_rig()
    rig.send(_att(128 | 64 | 4))
    _, sp = rig.stack.setpoints[0]
    np.testing.assert_array_equal(sp.thrust_body, [0, 0, 0])
    assert math.isnan(sp.rates_frd_rad_s[2])


def test_rate_branch_ignores_thrust_body_bit(make_rig):
    rig = make_rig()
    rig.send(_att(128 | 32))
    _, sp = rig.stack.setpoints[0]
    np.testing.assert_allclose(sp.thrust_body, [0, 0, -0.6], rtol=1e-6)


def test_attitude_setpoint_both_flags_mask0(make_rig):
    rig = make_rig()
    q = (math.cos(0.25), 0, 0, math.sin(0.25))
    rig.send(_att(0, q=q))
    ocm, sp = rig.stack.setpoints[0]
    assert isinstance(sp, AttitudeSetpoint) and ocm.attitude and ocm.body_rate
    assert sp.yaw_rate_ff_rad_s == pytest.approx(0.3)
    rig.send(_att(7, q=q))
    ocm, sp = rig.stack.setpoints[1]
    assert ocm.attitude and not ocm.body_rate and math.isnan(sp.yaw_rate_ff_rad_s)


def test_generic_mav_type_gives_zero_thrust(make_rig):
    rig = make_rig()
    rig.params.values["MAV_TYPE"] = 0
    rig.send(_att(128))
    np.testing.assert_array_equal(rig.stack.setpoints[0][1].thrust_body, [0, 0, 0])


def test_nothing_set_and_non_finite_dropped(make_rig):
    rig = make_rig()
    rig.send(_att(128 | 1))
    rig.send(_att(128, thrust=NAN))
    rig.send(_att(128, rates=(float("inf"), 0, 0)))
    assert rig.stack.setpoints == []
    assert rig.server.stats.setpoints_non_finite == 2 and rig.server.stats.setpoints_rejected == 3


def test_setpoint_target_and_fwdextsp(make_rig):
    rig = make_rig()
    rig.send(_att(128, ts=2))
    rig.params.values["MAV_FWDEXTSP"] = 0
    rig.send(_att(128))
    assert rig.stack.setpoints == [] and rig.server.stats.setpoints_ignored_target == 2


def _pos(frame, mask, p=(1, 2, -3), v=(0.5, 0, 0), a=(0, 0, 1), yaw=0.5, yaw_rate=0.1):
    return M.MAVLink_set_position_target_local_ned_message(0, 1, 1, frame, mask, *p, *v, *a, yaw, yaw_rate)


def test_position_masks_mavsdk(make_rig):
    rig = make_rig()
    rig.send(_pos(1, 2552))   # set_position_ned
    ocm, sp = rig.stack.setpoints[0]
    assert isinstance(sp, TrajectorySetpoint) and ocm.position and not ocm.velocity
    np.testing.assert_array_equal(sp.position_ned_m, [1, 2, -3])
    assert np.all(np.isnan(sp.velocity_ned_m_s)) and sp.yaw_rad == 0.5 and math.isnan(sp.yaw_rate_rad_s)
    rig.send(_pos(1, 2503))   # set_velocity_ned
    ocm, sp = rig.stack.setpoints[1]
    assert ocm.velocity and not ocm.position


def test_body_ned_yaw_only_and_any_bit_quirk(make_rig):
    rig = make_rig()
    yaw = math.pi / 2
    q = np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)])
    rig.server.telemetry.estimate = type(rig.server.telemetry.estimate)(
        **{**{f: getattr(rig.server.telemetry.estimate, f) for f in rig.server.telemetry.estimate.__slots__}, "q_wxyz": q}
    )
    rig.send(_pos(8, 1479, v=(1.0, 0.0, 0.2)))   # set_velocity_body
    ocm, sp = rig.stack.setpoints[0]
    assert ocm.velocity and not ocm.position
    np.testing.assert_allclose(sp.velocity_ned_m_s, [0.0, 1.0, 0.2], atol=1e-9)
    assert np.all(np.isnan(sp.position_ned_m))
    # Only VX ignored -> the whole velocity is ignored; acceleration given instead.
    rig.send(_pos(8, 1 | 2 | 4 | 8, a=(1.0, 0, 0)))
    ocm, sp = rig.stack.setpoints[1]
    assert not ocm.velocity and ocm.acceleration
    np.testing.assert_allclose(sp.acceleration_ned_m_s2, [0.0, 1.0, 0.0], atol=1e-9)


@pytest.mark.parametrize("frame", [7, 9, 12, 20])
def test_unsupported_frames_statustext(make_rig, frame):
    rig = make_rig()
    rig.send(_pos(frame, 2552))
    assert rig.stack.setpoints == []
    assert statustexts(rig.run(0.1)) == [(3, f"SET_POSITION_TARGET_LOCAL_NED coordinate frame {frame} unsupported")]


def test_force_set_and_all_ignored_rejected(make_rig):
    rig = make_rig()
    rig.send(_pos(1, 512 | 1 | 2 | 4 | 8 | 16 | 32))
    rig.send(_pos(1, 0x1FF))
    assert rig.stack.setpoints == []
    assert rig.server.stats.rejected_by_reason == {"position_target_force_unsupported": 1, "position_target_invalid": 1}


# ------------------------------------------------------------------ small protocols
def test_timesync_ping_mission_manual_heartbeat(make_rig):
    rig = make_rig()
    rig.now = 2.5
    ts = of_type(rig.send(M.MAVLink_timesync_message(0, 123456)), "TIMESYNC")[0]
    assert (ts.tc1, ts.ts1) == (2_500_000_000, 123456)
    assert rig.send(M.MAVLink_timesync_message(5, 1)) == []
    ping = of_type(rig.send(M.MAVLink_ping_message(42, 7, 0, 0)), "PING")[0]
    assert (ping.time_usec, ping.seq, ping.target_system, ping.target_component) == (42, 7, 245, 190)
    mc = of_type(rig.send(M.MAVLink_mission_request_list_message(1, 1, 0)), "MISSION_COUNT")[0]
    assert (mc.count, mc.target_system, mc.target_component) == (0, 245, 190)
    rig.send(M.MAVLink_manual_control_message(1, 500, -250, 800, 100, 0))
    m = rig.stack.manual[0]
    assert (m.pitch, m.roll, m.throttle, m.yaw) == (0.5, -0.25, 0.8, 0.1)
    rig.send(M.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    assert rig.stack.heartbeats == [(245, 6, 2.5)]


def test_unknown_messages_counted(make_rig):
    rig = make_rig()
    rig.send(M.MAVLink_vision_position_estimate_message(0, 0, 0, 0, 0, 0, 0))
    assert rig.server.stats.unknown_messages == 1


def test_stack_exception_on_wire_input_is_counted_and_reported(make_rig):
    rig = make_rig()

    def broken(cmd, now_s):
        raise ZeroDivisionError("bug behind the handler")
    rig.stack.handle_command = broken
    assert rig.send(cmd_long(400, (1, 0) + (NAN,) * 5)) == []
    assert rig.server.stats.handler_errors == 1
    assert "ZeroDivisionError" in rig.server.stats.last_handler_error
    assert statustexts(rig.run(0.1)) == [(2, "SITL internal error on COMMAND_LONG: ZeroDivisionError")]


def test_param_change_announced_on_other_links_not_echoed_twice(make_rig):
    a, b = make_rig(), make_rig()
    b.server.params = a.server.params = a.params
    a.params.listeners = [a.server.announce_param, b.server.announce_param]
    orig_set = a.params.set

    def set_and_notify(name, value, t):
        r = orig_set(name, value, t)
        if r.ok:
            for fn in a.params.listeners:
                fn(name)
        return r
    a.params.set = set_and_notify
    out_a = _param_values(a.send(M.MAVLink_param_set_message(1, 1, b"MPC_THR_HOVER", 0.4, 9)) + a.run(0.05))
    assert len(out_a) == 1 and out_a[0].param_value == pytest.approx(0.4)
    assert b.server.next_deadline() == -math.inf
    out_b = _param_values(b.run(0.05))
    assert [(p.param_id, round(p.param_value, 6)) for p in out_b] == [("MPC_THR_HOVER", 0.4)]


def test_odometry_velocity_in_body_frame_and_highres_mag(make_rig):
    import dataclasses

    from sitl.mavlink_server import telemetry as tm
    rig = make_rig()
    yaw = math.pi / 2
    est = dataclasses.replace(rig.server.telemetry.estimate, q_wxyz=np.array([math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)]),
                              velocity_ned_m_s=np.array([1.0, 0.0, 0.5]))
    odo = tm.odometry(1.0, est)
    # Heading east: a northward velocity is to the body's left (-y); down stays down.
    assert (odo.vx, odo.vy, odo.vz) == pytest.approx((0.0, -1.0, 0.5), abs=1e-9)
    assert (odo.frame_id, odo.child_frame_id) == (M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD)
    imu = tm.highres_imu(1.0, rig.server.telemetry.imu, est)
    assert (imu.xmag, imu.ymag, imu.zmag) == pytest.approx((0.016, -0.216, 0.426), abs=1e-9)
