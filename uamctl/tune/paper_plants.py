"""Equal-budget tuning of every compared row on Barghandan 2023's own plants (``seed004-stewart``, ``seed004-fivebar``).

Barghandan 2023 tunes its gains with a genetic algorithm on a weighted tracking-error fitness; its
tuned values (its Tables 1-2) were lost in extraction, so the studies on its plants have no
"paper gains" row. This module gives each compared row of such a study (the ABST-GSMC paper
reconstruction, the product's ABST-GSMC, ANSMC, the PID) the same search: CMA-ES
(:func:`uamctl.tune.search.run_search`, the reasons are in its docstring), the same generations ×
population, the same CMA-ES seed, the same objective, over each law's tunable gains
(:data:`uamctl.tune.search.TUNABLE`, declared bounds) starting from the row's study gains.

**Objective** (:class:`PaperPlantObjective`): the study's own run of the row
(``seed004_stewart.run_row`` / ``seed004_fivebar.run_row``: the MuJoCo plant, the study's
reference, sensors and sample time) scored by :func:`uamctl.tune.closed_loop.fitness`,
``J = Σ_coords (IAE + ITAE) + w_iadu · Σ IADU`` on the true error (pose error on the Stewart
platform, task-space error on the 5-bar) and the actuator forces (leg forces, joint torques).
``w_iadu`` per plant (:data:`IADU_WEIGHT`) is chosen so that at the study's default gains the
IADU term is of the order of the error terms (the forces' scale differs from the arm's N·m by
decades); it is the same for every row of a plant. The Stewart platform is tuned on the mm²
noise reading (the one in which the laws hold the platform) with a noise draw (seed
:data:`TUNE_NOISE_SEED`) that none of the study's seeds uses, so the study's seeds stay out of sample.

Writes one TOML table per study *row* (``["abstgsmc (product)"]`` …, with ``law = "abstgsmc"``
and the row's full gains; not the ``[kind.law]`` layout of a gains file, because two rows of
one law are tuned separately), the command and each row's objective before and after in its
header; the study loads it as its '(tuned)' rows (:func:`read_tuned`), from
``uamctl/data/seed004_stewart_tuned_rows.toml`` / ``seed004_fivebar_tuned_rows.toml``.
Run: ``python -m uamctl.tune.paper_plants seed004-stewart --out FILE``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from uamctl.config.schema import ConfigError, load_section
from uamctl.tune.closed_loop import FAILED_FITNESS, ClosedLoopRun, FitnessWeights, fitness

STUDIES = ("seed004-stewart", "seed004-fivebar")
IADU_WEIGHT = {"seed004-stewart": 1e-8, "seed004-fivebar": 1e-4}
TUNE_NOISE_SEED = 100
STEWART_CONDITION = "noise_mm2"


def _rows(study: str) -> dict[str, tuple[str, dict[str, Any]]]:
    """``{row: (law, the row's study gains)}`` of a study on a paper's plant."""
    if study == "seed004-stewart":
        from uamctl.model.stewart import StewartGeometry
        from uamctl.study import seed004_stewart as st

        pid = st.pid_gains(StewartGeometry(), st.PID_OMEGA_N)
        return {row: (law, dict(pid) if law == "pid" else dict(g)) for row, (law, g, _space) in st.LAWS.items()}
    if study == "seed004-fivebar":
        from uamctl.study import seed004_fivebar as fb

        return {row: (law, dict(g)) for row, (law, g) in fb.study_rows().items()}
    raise ConfigError(f"no paper-plant tuning for study {study!r} (studies: {', '.join(STUDIES)})")


@dataclass(frozen=True, slots=True)
class PaperPlantObjective:
    """``J(gains)`` of one study row on its paper plant (picklable: evaluations run in worker processes)."""

    study: str
    row: str
    duration_s: float

    def __call__(self, gains: Mapping[str, Any]) -> float:
        law, base = _rows(self.study)[self.row]
        g = {**base, **dict(gains)}
        try:
            t, err, force, finite = self._run(law, g)
        except ConfigError:
            return FAILED_FITNESS
        run = ClosedLoopRun(t, err, force, np.zeros_like(err), finite and bool(np.isfinite(err).all()))
        return fitness(run, FitnessWeights(iadu=IADU_WEIGHT[self.study]))

    def _run(self, law: str, g: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        if self.study == "seed004-stewart":
            from uamctl.model.stewart import StewartGeometry, StewartModel
            from uamctl.study import seed004_stewart as st

            geometry = StewartGeometry()
            pref = st.pose_reference(geometry.home)
            space = st.LAWS[self.row][2]
            tr, _pose, err, f, _vals = st.run_row(geometry, StewartModel(geometry), st._plants(geometry), law, g, space,
                                                  STEWART_CONDITION, TUNE_NOISE_SEED, self.duration_s, pref,
                                                  st.leg_reference(geometry, pref))
            return tr.t_s, err, f, tr.finite
        from uamctl.study import seed004_fivebar as fb

        tr, err, _m = fb.run_row(law, g, self.duration_s)
        return tr.t_s, err, tr.torque_nm, tr.finite


def tune_study(study: str, *, generations: int, popsize: int, seed: int, workers: int, duration_s: float,
               progress: bool = True) -> str:
    """Tune every row of ``study`` with the same budget; the gains file's text."""
    from uamctl.control.arm.registry import ARM_LAWS
    from uamctl.control.gains import law_entry
    from uamctl.tune.search import run_search, search_space

    rows = _rows(study)
    texts = [
        f"# Gains tuned for {study}: every compared row with the same optimizer (CMA-ES), budget ({generations} generations "
        f"x {popsize}), CMA-ES seed {seed} and objective (uamctl.tune.paper_plants: the study's own run, "
        f"{duration_s:g} s, J = sum IAE + ITAE + {IADU_WEIGHT[study]:g} * IADU"
        + (f", {STEWART_CONDITION} noise, draw {TUNE_NOISE_SEED}" if study == "seed004-stewart" else "") + ").",
        f"# Made on {time.strftime('%Y-%m-%d', time.gmtime())} by: python -m uamctl.tune.paper_plants {study} "
        f"--generations {generations} --popsize {popsize} --seed {seed} --duration {duration_s:g}",
    ]
    body = []
    for row, (law, base) in rows.items():
        dims = search_space(law)
        start = {d.name: min(max(float(base.get(d.name, d.start)), d.lo), d.hi) for d in dims}
        obj = PaperPlantObjective(study, row, duration_s)
        t0 = time.process_time(), time.perf_counter()

        def report(gen: int, total: int, best: float, evals: int, row: str = row) -> None:
            if progress:
                print(f"{row}: generation {gen}/{total} best {best:.5g} ({evals} evaluations)", file=sys.stderr, flush=True)

        res = run_search(law, obj, dims, generations=generations, popsize=popsize, workers=workers, seed=seed,
                         start=start, base_gains=base, progress=report)
        better = res.tuned_objective < res.start_objective
        chosen = {**base, **(dict(res.tuned_gains) if better else {})}
        gains_cls = law_entry(ARM_LAWS, "arm", law).gains_type
        full = load_section(gains_cls, chosen, prefix=f"arm.{law}")
        table = {f.name: getattr(full, f.name) for f in dataclasses.fields(full)
                 if not dataclasses.is_dataclass(getattr(full, f.name))}
        line = (f"# {row}: objective start {res.start_objective:.6g} -> tuned {res.tuned_objective:.6g}, "
                f"{res.evaluations} evaluations, {time.perf_counter() - t0[1]:.0f} s wall"
                + ("" if better else "; no improvement: the study gains are kept"))
        texts.append(line)
        print(line.lstrip("# "), flush=True)
        from uamctl.tune.gains_file import _value

        body.append(f'["{row}"]\nlaw = "{law}"\n' + "\n".join(f"{k} = {_value(v)}" for k, v in table.items()
                                                             if v is not None) + "\n")
    return "\n".join(texts) + "\n\n" + "\n".join(body)


def read_tuned(path: Path, rows: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """``{row: gains}`` from a file :func:`tune_study` wrote; a missing file gives ``{}``. A table
    naming no study row, or gains its law's dataclass refuses, is a ConfigError."""
    from uamctl.control.arm.registry import ARM_LAWS
    from uamctl.control.gains import law_entry

    if not path.exists():
        return {}
    try:
        raw = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise ConfigError(f"{path}: cannot read tuned gains: {exc}") from None
    out = {}
    for row, table in raw.items():
        if row not in rows or not isinstance(table, dict):
            raise ConfigError(f"{path}: [{row!r}] is not a row of the study (rows: {', '.join(rows)})")
        table = dict(table)
        law = table.pop("law", None)
        if law != rows[row][0]:
            raise ConfigError(f"{path}: [{row!r}] law = {law!r}, the row's law is {rows[row][0]!r}")
        load_section(law_entry(ARM_LAWS, "arm", law).gains_type, table, prefix=f"{path.name}.{row}")
        out[row] = table
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m uamctl.tune.paper_plants", description=__doc__.split("\n\n")[0])
    p.add_argument("study", choices=STUDIES)
    p.add_argument("--generations", type=int, default=6)
    p.add_argument("--popsize", type=int, default=6)
    p.add_argument("--seed", type=int, default=1, help="CMA-ES seed")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--duration", type=float, default=None, help="seconds of the study's run (default: the study's)")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    if a.generations < 1 or a.popsize < 2 or a.workers < 1:
        raise SystemExit("need --generations >= 1, --popsize >= 2, --workers >= 1")
    if a.duration is not None and not (a.duration > 0 and math.isfinite(a.duration)):
        raise SystemExit("--duration must be a positive number of seconds")
    if a.duration is None:
        from uamctl.study import seed004_fivebar, seed004_stewart

        a.duration = (seed004_stewart if a.study == "seed004-stewart" else seed004_fivebar).DURATION_S
    text = tune_study(a.study, generations=a.generations, popsize=a.popsize, seed=a.seed, workers=a.workers,
                      duration_s=a.duration)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(text)
    read_tuned(a.out, _rows(a.study))
    print(f"gains: {a.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
