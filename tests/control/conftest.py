"""Plants for the control tests: exact double integrators and a rigid body, time advanced by hand."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest

from uamctl.control.rotation import quat_multiply, quat_normalize
from uamctl.control.types import (
    AttitudeReference,
    AttitudeState,
    PositionReference,
    TranslationalState,
)


def simulate_position_axis(
    law,
    e0: float,
    de0: float,
    t_end_s: float,
    dt_s: float,
    disturbance: Callable[[float], float] = lambda t: 0.0,
) -> tuple[list[float], list[float], list[float]]:
    """x-axis double integrator ẍ = u + d under a position law (reference at the origin), exact
    zero-order-hold integration. Returns (t, e, u) sampled at the control rate."""
    x, v = e0, de0
    ref = PositionReference((0.0, 0.0, 0.0))
    ts, es, us = [0.0], [x], []
    t = 0.0
    n = int(round(t_end_s / dt_s))
    for _ in range(n):
        u = law.update(TranslationalState((x, 0.0, 0.0), (v, 0.0, 0.0)), ref, dt_s).acceleration_ned_m_s2[0]
        a = u + disturbance(t)
        x += v * dt_s + 0.5 * a * dt_s * dt_s
        v += a * dt_s
        t += dt_s
        ts.append(t)
        es.append(x)
        us.append(u)
    return ts, es, us


class RigidBody:
    """J ω̇ + ω × Jω = τ + τ_d, q̇ = ½ q ⊗ (0, ω); RK-free exact-enough small-step integration."""

    def __init__(self, inertia: tuple[float, float, float], q=(1.0, 0.0, 0.0, 0.0), w=(0.0, 0.0, 0.0)):
        self.j = inertia
        self.q = q
        self.w = list(w)

    def step(self, torque: tuple[float, float, float], dt_s: float) -> None:
        jx, jy, jz = self.j
        p, q, r = self.w
        ax = (torque[0] - (jz - jy) * q * r) / jx
        ay = (torque[1] - (jx - jz) * r * p) / jy
        az = (torque[2] - (jy - jx) * p * q) / jz
        self.w = [p + ax * dt_s, q + ay * dt_s, r + az * dt_s]
        wx, wy, wz = self.w
        n = math.sqrt(wx * wx + wy * wy + wz * wz)
        if n > 0.0:
            h = 0.5 * n * dt_s
            s = math.sin(h) / n
            self.q = quat_normalize(quat_multiply(self.q, (math.cos(h), wx * s, wy * s, wz * s)))

    def state(self, disturbance_torque=(0.0, 0.0, 0.0)) -> AttitudeState:
        return AttitudeState(self.q, (self.w[0], self.w[1], self.w[2]), disturbance_torque)


@pytest.fixture
def position_axis_sim():
    return simulate_position_axis


@pytest.fixture
def rigid_body():
    return RigidBody


def hold_reference() -> AttitudeReference:
    return AttitudeReference((1.0, 0.0, 0.0, 0.0))
