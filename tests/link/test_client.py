import math

import numpy as np
import pytest
from fake_px4 import FakePx4
from pymavlink.dialects.v20 import common as mavlink

from uamctl.link.client import MavlinkClient
from uamctl.link.config import LinkConfig, StreamRequest
from uamctl.link.events import (
    CommandFinished,
    Connected,
    ConnectionLost,
    LinkDegraded,
    StreamLate,
    StreamRecovered,
    Telemetry,
    VehicleStateChanged,
)
from uamctl.link.telemetry import AttitudeSample, PositionSample
from uamctl.mavlink import px4_modes


def pump(client, px4, now):
    """Exchange frames until both sides are quiet; return the client's events."""
    for _ in range(10):
        frames = client.data_to_send()
        if not frames:
            break
        for reply in px4.feed(frames, now):
            client.receive_data(reply, now)
    return client.events()


def connect(config=None, now=0.0):
    client = MavlinkClient(config or LinkConfig(streams=()), now)
    px4 = FakePx4()
    client.handle_timer(now)
    client.receive_data(px4.heartbeat(), now)
    events = pump(client, px4, now)
    return client, px4, events


def test_own_heartbeat_identity_and_rate():
    client = MavlinkClient(LinkConfig(streams=()), 0.0)
    px4 = FakePx4()
    t = 0.0
    frames = []
    while t < 3.05:
        if t >= client.next_deadline():
            client.handle_timer(t)
        out = client.data_to_send()
        frames += out
        px4.feed(out, t)
        t = round(t + 0.05, 6)
    hbs = px4.of_type("HEARTBEAT")
    assert len(hbs) == 4  # t = 0, 1, 2, 3
    hb = hbs[0]
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 191)
    assert hb.type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_INVALID
    assert all(f[0] == 0xFD for f in frames)  # MAVLink 2 only


def test_connect_decodes_mode_and_loses_after_timeout():
    client, px4, events = connect()
    assert any(isinstance(e, Connected) for e in events)
    st = [e for e in events if isinstance(e, VehicleStateChanged)][0]
    assert (st.armed, st.custom_mode, st.mode_name, st.previous_mode_name) == (False, 0, "UNKNOWN(0,0)", "UNKNOWN")
    px4.custom_mode = px4_modes.custom_mode_from_name("OFFBOARD")
    px4.armed = True
    client.receive_data(px4.heartbeat(), 1.0)
    (ev,) = [e for e in client.events() if isinstance(e, VehicleStateChanged)]
    assert ev.armed and ev.mode_name == "OFFBOARD" and ev.custom_mode == 393216 and not ev.previous_armed
    assert client.in_offboard
    assert client.next_deadline() <= 4.0
    client.handle_timer(3.99)
    assert not any(isinstance(e, ConnectionLost) for e in client.events())
    client.handle_timer(4.0)
    (lost,) = [e for e in client.events() if isinstance(e, ConnectionLost)]
    assert lost.silent_s == pytest.approx(3.0)
    assert not client.connected


def test_foreign_heartbeat_does_not_connect():
    client = MavlinkClient(LinkConfig(streams=()), 0.0)
    gcs = MavCodecPeer(255, 190)
    client.receive_data(gcs.heartbeat(), 0.0)
    assert not client.connected and client.foreign_messages == 1


class MavCodecPeer(FakePx4):
    def __init__(self, sysid, compid):
        from uamctl.mavlink.codec import MavCodec
        super().__init__(codec=MavCodec(sysid, compid))


def test_command_accepted_first_try():
    client, px4, _ = connect()
    ticket = client.arm(0.1)
    events = pump(client, px4, 0.1)
    (done,) = [e for e in events if isinstance(e, CommandFinished)]
    assert done.ticket == ticket and done.ok and done.attempts == 1
    (cmd,) = px4.of_type("COMMAND_LONG")
    assert (cmd.command, cmd.param1, cmd.param2, cmd.target_system, cmd.target_component) == (400, 1.0, 0.0, 1, 1)


def test_command_retries_then_times_out():
    client, px4, _ = connect()
    px4.script[400] = [None]
    client.arm(0.0)
    t = 0.0
    events = []
    while t < 2.5:
        if t >= client.next_deadline():
            client.handle_timer(t)
        px4.feed(client.data_to_send(), t)
        events += client.events()
        t = round(t + 0.01, 6)
    sent = px4.of_type("COMMAND_LONG")
    assert [m.confirmation for m in sent] == [0, 1, 2, 3]
    (done,) = [e for e in events if isinstance(e, CommandFinished)]
    assert done.result is None and done.attempts == 4
    assert done.time_s == pytest.approx(2.0, abs=0.011)
    assert "no COMMAND_ACK after 4 attempts" in done.describe()


def test_command_ack_after_one_retry():
    client, px4, _ = connect()
    px4.script[176] = [None, 0]
    client.request_mode(px4_modes.custom_mode_from_name("OFFBOARD"), 0.0)
    assert pump(client, px4, 0.0) == []
    client.handle_timer(0.5)
    events = pump(client, px4, 0.5)
    (done,) = [e for e in events if isinstance(e, CommandFinished)]
    assert done.ok and done.attempts == 2
    cmd = px4.of_type("COMMAND_LONG")[-1]
    assert (cmd.param1, cmd.param2, cmd.param3) == (1.0, 6.0, 0.0)


def test_denial_carries_statustext_sent_before_ack():
    client, px4, _ = connect()
    px4.script[400] = [(1, "Arming denied: Resolve system health failures first")]
    client.arm(0.0)
    events = pump(client, px4, 0.0)
    (done,) = [e for e in events if isinstance(e, CommandFinished)]
    assert done.result == 1 and not done.ok
    assert done.describe() == ("MAV_CMD_COMPONENT_ARM_DISARM: TEMPORARILY_REJECTED: "
                               "Arming denied: Resolve system health failures first")


def test_denial_waits_for_statustext_after_ack():
    client, px4, _ = connect()
    px4.script[400] = [2]
    client.arm(0.0)
    assert not [e for e in pump(client, px4, 0.0) if isinstance(e, CommandFinished)]
    client.receive_data(px4.encode("statustext", 2, b"Disarming denied: not landed"), 0.1)
    (done,) = [e for e in client.events() if isinstance(e, CommandFinished)]
    assert done.result == 2 and done.reason == "Disarming denied: not landed"


def test_denial_without_text_finishes_after_window():
    client, px4, _ = connect()
    px4.script[400] = [1]
    client.arm(0.0)
    pump(client, px4, 0.0)
    client.handle_timer(0.29)
    assert not [e for e in client.events() if isinstance(e, CommandFinished)]
    client.handle_timer(0.3)
    (done,) = [e for e in client.events() if isinstance(e, CommandFinished)]
    assert done.result == 1 and done.reason == ""


def test_ack_from_other_component_or_for_other_target_is_ignored():
    client, px4, _ = connect()
    px4.script[400] = [None]
    client.arm(0.0)
    px4.feed(client.data_to_send(), 0.0)
    other = MavCodecPeer(1, 2)
    client.receive_data(other.encode("command_ack", 400, 0, 0, 0, 1, 191), 0.1)
    client.receive_data(px4.encode("command_ack", 400, 0, 0, 0, 1, 195), 0.1)  # for MAVSDK's compid
    assert not [e for e in client.events() if isinstance(e, CommandFinished)]
    client.receive_data(px4.encode("command_ack", 400, 0, 0, 0, 1, 191), 0.2)
    assert [e.ok for e in client.events() if isinstance(e, CommandFinished)] == [True]


def test_same_command_queues_behind_in_flight_one():
    client, px4, _ = connect()
    px4.script[400] = [None]
    t1 = client.arm(0.0)
    t2 = client.disarm(0.0)
    frames = client.data_to_send()
    assert len(frames) == 1
    px4.feed(frames, 0.0)
    client.receive_data(px4.encode("command_ack", 400, 0, 0, 0, 1, 191), 0.1)
    frames = client.data_to_send()
    assert len(frames) == 1
    px4.feed(frames, 0.1)
    assert px4.of_type("COMMAND_LONG")[-1].param1 == 0.0
    client.receive_data(px4.encode("command_ack", 400, 0, 0, 0, 1, 191), 0.2)
    assert [e.ticket for e in client.events() if isinstance(e, CommandFinished)] == [t1, t2]


def test_in_progress_extends_timeout():
    client, px4, _ = connect()
    px4.script[400] = [5]
    client.arm(0.0)
    pump(client, px4, 0.0)
    client.handle_timer(2.9)
    px4.feed(client.data_to_send(), 2.9)
    assert len(px4.of_type("COMMAND_LONG")) == 1
    client.handle_timer(3.0)
    px4.feed(client.data_to_send(), 3.0)
    assert len(px4.of_type("COMMAND_LONG")) == 2


def test_set_message_interval_for_exactly_the_configured_streams():
    cfg = LinkConfig(streams=(StreamRequest(name="ATTITUDE_QUATERNION", rate_hz=100.0),
                              StreamRequest(name="LOCAL_POSITION_NED", rate_hz=50.0),
                              StreamRequest(name="ATTITUDE", rate_hz=-1.0, required=False)))
    client, px4, _ = connect(cfg)
    reqs = [(m.param1, m.param2) for m in px4.of_type("COMMAND_LONG") if m.command == 511]
    assert reqs == [(31.0, 10000.0), (32.0, 20000.0), (30.0, -1.0)]


def _att(px4, t_boot_ms):
    return px4.encode("attitude_quaternion", t_boot_ms, 1.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3)


def test_stream_late_warns_then_stale_degrades_and_recovers():
    cfg = LinkConfig(streams=(StreamRequest(name="ATTITUDE_QUATERNION", rate_hz=100.0),))
    client, px4, _ = connect(cfg)
    client.events()
    for k in range(50):
        client.receive_data(_att(px4, k * 10), k * 0.01)
    client.events()
    # late (warning) after max(3/100, 0.1) = 0.1 s; stale (degraded) after stream_stale_s = 0.3 s
    assert client.streams.next_deadline() == pytest.approx(0.49 + 0.1)
    client.handle_timer(0.58)
    assert not [e for e in client.events() if isinstance(e, StreamLate)]
    client.handle_timer(0.6)
    ev = client.events()
    (late,) = [e for e in ev if isinstance(e, StreamLate)]
    assert late.name == "ATTITUDE_QUATERNION" and late.age_s == pytest.approx(0.11)
    assert late.measured_hz == pytest.approx(50.0)  # 50 arrivals in the last 1 s window
    assert not [e for e in ev if isinstance(e, LinkDegraded)] and not client.degraded
    assert client.streams.next_deadline() == pytest.approx(0.49 + 0.3)
    client.handle_timer(0.785)
    assert not client.degraded
    client.handle_timer(0.8)
    (deg,) = [e for e in client.events() if isinstance(e, LinkDegraded)]
    assert deg.degraded and deg.late_streams == ("ATTITUDE_QUATERNION",)
    assert client.degraded
    client.receive_data(_att(px4, 900), 0.9)
    ev = client.events()
    assert [type(e) for e in ev if not isinstance(e, Telemetry)] == [StreamRecovered, LinkDegraded]
    assert not client.degraded


def test_brief_gap_warns_without_degrading():
    cfg = LinkConfig(streams=(StreamRequest(name="ATTITUDE_QUATERNION", rate_hz=100.0),))
    client, px4, _ = connect(cfg)
    client.receive_data(_att(px4, 0), 0.0)
    client.handle_timer(0.15)
    client.receive_data(_att(px4, 150), 0.2)
    ev = client.events()
    assert [type(e) for e in ev if not isinstance(e, Telemetry)] == [StreamLate, StreamRecovered]
    assert not client.degraded


def test_missing_stream_is_rerequested():
    cfg = LinkConfig(streams=(StreamRequest(name="HIGHRES_IMU", rate_hz=100.0),))
    client, px4, _ = connect(cfg)
    n0 = len([m for m in px4.of_type("COMMAND_LONG") if m.command == 511])
    client.handle_timer(2.0)
    pump(client, px4, 2.0)
    n1 = len([m for m in px4.of_type("COMMAND_LONG") if m.command == 511])
    assert (n0, n1) == (1, 2)


def test_timesync_offset_and_sample_stamping():
    client, px4, _ = connect()
    assert client.timesync.valid  # the connect exchange already did one round trip at t=0
    assert client.timesync.offset_s == pytest.approx(100.0, abs=1e-6)
    # a reply delayed 20 ms on the way back: offset error is half the asymmetry, but the
    # fastest round trip wins, so the estimate stays at the symmetric one
    client.handle_timer(0.5)
    frames = client.data_to_send()
    replies = px4.feed(frames, 0.5)
    for r in replies:
        client.receive_data(r, 0.52)
    assert client.timesync.offset_s == pytest.approx(100.0, abs=1e-6)
    # PX4 sample taken at its 100.3 s arrives at our 0.31 s: stamped 0.30 in our clock
    client.receive_data(_att(px4, 100300), 0.31)
    (s,) = [e.sample for e in client.events() if isinstance(e, Telemetry)]
    assert isinstance(s, AttitudeSample) and s.synced
    assert s.sample_time_s == pytest.approx(0.30, abs=1e-6) and s.received_s == 0.31
    np.testing.assert_allclose(s.angular_velocity_frd_rad_s, [0.1, 0.2, 0.3], rtol=1e-6)


def test_timesync_answers_px4_requests():
    client, px4, _ = connect()
    client.receive_data(px4.encode("timesync", 0, 123456789), 1.0)
    px4.feed(client.data_to_send(), 1.0)
    (ans,) = [m for m in px4.of_type("TIMESYNC") if m.tc1 != 0]
    assert (ans.tc1, ans.ts1) == (1_000_000_000, 123456789)


def test_local_position_sample():
    client, px4, _ = connect()
    client.receive_data(px4.encode("local_position_ned", 100500, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3), 0.52)
    (s,) = [e.sample for e in client.events() if isinstance(e, Telemetry)]
    assert isinstance(s, PositionSample)
    assert s.sample_time_s == pytest.approx(0.5)
    np.testing.assert_allclose(s.position_ned_m, [1, 2, -3])


def test_attitude_rate_setpoint_bytes_and_nonfinite_refused():
    client, px4, _ = connect()
    frame = client.attitude_rate_frame(1.0, (0.1, -0.2, 0.3), 0.55)
    (m,) = px4.codec.decode(frame)
    assert m.get_type() == "SET_ATTITUDE_TARGET"
    assert (m.type_mask, m.target_system, m.target_component) == (128, 1, 1)
    assert m.body_roll_rate == pytest.approx(0.1) and m.thrust == pytest.approx(0.55)
    assert frame[0] == 0xFD  # MAVLink 2
    for bad in [(math.nan, 0, 0), (0, math.inf, 0)]:
        with pytest.raises(ValueError, match="non-finite"):
            client.attitude_rate_frame(1.0, bad, 0.5)
    with pytest.raises(ValueError, match="non-finite"):
        client.attitude_rate_frame(1.0, (0, 0, 0), math.nan)
    with pytest.raises(ValueError, match="outside 0..1"):
        client.attitude_rate_frame(1.0, (0, 0, 0), 1.2)


def test_position_target_mask():
    client, px4, _ = connect()
    (m,) = px4.codec.decode(client.position_target_frame(1.0, (1, 2, -2), 0.5))
    assert (m.coordinate_frame, m.type_mask) == (1, 3576)
    assert (m.x, m.y, m.z, m.yaw) == (1.0, 2.0, -2.0, 0.5)


def test_garbage_never_raises():
    rng = np.random.default_rng(1)
    client, px4, _ = connect()
    blob = rng.integers(0, 256, 5000, dtype=np.uint8).tobytes()
    client.receive_data(blob, 1.0)
    for b in blob[:500]:
        client.receive_data(bytes([b]), 1.0)
    # still decodes a valid frame afterwards
    # still decodes valid frames once the parser has resynchronised (a garbage header may
    # swallow up to one maximal frame of what follows)
    client.receive_data(px4.heartbeat() * 20, 1.0)
    assert client.last_heartbeat_s == 1.0
    assert client.codec.stats.bad_frames > 0
