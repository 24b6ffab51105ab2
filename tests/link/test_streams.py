"""The stream monitor's quiet window: answering at once between deadlines changes nothing.

``StreamMonitor.check`` skips its walk over the streams until the earliest deadline not yet
passed (an arrival or a request forgets the window). Against the same monitor made to walk on
every check, over seeded random arrivals, requests and checks: the same late/recovered events
at the same checks, and the same per-stream state after each step.
"""

from __future__ import annotations

import math
import random

import pytest

from uamctl.link.streams import StreamMonitor


class _Counting(StreamMonitor):
    """Counts the deadline evaluations (the walk's work)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.deadlines = 0

    def _deadline(self, s, after_s: float) -> float:
        self.deadlines += 1
        return super()._deadline(s, after_s)


def _monitor() -> _Counting:
    m = _Counting(late_factor=3.0, min_late_s=0.05, window_s=1.0, stale_s=0.5)
    m.add("ATTITUDE_QUATERNION", 31, 100.0, True)
    m.add("LOCAL_POSITION_NED", 32, 50.0, True)
    m.add("SYS_STATUS", 1, 5.0, True)
    m.add("ESTIMATOR_STATUS", 230, 2.0, False)
    return m


def _state(m: StreamMonitor) -> list[tuple]:
    return [(s.late, s.stale, s.late_events, s.stale_events, s.count, s.last_s, s.requested_s)
            for s in m.streams.values()]


@pytest.mark.parametrize("seed", range(6))
def test_quiet_window_gives_the_events_of_a_full_walk(seed: int) -> None:
    rng = random.Random(seed)
    fast, full = _monitor(), _monitor()
    t = 0.0
    events = stale_seen = 0
    for _ in range(4000):
        t += rng.choice([0.0, 0.001, 0.004, 0.02, 0.3])     # repeats of a time too, and gaps
        op = rng.random()
        mid = rng.choice([31, 32, 1, 230, 99])
        if op < 0.05:
            fast.mark_requested(mid, t)
            full.mark_requested(mid, t)
        elif op < 0.45 and not (seed % 2 and 0.3 < (t % 3.0) < 1.5):   # odd seeds: outages
            fast.on_message(mid, t)
            full.on_message(mid, t)
        full._quiet_until = -math.inf                       # the full walk, every time
        a, b = fast.check(t), full.check(t)
        assert [[s.name for s in x] for x in a] == [[s.name for s in x] for x in b], t
        assert _state(fast) == _state(full), t
        # the kept answer of stale_required() is the walk's over the streams as they are now
        assert fast.stale_required() == tuple(s.name for s in fast.streams.values() if s.required and s.stale), t
        stale_seen += bool(fast.stale_required())
        counted = fast.deadlines   # (the next deadline's evaluations are not the walk's work)
        assert fast.next_deadline() == min(
            [fast._deadline(s, s.late_after_s) for s in fast.streams.values() if not s.late]
            + [fast._deadline(s, s.stale_after_s) for s in fast.streams.values() if s.required and not s.stale],
            default=math.inf), t
        fast.deadlines = counted
        events += len(b[0]) + len(b[1])
    assert events > 10   # streams did go late and recover
    assert stale_seen > 0   # and required streams went stale (the kept answer was not always empty)
    assert fast.deadlines < 0.7 * full.deadlines, (fast.deadlines, full.deadlines)   # and the window was used
