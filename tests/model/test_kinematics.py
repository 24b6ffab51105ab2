import numpy as np
import pytest

from uamctl.model.kinematics import (
    ArmGeometry,
    arm_com_frd_m,
    end_effector_jacobian,
    end_effector_pose,
    forward_kinematics,
    vehicle_com_offset_frd_m,
)
from uamctl.model.vehicle import load_vehicle

V = load_vehicle()
G = ArmGeometry.from_vehicle(V)
MOUNT_Z = 0.06
L1, L2, L3, LG = 0.04, 0.14, 0.12, 0.06


def test_zero_pose_points_straight_down():
    ee = end_effector_pose(G, [0.0, 0.0, 0.0])
    np.testing.assert_allclose(ee.position_frd_m, [0.0, 0.0, MOUNT_Z + L1 + L2 + L3 + LG], atol=1e-15)
    np.testing.assert_allclose(ee.rotation_frd, np.eye(3), atol=1e-15)


def test_positive_pitch_swings_forward_and_yaw_turns_it_right():
    ee = end_effector_pose(G, [0.0, np.pi / 2, 0.0])
    np.testing.assert_allclose(ee.position_frd_m, [L2 + L3 + LG, 0.0, MOUNT_Z + L1], atol=1e-12)
    # Elbow folded back by -90 deg from there: forearm points down again.
    ee = end_effector_pose(G, [0.0, np.pi / 2, -np.pi / 2])
    np.testing.assert_allclose(ee.position_frd_m, [L2, 0.0, MOUNT_Z + L1 + L3 + LG], atol=1e-12)
    # Yaw +90 deg about body z (FRD: nose towards the right wing) then swing: the arm points right.
    ee = end_effector_pose(G, [np.pi / 2, np.pi / 2, 0.0])
    np.testing.assert_allclose(ee.position_frd_m, [0.0, L2 + L3 + LG, MOUNT_Z + L1], atol=1e-12)


def test_jacobian_matches_finite_differences():
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-2.0, 2.0, 3)
        jac = end_effector_jacobian(G, q)
        h = 1e-6
        num = np.zeros((3, 3))
        for j in range(3):
            dq = np.zeros(3)
            dq[j] = h
            num[:, j] = (end_effector_pose(G, q + dq).position_frd_m - end_effector_pose(G, q - dq).position_frd_m) / (2 * h)
        np.testing.assert_allclose(jac[:3], num, atol=1e-9)
        # Angular part: R(q + h e_j) R(q)^T ≈ I + h [w_j]x
        for j in range(3):
            dq = np.zeros(3)
            dq[j] = h
            dr = (end_effector_pose(G, q + dq).rotation_frd - end_effector_pose(G, q - dq).rotation_frd) / (2 * h)
            wx = dr @ end_effector_pose(G, q).rotation_frd.T
            np.testing.assert_allclose([wx[2, 1], wx[0, 2], wx[1, 0]], jac[3:, j], atol=1e-8)


def test_link_coms_and_vehicle_com_offset_by_hand():
    f = forward_kinematics(G, np.zeros(3))
    np.testing.assert_allclose(f.link_coms_m[0], [0, 0, MOUNT_Z + 0.02])
    np.testing.assert_allclose(f.link_coms_m[1], [0, 0, MOUNT_Z + L1 + 0.10])
    # Forearm 0.085 kg at 0.09 m merged with the fingers 0.035 kg at 0.12 + 0.03 m.
    z3 = MOUNT_Z + L1 + L2 + (0.085 * 0.09 + 0.035 * 0.15) / 0.12
    np.testing.assert_allclose(f.link_coms_m[2], [0, 0, z3])
    arm_kg = 0.085 + 0.090 + 0.085 + 0.035
    base_kg = 1.84 + 0.08
    expected_z = (0.085 * (MOUNT_Z + 0.02) + 0.090 * (MOUNT_Z + L1 + 0.10) + 0.12 * z3 + 0.08 * 0.15) / (arm_kg + base_kg)
    np.testing.assert_allclose(vehicle_com_offset_frd_m(V, np.zeros(3)), [0, 0, expected_z], atol=1e-15)
    # Arm swung forward horizontally with a grasped 0.15 kg payload: CoM moves forward.
    off = vehicle_com_offset_frd_m(V, [0.0, np.pi / 2, 0.0], payload_kg=0.15)
    x_expected = (0.090 * 0.10 + 0.085 * (L2 + 0.09) + 0.035 * (L2 + L3 + LG / 2) + 0.15 * (L2 + L3 + LG)) / (arm_kg + 0.15 + base_kg)
    assert off[0] == pytest.approx(x_expected, rel=1e-12)
    assert off[1] == pytest.approx(0.0, abs=1e-15)


def test_payload_and_shape_validation():
    with pytest.raises(ValueError, match="payload"):
        G.with_payload(-1.0)
    with pytest.raises(ValueError, match="3 joint angles"):
        forward_kinematics(G, [0.0, 0.0])
    heavy = G.with_payload(1.0)
    assert heavy.mass_kg == pytest.approx(G.mass_kg + 1.0)
    assert arm_com_frd_m(heavy, np.zeros(3))[2] > arm_com_frd_m(G, np.zeros(3))[2]
