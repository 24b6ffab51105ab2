"""PX4 flight tasks and navigator behaviour: the trajectory setpoint each nav_state flies.

One task per mode, each a small object with ``activate(ctx)`` and ``update(ctx, dt) -> Setpoint``
(NED, NaN = not controlled, as ``trajectory_setpoint``), mirroring ``mc_pos_control/FlightTasks``
and the navigator:

- Hold (AUTO_LOITER): hold the stopping point (current position plus braking distance at
  MPC_ACC_HOR_MAX / MPC_ACC_UP/DOWN_MAX) or the point handed over (takeoff target).
- Takeoff: climb to the NAV_TAKEOFF altitude (param7, AMSL) or home + MIS_TAKEOFF_ALT at
  MPC_TKO_SPEED above the take-off point; done within NAV_MC_ALT_RAD → Hold at that point.
- Land: hold x/y, descend at MPC_Z_V_AUTO_DN above MPC_LAND_ALT1, MPC_LAND_SPEED below
  MPC_LAND_ALT2, linear in between (height from the range finder, else above home).
- Return: climb to max(RTL_RETURN_ALT, current) above home, fly home at MPC_XY_CRUISE, descend
  to RTL_DESCEND_ALT, wait RTL_LAND_DELAY (−1: forever), land.
- Descend: level, MPC_LAND_SPEED down (velocity if the vertical velocity is valid, else a
  slightly-below-hover thrust through an acceleration setpoint).
- Position / Altitude (sticks): velocity (Position) or tilt (Altitude) from the sticks with
  MPC_HOLD_DZ deadzone; centred sticks brake with a zero velocity setpoint and lock the position
  once slower than 0.3 m/s; climb from throttle about 0.5; yaw rate MPC_MAN_Y_MAX.

Simplified against PX4 (documented): Hold and Return follow an acceleration-limited path
(``TrajectorySmoother``) instead of PX4's jerk-limited one (MPC_JERK_AUTO is not modelled);
Takeoff and Land command the climb/descent speed directly. RTL always climbs to RTL_RETURN_ALT
(no RTL_CONE_ANG cone).
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import IntEnum

from sitl.px4.interface import ManualControl
from sitl.px4.mathlib import NAN3, V3
from sitl.px4.params import ParamStore
from uamctl.mavlink.px4_modes import NavState

G = 9.80665
NAN = math.nan


@dataclass(slots=True)
class Setpoint:
    position: V3 = NAN3
    velocity: V3 = NAN3
    acceleration: V3 = NAN3
    yaw: float = NAN
    yawspeed: float = NAN
    speed_xy: float = NAN     # velocity limits for this task (NaN = MPC defaults)
    speed_up: float = NAN
    speed_down: float = NAN


@dataclass(slots=True)
class TaskContext:
    """What a task reads about the vehicle (NED, m, rad)."""

    position: V3
    velocity: V3
    yaw: float
    height_above_home_m: float
    dist_bottom_m: float
    home: V3 | None
    home_alt_amsl_m: float
    ref_alt_m: float
    v_z_valid: bool
    manual: ManualControl | None
    takeoff_alt_amsl_m: float


class TaskEvent(IntEnum):
    NONE = 0
    TAKEOFF_DONE = 1


class FlightTask(ABC):
    """One mode's setpoint generator; ``event`` reports a completion (takeoff done) to the glue."""

    def __init__(self, params: ParamStore) -> None:
        self.p = params
        self.event = TaskEvent.NONE

    @abstractmethod
    def activate(self, ctx: TaskContext, hold_point: V3 | None = None) -> None: ...

    @abstractmethod
    def update(self, ctx: TaskContext, dt_s: float) -> Setpoint: ...


def _stopping_point(ctx: TaskContext, p: ParamStore) -> V3:
    x, y, z = ctx.position
    vx, vy, vz = ctx.velocity
    if not (math.isfinite(vx) and math.isfinite(vy)):
        vx = vy = 0.0
    if not math.isfinite(vz):
        vz = 0.0
    a_xy = p.get_float("MPC_ACC_HOR_MAX")
    a_z = p.get_float("MPC_ACC_DOWN_MAX") if vz > 0 else p.get_float("MPC_ACC_UP_MAX")
    v = math.hypot(vx, vy)
    k = v / (2.0 * a_xy)
    return (x + vx * k, y + vy * k, z + vz * abs(vz) / (2.0 * a_z))


def _auto_speeds(p: ParamStore, sp: Setpoint) -> Setpoint:
    sp.speed_xy = p.get_float("MPC_XY_CRUISE")
    sp.speed_up = p.get_float("MPC_Z_V_AUTO_UP")
    sp.speed_down = p.get_float("MPC_Z_V_AUTO_DN")
    return sp


class TrajectorySmoother:
    """Acceleration-limited path to a target point (stand-in for PX4's jerk-limited generator).

    The trajectory point moves toward the target with the time-optimal braking speed
    ``min(v_max, sqrt(2·a·d))``, its velocity changing by at most ``a·dt`` per step
    (MPC_ACC_HOR_MAX horizontally, MPC_ACC_UP_MAX / MPC_ACC_DOWN_MAX vertically); it starts at
    the vehicle's position and velocity so a mode switch in motion brakes smoothly. Output:
    position and velocity feed-forward for the position controller.
    """

    __slots__ = ("_a_down", "_a_up", "_a_xy", "_v_dn", "_v_up", "_v_xy", "_ver", "p", "pos", "vel")

    def __init__(self, params: ParamStore, ctx: TaskContext) -> None:
        self.p = params
        self.pos = [c if math.isfinite(c) else 0.0 for c in ctx.position]
        self.vel = [c if math.isfinite(c) else 0.0 for c in ctx.velocity]
        self._ver = -1

    def _reload(self) -> None:
        p = self.p
        self._ver = p.version
        self._v_xy = p.get_float("MPC_XY_CRUISE")
        self._v_up = p.get_float("MPC_Z_V_AUTO_UP")
        self._v_dn = p.get_float("MPC_Z_V_AUTO_DN")
        self._a_xy = p.get_float("MPC_ACC_HOR_MAX")
        self._a_up = p.get_float("MPC_ACC_UP_MAX")
        self._a_down = p.get_float("MPC_ACC_DOWN_MAX")

    def update(self, target: V3, dt_s: float, sp: Setpoint) -> Setpoint:
        if self.p.version != self._ver:
            self._reload()
        pos, vel = self.pos, self.vel
        v_xy = sp.speed_xy if math.isfinite(sp.speed_xy) else self._v_xy
        a_xy = self._a_xy
        ex, ey = target[0] - pos[0], target[1] - pos[1]
        d = math.hypot(ex, ey)
        if d > 1e-6:
            speed = min(v_xy, math.sqrt(2.0 * a_xy * d))
            vdx, vdy = ex / d * speed, ey / d * speed
        else:
            vdx = vdy = 0.0
        dvx, dvy = vdx - vel[0], vdy - vel[1]
        dv = math.hypot(dvx, dvy)
        lim = a_xy * dt_s
        if dv > lim:
            dvx, dvy = dvx / dv * lim, dvy / dv * lim
        vel[0] += dvx
        vel[1] += dvy
        ez = target[2] - pos[2]
        if ez > 0.0:   # down
            v_max = sp.speed_down if math.isfinite(sp.speed_down) else self._v_dn
            a_z = self._a_down
        else:
            v_max = sp.speed_up if math.isfinite(sp.speed_up) else self._v_up
            a_z = self._a_up
        vdz = math.copysign(min(v_max, math.sqrt(2.0 * a_z * abs(ez))), ez)
        dvz = vdz - vel[2]
        lim_z = a_z * dt_s
        vel[2] += -lim_z if dvz < -lim_z else lim_z if dvz > lim_z else dvz
        for i in range(3):
            pos[i] += vel[i] * dt_s
        if d < 1e-3 and abs(ez) < 1e-3 and abs(vel[0]) + abs(vel[1]) + abs(vel[2]) < 1e-2:
            pos[0], pos[1], pos[2] = target
            vel[0] = vel[1] = vel[2] = 0.0
        sp.position = (pos[0], pos[1], pos[2])
        sp.velocity = (vel[0], vel[1], vel[2])
        return sp


class HoldTask(FlightTask):
    def activate(self, ctx: TaskContext, hold_point: V3 | None = None) -> None:
        self.point = hold_point if hold_point is not None else _stopping_point(ctx, self.p)
        self.yaw = ctx.yaw
        self.traj = TrajectorySmoother(self.p, ctx)

    def reposition(self, target: tuple[float, float, float, float]) -> None:
        n, e, d, yaw = target
        self.point = (n, e, d)
        if math.isfinite(yaw):
            self.yaw = yaw

    def update(self, ctx: TaskContext, dt_s: float) -> Setpoint:
        return self.traj.update(self.point, dt_s, _auto_speeds(self.p, Setpoint(yaw=self.yaw)))


class TakeoffTask(FlightTask):
    def activate(self, ctx: TaskContext, hold_point: V3 | None = None) -> None:
        self.event = TaskEvent.NONE
        x, y, z = ctx.position
        if math.isfinite(ctx.takeoff_alt_amsl_m):
            z_t = ctx.ref_alt_m - ctx.takeoff_alt_amsl_m
        else:
            home_z = ctx.home[2] if ctx.home is not None else z
            z_t = home_z - self.p.get_float("MIS_TAKEOFF_ALT")
        self.target = (x, y, min(z_t, z))
        self.yaw = ctx.yaw

    def update(self, ctx: TaskContext, dt_s: float) -> Setpoint:
        sp = _auto_speeds(self.p, Setpoint(position=self.target, yaw=self.yaw))
        sp.speed_up = self.p.get_float("MPC_TKO_SPEED")
        if abs(ctx.position[2] - self.target[2]) < self.p.get_float("NAV_MC_ALT_RAD"):
            self.event = TaskEvent.TAKEOFF_DONE
        return sp


def land_speed(p: ParamStore, height_m: float) -> float:
    """PX4's landing descent speed as a function of the height above ground."""
    v_fast = p.get_float("MPC_Z_V_AUTO_DN")
    v_land = p.get_float("MPC_LAND_SPEED")
    alt1 = p.get_float("MPC_LAND_ALT1")
    alt2 = p.get_float("MPC_LAND_ALT2")
    if not math.isfinite(height_m):
        return v_land
    if height_m >= alt1:
        return v_fast
    if height_m <= alt2 or alt1 <= alt2:
        return v_land
    return v_land + (v_fast - v_land) * (height_m - alt2) / (alt1 - alt2)


def _height(ctx: TaskContext) -> float:
    if math.isfinite(ctx.dist_bottom_m) and ctx.dist_bottom_m >= 0.0:
        return ctx.dist_bottom_m
    return ctx.height_above_home_m


class LandTask(FlightTask):
    def activate(self, ctx: TaskContext, hold_point: V3 | None = None) -> None:
        self.xy = (hold_point[0], hold_point[1]) if hold_point is not None else _stopping_point(ctx, self.p)[:2]
        self.yaw = ctx.yaw

    def update(self, ctx: TaskContext, dt_s: float) -> Setpoint:
        sp = _auto_speeds(self.p, Setpoint(position=(self.xy[0], self.xy[1], NAN), yaw=self.yaw))
        v = land_speed(self.p, _height(ctx))
        sp.velocity = (NAN, NAN, v)
        sp.speed_down = max(v, sp.speed_down)
        return sp


class RtlPhase(IntEnum):
    CLIMB = 0
    RETURN = 1
    DESCEND = 2
    LOITER = 3
    LAND = 4


class RtlTask(FlightTask):
    def activate(self, ctx: TaskContext, hold_point: V3 | None = None) -> None:
        self.home = ctx.home if ctx.home is not None else ctx.position
        x, y, z = ctx.position
        self.z_return = min(self.home[2] - self.p.get_float("RTL_RETURN_ALT"), z)
        self.phase = RtlPhase.CLIMB
        self.xy = (x, y)
        self.yaw = ctx.yaw
        self.loiter_since = 0.0
        self.t = 0.0
        self._land = LandTask(self.p)
        self.traj = TrajectorySmoother(self.p, ctx)

    def _go(self, target: V3, dt_s: float) -> Setpoint:
        return self.traj.update(target, dt_s, _auto_speeds(self.p, Setpoint(yaw=self.yaw)))

    def update(self, ctx: TaskContext, dt_s: float) -> Setpoint:
        self.t += dt_s
        p = self.p
        alt_rad = p.get_float("NAV_MC_ALT_RAD")
        x, y, z = ctx.position
        hx, hy, hz = self.home
        if self.phase == RtlPhase.CLIMB:
            if abs(z - self.z_return) < alt_rad:
                self.phase = RtlPhase.RETURN
            return self._go((self.xy[0], self.xy[1], self.z_return), dt_s)
        if self.phase == RtlPhase.RETURN:
            if math.hypot(x - hx, y - hy) < 1.0:
                self.phase = RtlPhase.DESCEND
            return self._go((hx, hy, self.z_return), dt_s)
        z_desc = max(hz - p.get_float("RTL_DESCEND_ALT"), self.z_return)
        if self.phase == RtlPhase.DESCEND:
            if abs(z - z_desc) < alt_rad:
                self.phase = RtlPhase.LOITER
                self.loiter_since = self.t
            return self._go((hx, hy, z_desc), dt_s)
        if self.phase == RtlPhase.LOITER:
            delay = p.get_float("RTL_LAND_DELAY")
            if delay >= 0.0 and self.t - self.loiter_since >= delay:
                self.phase = RtlPhase.LAND
                self._land.activate(ctx, (hx, hy, z_desc))
            return self._go((hx, hy, z_desc), dt_s)
        return self._land.update(ctx, dt_s)

    @property
    def landing(self) -> bool:
        return self.phase == RtlPhase.LAND


class DescendTask(FlightTask):
    def activate(self, ctx: TaskContext, hold_point: V3 | None = None) -> None:
        self.yaw = ctx.yaw

    def update(self, ctx: TaskContext, dt_s: float) -> Setpoint:
        if ctx.v_z_valid:
            return Setpoint(velocity=(NAN, NAN, self.p.get_float("MPC_LAND_SPEED")), acceleration=(0.0, 0.0, NAN),
                            yaw=NAN, yawspeed=0.0)
        # no vertical velocity: thrust 10 % below hover
        return Setpoint(acceleration=(0.0, 0.0, 0.1 * G), yaw=NAN, yawspeed=0.0)


_LOCK_SPEED_M_S = 0.3


def _deadzone(v: float, dz: float) -> float:
    if abs(v) <= dz:
        return 0.0
    return math.copysign((abs(v) - dz) / (1.0 - dz), v)


class ManualPositionTask(FlightTask):
    """Position (velocity from sticks, hold when centred) and, with ``altitude_only``, Altitude."""

    def __init__(self, params: ParamStore, altitude_only: bool) -> None:
        super().__init__(params)
        self.altitude_only = altitude_only

    def activate(self, ctx: TaskContext, hold_point: V3 | None = None) -> None:
        self.hold_xy: tuple[float, float] | None = ctx.position[:2]
        self.hold_z: float | None = ctx.position[2]
        self.yaw = ctx.yaw

    def update(self, ctx: TaskContext, dt_s: float) -> Setpoint:
        p = self.p
        m = ctx.manual
        dz = p.get_float("MPC_HOLD_DZ")
        roll = _deadzone(m.roll, dz) if m else 0.0
        pitch = _deadzone(m.pitch, dz) if m else 0.0
        yaw_in = _deadzone(m.yaw, dz) if m else 0.0
        climb = _deadzone(2.0 * (m.throttle - 0.5), dz) if m else 0.0
        yawspeed = yaw_in * math.radians(p.get_float("MPC_MAN_Y_MAX"))
        self.yaw += yawspeed * dt_s
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        pos = [NAN, NAN, NAN]
        vel = [NAN, NAN, NAN]
        acc = [NAN, NAN, NAN]
        if self.altitude_only:
            tilt = math.tan(math.radians(p.get_float("MPC_MAN_TILT_MAX")))
            acc[0] = G * tilt * (c * pitch - s * roll)
            acc[1] = G * tilt * (s * pitch + c * roll)
        elif roll == 0.0 and pitch == 0.0:
            # brake with a zero velocity setpoint, lock the position once slow (PX4's position lock)
            if self.hold_xy is None and math.hypot(ctx.velocity[0], ctx.velocity[1]) < _LOCK_SPEED_M_S:
                self.hold_xy = ctx.position[:2]
            if self.hold_xy is None:
                vel[0] = vel[1] = 0.0
            else:
                pos[0], pos[1] = self.hold_xy
        else:
            self.hold_xy = None
            vmax = p.get_float("MPC_VEL_MANUAL")
            vel[0] = vmax * (c * pitch - s * roll)
            vel[1] = vmax * (s * pitch + c * roll)
        if climb == 0.0:
            if self.hold_z is None and abs(ctx.velocity[2]) < _LOCK_SPEED_M_S:
                self.hold_z = ctx.position[2]
            if self.hold_z is None:
                vel[2] = 0.0
            else:
                pos[2] = self.hold_z
        else:
            self.hold_z = None
            vel[2] = -climb * (p.get_float("MPC_Z_VEL_MAX_UP") if climb > 0 else p.get_float("MPC_Z_VEL_MAX_DN"))
        return Setpoint(position=(pos[0], pos[1], pos[2]), velocity=(vel[0], vel[1], vel[2]),
                        acceleration=(acc[0], acc[1], acc[2]), yaw=self.yaw, yawspeed=yawspeed)


def make_task(nav_state: int, params: ParamStore) -> FlightTask | None:
    if nav_state == NavState.AUTO_LOITER:
        return HoldTask(params)
    if nav_state == NavState.AUTO_TAKEOFF:
        return TakeoffTask(params)
    if nav_state == NavState.AUTO_LAND:
        return LandTask(params)
    if nav_state == NavState.AUTO_RTL:
        return RtlTask(params)
    if nav_state == NavState.DESCEND:
        return DescendTask(params)
    if nav_state in (NavState.POSCTL, NavState.POSITION_SLOW):
        return ManualPositionTask(params, altitude_only=False)
    if nav_state == NavState.ALTCTL:
        return ManualPositionTask(params, altitude_only=True)
    return None
