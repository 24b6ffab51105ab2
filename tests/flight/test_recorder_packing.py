"""The recorder packs on the caller's thread now; the log must say exactly what it said when the
writer thread encoded (tests/flight/recorder_script.py, tests/data/flight_recorder_golden.ulg.gz)."""

from __future__ import annotations

import gzip
import math
import struct
from pathlib import Path

import numpy as np
from pyulog import ULog
from recorder_script import play

from uamctl.flight.flight_log import FlightRecorder
from uamctl.logs import ulog_format as uf
from uamctl.logs.ulog_reader import read_ulog

GOLDEN = Path(__file__).parents[1] / "data" / "flight_recorder_golden.ulg.gz"


def _data_messages(raw: bytes) -> tuple[dict[int, str], dict[str, list[bytes]], list[bytes]]:
    """(msg id → topic, topic → its D payloads in order, the L/C/O messages in order)."""
    i = uf.HEADER_SIZE
    names: dict[int, str] = {}
    data: dict[str, list[bytes]] = {}
    other: list[bytes] = []
    while i + 3 <= len(raw):
        size, kind = uf.MSG_HEADER.unpack_from(raw, i)
        payload = raw[i + 3:i + 3 + size]
        if kind == uf.ADD_LOGGED:
            _, msg_id = struct.unpack_from("<BH", payload)
            names[msg_id] = payload[3:].decode()
        elif kind == uf.DATA:
            (msg_id,) = struct.unpack_from("<H", payload)
            data.setdefault(names[msg_id], []).append(payload[2:])
        elif kind in (uf.LOGGING, uf.LOGGING_TAGGED, uf.DROPOUT):
            other.append(bytes([kind]) + payload)
        i += 3 + size
    return names, data, other


def test_caller_side_packing_writes_the_same_log_as_the_writer_thread_did(tmp_path) -> None:
    path = tmp_path / "now.ulg"
    rec = FlightRecorder(path, None, 100.0, info={"mission": "golden"}, strict=True).start()
    play(rec)
    stats = rec.close(result="flight succeeded")
    assert stats.dropped == stats.rejected == stats.write_errors == 0, stats.last_error
    golden = gzip.decompress(GOLDEN.read_bytes())
    _, before, before_msgs = _data_messages(golden)
    _, now, now_msgs = _data_messages(path.read_bytes())
    # every topic, every record, byte for byte (the same fields, values, timestamps, order)
    assert sorted(now) == sorted(before)
    for topic, records in before.items():
        assert len(now[topic]) == len(records), topic
        for k, (a, b) in enumerate(zip(now[topic], records, strict=True)):
            assert a == b, f"{topic} record {k} differs"
    # the messages too, but the result's, stamped with the wall clock at close
    assert now_msgs[:-2] == before_msgs[:-2] and len(now_msgs) == len(before_msgs)
    assert [m[-25:] for m in now_msgs[-2:]] == [m[-25:] for m in before_msgs[-2:]]
    # and the values decode the same through pyulog (timestamps, NaN where there was NaN)
    (tmp_path / "golden.ulg").write_bytes(golden)
    a, b = ULog(str(path)), ULog(str(tmp_path / "golden.ulg"))
    for d in b.data_list:
        mine = a.get_dataset(d.name).data
        for field, values in d.data.items():
            np.testing.assert_array_equal(mine[field], values, err_msg=f"{d.name}.{field}")


def test_every_topic_of_the_script_is_written_and_reads_back(tmp_path) -> None:
    path = tmp_path / "f.ulg"
    rec = FlightRecorder(path, tmp_path / "f.tlog", 100.0, strict=True).start()
    play(rec)
    rec.close()
    log = read_ulog(path)
    assert set(rec.topics_written) == set(log.topic_names()) and all(rec.topics_written.values())
    est = log.topic("uam_estimated_state")
    assert len(est) == 600 and not any(math.isnan(x) for x in est.data["position_ned_m[0]"])
