import math

import numpy as np
import pytest

from uamctl.flight.control import LawController, Setpoint, clamp_rates
from uamctl.flight.safety import SafetyConfig
from uamctl.model.vehicle import load_vehicle


def test_arm_gravity_torque_feed_forward():
    ctl = LawController("gftsmc", "iohtc", load_vehicle())
    assert ctl._arm_gravity_torque((1.0, 0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)
    ctl.set_arm_com((0.1, 0.0, 0.2), 0.3)
    # level: a mass 0.1 m forward pulls the nose down (negative pitch torque in FRD)
    tau = ctl._arm_gravity_torque((1.0, 0.0, 0.0, 0.0))
    assert tau == pytest.approx((0.0, -0.1 * 0.3 * 9.80665, 0.0))
    # rolled 90° right: gravity along body +y; the 0.2 m-below CoM now gives a roll torque
    s = math.sqrt(0.5)
    tau = ctl._arm_gravity_torque((s, s, 0.0, 0.0))
    r, g = np.array([0.1, 0.0, 0.2]), np.array([0.0, 0.3 * 9.80665, 0.0])
    np.testing.assert_allclose(tau, np.cross(r, g), atol=1e-12)


def test_clamp_rates_limits_and_replaces_nonfinite():
    cfg = SafetyConfig(max_rate_command_rad_s=2.0, min_thrust_norm=0.1, max_thrust_norm=0.8)
    sp = clamp_rates(Setpoint("rates", (3.0, -5.0, 0.5), 0.95), cfg, in_flight=True)
    assert sp.rates_frd_rad_s == (2.0, -2.0, 0.5) and sp.thrust_norm == 0.8 and sp.saturated
    sp = clamp_rates(Setpoint("rates", (math.nan, 0.0, 0.0), math.inf), cfg, in_flight=True)
    assert sp.rates_frd_rad_s == (0.0, 0.0, 0.0) and sp.thrust_norm == 0.1 and sp.replaced_nonfinite
    assert clamp_rates(Setpoint("rates", (0, 0, 0), 0.0), cfg, in_flight=False).thrust_norm == 0.0
