"""The companion's cycle on a recorded input sequence: the SITL's frames of a lockstep flight,
replayed into a fresh flight core without the SITL, every cycle's output digested.

The flight core is a pure function of the bytes it receives and the times it is handed (sans-IO,
no clock), so replaying the frames a lockstep flight gave it, cycle by cycle, runs the same
decode → fusion → laws → encode again, open loop: the SITL is not involved and a change to it
does not change this sequence. Each cycle's digest covers everything the core produced in it —
the frames it sent (byte for byte: the encoded setpoints, commands, stream requests), the cycle
record (estimate, reference, setpoint, what went on the wire, the laws' status), and every
telemetry sample, vehicle view, link snapshot and event it handed its recorder — as the exact
float64 bits of every number. Two cores agree on a cycle exactly when (up to 2⁻⁶⁴) its digests do.

``tests/flight/test_cycle_replay.py`` holds the recorded inputs and digests of the code before
issue 13's companion cuts to the code after them: bit-identical in both control modes.
``benchmarks/companion_loop.py --replay`` times the same replay.

Re-record (after a change that alters the core's output on purpose; say why in the commit)::

    PYTHONPATH=. python tests/flight/cycle_replay.py --record
"""

from __future__ import annotations

import argparse
import dataclasses
import enum
import hashlib
import struct
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

DATA_PATH = Path(__file__).resolve().parents[1] / "data" / "cycle_replay" / "hover_gftsmc_iohtc_seed0.npz"
SEED = 0
MISSION_S = 5.0
MODES = ("laws", "px4_position")

_D = struct.Struct("<d")
_Q = struct.Struct("<q")


def _feed(h: Any, v: Any) -> None:
    """``v``'s exact value into the hash: every number as float64 or int64 bits, recursively
    through dataclasses, sequences, mappings and arrays (a float and a numpy float of the same
    value hash alike; the type of a container does not matter, its order does)."""
    if v is None:
        h.update(b"N")
    elif isinstance(v, bool | np.bool_):
        h.update(b"T" if v else b"F")
    elif isinstance(v, enum.Enum):
        h.update(b"E" + str(v.value).encode())
    elif isinstance(v, int | np.integer):
        h.update(b"i" + _Q.pack(int(v)))
    elif isinstance(v, float | np.floating):
        h.update(b"f" + _D.pack(float(v)))
    elif isinstance(v, str):
        h.update(b"s" + v.encode() + b"\0")
    elif isinstance(v, bytes | bytearray):
        h.update(b"b" + _Q.pack(len(v)) + bytes(v))
    elif isinstance(v, np.ndarray):
        h.update(b"a")
        for x in v.ravel().tolist():
            _feed(h, x)
    elif dataclasses.is_dataclass(v):
        h.update(b"D" + type(v).__name__.encode())
        for f in dataclasses.fields(v):
            _feed(h, getattr(v, f.name))
    elif isinstance(v, dict):
        h.update(b"M")
        for k in v:
            _feed(h, k)
            _feed(h, v[k])
    elif isinstance(v, tuple | list):
        h.update(b"L" + _Q.pack(len(v)))
        for x in v:
            _feed(h, x)
    else:
        raise TypeError(f"cannot digest a {type(v).__name__}: {v!r}")


class DigestSink:
    """A flight recorder (``RecordSink`` and ``FlightRecordHooks``) that hashes what it is given,
    one digest per cycle (closed by :meth:`close_cycle`)."""

    def __init__(self) -> None:
        self.h = hashlib.blake2b(digest_size=8)
        self.digests: list[int] = []

    def close_cycle(self, sent: list[bytes]) -> None:
        _feed(self.h, sent)
        self.digests.append(int.from_bytes(self.h.digest(), "little"))
        self.h = hashlib.blake2b(digest_size=8)

    def cycle(self, record: object) -> None:
        _feed(self.h, ("cycle", record))

    def event(self, now_s: float, text: str) -> None:
        _feed(self.h, ("event", now_s, text))

    def frame(self, direction: object, now_s: float, frame: bytes) -> None:
        _feed(self.h, ("frame", direction, now_s, frame))

    def telemetry(self, sample: object) -> None:
        _feed(self.h, ("telemetry", sample))

    def vehicle(self, view: object) -> None:
        _feed(self.h, ("vehicle", view))

    def link(self, snapshot: object) -> None:
        _feed(self.h, ("link", snapshot))

    def loop(self, now_s: float, dt_s: float, compute_s: float, jitter_s: float, overruns: int, cycle: int) -> None:
        _feed(self.h, ("loop", now_s, dt_s, compute_s, jitter_s, overruns, cycle))

    def arm(self, record: object) -> None:
        _feed(self.h, ("arm", record))


@dataclass(frozen=True, slots=True)
class Inputs:
    """What a flight core received, cycle by cycle: cycle ``k`` at ``times_s[k]`` got the frames
    ``blob[offsets[j]:offsets[j + 1]]`` for ``j`` in ``cycle_frames[k]:cycle_frames[k + 1]``."""

    times_s: np.ndarray       # (N,) float64
    cycle_frames: np.ndarray  # (N + 1,) int64: the cycle's first frame index
    offsets: np.ndarray       # (F + 1,) int64: each frame's first byte in blob
    blob: bytes

    def cycles(self) -> list[tuple[float, list[bytes]]]:
        b, o, c = self.blob, self.offsets.tolist(), self.cycle_frames.tolist()
        return [(t, [b[o[j]:o[j + 1]] for j in range(c[k], c[k + 1])]) for k, t in enumerate(self.times_s.tolist())]


def make_core(mode: str, sink: object | None = None, mission_s: float = MISSION_S) -> Any:
    """The flight core of ``benchmarks/companion_loop.py``'s compute case: the default config and
    streams, GFTSMC + IOHTC (``mode="laws"``) or PX4's position control, a 2 m hover."""
    from uamctl.app_config import FlightConfig
    from uamctl.flight.control import LawController
    from uamctl.flight.core import FlightCore
    from uamctl.flight.missions import hover
    from uamctl.model.vehicle import load_vehicle

    cfg = FlightConfig()
    cfg = replace(cfg, control=replace(cfg.control, mode=mode))
    ctl = LawController("gftsmc", "iohtc", load_vehicle()) if mode == "laws" else None
    # unix_time_s fixed: the wall clock must not reach the output (SYSTEM_TIME, signing)
    return FlightCore(cfg, hover(2.0, mission_s), ctl, 0.0, sink=sink, unix_time_s=0.0)  # type: ignore[arg-type]


class _Recording:
    """A core behind ``sitl.lockstep``'s protocol that keeps the frames each cycle received."""

    def __init__(self, core: Any) -> None:
        self.core = core
        self.cycles: list[tuple[float, list[bytes]]] = []
        self._frames: list[bytes] = []

    def receive_data(self, data: bytes, now_s: float) -> None:
        self._frames.append(bytes(data))
        self.core.receive_data(data, now_s)

    def next_deadline(self) -> float:
        return self.core.next_deadline()

    def handle_timer(self, now_s: float) -> None:
        self.core.handle_timer(now_s)

    def tick(self, now_s: float) -> None:
        self.core.tick(now_s)
        self.cycles.append((now_s, self._frames))
        self._frames = []

    def data_to_send(self) -> list[bytes]:
        return self.core.data_to_send()


def record_inputs(seed: int = SEED, mission_s: float = MISSION_S) -> Inputs:
    """Fly the laws-mode hover in lockstep against the SITL; the frames each cycle received."""
    from sitl.lockstep import Lockstep

    core = make_core("laws", mission_s=mission_s)
    rec = _Recording(core)
    with Lockstep(seed=seed) as ls:
        ls.run(rec, 60.0 + mission_s, done=lambda: core.manager.terminal)
    frames = [f for _t, fs in rec.cycles for f in fs]
    return Inputs(np.array([t for t, _ in rec.cycles]),
                  np.cumsum([0] + [len(fs) for _t, fs in rec.cycles], dtype=np.int64),
                  np.cumsum([0] + [len(f) for f in frames], dtype=np.int64), b"".join(frames))


def step(core: Any, frames: list[bytes], t: float, timers: Any = None) -> list[bytes]:
    """One cycle as ``sitl.lockstep.exchange`` runs it: ``frames`` in, the due timers (of
    ``timers``, default ``core``: a wrapper that times only some calls passes the bare core), the
    tick, and what the core sends."""
    for f in frames:
        core.receive_data(f, t)
    clock = core if timers is None else timers
    if t >= clock.next_deadline():
        clock.handle_timer(t)
    core.tick(t)
    return core.data_to_send()


def replay(core: Any, cycles: list[tuple[float, list[bytes]]], after_cycle: Any = None) -> list[list[bytes]]:
    """Feed ``cycles`` to ``core`` one :func:`step` each; ``after_cycle(k, sent)`` after each.
    Returns what it sent each cycle."""
    out = []
    for k, (t, frames) in enumerate(cycles):
        sent = step(core, frames, t)
        if after_cycle is not None:
            after_cycle(k, sent)
        out.append(sent)
    return out


def replay_digests(mode: str, inputs: Inputs) -> np.ndarray:
    """Every cycle's digest (see :class:`DigestSink`) of the ``mode`` core replaying ``inputs``."""
    sink = DigestSink()
    core = make_core(mode, sink)
    replay(core, inputs.cycles(), lambda _k, sent: sink.close_cycle(sent))
    return np.array(sink.digests, dtype=np.uint64)


def save(inputs: Inputs, digests: dict[str, np.ndarray], path: Path = DATA_PATH) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(path, times_s=inputs.times_s, cycle_frames=inputs.cycle_frames, offsets=inputs.offsets,
                        blob=np.frombuffer(inputs.blob, dtype=np.uint8),
                        **{f"digests_{m}": d for m, d in digests.items()})


def load(path: Path = DATA_PATH) -> tuple[Inputs, dict[str, np.ndarray]]:
    with np.load(path) as z:
        inputs = Inputs(z["times_s"], z["cycle_frames"], z["offsets"], z["blob"].tobytes())
        return inputs, {m: z[f"digests_{m}"] for m in MODES}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--record", action="store_true", help=f"fly, replay and overwrite {DATA_PATH.name}")
    args = ap.parse_args(argv)
    if not args.record:
        ap.print_help()
        return 2
    inputs = record_inputs()
    digests = {m: replay_digests(m, inputs) for m in MODES}
    save(inputs, digests)
    print(f"{DATA_PATH}: {len(inputs.times_s)} cycles, {len(inputs.offsets) - 1} frames, "
          f"{DATA_PATH.stat().st_size} bytes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
