"""The companion cycle's cost in machine instructions: deterministic, so comparable under any load.

On a shared host the timed figures (``companion_loop.py``) vary 2x between identical runs; the
number of instructions a cycle executes does not (0.1 % between runs here). This replays the
recorded hover of ``tests/flight/cycle_replay.py`` (the SITL's frames, open loop, no SITL in the
process) into a fresh flight core and counts, under valgrind's callgrind, the instructions of the
mission's cycles only: the process runs uninstrumented up to the mission, the script turns
callgrind's instrumentation on (``callgrind_control -i on``), replays ``--cycles`` mission cycles,
and turns it off. Prints JSON lines (``instructions_per_cycle`` per control mode).

``--tree DIR``: import ``uamctl`` from another checkout (e.g. ``git archive <commit> | tar -x -C
DIR``) to compare two commits on the same recorded inputs. Needs valgrind (``apt install
valgrind``); ~1 min per mode.

    PYTHONPATH=. python benchmarks/companion_instructions.py [--cycles 1000] [--tree DIR]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _wait_for(path: Path) -> None:
    # sleeping, not spinning: the instructions of the wait stay out of the count
    while not path.exists():
        time.sleep(0.01)


def child(mode: str, flags: Path, n_max: int) -> int:
    """Run under callgrind: replay to the mission, wait for the parent at its start and end."""
    sys.path.insert(0, str(ROOT / "tests" / "flight"))
    from cycle_replay import load, make_core, step

    from uamctl.flight.manager import State

    inputs, _ = load()
    core = make_core(mode)
    n = 0
    on = False
    for t, frames in inputs.cycles():
        if not on and core.manager.state is State.MISSION:
            print("on", flush=True)
            _wait_for(flags / "on")
            on = True
        step(core, frames, t)
        if on:
            n += 1
            if n >= n_max or core.manager.state is not State.MISSION:
                break
    print("off", flush=True)
    _wait_for(flags / "off")
    print("cycles", n, flush=True)
    return 0


def measure(mode: str, n_cycles: int, tree: Path) -> tuple[int, int]:
    """(instructions, cycles) of ``mode``'s mission cycles, ``uamctl`` imported from ``tree``."""
    with tempfile.TemporaryDirectory(prefix="uamctl-cg-") as d:
        flags = Path(d)
        out = flags / "callgrind.out"
        env = dict(os.environ, PYTHONPATH=str(tree), PYTHONHASHSEED="0")
        proc = subprocess.Popen(
            ["valgrind", "--tool=callgrind", "--instr-atstart=no", f"--callgrind-out-file={out}",
             sys.executable, __file__, "--child", mode, "--flags", str(flags), "--cycles", str(n_cycles)],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env, cwd=tree)
        assert proc.stdout is not None
        cycles = 0
        for line in proc.stdout:
            word = line.split()
            if word[0] in ("on", "off"):
                subprocess.run(["callgrind_control", "-i", word[0], str(proc.pid)], check=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                (flags / word[0]).touch()
            elif word[0] == "cycles":
                cycles = int(word[1])
        if proc.wait() != 0 or cycles == 0:
            raise RuntimeError(f"{mode}: the replay under callgrind failed (exit {proc.returncode})")
        totals = next(line for line in out.read_text().splitlines() if line.startswith("totals:"))
        return int(totals.split()[1]), cycles


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cycles", type=int, default=1000, help="mission cycles counted (the recorded hover has 1250)")
    ap.add_argument("--tree", type=Path, default=ROOT, help="checkout whose uamctl is measured")
    ap.add_argument("--mode", choices=("laws", "px4_position", "both"), default="both")
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--flags", type=Path, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        return child(args.child, args.flags, args.cycles)
    if shutil.which("valgrind") is None or shutil.which("callgrind_control") is None:
        print("# skipped: valgrind (callgrind) is not installed", file=sys.stderr)
        return 0
    from _common import emit

    modes = ("laws", "px4_position") if args.mode == "both" else (args.mode,)
    counts = {}
    for mode in modes:
        ins, cycles = measure(mode, args.cycles, args.tree.resolve())
        counts[mode] = ins / cycles
        case = "companion_cycle_replay_" + ("gftsmc_iohtc" if mode == "laws" else "px4_position_baseline")
        emit(case, "instructions_per_cycle", ins / cycles, "instructions", digits=0, cycles=cycles)
    if len(counts) == 2:
        emit("companion_cycle_replay_gftsmc_iohtc", "ratio_vs_px4_position", counts["laws"] / counts["px4_position"], "x")
    emit("companion_cycle_replay", "load_average_1min", os.getloadavg()[0], "", digits=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
