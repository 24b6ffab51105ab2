"""The body-rate conversion against PX4's rate loop (the SITL's port, sitl/px4/rate_control.py)
driving a rigid body through PX4's torque normalization and a rotor lag."""

from __future__ import annotations

import math

import pytest

from sitl.px4.rate_control import RateControl, RateGains
from uamctl.control.attitude_common import AttitudePlant
from uamctl.control.iohtc import Iohtc
from uamctl.control.rate_command import (
    RateCommandConverter,
    RateCommandGains,
    px4_rate_time_constant,
)
from uamctl.control.rotation import euler_from_quat
from uamctl.control.types import AngularAccelerationCommand, AttitudeReference, AttitudeState
from uamctl.references.attitude_sinusoid import AttitudeSinusoid, AttitudeSinusoidParams

J = AttitudePlant().inertia_kg_m2
# Unit normalized torque → N·m through PX4's normalized mix on the default vehicle (see pid_attitude).
TORQUE_PER_UNIT = (6.0, 6.0, 0.768)
PX4_DEFAULTS = RateGains(p=(0.15, 0.15, 0.2), i=(0.2, 0.2, 0.1), d=(0.003, 0.003, 0.0), ff=(0.0, 0.0, 0.0), int_lim=(0.3, 0.3, 0.3))


class Px4RateLoopVehicle:
    """PX4 rate loop at 250 Hz (D on the 20 Hz low-passed gyro derivative, 2 Hz yaw torque
    low-pass, MulticopterRateControl) + first-order rotors + rigid body (conftest.RigidBody)."""

    def __init__(self, rigid_body, gains=PX4_DEFAULTS, rotor_tau_s=0.045, yaw_lpf_hz=2.0):
        self.body = rigid_body(J)
        self.rc = RateControl(gains)
        self.rotor_tau = rotor_tau_s
        self.yaw_lpf_hz = yaw_lpf_hz
        self.dt = 0.004
        self.torque = [0.0, 0.0, 0.0]
        self.wdot = [0.0, 0.0, 0.0]
        self.prev_w = (0.0, 0.0, 0.0)
        self.yaw_tq = 0.0
        self.disturbance = (0.0, 0.0, 0.0)

    def step(self, rate_sp):
        w = tuple(self.body.w)
        a = self.dt / (self.dt + 1.0 / (2 * math.pi * 20.0))
        for i in range(3):
            self.wdot[i] += a * ((w[i] - self.prev_w[i]) / self.dt - self.wdot[i])
        self.prev_w = w
        tn = list(self.rc.update(w, rate_sp, tuple(self.wdot), self.dt, False))
        if self.yaw_lpf_hz > 0:
            b = self.dt / (self.dt + 1.0 / (2 * math.pi * self.yaw_lpf_hz))
            self.yaw_tq += b * (tn[2] - self.yaw_tq)
            tn[2] = self.yaw_tq
        target = [max(-1.0, min(1.0, tn[i])) * TORQUE_PER_UNIT[i] for i in range(3)]
        sub = 4
        h = self.dt / sub
        for _ in range(sub):
            for i in range(3):
                if self.rotor_tau > 0:
                    self.torque[i] += h / self.rotor_tau * (target[i] - self.torque[i])
                else:
                    self.torque[i] = target[i]
            self.body.step(tuple(self.torque[i] + self.disturbance[i] for i in range(3)), h)


def test_time_constant_formula_realises_the_commanded_acceleration(rigid_body):
    # P + D only (I = 0), no rotor lag, one axis at a time (no gyroscopic coupling):
    # ω_cmd = ω + τ_r·α must give ω̇ = α once the D filter has settled.
    g = RateGains(p=(0.15, 0.15, 0.2), i=(0.0, 0.0, 0.0), d=(0.003, 0.003, 0.0), ff=(0.0, 0.0, 0.0), int_lim=(0.3, 0.3, 0.3))
    authority = tuple(TORQUE_PER_UNIT[i] / J[i] for i in range(3))
    taus = tuple(px4_rate_time_constant(g.p[i], g.d[i], 1.0, authority[i]) for i in range(3))
    assert taus == pytest.approx(RateCommandGains().time_constant_s, rel=0.02)  # the shipped defaults
    conv = RateCommandConverter(RateCommandGains(time_constant_s=taus))
    for axis, a in ((0, 4.0), (1, -3.0), (2, 1.0)):
        veh = Px4RateLoopVehicle(rigid_body, g, rotor_tau_s=0.0, yaw_lpf_hz=0.0)
        alpha = tuple(a if i == axis else 0.0 for i in range(3))
        cmd = AngularAccelerationCommand(alpha, tuple(alpha[i] * J[i] for i in range(3)))
        w_hist = []
        for _ in range(100):  # 0.4 s
            rc = conv.update(veh.body.state(), cmd, 0.004)
            veh.step(rc.body_rate_frd_rad_s)
            w_hist.append(veh.body.w[axis])
        realised = (w_hist[-1] - w_hist[-26]) / (25 * 0.004)
        assert realised == pytest.approx(a, rel=0.02)


def _attitude_loop(rigid_body, reference, t_end, disturbance=(0.0, 0.0, 0.0), q0=(1.0, 0.0, 0.0, 0.0)):
    veh = Px4RateLoopVehicle(rigid_body)
    veh.body.q = q0
    veh.disturbance = disturbance
    law = Iohtc()
    conv = RateCommandConverter()
    t, err, rates = 0.0, [], []
    rate_sp = (0.0, 0.0, 0.0)
    for k in range(int(round(t_end / 0.004))):
        if k % 2 == 0:  # companion at 125 Hz, PX4's rate loop at 250 Hz
            st = veh.body.state()
            ref = reference(t)
            rc = conv.update(st, law.update(st, ref, 0.008), 0.008)
            assert rc.valid
            rate_sp = rc.body_rate_frd_rad_s
            rates.append(rate_sp)
        veh.step(rate_sp)
        t += 0.004
        ref_e = euler_from_quat(reference(t).q_wxyz)
        e = euler_from_quat(veh.body.q)
        err.append((t, tuple((e[i] - ref_e[i] + math.pi) % (2 * math.pi) - math.pi for i in range(3))))
    return err, rates


def test_iohtc_through_px4_rate_loop_tracks_seed001_sinusoid(rigid_body):
    sin = AttitudeSinusoid(AttitudeSinusoidParams(frequency_rad_s=0.8))  # 10× faster than the paper's
    err, _ = _attitude_loop(rigid_body, sin.sample, 12.0, disturbance=(0.05, -0.05, 0.01), q0=sin.sample(0.0).q_wxyz)
    worst = max(abs(e[i]) for t, e in err if t > 3.0 for i in range(3))
    assert worst < math.radians(0.5)


def test_iohtc_through_px4_rate_loop_step(rigid_body):
    target = AttitudeReference.from_euler((math.radians(20.0), 0.0, 0.0))
    err, rates = _attitude_loop(rigid_body, lambda t: target, 2.0)
    roll = [(t, e[0]) for t, e in err]
    e0 = -math.radians(20.0)
    overshoot = max(e for t, e in roll) / abs(e0)
    settle = max((t for t, e in roll if abs(e) > 0.02 * abs(e0)), default=0.0)
    assert overshoot < 0.3
    assert settle < 1.0
    lim = RateCommandGains().rate_max_rad_s
    assert all(abs(r[i]) <= lim[i] + 1e-12 for r in rates for i in range(3))


def test_rate_limits_and_non_finite_guard():
    conv = RateCommandConverter()
    st = AttitudeState((1.0, 0.0, 0.0, 0.0), (0.5, 0.0, -0.2))
    big = AngularAccelerationCommand((1e4, -1e4, 0.0), (0.0, 0.0, 0.0))
    rc = conv.update(st, big, 0.004)
    lim = conv.gains.rate_max_rad_s
    assert rc.body_rate_frd_rad_s == pytest.approx((lim[0], -lim[1], -0.2)) and rc.saturated == (True, True, False)
    nan = float("nan")
    rc = conv.update(st, AngularAccelerationCommand((nan, 0.0, 0.0), (0.0, 0.0, 0.0)), 0.004)
    assert not rc.valid and rc.body_rate_frd_rad_s == (0.5, 0.0, -0.2)  # hold the measured rate
    rc = conv.update(AttitudeState((1.0, 0.0, 0.0, 0.0), (nan, 0.0, 0.0)), big, 0.004)
    assert not rc.valid and rc.body_rate_frd_rad_s == (0.0, 0.0, 0.0)
    assert conv.guard_count == 2
    # hand-computed first-order value
    rc = conv.update(st, AngularAccelerationCommand((2.0, 1.0, -1.0), (0.0, 0.0, 0.0)), 0.004)
    tr = conv.gains.time_constant_s
    assert rc.body_rate_frd_rad_s == pytest.approx((0.5 + tr[0] * 2.0, tr[1], -0.2 - tr[2]))
