"""``uamctl sitl --servo-pty PATH``: the official dynamixel_sdk finds the arm's servos on the pty
while the SITL runs, and a Goal Position it writes moves the simulated joint."""

from __future__ import annotations

import math
import time

import pytest
from dynamixel_sdk import COMM_SUCCESS, PacketHandler, PortHandler

from uamctl.model.vehicle import load_vehicle

pytestmark = pytest.mark.timeout(60)


def retry(fn, *args, tries: int = 3):
    """The SDK's reply timeout is ~35 ms of wall time; on a loaded CI host the SITL process can
    be descheduled that long (measured: ~1.5 % of pings), so each transaction gets 3 tries, as a
    bench script would. Every other failure still fails the test."""
    for _ in range(tries):
        out = fn(*args)
        if out[-2] == COMM_SUCCESS:
            return out
    return out


def test_sdk_pings_and_moves_servo_over_sitl_pty(sitl, tmp_path):
    path = str(tmp_path / "ttyDXL")
    baud = load_vehicle(None).servo.baud
    p = sitl("--no-udp", "--servo-pty", path)
    port = PortHandler(path)
    assert port.openPort() and port.setBaudRate(baud)
    ph = PacketHandler(2.0)
    try:
        for dxl_id in (1, 2, 3, 4):
            model, result, error = retry(ph.ping, port, dxl_id)
            assert result == COMM_SUCCESS and error == 0 and model == 1060   # XL430-W250
        assert retry(ph.write1ByteTxRx, port, 1, 64, 1)[0] == COMM_SUCCESS       # torque on
        goal = 2048 + round(0.5 / (2 * math.pi / 4096))                    # +0.5 rad on joint 1
        assert retry(ph.write4ByteTxRx, port, 1, 116, goal)[0] == COMM_SUCCESS
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            pos, result, _ = ph.read4ByteTxRx(port, 1, 132)
            if result == COMM_SUCCESS and abs(pos - goal) < 25:
                break
            time.sleep(0.05)
        assert abs(pos - goal) < 25
        st = p.control_cmd(cmd="status")
        assert st["ok"]
    finally:
        port.closePort()
    assert p.stop() == 0
