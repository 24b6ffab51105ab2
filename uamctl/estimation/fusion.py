"""Fusion of PX4's estimator output with its faster attitude and IMU streams, at the control rate.

Inputs (``uamctl.link.telemetry``), each stamped in the companion's clock from the Pixhawk's
sample time (TIMESYNC):

* LOCAL_POSITION_NED / ODOMETRY (~30-50 Hz): EKF2 position and velocity, NED;
* ATTITUDE_QUATERNION (50-100 Hz): EKF2 attitude and body rates;
* HIGHRES_IMU (50-100 Hz): specific force and gyro, body FRD.

Translational state: a linear Kalman filter (filterpy) per axis-triple with state
``[p_ned, v_ned]``. The filter lives at the time of its newest position sample (the estimator's
past); a new sample is fused at its own sample time after predicting up to it. The output at
``now`` is a pure forward prediction from the filter time to ``now`` (latency compensation), so a
stale sample never masquerades as current. Attitude: the newest quaternion rotated forward by the
body rate over its age. Every output carries the age of each input and a validity flag
(age < the configured maximum and the input seen at least once).

**What the laws see of the IMU** (the hover chatter, issue 9). The body rate given to the laws is,
by default, the estimator's (``rate_source = "attitude"``: ATTITUDE/ATTITUDE_QUATERNION's body
rate, PX4's filtered ``vehicle_angular_velocity``) — the very rate PX4's rate controller compares
the companion's setpoint with. The rate command is ``ω + τ_r·α`` (``uamctl.control.rate_command``),
so a raw gyro sample (HIGHRES_IMU: unfiltered, σ 0.07–0.14 rad/s in PX4 SIH's noise model) put
its noise straight into the rate error PX4 acts on. The prediction runs at constant velocity by
default (``use_imu = false``): PX4's EKF2 velocity already fuses the IMU; integrating the raw
HIGHRES_IMU specific force (σ up to 1.7 m/s² in SIH) over the ≤ 10 ms between samples again added
white velocity noise that the position law's near-zero velocity gain turned into attitude
reference noise. Measured in the lockstep SITL (hover at 2 m, seeds 0–2, the laws' old near-zero
gains): rate-command sign changes 40/38 per s → 9/11 per s (roll/pitch) with both defaults, at
about the same command std (the remaining
amplitude is the laws' near-zero behaviour, see ``gftsmc`` and ``iohtc``). The acceleration output
(for the hover-thrust estimator) is the IMU's whenever it is valid, with either setting.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from uamctl.config.schema import param
from uamctl.constants import G0_M_S2
from uamctl.control.rotation import norm, quat_from_axis_angle, quat_multiply, quat_to_matrix
from uamctl.estimation.plausibility import GateCounters, PlausibilityConfig, PlausibilityGate
from uamctl.link.telemetry import AttitudeSample, ImuSample, PositionSample

Vec = np.ndarray


@dataclass(frozen=True, slots=True, kw_only=True)
class FusionConfig:
    position_noise_m: float = param(0.02, unit="m", lo=1e-4, hi=10.0, doc="1-sigma noise of the estimator's position as a measurement")
    velocity_noise_m_s: float = param(0.05, unit="m/s", lo=1e-4, hi=10.0, doc="1-sigma noise of the estimator's velocity")
    accel_noise_m_s2: float = param(1.5, unit="m/s²", lo=1e-3, hi=50.0, doc="1-sigma white acceleration error (IMU noise + unmodelled)")
    max_position_age_s: float = param(0.3, unit="s", lo=0.01, hi=5.0, doc="position older than this is invalid")
    max_attitude_age_s: float = param(0.25, unit="s", lo=0.005, hi=5.0, doc="attitude older than this is invalid")
    max_imu_age_s: float = param(0.1, unit="s", lo=0.005, hi=5.0, doc="IMU older than this is not used for prediction")
    max_prediction_s: float = param(0.25, unit="s", lo=0.0, hi=2.0, doc="never predict further ahead than this")
    use_imu: bool = param(False, doc="drive the position/velocity prediction with HIGHRES_IMU acceleration (else constant "
                          "velocity; the acceleration output uses the IMU either way)")
    rate_source: str = param("attitude", choices=("attitude", "imu"),
                             doc="body rate given to the laws: attitude = the estimator's (ATTITUDE, what PX4's rate "
                                 "loop regulates); imu = the raw HIGHRES_IMU gyro")
    gates: PlausibilityConfig = param(PlausibilityConfig(), doc="plausibility gates every sample passes before it is fused")


@dataclass(frozen=True, slots=True)
class FusedState:
    time_s: float
    position_ned_m: Vec
    velocity_ned_m_s: Vec
    acceleration_ned_m_s2: Vec
    q_wxyz: Vec
    angular_velocity_frd_rad_s: Vec
    position_age_s: float
    attitude_age_s: float
    imu_age_s: float
    position_valid: bool
    attitude_valid: bool
    imu_valid: bool

    @property
    def valid(self) -> bool:
        return self.position_valid and self.attitude_valid


def quat_integrate(q: Vec, omega_frd_rad_s: Vec, dt_s: float) -> Vec:
    """q ⊗ exp(ω·dt/2): rotate by a constant body rate for dt."""
    w = np.asarray(omega_frd_rad_s, dtype=float).tolist()
    rate = norm(w)
    angle = rate * dt_s
    if angle < 1e-12:
        return q
    w0, w1, w2 = w
    out = quat_multiply(tuple(np.asarray(q, dtype=float).tolist()), quat_from_axis_angle((w0 / rate, w1 / rate, w2 / rate), angle))  # type: ignore[arg-type]
    n = norm(out)
    return np.array((out[0] / n, out[1] / n, out[2] / n, out[3] / n))


_G_NED = np.array([0.0, 0.0, G0_M_S2])


class StateFusion:
    def __init__(self, config: FusionConfig | None = None) -> None:
        self.config = config or FusionConfig()
        self._kf = self._new_filter()
        self._filter_time_s = math.nan
        self._last_position: PositionSample | None = None
        self._last_attitude: AttitudeSample | None = None
        self._last_imu: ImuSample | None = None
        self._imu_accel: deque[tuple[float, Vec]] = deque(maxlen=64)  # (t, accel_ned incl. gravity)
        self.gate = PlausibilityGate(self.config.gates, max_imu_gap_s=self.config.max_imu_age_s)
        # the prediction's F, B, Q: only their dt-dependent diagonals change (_transition)
        self._f, self._b, self._q = np.eye(6), np.zeros((6, 3)), np.zeros((6, 6))

    @property
    def gate_counters(self) -> GateCounters:
        """Samples the plausibility gates rejected, per reason."""
        return self.gate.counters

    def _new_filter(self) -> KalmanFilter:
        kf = KalmanFilter(dim_x=6, dim_z=6, dim_u=3)
        kf.H = np.eye(6)
        c = self.config
        kf.R = np.diag([c.position_noise_m**2] * 3 + [c.velocity_noise_m_s**2] * 3)
        kf.P = np.eye(6) * 10.0
        return kf

    def reset(self) -> None:
        self.__init__(self.config)  # type: ignore[misc]

    # ---- inputs -----------------------------------------------------------------------------
    def add(self, sample: object) -> None:
        if isinstance(sample, PositionSample):
            self.add_position(sample)
        elif isinstance(sample, AttitudeSample):
            self.add_attitude(sample)
        elif isinstance(sample, ImuSample):
            self.add_imu(sample)

    def add_imu(self, sample: ImuSample) -> None:
        s = self.gate.imu(sample)
        if s is None:
            return
        self._last_imu = s
        if self._last_attitude is not None:
            acc = np.array(quat_to_matrix(tuple(self._last_attitude.q_wxyz))) @ s.accel_frd_m_s2 + _G_NED  # type: ignore[arg-type]
            self._imu_accel.append((s.sample_time_s, acc))

    def add_attitude(self, sample: AttitudeSample) -> None:
        s = self.gate.attitude(sample)
        if s is not None:
            self._last_attitude = s

    def add_position(self, sample: PositionSample) -> None:
        s = self.gate.position(sample)
        if s is None:
            return
        z = np.concatenate([s.position_ned_m, s.velocity_ned_m_s])
        if math.isnan(self._filter_time_s):
            self._kf.x = z.copy()
            self._kf.P = np.diag(np.diag(self._kf.R))
            self._filter_time_s = s.sample_time_s
        else:
            self._predict_filter_to(s.sample_time_s)
            self._update_filter(z)
        self._last_position = s

    def _update_filter(self, z: Vec) -> None:
        """filterpy's ``KalmanFilter.update(z)``: the same products in the same order (bit for
        bit), without what this filter never reads and filterpy makes on every update — the deep
        copy of ``z``, the ``x_post``/``P_post`` copies, ``reshape_z``'s ``atleast_2d``. A shape
        this path was not written for goes through filterpy's own update."""
        kf = self._kf
        x = kf.x
        if x.ndim != 1 or z.shape != x.shape:
            kf.update(z)
            return
        kf._log_likelihood = kf._likelihood = kf._mahalanobis = None
        h, r, p = kf.H, kf.R, kf.P
        y = z - np.dot(h, x)
        pht = np.dot(p, h.T)
        s_mat = np.dot(h, pht) + r
        si = kf.inv(s_mat)
        k = np.dot(pht, si)
        i_kh = kf._I - np.dot(k, h)
        kf.y, kf.S, kf.SI, kf.K = y, s_mat, si, k
        kf.x = x + np.dot(k, y)
        kf.P = np.dot(np.dot(i_kh, p), i_kh.T) + np.dot(np.dot(k, r), k.T)

    def _accel_at(self, t_s: float, for_prediction: bool = True) -> Vec:
        if (for_prediction and not self.config.use_imu) or not self._imu_accel:
            return np.zeros(3)
        # newest IMU sample not after t (IMU is zero-order held between samples)
        best = None
        for ts, a in reversed(self._imu_accel):
            if ts <= t_s + 1e-9:
                best = (ts, a)
                break
        if best is None or t_s - best[0] > self.config.max_imu_age_s:
            return np.zeros(3)
        return best[1]

    def _transition(self, dt: float) -> tuple[Vec, Vec, Vec]:
        """F, B, Q of the constant-acceleration model over ``dt``: the diagonals of preallocated
        matrices rewritten (filterpy's predict reads them and keeps none), each entry the same
        float expression the ``np.eye(3) * ...`` blocks gave."""
        f, b, q = self._f, self._b, self._q
        q_acc = self.config.accel_noise_m_s2**2
        pp, pv, vv = q_acc * dt**4 / 4, q_acc * dt**3 / 2, q_acc * dt**2
        half = 0.5 * dt * dt
        for i in range(3):
            f[i, 3 + i] = dt
            b[i, i] = half
            b[3 + i, i] = dt
            q[i, i] = pp
            q[i, 3 + i] = q[3 + i, i] = pv
            q[3 + i, 3 + i] = vv
        return f, b, q

    def _predict_filter_to(self, t_s: float) -> None:
        dt = t_s - self._filter_time_s
        if dt <= 0:
            return
        f, b, q = self._transition(dt)
        self._kf.predict(u=self._accel_at(self._filter_time_s), B=b, F=f, Q=q)
        self._filter_time_s = t_s

    # ---- output -----------------------------------------------------------------------------
    def state(self, now_s: float) -> FusedState:
        c = self.config
        pos_age = now_s - self._last_position.sample_time_s if self._last_position else math.inf
        att_age = now_s - self._last_attitude.sample_time_s if self._last_attitude else math.inf
        imu_age = now_s - self._last_imu.sample_time_s if self._last_imu else math.inf
        imu_valid = imu_age <= c.max_imu_age_s
        if math.isnan(self._filter_time_s):
            p = v = np.zeros(3)
            a = np.zeros(3)
        else:
            dt = min(max(now_s - self._filter_time_s, 0.0), c.max_prediction_s)
            a = self._accel_at(now_s, for_prediction=False) if imu_valid else np.zeros(3)
            ap = a if c.use_imu else np.zeros(3)
            # per element on plain floats, each the same float expression as the array one
            x0, x1, x2, x3, x4, x5 = self._kf.x.reshape(6).tolist()
            a0, a1, a2 = ap.tolist()
            p = np.array((x0 + x3 * dt + 0.5 * a0 * dt * dt, x1 + x4 * dt + 0.5 * a1 * dt * dt,
                          x2 + x5 * dt + 0.5 * a2 * dt * dt))
            v = np.array((x3 + a0 * dt, x4 + a1 * dt, x5 + a2 * dt))
        if self._last_attitude is not None:
            att = self._last_attitude
            use_gyro = c.rate_source == "imu" and imu_valid and self._last_imu is not None
            omega = self._last_imu.gyro_frd_rad_s if use_gyro and self._last_imu else att.angular_velocity_frd_rad_s
            q = quat_integrate(att.q_wxyz, omega, min(max(att_age, 0.0), c.max_prediction_s))
        else:
            q = np.array([1.0, 0.0, 0.0, 0.0])
            omega = np.zeros(3)
        return FusedState(
            now_s, p, v, a, q, np.asarray(omega, dtype=float), pos_age, att_age, imu_age,
            pos_age <= c.max_position_age_s, att_age <= c.max_attitude_age_s, imu_valid)
