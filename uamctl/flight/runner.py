"""The asyncio glue around :class:`FlightCore`: link transport, fixed-rate loop, signals.

This is the only flight code that reads a clock (``loop.time()``, monotonic) or touches a
socket. Ctrl-C / SIGTERM ask the flight manager to stop (hold → land → disarm once landed); a
second one during landing is ignored on purpose: the vehicle must not be left armed and
uncommanded. If this process is killed outright, PX4's offboard-loss failsafe takes over after
COM_OF_LOSS_T (firmware_params sets the action).
"""

from __future__ import annotations

import asyncio
import math
import os
import selectors
import signal
import sys
import time
from collections.abc import Callable, Coroutine
from dataclasses import dataclass
from typing import Any, TypeVar

from uamctl.app_config import FlightConfig
from uamctl.control.types import LawStatus
from uamctl.dynamixel.arm_bus import ArmBus
from uamctl.estimation.plausibility import GateCounters
from uamctl.flight.arm import ArmRunner
from uamctl.flight.core import Controller, FlightCore, Mission, RecordSink
from uamctl.flight.loop import FixedRateLoop, IdleCollector, LoopTiming
from uamctl.flight.metrics import TrackingMetrics, tracking_metrics
from uamctl.flight.types import FRAME_DIRECTIONS
from uamctl.link.client import LinkStats as ClientLinkStats
from uamctl.link.forward import ForwardLinks
from uamctl.link.law_telemetry import LawTelemetry, LoopSample
from uamctl.link.router import MavlinkRouter
from uamctl.link.transport import FrameTap, open_link
from uamctl.logs.tlog_tap import TlogTap
from uamctl.mavlink.codec import MavCodec, SigningConfig, load_signing_key
from uamctl.model.vehicle import Vehicle

T = TypeVar("T")

def event_loop_factory() -> asyncio.AbstractEventLoop:
    """An event loop whose timers wake with microsecond resolution.

    asyncio's default selector on Linux is epoll, whose timeout is rounded *up* to whole
    milliseconds: a 4 ms control period would start 0-1 ms late every tick. ``select()`` takes
    a microsecond timeout; with a handful of file descriptors its cost is the same.
    """
    return asyncio.SelectorEventLoop(selectors.SelectSelector())


def run_loop(coro: Coroutine[Any, Any, T]) -> T:
    """``asyncio.run`` with :func:`event_loop_factory` (the CLI's one entry into asyncio)."""
    with asyncio.Runner(loop_factory=event_loop_factory) as runner:
        return runner.run(coro)


def _realtime(priority: int, say: Callable[[str], None] | None) -> Callable[[], None] | None:
    """Put the control thread (this one: the event loop's) under SCHED_FIFO; return an undo.

    On a shared CPU the loop's deadlines are lost to other processes, not to its own work: a
    real-time priority is what a flight computer gives its control loop. The loop sleeps in
    ``select()`` between ticks, so it cannot starve the rest of the system.
    """
    if priority <= 0 or not sys.platform.startswith("linux"):   # SCHED_FIFO: Linux
        return None
    try:
        old_policy, old_param = os.sched_getscheduler(0), os.sched_getparam(0)
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (PermissionError, OSError) as exc:
        if say is not None:
            say(f"control.realtime_priority = {priority}: not permitted ({exc.strerror}); running at normal priority")
        return None
    unlock = _lock_memory(say)

    def undo() -> None:
        os.sched_setscheduler(0, old_policy, old_param)
        if unlock is not None:
            unlock()

    return undo


MCL_CURRENT, MCL_FUTURE = 1, 2   # <sys/mman.h> on Linux


def _lock_memory(say: Callable[[str], None] | None) -> Callable[[], None] | None:
    """``mlockall(MCL_CURRENT | MCL_FUTURE)`` beside SCHED_FIFO: a page fault to swap or to a file
    mapping in the control thread is a deadline miss a real-time priority cannot prevent. Needs
    CAP_IPC_LOCK or a large enough RLIMIT_MEMLOCK (the systemd unit grants both)."""
    import ctypes
    import ctypes.util

    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
    except OSError:
        return None
    if libc.mlockall(MCL_CURRENT | MCL_FUTURE) != 0:
        if say is not None:
            say(f"memory not locked (mlockall: {os.strerror(ctypes.get_errno())}); page faults may stall the loop")
        return None
    return lambda: None if libc.munlockall() == 0 else None


@dataclass(frozen=True, slots=True)
class LinkStats:
    """The MAVLink link over one flight (the client's codec, streams and time sync)."""

    bytes_in: int
    messages_in: int
    bad_frames: int
    messages_out: int
    setpoints_sent: int
    setpoint_errors: int
    timesync_offset_s: float
    timesync_rtt_s: float
    stream_late_events: int
    loop_errors: int
    stream_rate_hz: tuple[tuple[str, float], ...] = ()
    """(stream name, mean received rate over the flight) per expected stream."""
    gates: GateCounters = GateCounters()
    """State samples the fusion's plausibility gates refused, per reason."""
    rx: ClientLinkStats | None = None
    """What the link received and what became of it (the client's counters)."""
    tlog_unrecorded_frames: int = 0   # over the .tlog's rate bound (uamctl.logs.tlog_tap)
    tlog_unrecorded_bytes: int = 0


@dataclass(frozen=True, slots=True)
class ArmResult:
    """The arm over one flight (``ArmRunner``'s statistics and its first fault, "" if none)."""

    fault: str
    cycles: int
    timeouts: int
    deadline_misses: int
    gripper_commands: int
    gripper_errors: int
    watchdog_rearms: int


@dataclass(frozen=True, slots=True)
class FlightResult:
    success: bool
    final_state: str
    failure: str
    transitions: tuple[str, ...]
    timing: LoopTiming
    tracking: TrackingMetrics
    link: LinkStats
    duration_s: float
    arm: ArmResult | None = None


@dataclass
class _GroundStations:
    """The ground-station side of a flight: the router's endpoints and the law telemetry."""

    links: ForwardLinks
    telemetry: LawTelemetry | None

    def send_laws(self, now_s: float, status: tuple[LawStatus, LawStatus] | None, cl: FixedRateLoop) -> None:
        if status is None or self.telemetry is None:
            return
        loop_sample = LoopSample(1e3 / cl.rate_hz, cl.compute.last() * 1e3, cl.deadline_misses)
        self.links.send_companion(self.telemetry.frames(now_s, status[0], status[1], loop_sample))


async def _open_forward(config: FlightConfig, uris: tuple[str, ...],
                        write_to_autopilot: Callable[[list[bytes]], None]) -> _GroundStations:
    lc = config.link
    router = MavlinkRouter(autopilot_datagram=True, companion_ids=(lc.system_id, lc.component_id))
    links = ForwardLinks(router, write_to_autopilot)
    await links.open(list(uris))
    telemetry = (LawTelemetry(MavCodec(lc.system_id, lc.component_id), lc.law_telemetry_hz)
                 if lc.law_telemetry_hz > 0 else None)
    return _GroundStations(links, telemetry)


def signing_from(config: FlightConfig) -> SigningConfig | None:
    if not config.link.signing_key_file:
        return None
    return SigningConfig(load_signing_key(config.link.signing_key_file), link_id=config.link.signing_link_id)


async def fly(config: FlightConfig, mission: Mission, controller: Controller | None, *,
              say: Callable[[str], None] | None = None, sink: RecordSink | None = None,
              handle_signals: bool = True, settle_s: float = 3.0,
              on_core: Callable[[FlightCore], None] | None = None, arm_bus: ArmBus | None = None,
              stow_joints_rad: tuple[float, ...] | None = None, payload_mass_kg: float = 0.0,
              grip_tick: int | None = None, vehicle: Vehicle | None = None,
              forward: tuple[str, ...] = ()) -> FlightResult:
    """Fly ``mission``; ``arm_bus`` (a set-up ``uamctl.dynamixel.arm_bus.ArmBus``) runs the arm
    of ``vehicle`` (required with it). ``forward``: ground-station endpoints (``udpout://``,
    ``udpin://``) that get the autopilot link routed both ways and the laws' live telemetry at
    ``link.law_telemetry_hz``."""
    if arm_bus is not None and vehicle is None:
        raise ValueError("fly: an arm bus needs the vehicle (the arm's geometry)")
    loop = asyncio.get_running_loop()
    t_start = loop.time()
    core = FlightCore(config, mission, controller, loop.time(), signing=signing_from(config), sink=sink,
                      say=say, unix_time_s=time.time(), stow_joints_rad=stow_joints_rad,
                      payload_mass_kg=payload_mass_kg, vehicle=vehicle)
    if on_core is not None:
        on_core(core)
    done = asyncio.Event()
    sink_ = core.sink
    tlog_tap = TlogTap(lambda d, frame, now: sink_.frame(FRAME_DIRECTIONS[d], now, frame))
    gcs = await _open_forward(config, forward, lambda frames: transport.write_frames(frames)) if forward else None
    tap: FrameTap = tlog_tap
    if gcs is not None:
        def tap(direction: str, frame: bytes, now_s: float) -> None:
            tlog_tap(direction, frame, now_s)
            gcs.links.tap(direction, frame, now_s)
    # the transport drives the core itself (receive_data / handle_timer), as the lockstep tests do
    transport = await open_link(core, config.link.connect, tap=tap)
    if gcs is not None:
        say_ = say or (lambda _m: None)
        say_(f"forwarding the autopilot link to {', '.join(forward)} (law telemetry at "
             f"{config.link.law_telemetry_hz:g} Hz)")
        gcs.links.on_gcs_frame = lambda frame: core.gcs_frame(frame, loop.time())
    arm_runner = None
    arm_task = None
    if arm_bus is not None and vehicle is not None:
        arm_runner = ArmRunner(arm_bus, config.arm, core.arm_target, vehicle, say, grip_tick=grip_tick,
                               event=core.sink.event, record=core.recorder.arm if core.recorder is not None else None)
        arm_task = asyncio.create_task(arm_runner.run())

    def tick(now_s: float, _k: int) -> None:
        core.tick(now_s, arm_runner.sample if arm_runner is not None else None)
        transport.service()
        if gcs is not None and gcs.telemetry is not None:
            gcs.send_laws(now_s, core.controller.law_status(), cl)
        if core.manager.terminal:
            done.set()

    # garbage collection between ticks; everything alive now (the whole flight stack) frozen
    cl = FixedRateLoop(config.control.rate_hz, tick, loop, collector=IdleCollector(),
                       on_cycle=core.recorder.loop if core.recorder is not None else None)
    installed = []
    if handle_signals:
        for sig in (signal.SIGINT, signal.SIGTERM):
            try:
                loop.add_signal_handler(sig, core.request_stop)
                installed.append(sig)
            except (NotImplementedError, RuntimeError):
                pass
    restore_sched = _realtime(config.control.realtime_priority, say)
    cl.start()
    try:
        await done.wait()
    finally:
        cl.stop()
        if restore_sched is not None:
            restore_sched()
        if arm_runner is not None and arm_task is not None:
            arm_runner.stop()
            await arm_task
        for sig in installed:
            loop.remove_signal_handler(sig)
        transport.close()
        if gcs is not None:
            gcs.links.close()
    tr = core.tracking
    metrics = tracking_metrics(tr.t[:tr.n], tr.ref[:tr.n], tr.est[:tr.n], settle_s)
    st = core.client.codec.stats
    streams = core.client.streams.streams.values()
    elapsed_s = max(loop.time() - t_start, 1e-9)
    link = LinkStats(
        bytes_in=st.bytes_in, messages_in=st.messages_in, bad_frames=st.bad_frames, messages_out=st.messages_out,
        setpoints_sent=core.client.setpoints_sent, setpoint_errors=core.setpoint_errors,
        timesync_offset_s=core.client.timesync.offset_s, timesync_rtt_s=core.client.timesync.rtt_s,
        stream_late_events=sum(s.late_events for s in streams), loop_errors=cl.errors,
        stream_rate_hz=tuple((s.name, s.count / elapsed_s if s.count else 0.0) for s in streams),
        gates=core.fusion.gate_counters, rx=core.client.link_stats(),
        tlog_unrecorded_frames=tlog_tap.stats.unrecorded_frames, tlog_unrecorded_bytes=tlog_tap.stats.unrecorded_bytes)
    arm = None
    if arm_runner is not None and arm_bus is not None:
        a = arm_runner.stats
        arm = ArmResult(arm_runner.fault or "", a.cycles, a.timeouts, a.deadline_misses, a.gripper_commands,
                        a.gripper_errors, arm_bus.watchdog_rearms + a.watchdog_rearms)
    m = core.manager
    return FlightResult(m.success, m.state.value, m.failure or (cl.last_error if cl.errors else ""),
                        tuple(core.events_seen), cl.timing(), metrics, link,
                        loop.time() - t_start if math.isfinite(t_start) else 0.0, arm)
