"""Tracking metrics of a flown mission: per-axis RMS and max error, convergence time."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class TrackingMetrics:
    samples: int
    settle_s: float                      # samples before this mission time are excluded from RMS/max
    rms_m: tuple[float, float, float]    # per NED axis, after settle_s
    max_m: tuple[float, float, float]
    rms_norm_m: float                    # RMS of the 3-D error norm, after settle_s
    convergence_s: tuple[float, float, float]  # time after which |e| stays below band_m (NaN: never)
    band_m: float


def tracking_metrics(t_s: np.ndarray, ref: np.ndarray, est: np.ndarray, settle_s: float,
                     band_m: float = 0.1) -> TrackingMetrics:
    if len(t_s) == 0:
        nan3 = (math.nan, math.nan, math.nan)
        return TrackingMetrics(0, settle_s, nan3, nan3, math.nan, nan3, band_m)
    err = est - ref
    sel = t_s >= settle_s
    e = err[sel] if np.any(sel) else err
    rms = np.sqrt(np.mean(e**2, axis=0))
    mx = np.max(np.abs(e), axis=0)
    conv = []
    for k in range(3):
        outside = np.nonzero(np.abs(err[:, k]) >= band_m)[0]
        if len(outside) == 0:
            conv.append(float(t_s[0]))
        elif outside[-1] == len(t_s) - 1:
            conv.append(math.nan)
        else:
            conv.append(float(t_s[outside[-1] + 1]))
    return TrackingMetrics(int(len(t_s)), settle_s, tuple(float(x) for x in rms), tuple(float(x) for x in mx),  # type: ignore[arg-type]
                           float(np.sqrt(np.mean(np.sum(e**2, axis=1)))), tuple(conv), band_m)  # type: ignore[arg-type]
