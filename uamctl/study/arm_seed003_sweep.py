"""González-Rodríguez 2022's chattering claim as a sample-time sweep: the sign law at Δt = 0.5 … 5 ms.

The paper's §5 says its simulations showed little chattering "because the velocity was taken
directly from the model", while on the hardware "the sample time of the SDEI [5 ms] induced
numerical errors in the sliding surface" through the backward-Euler differentiator (its eq. 36),
and that shorter sample times or better differentiators would reduce it. It does not give its
simulation's step, nor chattering numbers (its Figs. 15-16 are plots). The sweep separates the
two causes: every case is run at every sample time.

Cases (the law always sees its inputs once per Δt, its torque held for Δt):

* ``simulation``: the exact MuJoCo position and velocity (what the paper's simulation fed the law);
* ``encoder + <estimator>``: the position quantised to the XL430's 4096 ticks per turn and the
  velocity from backward Euler (the paper's hardware at Δt = 5 ms), the Kalman filter or Levant's
  differentiator (ours, not the paper's).

Indices per joint: IADU ``Σ|Δu|`` (N·m, the study's chattering index), the torque's sign flips
per second, and the **joint vibration**: RMS of the true joint velocity minus its centred moving
average over 25 ms (the velocity content above ≈ 40 Hz, where tracking an LSPB puts none),
edges of one window dropped.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uamctl.analysis.metrics import iadu
from uamctl.control.arm.registry import make_arm_law
from uamctl.estimation.backward_euler import BackwardEuler
from uamctl.estimation.kalman import ENCODER_TICK_RAD, KalmanVelocity
from uamctl.estimation.levant import LevantDifferentiator
from uamctl.model.arm_plant import ServoArm
from uamctl.study.arm_common import F64, ArmTrace, Disturbance, MujocoArm, Reference, run_arm
from uamctl.study.base import save_figure

SWEEP_DT_S = (0.0005, 0.001, 0.002, 0.005)
VIBRATION_WINDOW_S = 0.025
SIMULATION = "simulation (true velocity, exact position)"
ESTIMATORS: dict[str, Callable[[int], Any]] = {
    "encoder + backward euler": BackwardEuler,
    "encoder + kalman": KalmanVelocity,
    "encoder + levant": LevantDifferentiator,
}
CASES = (SIMULATION, *ESTIMATORS)


@dataclass(frozen=True, slots=True)
class SweepRow:
    case: str
    sample_time_s: float
    iadu_nm: tuple[float, ...]
    flips_per_s: tuple[float, ...]
    vibration_rad_s: tuple[float, ...]
    rms_error_rad: tuple[float, ...]
    finite: bool

    @property
    def iadu_sum_nm(self) -> float:
        return float(sum(self.iadu_nm))

    @property
    def vibration_mean_rad_s(self) -> float:
        return float(np.mean(self.vibration_rad_s))


def quantise_encoder(q_rad: F64) -> F64:
    return np.round(q_rad / ENCODER_TICK_RAD) * ENCODER_TICK_RAD


def vibration_rad_s(trace: ArmTrace, dt_s: float, window_s: float = VIBRATION_WINDOW_S) -> F64:
    """Per joint: RMS of the true velocity minus its centred moving average over ``window_s``."""
    w = max(3, int(round(window_s / dt_s)) | 1)  # odd: centred
    v = trace.velocity_rad_s
    if v.shape[0] <= 2 * w:
        raise ValueError(f"run too short for the vibration index: {v.shape[0]} samples, need > {2 * w}")
    kernel = np.ones(w) / w
    hp = np.column_stack([v[:, j] - np.convolve(v[:, j], kernel, mode="same") for j in range(v.shape[1])])
    return np.sqrt(np.mean(hp[w:-w] ** 2, axis=0))


def sample_time_sweep(model: ServoArm, plant: MujocoArm, reference: Reference, duration_s: float, *,
                      disturbance: Disturbance | None = None, sample_times_s: tuple[float, ...] = SWEEP_DT_S,
                      cases: tuple[str, ...] = CASES) -> tuple[SweepRow, ...]:
    """The pure sign law (τ0 = supply) in every case at every sample time, on ``plant``
    (whose physics step must divide every sample time)."""
    rows = []
    for dt in sample_times_s:
        n_sub = dt / plant.timestep_s
        if abs(n_sub - round(n_sub)) > 1e-9 or round(n_sub) < 1:
            raise ValueError(f"sample time {dt} s is not a multiple of the physics step {plant.timestep_s} s")
        for case in cases:
            est = None if case == SIMULATION else ESTIMATORS[case](model.n_joints)
            tr = run_arm(make_arm_law("smc", model, {}), plant, reference, duration_s, dt_s=dt,
                         disturbance=disturbance, measure=None if est is None else quantise_encoder, estimator=est)
            span_s = float(tr.t_s[-1] - tr.t_s[0])
            flips = np.sum(np.diff(np.sign(tr.torque_nm), axis=0) != 0, axis=0) / span_s
            rows.append(SweepRow(case, dt, tuple(float(x) for x in np.atleast_1d(iadu(tr.t_s, tr.torque_nm))),
                                 tuple(float(x) for x in flips), tuple(float(x) for x in vibration_rad_s(tr, dt)),
                                 tuple(float(x) for x in np.sqrt(np.mean(tr.error_rad ** 2, axis=0))), tr.finite))
    return tuple(rows)


def plot_sweep(path: Path, title: str, rows: tuple[SweepRow, ...]) -> Path:
    """IADU Σ, joint vibration and sign flips per second against the sample time, one line per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(15, 4.6))
    panels = ((lambda r: r.iadu_sum_nm, "IADU Σ|Δu|, joints summed (N·m)"),
              (lambda r: r.vibration_mean_rad_s, "joint vibration RMS, mean of joints (rad/s)"),
              (lambda r: float(np.mean(r.flips_per_s)), "torque sign flips per second (mean)"))
    for ax, (value, ylabel) in zip(axes, panels, strict=True):
        for case in dict.fromkeys(r.case for r in rows):
            sel = [r for r in rows if r.case == case]
            ax.plot([r.sample_time_s * 1e3 for r in sel], [value(r) for r in sel], "o-", label=case)
        paper_hw = [r for r in rows if r.case == "encoder + backward euler" and abs(r.sample_time_s - 0.005) < 1e-12]
        for r in paper_hw:
            ax.plot(r.sample_time_s * 1e3, value(r), "k*", ms=14, zorder=5,
                    label="the paper's hardware (5 ms, backward Euler)")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ticks = sorted({r.sample_time_s * 1e3 for r in rows})
        ax.set_xticks(ticks, [f"{x:g}" for x in ticks])
        ax.minorticks_off()
        ax.set_xlabel("sample time Δt (ms)")
        ax.set_ylabel(ylabel)
        ax.grid(True, which="both", alpha=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title)
    fig.subplots_adjust(left=0.06, right=0.98, bottom=0.12, top=0.9, wspace=0.3)  # tight_layout costs seconds
    return save_figure(fig, path, dpi=90)
