"""The background recorder: never blocks, counts drops, and what it wrote reads back."""

from __future__ import annotations

import io
import threading

import numpy as np
from pyulog import ULog

from uamctl.logs.recorder import RecorderConfig, TlogRecorder, ULogRecorder
from uamctl.logs.tlog import read_tlog
from uamctl.logs.topics import UAMCTL_TOPICS
from uamctl.logs.ulog_reader import read_ulog
from uamctl.logs.ulog_writer import ULogEncoder
from uamctl.mavlink.codec import MavCodec, message_class


class _KeepOpen(io.BytesIO):
    def close(self) -> None:  # the recorder closes only files it opened; keep the buffer readable
        pass


def _encoder() -> ULogEncoder:
    return ULogEncoder(UAMCTL_TOPICS, start_timestamp_us=0, parameters={"COM_OF_LOSS_T": 1.0})


def test_recorded_flight_reads_back_in_both_readers(tmp_path) -> None:
    path = tmp_path / "flight.ulg"
    rec = ULogRecorder(str(path), _encoder(), RecorderConfig(flush_interval_s=0.01), strict=True).start()
    for i in range(3000):
        t = 1000 + 4000 * i
        assert rec.record("uam_loop_timing", t, [0.004, 0.0005 + 1e-7 * i, 1e-5, i // 1000, i])
        if i % 250 == 0:
            rec.event(t, f"step {i}", "INFO")
    stats = rec.close()
    assert stats.recorded == 3012 and stats.dropped == 0 and stats.written == 3012
    ours = read_ulog(str(path))
    ref = ULog(str(path))
    lt = ours.topic("uam_loop_timing")
    assert len(lt) == 3000 and lt.timestamp_us[-1] == 1000 + 4000 * 2999
    np.testing.assert_array_equal(lt.data["compute_s"], ref.get_dataset("uam_loop_timing").data["compute_s"])
    assert lt.data["overruns"][-1] == 2
    assert [s.text for s in ours.logged_strings][:2] == ["step 0", "step 250"]
    assert ours.sync_count >= 1 and not ours.file_corruption


def test_full_buffer_drops_without_blocking_and_reports_a_dropout() -> None:
    out = _KeepOpen()
    # A long flush interval: the writer does not drain until close(), so the buffer fills.
    rec = ULogRecorder(out, _encoder(), RecorderConfig(buffer_bytes=4096, flush_interval_s=10.0)).start()
    accepted = [rec.record("uam_mode", 1_000_000 + 10_000 * i, [14, 2, 0, False, 0, 0, 0]) for i in range(400)]
    fits = 4096 // 23    # a uam_mode D message: 3 header + 2 msg id + 8 timestamp + 10 field bytes
    assert accepted == [True] * fits + [False] * (400 - fits)
    stats = rec.close()
    assert (stats.recorded, stats.dropped, stats.written) == (fits, 400 - fits, fits)
    assert stats.max_buffered_bytes == 23 * fits and "dropped" in stats.summary()
    log = read_ulog(out.getvalue())
    assert len(log.topic("uam_mode")) == fits
    assert log.dropouts and log.dropouts[0].duration_ms == (399 - fits) * 10
    assert any(f"dropped {400 - fits} records" in s.text for s in log.logged_strings)


def test_drops_are_reported_in_place_once_the_writer_catches_up() -> None:
    out = _KeepOpen()
    rec = ULogRecorder(out, _encoder(), RecorderConfig(buffer_bytes=4096, flush_interval_s=10.0)).start()
    t = [1_000_000 + 10_000 * i for i in range(300)]
    ok = [rec.record("uam_mode", t[i], [i % 20, 1, 0, False, 0, 0, 0]) for i in range(200)]
    rec._drain_once()       # what the writer thread does when it wakes (it sleeps 10 s here)
    ok += [rec.record("uam_mode", t[i], [i % 20, 1, 0, False, 0, 0, 0]) for i in range(200, 300)]
    stats = rec.close()
    fits = 4096 // 23
    assert ok == [True] * fits + [False] * (200 - fits) + [True] * 100
    assert stats.dropped == 200 - fits and stats.written == fits + 100
    log = read_ulog(out.getvalue())
    ts = log.topic("uam_mode").timestamp_us
    assert list(ts) == t[:fits] + t[200:]
    # the dropout sits between the last record before the gap and the first after it
    assert [d.duration_ms for d in log.dropouts] == [(199 - fits) * 10]
    assert not log.file_corruption


def test_records_wrap_around_the_ring_intact() -> None:
    out = _KeepOpen()
    rec = ULogRecorder(out, _encoder(), RecorderConfig(buffer_bytes=4096, flush_interval_s=10.0)).start()
    n = 0
    for _ in range(9):      # fill, drain, fill...: messages straddle the ring's end (33 B each, 4096 B ring)
        for _ in range(100):
            assert rec.record("uam_loop_timing", 1 + n, [0.004, 1e-4 * n, 0.0, 0, n])
            n += 1
        rec._drain_once()
    stats = rec.close()
    assert stats.dropped == 0 and stats.written == n
    lt = read_ulog(out.getvalue()).topic("uam_loop_timing")
    assert list(lt.data["cycle"]) == list(range(n))
    np.testing.assert_allclose(lt.data["compute_s"], np.float32(1e-4 * np.arange(n)))


def test_bad_record_is_counted_not_raised() -> None:
    out = _KeepOpen()
    rec = ULogRecorder(out, _encoder()).start()
    assert not rec.record("uam_mode", 1, [14, 2])            # too few values
    assert not rec.record("uam_mode", 1, [300, 2, 0, False, 0, 0, 0])  # 300 does not fit uint8
    assert not rec.record("no_such_topic", 1, [])
    stats = rec.close()
    assert stats.rejected == 3 and "uam_mode" in stats.last_error or "no_such_topic" in stats.last_error


def test_producer_in_another_thread_while_writer_drains() -> None:
    out = _KeepOpen()
    rec = ULogRecorder(out, _encoder(), RecorderConfig(flush_interval_s=0.005)).start()

    def produce() -> None:
        for i in range(20000):
            rec.record("uam_mode", i + 1, [i % 20, 1, 0, False, 0, 0, 0])

    th = threading.Thread(target=produce)
    th.start()
    th.join()
    stats = rec.close()
    log = read_ulog(out.getvalue())
    n = len(log.topic("uam_mode"))
    assert n == stats.written == 20000 - stats.dropped
    ts = log.topic("uam_mode").timestamp_us
    assert np.all(np.diff(ts.astype(np.int64)) > 0)   # order kept


def test_tlog_recorder_round_trip() -> None:
    out = _KeepOpen()
    codec = MavCodec(1, 195)
    rec = TlogRecorder(out).start()
    hb = message_class("HEARTBEAT")(18, 8, 0, 0, 4, 3)
    frames = [codec.encode(hb) for _ in range(5)]
    for i, f in enumerate(frames):
        assert rec.record_frame(1_700_000_000_000_000 + i * 1000, f)
    rec.close()
    log = read_tlog(out.getvalue())
    assert [r.timestamp_us for r in log.records] == [1_700_000_000_000_000 + i * 1000 for i in range(5)]
    assert [r.frame for r in log.records] == frames
    assert log.records[0].message.get_type() == "HEARTBEAT" and log.records[0].message.type == 18


def test_law_status_is_logged_as_is() -> None:
    from uamctl.control.registry import make_position_law
    from uamctl.control.types import PositionReference, TranslationalState

    law = make_position_law("gftsmc")
    law.update(TranslationalState((0.3, 0.0, -2.0), (0.0, 0.0, 0.0)), PositionReference((0.0, 0.0, -2.0)), 0.004)
    st = law.status()
    out = _KeepOpen()
    rec = ULogRecorder(out, _encoder(), strict=True).start()
    assert rec.record_object("uam_position_law", 5000, st)
    rec.close()
    t = ULog(io.BytesIO(out.getvalue())).get_dataset("uam_position_law").data
    assert t["error[0]"][0] == np.float32(st.error[0]) == np.float32(0.3)
    assert t["sliding_variable[0]"][0] == np.float32(st.sliding_variable[0])
    assert t["updates"][0] == st.updates == 1


def test_tlog_frames_wrap_around_the_ring_intact() -> None:
    out = _KeepOpen()
    codec = MavCodec(1, 195)
    rec = TlogRecorder(out, RecorderConfig(buffer_bytes=4096, flush_interval_s=10.0)).start()
    frames = [codec.encode(message_class("SYSTEM_TIME")(1_700_000_000_000_000 + i, i)) for i in range(600)]
    for k, f in enumerate(frames):
        assert rec.record_frame(1_700_000_000_000_000 + k, f)
        if k % 80 == 79:
            rec._drain_once()
    rec.close()
    log = read_tlog(out.getvalue())
    assert [r.frame for r in log.records] == frames and log.bad_frames == 0


def test_a_block_of_topics_writes_what_each_would_and_falls_back_one_by_one() -> None:
    out = _KeepOpen()
    rec = ULogRecorder(out, _encoder(), RecorderConfig(buffer_bytes=4096, flush_interval_s=10.0)).start()
    block = rec.block(("uam_loop_timing", "uam_mode"))
    h_loop, h_mode = block.headers
    n = 0
    while block.put(*h_loop, 10 + n, 0.004, 1e-4, 0.0, 0, n, *h_mode, 10 + n, 14, 2, 0, False, 0, 0, 0):
        n += 1                       # 33 + 23 bytes a block: the ring holds 73 of them
    assert n == 4096 // 56
    # the block did not fit (8 bytes left): one topic at a time, each record dropped and counted
    st = rec.stats
    assert (st.recorded, st.dropped) == (2 * n, 2)
    rec._drain_once()
    # a value that does not fit (nav_state 300 in a uint8): that record rejected, the other written
    assert not block.put(*h_loop, 9000, 0.004, 1e-4, 0.0, 0, 9000, *h_mode, 9000, 300, 2, 0, False, 0, 0, 0)
    assert block.put(*h_loop, 9001, 0.004, 1e-4, 0.0, 0, 9001, *h_mode, 9001, 14, 2, 0, False, 0, 0, 0)
    stats = rec.close()
    assert stats.rejected == 1 and stats.dropped == 2
    log = read_ulog(out.getvalue())
    assert list(log.topic("uam_loop_timing").data["cycle"]) == [*range(n), 9000, 9001]
    assert list(log.topic("uam_mode").timestamp_us) == [10 + k for k in range(n)] + [9001]
    assert log.dropouts and not log.file_corruption
