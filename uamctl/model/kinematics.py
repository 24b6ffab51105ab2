"""Arm kinematics in the body FRD frame: joint frames, link centres of mass, Jacobians,
end-effector pose and the whole-vehicle centre of mass as a function of the joint angles.

Conventions (the vehicle TOML, ``uamctl/model/vehicle.py``):

* Everything is expressed in body FRD with the origin at the airframe CoM (arm removed).
* Joint 1 sits at ``arm.mount_frd_m``. A ``yaw`` joint turns about its parent's z axis, a
  ``pitch`` joint about its parent's y axis (right-hand rule). In the zero pose every link points
  straight down (+z FRD); a positive pitch swings the link forward (+x), because a rotation by
  ``a`` about +y maps +z to ``(sin a, 0, cos a)``.
* Link ``k``'s frame has its origin at joint ``k`` and its z axis along the link; joint ``k+1``
  is ``length_m`` down that z axis. The gripper hangs off the last link: its fingers' mass sits at
  half the gripper length past the wrist, and the tool centre point (TCP, where a grasped payload
  sits) at the full gripper length.

Inertial model of each link (what the vehicle file gives and what the MuJoCo model must match):
a solid cylinder of ``mass_kg`` and ``radius_m`` over the link's ``length_m``, with its CoM at
``com_m`` along the link, inertia taken about that CoM with the cylinder's central formula. The
gripper's fingers and a grasped payload are point masses merged into the last link.

All functions are pure and accept real or complex arrays (complex-step differentiation in
:mod:`uamctl.model.dynamics` relies on that: no ``abs``, no conjugation).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from uamctl.model.vehicle import Vehicle

Array = NDArray[Any]


@dataclass(frozen=True, slots=True)
class RigidBodyInertia:
    """Mass, CoM (in the body's own frame) and inertia about the CoM (in the same axes)."""

    mass_kg: float
    com_m: NDArray[np.float64]
    inertia_com_kg_m2: NDArray[np.float64]

    def merged(self, other: RigidBodyInertia) -> RigidBodyInertia:
        """The composite of two bodies rigidly fixed together (parallel-axis theorem)."""
        m = self.mass_kg + other.mass_kg
        if m <= 0.0:
            return RigidBodyInertia(0.0, np.zeros(3), np.zeros((3, 3)))
        c = (self.mass_kg * self.com_m + other.mass_kg * other.com_m) / m
        inertia = np.zeros((3, 3))
        for body in (self, other):
            d = body.com_m - c
            inertia = inertia + body.inertia_com_kg_m2 + body.mass_kg * (np.dot(d, d) * np.eye(3) - np.outer(d, d))
        return RigidBodyInertia(m, c, inertia)


def point_mass(mass_kg: float, position_m: ArrayLike) -> RigidBodyInertia:
    return RigidBodyInertia(float(mass_kg), np.asarray(position_m, dtype=float), np.zeros((3, 3)))


def cylinder_inertia_kg_m2(mass_kg: float, radius_m: float, length_m: float) -> NDArray[np.float64]:
    """Central inertia of a solid cylinder whose axis is z."""
    i_perp = mass_kg * (3.0 * radius_m**2 + length_m**2) / 12.0
    return np.diag([i_perp, i_perp, 0.5 * mass_kg * radius_m**2])


def rot_z(a: ArrayLike) -> Array:
    c, s = np.cos(a), np.sin(a)
    z, o = 0.0 * c, 1.0 + 0.0 * c
    return np.array([[c, -s, z], [s, c, z], [z, z, o]])


def rot_y(a: ArrayLike) -> Array:
    c, s = np.cos(a), np.sin(a)
    z, o = 0.0 * c, 1.0 + 0.0 * c
    return np.array([[c, z, s], [z, o, z], [-s, z, c]])


_AXES = {"yaw": np.array([0.0, 0.0, 1.0]), "pitch": np.array([0.0, 1.0, 0.0])}


@dataclass(frozen=True, slots=True)
class ArmGeometry:
    """The serial chain as numbers: what the kinematics and dynamics need from the vehicle."""

    mount_frd_m: NDArray[np.float64]
    joint_kinds: tuple[str, ...]
    """``"yaw"`` or ``"pitch"`` per joint."""
    link_lengths_m: NDArray[np.float64]
    links: tuple[RigidBodyInertia, ...]
    """Inertia of each link in its own frame (last link includes the gripper fingers)."""
    tcp_link_m: NDArray[np.float64]
    """Tool centre point in the last link's frame."""
    lower_rad: NDArray[np.float64]
    upper_rad: NDArray[np.float64]
    damping_nm_s: NDArray[np.float64]
    """Viscous friction at each joint (output side), from the vehicle's links."""

    @property
    def n_joints(self) -> int:
        return len(self.joint_kinds)

    @property
    def mass_kg(self) -> float:
        return float(sum(lk.mass_kg for lk in self.links))

    def with_payload(self, payload_kg: float) -> ArmGeometry:
        """The same arm holding a point mass at the TCP (a grasped object)."""
        if not payload_kg >= 0.0:
            raise ValueError(f"payload mass must be >= 0 kg, got {payload_kg!r}")
        if payload_kg == 0.0:
            return self
        last = self.links[-1].merged(point_mass(payload_kg, self.tcp_link_m))
        return ArmGeometry(
            self.mount_frd_m, self.joint_kinds, self.link_lengths_m, (*self.links[:-1], last),
            self.tcp_link_m, self.lower_rad, self.upper_rad, self.damping_nm_s,
        )

    @classmethod
    def from_vehicle(cls, vehicle: Vehicle) -> ArmGeometry:
        arm = vehicle.arm
        links = []
        for lk in arm.links:
            links.append(
                RigidBodyInertia(
                    lk.mass_kg,
                    np.array([0.0, 0.0, lk.com_m]),
                    cylinder_inertia_kg_m2(lk.mass_kg, lk.radius_m, lk.length_m),
                )
            )
        last_len = arm.links[-1].length_m
        fingers = point_mass(arm.gripper.finger_mass_kg, [0.0, 0.0, last_len + 0.5 * arm.gripper.length_m])
        links[-1] = links[-1].merged(fingers)
        return cls(
            mount_frd_m=np.asarray(arm.mount_frd_m, dtype=float),
            joint_kinds=tuple(lk.joint for lk in arm.links),
            link_lengths_m=np.array([lk.length_m for lk in arm.links]),
            links=tuple(links),
            tcp_link_m=np.array([0.0, 0.0, last_len + arm.gripper.length_m]),
            lower_rad=np.array([lk.lower_rad for lk in arm.links]),
            upper_rad=np.array([lk.upper_rad for lk in arm.links]),
            damping_nm_s=np.array([lk.damping_nm_s for lk in arm.links]),
        )


@dataclass(frozen=True, slots=True)
class ArmFrames:
    """Forward kinematics at one joint configuration, all in body FRD."""

    rotations: Array
    """(n, 3, 3): link k frame → body."""
    joint_origins_m: Array
    """(n, 3): position of joint k."""
    joint_axes: Array
    """(n, 3): unit axis of joint k."""
    link_coms_m: Array
    """(n, 3): CoM of link k."""
    tcp_m: Array
    """(3,): tool centre point."""


def forward_kinematics(geom: ArmGeometry, q_rad: ArrayLike) -> ArmFrames:
    q = np.asarray(q_rad)
    n = geom.n_joints
    if q.shape != (n,):
        raise ValueError(f"expected {n} joint angles, got shape {q.shape}")
    dtype = np.result_type(q, np.float64)
    rots = np.empty((n, 3, 3), dtype=dtype)
    origins = np.empty((n, 3), dtype=dtype)
    axes = np.empty((n, 3), dtype=dtype)
    coms = np.empty((n, 3), dtype=dtype)
    r_parent = np.eye(3, dtype=dtype)
    o = geom.mount_frd_m.astype(dtype)
    for k in range(n):
        kind = geom.joint_kinds[k]
        if k > 0:
            o = o + r_parent[:, 2] * geom.link_lengths_m[k - 1]
        axes[k] = r_parent @ _AXES[kind]
        r_k = r_parent @ (rot_z(q[k]) if kind == "yaw" else rot_y(q[k]))
        rots[k] = r_k
        origins[k] = o
        coms[k] = o + r_k @ geom.links[k].com_m
        r_parent = r_k
    tcp = origins[-1] + rots[-1] @ geom.tcp_link_m
    return ArmFrames(rots, origins, axes, coms, tcp)


def point_jacobian(frames: ArmFrames, point_m: ArrayLike, upto: int) -> Array:
    """3×n linear Jacobian of a point rigidly attached to link ``upto`` (joints after it: 0)."""
    p = np.asarray(point_m)
    n = frames.joint_axes.shape[0]
    jac = np.zeros((3, n), dtype=np.result_type(p, frames.joint_axes))
    for j in range(upto + 1):
        jac[:, j] = np.cross(frames.joint_axes[j], p - frames.joint_origins_m[j])
    return jac


def angular_jacobian(frames: ArmFrames, upto: int) -> Array:
    """3×n angular-velocity Jacobian of link ``upto`` relative to the body, in body axes."""
    n = frames.joint_axes.shape[0]
    jac = np.zeros((3, n), dtype=frames.joint_axes.dtype)
    jac[:, : upto + 1] = frames.joint_axes[: upto + 1].T
    return jac


@dataclass(frozen=True, slots=True)
class EndEffectorPose:
    position_frd_m: NDArray[np.float64]
    rotation_frd: NDArray[np.float64]
    """Last link frame → body (its z axis points from the wrist to the fingertips)."""


def end_effector_pose(geom: ArmGeometry, q_rad: ArrayLike) -> EndEffectorPose:
    f = forward_kinematics(geom, q_rad)
    return EndEffectorPose(np.real(f.tcp_m), np.real(f.rotations[-1]))


def end_effector_jacobian(geom: ArmGeometry, q_rad: ArrayLike) -> NDArray[np.float64]:
    """6×n geometric Jacobian of the TCP relative to the body: rows (v_frd, ω_frd)."""
    f = forward_kinematics(geom, q_rad)
    n = geom.n_joints
    return np.vstack([point_jacobian(f, f.tcp_m, n - 1), angular_jacobian(f, n - 1)])


def arm_com_frd_m(geom: ArmGeometry, q_rad: ArrayLike) -> NDArray[np.float64]:
    """Centre of mass of the arm alone (links, fingers and any payload merged in ``geom``)."""
    f = forward_kinematics(geom, q_rad)
    masses = np.array([lk.mass_kg for lk in geom.links])
    return (masses @ f.link_coms_m) / masses.sum()


def vehicle_com_offset_frd_m(
    vehicle: Vehicle, q_rad: ArrayLike, payload_kg: float = 0.0
) -> NDArray[np.float64]:
    """Whole-vehicle CoM relative to the body origin (the airframe CoM), body FRD.

    The airframe's CoM is the origin; the landing gear's is on the body z axis at half its height
    (four legs symmetric in x and y, as :class:`uamctl.model.dynamics.BaseInertia` models them).
    This is the offset the flight laws add to their moment arm: a 0.3 kg arm swung forward moves
    the CoM by centimetres.
    """
    geom = ArmGeometry.from_vehicle(vehicle).with_payload(payload_kg)
    body_kg, gear_kg = vehicle.body.mass_kg, vehicle.landing_gear.mass_kg
    arm_kg = geom.mass_kg
    moment = arm_kg * arm_com_frd_m(geom, q_rad) + gear_kg * np.array([0.0, 0.0, 0.5 * vehicle.landing_gear.height_m])
    return moment / (arm_kg + body_kg + gear_kg)
