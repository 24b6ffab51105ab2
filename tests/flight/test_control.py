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


def test_arm_feedforward_refuses_nonfinite_and_torque_decays_as_px4_integrator_takes_it():
    ctl = LawController("gftsmc", "iohtc", load_vehicle())
    assert ctl.px4_rate_integral_time_s == pytest.approx((0.75, 0.75, 2.0))  # MC_*RATE_P / _I defaults
    with pytest.raises(ValueError, match="not finite"):
        ctl.set_arm_feedforward((0.0, math.nan, 0.0), (0.0, 0.0, 0.0))
    # a torque step: full at first, e^(-t/T_i) of it after t (first-order, forward Euler at 4 ms)
    out = [ctl._torque_high_pass((0.3, 0.0, 0.1), 0.004) for _ in range(int(0.75 / 0.004))]
    assert out[0][0] == pytest.approx(0.3 * (1 - 0.004 / 0.75))
    assert out[-1][0] == pytest.approx(0.3 * math.exp(-1.0), rel=0.01)
    assert out[-1][2] == pytest.approx(0.1 * math.exp(-0.375), rel=0.01)
    ctl.reset()
    assert ctl._torque_high_pass((0.3, 0.0, 0.0), 0.004)[0] == pytest.approx(0.3 * (1 - 0.004 / 0.75))


def test_joint_planner_rest_to_rest_min_jerk_and_replanning():
    from uamctl.flight.arm import JointPlanner

    p = JointPlanner(2.0)
    p.set_goal((1.0, 0.0), 10.0, measured_rad=(0.0, 0.0))
    T = 1.875 * 1.0 / 2.0
    q, qd, qdd = p.sample(10.0 + T / 2)
    assert q == pytest.approx((0.5, 0.0)) and qd[0] == pytest.approx(2.0) and qdd[0] == pytest.approx(0.0, abs=1e-9)
    assert p.sample(10.0 + T) == ((1.0, 0.0), (0.0, 0.0), (0.0, 0.0))
    # min-jerk: peak acceleration 10/√3 · Δq/T² at t = T(1/2 − √3/6)
    t1 = T * (0.5 - math.sqrt(3) / 6)
    assert p.sample(10.0 + t1)[2][0] == pytest.approx(10 / math.sqrt(3) / T**2)
    # a new goal mid-move starts from the current position and velocity (no jump)
    before = p.sample(10.2)
    p.set_goal((0.0, 0.5), 10.2)
    after = p.sample(10.2)
    for a, b in zip(before, after, strict=True):
        assert a == pytest.approx(b, abs=1e-12)
    assert p.sample(100.0)[0] == (0.0, 0.5)
