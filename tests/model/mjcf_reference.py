"""A minimal MJCF of the vehicle built here from the model's own inertial numbers, in NED/FRD
(gravity +z), so MuJoCo's rigid-body algorithms check ours independently of the SITL's MJCF."""

from __future__ import annotations

import numpy as np

from uamctl.model.dynamics import BaseInertia
from uamctl.model.kinematics import ArmGeometry


def _v(a) -> str:
    return " ".join(f"{float(x):.17g}" for x in np.ravel(a))


def minimal_mjcf(geom: ArmGeometry, base: BaseInertia, armature, gravity_m_s2: float) -> str:
    axes = {"yaw": "0 0 1", "pitch": "0 1 0"}
    inner = ""
    for k in reversed(range(geom.n_joints)):
        link = geom.links[k]
        i = link.inertia_com_kg_m2
        pos = geom.mount_frd_m if k == 0 else np.array([0.0, 0.0, geom.link_lengths_m[k - 1]])
        inner = (
            f'<body name="link{k}" pos="{_v(pos)}">'
            f'<joint name="j{k}" type="hinge" axis="{axes[geom.joint_kinds[k]]}" armature="{float(armature[k]):.17g}"/>'
            f'<inertial pos="{_v(link.com_m)}" mass="{link.mass_kg:.17g}" '
            f'fullinertia="{_v([i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]])}"/>'
            f"{inner}</body>"
        )
    ib = base.inertia_com_kg_m2
    return (
        '<mujoco model="uam-ned"><option gravity="0 0 ' + f"{gravity_m_s2:.17g}" + '"/>'
        '<worldbody><body name="base"><freejoint/>'
        f'<inertial pos="{_v(base.com_frd_m)}" mass="{base.mass_kg:.17g}" '
        f'fullinertia="{_v([ib[0, 0], ib[1, 1], ib[2, 2], ib[0, 1], ib[0, 2], ib[1, 2]])}"/>'
        f"{inner}</body></worldbody></mujoco>"
    )
