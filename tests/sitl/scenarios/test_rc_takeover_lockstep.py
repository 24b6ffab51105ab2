"""Simulated RC through the control API, in lockstep with the real PX4 stack: stick takeover in
OFFBOARD only when COM_RC_OVERRIDE has bit 1 (PX4 default 1 = auto modes only); and with RC
present the offboard-loss fallback is Position (COM_OBL_RC_ACT 0), not Hold."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.px4.interface import OffboardControlMode, TrajectorySetpoint, VehicleCommand
from sitl.simulator import SitlOptions, build_sitl
from uamctl.mavlink.px4_modes import NavState

pytestmark = pytest.mark.timeout(120)
NAN3 = np.full(3, math.nan)


def _offboard_hover(rc_override: int):
    rt = build_sitl(SitlOptions(udp=False, seed=2))
    rt.params.set_value("COM_RC_OVERRIDE", rc_override)
    sim, stack = rt.sim, rt.sim.stack
    rt.control.rc(0.0, 0.0, 0.0, 0.5)              # RC present, sticks centred
    msgs: list[str] = []

    def stream(duration_s: float, send: bool = True) -> None:
        end = sim.time_s + duration_s
        while sim.time_s < end - 1e-9:
            if send:
                now = sim.time_s
                stack.on_offboard_setpoint(OffboardControlMode(now, position=True),
                                           TrajectorySetpoint(now, np.array([0.0, 0.0, -2.0]), NAN3, NAN3, 0.0, math.nan), now)
            sim.step_until(sim.time_s + 0.05)
        msgs[:] = [text for _, _, text in sim.statustext_log]

    stream(4.5)
    assert stack.handle_command(VehicleCommand(176, 1, 6, 0), sim.time_s).result == 0
    assert stack.handle_command(VehicleCommand(400, 1, 0), sim.time_s).result == 0
    stream(5.0)
    assert stack.status().nav_state == NavState.OFFBOARD and stack.status().armed
    return rt, stream, msgs


@pytest.mark.parametrize(("override", "expected"), [(1, NavState.OFFBOARD), (3, NavState.POSCTL)])
def test_stick_takeover_in_offboard_per_com_rc_override(override, expected):
    rt, stream, msgs = _offboard_hover(override)
    try:
        rt.control.rc(0.6, 0.0, 0.0, 0.5)          # roll stick 60 % > COM_RC_STICK_OV 30 %
        stream(1.0)
        assert rt.sim.stack.status().nav_state == expected
        assert ("Pilot took over using sticks" in msgs) == (expected == NavState.POSCTL)
    finally:
        rt.close()


def test_offboard_loss_with_rc_goes_to_position():
    rt, stream, _ = _offboard_hover(1)
    try:
        stream(1.5, send=False)
        st = rt.sim.stack.status()
        assert st.nav_state == NavState.POSCTL and st.failsafe and st.armed
    finally:
        rt.close()
