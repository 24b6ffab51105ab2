"""``seed004-fivebar``: Barghandan 2023's experiment — ABST-GSMC on a 5-bar parallel robot at 0.01 s.

The paper's experiment (its §5) runs the proposed law on a 5-bar robot at a 0.01 s sample time
with a task-space reference and reports that "the tracking action is fulfilled under 0.4 s" and
that "the error reached its minimum range in less than 0.5 s". The robot's numbers and the
reference's constants were lost in extraction; the plant (:mod:`uamctl.study.plant_fivebar`) and
the reference here are assumptions, listed in docs/references.md, so this study checks the
*claim's shape* on a plausible 5-bar, not the paper's numbers.

**Reference** (the paper's form has four constants, as a circle ``x = x0 + r cos ωt``,
``y = y0 + r sin ωt`` has): centre (0, 0.30) m, r = 50 mm, ω = π rad/s (a 2 s lap); the robot
starts at rest at the centre, 50 mm from the first reference point. Joint references by the
5-bar's inverse kinematics (derivatives by central differences).

**Sensors**: the active joints' encoders, quantized to 10 000 counts/rev (assumed; a 2500-line
quadrature encoder), velocity from the Kalman filter told that quantization. The experiment has
no added noise; the run is deterministic, so one run per row (no seeds to vary).

**Rows**: ``abstgsmc (paper reconstruction)``, ``abstgsmc (product)``, ``ansmc`` (defaults,
per-unit-inertia) and a joint PID placed on the home pose's lightest mode (ωn = 15 rad/s).
**Scores**: the task-space error (m): time into a 1 mm band, RMS after 0.5 s, peak; joint-space
RMS; torque IADU and saturation.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from uamctl.analysis.metrics import convergence_time, iadu, rms
from uamctl.control.arm.abstgsmc import PAPER_RECONSTRUCTION
from uamctl.control.arm.registry import make_arm_law
from uamctl.estimation.kalman import KalmanOptions, KalmanVelocity
from uamctl.study.arm_common import F64, ArmTrace, run_arm
from uamctl.study.base import StudyContext, StudyResult, Table, save_figure
from uamctl.study.plant_fivebar import (
    HOME_EE,
    HOME_Q,
    TORQUE_LIMIT_NM,
    FivebarModel,
    FivebarMujoco,
    forward_kinematics,
    inverse_kinematics,
)

DT_S = 0.01          # the paper's experiment
DURATION_S = 10.0
RADIUS_M = 0.05
OMEGA = math.pi
COUNTS_PER_REV = 10_000
BAND_M = 0.001
PAPER_TRACKING_S = 0.4
PAPER_MIN_ERROR_S = 0.5
TUNED_GAINS = Path(__file__).resolve().parent.parent / "data" / "seed004_fivebar_tuned_rows.toml"


def task_reference(t: float) -> F64:
    return HOME_EE + RADIUS_M * np.array([math.cos(OMEGA * t), math.sin(OMEGA * t)])


def joint_reference(t: float) -> tuple[F64, F64, F64]:
    h = 1e-3
    q0, qp, qm = (inverse_kinematics(task_reference(x)) for x in (t, t + h, t - h))
    return q0, (qp - qm) / (2 * h), (qp - 2 * q0 + qm) / (h * h)


def pid_gains(model: FivebarModel, omega_n: float) -> dict[str, float]:
    m, _h = model.terms(HOME_Q, np.zeros(2))
    m_min = float(np.min(np.linalg.eigvalsh(m)))
    kp = m_min * omega_n**2
    return {"kp": kp, "kd": 2 * m_min * omega_n, "ki": kp * omega_n / 10.0, "integral_limit_rad_s": 1.0}


def _quantize(q: F64) -> F64:
    tick = 2 * math.pi / COUNTS_PER_REV
    return np.round(q / tick) * tick


def study_rows() -> dict[str, tuple[str, dict[str, Any]]]:
    """The compared rows with the study's gains (the paper's Table 2 was lost: defaults, PID placed)."""
    return {
        "abstgsmc (paper reconstruction)": ("abstgsmc", dict(PAPER_RECONSTRUCTION)),
        "abstgsmc (product)": ("abstgsmc", {}),
        "ansmc": ("ansmc", {}),
        "pid": ("pid", pid_gains(FivebarModel(), 15.0)),
    }


def run_row(law_name: str, gains: Mapping[str, Any], duration_s: float) -> tuple[ArmTrace, F64, dict[str, float]]:
    """One run of a row: (trace, task-space error, the study's scores); the study and its tuning
    objective (:class:`uamctl.tune.paper_plants.PaperPlantObjective`) both run this."""
    model = FivebarModel()
    plant = FivebarMujoco()
    tick = 2 * math.pi / COUNTS_PER_REV
    est = KalmanVelocity(2, KalmanOptions(measurement_var=tick**2 / 12.0))
    tr = run_arm(make_arm_law(law_name, model, gains), plant, joint_reference, duration_s, dt_s=DT_S, q0_rad=HOME_Q,
                 measure=_quantize, estimator=est)
    if not tr.finite:
        inf = math.inf
        return tr, np.full((tr.t_s.size, 2), inf), {
            "task_convergence_time_s": inf, "task_rms_after_0.5s_m": inf, "task_peak_after_0.5s_m": inf}
    ee = np.array([forward_kinematics(q) for q in tr.q_rad])
    err = np.array([task_reference(float(t)) for t in tr.t_s]) - ee
    norm = np.linalg.norm(err, axis=1)
    after = tr.t_s >= PAPER_MIN_ERROR_S
    jr = np.atleast_1d(rms(tr.error_rad))
    m = {"task_convergence_time_s": float(convergence_time(tr.t_s, norm, BAND_M)),
         "task_rms_after_0.5s_m": float(np.sqrt(np.mean(norm[after] ** 2))) if after.any() else math.inf,
         "task_peak_after_0.5s_m": float(np.max(norm[after])) if after.any() else math.inf,
         "task_rms_x_m": float(rms(err[:, 0])), "task_rms_y_m": float(rms(err[:, 1])),
         "joint_rms_1_rad": float(jr[0]), "joint_rms_2_rad": float(jr[1]),
         "torque_iadu_nm": float(np.sum(np.atleast_1d(iadu(tr.t_s, tr.torque_nm)))),
         "saturated_fraction": float(np.mean(np.any(tr.saturated, axis=1))),
         "constraint_violation_m": plant.constraint_violation_m()}
    return tr, err, m


class Seed004Fivebar:
    name = "seed004-fivebar"
    title = "Barghandan 2023's experiment on a 5-bar parallel robot (assumed parameters, MuJoCo closed chain), 0.01 s"

    def run(self, ctx: StudyContext) -> StudyResult:
        t_start = time.perf_counter()
        duration = DURATION_S * ctx.duration_scale
        res = StudyResult(self.name, self.title,
                          "Barghandan 2023 (5-bar robot experiment, 0.01 s): tracking within 0.4 s, the error at its minimum "
                          "range within 0.5 s")
        from uamctl.tune.paper_plants import read_tuned

        base = study_rows()
        laws: dict[str, tuple[str, dict[str, Any]]] = dict(base)
        laws.update({f"{row} (tuned)": (base[row][0], g) for row, g in read_tuned(TUNED_GAINS, base).items()})
        traces: dict[str, tuple[ArmTrace, F64]] = {}
        for row, (law_name, gains) in laws.items():
            tr, err, metrics = run_row(law_name, gains, duration)
            if not tr.finite:
                res.notes.append(f"{row}: the MuJoCo state went non-finite at t = {tr.t_s[-1]:.2f} s")
            else:
                traces[row] = (tr, err)
            for k, v in metrics.items():
                res.put("experiment", row, k, v)
        m = res.metrics.get("experiment", {})
        res.tables.append(Table(
            "The paper's experiment claims beside ours (task space)",
            ("row", "paper: tracking (s)", f"ours: into {BAND_M * 1000:g} mm (s)", "ours: RMS |e| after 0.5 s (m)",
             "ours: peak |e| after 0.5 s (m)", "RMS e_x (m)", "RMS e_y (m)", "torque IADU (N·m)", "saturated"),
            tuple((row, PAPER_TRACKING_S if row.startswith("abstgsmc") else "—", *[m.get(row, {}).get(k, math.inf) for k in (
                "task_convergence_time_s", "task_rms_after_0.5s_m", "task_peak_after_0.5s_m", "task_rms_x_m", "task_rms_y_m",
                "torque_iadu_nm", "saturated_fraction")]) for row in laws),
            f"MuJoCo 5-bar (closed chain by a connect constraint; 0.5 ms physics, {DT_S * 1000:g} ms control), {duration:g} s, "
            f"encoders {COUNTS_PER_REV} counts/rev + Kalman velocity, torque limit ±{TORQUE_LIMIT_NM:g} N·m. Every robot "
            "parameter and the reference are assumed (the paper's were lost in extraction; docs/references.md)."))
        for row in laws:
            if row in m:
                ct = m[row]["task_convergence_time_s"]
                res.notes.append(f"{row}: task error into {BAND_M * 1000:g} mm at {ct:.3g} s"
                                 + (f" — the paper's 'under 0.4 s' {'reproduces' if ct < PAPER_TRACKING_S else 'does NOT reproduce'}"
                                    if row.startswith("abstgsmc") else "") + ".")
        if any(r.endswith("(tuned)") for r in laws):
            from uamctl.tune.gains_file import file_header as header

            res.notes.append("'(tuned)' rows: every compared row tuned with the same optimizer, budget and seed on this "
                             f"robot ({TUNED_GAINS.name}: " + " ".join(header(TUNED_GAINS)) + "). No 'paper gains' row: "
                             "the paper's Table 2 gains were lost in extraction.")
        else:
            res.notes.append(f"No '(tuned)' rows: {TUNED_GAINS.name} is missing (python -m uamctl.tune.paper_plants "
                             f"seed004-fivebar --out uamctl/data/{TUNED_GAINS.name} writes it).")
        if ctx.make_figures and traces:
            res.figures.append(_plot(ctx.out_dir / f"{self.name}.png", traces))
        res.notes.append(f"{len(laws)} rows in {time.perf_counter() - t_start:.1f} s.")
        return res


def _plot(path, traces: dict[str, tuple[ArmTrace, F64]]):  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7))
    first = next(iter(traces.values()))[0]
    ref = np.array([task_reference(float(t)) for t in first.t_s])
    axes[0, 0].plot(ref[:, 0], ref[:, 1], "k--", lw=1.0, label="desired")
    for name, (tr, err) in traces.items():
        ee = ref[: err.shape[0]] - err
        axes[0, 0].plot(ee[:, 0], ee[:, 1], lw=0.8, label=name)
        axes[0, 1].semilogy(tr.t_s, np.maximum(np.linalg.norm(err, axis=1), 1e-7), lw=0.8, label=name)
        axes[1, 0].plot(tr.t_s, tr.torque_nm[:, 0], lw=0.6, label=name)
        axes[1, 1].plot(tr.t_s, tr.torque_nm[:, 1], lw=0.6, label=name)
    axes[0, 0].set_aspect("equal")
    axes[0, 0].set_xlabel("x (m)")
    axes[0, 0].set_ylabel("y (m)")
    axes[0, 1].set_ylabel("|e| task (m)")
    axes[1, 0].set_ylabel("u1 (N·m)")
    axes[1, 1].set_ylabel("u2 (N·m)")
    for a in axes.ravel():
        a.grid(True, lw=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle("Barghandan 2023's 5-bar experiment (assumed robot): tracking, task error, control signals", fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.07, top=0.92, wspace=0.25, hspace=0.25)
    return save_figure(fig, path, dpi=80)
