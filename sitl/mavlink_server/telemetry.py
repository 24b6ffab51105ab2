"""Builders of the telemetry messages PX4 streams, from the SITL's current vehicle data.

Each builder mirrors one PX4 stream in ``src/modules/mavlink/streams/`` (named per function) and
returns a pymavlink message object, or ``None`` when PX4 would not send (no data yet). Units are
converted to the MAVLink integers here and only here. Fields that PX4 sets NaN to mean "unknown"
are sent as 0 with the matching ignore/unknown marker, so that nothing non-finite hits the wire.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pymavlink.dialects.v20 import common as M

from sitl.px4.interface import ControllerView, ManualControl, StatusView
from sitl.types import BatteryState, EstimatorOutput, ImuSample, Vec

EARTH_RADIUS_M = 6371000.0   # PX4 MapProjection CONSTANTS_RADIUS_OF_EARTH
STANDARD_PRESSURE_HPA = 1013.25
INT16_MAX = 32767
UINT16_MAX = 65535

# Earth field at the SIH start location (Zurich, WMM): 0.216 G north, 0.016 G east, 0.426 G down.
MAG_NED_GAUSS = np.array([0.216, 0.016, 0.426])
_MAG_NED = (0.216, 0.016, 0.426)
_Q_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])
# ODOMETRY covariances (upper-right triangles, diagonal at 0, 6, 11, 15, 18, 20): position 0.1 m,
# attitude 0.02 rad, velocity 0.05 m/s, rate 0.01 rad/s (1 sigma) - the estimator's noise scale.
_POSE_COV = tuple(0.01 if i in (0, 6, 11) else 0.0004 if i in (15, 18, 20) else 0.0 for i in range(21))
_VEL_COV = tuple(0.0025 if i in (0, 6, 11) else 0.0001 if i in (15, 18, 20) else 0.0 for i in range(21))


@dataclass(slots=True)
class VehicleTelemetry:
    """The latest samples the SITL publishes; the simulator updates it, the servers read it."""

    imu: ImuSample | None = None
    estimate: EstimatorOutput | None = None
    battery: BatteryState | None = None
    battery_cells: int = 4
    battery_capacity_mah: float = 5200.0


def reproject(lat0_deg: float, lon0_deg: float, north_m: float, east_m: float) -> tuple[float, float]:
    """PX4 ``MapProjection::reproject`` (azimuthal equidistant) local NED -> (lat, lon) degrees."""
    lat0 = math.radians(lat0_deg)
    lon0 = math.radians(lon0_deg)
    x_rad = north_m / EARTH_RADIUS_M
    y_rad = east_m / EARTH_RADIUS_M
    c = math.hypot(x_rad, y_rad)
    if c == 0.0:
        return lat0_deg, lon0_deg
    sin_c, cos_c = math.sin(c), math.cos(c)
    lat = math.asin(cos_c * math.sin(lat0) + x_rad * sin_c * math.cos(lat0) / c)
    lon = lon0 + math.atan2(y_rad * sin_c, c * math.cos(lat0) * cos_c - x_rad * math.sin(lat0) * sin_c)
    return math.degrees(lat), math.degrees(lon)


def euler_zyx(q: Vec) -> tuple[float, float, float]:
    w, x, y, z = q.tolist()
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def _f(v: float) -> float:
    return float(v) if math.isfinite(v) else 0.0


def _f3(a: Vec) -> tuple[float, float, float]:
    """Three finite Python floats of a (3,) array (non-finite -> 0). Streams run at up to
    100 Hz per link: plain floats are several times cheaper than numpy scalars here."""
    x, y, z = a.tolist()
    isf = math.isfinite
    return (x if isf(x) else 0.0, y if isf(y) else 0.0, z if isf(z) else 0.0)


def _ned_to_frd(q: Vec, v: tuple[float, float, float]) -> tuple[float, float, float]:
    """R(q)ᵀ·v for the FRD->NED quaternion q (w, x, y, z), in plain floats."""
    w, x, y, z = q.tolist()
    a, b, c = v
    return (
        (1 - 2 * (y * y + z * z)) * a + 2 * (x * y + w * z) * b + 2 * (x * z - w * y) * c,
        2 * (x * y - w * z) * a + (1 - 2 * (x * x + z * z)) * b + 2 * (y * z + w * x) * c,
        2 * (x * z + w * y) * a + 2 * (y * z - w * x) * b + (1 - 2 * (x * x + y * y)) * c,
    )


def _clamp_int(v: float, lo: int, hi: int) -> int:
    if not math.isfinite(v):
        return 0
    return int(max(lo, min(hi, round(v))))


def time_boot_ms(now_s: float) -> int:
    return int(now_s * 1000.0) & 0xFFFFFFFF


def time_usec(now_s: float) -> int:
    return int(now_s * 1e6)


def attitude(now_s: float, est: EstimatorOutput | None) -> M.MAVLink_message | None:
    if est is None:
        return None
    r, p, y = euler_zyx(est.q_wxyz)
    wx, wy, wz = _f3(est.angular_velocity_frd_rad_s)
    return M.MAVLink_attitude_message(time_boot_ms(now_s), r, p, y, wx, wy, wz)


def attitude_quaternion(now_s: float, est: EstimatorOutput | None) -> M.MAVLink_message | None:
    if est is None:
        return None
    q = est.q_wxyz.tolist()
    wx, wy, wz = _f3(est.angular_velocity_frd_rad_s)
    return M.MAVLink_attitude_quaternion_message(
        time_boot_ms(now_s), q[0], q[1], q[2], q[3], wx, wy, wz, [0.0, 0.0, 0.0, 0.0]
    )


def local_position_ned(now_s: float, est: EstimatorOutput | None) -> M.MAVLink_message | None:
    # PX4 streams LOCAL_POSITION_NED only while the local position is valid (xy or z).
    if est is None or not (est.xy_valid or est.z_valid):
        return None
    return M.MAVLink_local_position_ned_message(
        time_boot_ms(now_s), *_f3(est.position_ned_m), *_f3(est.velocity_ned_m_s)
    )


def odometry(now_s: float, est: EstimatorOutput | None) -> M.MAVLink_message | None:
    if est is None or not (est.xy_valid or est.z_valid):
        return None
    px, py, pz = _f3(est.position_ned_m)
    # PX4 ODOMETRY.hpp: velocity expressed in the child frame (BODY_FRD).
    vx, vy, vz = _ned_to_frd(est.q_wxyz, _f3(est.velocity_ned_m_s))
    wx, wy, wz = _f3(est.angular_velocity_frd_rad_s)
    return M.MAVLink_odometry_message(
        time_usec(now_s), M.MAV_FRAME_LOCAL_NED, M.MAV_FRAME_BODY_FRD,
        px, py, pz, est.q_wxyz.tolist(), vx, vy, vz, wx, wy, wz,
        list(_POSE_COV), list(_VEL_COV), 0, M.MAV_ESTIMATOR_TYPE_NAIVE, 100,
    )


def highres_imu(now_s: float, imu: ImuSample | None, est: EstimatorOutput | None) -> M.MAVLink_message | None:
    if imu is None:
        return None
    q = est.q_wxyz if est is not None else _Q_IDENTITY
    mx, my, mz = _ned_to_frd(q, _MAG_NED)
    alt_m = 0.0
    if est is not None and math.isfinite(est.ref_alt_m):
        alt_m = est.ref_alt_m - _f3(est.position_ned_m)[2]
    pressure_hpa = STANDARD_PRESSURE_HPA * (1.0 - 2.25577e-5 * alt_m) ** 5.25588
    return M.MAVLink_highres_imu_message(
        time_usec(imu.time_s), *_f3(imu.accel_frd_m_s2), *_f3(imu.gyro_frd_rad_s),
        mx, my, mz, pressure_hpa, 0.0, alt_m, 35.0, 0x1FFF, 0,
    )


def global_position_int(now_s: float, est: EstimatorOutput | None, home_alt_m: float) -> M.MAVLink_message | None:
    if est is None or not est.xy_valid:
        return None
    n, e, d = _f3(est.position_ned_m)
    lat, lon = reproject(est.ref_lat_deg, est.ref_lon_deg, n, e)
    alt_m = est.ref_alt_m - d
    vn, ve, vd = _f3(est.velocity_ned_m_s)
    _, _, yaw = euler_zyx(est.q_wxyz)
    hdg = (math.degrees(yaw) % 360.0) * 100.0
    return M.MAVLink_global_position_int_message(
        time_boot_ms(now_s), int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt_m * 1000)),
        int(round((alt_m - home_alt_m) * 1000)),
        _clamp_int(vn * 100, -32768, 32767), _clamp_int(ve * 100, -32768, 32767),
        _clamp_int(vd * 100, -32768, 32767), _clamp_int(hdg, 0, 35999),
    )


def gps_raw_int(now_s: float, est: EstimatorOutput | None) -> M.MAVLink_message | None:
    if est is None:
        return None
    lat, lon = reproject(est.ref_lat_deg, est.ref_lon_deg, float(est.position_ned_m[0]), float(est.position_ned_m[1]))
    alt_m = est.ref_alt_m - float(est.position_ned_m[2])
    v = est.velocity_ned_m_s
    ground_speed = math.hypot(_f(v[0]), _f(v[1]))
    cog = (math.degrees(math.atan2(_f(v[1]), _f(v[0]))) % 360.0) * 100.0
    return M.MAVLink_gps_raw_int_message(
        time_usec(now_s), 3, int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt_m * 1000)),
        70, 110, _clamp_int(ground_speed * 100, 0, 65534), _clamp_int(cog, 0, 35999), 16,
        int(round(alt_m * 1000)), 200, 500, 100, 0, 0,
    )


def home_position(status: StatusView, est: EstimatorOutput | None) -> M.MAVLink_message | None:
    if not status.home_set or status.home_position_ned_m is None or est is None:
        return None
    h = status.home_position_ned_m
    lat, lon = reproject(est.ref_lat_deg, est.ref_lon_deg, float(h[0]), float(h[1]))
    alt_m = est.ref_alt_m - float(h[2])
    return M.MAVLink_home_position_message(
        int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt_m * 1000)),
        _f(h[0]), _f(h[1]), _f(h[2]), [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, time_usec(status.time_s),
    )


def extended_sys_state(status: StatusView) -> M.MAVLink_message:
    return M.MAVLink_extended_sys_state_message(M.MAV_VTOL_STATE_UNDEFINED, int(status.landed_state))


_SENSORS = (
    M.MAV_SYS_STATUS_SENSOR_3D_GYRO | M.MAV_SYS_STATUS_SENSOR_3D_ACCEL | M.MAV_SYS_STATUS_SENSOR_3D_MAG
    | M.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE | M.MAV_SYS_STATUS_SENSOR_GPS | M.MAV_SYS_STATUS_AHRS
    | M.MAV_SYS_STATUS_SENSOR_BATTERY
)
_CONTROL = (
    M.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL | M.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION
    | M.MAV_SYS_STATUS_SENSOR_YAW_POSITION | M.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | M.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | M.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
)


def sys_status(status: StatusView, tel: VehicleTelemetry, drop_rate_comm: int = 0, errors_comm: int = 0) -> M.MAVLink_message:
    present = _SENSORS | _CONTROL | M.MAV_SYS_STATUS_PREARM_CHECK
    enabled = _SENSORS | _CONTROL | M.MAV_SYS_STATUS_PREARM_CHECK
    health = _SENSORS | _CONTROL
    est = tel.estimate
    if est is None or not est.attitude_valid:
        health &= ~M.MAV_SYS_STATUS_AHRS
    if est is None or not est.xy_valid:
        health &= ~M.MAV_SYS_STATUS_SENSOR_GPS
    if status.prearm_ok:
        health |= M.MAV_SYS_STATUS_PREARM_CHECK
    b = tel.battery
    voltage_mv = _clamp_int(b.voltage_v * 1000, 0, UINT16_MAX - 1) if b else UINT16_MAX
    current_ca = _clamp_int(b.current_a * 100, -1, INT16_MAX) if b else -1
    remaining = _clamp_int(b.remaining * 100, 0, 100) if b else -1
    return M.MAVLink_sys_status_message(
        present, enabled, health, 0, voltage_mv, current_ca, remaining, drop_rate_comm, errors_comm, 0, 0, 0, 0, 0, 0, 0,
    )


def battery_status(tel: VehicleTelemetry) -> M.MAVLink_message | None:
    b = tel.battery
    if b is None:
        return None
    cells = max(1, min(10, tel.battery_cells))
    cell_mv = _clamp_int(b.voltage_v * 1000 / cells, 0, UINT16_MAX - 1)
    voltages = [cell_mv] * cells + [UINT16_MAX] * (10 - cells)
    remaining = _clamp_int(b.remaining * 100, 0, 100)
    current = max(b.current_a, 1e-3)
    time_remaining_s = _clamp_int((tel.battery_capacity_mah - b.discharged_mah) / 1000.0 / current * 3600.0, 0, 2**31 - 1)
    charge_state = M.MAV_BATTERY_CHARGE_STATE_OK if remaining > 15 else M.MAV_BATTERY_CHARGE_STATE_LOW
    return M.MAVLink_battery_status_message(
        0, M.MAV_BATTERY_FUNCTION_ALL, M.MAV_BATTERY_TYPE_LIPO, INT16_MAX, voltages,
        _clamp_int(b.current_a * 100, -1, INT16_MAX), _clamp_int(b.discharged_mah, 0, 2**31 - 1), -1,
        remaining, time_remaining_s, charge_state, [0, 0, 0, 0], 0, 0,
    )


RC_CHANNEL_COUNT = 8
"""Channels of the SITL's emulated RC receiver: the four sticks, then four switches/knobs."""


def rc_channels(now_s: float, sticks: ManualControl) -> M.MAVLink_message:
    """RC_CHANNELS as PX4 streams it from ``input_rc`` (``streams/RC_CHANNELS.hpp``): the safety
    pilot's sticks as the receiver's PWM (µs) in PX4's default channel map (``RC_MAP_ROLL`` 1,
    ``RC_MAP_PITCH`` 2, ``RC_MAP_THROTTLE`` 3, ``RC_MAP_YAW`` 4; 1000-2000 µs, centre 1500,
    throttle 0 at 1000), channels 5-8 at their centre, the unused ones UINT16_MAX; RSSI UINT8_MAX
    (unknown: the SITL has no radio)."""
    def pwm(x: float) -> int:
        return _clamp_int(1500 + 500 * x, 1000, 2000)

    chans = [pwm(sticks.roll), pwm(sticks.pitch), _clamp_int(1000 + 1000 * sticks.throttle, 1000, 2000),
             pwm(sticks.yaw)] + [1500] * (RC_CHANNEL_COUNT - 4)
    chans += [UINT16_MAX] * (18 - len(chans))
    return M.MAVLink_rc_channels_message(time_boot_ms(now_s), RC_CHANNEL_COUNT, *chans, 255)


def estimator_status(now_s: float, est: EstimatorOutput | None) -> M.MAVLink_message | None:
    if est is None:
        return None
    flags = 0
    if est.attitude_valid:
        flags |= M.ESTIMATOR_ATTITUDE
    if est.v_xy_valid:
        flags |= M.ESTIMATOR_VELOCITY_HORIZ
    if est.v_z_valid:
        flags |= M.ESTIMATOR_VELOCITY_VERT
    if est.xy_valid:
        flags |= M.ESTIMATOR_POS_HORIZ_REL | M.ESTIMATOR_POS_HORIZ_ABS | M.ESTIMATOR_PRED_POS_HORIZ_REL | M.ESTIMATOR_PRED_POS_HORIZ_ABS
    if est.z_valid:
        flags |= M.ESTIMATOR_POS_VERT_ABS | M.ESTIMATOR_POS_VERT_AGL
    return M.MAVLink_estimator_status_message(time_usec(now_s), flags, 0.1, 0.1, 0.1, 0.05, 0.0, 0.0, 0.5, 0.8)


def attitude_target(now_s: float, cv: ControllerView) -> M.MAVLink_message:
    q = [_f(v) for v in cv.attitude_sp_q_wxyz]
    if not any(q):
        q = [1.0, 0.0, 0.0, 0.0]
    r = cv.rates_sp_frd_rad_s
    thrust = float(np.linalg.norm(np.nan_to_num(cv.thrust_sp_body)))
    return M.MAVLink_attitude_target_message(time_boot_ms(now_s), 0, q, _f(r[0]), _f(r[1]), _f(r[2]), thrust)


def position_target_local_ned(now_s: float, cv: ControllerView) -> M.MAVLink_message:
    mask = 0
    vals: list[float] = []
    bits = (1, 2, 4, 8, 16, 32, 64, 128, 256)
    for bit, v in zip(bits, [*cv.position_sp_ned_m, *cv.velocity_sp_ned_m_s, *cv.acceleration_sp_ned_m_s2], strict=True):
        if not math.isfinite(v):
            mask |= bit
        vals.append(_f(v))
    if not math.isfinite(cv.yaw_sp_rad):
        mask |= 1024
    if not math.isfinite(cv.yaw_rate_sp_rad_s):
        mask |= 2048
    return M.MAVLink_position_target_local_ned_message(
        time_boot_ms(now_s), M.MAV_FRAME_LOCAL_NED, mask, *vals, _f(cv.yaw_sp_rad), _f(cv.yaw_rate_sp_rad_s)
    )


def vfr_hud(est: EstimatorOutput | None, cv: ControllerView) -> M.MAVLink_message | None:
    if est is None:
        return None
    v = est.velocity_ned_m_s
    speed = math.hypot(_f(v[0]), _f(v[1]))
    _, _, yaw = euler_zyx(est.q_wxyz)
    throttle = _clamp_int(float(np.linalg.norm(np.nan_to_num(cv.thrust_sp_body))) * 100, 0, 100)
    alt_m = est.ref_alt_m - float(est.position_ned_m[2])
    return M.MAVLink_vfr_hud_message(speed, speed, _clamp_int(math.degrees(yaw) % 360.0, 0, 359), throttle, alt_m, -_f(v[2]))


def actuator_output_status(now_s: float, cv: ControllerView) -> M.MAVLink_message:
    # pwm_out_sim values: disarmed 900 us, armed 1000 + 1000 * u.
    motors = cv.actuator.motor
    pwm = [(1000.0 + 1000.0 * float(np.clip(_f(u), 0.0, 1.0))) if cv.actuator.armed else 900.0 for u in motors]
    values = pwm + [0.0] * (32 - len(pwm))
    return M.MAVLink_actuator_output_status_message(time_usec(now_s), (1 << len(pwm)) - 1, values)
