"""``uamctl sitl`` as a user runs it: bad arguments, a params file boot, the JSON control channel."""

from __future__ import annotations

import pathlib
import subprocess
import sys

import pytest

REPO = pathlib.Path(__file__).resolve().parents[3]
UAMCTL = [sys.executable, "-m", "uamctl"]

pytestmark = pytest.mark.timeout(60)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--speed", "0"], "--speed must be within (0, 1000]"),
        (["--wind", "1,2"], "--wind takes 3 or 4 finite numbers"),
        (["--params", "/nonexistent.params"], "--params: no such file: /nonexistent.params"),
        (["--serial-baud", "12345", "--serial-pty", "/tmp/x"], "--serial-baud must be one of"),
        (["--api-port", "70000"], "--api-port must be 1..65535"),
        (["--no-udp", "--fault", "motor:9"], "motor index must be 0..3"),
        (["--no-udp", "--fault", "warp:1"], "bad fault spec 'warp:1'"),
    ],
)
def test_bad_arguments_exit_2_with_a_clear_message(args, message):
    r = subprocess.run([*UAMCTL, "sitl", *args], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("uamctl sitl: error: ") and message in r.stderr


def test_params_file_boot_and_clean_exit(tmp_path):
    bad = tmp_path / "bad.params"
    bad.write_text("1\t1\tNO_SUCH_PARAM\t1\t6\n")
    r = subprocess.run([*UAMCTL, "sitl", "--no-udp", "--params", str(bad)], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "NO_SUCH_PARAM" in r.stderr
    r = subprocess.run([*UAMCTL, "sitl", "--no-udp", "--params", "firmware_params/uam_s500_xl430.params",
                        "--duration", "1", "--speed", "4"], cwd=REPO, capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    assert "PX4 SITL emulation, sysid 1" in r.stdout and "stopped at t=1.0" in r.stdout


def test_default_ports_printed_and_json_control(sitl):
    p = sitl()
    text = "\n".join(p.lines)
    assert f"-> 127.0.0.1:{p.api_port}" in text and f"-> 127.0.0.1:{p.gcs_port}" in text
    st = p.control_cmd(cmd="status")
    assert st["ok"] and st["result"]["armed"] is False and st["result"]["nav_state"] == 4
    assert p.control_cmd(cmd="wind", ned_m_s=[3.0, 0.0, 0.0], gust_sigma_m_s=0.5) == {"ok": True}
    assert p.control_cmd(cmd="link_fault", link="gcs", loss=0.5) == {"ok": True}
    bad = p.control_cmd(cmd="link_cut", link="nope")
    assert bad["ok"] is False and "no link named 'nope'" in bad["error"]
    bad = p.control_cmd(cmd="fly_to_moon")
    assert bad["ok"] is False and "unknown control command" in bad["error"]
    assert p.stop() == 0


def test_port_in_use_is_a_clear_error():
    busy = __import__("socket").socket(2, 2)   # AF_INET, SOCK_DGRAM
    busy.bind(("127.0.0.1", 0))
    port = busy.getsockname()[1]
    try:
        r = subprocess.run([*UAMCTL, "sitl", "--api-local-port", str(port), "--gcs-local-port", "0"],
                           cwd=REPO, capture_output=True, text=True, timeout=60)
    finally:
        busy.close()
    assert r.returncode == 2
    assert f"api link: cannot bind UDP 127.0.0.1:{port}" in r.stderr
