"""``uamctl tune LAW`` / ``uamctl tune --compare LAW1,LAW2``: tune gains with CMA-ES, write a gains TOML.

    uamctl tune abstgsmc --study seed004-arm --objective tracking --generations 10 --popsize 8
    uamctl tune pid --objective step --param kp=0.5:20 --out out/pid_gains.toml
    uamctl tune iohtc --objective step                       # attitude law, flight plant
    uamctl tune --compare iohtc,ibssmc --objective step --executor ray
    uamctl tune --compare gftsmc,ftsmc,smc,pid --plant flight --objective tracking
    uamctl tune --compare gftsmc,ftsmc --objective tracking --mission spiral

Arm laws run in closed loop on the closed-form arm (or the SITL's MuJoCo arm) of
:mod:`uamctl.tune.objectives`; the flight laws on the flight plant (:mod:`uamctl.tune.flight`:
the companion law through the PX4 emulation onto MuJoCo): attitude laws on Messaoui 2023's step
bounds then ISE/IADU (``--objective step``), position laws on a tracking objective
(``--objective tracking``, on ``--mission square`` or ``spiral``). ``pid`` names an arm, an attitude and a position law: it is the arm's
unless ``--plant flight`` (then the objective picks attitude or position). ``--compare`` gives
every law the same optimizer, budget (generations × popsize), objective, seeds and CMA-ES seed and
writes one gains file with every law's table. Evaluations run on ``--executor local|ray``.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path
from typing import Any

from uamctl.config.schema import ConfigError


def _bounds(items: list[str]) -> dict[str, tuple[float, float]]:
    out: dict[str, tuple[float, float]] = {}
    for item in items:
        try:
            name, rng = item.split("=", 1)
            lo_s, hi_s = rng.split(":", 1)
            out[name.strip()] = (float(lo_s), float(hi_s))
        except ValueError:
            raise ConfigError(f"--param {item!r}: expected NAME=LO:HI, e.g. kp=0.5:20") from None
    return out


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("tune", help="tune laws' gains with CMA-ES (arm, attitude, position; local or Ray), write a gains TOML")
    p.add_argument("law", nargs="?", default=None,
                   help="arm law (ntsmc, pid, ctc, abstgsmc, ansmc), attitude law (iohtc, ttc, ibssmc, bsc, pid) "
                        "or position law (gftsmc, ftsmc, smc, pid)")
    p.add_argument("--compare", default=None, metavar="LAW1,LAW2,...",
                   help="tune each law with the same optimizer, budget, objective and seeds; one gains file")
    p.add_argument("--study", default="seed004-arm", help="arm laws: whose scenario to tune on (default seed004-arm)")
    p.add_argument("--objective", choices=("tracking", "step"), default=None,
                   help="tracking: arm: Barghandan 2023's IAE/ITAE/IADU fitness, position: RMS + IADU on --mission; "
                        "step: Messaoui 2023's step-response bounds then ISE/IADU (arm or attitude). "
                        "Default: step for attitude laws, tracking otherwise")
    p.add_argument("--plant", choices=("model", "mujoco", "flight"), default=None,
                   help="arm: closed-form model (default) or the SITL's MuJoCo arm; flight: the flight laws through "
                        "the PX4 emulation (default for the attitude and position laws)")
    p.add_argument("--mission", choices=("square", "spiral"), default=None,
                   help="position laws' tracking objective: the seed000 path to fly (default square); UAM-GFTSMC 2022 "
                        "tuned a gain table per path")
    p.add_argument("--generations", type=int, default=10, help="CMA-ES generations (default 10)")
    p.add_argument("--popsize", type=int, default=8, help="candidates per generation (default 8)")
    p.add_argument("--workers", type=int, default=None, help="parallel evaluations (default: the cores)")
    p.add_argument("--executor", choices=("local", "ray"), default="local", help="where evaluations run (default local)")
    p.add_argument("--address", default=None, help="Ray cluster to join (with --executor ray)")
    p.add_argument("--seeds", default=str(len(DEFAULT_SEEDS)), metavar="N|S1,S2,...",
                   help="flight plant: the SITL seeds (estimator noise) each evaluation averages its objective over, the "
                        "same for every law: N = seeds 0..N-1, or a list S1,S2,... (one seed S: 'S,'; default 3: seeds 0, 1, 2)")
    p.add_argument("--seed", type=int, default=1, help="CMA-ES seed (default 1)")
    p.add_argument("--param", action="append", default=[], metavar="NAME=LO:HI", help="search bounds of one gain")
    p.add_argument("--out", type=Path, default=None,
                   help="gains TOML to write (default out/tune/LAW.toml, with --compare out/tune/compare.toml)")
    p.set_defaults(func=run)


DEFAULT_SEEDS = (0, 1, 2)  # >= 3 seeds per evaluation: one seed's noise draw tunes gains to that draw


def seed_set(text: str) -> tuple[int, ...]:
    """``--seeds``: ``N`` (seeds 0..N-1) or ``S1,S2,...`` (those seeds, distinct, >= 0)."""
    try:
        if "," not in text:
            n = int(text)
            if not 1 <= n <= 1000:
                raise ConfigError(f"--seeds: need 1..1000 seeds, got {n}")
            return tuple(range(n))
        seeds = tuple(int(x) for x in text.split(",") if x.strip())
    except ValueError:
        raise ConfigError(f"--seeds: expected N or S1,S2,... (integers), got {text!r}") from None
    if not seeds or min(seeds) < 0 or len(set(seeds)) != len(seeds):
        raise ConfigError(f"--seeds: seeds must be distinct integers >= 0, got {text!r}")
    return seeds


def seeds_text(seeds: tuple[int, ...]) -> str:
    """The ``--seeds`` argument that gives ``seeds`` (``N`` for 0..N-1; one other seed S as ``S,``)."""
    if seeds == tuple(range(len(seeds))):
        return str(len(seeds))
    return ",".join(map(str, seeds)) + ("," if len(seeds) == 1 else "")


FLIGHT_ONLY = {"iohtc", "ttc", "ibssmc", "bsc", "gftsmc", "ftsmc", "smc"}


@dataclasses.dataclass(frozen=True, slots=True)
class Target:
    kind: str        # arm | attitude | position
    law: str
    objective: str
    plant: str


def target(law: str, objective: str | None, plant: str | None) -> Target:
    from uamctl.control.arm.registry import ARM_LAWS
    from uamctl.control.registry import ATTITUDE_LAWS, POSITION_LAWS

    if plant is None:
        plant = "flight" if law in FLIGHT_ONLY else "model"
    if plant != "flight":
        if law not in ARM_LAWS:
            if law in FLIGHT_ONLY:
                raise ConfigError(f"{law} is a flight law: tune it on --plant flight")
            raise ConfigError(f"unknown arm law {law!r} (known: {', '.join(ARM_LAWS)})")
        obj = objective or "tracking"
        if plant == "mujoco" and obj != "tracking":
            raise ConfigError("--plant mujoco applies to the tracking objective only")
        return Target("arm", law, obj, plant)
    in_att, in_pos = law in ATTITUDE_LAWS, law in POSITION_LAWS
    if not (in_att or in_pos):
        raise ConfigError(f"unknown flight law {law!r} (attitude: {', '.join(ATTITUDE_LAWS)}; position: "
                          f"{', '.join(POSITION_LAWS)})")
    if objective is None:
        objective = "step" if in_att and not in_pos else "tracking"
    if objective == "step":
        if not in_att:
            raise ConfigError(f"{law} is a position law: its flight objective is tracking")
        return Target("attitude", law, "step", "flight")
    if not in_pos:
        raise ConfigError(f"{law} is an attitude law: its flight objective is step (Messaoui 2023's bounds)")
    return Target("position", law, "tracking", "flight")


def _objective(t: Target, args: argparse.Namespace):  # type: ignore[no-untyped-def]
    if t.kind == "arm":
        from uamctl.tune.objectives import ArmStepObjective, ArmTrackingObjective, scenario

        return (ArmTrackingObjective(t.law, scenario(args.study), plant=t.plant) if t.objective == "tracking"
                else ArmStepObjective(t.law))
    from uamctl.tune.flight import AttitudeStepObjective, PositionTrackingObjective
    from uamctl.tune.search import Assembled

    seeds = tuple(args.seeds)
    inner = (AttitudeStepObjective(t.law, seeds=seeds) if t.kind == "attitude"
             else PositionTrackingObjective(t.law, mission=_mission(args), seeds=seeds))
    return Assembled(inner, t.kind, t.law)


def _describe(t: Target, args: argparse.Namespace) -> str:
    if t.kind == "arm":
        return f"{t.objective} on {args.study if t.objective == 'tracking' else 'a 0.3 rad joint step'}"
    if t.kind == "attitude":
        return (f"step on the flight plant (0.2/−0.2/0.3 rad roll/pitch/yaw step from a 2 m hover, 5 s; "
                f"SITL seeds {list(args.seeds)})")
    return f"tracking on the flight plant (12 s of the {_mission(args)} from the seed000 hover; SITL seeds {list(args.seeds)})"


def _mission(args: argparse.Namespace) -> str:
    return getattr(args, "mission", None) or "square"


def _table(t: Target, tuned: dict[str, Any], better: bool) -> tuple[str, dict[str, Any]]:
    """The file's ``[kind.law]`` keys: every plain field of the gains dataclass (nested tables, e.g.
    the plant model or limits, stay the defaults and are not written)."""
    from uamctl.config.schema import load_section

    if t.kind == "arm":
        from uamctl.control.arm.registry import ARM_LAWS

        gains_cls = ARM_LAWS[t.law].gains_type
        chosen = load_section(gains_cls, tuned if better else {}, prefix=f"arm.{t.law}")
    else:
        from uamctl.control.registry import LAW_KINDS
        from uamctl.tune.search import assemble

        gains_cls = LAW_KINDS[t.kind][t.law].gains_type
        chosen = load_section(gains_cls, assemble(t.kind, t.law, tuned) if better else {}, prefix=f"{t.kind}.{t.law}")
    full = {f.name: getattr(chosen, f.name) for f in dataclasses.fields(chosen)
            if not dataclasses.is_dataclass(getattr(chosen, f.name))}
    return t.kind, full


def run(args: argparse.Namespace) -> int:
    from uamctl.campaign.executors import make_executor
    from uamctl.control.registry import load_gains_file
    from uamctl.tune.gains_file import gains_toml
    from uamctl.tune.search import flight_search_space, run_search, search_space

    if args.compare and args.law:
        raise ConfigError("give a LAW or --compare LAW1,LAW2,..., not both")
    names = [x.strip() for x in (args.compare or args.law or "").split(",") if x.strip()]
    if not names:
        raise ConfigError("name a law to tune, or --compare LAW1,LAW2,...")
    if len(set(names)) != len(names):
        raise ConfigError(f"--compare: a law is named twice ({args.compare})")
    args.seeds = seed_set(str(args.seeds))
    if args.generations < 1 or args.popsize < 2:
        raise ConfigError(f"need generations >= 1 and popsize >= 2, got {args.generations} and {args.popsize}")
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"workers must be >= 1, got {args.workers}")
    targets = [target(n, args.objective, args.plant) for n in names]
    if getattr(args, "mission", None) is not None and targets[0].kind != "position":
        raise ConfigError(f"--mission applies to the position laws' tracking objective, not to {targets[0].kind} laws")
    if len({(t.kind, t.objective, t.plant) for t in targets}) > 1:
        raise ConfigError("--compare: the laws must share a kind and an objective (e.g. all attitude laws on step)")
    overrides = _bounds(args.param)
    dims_of = {t.law: (search_space(t.law, overrides) if t.kind == "arm"
                       else flight_search_space(t.kind, t.law, overrides)) for t in targets}
    out = args.out or Path("out/tune") / ("compare.toml" if args.compare else f"{names[0]}.toml")
    if out.exists() and out.is_dir():
        raise ConfigError(f"{out}: is a directory, not a gains file")
    parent = next((a for a in (out.parent, *out.parent.parents) if a.exists()), Path("."))
    if not parent.is_dir() or not os.access(parent, os.W_OK):
        raise ConfigError(f"{out}: cannot write there ({parent} is not a writable directory)")
    tty = sys.stderr.isatty()
    # the arm laws' in-process path (workers = 1) stays as it was; everything else on an executor
    use_executor = targets[0].kind != "arm" or args.executor == "ray" or args.workers not in (None, 1)
    ex = make_executor(args.executor, args.workers, args.address) if use_executor else None
    texts: list[str] = []
    rows = []
    t_all = time.perf_counter()
    try:
        for t in targets:
            dims = dims_of[t.law]
            t0 = time.perf_counter()

            def progress(gen: int, total: int, best: float, evals: int, t0: float = t0) -> None:
                width = 30
                filled = int(width * gen / total)
                line = (f"[{'#' * filled}{'.' * (width - filled)}] generation {gen}/{total}  best {best:.5g}  "
                        f"{evals} evaluations  {time.perf_counter() - t0:.0f} s")
                print(("\r" + line) if tty else line, end="" if tty and gen < total else "\n", file=sys.stderr,
                      flush=True)

            print(f"tune {t.law} ({t.kind}): objective {_describe(t, args)}, {len(dims)} gains "
                  f"({', '.join(d.name for d in dims)})" + (f", on {ex.describe()}" if ex is not None else ""),
                  flush=True)
            res = run_search(t.law, _objective(t, args), dims, generations=args.generations, popsize=args.popsize,
                             workers=args.workers if ex is None else 1, seed=args.seed, progress=progress, executor=ex)
            if tty:
                print(file=sys.stderr)
            better = res.tuned_objective <= res.start_objective
            kind, full = _table(t, dict(res.tuned_gains), better)
            cmd = (f"uamctl tune {'--compare ' + args.compare if args.compare else t.law} --objective {t.objective} "
                   f"--plant {t.plant} --generations {args.generations} --popsize {args.popsize} --seed {args.seed}"
                   + (f" --study {args.study}" if t.kind == "arm" else f" --seeds {seeds_text(args.seeds)}")
                   + (f" --mission {_mission(args)}" if t.kind == "position" else ""))
            budget = (f"budget: {args.generations} generations x {args.popsize} candidates + the start = "
                      f"{res.evaluations} evaluations" + ("" if t.kind == "arm" else
                                                          f", each the mean over SITL seeds {list(args.seeds)}"))
            texts.append(gains_toml(kind, t.law, full, [
                cmd,
                f"{budget}; CMA-ES seed {args.seed}; made {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}",
                f"objective: start (default gains) {res.start_objective:.6g}, tuned {res.tuned_objective:.6g}, "
                f"{res.evaluations} evaluations" + (f" ({res.failed_evaluations} failed)" if res.failed_evaluations else "")
                + ("" if better else "; no improvement: the defaults are kept"),
            ]))
            print(f"{'gain':16s} {'start':>12s} {'tuned':>12s}")
            for d in dims:
                print(f"{d.name:16s} {res.start_gains[d.name]:12.5g} {res.tuned_gains[d.name]:12.5g}")
            dt = time.perf_counter() - t0
            print(f"objective: start {res.start_objective:.6g}  tuned {res.tuned_objective:.6g}  "
                  f"({res.evaluations} evaluations, {res.generations} generations, {dt:.1f} s)")
            if not better:
                print(f"{t.law}: tuning did not improve on the start gains; the file holds the defaults", file=sys.stderr)
            rows.append((t.law, res.start_objective, res.tuned_objective, res.evaluations, dt))
    finally:
        if ex is not None:
            ex.close()
    from uamctl.tune.gains_file import write_text

    write_text(out, "\n".join(texts))
    for t in targets:
        load_gains_file(out, t.kind, t.law)  # what we wrote must load back
    if len(rows) > 1:
        print(f"\nequal budget: {args.generations} generations x {args.popsize}, CMA-ES seed {args.seed}, "
              f"SITL seeds {list(args.seeds)} for every law, "
              f"objective {targets[0].objective} ({targets[0].plant}), {time.perf_counter() - t_all:.0f} s in all")
        print(f"{'law':10s} {'start J':>12s} {'tuned J':>12s} {'evaluations':>12s} {'time s':>8s}")
        for law, j0, j1, n, dt in rows:
            print(f"{law:10s} {j0:12.5g} {j1:12.5g} {n:12d} {dt:8.0f}")
    print(f"gains: {out}")
    return 0
