"""Serve a :class:`~sitl.servo.bus.ServoBus` on a pseudo-terminal, like a USB-TTL adapter.

The slave end (``host.path``, or a stable symlink ``link_path`` to it) is what a master opens:
our asyncio transport, the official ``dynamixel_sdk`` ``PortHandler``, or ``uamctl arm``. The host
reads the master side, timestamps the bytes with its clock, lets the bus answer and writes each
reply when the bus says it has fully left the servo (Return Delay Time + air time at the bus
baud); ``honor_timing=False`` writes at once (use it when the bus clock is a lockstep simulation
clock that may stall while a wall-clock client waits). A PTY carries no bits, so the timing is
emulated — but it does carry the master's terminal settings: with ``check_baud`` the host reads
the baud the master configured and servos set to another baud do not hear it, as on a wire.

Two ways to run it — a daemon thread (``start()``/``stop()``, or ``with host:``), or inside an
asyncio loop (``await host.serve()``, cancelled to stop). Access to the bus is under ``lock``
so a physics thread can call ``host.voltages(...)`` concurrently. The host keeps its own slave fd
open so that a master closing the port never turns the PTY master into an EIO busy loop.
"""

from __future__ import annotations

import asyncio
import contextlib
import heapq
import os
import select
import termios
import threading
import time
import tty
from collections.abc import Callable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .bus import ServoBus, TimedReply

_SPEEDS = {
    getattr(termios, f"B{b}"): b
    for b in (9600, 19200, 38400, 57600, 115200, 230400, 460800, 500000, 576000, 921600, 1000000,
              1152000, 1500000, 2000000, 2500000, 3000000, 3500000, 4000000)
    if hasattr(termios, f"B{b}")
}


class PtyServoHost:
    def __init__(
        self,
        bus: ServoBus,
        *,
        clock: Callable[[], float] = time.monotonic,
        link_path: str | Path | None = None,
        honor_timing: bool = True,
        check_baud: bool = True,
    ) -> None:
        self.bus = bus
        self.clock = clock
        self.honor_timing = honor_timing
        self.check_baud = check_baud
        self.lock = threading.Lock()
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        os.set_blocking(self._master, False)
        self.slave_path = os.ttyname(self._slave)
        self.link_path = Path(link_path) if link_path is not None else None
        if self.link_path is not None:
            if self.link_path.is_symlink():
                self.link_path.unlink()
            elif self.link_path.exists():
                raise FileExistsError(f"{self.link_path}: exists and is not a symlink; not replacing it")
            self.link_path.symlink_to(self.slave_path)
        self._pending: list[tuple[float, int, bytes]] = []
        self._seq = 0
        self._thread: threading.Thread | None = None
        self._wake_r, self._wake_w = os.pipe()
        self._stop = threading.Event()
        self.bytes_in = 0
        self.bytes_out = 0
        self._closed = False

    @property
    def path(self) -> str:
        """The path a master should open."""
        return str(self.link_path) if self.link_path is not None else self.slave_path

    def line_baud(self) -> int | None:
        """The baud rate the master set on the PTY (pyserial's termios settings), if standard."""
        try:
            return _SPEEDS.get(termios.tcgetattr(self._master)[5])
        except termios.error:
            return None

    # --------------------------------------------------------------- physics side (thread-safe)
    def voltages(self, joint_pos_rad: ArrayLike, joint_vel_rad_s: ArrayLike, now_s: float) -> np.ndarray:
        with self.lock:
            return self.bus.voltages(joint_pos_rad, joint_vel_rad_s, now_s)

    def voltages_list(self, joint_pos_rad: list[float], joint_vel_rad_s: list[float], now_s: float) -> list[float]:
        with self.lock:
            return self.bus.voltages_list(joint_pos_rad, joint_vel_rad_s, now_s)

    # --------------------------------------------------------------- byte pump
    def _read_master(self) -> None:
        try:
            data = os.read(self._master, 65536)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            return
        if not data:
            return
        self.bytes_in += len(data)
        now = self.clock()
        line_baud = self.line_baud() if self.check_baud else None
        with self.lock:
            replies: list[TimedReply] = self.bus.handle_bytes(data, now, line_baud=line_baud)
        for r in replies:
            self._seq += 1
            heapq.heappush(self._pending, (r.at_s if self.honor_timing else now, self._seq, r.data))

    def _flush_due(self) -> float | None:
        """Write replies that are due; seconds until the next one (None if none pending)."""
        while self._pending:
            at, _, data = self._pending[0]
            wait = at - self.clock()
            if wait > 0:
                return wait
            heapq.heappop(self._pending)
            try:
                os.write(self._master, data)
                self.bytes_out += len(data)
            except OSError:
                pass  # nobody has the port open: the reply is lost, as on a real bus
        return None

    BENCH_TICK_S = 0.02
    """With a bench plant, integrate it at least this often, so that a packet after a long
    silence does not wait for seconds of catch-up integration (50 wake-ups/s, not a busy loop)."""

    def _tick_bench(self) -> None:
        if self.bus.bench is not None:
            with self.lock:
                self.bus.advance_bench(self.clock())

    def _run(self) -> None:
        idle = self.BENCH_TICK_S if self.bus.bench is not None else 0.5
        while not self._stop.is_set():
            wait = self._flush_due()
            timeout = idle if wait is None else min(wait, idle)
            readable, _, _ = select.select([self._master, self._wake_r], [], [], timeout)
            if self._wake_r in readable:
                os.read(self._wake_r, 64)
            if self._master in readable:
                self._read_master()
            else:
                self._tick_bench()

    def start(self) -> PtyServoHost:
        if self._thread is None:
            self._thread = threading.Thread(target=self._run, name="servo-pty", daemon=True)
            self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            os.write(self._wake_w, b"x")
            self._thread.join(timeout=2.0)
            self._thread = None
        self.close()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for fd in (self._master, self._slave, self._wake_r, self._wake_w):
            with contextlib.suppress(OSError):
                os.close(fd)
        if self.link_path is not None and self.link_path.is_symlink():
            with contextlib.suppress(OSError):
                self.link_path.unlink()

    def __enter__(self) -> PtyServoHost:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    async def serve(self) -> None:
        """Serve from the running asyncio loop until cancelled (then the PTY is closed)."""
        loop = asyncio.get_running_loop()
        timer: asyncio.TimerHandle | None = None

        def rearm() -> None:
            nonlocal timer
            if timer is not None:
                timer.cancel()
                timer = None
            wait = self._flush_due()
            if wait is not None:
                timer = loop.call_later(wait, rearm)

        def on_readable() -> None:
            self._read_master()
            rearm()

        async def bench_ticks() -> None:
            while True:
                await asyncio.sleep(self.BENCH_TICK_S)
                self._tick_bench()

        loop.add_reader(self._master, on_readable)
        ticker = asyncio.create_task(bench_ticks()) if self.bus.bench is not None else None
        try:
            await asyncio.Event().wait()
        finally:
            loop.remove_reader(self._master)
            if ticker is not None:
                ticker.cancel()
            if timer is not None:
                timer.cancel()
            self.close()


def main(argv: list[str] | None = None) -> int:
    """``python -m sitl.servo.pty_host``: emulated arm servos on a PTY, for bench tools and tests
    that want the servos in another process (e.g. the busy-polling SDK in the same process would
    starve the emulator thread of the GIL). Prints the path, serves until SIGINT/SIGTERM."""
    import argparse
    import signal

    from uamctl.model.vehicle import load_vehicle

    ap = argparse.ArgumentParser(prog="python -m sitl.servo.pty_host", description=main.__doc__)
    ap.add_argument("--link", metavar="PATH", help="stable symlink to the PTY slave")
    ap.add_argument("--vehicle", metavar="FILE", help="vehicle TOML (default: the built-in vehicle)")
    ap.add_argument("--baud", type=int, default=None, help="servo baud (default: the vehicle's servo.baud)")
    ap.add_argument("--return-delay-tick", type=int, default=None, help="Return Delay Time register (x2 us)")
    args = ap.parse_args(argv)
    bus = ServoBus(load_vehicle(args.vehicle), bench=True, baud=args.baud, return_delay_tick=args.return_delay_tick)
    host = PtyServoHost(bus, link_path=args.link)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    host.start()
    print(host.path, flush=True)
    try:
        stop.wait()
    finally:
        host.stop()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
