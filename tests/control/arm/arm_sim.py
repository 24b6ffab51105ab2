"""Closed-loop simulation of an arm law on the servo-driven arm model (shared by the tests)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uamctl.control.arm.types import JointLaw, JointReference, JointState
from uamctl.model.arm_plant import ServoArm
from uamctl.references.lspb import Lspb

DT_S = 0.005  # seeds 003 and 004 sample at 5 ms
# Seed 002's disturbance shape [5 cos, 5 sin, 5 cos](ω_d t) scaled to our arm: 5 N on links of
# 3-5 kg (~17 % of the outer link's weight) becomes 0.05 N·m, ~17 % of the static gravity torque
# of joint 2 with the arm horizontal (0.3 N·m).
DIST_AMPLITUDE_NM = 0.05
DIST_OMEGA_RAD_S = 1.0


def seed002_disturbance(t_s: float, amplitude: float = DIST_AMPLITUDE_NM, omega: float = DIST_OMEGA_RAD_S) -> np.ndarray:
    c, s = np.cos(omega * t_s), np.sin(omega * t_s)
    return amplitude * np.array([c, s, c])


def pick_trajectory() -> Lspb:
    """Stowed-down to a reach-forward pose: yaw 90°, shoulder 90° (horizontal), elbow −90°, 4 s."""
    return Lspb([0.0, 0.0, 0.0], [np.pi / 2, np.pi / 2, -np.pi / 2], 4.0)


@dataclass
class Run:
    t: np.ndarray
    error: np.ndarray
    torque: np.ndarray
    sigma: np.ndarray

    @property
    def rms(self) -> np.ndarray:
        return np.sqrt((self.error**2).mean(axis=0))

    @property
    def iadu(self) -> np.ndarray:
        return np.abs(np.diff(self.torque, axis=0)).sum(axis=0)


def simulate(law: JointLaw, plant: ServoArm, trajectory: Lspb, duration_s: float = 5.0, *, disturbance=seed002_disturbance,
             measure=None, estimator=None, dt_s: float = DT_S) -> Run:
    """Error recorded at the sample instant, before the input is applied (ZOH over dt)."""
    n = plant.n_joints
    q, v = np.zeros(n), np.zeros(n)
    law.reset()
    ts, es, us, ss = [], [], [], []
    for k in range(int(round(duration_s / dt_s))):
        t = k * dt_s
        r = trajectory(t)
        q_meas = q if measure is None else measure(q)
        v_meas = v if estimator is None else estimator.update(q_meas, dt_s).velocity
        cmd = law.update(JointState(q_meas, v_meas), JointReference(r.position_rad, r.velocity_rad_s, r.acceleration_rad_s2), dt_s)
        ts.append(t)
        es.append(r.position_rad - q)
        us.append(cmd.torque_nm)
        ss.append(law.status().sliding_variable)
        q, v = plant.step(q, v, cmd.torque_nm, dt_s, disturbance(t) if disturbance is not None else 0.0)
    return Run(np.array(ts), np.array(es), np.array(us), np.array(ss))
