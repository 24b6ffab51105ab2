"""The companion's cycle is bit-identical on a recorded input sequence (``cycle_replay.py``).

The SITL's frames of a lockstep hover (GFTSMC + IOHTC) are replayed into a fresh flight core in
both control modes; every cycle's output — the frames sent, byte for byte, the cycle record, the
recorder's samples and events — must hash as the recorded run's did. The recording was made with
the code before issue 13's companion cuts (the codec's fast decode, the preallocated fusion, the
SET_ATTITUDE_TARGET packer, the scalar laws), so this is the before/after equality of each of
them, with no tolerance, and it does not depend on the SITL (the inputs are stored).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from cycle_replay import DATA_PATH, MODES, DigestSink, load, make_core, replay, replay_digests


@pytest.fixture(scope="module")
def recorded():
    if not DATA_PATH.is_file():
        pytest.fail(f"{DATA_PATH} is missing: record it with `python tests/flight/cycle_replay.py --record`")
    return load()


def _first_difference(a: np.ndarray, b: np.ndarray) -> str:
    if len(a) != len(b):
        return f"{len(a)} cycles (recorded {len(b)})"
    bad = np.flatnonzero(a != b)
    return f"{bad.size} of {len(a)} cycles differ, the first at cycle {int(bad[0])}" if bad.size else ""


@pytest.mark.parametrize("mode", MODES)
def test_replayed_cycles_are_bit_identical_to_the_recording(recorded, mode: str) -> None:
    inputs, digests = recorded
    diff = _first_difference(replay_digests(mode, inputs), digests[mode])
    assert not diff, f"{mode}: the core's output differs from the recorded one: {diff}"


def test_the_replay_flies_the_mission(recorded) -> None:
    """The recorded sequence takes the core through take-off, the hover and the landing, sending
    setpoints all the way (a replay that stalled in a pre-flight state would compare little)."""
    from uamctl.flight.manager import State

    inputs, _ = recorded
    core = make_core("laws")
    states: list[str] = []
    mission_sent: list[int] = []

    def after(_k: int, sent: list[bytes]) -> None:
        if not states or states[-1] != core.manager.state.value:
            states.append(core.manager.state.value)
        if core.manager.state is State.MISSION:
            mission_sent.append(len(sent))

    replay(core, inputs.cycles(), after)
    assert State.MISSION.value in states and State.LANDING.value in states, states
    assert core.manager.success
    assert len(mission_sent) >= 1000 and min(mission_sent) >= 1   # a setpoint every mission cycle


def test_one_changed_input_bit_is_caught(recorded) -> None:
    """The comparison can fail: one bit of one LOCAL_POSITION_NED's x, late in the flight (its
    CRC recomputed so the frame is accepted), changes the digests from that cycle on."""
    from pymavlink.dialects.v20 import common as mavlink

    inputs, digests = recorded
    cycles = inputs.cycles()
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    k, j, msg = next((k, j, m) for k in range(len(cycles) * 3 // 4, len(cycles)) for j, f in enumerate(cycles[k][1])
                     for m in mav.parse_buffer(f) or [] if m.get_msgId() == mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED)
    msg.x = float(np.nextafter(np.float32(msg.x), np.float32(np.inf)))
    enc = mavlink.MAVLink(None, srcSystem=msg.get_srcSystem(), srcComponent=msg.get_srcComponent())
    enc.seq = msg.get_seq()
    cycles[k] = (cycles[k][0], [*cycles[k][1][:j], msg.pack(enc), *cycles[k][1][j + 1:]])
    sink = DigestSink()
    core = make_core("laws", sink)
    replay(core, cycles, lambda _k, sent: sink.close_cycle(sent))
    got = np.array(sink.digests, dtype=np.uint64)
    assert (got[:k] == digests["laws"][:k]).all()
    assert not (got[k:] == digests["laws"][k:]).all()


def test_a_gain_changed_by_1e_9_is_caught(recorded, monkeypatch) -> None:
    """The laws' arithmetic reaches the digests: IOHTC's first gain moved by 1e-9."""
    import uamctl.control.registry as registry

    inputs, digests = recorded
    make = registry.make_attitude_law

    def nudged(name, gains=None):
        law = make(name, gains)
        field = next(iter(law.gains.__dataclass_fields__))
        value = getattr(law.gains, field)
        bumped = tuple(v + 1e-9 for v in value) if isinstance(value, tuple) else value + 1e-9
        law.gains = replace(law.gains, **{field: bumped})
        return law

    monkeypatch.setattr(registry, "make_attitude_law", nudged)
    diff = _first_difference(replay_digests("laws", inputs), digests["laws"])
    assert "cycles differ" in diff, diff
