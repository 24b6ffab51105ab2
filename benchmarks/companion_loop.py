"""Companion control-loop benchmark: per-cycle compute, loop jitter, deadline misses.

Prints one JSON object per line: {"case", "metric", "value", "unit"}.

1. compute: one full cycle of the flight core in the mission phase — decode this cycle's
   telemetry frames (ATTITUDE_QUATERNION, HIGHRES_IMU, LOCAL_POSITION_NED at their rates) →
   fusion → GFTSMC → thrust conversion → IOHTC → rate command → SET_ATTITUDE_TARGET encode —
   measured in lockstep against the SITL (``sitl.lockstep``: its real telemetry streams; the
   SITL's own time is not counted), p50/p99 µs. Baseline in the same run: the PX4-position path
   (same decode + fusion, position setpoint encode).
2. loop: the real asyncio runner at 250 Hz flying a hover over UDP against the real SITL
   (``uamctl sitl``, MuJoCo physics + PX4 emulation) running beside it in its own process, for
   --minutes; jitter p50/p99, compute p50/p99,
   deadline misses per minute.
3. mavsdk: MAVSDK-Python's offboard.set_attitude_rate call-to-socket latency and the highest
   sustained call rate against the same SITL, and the ratio to uamctl's encode+send path.
"""

from __future__ import annotations

import argparse
import asyncio
import os
import socket
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np
from _common import emit


class _TimedCore:
    """The flight core behind ``sitl.lockstep``'s protocol, timing what one cycle costs the
    companion: this cycle's frames decoded, the tick, the setpoint encoded (the SITL's own time
    and the core's rare timers excluded), in wall time (``cycle_s``) and in this thread's CPU time
    (``cycle_cpu_s``: on a loaded host, the cost without the time other processes had the CPU)."""

    def __init__(self, core) -> None:
        self.core = core
        self.cycle_s = 0.0
        self.cycle_cpu_s = 0.0

    def _timed(self, fn, *args):
        c0, t0 = time.perf_counter(), time.thread_time()
        out = fn(*args)
        self.cycle_cpu_s += time.thread_time() - t0
        self.cycle_s += time.perf_counter() - c0
        return out

    def receive_data(self, data: bytes, now_s: float) -> None:
        self._timed(self.core.receive_data, data, now_s)

    def tick(self, now_s: float) -> None:
        self._timed(self.core.tick, now_s)

    def data_to_send(self) -> list[bytes]:
        return self._timed(self.core.data_to_send)

    def next_deadline(self) -> float:
        return self.core.next_deadline()

    def handle_timer(self, now_s: float) -> None:
        self.core.handle_timer(now_s)


def compute_case(mode: str, seconds: float, gc_idle: bool = False) -> np.ndarray:
    """``gc_idle``: garbage collection as the flight loop runs it (``IdleCollector``: frozen after
    start-up, the automatic collector off, the due collection run after each cycle, untimed);
    otherwise CPython's automatic collector, which collects inside whichever call allocates."""
    from sitl.lockstep import Lockstep
    from uamctl.app_config import FlightConfig
    from uamctl.flight.control import LawController
    from uamctl.flight.core import FlightCore
    from uamctl.flight.loop import IdleCollector
    from uamctl.flight.manager import State
    from uamctl.flight.missions import hover
    from uamctl.link.config import DEFAULT_STREAMS
    from uamctl.model.vehicle import load_vehicle

    cfg = FlightConfig()
    cfg = replace(cfg, link=replace(cfg.link, streams=DEFAULT_STREAMS),
                  control=replace(cfg.control, mode="laws" if mode == "laws" else "px4_position"))
    ctl = LawController("gftsmc", "iohtc", load_vehicle()) if mode == "laws" else None
    core = FlightCore(cfg, hover(2.0, seconds), ctl, 0.0)
    timed = _TimedCore(core)
    samples = []

    collector = IdleCollector()

    def sample(t: float) -> None:
        if core.manager.state is State.MISSION:
            samples.append((timed.cycle_s, timed.cycle_cpu_s))
        timed.cycle_s = timed.cycle_cpu_s = 0.0
        collector.after_tick()   # (nothing unless gc_idle)
    with Lockstep(seed=0) as ls:
        if gc_idle:
            collector.start()
        try:
            ls.run(timed, 60.0 + seconds, done=lambda: core.manager.terminal, hook=sample)
        finally:
            collector.stop()
    if not samples:
        raise RuntimeError(f"compute case {mode}: the flight never reached its mission ({core.manager.failure})")
    return np.array(samples)   # (N, 2): wall s, CPU s per cycle


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_sitl(api_port: int, rt_priority: int = 0) -> subprocess.Popen | None:
    """The real SITL (``uamctl sitl``) in its own process, sending to ``api_port``; with
    ``rt_priority`` its main thread (the simulator's loop) under SCHED_FIFO at that priority: on
    the vehicle the autopilot is its own hardware, so on a shared host this keeps the other
    processes' load out of the SITL's real-time pace (said on stderr when not permitted)."""
    cmd = [sys.executable, "-m", "uamctl", "sitl", "--api-port", str(api_port), "--api-local-port", "0",
           "--gcs-port", str(free_port()), "--gcs-local-port", "0"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    line = proc.stdout.readline() if proc.stdout else ""
    if "PX4 SITL emulation" not in line:
        proc.kill()
        proc.wait()
        print(f"# case skipped: the SITL did not start ({line.strip()})", file=sys.stderr)
        return None
    if rt_priority > 0:
        try:
            os.sched_setscheduler(proc.pid, os.SCHED_FIFO, os.sched_param(rt_priority))
        except (OSError, AttributeError) as exc:
            print(f"# SITL under normal scheduling: SCHED_FIFO {rt_priority} not permitted ({exc})", file=sys.stderr)
    return proc


def loop_case(minutes: float, rt_priority: int = 0, sitl_rt_priority: int = 0) -> None:
    from uamctl.app_config import FlightConfig
    from uamctl.flight.control import LawController
    from uamctl.flight.missions import hover
    from uamctl.flight.runner import fly, run_loop
    from uamctl.link.config import DEFAULT_STREAMS
    from uamctl.model.vehicle import load_vehicle

    port = free_port()
    proc = start_sitl(port, sitl_rt_priority)
    if proc is None:
        return
    connect = f"udpin://127.0.0.1:{port}"
    try:
        cfg = FlightConfig()
        cfg = replace(cfg, link=replace(cfg.link, connect=connect, streams=DEFAULT_STREAMS),
                      control=replace(cfg.control, rate_hz=250.0, realtime_priority=rt_priority))
        result = run_loop(fly(cfg, hover(2.0, minutes * 60.0), LawController("gftsmc", "iohtc", load_vehicle()),
                              handle_signals=False))
    finally:
        proc.terminate()
        proc.wait()
    t = result.timing
    case = "companion_loop_250hz_udp_sitl" + (f"_sched_fifo{rt_priority}" if rt_priority else "")
    if not result.success:
        print(f"# {case}: the flight failed: {result.failure}", file=sys.stderr)
    emit(case, "load_average_1min", os.getloadavg()[0], "", digits=2)
    emit(case, "flight_success", 1.0 if result.success else 0.0, "bool")
    emit(case, "ticks", t.ticks, "count")
    emit(case, "jitter_p50", t.jitter_p50_s * 1e6, "us")
    emit(case, "jitter_p99", t.jitter_p99_s * 1e6, "us")
    emit(case, "jitter_max", t.jitter_max_s * 1e6, "us")
    emit(case, "period_deviation_p99", t.period_p99_dev_s * 1e6, "us")
    emit(case, "compute_p50", t.compute_p50_s * 1e6, "us")
    emit(case, "compute_p99", t.compute_p99_s * 1e6, "us")
    emit(case, "deadline_misses", t.deadline_misses, "count")
    emit(case, "deadline_misses_per_minute", t.misses_per_minute, "1/min")
    emit(case, "run_time", t.run_time_s, "s")
    emit(case, "gc_collections", t.gc_collections, "count")
    emit(case, "gc_max", t.gc_max_s * 1e6, "us")
    # each miss by the largest part of its tick's time (uamctl.flight.loop.MISS_CAUSES), and the
    # seconds each part took over the missed ticks
    total = max(t.deadline_misses, 1)
    for (cause, n), (_c, sec) in zip(t.miss_causes, t.miss_cause_s, strict=True):
        emit(case, f"miss_share_{cause}", n / total, "")
        emit(case, f"miss_time_{cause}", sec * 1e3, "ms")


def uamctl_send_case(n: int) -> float:
    """uamctl's setpoint path: encode_checked SET_ATTITUDE_TARGET + sendto, per call (µs)."""
    from uamctl.link.client import MavlinkClient
    from uamctl.link.config import LinkConfig

    client = MavlinkClient(LinkConfig(streams=()), 0.0)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sink.bind(("127.0.0.1", 0))
    sink.setblocking(False)
    sock.connect(sink.getsockname())
    sock.setblocking(False)
    lat = []
    for k in range(n):
        c0 = time.perf_counter()
        sock.send(client.attitude_rate_frame(k * 0.004, (0.1, -0.1, 0.05), 0.5))
        lat.append(time.perf_counter() - c0)
        if k % 64 == 0:
            try:
                while True:
                    sink.recv(4096)
            except BlockingIOError:
                pass
    sock.close()
    sink.close()
    return float(np.percentile(lat, 50) * 1e6)


async def mavsdk_case(seconds: float) -> tuple[float, float] | None:
    """MAVSDK v4 (native asyncio binding) offboard.set_attitude_rate against the SITL."""
    try:
        from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
        from mavsdk.asyncio.plugins.offboard import AttitudeRate, OffboardAsync
    except ImportError as exc:
        print(f"# mavsdk case skipped: {exc}", file=sys.stderr)
        return None
    port = free_port()
    proc = start_sitl(port)
    if proc is None:
        return None
    try:
        cfg = Configuration.create_with_component_type(ComponentType.COMPANION_COMPUTER)
        async with Mavsdk(cfg) as mavsdk:
            await mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}")
            drone = await mavsdk.first_autopilot(timeout_s=20.0)
            if drone is None:
                print("# mavsdk case skipped: no autopilot discovered", file=sys.stderr)
                return None
            offboard = OffboardAsync(drone)
            sp = AttitudeRate(5.0, -5.0, 2.0, 0.5)
            await offboard.set_attitude_rate(sp)
            lat = []
            t_end = time.perf_counter() + seconds
            while time.perf_counter() < t_end:
                c0 = time.perf_counter()
                await offboard.set_attitude_rate(sp)
                lat.append(time.perf_counter() - c0)
            return float(np.percentile(lat, 50) * 1e6), len(lat) / seconds
    except Exception as exc:  # a benchmark peer failing must not hide our numbers
        print(f"# mavsdk case failed: {type(exc).__name__}: {exc}", file=sys.stderr)
        return None
    finally:
        proc.terminate()
        proc.wait()


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--minutes", type=float, default=0.5, help="length of the real-time loop flight (goal: 5)")
    ap.add_argument("--rt-priority", type=int, default=20, help="also fly with the control thread at this SCHED_FIFO priority (0 = skip)")
    ap.add_argument("--rt-only", action="store_true", help="fly only the SCHED_FIFO variant")
    ap.add_argument("--sitl-rt-priority", type=int, default=0,
                    help="run the SITL process under SCHED_FIFO at this priority (0 = normal scheduling)")
    ap.add_argument("--quick", action="store_true", help="5 s compute cases, 0.25 min loop flights, no MAVSDK case")
    ap.add_argument("--compute-only", action="store_true", help="only the lockstep compute cases (no SITL process)")
    ap.add_argument("--gc-idle", action="store_true",
                    help="compute cases with garbage collection as the flight loop runs it (IdleCollector, outside the "
                         "cycle; cases named *_gc_idle); default: CPython's automatic collector inside the timed calls")
    args = ap.parse_args()
    if args.quick:
        args.minutes = min(args.minutes, 0.25)
    compute_s = 5.0 if args.quick else 20.0
    laws = compute_case("laws", compute_s, args.gc_idle)
    base = compute_case("px4_position", compute_s, args.gc_idle)
    tail = "_gc_idle" if args.gc_idle else ""
    for case, x in (("companion_cycle_gftsmc_iohtc" + tail, laws), ("companion_cycle_px4_position_baseline" + tail, base)):
        emit(case, "compute_p50", np.percentile(x[:, 0], 50) * 1e6, "us")
        emit(case, "compute_p99", np.percentile(x[:, 0], 99) * 1e6, "us")
        emit(case, "compute_cpu_p50", np.percentile(x[:, 1], 50) * 1e6, "us")
        emit(case, "compute_cpu_p99", np.percentile(x[:, 1], 99) * 1e6, "us")
    emit("companion_cycle_gftsmc_iohtc" + tail, "ratio_p50_vs_px4_position",
         np.percentile(laws[:, 0], 50) / np.percentile(base[:, 0], 50), "x")
    emit("companion_cycle_gftsmc_iohtc" + tail, "ratio_cpu_p50_vs_px4_position",
         np.percentile(laws[:, 1], 50) / np.percentile(base[:, 1], 50), "x")
    emit("companion_cycle", "load_average_1min", os.getloadavg()[0], "", digits=2)
    if args.compute_only:
        return 0
    if not args.rt_only:
        loop_case(args.minutes, 0, args.sitl_rt_priority)
    if args.rt_priority > 0:
        loop_case(args.minutes, args.rt_priority, args.sitl_rt_priority)
    ours = uamctl_send_case(20000)
    emit("uamctl_set_attitude_target", "call_to_socket_p50", ours, "us")
    emit("uamctl_set_attitude_target", "max_rate", 1e6 / ours, "Hz")
    m = None if args.quick else asyncio.run(mavsdk_case(5.0))
    if m is not None:
        emit("mavsdk_offboard_set_attitude_rate", "call_to_socket_p50", m[0], "us")
        emit("mavsdk_offboard_set_attitude_rate", "max_sustained_rate", m[1], "Hz")
        emit("uamctl_vs_mavsdk", "latency_ratio", m[0] / ours, "x")
    return 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONHASHSEED", "0")
    sys.exit(main())
