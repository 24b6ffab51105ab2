"""Recording cost per 250 Hz control cycle: the flight recorder with everything on vs recording off.

Prints one JSON object per line: {"case", "metric", "value", "unit"}.

The real flight core (``uamctl.flight.core.FlightCore``, GFTSMC + IOHTC) flies a hover against
the lockstep SITL (``sitl.lockstep``: its real telemetry streams over encoded MAVLink) and each
control cycle's companion work is timed as ``benchmarks/companion_loop.py`` times it (this
cycle's telemetry decoded, the tick, the setpoint encoded; the SITL's own time not counted).

* ``off``: the core with no recorder (``NullSink``: no cycle record is even built);
* ``on``: the core recording into a :class:`~uamctl.flight.flight_log.FlightRecorder` writing a
  real file in a temporary directory: every cycle record (estimate, reference, both laws'
  status, the setpoint sent), PX4's telemetry as it arrives, PX4's state on change, the link
  statistics once a second, the loop-timing hook every cycle (called as ``FixedRateLoop`` calls
  it) and an arm record every fifth cycle (the 50 Hz arm runner's), the PX4-named topics beside
  uamctl's. Its writer thread packs and writes meanwhile (its GIL time shows up in the
  cycles it overlaps).

The two run in alternating rounds (off, on, off, on, ...) so machine load hits both alike;
p50/p99 of the mission-phase cycles over all rounds of each, the added cost, records written and
dropped, bytes per second of flight. The project's goal: ≤ 30 µs added at p50.
"""

from __future__ import annotations

import argparse
import math
import os
import tempfile
import time
from dataclasses import replace

import numpy as np
from _common import emit

from uamctl.flight.types import FRAME_DIRECTIONS
from uamctl.logs.tlog_tap import TlogTap


def _timed(name: str):  # type: ignore[no-untyped-def]
    def call(self, *args):  # type: ignore[no-untyped-def]
        c0, u0 = time.perf_counter(), time.thread_time()
        getattr(self.rec, name)(*args)
        self.wall_s += time.perf_counter() - c0
        self.cpu_s += time.thread_time() - u0
        if self.calls is not None:
            self.calls.append((name, args))
    return call


def replay_cost(calls: list, out_dir: str, repeats: int = 5) -> tuple[float, float]:
    """The recorder calls of a flight replayed back to back into fresh recorders (same records,
    same order, a real file): thread-CPU µs per control cycle, (min, median) over ``repeats``.
    Less sensitive to machine load than the in-flight per-cycle times (no other work between
    the calls, and the minimum over repeats drops the runs the scheduler interrupted)."""
    from uamctl.flight.flight_log import FlightRecorder

    cycles = sum(1 for name, _ in calls if name == "cycle")
    costs = []
    for k in range(repeats):
        rec = FlightRecorder(os.path.join(out_dir, f"replay_{k}.ulg"), os.path.join(out_dir, f"replay_{k}.tlog"),
                             0.0).start()
        bound = [(getattr(rec, name), args) for name, args in calls]
        u0 = time.thread_time()
        for f, args in bound:
            f(*args)
        costs.append((time.thread_time() - u0) / cycles * 1e6)
        rec.close()
    return min(costs), float(np.median(costs))


class _TimedRecorder:
    """The FlightRecorder behind a stopwatch: the thread-CPU and wall time the control thread
    spends inside the recorder's calls (what recording costs it directly, without the cycle
    record and the laws' status the core builds only when something records)."""

    def __init__(self, rec, capture: bool = False) -> None:  # type: ignore[no-untyped-def]
        self.rec = rec
        self.cpu_s = 0.0
        self.wall_s = 0.0
        # every call, for replay_cost (only in a flight of its own: the kept records would make
        # the garbage collector's passes, and so the timed cycles, longer)
        self.calls: list[tuple[str, tuple]] | None = [] if capture else None

    cycle, event, frame = _timed("cycle"), _timed("event"), _timed("frame")
    telemetry, vehicle, link, loop, arm = _timed("telemetry"), _timed("vehicle"), _timed("link"), _timed("loop"), _timed("arm")


class _TimedCore:
    def __init__(self, core, recorder=None) -> None:  # type: ignore[no-untyped-def]
        self.core = core
        self.recorder = recorder
        self.cycle_s = 0.0
        self.cpu_s = 0.0
        self.k = 0
        self._now_s = 0.0
        self.tap = (TlogTap(lambda d, frame, now: recorder.frame(FRAME_DIRECTIONS[d], now, frame))
                    if recorder is not None else None)

    def receive_data(self, data: bytes, now_s: float) -> None:
        self._now_s = now_s
        c0, u0 = time.perf_counter(), time.thread_time()
        self.core.receive_data(data, now_s)
        if self.tap is not None:   # the .tlog tap, as the runner's transport feeds it: the accepted frames
            for t, frame in self.core.accepted_frames():
                self.tap("rx", frame, t)
        self.cycle_s += time.perf_counter() - c0
        self.cpu_s += time.thread_time() - u0

    def tick(self, now_s: float) -> None:
        self._now_s = now_s
        c0, u0 = time.perf_counter(), time.thread_time()
        self.core.tick(now_s)
        rec = self.recorder
        if rec is not None:
            c1 = time.perf_counter()
            rec.loop(now_s, 0.004, c1 - c0, 1e-5, 0, self.k)
            if self.k % 5 == 0:
                rec.arm(self._arm_record(now_s))
        self.k += 1
        self.cycle_s += time.perf_counter() - c0
        self.cpu_s += time.thread_time() - u0

    def _arm_record(self, now_s: float):  # type: ignore[no-untyped-def]
        from uamctl.flight.types import ArmRecord

        q = (0.1 * math.sin(now_s), 1.2, -0.8)
        return ArmRecord(now_s, q, (0.0, 0.1, 0.0), q, 0.4, True, 0.15, (0.02, 0.0, 0.12), False, (1, 2, 3, 4),
                         (), (), (5.0, 12.0, 8.0, 2.0), (36.0, 37.0, 36.0, 35.0), 11.9, self.k // 5, 0, 0)

    def data_to_send(self) -> list[bytes]:
        c0, u0 = time.perf_counter(), time.thread_time()
        out = self.core.data_to_send()
        if self.tap is not None:
            for frame in out:
                self.tap("tx", frame, self._now_s)
        self.cycle_s += time.perf_counter() - c0
        self.cpu_s += time.thread_time() - u0
        return out

    def next_deadline(self) -> float:
        return self.core.next_deadline()

    def handle_timer(self, now_s: float) -> None:
        self._now_s = now_s
        self.core.handle_timer(now_s)


def fly(record: bool, seconds: float, out_dir: str, seed: int, capture: bool = False) -> tuple[np.ndarray, np.ndarray, dict]:
    """One lockstep hover: per mission cycle, wall and thread-CPU µs; ``info`` has the recorder's
    own per-cycle times (``rec_wall``/``rec_cpu``, µs) and counts when recording."""
    from sitl.lockstep import Lockstep
    from uamctl.app_config import FlightConfig
    from uamctl.flight.control import LawController
    from uamctl.flight.core import FlightCore
    from uamctl.flight.flight_log import FlightRecorder
    from uamctl.flight.manager import State
    from uamctl.flight.missions import hover
    from uamctl.model.vehicle import load_vehicle

    cfg = FlightConfig()
    cfg = replace(cfg, control=replace(cfg.control, mode="laws"))
    rec = timed_rec = None
    path = os.path.join(out_dir, f"bench_{seed}.ulg")
    if record:
        rec = FlightRecorder(path, os.path.join(out_dir, f"bench_{seed}.tlog"), 0.0, config=cfg).start()
        timed_rec = _TimedRecorder(rec, capture)
    core = FlightCore(cfg, hover(2.0, seconds), LawController("gftsmc", "iohtc", load_vehicle()), 0.0,
                      sink=timed_rec, unix_time_s=0.0)
    timed = _TimedCore(core, timed_rec)
    samples: list[float] = []
    cpu: list[float] = []
    rec_wall: list[float] = []
    rec_cpu: list[float] = []

    def sample(t: float) -> None:
        if core.manager.state is State.MISSION:
            samples.append(timed.cycle_s)
            cpu.append(timed.cpu_s)
            if timed_rec is not None:
                rec_wall.append(timed_rec.wall_s)
                rec_cpu.append(timed_rec.cpu_s)
        timed.cycle_s = timed.cpu_s = 0.0
        if timed_rec is not None:
            timed_rec.wall_s = timed_rec.cpu_s = 0.0

    with Lockstep(seed=seed) as ls:
        t_end = ls.run(timed, 60.0 + seconds, done=lambda: core.manager.terminal, hook=sample)
    info: dict = {"flight_s": t_end}
    if rec is not None:
        writers = [r._thread for r in (rec.ulog, rec.tlog) if r is not None]
        writer_cpu_s = sum(time.clock_gettime(time.pthread_getcpuclockid(th.ident)) for th in writers)
        st = rec.close(result="benchmark")
        info.update(calls=timed_rec.calls, rec_wall=np.array(rec_wall) * 1e6, rec_cpu=np.array(rec_cpu) * 1e6,
                    writer_cpu_per_cycle_us=writer_cpu_s / max(1, timed.k) * 1e6,
                    summary=rec.summary(), written=st.written, dropped=st.dropped, rejected=st.rejected, bytes=os.path.getsize(path),
                    max_buffered=st.max_buffered_bytes, buffer=st.buffer_bytes)
    if not samples:
        raise RuntimeError(f"the flight never reached its mission ({core.manager.failure})")
    return np.array(samples) * 1e6, np.array(cpu) * 1e6, info


class _Discard:
    """A recorder that takes every call and keeps nothing: what the core and the harness spend
    because something records (cycle records, the laws' status, state views, the tap), without
    the recorder's own work."""

    def cycle(self, record) -> None: ...  # type: ignore[no-untyped-def]
    def event(self, now_s, text) -> None: ...  # type: ignore[no-untyped-def]
    def frame(self, direction, now_s, frame) -> None: ...  # type: ignore[no-untyped-def]
    def telemetry(self, sample) -> None: ...  # type: ignore[no-untyped-def]
    def vehicle(self, view) -> None: ...  # type: ignore[no-untyped-def]
    def link(self, snapshot) -> None: ...  # type: ignore[no-untyped-def]
    def loop(self, *args) -> None: ...  # type: ignore[no-untyped-def]
    def arm(self, record) -> None: ...  # type: ignore[no-untyped-def]


def replay_on_off(out_dir: str, repeats: int) -> dict[str, tuple[float, float]]:
    """The recorded hover of ``tests/flight/cycle_replay.py`` (the SITL's frames, open loop, no
    SITL in the process) replayed into a fresh flight core with no recorder, a do-nothing one and
    the real one, in alternating repeats: thread-CPU µs per mission cycle of everything the
    control thread does (decode, laws, encode, and recording as the runner wires it: the loop
    timing hook, an arm record every fifth cycle, the .tlog through TlogTap), (min, median)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "flight"))
    from cycle_replay import load, make_core, step

    from uamctl.flight.flight_log import FlightRecorder
    from uamctl.flight.manager import State

    inputs, _ = load()
    cycles = inputs.cycles()
    costs: dict[str, list[float]] = {"off": [], "discard": [], "on": []}
    for k in range(repeats):
        for case in costs:
            rec = None
            if case == "on":
                rec = FlightRecorder(os.path.join(out_dir, f"r{k}.ulg"), os.path.join(out_dir, f"r{k}.tlog"), 0.0).start()
            sink = rec if case == "on" else _Discard() if case == "discard" else None
            core = make_core("laws", sink)
            timed = _TimedCore(core, sink)
            cpu = 0.0
            n = 0
            for t, frames in cycles:
                u0 = time.thread_time()
                step(timed, frames, t, core)
                du = time.thread_time() - u0
                if core.manager.state is State.MISSION:
                    cpu += du
                    n += 1
            if rec is not None:
                rec.close()
            costs[case].append(cpu / max(n, 1) * 1e6)
    return {case: (min(v), float(np.median(v))) for case, v in costs.items()}


def _replay_child(case: str, flags: str, n_max: int) -> None:
    """Under callgrind (``--instructions``): replay the recorded hover with ``case``'s recorder,
    instrumentation on for ``n_max`` mission cycles only (the parent switches it)."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "flight"))
    from cycle_replay import load, make_core, step

    from uamctl.flight.flight_log import FlightRecorder
    from uamctl.flight.manager import State

    def wait(name: str) -> None:
        print(name, flush=True)
        while not os.path.exists(os.path.join(flags, name)):
            time.sleep(0.01)

    inputs, _ = load()
    rec = FlightRecorder(os.path.join(flags, "r.ulg"), os.path.join(flags, "r.tlog"), 0.0).start() if case == "on" else None
    sink = rec if case == "on" else _Discard() if case == "discard" else None
    core = make_core("laws", sink)
    timed = _TimedCore(core, sink)
    n, on = 0, False
    for t, frames in inputs.cycles():
        if not on and core.manager.state is State.MISSION:
            wait("on")
            on = True
        step(timed, frames, t, core)
        if on:
            n += 1
            if n >= n_max or core.manager.state is not State.MISSION:
                break
    wait("off")
    print("cycles", n, flush=True)
    if rec is not None:
        rec.close()


def instructions(case: str, n_cycles: int) -> float:
    """Machine instructions per mission cycle of the replay with ``case``'s recorder, counted by
    valgrind's callgrind (every thread: the writer's too): deterministic, so comparable under any
    load, unlike the timed figures."""
    import subprocess
    import sys

    with tempfile.TemporaryDirectory(prefix="uamctl-rec-cg-") as d:
        out = os.path.join(d, "callgrind.out")
        proc = subprocess.Popen(
            ["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}", sys.executable,
             __file__, "--child", case, "--flags", d, "--cycles", str(n_cycles)],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=dict(os.environ, PYTHONHASHSEED="0"))
        assert proc.stdout is not None
        cycles = 0
        for line in proc.stdout:
            word = line.split()
            if word and word[0] in ("on", "off"):
                subprocess.run(["callgrind_control", "-i", word[0], str(proc.pid)], check=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                open(os.path.join(d, word[0]), "w").close()
            elif word and word[0] == "cycles":
                cycles = int(word[1])
        if proc.wait() != 0 or cycles == 0:
            raise RuntimeError(f"{case}: the replay under callgrind failed (exit {proc.returncode})")
        with open(out) as fh:
            totals = next(line for line in fh if line.startswith("totals:"))
        return int(totals.split()[1]) / cycles


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="mission (hover) seconds per flight")
    ap.add_argument("--rounds", type=int, default=2, help="alternating off/on rounds")
    ap.add_argument("--replay-repeats", type=int, default=5, help="repeats of the recorded-hover replay (0: skip it)")
    ap.add_argument("--instructions", type=int, default=0, metavar="CYCLES",
                    help="only count the instructions of CYCLES mission cycles of the recorded-hover replay, "
                         "recording off / do-nothing recorder / on, under valgrind's callgrind (~1 min each)")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--flags", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--cycles", type=int, default=0, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        _replay_child(args.child, args.flags, args.cycles)
        return
    if args.instructions:
        per = {case: instructions(case, args.instructions) for case in ("off", "discard", "on")}
        for case, n in per.items():
            emit(f"replay_{case}", "instructions_per_cycle", n, "instructions", digits=0)
        emit("replay_on", "instructions_added_per_cycle", per["on"] - per["off"], "instructions", digits=0)
        emit("replay_on", "instructions_of_the_recorder_per_cycle", per["on"] - per["discard"], "instructions",
             digits=0)
        emit("machine", "load_average_1min", os.getloadavg()[0], "")
        return
    wall: dict[bool, list[np.ndarray]] = {False: [], True: []}
    cpu: dict[bool, list[np.ndarray]] = {False: [], True: []}
    infos = []
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as d:
        for r in range(args.rounds):
            for record in (False, True):
                w, c, info = fly(record, args.seconds, d, seed=r)
                wall[record].append(w)
                cpu[record].append(c)
                if record:
                    infos.append(info)
        lo, med = replay_cost(fly(True, args.seconds, d, seed=0, capture=True)[2]["calls"], d)
        on_off = replay_on_off(d, args.replay_repeats) if args.replay_repeats > 0 else {}
    for what, data in (("wall", wall), ("cpu", cpu)):
        a, b = np.concatenate(data[False]), np.concatenate(data[True])
        for case, x in (("recording_off", a), ("recording_on", b)):
            emit(case, f"{what}_p50", np.percentile(x, 50), "us")
            emit(case, f"{what}_p99", np.percentile(x, 99), "us")
        emit("recording_on", f"{what}_added_p50", np.percentile(b, 50) - np.percentile(a, 50), "us")
        emit("recording_on", f"{what}_added_p99", np.percentile(b, 99) - np.percentile(a, 99), "us")
    for what in ("wall", "cpu"):   # the recorder's own calls, timed inside the same cycles
        x = np.concatenate([i[f"rec_{what}"] for i in infos])
        emit("recorder_calls", f"{what}_p50", np.percentile(x, 50), "us")
        emit("recorder_calls", f"{what}_p99", np.percentile(x, 99), "us")
    emit("recorder_replay", "cpu_min", lo, "us", per="cycle")
    emit("recorder_replay", "cpu_median", med, "us", per="cycle")
    for case, (lo_c, med_c) in on_off.items():   # the recorded hover replayed: off, do-nothing recorder, on
        emit(f"replay_{case}", "cpu_min", lo_c, "us", per="mission cycle")
        emit(f"replay_{case}", "cpu_median", med_c, "us", per="mission cycle")
    if on_off:
        emit("replay_on", "cpu_added_min", on_off["on"][0] - on_off["off"][0], "us", per="mission cycle")
        emit("replay_on", "cpu_added_median", on_off["on"][1] - on_off["off"][1], "us", per="mission cycle")
    emit("writer_thread", "cpu_per_cycle", float(np.mean([i["writer_cpu_per_cycle_us"] for i in infos])), "us")
    emit("recording_on", "cycles", sum(x.size for x in wall[True]), "cycles")
    emit("recording_on", "records_dropped", sum(i["dropped"] for i in infos), "records")
    emit("recording_on", "records_rejected", sum(i["rejected"] for i in infos), "records")
    emit("recording_on", "records_written_per_s", sum(i["written"] for i in infos) / sum(i["flight_s"] for i in infos),
         "records/s")
    emit("recording_on", "ulog_bytes_per_s", sum(i["bytes"] for i in infos) / sum(i["flight_s"] for i in infos), "B/s")
    emit("recording_on", "max_buffered_bytes", max(i["max_buffered"] for i in infos), "B", buffer_bytes=infos[0]["buffer"])
    emit("machine", "load_average_1min", (load0 + os.getloadavg()[0]) / 2, "")


if __name__ == "__main__":
    main()
