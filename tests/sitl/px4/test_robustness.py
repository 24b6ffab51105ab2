"""Garbage in never gives a non-finite or out-of-range motor command, nor an exception.

The attitude stays valid: without it PX4's fallback chain ends in (latched) flight termination,
which would end the test's armed phase early (that path is tested in test_failsafe.py)."""

from __future__ import annotations

import math
import random

import numpy as np

from sitl.px4.interface import (
    AttitudeSetpoint,
    ManualControl,
    OffboardControlMode,
    RatesSetpoint,
    TrajectorySetpoint,
    VehicleCommand,
)
from sitl.types import BatteryState, EstimatorOutput, ImuSample

BAD = (math.nan, math.inf, -math.inf, 1e30, -1e30, 0.0, 1.0, -1.0)


def _vec(rng: random.Random, n: int) -> np.ndarray:
    return np.array([rng.choice(BAD) if rng.random() < 0.5 else rng.uniform(-5, 5) for _ in range(n)])


def test_random_setpoints_sensors_and_commands(make_bench) -> None:
    rng = random.Random(7)
    b = make_bench()
    stack = b.stack
    stack.on_offboard_setpoint(OffboardControlMode(b.t, body_rate=True),
                               RatesSetpoint(b.t, np.zeros(3), np.array([0.0, 0.0, -0.5])), b.t)
    stack.handle_command(VehicleCommand(176, 1.0, 6.0, 0.0), b.t)
    stack.handle_command(VehicleCommand(400, 1.0), b.t)
    t = b.t
    armed_updates = 0
    for i in range(3000):
        kind = rng.randrange(6)
        flags = dict(position=rng.random() < 0.3, velocity=rng.random() < 0.3, acceleration=rng.random() < 0.3,
                     attitude=rng.random() < 0.3, body_rate=rng.random() < 0.5)
        ocm = OffboardControlMode(t, **flags)
        if kind == 0:
            stack.on_offboard_setpoint(ocm, RatesSetpoint(t, _vec(rng, 3), _vec(rng, 3)), t)
        elif kind == 1:
            stack.on_offboard_setpoint(ocm, AttitudeSetpoint(t, _vec(rng, 4), rng.choice(BAD), _vec(rng, 3)), t)
        elif kind == 2:
            stack.on_offboard_setpoint(ocm, TrajectorySetpoint(t, _vec(rng, 3), _vec(rng, 3), _vec(rng, 3),
                                                               rng.choice(BAD), rng.choice(BAD)), t)
        if kind == 3:
            stack.on_manual_control(ManualControl(t, *(rng.uniform(-1, 1) for _ in range(3)), rng.uniform(0, 1)), t)
        if i % 100 == 0:   # keep it armed (an internal forced arm skips the checks)
            stack.handle_command(VehicleCommand(400, 1.0, 21196.0, from_external=False), t)
        if kind == 4 and i % 50 == 0:
            cmd = rng.choice([176, 400, 22, 21, 20, 179, 511, 0])
            stack.handle_command(VehicleCommand(cmd, *(rng.choice(BAD) for _ in range(7))), t)
        pos = _vec(rng, 3) if rng.random() < 0.1 else np.zeros(3)
        est = EstimatorOutput(t, t, pos, _vec(rng, 3) if rng.random() < 0.1 else np.zeros(3), np.zeros(3),
                              _vec(rng, 4) if rng.random() < 0.05 else np.array([1.0, 0, 0, 0]), np.zeros(3),
                              rng.random() < 0.9, True, True, True, True, 0.0, 47.4, 8.5, 488.0)
        imu = ImuSample(t, np.zeros(3), _vec(rng, 3) if rng.random() < 0.05 else np.zeros(3))
        out = stack.update(t, imu, est if rng.random() < 0.95 else None, BatteryState(t, rng.choice(BAD), 1.0, 0.5, 1.0))
        armed_updates += out.armed
        assert np.all(np.isfinite(out.motor)) and np.all(out.motor >= 0.0) and np.all(out.motor <= 1.0)
        view = stack.controller_view()
        assert np.all(np.isfinite(view.torque_sp_frd))
        stack.status()
        stack.drain_messages()
        t += 0.004
    assert armed_updates > 300   # the garbage reached the controllers while armed
