"""A minimal level-hold pilot for plant tests that need the vehicle to fly open-loop-unstable
manoeuvres (take-off, landing): attitude PD through the PX4 quad-X mixer, joint PD on the servos.
It is test scaffolding, not a flight controller (that is the PX4 emulation's job)."""

from __future__ import annotations

import numpy as np
import pytest

from sitl.physics.plant import Plant

_ROLL = np.array([-1.0, 1.0, 1.0, -1.0])   # PX4 quad-X: + roll torque (FRD x)
_PITCH = np.array([1.0, -1.0, 1.0, -1.0])  # + pitch torque (FRD y)
_YAW = np.array([1.0, 1.0, -1.0, -1.0])    # + yaw torque (FRD z)


def fly(plant: Plant, throttle: float, joint_rad, cycles: int, steps_per_cycle: int = 4) -> None:
    q_target = np.asarray(joint_rad, dtype=float)
    for _ in range(cycles):
        t = plant.truth()
        w, x, y, z = t.q_wxyz
        roll, pitch, yaw = 2.0 * x * np.sign(w), 2.0 * y * np.sign(w), 2.0 * z * np.sign(w)
        rate = t.angular_velocity_frd_rad_s
        u = (throttle
             - (0.3 * roll + 0.04 * rate[0]) * _ROLL
             - (0.3 * pitch + 0.04 * rate[1]) * _PITCH
             - (0.02 * yaw + 0.01 * rate[2]) * _YAW)
        plant.set_motor_commands(np.clip(u, 0.0, 1.0))
        v = 40.0 * (q_target - t.joint_position_rad) - 1.0 * t.joint_velocity_rad_s
        plant.set_servo_voltages(np.append(np.clip(v, -11.1, 11.1), 0.0))
        plant.advance(steps_per_cycle)


@pytest.fixture
def pilot():
    return fly
