"""Non-singular terminal sliding mode control of the arm joints (Mobman-NTSMC).

Error ``e = q_d − q``; with ``p > q`` positive odd integers and ``1 < p/q < 2``:

    s = e + (1/β) ⌈ė⌋^(p/q)
    u = M(q) (q̈_d + β (q/p) ⌈ė⌋^(2 − p/q) + ζ sat(s/Φ)) + h(q, q̇)

``h = C q̇ + B q̇ + g`` (González-Rodríguez 2022's servo-driven arm, :mod:`uamctl.model.arm_plant`). Published
gains (Mobman-NTSMC): q = 3, p = 5, β = 8, ζ = 15, Φ = 0.009. The paper's ``sgn(s)`` is replaced by
``sat(s/Φ)`` as the paper itself does (its eq. 12).

**Why no singularity.** The terminal sliding mode (TSM) surface ``s = ė + β ⌈e⌋^(q/p)`` needs
``β (q/p) |e|^(q/p − 1) ė`` in the control — unbounded at ``e = 0, ė ≠ 0`` (negative exponent).
NTSMC puts the fractional power on ``ė`` instead: the control needs ``⌈ė⌋^(2 − p/q)``, and
``2 − p/q = 1/3 > 0``, so every term is bounded for bounded states (tested). On the surface
``ė = −⌈β e⌋^(q/p)``, which reaches ``e = 0`` in finite time.

Saturation: ``u`` is clamped at the supply voltage by :class:`uamctl.control.arm.output.ServoOutput`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uamctl.config.schema import ConfigError, param
from uamctl.control.arm.common import JointLawBase, check_dt, errors
from uamctl.control.arm.output import ServoOutputOptions
from uamctl.control.arm.types import JointCommand, JointModel, JointReference, JointState


@dataclass(frozen=True, slots=True, kw_only=True)
class NtsmcGains:
    q: int = param(3, unit="", lo=1, hi=99, doc="odd integer q of the exponent p/q")
    p: int = param(5, unit="", lo=1, hi=199, doc="odd integer p of the exponent p/q (1 < p/q < 2)")
    beta: float = param(8.0, unit="", lo=1e-6, hi=1e4, doc="β of s = e + (1/β)⌈ė⌋^(p/q)")
    zeta: float = param(15.0, unit="rad/s²", lo=0.0, hi=1e5, doc="switching gain ζ")
    boundary_layer_rad: float = param(0.009, was="boundary_layer", unit="rad", lo=1e-9, hi=10.0, doc="Φ of sat(s/Φ)")

    def __post_init__(self) -> None:
        if self.p % 2 == 0 or self.q % 2 == 0:
            raise ConfigError("ntsmc: p and q must be odd integers")
        if not 1.0 < self.p / self.q < 2.0:
            raise ConfigError(f"ntsmc: need 1 < p/q < 2, got p/q = {self.p}/{self.q}")


class Ntsmc(JointLawBase):
    name = "ntsmc"

    def __init__(self, arm: JointModel, gains: NtsmcGains | None = None, output: ServoOutputOptions | None = None) -> None:
        self.gains = gains or NtsmcGains()
        self._r = self.gains.p / self.gains.q
        super().__init__(arm, output)

    def update(self, state: JointState, reference: JointReference, dt_s: float) -> JointCommand:
        """The law per joint on plain floats (numpy's per-call cost dominates on 3 joints: about
        half the time of the array form). Not bit for bit the array form: numpy's SIMD ``power``
        and its BLAS matrix-vector product round differently from libm's ``pow`` and an in-order
        sum (within a few ulp; ``tests/control/arm/test_ntsmc.py`` bounds it at 1e-12 relative)."""
        check_dt(dt_s)
        g = self.gains
        q, qd, e, ed, _finite = errors(state, reference, self.arm.n_joints)
        m, h = self.arm.terms(q, qd)
        r, beta, phi = self._r, g.beta, g.boundary_layer_rad
        k_ed, zeta = beta / r, g.zeta
        acc = np.asarray(reference.acceleration_rad_s2, dtype=float).tolist()
        n = len(acc)
        s = [0.0] * n
        v = [0.0] * n
        for i, (ei, edi, ai) in enumerate(zip(e.tolist(), ed.tolist(), acc, strict=True)):
            sg = 1.0 if edi > 0.0 else -1.0 if edi < 0.0 else edi   # np.sign: ±1, ±0, NaN
            a = abs(edi)
            try:
                ar, ar2 = a ** r, a ** (2.0 - r)
            except OverflowError:   # numpy's power gives inf here; Python's raises
                ar, ar2 = math.inf, a ** (2.0 - r)
            si = ei + sg * ar / beta
            x = si / phi
            sat = -1.0 if x < -1.0 else 1.0 if x > 1.0 else x          # NaN stays NaN, as np.minimum/maximum
            s[i] = si
            v[i] = ai + k_ed * (sg * ar2) + zeta * sat
        u = []
        for mi, hi in zip(m.tolist(), h.tolist(), strict=True):
            acc_i = 0.0
            for mij, vj in zip(mi, v, strict=True):
                acc_i += mij * vj
            u.append(acc_i + hi)
        return self._record(self._out.command(u, q), e, ed, sliding_variable=np.array(s))
