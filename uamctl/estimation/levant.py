"""Levant's robust exact differentiator, discretized (Levant 1998, 2003).

Order ``n`` (1 or 2) for a signal ``f`` with ``|f^(n+1)| ≤ L``; errors ``σ = z0 − f``:

    n = 1:  ż0 = −λ1 L^(1/2) ⌈σ⌋^(1/2) + z1,           ż1 = −λ0 L sign(σ)
    n = 2:  ż0 = −λ2 L^(1/3) ⌈σ⌋^(2/3) + z1 =: v0,
            ż1 = −λ1 L^(1/2) ⌈z1 − v0⌋^(1/2) + z2 =: v1,   ż2 = −λ0 L sign(z2 − v1)

with Levant's gains ``λ0 = 1.1, λ1 = 1.5, λ2 = 2`` (Levant 2003, Int. J. Control 76). ``z1`` is
the velocity estimate. **Gain rule**: ``L`` must bound the (n+1)-th derivative of the true
signal — for joint positions with ``n = 1``, the largest joint acceleration the arm can reach
(``L = u_max / M_min`` is safe, a planned trajectory's ``max|q̈_d|`` times a margin is tighter).
Exact in finite time without noise; with noise of magnitude ``ε`` the velocity error is
``O(L^(1/(n+1)) ε^(n/(n+1)))`` (``O(√(Lε))`` for n = 1), and with sampling ``Δt`` it is
``O(L Δt)`` — a too-large ``L`` costs accuracy, a too-small one loses the signal.

Discretization: explicit Euler with the order-n Taylor terms for ``z0`` (``z0 += Δt v0 + Δt²/2
z2`` for n = 2), the simplest form that keeps the differentiator's homogeneity (Livne & Levant
2014 give the higher-order Taylor refinements). The state is initialised from the first sample
with zero derivatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from uamctl.config.schema import param
from uamctl.estimation.types import VelocityEstimate, check_measurement


@dataclass(frozen=True, slots=True, kw_only=True)
class LevantOptions:
    order: int = param(2, unit="", lo=1, hi=2, doc="differentiator order n (1: sign on z1, 2: smoother velocity)")
    lipschitz: float = param(30.0, unit="rad/s^(n+1)", lo=1e-9, hi=1e9, doc="L: bound of the (n+1)-th derivative of the signal")


def _sig(x: np.ndarray, a: float) -> np.ndarray:
    return np.sign(x) * np.abs(x) ** a


class LevantDifferentiator:
    name = "levant"

    def __init__(self, n: int, options: LevantOptions | None = None) -> None:
        self.n = n
        self.options = options or LevantOptions()
        self.reset()

    def reset(self) -> None:
        self._z: np.ndarray | None = None

    def update(self, position: ArrayLike, dt_s: float) -> VelocityEstimate:
        x = check_measurement(position, self.n, dt_s)
        if x is None or self._z is None:
            if x is not None:
                self._z = np.zeros((3, self.n))
                self._z[0] = x
                return VelocityEstimate(x, np.zeros(self.n), True)
            zero = np.zeros(self.n)
            return VelocityEstimate(zero if self._z is None else self._z[0].copy(), zero if self._z is None else self._z[1].copy(), False)
        L = self.options.lipschitz
        z0, z1, z2 = self._z
        e = z0 - x
        if self.options.order == 1:
            v0 = -1.5 * L**0.5 * _sig(e, 0.5) + z1
            v1 = -1.1 * L * np.sign(e)
            self._z[0] = z0 + dt_s * v0
            self._z[1] = z1 + dt_s * v1
        else:
            v0 = -2.0 * L ** (1.0 / 3.0) * _sig(e, 2.0 / 3.0) + z1
            v1 = -1.5 * L**0.5 * _sig(z1 - v0, 0.5) + z2
            v2 = -1.1 * L * np.sign(z2 - v1)
            self._z[0] = z0 + dt_s * v0 + 0.5 * dt_s * dt_s * z2
            self._z[1] = z1 + dt_s * v1
            self._z[2] = z2 + dt_s * v2
        return VelocityEstimate(self._z[0].copy(), self._z[1].copy(), True)
