"""Controllers the flight core calls each cycle: state + reference → a setpoint for PX4.

* :class:`Px4PositionController` — SET_POSITION_TARGET_LOCAL_NED for PX4's own position control
  (``control.mode = "px4_position"``).
* :class:`LawController` — uamctl's laws (``control.mode = "laws"``): position law → acceleration
  → thrust + attitude (``uamctl.control.thrust``) → attitude law → body rates
  (``uamctl.control.rate_command``) → SET_ATTITUDE_TARGET (type_mask 128).

The glue duties (as PX4's ``MulticopterRateControl::Run()`` does them) live here: clamp ``dt``, reset on (re-)entry, guard non-finite
output, apply the safety clamps (thrust and rate limits) before the command leaves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uamctl.control.rotation import euler_from_quat
from uamctl.control.thrust import acceleration_to_thrust, attitude_reference_from_setpoint
from uamctl.control.torque_feedforward import TorqueHighPass
from uamctl.control.torque_feedforward import (
    px4_rate_integral_time_s as px4_rate_integral_time_s_of,
)
from uamctl.control.types import (
    ZERO3,
    AttitudeState,
    LawStatus,
    PositionReference,
    TranslationalState,
    Vec3,
)
from uamctl.estimation.fusion import FusedState
from uamctl.flight.safety import SafetyConfig
from uamctl.flight.types import (
    AttitudeSetpoint,
    PositionSetpoint,
    RateSetpoint,
    Setpoint,
    SetpointKind,
)
from uamctl.model.feedforward import arm_gravity_torque_frd_nm
from uamctl.model.vehicle import Vehicle


def yaw_of(q_wxyz: np.ndarray) -> float:
    """Heading (rad) of an estimated attitude (ZYX yaw, ``uamctl.control.rotation``)."""
    w, x, y, z = q_wxyz.tolist()
    return euler_from_quat((w, x, y, z))[2]


def level_attitude(yaw_rad: float, thrust_norm: float) -> AttitudeSetpoint:
    """Level attitude at heading ``yaw_rad`` with ``thrust_norm``: the safe setpoint when no
    estimate or law can be trusted (PX4's own attitude loop levels the vehicle; no position)."""
    return AttitudeSetpoint((math.cos(0.5 * yaw_rad), 0.0, 0.0, math.sin(0.5 * yaw_rad)), thrust_norm)


def setpoint_finite(sp: Setpoint) -> bool:
    """Every number this setpoint would put on the wire is finite, and no guard replaced one."""
    if isinstance(sp, PositionSetpoint):
        vals: tuple[float, ...] = (*sp.position_ned_m, sp.yaw_rad, *(sp.velocity_ned_m_s or ()))
    elif isinstance(sp, RateSetpoint):
        if sp.replaced_nonfinite:
            return False
        vals = (*sp.rates_frd_rad_s, sp.thrust_norm)
    else:
        vals = (*sp.q_wxyz, sp.thrust_norm)
    return all(math.isfinite(v) for v in vals)


@dataclass
class ControlStats:
    updates: int = 0
    saturated: int = 0
    nonfinite_replaced: int = 0


class Px4PositionController:
    """PX4's own position control: the reference as a position target. PX4 estimates its hover
    thrust and rejects the arm's disturbance itself, so the arm and payload inputs of
    :class:`~uamctl.flight.core.Controller` have nothing to act on here."""

    kind = SetpointKind.POSITION
    arm_ff: tuple[Vec3, Vec3] | None = None

    def __init__(self) -> None:
        self.stats = ControlStats()

    def reset(self) -> None:
        pass

    def set_in_air(self, in_air: bool) -> None:
        pass

    def set_carried_mass(self, extra_kg: float) -> None:
        pass

    def set_arm_com(self, com_frd_m: Vec3 | None, arm_mass_kg: float) -> None:
        pass

    def set_arm_feedforward(self, acceleration_ned_m_s2: Vec3 | None, torque_frd_nm: Vec3 = ZERO3) -> None:
        pass

    def idle(self, state: FusedState) -> Setpoint:
        p = state.position_ned_m
        return PositionSetpoint((float(p[0]), float(p[1]), float(p[2])), yaw_rad=yaw_of(state.q_wxyz))

    def update(self, state: FusedState, ref: PositionReference, dt_s: float) -> Setpoint:
        self.stats.updates += 1
        return PositionSetpoint(ref.position_ned_m, yaw_rad=ref.yaw_rad, velocity_ned_m_s=ref.velocity_ned_m_s)

    def law_status(self) -> tuple[LawStatus, LawStatus] | None:
        return None   # PX4's controllers run on the Pixhawk: nothing of ours to report

    @property
    def safe_thrust_norm(self) -> float | None:
        return None   # PX4 holds position itself: the safe setpoint is a position target


def clamp_rates(sp: RateSetpoint, safety: SafetyConfig, in_flight: bool) -> RateSetpoint:
    """Apply rate and thrust limits; replace non-finite numbers by a safe level command."""
    rates = sp.rates_frd_rad_s
    thrust = sp.thrust_norm
    replaced = False
    if not all(math.isfinite(r) for r in rates):
        rates, replaced = (0.0, 0.0, 0.0), True
    if not math.isfinite(thrust):
        thrust, replaced = (safety.min_thrust_norm if in_flight else 0.0), True
    lim = safety.max_rate_command_rad_s
    clamped = (min(max(rates[0], -lim), lim), min(max(rates[1], -lim), lim), min(max(rates[2], -lim), lim))
    lo = safety.min_thrust_norm if in_flight else 0.0
    t = min(max(thrust, lo), safety.max_thrust_norm)
    sat = sp.saturated or clamped != tuple(rates) or t != thrust
    return RateSetpoint(clamped, t, saturated=sat, replaced_nonfinite=replaced or sp.replaced_nonfinite)


class LawController:
    """uamctl's laws: position law → thrust + attitude → attitude law → body rates (type_mask 128).

    Hover thrust: PX4's hover-thrust EKF (``HoverThrustEstimator``) seeded from the vehicle's
    mass through the thrust curve, updated only while PX4 reports the vehicle in the air (on the
    ground the gear carries part of the weight and the filter would learn a wrong value), and
    only once per new local-position sample with that sample's ``dt`` (PX4 runs it at the
    local-position rate; its variance grows by Q·dt², so running it at the 250 Hz control rate
    would make it respond several times slower than designed).

    Arm feed-forward: :meth:`set_arm_feedforward` (the full arm coupling of
    ``uamctl.model.feedforward``, evaluated by the flight core at the arm cycle rate and held
    between) enters both laws as their known disturbance; without it, :meth:`set_arm_com` gives
    the attitude law the arm weight's torque only.

    WARNING (measured by the flight studies, uamctl/study/flight_sitl.py): a *static*
    torque feed-forward sent through the ω + τ_r·α rate conversion becomes a constant body-rate
    setpoint offset τ_r·J⁻¹·τ_ff that PX4's rate loop follows on top of its own integrator (which
    already cancels a static torque): the disturbed seed-000 square then pitches ±60° (robustness
    deviation 0.94 m with it, 0.07 m without). Verify any torque feed-forward on that flight
    (`uamctl study seed000-square`) before enabling it by default.
    """

    kind = SetpointKind.RATES

    def __init__(self, position_law: str, attitude_law: str, vehicle: Vehicle, *,
                 gains_file: str = "", tilt_max_rad: float = math.radians(35.0),
                 thrust_max_norm: float = 0.9,
                 px4_rate_integral_time_s: tuple[float, float, float] | None = None) -> None:
        """``px4_rate_integral_time_s``: PX4's MC_*RATE_P / MC_*RATE_I per axis (default: PX4's
        defaults, as ``uamctl.control.pid_attitude``); the arm torque feed-forward's high-pass."""
        from uamctl.control.rate_command import RateCommandConverter
        from uamctl.control.registry import load_gains_file, make_attitude_law, make_position_law
        from uamctl.control.thrust import (
            HoverThrustEstimator,
            HoverThrustEstimatorParams,
            ThrustConversionGains,
            ThrustCurve,
        )

        pg = load_gains_file(gains_file, "position", position_law) if gains_file else None
        ag = load_gains_file(gains_file, "attitude", attitude_law) if gains_file else None
        self.position_law = make_position_law(position_law, pg)
        self.attitude_law = make_attitude_law(attitude_law, ag)
        self.curve = ThrustCurve.from_vehicle(vehicle)
        self.conversion = ThrustConversionGains(tilt_max_rad=tilt_max_rad, thrust_max_norm=thrust_max_norm)
        self.mass_kg = float(vehicle.total_mass_kg)
        self.base_mass_kg = self.mass_kg
        hover = min(max(self.curve.hover_thrust_norm(self.mass_kg), 0.15), 0.85)
        self.hte = HoverThrustEstimator(HoverThrustEstimatorParams(hover_thrust_initial=hover))
        self.rates = RateCommandConverter()
        self.in_air = False
        self.arm_com: tuple[Vec3, float] | None = None
        self.arm_ff: tuple[Vec3, Vec3] | None = None
        if px4_rate_integral_time_s is None:
            from uamctl.control.pid_attitude import PidAttitudeGains

            pidg = PidAttitudeGains()
            px4_rate_integral_time_s = px4_rate_integral_time_s_of(pidg.rate_p, pidg.rate_i)
        self.torque_high_pass = TorqueHighPass(px4_rate_integral_time_s)
        self._last_position_sample_s = math.nan
        self.hte_updates = 0
        self.stats = ControlStats()
        self._last_thrust_up = 0.0
        self.attitude_target_q_wxyz: tuple[float, float, float, float] | None = None
        """The attitude the attitude law tracked in the last update (for the flight log)."""

    def reset(self) -> None:
        self.torque_high_pass.reset()
        self.position_law.reset()
        self.attitude_law.reset()
        self.rates.reset()

    def law_status(self) -> tuple[LawStatus, LawStatus] | None:
        """(position law, attitude law) internals of the last update, for live telemetry."""
        return self.position_law.status(), self.attitude_law.status()

    def set_in_air(self, in_air: bool) -> None:
        self.in_air = in_air

    @property
    def safe_thrust_norm(self) -> float:
        """The hover-thrust estimate (the safe level setpoint's thrust)."""
        return float(self.hte.hover_thrust_norm)

    def set_arm_com(self, com_frd_m: Vec3 | None, arm_mass_kg: float) -> None:
        """Arm CoM (body FRD, relative to the body origin) for the gravity-torque feed-forward."""
        self.arm_com = None if com_frd_m is None else (com_frd_m, arm_mass_kg)

    def set_arm_feedforward(self, acceleration_ned_m_s2: Vec3 | None, torque_frd_nm: Vec3 = ZERO3) -> None:
        """The arm's coupling (``ArmFeedForward.disturbance_acceleration_ned_m_s2`` /
        ``disturbance_torque_frd_nm``; the torque includes the arm weight's moment). ``None``
        clears it (back to :meth:`set_arm_com`'s gravity torque, if any). Non-finite values are
        refused here (they would reach the wire through the laws)."""
        if acceleration_ned_m_s2 is None:
            self.arm_ff = None
            return
        vals = (*acceleration_ned_m_s2, *torque_frd_nm)
        if not all(math.isfinite(x) for x in vals):
            raise ValueError(f"arm feed-forward not finite: {vals}")
        a, t = acceleration_ned_m_s2, torque_frd_nm
        self.arm_ff = ((float(a[0]), float(a[1]), float(a[2])), (float(t[0]), float(t[1]), float(t[2])))

    def set_carried_mass(self, extra_kg: float) -> None:
        """A known mass grasped (or released): rescale the hover-thrust estimate at once."""
        new = self.base_mass_kg + extra_kg
        self.hte.rescale_mass(self.mass_kg, new, self.curve)
        self.mass_kg = new

    def idle(self, state: FusedState) -> RateSetpoint:
        return RateSetpoint((0.0, 0.0, 0.0), 0.0)

    def arm_torque_frd_nm(self, q_wxyz: tuple[float, float, float, float]) -> Vec3:
        """The arm's torque on the body for the attitude law: the full feed-forward's when the
        core gives one, else the arm weight's moment from its CoM (none without either). The
        reaction torque of the arm's own acceleration is only in the full one (it needs joint
        accelerations); without it the laws' integral terms take that part."""
        if self.arm_ff is not None:
            return self.arm_ff[1]
        if self.arm_com is None:
            return ZERO3
        return arm_gravity_torque_frd_nm(self.arm_com[0], self.arm_com[1], q_wxyz)

    def update(self, state: FusedState, ref: PositionReference, dt_s: float) -> RateSetpoint:
        # plain floats once: the laws are scalar code, numpy scalars would slow every operation
        p = tuple(state.position_ned_m.tolist())
        v = tuple(state.velocity_ned_m_s.tolist())
        q = tuple(state.q_wxyz.tolist())
        w = tuple(state.angular_velocity_frd_rad_s.tolist())
        pos_sample_s = state.time_s - state.position_age_s
        # a new sample (not float noise of now − age): at least 0.1 ms after the last one
        if not pos_sample_s - self._last_position_sample_s <= 1e-4:
            hte_dt = pos_sample_s - self._last_position_sample_s
            self._last_position_sample_s = pos_sample_s
            if self.in_air and state.imu_valid and 0.0 < hte_dt <= 0.2:
                self.hte.update(hte_dt, -float(state.acceleration_ned_m_s2[2]), self._last_thrust_up, v)
                self.hte_updates += 1
        ts = TranslationalState(p, v) if self.arm_ff is None else TranslationalState(p, v, self.arm_ff[0])
        arm_torque = self.arm_torque_frd_nm(q)
        acc = self.position_law.update(ts, ref, dt_s)
        tsp = acceleration_to_thrust(acc.acceleration_ned_m_s2, ref.yaw_rad, self.hte.hover_thrust_norm,
                                     self.curve, self.conversion)
        att_ref = attitude_reference_from_setpoint(tsp, ref.yaw_rate_rad_s)
        self.attitude_target_q_wxyz = att_ref.q_wxyz
        ast = AttitudeState(q, w, self.torque_high_pass.update(arm_torque, dt_s))
        aa = self.attitude_law.update(ast, att_ref, dt_s)
        rc = self.rates.update(ast, aa, dt_s)
        # vertical component of the thrust actually commanded (for the hover-thrust EKF)
        r22 = 1.0 - 2.0 * (q[1] * q[1] + q[2] * q[2])
        self._last_thrust_up = tsp.thrust_norm * r22
        sat = any(acc.saturated) or tsp.tilt_saturated or tsp.thrust_saturated or any(rc.saturated)
        self.stats.updates += 1
        self.stats.saturated += int(sat)
        self.stats.nonfinite_replaced += int(not (tsp.valid and rc.valid))
        return RateSetpoint(rc.body_rate_frd_rad_s, tsp.thrust_norm, saturated=sat,
                        replaced_nonfinite=not (tsp.valid and rc.valid))
