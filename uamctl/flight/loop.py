"""A fixed-rate control loop on asyncio with absolute deadlines and honest timing statistics.

Tick ``k`` is due at ``t0 + k·period``; the loop schedules each tick with ``loop.call_at`` at its
absolute deadline, so errors never accumulate (no drift). If a tick starts after the next one
was already due (an overrun), the missed ticks are skipped, counted as deadline misses, and the
grid is kept. Measured per tick: start jitter (start − deadline), compute time (end − start).
The tick function must not block: I/O goes through non-blocking transports, logging through a
bounded queue.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


class _Ring:
    def __init__(self, n: int) -> None:
        self.buf = np.zeros(n)
        self.n = 0

    def add(self, v: float) -> None:
        self.buf[self.n % len(self.buf)] = v
        self.n += 1

    def values(self) -> np.ndarray:
        return self.buf[: min(self.n, len(self.buf))]

    def pct(self, q: float) -> float:
        v = self.values()
        return float(np.percentile(v, q)) if len(v) else math.nan


@dataclass(frozen=True, slots=True)
class LoopTiming:
    rate_hz: float
    ticks: int
    deadline_misses: int
    jitter_p50_s: float
    jitter_p99_s: float
    jitter_max_s: float
    period_p99_dev_s: float
    compute_p50_s: float
    compute_p99_s: float
    compute_max_s: float
    run_time_s: float

    @property
    def misses_per_minute(self) -> float:
        return self.deadline_misses / (self.run_time_s / 60.0) if self.run_time_s > 0 else 0.0


class FixedRateLoop:
    def __init__(self, rate_hz: float, tick: Callable[[float, int], None],
                 loop: asyncio.AbstractEventLoop | None = None, history: int = 200_000) -> None:
        if not 1.0 <= rate_hz <= 2000.0:
            raise ValueError(f"loop rate {rate_hz} Hz out of range")
        self.rate_hz = rate_hz
        self.period_s = 1.0 / rate_hz
        self._tick = tick
        self._loop = loop or asyncio.get_running_loop()
        self._handle: asyncio.TimerHandle | None = None
        self._t0 = math.nan
        self._k = 0
        self._last_start = math.nan
        self._first_s = math.nan
        self.ticks = 0
        self.deadline_misses = 0
        self.jitter = _Ring(history)
        self.compute = _Ring(history)
        self.period_dev = _Ring(history)
        self.running = False
        self.errors = 0
        self.last_error = ""

    def start(self) -> None:
        self._t0 = self._loop.time() + self.period_s
        self._first_s = math.nan
        self._k = 0
        self.running = True
        self._handle = self._loop.call_at(self._t0, self._run)

    def stop(self) -> None:
        self.running = False
        if self._handle is not None:
            self._handle.cancel()
            self._handle = None

    def _run(self) -> None:
        if not self.running:
            return
        deadline = self._t0 + self._k * self.period_s
        start = self._loop.time()
        c0 = time.perf_counter()
        try:
            self._tick(start, self._k)
        except Exception as exc:  # a bug in a tick must not stop the loop that keeps us safe
            self.errors += 1
            self.last_error = f"{type(exc).__name__}: {exc}"
        c1 = time.perf_counter()
        self.ticks += 1
        self.jitter.add(start - deadline)
        self.compute.add(c1 - c0)
        if not math.isnan(self._last_start):
            self.period_dev.add(abs(start - self._last_start - self.period_s))
        self._last_start = start
        if math.isnan(self._first_s):
            self._first_s = start
        # next deadline strictly in the future, on the grid
        now = self._loop.time()
        k_next = self._k + 1
        due = self._t0 + k_next * self.period_s
        if due <= now:
            skip = int((now - due) / self.period_s) + 1
            self.deadline_misses += skip
            k_next += skip
        self._k = k_next
        if self.running:
            self._handle = self._loop.call_at(self._t0 + self._k * self.period_s, self._run)

    def timing(self) -> LoopTiming:
        j = self.jitter.values()
        return LoopTiming(
            self.rate_hz, self.ticks, self.deadline_misses, self.jitter.pct(50), self.jitter.pct(99),
            float(j.max()) if len(j) else math.nan, self.period_dev.pct(99), self.compute.pct(50),
            self.compute.pct(99), float(self.compute.values().max()) if self.ticks else math.nan,
            self._last_start - self._first_s if self.ticks > 1 else 0.0)
