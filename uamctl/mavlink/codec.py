"""pymavlink, wrapped once: the only module that touches the generated MAVLink 2 codec.

``MavCodec`` turns received bytes into decoded messages (bad frames become counts, never
exceptions) and messages into bytes, with optional MAVLink 2 signing. It is sans-IO and keeps no
clock: the signing timestamp is advanced from the ``now_s`` a caller passes in.
``mavutil`` is deliberately not used (wall-clock polling, import-time side effects).

Framing is ours, not pymavlink's stateful parser (pymavlink only decodes a frame already cut
and checked here), for two reasons:

- **A failed candidate frame is rescanned from the byte after its start marker.** pymavlink (and
  PX4's C parser, ``mavlink_helpers.h`` ``mavlink_frame_char``) drop every byte a false start
  marker claimed as its length, so one stray ``0xFD`` swallows the real frames behind it. Here
  a candidate that fails its CRC (or has an unknown message id, whose CRC cannot be checked, or
  invalid incompat flags) gives its bytes back, and the real frame inside is found.
- **UDP is parsed per datagram** (:meth:`MavCodec.decode_datagram`): a datagram holds whole
  frames, so nothing carries over to the next one; an incomplete frame at a datagram's end is
  dropped and counted. A stream (serial, a .tlog) uses :meth:`MavCodec.decode`, which keeps at
  most one incomplete frame (< 280 bytes) between calls: a real frame behind a false start
  marker is decoded once the false candidate's claimed length has arrived.

Signatures are verified by this module too, in the order of the MAVLink C library's
``mavlink_signature_check`` (``mavlink/c_library_v2 mavlink_helpers.h``): the SHA-256 signature
first, and only for a genuine frame the per-stream timestamp check and update. pymavlink 2.4.50
(``MAVLink.check_signature``) stores the stream's timestamp before it compares the signature, so
a single forged frame with a timestamp in the future makes every later genuine frame "old".
"""

from __future__ import annotations

import hashlib
import hmac
import math
import struct
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, TypeAlias

from pymavlink.dialects.v20 import common as mavlink

MAVLinkMessage: TypeAlias = mavlink.MAVLink_message
MAVError = mavlink.MAVError

# Signing timestamps count 10 µs units since 2015-01-01 00:00:00 UTC.
SIGNING_EPOCH_UNIX_S = 1420070400
# Messages PX4 accepts unsigned when signing is on (PX4 docs/en/mavlink/message_signing.md; docs/px4-behaviour.md §13).
PX4_UNSIGNED_ALLOWED = frozenset(
    {
        mavlink.MAVLINK_MSG_ID_HEARTBEAT,
        mavlink.MAVLINK_MSG_ID_RADIO_STATUS,
        mavlink.MAVLINK_MSG_ID_ADSB_VEHICLE,
        mavlink.MAVLINK_MSG_ID_COLLISION,
    }
)
STX_V1 = 0xFE
STX_V2 = 0xFD
HEADER_LEN_V1 = 6
HEADER_LEN_V2 = 10
SIGNATURE_LEN = 13
IFLAG_SIGNED = 0x01
MAX_FRAME_LEN = HEADER_LEN_V2 + 255 + 2 + SIGNATURE_LEN  # 280
# mavlink_helpers.h: a new signing stream is accepted at most 1 minute behind our timestamp, and
# at most MAVLINK_MAX_SIGNING_STREAMS (16) streams are tracked.
NEW_STREAM_MAX_AGE = 6000 * 1000
MAX_SIGNING_STREAMS = 16
_MAP: dict[int, Any] = mavlink.mavlink_map
_x25crc = mavlink.x25crc


@dataclass(slots=True)
class CodecStats:
    bytes_in: int = 0
    messages_in: int = 0         # frames accepted and decoded
    bad_crc: int = 0             # candidate frames whose CRC failed (rescanned)
    unknown_id: int = 0          # candidate frames of an id the dialect lacks (CRC uncheckable, rescanned)
    malformed: int = 0           # invalid incompat flags, or a CRC-valid frame whose payload did not decode
    partial: int = 0             # datagrams that ended inside a frame (the incomplete frame is dropped)
    skipped_bytes: int = 0       # bytes that could not start a frame
    unsigned: int = 0            # unsigned frames refused on a signed link
    bad_signatures: int = 0      # signed frames whose signature is not ours (no signing state touched)
    old_timestamps: int = 0      # genuinely signed frames refused as replays (timestamp not newer)
    messages_out: int = 0
    last_error: str = ""

    @property
    def bad_frames(self) -> int:
        """Everything that failed to be a frame: CRC, unknown id, malformed, partial."""
        return self.bad_crc + self.unknown_id + self.malformed + self.partial


@dataclass(frozen=True, slots=True)
class SigningConfig:
    secret_key: bytes
    link_id: int = 0
    sign_outgoing: bool = True
    # Message ids accepted unsigned. PX4's incoming allow-list by default (the SITL's server);
    # the companion passes an empty set: PX4 signs everything it sends once signing is on.
    allow_unsigned: frozenset[int] = field(default_factory=lambda: PX4_UNSIGNED_ALLOWED)

    def __post_init__(self) -> None:
        if len(self.secret_key) != 32:
            raise ValueError("MAVLink signing key must be exactly 32 bytes")
        if not 0 <= self.link_id <= 255:
            raise ValueError("signing link_id must be 0..255")


def load_signing_key(path: str) -> bytes:
    """A key file: 32 raw bytes, or PX4's 40-byte layout (32-byte key + uint64 timestamp)."""
    with open(path, "rb") as fh:
        data = fh.read()
    if len(data) not in (32, 40):
        raise ValueError(f"{path}: a signing key file holds 32 (or 40, PX4 layout) bytes, found {len(data)}")
    return data[:32]


class _Layout:
    """How one message class's payload maps to its constructor's arguments: pymavlink's
    ``MAVLink.decode`` plan (``orders``, ``lengths``, wire-order struct), worked out once per class
    instead of on every frame."""

    __slots__ = ("cls", "unpack", "size", "reorder", "arrays", "has_bytes")

    def __init__(self, cls: Any) -> None:
        self.cls = cls
        self.unpack = cls.unpacker.unpack
        self.size: int = cls.unpacker.size
        order_map, len_map = cls.orders, cls.lengths
        self.has_bytes = any(c in cls.unpacker.format for c in "sc")
        if sum(len_map) == len(len_map):
            self.reorder: list[int] | None = [order_map[i] for i in range(len(order_map))]
            self.arrays: list[tuple[int, int]] = []
        else:
            self.reorder = None
            self.arrays = [(sum(len_map[:o]), len_map[o]) for o in order_map]


_LAYOUTS: dict[Any, _Layout] = {}
_HEADER_V2 = struct.Struct("<cBBBBBBHB")
_PACK_HEADER_V2 = struct.Struct("<BBBBBBBHB")
_mcrf4xx: Callable[[bytes, int], int] | None = getattr(mavlink, "mcrf4xx", None)   # fastcrc's, when installed


class Packer:
    """One message's MAVLink 2 frame built without a pymavlink message object: the payload packed
    with the message's own wire struct (``cls.unpacker``'s format: fields in wire order, arrays
    flattened) into a preallocated buffer, trailing zero bytes cut as pymavlink's ``_pack`` cuts
    them, the header, and the CRC over header and payload with the message's ``crc_extra``.
    Unsigned frames only (:meth:`MavCodec.encode_packed` takes pymavlink's path when signing);
    ``tests/mavlink/test_codec_fast.py`` checks the bytes against pymavlink's encoder."""

    __slots__ = ("cls", "msg_id", "crc_extra", "payload", "size", "buf")

    def __init__(self, cls: Any) -> None:
        self.cls = cls
        self.msg_id: int = cls.id
        self.crc_extra = bytes((cls.crc_extra,))
        self.payload = struct.Struct(cls.unpacker.format)
        self.size = self.payload.size
        self.buf = bytearray(HEADER_LEN_V2 + self.size)

    def frame(self, seq: int, system_id: int, component_id: int, values: tuple[Any, ...]) -> bytes:
        buf = self.buf
        self.payload.pack_into(buf, HEADER_LEN_V2, *values)
        plen = self.size
        while plen > 1 and buf[HEADER_LEN_V2 + plen - 1] == 0:
            plen -= 1
        _PACK_HEADER_V2.pack_into(buf, 0, STX_V2, plen, 0, 0, seq, system_id, component_id,
                                  self.msg_id & 0xFFFF, self.msg_id >> 16)
        body = bytes(buf[:HEADER_LEN_V2 + plen])
        if _mcrf4xx is not None:
            crc = _mcrf4xx(body[1:] + self.crc_extra, 0xFFFF)
        else:
            x = _x25crc(body[1:])
            x.accumulate(self.crc_extra)
            crc = x.crc
        return body + struct.pack("<H", crc)
_HEADER_V1 = struct.Struct("<cBBBBB")


def _decode_checked(msgbuf: bytearray, cls: Any, signed: bool) -> MAVLinkMessage:
    """pymavlink 2.4's ``MAVLink.decode`` for a frame this module has already cut and checked (its
    length, its CRC, its signature), without checking them again: the same message object (fields,
    ``_header``, ``_msgbuf``, ``_payload``, ``_crc``; ``tests/mavlink/test_codec_fast.py`` compares
    the two on every message of the dialect). ``_signed`` is the caller's to set."""
    lay = _LAYOUTS.get(cls)
    if lay is None:
        lay = _LAYOUTS[cls] = _Layout(cls)
    if msgbuf[0] != STX_V1:
        headerlen = HEADER_LEN_V2
        _m, mlen, incompat_flags, compat_flags, seq, src_sys, src_comp, lo, hi = _HEADER_V2.unpack_from(msgbuf)
        msg_id = lo | (hi << 16)
    else:
        headerlen = HEADER_LEN_V1
        _m, mlen, seq, src_sys, src_comp, msg_id = _HEADER_V1.unpack_from(msgbuf)
        incompat_flags = compat_flags = 0
    end = -(2 + SIGNATURE_LEN) if signed else -2
    crc = msgbuf[end] | (msgbuf[end + 1] << 8)
    mbuf = msgbuf[headerlen:end]
    csize = lay.size
    if len(mbuf) < csize:
        mbuf.extend(bytes(csize - len(mbuf)))   # MAVLink 2 truncates trailing zeros
    try:
        t = lay.unpack(mbuf[:csize])
    except struct.error as exc:
        raise MAVError(f"Unable to unpack MAVLink payload type={cls} payloadLength={len(mbuf)}: {exc}") from None
    if lay.reorder is not None:
        tlist: list[Any] = [t[o] for o in lay.reorder]
    else:
        tlist = [t[tip] if n == 1 or isinstance(t[tip], bytes) else list(t[tip:tip + n]) for tip, n in lay.arrays]
    if lay.has_bytes:
        for i, elem in enumerate(tlist):
            if isinstance(elem, bytes):
                tlist[i] = elem.rstrip(b"\x00")
    try:
        m = cls(*tlist)
    except Exception as exc:  # pymavlink's own wording: any constructor failure is a MAVError
        raise MAVError(f"Unable to instantiate MAVLink message of type {cls} : {exc}") from None
    m._signed = False
    m._msgbuf = msgbuf
    m._payload = msgbuf[6:end]   # sic: pymavlink slices from 6 for both versions
    m._crc = crc
    m._header = mavlink.MAVLink_header(msg_id, incompat_flags, compat_flags, mlen, seq, src_sys, src_comp)
    return m


def _find_stx(buf: bytes, start: int) -> int:
    a = buf.find(b"\xfd", start)
    b = buf.find(b"\xfe", start)
    if a < 0:
        return b
    return a if b < 0 or a < b else b


class MavCodec:
    """Decode/encode MAVLink 2 for one endpoint identity (``system_id``, ``component_id``)."""

    def __init__(self, system_id: int, component_id: int, signing: SigningConfig | None = None) -> None:
        # Encoder: message constructors and outgoing signing (its signing.timestamp is our clock).
        self._mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        # Decoder: never given the key, so pymavlink's own signature check never runs.
        self._dec = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.stats = CodecStats()
        self.system_id = system_id
        self.component_id = component_id
        self._signing = signing
        self._stream_ts: dict[tuple[int, int, int], int] = {}
        self._tail = b""
        if signing is not None:
            s = self._mav.signing
            s.secret_key = signing.secret_key
            s.link_id = signing.link_id
            s.sign_outgoing = signing.sign_outgoing

    @property
    def signing_enabled(self) -> bool:
        return self._signing is not None

    def _advance_signing_clock(self, now_unix_s: float | None) -> None:
        if self._signing is None or now_unix_s is None:
            return
        ts = int((now_unix_s - SIGNING_EPOCH_UNIX_S) * 1e5)
        if ts > self._mav.signing.timestamp:
            self._mav.signing.timestamp = ts

    def decode(self, data: bytes, now_unix_s: float | None = None) -> list[MAVLinkMessage]:
        """Stream mode (serial): feed received bytes; return every complete valid message.

        An incomplete frame at the end is kept for the next call. Never raises on wire garbage.
        """
        self._advance_signing_clock(now_unix_s)
        self.stats.bytes_in += len(data)
        buf = self._tail + data if self._tail else bytes(data)
        out: list[MAVLinkMessage] = []
        used = self._scan(buf, out, datagram=False)
        self._tail = buf[used:]
        return out

    def decode_datagram(self, data: bytes, now_unix_s: float | None = None) -> list[MAVLinkMessage]:
        """Datagram mode (UDP, one .tlog record): ``data`` holds whole frames; nothing carries over.

        An incomplete frame at the end is dropped and counted (``stats.partial``); the bytes after
        its start marker are still searched for frames. Never raises on wire garbage.
        """
        self._advance_signing_clock(now_unix_s)
        self.stats.bytes_in += len(data)
        out: list[MAVLinkMessage] = []
        self._scan(bytes(data), out, datagram=True)
        return out

    def _scan(self, buf: bytes, out: list[MAVLinkMessage], datagram: bool) -> int:
        """Cut ``buf`` into frames; return how many bytes are consumed (the rest is incomplete)."""
        st = self.stats
        n = len(buf)
        i = 0
        partial = False
        while i < n:
            j = _find_stx(buf, i)
            if j < 0:
                st.skipped_bytes += n - i
                return n
            st.skipped_bytes += j - i
            total = 0
            if n - j >= 3:
                length = buf[j + 1]
                if buf[j] == STX_V2:
                    flags = buf[j + 2]
                    if flags & ~IFLAG_SIGNED:
                        st.malformed += 1
                        st.last_error = f"invalid incompat_flags 0x{flags:02x}"
                        i = j + 1
                        continue
                    total = HEADER_LEN_V2 + length + 2 + (SIGNATURE_LEN if flags & IFLAG_SIGNED else 0)
                else:
                    total = HEADER_LEN_V1 + length + 2
            if total == 0 or n - j < total:
                if not datagram:
                    return j
                if not partial:
                    partial = True
                    st.partial += 1
                    st.last_error = "datagram ends inside a frame"
                i = j + 1
                continue
            i = j + total if self._frame(buf[j : j + total], out) else j + 1
        return n

    def _frame(self, frame: bytes, out: list[MAVLinkMessage]) -> bool:
        """Check and decode one candidate frame; False if it is not a frame (rescan inside it)."""
        st = self.stats
        if frame[0] == STX_V2:
            signed = bool(frame[2] & IFLAG_SIGNED)
            sysid, compid = frame[5], frame[6]
            msg_id = frame[7] | (frame[8] << 8) | (frame[9] << 16)
        else:
            signed = False
            sysid, compid, msg_id = frame[3], frame[4], frame[5]
        cls = _MAP.get(msg_id)
        if cls is None:
            st.unknown_id += 1
            st.last_error = f"unknown message id {msg_id} (CRC uncheckable, rescanning)"
            return False
        crc_at = len(frame) - 2 - (SIGNATURE_LEN if signed else 0)
        crc = _x25crc(frame[1:crc_at] + bytes((cls.crc_extra,))).crc
        if crc != frame[crc_at] | (frame[crc_at + 1] << 8):
            st.bad_crc += 1
            st.last_error = f"bad CRC on message id {msg_id}"
            return False
        verified = False
        signing = self._signing
        if signing is not None:
            if signed:
                verified = self._verify_signature(frame, sysid, compid)
            if not verified and msg_id not in signing.allow_unsigned:
                if not signed:
                    st.unsigned += 1
                    st.last_error = f"unsigned message id {msg_id} on a signed link"
                return True  # a whole frame, refused: its bytes are consumed
        try:
            msg = _decode_checked(bytearray(frame), cls, signed)
        except (MAVError, IndexError, ValueError, TypeError, OverflowError, KeyError) as exc:
            st.malformed += 1
            st.last_error = str(exc)
            return True
        msg._signed = verified
        if verified:
            msg._link_id = frame[-SIGNATURE_LEN]
        out.append(msg)
        st.messages_in += 1
        return True

    def _verify_signature(self, frame: bytes, sysid: int, compid: int) -> bool:
        """The MAVLink 2 signature check: signature first, then (only if genuine) the timestamp."""
        assert self._signing is not None
        st = self.stats
        expect = hashlib.sha256(self._signing.secret_key + frame[:-6]).digest()[:6]
        if not hmac.compare_digest(expect, frame[-6:]):
            st.bad_signatures += 1
            st.last_error = "bad signature"
            return False
        link_id = frame[-SIGNATURE_LEN]
        ts = int.from_bytes(frame[-12:-6], "little")
        key = (link_id, sysid, compid)
        last = self._stream_ts.get(key)
        local = self._mav.signing.timestamp
        if last is None:
            if len(self._stream_ts) >= MAX_SIGNING_STREAMS or ts + NEW_STREAM_MAX_AGE < local:
                st.old_timestamps += 1
                st.last_error = "signed frame of a new stream too old (or too many streams)"
                return False
        elif ts <= last:
            st.old_timestamps += 1
            st.last_error = "signed frame with an old timestamp (replay?)"
            return False
        self._stream_ts[key] = ts
        if ts > local:
            self._mav.signing.timestamp = ts
        return True

    def encode(self, msg: MAVLinkMessage, now_unix_s: float | None = None) -> bytes:
        """Serialize ``msg`` from this endpoint's identity (signed if signing is configured).

        Raises ``ValueError`` if a float field is not finite where MAVLink gives NaN no meaning:
        callers validate setpoints first, or use :meth:`encode_checked`.
        """
        self._advance_signing_clock(now_unix_s)
        buf = msg.pack(self._mav)
        # pymavlink advances the sequence number in MAVLink.send(), which we do not use; every
        # frame went out with seq 0, so a receiver could not count lost frames (MAVLink spec:
        # seq counts each component's sent frames, modulo 256).
        self._mav.seq = (self._mav.seq + 1) % 256
        self.stats.messages_out += 1
        return bytes(buf)

    def encode_packed(self, packer: Packer, values: tuple[Any, ...], now_unix_s: float | None = None) -> bytes:
        """Like :meth:`encode` of ``packer.cls(...)`` with ``values`` (the fields in wire order,
        arrays flattened: ``packer.cls.unpacker``'s format), the same bytes without building the
        message: for the setpoints sent every cycle. A signed link takes :meth:`encode`'s path
        (the values mapped back to the constructor's fields)."""
        if self._mav.signing.sign_outgoing:
            return self.encode(_message_from_wire(packer.cls, values), now_unix_s)
        frame = packer.frame(self._mav.seq, self._mav.srcSystem, self._mav.srcComponent, values)
        self._mav.seq = (self._mav.seq + 1) % 256
        self.stats.messages_out += 1
        return frame

    def encode_checked(self, msg: MAVLinkMessage, nan_ok: tuple[str, ...] = (), now_unix_s: float | None = None) -> bytes:
        """Like :meth:`encode`, but refuse non-finite numbers outside the ``nan_ok`` fields."""
        for name in msg.get_fieldnames():
            value = getattr(msg, name)
            values = value if isinstance(value, (list, tuple)) else (value,)
            for v in values:
                if isinstance(v, float) and not math.isfinite(v):
                    if not (math.isnan(v) and name in nan_ok):
                        raise ValueError(f"{msg.get_type()}.{name} is not finite ({v}); refusing to send")
        return self.encode(msg, now_unix_s)


def _message_from_wire(cls: Any, values: tuple[Any, ...]) -> MAVLinkMessage:
    """The message ``cls`` whose wire-order fields (arrays flattened) are ``values``."""
    fields: dict[str, Any] = {}
    i = 0
    for name, n in zip(cls.ordered_fieldnames, cls.lengths, strict=True):
        fields[name] = list(values[i:i + n]) if n > 1 else values[i]
        i += n
    return cls(*(fields[name] for name in cls.fieldnames))


def message_class(name: str) -> Callable[..., MAVLinkMessage]:
    """The generated class for a message name, e.g. ``message_class('HEARTBEAT')``."""
    cls: Any = getattr(mavlink, f"MAVLink_{name.lower()}_message", None)
    if cls is None:
        raise KeyError(f"unknown MAVLink message {name}")
    return cls
