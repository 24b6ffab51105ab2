"""Data that crosses the SITL's internal boundaries: plant -> sensors -> PX4 emulation -> plant.

All frozen, slotted, SI units with frames in the names. Quaternions are (w, x, y, z) and rotate
body FRD vectors into world NED. Arrays are numpy float64 of fixed length, owned by the value
(callers never mutate them). Time is SITL time in seconds since boot (``time_s``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Vec = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class TruthState:
    """Ground truth from the physics after a step."""

    time_s: float
    position_ned_m: Vec            # (3,) body CoM-frame origin in NED
    velocity_ned_m_s: Vec          # (3,)
    q_wxyz: Vec                    # (4,) body FRD -> NED
    angular_velocity_frd_rad_s: Vec  # (3,)
    angular_accel_frd_rad_s2: Vec  # (3,) finite-difference of the truth, for PX4's D term source
    specific_force_frd_m_s2: Vec   # (3,) what an ideal accelerometer reads (gravity removed)
    joint_position_rad: Vec        # (n_joints,)
    joint_velocity_rad_s: Vec      # (n_joints,)
    gripper_opening_m: float
    rotor_speed_rad_s: Vec         # (4,) PX4 motor order
    rotor_thrust_n: Vec            # (4,)
    on_ground: bool                # a landing-gear foot touches the ground
    payload_attached: bool
    payload_position_ned_m: Vec    # (3,)


@dataclass(frozen=True, slots=True)
class ImuSample:
    time_s: float
    accel_frd_m_s2: Vec   # (3,) specific force with noise and bias
    gyro_frd_rad_s: Vec   # (3,) with noise and bias


@dataclass(frozen=True, slots=True)
class EstimatorOutput:
    """What PX4's EKF2 would publish (vehicle_local_position + vehicle_attitude), delayed and noisy."""

    time_s: float                  # when it is published
    sample_time_s: float           # the truth time it describes (time_s - delay)
    position_ned_m: Vec            # (3,) relative to the EKF origin (home at boot)
    velocity_ned_m_s: Vec          # (3,)
    accel_ned_m_s2: Vec            # (3,)
    q_wxyz: Vec                    # (4,)
    angular_velocity_frd_rad_s: Vec  # (3,)
    xy_valid: bool
    z_valid: bool
    v_xy_valid: bool
    v_z_valid: bool
    attitude_valid: bool
    dist_bottom_m: float           # height above ground (range finder / terrain)
    ref_lat_deg: float
    ref_lon_deg: float
    ref_alt_m: float


@dataclass(frozen=True, slots=True)
class BatteryState:
    time_s: float
    voltage_v: float
    current_a: float
    remaining: float      # 0..1
    discharged_mah: float


@dataclass(frozen=True, slots=True)
class ActuatorOutputs:
    """Normalized motor commands 0..1 in PX4 motor order (0 FR, 1 RL, 2 FL, 3 RR)."""

    time_s: float
    motor: Vec            # (4,)
    armed: bool
