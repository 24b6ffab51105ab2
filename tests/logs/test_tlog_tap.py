"""TlogTap: both directions of a sans-IO endpoint's traffic into a .tlog, frames whole."""

from __future__ import annotations

import io
import random

from uamctl.logs.recorder import TlogRecorder
from uamctl.logs.tlog import read_tlog
from uamctl.logs.tlog_tap import FrameSplitter, TlogTap
from uamctl.mavlink.codec import MavCodec, message_class
from uamctl.params.client import ParamClient, ReadFinished
from uamctl.params.px4_metadata import ParamType


class _KeepOpen(io.BytesIO):
    def close(self) -> None:
        pass


def test_splitter_cuts_an_arbitrarily_chunked_stream() -> None:
    codec = MavCodec(1, 1)
    frames = [codec.encode(message_class("HEARTBEAT")(2, 12, 129, 393216, 4, 3)) for _ in range(20)]
    frames += [codec.encode(message_class("STATUSTEXT")(6, b"hello")) for _ in range(5)]
    stream = b"\x00\x11junk" + b"".join(frames[:10]) + b"\x42" + b"".join(frames[10:])
    rng = random.Random(3)
    sp = FrameSplitter()
    got, pos = [], 0
    while pos < len(stream):
        n = rng.randint(1, 40)
        got += sp.feed(stream[pos : pos + n])
        pos += n
    assert got == frames and sp.skipped_bytes == 7


def test_tap_records_both_directions_and_passes_everything_through() -> None:
    out = _KeepOpen()
    rec = TlogRecorder(out).start()
    client = ParamClient(now_s=100.0)
    now = [100.0]
    tap = TlogTap(client, rec, unix_offset_s=1_700_000_000.0, clock=lambda: now[0])
    tap.read("MPC_THR_HOVER", 100.0)
    sent = tap.data_to_send()                         # the PARAM_REQUEST_READ
    px4 = MavCodec(1, 1)
    answer = px4.encode(message_class("PARAM_VALUE")(b"MPC_THR_HOVER", 0.45, ParamType.REAL32, 200, 7))
    tap.receive_data(answer[:10], 100.25)             # split across two reads, like a UART
    tap.receive_data(answer[10:], 100.25)
    assert tap.idle                                   # attribute passed through to the client
    rec.close()
    log = read_tlog(out.getvalue())
    assert [r.frame for r in log.records] == [*sent, answer]
    assert [r.message.get_type() for r in log.records] == ["PARAM_REQUEST_READ", "PARAM_VALUE"]
    assert [r.timestamp_us for r in log.records] == [1_700_000_100_000_000, 1_700_000_100_250_000]


def test_tap_keeps_the_endpoints_events() -> None:
    rec = TlogRecorder(_KeepOpen()).start()
    client = ParamClient(now_s=0.0)
    tap = TlogTap(client, rec, unix_offset_s=0.0)
    tap.read("MPC_THR_HOVER", 0.0)
    tap.data_to_send()
    px4 = MavCodec(1, 1)
    tap.receive_data(px4.encode(message_class("PARAM_VALUE")(b"MPC_THR_HOVER", 0.45, 9, 200, 7)), 0.1)
    evs = tap.events()
    assert any(isinstance(e, ReadFinished) and e.ok for e in evs)
    rec.close()
