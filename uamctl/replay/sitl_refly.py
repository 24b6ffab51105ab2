"""``replay --sitl``: fly the logged reference again on the built-in SITL with chosen laws.

The logged position reference (armed part, all three axes set) is taken relative to the logged
take-off point (the first armed position) and becomes a mission: linear interpolation of the
logged setpoints, velocity from their differences, held at the last one. The companion flies
it with the normal flight stack (``uamctl.flight.runner.fly``: connect, pre-stream, OFFBOARD,
arm, take off to the reference's first height, mission, land) against ``uamctl sitl`` started
as a subprocess on free local ports, recording a flight log with :class:`~uamctl.flight.flight_log.FlightRecorder`, as ``fly`` does. The result
is compared with the logged flight over the mission phase (SITL mission time 0 = the logged
reference's first sample).

Refused with a message (before anything starts) when the reference does not fit the flight
config's safety limits (geofence, maximum altitude), is shorter than 1 s, or absent.
"""

from __future__ import annotations

import asyncio
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from uamctl.control.types import PositionReference
from uamctl.flight.types import ArmTarget
from uamctl.references.base import quintic_blend
from uamctl.replay.flight import FlightData

LEAD_IN_S = 1.5
MIN_HEIGHT_M = 0.5      # the re-fly never aims lower than this above take-off


class ReflyError(ValueError):
    """The logged reference cannot be re-flown (the user's log or config, said in the message)."""


@dataclass
class LoggedReference:
    t_s: np.ndarray          # from the first reference sample
    position_m: np.ndarray   # (N, 3) NED relative to the logged take-off point
    yaw_rad: np.ndarray
    log_t0_s: float          # flight time of the first reference sample in the log
    takeoff_ned_m: np.ndarray


def logged_reference(flight: FlightData, max_s: float) -> tuple[LoggedReference, list[str]]:
    notes: list[str] = []
    sp, pos = flight.position_setpoint, flight.position
    if sp is None or pos is None or len(sp) < 2 or len(pos) < 2:
        raise ReflyError("the log has no position reference (or no position): nothing to re-fly")
    armed_pos = flight.armed_at(pos.t_s)
    if not armed_pos.any():
        raise ReflyError("the vehicle was never armed in this log: nothing to re-fly")
    # take-off point: where the vehicle was when armed, at the lowest height the log shows (the
    # ground, if it landed or took off in the log; for a log that starts and ends in the air the
    # lowest point flown, which the re-fly then treats as the ground)
    takeoff = pos.values[np.flatnonzero(armed_pos)[0], :3].copy()
    takeoff[2] = float(np.nanmax(pos.values[:, 2]))
    if -(pos.values[np.flatnonzero(armed_pos)[0], 2] - takeoff[2]) > 1.0:
        notes.append("the log starts in the air: heights are re-flown relative to the lowest point in the log")
    ok = np.isfinite(sp.values[:, :3]).all(axis=1) & flight.armed_at(sp.t_s)
    if ok.sum() < 2:
        raise ReflyError("no armed stretch with a full 3-axis position reference: nothing to re-fly")
    t = sp.t_s[ok]
    p = sp.values[ok, :3] - takeoff
    yaw = np.nan_to_num(sp.values[ok, 9], nan=0.0) if sp.values.shape[1] > 9 else np.zeros(t.size)
    low = -p[:, 2] < MIN_HEIGHT_M
    if low.any():
        notes.append(f"{100 * low.mean():.0f} % of the reference is below {MIN_HEIGHT_M} m above take-off "
                     f"(on the ground, e.g. spool-up or touchdown): raised to {MIN_HEIGHT_M} m for the re-fly")
        p[low, 2] = -MIN_HEIGHT_M
    t = t - t[0]
    if t[-1] < 1.0:
        raise ReflyError(f"the logged reference lasts {t[-1]:.2f} s: too short to re-fly")
    if t[-1] > max_s:
        keep = t <= max_s
        notes.append(f"reference cut to its first {max_s:.0f} s (of {t[-1]:.0f} s) for the SITL re-fly")
        t, p, yaw = t[keep], p[keep], yaw[keep]
    return LoggedReference(t, p, yaw, float(sp.t_s[ok][0]), takeoff), notes


class LoggedReferenceMission:
    """A flight-core mission following logged setpoints (positions relative to take-off)."""

    name = "logged-reference"

    def __init__(self, ref: LoggedReference, takeoff_altitude_m: float) -> None:
        self.ref = ref
        self._start = np.array([0.0, 0.0, -takeoff_altitude_m])
        self.duration_s = LEAD_IN_S + float(ref.t_s[-1]) + 1.0
        self._vel = np.column_stack([np.gradient(ref.position_m[:, j], ref.t_s) for j in range(3)])

    def reference(self, t_s: float, origin_ned_m: tuple[float, float, float]) -> PositionReference:
        o = np.asarray(origin_ned_m, dtype=float)
        first = self.ref.position_m[0]
        if t_s < LEAD_IN_S:   # quintic rest-to-rest from the take-off target to the first setpoint
            blend, dblend, ddblend = quintic_blend(t_s / LEAD_IN_S)
            d = first - self._start
            p = o + self._start + d * blend
            return PositionReference(_vec3(p), _vec3(d * (dblend / LEAD_IN_S)), _vec3(d * (ddblend / LEAD_IN_S**2)),
                                     float(self.ref.yaw_rad[0]), 0.0)
        tau = t_s - LEAD_IN_S
        tt = self.ref.t_s
        p = np.array([np.interp(tau, tt, self.ref.position_m[:, j]) for j in range(3)]) + o
        moving = tau < tt[-1]
        v = np.array([np.interp(tau, tt, self._vel[:, j]) for j in range(3)]) if moving else np.zeros(3)
        yaw = float(np.interp(tau, tt, np.unwrap(self.ref.yaw_rad)))
        return PositionReference(_vec3(p), _vec3(v), (0.0, 0.0, 0.0), math.atan2(math.sin(yaw), math.cos(yaw)), 0.0)

    def arm_target(self, t_s: float) -> ArmTarget:
        return ArmTarget()   # the logged flight's arm is not re-flown


def _vec3(a: np.ndarray) -> tuple[float, float, float]:
    return (float(a[0]), float(a[1]), float(a[2]))


def _free_udp_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def refly(flight: FlightData, *, position_law: str, attitude_law: str, out_dir: str | None,
          config_path: str | None = None, params_path: str | None = None, max_s: float = 120.0,
          say: Any = None) -> dict[str, Any]:
    """Fly the logged reference on the SITL; returns a summary dict (tracking of both flights)."""
    from uamctl.app_config import load_flight_config
    from uamctl.flight.factory import make_controller
    from uamctl.flight.flight_log import FlightRecorder
    from uamctl.flight.runner import FlightResult, fly, run_loop
    from uamctl.replay.pipeline import load_flight, replay

    say = say or (lambda _m: None)
    import importlib.util

    if importlib.util.find_spec("mujoco") is None:
        raise ReflyError("--sitl needs the built-in simulator, which needs MuJoCo: install uamctl with its [sim] extra")
    ref, notes = logged_reference(flight, max_s)
    config = load_flight_config(config_path)
    fence_n, fence_e = config.safety.fence_half_size_m
    reach = np.abs(ref.position_m)
    height = -ref.position_m[:, 2]
    if reach[:, 0].max() > fence_n * 0.9 or reach[:, 1].max() > fence_e * 0.9 or height.max() > config.safety.max_altitude_m * 0.9:
        raise ReflyError(
            f"the logged reference reaches {reach[:, 0].max():.1f} m north, {reach[:, 1].max():.1f} m east and "
            f"{height.max():.1f} m up from take-off; the flight config's safety limits are {fence_n:g} / {fence_e:g} m "
            f"and {config.safety.max_altitude_m:g} m: pass --config with larger limits to re-fly it")
    alt = float(min(max(-ref.position_m[0, 2], 0.5), config.safety.max_altitude_m * 0.9))
    port = _free_udp_port()
    config = replace(config, control=replace(config.control, mode="laws", position_law=position_law,
                                             attitude_law=attitude_law, takeoff_altitude_m=alt),
                     link=replace(config.link, connect=f"udpin://127.0.0.1:{port}"))
    mission = LoggedReferenceMission(ref, alt)
    work = Path(out_dir) if out_dir else Path(tempfile.mkdtemp(prefix="uamctl-refly-"))
    work.mkdir(parents=True, exist_ok=True)
    log_path = work / "sitl_refly.ulg"
    tlog_path = work / "sitl_refly.tlog"
    cmd = [sys.executable, "-m", "uamctl", "sitl", "--api-port", str(port), "--api-local-port", "0",
           "--gcs-port", str(_free_udp_port()), "--gcs-local-port", "0"]
    if params_path:
        cmd += ["--params", params_path]
    with open(work / "sitl_refly_sitl.txt", "wb") as sitl_out:
        sitl = subprocess.Popen(cmd, stdout=sitl_out, stderr=subprocess.STDOUT, start_new_session=True)
    say(f"replay --sitl: SITL started (pid {sitl.pid}), re-flying {ref.t_s[-1]:.1f} s of reference with "
        f"{position_law} + {attitude_law}")
    sink = FlightRecorder(log_path, tlog_path, time.monotonic(), config=config,
                          info={"uam_refly_of": os.path.basename(flight.path), "uam_command": "replay --sitl",
                                "mission": mission.name, "uam_position_law": position_law,
                                "uam_attitude_law": attitude_law, "uam_control_mode": "laws"}).start()
    sitl_exit: list[str] = []
    result: FlightResult | None = None
    try:
        async def go() -> FlightResult:
            cores: list[Any] = []

            async def watch() -> None:   # a SITL that dies must end the flight, not leave it waiting
                while sitl.poll() is None:
                    await asyncio.sleep(0.5)
                sitl_exit.append(f"the SITL exited (code {sitl.returncode}); see {work / 'sitl_refly_sitl.txt'}")
                for core in cores:
                    core.request_stop()

            watcher = asyncio.create_task(watch())
            try:
                return await fly(config, mission, make_controller(config), say=say, sink=sink,
                                 handle_signals=False, on_core=cores.append)
            finally:
                watcher.cancel()

        result = run_loop(go())
    finally:
        sink.close(result="not finished" if result is None else
                   "flight succeeded" if result.success else f"flight FAILED: {result.failure}")
        say(sink.summary())
        if sitl.poll() is None:
            os.killpg(sitl.pid, signal.SIGINT)
            try:
                sitl.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(sitl.pid, signal.SIGKILL)
                sitl.wait()
    assert result is not None
    flown = load_flight(log_path)
    mission_segs = [m for m in flown.modes if m.name == "app:mission"]
    failure = "; ".join(x for x in (result.failure, *sitl_exit) if x)
    summary: dict[str, Any] = {"sitl_log": str(log_path), "flight_success": result.success and not sitl_exit,
                               "final_state": result.final_state, "failure": failure, "notes": notes}
    if not mission_segs or flown.position is None:
        summary["notes"].append("the SITL flight never reached the mission phase: no comparison")
        return summary
    t_m0 = mission_segs[0].start_s + LEAD_IN_S
    # the re-flown positions on the logged time axis, relative to the logged take-off point; the
    # SITL's take-off point is where it was when the take-off phase began (armed, on the ground)
    takeoff_segs = [m for m in flown.modes if m.name == "app:takeoff"]
    t_to = takeoff_segs[0].start_s if takeoff_segs else flown.position.t_s[0]
    origin = flown.position.values[min(int(np.searchsorted(flown.position.t_s, t_to)), len(flown.position) - 1), :3]
    t_sitl = flown.position.t_s - t_m0 + ref.log_t0_s
    p_sitl = flown.position.values[:, :3] - origin + ref.takeoff_ned_m
    summary["sitl_tracking"] = replay(flown, []).tracking.get("position_m")
    on_ref = (t_sitl >= ref.log_t0_s) & (t_sitl <= ref.log_t0_s + ref.t_s[-1])
    logged = flight.position.interp_at(t_sitl[on_ref], 1.0)[:, :3] if flight.position is not None else None
    if logged is not None and on_ref.sum() > 2:
        d = p_sitl[on_ref] - logged
        ok = np.isfinite(d).all(axis=1)
        summary["rms_sitl_minus_logged_m"] = [float(x) for x in np.sqrt(np.mean(d[ok] ** 2, axis=0))]
        summary["compared_samples"] = int(ok.sum())
    summary["_series"] = (t_sitl, p_sitl)
    return summary
