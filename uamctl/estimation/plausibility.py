"""Plausibility gates on the autopilot's state streams, before anything is fused.

Every LOCAL_POSITION_NED / ODOMETRY, ATTITUDE_QUATERNION and HIGHRES_IMU sample passes these
checks, in this order, and the first that fails rejects the whole sample (counted per reason in
:class:`GateCounters`). A rejected sample is never fused: its stream ages as if it had not
arrived, so a stream that is rejected for longer than the fusion's maximum age makes the
estimate invalid (the flight manager's reaction to an invalid estimate follows).

1. ``nonfinite``: any NaN/inf field.
2. Bounds (physics of this vehicle and range of its sensors): ``position_bound`` (any of |N|, |E|,
   |D| above ``max_abs_position_m``), ``velocity_bound`` (speed), ``rate_bound`` (body rate, of the
   attitude or the IMU stream), ``imu_bound`` (specific force above the accelerometer's range).
3. ``quaternion_norm``: ``| ‖q‖ − 1 |`` above ``quat_norm_reject``. Below it and above
   ``quat_norm_renormalise`` the quaternion is renormalised (counted in ``renormalised``, not a
   rejection); below ``quat_norm_renormalise`` it passes untouched. PX4 normalises its float32
   quaternion every EKF2 step (``matrix::Quatf::normalize``), leaving norm errors of a few float32
   ulps (~1e-7): the default 1e-5 leaves every such sample bit-identical.
4. ``timestamp``: a sample time more than ``max_future_s`` after the sample's arrival (a forged or
   broken clock; accepted, it would make every genuine sample look old). ``out_of_order``: a
   sample time before the stream's last accepted one.
5. Rates of change against physics: ``velocity_jump`` (``‖v − v_prev‖`` above
   ``velocity_tolerance_m_s + max_accel_m_s2 · dt``).
6. Innovation-style cross-checks between streams:

   * ``position_jump``: the position against a *track* — the last accepted position carried
     forward by the trapezoid of the velocity samples (position increments vs integrated
     velocity). Tolerance ``position_tolerance_m + velocity_drift_m_s · (t − t_accepted)``: the
     track's error grows only with the velocity's error, not with the vehicle's acceleration.
   * ``attitude_jump``: the quaternion against a track — the last accepted attitude rotated by the
     integrated HIGHRES_IMU gyro (the trapezoid of the attitude stream's own body rates where
     the IMU does not cover the interval). Tolerance ``attitude_tolerance_rad +
     rate_drift_rad_s · (t − t_accepted)``.

   While samples are rejected the tracks keep moving with the velocity / gyro, so a persistent
   step offset (a spoofer that replaces or shadows the stream with ``p + 0.5 m``) stays rejected
   for ``(offset − position_tolerance_m) / velocity_drift_m_s`` (3.5 s for 0.5 m with the
   defaults), long past the fusion's 0.3 s position age: the estimate goes invalid instead of
   following the offset. An EKF2 position reset (a genuine step) looks the same and is treated
   the same way.

What these gates cannot detect: an offset that ramps in more slowly than the tolerances grow
(below ``velocity_drift_m_s``) while staying consistent in position and velocity, or any
attitude spoof consistent with a forged IMU stream. Only an independent sensor (or a signed
link that refuses forged frames, the link's job) can tell those from the truth.

Pure; time comes from the samples. The first sample of a stream has nothing to be checked
against and is accepted after the finite/bound/norm checks.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from uamctl.config.schema import param
from uamctl.control.rotation import (
    norm,
    quat_conjugate,
    quat_from_axis_angle,
    quat_multiply,
    quat_normalize,
    rotation_vector,
)
from uamctl.control.types import QuatWxyz, Vec3
from uamctl.link.telemetry import AttitudeSample, ImuSample, PositionSample


@dataclass(frozen=True, slots=True, kw_only=True)
class PlausibilityConfig:
    max_abs_position_m: float = param(10_000.0, unit="m", lo=1.0, hi=1e7, doc="largest |N|, |E| or |D| of a local position believed")
    max_speed_m_s: float = param(40.0, unit="m/s", lo=0.1, hi=400.0, doc="largest speed believed")
    max_accel_m_s2: float = param(30.0, unit="m/s²", lo=0.1, hi=500.0, doc="largest acceleration "
                                  "the vehicle can reach (bounds a velocity change between "
                                  "samples)")
    velocity_tolerance_m_s: float = param(0.5, unit="m/s", lo=0.0, hi=50.0, doc="velocity change "
                                          "allowed on top of max_accel_m_s2 · dt (estimator noise "
                                          "and corrections)")
    position_tolerance_m: float = param(0.15, unit="m", lo=0.001, hi=100.0, doc="position allowed off the velocity-integrated track")
    velocity_drift_m_s: float = param(0.1, unit="m/s", lo=0.0, hi=10.0, doc="growth of the "
                                      "position tolerance per second since the last accepted "
                                      "position (velocity error)")
    max_rate_rad_s: float = param(35.0, unit="rad/s", lo=0.1, hi=100.0, doc="largest body rate believed (a 2000 °/s gyro's range)")
    max_specific_force_m_s2: float = param(160.0, unit="m/s²", lo=10.0, hi=2000.0, doc="largest IMU specific force believed (a 16 g accelerometer's range)")
    attitude_tolerance_rad: float = param(0.05, unit="rad", lo=1e-4, hi=3.2, doc="attitude allowed off the gyro-integrated track")
    rate_drift_rad_s: float = param(0.1, unit="rad/s", lo=0.0, hi=10.0, doc="growth of the "
                                    "attitude tolerance per second since the last accepted "
                                    "attitude (gyro error)")
    quat_norm_renormalise: float = param(1e-5, unit="", lo=1e-9, hi=0.1, doc="| |q| - 1 | above "
                                         "which a quaternion is renormalised (PX4's float32 "
                                         "quaternions stay below it)")
    quat_norm_reject: float = param(0.01, unit="", lo=1e-6, hi=0.5, doc="| |q| - 1 | above which a quaternion is rejected")
    max_future_s: float = param(0.05, unit="s", lo=0.0, hi=10.0, doc="how far a sample's time may lie after its arrival (TIMESYNC error)")

    def __post_init__(self) -> None:
        if self.quat_norm_renormalise >= self.quat_norm_reject:
            raise ValueError(f"quat_norm_renormalise ({self.quat_norm_renormalise}) must be below "
                             f"quat_norm_reject ({self.quat_norm_reject})")


@dataclass(frozen=True, slots=True)
class GateCounters:
    """Samples rejected, per reason (``renormalised`` counts quaternions accepted after repair)."""

    nonfinite: int = 0
    out_of_order: int = 0
    timestamp: int = 0
    position_bound: int = 0
    velocity_bound: int = 0
    rate_bound: int = 0
    imu_bound: int = 0
    quaternion_norm: int = 0
    velocity_jump: int = 0
    position_jump: int = 0
    attitude_jump: int = 0
    renormalised: int = 0

    @property
    def rejected(self) -> int:
        return sum(getattr(self, f.name) for f in dataclasses.fields(self) if f.name != "renormalised")


REASONS = tuple(f.name for f in dataclasses.fields(GateCounters))


def _finite(*arrays: np.ndarray) -> bool:
    # per element on plain floats: np.all(np.isfinite(a)) costs ~4x more on the 3- and 4-vectors
    # of a sample (this runs on every sample of every stream)
    isf = math.isfinite
    for a in arrays:
        for x in (a.ravel() if isinstance(a, np.ndarray) else np.asarray(a, dtype=float).ravel()).tolist():
            if not isf(x):
                return False
    return True


def _norm(a: np.ndarray) -> float:
    """``np.linalg.norm(a)``, bit for bit, on plain floats (``uamctl.control.rotation.norm``)."""
    return norm(a.tolist() if isinstance(a, np.ndarray) else a)


def _vec3(a: np.ndarray) -> Vec3:
    return (float(a[0]), float(a[1]), float(a[2]))


def _rotate_by_rate(q: QuatWxyz, omega_frd_rad_s: Vec3, dt_s: float) -> QuatWxyz:
    n = math.sqrt(omega_frd_rad_s[0] ** 2 + omega_frd_rad_s[1] ** 2 + omega_frd_rad_s[2] ** 2)
    if n * abs(dt_s) < 1e-12:
        return q
    axis = (omega_frd_rad_s[0] / n, omega_frd_rad_s[1] / n, omega_frd_rad_s[2] / n)
    return quat_multiply(q, quat_from_axis_angle(axis, n * dt_s))


def rotation_angle_rad(a: QuatWxyz, b: QuatWxyz) -> float:
    """Angle of the rotation from ``a`` to ``b`` (both unit), in [0, π]."""
    rx, ry, rz = rotation_vector(quat_normalize(quat_multiply(quat_conjugate(a), b)))
    return math.sqrt(rx * rx + ry * ry + rz * rz)


@dataclass(slots=True)
class _Track:
    time_s: float
    accepted_s: float


@dataclass(slots=True)
class _PositionTrack(_Track):
    position_ned_m: np.ndarray
    velocity_ned_m_s: np.ndarray


@dataclass(slots=True)
class _AttitudeTrack(_Track):
    q_wxyz: QuatWxyz
    rate_frd_rad_s: Vec3


class PlausibilityGate:
    """The checks above; ``position()``/``attitude()`` return the sample to fuse, or None."""

    IMU_HISTORY = 64

    def __init__(self, config: PlausibilityConfig | None = None, *, max_imu_gap_s: float = 0.1) -> None:
        self.config = config or PlausibilityConfig()
        self.max_imu_gap_s = max_imu_gap_s
        self._counts = dict.fromkeys(REASONS, 0)
        self._pos: _PositionTrack | None = None
        self._att: _AttitudeTrack | None = None
        self._last_imu_s = -math.inf
        self._gyro: deque[tuple[float, Vec3]] = deque(maxlen=self.IMU_HISTORY)

    @property
    def counters(self) -> GateCounters:
        return GateCounters(**self._counts)

    def _reject(self, reason: str) -> None:
        self._counts[reason] += 1

    # ------------------------------------------------------------------ IMU
    def imu(self, s: ImuSample) -> ImuSample | None:
        c = self.config
        if not _finite(s.accel_frd_m_s2, s.gyro_frd_rad_s) or not math.isfinite(s.sample_time_s):
            self._reject("nonfinite")
            return None
        if _norm(s.gyro_frd_rad_s) > c.max_rate_rad_s:
            self._reject("rate_bound")
            return None
        if _norm(s.accel_frd_m_s2) > c.max_specific_force_m_s2:
            self._reject("imu_bound")
            return None
        # HIGHRES_IMU stamps mapped through TIMESYNC step back by a few ms when the offset
        # estimate moves (35 in a 20 s SITL flight): still good samples for the fusion, which
        # looks its IMU up by time, but kept out of the gyro history that must be monotonic
        if s.sample_time_s >= self._last_imu_s:
            self._last_imu_s = s.sample_time_s
            self._gyro.append((s.sample_time_s, _vec3(s.gyro_frd_rad_s)))
        return s

    def _gyro_rotation(self, q: QuatWxyz, t0_s: float, t1_s: float) -> QuatWxyz | None:
        """``q`` rotated by the IMU gyro from t0 to t1 (each reading held until the next one),
        or None where the IMU does not cover the interval (a gap above ``max_imu_gap_s``)."""
        gyro = self._gyro
        if not gyro or gyro[0][0] > t0_s + 1e-9 or t1_s - gyro[-1][0] > self.max_imu_gap_s:
            return None
        t = t0_s
        rate: Vec3 | None = None
        for ts, w in gyro:
            if ts <= t0_s + 1e-9:
                rate = w
                continue
            if ts >= t1_s or rate is None:
                break
            if ts - t > self.max_imu_gap_s:
                return None
            q = _rotate_by_rate(q, rate, ts - t)
            t, rate = ts, w
        if rate is None:
            return None
        return _rotate_by_rate(q, rate, t1_s - t)

    def _stamp_ok(self, sample_time_s: float, received_s: float) -> bool:
        """A sample cannot have been taken after it arrived (beyond the clock sync's error)."""
        if sample_time_s > received_s + self.config.max_future_s:
            self._reject("timestamp")
            return False
        return True

    # ------------------------------------------------------------------ position
    def position(self, s: PositionSample) -> PositionSample | None:
        c = self.config
        p, v = s.position_ned_m, s.velocity_ned_m_s
        if not _finite(p, v) or not (math.isfinite(s.sample_time_s) and math.isfinite(s.received_s)):
            self._reject("nonfinite")
            return None
        if float(np.max(np.abs(p))) > c.max_abs_position_m:
            self._reject("position_bound")
            return None
        if _norm(v) > c.max_speed_m_s:
            self._reject("velocity_bound")
            return None
        if not self._stamp_ok(s.sample_time_s, s.received_s):
            return None
        tr = self._pos
        if tr is not None:
            if s.sample_time_s < tr.accepted_s:
                self._reject("out_of_order")
                return None
            # dt < 0: a rejected sample stamped later than this one carried the track past it
            dt = s.sample_time_s - tr.time_s
            if _norm(v - tr.velocity_ned_m_s) > c.velocity_tolerance_m_s + c.max_accel_m_s2 * abs(dt):
                if dt > 0.0:  # the velocity itself is implausible: carry the track on with its own
                    tr.position_ned_m = tr.position_ned_m + tr.velocity_ned_m_s * dt
                    tr.time_s = s.sample_time_s
                self._reject("velocity_jump")
                return None
            predicted = tr.position_ned_m + 0.5 * (tr.velocity_ned_m_s + v) * dt
            tolerance = c.position_tolerance_m + c.velocity_drift_m_s * (s.sample_time_s - tr.accepted_s)
            if _norm(p - predicted) > tolerance:
                if dt > 0.0:
                    tr.position_ned_m, tr.velocity_ned_m_s, tr.time_s = predicted, np.array(v, dtype=float), s.sample_time_s
                self._reject("position_jump")
                return None
        self._pos = _PositionTrack(s.sample_time_s, s.sample_time_s, np.array(p, dtype=float), np.array(v, dtype=float))
        return s

    # ------------------------------------------------------------------ attitude
    def attitude(self, s: AttitudeSample) -> AttitudeSample | None:
        c = self.config
        if (not _finite(s.q_wxyz, s.angular_velocity_frd_rad_s)
                or not (math.isfinite(s.sample_time_s) and math.isfinite(s.received_s))):
            self._reject("nonfinite")
            return None
        rate = _vec3(s.angular_velocity_frd_rad_s)
        if math.sqrt(rate[0] ** 2 + rate[1] ** 2 + rate[2] ** 2) > c.max_rate_rad_s:
            self._reject("rate_bound")
            return None
        norm_error = abs(_norm(s.q_wxyz) - 1.0)
        if norm_error > c.quat_norm_reject:
            self._reject("quaternion_norm")
            return None
        if not self._stamp_ok(s.sample_time_s, s.received_s):
            return None
        renormalise = norm_error > c.quat_norm_renormalise
        q_raw = (float(s.q_wxyz[0]), float(s.q_wxyz[1]), float(s.q_wxyz[2]), float(s.q_wxyz[3]))
        q = quat_normalize(q_raw)
        tr = self._att
        if tr is not None:
            if s.sample_time_s < tr.accepted_s:
                self._reject("out_of_order")
                return None
            dt = s.sample_time_s - tr.time_s
            predicted = self._gyro_rotation(tr.q_wxyz, tr.time_s, s.sample_time_s) if dt > 0.0 else None
            if predicted is None:
                mean = (0.5 * (tr.rate_frd_rad_s[0] + rate[0]), 0.5 * (tr.rate_frd_rad_s[1] + rate[1]),
                        0.5 * (tr.rate_frd_rad_s[2] + rate[2]))
                predicted = _rotate_by_rate(tr.q_wxyz, mean, dt)
            predicted = quat_normalize(predicted)
            tolerance = c.attitude_tolerance_rad + c.rate_drift_rad_s * (s.sample_time_s - tr.accepted_s)
            if rotation_angle_rad(predicted, q) > tolerance:
                if dt > 0.0:
                    tr.q_wxyz, tr.time_s = predicted, s.sample_time_s
                self._reject("attitude_jump")
                return None
        self._att = _AttitudeTrack(s.sample_time_s, s.sample_time_s, q, rate)
        if not renormalise:
            return s
        self._counts["renormalised"] += 1
        return dataclasses.replace(s, q_wxyz=np.array(q))
