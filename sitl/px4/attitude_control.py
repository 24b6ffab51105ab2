"""PX4 multicopter attitude controller (``mc_att_control/AttitudeControl/AttitudeControl.cpp``).

Quaternion P law with reduced attitude: the tilt (thrust direction) error is corrected first,
yaw is blended in with weight MC_YAW_WEIGHT (and the yaw gain is divided by the weight so the
yaw response keeps its nominal gain). ``ω_sp = 2·sign(qe_w)·imag(qe)∘P + R⁻¹·e_z·yawspeed_ff``,
each axis clamped to MC_ROLLRATE_MAX / MC_PITCHRATE_MAX / MC_YAWRATE_MAX.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.px4.mathlib import (
    V3,
    Q,
    constrain,
    q_canonical,
    q_dcm_z,
    q_from_two_vectors,
    q_inv,
    q_mul,
)
from sitl.px4.params import ParamStore


@dataclass(frozen=True, slots=True)
class AttitudeGains:
    p: V3               # roll, pitch, yaw (yaw already divided by the yaw weight)
    yaw_weight: float
    rate_limit_rad_s: V3

    @staticmethod
    def from_params(params: ParamStore) -> AttitudeGains:
        yaw_w = constrain(params.get_float("MC_YAW_WEIGHT"), 0.0, 1.0)
        yaw_p = params.get_float("MC_YAW_P")
        if yaw_w > 1e-4:
            yaw_p /= yaw_w
        return AttitudeGains(
            p=(params.get_float("MC_ROLL_P"), params.get_float("MC_PITCH_P"), yaw_p),
            yaw_weight=yaw_w,
            rate_limit_rad_s=(
                math.radians(params.get_float("MC_ROLLRATE_MAX")),
                math.radians(params.get_float("MC_PITCHRATE_MAX")),
                math.radians(params.get_float("MC_YAWRATE_MAX")),
            ),
        )


def attitude_control(gains: AttitudeGains, q: Q, q_sp: Q, yawspeed_ff_rad_s: float) -> V3:
    """Body rate setpoint (FRD, rad/s) that drives attitude ``q`` to ``q_sp``."""
    e_z = q_dcm_z(q)
    e_z_d = q_dcm_z(q_sp)
    qd_red = q_from_two_vectors(e_z, e_z_d)
    if abs(qd_red[1]) > 1.0 - 1e-5 or abs(qd_red[2]) > 1.0 - 1e-5:
        # vehicle and thrust fully opposite: full attitude control gives the right combination
        qd_red = q_sp
    else:
        qd_red = q_mul(qd_red, q)
    q_mix = q_canonical(q_mul(q_inv(qd_red), q_sp))
    w = constrain(q_mix[0], -1.0, 1.0)
    z = constrain(q_mix[3], -1.0, 1.0)
    yw = gains.yaw_weight
    qd = q_mul(qd_red, (math.cos(yw * math.acos(w)), 0.0, 0.0, math.sin(yw * math.asin(z))))
    qe = q_canonical(q_mul(q_inv(q), qd))
    p = gains.p
    rx = 2.0 * qe[1] * p[0]
    ry = 2.0 * qe[2] * p[1]
    rz = 2.0 * qe[3] * p[2]
    if math.isfinite(yawspeed_ff_rad_s):
        wz = q_dcm_z(q_inv(q))
        rx += wz[0] * yawspeed_ff_rad_s
        ry += wz[1] * yawspeed_ff_rad_s
        rz += wz[2] * yawspeed_ff_rad_s
    lim = gains.rate_limit_rad_s
    return (constrain(rx, -lim[0], lim[0]), constrain(ry, -lim[1], lim[1]), constrain(rz, -lim[2], lim[2]))
