"""A study's comparison over seeds: the study's campaign (:mod:`uamctl.campaign.presets`) run for N
seeds beside the study's single run, as tables for its report, with a verdict on each of the
paper's claims (:data:`uamctl.campaign.presets.CLAIMS`) only where the paired CI separates.

``uamctl study seed001-attitude --seeds 10 --gains out/tune/compare.toml`` runs it; the gains file
adds each tuned law (``LAW-tuned``) beside the registry's defaults, so both the default-gains and the
equal-budget-tuned comparisons are reported. The runs are stored in ``OUT/seeds/NAME/runs.jsonl``
(a rerun resumes).

A study without a campaign whose noise is drawn from ``StudyContext.seed`` (``repeat`` in
:data:`uamctl.study.registry.SEEDS`) is run whole once per seed by :func:`repeat_study`; its
metrics become the same paired statistics (one record per seed, law and condition), so the same
tables, JSON and verdicts follow.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from uamctl.campaign.engine import CampaignResult, compute_stats, run_paired
from uamctl.campaign.report import FAILURES, HEADLINE, cell, write_json
from uamctl.campaign.store import RunRecord
from uamctl.study.base import Study, StudyContext, StudyResult, Table

# Metrics of the tables of a repeated study (every metric is in the JSON), by study.
REPEAT_HEADLINE: dict[str, tuple[str, ...]] = {
    "seed004-arm": ("convergence_time_s", "steady_rms_second_half", "max_abs_error_second_half", "iadu_joint1"),
}


def run_over_seeds(name: str, seeds: int, scale: float, out_dir: Path, gains: Path | None = None,
                   executor: str = "local", workers: int | None = None, address: str | None = None) -> CampaignResult:
    from uamctl.campaign.flight import FlightTask
    from uamctl.campaign.presets import preset, with_tuned

    spec = preset(name)
    if gains is not None:
        spec = with_tuned(spec, gains)
    duration = spec.scenario.duration_s * scale
    fp = hashlib.sha256(f"{spec.fingerprint()}|{duration!r}".encode()).hexdigest()[:16]
    d = out_dir / "seeds" / name
    res = run_paired(FlightTask(spec.scenario, duration), spec.laws, spec.conditions, seeds, seed=spec.seed,
                     executor=executor, workers=workers, address=address, store_path=d / "runs.jsonl",
                     fingerprint=fp, name=name)
    write_json(d / "results.json", res, {"duration_s": duration,
                                         "laws_gains": {x.label: x.gains_path or "registry defaults" for x in spec.laws}})
    return res


def repeat_study(study: Study, ctx: StudyContext, seeds: int) -> tuple[StudyResult, CampaignResult]:
    """Run ``study`` at seeds ``ctx.seed``, …, ``ctx.seed + seeds − 1`` (figures from the first only);
    the first run's result (its own tables, at the first seed) and the per-seed metrics as a paired
    campaign result (run *i* = seed ``ctx.seed + i``: every law met the same noise draw)."""
    if seeds < 2:
        raise ValueError(f"repeat_study needs >= 2 seeds, got {seeds}")
    t0 = time.perf_counter()
    cpu0 = time.process_time()
    first: StudyResult | None = None
    records: list[RunRecord] = []
    for i in range(seeds):
        c = dataclasses.replace(ctx, seed=ctx.seed + i, make_figures=ctx.make_figures and i == 0)
        r = study.run(c)
        if first is None:
            first = r
        for cond, by_law in r.metrics.items():
            for law, ms in by_law.items():
                records.append(RunRecord(f"{cond}/{i:06d}/{law}", cond, i, law, "ok", dict(ms),
                                         {"seed": ctx.seed + i}))
    if first is None:
        raise ValueError("repeat_study: the study ran no seed")
    conds = list(first.metrics)
    laws = list(dict.fromkeys(law for c in conds for law in first.metrics[c]))
    res = CampaignResult(study.name, laws, conds, seeds, records, compute_stats(records, laws, conds, seeds),
                         time.perf_counter() - t0, "in-process (the study repeated)", 1, len(records), 0,
                         extra={"cpu_s": time.process_time() - cpu0})
    return first, res


def claim_rows(name: str, res: CampaignResult) -> list[tuple[Any, ...]]:
    """One row per claim of :data:`uamctl.campaign.presets.CLAIMS` and condition where both laws ran
    (and again for ``LAW-tuned``), with the verdict only where the paired CI excludes 0."""
    from uamctl.campaign.presets import CLAIM_CONDITIONS, CLAIMS

    rows = []
    for cond in res.conditions:
        if name in CLAIM_CONDITIONS and cond not in CLAIM_CONDITIONS[name]:
            continue
        pairs = res.stats[cond]["paired"]
        for a, b, metric in CLAIMS.get(name, ()):
            for sa, sb, gains in ((a, b, _gains_label(a, b)), (f"{a}-tuned", f"{b}-tuned", "tuned, equal budget")):
                p = _oriented(pairs, sa, sb, metric)
                if p is None:
                    continue
                only_a, only_b = _one_sided(res, cond, sa, sb, metric)
                verdict = claim_verdict(p)
                if not p["n"] and (only_a or only_b) and not (only_a and only_b):
                    # no pair with both finite, but one law finite in every such pair ("PID never converges"):
                    # a verdict when that held at >= 2 seeds and never the other way
                    if max(only_a, only_b) >= 2:
                        verdict = (f"reproduces ({sb} never finite where {sa} is)" if only_a
                                   else f"does not reproduce ({sa} never finite where {sb} is)")
                extra = f" (+{only_a} only a finite, +{only_b} only b)" if only_a or only_b else ""
                rows.append((cond, gains, f"{sa} < {sb}", metric, cell(p), f"{p['n']}{extra}", verdict))
    return rows


def _one_sided(res: CampaignResult, cond: str, a: str, b: str, metric: str) -> tuple[int, int]:
    """Runs where only ``a``'s metric is finite (b: inf, e.g. never converged), and the other way."""
    by = {(r.law, r.index): r.metrics.get(metric, math.nan) for r in res.records
          if r.status == "ok" and r.condition == cond and r.law in (a, b)}
    only_a = only_b = 0
    for i in range(res.runs):
        x, y = by.get((a, i), math.nan), by.get((b, i), math.nan)
        if math.isnan(x) or math.isnan(y):
            continue
        only_a += math.isfinite(x) and not math.isfinite(y)
        only_b += math.isfinite(y) and not math.isfinite(x)
    return only_a, only_b


def _gains_label(a: str, b: str) -> str:
    return "tuned (the study's gains file)" if "(tuned)" in a and "(tuned)" in b else "defaults"


def claim_verdict(p: dict[str, Any]) -> str:
    """Claim "a has the lower metric" judged on the paired a − b: a verdict only where its CI excludes 0."""
    if not p.get("separated"):
        if not p.get("n"):
            return "no verdict: no pair with both finite"
        return "no verdict: one pair with both finite" if p["n"] < 2 else "no verdict: the CI includes 0"
    return "reproduces (a lower)" if p["mean"] < 0 else "does not reproduce (b lower)"


def _oriented(pairs: dict[str, Any], a: str, b: str, metric: str) -> dict[str, Any] | None:
    """The paired statistics of ``a − b`` (stored as ``a-b``, or as ``b-a`` and flipped here)."""
    if metric in pairs.get(f"{a}-{b}", {}):
        return dict(pairs[f"{a}-{b}"][metric])
    q = pairs.get(f"{b}-{a}", {}).get(metric)
    if q is None:
        return None
    lo, hi = q["ci95"]
    mlo, mhi = q["median_ci95"]
    return {**q, "mean": -q["mean"], "median": -q["median"], "min": -q["max"], "max": -q["min"],
            "ci95": [-hi, -lo], "median_ci95": [-mhi, -mlo]}


def add_to_study(result: StudyResult, res: CampaignResult, kind: str, scale: float,
                 metrics: Sequence[str] | None = None, caption: str | None = None) -> None:
    """Tables (per law over seeds, failure rates, the claims' verdicts) and metrics into ``result``."""
    metrics = list(metrics if metrics is not None else HEADLINE[kind])
    for cond in res.conditions:
        st = res.stats[cond]
        have = [m for m in metrics if any(m in st.get(law, {}) for law in res.laws)][:6]
        fails = [m for m in FAILURES if any(m in st.get(law, {}) for law in res.laws)]
        result.tables.append(Table(
            f"over {res.runs} seeds ({cond}, {100 * scale:.0f} % of the duration): mean [95 % bootstrap CI]",
            ("law", *have, *fails),
            tuple((law, *(cell(st[law][m]) if m in st.get(law, {}) else "–" for m in (*have, *fails)))
                  for law in res.laws if any(v.get("n") for v in st.get(law, {}).values())),
            caption=caption or ("Each seed is one run of the study's condition (new sensor noise and gusts), every law "
                                "under the same seeds (paired); LAW-tuned: equal-budget CMA-ES gains from the --gains "
                                "file.")))
        key = f"{cond}_over_seeds"
        for law in res.laws:
            for m, s in st.get(law, {}).items():
                if not s["n"]:
                    continue  # not measured for this law (e.g. a row the condition does not run)
                if "rate" in s:
                    result.put(key, law, f"{m}_rate", s["rate"])
                    continue
                result.put(key, law, f"{m}_n", float(s["n"]))
                result.put(key, law, f"{m}_n_nonfinite", float(s["n_nonfinite"]))
                if s["n_nonfinite"] == s["n"]:
                    continue  # never finite (e.g. never converged at any seed): no mean, no CI
                result.put(key, law, f"{m}_mean", s["mean"])
                result.put(key, law, f"{m}_ci95_lo", s["ci95"][0])
                result.put(key, law, f"{m}_ci95_hi", s["ci95"][1])
    rows = claim_rows(result.name, res)
    if rows:
        result.tables.append(Table(
            f"the paper's claims over {res.runs} seeds: paired a − b, mean [95 % CI]",
            ("condition", "gains", "claim", "metric", "a − b", "pairs", "verdict"), tuple(rows),
            caption="A verdict only where the CI of the paired difference excludes 0."))
    if kind == "arm":
        result.notes.append(
            f"Over seeds: the study run {res.runs} times (seeds {res.records[0].sample['seed']}.."
            f"{res.records[0].sample['seed'] + res.runs - 1}: each a new noise draw, met by every law), "
            f"{res.wall_s:.0f} s; its other tables are the first seed's.")
        return
    result.notes.append(
        f"Over seeds: {res.runs} seeds × {len(res.laws)} laws ({', '.join(res.laws)}) at flight level with the physics "
        f"at 1 ms, {res.wall_s:.0f} s on {res.executor} ({res.workers} workers); {len(res.errors)} runs failed.")
