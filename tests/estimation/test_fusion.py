import math

import numpy as np
import pytest

from uamctl.estimation.fusion import FusionConfig, StateFusion, quat_integrate
from uamctl.link.telemetry import AttitudeSample, ImuSample, PositionSample

G = 9.80665


def pos(t, p, v, delay=0.0):
    return PositionSample(t, t + delay, True, np.array(p, float), np.array(v, float), "LOCAL_POSITION_NED")


def att(t, q=(1, 0, 0, 0), w=(0, 0, 0)):
    return AttitudeSample(t, t, True, np.array(q, float), np.array(w, float), "ATTITUDE_QUATERNION")


def imu(t, acc_frd, gyro=(0, 0, 0)):
    return ImuSample(t, t, True, np.array(acc_frd, float), np.array(gyro, float))


def test_latency_compensated_constant_acceleration():
    """Truth: a = (1, 0, -0.5) m/s² from rest. Estimator samples at 30 Hz arrive 60 ms late;
    the IMU (100 Hz, level attitude) reads specific force a - g. The fused state at `now` must be
    the truth at now, not at the sample time."""
    a = np.array([1.0, 0.0, -0.5])
    f = StateFusion(FusionConfig(position_noise_m=1e-3, velocity_noise_m_s=1e-3, use_imu=True))
    delay = 0.06
    for k in range(0, 300):
        t = k * 0.01
        f.add_attitude(att(t))
        f.add_imu(imu(t, a - np.array([0, 0, G])))
        if k % 3 == 0 and t >= delay:
            ts = t - delay
            f.add_position(pos(ts, 0.5 * a * ts**2, a * ts))
    now = 2.99
    s = f.state(now)
    np.testing.assert_allclose(s.position_ned_m, 0.5 * a * now**2, atol=2e-3)
    np.testing.assert_allclose(s.velocity_ned_m_s, a * now, atol=2e-3)
    assert s.position_valid and s.attitude_valid and s.imu_valid
    assert s.position_age_s == pytest.approx(0.08, abs=0.011)
    # what a consumer without compensation would have used: off by v*age ~ 0.24 m
    lag_error = np.linalg.norm(0.5 * a * now**2 - 0.5 * a * (now - 0.08) ** 2)
    assert lag_error > 0.2


def test_stale_inputs_invalid_and_prediction_bounded():
    f = StateFusion(FusionConfig(max_position_age_s=0.2, max_prediction_s=0.25))
    f.add_attitude(att(0.0))
    f.add_position(pos(0.0, (0, 0, -1), (1, 0, 0)))
    s = f.state(0.1)
    assert s.position_valid and s.position_ned_m[0] == pytest.approx(0.1)
    s = f.state(1.0)
    assert not s.position_valid and not s.attitude_valid
    assert s.position_ned_m[0] == pytest.approx(0.25)  # never extrapolates beyond 0.25 s
    assert not f.state(0.0).imu_valid  # never received


def test_nonfinite_and_out_of_order_rejected():
    f = StateFusion()
    f.add_position(pos(1.0, (0, 0, 0), (0, 0, 0)))
    f.add_position(pos(0.5, (9, 9, 9), (0, 0, 0)))
    f.add_position(pos(1.1, (math.nan, 0, 0), (0, 0, 0)))
    f.add_attitude(att(0.0, q=(2.0, 0, 0, 0)))
    f.add_imu(imu(0.0, (math.inf, 0, 0)))
    c = f.gate_counters
    assert (c.out_of_order, c.nonfinite, c.quaternion_norm, c.rejected) == (1, 2, 1, 4)
    assert np.all(np.isfinite(f.state(1.05).position_ned_m))


def test_rejected_position_ages_its_stream_and_never_moves_the_estimate():
    """A 1e30 position and a 0.5 m step offset arriving at 30 Hz in hover: neither is fused, the
    position ages from the last good sample and goes invalid after max_position_age_s."""
    f = StateFusion()
    for k in range(31):
        t = k / 30
        f.add_attitude(att(t))
        f.add_position(pos(t, (1.0, 2.0, -3.0), (0, 0, 0)))
    f.add_position(pos(31 / 30, (1e30, 2.0, -3.0), (0, 0, 0)))
    for k in range(32, 60):
        f.add_position(pos(k / 30, (1.5, 2.0, -3.0), (0, 0, 0)))
        s = f.state(k / 30)
        np.testing.assert_allclose(s.position_ned_m, (1.0, 2.0, -3.0), atol=1e-9)
        assert s.position_age_s == pytest.approx((k - 30) / 30)
        if abs(s.position_age_s - f.config.max_position_age_s) > 1e-6:
            assert s.position_valid == (s.position_age_s < f.config.max_position_age_s)
    c = f.gate_counters
    assert (c.position_bound, c.position_jump, c.rejected) == (1, 28, 29)


def test_attitude_forward_prediction_matches_closed_form():
    f = StateFusion()
    w = np.array([0.0, 0.0, 1.0])
    f.add_attitude(att(0.0, w=w))
    s = f.state(0.05)
    # rotation of 0.05 rad about z
    np.testing.assert_allclose(s.q_wxyz, [math.cos(0.025), 0, 0, math.sin(0.025)], atol=1e-12)
    q = quat_integrate(np.array([1.0, 0, 0, 0]), np.array([1.0, 0, 0]), math.pi)
    np.testing.assert_allclose(np.abs(q), [0, 1, 0, 0], atol=1e-12)


def test_laws_get_the_estimators_body_rate_not_the_raw_gyro_by_default():
    """The rate PX4's rate loop regulates is the estimator's (ATTITUDE); a raw HIGHRES_IMU gyro
    sample in the laws put its noise into the rate command (issue 9). ``rate_source = "imu"``
    keeps the gyro; the acceleration output is the IMU's either way (the hover-thrust EKF)."""
    w_att, w_gyro, acc = (0.1, -0.2, 0.05), (0.4, 0.3, -0.1), np.array([0.5, 0.0, -G])
    for source, want in (("attitude", w_att), ("imu", w_gyro)):
        f = StateFusion(FusionConfig(rate_source=source))
        f.add_attitude(att(1.0, w=w_att))
        f.add_imu(imu(1.0, acc, gyro=w_gyro))
        f.add_position(pos(1.0, (0, 0, -2), (1.0, 0, 0)))
        s = f.state(1.0)
        np.testing.assert_allclose(s.angular_velocity_frd_rad_s, want)
        np.testing.assert_allclose(s.acceleration_ned_m_s2, [0.5, 0.0, 0.0], atol=1e-12)
    # the default predicts at constant velocity: 10 ms later the velocity is the sample's
    f = StateFusion()
    f.add_attitude(att(1.0))
    f.add_imu(imu(1.0, acc))
    f.add_position(pos(1.0, (0, 0, -2), (1.0, 0, 0)))
    s = f.state(1.01)
    np.testing.assert_allclose(s.velocity_ned_m_s, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(s.position_ned_m, [0.01, 0.0, -2.0])


def test_filter_update_is_filterpys_bit_for_bit() -> None:
    """StateFusion's Kalman update (filterpy's products without its copies) leaves x, P, y, K as
    filterpy's own ``update`` does, bit for bit, over 300 seeded predict/update steps."""
    import copy

    rng = np.random.default_rng(3)
    fusion = StateFusion()
    kf = fusion._kf
    kf.x = rng.normal(size=6)
    ref = copy.deepcopy(kf)
    for _ in range(300):
        dt = float(rng.uniform(0.005, 0.05))
        f, b, q = fusion._transition(dt)
        for k in (kf, ref):
            k.predict(u=np.zeros(3), B=b, F=f, Q=q)
        z = rng.normal(size=6)
        fusion._update_filter(z)
        ref.update(z)
        for name in ("x", "P", "y", "K", "S"):
            assert np.array_equal(getattr(kf, name), getattr(ref, name)), name
