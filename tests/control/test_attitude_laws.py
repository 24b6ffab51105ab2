"""Attitude error forms, model compensation and the BSC / IBSSMC / PX4-PID baselines."""

from __future__ import annotations

import math

import pytest

from uamctl.control.attitude_common import AttitudePlant, attitude_errors
from uamctl.control.bsc import Bsc, BscGains
from uamctl.control.ibssmc import Ibssmc
from uamctl.control.iohtc import Iohtc, IohtcGains
from uamctl.control.pid_attitude import PidAttitude
from uamctl.control.rotation import (
    body_acceleration_from_euler,
    body_rates_from_euler_rates,
    euler_from_quat,
    euler_rates_from_body_rates,
    quat_from_euler,
    quat_multiply,
    quat_rotate,
    rotation_vector,
)
from uamctl.control.types import AttitudeReference, AttitudeState

HOLD = AttitudeReference((1.0, 0.0, 0.0, 0.0))


def test_rotation_vector_error_has_no_gimbal_lock():
    # at pitch 90° (Euler singularity) a 0.1 rad roll-about-body-x error is still exactly 0.1 rad
    qd = quat_from_euler(0.0, math.pi / 2, 0.3)
    q = quat_multiply(qd, (math.cos(0.05), math.sin(0.05), 0.0, 0.0))
    err = attitude_errors(AttitudeState(q, (0.0, 0.0, 0.0)), AttitudeReference(qd), "quaternion")
    assert err.e1 == pytest.approx((0.1, 0.0, 0.0), abs=1e-12)
    # the shortest way: a 350° rotation is a −10° error, and q ≡ −q
    q = (math.cos(math.radians(175)), 0.0, 0.0, math.sin(math.radians(175)))
    assert rotation_vector(q) == pytest.approx((0.0, 0.0, -math.radians(10.0)))
    assert rotation_vector(tuple(-x for x in q)) == pytest.approx((0.0, 0.0, -math.radians(10.0)))


def test_euler_maps_are_exact_inverses_and_derivatives():
    th, dth, ddth = (0.3, -0.4, 1.2), (0.5, -0.2, 0.7), (1.0, 2.0, -3.0)
    w = body_rates_from_euler_rates(th, dth)
    assert euler_rates_from_body_rates(th, w) == pytest.approx(dth, rel=1e-12)
    # ω̇ by finite difference of ω(Θ(t), Θ̇(t)) along Θ(t) = Θ + Θ̇t + Θ̈t²/2
    h = 1e-6

    def omega(t):
        return body_rates_from_euler_rates(
            tuple(th[i] + dth[i] * t + 0.5 * ddth[i] * t * t for i in range(3)),
            tuple(dth[i] + ddth[i] * t for i in range(3)),
        )

    fd = [(omega(h)[i] - omega(-h)[i]) / (2 * h) for i in range(3)]
    assert body_acceleration_from_euler(th, dth, ddth) == pytest.approx(fd, rel=1e-6)
    assert euler_from_quat(quat_from_euler(*th)) == pytest.approx(th, rel=1e-12)


def test_euler_and_quaternion_forms_agree_for_small_errors():
    ref = AttitudeReference.from_euler((0.05, -0.03, 0.4), (0.1, 0.0, -0.1))
    st = AttitudeState(quat_from_euler(0.06, -0.028, 0.41), body_rates_from_euler_rates((0.06, -0.028, 0.41), (0.12, 0.01, -0.1)))
    a = Bsc(BscGains()).update(st, ref, 0.004).torque_frd_nm
    b = Bsc(BscGains(plant=AttitudePlant(error_form="euler"))).update(st, ref, 0.004).torque_frd_nm
    assert a == pytest.approx(b, rel=0.1, abs=5e-3)


def test_model_compensation_cancels_gyroscopic_and_known_disturbance(rigid_body):
    # zero error, spinning body, known arm torque: τ = ω×Jω − τ_d exactly, so ω̇ stays zero
    plant = AttitudePlant()
    jx, jy, jz = plant.inertia_kg_m2
    w = (1.0, -2.0, 0.5)
    d = (0.05, -0.02, 0.01)
    q = quat_from_euler(0.1, 0.2, 0.3)
    ref = AttitudeReference(q, quat_rotate((1.0, 0.0, 0.0, 0.0), w))
    cmd = Iohtc().update(AttitudeState(q, w, d), ref, 0.004)
    gyro = ((jz - jy) * w[1] * w[2], (jx - jz) * w[2] * w[0], (jy - jx) * w[0] * w[1])
    assert cmd.torque_frd_nm == pytest.approx(tuple(gyro[i] - d[i] for i in range(3)), abs=1e-9)


@pytest.mark.parametrize("make", [Bsc, Ibssmc, Iohtc, PidAttitude], ids=["bsc", "ibssmc", "iohtc", "pid"])
def test_baselines_stabilise_a_large_3axis_error(rigid_body, make):
    law = make()
    body = rigid_body(law.gains.plant.inertia_kg_m2, q=quat_from_euler(0.6, -0.5, 1.5), w=(1.0, -1.0, 0.5))
    for _ in range(1500):  # 6 s at 250 Hz
        tq = law.update(body.state(), HOLD, 0.004).torque_frd_nm
        for _ in range(4):
            body.step(tq, 0.001)
    assert max(abs(x) for x in rotation_vector(body.q)) < math.radians(0.5)


def test_bsc_leaves_steady_error_ibssmc_integral_removes_it(rigid_body):
    d = (0.2, 0.0, 0.0)  # N·m, unknown
    res = {}
    for name, law in (("bsc", Bsc()), ("ibssmc", Ibssmc())):
        body = rigid_body(law.gains.plant.inertia_kg_m2)
        for _ in range(2500):
            tq = law.update(body.state(), HOLD, 0.004).torque_frd_nm
            for _ in range(4):
                body.step((tq[0] + d[0], tq[1], tq[2]), 0.001)
        res[name] = rotation_vector(body.q)[0]
    g = BscGains()
    jx = AttitudePlant().inertia_kg_m2[0]
    assert res["bsc"] == pytest.approx(d[0] / jx / (1 + g.c1 * g.c2), rel=0.02)  # closed form
    assert abs(res["ibssmc"]) < 1e-4


def test_pid_attitude_matches_px4_attitude_p():
    law = PidAttitude()
    # pure roll error of 0.1 rad: ω_sp = MC_ROLL_P · 2·sin(0.05) (PX4's 2·imag(q_e) metric)
    sp, eq = law.rate_setpoint(AttitudeState(quat_from_euler(-0.1, 0.0, 0.0), (0.0, 0.0, 0.0)), HOLD)
    assert sp == pytest.approx((4.0 * 2 * math.sin(0.05), 0.0, 0.0), abs=1e-12)
    # pure yaw error: the yaw gain is MC_YAW_P / MC_YAW_WEIGHT applied to the weighted yaw error
    sp, _ = law.rate_setpoint(AttitudeState(quat_from_euler(0.0, 0.0, -0.2), (0.0, 0.0, 0.0)), HOLD)
    assert sp[2] == pytest.approx(2.8 / 0.4 * 2 * math.sin(0.4 * 0.1), rel=1e-9)
    # rate limits (MC_ROLLRATE_MAX 220°/s)
    sp, _ = law.rate_setpoint(AttitudeState(quat_from_euler(-2.0, 0.0, 0.0), (0.0, 0.0, 0.0)), HOLD)
    assert sp[0] == pytest.approx(math.radians(220.0))
    # first rate-PID output: τ_n = K·P·e (I and D start at zero), through the authority
    law.reset()
    cmd = law.update(AttitudeState(quat_from_euler(-0.1, 0.0, 0.0), (0.0, 0.0, 0.0)), HOLD, 0.004)
    e = 4.0 * 2 * math.sin(0.05)
    assert cmd.angular_acceleration_frd_rad_s2[0] == pytest.approx(law.gains.torque_authority_rad_s2[0] * 0.15 * e)
    assert law.status().integral[0] == pytest.approx(0.2 * e * 0.004 * (1 - (e / math.radians(400)) ** 2))


def test_ibssmc_integral_antiwindup():
    law = Ibssmc()
    st = AttitudeState(quat_from_euler(1.2, 0.0, 0.0), (0.0, 0.0, 0.0))
    for _ in range(500):
        cmd = law.update(st, HOLD, 0.004)
    assert cmd.saturated[0]
    assert law.status().integral[0] == pytest.approx(0.0)  # frozen while saturated the way χ pushes
    law2 = Ibssmc()
    st = AttitudeState(quat_from_euler(0.01, 0.0, 0.0), (0.0, 0.0, 0.0))
    for _ in range(1000):
        law2.update(st, HOLD, 0.004)
    assert law2.status().integral[0] == pytest.approx(0.04, rel=1e-6)  # ∫e1 dt = 0.01·4 s, below its limit


def test_iohtc_euler_form_tracks_seed001_reference(rigid_body):
    from uamctl.references.attitude_sinusoid import AttitudeSinusoid

    ref = AttitudeSinusoid()
    law = Iohtc(IohtcGains(plant=AttitudePlant(error_form="euler")))
    body = rigid_body(law.gains.plant.inertia_kg_m2, q=ref.sample(0.0).q_wxyz, w=ref.sample(0.0).angular_velocity_frd_rad_s)
    worst = 0.0
    t = 0.0
    for k in range(2500):
        r = ref.sample(t)
        tq = law.update(body.state(), r, 0.004).torque_frd_nm
        for _ in range(4):
            body.step(tq, 0.001)
        t += 0.004
        if k > 250:
            e = euler_from_quat(body.q)
            worst = max(worst, max(abs(e[i] - ref.euler(t)[0][i]) for i in range(3)))
    assert worst < math.radians(0.05)
