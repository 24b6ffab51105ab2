"""UAM-GFTSMC 2022's experiments on our plant: GFTSMC vs FTSMC vs SMC on the square and the spiral.

UAM-GFTSMC 2022's criteria and simulations. Each law flies 25 s (scaled by ``StudyContext.duration_scale``) without
and with "parameter changes and external disturbances", at two levels reported separately:

* **model level** (``uamctl.study.flight_model``): the paper's setting. The generalized-coordinate
  laws (``uamctl.control.generalized``, the registry's default gains) apply τ straight to the
  SITL's MuJoCo model at 0.5 ms (fully actuated: τ on x, y, z, φ, θ, ψ and the joints), their
  M, Cξ̇, G from the nominal vehicle. τ is not limited, as in the paper; the time τ asks more than
  the rotors and servos can give is reported as the saturation time.
* **flight level** (``uamctl.study.flight_sitl``): the companion's position law (+ IOHTC attitude
  law, the product's) → body rates + thrust → the SITL's PX4 rate loop and allocator → rotors,
  physics at 0.5 ms, companion at 250 Hz, scored on the truth. Each condition's take-off is
  flown once; the three laws continue from forked copies of the same hover.

**Gains.** The paper had a gain table per path ("Parameters for FTSMC and GFTSMC", under the square
and under the spiral), both lost in extraction: no "paper gains" row. Every row runs the registry's
defaults (one set for both paths) except the flight level's ``gftsmc_tuned`` / ``ftsmc_tuned``: the
path's own equal-budget tuned set (:data:`TUNED_GAINS`, ``uamctl tune --compare gftsmc,ftsmc
--objective tracking --mission PATH``; the file's header says how it was made).

Both levels start the experiment with the same initial error (``INITIAL_OFFSET_NED_M``: the paper's
overshoot and convergence time are properties of the response to an initial error; its initial
state was lost in extraction) and use the same disturbance (``DISTURBANCE_*``).
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import time
import tomllib
from collections.abc import Mapping
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uamctl.analysis.metrics import (
    convergence_time,
    iadu,
    iae,
    rms,
    robustness_deviation,
    saturation_time,
)
from uamctl.study.base import StudyContext, StudyResult, Table
from uamctl.study.paper import SEED000_SPIRAL, SEED000_SQUARE, SEED000_THRESHOLDS

LAWS = ("gftsmc", "ftsmc", "ftsmc_alpha", "smc")
# rows that are a registry law with other gains: (law, model-level gains, flight-level gains)
FTSMC_ALPHA = 1.2   # GFTSMC's default α (uamctl.control.gftsmc.GftsmcGains)
VARIANTS = {"ftsmc_alpha": ("ftsmc", {"axis": {"alpha": FTSMC_ALPHA}}, {"alpha": FTSMC_ALPHA})}


# the flight-level 'tuned' rows: each path's own equal-budget gain set (UAM-GFTSMC 2022 had a gain
# table per path, both lost in extraction), written by ``uamctl tune --compare gftsmc,ftsmc --mission PATH``
TUNED_LAWS = ("gftsmc", "ftsmc")
TUNED_GAINS = {p: Path(__file__).resolve().parent.parent / "data" / f"position_gains_seed000_{p}_tuned.toml"
               for p in ("square", "spiral")}


def _law(key: str) -> str:
    return VARIANTS[key][0] if key in VARIANTS else key


def tuned_variants(path: str, gains_file: Path | None = None) -> dict[str, tuple[str, None, dict[str, Any]]]:
    """``{"gftsmc_tuned": (law, None, flight gains), "ftsmc_tuned": ...}`` from the path's own tuned
    gains file (default :data:`TUNED_GAINS`); both tables are needed (a tuned law is compared with
    a tuned baseline), each validated by the law's registry; no file: no tuned rows."""
    from uamctl.config.schema import ConfigError
    from uamctl.control.registry import make_position_law

    f = gains_file or TUNED_GAINS[path]
    if not f.exists():
        return {}
    try:
        raw = tomllib.loads(f.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{f}: cannot read the tuned gains: {exc}") from None
    out: dict[str, tuple[str, None, dict[str, Any]]] = {}
    for law in TUNED_LAWS:
        table = raw.get("position", {}).get(law)
        if not isinstance(table, dict):
            raise ConfigError(f"{f}: the {path}'s tuned rows need [position.{'] and [position.'.join(TUNED_LAWS)}]; "
                              f"[position.{law}] is missing")
        make_position_law(law, table)
        out[f"{law}_tuned"] = (law, None, dict(table))
    return out


DURATION_S = 25.0
INITIAL_OFFSET_NED_M = (-0.5, -0.5, 0.5)   # start 0.5 m behind, left of and below the path's start
DISTURBANCE_TEXT = ("airframe mass +20 % and inertia +20 % (the laws keep the nominal values), the 0.15 kg payload "
                    "held in the gripper (unknown to the laws), a steady 3 m/s wind from the south (drag "
                    "force 0.35 N·s/m × 3 m/s ≈ 1.05 N north) with 0.5 m/s RMS gusts (τ = 2 s, seeded)")
STEADY_WINDOW_S = 1.0
COARSE_BAND_M = 0.05   # a second convergence band: the flight level flies on a 2 cm-σ estimate
ACCURACY = SEED000_THRESHOLDS["accuracy"]
ROBUSTNESS = SEED000_THRESHOLDS["robustness_deviation"]
AXES = ("x", "y", "z")


def _trajectory(path: str):  # type: ignore[no-untyped-def]
    if path == "square":
        from uamctl.references.square import SquareTrajectory

        return SquareTrajectory()
    from uamctl.references.spiral import SpiralTrajectory

    return SpiralTrajectory()


@dataclass(frozen=True, slots=True)
class _Job:
    level: str      # "model" | "flight"
    path: str       # "square" | "spiral"
    law: str
    disturbed: bool
    duration_s: float
    seed: int


@dataclass(frozen=True, slots=True)
class Trace:
    """What the metrics and figures need from one run, at either level (NED axes x, y, z)."""

    t_s: np.ndarray
    error: np.ndarray        # (N, 3) position error, truth − reference (m)
    position: np.ndarray     # (N, 3)
    reference: np.ndarray    # (N, 3)
    input: np.ndarray        # (N, 3) model: τ_xyz (N); flight: flying mass × commanded acceleration (N)
    saturated: np.ndarray    # (N,) model: τ beyond the motors; flight: a companion-side clamp active
    motor_saturated: np.ndarray  # (N,) flight: PX4's allocator saturated (model: same as saturated)
    wall_time_s: float
    input_net: np.ndarray | None = None  # (N, 3) the input without the weight (model τ_xyz − G_xyz); None: input


def _run_job(job: _Job) -> tuple[_Job, Trace]:
    traj = _trajectory(job.path)
    if job.level == "model":
        from uamctl.study.flight_model import ModelDisturbance, run_model_level

        d = ModelDisturbance(mass_scale=1.2, inertia_scale=1.2, payload_in_gripper=True,
                             wind_ned_m_s=(3.0, 0.0, 0.0), gust_sigma_m_s=0.5) if job.disturbed else ModelDisturbance()
        r = run_model_level(_law(job.law), traj, job.duration_s, disturbance=d,
                            initial_offset_ned_m=INITIAL_OFFSET_NED_M, seed=job.seed,
                            gains=VARIANTS[job.law][1] if job.law in VARIANTS else None)
        return job, Trace(r.t_s, r.error[:, 0:3], r.xi[:, 0:3], r.xi_ref[:, 0:3], r.tau[:, 0:3], r.beyond_limits,
                          r.beyond_limits, r.wall_time_s, input_net=r.tau[:, 0:3] - r.gravity[:, 0:3])
    raise ValueError(f"unknown level {job.level!r}")


def _flight_traces(path: str, disturbed: bool, duration_s: float, seed: int,
                   rows: Mapping[str, tuple[str, Mapping[str, Any] | None]]) -> list[Trace]:
    """``rows`` (key -> (law, flight gains)) at flight level from one shared hover at the start
    point (forked copies), in the order of ``rows``."""
    from functools import partial

    from uamctl.study.flight_sitl import FlightDisturbance, fork_each, prepare_hover

    traj = _trajectory(path)
    fd = FlightDisturbance(mass_scale=1.2, inertia_scale=1.2, payload_in_gripper=True, wind_ned_m_s=(3.0, 0.0, 0.0),
                           gust_sigma_m_s=0.5) if disturbed else FlightDisturbance()
    r0 = traj.sample(0.0)
    (x0, y0, z0), (dx, dy, dz) = r0.position_ned_m, INITIAL_OFFSET_NED_M
    start = (x0 + dx, y0 + dy, z0 + dz)
    prepare = partial(prepare_hover, start, r0.yaw_rad, disturbance=fd, seed=seed)
    runs = fork_each(prepare, [partial(_fly, law=law, gains=gains, trajectory=traj, duration_s=duration_s)
                               for law, gains in rows.values()])
    return [Trace(f.t_s, f.position_ned_m - f.position_ref_ned_m, f.position_ned_m, f.position_ref_ned_m,
                  f.force_cmd_n, f.law_saturated, f.motor_saturated, f.wall_time_s) for f in runs]


def _fly(prep, *, law: str, gains: Mapping[str, Any] | None, trajectory, duration_s: float):  # type: ignore[no-untyped-def]
    from uamctl.study.flight_sitl import fly_position

    return fly_position(prep, law, trajectory, duration_s, position_gains=dict(gains) if gains is not None else None)


def flight_rows(path: str) -> dict[str, tuple[str, Mapping[str, Any] | None]]:
    """The flight level's rows: :data:`LAWS` (with their variants) and the path's tuned rows."""
    rows: dict[str, tuple[str, Mapping[str, Any] | None]] = {
        k: (_law(k), VARIANTS[k][2] if k in VARIANTS else None) for k in LAWS}
    rows.update({k: (law, g) for k, (law, _m, g) in tuned_variants(path).items()})
    return rows


def run_jobs(jobs: list, worker) -> list:  # type: ignore[no-untyped-def,type-arg]
    """Run independent simulations on up to 2 local processes (the machine's cores)."""
    n = min(len(jobs), max(1, min(2, os.cpu_count() or 1)))
    if n <= 1:
        return [worker(j) for j in jobs]
    ctx = mp.get_context("fork") if "fork" in mp.get_all_start_methods() else mp.get_context("spawn")
    with ProcessPoolExecutor(max_workers=n, mp_context=ctx) as pool:
        return list(pool.map(worker, jobs))


def overshoot(error: np.ndarray) -> np.ndarray:
    """Per axis: how far the error crosses past zero, against the sign of the initial error (≥ 0)."""
    e0 = np.sign(error[0])
    return np.maximum(0.0, np.max(-e0 * error, axis=0)) * (e0 != 0)


def trace_metrics(tr: Trace) -> dict[str, float]:
    t, e = tr.t_s, tr.error
    m: dict[str, float] = {}
    tail = t >= t[-1] - STEADY_WINDOW_S
    conv = np.atleast_1d(convergence_time(t, e, band=ACCURACY))
    conv5 = np.atleast_1d(convergence_time(t, e, band=COARSE_BAND_M))
    ov = overshoot(e)
    peak = np.max(np.abs(tr.input), axis=0)
    net = np.max(np.abs(tr.input if tr.input_net is None else tr.input_net), axis=0)
    var = np.atleast_1d(iadu(t, tr.input))
    r = np.atleast_1d(rms(e))
    a = np.atleast_1d(iae(t, e))
    for i, ax in enumerate(AXES):
        m[f"steady_error_{ax}"] = float(np.mean(e[tail, i]))
        m[f"overshoot_{ax}"] = float(ov[i])
        m[f"convergence_time_s_{ax}"] = float(conv[i])
        m[f"peak_input_{ax}"] = float(peak[i])
        m[f"peak_input_net_{ax}"] = float(net[i])
        m[f"input_variation_{ax}"] = float(var[i])
        m[f"rms_{ax}"] = float(r[i])
        m[f"iae_{ax}"] = float(a[i])
    m["steady_error_max"] = float(np.max(np.abs(e[tail])))
    m["accuracy_pass"] = float(m["steady_error_max"] < ACCURACY)
    m["overshoot"] = float(np.max(ov))
    m["convergence_time_s"] = float(np.max(conv))
    m["convergence_time_5cm_s"] = float(np.max(conv5))
    m["peak_input"] = float(np.max(peak))
    m["peak_input_net"] = float(np.max(net))
    m["peak_input_horizontal"] = float(np.max(net[0:2]))
    m["peak_input_vertical_net"] = float(net[2])
    m["saturation_time_s"] = saturation_time(t, tr.saturated)
    m["motor_saturation_time_s"] = saturation_time(t, tr.motor_saturated)
    return m


def _fmt_pair(ours: float, paper: float | None) -> str:
    if paper is None:
        return f"{_f(ours)} / –"
    return f"{_f(ours)} / {_f(paper)}"


def _f(v: float) -> str:
    if math.isinf(v):
        return "never"
    if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e4):
        return f"{v:.3g}"
    return f"{v:.3f}" if abs(v) < 10 else f"{v:.1f}"


class _Seed000:
    path = ""
    name = ""
    title = ""
    _rows: dict[str, tuple[str, ...]]

    def run(self, ctx: StudyContext) -> StudyResult:
        t_wall = time.perf_counter()
        paper = SEED000_SQUARE if self.path == "square" else SEED000_SPIRAL
        res = StudyResult(self.name, self.title, paper=(
            "UAM-GFTSMC 2022 (GFTSMC for a UAM): 25 s at 0.5 ms, square and spiral paths, without and with parameter "
            "changes and external disturbances; accuracy < 0.01, convergence time, robustness deviation < 0.02, "
            "input peaks (square: 4388 / 262.2 / < 9; disturbed 4493 / 268.7 / 16.25)"))
        duration = DURATION_S * ctx.duration_scale
        jobs = [_Job("model", self.path, law, dist, duration, ctx.seed) for dist in (False, True) for law in LAWS]
        traces: dict[tuple[str, str, bool], Trace] = {}
        for job, tr in run_jobs(jobs, _run_job):
            traces[(job.level, job.law, job.disturbed)] = tr
        frows = flight_rows(self.path)
        self._rows = {"model": LAWS, "flight": tuple(frows)}
        for dist in (False, True):
            for law, tr in zip(frows, _flight_traces(self.path, dist, duration, ctx.seed, frows), strict=True):
                traces[("flight", law, dist)] = tr
        for level in ("model", "flight"):
            for law in self._rows[level]:
                nom, dis = traces[(level, law, False)], traces[(level, law, True)]
                for cond, tr in ((f"{level}_nominal", nom), (f"{level}_disturbed", dis)):
                    for k, v in trace_metrics(tr).items():
                        res.put(cond, law, k, v)
                    res.put(cond, law, "wall_time_s", tr.wall_time_s)
                dev = np.atleast_1d(robustness_deviation(dis.error, nom.error))
                for i, ax in enumerate(AXES):
                    res.put(f"{level}_disturbed", law, f"robustness_deviation_{ax}", float(dev[i]))
                res.put(f"{level}_disturbed", law, "robustness_deviation", float(np.max(dev)))
                res.put(f"{level}_disturbed", law, "robustness_pass", float(np.max(dev) < ROBUSTNESS))
            res.tables.append(self._headline(res, level, paper))
        res.tables.append(self._criteria(res))
        if ctx.make_figures:
            res.figures += self._figures(ctx, traces)
        res.notes += self._notes(res, traces)
        res.wall_time_s = time.perf_counter() - t_wall
        return res

    def _headline(self, res: StudyResult, level: str, paper: dict) -> Table:  # type: ignore[type-arg]
        mn, md = res.metrics[f"{level}_nominal"], res.metrics[f"{level}_disturbed"]
        rows = []
        for law in self._rows[level]:
            p = paper.get(law, {})
            a, b = mn[law], md[law]
            if self.path == "square":
                rows.append((law, _fmt_pair(a["overshoot"], p.get("overshoot")),
                             _fmt_pair(a["convergence_time_s"], p.get("convergence_time_s")),
                             _f(a["convergence_time_5cm_s"]),
                             _fmt_pair(a["steady_error_z"], p.get("steady_error_z")),
                             _fmt_pair(a["peak_input_net"], p.get("peak_input")),
                             _f(a["peak_input_horizontal"]), _f(a["peak_input_vertical_net"]),
                             _fmt_pair(b["peak_input_net"], p.get("peak_input_disturbed")),
                             _f(b["robustness_deviation"]), _f(a["saturation_time_s"]), _f(b["saturation_time_s"])))
            else:
                rows.append((law, _fmt_pair(a["steady_error_max"], p.get("steady_error_max")),
                             _fmt_pair(a["steady_error_z"], p.get("steady_error_z")),
                             _f(a["convergence_time_s"]), _f(a["convergence_time_5cm_s"]), _f(a["peak_input_net"]),
                             _f(a["peak_input_horizontal"]), _f(a["peak_input_vertical_net"]),
                             _f(b["peak_input_net"]),
                             _f(b["robustness_deviation"]), _f(a["saturation_time_s"]), _f(b["saturation_time_s"])))
        input_name = "τ_xyz (N)" if level == "model" else "m·a_cmd (N)"
        if self.path == "square":
            cols = ("law", "overshoot m (ours / paper)", "convergence s (ours / paper)", "convergence to 5 cm s",
                    "steady z error m (ours / paper)",
                    f"peak {input_name} without the weight (ours / paper)", "peak x/y", "peak z without the weight",
                    "peak, disturbed (ours / paper)", "robustness dev. m (< 0.02)",
                    "saturation s", "saturation s, disturbed")
        else:
            cols = ("law", "steady |e| max m (ours / paper)", "steady z error m (ours / paper)", "convergence s",
                    "convergence to 5 cm s",
                    f"peak {input_name} without the weight", "peak x/y", "peak z without the weight", "peak, disturbed",
                    "robustness dev. m (< 0.02)", "saturation s",
                    "saturation s, disturbed")
        sat_meaning = ("time τ asked more than the rotors/servos can give (τ not clamped, as the paper)" if level == "model"
                       else "time a companion-side clamp (acceleration, tilt, thrust, rate) was active")
        return Table(f"{self.path} — {level} level: ours beside the paper", cols, tuple(rows),
                     caption=(f"Initial error {INITIAL_OFFSET_NED_M} m; convergence: the time after which all three "
                              f"axes stay within {ACCURACY} m (∞ = never); steady error: mean over the last "
                              f"{STEADY_WINDOW_S:.0f} s; saturation: {sat_meaning}. The paper's peaks are in its own "
                              "(unstated) units on its 2-link model and gains. Peaks are without the weight: "
                              + ("model level τ − G(ξ) of the law's nominal model (τ_z itself carries ≈ 21.7 N of "
                                 "weight; peak_input in the JSON keeps it)." if level == "model" else
                                 "m·a_cmd excludes gravity (the thrust conversion adds it).")
                              + " ftsmc_alpha: FTSMC on Yu & Man's fast terminal surface s = ė + αe + β⌈e⌋^(q/p) "
                                f"(α = {FTSMC_ALPHA}, GFTSMC's); ftsmc: the pure terminal surface (α = 0)."
                              + (f" gftsmc_tuned / ftsmc_tuned: this path's own equal-budget tuned gains "
                                 f"({TUNED_GAINS[self.path].name})." if level == "flight" and "gftsmc_tuned" in self._rows[level]
                                 else "")))

    def _criteria(self, res: StudyResult) -> Table:
        rows = []
        for level in ("model", "flight"):
            for law in self._rows[level]:
                a, b = res.metrics[f"{level}_nominal"][law], res.metrics[f"{level}_disturbed"][law]
                rows.append((level, law, _f(a["steady_error_max"]), "pass" if a["accuracy_pass"] else "fail",
                             _f(a["convergence_time_s"]), _f(b["robustness_deviation"]),
                             "pass" if b["robustness_pass"] else "fail", _f(a["peak_input_net"]),
                             _f(a["input_variation_x"] + a["input_variation_y"] + a["input_variation_z"]),
                             _f(a["motor_saturation_time_s"] if level == "flight" else a["saturation_time_s"])))
        return Table(f"{self.path}: the four criteria of UAM-GFTSMC 2022", (
            "level", "law", "accuracy: steady |e| m", "< 0.01", "real-time: convergence s", "robustness dev. m",
            "< 0.02", "peak input N (without the weight)", "input variation Σ|Δu| N", "motor/actuator saturation s"), tuple(rows),
            caption="Flight level: 'motor saturation' is the time PX4's allocator could not give the asked torque "
                    "and thrust within 0..1 on every motor.")

    def _figures(self, ctx: StudyContext, traces: dict) -> list:  # type: ignore[type-arg]
        from uamctl.study.flight_figures import axes_figure, path_figure

        out = []
        d = ctx.out_dir / "figures"
        for level in ("model", "flight"):
            nom = {law: traces[(level, law, False)] for law in self._rows[level]}
            dis = {law: traces[(level, law, True)] for law in self._rows[level]}
            ref = next(iter(nom.values()))
            stem = f"{self.name}_{level}"
            out.append(path_figure(d / f"{stem}_tracking.png", f"{self.path}, {level} level, no disturbance",
                                   {k: v.position for k, v in nom.items()}, ref.reference))
            out.append(path_figure(d / f"{stem}_tracking_disturbed.png", f"{self.path}, {level} level, with disturbance",
                                   {k: v.position for k, v in dis.items()}, ref.reference))
            out.append(axes_figure(d / f"{stem}_errors.png", f"{self.path}, {level} level: tracking error per axis",
                                   {k: v.t_s for k, v in nom.items()}, {k: v.error for k, v in nom.items()}, AXES, "m",
                                   band=ACCURACY))
            unit = "N (τ)" if level == "model" else "N (m·a_cmd)"
            out.append(axes_figure(d / f"{stem}_inputs.png", f"{self.path}, {level} level: control input per axis",
                                   {k: v.t_s for k, v in nom.items()}, {k: v.input for k, v in nom.items()}, AXES, unit))
            out.append(axes_figure(d / f"{stem}_inputs_disturbed.png",
                                   f"{self.path}, {level} level: control input per axis, with disturbance",
                                   {k: v.t_s for k, v in dis.items()}, {k: v.input for k, v in dis.items()}, AXES, unit))
            out.append(axes_figure(d / f"{stem}_deviation.png",
                                   f"{self.path}, {level} level: disturbed − nominal tracking error",
                                   {k: v.t_s for k, v in nom.items()},
                                   {k: dis[k].error - nom[k].error for k in nom}, AXES, "m", band=ROBUSTNESS))
        return out

    def _notes(self, res: StudyResult, traces: dict) -> list[str]:  # type: ignore[type-arg]
        mn = res.metrics["model_nominal"]
        fn = res.metrics["flight_nominal"]
        notes = [
            f"Disturbed condition (both levels): {DISTURBANCE_TEXT}. The paper does not state its "
            "parameter changes and disturbances (lost in extraction); these are ours.",
            "Gains: the registry's defaults (chosen for this vehicle's acceleration limits and a 250 Hz loop); the "
            "paper's gain table was lost in extraction, so its 4388 / 262.2 / < 9 peaks (units unstated, its "
            "2-link model) are not reproducible in magnitude. Our model-level peaks are "
            f"{_f(mn['gftsmc']['peak_input_net'])} / {_f(mn['ftsmc']['peak_input_net'])} / "
            f"{_f(mn['ftsmc_alpha']['peak_input_net'])} / {_f(mn['smc']['peak_input_net'])} N (GFTSMC / FTSMC / "
            "FTSMC with αe / SMC) without the weight, horizontal "
            f"{_f(mn['gftsmc']['peak_input_horizontal'])} / {_f(mn['ftsmc']['peak_input_horizontal'])} / "
            f"{_f(mn['ftsmc_alpha']['peak_input_horizontal'])} / {_f(mn['smc']['peak_input_horizontal'])} N, "
            "for a 0.5 m initial error; the ordering is what can be compared.",
            "FTSMC rows: the paper's baseline equation was lost in extraction. 'ftsmc' is the pure terminal "
            "surface s = ė + β⌈e⌋^(q/p) (no linear term, which puts GFTSMC's αe advantage into the comparison); "
            f"'ftsmc_alpha' is Yu & Man's fast terminal surface with the linear term (α = {FTSMC_ALPHA}, GFTSMC's), "
            "so it differs from GFTSMC only by the reaching law's −φs. Model-level convergence (s): "
            + ", ".join(f"{k} {_f(mn[k]['convergence_time_s'])}" for k in LAWS) + ".",
            "Model level = the paper's idealisation: τ on all nine coordinates, so x and y are pushed directly "
            "(a real quadrotor must tilt). The arm's pitch joints swing ±0.2 rad at 0.5 rad/s about the home pose "
            "(the coupling disturbance); joint damping and the unpowered servos' back-EMF are in the law's model "
            "(the nominal MuJoCo vehicle), the truth carries the disturbance.",
            "Flight level: take-off and hover at the start point (0.5 m off the path) with the product's laws, then "
            "each position law starts fresh from a forked copy of that same hover, with the product's IOHTC "
            "attitude law, through PX4's rate loop and allocator (firmware_params/uam_s500_xl430.params), at "
            "250 Hz, physics 0.5 ms; scored on the physics truth in the EKF frame; the estimate's own error "
            "(σ 2 cm, τ 5 s Gauss-Markov, sitl.sensors.estimator) stays in the score, as it does for a user. "
            f"Steady |e| max at flight level: GFTSMC {_f(fn['gftsmc']['steady_error_max'])} m, FTSMC "
            f"{_f(fn['ftsmc']['steady_error_max'])} m, SMC {_f(fn['smc']['steady_error_max'])} m — the 0.01 band "
            "is finer than the estimate the vehicle flies on.",
            "Robustness at model level: "
            + ", ".join(f"{law.upper()} {_f(res.metrics['model_disturbed'][law]['robustness_deviation'])} m" for law in LAWS)
            + " (paper: < 0.02 for GFTSMC/FTSMC). The paper's laws have no integral action, so the unknown weight "
            "(+20 % airframe and the payload ≈ 5 N, 2.3 m/s² on the nominal mass) leaves an equilibrium error set by "
            "the reaching law (φs + γ⌈s⌋^(q/p) = d): largest for FTSMC, which has no linear term. At flight level "
            "(the hover-thrust estimator learns the weight in the hover; GFTSMC also integrates s): "
            + ", ".join(f"{law.upper()} {_f(res.metrics['flight_disturbed'][law]['robustness_deviation'])} m" for law in LAWS)
            + ".",
            "Flight level flies the product's default glue: no arm feed-forward (control.arm_feedforward = off). "
            "A static arm-CoM torque feed-forward through the body-rate interface becomes a constant rate-setpoint "
            "offset τ_r·J⁻¹·τ_ff that PX4's rate loop follows on top of its integrator; with it on "
            "(uamctl.study.flight_sitl.prepare_hover(arm_feedforward=True)) the disturbed GFTSMC flight pitched up "
            "to ±60°, which is why the product ships it off.",
            "Flight-level GFTSMC has the integral of s (integral_gain 2 s⁻², the product default; the paper's law "
            "has none); the model level uses the paper's law (no integral).",
        ]
        notes.append(self._tuned_note(res))
        return notes

    def _tuned_note(self, res: StudyResult) -> str:
        from uamctl.tune.gains_file import file_header

        paper_gains = ("'Paper gains' rows: none — the text has two tables titled 'Parameters for FTSMC and GFTSMC', "
                       "one under the square and one under the spiral, and their numbers are lost in extraction. ")
        if "gftsmc_tuned" not in self._rows["flight"]:
            return paper_gains + (f"No 'tuned' rows: {TUNED_GAINS[self.path].name} is missing (uamctl tune --compare "
                                  f"gftsmc,ftsmc --objective tracking --mission {self.path} writes it).")
        fn, fd = res.metrics["flight_nominal"], res.metrics["flight_disturbed"]

        def row(k: str) -> str:
            a = fn[k]
            rms3 = math.sqrt(a["rms_x"] ** 2 + a["rms_y"] ** 2 + a["rms_z"] ** 2)
            return (f"{k}: RMS 3-D {_f(rms3)} m, convergence to 5 cm {_f(a['convergence_time_5cm_s'])} s, steady |e| max "
                    f"{_f(a['steady_error_max'])} m, peak m·a_cmd {_f(a['peak_input_net'])} N, Σ|Δu| "
                    f"{_f(a['input_variation_x'] + a['input_variation_y'] + a['input_variation_z'])} N, robustness dev. "
                    f"{_f(fd[k]['robustness_deviation'])} m")
        return (paper_gains + f"'tuned' rows (flight level only: the tuner flies the flight plant): this path's own "
                f"gain set, {TUNED_GAINS[self.path].name} — " + " ".join(file_header(TUNED_GAINS[self.path])) + " Flight level, "
                "nominal: " + "; ".join(row(k) for k in ("gftsmc", "gftsmc_tuned", "ftsmc", "ftsmc_tuned")) + ".")


class Seed000Square(_Seed000):
    path = "square"
    name = "seed000-square"
    title = "UAM-GFTSMC 2022: GFTSMC vs FTSMC vs SMC on the 2 m square"


class Seed000Spiral(_Seed000):
    path = "spiral"
    name = "seed000-spiral"
    title = "UAM-GFTSMC 2022: GFTSMC vs FTSMC vs SMC on the spiral"
