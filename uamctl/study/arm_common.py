"""What the arm studies (Mobman-NTSMC, González-Rodríguez 2022 and Barghandan 2023) share: the plant they run on, the loop, the figures.

**Plant.** :class:`MujocoArm` is the SITL's own MuJoCo model of the vehicle
(:func:`sitl.physics.mjcf.build_mjcf`) with the vehicle body welded to the world (its free joint
removed) and contacts off, so the arm swings under a still body: the physics the laws will meet,
with the DC-motor servo actuators native to the model (``τ = Kt n/R · V − back-EMF``, armature,
damping), integrated by MuJoCo at 1 ms under a 5 ms zero-order-hold control. The laws use
:class:`uamctl.model.arm_plant.ServoArm` (the closed-form model) as their *model*, so every
study is model-vs-physics, and model errors (link mass/inertia scale, an unknown payload) are
applied to the MuJoCo model only.

**Loop.** :func:`run_arm` samples the plant every ``dt_s``: the law sees the measured position
(optionally quantised to the XL430's 4096 ticks or with Gaussian noise) and a velocity that is
either the true one or an estimator's, its voltage is held for ``dt_s``. The *true* error
``q_d − q`` is what the metrics score.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from uamctl.control.arm.types import JointLaw, JointReference, JointState
from uamctl.model.vehicle import Vehicle
from uamctl.study.base import save_figure

F64 = NDArray[np.float64]
Reference = Callable[[float], tuple[F64, F64, F64]]
Disturbance = Callable[[float], F64]
DT_S = 0.005  # González-Rodríguez 2022 and Barghandan 2023 sample at 5 ms
ARM_BODIES = ("link_base", "link_upper_arm", "link_forearm", "wrist", "jaw")


class MujocoArm:
    """The SITL's MuJoCo arm on a fixed base: ``reset(q0)``, ``advance(u_nm, d_nm, dt_s)``.

    ``mass_scale`` scales every arm body's mass and inertia (Mobman-NTSMC's structure uncertainty);
    ``payload_kg`` is a point mass at the TCP (the same point :meth:`ArmGeometry.with_payload`
    uses), merged into the forearm body's inertial.
    """

    def __init__(self, vehicle: Vehicle, *, mass_scale: float = 1.0, payload_kg: float = 0.0,
                 timestep_s: float = 0.001) -> None:
        import mujoco

        from sitl.physics.mjcf import build_mjcf
        from uamctl.model.kinematics import ArmGeometry
        from uamctl.model.servo_motor import MotorConstants

        if not (mass_scale > 0 and math.isfinite(mass_scale)):
            raise ValueError(f"mass_scale must be positive, got {mass_scale!r}")
        if not (payload_kg >= 0 and math.isfinite(payload_kg)):
            raise ValueError(f"payload_kg must be >= 0, got {payload_kg!r}")
        self._mj = mujoco
        xml = build_mjcf(vehicle, payload=False, timestep_s=timestep_s)
        xml, n_sub = re.subn(r"<freejoint name=\"vehicle_free\"\s*/>", "", xml)
        if n_sub != 1:
            raise RuntimeError("mjcf: the vehicle's free joint was not found (the MJCF builder changed)")
        xml = xml.replace(' sleep="never"', "")  # a sleep policy is only allowed on movable roots
        m = mujoco.MjModel.from_xml_string(xml)
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
        for name in ARM_BODIES:
            b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)
            m.body_mass[b] *= mass_scale
            m.body_inertia[b] *= mass_scale
        if payload_kg > 0:
            tcp_frd = ArmGeometry.from_vehicle(vehicle).tcp_link_m
            self._merge_point_mass(m, "link_forearm", payload_kg, np.array([tcp_frd[0], -tcp_frd[1], -tcp_frd[2]]))
        self.model = m
        self.data = mujoco.MjData(m)
        self.n_joints = len(vehicle.arm.links)
        self._qadr = np.array([m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"joint{k}")]
                               for k in range(1, self.n_joints + 1)])
        self._dadr = np.array([m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, f"joint{k}")]
                               for k in range(1, self.n_joints + 1)])
        self._act = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_ACTUATOR, f"servo{k}")
                              for k in range(1, self.n_joints + 1)])
        motor = MotorConstants.from_vehicle(vehicle)
        self.torque_per_volt_nm_v = motor.torque_per_volt_nm_v
        self.supply_v = motor.supply_v
        self.timestep_s = float(m.opt.timestep)

    def _merge_point_mass(self, m: Any, body: str, mass_kg: float, pos: F64) -> None:
        mj = self._mj
        b = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, body)
        m0, c0 = float(m.body_mass[b]), np.array(m.body_ipos[b])
        rot = np.empty(9)
        mj.mju_quat2Mat(rot, np.array(m.body_iquat[b]))
        r = rot.reshape(3, 3)
        i0 = r @ np.diag(m.body_inertia[b]) @ r.T
        mt = m0 + mass_kg
        c = (m0 * c0 + mass_kg * pos) / mt

        def shift(mass: float, d: F64) -> F64:
            return mass * (float(d @ d) * np.eye(3) - np.outer(d, d))

        inertia = i0 + shift(m0, c0 - c) + shift(mass_kg, pos - c)
        w, v = np.linalg.eigh(inertia)
        if np.linalg.det(v) < 0:
            v[:, 0] = -v[:, 0]
        quat = np.empty(4)
        mj.mju_mat2Quat(quat, v.reshape(-1))
        m.body_mass[b], m.body_ipos[b], m.body_inertia[b], m.body_iquat[b] = mt, c, np.maximum(w, 1e-12), quat

    def reset(self, q0_rad: F64) -> None:
        self._mj.mj_resetData(self.model, self.data)
        self.data.qpos[self._qadr] = q0_rad
        self._mj.mj_forward(self.model, self.data)

    @property
    def q(self) -> F64:
        return np.array(self.data.qpos[self._qadr])

    @property
    def v(self) -> F64:
        return np.array(self.data.qvel[self._dadr])

    def advance(self, u_nm: F64, d_nm: F64, dt_s: float) -> None:
        """Hold motor torque ``u`` (as the voltage ``u/(Kt n/R)``, clamped at the supply by the
        actuator's ctrlrange) and external joint torque ``d`` for ``dt_s``."""
        self.data.ctrl[self._act] = np.asarray(u_nm, dtype=float) / self.torque_per_volt_nm_v
        self.data.qfrc_applied[self._dadr] = d_nm
        self._mj.mj_step(self.model, self.data, nstep=max(1, int(round(dt_s / self.timestep_s))))


class JointPlant(Protocol):
    """What :func:`run_arm` drives: :class:`MujocoArm`, or a paper's own plant
    (:class:`uamctl.study.plant_stewart.StewartMujoco`)."""

    n_joints: int

    @property
    def q(self) -> F64: ...

    @property
    def v(self) -> F64: ...

    def reset(self, q0: F64) -> None: ...

    def advance(self, u: F64, d: F64, dt_s: float) -> None: ...


@dataclass(frozen=True, slots=True)
class ArmTrace:
    t_s: F64
    q_des_rad: F64
    q_rad: F64
    error_rad: F64            # true q_d − q
    torque_nm: F64            # the law's motor torque (after its own clamp)
    voltage_v: F64
    saturated: NDArray[np.bool_]
    velocity_error_rad_s: F64  # estimate − true (zero without an estimator)
    finite: bool
    velocity_rad_s: F64        # true joint velocity (what vibration metrics score)


def run_arm(law: JointLaw, plant: JointPlant, reference: Reference, duration_s: float, *,
            dt_s: float = DT_S, q0_rad: F64 | None = None, disturbance: Disturbance | None = None,
            measure: Callable[[F64], F64] | None = None, estimator: Any = None,
            filtered_position: bool = False) -> ArmTrace:
    """``filtered_position``: the law sees the estimator's position as well as its velocity."""
    n = plant.n_joints
    steps = max(2, int(round(duration_s / dt_s)))  # the metrics need two samples, whatever --scale says
    r0 = reference(0.0)[0]
    plant.reset(r0 if q0_rad is None else np.asarray(q0_rad, dtype=float))
    law.reset()
    if estimator is not None:
        estimator.reset()
    t: F64 = np.arange(steps, dtype=float) * float(dt_s)
    qd_, q_, e_, u_, v_, ve_, w_ = (np.zeros((steps, n)) for _ in range(7))
    sat = np.zeros((steps, n), dtype=bool)
    zero = np.zeros(n)
    finite = True
    for k in range(steps):
        tk = float(t[k])
        pos, vel, acc = reference(tk)
        q, v = plant.q, plant.v
        q_meas = q if measure is None else measure(q)
        if estimator is None:
            v_meas = v
        else:
            est = estimator.update(q_meas, dt_s)
            v_meas = est.velocity
            if filtered_position:
                q_meas = est.position
        cmd = law.update(JointState(q_meas, v_meas), JointReference(pos, vel, acc), dt_s)
        qd_[k], q_[k], e_[k], u_[k], v_[k], sat[k], ve_[k], w_[k] = (pos, q, pos - q, cmd.torque_nm, cmd.voltage_v, cmd.saturated,
                                                                      v_meas - v, v)
        plant.advance(cmd.torque_nm, zero if disturbance is None else disturbance(tk), dt_s)
        if not (np.all(np.isfinite(plant.q)) and np.all(np.isfinite(plant.v))):
            finite = False
            n_kept = k + 1
            return ArmTrace(t[:n_kept], qd_[:n_kept], q_[:n_kept], e_[:n_kept], u_[:n_kept], v_[:n_kept],
                            sat[:n_kept], ve_[:n_kept], finite, w_[:n_kept])
    return ArmTrace(t, qd_, q_, e_, u_, v_, sat, ve_, finite, w_)


def per_joint(x: Any) -> F64:
    """A metric's value as a per-joint array (the metrics return a float for 1-D input)."""
    return np.atleast_1d(np.asarray(x, dtype=float))


def gains_file_laws(gains_path: Path | None, allowed: tuple[str, ...],
                    suffix: str = "gains file") -> dict[str, tuple[str, dict[str, Any]]]:
    """``{"<law> (<suffix>)": (law, gains)}`` for each ``[arm.<law>]`` table of a gains TOML
    (``uamctl study --gains``, e.g. written by ``uamctl tune``) whose law the study runs.
    Each table is validated on load (:func:`uamctl.control.registry.load_gains_file`)."""
    if gains_path is None:
        return {}
    from uamctl.config.schema import ConfigError, load_toml
    from uamctl.control.registry import load_gains_file

    raw, source = load_toml(gains_path, "gains file")
    tables = raw.get("arm", {})
    if not isinstance(tables, dict):
        raise ConfigError(f"{source}: [arm] must be a table")
    out: dict[str, tuple[str, dict[str, Any]]] = {}
    for law, table in tables.items():
        g = load_gains_file(gains_path, "arm", law)  # validates every table, also those this study does not run
        if law in allowed:
            out[f"{law} ({suffix})"] = (law, {f: getattr(g, f) for f in table})
    return out


def lspb_reference(traj: Any) -> Reference:
    def ref(t: float) -> tuple[F64, F64, F64]:
        s = traj(t)
        return s.position_rad, s.velocity_rad_s, s.acceleration_rad_s2
    return ref


def out_and_back(q0: F64, qf: F64, tf_s: float, hold_s: float) -> Reference:
    """LSPB from ``q0`` to ``qf`` in ``tf_s``, hold ``hold_s``, LSPB back: a pick-and-place."""
    from uamctl.references.lspb import Lspb

    go, back = Lspb(q0, qf, tf_s), Lspb(qf, q0, tf_s)
    t_back = tf_s + hold_s

    def ref(t: float) -> tuple[F64, F64, F64]:
        s = go(t) if t < t_back else back(t - t_back)
        return s.position_rad, s.velocity_rad_s, s.acceleration_rad_s2
    return ref


def plot_traces(path: Path, title: str, traces: dict[str, ArmTrace], *, joints: int = 3) -> Path:
    """The papers' figure: per joint, tracking (desired and each law), error, control input."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, joints, figsize=(4.2 * joints, 8.5), sharex=True, squeeze=False)
    first = next(iter(traces.values()))
    for j in range(joints):
        axes[0, j].plot(first.t_s, np.degrees(first.q_des_rad[:, j]), "k--", lw=1.2, label="desired")
        for name, tr in traces.items():
            axes[0, j].plot(tr.t_s, np.degrees(tr.q_rad[:, j]), lw=0.9, label=name)
            axes[1, j].plot(tr.t_s, np.degrees(tr.error_rad[:, j]), lw=0.9, label=name)
            axes[2, j].plot(tr.t_s, tr.voltage_v[:, j], lw=0.6, label=name)
        axes[0, j].set_title(f"joint {j + 1}")
        axes[0, j].set_ylabel("q (deg)")
        axes[1, j].set_ylabel("e = q_d − q (deg)")
        axes[2, j].set_ylabel("input (V)")
        axes[2, j].set_xlabel("t (s)")
        for a in axes[:, j]:
            a.grid(True, lw=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.07, top=0.92, wspace=0.3, hspace=0.12)  # tight_layout costs seconds
    return save_figure(fig, path, dpi=90)


def plot_deviation(path: Path, title: str, pairs: dict[str, tuple[ArmTrace, ArmTrace]], *, joints: int = 3) -> Path:
    """Disturbed-minus-nominal tracking error per joint (UAM-GFTSMC 2022's robustness view)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, joints, figsize=(4.2 * joints, 3.4), squeeze=False)
    for j in range(joints):
        ax = axes[0, j]
        for name, (dist, nom) in pairs.items():
            n = min(dist.t_s.size, nom.t_s.size)
            ax.plot(dist.t_s[:n], np.degrees(dist.error_rad[:n, j] - nom.error_rad[:n, j]), lw=0.9, label=name)
        ax.set_title(f"joint {j + 1}")
        ax.set_xlabel("t (s)")
        ax.set_ylabel("e_dist − e_nom (deg)")
        ax.grid(True, lw=0.3)
    axes[0, 0].legend(fontsize=7)
    fig.suptitle(title, fontsize=10)
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.16, top=0.84, wspace=0.3)
    return save_figure(fig, path, dpi=90)
