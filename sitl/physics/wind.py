"""Turbulent gusts: a seeded first-order Gauss-Markov (Ornstein-Uhlenbeck) process per NED axis.

The gust velocity ``g`` obeys ``dg = -g/T dt + σ·sqrt(2/T) dW``: zero mean, stationary standard
deviation ``σ`` and autocorrelation ``exp(-|τ|/T)`` — the same spectrum shape as the Dryden
model's longitudinal component, with ``T = L/V`` (turbulence length over airspeed). It is sampled
exactly (no discretisation error for any step): ``g ← φ·g + σ·sqrt(1-φ²)·N(0, 1)``,
``φ = exp(-dt/T)``. The random generator is passed in, so a run is reproducible from its seed.
"""

from __future__ import annotations

import math

import numpy as np


class GustProcess:
    """Three independent OU gust components (NED); ``update(dt_s)`` returns the new gust."""

    def __init__(self, sigma_m_s: float, time_constant_s: float, rng: np.random.Generator) -> None:
        self._rng = rng
        self.set_params(sigma_m_s, time_constant_s)
        self.gust_ned_m_s = np.zeros(3)

    def set_params(self, sigma_m_s: float, time_constant_s: float) -> None:
        if not (math.isfinite(sigma_m_s) and sigma_m_s >= 0.0):
            raise ValueError(f"gust sigma must be a finite value >= 0 m/s, got {sigma_m_s!r}")
        if not (math.isfinite(time_constant_s) and time_constant_s > 0.0):
            raise ValueError(f"gust time constant must be > 0 s, got {time_constant_s!r}")
        self.sigma_m_s = float(sigma_m_s)
        self.time_constant_s = float(time_constant_s)
        self._cached_dt = -1.0
        self._phi = self._drive = 0.0

    def reset(self) -> None:
        self.gust_ned_m_s = np.zeros(3)

    def update(self, dt_s: float) -> np.ndarray:
        if self.sigma_m_s == 0.0:
            return self.gust_ned_m_s
        if dt_s != self._cached_dt:
            self._phi = math.exp(-dt_s / self.time_constant_s)
            self._drive = self.sigma_m_s * math.sqrt(1.0 - self._phi * self._phi)
            self._cached_dt = dt_s
        self.gust_ned_m_s = self._phi * self.gust_ned_m_s + self._drive * self._rng.standard_normal(3)
        return self.gust_ned_m_s
