"""Tuning the flight laws on the flight plant: attitude laws on Messaoui 2023's step bounds,
position laws on a tracking objective, both through the PX4 emulation (``uamctl.study.flight_sitl``).

* :class:`AttitudeStepObjective` — from a hover at 2 m, the attitude law alone (altitude hold for
  the thrust, as the seed001 study) answers a simultaneous step of ``step_rad`` in roll, pitch and
  yaw; per axis, :func:`uamctl.analysis.step_response.step_objective` sums the normalised violations
  of settling ≤ 2 s, rise ≤ 4 s, overshoot ≤ 30 %, undershoot ≤ 5 % and the 1 − exp(−t/2) tolerance
  (Messaoui 2023 §4.1); then the paper's indices: ``J = 10·Σ violations + ISE/ISE_REF + IADU/IADU_REF``
  (ISE of the attitude error, IADU of the law's torque, each over the step response, normalised by
  fixed constants shared by every law so the comparison is fair). The violations dominate: a law
  meets the bounds first, then smooths and tightens.
* :class:`PositionTrackingObjective` — from the seed000 study's hover (0.5 m off the start point),
  the position law (+ IOHTC) flies ``mission`` (:data:`MISSIONS`: UAM-GFTSMC 2022's square or its
  spiral, the two paths the paper tuned separate gain tables for) for ``duration_s``;
  ``J = RMS_3D/RMS_REF + IADU/IADU_REF`` (the 3-D tracking error, and Σ|Δ(m·a_cmd)| for chattering).

A crash, a ground contact, a tilt past 80°, non-finite numbers, gains the law refuses: :data:`FAILED`.
Every evaluation starts from the same hover per seed: it is flown once per worker process (local
pool or Ray worker) and each evaluation continues from a forked copy
(:func:`uamctl.study.flight_sitl.fork_call`: the lockstep SITL is copied exactly, so this is the same
as flying the take-off again, with its seconds of CPU saved per evaluation).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from uamctl.analysis.step_response import StepBounds, step_objective
from uamctl.tune.closed_loop import FAILED_FITNESS

FAILED = FAILED_FITNESS
ISE_REF_RAD2_S = 0.05      # ISE of a 0.2 rad step settling in ~1 s is of this order (per 3 axes)
IADU_REF_NM = 50.0      # Σ|Δτ| of a 5 s step response through PX4 is tens of N·m
RMS_REF_M = 0.1
IADU_FORCE_REF_N = 200.0
TILT_CRASH_DEG = 80.0
MISSIONS = ("square", "spiral")   # the seed000 studies' paths (uamctl.references.square / .spiral)


@dataclass(frozen=True, slots=True)
class StepReference:
    """A step of the attitude reference at t = 0 from ``start`` to ``start + step`` (roll, pitch, yaw, rad)."""

    start_rad: tuple[float, float, float]
    step_rad: tuple[float, float, float]

    def target(self) -> tuple[float, float, float]:
        a, b = self.start_rad, self.step_rad
        return (a[0] + b[0], a[1] + b[1], a[2] + b[2])

    def sample(self, t_s: float):  # type: ignore[no-untyped-def]
        from uamctl.control.types import AttitudeReference

        return AttitudeReference.from_euler(self.target(), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0))


_HOVERS: dict[tuple[Any, ...], Any] = {}


def _from_hover(key: tuple[Any, ...], prepare: Callable[[], Any], fly: Callable[[Any], Any]) -> Any:
    """``fly(prepare())``, with the prepared hover kept per process and each fly in a forked child."""
    from uamctl.study.flight_sitl import fork_call

    if not hasattr(os, "fork"):
        prep = prepare()
        try:
            return fly(prep)
        finally:
            prep.close()
    prep = _HOVERS.get(key)
    if prep is None:
        prep = _HOVERS[key] = prepare()
    return fork_call(fly, prep)


def _tilt_deg(euler: np.ndarray) -> float:
    c = np.cos(euler[:, 0]) * np.cos(euler[:, 1])
    return float(np.degrees(np.arccos(np.clip(np.min(c), -1.0, 1.0))))


def _attitude_prepare(seed: int, height_m: float, yaw_rad: float):  # type: ignore[no-untyped-def]
    from uamctl.study.flight_sitl import FlightDisturbance, prepare_hover

    return prepare_hover((0.0, 0.0, -height_m), yaw_rad, disturbance=FlightDisturbance(), seed=seed,
                         height_above_ground=True)


@dataclass(frozen=True, slots=True)
class AttitudeStepObjective:
    law: str
    step_rad: tuple[float, float, float] = (0.2, -0.2, 0.3)
    duration_s: float = 5.0
    seeds: tuple[int, ...] = (0,)
    height_m: float = 2.0
    bounds: StepBounds = field(default_factory=StepBounds)

    def evaluate(self, gains: Mapping[str, Any], seed: int) -> dict[str, float]:
        """The step response's pieces for one seed: ``violations``, ``ise``, ``iadu``, ``J``."""
        from uamctl.config.schema import ConfigError
        from uamctl.control.registry import make_attitude_law

        try:
            make_attitude_law(self.law, dict(gains))
        except ConfigError:
            return {"J": FAILED}
        yaw0 = 0.0
        ref = StepReference((0.0, 0.0, yaw0), self.step_rad)

        def fly(prep):  # type: ignore[no-untyped-def]
            from uamctl.study.flight_sitl import fly_attitude

            return fly_attitude(prep, self.law, ref, self.duration_s, attitude_gains=dict(gains))

        f = _from_hover(("att", seed, self.height_m, yaw0), lambda: _attitude_prepare(seed, self.height_m, yaw0), fly)
        return self.score(f, ref)

    def score(self, f, ref: StepReference) -> dict[str, float]:  # type: ignore[no-untyped-def]
        from uamctl.analysis.metrics import iadu, ise

        eul = f.euler_rad
        if not (np.all(np.isfinite(eul)) and np.all(np.isfinite(f.torque_cmd_nm))) or not f.airborne \
                or _tilt_deg(eul) > TILT_CRASH_DEG:
            return {"J": FAILED}
        target = np.asarray(ref.target())
        v = 0.0
        for i in range(3):
            if self.step_rad[i] == 0.0:
                continue
            v += step_objective(f.t_s, eul[:, i], final=float(target[i]), initial=float(ref.start_rad[i]),
                                bounds=self.bounds)
        e = (eul - target + np.pi) % (2 * np.pi) - np.pi
        j_ise = float(np.sum(ise(f.t_s, e)))
        j_iadu = float(np.sum(iadu(f.t_s, f.torque_cmd_nm)))
        j = 10.0 * v + j_ise / ISE_REF_RAD2_S + j_iadu / IADU_REF_NM
        return {"J": j if math.isfinite(j) else FAILED, "violations": v, "ise": j_ise, "iadu": j_iadu}

    def __call__(self, gains: Mapping[str, Any]) -> float:
        return float(np.mean([self.evaluate(gains, s)["J"] for s in self.seeds]))


def _position_prepare(seed: int, mission: str, offset: tuple[float, float, float]):  # type: ignore[no-untyped-def]
    from uamctl.campaign.flight import _trajectory
    from uamctl.study.flight_sitl import FlightDisturbance, prepare_hover

    traj = _trajectory(mission)
    r0 = traj.sample(0.0)
    start = tuple(a + b for a, b in zip(r0.position_ned_m, offset, strict=True))
    return prepare_hover(start, r0.yaw_rad, disturbance=FlightDisturbance(), seed=seed)


@dataclass(frozen=True, slots=True)
class PositionTrackingObjective:
    law: str
    mission: str = "square"
    duration_s: float = 12.0
    seeds: tuple[int, ...] = (0,)
    attitude_law: str = "iohtc"
    initial_offset_ned_m: tuple[float, float, float] = (-0.5, -0.5, 0.5)

    def __post_init__(self) -> None:
        from uamctl.config.schema import ConfigError

        if self.mission not in MISSIONS:
            raise ConfigError(f"position tracking mission must be one of {', '.join(MISSIONS)}, got {self.mission!r}")
        if not (self.duration_s > 0 and math.isfinite(self.duration_s)):
            raise ConfigError(f"position tracking duration must be a positive number of seconds, got {self.duration_s!r}")

    def evaluate(self, gains: Mapping[str, Any], seed: int) -> dict[str, float]:
        from uamctl.campaign.flight import _trajectory
        from uamctl.config.schema import ConfigError
        from uamctl.control.registry import make_position_law

        try:
            make_position_law(self.law, dict(gains))
        except ConfigError:
            return {"J": FAILED}
        traj = _trajectory(self.mission)

        def fly(prep):  # type: ignore[no-untyped-def]
            from uamctl.study.flight_sitl import fly_position

            return fly_position(prep, self.law, traj, self.duration_s, attitude_law=self.attitude_law,
                                position_gains=dict(gains))

        f = _from_hover(("pos", seed, self.mission, self.initial_offset_ned_m),
                        lambda: _position_prepare(seed, self.mission, self.initial_offset_ned_m), fly)
        return self.score(f)

    def score(self, f) -> dict[str, float]:  # type: ignore[no-untyped-def]
        from uamctl.analysis.metrics import iadu

        err = f.position_ned_m - f.position_ref_ned_m
        if not np.all(np.isfinite(err)) or not f.airborne or _tilt_deg(f.euler_rad) > TILT_CRASH_DEG:
            return {"J": FAILED}
        rms = float(np.sqrt(np.mean(np.sum(err ** 2, axis=1))))
        j_iadu = float(np.sum(iadu(f.t_s, f.force_cmd_n)))
        j = rms / RMS_REF_M + j_iadu / IADU_FORCE_REF_N
        return {"J": j if math.isfinite(j) else FAILED, "rms_m": rms, "iadu": j_iadu}

    def __call__(self, gains: Mapping[str, Any]) -> float:
        return float(np.mean([self.evaluate(gains, s)["J"] for s in self.seeds]))
