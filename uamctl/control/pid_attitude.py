"""PX4-like PID attitude law: PX4's quaternion attitude P + rate PID (Messaoui 2023's PID baseline).

Attitude P (``mc_att_control/AttitudeControl/AttitudeControl.cpp``, docs/px4-behaviour.md §11): the
reduced attitude (tilt first) is mixed with the full attitude by ``MC_YAW_WEIGHT``, the error is
``e_q = 2·imag(canonical(q⁻¹ q_d))``, ``ω_sp = K_att ∘ e_q + ω_ff`` with the yaw gain divided by the
yaw weight, clamped to ``MC_*RATE_MAX``. PX4 feeds forward only the yaw rate; here the reference's
full body rate (rotated into the current body) is fed forward, which PX4 would get from a
trajectory with the same derivatives.

Rate PID (``lib/rate_control/rate_control.cpp``, docs/px4-behaviour.md §11): ``e = ω_sp − ω``,
``τ_n = K·(P∘e + I − D∘ω̇) + FF∘ω_sp`` (normalized torque; D on the measured angular acceleration,
a finite difference low-passed at ``IMU_DGYRO_CUTOFF``); ``I += i_factor·K·I_gain·e·dt`` with
``i_factor = max(0, 1 − (e/400°)²)``, clamped to ``MC_*_INT_LIM``, and only the unsaturating sign
integrated while the output is saturated; yaw torque low-passed at ``MC_YAW_TQ_CUTOFF``.

Output: PX4's normalized torque becomes an angular acceleration through the vehicle's authority
``torque_authority_rad_s2`` (rad/s² per unit of normalized torque). Default: PX4's normalized
pseudo-inverse mix on ``vehicle_default.toml``'s rotors (``sitl.px4.control_allocator``) turns a
unit roll/pitch torque into 6.0 N·m and a unit yaw torque into 0.768 N·m; over the inertia of
``AttitudePlant`` that is (242, 242, 18.9) rad/s². Re-derive it for another vehicle. ``torque = J·α`` clamped to the plant's limits.
No gyroscopic or disturbance compensation (PX4 has none): the integrator does that work.
**Error form**: PX4's quaternion error is the law itself, so ``plant.error_form`` must stay
``"quaternion"``; ``"euler"`` (Messaoui 2023's form, which the other attitude laws honour) is
refused with a ConfigError rather than silently ignored.
On a PX4 vehicle, through ``uamctl.control.rate_command`` (``ω_cmd = ω + τ_r·α`` with PX4's own
τ_r), the P part gives ``ω_cmd ≈ ω_sp``: the chain reduces to PX4's own attitude controller,
which is what a PX4 user compares against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from uamctl.config.schema import ConfigError, param
from uamctl.control.attitude_common import AttitudePlant
from uamctl.control.law_status import FlightLawBase
from uamctl.control.rotation import (
    quat_conjugate,
    quat_multiply,
    quat_normalize,
    quat_rotate,
    quat_rotate_inverse,
)
from uamctl.control.types import (
    AngularAccelerationCommand,
    AttitudeReference,
    AttitudeState,
    QuatWxyz,
    Vec3,
)

_DEG = math.pi / 180.0


@dataclass(frozen=True, slots=True, kw_only=True)
class PidAttitudeGains:
    attitude_p: tuple[float, float, float] = param((4.0, 4.0, 2.8), unit="1/s", lo=0.0, hi=12.0, doc="MC_ROLL_P, MC_PITCH_P, MC_YAW_P")
    yaw_weight: float = param(0.4, lo=0.0, hi=1.0, doc="MC_YAW_WEIGHT")
    rate_max_rad_s: tuple[float, float, float] = param((220 * _DEG, 220 * _DEG, 200 * _DEG),
                                                       unit="rad/s", lo=0.0, hi=31.4,
                                                       doc="MC_ROLLRATE_MAX, MC_PITCHRATE_MAX, "
                                                       "MC_YAWRATE_MAX")
    rate_p: tuple[float, float, float] = param((0.15, 0.15, 0.2), lo=0.0, hi=0.6, doc="MC_*RATE_P")
    rate_i: tuple[float, float, float] = param((0.2, 0.2, 0.1), lo=0.0, hi=10.0, doc="MC_*RATE_I")
    rate_d: tuple[float, float, float] = param((0.003, 0.003, 0.0), lo=0.0, hi=0.1, doc="MC_*RATE_D")
    rate_ff: tuple[float, float, float] = param((0.0, 0.0, 0.0), lo=0.0, hi=10.0, doc="MC_*RATE_FF")
    rate_k: tuple[float, float, float] = param((1.0, 1.0, 1.0), lo=0.01, hi=5.0, doc="MC_*RATE_K")
    rate_int_lim: tuple[float, float, float] = param((0.3, 0.3, 0.3), lo=0.0, hi=5.0, doc="MC_RR_INT_LIM, MC_PR_INT_LIM, MC_YR_INT_LIM")
    dgyro_cutoff_hz: float = param(20.0, unit="Hz", lo=0.1, hi=1000.0, doc="IMU_DGYRO_CUTOFF (D-term derivative low-pass)")
    yaw_torque_cutoff_hz: float = param(2.0, unit="Hz", lo=0.0, hi=100.0, doc="MC_YAW_TQ_CUTOFF (0 = off)")
    torque_authority_rad_s2: tuple[float, float, float] = param((242.0, 242.0, 18.9), unit="rad/s²",
                                                                lo=0.01, hi=1e4, doc="angular "
                                                                "acceleration of a unit normalized "
                                                                "torque")
    plant: AttitudePlant = field(default_factory=AttitudePlant)


def _shortest_rotation(a: Vec3, b: Vec3) -> QuatWxyz:
    """PX4 ``Quatf(v1, v2)``: the shortest rotation taking unit vector a to unit vector b."""
    cx = a[1] * b[2] - a[2] * b[1]
    cy = a[2] * b[0] - a[0] * b[2]
    cz = a[0] * b[1] - a[1] * b[0]
    dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
    if dot < 0.0 and cx * cx + cy * cy + cz * cz < 1e-12:
        # 180°: any axis orthogonal to a
        ax = (0.0, -a[2], a[1]) if abs(a[0]) < 0.9 else (-a[2], 0.0, a[0])
        return quat_normalize((0.0, ax[0], ax[1], ax[2]))
    n = math.sqrt(dot * dot + cx * cx + cy * cy + cz * cz)
    return quat_normalize((dot + n, cx, cy, cz))


class PidAttitude(FlightLawBase):
    name = "pid"

    def __init__(self, gains: PidAttitudeGains | None = None) -> None:
        self.gains = gains or PidAttitudeGains()
        g = self.gains
        if g.plant.error_form != "quaternion":
            raise ConfigError(f"attitude.pid.plant.error_form = {g.plant.error_form!r}: PX4's PID attitude law "
                              "works on its own quaternion error (MC_* attitude P, AttitudeControl.cpp); only "
                              "'quaternion' applies to it (Messaoui 2023's Euler errors are for iohtc, ttc, ibssmc, bsc)")
        kp = list(g.attitude_p)
        self._yaw_w = min(max(g.yaw_weight, 0.0), 1.0)
        if self._yaw_w > 1e-4:
            kp[2] /= self._yaw_w
        self._kp = kp
        super().__init__()

    def reset(self) -> None:
        self._int = [0.0, 0.0, 0.0]
        self._prev_w: Vec3 | None = None
        self._wdot = [0.0, 0.0, 0.0]
        self._yaw_tq = 0.0
        super().reset()

    def rate_setpoint(self, state: AttitudeState, reference: AttitudeReference) -> tuple[Vec3, Vec3]:
        """PX4's attitude P: (ω_sp, e_q)."""
        q = quat_normalize(state.q_wxyz)
        qd = quat_normalize(reference.q_wxyz)
        ez = quat_rotate(q, (0.0, 0.0, 1.0))
        ezd = quat_rotate(qd, (0.0, 0.0, 1.0))
        qd_red = _shortest_rotation(ez, ezd)
        if abs(qd_red[1]) > 1.0 - 1e-5 or abs(qd_red[2]) > 1.0 - 1e-5:
            qd_red = qd
        else:
            qd_red = quat_multiply(qd_red, q)
        q_mix = quat_multiply(quat_conjugate(qd_red), qd)
        if q_mix[0] < 0.0:
            q_mix = (-q_mix[0], -q_mix[1], -q_mix[2], -q_mix[3])
        w0 = min(max(q_mix[0], -1.0), 1.0)
        w3 = min(max(q_mix[3], -1.0), 1.0)
        yw = self._yaw_w
        qd = quat_multiply(qd_red, (math.cos(yw * math.acos(w0)), 0.0, 0.0, math.sin(yw * math.asin(w3))))
        qe = quat_multiply(quat_conjugate(q), qd)
        if qe[0] < 0.0:
            qe = (-qe[0], -qe[1], -qe[2], -qe[3])
        eq = (2.0 * qe[1], 2.0 * qe[2], 2.0 * qe[3])
        # Reference body rate, seen from the current body.
        q_rel = quat_multiply(quat_conjugate(qd), q)
        wff = quat_rotate_inverse(q_rel, reference.angular_velocity_frd_rad_s)
        lim = self.gains.rate_max_rad_s
        kp = self._kp
        sp = [min(max(eq[i] * kp[i] + wff[i], -lim[i]), lim[i]) for i in range(3)]
        return (sp[0], sp[1], sp[2]), eq

    def update(
        self, state: AttitudeState, reference: AttitudeReference, dt_s: float
    ) -> AngularAccelerationCommand:
        g = self.gains
        sp, eq = self.rate_setpoint(state, reference)
        w = state.angular_velocity_frd_rad_s
        if self._prev_w is not None and dt_s > 0.0:
            a = dt_s / (dt_s + 1.0 / (2.0 * math.pi * g.dgyro_cutoff_hz))
            for i in range(3):
                raw = (w[i] - self._prev_w[i]) / dt_s
                if math.isfinite(raw):
                    self._wdot[i] += a * (raw - self._wdot[i])
        self._prev_w = w
        e = [sp[i] - w[i] for i in range(3)]
        it = self._int
        tn = [
            g.rate_k[i] * (g.rate_p[i] * e[i] + it[i] - g.rate_d[i] * self._wdot[i]) + g.rate_ff[i] * sp[i]
            for i in range(3)
        ]
        if g.yaw_torque_cutoff_hz > 0.0 and dt_s > 0.0:
            a = dt_s / (dt_s + 1.0 / (2.0 * math.pi * g.yaw_torque_cutoff_hz))
            if math.isfinite(tn[2]):
                self._yaw_tq += a * (tn[2] - self._yaw_tq)
            tn[2] = self._yaw_tq
        j = g.plant.inertia_kg_m2
        mt = g.plant.max_torque_nm
        alpha = [0.0, 0.0, 0.0]
        torque = [0.0, 0.0, 0.0]
        sat = [False, False, False]
        for i in range(3):
            t = j[i] * g.torque_authority_rad_s2[i] * tn[i]
            if t > mt[i]:
                t, sat[i] = mt[i], True
            elif t < -mt[i]:
                t, sat[i] = -mt[i], True
            elif t != t:
                t, sat[i] = 0.0, True
            torque[i] = t
            alpha[i] = t / j[i]
        # Integrator after the output (PX4 updateIntegral): unsaturating sign only when saturated.
        if dt_s > 0.0:
            for i in range(3):
                ei = e[i]
                if sat[i] and ei * torque[i] > 0.0:
                    continue
                r = ei / (400.0 * _DEG)
                f = max(0.0, 1.0 - r * r)  # r*r, not r**2: float ** raises on overflow
                n = it[i] + f * g.rate_k[i] * g.rate_i[i] * ei * dt_s
                if math.isfinite(n):
                    lim = g.rate_int_lim[i]
                    it[i] = min(max(n, -lim), lim)
        sat3 = (sat[0], sat[1], sat[2])
        self._record(
            error=(-eq[0], -eq[1], -eq[2]),  # measured − desired, PX4's 2·imag(q_e) metric
            error_rate=(-e[0], -e[1], -e[2]),
            integral=(it[0], it[1], it[2]),
            output=(alpha[0], alpha[1], alpha[2]),
            saturated=sat3,
        )
        return AngularAccelerationCommand((alpha[0], alpha[1], alpha[2]), (torque[0], torque[1], torque[2]), sat3)
