"""MuJoCo model (MJCF) of the UAM, generated from the vehicle file: ``build_mjcf(vehicle) -> str``.

Frames: MuJoCo's world is ENU and every body frame FLU; the conversion from the vehicle file's
NED/FRD numbers happens only through :mod:`sitl.physics.frames` (see there). The vehicle body
frame is the airframe CoM (the vehicle file's body origin).

What is in the model (names are part of the interface; ``Plant`` and tests look them up):

* ``vehicle`` — free body (freejoint ``vehicle_free``) with ``body.mass_kg`` and the principal
  ``body.inertia_kg_m2`` at its origin; collision box ``frame``; site ``imu`` at the origin.
  Its freejoint damping is the body drag, set by :func:`compile_model` (MJCF has one damping
  value per joint, the drag needs two): ``dof_damping`` of the 3 linear DOFs =
  ``drag_linear_n_per_m_s`` (MuJoCo's free-joint linear velocity is the world velocity of the
  body origin, so this is exactly ``F = -KDV·v``), of the 3 angular DOFs =
  ``drag_angular_nm_per_rad_s`` (body-frame angular velocity, ``M = -KDW·ω``).
* sites ``rotor0..rotor3`` at ``rotors.positions_frd_m()`` (PX4 quad-X order 0 FR, 1 RL, 2 FL,
  3 RR), z axis = thrust direction (body up).
* actuators ``motor0..motor3`` (first in the actuator list, PX4 order): ``dyntype="filter"`` with
  ``dynprm = rotors.time_constant_s`` (first-order lag of the thrust fraction, as PX4 SIH lags its
  motor input), ``gain = rotors.max_thrust_n``, so the actuator force is the thrust in newtons and
  ``ctrl`` is the commanded thrust fraction (the plant applies the thrust curve, idle and faults
  before writing ``ctrl``). The site gear ``(0, 0, 1, 0, 0, -s·kQ/kT)`` adds the yaw drag torque
  ``kQ·ω² = (kQ/kT)·T``, ``s`` from ``Rotors.spin_directions()`` (+1 reacts about FRD +z, i.e.
  FLU −z). ``ctrlrange``/``actrange`` allow up to 2×max so a ``thrust_scale`` error fits.
* ``landing_gear`` — rigid child body: four legs (80 % of ``landing_gear.mass_kg`` along them,
  20 % in the feet, so its CoM is ~0.58·height below the body origin, not at it) and
  foot spheres ``foot0..foot3`` whose bottoms are ``landing_gear.height_m`` below the body origin,
  each inside a site of the same name with a ``touch`` sensor ``foot<k>`` (normal force, N).
* sensors (in this order): ``accel`` (accelerometer at ``imu``, FLU, includes gravity reaction:
  the specific force), ``gyro``, ``foot0..foot3``.
* ``extra_mass<k>`` — rigid child bodies, one per point mass in ``extra_masses``.
* The arm: one body per link, ``link_<name>``, each with hinge joint ``joint<k>`` (k = 1..n):
  a ``yaw`` joint about its parent's z axis (FRD, so FLU axis (0, 0, −1)), a ``pitch`` joint
  about its parent's y axis (FRD, FLU axis (0, −1, 0)). Zero pose: every link straight down
  (FRD +z); positive pitch swings forward. Link inertia: solid cylinder of ``mass_kg`` and
  ``radius_m`` over ``length_m`` with its CoM at ``com_m`` (``uamctl.model.kinematics`` uses the
  same). Then ``wrist`` (fixed to the last link, carrying the fixed jaw geom ``jaw_fixed`` and its
  mass) and the moving
  jaw ``jaw`` on the slide joint ``gripper`` whose coordinate is the finger gap in metres
  (0 = closed, ``max_opening_m`` = open; FLU +y). Servo 4's output shaft angle (0 at Dynamixel
  tick 2048, positive = increasing tick) drives the gap through a linear mechanism:
  ``gap = max_opening_m`` at ``open_position_tick``, 0 at ``closed_position_tick``
  (:func:`gripper_geometry`). ``finger_mass_kg`` sits half the gripper length past the wrist, on
  the arm axis when open (see the jaw layout comment in the code). Site ``tcp`` at the full gripper length.
* actuators ``servo1..servoN`` then ``servo_gripper`` (after the motors, servo-ID order as in the
  vehicle file): ``general`` with ``gain = Kt·n/R`` on ``ctrl`` = terminal voltage and velocity bias
  ``−Kt·Ke·n²/R`` (DC motor with the electrical pole neglected; constants from
  ``uamctl.model.servo_motor.MotorConstants``), joint ``armature = J_rotor·n²`` and
  ``damping = friction + link damping``. ``servo_gripper`` acts on the gap with
  ``gear = 1/(dgap/dθ)``, so its actuator length/velocity are the servo shaft's (minus the closed
  angle) and armature and friction are reflected through the same ratio squared.
* ``payload`` (if ``payload=True``) — free cylinder (freejoint ``payload_free``) standing on the
  static ``pedestal`` at ``payload.position_ned_m``; weld equality ``grasp`` (wrist ↔ payload,
  inactive) that the plant activates when the jaws close on it.
* ``ground`` plane at NED z = 0.
* ``mount="gimbal"`` (a gimbal test stand): the freejoint is replaced by the ball joint
  ``vehicle_ball`` at the body origin, whose body is fixed in the world ``stand_height_m`` above
  the ground (NED (0, 0, -stand_height_m)): the body origin (the airframe CoM) is pinned and the
  attitude is free. The vehicle's ground contact pairs are left out (a stand keeps the gear off
  the floor, and the arm cannot reach it from a pivot higher than the arm is long; checked).
  Its 3 DOFs carry the angular drag ``-KDW·ω`` (body frame); there is no linear drag to model.
  The stand's bearing friction is a Coulomb ``frictionloss`` of ``stand_friction_nm`` on each
  DOF (a frictionless pivot would let the vehicle hang-swing for minutes before a flight).

Generalized coordinates (MuJoCo order, stable):

    qpos = [vehicle pos ENU (3), vehicle quat FLU->ENU (4), joint1..jointN (rad), gripper gap (m),
            payload pos ENU (3), payload quat (4)]
    qvel = [vehicle lin. vel ENU (3), vehicle ang. vel FLU (3), joint1..N rates, gap rate,
            payload lin (3), payload ang (3)]

(the payload entries only if ``payload=True``). On the gimbal stand the vehicle's entries are
``qpos = [vehicle quat FLU->ENU (4), ...]``, ``qvel = [vehicle ang. vel FLU (3), ...]``. With the default 3-joint arm: the joints are
``qpos[7:10]`` / ``qvel[6:9]``; :func:`joint_indices` gives them for any model.

Sleeping (MuJoCo's island sleep) is enabled: the payload resting on its pedestal goes to sleep and
costs nothing until the vehicle touches it or the plant welds it; the vehicle never sleeps.

Contacts are explicit ``<pair>``s, no geom collides by its type bits (so MuJoCo runs no broad
phase: ~20 % of a step saved): the ground with each foot, the frame, the arm links, the palm and
both jaws; the payload with the same vehicle geoms, the ground and the pedestal. The vehicle never
collides with itself; props, booms, legs and point masses are visual only.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Iterable
from dataclasses import dataclass

import mujoco
import numpy as np

from sitl.physics.disturbances import PointMass
from sitl.physics.frames import FRD_TO_FLU, ned_to_enu
from uamctl.model.servo_motor import MotorConstants
from uamctl.model.vehicle import Vehicle

FOOT_RADIUS_M = 0.012
FINGER_THICKNESS_M = 0.008
DYNAMIXEL_TICKS_PER_REV = 4096
DYNAMIXEL_CENTER_TICK = 2048
THRUST_HEADROOM = 2.0  # ctrl may go to 2x max thrust (thrust_scale > 1)
MOUNTS = ("free", "gimbal")

# Vehicle geoms that collide (with the ground and the payload), and their sliding friction.
_VEHICLE_COLLIDERS = ("foot0", "foot1", "foot2", "foot3", "frame", "palm", "jaw_fixed", "jaw")
_GRIP_FRICTION = 1.5
_SOLREF, _SOLIMP = "0.01 1", "0.95 0.99 0.001"


def tick_to_rad(tick: float) -> float:
    """Dynamixel position tick -> servo output angle, 0 at tick 2048 (the model's convention)."""
    return (tick - DYNAMIXEL_CENTER_TICK) * 2.0 * math.pi / DYNAMIXEL_TICKS_PER_REV


@dataclass(frozen=True, slots=True)
class GripperGeometry:
    """How servo 4's shaft angle maps to the finger gap (linear mechanism)."""

    closed_rad: float
    open_rad: float
    max_opening_m: float

    @property
    def gap_per_rad_m(self) -> float:
        return self.max_opening_m / (self.open_rad - self.closed_rad)

    def gap_m(self, servo_rad: float) -> float:
        return self.gap_per_rad_m * (servo_rad - self.closed_rad)

    def servo_rad(self, gap_m: float) -> float:
        return self.closed_rad + gap_m / self.gap_per_rad_m


def gripper_geometry(vehicle: Vehicle) -> GripperGeometry:
    g = vehicle.arm.gripper
    if g.open_position_tick == g.closed_position_tick:
        raise ValueError("arm.gripper: open_position_tick equals closed_position_tick")
    return GripperGeometry(tick_to_rad(g.closed_position_tick), tick_to_rad(g.open_position_tick), g.max_opening_m)


def _fmt(v: Iterable[float] | float) -> str:
    if isinstance(v, (int, float)):
        return f"{float(v):.9g}"
    return " ".join(f"{float(x):.9g}" for x in v)


def _flu(v_frd: Iterable[float]) -> np.ndarray:
    return FRD_TO_FLU @ np.asarray(tuple(v_frd), dtype=float)


def _cylinder_inertia(mass_kg: float, radius_m: float, length_m: float) -> tuple[float, float, float]:
    perp = mass_kg * (3.0 * radius_m**2 + length_m**2) / 12.0
    return (perp, perp, 0.5 * mass_kg * radius_m**2)


def _sub(parent: ET.Element, tag: str, **attrs: object) -> ET.Element:
    return ET.SubElement(parent, tag, {k: (v if isinstance(v, str) else _fmt(v)) for k, v in attrs.items()})  # type: ignore[arg-type]


def _point_masses(extra_masses: Iterable[PointMass | tuple[float, Iterable[float]]]) -> list[PointMass]:
    out = []
    for pm in extra_masses:
        if isinstance(pm, PointMass):
            out.append(pm)
        else:
            m, pos = pm
            out.append(PointMass(mass_kg=float(m), position_frd_m=tuple(float(x) for x in pos)))  # type: ignore[arg-type]
    return out


def build_mjcf(
    vehicle: Vehicle,
    *,
    payload: bool = True,
    extra_masses: Iterable[PointMass | tuple[float, Iterable[float]]] = (),
    timestep_s: float = 0.001,
    mount: str = "free",
    stand_height_m: float = 1.5,
    stand_friction_nm: float = 0.02,
) -> str:
    """The MJCF XML of ``vehicle`` (see the module docstring for names, frames, joint order).

    ``extra_masses``: point masses rigidly fixed on the frame, as :class:`PointMass` or
    ``(mass_kg, position_frd_m)`` pairs. The vehicle starts at the world origin, 1 m up; the plant
    places it with ``reset``. ``mount="gimbal"``: on a gimbal test stand, its pivot (the body
    origin) ``stand_height_m`` above the ground at north = east = 0.
    """
    if not 1e-5 <= timestep_s <= 0.01:
        raise ValueError(f"timestep_s must be within 1e-5..0.01 s, got {timestep_s}")
    if mount not in MOUNTS:
        raise ValueError(f"mount must be one of {', '.join(MOUNTS)}, got {mount!r}")
    gimbal = mount == "gimbal"
    if gimbal and not (math.isfinite(stand_height_m) and stand_height_m >= stand_clearance_m(vehicle)):
        raise ValueError(f"stand_height_m = {stand_height_m!r}: the pivot must be at least "
                         f"{stand_clearance_m(vehicle):.3f} m up (gear and straight arm clear of the ground)")
    body, rot, arm, gear = vehicle.body, vehicle.rotors, vehicle.arm, vehicle.landing_gear
    motor = MotorConstants.from_vehicle(vehicle)
    grip = gripper_geometry(vehicle)

    root = ET.Element("mujoco", model=vehicle.name)
    ET.SubElement(root, "compiler", angle="radian", autolimits="true")
    opt = _sub(root, "option", timestep=timestep_s, gravity="0 0 -9.80665", integrator="implicitfast")
    _sub(opt, "flag", multiccd="enable", sleep="enable")
    size = ET.SubElement(root, "visual")
    _sub(size, "global", offwidth="1280", offheight="720")
    default = ET.SubElement(root, "default")
    # No geom collides by type bits: contacts are the explicit pairs below (no broad phase to run)
    _sub(default, "geom", contype=0, conaffinity=0, friction="1 0.005 0.0001",
         solref=_SOLREF, solimp=_SOLIMP, density="0")

    world = ET.SubElement(root, "worldbody")
    _sub(world, "geom", name="ground", type="plane", size="0 0 1",
         rgba="0.45 0.5 0.45 1")
    _sub(world, "light", pos="0 0 5", dir="0 0 -1", directional="true")

    veh = _sub(world, "body", name="vehicle", pos=(0.0, 0.0, stand_height_m if gimbal else 1.0), sleep="never")
    if gimbal:
        if not (math.isfinite(stand_friction_nm) and 0.0 <= stand_friction_nm <= 1.0):
            raise ValueError(f"stand_friction_nm must be within 0..1 N·m, got {stand_friction_nm!r}")
        _sub(veh, "joint", name="vehicle_ball", type="ball", pos="0 0 0", frictionloss=stand_friction_nm)
    else:
        _sub(veh, "freejoint", name="vehicle_free")
    ix, iy, iz = body.inertia_kg_m2
    _sub(veh, "inertial", pos="0 0 0", mass=body.mass_kg, diaginertia=(ix, iy, iz))
    _sub(veh, "geom", name="frame", type="box", size=[0.5 * s for s in body.size_m], rgba="0.2 0.2 0.25 1")
    _sub(veh, "site", name="imu", pos="0 0 0", size="0.01")
    spins = rot.spin_directions()
    prop_r = 0.5 * rot.prop_diameter_m
    for i, p in enumerate(rot.positions_frd_m()):
        pf = _flu(p)
        _sub(veh, "site", name=f"rotor{i}", pos=pf, size="0.01")
        _sub(veh, "geom", name=f"prop{i}", type="cylinder", pos=pf, size=(prop_r, 0.003), contype=0,
             conaffinity=0, rgba=("0.8 0.3 0.3 0.4" if spins[i] > 0 else "0.3 0.3 0.8 0.4"))
        _sub(veh, "geom", name=f"boom{i}", type="capsule", fromto=(0.0, 0.0, 0.0, *pf), size="0.008",
             contype=0, conaffinity=0, rgba="0.2 0.2 0.25 1")

    lg = _sub(veh, "body", name="landing_gear")
    lo, h = gear.leg_offset_m, gear.height_m
    feet = [(lo, lo), (-lo, -lo), (lo, -lo), (-lo, lo)]
    for k, (x, y) in enumerate(feet):
        top = _flu((x, y, 0.0))
        bottom = _flu((x, y, h - FOOT_RADIUS_M))
        _sub(lg, "geom", name=f"leg{k}", type="capsule", fromto=(*top, *bottom), size="0.006",
             mass=0.8 * gear.mass_kg / 4.0 if gear.mass_kg > 0 else 0.0, contype=0, conaffinity=0,
             rgba="0.1 0.1 0.1 1")
        _sub(lg, "geom", name=f"foot{k}", type="sphere", pos=bottom, size=FOOT_RADIUS_M,
             mass=0.2 * gear.mass_kg / 4.0 if gear.mass_kg > 0 else 0.0, rgba="0.1 0.1 0.1 1")
        _sub(lg, "site", name=f"foot{k}", pos=bottom, size=1.5 * FOOT_RADIUS_M)
    if gear.mass_kg <= 0.0:
        _sub(lg, "inertial", pos="0 0 0", mass="1e-6", diaginertia="1e-9 1e-9 1e-9")

    for k, pm in enumerate(_point_masses(extra_masses)):
        if pm.mass_kg <= 0.0:
            continue
        em = _sub(veh, "body", name=f"extra_mass{k}", pos=_flu(pm.position_frd_m))
        _sub(em, "inertial", pos="0 0 0", mass=pm.mass_kg, diaginertia="1e-7 1e-7 1e-7")
        _sub(em, "geom", type="sphere", size="0.02", contype=0, conaffinity=0, rgba="1 0.8 0 1")

    parent = veh
    damping_extra = motor.friction_damping_nm_s
    for k, link in enumerate(arm.links, start=1):
        lb = _sub(parent, "body", name=f"link_{link.name}", pos=_flu(arm.mount_frd_m) if k == 1 else (0.0, 0.0, -arm.links[k - 2].length_m))
        axis = "0 0 -1" if link.joint == "yaw" else "0 -1 0"
        _sub(lb, "joint", name=f"joint{k}", type="hinge", axis=axis, range=(link.lower_rad, link.upper_rad),
             armature=motor.reflected_inertia_kg_m2, damping=damping_extra + link.damping_nm_s)
        if link.mass_kg > 0.0:
            _sub(lb, "inertial", pos=(0.0, 0.0, -link.com_m), mass=link.mass_kg,
                 diaginertia=_cylinder_inertia(link.mass_kg, link.radius_m, link.length_m))
        else:
            _sub(lb, "inertial", pos="0 0 0", mass="1e-6", diaginertia="1e-9 1e-9 1e-9")
        if link.length_m > 0.0:
            _sub(lb, "geom", name=f"link{k}", type="capsule", fromto=(0.0, 0.0, 0.0, 0.0, 0.0, -link.length_m),
                 size=link.radius_m, rgba="0.7 0.7 0.7 1")
        parent = lb

    g = arm.gripper
    wrist = _sub(parent, "body", name="wrist", pos=(0.0, 0.0, -arm.links[-1].length_m))
    _sub(wrist, "geom", name="palm", type="box", size=(0.015, 0.5 * g.max_opening_m + FINGER_THICKNESS_M, 0.006),
         pos=(0.0, 0.0, -0.006), rgba="0.3 0.3 0.3 1")
    _sub(wrist, "site", name="tcp", pos=(0.0, 0.0, -g.length_m), size="0.006")
    # One moving jaw on a slide joint (the gap), one jaw fixed to the wrist: a single DOF, so no
    # coupling constraint has to be solved every step. The fixed jaw's inner face sits half a
    # payload diameter from the arm axis, so a grasped payload is centred under the arm. The moving
    # jaw is a light plate (a quarter of finger_mass_kg); the fixed side (jaw, horn, linkage) holds
    # the rest with its CoM placed so that the open gripper's CoM is on the arm axis. The CoM then
    # moves by (moving mass)·(max_opening - d)/(finger mass) between open and grasped: < 5 mm.
    finger_len = max(g.length_m - 0.012, 0.01)
    y_fixed = -0.5 * min(2.0 * vehicle.payload.radius_m, g.max_opening_m)
    jaw_half = (0.012, 0.5 * FINGER_THICKNESS_M, 0.5 * finger_len)
    jaw_z = -0.012 - 0.5 * finger_len
    m_move = max(0.25 * g.finger_mass_kg, 1e-4)
    m_fix = max(g.finger_mass_kg - m_move, 1e-4)
    y_move_open = y_fixed + g.max_opening_m + jaw_half[1]
    y_fix_com = -m_move * y_move_open / m_fix   # arm-axis frame
    # the fixed side is part of the wrist body (one body fewer to compute every step)
    _sub(wrist, "inertial", pos=(0.0, y_fix_com, -0.5 * g.length_m), mass=m_fix, diaginertia=(1e-6, 1e-6, 1e-6))
    _sub(wrist, "geom", name="jaw_fixed", type="box", size=jaw_half, pos=(0.0, y_fixed - jaw_half[1], jaw_z),
         friction="1.5 0.01 0.001", rgba="0.9 0.5 0.1 1")
    jaw = _sub(wrist, "body", name="jaw", pos=(0.0, y_fixed, 0.0))
    dgap = grip.gap_per_rad_m
    # the range reaches past the open gap so that an open gripper does not rest on a joint limit
    # (an active limit is a constraint row the solver would work on every step)
    _sub(jaw, "joint", name="gripper", type="slide", axis="0 1 0", range=(0.0, 1.1 * g.max_opening_m),
         armature=motor.reflected_inertia_kg_m2 / (dgap * dgap), damping=damping_extra / (dgap * dgap))
    _sub(jaw, "inertial", pos=(0.0, jaw_half[1], -0.5 * g.length_m), mass=m_move, diaginertia=(1e-6, 1e-6, 1e-6))
    _sub(jaw, "geom", name="jaw", type="box", size=jaw_half, pos=(0.0, jaw_half[1], jaw_z),
         friction="1.5 0.01 0.001", rgba="0.9 0.5 0.1 1")

    equality = ET.SubElement(root, "equality")
    if payload:
        pl = vehicle.payload
        base_enu = ned_to_enu(pl.position_ned_m)
        if pl.pedestal_height_m > 0.0:
            _sub(world, "geom", name="pedestal", type="box",
                 pos=(base_enu[0], base_enu[1], 0.5 * pl.pedestal_height_m),
                 size=(pl.radius_m * 1.6, pl.radius_m * 1.6, 0.5 * pl.pedestal_height_m),
                 rgba="0.55 0.45 0.35 1")
        pb = _sub(world, "body", name="payload",
                  pos=(base_enu[0], base_enu[1], base_enu[2] + pl.pedestal_height_m + 0.5 * pl.height_m))
        _sub(pb, "freejoint", name="payload_free")
        _sub(pb, "geom", name="payload", type="cylinder", size=(pl.radius_m, 0.5 * pl.height_m), mass=pl.mass_kg,
             friction="1.5 0.01 0.001",
             rgba="0.1 0.6 0.9 1")
        _sub(equality, "weld", name="grasp", body1="wrist", body2="payload", active="false", solref="0.01 1")

    contact = ET.SubElement(root, "contact")
    colliders = list(_VEHICLE_COLLIDERS) + [f"link{j}" for j, lk in enumerate(arm.links, start=1) if lk.length_m > 0.0]

    def pair(g1: str, g2: str, mu: float) -> None:
        _sub(contact, "pair", geom1=g1, geom2=g2, condim="3", friction=(mu, mu, 0.005 * mu, 1e-4, 1e-4),
             solref=_SOLREF, solimp=_SOLIMP)

    if not gimbal:
        for name in colliders:
            pair("ground", name, 1.0)
    if payload:
        for name in colliders:
            pair("payload", name, _GRIP_FRICTION if name.startswith(("jaw", "palm")) else 1.0)
        pair("payload", "ground", 1.0)
        if vehicle.payload.pedestal_height_m > 0.0:
            pair("payload", "pedestal", 1.0)

    act = ET.SubElement(root, "actuator")
    ratio = rot.drag_torque_ratio_m
    for i in range(4):
        _sub(act, "general", name=f"motor{i}", site=f"rotor{i}", dyntype="filter", dynprm=rot.time_constant_s,
             gaintype="fixed", gainprm=rot.max_thrust_n, biastype="none",
             ctrlrange=(0.0, THRUST_HEADROOM), actrange=(0.0, THRUST_HEADROOM),
             gear=(0.0, 0.0, 1.0, 0.0, 0.0, -spins[i] * ratio))
    kv = motor.back_emf_damping_nm_s
    names = [f"joint{k}" for k in range(1, len(arm.links) + 1)] + ["gripper"]
    for k, jn in enumerate(names, start=1):
        # the gripper servo acts on the gap through the mechanism: gear = servo rad per metre
        servo_gear = 1.0 / grip.gap_per_rad_m if jn == "gripper" else 1.0
        _sub(act, "general", name=("servo_gripper" if jn == "gripper" else f"servo{k}"), joint=jn,
             gear=(servo_gear, 0, 0, 0, 0, 0), gaintype="fixed", gainprm=motor.torque_per_volt_nm_v,
             biastype="affine", biasprm=(0.0, 0.0, -kv), ctrlrange=(-motor.supply_v, motor.supply_v))

    sensor = ET.SubElement(root, "sensor")
    _sub(sensor, "accelerometer", name="accel", site="imu")
    _sub(sensor, "gyro", name="gyro", site="imu")
    for k in range(4):
        _sub(sensor, "touch", name=f"foot{k}", site=f"foot{k}")

    ET.indent(root)
    return ET.tostring(root, encoding="unicode")


@dataclass(frozen=True, slots=True)
class JointIndices:
    """Addresses of the arm joints in a compiled model (servo-ID order: joints then gripper)."""

    qpos: np.ndarray     # joint1..N (rad), gripper (gap, m)
    qvel: np.ndarray


def joint_indices(model: mujoco.MjModel, n_arm_joints: int) -> JointIndices:
    names = [f"joint{k}" for k in range(1, n_arm_joints + 1)] + ["gripper"]
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in names]
    return JointIndices(
        qpos=np.array([model.jnt_qposadr[i] for i in ids]),
        qvel=np.array([model.jnt_dofadr[i] for i in ids]),
    )


def stand_clearance_m(vehicle: Vehicle) -> float:
    """Lowest gimbal pivot height: the gear's and the straight-down arm's (with gripper) reach,
    plus 5 cm (the stand leaves no contact with the floor)."""
    arm = vehicle.arm
    reach = arm.mount_frd_m[2] + sum(lk.length_m for lk in arm.links) + arm.gripper.length_m
    return max(vehicle.landing_gear.height_m, reach) + 0.05


def apply_body_drag(model: mujoco.MjModel, vehicle: Vehicle) -> None:
    """Body drag as free-joint damping: linear DOFs ``-KDV·v`` (world), angular ``-KDW·ω`` (body);
    on the gimbal stand (ball joint ``vehicle_ball``) the angular part only."""
    ball = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "vehicle_ball")
    if ball >= 0:
        adr = model.jnt_dofadr[ball]
        model.dof_damping[adr:adr + 3] = vehicle.body.drag_angular_nm_per_rad_s
        return
    adr = model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "vehicle_free")]
    model.dof_damping[adr:adr + 3] = vehicle.body.drag_linear_n_per_m_s
    model.dof_damping[adr + 3:adr + 6] = vehicle.body.drag_angular_nm_per_rad_s


def compile_model(
    vehicle: Vehicle,
    *,
    payload: bool = True,
    extra_masses: Iterable[PointMass | tuple[float, Iterable[float]]] = (),
    timestep_s: float = 0.001,
    drag: bool = True,
    mount: str = "free",
    stand_height_m: float = 1.5,
    stand_friction_nm: float = 0.02,
) -> mujoco.MjModel:
    """``build_mjcf`` compiled, with the body drag applied (``drag=False`` leaves it out)."""
    model = mujoco.MjModel.from_xml_string(
        build_mjcf(vehicle, payload=payload, extra_masses=extra_masses, timestep_s=timestep_s,
                   mount=mount, stand_height_m=stand_height_m, stand_friction_nm=stand_friction_nm)
    )
    if drag:
        apply_body_drag(model, vehicle)
    return model
