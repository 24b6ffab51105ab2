"""The flight recorder's buffer and writer: records packed by the caller, written by a thread.

The producer side packs each ULog message straight into a preallocated byte ring with a
precompiled ``struct`` (:meth:`ULogRecorder.packer`: header, timestamp and fields in one
``pack_into``) and publishes it by advancing the ring's head: no lock, no I/O, no allocation
beyond the call's arguments, no waiting. The writer thread does no Python work on records at
all: it wakes every ``flush_interval_s``, writes the bytes between the ring's tail and head in
one or two ``write`` calls (the interpreter lock is released for the system call) preceded by a
sync (S) message, and fsyncs every ``fsync_interval_s``. So the control thread never waits for
the interpreter lock behind record encoding (what the writer used to do: it held the lock for
the whole encoding of a batch, and a control thread coming back from a socket call waited up to
the interpreter's 5 ms switch interval for it; docs/flight-logs.md has the measurements).

Single producer: every record of one recorder comes from one thread (the flight's event loop).
The ring holds ``buffer_bytes``; a record that does not fit (the writer fell behind: a stalled
SD card) is dropped and counted, never waited for, and once space is back the producer writes
a ULog dropout (O) message and a warning string into the log, so the gap is visible in Flight
Review; :attr:`stats` counts it for the end-of-flight summary. A record that does not fit its
schema is a bug in the caller: it is counted and remembered (``stats.last_error``) rather than
raised, so a logging bug cannot stop a flight; tests run with ``strict=True`` to make it raise.

A file cut at any byte (power loss) loses at most the unwritten tail and still opens with every
complete record (see :mod:`uamctl.logs.ulog_reader`): the writer only ever writes whole
messages (the head is published after a message is complete).
"""

from __future__ import annotations

import io
import os
import struct
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, BinaryIO, cast

from uamctl.config.schema import param
from uamctl.logs import ulog_format as uf
from uamctl.logs.ulog_writer import (
    ULogEncoder,
    encode_dropout,
    encode_logging,
    encode_sync,
    level_code,
)

_MAX_MESSAGE = 3 + 0xFFFF
"""The largest ULog message (header + the largest payload): the ring's slack past its end, where
a message that wraps is packed before its tail is copied to the ring's start."""
_SYNC = encode_sync()


@dataclass(frozen=True, slots=True, kw_only=True)
class RecorderConfig:
    buffer_bytes: int = param(4 * 2**20, unit="B", lo=4096, hi=2**30,
                              doc="packed records waiting to be written before new ones are dropped (4 MiB: 40 s of a "
                                  "flight log at 100 kB/s); allocated and touched at start, never grown")
    flush_interval_s: float = param(0.2, unit="s", lo=0.005, hi=10.0, doc="how often the writer thread writes")
    fsync_interval_s: float = param(1.0, unit="s", lo=0.0, hi=60.0, doc="how often the file is fsynced to the medium (0 = never)")


@dataclass(slots=True)
class RecorderStats:
    recorded: int = 0           # records accepted into the buffer
    dropped: int = 0            # records refused because the buffer was full
    rejected: int = 0           # records that did not fit their schema (caller bug)
    written: int = 0            # records written to the file
    bytes_written: int = 0
    write_errors: int = 0
    max_buffered_bytes: int = 0  # the most bytes ever waiting for the writer
    buffer_bytes: int = 0       # the buffer's size
    last_error: str = ""

    def summary(self, what: str = "flight log") -> str:
        """One line for the end of a flight: what was written, and any loss said plainly."""
        line = (f"{what}: {self.written} records, {self.bytes_written / 1e6:.1f} MB written, "
                f"buffer peak {self.max_buffered_bytes / 1024:.0f} of {self.buffer_bytes / 1024:.0f} KiB")
        losses = [f"{n} {name}" for n, name in ((self.dropped, "dropped (buffer full)"),
                                                (self.rejected, "rejected (did not fit their topic)"),
                                                (self.write_errors, "write errors")) if n]
        if losses:
            line += "; WARNING: " + ", ".join(losses) + (f" ({self.last_error})" if self.last_error else "")
        else:
            line += ", none dropped"
        return line


class _BackgroundSink:
    """A byte ring filled by one producer thread and written to a file by a writer thread."""

    def __init__(self, out: BinaryIO | str, config: RecorderConfig, name: str) -> None:
        self._own = isinstance(out, (str, os.PathLike))
        # unbuffered: the ring is the buffer; each write is one system call with the lock released
        self._fh: BinaryIO = (cast(BinaryIO, open(out, "wb", buffering=0)) if isinstance(out, (str, os.PathLike))
                              else out)
        try:
            self._fd: int | None = self._fh.fileno() if self._own else None
        except (OSError, io.UnsupportedOperation):
            self._fd = None
        self.config = config
        self._stats = RecorderStats(buffer_bytes=config.buffer_bytes)
        cap = self._cap = config.buffer_bytes
        self._buf = bytearray(cap + _MAX_MESSAGE)   # zero-filled: resident from the start
        self._mv = memoryview(self._buf)
        self._head = 0          # bytes published by the producer (total since start)
        self._pos = 0           # head % cap: where the next message goes
        self._tail = 0          # bytes written by the writer (total since start)
        self._recorded = 0
        self._dropped = 0
        self._max_depth = 0
        self._wake = threading.Event()
        self._closing = False
        self._slow = False      # closing, or drops not yet reported: the producer takes _reserve's path
        self._failed = False
        self._drop_first_us = -1
        self._drop_last_us = -1
        self._drops_reported = 0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._started = False

    @property
    def stats(self) -> RecorderStats:
        s = self._stats
        s.recorded, s.dropped, s.max_buffered_bytes = self._recorded, self._dropped, self._max_depth
        return s

    # ---- producer side ---------------------------------------------------------------------
    def _reserve(self, n: int, timestamp_us: int) -> int:
        """Where the next ``n`` bytes go (then :meth:`_commit`), or -1: full, dropped and counted."""
        if self._head + n - self._tail > self._cap or self._closing:
            self._dropped += 1
            self._slow = True
            if self._drop_first_us < 0:
                self._drop_first_us = timestamp_us
            self._drop_last_us = timestamp_us
            return -1
        if self._dropped != self._drops_reported and not self._report_drops(n):
            return self._reserve_failed(timestamp_us)
        return self._pos

    def _reserve_failed(self, timestamp_us: int) -> int:
        self._dropped += 1
        self._drop_last_us = timestamp_us
        return -1

    def _commit(self, pos: int, n: int) -> None:
        """Publish the ``n`` bytes packed at ``pos`` (a message past the ring's end wraps)."""
        end = pos + n
        cap = self._cap
        if end >= cap:
            end -= cap
            if end:
                self._mv[0:end] = self._mv[cap:cap + end]
        self._pos = end
        head = self._head = self._head + n
        self._recorded += 1
        depth = head - self._tail
        if depth > self._max_depth:
            self._max_depth = depth

    def _put_bytes(self, data: bytes, timestamp_us: int) -> bool:
        n = len(data)
        pos = self._reserve(n, timestamp_us)
        if pos < 0:
            return False
        self._mv[pos:pos + n] = data
        self._commit(pos, n)
        return True

    def _report_drops(self, then: int) -> bool:
        """Write what was dropped (the subclass's report) before the next record, if both fit."""
        report = self._drop_report(self._dropped - self._drops_reported, self._drop_first_us, self._drop_last_us)
        n = len(report)
        if self._head + n + then - self._tail > self._cap:
            return False
        self._drops_reported = self._dropped
        self._drop_first_us = -1
        self._slow = self._closing
        if n:
            pos = self._pos
            self._mv[pos:pos + n] = report
            self._commit(pos, n)
            self._recorded -= 1   # a report, not a record
        return True

    def _reject(self, exc: Exception, strict: bool) -> bool:
        self._stats.rejected += 1
        self._stats.last_error = str(exc)
        if strict:
            raise exc
        return False

    # ---- writer thread ---------------------------------------------------------------------
    def _write(self, data: bytes | memoryview) -> None:
        if self._failed or not data:
            return
        try:
            view = memoryview(data)
            while view:
                n = self._fh.write(view)
                if n is None:   # a non-blocking raw file with nothing written: try again
                    continue
                self._stats.bytes_written += n
                view = view[n:]
        except (OSError, ValueError) as exc:
            self._failed = True
            self._stats.write_errors += 1
            self._stats.last_error = f"log write failed: {exc}"

    def _write_parts(self, parts: list[bytes | memoryview]) -> None:
        """One ``writev`` system call for the whole batch where the file has a descriptor: the
        writer thread takes the interpreter lock back once per batch, not once per part."""
        fd = self._fd
        if fd is None or self._failed:
            for part in parts:
                self._write(part)
            return
        try:
            n = os.writev(fd, parts)
        except OSError as exc:
            self._failed = True
            self._stats.write_errors += 1
            self._stats.last_error = f"log write failed: {exc}"
            return
        self._stats.bytes_written += n
        for part in parts:   # a short write (rare on a file): the rest one part at a time
            size = len(part)
            if n >= size:
                n -= size
                continue
            self._write(memoryview(part)[n:])
            n = 0

    def _batch_prefix(self) -> bytes:
        return b""

    def _drop_report(self, count: int, first_us: int, last_us: int) -> bytes:
        return b""

    def _drain_once(self) -> None:
        recorded = self._recorded   # read before the head: never counts a record not yet written
        head = self._head
        tail = self._tail
        if head == tail:
            return
        cap = self._cap
        a, b = tail % cap, head % cap
        parts: list[bytes | memoryview] = [self._batch_prefix(), self._mv[a:b]]
        if a >= b:   # wrapped (or exactly one whole ring)
            parts[1:] = [self._mv[a:cap], self._mv[0:b]]
        self._write_parts(parts)
        self._tail = head
        self._stats.written = recorded
        if not self._failed:
            try:
                self._fh.flush()
            except (OSError, ValueError) as exc:
                self._failed = True
                self._stats.write_errors += 1
                self._stats.last_error = f"log flush failed: {exc}"

    def _fsync(self) -> None:
        if self._failed:
            return
        try:
            os.fsync(self._fh.fileno())
        except (OSError, ValueError, AttributeError, io.UnsupportedOperation):
            pass  # not a real file (BytesIO in tests) or a medium without fsync

    def _run(self) -> None:
        last_fsync = time.monotonic()
        while True:
            self._wake.wait(self.config.flush_interval_s)
            closing = self._closing
            self._drain_once()
            now = time.monotonic()
            if self.config.fsync_interval_s > 0 and now - last_fsync >= self.config.fsync_interval_s:
                self._fsync()
                last_fsync = now
            if closing:
                self._drain_once()
                return

    # ---- lifecycle --------------------------------------------------------------------------
    def _start(self, preamble: bytes) -> None:
        if self._started:
            raise RuntimeError("recorder already started")
        self._write(preamble)
        if not self._failed:
            self._fh.flush()
        self._started = True
        self._thread.start()

    @property
    def healthy(self) -> bool:
        return not self._failed

    def close(self, timeout_s: float = 10.0) -> RecorderStats:
        """Write everything buffered, fsync, stop the thread; returns the final counts."""
        self._closing = self._slow = True
        if self._started and self._thread.is_alive():
            self._wake.set()
            self._thread.join(timeout_s)
        if self._started and not self._thread.is_alive() and self._dropped != self._drops_reported:
            # drops at the very end (no record came after them to carry the report)
            count = self._dropped - self._drops_reported
            self._write(self._drop_report(count, self._drop_first_us, self._drop_last_us))
            self._drops_reported += count
        self._fsync()
        if self._own:
            try:
                self._fh.close()
            except OSError as exc:
                self._stats.last_error = f"log close failed: {exc}"
        return self.stats

    def __enter__(self):  # type: ignore[no-untyped-def]
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class Packer:
    """One topic's D message as a single precompiled struct: ``(msg size, 'D', msg id)``, the
    timestamp and the fields flattened (arrays as their elements, in order). ``put(t_us, *fields)``
    packs it straight into the recorder's ring; the values are exactly what
    :meth:`~uamctl.logs.topic_schema.TopicSchema.pack` takes, flattened."""

    __slots__ = ("name", "size", "items", "written", "_st", "_pack_into", "_hdr", "_rec")

    def __init__(self, rec: ULogRecorder, name: str) -> None:
        schema = rec.encoder.topics[name]
        self.name = name
        self._st = struct.Struct("<HBH" + schema.struct_format.removeprefix("<"))
        self._pack_into = self._st.pack_into
        self.size = self._st.size
        self.items = len(self._st.unpack(bytes(self.size)))   # values packed, the 3 of the header included
        self.written = 0   # records packed (dropped and rejected ones not counted)
        self._hdr = (schema.size + 2, uf.DATA, rec.encoder.msg_id(name))
        self._rec = rec

    def put(self, *values: Any) -> bool:
        """Pack ``timestamp_us, *flat_fields`` as one D message; False if dropped or rejected.
        (The ring's bookkeeping of :meth:`_BackgroundSink._commit` inlined: this runs ~10 times
        a control cycle.)"""
        rec = self._rec
        n = self.size
        head = rec._head
        if head + n - rec._tail > rec._cap or rec._slow:
            pos = rec._reserve(n, values[0] if values and isinstance(values[0], int) else 0)
            if pos < 0:
                return False
            head = rec._head
        else:
            pos = rec._pos
        try:
            self._pack_into(rec._buf, pos, *self._hdr, *values)
        except struct.error as exc:
            return rec._reject(ValueError(f"{self.name}: a value does not fit its field type ({exc})"), rec.strict)
        end = pos + n
        if end >= rec._cap:
            rec._commit(pos, n)
        else:
            rec._pos = end
            head = rec._head = head + n
            rec._recorded += 1
            if head - rec._tail > rec._max_depth:
                rec._max_depth = head - rec._tail
        self.written += 1
        return True


class BlockPacker:
    """Several topics' D messages that are written together (a control cycle's own topics) as one
    precompiled struct: one reservation and one ``pack_into`` for all, the same bytes as each
    topic's :class:`Packer` would write one after the other. ``put(*values)`` takes, topic after
    topic, its header (``headers[i]``, unpacked) then ``timestamp_us, *flat_fields``. When the
    ring is short of room (or a value does not fit) it falls back to one topic at a time, so
    drops and rejections are counted per record as usual."""

    __slots__ = ("names", "size", "headers", "_pack_into", "_packers", "_rec")

    def __init__(self, rec: ULogRecorder, names: Sequence[str]) -> None:
        self._packers = tuple(rec.packer(name) for name in names)
        self.names = tuple(names)
        self._pack_into = struct.Struct(
            "<" + "".join(p._st.format.removeprefix("<") for p in self._packers)).pack_into
        self.size = sum(p.size for p in self._packers)
        self.headers = tuple(p._hdr for p in self._packers)
        self._rec = rec

    def put(self, *values: Any) -> bool:
        rec = self._rec
        n = self.size
        head = rec._head
        if head + n - rec._tail > rec._cap or rec._slow:
            return self._put_each(values)
        pos = rec._pos
        try:
            self._pack_into(rec._buf, pos, *values)
        except struct.error:
            return self._put_each(values)   # finds and rejects the record that does not fit
        end = pos + n
        if end >= rec._cap:
            rec._commit(pos, n)
            rec._recorded += len(self._packers) - 1
        else:
            rec._pos = end
            head = rec._head = head + n
            rec._recorded += len(self._packers)
            if head - rec._tail > rec._max_depth:
                rec._max_depth = head - rec._tail
        for p in self._packers:
            p.written += 1
        return True

    def _put_each(self, values: tuple[Any, ...]) -> bool:
        ok = True
        i = 0
        for p in self._packers:
            ok = p.put(*values[i + 3:i + p.items]) and ok
            i += p.items
        return ok


class ULogRecorder(_BackgroundSink):
    """Record ULog topics to a file without ever blocking the caller (see the module docstring)."""

    def __init__(self, out: BinaryIO | str, encoder: ULogEncoder, config: RecorderConfig | None = None,
                 *, strict: bool = False) -> None:
        super().__init__(out, config or RecorderConfig(), "ulog-recorder")
        self.encoder = encoder
        self.strict = strict
        self._schemas = dict(encoder.topics)
        self._packers: dict[str, Packer] = {}

    def start(self) -> ULogRecorder:
        """Write the header and definitions (synchronously, before flight) and start the writer.
        Records given before this wait in the buffer."""
        self._start(self.encoder.definitions())
        return self

    def packer(self, topic: str) -> Packer:
        """The fast path for one topic's records (built once per topic)."""
        p = self._packers.get(topic)
        if p is None:
            p = self._packers[topic] = Packer(self, topic)
        return p

    def block(self, topics: Sequence[str]) -> BlockPacker:
        """The fast path for several topics written together (see :class:`BlockPacker`)."""
        return BlockPacker(self, topics)

    def record(self, topic: str, timestamp_us: int, values: Sequence[object]) -> bool:
        """Queue one record of ``topic`` (multi_id 0), fields as :meth:`TopicSchema.pack` takes
        them (arrays as sequences). False if it was dropped or rejected."""
        try:
            p = self.packer(topic)
            data = p._st.pack(*p._hdr, *self._schemas[topic].flatten(timestamp_us, values))
        except (KeyError, ValueError, TypeError, struct.error) as exc:
            return self._reject(ValueError(f"record {topic}: {exc}"), self.strict)
        return self._put_bytes(data, timestamp_us)

    def record_object(self, topic: str, timestamp_us: int, obj: object) -> bool:
        try:
            p = self.packer(topic)
            data = p._st.pack(*p._hdr, *self._schemas[topic].flatten_object(timestamp_us, obj))
        except (KeyError, ValueError, TypeError, struct.error) as exc:
            return self._reject(ValueError(f"record {topic}: {exc}"), self.strict)
        return self._put_bytes(data, timestamp_us)

    def event(self, timestamp_us: int, text: str, level: str | int = "INFO", tag: int | None = None) -> bool:
        """A logged string (L, or C with a tag): mode changes, failsafes, errors."""
        try:
            data = ULogEncoder.log_string(timestamp_us, text, level, tag)
        except (ValueError, TypeError) as exc:
            return self._reject(exc, self.strict)
        return self._put_bytes(data, timestamp_us)

    def parameter_changed(self, timestamp_us: int, name: str, value: int | float) -> bool:
        try:
            data = ULogEncoder.parameter_changed(name, value)
        except (ValueError, TypeError) as exc:
            return self._reject(exc, self.strict)
        return self._put_bytes(data, timestamp_us)

    def count_rejected(self, exc: Exception) -> None:
        """A record its producer could not build (a logging bug): counted, raised only if strict."""
        self._reject(ValueError(f"encoding a record failed: {type(exc).__name__}: {exc}"), self.strict)

    def _batch_prefix(self) -> bytes:
        return _SYNC

    def _drop_report(self, count: int, first_us: int, last_us: int) -> bytes:
        duration_ms = max(1, (last_us - first_us) // 1000) if first_us >= 0 else 1
        text = f"recorder buffer full: dropped {count} records"
        return encode_dropout(duration_ms) + encode_logging(level_code("WARNING"), max(last_us, 0), text)


class TlogRecorder(_BackgroundSink):
    """Record raw MAVLink frames (both directions) to a .tlog without blocking the link."""

    _ts_pack_into = staticmethod(struct.Struct(">Q").pack_into)

    def __init__(self, out: BinaryIO | str, config: RecorderConfig | None = None) -> None:
        super().__init__(out, config or RecorderConfig(), "tlog-recorder")

    def start(self) -> TlogRecorder:
        self._start(b"")
        return self

    def record_frame(self, unix_time_us: int, frame: bytes) -> bool:
        """One .tlog record: the big-endian µs timestamp, then the frame as it went on the wire
        (the ring's bookkeeping inlined: several frames a control cycle)."""
        n = 8 + len(frame)
        if not 0 <= unix_time_us < 2**64:
            return self._reject(ValueError(f"tlog timestamp {unix_time_us} out of range"), False)
        if n > _MAX_MESSAGE:
            return self._reject(ValueError(f"tlog frame of {len(frame)} bytes is not a MAVLink frame"), False)
        head = self._head
        if head + n - self._tail > self._cap or self._slow:
            pos = self._reserve(n, unix_time_us)
            if pos < 0:
                return False
            head = self._head
        else:
            pos = self._pos
        self._ts_pack_into(self._buf, pos, unix_time_us)
        end = pos + n
        self._mv[pos + 8:end] = frame
        if end >= self._cap:
            self._commit(pos, n)
            return True
        self._pos = end
        head = self._head = head + n
        self._recorded += 1
        if head - self._tail > self._max_depth:
            self._max_depth = head - self._tail
        return True
