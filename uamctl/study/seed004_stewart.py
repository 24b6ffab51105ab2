"""``seed004-stewart``: Barghandan 2023 on its own plant — ABST-GSMC vs ANSMC vs six-channel PID on the Stewart platform.

The plant is the paper's Appendix B platform as a MuJoCo model with closed kinematic chains
(:mod:`uamctl.study.plant_stewart`); the laws' model is the paper's nominal one (the platform
alone, Appendix A; :class:`uamctl.model.stewart.StewartModel`), so the legs' mass (assumed
0.5 kg per cylinder and per piston) is an unmodelled dynamic, as in the paper.

**Rows** (docs/references.md says why each exists):

* ``abstgsmc (paper reconstruction)`` — the nonlinear (terminal) surface made global and the
  super-twisting pair in place of ``K sign(σ)`` (:data:`uamctl.control.arm.abstgsmc.PAPER_RECONSTRUCTION`);
* ``abstgsmc (product)`` — the law the product ships (linear surface, super-twisting added on top
  of the adaptive/barrier ``K sign(σ)``);
* ``ansmc`` — the paper's comparator as reconstructed (:mod:`uamctl.control.arm.ansmc`);
* ``pid (six-channel)`` — one PID per leg on the leg length (the paper's "six-channel PID").

Gains: the paper's GA-tuned gains (its Table 1) were lost in extraction, so there is no
"paper gains" row. The SMC laws run their per-unit-inertia defaults (the same λ = 15 s⁻¹,
k = 10 s⁻¹ as on the arm); the PID is designed for this plant by pole placement on the
lightest mode of the home-pose leg-space inertia (a double pole at ωn = 45 rad/s, ki = kp·ωn/10;
:func:`pid_gains` says why the lightest mode and why that ωn):
a design, not a search, so no law here is tuned more than another.

**Conditions.** ``noise``: Gaussian noise of variance 0.0005 (the paper's) on each measured *leg
length* (the platform's sensors are on its actuators), sampled at 5 ms (the paper's); the
pose-space laws see the forward kinematics of the noisy lengths, and every law's velocity is the
Kalman filter's (:class:`uamctl.estimation.kalman.KalmanVelocity` told that variance).
``noise_free``: true pose and velocity. ``StudyContext.seeds`` seeds (the noise draws; ``uamctl
study``'s default 10); per row the mean over seeds with a percentile-bootstrap 95 % CI
(:func:`uamctl.analysis.metrics.bootstrap_ci`).

**Trajectory** (the paper's is only in its Fig. 5, lost): pose sinusoids about the home pose,
started from home, so the run starts with an error of 40 mm in x, 30 mm in z and 0.08 rad in β.
**Scores**, all on the true pose: convergence time into a 0.02 band (m, rad; the slowest
coordinate), RMS per coordinate, second-half RMS, leg-force IADU and saturation. The paper:
error to zero in < 1.5 s (proposed), 3 s (ANSMC), never (PID).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from uamctl.analysis.metrics import bootstrap_ci, convergence_time, iadu, rms
from uamctl.control.arm.abstgsmc import PAPER_RECONSTRUCTION
from uamctl.control.arm.registry import make_arm_law
from uamctl.estimation.kalman import KalmanOptions, KalmanVelocity
from uamctl.model.stewart import StewartGeometry, StewartModel
from uamctl.study.arm_common import F64, ArmTrace, run_arm
from uamctl.study.base import StudyContext, StudyResult, Table, save_figure
from uamctl.study.paper import SEED004_CONVERGENCE_S
from uamctl.study.plant_stewart import FORCE_LIMIT_N, LEG_PART_MASS_KG, StewartMujoco

NOISE_VAR = 0.0005
# the two readings of the paper's "variance 0.0005": SI (m², rad²) and the unit of its Table 3 (mm²)
NOISE_CONDITIONS = {"noise": NOISE_VAR, "noise_mm2": NOISE_VAR * 1e-6}
BAND = 0.02
DURATION_S = 10.0
DT_S = 0.005
AMPLITUDE = np.array([0.04, 0.04, 0.03, 0.08, 0.08, 0.10])
OMEGA = np.array([1.0, 1.0, 1.5, 1.0, 1.0, 0.8])
PHASE = np.array([math.pi / 2, 0.0, math.pi / 2, 0.0, math.pi / 2, 0.0])
COORDS = ("x", "y", "z", "alpha", "beta", "gamma")
TUNED_GAINS = Path(__file__).resolve().parent.parent / "data" / "seed004_stewart_tuned_rows.toml"
PID_OMEGA_N = 45.0  # rad/s on the lightest leg-space mode (pid_gains says why)
CT = "convergence_time_s"
LAWS: dict[str, tuple[str, dict[str, object], str]] = {
    # row -> (law, gains, space)
    "abstgsmc (paper reconstruction)": ("abstgsmc", dict(PAPER_RECONSTRUCTION), "pose"),
    "abstgsmc (product)": ("abstgsmc", {}, "pose"),
    "ansmc": ("ansmc", {}, "pose"),
    "pid (six-channel)": ("pid", {}, "legs"),
}


def pose_reference(home: F64) -> Callable[[float], tuple[F64, F64, F64]]:
    def ref(t: float) -> tuple[F64, F64, F64]:
        a = OMEGA * t + PHASE
        return home + AMPLITUDE * np.sin(a), AMPLITUDE * OMEGA * np.cos(a), -AMPLITUDE * OMEGA**2 * np.sin(a)
    return ref


def leg_reference(geometry: StewartGeometry, pose_ref: Callable[[float], tuple[F64, F64, F64]]
                  ) -> Callable[[float], tuple[F64, F64, F64]]:
    """Leg lengths of the pose reference (inverse kinematics) with ``l̇ = J q̇`` and ``l̈`` by a central difference of ``l̇``."""
    def rate(t: float) -> F64:
        p, v, _a = pose_ref(t)
        return geometry.jacobian(p) @ v

    def ref(t: float) -> tuple[F64, F64, F64]:
        p, v, _a = pose_ref(t)
        h = 1e-4
        return geometry.leg_lengths(p), geometry.jacobian(p) @ v, (rate(t + h) - rate(t - h)) / (2 * h)
    return ref


def pid_gains(geometry: StewartGeometry, omega_n: float) -> dict[str, float]:
    """PID per leg by pole placement on the lightest mode of the home-pose leg-space inertia ``J⁻ᵀ M J⁻¹``.

    The leg-space inertia is far from diagonal (eigenvalues 4.0 to 316 kg at home): gains placed on
    its mean diagonal (125 kg) make the light modes unstable at the 5 ms sample time (measured:
    0.2 m RMS), so the lightest mode gets the double pole at ``ωn`` and the heavy ones are slower —
    the coupling a per-leg PID cannot undo (the paper's case against PID). Too soft a leg loses
    to gravity's negative stiffness of the raised platform: on 3 s of this study's trajectory,
    noise-free, ``ωn`` = 15 rad/s diverges (the legs leave the workspace at 2 s), 30 rad/s gives
    0.20 m RMS in x, 45 rad/s 0.11 m (the study's choice, :data:`PID_OMEGA_N`)."""
    home = geometry.home
    m, _h = geometry.dynamics(home, np.zeros(6))
    ji = np.linalg.inv(geometry.jacobian(home))
    m_leg = float(np.min(np.linalg.eigvalsh(ji.T @ m @ ji)))
    kp = m_leg * omega_n**2
    ki = kp * omega_n / 10.0
    # the integral must be able to carry a leg's static load (the platform's weight share and the leg's own)
    load = geometry.mass_kg * geometry.gravity_m_s2 / 6.0 * 1.5
    return {"kp": kp, "kd": 2.0 * m_leg * omega_n, "ki": ki, "integral_limit_rad_s": load / ki}


def _noise_measure(rng: np.random.Generator, geometry: StewartGeometry, space: str, var: float) -> Callable[[F64], F64]:
    sigma = math.sqrt(var)
    last = [geometry.home]

    def measure(q: F64) -> F64:
        if space == "legs":
            return q + rng.normal(0.0, sigma, 6)
        lengths = geometry.leg_lengths(q) + rng.normal(0.0, sigma, 6)
        try:
            last[0] = geometry.forward_kinematics(lengths, last[0])
        except (ValueError, np.linalg.LinAlgError):
            pass  # keep the last pose the lengths gave (a real FK would also hold its last solution)
        return last[0]
    return measure


def _pose_trace(tr: ArmTrace, geometry: StewartGeometry, pose_ref: Callable[[float], tuple[F64, F64, F64]]) -> tuple[F64, F64]:
    """(true pose, true pose error) of a leg-space run, by forward kinematics of its true leg lengths."""
    pose = np.empty_like(tr.q_rad)
    guess = geometry.home
    for k in range(tr.q_rad.shape[0]):
        try:
            guess = geometry.forward_kinematics(tr.q_rad[k], guess)
        except (ValueError, np.linalg.LinAlgError):
            pose[k:] = math.inf  # the legs left the workspace: the run is lost from here
            break
        pose[k] = guess
    err = np.array([pose_ref(float(t))[0] for t in tr.t_s]) - pose
    return pose, err


def _plants(geometry: StewartGeometry) -> dict[str, StewartMujoco]:
    return {"pose": StewartMujoco(geometry, space="pose"), "legs": StewartMujoco(geometry, space="legs")}


def run_row(geometry: StewartGeometry, model: StewartModel, plants: dict[str, StewartMujoco], law_name: str,
            gains: Mapping[str, Any], space: str, cond: str, seed: int, duration_s: float,
            pref: Callable[[float], tuple[F64, F64, F64]], lref: Callable[[float], tuple[F64, F64, F64]],
            ) -> tuple[ArmTrace, F64, F64, F64, dict[str, float]]:
    """One run of one row in one condition (``noise``, ``noise_mm2``, ``noise_free``) and seed:
    (trace, true pose, true pose error, leg forces, the study's scores). The study and its tuning
    objective (:class:`uamctl.tune.paper_plants.PaperPlantObjective`) both run this."""
    plant = plants[space]
    if cond in NOISE_CONDITIONS:
        var = NOISE_CONDITIONS[cond]
        measure = _noise_measure(np.random.default_rng(seed), geometry, space, var)
        est = KalmanVelocity(6, KalmanOptions(measurement_var=var))
    elif cond == "noise_free":
        measure, est = None, None  # type: ignore[assignment]
    else:
        raise ValueError(f"unknown condition {cond!r} (known: {', '.join(NOISE_CONDITIONS)}, noise_free)")
    model_for = model if space == "pose" else _LegSpace(geometry, FORCE_LIMIT_N)
    law = make_arm_law(law_name, model_for, gains)
    tr = run_arm(law, plant, pref if space == "pose" else lref, duration_s, dt_s=DT_S,
                 q0_rad=geometry.home if space == "pose" else geometry.leg_lengths(geometry.home),
                 measure=measure, estimator=est)
    if not tr.finite:
        err = np.full((tr.t_s.size, 6), math.inf)
        pose = err
    elif space == "pose":
        pose, err = tr.q_rad, tr.error_rad
    else:
        pose, err = _pose_trace(tr, geometry, pref)
    ok = tr.finite and bool(np.isfinite(err).all())  # a diverged run or legs out of the workspace
    ct = np.atleast_1d(convergence_time(tr.t_s, err, BAND)) if ok else np.full(6, math.inf)
    r = np.atleast_1d(rms(err)) if ok else np.full(6, math.inf)
    half = tr.t_s >= tr.t_s[-1] / 2
    # leg forces: the law's output mapped as the plant maps it (pose space) or as is (legs)
    f = tr.torque_nm if space == "legs" else np.array(
        [geometry.leg_forces(pose[k], tr.torque_nm[k]) for k in range(tr.t_s.size)]) if ok else tr.torque_nm
    vals = {CT: float(np.max(ct)), "rms_position_m": float(np.sqrt(np.mean(r[:3] ** 2))),
            "rms_orientation_rad": float(np.sqrt(np.mean(r[3:] ** 2))),
            "steady_rms_second_half": float(np.sqrt(np.mean(err[half] ** 2))) if ok else math.inf,
            "leg_force_iadu_n": float(np.sum(np.atleast_1d(iadu(tr.t_s, f)))) if ok else math.inf,
            "leg_force_peak_n": float(np.max(np.abs(f))) if ok else math.inf,
            "saturated_fraction": plant.saturated_steps / max(plant.steps, 1)}
    for j, c in enumerate(COORDS):
        vals[f"rms_{c}"] = float(r[j])
        vals[f"convergence_time_s_{c}"] = float(ct[j])
    return tr, pose, err, f, vals


def tuned_rows(path: Path) -> dict[str, tuple[str, dict[str, Any], str]]:
    """The '(tuned)' rows from the packaged gains file (:data:`TUNED_GAINS`, written by
    ``python -m uamctl.tune.paper_plants seed004-stewart``): one table per study row, each
    validated by its law's registry; no file: no tuned rows (the report says so)."""
    from uamctl.tune.paper_plants import read_tuned

    out = {}
    for row, gains in read_tuned(path, LAWS).items():
        law_name, _g, space = LAWS[row]
        out[f"{row} (tuned)"] = (law_name, gains, space)
    return out


class Seed004Stewart:
    name = "seed004-stewart"
    title = "Barghandan 2023 on its Stewart platform (Appendix B, MuJoCo): ABST-GSMC vs ANSMC vs six-channel PID, noise var 0.0005, 5 ms"

    def __init__(self, seeds: int | None = None) -> None:
        self.seeds = seeds  # None: the context's (``uamctl study --seeds``, default 10: SEEDS in registry.py)

    def run(self, ctx: StudyContext) -> StudyResult:
        t_start = time.perf_counter()
        geometry = StewartGeometry()
        model = StewartModel(geometry)
        home = geometry.home
        pref = pose_reference(home)
        lref = leg_reference(geometry, pref)
        duration = DURATION_S * ctx.duration_scale
        n_seeds = self.seeds if self.seeds is not None else ctx.seeds
        seeds = [ctx.seed + k for k in range(n_seeds)]
        gains_pid = pid_gains(geometry, PID_OMEGA_N)
        res = StudyResult(self.name, self.title,
                          "Barghandan 2023 (Stewart platform of its Appendix B, simulation, measurement noise variance 0.0005 "
                          "at 5 ms): tracking error to zero in < 1.5 s (proposed), 3 s (ANSMC), never (PID)")
        plants = _plants(geometry)
        per_seed: dict[str, dict[str, dict[str, list[float]]]] = {}
        example: dict[str, dict[str, tuple[ArmTrace, F64, F64, F64]]] = {}
        rows_all = dict(LAWS)
        rows_all.update(tuned_rows(TUNED_GAINS))
        for cond in (*NOISE_CONDITIONS, "noise_free"):
            per_seed[cond] = {}
            example[cond] = {}
            for row, (law_name, gains, space) in rows_all.items():
                per_seed[cond][row] = {}
                g = gains_pid if law_name == "pid" and not gains else gains
                for seed in (seeds if cond in NOISE_CONDITIONS else seeds[:1]):
                    tr, pose, err, f, vals = run_row(geometry, model, plants, law_name, g, space, cond, seed, duration,
                                                     pref, lref)
                    for k, x in vals.items():
                        per_seed[cond][row].setdefault(k, []).append(x)
                    if seed == seeds[0]:
                        example[cond][row] = (tr, pose, err, f)
                for k, xs in per_seed[cond][row].items():
                    mean, lo, hi = bootstrap_ci(xs, seed=ctx.seed)
                    res.put(cond, row, k, mean)
                    res.put(cond, row, f"{k}_ci_low", lo)
                    res.put(cond, row, f"{k}_ci_high", hi)
                res.put(cond, row, "seeds", len(per_seed[cond][row][CT]))

        def ci(cond: str, row: str, k: str) -> str:
            m = res.metrics[cond][row]
            if m["seeds"] < 2:
                return _fmt(m[k])
            return f"{_fmt(m[k])} [{_fmt(m[k + '_ci_low'])}, {_fmt(m[k + '_ci_high'])}]"

        rows = []
        for row, (law_name, _g, _s) in rows_all.items():
            rows.append((row, SEED004_CONVERGENCE_S[law_name],
                         *[ci(c, row, k) for c in NOISE_CONDITIONS for k in (CT, "rms_position_m", "rms_orientation_rad", "leg_force_iadu_n")],
                         _fmt(res.metrics["noise_free"][row][CT]), _fmt(res.metrics["noise_free"][row]["rms_position_m"])))
        res.tables.append(Table(
            "The paper's convergence beside ours on its Stewart platform",
            ("row", "paper (s)",
             *[f"{c}: {k}" for c in NOISE_CONDITIONS for k in ("t_conv (s)", "RMS position (m)", "RMS orientation (rad)", "leg-force IADU (N)")],
             "noise-free: t_conv (s)", "noise-free: RMS position (m)"),
            tuple(rows),
            f"MuJoCo platform (Appendix B; 0.5 ms physics, {DT_S * 1000:g} ms control), {duration:g} s, "
            f"{n_seeds} noise seeds: mean [bootstrap 95 % CI]. Convergence into {BAND} (m, rad) on the true pose, slowest "
            "coordinate; ∞ = not settled by the end (or the run diverged). noise = variance 0.0005 m² on each measured leg "
            "length (σ = 22 mm, the paper's number in SI units); noise_mm2 = 0.0005 mm² (σ = 0.022 mm, the paper's number "
            "in the millimetres of its Table 3). Paper: 'the tracking error reached zero' (no band stated)."))
        res.tables.append(Table(
            "Per coordinate RMS with the mm² noise (seed mean; m for x, y, z, rad for α, β, γ)",
            ("row", *COORDS, "leg-force peak (N)", "saturated"),
            tuple((row, *[res.metrics["noise_mm2"][row][f"rms_{c}"] for c in COORDS], res.metrics["noise_mm2"][row]["leg_force_peak_n"],
                   res.metrics["noise_mm2"][row]["saturated_fraction"]) for row in rows_all)))
        res.tables.append(Table(
            "The plant: Barghandan 2023's Appendix B as modelled",
            ("quantity", "paper (Table 3)", "model"),
            (("moving platform mass", "34.6 kg", f"{geometry.mass_kg} kg"),
             ("inertia about X, Y, Z", "0.4587, 0.4587, 0.9123 kg·m²", ", ".join(f"{x}" for x in geometry.inertia_kg_m2)),
             ("base / platform joint circle", "300 / 200 mm", "the Table's joint coordinates (radii 300.0 / 200.0 mm)"),
             ("leg reference length", "900 mm", f"home pose z = {home[2] * 1000:.1f} mm with all legs 900 mm"),
             ("joints", "6-SPS", "6-UPS (universal at the base: no idle leg spin), connect equality at the platform"),
             ("leg masses", "not given (nominal model: massless)", f"{LEG_PART_MASS_KG} kg cylinder + {LEG_PART_MASS_KG} kg piston (assumed)"),
             ("leg-force limit", "not given", f"±{FORCE_LIMIT_N:g} N (assumed)"),
             ("controller gains", "Table 1 (lost in extraction)", "defaults / pole placement (see notes)"),
             ("trajectory", "Fig. 5 (not given as numbers)", "pose sinusoids from home (module docstring)"))))
        fr = res.metrics["noise_free"]
        paper, product = "abstgsmc (paper reconstruction)", "abstgsmc (product)"
        for cond, var in NOISE_CONDITIONS.items():
            m = res.metrics[cond]
            pr, an, pid = m[paper][CT], m["ansmc"][CT], m["pid (six-channel)"][CT]

            def verdict(ok: bool) -> str:
                return "reproduces" if ok else "does NOT reproduce"
            res.notes.append(
                f"{cond} (variance {var:g} m² on the leg lengths): convergence into {BAND} "
                + ", ".join(f"{r} {_fmt(m[r][CT])} s" for r in rows_all)
                + f". The paper's claims: proposed < 1.5 s {verdict(pr < 1.5)}; PID never {verdict(math.isinf(pid))}; "
                f"proposed faster than ANSMC {verdict(pr < an)}.")
        nz = res.metrics["noise_mm2"]
        res.notes.append(
            f"Paper reconstruction vs product (the product's choices, measured on the paper's plant): second-half RMS "
            f"{_fmt(nz[paper]['steady_rms_second_half'])} vs {_fmt(nz[product]['steady_rms_second_half'])}, leg-force IADU "
            f"{_fmt(nz[paper]['leg_force_iadu_n'])} vs {_fmt(nz[product]['leg_force_iadu_n'])} N with the mm² noise; noise-free RMS position "
            f"{_fmt(fr[paper]['rms_position_m'])} vs {_fmt(fr[product]['rms_position_m'])} m.")
        res.notes.append("Leg-force IADU is the sensor noise's: the Kalman velocity (default process noise) errs by ≈ 25 mm/s "
                         "even at the mm² noise (the forward kinematics amplifies the leg noise), which keeps |σ| above the "
                         "adaptation dead zone, so the adaptive gains grow and the switching terms chatter at hundreds of N "
                         "(K sign σ in the product, the super-twisting integral in the reconstruction; ANSMC's wider boundary "
                         "layer less). The paper, too, sees 'slight chattering in the control signals because of the sensor "
                         "noise'. Noise-free the leg forces settle after the initial transient (the product keeps a discrete "
                         "limit cycle of about ±10 N at 5 ms).")
        res.notes.append(f"PID gains (paper's lost): kp = {gains_pid['kp']:.4g} N/m, ki = {gains_pid['ki']:.4g} N/(m·s), "
                         f"kd = {gains_pid['kd']:.4g} N·s/m per leg, pole placement at ωn = {PID_OMEGA_N:g} rad/s on the lightest "
                         "mode of the home leg-space inertia (15 rad/s diverges, "
                         "30 gives 0.20 m RMS: gravity's negative stiffness of the raised platform beats a soft leg).")
        if ctx.make_figures:
            for cond in NOISE_CONDITIONS:
                res.figures.append(_plot(ctx.out_dir / f"{self.name}_{cond}.png", example[cond], pref,
                                         f"Barghandan 2023 on its Stewart platform: {cond} (variance {NOISE_CONDITIONS[cond]:g} m² on the leg lengths), 5 ms"))
        res.notes.append(_tuned_note(rows_all))
        res.notes.append(f"{len(rows_all)} rows × {n_seeds} seeds (noise) + 1 (noise-free) in {time.perf_counter() - t_start:.1f} s.")
        return res


def _tuned_note(rows_all: Mapping[str, object]) -> str:
    if not any(r.endswith("(tuned)") for r in rows_all):
        return (f"No '(tuned)' rows: {TUNED_GAINS.name} is missing (python -m uamctl.tune.paper_plants seed004-stewart "
                f"--out uamctl/data/{TUNED_GAINS.name} writes it).")
    from uamctl.tune.gains_file import file_header as header

    return ("'(tuned)' rows: every compared row tuned with the same optimizer, budget and seed on this plant "
            f"({TUNED_GAINS.name}: " + " ".join(header(TUNED_GAINS)) + "). 'Paper gains' rows: none, the paper's "
            "GA-tuned gains (its Table 1) were lost in extraction.")


class _LegSpace:
    """Leg-space limits for the six-channel PID (it needs no model: ``terms`` is not used)."""

    def __init__(self, geometry: StewartGeometry, force_limit_n: float) -> None:
        self.n_joints = 6
        self.torque_per_volt_nm_v = 1.0
        self.supply_v = float(force_limit_n)
        self.torque_limit_nm = np.full(6, float(force_limit_n))
        l0 = geometry.leg_lengths(geometry.home)
        self.lower_rad = l0 - 0.3
        self.upper_rad = l0 + 0.3

    def terms(self, q_rad: F64, qd_rad_s: F64) -> tuple[F64, F64]:
        raise NotImplementedError("the six-channel PID uses no model")


def _fmt(v: float) -> str:
    if math.isinf(v):
        return "∞"
    return f"{v:.3g}"


def _plot(path, runs: dict[str, tuple[ArmTrace, F64, F64, F64]], pref, title: str):  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 6, figsize=(20, 8.5), sharex=True)
    first = next(iter(runs.values()))[0]
    des = np.array([pref(float(t))[0] for t in first.t_s])
    for j, c in enumerate(COORDS):
        axes[0, j].plot(first.t_s, des[:, j], "k--", lw=1.2, label="desired")
        for name, (tr, pose, err, _f) in runs.items():
            axes[0, j].plot(tr.t_s, pose[:, j], lw=0.8, label=name)
            axes[1, j].plot(tr.t_s, err[:, j], lw=0.8, label=name)
        axes[0, j].set_title(c + (" (m)" if j < 3 else " (rad)"))
        axes[1, j].set_ylabel("error")
        for a in axes[:, j]:
            a.grid(True, lw=0.3)
    for name, (tr, _p, _e, f) in runs.items():
        for i in range(6):
            axes[2, i].plot(tr.t_s, f[:, i], lw=0.5, label=name)
            axes[2, i].set_ylabel(f"leg {i + 1} force (N)")
            axes[2, i].set_xlabel("t (s)")
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.04, right=0.99, bottom=0.06, top=0.92, wspace=0.35, hspace=0.15)
    return save_figure(fig, path, dpi=80)
