"""PNG plots of a replay (matplotlib, Agg backend: no display needed, imported only here)."""

from __future__ import annotations

import math
import os

import numpy as np

from uamctl.control.rotation import euler_from_quat
from uamctl.replay.pipeline import ReplayResult

_MODE_COLOURS = ("#e8f1fa", "#fbeee6", "#eaf6ea", "#f6eaf6", "#f7f4e1", "#e6f5f5")


def _shade_modes(ax, result: ReplayResult, label: bool) -> None:  # type: ignore[no-untyped-def]
    names = sorted({m.name for m in result.flight.modes})
    colour = {n: _MODE_COLOURS[i % len(_MODE_COLOURS)] for i, n in enumerate(names)}
    for m in result.flight.modes:
        end = m.end_s if math.isfinite(m.end_s) else result.flight.duration_s
        ax.axvspan(m.start_s, end, color=colour[m.name], zorder=0, lw=0)
        if label:
            ax.text(m.start_s, 1.0, f" {m.name}", transform=ax.get_xaxis_transform(), fontsize=7,
                    va="bottom", ha="left", clip_on=False)


def _euler_deg(q: np.ndarray) -> np.ndarray:
    out = np.full((q.shape[0], 3), np.nan)
    for k in range(q.shape[0]):
        if np.all(np.isfinite(q[k])) and np.linalg.norm(q[k]) > 0.5:
            out[k] = np.degrees(euler_from_quat(tuple(q[k] / np.linalg.norm(q[k]))))
    return out


def write_plots(result: ReplayResult, out_dir: str | os.PathLike[str]) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    f = result.flight
    written: list[str] = []

    def save(fig, name: str) -> None:  # type: ignore[no-untyped-def]
        path = os.path.join(os.fspath(out_dir), name)
        fig.tight_layout()
        fig.savefig(path, dpi=110)
        plt.close(fig)
        written.append(path)

    if f.position is not None:
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(10, 7))
        for j, (ax, a) in enumerate(zip(axes, ("north x", "east y", "down z"), strict=True)):
            _shade_modes(ax, result, j == 0)
            ax.plot(f.position.t_s, f.position.values[:, j], label="flown", lw=1.2)
            if f.position_setpoint is not None:
                ax.step(f.position_setpoint.t_s, f.position_setpoint.values[:, j], where="post", label="setpoint", lw=1, ls="--")
            ax.set_ylabel(f"{a} [m]")
        axes[0].legend(loc="lower right", fontsize=8)
        axes[-1].set_xlabel("time [s]")
        fig.suptitle(f"Position, NED — {os.path.basename(f.path)}")
        save(fig, "position.png")
    if f.attitude is not None:
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(10, 7))
        e = _euler_deg(f.attitude.values)
        asp = f.attitude_setpoint
        esp = _euler_deg(asp.values) if asp is not None else None
        for j, (ax, a) in enumerate(zip(axes, ("roll", "pitch", "yaw"), strict=True)):
            _shade_modes(ax, result, j == 0)
            ax.plot(f.attitude.t_s, e[:, j], label="flown", lw=1.2)
            if esp is not None and asp is not None:
                ax.step(asp.t_s, esp[:, j], where="post", label="setpoint", lw=1, ls="--")
            ax.set_ylabel(f"{a} [deg]")
        axes[0].legend(loc="lower right", fontsize=8)
        axes[-1].set_xlabel("time [s]")
        fig.suptitle("Attitude (ZYX Euler)")
        save(fig, "attitude.png")
    for kind, measured, unit, fname in (
        ("position", result.measured_acceleration, "m/s²", "position_laws.png"),
        ("attitude", result.measured_angular_acceleration, "rad/s²", "attitude_laws.png"),
    ):
        runs = [r for r in result.laws if r.kind == kind and np.isfinite(r.command).any()]
        if not runs:
            continue
        fig, axes = plt.subplots(3, 1, sharex=True, figsize=(10, 7))
        labels = ("x", "y", "z") if kind == "position" else ("roll (p)", "pitch (q)", "yaw (r)")
        for j, ax in enumerate(axes):
            _shade_modes(ax, result, j == 0)
            if measured is not None:
                ax.plot(measured.t_s, measured.values[:, j], color="k", lw=0.8, alpha=0.7, label="measured")
            if kind == "position" and f.autopilot_acceleration_cmd is not None:
                s = f.autopilot_acceleration_cmd
                ax.plot(s.t_s, s.values[:, j], lw=0.8, label=f"{f.autopilot or 'autopilot'} command")
            for r in runs:
                ax.plot(r.t_s, r.command[:, j], lw=1, label=f"{r.name} (open loop)")
            ax.set_ylabel(f"{labels[j]} [{unit}]")
        axes[0].legend(loc="lower right", fontsize=8)
        axes[-1].set_xlabel("time [s]")
        fig.suptitle(f"{kind.capitalize()} laws replayed open loop over the logged states")
        save(fig, fname)
    if result.position_error is not None or result.attitude_error is not None:
        fig, axes = plt.subplots(2, 1, sharex=True, figsize=(10, 5))
        for ax in axes:
            _shade_modes(ax, result, ax is axes[0])
        if result.position_error is not None:
            axes[0].plot(result.position_error.t_s, np.linalg.norm(result.position_error.values, axis=1), lw=1)
        axes[0].set_ylabel("|position error| [m]")
        if result.attitude_error is not None:
            axes[1].plot(result.attitude_error.t_s, np.degrees(np.linalg.norm(result.attitude_error.values, axis=1)), lw=1)
        axes[1].set_ylabel("attitude error [deg]")
        axes[1].set_xlabel("time [s]")
        fig.suptitle("Tracking error of the logged flight")
        save(fig, "tracking_error.png")
    return written


def write_refly_plot(flight, series, out_dir) -> str:  # type: ignore[no-untyped-def]
    """Logged flight, its reference and the SITL re-fly on the logged time axis."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t_sitl, p_sitl = series
    fig, axes = plt.subplots(3, 1, sharex=True, figsize=(10, 7))
    for j, (ax, a) in enumerate(zip(axes, ("north x", "east y", "down z"), strict=True)):
        if flight.position is not None:
            ax.plot(flight.position.t_s, flight.position.values[:, j], label="logged flight", lw=1.2)
        if flight.position_setpoint is not None:
            ax.step(flight.position_setpoint.t_s, flight.position_setpoint.values[:, j], where="post",
                    label="logged setpoint", lw=1, ls="--")
        ax.plot(t_sitl, p_sitl[:, j], label="SITL re-fly", lw=1.2)
        ax.set_ylabel(f"{a} [m]")
    axes[0].legend(loc="lower right", fontsize=8)
    axes[-1].set_xlabel("time [s] (log's axis)")
    fig.suptitle("Logged reference re-flown on the SITL")
    path = os.path.join(os.fspath(out_dir), "sitl_refly.png")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
