"""A log's start from its name, for the logs that carry none (PX4's, without GPS time)."""

from __future__ import annotations

import datetime as dt
import math
import shutil
from pathlib import Path

from uamctl.logs.info import flight_entry
from uamctl.logs.naming import new_log_paths, start_from_name

PX4_LOG = Path(__file__).resolve().parents[1] / "data" / "public_logs" / "px4_sitl_quad_takeoff_loiter_rtl_v1.15dev.ulg"


def _unix(*args: int) -> float:
    return dt.datetime(*args, tzinfo=dt.UTC).timestamp()


def test_start_from_px4_and_pulled_names() -> None:
    assert start_from_name("logs/2026-12-25/05_51_01.ulg") == _unix(2026, 12, 25, 5, 51, 1)
    assert start_from_name("logs/2026-12-25/05_51_01_2.ulg") == _unix(2026, 12, 25, 5, 51, 1)
    assert start_from_name("px4logs/log_3_2026-1-5-07-08-09.ulg") == _unix(2026, 1, 5, 7, 8, 9)


def test_start_from_a_name_that_says_none() -> None:
    assert math.isnan(start_from_name("flight.ulg"))
    assert math.isnan(start_from_name("log_3_UnknownDate.ulg"))
    assert math.isnan(start_from_name("2026-13-40/25_61_61.ulg"))   # the shape, not a date
    assert math.isnan(start_from_name("2026-12-25/05_51_01.tlog"))


def test_round_trip_with_new_log_paths(tmp_path: Path) -> None:
    t = dt.datetime(2027, 3, 4, 10, 20, 30, tzinfo=dt.UTC)
    first, _ = new_log_paths(tmp_path, t)
    second, _ = new_log_paths(tmp_path, t)
    assert first != second
    assert start_from_name(first) == start_from_name(second) == t.timestamp()


def test_log_list_gives_a_px4_log_its_named_start(tmp_path: Path) -> None:
    named = tmp_path / "pixhawk" / "2026-12-25" / "05_51_01.ulg"
    named.parent.mkdir(parents=True)
    shutil.copyfile(PX4_LOG, named)
    entry = flight_entry(named)
    assert entry.mission == "(PX4 log)"
    assert entry.start_unix_s == _unix(2026, 12, 25, 5, 51, 1)
    foreign = tmp_path / "sample.ulg"
    shutil.copyfile(PX4_LOG, foreign)
    assert math.isnan(flight_entry(foreign).start_unix_s)
