"""The codec's own decode path against pymavlink's, on every message of the dialect.

``uamctl.mavlink.codec`` decodes a frame it has already cut and CRC-checked without pymavlink's
generic ``MAVLink.decode`` (which checks the CRC a second time and works out each class's field
plan on every frame). It must give exactly what pymavlink 2.4 gives: the same message objects
(every field, the header, the buffers). Random payloads, seeded: full-length, MAVLink 2's
truncated (trailing zeros cut), all-zero.
"""

from __future__ import annotations

import random
import struct

import pytest
from pymavlink.dialects.v20 import common as mavlink

from uamctl.mavlink.codec import MavCodec, _decode_checked

CLASSES = sorted(mavlink.mavlink_map.values(), key=lambda c: c.id)


def _frame(cls, payload: bytes, seq: int, sysid: int, compid: int) -> bytearray:
    plen = len(payload)
    head = struct.pack("<BBBBBBBHB", 253, plen, 0, 0, seq, sysid, compid, cls.id & 0xFFFF, cls.id >> 16)
    crc = mavlink.x25crc(head[1:] + payload + bytes((cls.crc_extra,))).crc
    return bytearray(head + payload + struct.pack("<H", crc))


def _same_message(a, b) -> None:
    assert type(a) is type(b)
    assert [repr(getattr(a, f)) for f in a.get_fieldnames()] == [repr(getattr(b, f)) for f in b.get_fieldnames()]
    assert vars(a.get_header()) == vars(b.get_header())
    assert a.get_msgbuf() == b.get_msgbuf() and a.get_payload() == b.get_payload() and a.get_crc() == b.get_crc()
    assert a.get_srcSystem() == b.get_srcSystem() and a.get_seq() == b.get_seq() and a.get_msgId() == b.get_msgId()


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.msgname)
def test_decode_equals_pymavlink(cls) -> None:
    rng = random.Random(cls.id)
    dec = mavlink.MAVLink(None)
    size = cls.unpacker.size
    payloads = [bytes(rng.getrandbits(8) for _ in range(size)), b"\x00"]
    cut = bytearray(rng.getrandbits(8) for _ in range(size))
    cut[rng.randrange(size):] = bytes(len(cut[rng.randrange(size):]))
    payloads.append(bytes(cut).rstrip(b"\x00") or b"\x00")
    for k, payload in enumerate(payloads):
        frame = _frame(cls, payload, k, rng.randrange(1, 255), rng.randrange(1, 255))
        try:
            want = dec.decode(bytearray(frame))
        except mavlink.MAVError:
            with pytest.raises(mavlink.MAVError):
                _decode_checked(bytearray(frame), cls, False)
            continue
        _same_message(_decode_checked(bytearray(frame), cls, False), want)


def test_codec_round_trip_counts_sequence_and_decodes() -> None:
    a, b = MavCodec(1, 1), MavCodec(2, 191)
    frames = [a.encode(mavlink.MAVLink_attitude_quaternion_message(k, 1.0, 0.0, 0.0, 0.0, 0.1, 0.2, 0.3, [0, 0, 0, 0]))
              for k in range(3)]
    msgs = b.decode_datagram(b"".join(frames))
    assert [m.get_seq() for m in msgs] == [0, 1, 2]
    assert [m.time_boot_ms for m in msgs] == [0, 1, 2] and msgs[0].yawspeed == pytest.approx(0.3)
    assert b.stats.messages_in == 3 and b.stats.bad_frames == 0


def _wire_values(cls, payload: bytes) -> tuple:
    return cls.unpacker.unpack(payload)


@pytest.mark.parametrize("cls", CLASSES, ids=lambda c: c.msgname)
def test_encode_packed_equals_pymavlink(cls) -> None:
    """``MavCodec.encode_packed`` (no message object) gives pymavlink's bytes for every message of
    the dialect: random wire values (from random payloads, so every value is representable), a
    payload whose tail is zero (MAVLink 2's truncation), all zeros; the sequence numbers advance
    alike."""
    from uamctl.mavlink.codec import Packer

    rng = random.Random(1000 + cls.id)
    size = cls.unpacker.size
    tail = bytearray(rng.getrandbits(8) for _ in range(size))
    tail[size // 2:] = bytes(size - size // 2)
    payloads = [bytes(rng.getrandbits(8) for _ in range(size)), bytes(tail), bytes(size)]
    dec = mavlink.MAVLink(None)
    ours, theirs = MavCodec(7, 191), MavCodec(7, 191)
    packer = Packer(cls)
    for k, payload in enumerate(payloads):
        try:
            msg = dec.decode(bytearray(_frame(cls, payload.rstrip(b"\x00") or b"\x00", k, 1, 1)))
        except mavlink.MAVError:
            continue   # a payload pymavlink cannot decode (e.g. a string that is not UTF-8)
        want = theirs.encode(msg)
        got = ours.encode_packed(packer, _wire_values(cls, payload))
        assert got == want, f"{cls.msgname} payload {k}"
    assert ours.stats.messages_out == theirs.stats.messages_out


@pytest.mark.parametrize("cls", [mavlink.MAVLink_set_attitude_target_message,
                                 mavlink.MAVLink_set_position_target_local_ned_message], ids=lambda c: c.msgname)
def test_encode_packed_signed_equals_pymavlink(cls) -> None:
    """On a signed link ``encode_packed`` takes pymavlink's path: the same signed frame."""
    from uamctl.mavlink.codec import Packer, SigningConfig

    key = bytes(range(32))
    rng = random.Random(cls.id)
    values = _wire_values(cls, bytes(rng.getrandbits(8) for _ in range(cls.unpacker.size)))
    dec = mavlink.MAVLink(None)
    msg = dec.decode(bytearray(_frame(cls, cls.unpacker.pack(*values), 0, 1, 1)))
    a, b = MavCodec(1, 191, SigningConfig(key)), MavCodec(1, 191, SigningConfig(key))
    got = a.encode_packed(Packer(cls), values, now_unix_s=1.7e9)
    want = b.encode(msg, now_unix_s=1.7e9)
    assert got == want and got[2] & 0x01   # signed (incompat flag), byte for byte


def test_encode_packed_without_fastcrc(monkeypatch) -> None:
    """Without fastcrc (a plain install, a Raspberry Pi without the wheel) the CRC comes from
    pymavlink's pure-Python x25crc: the same bytes."""
    import uamctl.mavlink.codec as codec

    cls = mavlink.MAVLink_set_attitude_target_message
    values = (123456, 0.5, 0.5, -0.5, 0.5, 0.1, -0.2, 0.3, 0.6, 1, 1, 128)
    want = MavCodec(1, 191).encode_packed(codec.Packer(cls), values)
    monkeypatch.setattr(codec, "_mcrf4xx", None)
    assert MavCodec(1, 191).encode_packed(codec.Packer(cls), values) == want
    monkeypatch.setattr(codec, "_x25crc", mavlink._x25crc_slow)
    assert MavCodec(1, 191).encode_packed(codec.Packer(cls), values) == want
