"""``seed002-mobman``: Mobman-NTSMC on its own plant — NTSMC vs CTC vs PID on the 7-DOF mobile manipulator, task space.

The plant is the paper's Table 1 machine as a MuJoCo model (:mod:`uamctl.study.plant_mobman`);
the laws run on its 7 joints with the paper's published gains (NTSMC q = 3, p = 5, β = 8,
ζ = 15, Φ = 0.009; CTC K1 = 4.56, K2 = 6.32; PID KP = 6.5, KI = 3.5, KD = 1.25, no
anti-windup bound as in the paper) and with the nominal model (no payload, nominal masses).
Scores are the paper's: RMS, IAE and ITAE of the **task-space** end-effector error in x, y, z
(metres), over the paper's duration.

**Duration.** The paper does not state it; its Table 2 does: for a roughly steady error,
``ITAE/IAE ≈ T/2``, and the nine pairs give T = 867-1046 s for LPID and CTC (NTSMC's error is
not steady: 449-933 s), so the run is 900 s.

**Trajectory** (the paper's "multipart" path is only drawn): a pick-and-place cycle — the base
drives a figure eight (1.5 m × 1.0 m, 300 s a loop, at most 0.04 m/s) while the lift, turret
and both pitch joints move sinusoidally with periods of 60-90 s; it starts and ends at rest at
the starting point (every component is periodic in 900 s).

**Conditions.** ``table2``: the paper's 2 kg payload at the end effector (unknown to the laws)
and its disturbance ``[5 cos ω_d t, 5 sin ω_d t, 5 cos ω_d t]`` N at the end effector with
ω_d = 1 rad/s; ``uncertain``: 2.5 kg, ω_d = 2 rad/s and every body's mass and inertia +40 %
(the paper's sweep corners). Deterministic: one run each (no noise in the paper's Table 2 run).
The "on our vehicle" rows are ``seed002-arm`` (the same laws on our XL430 arm, joint space).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import numpy as np

from uamctl.analysis.metrics import iadu, iae, itae, rms
from uamctl.control.arm.registry import make_arm_law
from uamctl.study.arm_common import F64, ArmTrace, run_arm
from uamctl.study.base import StudyContext, StudyResult, Table, save_figure
from uamctl.study.paper import SEED002_TABLE2
from uamctl.study.plant_mobman import JOINTS, LIMITS, PAYLOAD_KG, MobmanModel, MobmanMujoco

DURATION_S = 900.0
DT_S = 0.005
DIST_N = 5.0
LAWS: dict[str, tuple[str, dict[str, float]]] = {
    "ntsmc": ("ntsmc", {}),
    "ctc": ("ctc", {}),
    "pid": ("pid", {"integral_limit_rad_s": 1e3}),  # the paper's PID has no anti-windup bound
    # not the paper's: the switching gain an unknown 2 kg payload needs on this plant (ζ is an
    # acceleration; 15 rad/s² through link 2's inertia is less than the payload's gravity torque)
    "ntsmc (ζ=100)": ("ntsmc", {"zeta": 100.0}),
}
CONDITIONS: dict[str, tuple[float, float, float]] = {
    # name -> (payload kg, ω_d rad/s, mass scale)
    "table2": (PAYLOAD_KG, 1.0, 1.0),
    "uncertain": (2.5, 2.0, 1.4),
}
# figure-eight base, sinusoidal arm: (offset, amplitude, period s, phase) per joint
_PATH = (
    (0.0, 1.5, 300.0, 0.0),          # x (m)
    (0.0, 1.0, 150.0, 0.0),          # y (m)
    (0.0, 0.5, 450.0, 0.0),          # ψ (rad)
    (0.25, 0.15, 60.0, 0.0),         # d1 (m)
    (0.0, 0.6, 90.0, 0.0),           # θ2 (rad)
    (0.3, 0.4, 75.0, 0.0),           # θ3 (rad)
    (-0.6, 0.4, 60.0, math.pi / 2),  # θ4 (rad)
)


def reference(t: float) -> tuple[F64, F64, F64]:
    """Joint reference: ``c + a sin(2π t/T + φ)`` per joint, started and ended at rest by a
    raised-cosine window on the motion over the first and last 10 s."""
    c = np.array([p[0] for p in _PATH])
    a = np.array([p[1] for p in _PATH])
    w = np.array([2 * math.pi / p[2] for p in _PATH])
    ph = np.array([p[3] for p in _PATH])
    s, co = np.sin(w * t + ph), np.cos(w * t + ph)
    s0 = np.sin(ph)
    # motion m(t) = a (sin(wt+φ) − sin φ), windowed by g(t) (0 → 1 in 10 s, 1 → 0 in the last 10 s)
    m, md, mdd = a * (s - s0), a * w * co, -a * w**2 * s
    g, gd, gdd = _window(t)
    return c + a * s0 + g * m, gd * m + g * md, gdd * m + 2 * gd * md + g * mdd


def _window(t: float, ramp: float = 10.0, end: float = DURATION_S) -> tuple[float, float, float]:
    def up(x: float) -> tuple[float, float, float]:
        if x <= 0:
            return 0.0, 0.0, 0.0
        if x >= ramp:
            return 1.0, 0.0, 0.0
        k = math.pi / ramp
        return 0.5 - 0.5 * math.cos(k * x), 0.5 * k * math.sin(k * x), 0.5 * k * k * math.cos(k * x)
    a, ad, add = up(t)
    b, bd, bdd = up(end - t)
    return a * b, ad * b - a * bd, add * b - 2 * ad * bd + a * bdd


def _disturbance(omega: float) -> Callable[[float], F64]:
    def d(t: float) -> F64:
        c, s = math.cos(omega * t), math.sin(omega * t)
        return DIST_N * np.array([c, s, c])
    return d


class Seed002Mobman:
    name = "seed002-mobman"
    title = "Mobman-NTSMC on its mobile manipulator (Table 1, MuJoCo): NTSMC vs CTC vs PID, task-space error over 900 s"

    def run(self, ctx: StudyContext) -> StudyResult:
        t_start = time.perf_counter()
        model = MobmanModel()
        duration = DURATION_S * ctx.duration_scale
        res = StudyResult(self.name, self.title,
                          "Mobman-NTSMC (7-DOF mobile manipulator, simulation): Table 2, RMS/IAE/ITAE of the task-space "
                          "error in x, y, z; NTSMC ≪ CTC < PID")
        traces: dict[str, dict[str, tuple[ArmTrace, F64]]] = {}
        for cond, (payload, omega, scale) in CONDITIONS.items():
            plant = MobmanMujoco(payload_kg=payload, mass_scale=scale)
            traces[cond] = {}
            for row, (law_name, gains) in LAWS.items():
                cpu0 = time.process_time()
                tr = run_arm(make_arm_law(law_name, model, gains), plant, reference, duration, dt_s=DT_S,
                             disturbance=_disturbance(omega))
                res.put(cond, row, "cpu_time_s", time.process_time() - cpu0)
                if not tr.finite:
                    res.notes.append(f"{cond}/{row}: the MuJoCo state went non-finite at t = {tr.t_s[-1]:.1f} s")
                    for k in ("rms", "iae", "itae"):
                        for ax in "xyz":
                            res.put(cond, row, f"{k}_{ax}", math.inf)
                    continue
                ee_err = np.array([model.end_effector(qd) - model.end_effector(q) for qd, q in zip(tr.q_des_rad, tr.q_rad, strict=True)])
                traces[cond][row] = (tr, ee_err)
                r, a, it = (np.atleast_1d(f) for f in (rms(ee_err), iae(tr.t_s, ee_err), itae(tr.t_s, ee_err)))
                for j, ax in enumerate("xyz"):
                    res.put(cond, row, f"rms_{ax}", r[j])
                    res.put(cond, row, f"iae_{ax}", a[j])
                    res.put(cond, row, f"itae_{ax}", it[j])
                res.put(cond, row, "max_abs_error_m", float(np.max(np.abs(ee_err))))
                res.put(cond, row, "saturated_fraction", float(np.mean(np.any(tr.saturated, axis=1))))
                res.put(cond, row, "iadu_sum", float(np.sum(np.atleast_1d(iadu(tr.t_s, tr.torque_nm)))))
                for j, name in enumerate(JOINTS):
                    res.put(cond, row, f"rms_joint_{name}", float(np.atleast_1d(rms(tr.error_rad))[j]))
        cols = ("source", "law", "RMS x", "IAE x", "ITAE x", "RMS y", "IAE y", "ITAE y", "RMS z", "IAE z", "ITAE z")
        rows: list[tuple[object, ...]] = []
        for law in ("pid", "ctc", "ntsmc"):
            p = SEED002_TABLE2[law]  # the paper's rows
            rows.append(("paper Table 2", law, *[v for j in range(3) for v in (p["rms"][j], p["iae"][j], p["itae"][j])]))
        for cond in CONDITIONS:
            for law in LAWS:
                m = res.metrics.get(cond, {}).get(law, {})
                rows.append((f"ours: {cond}", law, *[m.get(f"{k}_{ax}", math.inf) for ax in "xyz" for k in ("rms", "iae", "itae")]))
        tuned_cost = _tuned_cost(res, duration)
        rows.append(("tuned", "not run", *["—"] * 9))
        res.tables.append(Table(
            "Mobman-NTSMC Table 2 beside ours, on the paper's plant (task space, m)", cols, tuple(rows),
            f"Ours: MuJoCo model of Table 1, {DT_S * 1000:g} ms control, 1 ms physics, {duration:g} s; the paper's gains; "
            f"table2 = 2 kg payload + 5 N at ω_d = 1 rad/s at the end effector; uncertain = 2.5 kg, ω_d = 2 rad/s, masses "
            "+40 %. IAE in m·s, ITAE in m·s²."))
        res.tables.append(Table(
            "Joint-space RMS and actuator use (table2)",
            ("law", *[f"RMS {j}" for j in JOINTS], "saturated", "max |e| task (m)"),
            tuple((law, *[res.metrics["table2"].get(law, {}).get(f"rms_joint_{j}", math.inf) for j in JOINTS],
                   res.metrics["table2"].get(law, {}).get("saturated_fraction", math.inf),
                   res.metrics["table2"].get(law, {}).get("max_abs_error_m", math.inf)) for law in LAWS),
            "Joint RMS in m (x, y, d1) and rad; 'saturated' = fraction of steps with some input at its assumed limit "
            f"({', '.join(f'{j} {v:g}' for j, v in zip(JOINTS, LIMITS, strict=True))})."))
        t2 = res.metrics["table2"]
        paper = {law: SEED002_TABLE2[law]["rms"] for law in ("ntsmc", "ctc", "pid")}
        for law in paper:
            if law in t2 and "rms_x" in t2[law]:
                ours = [t2[law][f"rms_{ax}"] for ax in "xyz"]
                res.notes.append(f"{law}: RMS x/y/z ours {ours[0]:.3g} / {ours[1]:.3g} / {ours[2]:.3g} m vs the paper's "
                                 f"{paper[law][0]:.3g} / {paper[law][1]:.3g} / {paper[law][2]:.3g} m (ratio "
                                 + " / ".join(f"{o / p_:.2g}" for o, p_ in zip(ours, paper[law], strict=True)) + ").")
        ranks = {c: sorted(("ntsmc", "ctc", "pid"), key=lambda k: float(np.mean([res.metrics[c].get(k, {}).get(f"rms_{ax}", math.inf) for ax in "xyz"])))
                 for c in CONDITIONS}
        for c, order in ranks.items():
            res.notes.append(f"{c}: ranking by mean task RMS {' < '.join(order)} (the paper's: ntsmc < ctc < pid) — "
                             + ("reproduces." if order == ["ntsmc", "ctc", "pid"] else "does NOT reproduce."))
        if ctx.make_figures:
            res.figures.append(_plot(ctx.out_dir / f"{self.name}_table2.png", traces["table2"],
                                     "Mobman-NTSMC on its Table 1 plant: task-space error (table2 condition)"))
        res.notes.append(tuned_cost)
        res.notes.append(f"{len(CONDITIONS)} conditions × {len(LAWS)} laws in {time.perf_counter() - t_start:.1f} s.")
        return res


TUNE_EVALUATIONS = 37   # the budget of the other paper-plant tunings (uamctl.tune.paper_plants: 6 generations x 6, + the start)


def _tuned_cost(res: StudyResult, duration_s: float) -> str:
    """Why there is no 'tuned' row, with the cost of one evaluation measured in this run."""
    t2 = res.metrics.get("table2", {})
    per = {law: t2[law]["cpu_time_s"] * DURATION_S / duration_s for law in ("ntsmc", "ctc", "pid") if law in t2}
    total = sum(per.values()) * TUNE_EVALUATIONS
    return ("'tuned' row: not run (unaffordable today on this 2-core machine shared by five jobs). One evaluation is one "
            f"{DURATION_S:g} s run of the table2 condition: "
            + ", ".join(f"{law} {c:.0f} CPU-s" for law, c in per.items())
            + f" (measured in this run{'' if duration_s >= DURATION_S else f', scaled from its {duration_s:g} s'}); an equal "
            f"{TUNE_EVALUATIONS}-evaluation budget for the three laws is {total:.0f} CPU-s ({total / 60:.0f} CPU-min). "
            "No 'paper gains' gap: the rows above are the paper's published gains.")


def _plot(path, runs: dict[str, tuple[ArmTrace, F64]], title: str):  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(11, 9), sharex=True)
    for name, (tr, err) in runs.items():
        for j, ax in enumerate("xyz"):
            axes[j].plot(tr.t_s, err[:, j] * 1000, lw=0.6, label=name)
            axes[j].set_ylabel(f"e_{ax} (mm)")
        axes[3].plot(tr.t_s, np.linalg.norm(err, axis=1) * 1000, lw=0.6, label=name)
    axes[3].set_ylabel("|e| (mm)")
    axes[3].set_xlabel("t (s)")
    for a in axes:
        a.grid(True, lw=0.3)
    axes[0].legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.08, right=0.98, bottom=0.06, top=0.93, hspace=0.1)
    return save_figure(fig, path, dpi=80)
