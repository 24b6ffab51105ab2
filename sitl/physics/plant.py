"""The UAM plant: coupled quadrotor + arm multibody physics on MuJoCo, as a step function.

Public API (stable; the SITL runner ``sitl/simulator.py`` and tests use only this)::

    plant = Plant(vehicle, *, timestep_s=0.001, seed=0, disturbances=None,  # None = Disturbances()
                  mount="free", stand_height_m=1.5,   # "gimbal": on a gimbal test stand
                  stand_friction_nm=0.02)             # the stand's bearing friction
    plant.reset(position_ned_m=(0, 0, 0), yaw_rad=0.0, joint_rad=None)  # None = home pose
    plant.set_motor_commands(u, armed=True)     # (4,) normalized 0..1, PX4 order 0 FR 1 RL 2 FL 3 RR
    plant.set_servo_voltages(v)                 # (n_servos,) terminal volts, servo-ID order
    plant.advance(n_steps)                      # n native MuJoCo steps, inputs held
    plant.truth() -> sitl.types.TruthState      # NED/FRD ground truth now
    plant.time_s                                # SITL time since reset (s)
    plant.timestep_s, plant.n_servos, plant.servo_ids
    plant.servo_positions_rad(), plant.servo_velocities_rad_s()   # (n_servos,) output shafts
    plant.servo_torques_nm()                    # (n_servos,) motor torque each servo applies
    # faults and disturbances, at any time (take effect at the next advance):
    plant.set_wind(wind_ned_m_s, gust_sigma_m_s=None, gust_time_constant_s=None)
    plant.fail_motor(i, thrust_scale=0.0)       # thrust loss of one motor (1.0 = restore)
    plant.set_joint_load(servo_index, torque_nm)  # external torque on one servo output (stall)
    plant.set_point_mass(slot, mass_kg, position_frd_m)  # mass on the frame (slots: config + 2),
                                                # folded into the airframe body's inertial
    plant.set_model_error(mass_scale=None, inertia_scale=None, thrust_scale=None)
    plant.attach_payload()  /  plant.release_payload()   # a grasp done / undone by fiat
    plant.payload_attached, plant.on_ground(), plant.total_mass_kg(), plant.wind_ned_m_s
    plant.rotor_thrust_n()
    plant.model, plant.data                     # the MuJoCo objects (read-only for others)
    hover_command(vehicle, extra_mass_kg=0.0, thrust_scale=1.0) -> u   # equal-motor hover command
    thrust_fraction(u, curve_quadratic, idle, armed) -> T/Tmax          # the ESC + rotor curve

Errors: a wrong-shaped or non-finite input, an out-of-range index or a reset pose outside the
joint limits or through the floor is the caller's bug and raises ``ValueError`` naming it.

Servo order ("servo-ID order"): the arm joints as listed in the vehicle file (joint 1 yaw,
joints 2-3 pitch; IDs 1, 2, 3 in the default vehicle) then the gripper (ID 4). A joint servo's
output angle *is* its joint angle (0 = arm straight down; 0 rad = Dynamixel tick 2048); the
gripper servo's output angle maps to the finger gap as in ``sitl.physics.mjcf.gripper_geometry``.

Step-function design (python-control's ``updfcn(t, x, u, params)`` shape): inputs are held between calls, ``advance(n)`` runs
``mujoco.mj_step(model, data, nstep=n)`` natively; all per-step dynamics live in MuJoCo:

* rotors: ``dyntype="filter"`` actuators (first-order lag ``rotors.time_constant_s`` on the thrust,
  the small-signal equivalent of a lag on rotor speed, and what PX4 SIH does), yaw drag torque
  ``kQ·ω² = (kQ/kT)·T`` through the actuator gear, spin directions from ``Rotors.spin_directions``.
  The command ``u`` is the ESC signal the flight stack sends (PX4's actuator output, 0..1 over the
  full range, its PWM_MIN-like idle offset already in it): ``v = (u - idle)/(1 - idle)`` clipped to
  0..1 is the signal above idle, and the thrust curve ``T/Tmax = (1-a)v + a v²`` is PX4's
  ``THR_MDL_FAC`` model over that range, so the vehicle file's ``idle_command`` gives zero thrust
  (its definition) and ``a`` is exactly what PX4 linearises. The curve and the per-motor scaling
  (faults, ``thrust_scale``) are applied to ``ctrl`` by ``set_motor_commands``. Rotor speed in ``truth()`` is ``ωmax·sqrt(T/(Tmax·thrust_scale))``.
* servos: ``general`` actuators, ``τ = (Kt·n/R)·V − (Kt·Ke·n²/R)·q̇`` with armature ``J·n²`` and
  damping ``b_f + link damping`` (``uamctl.model.servo_motor.MotorConstants``). The armature
  ignores the rotor's own angular momentum ``J·n·q̇`` (about 1 % of a link's), so MuJoCo conserves
  the momentum of the rigid bodies only.
* body drag: free-joint damping (``-KDV·v`` world, ``-KDW·ω`` body), exact and implicit.

Updated once per ``advance`` (held over its ``n`` steps, so call it at the flight stack's rate):
wind force ``KDV·w`` (steady + Ornstein-Uhlenbeck gust, exact discretisation, seeded) and the rotor
torques ``−ω × h − dh/dt`` (gyroscopic and spin-up reaction, ``h = −Jr·Σ sᵢωᵢ·ẑ_FRD``,
``dωᵢ/dt = (ω_cmd,i − ωᵢ)/τ``), both through ``xfrc_applied``; joint loads through ``qfrc_applied``;
the grasp check (weld on when the jaws have closed on the payload with
it between them, off when they open past it). Not modelled: blade flapping, ground effect, battery sag on thrust (the battery model is in ``sitl.sensors``).

Gimbal test stand (``mount="gimbal"``, see ``sitl.physics.mjcf``): the body origin is pinned on
a ball joint ``stand_height_m`` above the ground at north = east = 0, the attitude is free.
``truth()`` reports the pivot as the position and zero velocity; ``reset`` places only the
attitude and the joints (its north/east/down are the stand's, a different position is refused);
the IMU at the pivot reads the stand's reaction to gravity (-g along NED down); the gear never
touches the ground. Point masses off the pivot load it with their weight's torque.

Truth timing: positions, velocities and attitude are at ``time_s``; the specific force and the
angular acceleration come from the last step's dynamics (evaluated at ``time_s - timestep_s``,
the start of that step): one physics step old, as an IMU sample is.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from sitl import native
from sitl.physics.disturbances import Disturbances, PointMass
from sitl.physics.frames import (
    ned_to_enu,
    quat_from_yaw_ned,
    quat_ned_frd_to_enu_flu,
)
from sitl.physics.mjcf import (
    apply_body_drag,
    build_mjcf,
    gripper_geometry,
    joint_indices,
)
from sitl.physics.wind import GustProcess
from sitl.types import TruthState
from uamctl.model.servo_motor import MotorConstants
from uamctl.model.vehicle import Vehicle

SPARE_MASS_SLOTS = 2
_GRASP_CLOSE_MARGIN_M = 0.003   # gap within this of the payload diameter = fingers on it
_GRASP_RELEASE_MARGIN_M = 0.008  # opened this far past the diameter = let go
_FLU = np.array([1.0, -1.0, -1.0])  # FRD <-> FLU component signs (see sitl.physics.frames)
_READOUT: Any = native.load("sitl.physics._readout")   # truth, external forces, motor write in C, if built


def true_vehicle(vehicle: Vehicle, disturbances: Disturbances) -> Vehicle:
    """The vehicle the physics flies: the file's vehicle with the model-parameter errors applied."""
    d = disturbances
    if d.mass_scale == 1.0 and d.inertia_scale == 1.0:
        return vehicle
    body = dataclasses.replace(
        vehicle.body,
        mass_kg=vehicle.body.mass_kg * d.mass_scale,
        inertia_kg_m2=tuple(i * d.inertia_scale for i in vehicle.body.inertia_kg_m2),  # type: ignore[arg-type]
    )
    return dataclasses.replace(vehicle, body=body)


def thrust_fraction(u: np.ndarray, curve_quadratic: float, idle: float, armed: bool) -> np.ndarray:
    """ESC signal to thrust/max: ``v = clip((u - idle)/(1 - idle), 0, 1)``, ``(1-a)v + a v²``;
    0 when disarmed."""
    if not armed:
        return np.zeros_like(u)
    v = np.clip((np.asarray(u, dtype=float) - idle) / (1.0 - idle), 0.0, 1.0)
    return (1.0 - curve_quadratic) * v + curve_quadratic * v * v


def hover_command(vehicle: Vehicle, extra_mass_kg: float = 0.0, thrust_scale: float = 1.0) -> float:
    """The ESC signal ``u`` (armed, all four equal) whose thrust equals the weight.

    PX4's collective thrust for the same hover (its ``MPC_THR_HOVER``, thrust-linear after
    ``THR_MDL_FAC``) is ``vehicle.hover_thrust_fraction(extra_mass_kg) / thrust_scale``.
    """
    r = vehicle.rotors
    f = vehicle.hover_thrust_fraction(extra_mass_kg) / thrust_scale
    a = r.thrust_curve_quadratic
    v = f if a == 0.0 else (-(1.0 - a) + math.sqrt((1.0 - a) ** 2 + 4.0 * a * f)) / (2.0 * a)
    return r.idle_command + (1.0 - r.idle_command) * v


class Plant:
    """Quadrotor + arm + gripper + payload physics (see the module docstring for the API)."""

    def __init__(
        self,
        vehicle: Vehicle,
        *,
        timestep_s: float = 0.001,
        seed: int = 0,
        disturbances: Disturbances | None = None,
        mount: str = "free",
        stand_height_m: float = 1.5,
        stand_friction_nm: float = 0.02,
    ) -> None:
        disturbances = Disturbances() if disturbances is None else disturbances
        self.vehicle = vehicle
        self.mount = mount
        self._gimbal = mount == "gimbal"
        self.pivot_height_m = float(stand_height_m)
        # vehicle coordinates: free joint (pos 3, quat 4 | lin 3, ang 3) or ball joint (quat 4 | ang 3)
        self._q_att = 0 if self._gimbal else 3
        self._v_ang = 0 if self._gimbal else 3
        self.disturbances = disturbances
        self._true = true_vehicle(vehicle, disturbances)
        n_links = len(vehicle.arm.links)
        # Point masses on the frame are folded into the airframe body's inertial (mass, CoM, inertia),
        # not added as bodies: every body costs time in every step, and a slot must change at run time.
        slots = list(disturbances.point_masses) + [
            PointMass(mass_kg=0.0, position_frd_m=(0.0, 0.0, 0.0)) for _ in range(SPARE_MASS_SLOTS)
        ]
        self._point_masses = [(p.mass_kg, np.array(p.position_frd_m, dtype=float)) for p in slots]
        self._airframe_mass_kg = self._true.body.mass_kg
        self._airframe_inertia = np.array(self._true.body.inertia_kg_m2, dtype=float)
        xml = build_mjcf(self._true, payload=True, timestep_s=timestep_s, mount=mount, stand_height_m=stand_height_m,
                         stand_friction_nm=stand_friction_nm)
        self.model = mujoco.MjModel.from_xml_string(xml)
        apply_body_drag(self.model, self._true)
        self.data = mujoco.MjData(self.model)
        m = self.model
        self.timestep_s = float(m.opt.timestep)
        self._rng = np.random.default_rng(seed)
        self._motor = MotorConstants.from_vehicle(vehicle)
        self._grip = gripper_geometry(vehicle)
        self._grip_closed_rad, self._grip_gap_per_rad_m = self._grip.closed_rad, self._grip.gap_per_rad_m
        self._readout: Any = _READOUT
        """The compiled truth readout, external forces and motor write (``sitl.physics._readout``);
        None: the Python ones."""
        self.n_joints = n_links
        self.n_servos = n_links + 1
        self.servo_ids = tuple(lk.servo_id for lk in vehicle.arm.links) + (vehicle.arm.gripper.servo_id,)
        ji = joint_indices(m, n_links)
        self._jq, self._jv = ji.qpos, ji.qvel
        # the arm joints are consecutive coordinates (one hinge each, in chain order): slices
        if not (np.all(np.diff(ji.qpos) == 1) and np.all(np.diff(ji.qvel) == 1)):
            raise RuntimeError("mjcf: arm joint coordinates are not consecutive")
        self._jq_arm = slice(int(ji.qpos[0]), int(ji.qpos[0]) + n_links)
        self._jv_arm = slice(int(ji.qvel[0]), int(ji.qvel[0]) + n_links)
        self._jq_grip, self._jv_grip = int(ji.qpos[-1]), int(ji.qvel[-1])

        def bid(name: str) -> int:
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, name)

        def gid(name: str) -> int:
            return mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, name)

        self._b_vehicle, self._b_wrist, self._b_payload = bid("vehicle"), bid("wrist"), bid("payload")
        self._update_airframe_inertial()
        self._g_ground = gid("ground")
        self._g_feet = np.array([gid(f"foot{k}") for k in range(4)])
        self._g_payload = gid("payload")  # -1 without a payload
        self._g_strike = np.append(self._g_feet, gid("frame"))  # what the payload may strike: gear feet, frame
        self._eq_grasp = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_EQUALITY, "grasp")
        self._payload_qpos = int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "payload_free")])
        self._payload_qvel = int(m.jnt_dofadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "payload_free")])
        self._accel_adr = int(m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "accel")])
        self._servo_act = np.arange(4, 4 + self.n_servos)
        self._joint_dof_for_servo = np.asarray(ji.qvel)
        pl = vehicle.payload
        self._payload_diameter_m = 2.0 * pl.radius_m
        finger_len = max(vehicle.arm.gripper.length_m - 0.012, 0.01)
        y_fixed = -0.5 * min(self._payload_diameter_m, vehicle.arm.gripper.max_opening_m)
        # where a payload held by the jaws sits, wrist frame (FLU): see mjcf.py's jaw layout
        # (its top just clear of the palm and the last link's end cap)
        top_m = 0.012 + max(vehicle.arm.links[-1].radius_m - 0.012, 0.0) + 0.005
        self._grasp_center_local = np.array([0.0, y_fixed + 0.5 * self._payload_diameter_m, -(top_m + 0.5 * pl.height_m)])
        self._grasp_reach_m = 0.5 * finger_len + 0.5 * pl.height_m
        # Standing height of the body origin: gear feet on the ground, plus what the contact sinks.
        self._stand_height_m = vehicle.landing_gear.height_m

        rot = vehicle.rotors
        self._curve_a = rot.thrust_curve_quadratic
        self._idle = rot.idle_command
        self._tmax = rot.max_thrust_n
        self._wmax = rot.max_speed_rad_s
        self._jr = rot.rotor_inertia_kg_m2
        self._spins_list = [float(x) for x in rot.spin_directions()]
        self._kdv = vehicle.body.drag_linear_n_per_m_s
        self._thrust_scale = disturbances.thrust_scale
        self._inv_tmax_scaled = 1.0 / (self._tmax * self._thrust_scale)
        self._rotor_tau_s = rot.time_constant_s
        self._motor_scale = np.array(disturbances.motor_thrust_scale, dtype=float)
        self._motor_scale_list = self._motor_scale.tolist()
        self._u = (0.0, 0.0, 0.0, 0.0)
        self._armed = False
        self._supply_v = self._motor.supply_v
        self._wind_ned = np.array(disturbances.wind_ned_m_s, dtype=float)
        self._gust = GustProcess(disturbances.gust_sigma_m_s, disturbances.gust_time_constant_s, self._rng)
        self._gust_ned = self._gust.gust_ned_m_s
        self._joint_load = np.zeros(self.n_servos)
        loads = disturbances.joint_load_nm
        if len(loads) > self.n_servos:
            raise ValueError(f"disturbances.joint_load_nm: {len(loads)} values for {self.n_servos} servos")
        self._joint_load[: len(loads)] = loads
        self._loads_dirty = True
        # Views into MjData, cached: each attribute access on MjData builds a new numpy view.
        dd = self.data
        self._xfrc_vehicle = dd.xfrc_applied[self._b_vehicle]
        self._ctrl, self._act, self._qpos, self._qvel, self._qacc = dd.ctrl, dd.act, dd.qpos, dd.qvel, dd.qacc
        self._sensordata = dd.sensordata
        self._xmat_vehicle = dd.xmat[self._b_vehicle]
        self._touch_adr = int(m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, "foot0")])
        self._attached = False
        self._regrasp_blocked = False
        self.reset()

    # ------------------------------------------------------------------ state

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    @property
    def payload_attached(self) -> bool:
        return self._attached

    def reset(
        self,
        position_ned_m: ArrayLike = (0.0, 0.0, 0.0),
        yaw_rad: float = 0.0,
        joint_rad: ArrayLike | None = None,
    ) -> None:
        """Start over at time 0, level at ``yaw_rad``, joints at ``joint_rad`` (None = home), rotors
        stopped, servos unpowered, gripper open (closed on the payload if ``payload_in_gripper``).

        The vehicle stands on its gear on the ground at the north/east of ``position_ned_m``; a
        down value above the standing height (more negative) starts it in the air there.
        The gust state restarts from zero; the random generator continues (one seed, one run).
        Faults and disturbances set at run time (motor failures, joint loads, point masses, model
        errors, wind) are not undone by a reset: they belong to the vehicle, not to its state.
        """
        m, d = self.model, self.data
        mujoco.mj_resetData(m, d)
        pos = np.asarray(position_ned_m, dtype=float)
        if pos.shape != (3,) or not np.all(np.isfinite(pos)):
            raise ValueError(f"reset: position_ned_m must be 3 finite numbers, got {position_ned_m!r}")
        if self._gimbal:
            if pos[0] != 0.0 or pos[1] != 0.0 or pos[2] not in (0.0, -self.pivot_height_m):
                raise ValueError(f"reset: on the gimbal stand the vehicle is at (0, 0, {-self.pivot_height_m}) NED; "
                                 f"position_ned_m {position_ned_m!r} is not reachable")
        else:
            down = min(pos[2], -self._stand_height_m)
            d.qpos[0:3] = ned_to_enu((pos[0], pos[1], down))
        a = self._q_att
        d.qpos[a:a + 4] = quat_ned_frd_to_enu_flu(quat_from_yaw_ned(yaw_rad))
        q = np.array([lk.home_rad for lk in self.vehicle.arm.links]) if joint_rad is None else np.asarray(joint_rad, dtype=float)
        if q.shape != (self.n_joints,) or not np.all(np.isfinite(q)):
            raise ValueError(f"reset: joint_rad needs {self.n_joints} finite values, got {joint_rad!r}")
        for k, (lk, qk) in enumerate(zip(self.vehicle.arm.links, q, strict=True)):
            if not lk.lower_rad <= qk <= lk.upper_rad:
                raise ValueError(f"reset: joint {k + 1} angle {qk} rad outside its limits [{lk.lower_rad}, {lk.upper_rad}]")
        d.qpos[self._jq_arm] = q
        self._set_gripper_gap(self._grip.max_opening_m)
        self._attached = False
        self._regrasp_blocked = False
        d.eq_active[self._eq_grasp] = 0
        self._gust.reset()
        self._gust_ned = self._gust.gust_ned_m_s
        self._u = (0.0, 0.0, 0.0, 0.0)
        self._armed = False
        d.ctrl[:] = 0.0
        if self.disturbances.payload_in_gripper:
            self.attach_payload()
        mujoco.mj_forward(m, d)
        self._check_clear_of_ground()
        self._loads_dirty = True
        self._apply_external()

    def _check_clear_of_ground(self) -> None:
        """Only the feet may touch the ground at reset: an arm pose through the floor is refused."""
        m, d = self.model, self.data
        feet = set(self._g_feet.tolist())
        for i in range(d.ncon):
            g1, g2 = (int(g) for g in d.contact.geom[i])
            other = g2 if g1 == self._g_ground else g1 if g2 == self._g_ground else -1
            if other < 0 or other in feet or m.geom_bodyid[other] == self._b_payload:
                continue
            if d.contact.dist[i] < -1e-3:
                name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, other)
                raise ValueError(f"reset: geom {name!r} is {-d.contact.dist[i]:.3f} m into the ground in this "
                                 "pose; start in the air or with the arm stowed")

    def _set_gripper_gap(self, gap_m: float) -> None:
        d = self.data
        d.qpos[self._jq_grip] = gap_m

    # ------------------------------------------------------------------ inputs

    def set_motor_commands(self, u: ArrayLike, armed: bool = True) -> None:
        """Normalized ESC commands 0..1 (PX4 order); values outside are saturated.

        Armed: above ``idle`` the thrust curve (see the module docstring), at or below it zero
        thrust; disarmed: rotors stop (the lag still applies). A non-finite command is a bug in the
        caller and raises ``ValueError``.
        """
        try:
            if isinstance(u, np.ndarray) and u.dtype == np.float64 and u.ndim == 1:
                u0, u1, u2, u3 = u.tolist()   # the flight stack's array: no per-element float()
            else:
                u0, u1, u2, u3 = (float(x) for x in u)  # type: ignore[union-attr,arg-type]
        except (TypeError, ValueError):
            raise ValueError(f"set_motor_commands: need 4 commands, got {u!r}") from None
        if not math.isfinite(u0 + u1 + u2 + u3):
            raise ValueError(f"set_motor_commands: non-finite command {u!r}")
        self._u = (u0, u1, u2, u3)
        self._armed = bool(armed)
        self._write_motor_ctrl()

    def _write_motor_ctrl(self) -> None:
        if self._readout is not None:   # the same in C (sitl/physics/_readout.c)
            self._readout.motor_ctrl(self._ctrl, self._u, self._armed, self._curve_a, self._idle, self._thrust_scale,
                                     self._motor_scale_list)
            return
        ctrl = self._ctrl
        if not self._armed:
            ctrl[0:4] = 0.0
            return
        a, idle, k = self._curve_a, self._idle, self._thrust_scale
        span = 1.0 - idle
        ms = self._motor_scale_list
        out = []
        for ui, msi in zip(self._u, ms, strict=True):
            v = (ui - idle) / span
            v = 0.0 if v < 0.0 else 1.0 if v > 1.0 else v
            out.append(((1.0 - a) * v + a * v * v) * k * msi)
        ctrl[0:4] = out

    def set_servo_voltages(self, v: ArrayLike) -> None:
        """Terminal voltages (V) per servo, servo-ID order; saturated at ±supply.

        A non-finite voltage or a wrong count is the caller's bug and raises ``ValueError``.
        """
        if type(v) is list and all(type(x) is float for x in v):
            vv = v   # the servo bus's list (Simulator: voltages_list)
        elif isinstance(v, np.ndarray) and v.dtype == np.float64 and v.ndim == 1:
            vv = v.tolist()
        else:
            vv = [float(x) for x in v]  # type: ignore[union-attr,arg-type]
        if len(vv) != self.n_servos or not math.isfinite(sum(vv)):
            raise ValueError(f"set_servo_voltages: need {self.n_servos} finite voltages, got {v!r}")
        s = self._supply_v
        ctrl = self._ctrl
        for i, x in enumerate(vv):
            ctrl[4 + i] = -s if x < -s else s if x > s else x

    # ------------------------------------------------------------------ faults / disturbances

    def set_wind(
        self,
        wind_ned_m_s: ArrayLike,
        gust_sigma_m_s: float | None = None,
        gust_time_constant_s: float | None = None,
    ) -> None:
        w = np.asarray(wind_ned_m_s, dtype=float)
        if w.shape != (3,) or not np.all(np.isfinite(w)):
            raise ValueError(f"set_wind: wind_ned_m_s must be 3 finite numbers, got {wind_ned_m_s!r}")
        self._wind_ned[:] = w
        self._gust.set_params(
            self._gust.sigma_m_s if gust_sigma_m_s is None else gust_sigma_m_s,
            self._gust.time_constant_s if gust_time_constant_s is None else gust_time_constant_s,
        )

    def fail_motor(self, i: int, thrust_scale: float = 0.0) -> None:
        """Scale motor ``i``'s thrust (0 = dead, 1 = healthy); the rotor spins down with its lag."""
        if not 0 <= i < 4:
            raise ValueError(f"fail_motor: motor index must be 0..3, got {i}")
        if not (math.isfinite(thrust_scale) and 0.0 <= thrust_scale <= 1.0):
            raise ValueError(f"fail_motor: thrust_scale must be within 0..1, got {thrust_scale!r}")
        self._motor_scale[i] = thrust_scale
        self._motor_scale_list = self._motor_scale.tolist()
        self._write_motor_ctrl()

    def set_joint_load(self, servo_index: int, torque_nm: float) -> None:
        """External torque (N·m, positive = along the joint's positive direction) on a servo output."""
        if not 0 <= servo_index < self.n_servos:
            raise ValueError(f"set_joint_load: servo_index must be 0..{self.n_servos - 1}, got {servo_index}")
        if not math.isfinite(torque_nm):
            raise ValueError(f"set_joint_load: non-finite torque {torque_nm!r}")
        self._joint_load[servo_index] = torque_nm
        self._loads_dirty = True

    def set_model_error(
        self,
        mass_scale: float | None = None,
        inertia_scale: float | None = None,
        thrust_scale: float | None = None,
    ) -> None:
        """Change the model-parameter errors at run time (scales of the vehicle file's airframe mass,
        inertia and rotor kT; ``None`` keeps the current value)."""
        for name, v in (("mass_scale", mass_scale), ("inertia_scale", inertia_scale), ("thrust_scale", thrust_scale)):
            if v is not None and not (math.isfinite(v) and 0.2 <= v <= 5.0):
                raise ValueError(f"set_model_error: {name} must be within 0.2..5, got {v!r}")
        if mass_scale is not None:
            self._airframe_mass_kg = self.vehicle.body.mass_kg * mass_scale
        if inertia_scale is not None:
            self._airframe_inertia = np.array(self.vehicle.body.inertia_kg_m2, dtype=float) * inertia_scale
        if mass_scale is not None or inertia_scale is not None:
            self._update_airframe_inertial()
        if thrust_scale is not None:
            self._thrust_scale = float(thrust_scale)
            self._inv_tmax_scaled = 1.0 / (self._tmax * self._thrust_scale)
            self._write_motor_ctrl()

    def set_point_mass(self, slot: int, mass_kg: float, position_frd_m: ArrayLike) -> None:
        """Put ``mass_kg`` at ``position_frd_m`` on the frame (slot 0.. configured masses + spares;
        mass 0 empties a slot)."""
        n = len(self._point_masses)
        if not 0 <= slot < n:
            raise ValueError(f"set_point_mass: slot must be 0..{n - 1}, got {slot}")
        p = np.asarray(position_frd_m, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)) or not (math.isfinite(mass_kg) and mass_kg >= 0):
            raise ValueError("set_point_mass: need mass_kg >= 0 and 3 finite coordinates")
        self._point_masses[slot] = (float(mass_kg), p)
        self._update_airframe_inertial()

    def _update_airframe_inertial(self) -> None:
        """Airframe (principal inertia at the origin) + point masses -> the vehicle body's mass,
        CoM, principal inertia and its axes (parallel-axis theorem), then the model constants."""
        m0 = self._airframe_mass_kg
        total = m0 + sum(mk for mk, _ in self._point_masses)
        com_frd = sum((mk * r for mk, r in self._point_masses), np.zeros(3)) / total
        inertia = np.diag(self._airframe_inertia) + m0 * (com_frd @ com_frd * np.eye(3) - np.outer(com_frd, com_frd))
        for mk, r in self._point_masses:
            d = r - com_frd
            inertia += mk * (d @ d * np.eye(3) - np.outer(d, d))
        inertia_flu = np.diag(_FLU) @ inertia @ np.diag(_FLU)
        principal, axes = np.linalg.eigh(inertia_flu)
        if np.linalg.det(axes) < 0.0:
            axes[:, 0] = -axes[:, 0]
        quat = np.zeros(4)
        mujoco.mju_mat2Quat(quat, axes.ravel())
        m, b = self.model, self._b_vehicle
        m.body_mass[b] = total
        m.body_ipos[b] = com_frd * _FLU
        m.body_inertia[b] = principal
        m.body_iquat[b] = quat
        self._set_const()

    def _set_const(self) -> None:
        """Recompute the model's derived constants; mj_setConst works at qpos0 and leaves the
        data there, so the state is saved and restored around it.

        mj_setConst also recomputes every weld's relative pose from the bodies at qpos0; the
        grasp weld's pose is the one measured when the jaws closed (``_weld``), so ``eq_data`` is
        restored too (without it a mass change mid-flight yanks the payload to the qpos0 offset
        and throws it away).
        """
        m, d = self.model, self.data
        saved = (d.qpos.copy(), d.qvel.copy(), d.act.copy(), float(d.time), d.qacc_warmstart.copy())
        eq_data = m.eq_data.copy()
        mujoco.mj_setConst(m, d)
        d.qpos[:], d.qvel[:], d.act[:], d.time, d.qacc_warmstart[:] = saved
        m.eq_data[:] = eq_data
        mujoco.mj_forward(m, d)

    def attach_payload(self) -> None:
        """Put the payload between the fingers, close them on it and weld it (a grasp done)."""
        m, d = self.model, self.data
        self._set_gripper_gap(self._payload_diameter_m)
        mujoco.mj_kinematics(m, d)
        wpos, wmat = d.xpos[self._b_wrist], d.xmat[self._b_wrist].reshape(3, 3)
        a = self._payload_qpos
        d.qpos[a:a + 3] = wpos + wmat @ self._grasp_center_local
        d.qpos[a + 3:a + 7] = d.xquat[self._b_wrist]
        d.qvel[self._payload_qvel:self._payload_qvel + 6] = 0.0
        mujoco.mj_kinematics(m, d)
        self._weld()

    def release_payload(self) -> None:
        """Let go of the payload by fiat; if the jaws are still closed on it, it is not grasped again
        before they have opened."""
        self.data.eq_active[self._eq_grasp] = 0
        self._attached = False
        gap = float(self.data.qpos[self._jq_grip])
        self._regrasp_blocked = gap <= self._payload_diameter_m + _GRASP_RELEASE_MARGIN_M

    def _weld(self) -> None:
        m, d = self.model, self.data
        w, p = self._b_wrist, self._b_payload
        rmat = d.xmat[w].reshape(3, 3)
        e = self._eq_grasp
        m.eq_data[e, 0:3] = 0.0
        m.eq_data[e, 3:6] = rmat.T @ (d.xpos[p] - d.xpos[w])
        qi = np.empty(4)
        mujoco.mju_negQuat(qi, d.xquat[w])
        qr = np.empty(4)
        mujoco.mju_mulQuat(qr, qi, d.xquat[p])
        m.eq_data[e, 6:10] = qr
        d.eq_active[e] = 1
        self._attached = True
        self._regrasp_blocked = False

    def _update_grasp(self) -> None:
        d = self.data
        gap = float(d.qpos[self._jq_grip])
        opened = gap > self._payload_diameter_m + _GRASP_RELEASE_MARGIN_M
        if self._attached:
            if opened:
                self.release_payload()
            return
        if self._regrasp_blocked:
            if not opened:
                return
            self._regrasp_blocked = False
        if gap > self._payload_diameter_m + _GRASP_CLOSE_MARGIN_M:
            return
        wmat = d.xmat[self._b_wrist].reshape(3, 3)
        center = d.xpos[self._b_wrist] + wmat @ self._grasp_center_local
        rel = wmat.T @ (d.xpos[self._b_payload] - center)
        # between the fingers: across the gap, within the finger width and length
        if abs(rel[1]) < 0.5 * self._payload_diameter_m and abs(rel[0]) < 0.6 * self._payload_diameter_m \
                and abs(rel[2]) < self._grasp_reach_m:
            self._weld()

    def _apply_external(self) -> None:
        """Wind force and rotor torques on the vehicle body, joint loads on the servos."""
        if self._readout is not None:   # the same in C (sitl/physics/_readout.c)
            self._readout.external_forces(self._xfrc_vehicle, self._wind_ned, self._gust_ned, self._act, self._ctrl,
                                          self._qvel, self._xmat_vehicle, self._kdv, self._jr, self._wmax,
                                          self._thrust_scale, self._rotor_tau_s, self._spins_list, self._v_ang)
            if self._loads_dirty:
                self.data.qfrc_applied[self._joint_dof_for_servo] = self._joint_load
                self._loads_dirty = False
            return
        kdv = self._kdv
        wn, gn = self._wind_ned, self._gust_ned
        f = self._xfrc_vehicle
        # world NED -> MuJoCo ENU (sitl.physics.frames): (n, e, d) -> (e, n, -d)
        f[0:3] = (kdv * (wn[1] + gn[1]), kdv * (wn[0] + gn[0]), -kdv * (wn[2] + gn[2]))
        if self._jr > 0.0:
            # Rotor angular momentum h = Jr·Σ sᵢωᵢ along FLU +z (s = +1: CCW seen from above). The
            # body feels -ω × h (gyroscopic) and -dh/dt (the reaction of spinning rotors up or down,
            # dωᵢ/dt from the lag: (ω_cmd - ω)/τ, the speed-domain form of the thrust lag).
            sq = math.sqrt
            act = self._act.tolist()
            ctrl = self._ctrl.tolist()
            k = self._wmax / sq(self._thrust_scale)
            inv_tau = 1.0 / self._rotor_tau_s
            h = 0.0
            hdot = 0.0
            for i, s in enumerate(self._spins_list):
                a, c = act[i], ctrl[i]
                w = k * sq(a) if a > 0.0 else 0.0
                h += s * w
                hdot += s * ((k * sq(c) if c > 0.0 else 0.0) - w) * inv_tau
            hz, hzdot = self._jr * h, self._jr * hdot
            va = self._v_ang
            wx, wy, _ = self._qvel[va:va + 3].tolist()
            tx, ty, tz = -wy * hz, wx * hz, -hzdot
            r = self._xmat_vehicle.tolist()
            f[3:6] = (r[0] * tx + r[1] * ty + r[2] * tz, r[3] * tx + r[4] * ty + r[5] * tz,
                      r[6] * tx + r[7] * ty + r[8] * tz)
        if self._loads_dirty:
            self.data.qfrc_applied[self._joint_dof_for_servo] = self._joint_load
            self._loads_dirty = False

    # ------------------------------------------------------------------ stepping

    def advance(self, n_steps: int = 1) -> None:
        """Run ``n_steps`` physics steps with the inputs held (native ``mj_step`` loop)."""
        if n_steps <= 0:
            return
        self._gust_ned = self._gust.update(n_steps * self.timestep_s)
        self._apply_external()
        mujoco.mj_step(self.model, self.data, nstep=n_steps)
        self._update_grasp()

    # ------------------------------------------------------------------ outputs

    @property
    def wind_ned_m_s(self) -> np.ndarray:
        """The air velocity now (steady + gust), NED."""
        return self._wind_ned + self._gust_ned

    def servo_positions_rad(self) -> np.ndarray:
        """Output shaft angles, servo-ID order (joint angles, then the gripper servo's angle)."""
        # plain-float path (called at the servo firmware rate): one list copy, no fancy indexing
        q = self._qpos.tolist()
        out = q[self._jq_arm]
        out.append(self._grip.servo_rad(q[self._jq_grip]))
        return np.array(out)

    def servo_velocities_rad_s(self) -> np.ndarray:
        v = self._qvel.tolist()
        out = v[self._jv_arm]
        out.append(v[self._jv_grip] / self._grip.gap_per_rad_m)
        return np.array(out)

    def servo_state_lists(self) -> tuple[list[float], list[float]]:
        """:meth:`servo_positions_rad` and :meth:`servo_velocities_rad_s` as plain lists (the
        simulator's servo update: the firmware takes floats, no array is built)."""
        q = self._qpos.tolist()
        qs = q[self._jq_arm]
        gpr = self._grip_gap_per_rad_m   # GripperGeometry.servo_rad and gap_per_rad_m, inlined
        qs.append(self._grip_closed_rad + q[self._jq_grip] / gpr)
        v = self._qvel.tolist()
        vs = v[self._jv_arm]
        vs.append(v[self._jv_grip] / gpr)
        return qs, vs

    def servo_torques_nm(self) -> np.ndarray:
        """Torque each servo's motor applies at its output (actuator force), servo-ID order."""
        return self.data.actuator_force[self._servo_act].copy()

    def rotor_thrust_n(self) -> np.ndarray:
        """Thrust of each rotor now (N), PX4 order."""
        return self._tmax * np.maximum(self.data.act[0:4], 0.0)

    def on_ground(self) -> bool:
        """A landing-gear foot bears load from the ground (from the last step)."""
        a = self._touch_adr
        return bool(self.data.sensordata[a:a + 4].any()) and self._feet_touch_ground()

    def payload_strikes_vehicle(self) -> bool:
        """The payload is in contact with a landing-gear foot or the frame (from the last step): a
        gripped payload swung into the gear at a large tilt, say. The jaws and palm that hold it do
        not count."""
        if self._g_payload < 0:
            return False
        return bool(np.isin(self._touching(self._g_payload), self._g_strike).any())

    def _touching(self, geom: int) -> np.ndarray:
        """The geoms in contact with ``geom`` now (from the last step; -1 for the other contacts)."""
        d = self.data
        g = d.contact.geom[:int(d.ncon)]
        return np.where(g[:, 0] == geom, g[:, 1], np.where(g[:, 1] == geom, g[:, 0], -1))

    def _feet_touch_ground(self) -> bool:
        """A foot whose touch sensor reads a load is in contact with the ground geom. A foot's
        ``touch`` sensor sums the normal force of every contact inside its site, so a gripped
        payload swung into a foot in flight loads it too; that is not ground contact. Called only
        when a touch sensor reads non-zero (on the ground, or such a strike), so flight costs nothing."""
        other = self._touching(self._g_ground)
        sd, a = self.data.sensordata, self._touch_adr
        return any(sd[a + k] != 0.0 and bool(np.any(other == foot)) for k, foot in enumerate(self._g_feet.tolist()))

    def truth(self) -> TruthState:
        """Ground truth now (NED/FRD; see the module docstring for the timing of each field)."""
        if self._readout is None:
            return self.truth_python()
        tm, kw = self._tmax, self._wmax * math.sqrt(self._inv_tmax_scaled)
        nj = self.n_joints
        buf = np.empty(30 + 2 * nj)
        grip, on_ground = self._readout.truth_flat(
            buf, self._qpos, self._qvel, self._qacc, self._sensordata, self._act, self._gimbal, self.pivot_height_m,
            self._accel_adr, self._touch_adr, tm, kw, self._jq_arm.start, self._jv_arm.start, nj, self._payload_qpos,
            self._jq_grip)
        return self._truth_from(buf, grip, on_ground and self._feet_touch_ground())

    def _truth_from(self, buf: np.ndarray, gripper_opening_m: float, on_ground: bool) -> TruthState:
        nj = self.n_joints
        j = 19 + nj
        r = j + nj
        return TruthState(
            self.data.time,
            buf[0:3],
            buf[3:6],
            buf[6:10],
            buf[10:13],
            buf[13:16],
            buf[16:19],
            buf[19:j],
            buf[j:r],
            gripper_opening_m,
            buf[r:r + 4],
            buf[r + 4:r + 8],
            on_ground,
            self._attached,
            buf[r + 8:r + 11],
        )

    def truth_python(self) -> TruthState:
        """:meth:`truth` in Python (what ``sitl/physics/_readout.c`` computes, bit for bit)."""
        # One list copy per MjData array, plain float arithmetic, then one numpy array whose
        # slices are the TruthState's vectors (views of a buffer of their own, not of MjData):
        # the cheapest way in Python to build the ~11 small arrays a TruthState carries.
        qp = self._qpos.tolist()
        qv = self._qvel.tolist()
        sd = self._sensordata.tolist()
        if self._gimbal:
            px, py, pz = 0.0, 0.0, self.pivot_height_m
            qw, qx, qy, qz = qp[0:4]
            vx = vy = vz = 0.0
            wx, wy, wz = qv[0:3]
            dwx, dwy, dwz = self._qacc[0:3].tolist()
        else:
            px, py, pz, qw, qx, qy, qz = qp[0:7]
            vx, vy, vz, wx, wy, wz = qv[0:6]
            dwx, dwy, dwz = self._qacc[3:6].tolist()
        aa = self._accel_adr
        ax, ay, az = sd[aa:aa + 3]
        # attitude FLU->ENU to FRD->NED, the closed form of sitl.physics.frames.quat_enu_flu_to_ned_frd
        c0, c1, c2, c3 = -(qw + qz), -(qx + qy), qy - qx, qz - qw
        n = math.sqrt(c0 * c0 + c1 * c1 + c2 * c2 + c3 * c3)
        if c0 < 0.0:
            n = -n
        tm, kw = self._tmax, self._wmax * math.sqrt(self._inv_tmax_scaled)
        th = [tm * x if x > 0.0 else 0.0 for x in self._act.tolist()[0:4]]
        sq = math.sqrt
        a = self._payload_qpos
        t0 = self._touch_adr
        flat = [py, px, -pz, vy, vx, -vz, c0 / n, c1 / n, c2 / n, c3 / n, wx, -wy, -wz, dwx, -dwy, -dwz,
                ax, -ay, -az]
        flat += qp[self._jq_arm]
        flat += qv[self._jv_arm]
        flat += [kw * sq(x) for x in th]
        flat += th
        flat += (qp[a + 1], qp[a], -qp[a + 2])
        return self._truth_from(np.array(flat), qp[self._jq_grip], any(sd[t0:t0 + 4]) and self._feet_touch_ground())

    def total_mass_kg(self) -> float:
        """Mass the rotors carry now: every body of the vehicle tree plus an attached payload."""
        m = self.model
        total = float(m.body_subtreemass[self._b_vehicle])
        if self._attached:
            total += float(m.body_mass[self._b_payload])
        return total

