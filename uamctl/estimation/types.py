"""Contract of the velocity estimators: ``update(position, dt_s) -> VelocityEstimate``, ``reset()``.

Each takes the latest position sample of ``n`` channels (joints or axes) and the time since the
previous sample (time is an argument: no clock inside). A non-finite sample or ``dt_s`` is
skipped (``valid=False``, state unchanged): one bad reading must not poison the filter.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

F64 = NDArray[np.float64]


@dataclass(frozen=True, slots=True, eq=False)
class VelocityEstimate:
    position: F64
    velocity: F64
    valid: bool = True


def check_measurement(position: ArrayLike, n: int, dt_s: float) -> F64 | None:
    x = np.asarray(position, dtype=float)
    if x.shape != (n,):
        raise ValueError(f"expected {n} position channels, got shape {x.shape}")
    if not (math.isfinite(dt_s) and dt_s > 0.0) or not np.all(np.isfinite(x)):
        return None
    return x
