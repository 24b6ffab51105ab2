"""MAVLink 2 signing on the link: we sign everything; unsigned frames from PX4 are refused except
the ones PX4 itself accepts unsigned (HEARTBEAT, RADIO_STATUS, ADSB_VEHICLE, COLLISION)."""

import hashlib

from fake_px4 import FakePx4

from uamctl.link.client import MavlinkClient
from uamctl.link.config import LinkConfig
from uamctl.link.events import CommandFinished, Telemetry
from uamctl.mavlink.codec import MavCodec, SigningConfig

KEY = hashlib.sha256(b"uamctl test key").digest()
T_UNIX = 1_760_000_000.0


def test_outgoing_signed_and_unsigned_telemetry_refused():
    client = MavlinkClient(LinkConfig(streams=()), 0.0, SigningConfig(KEY, link_id=3), unix_time_s=T_UNIX)
    signed_px4 = FakePx4(codec=MavCodec(1, 1, SigningConfig(KEY, link_id=0)))
    unsigned_px4 = FakePx4()
    client.handle_timer(0.0)
    frames = client.data_to_send()
    assert frames and all(f[2] & 0x01 for f in frames)  # incompat flag: signed
    assert all(len(f) == 12 + f[1] + 13 for f in frames)  # header + payload + CRC + signature
    # an unsigned HEARTBEAT is accepted (PX4's allow-list), unsigned telemetry is not
    client.receive_data(unsigned_px4.heartbeat(), 0.1)
    assert client.connected
    client.events()
    att = unsigned_px4.encode("attitude_quaternion", 100, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    client.receive_data(att, 0.2)
    assert not [e for e in client.events() if isinstance(e, Telemetry)]
    assert client.codec.stats.bad_signatures >= 1
    # the same message signed with our key goes through (its timestamp near ours)
    signed_px4.codec._mav.signing.timestamp = int((T_UNIX - 1420070400) * 1e5)
    client.receive_data(signed_px4.encode("attitude_quaternion", 100, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0), 0.3)
    assert [e for e in client.events() if isinstance(e, Telemetry)]


def test_unsigned_ack_cannot_complete_a_command():
    client = MavlinkClient(LinkConfig(streams=()), 0.0, SigningConfig(KEY), unix_time_s=T_UNIX)
    px4 = FakePx4()
    client.receive_data(px4.heartbeat(), 0.0)
    client.arm(0.0)
    client.data_to_send()
    client.receive_data(px4.encode("command_ack", 400, 0, 0, 0, 1, 191), 0.1)
    assert not [e for e in client.events() if isinstance(e, CommandFinished)]
