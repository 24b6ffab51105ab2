"""Reading the SITL's MJCF (``sitl.physics.mjcf``) back into our model's terms.

MuJoCo side: world ENU, body FLU, freejoint qvel = (world linear velocity, body angular
velocity), then joint1..3, gripper, two finger slides. Ours: NED/FRD, ξ = (p, ZYX Euler, η).
"""

from __future__ import annotations

import mujoco
import numpy as np

from uamctl.model.dynamics import BaseInertia, UamDynamics, euler_rate_matrix, euler_to_rotation
from uamctl.model.kinematics import ArmGeometry, RigidBodyInertia

P_NED_TO_ENU = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
F_FRD_TO_FLU = np.diag([1.0, -1.0, -1.0])


def euler_rate_matrix_dot(phi, theta, phid, thetad):
    sp, cp, st, ct = np.sin(phi), np.cos(phi), np.sin(theta), np.cos(theta)
    return np.array(
        [
            [0.0, 0.0, -ct * thetad],
            [0.0, -sp * phid, cp * ct * phid - sp * st * thetad],
            [0.0, -cp * phid, -sp * ct * phid - cp * st * thetad],
        ]
    )


def _dof(model, joint):
    return model.jnt_dofadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)]


def _qpos(model, joint):
    return model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, joint)]


def mujoco_terms_in_xi(model, data, xi, xid):
    """MuJoCo's M and bias of the vehicle + arm DOFs (gripper DOFs at rest) in our ξ."""
    r = euler_to_rotation(*xi[3:6])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, (P_NED_TO_ENU @ r @ F_FRD_TO_FLU).ravel())
    w = euler_rate_matrix(xi[3], xi[4])
    data.qpos[:] = model.qpos0
    data.qvel[:] = 0.0
    q0 = _qpos(model, "vehicle_free")
    data.qpos[q0:q0 + 3] = P_NED_TO_ENU @ xi[:3]
    data.qpos[q0 + 3:q0 + 7] = quat
    v0 = _dof(model, "vehicle_free")
    data.qvel[v0:v0 + 3] = P_NED_TO_ENU @ xid[:3]
    data.qvel[v0 + 3:v0 + 6] = F_FRD_TO_FLU @ w @ xid[3:6]
    idx = [v0 + i for i in range(6)]
    for k in range(3):
        data.qpos[_qpos(model, f"joint{k + 1}")] = xi[6 + k]
        data.qvel[_dof(model, f"joint{k + 1}")] = xid[6 + k]
        idx.append(_dof(model, f"joint{k + 1}"))
    mujoco.mj_forward(model, data)
    m = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, m)
    idx = np.array(idx)
    m_sel = m[np.ix_(idx, idx)]
    t = np.eye(9)
    t[0:3, 0:3] = P_NED_TO_ENU
    t[3:6, 3:6] = F_FRD_TO_FLU @ w
    td = np.zeros((9, 9))
    td[3:6, 3:6] = F_FRD_TO_FLU @ euler_rate_matrix_dot(xi[3], xi[4], xid[3], xid[4])
    return t.T @ m_sel @ t, t.T @ (m_sel @ td @ xid + data.qfrc_bias[idx])


def mujoco_inertials_as_model(model, vehicle) -> UamDynamics:
    """Our dynamics built from the compiled MJCF's inertial parameters (zero pose, level)."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    bid = {model.body(i).name: i for i in range(model.nbody)}

    def inertial_in(owner: str, body: int) -> RigidBodyInertia:
        ro, po = data.xmat[bid[owner]].reshape(3, 3), data.xpos[bid[owner]]
        ri = data.ximat[body].reshape(3, 3)
        com = F_FRD_TO_FLU @ ro.T @ (data.xipos[body] - po)
        inertia = F_FRD_TO_FLU @ ro.T @ ri @ np.diag(model.body_inertia[body]) @ ri.T @ ro @ F_FRD_TO_FLU
        return RigidBodyInertia(float(model.body_mass[body]), com, inertia)

    geom = ArmGeometry.from_vehicle(vehicle)
    link_names = [f"link_{lk.name}" for lk in vehicle.arm.links]
    link_ids = [bid[n] for n in link_names]

    def owner(body: int) -> str:
        """The rigid part a body belongs to with the gripper at rest: a link or the vehicle."""
        b = body
        while b != 0:
            if b in link_ids:
                return model.body(b).name
            b = model.body_parentid[b]
        return "vehicle"

    links = [inertial_in(n, bid[n]) for n in link_names]
    base = inertial_in("vehicle", bid["vehicle"])
    for b in range(1, model.nbody):
        name = model.body(b).name
        if name in link_names or name == "vehicle":
            continue
        o = owner(b)
        part = inertial_in(o, b)
        if o == "vehicle":
            base = base.merged(part)
        else:
            links[link_names.index(o)] = links[link_names.index(o)].merged(part)
    geom = ArmGeometry(geom.mount_frd_m, geom.joint_kinds, geom.link_lengths_m, tuple(links), geom.tcp_link_m,
                       geom.lower_rad, geom.upper_rad, geom.damping_nm_s)
    armature = np.array([model.dof_armature[_dof(model, f"joint{k + 1}")] for k in range(3)])
    return UamDynamics(geom, BaseInertia(base.mass_kg, base.com_m, base.inertia_com_kg_m2), armature,
                       -float(model.opt.gravity[2]))
