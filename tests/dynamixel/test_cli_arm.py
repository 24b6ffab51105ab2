"""``uamctl arm scan|move|home`` against the emulated servos on a PTY."""

from __future__ import annotations

import json

import pytest

from sitl.servo.bus import ServoBus
from sitl.servo.pty_host import PtyServoHost
from uamctl.cli.main import main
from uamctl.dynamixel import control_table as ct
from uamctl.model.vehicle import load_vehicle

VEH = load_vehicle()
SLOW = ["--reply-timeout-ms", "250"]  # emulator thread on a loaded shared test machine


@pytest.fixture
def host():
    h = PtyServoHost(ServoBus(VEH, bench=True)).start()
    yield h
    h.stop()


def test_scan_prints_each_servo(host, capsys):
    assert main(["arm", "scan", "--port", host.path, *SLOW, "--ids", "1,2,3,4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].split()[:3] == ["ID", "model", "fw"]
    row2 = out[2].split()
    assert row2[:3] == ["2", "XL430-W250", "46"]
    assert float(row2[3]) == pytest.approx(83.06, abs=0.1)  # home 1.45 rad
    assert row2[4:8] == ["11.1", "25", "off", "none"]


def test_scan_reports_missing_and_hardware_errors(host, capsys):
    host.bus.devices[3].inject_hardware_error(ct.HW_OVERLOAD)
    assert main(["arm", "scan", "--port", host.path, *SLOW, "--ids", "3,9", "--json"]) == 1
    captured = capsys.readouterr()
    res = json.loads(captured.out)
    assert res["missing"] == [9]
    assert res["servos"][0]["hardware_error_text"] == "overload"
    assert "no answer from servo(s) 9" in captured.err


def test_move_and_home(host, capsys):
    assert main(["arm", "move", "10", "20", "-30", "--port", host.path, *SLOW, "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["arrived"] and res["position_deg"] == pytest.approx([10, 20, -30], abs=1.0)
    assert main(["arm", "home", "--port", host.path, *SLOW]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[1].startswith("upper_arm") and "target    83.08°" in lines[1]


def test_bad_input_is_explained(host, capsys, tmp_path):
    assert main(["arm", "move", "10", "200", "0", "--port", host.path, *SLOW]) == 2
    assert "upper_arm: target 200.0° outside the limits [-100.3°, 100.3°]" in capsys.readouterr().err
    assert main(["arm", "move", "10", "--port", host.path, *SLOW]) == 2
    assert "move needs 3 angles" in capsys.readouterr().err
    assert main(["arm", "scan", "--port", str(tmp_path / "nope")]) == 2
    assert "cannot open the servo bus" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["arm", "scan", "--port", host.path, *SLOW, "--ids", "1,x"])


def test_scan_at_the_wrong_baud_finds_nothing(host, capsys):
    # The PTY host sees the baud our pyserial set; 1 Mbps servos do not hear 57600.
    assert main(["arm", "scan", "--port", host.path, *SLOW, "--baud", "57600", "--ids", "1,2"]) == 1
    err = capsys.readouterr().err
    assert "no answer from servo(s) 1, 2" in err and "baud rate" in err
