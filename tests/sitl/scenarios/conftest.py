"""Shared pieces of the SITL scenario tests: ideal sensors (truth straight through) for the
lockstep tests that must not depend on the noise models, and free UDP ports."""

from __future__ import annotations

import importlib.util
import pathlib
import socket
import sys

import numpy as np
import pytest

from sitl.types import BatteryState, EstimatorOutput, ImuSample, TruthState


class IdealSensors:
    """IMU = truth, estimate = truth (no delay), a constant battery."""

    def __init__(self, lat_deg: float = 47.397742, lon_deg: float = 8.545594, alt_m: float = 489.4) -> None:
        self.ref = (lat_deg, lon_deg, alt_m)

    def sample(self, truth: TruthState, motor, armed, now_s):
        imu = ImuSample(now_s, truth.specific_force_frd_m_s2.copy(), truth.angular_velocity_frd_rad_s.copy())
        est = EstimatorOutput(
            time_s=now_s, sample_time_s=now_s, position_ned_m=truth.position_ned_m.copy(),
            velocity_ned_m_s=truth.velocity_ned_m_s.copy(), accel_ned_m_s2=np.zeros(3),
            q_wxyz=truth.q_wxyz.copy(), angular_velocity_frd_rad_s=truth.angular_velocity_frd_rad_s.copy(),
            xy_valid=True, z_valid=True, v_xy_valid=True, v_z_valid=True, attitude_valid=True,
            dist_bottom_m=-float(truth.position_ned_m[2]), ref_lat_deg=self.ref[0], ref_lon_deg=self.ref[1],
            ref_alt_m=self.ref[2],
        )
        return imu, est, BatteryState(now_s, 16.4, 1.0, 0.95, 10.0)


def free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def _load_mavlink_fakes():
    name = "sitl_mavlink_test_fakes"
    if name not in sys.modules:
        spec = importlib.util.spec_from_file_location(name, pathlib.Path(__file__).parents[1] / "mavlink" / "conftest.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[name] = mod
        spec.loader.exec_module(mod)
    return sys.modules[name]


@pytest.fixture
def fake_stack_cls():
    return _load_mavlink_fakes().FakeStack


@pytest.fixture
def ideal_sensors():
    return IdealSensors()


# ---------------------------------------------------------------------- a real `uamctl sitl`
import os  # noqa: E402
import re  # noqa: E402
import signal  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
from dataclasses import dataclass  # noqa: E402

REPO = pathlib.Path(__file__).resolve().parents[3]
UAMCTL = [sys.executable, "-m", "uamctl"]


@dataclass
class SitlProcess:
    proc: subprocess.Popen
    api_port: int
    gcs_port: int
    control: tuple[str, int]
    lines: list[str]

    def stop(self) -> int:
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.returncode

    def control_cmd(self, **cmd) -> dict:
        import json
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.settimeout(5.0)
        try:
            s.sendto(json.dumps(cmd).encode(), self.control)
            return json.loads(s.recvfrom(65535)[0])
        finally:
            s.close()


def start_sitl(*extra: str, speed: float = 1.0, timeout_s: float = 30.0) -> SitlProcess:
    api, gcs = free_udp_port(), free_udp_port()
    args = [*UAMCTL, "sitl", "--api-port", str(api), "--api-local-port", "0", "--gcs-port", str(gcs),
            "--gcs-local-port", "0", "--speed", str(speed), *extra]
    proc = subprocess.Popen(args, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})
    lines: list[str] = []
    deadline = time.monotonic() + timeout_s
    control = None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            break
        lines.append(line.rstrip())
        m = re.search(r"control: json udp ([\d.]+):(\d+)", line)
        if m:
            control = (m.group(1), int(m.group(2)))
            break
    if control is None:
        proc.kill()
        out = "\n".join(lines) + (proc.stdout.read() or "")
        raise RuntimeError(f"uamctl sitl did not start:\n{out}")
    return SitlProcess(proc, api, gcs, control, lines)


@pytest.fixture
def sitl():
    started: list[SitlProcess] = []

    def _start(*extra: str, speed: float = 1.0) -> SitlProcess:
        p = start_sitl(*extra, speed=speed)
        started.append(p)
        return p
    yield _start
    for p in started:
        p.stop()
