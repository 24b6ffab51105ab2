"""Small PX4-layout ULogs written with our writer, to exercise version layouts and messy data."""

from __future__ import annotations

import io

import numpy as np

from uamctl.logs.topic_schema import topic
from uamctl.logs.ulog_writer import ULogEncoder, ULogWriter

# PX4 ≥ 1.14 layouts (subset of the fields)
NEW_LPOS = topic("vehicle_local_position", ("float", "x"), ("float", "y"), ("float", "z"), ("float", "vx"),
                 ("float", "vy"), ("float", "vz"), ("float", "ax"), ("float", "ay"), ("float", "az"), ("bool", "xy_valid"))
NEW_TRAJ = topic("trajectory_setpoint", ("float", "position", 3), ("float", "velocity", 3),
                 ("float", "acceleration", 3), ("float", "yaw"))
ATT = topic("vehicle_attitude", ("float", "q", 4))
ANGVEL = topic("vehicle_angular_velocity", ("float", "xyz", 3))
ATT_SP = topic("vehicle_attitude_setpoint", ("float", "q_d", 4), ("float", "thrust_body", 3))
STATUS = topic("vehicle_status", ("uint8_t", "nav_state"), ("uint8_t", "arming_state"))
# pre-1.14 / pre-1.7 layouts
OLD_TRAJ = topic("trajectory_setpoint", ("float", "x"), ("float", "y"), ("float", "z"), ("float", "vx"),
                 ("float", "vy"), ("float", "vz"), ("float", "acceleration", 3), ("float", "yaw"))
OLD_LPOS = topic("vehicle_local_position", ("float", "x"), ("float", "y"), ("float", "z"), ("float", "vx"),
                 ("float", "vy"), ("float", "vz"))
OLD_ATT = topic("vehicle_attitude", ("float", "roll"), ("float", "pitch"), ("float", "yaw"), ("float", "rollspeed"),
                ("float", "pitchspeed"), ("float", "yawspeed"))


def px4_like_log(*, old_layout: bool = False, t0_us: int = 10_000_000, seconds: float = 10.0,
                 error_x_m: float = 0.1, stray: bool = False, gap: tuple[float, float] | None = None,
                 altitude_m: float = 0.0, with_setpoints: bool = True) -> bytes:
    """A hover at (1, 2, -altitude) with a constant x offset ``error_x_m`` from the setpoint, 50 Hz.

    ``stray`` adds a zero timestamp, a sample far in the future and one going back in time;
    ``gap`` = (start, duration) removes samples from every topic (a dropout).
    """
    topics = [OLD_LPOS, OLD_ATT] if old_layout else [NEW_LPOS, ATT, ANGVEL]
    if with_setpoints:
        topics += [OLD_TRAJ] if old_layout else [NEW_TRAJ, ATT_SP]
    topics.append(STATUS)
    enc = ULogEncoder(topics, start_timestamp_us=t0_us, info={"sys_name": "PX4", "ver_hw": "TEST"})
    buf = io.BytesIO()
    w = ULogWriter(buf, enc)
    n = int(seconds * 50)
    w.write("vehicle_status", t0_us, [4, 2])            # AUTO_LOITER, armed
    for k in range(n):
        t_s = k / 50
        if gap and gap[0] <= t_s < gap[0] + gap[1]:
            continue
        t = t0_us + int(t_s * 1e6)
        x, y, z = 1.0 + error_x_m, 2.0, -altitude_m
        if old_layout:
            w.write("vehicle_local_position", t, [x, y, z, 0.0, 0.0, 0.0])
            w.write("vehicle_attitude", t, [0.0, 0.0, 0.5, 0.0, 0.0, 0.0])
            if with_setpoints:
                w.write("trajectory_setpoint", t, [1.0, 2.0, -altitude_m, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0), 0.5])
        else:
            w.write("vehicle_local_position", t, [x, y, z, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, True])
            c, s = np.cos(0.25), np.sin(0.25)
            w.write("vehicle_attitude", t, [(c, 0.0, 0.0, s)])
            w.write("vehicle_angular_velocity", t, [(0.0, 0.0, 0.0)])
            if with_setpoints:
                w.write("trajectory_setpoint", t, [(1.0, 2.0, -altitude_m), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), 0.5])
                w.write("vehicle_attitude_setpoint", t, [(c, 0.0, 0.0, s), (0.0, 0.0, -0.5)])
        if stray and k == 100:
            w.write("vehicle_local_position", 0, [9.0] * (6 if old_layout else 9) + ([] if old_layout else [True]))
            w.write("vehicle_local_position", t + 10**12, [9.0] * (6 if old_layout else 9) + ([] if old_layout else [True]))
            w.write("vehicle_local_position", t - 500_000, [9.0] * (6 if old_layout else 9) + ([] if old_layout else [True]))
    w.write("vehicle_status", t0_us + int(seconds * 1e6) - 1000, [4, 1])   # disarmed at the end
    w.close()
    return buf.getvalue()
