"""Fuzz: random bytes, whole and one byte at a time, never raise and never stop the streams."""

from __future__ import annotations

import random

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import common as M


def _valid_frames(client):
    msgs = [
        M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0),
        M.MAVLink_set_attitude_target_message(0, 1, 1, 128, [0, 0, 0, 0], 0.1, 0, 0, 0.5),
        M.MAVLink_param_request_read_message(1, 1, b"MAV_TYPE", -1),
        M.MAVLink_set_position_target_local_ned_message(0, 1, 1, 1, 0, 1e30, -1e30, 0, 0, 0, 0, 0, 0, 0, 0, 0),
    ]
    return [client.pack(m) for m in msgs]


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.binary(max_size=600), cut=st.integers(0, 3), seed=st.integers(0, 2**16))
def test_random_bytes_whole_and_bytewise(make_rig, data, cut, seed):
    rig = make_rig()
    rng = random.Random(seed)
    frames = _valid_frames(rig.client)
    # Interleave garbage with valid, truncated and bit-flipped frames.
    blob = bytearray(data)
    for f in frames:
        pos = rng.randrange(len(blob) + 1)
        g = bytearray(f)
        if rng.random() < 0.3:
            g[rng.randrange(len(g))] ^= 1 << rng.randrange(8)
        if rng.random() < 0.3:
            g = g[: rng.randrange(1, len(g))]
        blob[pos:pos] = g
    if cut % 2:
        for i in range(len(blob)):
            rig.server.receive_data(bytes(blob[i : i + 1]), 0.001 * i)
    else:
        rig.server.receive_data(bytes(blob), 0.0)
    rig.server.handle_timer(1.0)
    out = rig.client.parse(rig.server.data_to_send())
    assert any(m.get_type() == "HEARTBEAT" for m in out)
    assert rig.server.stats.handler_errors == 0
    # After the garbage the parser resyncs: a truncated frame may swallow up to 280 following
    # bytes (its claimed length, as in PX4's mavlink_parse_char), so send clean frames past that.
    clean = rig.client.pack(M.MAVLink_command_long_message(1, 1, 510, 0, 30, 0, 0, 0, 0, 0, 0))
    rig.server.receive_data(clean * 8, 5.0)
    ack = rig.client.parse(rig.server.data_to_send())
    assert any(m.get_type() == "COMMAND_ACK" and m.command == 510 for m in ack)


def test_crc_bad_and_truncated_counted(make_rig):
    rig = make_rig()
    good = rig.client.pack(M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
    bad = bytearray(good)
    bad[-1] ^= 0xFF
    rig.server.receive_data(bytes(bad), 0.0)
    rig.server.receive_data(good[:7], 0.0)
    rig.server.receive_data(b"\xfd\xff" + b"\x00" * 20, 0.0)
    assert rig.stack.commands == []
    assert rig.server.codec.stats.bad_frames >= 1
