"""What a study is and what it returns.

A study runs one paper's experiment (same laws, metrics and conditions) on uamctl's plant and
returns a :class:`StudyResult`: metrics shaped ``{condition: {law: {metric: value}}}`` with metric
names as in docs/references.md, tables (ours beside the paper's numbers where the paper gives them),
figures, and notes that say honestly where and why ours differs. No result is tuned to match.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol


@dataclass(frozen=True, slots=True)
class StudyContext:
    out_dir: Path
    seed: int = 0
    # 1.0 = the paper's full duration; tests run reduced lengths (e.g. 0.05).
    duration_scale: float = 1.0
    make_figures: bool = True
    # a gains TOML (e.g. written by ``uamctl tune``): studies that support it add its laws' rows
    gains_path: Path | None = None
    # independent runs (seeds seed, seed + 1, …) of the rows a study repeats for confidence intervals
    seeds: int = 1

    def __post_init__(self) -> None:
        if not 0.0 < self.duration_scale <= 1.0:
            raise ValueError("duration_scale must be in (0, 1]")
        if not 1 <= self.seeds <= 1000:
            raise ValueError(f"seeds must be within 1..1000, got {self.seeds}")


@dataclass(frozen=True, slots=True)
class Table:
    title: str
    columns: tuple[str, ...]
    rows: tuple[tuple[object, ...], ...]
    caption: str = ""

    def __post_init__(self) -> None:
        for r in self.rows:
            if len(r) != len(self.columns):
                raise ValueError(f"table {self.title!r}: row {r!r} has {len(r)} cells, expected {len(self.columns)}")


Metrics = dict[str, dict[str, dict[str, float]]]


@dataclass(slots=True)
class StudyResult:
    name: str
    title: str
    paper: str                       # citation-like one-liner: which seed and what it reports
    metrics: Metrics = field(default_factory=dict)
    tables: list[Table] = field(default_factory=list)
    figures: list[Path] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    wall_time_s: float = 0.0

    def put(self, condition: str, law: str, metric: str, value: float) -> None:
        self.metrics.setdefault(condition, {}).setdefault(law, {})[metric] = float(value)

    def non_finite(self) -> list[str]:
        """Dotted paths of metrics that are NaN (inf is allowed: 'never converged')."""
        bad = []
        for cond, laws in self.metrics.items():
            for law, ms in laws.items():
                for metric, v in ms.items():
                    if math.isnan(v):
                        bad.append(f"{cond}.{law}.{metric}")
        return bad


class Study(Protocol):
    name: str
    title: str

    def run(self, ctx: StudyContext) -> StudyResult: ...


def save_figure(fig: object, path: Path, dpi: int) -> Path:
    """Write a study figure to ``path`` (its folder made if missing), close it, return the path."""
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)  # type: ignore[attr-defined]
    plt.close(fig)  # type: ignore[arg-type]
    return path
