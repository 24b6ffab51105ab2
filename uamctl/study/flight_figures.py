"""Figures of the flight studies, in the papers' manner (matplotlib, Agg backend, PNG).

Each function takes sampled runs keyed by law name and writes one PNG: per-axis panels stacked
vertically, laws overlaid, a dashed reference where there is one. Samples are thinned to at most
``_MAX_POINTS`` per curve (plotting 50 000 points per line buys nothing on a 7-inch figure).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from uamctl.study.base import save_figure

_MAX_POINTS = 4000


def _plt():  # type: ignore[no-untyped-def]
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _thin(t: np.ndarray, *ys: np.ndarray) -> tuple[np.ndarray, ...]:
    step = max(1, t.shape[0] // _MAX_POINTS)
    return (t[::step],) + tuple(y[::step] for y in ys)


def axes_figure(path: Path, title: str, t_by_law: Mapping[str, np.ndarray], y_by_law: Mapping[str, np.ndarray],
                axis_labels: Sequence[str], ylabel: str, *, reference: tuple[np.ndarray, np.ndarray] | None = None,
                band: float | None = None) -> Path:
    """One panel per column of ``y`` (N, k); laws overlaid; optional reference and ±band lines."""
    plt = _plt()
    k = len(axis_labels)
    fig, axs = plt.subplots(k, 1, figsize=(7.5, 2.0 + 1.8 * k), sharex=True)
    axs = np.atleast_1d(axs)
    for law, t in t_by_law.items():
        tt, yy = _thin(t, y_by_law[law])
        for i in range(k):
            axs[i].plot(tt, yy[:, i], lw=1.0, label=law)
    if reference is not None:
        tr, yr = _thin(*reference)
        for i in range(k):
            axs[i].plot(tr, yr[:, i], "k--", lw=0.9, label="reference")
    for i, name in enumerate(axis_labels):
        if band is not None:
            axs[i].axhline(band, color="0.6", lw=0.6, ls=":")
            axs[i].axhline(-band, color="0.6", lw=0.6, ls=":")
        axs[i].set_ylabel(f"{name} [{ylabel}]")
        axs[i].grid(True, lw=0.3)
    axs[0].legend(loc="best", fontsize=8)
    axs[-1].set_xlabel("t [s]")
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, dpi=90)


def path_figure(path: Path, title: str, xyz_by_law: Mapping[str, np.ndarray], reference: np.ndarray) -> Path:
    """Tracking in space: north-east plane (left) and altitude against north (right)."""
    plt = _plt()
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4.5))
    step = max(1, reference.shape[0] // _MAX_POINTS)
    a.plot(reference[::step, 1], reference[::step, 0], "k--", lw=1.0, label="reference")
    b.plot(reference[::step, 0], -reference[::step, 2], "k--", lw=1.0, label="reference")
    for law, p in xyz_by_law.items():
        s = max(1, p.shape[0] // _MAX_POINTS)
        a.plot(p[::s, 1], p[::s, 0], lw=1.0, label=law)
        b.plot(p[::s, 0], -p[::s, 2], lw=1.0, label=law)
    a.set_xlabel("east [m]")
    a.set_ylabel("north [m]")
    a.set_aspect("equal", adjustable="datalim")
    b.set_xlabel("north [m]")
    b.set_ylabel("altitude [m]")
    for ax in (a, b):
        ax.grid(True, lw=0.3)
    a.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path, dpi=90)
