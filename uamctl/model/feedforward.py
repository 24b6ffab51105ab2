"""The arm's effect on the flight laws, in their contract's terms (``uamctl.control.types``).

The flight laws control the body origin (the airframe CoM) with the flying mass ``m_tot`` (body
+ gear + arm + payload) and cancel a known matched disturbance. From the body's Newton-Euler
equations with the arm's reaction wrench ``(F_arm, τ_arm)`` (:meth:`ArmDynamics.reaction_wrench`,
gravity included):

* translation ``m_b a_cb = F_T + m_b g + F_arm`` (``a_cb`` the airframe CoM's acceleration, off
  the origin by the landing gear's ``c_b``). Writing ``F_arm = −m_arm (a − g) + F_dyn,arm``, where
  ``F_dyn,arm = −Σ m_i (α×r_i + ω×(ω×r_i) + 2ω×ṙ_i + r̈_i)`` is the arm's motion relative to the
  body, gives ``m_tot a = F_T + m_tot g + F_dyn`` with ``F_dyn = F_dyn,arm − m_b (α×c_b +
  ω×(ω×c_b))``: the law's thrust conversion with ``m_tot`` holds exactly when
  ``disturbance_acceleration_ned_m_s2 = R F_dyn / m_tot``. At rest it is zero (the arm's weight
  is in ``m_tot g``), whatever the pose.
* rotation about the origin ``J_o α + ω×J_o ω = τ_T + τ_arm + c_b × m_b (g_frd − a_frd)``:
  ``disturbance_torque_frd_nm = τ_arm + c_b × m_b (g_frd − a_frd)``, the arm's reaction torque
  (its weight's moment about the origin — the CoM shift — plus its dynamics) and the moment of
  the airframe's own weight when its CoM (landing gear) is off the origin. ``J_o`` is
  :attr:`BaseInertia.inertia_kg_m2` (airframe + gear about the origin): the inertia an attitude
  law should use.

Both equations are checked against the whole-vehicle Lagrangian model (tests/model).
One Newton-Euler pass (``a``/``g`` enter linearly and are added in closed form).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uamctl.model.dynamics import ArmDynamics, BaseInertia
from uamctl.model.vehicle import GRAVITY_M_S2, Vehicle

F64 = NDArray[np.float64]


def quat_to_rotation(q_wxyz: ArrayLike) -> F64:
    """Unit quaternion (w, x, y, z), body → NED, to the rotation matrix (normalised first)."""
    w, x, y, z = np.asarray(q_wxyz, dtype=float) / np.linalg.norm(q_wxyz)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


@dataclass(frozen=True, slots=True, eq=False)
class ArmFeedForward:
    disturbance_acceleration_ned_m_s2: tuple[float, float, float]
    disturbance_torque_frd_nm: tuple[float, float, float]
    reaction_force_frd_n: F64
    """Full arm reaction force on the body (weight included), FRD."""
    reaction_torque_frd_nm: F64
    """Full arm reaction torque about the body origin, FRD."""
    com_offset_frd_m: F64
    """Whole-vehicle CoM relative to the body origin."""


class ArmFeedForwardModel:
    def __init__(self, vehicle: Vehicle, payload_kg: float = 0.0) -> None:
        self.arm = ArmDynamics.from_vehicle(vehicle, payload_kg=payload_kg)
        self.base = BaseInertia.from_vehicle(vehicle)
        self.arm_mass_kg = self.arm.geometry.mass_kg
        self.total_mass_kg = self.base.mass_kg + self.arm_mass_kg
        self._g = np.array([0.0, 0.0, GRAVITY_M_S2])
        self._base_moment = self.base.mass_kg * self.base.com_frd_m
        self._vehicle = vehicle
        self.payload_kg = payload_kg

    def with_payload(self, payload_kg: float) -> ArmFeedForwardModel:
        return ArmFeedForwardModel(self._vehicle, payload_kg)

    def evaluate(
        self,
        q_rad: ArrayLike,
        qd_rad_s: ArrayLike,
        qdd_rad_s2: ArrayLike,
        q_wxyz: ArrayLike,
        omega_frd_rad_s: ArrayLike = (0.0, 0.0, 0.0),
        alpha_frd_rad_s2: ArrayLike = (0.0, 0.0, 0.0),
        accel_ned_m_s2: ArrayLike = (0.0, 0.0, 0.0),
    ) -> ArmFeedForward:
        """``accel_ned_m_s2``: the body origin's acceleration (the commanded one is fine)."""
        r = quat_to_rotation(q_wxyz)
        zero = (0.0, 0.0, 0.0)
        _tau, f_body_on_arm, n_body_on_arm, mc = self.arm._rnea(
            q_rad, qd_rad_s, qdd_rad_s2, zero, omega_frd_rad_s, alpha_frd_rad_s2, zero
        )
        # The airframe's own CoM (landing gear) is off the origin: its centripetal and tangential
        # acceleration is a disturbance to a law that puts the mass at the origin, too.
        w = np.asarray(omega_frd_rad_s, dtype=float)
        al = np.asarray(alpha_frd_rad_s2, dtype=float)
        cb = self.base.com_frd_m
        f_base = -self.base.mass_kg * (np.cross(al, cb) + np.cross(w, np.cross(w, cb)))
        f_dyn = -f_body_on_arm + f_base
        n_dyn = -n_body_on_arm
        a_rel_g = r.T @ (np.asarray(accel_ned_m_s2, dtype=float) - self._g)  # (a − g) in FRD
        mc_arr = np.array(mc)
        force = -f_body_on_arm - self.arm_mass_kg * a_rel_g
        torque = n_dyn - np.cross(mc_arr, a_rel_g)
        dist_torque = torque - np.cross(self._base_moment, a_rel_g)
        d_acc = r @ f_dyn / self.total_mass_kg
        com = (mc_arr + self._base_moment) / self.total_mass_kg
        return ArmFeedForward(
            (float(d_acc[0]), float(d_acc[1]), float(d_acc[2])),
            (float(dist_torque[0]), float(dist_torque[1]), float(dist_torque[2])),
            force, torque, com,
        )
