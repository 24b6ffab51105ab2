"""PX4 multirotor control allocation (``src/modules/control_allocator``).

- Effectiveness (``ActuatorEffectivenessRotors``): rotor i at r_i = (CA_ROTORi_PX, PY, PZ),
  thrust axis (0, 0, −1) in FRD, coefficients ct = CA_ROTORi_CT, km = CA_ROTORi_KM:
  torque column ``ct·(r × axis) − ct·km·axis``, force column ``ct·axis``.
- Mix = pseudo-inverse of the effectiveness, normalized as
  ``ControlAllocationPseudoInverse::updateControlAllocationMatrixScale`` does for multirotors:
  roll and pitch share one scale (column norm over sqrt(n_nonzero/2)), yaw by its column max,
  thrust by the mean absolute entry; entries below 1e-3 are zeroed. A symmetric quad X then
  mixes a collective thrust of 0.5 into 0.5 on every motor.
- ``ControlAllocationSequentialDesaturation`` with airmode off (MC_AIRMODE 0, PX4's default):
  mix roll/pitch/thrust, desaturate by reducing thrust only, then by roll, then pitch; add yaw
  with a 15 % extra upper margin, desaturate by yaw, reduce thrust again; clip to [0, 1].
  Roll/pitch therefore keep priority over yaw and thrust is never raised to make room.
- Saturation feedback to the rate controller (``ControlAllocator`` status): the unallocated
  torque ``τ_sp − (E·u)∘scale``; positive/negative per axis unless the setpoint was achieved
  (‖unallocated torque‖² < 1e-6).
- ``thrust_model()`` is ``FunctionMotors::updateValues``: with f = THR_MDL_FAC in (0, 1] it
  solves ``thrust = (1 − f)·u + f·u²`` for the motor command u.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from sitl.px4.mathlib import V3
from sitl.px4.params import ParamStore

_MINIMUM_YAW_MARGIN = 0.15
_EPS = 1.1920929e-07  # FLT_EPSILON
_NO_SAT = (False, False, False)


@dataclass(frozen=True, slots=True)
class RotorGeometry:
    position_frd_m: tuple[float, float, float]
    ct: float
    km: float


def rotors_from_params(params: ParamStore) -> tuple[RotorGeometry, ...]:
    n = params.get_int("CA_ROTOR_COUNT")
    if n <= 0:
        raise ValueError("CA_ROTOR_COUNT is 0: no rotors configured (load the airframe parameters)")
    if n > 4:
        raise ValueError(f"CA_ROTOR_COUNT {n}: only up to 4 rotors are declared in the SITL")
    return tuple(
        RotorGeometry(
            (params.get_float(f"CA_ROTOR{i}_PX"), params.get_float(f"CA_ROTOR{i}_PY"), params.get_float(f"CA_ROTOR{i}_PZ")),
            params.get_float(f"CA_ROTOR{i}_CT"),
            params.get_float(f"CA_ROTOR{i}_KM"),
        )
        for i in range(n)
    )


def effectiveness_matrix(rotors: tuple[RotorGeometry, ...]) -> np.ndarray:
    """6×n: rows roll, pitch, yaw torque, then x, y, z force, per unit actuator."""
    e = np.zeros((6, len(rotors)))
    axis = np.array([0.0, 0.0, -1.0])
    for i, r in enumerate(rotors):
        pos = np.array(r.position_frd_m)
        e[0:3, i] = r.ct * np.cross(pos, axis) - r.ct * r.km * axis
        e[3:6, i] = r.ct * axis
    return e


def normalized_mix(e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(mix n×6 normalized, scale (6,)) as PX4's pseudo-inverse allocation prepares them."""
    mix = np.linalg.pinv(e)
    scale = np.ones(6)
    n_roll = int(np.sum(np.abs(mix[:, 0]) > 1e-3))
    n_pitch = int(np.sum(np.abs(mix[:, 1]) > 1e-3))
    roll_s = math.sqrt(float(mix[:, 0] @ mix[:, 0]) / (n_roll / 2.0)) if n_roll else 1.0
    pitch_s = math.sqrt(float(mix[:, 1] @ mix[:, 1]) / (n_pitch / 2.0)) if n_pitch else 1.0
    scale[0] = scale[1] = max(roll_s, pitch_s)
    scale[2] = float(mix[:, 2].max())
    scale[5] = 1.0
    for axis in (5, 4, 3):
        col = np.abs(mix[:, axis])
        nz = int(np.sum(col > _EPS))
        scale[axis] = float(col.sum()) / nz if nz else scale[5]
    if scale[0] > _EPS:
        mix[:, 0] /= scale[0]
        mix[:, 1] /= scale[1]
    if scale[2] > _EPS:
        mix[:, 2] /= scale[2]
    for axis in (3, 4, 5):
        if scale[axis] > _EPS:
            mix[:, axis] /= scale[axis]
    mix[np.abs(mix) < 1e-3] = 0.0
    return mix, scale


def thrust_model(u: float, factor: float) -> float:
    """Motor command giving relative thrust ``u`` under PX4's THR_MDL_FAC model."""
    if 0.0 < factor <= 1.0:
        a = factor
        b = 1.0 - factor
        tmp1 = b / (2.0 * a)
        tmp2 = b * b / (4.0 * a * a)
        if u > 0.0:
            return -tmp1 + math.sqrt(tmp2 + u / a)
        if u < 0.0:
            return tmp1 - math.sqrt(tmp2 - u / a)
        return 0.0
    return u


@dataclass(frozen=True, slots=True)
class AllocatorStatus:
    unallocated_torque: V3
    unallocated_thrust_z: float
    torque_achieved: bool
    saturation_positive: tuple[bool, bool, bool]
    saturation_negative: tuple[bool, bool, bool]


_ACHIEVED = AllocatorStatus((0.0, 0.0, 0.0), 0.0, True, _NO_SAT, _NO_SAT)


class ControlAllocator:
    """Sequential desaturation allocator for n ≤ 4 rotors (motor commands 0..1, before THR_MDL_FAC)."""

    __slots__ = ("_e", "_mix_cols", "_n", "_scale", "last_status", "thr_mdl_fac")

    def __init__(self, rotors: tuple[RotorGeometry, ...], thr_mdl_fac: float = 0.0) -> None:
        e = effectiveness_matrix(rotors)
        mix, scale = normalized_mix(e)
        self._n = len(rotors)
        # columns as tuples: roll, pitch, yaw, thrust z
        self._mix_cols = tuple(tuple(float(v) for v in mix[:, c]) for c in (0, 1, 2, 5))
        self._e = tuple(tuple(float(v) for v in e[r, :]) for r in (0, 1, 2, 5))
        self._scale = (float(scale[0]), float(scale[1]), float(scale[2]), float(scale[5]))
        self.thr_mdl_fac = thr_mdl_fac
        self.last_status = AllocatorStatus((0.0, 0.0, 0.0), 0.0, True, (False,) * 3, (False,) * 3)

    @staticmethod
    def from_params(params: ParamStore) -> ControlAllocator:
        return ControlAllocator(rotors_from_params(params), params.get_float("THR_MDL_FAC"))

    @property
    def n_motors(self) -> int:
        return self._n

    def _gain(self, vec: tuple[float, ...], sp: list[float], hi: float) -> float:
        """``computeDesaturationGain``: k_min + k_max over the saturated actuators."""
        k_min = 0.0
        k_max = 0.0
        for d, s in zip(vec, sp, strict=True):
            if -_EPS < d < _EPS:
                continue
            if s < 0.0:
                k = -s / d
            elif s > hi:
                k = (hi - s) / d
            else:
                continue
            if k < k_min:
                k_min = k
            if k > k_max:
                k_max = k
        return k_min + k_max

    def _desaturate(self, sp: list[float], vec: tuple[float, ...], increase_only: bool = False, hi: float = 1.0) -> list[float]:
        gain = self._gain(vec, sp, hi)
        if increase_only and gain < 0.0:
            return sp
        if gain != 0.0:
            sp = [s + gain * d for s, d in zip(sp, vec, strict=True)]
        gain = 0.5 * self._gain(vec, sp, hi)
        if increase_only and gain < 0.0:
            return sp
        if gain != 0.0:
            sp = [s + gain * d for s, d in zip(sp, vec, strict=True)]
        return sp

    def allocate(self, torque: V3, thrust_z: float) -> list[float]:
        """Relative rotor thrusts 0..1 (PX4 motor order) for a normalized torque and thrust z (FRD, <0 up)."""
        roll, pitch, yaw, tz = self._mix_cols
        t0, t1, t2 = torque
        sp = [r * t0 + p * t1 + z * thrust_z for r, p, z in zip(roll, pitch, tz, strict=True)]
        desaturated = False
        # every desaturation gain is 0 while no actuator is outside [0, 1]: skip them
        if min(sp) < 0.0 or max(sp) > 1.0:
            desaturated = True
            sp = self._desaturate(sp, tz, increase_only=True)
            sp = self._desaturate(sp, roll)
            sp = self._desaturate(sp, pitch)
        sp = [s + y * t2 for s, y in zip(sp, yaw, strict=True)]
        if min(sp) < 0.0 or max(sp) > 1.0:
            desaturated = True
            sp = self._desaturate(sp, yaw, hi=1.0 + _MINIMUM_YAW_MARGIN)
            sp = self._desaturate(sp, tz, increase_only=True)
            sp = [0.0 if not v > 0.0 else 1.0 if v > 1.0 else v for v in sp]
        if desaturated or not (math.isfinite(t0) and math.isfinite(t1) and math.isfinite(t2) and math.isfinite(thrust_z)):
            self._update_status(torque, thrust_z, sp)
        else:
            self.last_status = _ACHIEVED
        return sp

    def _update_status(self, torque: V3, thrust_z: float, u: list[float]) -> None:
        er, ep, ey, ez = self._e
        s = self._scale
        a0 = sum(e * v for e, v in zip(er, u, strict=True)) * s[0]
        a1 = sum(e * v for e, v in zip(ep, u, strict=True)) * s[1]
        a2 = sum(e * v for e, v in zip(ey, u, strict=True)) * s[2]
        a3 = sum(e * v for e, v in zip(ez, u, strict=True)) * s[3]
        u0, u1, u2 = torque[0] - a0, torque[1] - a1, torque[2] - a2
        if u0 * u0 + u1 * u1 + u2 * u2 < 1e-6:
            self.last_status = AllocatorStatus((u0, u1, u2), thrust_z - a3, True, _NO_SAT, _NO_SAT)
        else:
            self.last_status = AllocatorStatus(
                (u0, u1, u2), thrust_z - a3, False, (u0 > _EPS, u1 > _EPS, u2 > _EPS), (u0 < -_EPS, u1 < -_EPS, u2 < -_EPS))

    def allocated(self, u: list[float]) -> tuple[float, float, float, float]:
        """(roll, pitch, yaw torque, thrust z) the relative rotor thrusts ``u`` produce."""
        e = self._e
        s = self._scale
        return tuple(sum(e[r][i] * u[i] for i in range(self._n)) * s[r] for r in range(4))  # type: ignore[return-value]

    def motor_commands(self, u: list[float]) -> list[float]:
        """Relative thrusts -> motor commands through PX4's thrust model (THR_MDL_FAC)."""
        f = self.thr_mdl_fac
        if not 0.0 < f <= 1.0:
            return list(u)
        return [thrust_model(v, f) for v in u]
