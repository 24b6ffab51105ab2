"""The generated MJCF: names, masses, frames and joint conventions as documented."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sitl.physics.disturbances import mass_at_rotor
from sitl.physics.frames import (
    enu_to_ned,
    frd_to_flu,
    ned_to_enu,
    quat_enu_flu_to_ned_frd,
    quat_from_yaw_ned,
    quat_ned_frd_to_enu_flu,
    quat_ned_frd_to_enu_flu_reference,
)
from sitl.physics.mjcf import build_mjcf, compile_model, gripper_geometry, joint_indices
from uamctl.model.vehicle import load_vehicle


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


def _quat_to_mat(q):
    m = np.zeros(9)
    mujoco.mju_quat2Mat(m, np.asarray(q, dtype=float))
    return m.reshape(3, 3)


def test_frame_conversion_matches_matrices():
    rng = np.random.default_rng(1)
    p = np.array([[0, 1, 0], [1, 0, 0], [0, 0, -1.0]])
    d = np.diag([1.0, -1.0, -1.0])
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        r_ned_frd = _quat_to_mat(q)
        q_enu = quat_ned_frd_to_enu_flu(q)
        np.testing.assert_allclose(_quat_to_mat(q_enu), p @ r_ned_frd @ d, atol=1e-12)
        np.testing.assert_allclose(q_enu, quat_ned_frd_to_enu_flu_reference(q), atol=1e-12)
        back = quat_enu_flu_to_ned_frd(q_enu)
        np.testing.assert_allclose(_quat_to_mat(back), r_ned_frd, atol=1e-12)
        v = rng.normal(size=3)
        np.testing.assert_allclose(enu_to_ned(ned_to_enu(v)), v)
        np.testing.assert_allclose(ned_to_enu(v), p @ v)
        np.testing.assert_allclose(frd_to_flu(v), d @ v)
    # heading 90 deg east in NED: the body x axis points east = ENU +x
    r = _quat_to_mat(quat_ned_frd_to_enu_flu(quat_from_yaw_ned(math.pi / 2)))
    np.testing.assert_allclose(r[:, 0], [1, 0, 0], atol=1e-12)


def test_model_compiles_with_documented_layout(vehicle):
    m = compile_model(vehicle)
    assert (m.nq, m.nv) == (18, 16)
    ji = joint_indices(m, 3)
    assert list(ji.qpos) == [7, 8, 9, 10] and list(ji.qvel) == [6, 7, 8, 9]
    names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(m.nu)]
    assert names == ["motor0", "motor1", "motor2", "motor3", "servo1", "servo2", "servo3", "servo_gripper"]
    expected = vehicle.total_mass_kg + vehicle.payload.mass_kg
    assert m.body_mass.sum() == pytest.approx(expected, abs=2e-5)
    np.testing.assert_allclose(m.dof_damping[:3], vehicle.body.drag_linear_n_per_m_s)
    np.testing.assert_allclose(m.dof_damping[3:6], vehicle.body.drag_angular_nm_per_rad_s)
    no_payload = compile_model(vehicle, payload=False, drag=False)
    assert no_payload.nq == 11 and not no_payload.dof_damping[:6].any()


def test_rotor_sites_and_spin_torque_signs(vehicle):
    m = compile_model(vehicle)
    for i, p in enumerate(vehicle.rotors.positions_frd_m()):
        sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"rotor{i}")
        np.testing.assert_allclose(m.site_pos[sid], frd_to_flu(p))
        gear = m.actuator_gear[i]
        s = vehicle.rotors.spin_directions()[i]
        # reaction torque about FRD +z for s = +1 is FLU -z
        assert gear[2] == 1.0 and gear[5] == pytest.approx(-s * vehicle.rotors.drag_torque_ratio_m)


def test_joint_conventions_positive_pitch_swings_forward(vehicle):
    m = compile_model(vehicle, payload=False)
    d = mujoco.MjData(m)
    tcp = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "tcp")
    mujoco.mj_kinematics(m, d)
    body = d.xpos[1].copy()
    down = d.site_xpos[tcp] - body
    reach = sum(lk.length_m for lk in vehicle.arm.links) + vehicle.arm.gripper.length_m
    np.testing.assert_allclose(down, [0, 0, -(reach + vehicle.arm.mount_frd_m[2])], atol=1e-9)
    d.qpos[8] = 0.3   # joint2 positive: tcp moves forward (body x = ENU +x at zero yaw)
    mujoco.mj_kinematics(m, d)
    assert d.site_xpos[tcp][0] - body[0] > 0.05
    d.qpos[8] = math.pi / 2
    d.qpos[7] = math.pi / 2  # joint1 +90 deg about FRD z: forward arm now points right (FRD +y = ENU -y)
    mujoco.mj_kinematics(m, d)
    rel = d.site_xpos[tcp] - body
    assert rel[1] < -0.2 and abs(rel[0]) < 1e-9


def test_extra_mass_and_gripper_geometry(vehicle):
    pm = mass_at_rotor(vehicle, 1, 0.13)
    m = mujoco.MjModel.from_xml_string(build_mjcf(vehicle, extra_masses=[pm]))
    bid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "extra_mass0")
    assert m.body_mass[bid] == pytest.approx(0.13)
    np.testing.assert_allclose(m.body_pos[bid], frd_to_flu(vehicle.rotors.positions_frd_m()[1]))
    g = gripper_geometry(vehicle)
    assert g.gap_m(g.open_rad) == pytest.approx(vehicle.arm.gripper.max_opening_m)
    assert g.gap_m(g.closed_rad) == 0.0
