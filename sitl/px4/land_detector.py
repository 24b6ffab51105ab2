"""PX4 multicopter land detector (``land_detector/MulticopterLandDetector.cpp``).

Three stages, each held for LNDMC_TRIG_TIME / 3 before it is reported:

1. ground contact: (low thrust — thrust ≤ MPC_THR_MIN + LNDMC_LOW_T_THR·(hover − MPC_THR_MIN) —
   or "hit ground": descent of ≥ 0.9·MPC_LAND_SPEED commanded but no vertical movement)
   and |v_z| ≤ min(0.45·MPC_LAND_SPEED, LNDMC_Z_VEL_MAX) and |v_xy| ≤ LNDMC_XY_VEL_MAX;
2. maybe landed: ground contact and minimal thrust (≤ MPC_THR_MIN + 10 % of (hover − min); with
   climb-rate control off, ≤ MPC_MANTHR_MIN + 0.01) and roll/pitch rate ≤ LNDMC_ROT_MAX
   (× 2.5 once landed);
3. landed: maybe landed.

Disarmed: landed and maybe landed. A stage drops immediately when its condition fails.
LNDMC_ALT_MAX > 0 forbids "landed" above that height.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sitl.px4.mathlib import Hysteresis
from sitl.px4.params import ParamStore


@dataclass(frozen=True, slots=True)
class LandDetectorParams:
    trig_time_s: float
    z_vel_max: float
    xy_vel_max: float
    rot_max_rad_s: float
    alt_max_m: float
    low_t_thr: float
    thr_min: float
    manthr_min: float
    land_speed: float

    @staticmethod
    def from_params(params: ParamStore) -> LandDetectorParams:
        f = params.get_float
        return LandDetectorParams(
            f("LNDMC_TRIG_TIME"), f("LNDMC_Z_VEL_MAX"), f("LNDMC_XY_VEL_MAX"), math.radians(f("LNDMC_ROT_MAX")),
            f("LNDMC_ALT_MAX"), f("LNDMC_LOW_T_THR"), f("MPC_THR_MIN"), f("MPC_MANTHR_MIN"), f("MPC_LAND_SPEED"),
        )


@dataclass(frozen=True, slots=True)
class LandDetectorInput:
    armed: bool
    thrust: float                  # collective thrust setpoint, normalized, ≥ 0
    hover_thrust: float
    climb_rate_control: bool       # vehicle_control_mode.flag_control_climb_rate_enabled
    vz_setpoint_m_s: float         # NED trajectory setpoint (NaN if none)
    v_z_m_s: float                 # NaN if not valid
    v_xy_m_s: float                # NaN if not valid
    rate_xy_rad_s: float           # |(p, q)|
    height_m: float                # above home/ground, NaN if unknown


class LandDetector:
    __slots__ = ("_contact", "_landed", "_maybe", "p")

    def __init__(self, p: LandDetectorParams) -> None:
        self.p = p
        stage = p.trig_time_s / 3.0
        self._contact = Hysteresis(True, time_from_false_s=stage)
        self._maybe = Hysteresis(True, time_from_false_s=stage)
        self._landed = Hysteresis(True, time_from_false_s=stage)

    def set_params(self, p: LandDetectorParams) -> None:
        self.p = p
        stage = p.trig_time_s / 3.0
        for h in (self._contact, self._maybe, self._landed):
            h.time_from_false_s = stage

    @property
    def ground_contact(self) -> bool:
        return self._contact.state

    @property
    def maybe_landed(self) -> bool:
        return self._maybe.state

    @property
    def landed(self) -> bool:
        return self._landed.state

    def update(self, now_s: float, x: LandDetectorInput) -> None:
        p = self.p
        if not x.armed:
            self._contact.force(True, now_s)
            self._maybe.force(True, now_s)
            self._landed.force(True, now_s)
            return
        land_speed_thr = 0.9 * max(p.land_speed, 0.1)
        max_climb = min(land_speed_thr * 0.5, p.z_vel_max)
        vz_known = math.isfinite(x.v_z_m_s)
        vertical_movement = abs(x.v_z_m_s) > max_climb if vz_known else False
        horizontal_movement = x.v_xy_m_s > p.xy_vel_max if math.isfinite(x.v_xy_m_s) else False
        in_descend = x.climb_rate_control and math.isfinite(x.vz_setpoint_m_s) and x.vz_setpoint_m_s >= land_speed_thr
        hit_ground = in_descend and not vertical_movement and vz_known
        low_thrust = x.thrust <= p.thr_min + (x.hover_thrust - p.thr_min) * p.low_t_thr
        contact = (low_thrust or hit_ground) and not horizontal_movement and not vertical_movement
        if x.climb_rate_control:
            minimal = x.thrust <= p.thr_min + (x.hover_thrust - p.thr_min) * 0.1
        else:
            minimal = x.thrust <= p.manthr_min + 0.01
        rot_max = p.rot_max_rad_s * (2.5 if self._landed.state else 1.0)
        rotating = x.rate_xy_rad_s > rot_max
        too_high = p.alt_max_m > 0.0 and math.isfinite(x.height_m) and x.height_m > p.alt_max_m
        c = self._contact.set_state_and_update(contact and not too_high, now_s)
        m = self._maybe.set_state_and_update(c and minimal and not rotating, now_s)
        self._landed.set_state_and_update(m, now_s)
