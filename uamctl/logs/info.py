"""What is in a log (``uamctl log info``) and its export to CSV (``uamctl log export``).

Works on ULogs (any: PX4's or uamctl's) and MAVLink tlogs. Rates are samples per second over
each topic's own span; damage (cut tail, skipped bytes, logger dropouts) is reported as found.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass, field

import numpy as np

from uamctl.logs.naming import start_from_name
from uamctl.logs.tlog import TlogFile, read_tlog
from uamctl.logs.ulog_format import MAGIC
from uamctl.logs.ulog_reader import ULogFile, read_ulog


@dataclass(frozen=True, slots=True)
class TopicSummary:
    name: str
    count: int
    rate_hz: float
    first_s: float
    last_s: float


@dataclass
class LogSummary:
    path: str
    kind: str                          # "ulog" | "tlog"
    file_size: int
    duration_s: float
    start_us: int
    topics: list[TopicSummary] = field(default_factory=list)
    info: dict[str, object] = field(default_factory=dict)
    parameters: int = 0
    strings: list[str] = field(default_factory=list)
    damage: list[str] = field(default_factory=list)


def is_ulog(path: str | os.PathLike[str]) -> bool:
    with open(path, "rb") as fh:
        return fh.read(7) == MAGIC


def load_log(path: str | os.PathLike[str]) -> ULogFile | TlogFile:
    """Read a ULog or a tlog (by content). Raises ValueError with a message for the user."""
    try:
        ulog = is_ulog(path)
        empty = os.path.getsize(path) == 0
    except OSError as exc:
        raise ValueError(f"{os.fspath(path)}: cannot read: {exc.strerror}") from None
    if empty:
        raise ValueError(f"{os.fspath(path)}: empty file")
    return read_ulog(path) if ulog else read_tlog(path)


def _rate(t_s: np.ndarray) -> float:
    if t_s.size < 2 or t_s[-1] <= t_s[0]:
        return 0.0
    return float((t_s.size - 1) / (t_s[-1] - t_s[0]))


def summarize(log: ULogFile | TlogFile) -> LogSummary:
    if isinstance(log, ULogFile):
        return _summarize_ulog(log)
    return _summarize_tlog(log)


def _summarize_ulog(log: ULogFile) -> LogSummary:
    firsts = [int(t.timestamp_us[t.timestamp_us > 0].min()) for t in log.topics.values()
              if "timestamp" in t.data and (t.timestamp_us > 0).any()]
    start = min(firsts) if firsts else log.start_timestamp_us
    s = LogSummary(log.path, "ulog", log.file_size, max(0.0, (log.last_timestamp_us - start) / 1e6), start)
    for (name, multi), t in sorted(log.topics.items()):
        ts = t.timestamp_us
        ts = ts[ts > 0].astype(np.int64)
        rel = (ts - start) / 1e6
        label = name if multi == 0 and log.topic(name, 1) is None else f"{name}[{multi}]"
        s.topics.append(TopicSummary(label, len(t), _rate(rel), float(rel[0]) if rel.size else 0.0,
                                     float(rel[-1]) if rel.size else 0.0))
    s.info = {k: v for k, v in log.info.items() if not isinstance(v, bytes)}
    s.parameters = len(log.initial_parameters)
    s.strings = [f"{(x.timestamp_us - start) / 1e6:8.3f} s  {x.level:<8} {x.text}" for x in distinct_strings(log)]
    if log.truncated_tail_bytes:
        s.damage.append(f"cut short: the last {log.truncated_tail_bytes} bytes are an incomplete message")
    for c in log.corruptions:
        s.damage.append(f"corruption at byte {c.offset}: {c.reason} ({c.skipped_bytes} bytes skipped)")
    if log.dropouts:
        s.damage.append(f"logger dropouts: {len(log.dropouts)}, {sum(d.duration_ms for d in log.dropouts)} ms in total")
    s.damage.extend(log.warnings)
    return s


def distinct_strings(log: ULogFile) -> list:
    """The logged strings, each once: uamctl's recorder writes a message both untagged (for
    Flight Review) and tagged; the tagged copy is kept (it says more)."""
    tagged = {(x.timestamp_us, x.text) for x in log.logged_strings if x.tag is not None}
    return [x for x in log.logged_strings if x.tag is not None or (x.timestamp_us, x.text) not in tagged]


def _summarize_tlog(log: TlogFile) -> LogSummary:
    start = log.records[0].timestamp_us if log.records else 0
    end = log.records[-1].timestamp_us if log.records else 0
    s = LogSummary(log.path, "tlog", log.file_size, (end - start) / 1e6, start)
    times: dict[str, list[int]] = {}
    for r in log.records:
        name = r.message.get_type() if r.message is not None else "(undecoded)"
        if r.message is not None:
            name = f"{name} ({r.message.get_srcSystem()}/{r.message.get_srcComponent()})"
        times.setdefault(name, []).append(r.timestamp_us)
    for name in sorted(times):
        rel = (np.asarray(times[name], dtype=np.int64) - start) / 1e6
        s.topics.append(TopicSummary(name, rel.size, _rate(rel), float(rel[0]), float(rel[-1])))
    s.strings = [f"{(ts - start) / 1e6:8.3f} s  {m.text}" for ts, m in log.messages("STATUSTEXT")]
    s.damage.extend(log.warnings)
    if log.bad_frames:
        s.damage.append(f"{log.bad_frames} frames failed their CRC")
    if log.unknown_ids:
        s.damage.append(f"{sum(log.unknown_ids.values())} frames of ids outside the common dialect "
                        f"({', '.join(map(str, sorted(log.unknown_ids)))}) not decoded")
    return s


def _safe(name: str) -> str:
    return "".join(c if c.isalnum() or c in "_-." else "_" for c in name)


def export_csv(log: ULogFile | TlogFile, out_dir: str | os.PathLike[str]) -> list[str]:
    """One CSV per topic instance (ULog) or per message type and source (tlog); returns the paths."""
    os.makedirs(out_dir, exist_ok=True)
    written = []
    if isinstance(log, ULogFile):
        for (name, multi), t in sorted(log.topics.items()):
            path = os.path.join(out_dir, f"{_safe(name)}_{multi}.csv")
            cols = [t.data[n] for n in t.field_names]
            with open(path, "w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(t.field_names)
                for row in zip(*cols, strict=True):
                    w.writerow([repr(float(v)) if isinstance(v, np.floating) else int(v) for v in row])
            written.append(path)
        if log.logged_strings:
            path = os.path.join(out_dir, "logged_messages.csv")
            with open(path, "w", newline="", encoding="utf-8") as fh:
                w = csv.writer(fh)
                w.writerow(["timestamp", "level", "tag", "text"])
                for x in log.logged_strings:
                    w.writerow([x.timestamp_us, x.level, "" if x.tag is None else x.tag, x.text])
            written.append(path)
        return written
    groups: dict[str, list] = {}
    for r in log.records:
        if r.message is None:
            continue
        m = r.message
        groups.setdefault(f"{m.get_type()}_{m.get_srcSystem()}_{m.get_srcComponent()}", []).append((r.timestamp_us, m))
    for key, rows in sorted(groups.items()):
        fields = rows[0][1].get_fieldnames()
        header = ["timestamp_us"]
        first = rows[0][1]
        for fn in fields:
            v = getattr(first, fn)
            header.extend([f"{fn}[{i}]" for i in range(len(v))] if isinstance(v, (list, tuple)) else [fn])
        path = os.path.join(out_dir, f"{_safe(key)}.csv")
        with open(path, "w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            for ts, m in rows:
                out: list[object] = [ts]
                for fn in fields:
                    v = getattr(m, fn)
                    if isinstance(v, (list, tuple)):
                        out.extend(v)
                    elif isinstance(v, bytes):
                        out.append(v.hex())
                    else:
                        out.append(v)
                if len(out) == len(header):
                    w.writerow(out)
        written.append(path)
    return written


@dataclass(frozen=True, slots=True)
class FlightEntry:
    """One flight log of a log directory (``uamctl log list``)."""

    path: str
    start_unix_s: float      # NaN when the log does not say
    duration_s: float
    mission: str
    result: str
    size_bytes: int
    damage: str = ""


def flight_entry(path: str | os.PathLike[str]) -> FlightEntry:
    """What ``log list`` shows of one ULog: start, duration, mission, result, size. The result is
    the flight recorder's last ``result:`` message (``<stem>.result.json`` is not needed); a log
    cut short (power loss) still lists, with its damage."""
    p = os.fspath(path)
    size = os.path.getsize(p)
    if size == 0:
        return FlightEntry(p, float("nan"), 0.0, "", "empty (no flight recorded)", 0)
    try:
        log = read_ulog(p)
    except Exception as exc:   # a damaged or foreign file: listed, not fatal to the listing
        return FlightEntry(p, float("nan"), 0.0, "", f"unreadable: {exc}", size)
    s = _summarize_ulog(log)
    start = log.info.get("uam_start_unix_us")
    mission = str(log.info.get("mission", "")) or ("(PX4 log)" if log.info.get("sys_name") != "uamctl" else "")
    results = [x.text[len("result: "):] for x in log.logged_strings if x.text.startswith("result: ")]
    result = results[-1] if results else ("not finished (no result logged)" if log.info.get("sys_name") == "uamctl" else "")
    damage = "; ".join(s.damage[:1])
    start_s = start / 1e6 if isinstance(start, int) else start_from_name(p)   # PX4's logs: the name's start
    return FlightEntry(p, start_s, s.duration_s, mission, result, size, damage)
