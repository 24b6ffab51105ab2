"""Every user mistake gives one line naming what is wrong, exit 2, fast, never a traceback.

The cases are the ones a new user met (issue: "On the real vehicle"), then a fuzzed argument test:
random argument vectors built from the real subcommands, options and a pool of bad values.
"""

from __future__ import annotations

import signal
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from uamctl.cli.main import EX_SOFTWARE, main


def _run(argv: list[str], capsys) -> tuple[int, str]:
    try:
        rc = main(argv)
    except SystemExit as exc:   # argparse's usage errors
        rc = exc.code if isinstance(exc.code, int) else 2
    err = capsys.readouterr().err
    return rc, err


def _one_line_error(rc: int, err: str, *needles: str) -> None:
    assert rc == 2, err
    assert "Traceback" not in err
    last = [line for line in err.splitlines() if "error" in line]
    assert len(last) == 1, err
    for n in needles:
        assert n in last[0], last[0]


@pytest.mark.parametrize(("uri", "needle"), [
    ("serial:///dev/nonexistent:921600", "/dev/nonexistent"),
    ("serial:///dev/null:921600", "/dev/null"),
    ("udpout://no.such.host.invalid:14540", "no.such.host.invalid"),
    ("tcp://127.0.0.1:9", "cannot connect to 127.0.0.1:9"),             # MAVSDK's form of tcpout://
    ("udpin://203.0.113.7:14540", "cannot bind 203.0.113.7:14540"),   # not an address of this machine
    ("serial:///dev/ttyAMA0", "need a baud rate"),
    ("bogus://x", "unknown scheme"),
])
def test_fly_with_a_link_that_cannot_be_opened(uri: str, needle: str, capsys) -> None:
    rc, err = _run(["fly", "--mission", "hover", "--connect", uri], capsys)
    _one_line_error(rc, err, needle)


def test_udp_scheme_is_mavsdks_listening_form() -> None:
    from uamctl.link.uri import parse_uri

    assert parse_uri("udp://:14540") == parse_uri("udpin://0.0.0.0:14540")
    assert parse_uri("udp://127.0.0.1:14550") == parse_uri("udpin://127.0.0.1:14550")


def test_unwritable_log_dir_is_refused_before_connecting(tmp_path: Path, capsys) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    rc, err = _run(["fly", "--mission", "hover", "--connect", "udpout://127.0.0.1:9",
                    "--log-dir", str(blocker / "logs")], capsys)
    _one_line_error(rc, err, "--log-dir", "cannot create it")
    rc, err = _run(["fly", "--mission", "hover", "--connect", "udpout://127.0.0.1:9", "--log-dir", str(blocker)],
                   capsys)
    _one_line_error(rc, err, "not a directory")


def test_log_dir_checks(tmp_path: Path) -> None:
    from uamctl.preflight.local import check_log_dir

    assert check_log_dir(tmp_path / "new" / "dir") == ""
    assert (tmp_path / "new" / "dir").is_dir()
    assert "only" in check_log_dir(tmp_path, min_free_mb=1e12) and "MB free" in check_log_dir(tmp_path, min_free_mb=1e12)
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        import os

        if os.geteuid() != 0:   # root writes anywhere: the permission case only shows for a user
            assert "not writable" in check_log_dir(ro)
    finally:
        ro.chmod(0o700)


def test_waypoints_outside_the_geofence_are_refused_before_connecting(tmp_path: Path, capsys) -> None:
    far = tmp_path / "far.csv"
    far.write_text("t,x,y,z\n0,0,0,-2\n5,100,0,-2\n")
    rc, err = _run(["fly", "--mission", str(far), "--connect", "udpout://127.0.0.1:9"], capsys)
    _one_line_error(rc, err, "100.0 m north", "±10 m")
    high = tmp_path / "high.csv"
    high.write_text("t,x,y,z\n0,0,0,-2\n5,1,0,-8\n")
    rc, err = _run(["fly", "--mission", str(high), "--connect", "udpout://127.0.0.1:9"], capsys)
    _one_line_error(rc, err, "climbs to 8.0 m", "altitude limit is 6 m")


def test_every_built_in_mission_fits_the_default_limits() -> None:
    from uamctl.app_config import load_flight_config
    from uamctl.flight.factory import make_mission
    from uamctl.preflight.local import check_mission_limits, mission_extent

    config = load_flight_config(None)
    for name in ("hover", "square", "spiral", "pick-and-place"):
        mission = make_mission(name, config)
        assert check_mission_limits(mission, config.safety, config.control.takeoff_altitude_m) == [], name
    ext = mission_extent(make_mission("square", config), config.control.takeoff_altitude_m)
    assert ext.max_abs_north_m == pytest.approx(2.0, abs=1e-9) and ext.max_abs_east_m == pytest.approx(2.0, abs=1e-9)


def test_laws_check_without_a_kind_checks_every_table(tmp_path: Path, capsys) -> None:
    good = tmp_path / "g.toml"
    good.write_text("[position.gftsmc]\n[attitude.iohtc]\n")
    assert main(["laws", "--check", str(good)]) == 0
    out = capsys.readouterr().out
    assert "[position.gftsmc] OK" in out and "[attitude.iohtc] OK" in out
    bad = tmp_path / "b.toml"
    bad.write_text("[attitude.iohtc]\nno_such_gain = 1.0\n")
    assert main(["laws", "--check", str(bad)]) == 1
    assert "no_such_gain" in capsys.readouterr().out
    empty = tmp_path / "e.toml"
    empty.write_text("# nothing\n")
    assert main(["laws", "--check", str(empty)]) == 1
    assert "no [position.LAW] or [attitude.LAW] table" in capsys.readouterr().out


def test_arm_move_takes_the_angles_after_the_options(capsys) -> None:
    # parsed (no "unrecognized arguments"); then the missing port is the error, named
    rc, err = _run(["arm", "move", "--port", "/dev/nonexistent-servo-bus", "0", "0", "-30"], capsys)
    _one_line_error(rc, err, "/dev/nonexistent-servo-bus")
    rc, err = _run(["arm", "move", "0", "0", "--port", "/dev/nonexistent-servo-bus"], capsys)
    _one_line_error(rc, err, "move needs 3 angles")


# ---- fuzzed argument vectors ------------------------------------------------------------------

class _Alarm(BaseException):
    """Raised by SIGALRM: a command that is (correctly) waiting for a vehicle is stopped here."""


def _on_alarm(_signum, _frame) -> None:
    raise _Alarm


BAD_VALUES = ["", "-1", "0", "nan", "inf", "1e400", "-0", "99999999999", "x", "é", "--", "-", "/", "/dev/null",
              "/nonexistent/file.toml", "serial:///dev/null:921600", "udpout://127.0.0.1:9", "udpin://0.0.0.0:0",
              "tcp://h:1", "udp://:0", "serial://:x", "hover", "square", "attitude:0.1", "attitude:x:y",
              "1,2,x", "1,1", "gimbal", "position", "attitude", "gftsmc", "nope"]
OPTIONS = ["--connect", "--mission", "--config", "--log-dir", "--servo-port", "--stand", "--json", "--port",
           "--baud", "--ids", "--timeout", "--vehicle", "--check", "--strict", "--deadline", "--retries",
           "--target-system", "--out", "--plot", "--law", "--rate", "--help"]
COMMANDS = ["fly", "params", "laws", "arm", "log", "replay", "vehicle", "arm-check", "check", "apply", "pull",
            "scan", "move", "home", "info", "export"]


@settings(max_examples=120, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(argv=st.lists(st.one_of(st.sampled_from(COMMANDS), st.sampled_from(OPTIONS), st.sampled_from(BAD_VALUES),
                          st.text(max_size=8)), min_size=1, max_size=7))
def test_no_argument_vector_gives_a_traceback(argv: list[str], capsys) -> None:
    if argv[0] not in COMMANDS[:8]:
        argv = ["fly", *argv]
    old = signal.signal(signal.SIGALRM, _on_alarm)
    signal.setitimer(signal.ITIMER_REAL, 1.0)
    try:
        rc, err = _run(argv, capsys)
    except _Alarm:
        return   # still running after 1 s: a command waiting for a vehicle or a servo, as it should
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    assert "Traceback" not in err, (argv, err)
    assert rc != EX_SOFTWARE, (argv, err)
    assert rc in (0, 1, 2), (argv, rc, err)


def test_a_bug_of_ours_is_one_line_and_a_kept_traceback(monkeypatch, capsys) -> None:
    import uamctl.cli.laws as laws

    def broken(_args) -> int:
        raise RuntimeError("simulated defect")

    monkeypatch.setattr(laws, "run", broken)
    rc, err = _run(["laws"], capsys)
    assert rc == EX_SOFTWARE
    assert "Traceback" not in err and "internal error: RuntimeError: simulated defect" in err
    crash = Path(err.split("the traceback is in ")[1].split(":")[0])
    assert "Traceback" in crash.read_text() and "simulated defect" in crash.read_text()
    crash.unlink()


def test_a_log_disk_too_small_for_the_flight_is_refused_before_connecting(tmp_path: Path, capsys, monkeypatch) -> None:
    """The space wanted grows with the mission (uamctl.preflight.local.log_space_mb); a disk
    without it stops `fly` with one line and exit 2 before any link is opened, never mid-flight."""
    from collections import namedtuple

    from uamctl.preflight import local

    assert local.log_space_mb(30.0) == local.MIN_FREE_LOG_SPACE_MB
    assert local.log_space_mb(3600.0) == pytest.approx(2 * 3720 * 0.25)   # an hour: 1.9 GB
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(local.shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 150 * 10**6, 150 * 10**6))
    rc, err = _run(["fly", "--mission", "hover", "--connect", "udpout://127.0.0.1:9", "--log-dir", str(tmp_path)],
                   capsys)
    _one_line_error(rc, err, "only 150 MB free", "want 200 MB")
    assert not list(tmp_path.rglob("*.ulg"))        # nothing was started


def test_log_list_lists_every_flight_of_a_directory(tmp_path: Path, capsys) -> None:
    import datetime as dt
    import math

    from uamctl.flight.flight_log import FlightRecorder
    from uamctl.flight.types import CycleRecord
    from uamctl.logs.naming import new_log_paths

    when = dt.datetime(2026, 3, 1, 12, 30, 5, tzinfo=dt.UTC)
    for result in ("flight succeeded", "flight FAILED: takeoff: telemetry stale"):
        ulg, tlg = new_log_paths(tmp_path, when)
        rec = FlightRecorder(ulg, tlg, 0.0, info={"mission": "hover"}).start()
        for k in range(250):
            rec.cycle(CycleRecord(0.004 * (k + 1), "mission", 0.0, (math.nan,) * 3, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                                  (1.0, 0.0, 0.0, 0.0), None, 0.0, 0.0))
        rec.close(result=result)
    assert main(["log", "list", str(tmp_path)]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[1].startswith("2026-03-01/12_30_05.ulg") and out[1].endswith("hover            flight succeeded")
    assert out[2].startswith("2026-03-01/12_30_05_1.ulg") and "flight FAILED: takeoff" in out[2]
    assert "    1.0s" in out[1] and out[-1] == "2 logs"


def test_demo_finds_the_sitl_loggers_closed_ulogs(tmp_path) -> None:
    """`uamctl demo` names the Pixhawk-side logs its SITL wrote, from the SITL's own output."""
    from uamctl.cli.demo import pixhawk_logs

    a = tmp_path / "pixhawk" / "2026-12-25" / "04_27_06.ulg"
    a.parent.mkdir(parents=True)
    a.write_bytes(b"ULog")
    log = tmp_path / "sitl.log"
    log.write_text(f"uamctl sitl: PX4 SITL emulation\nlogger: t=18.008 s opened {a}\n"
                   f"logger: t=40.596 s closed {a} (628455 bytes)\n"
                   f"logger: t=50.0 s closed {tmp_path / 'gone.ulg'} (10 bytes)\n")
    assert pixhawk_logs(log) == [a]
    assert pixhawk_logs(tmp_path / "missing.log") == []
