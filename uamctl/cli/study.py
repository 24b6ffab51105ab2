"""``uamctl study NAME|all``: run the papers' experiments on our plant and write a report."""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

from uamctl.config.schema import ConfigError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("study", help="reproduce a source paper's experiment on our plant (report + JSON)")
    from uamctl.study.registry import study_names

    p.add_argument("name", help=f"study name, or 'all': {', '.join(study_names())}")
    p.add_argument("--out", type=Path, default=Path("out/study"), help="report directory (default out/study)")
    p.add_argument("--json", type=Path, help="write metrics JSON here (default OUT/results.json)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--stand-seeds", type=int, default=None, metavar="N",
                   help="seed001-attitude: seeds of its stand rows (IOHTC and IBSSMC, paper reconstruction and product), "
                        "SEED..SEED+N-1, with bootstrap 95%% intervals and a verdict only where they exclude 0 "
                        "(default: --seeds)")
    p.add_argument("--scale", type=float, default=1.0, help="fraction of the paper's duration to run (0-1], for quick looks")
    p.add_argument("--no-figures", action="store_true", help="skip PNG figures")
    p.add_argument("--log-dir", metavar="DIR", help="record every flight-level run with the flight recorder "
                                                     "(one ULog per law run, named as `uamctl fly` names them)")
    p.add_argument("--gains", type=Path, help="gains TOML (e.g. from 'uamctl tune'): arm studies add rows for its [arm.LAW] tables; "
                        "flight studies add LAW-tuned to their --seeds comparison; seed001-attitude also its own 'tuned' rows "
                        "from [attitude.iohtc] and [attitude.ibssmc]")
    p.add_argument("--seeds", type=int, default=None, metavar="N",
                   help="seeds SEED..SEED+N-1 where noise or gusts make one run a sample: the flight studies run their "
                        "campaign over them (paired, CIs, the paper's claims judged where the CIs separate; with --gains "
                        "the tuned laws too), seed004-arm is repeated per seed, seed004-stewart and seed001's stands "
                        "draw their noise per seed. Default: each study's own (10 where noise or disturbance matters, 1 "
                        "for the deterministic plants; listed in the report); 1 = one run, a quick look")
    p.add_argument("--executor", choices=("local", "ray"), default="local", help="where the --seeds runs go (default local)")
    p.add_argument("--workers", type=int, default=None, help="parallel --seeds runs (default: the cores)")
    p.set_defaults(func=run)


def seeds_for(name: str, requested: int | None, single: bool) -> int:
    """The seeds study ``name`` runs: ``requested`` (``--seeds``), else the study's default; a
    deterministic study runs once (asked for more by name: refused)."""
    from uamctl.study.registry import SEEDS

    policy = SEEDS[name]
    if requested is None:
        return policy.default
    if policy.how == "deterministic" and requested > 1:
        if single:
            raise ConfigError(f"--seeds: study {name} is deterministic ({policy.why}): one run is its result, it has "
                              "no seeds to vary")
        return 1
    return requested


def run(args: argparse.Namespace) -> int:
    from uamctl.study.base import StudyContext
    from uamctl.study.registry import SEEDS, get_study, study_names
    from uamctl.study.report import write_report

    names = study_names() if args.name == "all" else [args.name]
    if not names:
        print("uamctl: error: no studies are registered", file=sys.stderr)
        return 2
    if args.seeds is not None and not 1 <= args.seeds <= 1000:
        raise ConfigError(f"--seeds must be within 1..1000, got {args.seeds}")
    if args.stand_seeds is not None and not 1 <= args.stand_seeds <= 1000:
        raise ConfigError(f"--stand-seeds must be within 1..1000, got {args.stand_seeds}")
    try:
        studies = [get_study(n) for n in names]
        ctx = StudyContext(out_dir=args.out, seed=args.seed, duration_scale=args.scale, make_figures=not args.no_figures,
                           gains_path=getattr(args, "gains", None))
    except (KeyError, ValueError) as exc:
        raise ConfigError(str(exc).strip("'\"")) from None
    seeds = {s.name: seeds_for(s.name, args.seeds, args.name != "all") for s in studies}
    if args.log_dir:
        from uamctl.preflight.local import check_log_dir
        from uamctl.study.flight_sitl import record_flights_to

        problem = check_log_dir(args.log_dir)
        if problem:
            raise ConfigError(problem)
        record_flights_to(args.log_dir)
    if getattr(args, "gains", None) is not None and any(
            s.name.startswith("seed000") and seeds[s.name] < 2 for s in studies):
        raise ConfigError("--gains on a flight study applies to its comparison over seeds: give --seeds N >= 2")
    results = []
    t_all = time.perf_counter()
    cpu_all = _cpu_s()
    for s in studies:
        n = seeds[s.name]
        policy = SEEDS[s.name]
        print(f"study {s.name}: running ({n} seed{'s' if n > 1 else ''}, {policy.how}) ...", flush=True)
        t0, cpu0 = time.perf_counter(), _cpu_s()
        c = dataclasses.replace(ctx, seeds=(args.stand_seeds or n) if s.name == "seed001-attitude" else n)
        if policy.how == "repeat" and n > 1:
            from uamctl.campaign.over_seeds import REPEAT_HEADLINE, add_to_study, repeat_study

            r, over = repeat_study(s, dataclasses.replace(c, seeds=1), n)
            add_to_study(r, over, "arm", args.scale, REPEAT_HEADLINE.get(s.name, ()),
                         caption="Each seed is one run of the whole study (a new noise draw, the same for every row: "
                                 "paired); deterministic conditions repeat identically (zero-width CIs).")
        else:
            r = s.run(c)
            if policy.how == "campaign" and n > 1:
                _over_seeds(r, args, n)
        r.notes.append(_seeds_note(policy, n, args.seeds is None))
        r.wall_time_s = time.perf_counter() - t0
        bad = r.non_finite()
        status = "ok" if not bad else f"NaN metrics: {', '.join(bad)}"
        print(f"study {s.name}: {status} in {r.wall_time_s:.1f} s ({(_cpu_s() - cpu0) / 60:.2f} CPU-minutes)",
              flush=True)
        results.append(r)
    report = write_report(results, args.out, args.json)
    print(f"report: {report}")
    print(f"total time: {time.perf_counter() - t_all:.1f} s, {(_cpu_s() - cpu_all) / 60:.2f} CPU-minutes "
          f"(this process and its finished workers; a Ray cluster's CPU is not counted)")
    return 0 if all(not r.non_finite() for r in results) else 1


def _cpu_s() -> float:
    """CPU seconds of this process and of its children that have finished (the local pool's workers)."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def _seeds_note(policy, n: int, default: bool) -> str:  # type: ignore[no-untyped-def]
    src = "the study's default" if default else "--seeds"
    if policy.how == "deterministic":
        return (f"Seeds: one run ({policy.why}): deterministic, so no seeds to vary and no confidence intervals; "
                "every number above is the result, not a sample.")
    if n < 2:
        return (f"Seeds: 1 ({src}; a quick look): {policy.why}, so every number above is one sample; run with "
                f"--seeds {policy.default} or more for confidence intervals and verdicts.")
    return (f"Seeds: {n} ({src}; {policy.why}): means with 95 % bootstrap CIs over the seeds, a verdict only where the "
            "CIs of the paired differences exclude 0.")


def _over_seeds(r, args: argparse.Namespace, n: int) -> None:  # type: ignore[no-untyped-def]
    from uamctl.campaign.over_seeds import add_to_study, run_over_seeds
    from uamctl.campaign.presets import preset

    print(f"study {r.name}: {n} seeds ...", flush=True)
    gains = getattr(args, "gains", None)
    kind = preset(r.name).scenario.kind
    res = run_over_seeds(r.name, n, args.scale, args.out, gains if kind != "arm" else None,
                         executor=args.executor, workers=args.workers)
    add_to_study(r, res, kind, args.scale)
