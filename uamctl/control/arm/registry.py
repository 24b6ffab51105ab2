"""Arm joint laws by name: ``ntsmc``, ``smc``, ``ctc``, ``pid``, ``abstgsmc``, ``ansmc``.

``make_arm_law(name, arm, gains_table)`` builds a law from a TOML-style mapping of its gains
(unknown keys and out-of-range values raise :class:`uamctl.config.schema.ConfigError` naming the
key). Names:

* ``ntsmc`` — non-singular terminal SMC, seed 002 (default gains are the paper's);
* ``smc`` — classical SMC with sign, no model in the law, seed 003 (check it with
  :mod:`uamctl.control.arm.gain_validation`);
* ``ctc`` — computed-torque control, seeds 002/003;
* ``pid`` — PID, seed 002's baseline gains;
* ``abstgsmc`` — adaptive barrier-function super-twisting global SMC, seed 004 (reconstructed);
* ``ansmc`` — adaptive nonlinear SMC, seed 004's comparator (reconstructed).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from uamctl.config.schema import ConfigError, load_section
from uamctl.control.arm.abstgsmc import Abstgsmc, AbstgsmcGains
from uamctl.control.arm.ansmc import Ansmc, AnsmcGains
from uamctl.control.arm.ctc import Ctc, CtcGains
from uamctl.control.arm.ntsmc import Ntsmc, NtsmcGains
from uamctl.control.arm.output import ServoOutputOptions
from uamctl.control.arm.pid import Pid, PidGains
from uamctl.control.arm.smc import Smc, SmcGains
from uamctl.control.arm.types import JointLaw
from uamctl.model.arm_plant import ServoArm

ARM_LAWS: dict[str, tuple[type, type]] = {
    "ntsmc": (Ntsmc, NtsmcGains),
    "smc": (Smc, SmcGains),
    "ctc": (Ctc, CtcGains),
    "pid": (Pid, PidGains),
    "abstgsmc": (Abstgsmc, AbstgsmcGains),
    "ansmc": (Ansmc, AnsmcGains),
}


def make_arm_law(
    name: str,
    arm: ServoArm,
    gains: Mapping[str, Any] | None = None,
    output: ServoOutputOptions | None = None,
) -> JointLaw:
    try:
        law_cls, gains_cls = ARM_LAWS[name]
    except KeyError:
        raise ConfigError(f"arm law {name!r} is unknown; choose one of {', '.join(ARM_LAWS)}") from None
    g = load_section(gains_cls, gains or {}, prefix=name)
    return law_cls(arm, g, output)
