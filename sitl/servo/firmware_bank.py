"""The servos' firmware step for a whole bus: the compiled one if it was built, else Python's.

``step_servos(devices, q_rad, qd_rad_s, now_s) -> list[float]`` runs
:meth:`~sitl.servo.device.EmulatedServo.step` for each servo and returns the terminal volts.
Two implementations with the same results, bit for bit (tests/sitl/servo/test_firmware_native.py
runs both):

* ``step_servos_python``: the Python loop;
* ``sitl.servo._firmware.step_servos``: the same step in C (``sitl/servo/_firmware.c``), built by
  ``pip install`` when a C compiler is there (``setup.py``, optional: no compiler, no extension,
  the install still succeeds). It does the common paths itself and calls the Python methods for
  the rest, so the Python object stays the one source of truth.

``step_servos`` is the compiled one when it is built, unless ``UAMCTL_SITL_NATIVE=0``
(``sitl.native``); ``NATIVE`` says which was chosen.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from sitl import native
from uamctl.dynamixel import control_table as ct

from .device import EmulatedServo

StepServos = Callable[[list[EmulatedServo], list[float], list[float], float], list[float]]


def step_servos_python(devices: list[EmulatedServo], q_rad: list[float], qd_rad_s: list[float], now_s: float) -> list[float]:
    if len(q_rad) != len(devices) or len(qd_rad_s) != len(devices):
        raise ValueError("step_servos: need one joint angle and speed per servo")
    return [dev.step(q, qd, now_s) for dev, q, qd in zip(devices, q_rad, qd_rad_s, strict=True)]


def load_native(*, force: bool = False) -> StepServos | None:
    """The compiled step, configured with the control table's constants; None if not built (or
    switched off, unless ``force``)."""
    mod: Any = native.load("sitl.servo._firmware", force=force)
    if mod is None:
        return None
    mod.configure(center_tick=float(ct.POSITION_CENTER_TICK), rad_per_tick=ct.POSITION_RAD_PER_TICK,
                  watchdog_s_per_tick=ct.BUS_WATCHDOG_S_PER_TICK, hw_overheating=ct.HW_OVERHEATING,
                  mode_position=ct.MODE_POSITION, mode_extended_position=ct.MODE_EXTENDED_POSITION,
                  mode_pwm=ct.MODE_PWM)
    step: StepServos = mod.step_servos
    return step


_native = load_native()
NATIVE: bool = _native is not None
step_servos: StepServos = _native if _native is not None else step_servos_python
