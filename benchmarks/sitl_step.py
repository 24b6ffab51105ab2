"""Cost of one physics + PX4-emulation step (µs), against a bare ``mj_step`` in the same run.

``sitl_step`` flies the same hover with the arm moving as ``sitl_realtime.py`` for 10 s of SITL
time and divides wall time (and this process's CPU time, robust on a shared host) by physics steps (the PX4 update, sensors and servo firmware run every
4 physics steps, so this is their cost amortised over 1 kHz physics). ``bare_mj_step`` is
``mujoco.mj_step`` of the same model in a native loop. JSON lines on stdout.
"""

from __future__ import annotations

import json
import pathlib
import sys

sys.path.insert(0, str(pathlib.Path(__file__).parent))
from sitl_realtime import bare_mj_step, fly_hover  # noqa: E402

SIM_S = 10.0


def emit(case: str, metric: str, value: float, unit: str) -> None:
    print(json.dumps({"case": case, "metric": metric, "value": round(value, 3), "unit": unit}), flush=True)


def main() -> int:
    n = int(SIM_S / 0.001)
    base_us = bare_mj_step(n) / n * 1e6
    emit("bare_mj_step", "time_per_step", base_us, "us")
    base_cpu_us = bare_mj_step(n, cpu=True) / n * 1e6
    emit("bare_mj_step", "time_per_step_cpu", base_cpu_us, "us")
    for case, mav in (("sitl_step_headless", False), ("sitl_step_with_mavlink", True)):
        wall, summary = fly_hover(SIM_S, mav)
        us = wall / n * 1e6
        emit(case, "time_per_step", us, "us")
        emit(case, "time_per_step_cpu", summary["cpu_s"] / n * 1e6, "us")
        emit(case, "slowdown_vs_bare_mj_step", us / base_us, "x")
        emit(case, "slowdown_vs_bare_mj_step_cpu", summary["cpu_s"] / n * 1e6 / base_cpu_us, "x")
    # The paper's 0.5 ms physics step (PX4 update still every 4 ms).
    wall, _ = fly_hover(SIM_S, False, physics_dt_s=0.0005)
    emit("sitl_step_headless_0.5ms", "time_per_step", wall / (2 * n) * 1e6, "us")
    emit("sitl_step_headless_0.5ms", "real_time_factor", SIM_S / wall, "x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
