"""PX4 multicopter takeoff state machine (``mc_pos_control/Takeoff/Takeoff.cpp``).

disarmed → spoolup (COM_SPOOLUP_TIME after arming) → ready_for_takeoff → (want_takeoff) rampup
(MPC_TKO_RAMP_T) → flight → (landed) ready_for_takeoff. Outside altitude-controlled modes the
stack calls it with ``skip_takeoff`` so flight is entered directly. Until rampup the position
controller keeps the thrust at its minimum and its integrators reset; during rampup the upward
velocity is limited, rising from a negative start value (so thrust starts at MPC_THR_MIN) to
the desired climb rate.

``want_takeoff`` is ``FlightTask::_checkTakeoff``: position setpoint > 0.2 m above the vehicle
or an upward velocity setpoint faster than 0.3 m/s.
"""

from __future__ import annotations

import math
from enum import IntEnum

from sitl.px4.mathlib import Hysteresis


class TakeoffState(IntEnum):
    DISARMED = 0
    SPOOLUP = 1
    READY_FOR_TAKEOFF = 2
    RAMPUP = 3
    FLIGHT = 4


def want_takeoff(z_m: float, z_sp_m: float, vz_sp_m_s: float) -> bool:
    pos = math.isfinite(z_sp_m) and z_sp_m < z_m - 0.2
    vel = math.isfinite(vz_sp_m_s) and vz_sp_m_s < -0.3
    return pos or vel


class TakeoffHandling:
    __slots__ = ("_progress", "_spoolup", "ramp_time_s", "ramp_vz_init", "state")

    def __init__(self, spoolup_time_s: float, ramp_time_s: float) -> None:
        self.state = TakeoffState.DISARMED
        self._spoolup = Hysteresis(False, time_from_false_s=spoolup_time_s)
        self.ramp_time_s = ramp_time_s
        self.ramp_vz_init = 0.0
        self._progress = 0.0

    def set_times(self, spoolup_time_s: float, ramp_time_s: float) -> None:
        self._spoolup.time_from_false_s = spoolup_time_s
        self.ramp_time_s = ramp_time_s

    def set_initial_ramp(self, hover_thrust: float, thr_min: float, vel_p_z: float) -> None:
        # upward-positive velocity giving thrust MPC_THR_MIN at the ramp start
        self.ramp_vz_init = -(hover_thrust - thr_min) / hover_thrust * 9.80665 / max(vel_p_z, 1e-3)

    def update_state(self, armed: bool, landed: bool, want: bool, skip: bool, now_s: float) -> None:
        self._spoolup.set_state_and_update(armed, now_s)
        s = self.state
        if s == TakeoffState.DISARMED and armed:
            s = TakeoffState.SPOOLUP
        if s == TakeoffState.SPOOLUP and self._spoolup.state:
            s = TakeoffState.READY_FOR_TAKEOFF
        if s == TakeoffState.READY_FOR_TAKEOFF and want:
            s = TakeoffState.RAMPUP
            self._progress = 0.0
        if s == TakeoffState.RAMPUP and self._progress >= 1.0:
            s = TakeoffState.FLIGHT
        if s == TakeoffState.FLIGHT and landed:
            s = TakeoffState.READY_FOR_TAKEOFF
        if armed and skip:
            s = TakeoffState.FLIGHT
        if not armed:
            s = TakeoffState.DISARMED
        self.state = s

    def update_ramp(self, dt_s: float, desired_up_m_s: float) -> float:
        """Upward velocity limit (m/s, positive up) for this step."""
        if self.state < TakeoffState.RAMPUP:
            return 0.0
        if self.state == TakeoffState.RAMPUP:
            if self.ramp_time_s > dt_s:
                self._progress += dt_s / self.ramp_time_s
            else:
                self._progress = 1.0
            if self._progress < 1.0:
                return self.ramp_vz_init + self._progress * (desired_up_m_s - self.ramp_vz_init)
        return desired_up_m_s
