"""PX4's ``logger`` module for the SITL: a PX4-style ULog of the Pixhawk's own side.

What PX4 does (``src/modules/logger/logger.cpp``, ``logged_topics.cpp``, ``util.cpp``) and this
emulation does the same way:

- ``SDLOG_MODE`` decides when a file is open: 0 (default) from arming until disarming, one file
  per armed period; 1 from boot until the first disarm (then per armed period); 2 from boot until
  shutdown; 4 from the first arming until shutdown; -1 never. (3, "AUX1 switch", is treated as 0:
  the SITL has no AUX channel.)
- Files are ``<root>/<YYYY-MM-DD>/<HH_MM_SS>.ulg`` in UTC at the moment the file opens (PX4 with a
  valid GPS time). PX4 would overwrite a file of the same second; here a ``_1`` ... suffix is added.
- The header has PX4's info keys (``sys_name``, ``ver_hw``, ``ver_sw_release``, ...), every
  parameter (P messages), then the subscribed topics (:mod:`sitl.px4.logged_topics`, PX4 v1.15
  layouts). A parameter changed while logging is a P message in the data section; every
  ``mavlink_log`` text (STATUSTEXT) is a logged string (L), as PX4's logger records them.
- Each topic is written at most at its ``logged_topics.cpp`` default interval (the Pixhawk
  defaults, not the SITL build's higher rates): sensor_combined at every IMU sample,
  vehicle_angular_velocity / vehicle_rates_setpoint / thrust and torque setpoints 20 ms,
  vehicle_attitude / vehicle_attitude_setpoint 50 ms, vehicle_local_position / its setpoint /
  actuator_motors / actuator_outputs / offboard_control_mode 100 ms, trajectory_setpoint /
  battery_status / vehicle_global_position / manual_control_setpoint 200 ms; vehicle_status and
  vehicle_control_mode on every change and at commander's 2 Hz, vehicle_land_detected on change
  and at 1 Hz, home_position on change.
- In OFFBOARD with body-rate setpoints, vehicle_rates_setpoint is what ``mavlink_receiver``
  published on receipt of SET_ATTITUDE_TARGET: its timestamp is the receipt time and its values
  are the received ones (float32, so they match the companion's log bit for bit); in the other
  modes it is the attitude controller's output.

Cost: a record is packed (one ``struct.pack``) into :class:`uamctl.logs.recorder.ULogRecorder`'s
byte ring on the step; its background thread only writes the ring to the file (PX4's logger
thread and write buffer), never on the physics path. Fields PX4 fills from hardware the SITL does not model are
0 (NaN where PX4 itself uses NaN for "unknown").
"""

from __future__ import annotations

import math
import os
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from sitl.px4 import logged_topics as pt
from sitl.px4.interface import (
    ControllerView,
    FlightStack,
    LandedState,
    ManualControl,
    OffboardControlMode,
    RatesSetpoint,
    StatusView,
)
from sitl.sensors.geo import GeoOrigin, ned_to_geodetic
from sitl.types import ActuatorOutputs, BatteryState, EstimatorOutput, ImuSample
from uamctl.logs.recorder import RecorderConfig, RecorderStats, ULogRecorder
from uamctl.logs.ulog_writer import ULogEncoder
from uamctl.mavlink.px4_modes import NavState

NAN = float("nan")
_NAN12 = (NAN,) * 12
# PX4 v1.16.0 official: the version the SITL's AUTOPILOT_VERSION reports (ver_sw_release layout).
VER_SW_RELEASE = (1 << 24) | (16 << 16) | (0 << 8) | 255
# PWM_MAIN_MINn / MAXn / DISn defaults: what actuator_outputs carries for a motor 0..1.
PWM_MIN_US, PWM_MAX_US, PWM_DISARMED_US = 1000.0, 2000.0, 900.0

# logged_topics.cpp default intervals (µs); 0 = every publication.
INTERVAL_US: dict[str, int] = {
    "sensor_combined": 0,
    "vehicle_angular_velocity": 20_000,
    "vehicle_rates_setpoint": 20_000,
    "vehicle_thrust_setpoint": 20_000,
    "vehicle_torque_setpoint": 20_000,
    "vehicle_attitude": 50_000,
    "vehicle_attitude_setpoint": 50_000,
    "vehicle_local_position": 100_000,
    "vehicle_local_position_setpoint": 100_000,
    "actuator_motors": 100_000,
    "actuator_outputs": 100_000,
    "offboard_control_mode": 100_000,
    "trajectory_setpoint": 200_000,
    "battery_status": 200_000,
    "vehicle_global_position": 200_000,
    "manual_control_setpoint": 200_000,
}
STATUS_PERIOD_US = 500_000      # commander publishes vehicle_status at least at 2 Hz
LAND_PERIOD_US = 1_000_000      # land_detector publishes at least at 1 Hz
_CHANGE_CHECK_US = 20_000       # state changes are looked for at the land detector's 50 Hz


@dataclass(frozen=True, slots=True, kw_only=True)
class LoggerConfig:
    root_dir: str
    mode: int = 0                         # SDLOG_MODE
    unix_time_at_boot_s: float = 0.0      # UTC of SITL t = 0 (file names, time_utc)
    system_id: int = 1
    battery_cells: int = 4
    origin: GeoOrigin = field(default_factory=GeoOrigin)
    recorder: RecorderConfig = field(default_factory=RecorderConfig)
    strict: bool = False                  # raise on a record that does not fit (tests)


@dataclass(slots=True)
class LogFile:
    path: str
    opened_s: float
    closed_s: float | None = None
    stats: RecorderStats | None = None


ParamSource = Callable[[], dict[str, int | float]]


class Px4Logger:
    """One PX4 logger instance. ``update`` is called once per PX4 update (the IMU rate)."""

    def __init__(self, config: LoggerConfig, params: ParamSource,
                 on_file: Callable[[LogFile, bool], None] | None = None) -> None:
        self.config = config
        self._params = params
        self.on_file = on_file   # told of every file opened (True) and closed (False)
        self.files: list[LogFile] = []
        self._rec: ULogRecorder | None = None
        self._armed = False
        self._ever_armed = False
        self._booted = False
        self._last_us: dict[str, int] = {}
        self._offboard_rates: RatesSetpoint | None = None
        self._offboard_rates_logged: RatesSetpoint | None = None
        self._ocm: OffboardControlMode | None = None
        self._ocm_logged: OffboardControlMode | None = None
        self._status_key: tuple[object, ...] | None = None
        self._land_key: tuple[object, ...] | None = None
        self._home_key: tuple[float, ...] | None = None
        self._next_status_us = 0
        self._next_land_us = 0
        self._next_check_us = 0
        self._armed_time_us = 0
        self._takeoff_time_us = 0
        self._nav_state = -1
        self._nav_state_us = 0
        self._home_updates = 0
        self._est: EstimatorOutput | None = None
        self._closing: list[threading.Thread] = []

    # ------------------------------------------------------------------ inputs from the SITL
    @property
    def recording(self) -> bool:
        return self._rec is not None

    @property
    def current(self) -> LogFile | None:
        return self.files[-1] if self._rec is not None else None

    def on_offboard_setpoint(self, ocm: OffboardControlMode, setpoint: object, now_s: float) -> None:
        """What ``mavlink_receiver`` publishes on an accepted offboard setpoint."""
        self._ocm = ocm
        if isinstance(setpoint, RatesSetpoint):
            self._offboard_rates = setpoint

    def on_statustext(self, now_s: float, severity: int, text: str) -> None:
        if self._rec is not None:
            self._rec.event(_us(now_s), text, level=ord("0") + max(0, min(7, int(severity))))

    def on_parameter(self, name: str, value: int | float, now_s: float) -> None:
        if self._rec is not None:
            self._rec.parameter_changed(_us(now_s), name, value)

    def update(self, now_s: float, imu: ImuSample, est: EstimatorOutput | None, battery: BatteryState,
               out: ActuatorOutputs, stack: FlightStack, rc: ManualControl | None = None) -> None:
        mode = self.config.mode
        t = _us(now_s)
        armed = bool(out.armed)
        if not self._booted:
            self._booted = True
            if mode in (1, 2):
                self._open(now_s)
        if armed and not self._armed:
            self._armed_time_us = t
            if self._rec is None and (mode in (0, 1, 3) or (mode == 4 and not self._ever_armed)):
                self._open(now_s)
            self._ever_armed = True
        self._armed = armed
        if est is not None:
            self._est = est
        rec = self._rec
        if rec is None:
            return
        self._write(t, now_s, imu, est, battery, out, stack, rc)
        if not armed and mode in (0, 1, 3):
            self._close(now_s)

    def close(self, now_s: float) -> None:
        """Shutdown: close the open file (SDLOG_MODE 2 and 4 end here) and wait for the writers."""
        if self._rec is not None:
            self._close(now_s)
        self.wait_closed()

    # ------------------------------------------------------------------ files
    def _open(self, now_s: float) -> None:
        cfg = self.config
        utc = cfg.unix_time_at_boot_s + now_s
        day = time.strftime("%Y-%m-%d", time.gmtime(utc))
        stem = time.strftime("%H_%M_%S", time.gmtime(utc))
        folder = os.path.join(cfg.root_dir, day)
        os.makedirs(folder, exist_ok=True)
        path = os.path.join(folder, stem + ".ulg")
        n = 0
        while os.path.exists(path):
            n += 1
            path = os.path.join(folder, f"{stem}_{n}.ulg")
        params: dict[str, int | float] = {}
        for name, value in self._params().items():
            if isinstance(value, int) and -(2**31) <= value < 2**31:
                params[name] = value
            elif isinstance(value, float) and math.isfinite(value):
                params[name] = value
        info: dict[str, object] = {
            "sys_name": "PX4",
            "ver_hw": "UAMCTL_SITL",
            "ver_sw": "uamctl-sitl",
            "ver_sw_release": ("uint32_t", VER_SW_RELEASE),
            "sys_os_name": "Linux",
            "sys_toolchain": "CPython",
            "time_ref_utc": ("int32_t", 0),
            "sys_uuid": f"uamctl-sitl-sysid{cfg.system_id}",
        }
        enc = ULogEncoder(pt.PX4_TOPICS, start_timestamp_us=_us(now_s), info=info,  # type: ignore[arg-type]
                          parameters=params)
        self._rec = ULogRecorder(path, enc, cfg.recorder, strict=cfg.strict).start()
        self._last_us = {}
        self._status_key = self._land_key = self._home_key = None
        self._next_status_us = self._next_land_us = self._next_check_us = 0
        self._offboard_rates_logged = None
        self._ocm_logged = None
        lf = LogFile(path, now_s)
        self.files.append(lf)
        if self.on_file is not None:
            self.on_file(lf, True)

    def _close(self, now_s: float) -> None:
        """Stop recording now; the writer drains, fsyncs and closes on a thread of its own (the
        physics step never waits for the medium). :meth:`wait_closed` joins it."""
        rec, self._rec = self._rec, None
        assert rec is not None
        lf = self.files[-1]
        lf.closed_s = now_s
        utc = self.config.unix_time_at_boot_s + now_s

        def finish() -> None:
            lf.stats = rec.close()
            try:  # the file's time is the vehicle's clock (LOG_ENTRY.time_utc is its st_mtime)
                os.utime(lf.path, (utc, utc))
            except OSError:
                pass
            if self.on_file is not None:
                self.on_file(lf, False)

        th = threading.Thread(target=finish, name="px4-logger-close", daemon=True)
        self._closing.append(th)
        th.start()

    def wait_closed(self, timeout_s: float = 10.0) -> None:
        """Block until every file stopped so far is closed (shutdown, tests)."""
        for th in self._closing:
            th.join(timeout_s)
        self._closing = [th for th in self._closing if th.is_alive()]

    # ------------------------------------------------------------------ records
    def _due(self, topic: str, t: int) -> bool:
        last = self._last_us.get(topic)
        if last is None or t - last >= INTERVAL_US[topic]:
            self._last_us[topic] = t
            return True
        return False

    def _write(self, t: int, now_s: float, imu: ImuSample, est: EstimatorOutput | None, battery: BatteryState,
               out: ActuatorOutputs, stack: FlightStack, rc: ManualControl | None) -> None:
        rec = self._rec
        assert rec is not None
        g = imu.gyro_frd_rad_s.tolist()
        a = imu.accel_frd_m_s2.tolist()
        rec.record("sensor_combined", t, (g, 4000, 0, a, 4000, 0, 0, 1, 1))
        status: StatusView | None = None
        cv: ControllerView | None = None
        if t >= self._next_check_us:
            self._next_check_us = t + _CHANGE_CHECK_US
            status = stack.status()
            self._state_topics(t, status, self._est)
        if self._due("vehicle_angular_velocity", t):
            cv = stack.controller_view()
            rec.record("vehicle_angular_velocity", t, (t, cv.angular_velocity_frd_rad_s.tolist(),
                                                       cv.angular_accel_frd_rad_s2.tolist()))
        armed = out.armed
        if self._due("vehicle_rates_setpoint", t):
            status = status or stack.status()
            cv = cv or stack.controller_view()
            self._rates_setpoint(t, status, cv, armed)
        if self._due("vehicle_thrust_setpoint", t):
            cv = cv or stack.controller_view()
            rec.record("vehicle_thrust_setpoint", t, (t, cv.thrust_sp_body.tolist()))
        if self._due("vehicle_torque_setpoint", t):
            cv = cv or stack.controller_view()
            rec.record("vehicle_torque_setpoint", t, (t, cv.torque_sp_frd.tolist()))
        if est is not None and self._due("vehicle_attitude", t):
            rec.record("vehicle_attitude", _us(est.time_s), (_us(est.sample_time_s), est.q_wxyz.tolist(),
                                                             (NAN, NAN, NAN, NAN), 0))
        if self._due("vehicle_attitude_setpoint", t):
            status = status or stack.status()
            if armed and status.control_attitude_enabled:
                cv = cv or stack.controller_view()
                q = cv.attitude_sp_q_wxyz.tolist()
                roll, pitch, yaw = _euler(q)
                yr = cv.yaw_rate_sp_rad_s
                rec.record("vehicle_attitude_setpoint", t, (roll, pitch, yaw, yr if math.isfinite(yr) else 0.0,
                                                            q, cv.thrust_sp_body.tolist(), False, False))
        if est is not None and self._due("vehicle_local_position", t):
            self._local_position(est)
        if self._due("vehicle_local_position_setpoint", t):
            status = status or stack.status()
            if armed and (status.control_position_enabled or status.control_velocity_enabled
                          or status.control_acceleration_enabled or status.control_climb_rate_enabled):
                cv = cv or stack.controller_view()
                p, v = cv.position_sp_ned_m.tolist(), cv.velocity_sp_ned_m_s.tolist()
                rec.record("vehicle_local_position_setpoint", t, (
                    p[0], p[1], p[2], v[0], v[1], v[2], cv.acceleration_sp_ned_m_s2.tolist(),
                    cv.thrust_sp_body.tolist(), cv.yaw_sp_rad, cv.yaw_rate_sp_rad_s))
                if self._due("trajectory_setpoint", t):
                    rec.record("trajectory_setpoint", t, (p, v, cv.acceleration_sp_ned_m_s2.tolist(), (NAN, NAN, NAN),
                                                          cv.yaw_sp_rad, cv.yaw_rate_sp_rad_s))
        if self._due("actuator_motors", t):
            m = out.motor.tolist()
            if armed:
                control = (*m, *_NAN12[len(m):])
                pwm = [PWM_MIN_US + (PWM_MAX_US - PWM_MIN_US) * max(0.0, min(1.0, x)) for x in m]
            else:
                control = _NAN12
                pwm = [PWM_DISARMED_US] * len(m)
            rec.record("actuator_motors", t, (t, control, 0))
            rec.record("actuator_outputs", t, (16, (*pwm, *([PWM_DISARMED_US] * (16 - len(pwm))))))
        ocm = self._ocm
        if ocm is not None and ocm is not self._ocm_logged and self._due("offboard_control_mode", t):
            self._ocm_logged = ocm
            rec.record("offboard_control_mode", _us(ocm.time_s), (ocm.position, ocm.velocity, ocm.acceleration,
                                                                  ocm.attitude, ocm.body_rate, False, False))
        if self._due("battery_status", t):
            self._battery(t, battery)
        if est is not None and est.xy_valid and self._due("vehicle_global_position", t):
            lat, lon, alt = ned_to_geodetic(self._origin(est), *est.position_ned_m.tolist())
            rec.record("vehicle_global_position", _us(est.time_s), (_us(est.sample_time_s), lat, lon, alt, alt, 0.0,
                                                                    0.0, 0.0, NAN, 0, 0, False, False))
        if rc is not None and self._due("manual_control_setpoint", t):
            rec.record("manual_control_setpoint", _us(rc.time_s), (
                _us(rc.time_s), rc.roll, rc.pitch, rc.yaw, 2.0 * rc.throttle - 1.0, NAN, NAN, NAN, NAN, NAN, NAN,
                NAN, True, 1, False))

    def _origin(self, est: EstimatorOutput) -> GeoOrigin:
        if math.isfinite(est.ref_lat_deg) and math.isfinite(est.ref_lon_deg):
            return GeoOrigin(lat_deg=est.ref_lat_deg, lon_deg=est.ref_lon_deg, alt_m=est.ref_alt_m)
        return self.config.origin

    def _rates_setpoint(self, t: int, status: StatusView, cv: ControllerView, armed: bool) -> None:
        rec = self._rec
        assert rec is not None
        if not armed:
            return
        sp = self._offboard_rates
        offboard_rates = (status.nav_state == NavState.OFFBOARD and status.control_offboard_enabled
                          and not status.control_attitude_enabled and sp is not None)
        if offboard_rates:
            assert sp is not None
            if sp is self._offboard_rates_logged:
                return  # nothing new published since the last record
            self._offboard_rates_logged = sp
            r = sp.rates_frd_rad_s.tolist()
            rec.record("vehicle_rates_setpoint", _us(sp.time_s), (r[0], r[1], r[2], sp.thrust_body.tolist(), False))
            return
        r = cv.rates_sp_frd_rad_s.tolist()
        rec.record("vehicle_rates_setpoint", t, (r[0], r[1], r[2], cv.thrust_sp_body.tolist(), False))

    def _local_position(self, est: EstimatorOutput) -> None:
        rec = self._rec
        assert rec is not None
        p, v, acc = est.position_ned_m.tolist(), est.velocity_ned_m_s.tolist(), est.accel_ned_m_s2.tolist()
        heading = _euler(est.q_wxyz.tolist())[2]
        dist = est.dist_bottom_m
        dist_ok = math.isfinite(dist)
        rec.record("vehicle_local_position", _us(est.time_s), (
            _us(est.sample_time_s), 0, est.ref_lat_deg, est.ref_lon_deg, p[0], p[1], p[2], (0.0, 0.0), 0.0,
            v[0], v[1], v[2], v[2], (0.0, 0.0), 0.0, acc[0], acc[1], acc[2], heading, 0.0, NAN, 0.0, 0.0,
            est.ref_alt_m, dist if dist_ok else 0.0, 0.0, 0.0, 0.0, 0.0, NAN, NAN, NAN, NAN,
            est.xy_valid, est.z_valid, est.v_xy_valid, est.v_z_valid, 0, 0, 0, 0, 0, est.attitude_valid,
            True, True, dist_ok, 0, False))

    def _battery(self, t: int, b: BatteryState) -> None:
        rec = self._rec
        assert rec is not None
        cells = max(1, min(14, self.config.battery_cells))
        cell_v = b.voltage_v / cells
        rec.record("battery_status", t, (
            b.voltage_v, b.voltage_v, b.current_a, b.current_a, b.current_a, b.discharged_mah, b.remaining, 1.0,
            NAN, NAN, (*([cell_v] * cells), *([0.0] * (14 - cells))), 0.0, 0, b.voltage_v * b.current_a, 0.0, 0.0,
            0.0, 0.0, 0.0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, True, cells, 0, 0, 1, False, True, 0, 0))

    def _state_topics(self, t: int, s: StatusView, est: EstimatorOutput | None) -> None:
        rec = self._rec
        assert rec is not None
        if s.nav_state != self._nav_state:
            self._nav_state = s.nav_state
            self._nav_state_us = t
        landed = s.landed_state == LandedState.ON_GROUND
        if not landed and self._takeoff_time_us == 0 and s.armed:
            self._takeoff_time_us = t
        if not s.armed:
            self._takeoff_time_us = 0
        key = (s.nav_state, s.armed, s.failsafe, s.prearm_ok, s.termination, s.control_attitude_enabled,
               s.control_manual_enabled, s.control_auto_enabled, s.control_offboard_enabled,
               s.control_position_enabled, s.control_velocity_enabled, s.control_altitude_enabled)
        if key != self._status_key or t >= self._next_status_us:
            self._status_key = key
            self._next_status_us = t + STATUS_PERIOD_US
            arming = pt.ARMING_STATE_ARMED if s.armed else pt.ARMING_STATE_DISARMED
            rec.record("vehicle_status", t, (
                self._armed_time_us if s.armed else 0, self._takeoff_time_us, self._nav_state_us, 0, 0, 0, arming,
                0, 0, s.nav_state, s.nav_state, 0, 0, 1, s.failsafe, False, 0, False, 0, False, False, False,
                False, False, 2, self.config.system_id, 1, False, True, True, False, False, False, False, False,
                False, False, False, False, s.prearm_ok))
            rec.record("vehicle_control_mode", t, (
                s.armed, s.control_position_enabled or s.control_velocity_enabled, s.control_manual_enabled,
                s.control_auto_enabled, s.control_offboard_enabled, s.control_position_enabled,
                s.control_velocity_enabled, s.control_altitude_enabled, s.control_climb_rate_enabled,
                s.control_acceleration_enabled, s.control_attitude_enabled, s.control_rates_enabled, True,
                s.termination, 1))
        lkey = (s.landed_state,)
        if lkey != self._land_key or t >= self._next_land_us:
            self._land_key = lkey
            self._next_land_us = t + LAND_PERIOD_US
            rec.record("vehicle_land_detected", t, (
                False, landed, landed, landed, False, s.landed_state == LandedState.LANDING, landed, False, False,
                False, landed, landed))
        home = s.home_position_ned_m
        if home is not None and est is not None:
            hkey = tuple(home.tolist())
            if hkey != self._home_key:
                self._home_key = hkey
                self._home_updates += 1
                lat, lon, alt = ned_to_geodetic(self._origin(est), *hkey)
                rec.record("home_position", t, (lat, lon, alt, hkey[0], hkey[1], hkey[2], 0.0, self._home_updates,
                                                True, True, True, False))


def _us(t_s: float) -> int:
    return int(round(t_s * 1e6))


def _euler(q: list[float]) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad, ZYX) of a (w, x, y, z) quaternion."""
    w, x, y, z = q
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sp = max(-1.0, min(1.0, 2.0 * (w * y - z * x)))
    pitch = math.asin(sp)
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw
