"""What the simulator needs from a link: packets in, packets out, a deadline, all in SITL time.

A link owns its OS handle (socket, pty) and is polled, never blocks. The fault model and the
delay queues live here so that every transport gets the same latency/loss/cut behaviour.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

from sitl.links.faults import LinkFaults


@dataclass(slots=True)
class LinkStats:
    packets_in: int = 0
    packets_out: int = 0
    bytes_in: int = 0
    bytes_out: int = 0
    dropped_in: int = 0
    dropped_out: int = 0
    overflow_out: int = 0      # frames dropped because the UART's buffer was full
    os_errors: int = 0
    last_error: str = ""


class DelayQueue:
    """Packets waiting for their delivery time (a heap; FIFO among equal times)."""

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, bytes]] = []
        self._seq = itertools.count()

    def push(self, due_s: float, data: bytes) -> None:
        heapq.heappush(self._heap, (due_s, next(self._seq), data))

    def pop_due(self, now_s: float) -> list[bytes]:
        out = []
        h = self._heap
        while h and h[0][0] <= now_s:
            out.append(heapq.heappop(h)[2])
        return out

    def next_due(self) -> float:
        return self._heap[0][0] if self._heap else math.inf

    def __len__(self) -> int:
        return len(self._heap)


class Link:
    """Base of the transports: fault model on both directions, stats, the polling contract."""

    #: Link budget PX4 would compute (``MAV_x_RATE = 0`` -> baud/20), None for UDP.
    budget_b_s: float | None = None
    keep_order = False
    #: SITL time now by the wall clock, while paced to it (None in lockstep: no wall clock)
    wall_clock_s: Callable[[], float] | None = None

    def __init__(self, name: str, faults_in: LinkFaults | None = None, faults_out: LinkFaults | None = None) -> None:
        self.name = name
        self.faults_in = faults_in or LinkFaults()
        self.faults_out = faults_out or LinkFaults()
        self.stats = LinkStats()
        self._in_q = DelayQueue()
        self._out_q = DelayQueue()

    # --- to implement -------------------------------------------------------------------------
    def _read_os(self, now_s: float) -> list[bytes]:
        raise NotImplementedError

    def _write_os(self, data: bytes, now_s: float) -> None:
        raise NotImplementedError

    def close(self) -> None:
        raise NotImplementedError

    def describe(self) -> str:
        return self.name

    # --- polling contract ---------------------------------------------------------------------
    def receive(self, now_s: float) -> list[bytes]:
        """Packets that have arrived by ``now_s`` (after faults).

        In real time (:meth:`sitl.simulator.Simulator.run_realtime` sets :attr:`wall_clock_s`),
        the SITL services its links at the ticks it simulates, which run late when it catches up
        behind the wall clock: what the OS hands over then arrived at the wall clock's SITL time,
        not at the tick being simulated, and is delivered no earlier (else PX4's receipt stamps,
        and the TIMESYNC answers, would be earlier than the companion sent: negative latencies)."""
        t_in = now_s
        if self.wall_clock_s is not None:
            t_in = max(now_s, self.wall_clock_s())
        for data in self._read_os(t_in):
            self.stats.packets_in += 1
            self.stats.bytes_in += len(data)
            if not self.faults_in.active:
                self._in_q.push(self._arrival_s(t_in, data), data)
                continue
            due = self.faults_in.delivery_time(t_in, self.keep_order)
            if due is None:
                self.stats.dropped_in += 1
                continue
            self._in_q.push(max(due, self._arrival_s(t_in, data)), data)
        return self._in_q.pop_due(now_s)

    def send(self, packets: list[bytes], now_s: float) -> None:
        for data in packets:
            if self.faults_out.active:
                due = self.faults_out.delivery_time(now_s, self.keep_order)
                if due is None:
                    self.stats.dropped_out += 1
                    continue
            else:
                due = now_s
            self._enqueue_out(data, due)
        self.service(now_s)

    def _enqueue_out(self, data: bytes, due_s: float) -> None:
        self._out_q.push(due_s, data)

    def service(self, now_s: float) -> None:
        """Write out every packet due by ``now_s``."""
        for data in self._out_q.pop_due(now_s):
            self._write_os(data, now_s)

    def next_deadline(self) -> float:
        return min(self._in_q.next_due(), self._out_q.next_due())

    def _arrival_s(self, now_s: float, data: bytes) -> float:
        return now_s
