"""Shared per-step bookkeeping of the arm laws (errors, input guard, saturation counting)."""

from __future__ import annotations

import numpy as np

from uamctl.control.arm.types import FloatArray, JointReference, JointState


def sig(x: FloatArray, a: float) -> FloatArray:
    """⌈x⌋^a = |x|^a·sign(x), elementwise (0 at 0 for every a ≥ 0)."""
    return np.sign(x) * np.abs(x) ** a


def unit_sat(x: FloatArray) -> FloatArray:
    """sat(x) = x clamped to [−1, 1], elementwise (np.clip costs ~4x more on 3-vectors)."""
    return np.minimum(np.maximum(x, -1.0), 1.0)


def errors(state: JointState, reference: JointReference, n: int) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, bool]:
    """(q, q̇, e = q_d − q, ė = q̇_d − q̇, finite). Shapes are checked: a wrong one is our bug."""
    q = np.asarray(state.position_rad, dtype=float)
    qd = np.asarray(state.velocity_rad_s, dtype=float)
    r = np.asarray(reference.position_rad, dtype=float)
    rd = np.asarray(reference.velocity_rad_s, dtype=float)
    rdd = np.asarray(reference.acceleration_rad_s2, dtype=float)
    if not (q.shape == qd.shape == r.shape == rd.shape == rdd.shape == (n,)):
        raise ValueError(
            f"joint state and reference must all have shape ({n},), got "
            f"{q.shape}, {qd.shape}, {r.shape}, {rd.shape}, {rdd.shape}"
        )
    finite = bool(np.isfinite(np.concatenate((q, qd, r, rd, rdd))).all())
    return q, qd, r - q, rd - qd, finite


def check_dt(dt_s: float) -> None:
    if not (dt_s > 0.0 and np.isfinite(dt_s)):
        raise ValueError(f"dt_s must be a positive finite number of seconds, got {dt_s!r}")
