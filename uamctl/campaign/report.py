"""A campaign's outputs: JSON statistics, a Markdown report, and figures.

JSON: ``{campaign: {"_meta": {...}, condition: {law: {metric: {"mean", "ci95", "n", ...}},
"paired": {"a-b": {metric: {...}}}}}}`` (``fail_*`` metrics: ``{"rate", "ci95", "k", "n"}``;
non-finite numbers as the strings "inf"/"nan"). Figures per condition: the distribution of each
headline metric per law, the paired differences with their CIs, and effort against tracking.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from uamctl.campaign.engine import CampaignResult
from uamctl.campaign.store import _json_safe

HEADLINE: dict[str, tuple[str, ...]] = {
    "position": ("rms_m", "max_error_m", "convergence_time_5cm_s", "steady_error_max", "overshoot", "peak_input",
                 "input_variation", "motor_saturation_time_s"),
    "attitude": ("ise", "iadu", "rms_rad", "ise_roll", "ise_pitch", "ise_yaw", "iadu_roll", "iadu_pitch", "iadu_yaw",
                 "motor_saturation_time_s"),
}
EFFORT_TRACKING = {"position": ("input_variation", "rms_m"), "attitude": ("iadu", "ise")}
FAILURES = ("fail_geofence", "fail_saturation", "fail_crash", "fail_payload_strike")


def _g(v: float) -> str:
    if not isinstance(v, (int, float)):
        return str(v)
    if math.isnan(v):
        return "n/a"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    if v != 0 and (abs(v) < 1e-3 or abs(v) >= 1e4):
        return f"{v:.3g}"
    return f"{v:.4g}" if abs(v) < 100 else f"{v:.1f}"


def cell(s: Mapping[str, Any]) -> str:
    """``mean [lo, hi]`` (a rate in %: ``k/n = r % [lo, hi]``); ``(+m ∞)`` counts the non-finite runs."""
    if "rate" in s:
        if not s["n"]:
            return "n/a"
        lo, hi = s["ci95"]
        return f"{s['k']}/{s['n']} = {100 * s['rate']:.1f} % [{100 * lo:.1f}, {100 * hi:.1f}]"
    if s.get("n") and s.get("n_nonfinite") == s["n"]:
        return f"∞ (all {s['n']})"
    lo, hi = s["ci95"]
    inf = f" (+{s['n_nonfinite']} ∞)" if s.get("n_nonfinite") else ""
    return f"{_g(s['mean'])} [{_g(lo)}, {_g(hi)}]{inf}"


def verdict(p: Mapping[str, Any], a: str, b: str) -> str:
    """Lower is better for every headline metric: the verdict only where the CI excludes 0."""
    if not p.get("separated"):
        return "not separated"
    return f"{a} lower" if p["mean"] < 0 else f"{b} lower"


def to_json(result: CampaignResult, meta_extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
    body: dict[str, Any] = {"_meta": {**result.meta(), **dict(meta_extra or {})}}
    body.update(result.stats)
    return {result.name: _json_safe(body)}


def write_json(path: Path, result: CampaignResult, meta_extra: Mapping[str, Any] | None = None) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(to_json(result, meta_extra), indent=2, allow_nan=False) + "\n")


def ci_table(stats: Mapping[str, Any], laws: Sequence[str], metrics: Sequence[str]) -> list[str]:
    have = [m for m in metrics if any(m in stats.get(law, {}) for law in laws)]
    lines = ["| law | " + " | ".join(have) + " |", "|---|" + "---|" * len(have)]
    for law in laws:
        s = stats.get(law, {})
        lines.append(f"| {law} | " + " | ".join(cell(s[m]) if m in s else "–" for m in have) + " |")
    return lines


def paired_table(stats: Mapping[str, Any], metrics: Sequence[str]) -> list[str]:
    pairs = stats.get("paired", {})
    have = [m for m in metrics if any(m in p for p in pairs.values())]
    lines = ["| a − b | " + " | ".join(have) + " |", "|---|" + "---|" * len(have)]
    for key, p in pairs.items():
        a, b = key.split("-", 1)
        cells = []
        for m in have:
            if m not in p:
                cells.append("–")
                continue
            cells.append(f"{cell(p[m])}: {verdict(p[m], a, b)}")
        lines.append(f"| {key} | " + " | ".join(cells) + " |")
    return lines


def markdown(result: CampaignResult, *, kind: str, description: Sequence[str] = (), figures: Sequence[Path] = (),
             relative_to: Path | None = None, meta_extra: Mapping[str, Any] | None = None) -> str:
    import os

    meta = {**result.meta(), **dict(meta_extra or {})}
    md = [f"# Campaign `{result.name}`", ""]
    md += list(description)
    md += ["", f"- runs per condition: {result.runs}; laws: {', '.join(result.laws)}; conditions: "
           f"{', '.join(result.conditions)}",
           f"- executor: {meta.get('executor_description', result.executor)}; wall time {result.wall_s:.1f} s for "
           f"{result.ran_now} runs run now ({result.resumed} resumed from the store)",
           f"- runs per CPU-minute: {_g(meta['runs_per_cpu_minute_allotted'])} of the cores allotted "
           f"(runs / (wall × workers)), {_g(meta['runs_per_cpu_minute_used'])} of the CPU time the runs used",
           ]
    if "load_average" in meta:
        md.append(f"- machine load (1/5/15 min) at start {meta['load_average']['start']}, at end "
                  f"{meta['load_average']['end']}")
    if result.errors:
        md.append(f"- **{len(result.errors)} runs failed after their retries** (not in the statistics): "
                  + ", ".join(f"`{r.id}` ({r.error.splitlines()[0] if r.error else '?'})" for r in result.errors[:10]))
    if meta.get("retried_ids"):
        md.append(f"- retried and then completed (counted once): {', '.join(meta['retried_ids'][:20])}")
    if result.interrupted:
        md.append("- **interrupted**: the statistics cover the runs finished so far; rerun to resume")
    md += ["", "Cells: mean [95 % bootstrap CI of the mean] over the runs (non-finite values, e.g. never converged, "
           "counted as +k ∞ and left out of the mean); failure rates k/n with the Wilson 95 % interval. Paired "
           "differences a − b over the runs both laws flew under the same sampled condition; a verdict only where "
           "the CI of the mean difference excludes 0 (lower is better for every metric here).", ""]
    metrics = HEADLINE[kind]
    for cond in result.conditions:
        st = result.stats.get(cond, {})
        md += [f"## Condition `{cond}`", "", "**Per law**", ""]
        md += ci_table(st, result.laws, metrics)
        md += ["", "**Failure rates**", ""]
        md += ci_table(st, result.laws, FAILURES)
        md += ["", "**Paired differences**", ""]
        md += paired_table(st, metrics)
        md.append("")
    for fig in figures:
        rel = os.path.relpath(fig, relative_to) if relative_to else str(fig)
        md += [f"![{fig.stem}]({rel})", ""]
    return "\n".join(md) + "\n"


def figures(result: CampaignResult, out_dir: Path, kind: str) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    out_dir.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []

    def save(fig: Any, cond: str, what: str) -> None:
        fig.tight_layout()
        p = out_dir / f"{result.name}_{cond}_{what}.png"
        fig.savefig(p, dpi=90)
        plt.close(fig)
        paths.append(p)

    by: dict[tuple[str, str], list[dict[str, float]]] = {}
    for r in result.records:
        if r.status == "ok" and r.index < result.runs:
            by.setdefault((r.condition, r.law), []).append(r.metrics)
    metrics = [m for m in HEADLINE[kind]]
    for cond in result.conditions:
        have = [m for m in metrics if any(m in x for law in result.laws for x in by.get((cond, law), []))]
        if not have:
            continue
        ncol = min(4, len(have))
        nrow = math.ceil(len(have) / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 3.0 * nrow), squeeze=False)
        for ax, m in zip(axes.ravel(), have, strict=False):
            data = [np.array([x.get(m, np.nan) for x in by.get((cond, law), [])], dtype=float) for law in result.laws]
            data = [d[np.isfinite(d)] for d in data]
            ax.boxplot([d if d.size else np.array([np.nan]) for d in data], showfliers=False)
            ax.set_xticks(range(1, len(result.laws) + 1), result.laws, rotation=30, fontsize=8)
            for i, d in enumerate(data):
                jitter = np.random.default_rng(i).uniform(-0.12, 0.12, d.size)
                ax.plot(np.full(d.size, i + 1) + jitter, d, ".", ms=3, alpha=0.5)
            ax.set_title(m, fontsize=9)
            ax.grid(alpha=0.3)
        for ax in axes.ravel()[len(have):]:
            ax.axis("off")
        fig.suptitle(f"{result.name} / {cond}: distributions over {result.runs} runs", fontsize=10)
        save(fig, cond, "distributions")

        pairs = result.stats.get(cond, {}).get("paired", {})
        if pairs:
            fig, axes = plt.subplots(nrow, ncol, figsize=(3.6 * ncol, 0.4 * len(pairs) * nrow + 1.8 * nrow), squeeze=False)
            for ax, m in zip(axes.ravel(), have, strict=False):
                names = list(pairs)
                mean = np.array([pairs[k].get(m, {}).get("mean", np.nan) for k in names], dtype=float)
                ci = np.array([pairs[k].get(m, {}).get("ci95", [np.nan, np.nan]) for k in names], dtype=float)
                y = np.arange(len(names))
                sep = [bool(pairs[k].get(m, {}).get("separated")) for k in names]
                ax.errorbar(mean, y, xerr=np.abs(np.vstack([mean - ci[:, 0], ci[:, 1] - mean])), fmt="none", ecolor="gray")
                ax.scatter(mean, y, c=["tab:red" if s else "tab:gray" for s in sep], zorder=3, s=14)
                ax.axvline(0.0, color="k", lw=0.8)
                ax.set_yticks(y, names, fontsize=7)
                ax.set_title(f"Δ {m}", fontsize=9)
                ax.grid(alpha=0.3)
            for ax in axes.ravel()[len(have):]:
                ax.axis("off")
            fig.suptitle(f"{result.name} / {cond}: paired differences a − b, 95 % CI (red: excludes 0)", fontsize=10)
            save(fig, cond, "paired")

        ex, ty = EFFORT_TRACKING[kind]
        fig, ax = plt.subplots(figsize=(5.5, 4.2))
        for law in result.laws:
            rows = by.get((cond, law), [])
            xs = np.array([x.get(ex, np.nan) for x in rows], dtype=float)
            ys = np.array([x.get(ty, np.nan) for x in rows], dtype=float)
            ok = np.isfinite(xs) & np.isfinite(ys)
            ax.scatter(xs[ok], ys[ok], s=10, alpha=0.6, label=law)
        ax.set_xlabel(f"effort: {ex}")
        ax.set_ylabel(f"tracking: {ty}")
        ax.set_title(f"{result.name} / {cond}: effort vs tracking", fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        save(fig, cond, "effort_tracking")
    return paths
