"""Flight outputs shared by ``uamctl fly`` and ``uamctl demo``: mission choice, controller
construction, a buffered record sink, the metrics table, the JSON summary, the plot."""

from __future__ import annotations

import csv
import json
import math
from collections import deque
from dataclasses import asdict
from pathlib import Path

from uamctl.app_config import FlightConfig
from uamctl.config.schema import ConfigError
from uamctl.flight import missions
from uamctl.flight.control import LawController, Px4PositionController
from uamctl.flight.core import CycleRecord
from uamctl.flight.runner import FlightResult
from uamctl.model.vehicle import load_vehicle


def make_mission(name_or_file: str, config: FlightConfig):  # noqa: ANN201
    c = config.control
    alt = c.takeoff_altitude_m
    if name_or_file == "hover":
        return missions.hover(alt, c.hover_s)
    if name_or_file == "square":
        return missions.square(alt, 2.0, edge_s=c.square_edge_s)
    if name_or_file == "spiral":
        return missions.SpiralMission(alt)
    if name_or_file == "pick-and-place":
        return pick_and_place_mission(config)
    if missions.is_attitude_mission(name_or_file):
        # a test-stand mission: only uamctl.flight.stand.stand_flight, with the stand declared
        raise ConfigError(f"--mission {name_or_file}: refused: {missions.STAND_REQUIRED}")
    if Path(name_or_file).suffix.lower() == ".csv":
        return missions.waypoint_file(name_or_file)
    raise ConfigError(f"--mission {name_or_file!r}: not one of {', '.join(missions.MISSION_NAMES)} and not a .csv waypoint file")


def pick_and_place_mission(config: FlightConfig, transit_s: float = 6.0, descend_s: float = 5.0):  # noqa: ANN201
    """Seed-style pick-and-place for the vehicle file's payload: the body positions that put the
    tool centre point (arm straight down, from ``uamctl.model.kinematics``) at the payload's
    centre, in the estimator's frame (its z = 0 is the body origin standing on its gear)."""
    import numpy as np

    from uamctl.model.kinematics import ArmGeometry, end_effector_pose

    v = load_vehicle(config.vehicle_file or None)
    p = v.payload
    geom = ArmGeometry.from_vehicle(v)
    reach = tuple(0.0 for _ in v.arm.links)
    stow = tuple(lk.home_rad for lk in v.arm.links)
    tcp = end_effector_pose(geom, np.zeros(len(reach))).position_frd_m
    gear = v.landing_gear.height_m
    center_z_true = -(p.pedestal_height_m + 0.5 * p.height_m)      # NED, ground at 0

    def body_for(tcp_ned: tuple[float, float, float]) -> tuple[float, float, float]:
        return (tcp_ned[0] - float(tcp[0]), tcp_ned[1] - float(tcp[1]), tcp_ned[2] - float(tcp[2]) + gear)

    pick = body_for((p.position_ned_m[0], p.position_ned_m[1], center_z_true))
    # put it down on the ground 1 m to the east of the pedestal, released 2 cm above it
    place = body_for((p.position_ned_m[0], p.position_ned_m[1] + 1.0, -(0.5 * p.height_m + 0.02)))
    return missions.pick_and_place_at(config.control.takeoff_altitude_m, pick, place, reach, stow,
                                      transit_s=transit_s, descend_s=descend_s)


def make_controller(config: FlightConfig):  # noqa: ANN201
    c = config.control
    if c.mode == "px4_position":
        return Px4PositionController()
    return LawController(c.position_law, c.attitude_law, load_vehicle(config.vehicle_file or None),
                         gains_file=c.gains_file, tilt_max_rad=math.radians(min(config.safety.max_tilt_deg, 45.0) * 0.8),
                         thrust_max_norm=config.safety.max_thrust_norm)


class BufferedSink:
    """Keeps the flight's records in memory (bounded) and writes them after the flight: the
    control loop never waits for a disk. (The ULog recorder of ``uamctl.logs`` plugs in here.)"""

    def __init__(self, max_records: int = 400_000) -> None:
        self.cycles: deque[CycleRecord] = deque(maxlen=max_records)
        self.events: deque[tuple[float, str]] = deque(maxlen=10_000)

    def record(self, kind: str, now_s: float, payload: object) -> None:
        if kind == "cycle":
            self.cycles.append(payload)  # type: ignore[arg-type]
        elif kind in ("rx", "tx"):
            return
        else:
            self.events.append((now_s, str(payload)))

    def write(self, out_dir: Path) -> list[Path]:
        out_dir.mkdir(parents=True, exist_ok=True)
        paths = []
        p = out_dir / "cycles.csv"
        with p.open("w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(["time_s", "state", "phase_time_s", "ref_n", "ref_e", "ref_d", "n", "e", "d", "vn", "ve", "vd",
                        "qw", "qx", "qy", "qz", "sp_kind", "roll_rate", "pitch_rate", "yaw_rate", "thrust",
                        "position_age_s", "attitude_age_s"])
            for r in self.cycles:
                sp = r.setpoint
                w.writerow([f"{r.time_s:.4f}", r.state, f"{r.phase_time_s:.4f}", *r.reference_ned_m, *r.position_ned_m,
                            *r.velocity_ned_m_s, *r.q_wxyz, sp.kind if sp else "",
                            *(sp.rates_frd_rad_s if sp else ("", "", "")), sp.thrust_norm if sp else "",
                            f"{r.position_age_s:.4f}", f"{r.attitude_age_s:.4f}"])
        paths.append(p)
        p = out_dir / "events.txt"
        p.write_text("".join(f"{t:10.3f}  {e}\n" for t, e in self.events))
        paths.append(p)
        return paths


def result_dict(result: FlightResult) -> dict:
    d = asdict(result)
    d["timing"]["misses_per_minute"] = result.timing.misses_per_minute
    return json.loads(json.dumps(d, default=str).replace("NaN", "null"))


def metrics_table(result: FlightResult) -> str:
    m, t = result.tracking, result.timing
    axes = ("north", "east", "down")
    lines = [f"{'axis':<8}{'RMS (m)':>10}{'max (m)':>10}{'converged (s)':>15}"]
    for k, a in enumerate(axes):
        conv = m.convergence_s[k]
        lines.append(f"{a:<8}{m.rms_m[k]:>10.4f}{m.max_m[k]:>10.4f}{(f'{conv:.2f}' if math.isfinite(conv) else 'never'):>15}")
    lines.append(f"3-D RMS after {m.settle_s:.1f} s: {m.rms_norm_m:.4f} m over {m.samples} samples (band {m.band_m} m)")
    lines.append("(errors of PX4's estimated position against the reference: what the companion can see)")
    lines.append(f"loop {t.rate_hz:.0f} Hz: {t.ticks} ticks, {t.deadline_misses} deadline misses, "
                 f"jitter p50 {t.jitter_p50_s * 1e6:.0f} µs p99 {t.jitter_p99_s * 1e6:.0f} µs, "
                 f"compute p50 {t.compute_p50_s * 1e6:.0f} µs p99 {t.compute_p99_s * 1e6:.0f} µs")
    return "\n".join(lines)


def plot(sink: BufferedSink, path: Path, title: str) -> Path | None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    rows = [r for r in sink.cycles if r.state == "mission"]
    if not rows:
        return None
    t = [r.phase_time_s for r in rows]
    fig, axes = plt.subplots(2, 1, figsize=(9, 7))
    axes[0].plot([r.reference_ned_m[1] for r in rows], [r.reference_ned_m[0] for r in rows], "k--", label="reference")
    axes[0].plot([r.position_ned_m[1] for r in rows], [r.position_ned_m[0] for r in rows], label="flown")
    axes[0].set_xlabel("east (m)")
    axes[0].set_ylabel("north (m)")
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[0].legend()
    axes[0].set_title(title)
    for k, name in enumerate(("north", "east", "down")):
        axes[1].plot(t, [r.position_ned_m[k] - r.reference_ned_m[k] for r in rows], label=name)
    axes[1].set_xlabel("mission time (s)")
    axes[1].set_ylabel("error (m)")
    axes[1].legend()
    axes[1].grid(True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
