"""Messaoui 2023's experiment on our plant: IOHTC against IBSSMC, TTC, BSC and PID tracking the attitude sinusoids.

Messaoui 2023's experiment: ``φ_d = 10 sin(0.08 t)``, ``θ_d = −10 sin(0.08 t)``, ``ψ_d = −7.5 cos(0.08 t)``
(degrees) with 130 g fixed at the tip of the rear-left arm (at the rotor 1 hub, PX4 order); ISE per
axis on the Euler-angle errors, IADU per axis on the law's control input (its torque command,
N·m), RPD against IBSSMC (the paper: 60 %, 36.08 %, 76.60 % on u_φ, u_θ, u_ψ).

**Rows.** Every law runs twice (docs/references.md, "Messaoui 2023"): as the **paper
reconstruction** (the paper's Euler-angle errors; IOHTC with the smooth sign everywhere,
``near_zero = "tanh"``, no chord; ϖ = 1) and as the **product** ships it (rotation-vector errors;
IOHTC's bounded-stiffness chord near zero). RPD is taken against IBSSMC of the same row set. IOHTC's
paper reconstruction also runs with ϖ ≠ 1 in both readings of the text (a scale, an exponent).
The paper published no gains (its tuned values and its Table 2 are missing from the text): every
law runs the registry's defaults, so there is no "paper gains" row, and no gain was tuned to match.

**Levels.** (1) The headline, **the gimbal stand** (``uamctl.study.flight_stand``): the product's
``uamctl fly --stand gimbal --mission attitude`` through the real flight core, PX4's rate loop and
rotors in the SITL, truth-scored — the bench setting of the paper's Fig. 2 on our vehicle, where
the paper reconstruction's limit cycle shows. (2) The **model stand**
(``uamctl.study.flight_model.run_attitude_stand``): the law's torque straight on the MuJoCo body (as
the paper's law commanded its autopilot's mixer), with the SITL estimator's noise levels on what the
law reads. (3) **Free flight** (``uamctl.study.flight_sitl.fly_attitude``) at 2 m with an altitude
hold. Seeds: ``StudyContext.seeds`` runs of the stands for IOHTC and IBSSMC of both row sets (bootstrap
95 % intervals over seeds, a verdict only where an interval excludes 0); the rest at the first seed.
Duration: one full period (78.5 s) times ``StudyContext.duration_scale``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamctl.analysis.metrics import iadu, ise, rms, rpd, saturation_time
from uamctl.analysis.stats import Interval, bootstrap_mean_ci, verdict
from uamctl.control.iohtc import IohtcGains
from uamctl.study.base import StudyContext, StudyResult, Table
from uamctl.study.paper import SEED001_RPD_VS_IBSSMC_PERCENT
from uamctl.study.seed000 import run_jobs

LAWS = ("pid", "bsc", "ibssmc", "ttc", "iohtc")
BASELINE = "ibssmc"
PERIOD_S = 2.0 * math.pi / 0.08
LOAD_KG = 0.13
LOAD_ROTOR = 1   # rear-left in PX4 order (0 FR, 1 RL, 2 FL, 3 RR)
AXES = ("roll", "pitch", "yaw")
CONDITION = "flight_load130g"
STAND = "model_stand_load130g"
GIMBAL = "gimbal_stand_load130g"
HOVER_HEIGHT_M = 2.0
SETTLE_S = 3.0   # rate spectra from here on (the start-up transient is not the limit cycle)
# what the model stand's law reads: the SITL estimator's noise levels (sitl.sensors.estimator)
STAND_NOISE = (0.003, 0.002)

PAPER = "paper reconstruction"
PRODUCT = "product"
VARPI = "ϖ reading"
TUNED = "tuned"
EULER: Mapping[str, Any] = {"plant": {"error_form": "euler"}}
IOHTC_PAPER: Mapping[str, Any] = {"near_zero": "tanh", "plant": {"error_form": "euler"}}


@dataclass(frozen=True, slots=True)
class Row:
    key: str                       # JSON key: "<law>.<row>"
    law: str
    block: str
    gains: Mapping[str, Any] | None
    label: str


def _paper_row(law: str) -> Row:
    if law == "iohtc":
        return Row("iohtc.paper", law, PAPER, IOHTC_PAPER, "IOHTC: Euler errors, σ_υ = tanh everywhere (no chord), ϖ = 1")
    if law == "pid":   # PX4's law: its quaternion error is the law itself (the paper's PID is not given)
        return Row("pid.paper", law, PAPER, None, "PID: PX4's attitude P + rate PID (the paper's PID is not given)")
    return Row(f"{law}.paper", law, PAPER, EULER, f"{law.upper()}: Euler errors")


def _varpi_row(reading: str, w: float) -> Row:
    g = dict(IOHTC_PAPER, varpi=(w, w, w), varpi_reading=reading)
    form = f"{w:g}·tanh(x/υ)" if reading == "scale" else f"⌈tanh(x/υ)⌋^{w:g}"
    return Row(f"iohtc.paper_varpi_{reading}_{w:g}", "iohtc", VARPI, g, f"IOHTC paper reconstruction, σ = {form}")


PAPER_ROWS = tuple(_paper_row(law) for law in ("iohtc", "ibssmc", "ttc", "bsc", "pid"))
PRODUCT_ROWS = tuple(Row(f"{law}.product", law, PRODUCT, None, f"{law.upper()}: the product's defaults")
                     for law in ("iohtc", "ibssmc", "ttc", "bsc", "pid"))
VARPI_ROWS = tuple(_varpi_row(rd, w) for rd in ("scale", "exponent") for w in (0.5, 2.0))
# the rows run at every seed on the stands (the must-show comparison and its product counterpart)
SEEDED = ("iohtc.paper", "ibssmc.paper", "iohtc.product", "ibssmc.product")
_LINEAR_RATIO = IohtcGains().linear_ratio[0]   # the product's near-zero chord half-width in υ (roll/pitch)


def _baseline_key(row: Row) -> str:
    return {PRODUCT: "ibssmc.product", TUNED: "ibssmc.tuned"}.get(row.block, "ibssmc.paper")


def tuned_rows(gains_path) -> tuple[Row, ...]:  # type: ignore[no-untyped-def]
    """'tuned' rows from a gains TOML (``uamctl tune --compare iohtc,ibssmc`` writes one): its
    ``[attitude.iohtc]`` and ``[attitude.ibssmc]`` tables, both needed (a tuned law is compared
    with a tuned baseline), each validated by the law's registry before anything runs."""
    if gains_path is None:
        return ()
    from uamctl.config.schema import ConfigError, load_toml
    from uamctl.control.registry import make_attitude_law

    doc, _ = load_toml(gains_path, "gains file")
    att = doc.get("attitude", {})
    missing = [law for law in ("iohtc", "ibssmc") if not isinstance(att.get(law), dict)]
    if missing:
        raise ConfigError(f"{gains_path}: seed001-attitude's tuned rows need [attitude.iohtc] and [attitude.ibssmc] "
                          f"tables (uamctl tune --compare iohtc,ibssmc writes both); missing: "
                          + ", ".join(f"[attitude.{m}]" for m in missing))
    rows = []
    for law in ("iohtc", "ibssmc"):
        make_attitude_law(law, att[law])   # refuse a bad table now, not after an hour of runs
        rows.append(Row(f"{law}.tuned", law, TUNED, att[law], f"{law.upper()}: tuned gains from {gains_path.name}"))
    return tuple(rows)


def _load_mass():  # type: ignore[no-untyped-def]
    from sitl.physics.disturbances import mass_at_rotor
    from uamctl.model.vehicle import load_vehicle

    return mass_at_rotor(load_vehicle(), LOAD_ROTOR, LOAD_KG)


def _runs(duration_s: float, seed: int, rows: tuple[Row, ...]) -> dict[str, Any]:
    """Every row from one shared hover (2 m, at the reference's initial heading), forked copies."""
    from functools import partial

    from uamctl.references.attitude_sinusoid import AttitudeSinusoid
    from uamctl.study.flight_sitl import FlightDisturbance, fork_each, prepare_hover

    pm = _load_mass()
    d = FlightDisturbance(point_masses=((pm.mass_kg, pm.position_frd_m),))
    ref = AttitudeSinusoid()
    yaw0 = ref.euler(0.0)[0][2]
    prepare = partial(prepare_hover, (0.0, 0.0, -HOVER_HEIGHT_M), yaw0, disturbance=d, seed=seed, height_above_ground=True)
    runs = fork_each(prepare, [partial(_fly, law=r.law, gains=r.gains, reference=ref, duration_s=duration_s) for r in rows])
    return {r.key: run for r, run in zip(rows, runs, strict=True)}


def _stand(job: tuple[Row, float, int]):  # type: ignore[no-untyped-def]
    from uamctl.references.attitude_sinusoid import AttitudeSinusoid
    from uamctl.study.flight_model import run_attitude_stand

    row, duration_s, seed = job
    r = run_attitude_stand(row.law, AttitudeSinusoid(), duration_s, point_masses=(_load_mass(),), seed=seed,
                           gains=row.gains, sensor_noise=STAND_NOISE)
    return row.key, seed, r


def _gimbal(job: tuple[Row, str, int]):  # type: ignore[no-untyped-def]
    from uamctl.study.flight_stand import run_gimbal_stand

    row, mission, seed = job
    return row.key, seed, run_gimbal_stand(row.law, row.gains, seed=seed, load_kg=LOAD_KG, load_rotor=LOAD_ROTOR,
                                           mission=mission)


def _fly(prep, *, law: str, gains, reference, duration_s: float):  # type: ignore[no-untyped-def]
    from uamctl.study.flight_sitl import fly_attitude

    return fly_attitude(prep, law, reference, duration_s, attitude_gains=gains)


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def _f(v: float) -> str:
    if math.isinf(v) or math.isnan(v):
        return "n/a" if math.isnan(v) else "∞"
    if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e4):
        return f"{v:.3g}"
    return f"{v:.4g}"


def score(t: np.ndarray, eul: np.ndarray, ref: np.ndarray, u: np.ndarray, sat: np.ndarray,
          body_rate: np.ndarray | None = None) -> dict[str, float]:
    """ISE, IADU, RMS and max error per axis, saturation time; with ``body_rate``, its spectrum
    after ``SETTLE_S`` (std, dominant frequency, RMS in 3–7 Hz) per axis."""
    from uamctl.study.flight_stand import rate_spectrum

    e = _wrap(eul - ref)
    ise_v, iadu_v, rr = np.atleast_1d(ise(t, e)), np.atleast_1d(iadu(t, u)), np.atleast_1d(rms(e))
    out: dict[str, float] = {}
    for i, ax in enumerate(AXES):
        out[f"ise_{ax}"] = float(ise_v[i])
        out[f"iadu_{ax}"] = float(iadu_v[i])
        out[f"rms_{ax}_rad"] = float(rr[i])
        out[f"max_abs_error_{ax}_rad"] = float(np.max(np.abs(e[:, i])))
    out["saturation_time_s"] = saturation_time(t, sat)
    out["duration_s"] = float(t[-1] + (t[1] - t[0]))
    if body_rate is not None:
        sel = t >= SETTLE_S
        if np.count_nonzero(sel) < 64:
            sel = np.ones_like(t, dtype=bool)
        sp = rate_spectrum(body_rate[sel])
        for i, ax in enumerate(AXES):
            out[f"rate_std_{ax}_rad_s"] = float(sp["std"][i])
            out[f"rate_peak_{ax}_hz"] = float(sp["freq"][i])
            out[f"rate_3_7hz_rms_{ax}_rad_s"] = float(sp["band"][i])
    return out


def _with_rpd(by_key: dict[str, dict[str, float]], rows: tuple[Row, ...]) -> None:
    """Add RPD against IBSSMC of the same row set (same seed), in place."""
    for row in rows:
        base = by_key.get(_baseline_key(row))
        m = by_key.get(row.key)
        if base is None or m is None:
            continue
        for ax in AXES:
            for idx in ("iadu", "ise"):
                m[f"rpd_{idx}_{ax}_percent"] = float(rpd(base[f"{idx}_{ax}"], m[f"{idx}_{ax}"]))


def aggregate(per_seed: dict[str, list[dict[str, float]]], res: StudyResult, cond: str) -> dict[str, dict[str, Interval]]:
    """Mean and bootstrap 95 % interval over seeds of every metric of every row, into ``res``
    (``<metric>``, and with more than one seed ``<metric>_ci_lo``/``_ci_hi``, ``n_seeds``)."""
    out: dict[str, dict[str, Interval]] = {}
    for key, runs in per_seed.items():
        out[key] = {}
        for metric in runs[0]:
            iv = bootstrap_mean_ci([r[metric] for r in runs])
            out[key][metric] = iv
            res.put(cond, key, metric, iv.mean)
            if iv.n > 1:
                res.put(cond, key, f"{metric}_ci_lo", iv.lo)
                res.put(cond, key, f"{metric}_ci_hi", iv.hi)
        res.put(cond, key, "n_seeds", float(len(runs)))
    return out


def _ci(iv: Interval | None) -> str:
    if iv is None:
        return "–"
    if iv.n < 2:
        return _f(iv.mean)
    return f"{_f(iv.mean)} [{_f(iv.lo)}, {_f(iv.hi)}]"


class Seed001Attitude:
    name = "seed001-attitude"
    title = "Messaoui 2023: IOHTC vs TTC, IBSSMC, BSC, PID tracking attitude sinusoids with 130 g on an arm"

    def run(self, ctx: StudyContext) -> StudyResult:
        t_wall = time.perf_counter()
        res = StudyResult(self.name, self.title, paper=(
            "Messaoui 2023 (IOHTC attitude control): sinusoidal attitude references, 130 g at the rear-left arm's tip; "
            "ISE and IADU, RPD of IOHTC against IBSSMC 60 % / 36.08 % / 76.60 % (u_φ, u_θ, u_ψ); "
            "equations and every reconstruction: docs/references.md, 'Messaoui 2023 as the text supports it'"))
        duration = PERIOD_S * ctx.duration_scale
        seeds = [ctx.seed + i for i in range(ctx.seeds)]
        tuned = tuned_rows(ctx.gains_path)
        stand_rows = PAPER_ROWS + PRODUCT_ROWS + VARPI_ROWS + tuned
        by_key = {r.key: r for r in stand_rows}
        jobs_extra = [(by_key[k], s) for s in seeds[1:] for k in SEEDED]
        # the stand mission runs at least a quarter period (uamctl.flight.missions' bound)
        mission = f"attitude:0.08:{max(ctx.duration_scale, 0.25):g}"
        gimbal = run_jobs([(r, mission, seeds[0]) for r in stand_rows] + [(r, mission, s) for r, s in jobs_extra], _gimbal)
        stands = run_jobs([(r, duration, seeds[0]) for r in stand_rows] + [(r, duration, s) for r, s in jobs_extra], _stand)
        flights = _runs(duration, seeds[0], PAPER_ROWS + PRODUCT_ROWS + tuned)
        ivs: dict[str, dict[str, dict[str, Interval]]] = {}
        for cond, runs, with_rate in ((GIMBAL, gimbal, True), (STAND, stands, False)):
            per_seed: dict[int, dict[str, dict[str, float]]] = {}
            for key, seed, r in runs:
                u = r.torque_nm
                per_seed.setdefault(seed, {})[key] = score(r.t_s, r.euler_rad, r.euler_ref_rad, u, r.saturated,
                                                           r.body_rate_rad_s if with_rate else None)
                per_seed[seed][key]["wall_time_s"] = r.wall_time_s
            for m in per_seed.values():
                _with_rpd(m, stand_rows)
            merged: dict[str, list[dict[str, float]]] = {}
            for s in seeds:
                for key, one in per_seed.get(s, {}).items():
                    merged.setdefault(key, []).append(one)
            ivs[cond] = aggregate(merged, res, cond)
        fm: dict[str, dict[str, float]] = {}
        for key, f in flights.items():
            fm[key] = score(f.t_s, f.euler_rad, f.euler_ref_rad, f.torque_cmd_nm, f.law_saturated)
            fm[key]["motor_saturation_time_s"] = saturation_time(f.t_s, f.motor_saturated)
            fm[key]["airborne"] = float(f.airborne)
            fm[key]["wall_time_s"] = f.wall_time_s
        _with_rpd(fm, PAPER_ROWS + PRODUCT_ROWS + tuned)
        ivs[CONDITION] = aggregate({k: [m] for k, m in fm.items()}, res, CONDITION)
        res.tables += self._tables(ivs, duration, len(seeds), by_key, tuned)
        if ctx.make_figures:
            res.figures += self._figures(ctx, flights, {k: r for k, s, r in gimbal if s == seeds[0]})
        res.notes += self._notes(ivs, duration, len(seeds))
        res.wall_time_s = time.perf_counter() - t_wall
        return res

    @staticmethod
    def _tables(ivs: dict[str, dict[str, dict[str, Interval]]], duration: float, n_seeds: int,
                rows: Mapping[str, Row], tuned: tuple[Row, ...]) -> list[Table]:
        g, s, f = ivs[GIMBAL], ivs[STAND], ivs[CONDITION]
        paper = SEED001_RPD_VS_IBSSMC_PERCENT
        tables = []
        main_rows = PAPER_ROWS + PRODUCT_ROWS + tuned
        cols = ("row", "law") + tuple(f"ISE {a}" for a in AXES) + tuple(f"IADU {a}" for a in AXES) + (
            "rate σ roll rad/s", "rate σ pitch rad/s", "rate peak roll/pitch Hz", "seeds")
        body: list[tuple[object, ...]] = []
        for r in main_rows:
            m = g[r.key]
            body.append((r.block, r.label) + tuple(_ci(m[f"ise_{a}"]) for a in AXES)
                        + tuple(_ci(m[f"iadu_{a}"]) for a in AXES)
                        + (_ci(m["rate_std_roll_rad_s"]), _ci(m["rate_std_pitch_rad_s"]),
                           f"{_f(m['rate_peak_roll_hz'].mean)} / {_f(m['rate_peak_pitch_hz'].mean)}",
                           str(m["ise_roll"].n)))
        body.append(("paper gains", "not published: the text gives neither the tuned gains nor its Table 2's numbers")
                    + ("n/a",) * (len(cols) - 2))
        if not tuned:
            body.append(("tuned", "not run: pass a gains file from uamctl tune --compare iohtc,ibssmc (--gains)")
                        + ("n/a",) * (len(cols) - 2))
        tables.append(Table(
            "Headline — gimbal stand through PX4's rate loop, 130 g at the rear-left arm (paper reconstruction first)",
            cols, tuple(body),
            caption=(f"uamctl fly --stand gimbal --mission attitude in lockstep with the SITL, {duration:.1f} s of the "
                     "sinusoids; ISE (rad²·s) on the truth's Euler errors, IADU = Σ|Δu| of the law's torque command "
                     f"(N·m) at 250 Hz, body-rate spectrum after {SETTLE_S:.0f} s. Mean [bootstrap 95 % CI] over "
                     "seeds where more than one ran. Gains: the registry's defaults for both row sets.")))
        rpd_rows: list[tuple[object, ...]] = []
        for lvl, mm in (("gimbal stand", g), ("model stand", s)):
            for blk, key in ((PAPER, "iohtc.paper"), (PRODUCT, "iohtc.product")) + ((TUNED, "iohtc.tuned"),) * bool(tuned):
                for idx in ("iadu", "ise"):
                    for a in AXES:
                        iv = mm[key][f"rpd_{idx}_{a}_percent"]
                        rpd_rows.append((lvl, blk, idx.upper(), a, _ci(iv),
                                         _f(paper[a]) if idx == "iadu" else "–",
                                         verdict(iv, "IOHTC better", "IBSSMC better")))
        tables.append(Table(
            "RPD (%) of IOHTC against IBSSMC of the same row set, with bootstrap 95 % CIs over seeds",
            ("level", "row", "index", "axis", "RPD % (ours)", "RPD % (paper)", "verdict"), tuple(rpd_rows),
            caption=("RPD = (J_IBSSMC − J_IOHTC)/J_IBSSMC·100 % per seed (paired: same seed, same noise), positive = "
                     f"IOHTC better; {n_seeds} seed(s). The paper's three numbers are on the control inputs (IADU).")))
        vr = ("iohtc.paper",) + tuple(r.key for r in VARPI_ROWS)
        tables.append(Table(
            "The smooth function's ϖ, both readings (IOHTC paper reconstruction, first seed)",
            ("σ(x)", "level") + tuple(f"ISE {a}" for a in AXES) + tuple(f"IADU {a}" for a in AXES)
            + ("rate σ roll rad/s", "rate peak roll Hz"),
            tuple((("tanh(x/υ) (ϖ = 1, both readings)" if k == "iohtc.paper" else rows[k].label.split("σ = ")[1]), lvl)
                  + tuple(_f(mm[k][f"ise_{a}"].mean) for a in AXES)
                  + tuple(_f(mm[k][f"iadu_{a}"].mean) for a in AXES)
                  + ((_f(mm[k]["rate_std_roll_rad_s"].mean), _f(mm[k]["rate_peak_roll_hz"].mean)) if lvl == "gimbal stand"
                     else ("–", "–"))
                  for k in vr for lvl, mm in (("gimbal stand", g), ("model stand", s))),
            caption="'scale': σ = ϖ·tanh(x/υ) (ϖ multiplies every term, like all four gains); 'exponent': "
                    "σ = |tanh(x/υ)|^ϖ·sign(x) (ϖ < 1 sharpens the sign, ϖ > 1 softens it near zero). The ϖ = 1 row is "
                    "the seed mean where several seeds ran."))
        for mm, title, extra in (
                (s, "model stand (the law's torque straight on the body; the SITL estimator's noise on what it reads)",
                 ()),
                (f, "free flight at 2 m (PX4's rate loop, altitude hold)", ("motor_saturation_time_s",))):
            tables.append(Table(
                f"ISE (rad²·s) and IADU (N·m) per axis, {title}, 130 g at the rear-left arm",
                ("row", "law") + tuple(f"ISE {a}" for a in AXES) + tuple(f"IADU {a}" for a in AXES)
                + ("saturation s",) + tuple(e.replace("_", " ") for e in extra),
                tuple((r.block, r.law) + tuple(_ci(mm[r.key][f"ise_{a}"]) for a in AXES)
                      + tuple(_ci(mm[r.key][f"iadu_{a}"]) for a in AXES) + (_ci(mm[r.key]["saturation_time_s"]),)
                      + tuple(_ci(mm[r.key][e]) for e in extra) for r in main_rows),
                caption=f"{duration:.1f} s; IADU = Σ|Δu| of the law's torque command at 250 Hz."))
        return tables

    def _figures(self, ctx: StudyContext, runs: dict, gimbal: dict) -> list:  # type: ignore[type-arg]
        from uamctl.study.flight_figures import axes_figure

        d = ctx.out_dir / "figures"
        deg = 180.0 / math.pi
        keys = ("iohtc.paper", "iohtc.product", "ibssmc.paper", "ibssmc.product")
        g = {k: gimbal[k] for k in keys if k in gimbal}
        ref = next(iter(runs.values()))
        return [
            axes_figure(d / f"{self.name}_gimbal_errors.png", "gimbal stand: attitude error per axis",
                        {k: r.t_s for k, r in g.items()}, {k: _wrap(r.euler_rad - r.euler_ref_rad) * deg for k, r in g.items()},
                        AXES, "deg"),
            axes_figure(d / f"{self.name}_gimbal_rates.png", "gimbal stand: truth body rate per axis",
                        {k: r.t_s for k, r in g.items()}, {k: r.body_rate_rad_s for k, r in g.items()}, AXES, "rad/s"),
            axes_figure(d / f"{self.name}_gimbal_inputs.png", "gimbal stand: the law's torque command per axis",
                        {k: r.t_s for k, r in g.items()}, {k: r.torque_nm for k, r in g.items()}, AXES, "N·m"),
            axes_figure(d / f"{self.name}_tracking.png", "free flight: attitude tracking, 130 g at the rear-left arm",
                        {k: r.t_s for k, r in runs.items()}, {k: r.euler_rad * deg for k, r in runs.items()}, AXES, "deg",
                        reference=(ref.t_s, ref.euler_ref_rad * deg)),
            axes_figure(d / f"{self.name}_errors.png", "free flight: attitude tracking error per axis",
                        {k: r.t_s for k, r in runs.items()},
                        {k: _wrap(r.euler_rad - r.euler_ref_rad) * deg for k, r in runs.items()}, AXES, "deg"),
        ]

    @staticmethod
    def _notes(ivs: dict[str, dict[str, dict[str, Interval]]], duration: float, n_seeds: int) -> list[str]:
        g = ivs[GIMBAL]
        pr, pd = g["iohtc.paper"], g["iohtc.product"]

        def two(m: dict[str, Interval], k: str) -> str:
            return f"{_f(m[k.format('roll')].mean)}/{_f(m[k.format('pitch')].mean)}"

        return [
            "Why the product changes the paper's law (measured on the gimbal stand above): the paper reconstruction's "
            f"body rate oscillates at {two(pr, 'rate_peak_{}_hz')} Hz (roll/pitch) with σ {two(pr, 'rate_std_{}_rad_s')} "
            f"rad/s, of which {two(pr, 'rate_3_7hz_rms_{}_rad_s')} rad/s in 3–7 Hz; the product's chord near zero "
            f"gives σ {two(pd, 'rate_std_{}_rad_s')} rad/s. The law's local stiffness k1·|e1|^(−2/3)/3 is unbounded as "
            "e1 → 0 and the loop through PX4's rate loop (τ_r ≈ 48 ms) and 45 ms rotors cannot hold it; with the torque "
            "straight on the body (model stand) there is no such delay and the paper's form is not penalised that way.",
            "Rows: 'paper reconstruction' = the text's form (Euler errors for every law but PX4's PID, IOHTC with "
            "σ_υ = tanh in all four terms, no near-zero chord, ϖ = 1); 'product' = what uamctl flies (rotation-vector "
            f"errors, IOHTC's chord inside {_LINEAR_RATIO:g}υ on roll/pitch). ϖ: the text names two constants of its smooth function "
            "(ϖ, υ) but its formula is lost; both readings run (table above). Every law runs its registry defaults in "
            "both row sets; IBSSMC's gains are per axis like IOHTC's (same tuning freedom) but at their defaults, "
            "equal on the three axes. 'tuned' rows (with --gains FILE from uamctl tune --compare iohtc,ibssmc: the "
            "same optimizer, budget, objective and seeds for both, per axis, in the product's form) run at the first "
            "seed; RPD of tuned IOHTC is against tuned IBSSMC.",
            f"Seeds: {n_seeds}; the stands run IOHTC and IBSSMC of both row sets at every seed (the gimbal stand's "
            "noise is the SITL's seeded estimator and rotor noise; the model stand adds white noise of σ "
            f"{STAND_NOISE[0]} rad / {STAND_NOISE[1]} rad/s to what the law reads), the other rows and free flight at "
            "the first seed. Intervals are percentile bootstrap 95 % over seeds of the mean; RPD is paired per seed.",
            f"Duration {duration:.1f} s of the 78.5 s period. Free flight: take-off and hover with GFTSMC + IOHTC, then "
            "the law under test starts fresh from a forked copy of the same hover, altitude hold on the thrust, "
            "horizontal position free; the product's default glue (no arm feed-forward; the 130 g load is unknown "
            "to every law).",
        ]

