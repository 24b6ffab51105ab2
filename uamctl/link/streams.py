"""Per-stream real rate and age monitoring.

A stream with a nominal rate ``r`` is *late* (a warning) when its newest sample is older than
``max(late_factor / r, min_late_s)`` (or, before its first sample, when that long has passed
since it was requested plus one second of start-up grace). It is *stale* when older than
``max(that, stale_s)``; the link is *degraded* while any required stream is stale. Two
thresholds because a loaded link (or a loaded SITL host) delivers 100 Hz streams with
100 ms gaps now and then: worth a warning, not worth aborting a flight over. The measured rate
is the count of arrivals in the last ``window_s``.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field


@dataclass(slots=True)
class StreamState:
    name: str
    msg_id: int
    expected_hz: float
    required: bool
    late_after_s: float
    requested_s: float = math.nan
    last_s: float = math.nan
    count: int = 0
    stale_after_s: float = math.inf
    late: bool = False
    stale: bool = False
    late_events: int = 0
    stale_events: int = 0
    arrivals: deque[float] = field(default_factory=deque)

    def age_s(self, now_s: float) -> float:
        return now_s - self.last_s if self.count else math.inf

    def measured_hz(self, now_s: float, window_s: float) -> float:
        while self.arrivals and self.arrivals[0] < now_s - window_s:
            self.arrivals.popleft()
        return len(self.arrivals) / window_s


STARTUP_GRACE_S = 1.0


@dataclass(slots=True)
class StreamMonitor:
    late_factor: float
    min_late_s: float
    window_s: float
    stale_s: float = 0.0
    streams: dict[int, StreamState] = field(default_factory=dict)
    # check() runs after every datagram and every tick, and nothing can change before the
    # earliest deadline not yet passed: check() remembers it (_quiet_until) and the time it last
    # ran, and answers at once before it. An arrival only moves its stream's deadlines later
    # (the window stays a safe, early bound) unless the stream is late or stale (it recovers) or
    # it is its first (a deadline from its age instead of the request's grace): then forgotten,
    # as after a request or a new stream, which can bring a deadline earlier.
    _quiet_until: float = field(default=-math.inf, repr=False)
    _checked_s: float = field(default=math.inf, repr=False)
    # stale_required()'s answer, rebuilt where a stream's ``stale`` can change (check()'s walk, add)
    _stale_required: tuple[str, ...] = field(default=(), repr=False)

    def add(self, name: str, msg_id: int, expected_hz: float, required: bool) -> None:
        late_after = max(self.late_factor / expected_hz, self.min_late_s)
        self.streams[msg_id] = StreamState(name, msg_id, expected_hz, required, late_after,
                                           stale_after_s=max(late_after, self.stale_s))
        self._quiet_until = -math.inf
        self._stale_required = self._walk_stale_required()

    def mark_requested(self, msg_id: int, now_s: float) -> None:
        s = self.streams.get(msg_id)
        if s is not None and not math.isfinite(s.requested_s):
            s.requested_s = now_s
            self._quiet_until = -math.inf

    def on_message(self, msg_id: int, now_s: float) -> StreamState | None:
        s = self.streams.get(msg_id)
        if s is None:
            return None
        s.last_s = now_s
        s.count += 1
        if s.late or s.stale or s.count == 1:
            # it recovers at the next check; or its first arrival: from the request's grace to
            # its age, a deadline that can come earlier
            self._quiet_until = -math.inf
        # else its deadlines only moved later: the window stays a safe (early) bound
        s.arrivals.append(now_s)
        if len(s.arrivals) > 4 * s.expected_hz * self.window_s + 16:
            s.arrivals.popleft()
        return s

    def _deadline(self, s: StreamState, after_s: float) -> float:
        if s.count:
            return s.last_s + after_s
        if math.isfinite(s.requested_s):
            return s.requested_s + STARTUP_GRACE_S + after_s
        return math.inf

    def next_deadline(self) -> float:
        # asked every cycle: the comparisons min(t, d) makes, without its call
        t = math.inf
        for s in self.streams.values():
            if not s.late:
                d = self._deadline(s, s.late_after_s)
                if d < t:
                    t = d
            if s.required and not s.stale:
                d = self._deadline(s, s.stale_after_s)
                if d < t:
                    t = d
        return t

    def check(self, now_s: float) -> tuple[list[StreamState], list[StreamState]]:
        """(streams that just became late, streams that just recovered); updates ``stale``."""
        became_late: list[StreamState] = []
        recovered: list[StreamState] = []
        if self._checked_s <= now_s < self._quiet_until:
            return became_late, recovered     # no deadline reached, none moved since the last check
        quiet = math.inf
        for s in self.streams.values():
            late = now_s >= self._deadline(s, s.late_after_s)
            stale = now_s >= self._deadline(s, s.stale_after_s)
            if stale and not s.stale:
                s.stale_events += 1
            s.stale = stale
            if late and not s.late:
                s.late = True
                s.late_events += 1
                became_late.append(s)
            elif not late and s.late:
                s.late = False
                recovered.append(s)
            # the next time this stream's state could change without an arrival
            if not s.late:
                quiet = min(quiet, self._deadline(s, s.late_after_s))
            if not s.stale:
                quiet = min(quiet, self._deadline(s, s.stale_after_s))
        self._quiet_until = quiet
        self._checked_s = now_s
        self._stale_required = self._walk_stale_required()
        return became_late, recovered

    def _walk_stale_required(self) -> tuple[str, ...]:
        return tuple(s.name for s in self.streams.values() if s.required and s.stale)

    def stale_required(self) -> tuple[str, ...]:
        """The required streams that are stale (as of the last :meth:`check`), in request order."""
        return self._stale_required
