import numpy as np
import pytest

from uamctl.config.schema import ConfigError
from uamctl.control.arm.ntsmc import Ntsmc, NtsmcGains
from uamctl.control.arm.types import JointReference, JointState
from uamctl.model.arm_plant import ServoArm
from uamctl.model.vehicle import load_vehicle

ARM = ServoArm.from_vehicle(load_vehicle())


def test_published_gains_are_the_defaults():
    g = NtsmcGains()
    assert (g.q, g.p, g.beta, g.zeta, g.boundary_layer_rad) == (3, 5, 8.0, 15.0, 0.009)
    with pytest.raises(ConfigError, match="odd"):
        NtsmcGains(p=4)
    with pytest.raises(ConfigError, match="1 < p/q < 2"):
        NtsmcGains(p=7, q=3)


def _tsm_term(e, ed, beta=8.0, q=3, p=5):
    """The term the classical TSM surface s = ė + β⌈e⌋^(q/p) needs: β (q/p) |e|^(q/p−1) ė."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return beta * (q / p) * np.abs(e) ** (q / p - 1.0) * ed


def test_no_singularity_where_tsm_has_one():
    """At e = 0, ė ≠ 0 TSM's control term is infinite; NTSMC's stays bounded and continuous."""
    assert np.isinf(_tsm_term(0.0, 0.5))
    assert _tsm_term(1e-12, 0.5) > 1e5  # and it blows up approaching it
    law = Ntsmc(ARM)
    q = np.array([0.2, 0.8, -0.4])
    outs = []
    for e in (0.0, 1e-12, -1e-12, 1e-6):
        law.reset()
        ref = JointReference(q + e, np.array([0.5, -0.5, 0.5]), np.zeros(3))
        cmd = law.update(JointState(q, np.zeros(3)), ref, 0.005)
        assert cmd.valid and not cmd.saturated.any()
        outs.append(cmd.torque_nm)
    for o in outs[1:]:
        np.testing.assert_allclose(o, outs[0], atol=1e-5)


def test_sliding_variable_and_control_by_hand():
    """s = e + (1/β)⌈ė⌋^(5/3), u = M(q̈_d + β(3/5)⌈ė⌋^(1/3) + ζ sat(s/Φ)) + h."""
    law = Ntsmc(ARM)
    q, qd = np.array([0.1, 0.5, -0.2]), np.array([0.2, -0.1, 0.0])
    ref = JointReference(q + np.array([0.001, -0.002, 0.0]), qd + np.array([0.3, 0.0, -0.027]), np.array([1.0, 0.0, -1.0]))
    cmd = law.update(JointState(q, qd), ref, 0.005)
    e = ref.position_rad - q
    ed = ref.velocity_rad_s - qd
    s = e + np.sign(ed) * np.abs(ed) ** (5 / 3) / 8.0
    np.testing.assert_allclose(law.status().sliding_variable, s, rtol=1e-12)
    m, h = ARM.terms(q, qd)
    v = ref.acceleration_rad_s2 + 8.0 * 0.6 * np.sign(ed) * np.abs(ed) ** (1 / 3) + 15.0 * np.clip(s / 0.009, -1, 1)
    np.testing.assert_allclose(cmd.torque_nm, m @ v + h, rtol=1e-12)


def test_finite_time_reaching_on_the_surface():
    """Nominal model, no disturbance, started on the surface: ė = −(β e)^(q/p) reaches e = 0 at
    the closed-form t = (p/(p−q)) e0^((p−q)/p) / β^(q/p)."""
    law = Ntsmc(ARM)
    target = np.array([0.0, 0.6, -0.3])
    e0 = 0.05
    q = target - np.array([0.0, e0, 0.0])
    v = np.array([0.0, (8.0 * e0) ** 0.6, 0.0])  # ė(0) = −(β e0)^(3/5)
    t_reach = (5 / 2) * e0**0.4 / 8.0**0.6
    ref = JointReference(target, np.zeros(3), np.zeros(3))
    dt, t, hist = 0.0005, 0.0, []
    while t < 2 * t_reach:
        cmd = law.update(JointState(q, v), ref, dt)
        q, v = ARM.step(q, v, cmd.torque_nm, dt)
        t += dt
        hist.append((t, target[1] - q[1]))
    hist = np.array(hist)
    assert abs(np.interp(t_reach, hist[:, 0], hist[:, 1])) < 0.03 * e0
    # Finite time, not exponential: at t/2 the surface still leaves (1/2)^(5/2) = 18 % of e0.
    assert np.interp(0.5 * t_reach, hist[:, 0], hist[:, 1]) == pytest.approx(0.5**2.5 * e0, rel=0.15)


def test_scalar_law_equals_the_array_form_within_1e_12():
    """The law runs per joint on plain floats; its array form (the paper's equations in numpy, as
    the law was written before issue 13) gives the same sliding variable and torque within 1e-12
    relative (numpy's SIMD power and BLAS product round differently from libm's pow and an
    in-order sum: a few ulp), over 2000 seeded states from 1e-6 to 10 rad/s errors, with exact
    zeros of ė among them."""
    rng = np.random.default_rng(5)
    law = Ntsmc(ARM)
    g = law.gains
    r = g.p / g.q
    for k in range(2000):
        q = rng.uniform(-1.5, 1.5, 3)
        qd = rng.normal(size=3)
        scale = 10.0 ** rng.uniform(-6, 1)
        rv = qd + rng.normal(size=3) * scale
        if k % 10 == 0:
            rv[k % 3] = qd[k % 3]   # ė = 0 exactly on one joint
        ref = JointReference(q + rng.normal(size=3) * scale, rv, rng.normal(size=3))
        cmd = law.update(JointState(q, qd), ref, 0.02)
        e, ed = ref.position_rad - q, ref.velocity_rad_s - qd
        s = e + np.sign(ed) * np.abs(ed) ** r / g.beta
        m, h = ARM.terms(q, qd)
        v = ref.acceleration_rad_s2 + g.beta / r * np.sign(ed) * np.abs(ed) ** (2.0 - r) \
            + g.zeta * np.minimum(np.maximum(s / g.boundary_layer_rad, -1.0), 1.0)
        u = np.clip(m @ v + h, -ARM.torque_limit_nm, ARM.torque_limit_nm)
        np.testing.assert_allclose(law.status().sliding_variable, s, rtol=1e-12, atol=1e-300)
        np.testing.assert_allclose(cmd.torque_nm, u, rtol=1e-12, atol=1e-15)
