"""Flight log names that never overwrite, as PX4's logger names them.

PX4 writes ``log/<YYYY-MM-DD>/<HH_MM_SS>.ulg`` (UTC; ``src/modules/logger/logger.cpp``,
``get_log_file_name``). uamctl does the same under ``--log-dir``: the ULog, the .tlog beside it
with the same stem, and the flight's other outputs as ``<stem>.<what>`` (``.cycles.csv``,
``.events.txt``, ``.result.json``, ``.png``). A second flight in the same second gets ``_1``,
``_2``...: the name is reserved by creating the file exclusively, so two processes cannot pick
the same one either.
"""

from __future__ import annotations

import datetime as dt
import math
import os
import re
from pathlib import Path

ULOG_SUFFIX = ".ulg"
TLOG_SUFFIX = ".tlog"


def new_log_paths(log_dir: str | os.PathLike[str], now_utc: dt.datetime | None = None) -> tuple[Path, Path]:
    """(ULog, tlog) paths of a new flight in ``log_dir``; the ULog file is created (empty) so the
    name is taken. Raises OSError when the directory cannot be made or written."""
    t = now_utc or dt.datetime.now(dt.UTC)
    day = Path(log_dir) / t.strftime("%Y-%m-%d")
    day.mkdir(parents=True, exist_ok=True)
    stem = t.strftime("%H_%M_%S")
    for n in range(1000):
        name = stem if n == 0 else f"{stem}_{n}"
        ulg = day / (name + ULOG_SUFFIX)
        tlg = day / (name + TLOG_SUFFIX)
        if tlg.exists():
            continue
        try:
            fd = os.open(ulg, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
        except FileExistsError:
            continue
        os.close(fd)
        return ulg, tlg
    raise OSError(f"{day}: 1000 logs named {stem}*: cannot find a free name")


def sidecar(ulog_path: str | os.PathLike[str], what: str) -> Path:
    """``<stem>.<what>`` beside a flight's ULog (``what`` e.g. ``result.json``)."""
    p = Path(ulog_path)
    return p.with_name(f"{p.stem}.{what}")


def find_logs(root: str | os.PathLike[str]) -> list[Path]:
    """Every ``.ulg`` under ``root`` (recursively), oldest name first."""
    base = Path(root)
    if base.is_file():
        return [base]
    return sorted(base.rglob("*" + ULOG_SUFFIX))


_DAY_TIME = re.compile(r"(\d{4})-(\d{2})-(\d{2})[/\\](\d{2})_(\d{2})_(\d{2})(?:_\d+)?\.ulg$")
_PULLED = re.compile(r"log_\d+_(\d{4})-(\d{1,2})-(\d{1,2})-(\d{2})-(\d{2})-(\d{2})\.ulg$")


def start_from_name(path: str | os.PathLike[str]) -> float:
    """The UTC start (Unix s) a log's name says, NaN when it says none: PX4's logger names a log
    by its start, ``<YYYY-MM-DD>/<HH_MM_SS>.ulg`` (with uamctl's ``_n`` for a second log in the
    same second), and ``uamctl log pull`` names a downloaded one ``log_<id>_<Y-M-D-HH-MM-SS>.ulg``
    from its LOG_ENTRY's ``time_utc``. For the logs that carry no start of their own (PX4's have
    none without GPS time)."""
    text = os.fspath(path)
    m = _DAY_TIME.search(text) or _PULLED.search(text)
    if m is None:
        return math.nan
    try:
        year, month, day, hour, minute, second = (int(g) for g in m.groups())
        t = dt.datetime(year, month, day, hour, minute, second, tzinfo=dt.UTC)
    except ValueError:      # 2026-13-40: a name of that shape, not a date
        return math.nan
    return t.timestamp()
