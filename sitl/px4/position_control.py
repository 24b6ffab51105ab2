"""PX4 multicopter position/velocity/acceleration control (``mc_pos_control/PositionControl``).

Cascade, NED, per axis NaN = not controlled (PX4's ``addIfNotNan`` semantics):

- position P: ``v_sp = MPC_XY_P/MPC_Z_P·(p_sp − p) + v_ff``, horizontal speed limited with the
  feed-forward kept first (``ControlMath::constrainXY``), vertical to [−up, +down];
- velocity PID: ``a_sp = P·(v_sp − v) + I_state − D·v̇ + a_ff`` (MPC_*_VEL_P/I/D_ACC);
- acceleration → thrust (``_accelerationControl``, decoupled, MPC_ACC_DECOUPLE = 1): body z
  from (−a_x, −a_y, g), tilt limited to MPC_TILTMAX_AIR, ``T_z = a_z·Th/g − Th`` projected on
  the body z, collective ≥ MPC_THR_MIN; then vertical priority with MPC_THR_XY_MARG of the
  MPC_THR_MAX budget kept for horizontal control;
- anti-windup: vertical integration stops at the thrust limits, horizontal uses tracking
  anti-reset windup (gain 2/P, Rundqwist 1990) as PX4 does;
- ``update_hover_thrust`` absorbs a hover-thrust change in the vertical integrator so the
  output stays continuous.

``thrust_to_attitude`` is ``ControlMath::thrustToAttitude`` (body z along −thrust, body x from
the yaw setpoint).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.px4.mathlib import V3, Q, q_from_dcm_columns
from sitl.px4.params import ParamStore

G = 9.80665  # CONSTANTS_ONE_G


@dataclass(frozen=True, slots=True)
class PositionGains:
    pos_p: V3
    vel_p: V3
    vel_i: V3
    vel_d: V3
    thr_min: float
    thr_max: float
    thr_xy_margin: float
    tilt_max_rad: float
    vel_max_xy: float
    vel_max_up: float
    vel_max_down: float

    @staticmethod
    def from_params(params: ParamStore) -> PositionGains:
        f = params.get_float
        return PositionGains(
            pos_p=(f("MPC_XY_P"), f("MPC_XY_P"), f("MPC_Z_P")),
            vel_p=(f("MPC_XY_VEL_P_ACC"), f("MPC_XY_VEL_P_ACC"), f("MPC_Z_VEL_P_ACC")),
            vel_i=(f("MPC_XY_VEL_I_ACC"), f("MPC_XY_VEL_I_ACC"), f("MPC_Z_VEL_I_ACC")),
            vel_d=(f("MPC_XY_VEL_D_ACC"), f("MPC_XY_VEL_D_ACC"), f("MPC_Z_VEL_D_ACC")),
            thr_min=f("MPC_THR_MIN"),
            thr_max=f("MPC_THR_MAX"),
            thr_xy_margin=f("MPC_THR_XY_MARG"),
            tilt_max_rad=math.radians(f("MPC_TILTMAX_AIR")),
            vel_max_xy=f("MPC_XY_VEL_MAX"),
            vel_max_up=f("MPC_Z_VEL_MAX_UP"),
            vel_max_down=f("MPC_Z_VEL_MAX_DN"),
        )


def _constrain_xy(v0: tuple[float, float], v1: tuple[float, float], vmax: float) -> tuple[float, float]:
    """``ControlMath::constrainXY``: |v0 + v1| ≤ vmax, v0 (the position P part) has priority."""
    sx, sy = v0[0] + v1[0], v0[1] + v1[1]
    if math.hypot(sx, sy) <= vmax:
        return sx, sy
    n0 = math.hypot(v0[0], v0[1])
    if n0 >= vmax:
        return v0[0] / n0 * vmax, v0[1] / n0 * vmax
    if math.hypot(v1[0] - v0[0], v1[1] - v0[1]) < 0.001:
        return v0[0] / n0 * vmax, v0[1] / n0 * vmax
    n1 = math.hypot(v1[0], v1[1])
    if n0 < 0.001:
        return v1[0] / n1 * vmax, v1[1] / n1 * vmax
    # vf = v0 + s·u1 with |vf| = vmax, s >= 0
    u1 = (v1[0] / n1, v1[1] / n1)
    m = u1[0] * v0[0] + u1[1] * v0[1]
    c = n0 * n0 - vmax * vmax
    s = -m + math.sqrt(m * m - c)
    return v0[0] + s * u1[0], v0[1] + s * u1[1]


class PositionControl:
    """``update(pos, vel, vel_dot, sp_pos, sp_vel, sp_acc, dt) -> thrust_sp NED`` (normalized)."""

    __slots__ = ("_hover", "_vel_int", "acc_sp", "gains", "thr_sp", "vel_sp", "vel_limit_down", "vel_limit_up", "vel_limit_xy")

    def __init__(self, gains: PositionGains, hover_thrust: float) -> None:
        self.gains = gains
        self._hover = hover_thrust
        self._vel_int = [0.0, 0.0, 0.0]
        self.vel_sp: V3 = (math.nan, math.nan, math.nan)
        self.acc_sp: V3 = (math.nan, math.nan, math.nan)
        self.thr_sp: V3 = (0.0, 0.0, 0.0)
        self.vel_limit_xy = gains.vel_max_xy
        self.vel_limit_up = gains.vel_max_up
        self.vel_limit_down = gains.vel_max_down

    @property
    def hover_thrust(self) -> float:
        return self._hover

    def set_hover_thrust(self, hover: float) -> None:
        self._hover = min(max(hover, 0.05), 0.9)

    def update_hover_thrust(self, hover_new: float) -> None:
        prev = self._hover
        self.set_hover_thrust(hover_new)
        acc_z = self.acc_sp[2] if math.isfinite(self.acc_sp[2]) else 0.0
        self._vel_int[2] += (acc_z - G) * prev / self._hover + G - acc_z

    def set_velocity_limits(self, xy: float, up: float, down: float) -> None:
        g = self.gains
        self.vel_limit_xy = min(xy, g.vel_max_xy) if math.isfinite(xy) else g.vel_max_xy
        self.vel_limit_up = min(up, g.vel_max_up) if math.isfinite(up) else g.vel_max_up
        self.vel_limit_down = min(down, g.vel_max_down) if math.isfinite(down) else g.vel_max_down

    def reset_integral(self) -> None:
        self._vel_int[0] = self._vel_int[1] = self._vel_int[2] = 0.0

    @property
    def integral(self) -> V3:
        return (self._vel_int[0], self._vel_int[1], self._vel_int[2])

    def update(self, pos: V3, vel: V3, vel_dot: V3, sp_pos: V3, sp_vel: V3, sp_acc: V3, dt_s: float) -> V3:
        g = self.gains
        isf = math.isfinite
        # --- position P with velocity feed-forward
        vsp_pos = [(sp_pos[i] - pos[i]) * g.pos_p[i] for i in range(3)]
        vff = list(sp_vel)
        vel_sp = [math.nan, math.nan, math.nan]
        for i in range(3):
            a, b = vsp_pos[i], vff[i]
            if isf(a) and isf(b):
                vel_sp[i] = a + b
            elif isf(a):
                vel_sp[i] = a
            elif isf(b):
                vel_sp[i] = b
        if isf(vel_sp[0]) and isf(vel_sp[1]):
            p0 = (vsp_pos[0] if isf(vsp_pos[0]) else 0.0, vsp_pos[1] if isf(vsp_pos[1]) else 0.0)
            p1 = (vel_sp[0] - p0[0], vel_sp[1] - p0[1])
            vel_sp[0], vel_sp[1] = _constrain_xy(p0, p1, self.vel_limit_xy)
        if isf(vel_sp[2]):
            vel_sp[2] = min(max(vel_sp[2], -self.vel_limit_up), self.vel_limit_down)
        # --- velocity PID
        vi = self._vel_int
        vel_err = [vel_sp[i] - vel[i] for i in range(3)]
        acc_sp = list(sp_acc)
        for i in range(3):
            a_v = vel_err[i] * g.vel_p[i] + vi[i] - vel_dot[i] * g.vel_d[i]
            if isf(a_v):
                acc_sp[i] = a_v + acc_sp[i] if isf(acc_sp[i]) else a_v
        self.acc_sp = (acc_sp[0], acc_sp[1], acc_sp[2])
        thr = self._acceleration_control(acc_sp)
        # vertical anti-windup at the thrust limits
        if (thr[2] >= -g.thr_min and vel_err[2] >= 0.0) or (thr[2] <= -g.thr_max and vel_err[2] <= 0.0):
            vel_err[2] = 0.0
        # vertical priority with a horizontal margin
        xy_norm = math.hypot(thr[0], thr[1])
        thr_max_sq = g.thr_max * g.thr_max
        alloc_xy = min(xy_norm, g.thr_xy_margin)
        thr[2] = max(thr[2], -math.sqrt(max(thr_max_sq - alloc_xy * alloc_xy, 0.0)))
        rem = thr_max_sq - thr[2] * thr[2]
        thr_max_xy = math.sqrt(rem) if rem > 0.0 else 0.0
        if xy_norm > thr_max_xy:
            thr[0] = thr[0] / xy_norm * thr_max_xy
            thr[1] = thr[1] / xy_norm * thr_max_xy
        # horizontal tracking anti-reset windup
        k = G / self._hover
        prod = (thr[0] * k, thr[1] * k)
        axy = (acc_sp[0] if isf(acc_sp[0]) else 0.0, acc_sp[1] if isf(acc_sp[1]) else 0.0)
        lim = prod if axy[0] ** 2 + axy[1] ** 2 > prod[0] ** 2 + prod[1] ** 2 else axy
        arw = 2.0 / g.vel_p[0]
        vel_err[0] -= arw * (axy[0] - lim[0])
        vel_err[1] -= arw * (axy[1] - lim[1])
        for i in range(3):
            e = vel_err[i]
            if isf(e):
                vi[i] += e * g.vel_i[i] * dt_s
        self.vel_sp = (vel_sp[0], vel_sp[1], vel_sp[2])
        self.thr_sp = (thr[0], thr[1], thr[2])
        return self.thr_sp

    def _acceleration_control(self, acc_sp: list[float]) -> list[float]:
        g = self.gains
        ax = acc_sp[0] if math.isfinite(acc_sp[0]) else 0.0
        ay = acc_sp[1] if math.isfinite(acc_sp[1]) else 0.0
        az = acc_sp[2] if math.isfinite(acc_sp[2]) else 0.0
        bz = limit_tilt(_normalize((-ax, -ay, G)), g.tilt_max_rad)
        thrust_ned_z = az * (self._hover / G) - self._hover
        cos_ned_body = bz[2]
        collective = min(thrust_ned_z / cos_ned_body, -g.thr_min)
        return [bz[0] * collective, bz[1] * collective, bz[2] * collective]


def _normalize(v: V3) -> V3:
    n = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    return (v[0] / n, v[1] / n, v[2] / n)


def limit_tilt(body_z: V3, max_angle_rad: float) -> V3:
    """``ControlMath::limitTilt`` against world up (0, 0, 1) in the −z-thrust convention."""
    d = max(-1.0, min(1.0, body_z[2]))
    angle = min(math.acos(d), max_angle_rad)
    rx, ry = body_z[0], body_z[1]
    rn = math.hypot(rx, ry)
    if rn * rn < 1.1920929e-07:
        rx, ry, rn = 1.0, 0.0, 1.0
    s = math.sin(angle)
    return (s * rx / rn, s * ry / rn, math.cos(angle))


def thrust_to_attitude(thr_sp: V3, yaw_sp: float) -> tuple[Q, float]:
    """(q_sp, collective thrust ≥ 0) for a NED thrust vector and yaw (``ControlMath``)."""
    bz = (-thr_sp[0], -thr_sp[1], -thr_sp[2])
    n2 = bz[0] * bz[0] + bz[1] * bz[1] + bz[2] * bz[2]
    if n2 < 1.1920929e-07:
        bz = (0.0, 0.0, 1.0)
    else:
        n = math.sqrt(n2)
        bz = (bz[0] / n, bz[1] / n, bz[2] / n)
    yc = (-math.sin(yaw_sp), math.cos(yaw_sp), 0.0)
    bx = (yc[1] * bz[2] - yc[2] * bz[1], yc[2] * bz[0] - yc[0] * bz[2], yc[0] * bz[1] - yc[1] * bz[0])
    if bz[2] < 0.0:
        bx = (-bx[0], -bx[1], -bx[2])
    if abs(bz[2]) < 1e-6:
        bx = (0.0, 0.0, 1.0)
    bxn = math.sqrt(bx[0] ** 2 + bx[1] ** 2 + bx[2] ** 2)
    bx = (bx[0] / bxn, bx[1] / bxn, bx[2] / bxn)
    by = (bz[1] * bx[2] - bz[2] * bx[1], bz[2] * bx[0] - bz[0] * bx[2], bz[0] * bx[1] - bz[1] * bx[0])
    q = q_from_dcm_columns(bx, by, bz)
    return q, math.sqrt(n2) if n2 >= 1.1920929e-07 else 0.0
