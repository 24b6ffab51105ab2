"""Record a link's MAVLink traffic, both directions, to a .tlog without touching the link code.

:class:`TlogTap` wraps any sans-IO endpoint with the ``receive_data / data_to_send / events /
next_deadline / handle_timer`` surface (``uamctl.link.client.MavlinkClient``,
``uamctl.params.client.ParamClient``) and is handed to ``uamctl.link.transport.open_link`` in
its place::

    tap = TlogTap(core.client, TlogRecorder(path).start(), unix_offset_s=time.time() - loop.time(),
                  clock=loop.time)
    transport = await open_link(tap, uri, on_events)

Received bytes are cut into whole frames first (a serial read returns any number of bytes; a
.tlog record holds exactly one frame); bytes that cannot start a frame are skipped and counted.
Timestamps are the endpoint's ``now_s`` plus ``unix_offset_s`` (the glue measures it once);
frames sent are stamped with ``clock()`` (the transport's ``loop.time``) if given, else with the
last ``now_s`` the endpoint saw.
Recording never raises into the link: the recorder drops and counts when full.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from uamctl.logs.recorder import TlogRecorder
from uamctl.logs.tlog import frame_length

_MAX_FRAME = 280


class FrameSplitter:
    """Bytes in, whole MAVLink v1/v2 frames out (by the header's length; no CRC check here)."""

    def __init__(self) -> None:
        self._buf = bytearray()
        self.skipped_bytes = 0

    def feed(self, data: bytes) -> list[bytes]:
        buf = self._buf
        buf += data
        out: list[bytes] = []
        while buf:
            if buf[0] not in (0xFE, 0xFD):
                i = min((j for j in (buf.find(b"\xfe"), buf.find(b"\xfd")) if j >= 0), default=len(buf))
                self.skipped_bytes += i
                del buf[:i]
                continue
            n = frame_length(buf, 0)
            if n is None:      # header incomplete
                break
            if len(buf) < n:
                break
            out.append(bytes(buf[:n]))
            del buf[:n]
        if len(buf) > _MAX_FRAME:  # cannot be a partial frame any more
            self.skipped_bytes += len(buf)
            buf.clear()
        return out


class TlogTap:
    def __init__(self, endpoint: Any, recorder: TlogRecorder, unix_offset_s: float,
                 clock: Callable[[], float] | None = None) -> None:
        self.endpoint = endpoint
        self.recorder = recorder
        self.unix_offset_s = unix_offset_s
        self._clock = clock
        self.splitter = FrameSplitter()
        self._last_now_s = 0.0

    def _us(self, now_s: float) -> int:
        return max(0, int(round((now_s + self.unix_offset_s) * 1e6)))

    def receive_data(self, data: bytes, now_s: float) -> None:
        self._last_now_s = now_s
        t = self._us(now_s)
        for frame in self.splitter.feed(data):
            self.recorder.record_frame(t, frame)
        self.endpoint.receive_data(data, now_s)

    def data_to_send(self) -> list[bytes]:
        out = self.endpoint.data_to_send()
        t = self._us(self._clock() if self._clock is not None else self._last_now_s)
        for frame in out:
            self.recorder.record_frame(t, frame)
        return out

    def events(self) -> list[Any]:
        return self.endpoint.events()

    def next_deadline(self) -> float:
        return self.endpoint.next_deadline()

    def handle_timer(self, now_s: float) -> None:
        self._last_now_s = now_s
        self.endpoint.handle_timer(now_s)

    def __getattr__(self, name: str) -> Any:
        # anything else (send_attitude_rate, mode_name, ...) goes to the wrapped endpoint
        return getattr(self.endpoint, name)
