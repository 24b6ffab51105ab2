"""The plant's physics against closed forms and against MuJoCo's own dynamics."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sitl.physics.disturbances import Disturbances, PointMass, mass_at_rotor
from sitl.physics.plant import Plant, hover_command, thrust_fraction
from uamctl.constants import G0_M_S2
from uamctl.model.servo_motor import MotorConstants
from uamctl.model.vehicle import load_vehicle

STRAIGHT_DOWN = (0.0, 0.0, 0.0)


@pytest.fixture(scope="module")
def vehicle():
    return load_vehicle()


def _spin_up(plant: Plant) -> None:
    """Put the rotor lag states at their commanded values (skip the spin-up transient)."""
    plant.data.act[0:4] = plant.data.ctrl[0:4]
    mujoco.mj_forward(plant.model, plant.data)


def _no_gravity_no_drag(plant: Plant) -> None:
    plant.model.opt.gravity[:] = 0.0
    plant.model.dof_damping[0:6] = 0.0


@pytest.mark.parametrize("dt", [0.001, 0.0005])
def test_hover_command_balances_weight(vehicle, dt):
    p = Plant(vehicle, timestep_s=dt)
    assert p.timestep_s == dt
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    u = hover_command(vehicle)
    # the command the vehicle file predicts, found instead by bisection on MuJoCo's vertical acceleration
    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        p.set_motor_commands([mid] * 4)
        _spin_up(p)
        lo, hi = (mid, hi) if p.data.qacc[2] < 0.0 else (lo, mid)
    assert 0.5 * (lo + hi) == pytest.approx(u, abs=2e-5)
    p.set_motor_commands([u] * 4)
    _spin_up(p)
    t = p.truth()
    total_thrust = float(np.sum(t.rotor_thrust_n))
    assert total_thrust == pytest.approx(vehicle.total_mass_kg * G0_M_S2, rel=1e-5)
    assert p.data.qacc[2] == pytest.approx(0.0, abs=1e-3)
    # an ideal accelerometer in hover reads thrust/mass upwards: -g along FRD z (the open jaw of
    # the one-sided gripper sits 2 cm off the arm axis: a 0.2 mm CoM offset rolls the body a little)
    np.testing.assert_allclose(t.specific_force_frd_m_s2, [0.0, 0.0, -G0_M_S2], atol=5e-3)
    p.advance(round(0.5 / dt))
    t = p.truth()
    assert abs(t.velocity_ned_m_s[2]) < 2e-3 and not t.on_ground
    np.testing.assert_allclose(t.angular_velocity_frd_rad_s, 0.0, atol=5e-3)


def test_free_fall_matches_g(vehicle):
    p = Plant(vehicle)
    p.model.dof_damping[0:6] = 0.0
    p.reset(position_ned_m=(0.0, 0.0, -50.0), joint_rad=STRAIGHT_DOWN)
    p.advance(10)  # let the first step's dynamics fill the accelerometer
    z0, v0, t0 = p.truth().position_ned_m[2], p.truth().velocity_ned_m_s[2], p.time_s
    p.advance(500)
    t = p.truth()
    dt = t.time_s - t0
    assert t.velocity_ned_m_s[2] - v0 == pytest.approx(G0_M_S2 * dt, rel=1e-9)
    assert t.position_ned_m[2] - z0 == pytest.approx(v0 * dt + 0.5 * G0_M_S2 * dt * dt, rel=2e-3)
    np.testing.assert_allclose(t.specific_force_frd_m_s2, 0.0, atol=1e-9)


def _swing(vehicle, integrator: int):
    p = Plant(vehicle)
    p.model.opt.integrator = integrator
    _no_gravity_no_drag(p)
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    m, d = p.model, p.data
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    upper = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "link_upper_arm")
    mujoco.mj_subtreeVel(m, d)
    com0 = d.subtree_com[b].copy()
    p.set_servo_voltages([0.0, 8.0, 0.0, 0.0])  # swing the upper arm forward
    p.advance(300)
    mujoco.mj_forward(m, d)
    mujoco.mj_subtreeVel(m, d)
    momentum = d.subtree_linvel[b] * m.body_subtreemass[b]
    arm_momentum = d.subtree_linvel[upper] * m.body_subtreemass[upper]
    return p, momentum, d.subtree_angmom[b].copy(), d.subtree_com[b] - com0, arm_momentum


def test_arm_swing_conserves_momentum_and_body_counter_rotates(vehicle):
    # MuJoCo's dynamics integrated accurately (RK4): momentum of the whole system stays zero
    p, lin, ang, dcom, arm = _swing(vehicle, mujoco.mjtIntegrator.mjINT_RK4)
    t = p.truth()
    assert t.joint_velocity_rad_s[1] > 2.0  # the arm really swings
    assert np.linalg.norm(arm) > 0.05       # ... and carries momentum the body must cancel
    np.testing.assert_allclose(lin, 0.0, atol=1e-9)
    np.testing.assert_allclose(ang, 0.0, atol=1e-9)
    np.testing.assert_allclose(dcom, 0.0, atol=1e-9)
    # the arm swings forward (+ about FRD y): the body pitches the other way, and moves back
    assert t.angular_velocity_frd_rad_s[1] < -0.05
    assert t.position_ned_m[0] < -1e-3
    # the plant's semi-implicit 1 ms integrator drifts at first order: < 0.5 % of the arm's momentum
    _, lin, ang, dcom, arm = _swing(vehicle, mujoco.mjtIntegrator.mjINT_IMPLICITFAST)
    assert np.linalg.norm(lin) < 5e-3 * np.linalg.norm(arm)
    assert np.linalg.norm(dcom) < 1e-4


def test_arm_reaction_on_body_matches_inverse_dynamics(vehicle):
    p = Plant(vehicle)
    _no_gravity_no_drag(p)
    # explicit Euler without implicit damping: qacc is the continuous-time forward dynamics
    p.model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    p.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_EULERDAMP
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=(0.3, 0.8, -0.5))
    m, d = p.model, p.data
    p.set_servo_voltages([5.0, -7.0, 9.0, 0.0])
    p.advance(50)  # joints moving: Coriolis terms present
    mujoco.mj_forward(m, d)
    qacc = d.qacc.copy()
    # (1) inverse dynamics of the forward solution gives back exactly the applied forces (MuJoCo's
    # inverse takes out passive and constraint forces itself); the floating base's rows are zero:
    # nothing outside pushes on the vehicle
    assert not d.xfrc_applied.any()
    applied = d.qfrc_actuator + d.qfrc_applied
    mujoco.mj_inverse(m, d)
    np.testing.assert_allclose(d.qfrc_inverse, applied, atol=1e-8)
    np.testing.assert_allclose(d.qfrc_inverse[0:6], 0.0, atol=1e-8)
    # (2) the wrench the arm's first link puts on the body (MuJoCo RNE, cfrc_int) equals the
    # body's own Newton-Euler m·a, I·α + ω×Iω written out by hand
    d.qacc[:] = qacc
    mujoco.mj_forward(m, d)
    mujoco.mj_rnePostConstraint(m, d)
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    link1 = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "link_base")
    gear = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "landing_gear")
    assert link1 > 0 and gear > 0
    # cfrc_int: [torque, force] the parent exerts on the child, world axes, torque about the CoM of
    # the kinematic tree (subtree_com of the tree's root body). Reaction on the body = -cfrc_int.
    c0 = d.subtree_com[m.body_rootid[b]]
    torque_on_body = -d.cfrc_int[link1, 0:3]
    force_on_body = -d.cfrc_int[link1, 3:6]
    # body + rigidly attached children (gear, spare mass slots) as one rigid body
    rigid = [i for i in range(m.nbody) if i == b or (m.body_parentid[i] == b and m.body_jntnum[i] == 0)]
    lin = np.zeros(3)
    ang = np.zeros(3)
    w_world = d.xmat[b].reshape(3, 3) @ d.qvel[3:6]
    alpha_world = d.xmat[b].reshape(3, 3) @ qacc[3:6]
    for i in rigid:
        mass = m.body_mass[i]
        r = d.xipos[i] - d.xpos[b]
        acc = qacc[0:3] + np.cross(alpha_world, r) + np.cross(w_world, np.cross(w_world, r))
        rmat = d.ximat[i].reshape(3, 3)
        inertia = rmat @ np.diag(m.body_inertia[i]) @ rmat.T
        lin += mass * acc
        ang += inertia @ alpha_world + np.cross(w_world, inertia @ w_world) + np.cross(d.xipos[i] - c0, mass * acc)
    np.testing.assert_allclose(force_on_body, lin, atol=1e-6)
    np.testing.assert_allclose(torque_on_body, ang, atol=1e-6)
    assert np.linalg.norm(force_on_body) > 0.1 and np.linalg.norm(torque_on_body) > 0.01


def test_rotor_lag_reaches_63_percent_at_tau(vehicle):
    p = Plant(vehicle)
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    p.set_motor_commands([0.7] * 4)
    final = vehicle.rotors.max_thrust_n * float(thrust_fraction(np.array([0.7]), vehicle.rotors.thrust_curve_quadratic, vehicle.rotors.idle_command, True)[0])
    n = round(vehicle.rotors.time_constant_s / p.timestep_s)
    p.advance(n)
    t = p.truth()
    np.testing.assert_allclose(t.rotor_thrust_n / final, 1.0 - math.exp(-1.0), atol=0.005)
    p.advance(20 * n)
    np.testing.assert_allclose(p.truth().rotor_thrust_n, final, rtol=1e-6)
    np.testing.assert_allclose(p.truth().rotor_speed_rad_s, vehicle.rotors.max_speed_rad_s * math.sqrt(final / vehicle.rotors.max_thrust_n), rtol=1e-6)


@pytest.mark.parametrize(("pair", "sign"), [((0, 1), +1.0), ((2, 3), -1.0)])
def test_yaw_torque_sign_per_spin_direction(vehicle, pair, sign):
    p = Plant(vehicle)
    _no_gravity_no_drag(p)
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    u = np.zeros(4)
    u[list(pair)] = 0.5
    p.set_motor_commands(u)
    _spin_up(p)
    t = p.truth()
    # a diagonal pair: roll and pitch cancel, the drag torque of the two rotors remains
    assert abs(t.angular_accel_frd_rad_s2[0]) < 1e-6 and abs(t.angular_accel_frd_rad_s2[1]) < 1e-6
    assert sign * t.angular_accel_frd_rad_s2[2] > 0.1
    # generalized force on the body's yaw (FLU z): -(kQ/kT)·Σ sᵢTᵢ (the other two idle when armed)
    spins = np.array(vehicle.rotors.spin_directions())
    expected_frd_z = vehicle.rotors.drag_torque_ratio_m * float(spins @ t.rotor_thrust_n)
    assert t.rotor_thrust_n[pair[0]] > 10 * t.rotor_thrust_n[[i for i in range(4) if i not in pair][0]]
    assert -p.data.qfrc_actuator[5] == pytest.approx(expected_frd_z, rel=1e-9)


def test_motor_failure_reduces_thrust(vehicle):
    p = Plant(vehicle)
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    u = hover_command(vehicle)
    p.set_motor_commands([u] * 4)
    _spin_up(p)
    healthy = p.truth().rotor_thrust_n.copy()
    p.fail_motor(2, 0.5)
    p.fail_motor(3, 0.0)
    p.advance(1000)
    t = p.truth()
    assert t.rotor_thrust_n[2] == pytest.approx(0.5 * healthy[2], rel=1e-6)
    assert t.rotor_thrust_n[3] == pytest.approx(0.0, abs=1e-9)
    assert t.rotor_thrust_n[0] == pytest.approx(healthy[0], rel=1e-9)
    assert t.rotor_speed_rad_s[3] < 0.1  # spun down (the lag decays exponentially)
    assert t.velocity_ned_m_s[2] > 1.0  # it falls
    with pytest.raises(ValueError):
        p.fail_motor(4, 0.0)


def test_grasped_payload_adds_its_weight(vehicle):
    p = Plant(vehicle)
    p.model.dof_damping[0:6] = 0.0
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    p.attach_payload()
    assert p.truth().payload_attached
    p.set_motor_commands([hover_command(vehicle)] * 4)
    _spin_up(p)
    p.advance(200)
    t0, v0 = p.time_s, p.truth().velocity_ned_m_s[2]
    p.advance(300)
    accel = (p.truth().velocity_ned_m_s[2] - v0) / (p.time_s - t0)
    mp, mv = vehicle.payload.mass_kg, vehicle.total_mass_kg
    assert accel == pytest.approx(G0_M_S2 * mp / (mp + mv), rel=0.02)
    # with the payload counted in the hover command, it holds height
    p.set_motor_commands([hover_command(vehicle, extra_mass_kg=mp)] * 4)
    _spin_up(p)
    p.advance(100)
    t0, v0 = p.time_s, p.truth().velocity_ned_m_s[2]
    p.advance(300)
    assert abs((p.truth().velocity_ned_m_s[2] - v0) / (p.time_s - t0)) < 0.02
    assert p.truth().payload_attached
    assert p.total_mass_kg() == pytest.approx(mp + mv, abs=1e-4)


def test_gripper_closes_on_payload_and_releases(vehicle):
    p = Plant(vehicle)
    _no_gravity_no_drag(p)
    p.reset(position_ned_m=(1.9, 0.0, -3.0), joint_rad=STRAIGHT_DOWN)
    p.attach_payload()
    p.release_payload()
    p._set_gripper_gap(vehicle.arm.gripper.max_opening_m)  # the test places the jaws open
    mujoco.mj_forward(p.model, p.data)
    p.advance(1)  # the grasp check sees the jaws open (it runs once per advance)
    assert not p.truth().payload_attached
    closing = -6.0 if vehicle.arm.gripper.closed_position_tick < vehicle.arm.gripper.open_position_tick else 6.0
    p.set_servo_voltages([0.0, 0.0, 0.0, closing])
    p.advance(400)
    t = p.truth()
    assert t.payload_attached
    assert t.gripper_opening_m == pytest.approx(2 * vehicle.payload.radius_m, abs=0.003)
    # the servo stalls against the payload: its torque is the stall torque at this voltage
    c = MotorConstants.from_vehicle(vehicle)
    assert p.servo_torques_nm()[-1] == pytest.approx(closing * c.torque_per_volt_nm_v, rel=0.02)
    p.set_servo_voltages([0.0, 0.0, 0.0, -closing])
    p.advance(300)
    t = p.truth()
    assert not t.payload_attached and t.gripper_opening_m > 0.06
    # a release by fiat with the jaws still closed is not undone by the next grasp check ...
    p.set_servo_voltages([0.0, 0.0, 0.0, closing])
    p.advance(300)
    assert p.truth().payload_attached
    p.release_payload()
    p.advance(50)
    assert not p.truth().payload_attached
    # ... only a new open-close cycle grasps again
    p.set_servo_voltages([0.0, 0.0, 0.0, -closing])
    p.advance(300)
    p.set_servo_voltages([0.0, 0.0, 0.0, closing])
    p.advance(300)
    assert p.truth().payload_attached


def test_landing_gear_contact_takeoff_and_landing(vehicle, pilot):
    p = Plant(vehicle)
    home = [lk.home_rad for lk in vehicle.arm.links]
    p.advance(300)
    t = p.truth()
    assert t.on_ground
    assert t.position_ned_m[2] == pytest.approx(-vehicle.landing_gear.height_m, abs=0.003)
    np.testing.assert_allclose(t.specific_force_frd_m_s2, [0.0, 0.0, -G0_M_S2], atol=0.05)
    u = hover_command(vehicle)
    pilot(p, 0.3, home, 100)  # spinning, below hover: stays on the ground
    assert p.truth().on_ground
    pilot(p, u + 0.06, home, 250)  # take-off
    t = p.truth()
    assert not t.on_ground and t.position_ned_m[2] < -0.45 and t.velocity_ned_m_s[2] < -0.3
    landed_at = None
    for k in range(200):
        pilot(p, u - 0.05, home, 10)
        if p.truth().on_ground:
            landed_at = k
            break
    assert landed_at is not None
    t = p.truth()
    assert abs(t.q_wxyz[1]) < 0.1 and abs(t.q_wxyz[2]) < 0.1  # landed on its feet


def test_point_mass_on_rear_left_arm_tilts_the_hover(vehicle):
    pm = mass_at_rotor(vehicle, 1, 0.13)
    p = Plant(vehicle, disturbances=Disturbances(point_masses=(pm,)))
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    assert p.total_mass_kg() == pytest.approx(vehicle.total_mass_kg + 0.13, abs=1e-5)
    p.set_motor_commands([hover_command(vehicle, 0.13)] * 4)
    _spin_up(p)
    a = p.truth().angular_accel_frd_rad_s2
    # mass behind (-x) and left (-y): nose-up pitch (+y torque FRD) and left roll (-x torque)
    assert a[1] > 0.1 and a[0] < -0.1
    # a runtime point mass does the same
    q = Plant(vehicle)
    q.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    q.set_point_mass(0, 0.13, pm.position_frd_m)
    q.set_motor_commands([hover_command(vehicle, 0.13)] * 4)
    _spin_up(q)
    np.testing.assert_allclose(q.truth().angular_accel_frd_rad_s2, a, rtol=1e-4)


def test_model_parameter_errors(vehicle):
    p = Plant(vehicle, disturbances=Disturbances(mass_scale=1.2, thrust_scale=0.9))
    assert p.total_mass_kg() == pytest.approx(vehicle.total_mass_kg + 0.2 * vehicle.body.mass_kg, abs=1e-5)
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    extra = 0.2 * vehicle.body.mass_kg
    p.set_motor_commands([hover_command(vehicle, extra, thrust_scale=0.9)] * 4)
    _spin_up(p)
    assert p.data.qacc[2] == pytest.approx(0.0, abs=1e-3)


def test_model_errors_at_run_time_match_the_configured_ones(vehicle):
    cfg = Plant(vehicle, disturbances=Disturbances(mass_scale=1.3, inertia_scale=0.8, thrust_scale=0.9))
    rt = Plant(vehicle)
    rt.set_model_error(mass_scale=1.3, inertia_scale=0.8, thrust_scale=0.9)
    for p in (cfg, rt):
        p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
        p.set_motor_commands([0.6, 0.5, 0.55, 0.52])
        _spin_up(p)
    np.testing.assert_allclose(rt.data.qacc, cfg.data.qacc, rtol=1e-9, atol=1e-9)
    assert rt.total_mass_kg() == pytest.approx(cfg.total_mass_kg())
    with pytest.raises(ValueError, match="thrust_scale"):
        rt.set_model_error(thrust_scale=0.0)


def test_servo_stall_load_holds_the_joint(vehicle):
    p = Plant(vehicle)
    _no_gravity_no_drag(p)
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    c = MotorConstants.from_vehicle(vehicle)
    p.set_joint_load(1, -0.63)  # exactly what +5 V holds at zero speed
    p.set_servo_voltages([0.0, 0.63 / c.torque_per_volt_nm_v, 0.0, 0.0])
    p.advance(300)
    assert abs(p.truth().joint_velocity_rad_s[1]) < 1e-6
    p.set_joint_load(1, -1.2)  # more than it can hold: the joint is back-driven
    p.advance(300)
    assert p.truth().joint_velocity_rad_s[1] < -0.5


def test_wind_pushes_with_the_drag_coefficient(vehicle):
    p = Plant(vehicle)
    _no_gravity_no_drag(p)
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    p.set_wind((3.0, -2.0, 1.0))
    m, d = p.model, p.data
    b = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    p.advance(200)
    mujoco.mj_forward(m, d)
    mujoco.mj_subtreeVel(m, d)
    momentum_ned = np.array([d.subtree_linvel[b][1], d.subtree_linvel[b][0], -d.subtree_linvel[b][2]]) * m.body_subtreemass[b]
    # the only external force is KDV·w (drag on the vehicle's own velocity switched off here)
    kdv = vehicle.body.drag_linear_n_per_m_s
    np.testing.assert_allclose(momentum_ned, kdv * np.array([3.0, -2.0, 1.0]) * p.time_s, rtol=1e-4)
    # with drag, the vehicle drifts towards the wind speed
    q = Plant(vehicle)
    q.model.opt.gravity[:] = 0.0
    q.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    q.set_wind((3.0, -2.0, 0.0))
    q.advance(2000)
    v = q.truth().velocity_ned_m_s
    assert v[0] > 0.5 and v[1] < -0.3 and v[0] < 3.0


def test_gust_statistics():
    from sitl.physics.wind import GustProcess

    g = GustProcess(2.0, 1.5, np.random.default_rng(3))
    dt = 0.02
    xs = np.array([g.update(dt).copy() for _ in range(60000)])  # 1200 s, 800 time constants
    np.testing.assert_allclose(xs.std(axis=0), 2.0, rtol=0.06)
    np.testing.assert_allclose(xs.mean(axis=0), 0.0, atol=0.25)
    lag = round(1.5 / dt)
    rho = np.mean([np.corrcoef(xs[:-lag, i], xs[lag:, i])[0, 1] for i in range(3)])
    assert rho == pytest.approx(math.exp(-1.0), abs=0.04)
    assert GustProcess(0.0, 1.0, np.random.default_rng(0)).update(dt).tolist() == [0.0, 0.0, 0.0]


def test_deterministic_for_a_seed(vehicle):
    dist = Disturbances(gust_sigma_m_s=1.5, gust_time_constant_s=0.5, wind_ned_m_s=(1.0, 0.0, 0.0))

    def run(seed: int) -> np.ndarray:
        p = Plant(vehicle, seed=seed, disturbances=dist)
        u = hover_command(vehicle) + 0.05
        out = []
        for k in range(300):
            p.set_motor_commands([u, u, u + 0.01 * math.sin(k / 10), u])
            p.set_servo_voltages([2.0 * math.sin(k / 30), 4.0, -3.0, 0.0])
            p.advance(4)
            t = p.truth()
            out.append(np.concatenate([t.position_ned_m, t.q_wxyz, t.joint_position_rad]))
        return np.array(out)

    a, b, c = run(7), run(7), run(8)
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_bad_inputs_raise(vehicle):
    p = Plant(vehicle)
    with pytest.raises(ValueError):
        p.set_motor_commands([0.5, 0.5, float("nan"), 0.5])
    with pytest.raises(ValueError):
        p.set_motor_commands([0.5, 0.5])
    with pytest.raises(ValueError):
        p.set_servo_voltages([0.0, 0.0, float("inf"), 0.0])
    with pytest.raises(ValueError):
        p.set_wind((1.0, float("nan"), 0.0))
    p.set_motor_commands([2.0, -1.0, 0.5, 0.5])  # saturated, not an error
    assert p.data.ctrl[0] == pytest.approx(thrust_fraction(np.array([1.0]), vehicle.rotors.thrust_curve_quadratic, vehicle.rotors.idle_command, True)[0])
    p.set_motor_commands([1.0] * 4, armed=False)
    assert not p.data.ctrl[0:4].any()


def test_reset_refuses_an_arm_through_the_floor_and_bad_joints(vehicle):
    p = Plant(vehicle)
    with pytest.raises(ValueError, match="into the ground"):
        p.reset(joint_rad=STRAIGHT_DOWN)  # 0.48 m of arm under a 0.30 m gear
    with pytest.raises(ValueError, match="joint 2"):
        p.reset(joint_rad=(0.0, 3.0, 0.0))
    p.reset(position_ned_m=(0.0, 0.0, -2.0), joint_rad=STRAIGHT_DOWN)  # fine in the air
    assert p.truth().position_ned_m[2] == pytest.approx(-2.0)


def test_payload_in_gripper_at_start_and_servo_angles(vehicle):
    from sitl.physics.mjcf import gripper_geometry, tick_to_rad

    p = Plant(vehicle, disturbances=Disturbances(payload_in_gripper=True))
    t = p.truth()
    assert t.payload_attached
    assert t.gripper_opening_m == pytest.approx(2 * vehicle.payload.radius_m)
    assert p.total_mass_kg() == pytest.approx(vehicle.total_mass_kg + vehicle.payload.mass_kg, abs=1e-5)
    q = Plant(vehicle)
    servo = q.servo_positions_rad()
    np.testing.assert_allclose(servo[:3], [lk.home_rad for lk in vehicle.arm.links])
    assert servo[3] == pytest.approx(tick_to_rad(vehicle.arm.gripper.open_position_tick))
    g = gripper_geometry(vehicle)
    assert g.gap_m(tick_to_rad(vehicle.arm.gripper.closed_position_tick)) == 0.0
    assert q.servo_ids == (1, 2, 3, 4)


def test_rotor_gyroscopic_torque(vehicle):
    p = Plant(vehicle)
    _no_gravity_no_drag(p)
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    p.set_motor_commands([0.9, 0.9, 0.2, 0.2])  # CCW pair fast: net rotor momentum up (FRD -z)
    _spin_up(p)
    p.data.qvel[3:6] = [0.5, 0.0, 0.0]  # rolling about FLU x = FRD x
    p.advance(1)
    w = p.truth().rotor_speed_rad_s
    h_up = vehicle.rotors.rotor_inertia_kg_m2 * float(np.array(vehicle.rotors.spin_directions()) @ w)
    b = mujoco.mj_name2id(p.model, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    rmat = p.data.xmat[b].reshape(3, 3)
    tau_flu = rmat.T @ p.data.xfrc_applied[b, 3:6]
    omega_flu = p.data.qvel[3:6]
    # held from the last advance: -ω × h with h = (0, 0, h_up) in FLU (ω as it was then, ~0.5 about x)
    assert h_up > 0.01
    assert tau_flu[1] == pytest.approx(omega_flu[0] * h_up, rel=0.05)
    assert abs(tau_flu[2]) < 1e-12


def test_pick_from_the_pedestal_and_lift(vehicle):
    """Jaws close on the payload resting on its pedestal (gravity on, contacts), it is welded, and
    lifting it costs exactly its weight: a = (F - m_p·g) / (M + m_p)."""
    p = Plant(vehicle)
    d = p.data
    # body placed so the open jaws surround the payload on its pedestal, arm straight down
    p.reset(position_ned_m=(*vehicle.payload.position_ned_m[:2], -0.71), joint_rad=STRAIGHT_DOWN)
    weight = p.total_mass_kg() * G0_M_S2
    d.qfrc_applied[2] = weight  # a crane holds the vehicle (free-joint world z, up)
    closing = -6.0 if vehicle.arm.gripper.closed_position_tick < vehicle.arm.gripper.open_position_tick else 6.0
    p.set_servo_voltages([0.0, 0.0, 0.0, closing])
    p.advance(300)
    t = p.truth()
    assert t.payload_attached
    np.testing.assert_allclose(t.payload_position_ned_m[:2], vehicle.payload.position_ned_m[:2], atol=2e-3)
    extra_n = 2.0
    d.qfrc_applied[2] = weight + extra_n
    p.advance(200)
    t0, v0 = p.time_s, p.truth().velocity_ned_m_s[2]
    p.advance(200)
    t = p.truth()
    accel_up = -(t.velocity_ned_m_s[2] - v0) / (t.time_s - t0)
    mp = vehicle.payload.mass_kg
    expected = (extra_n - mp * G0_M_S2) / (p.total_mass_kg() + mp)
    assert accel_up == pytest.approx(expected, rel=0.05)
    assert t.payload_attached and t.payload_position_ned_m[2] < -vehicle.payload.pedestal_height_m - 0.5 * vehicle.payload.height_m - 0.01


def test_payload_rests_on_its_pedestal(vehicle):
    p = Plant(vehicle)
    start = p.truth().payload_position_ned_m.copy()
    p.advance(3000)
    np.testing.assert_allclose(p.truth().payload_position_ned_m, start, atol=1e-3)
    top = -(vehicle.payload.pedestal_height_m + 0.5 * vehicle.payload.height_m)
    assert start[2] == pytest.approx(top, abs=1e-9)


def test_esc_signal_contract_with_px4_output_mapping(vehicle):
    """PX4's output chain (THR_MDL_FAC inverse, then motor = idle + (1-idle)·v) lands exactly on the
    thrust it asked for; the idle signal gives zero thrust, as the vehicle file defines it."""
    r = vehicle.rotors
    a, idle = r.thrust_curve_quadratic, r.idle_command
    for f in (0.0, 0.1, 0.4525, 0.9, 1.0):
        v = (-(1 - a) + math.sqrt((1 - a) ** 2 + 4 * a * f)) / (2 * a)   # PX4 thrust -> signal
        u = idle + (1 - idle) * v
        assert float(thrust_fraction(np.array([u]), a, idle, True)[0]) == pytest.approx(f, abs=1e-12)
    assert float(thrust_fraction(np.array([idle * 0.5]), a, idle, True)[0]) == 0.0
    # hover: PX4 thrust = m·g/(4·Tmax) = 0.4525, signal above idle v = 0.5969
    assert hover_command(vehicle) == pytest.approx(idle + (1 - idle) * 0.5969, abs=2e-4)


def test_point_masses_folded_into_the_airframe_match_mujoco_bodies(vehicle):
    """The plant folds point masses into the airframe inertial; MuJoCo's own composite of the same
    masses as separate bodies (build_mjcf extra_masses) must give the same mass matrix."""
    from sitl.physics.mjcf import compile_model

    masses = (mass_at_rotor(vehicle, 1, 0.13), PointMass(mass_kg=0.3, position_frd_m=(0.05, 0.02, 0.04)))
    p = Plant(vehicle, disturbances=Disturbances(point_masses=masses))
    p.reset(position_ned_m=(0.0, 0.0, -5.0), yaw_rad=0.7, joint_rad=(0.4, 0.9, -1.2))
    ref = compile_model(vehicle, extra_masses=masses)
    rd = mujoco.MjData(ref)
    rd.qpos[:] = p.data.qpos
    mujoco.mj_forward(ref, rd)
    m_plant = np.zeros((p.model.nv, p.model.nv))
    m_ref = np.zeros((ref.nv, ref.nv))
    mujoco.mj_fullM(p.model, p.data, m_plant)
    mujoco.mj_fullM(ref, rd, m_ref)
    # (the reference's mass bodies carry a 1e-7 kg·m² token inertia each: 2e-7 on the diagonal)
    np.testing.assert_allclose(m_plant, m_ref, atol=3e-7)
    np.testing.assert_allclose(m_plant[:3, :], m_ref[:3, :], atol=1e-12)
    np.testing.assert_allclose(p.data.qfrc_bias, rd.qfrc_bias, atol=1e-9)


def test_rotor_spin_up_reaction_torque(vehicle):
    p = Plant(vehicle)
    _no_gravity_no_drag(p)
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    p.set_motor_commands([0.8, 0.8, 0.05, 0.05])  # spin the CCW pair up from rest
    p.advance(1)
    b = mujoco.mj_name2id(p.model, mujoco.mjtObj.mjOBJ_BODY, "vehicle")
    tau_flu = p.data.xmat[b].reshape(3, 3).T @ p.data.xfrc_applied[b, 3:6]
    r = vehicle.rotors
    w_cmd = r.max_speed_rad_s * math.sqrt(float(thrust_fraction(np.array([0.8]), r.thrust_curve_quadratic, r.idle_command, True)[0]))
    # reaction on the body of 2 CCW rotors accelerating from 0: +Jr·Σ dω/dt about FRD z = -FLU z
    expected_frd_z = r.rotor_inertia_kg_m2 * 2 * w_cmd / r.time_constant_s
    assert -tau_flu[2] == pytest.approx(expected_frd_z, rel=1e-9)
    assert expected_frd_z > 0.05  # N·m: comparable to the rotors' drag torque, not negligible


def test_point_mass_change_keeps_the_grasp(vehicle):
    """A point mass set while the payload is grasped (mj_setConst recomputes weld poses at qpos0)
    keeps the payload where the jaws hold it and the vehicle where it stands."""

    def payload_in_wrist(p: Plant) -> np.ndarray:
        d, w = p.data, p._b_wrist  # the weld's two bodies
        return d.xmat[w].reshape(3, 3).T @ (d.xpos[p._b_payload] - d.xpos[w])

    def grasped(change: bool) -> tuple[Plant, np.ndarray]:
        p = Plant(vehicle)
        p.attach_payload()
        p.advance(100)
        held = payload_in_wrist(p)
        if change:
            p.set_point_mass(0, 0.13, (-0.18, -0.18, 0.0))
        p.advance(50)
        return p, held

    p, held = grasped(True)
    ref, _ = grasped(False)
    assert p.payload_attached
    np.testing.assert_allclose(payload_in_wrist(p), held, atol=1e-3)
    # before the fix: payload thrown ~15 m, vehicle slid 0.7 m on its gear
    t, tr = p.truth(), ref.truth()
    np.testing.assert_allclose(t.payload_position_ned_m, tr.payload_position_ned_m, atol=2e-3)
    np.testing.assert_allclose(t.position_ned_m, tr.position_ned_m, atol=2e-3)
    assert np.linalg.norm(t.velocity_ned_m_s) < 0.01
    assert p.total_mass_kg() == pytest.approx(ref.total_mass_kg() + 0.13, abs=1e-9)


def test_payload_against_a_foot_in_flight_is_a_strike_not_ground_contact(vehicle):
    """A foot's touch sensor also reads a gripped payload swung into it (seen in the seed000-square
    campaign at 56° tilt, 2.2 m up): that is not the vehicle touching the ground."""
    p = Plant(vehicle)
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    m, d = p.model, p.data
    foot = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "foot1")
    payload = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "payload")
    a = int(m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "payload_free")])
    # the payload (upright cylinder) 5 mm into the bottom of foot 1 (MuJoCo's world is ENU, z up)
    top_to_centre = m.geom_size[payload][1]
    d.qpos[a:a + 3] = d.geom_xpos[foot] - np.array([0.0, 0.0, m.geom_size[foot][0] + top_to_centre - 0.005])
    d.qpos[a + 3:a + 7] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_forward(m, d)
    p.advance(1)
    touch = d.sensordata[p._touch_adr:p._touch_adr + 4]
    assert touch[1] > 0.0  # the sensor is loaded (by the payload) ...
    assert not p.on_ground() and not p.truth().on_ground and not p.truth_python().on_ground  # ... not by the ground
    assert p.payload_strikes_vehicle()  # but it is a strike
    p.reset(position_ned_m=(0.0, 0.0, -5.0), joint_rad=STRAIGHT_DOWN)
    p.attach_payload()
    p.advance(20)
    assert p.payload_attached and not p.payload_strikes_vehicle()  # held by the jaws, clear of the gear
    # standing on its gear (a fresh plant stands on the ground, arm at home) it is ground contact
    p = Plant(vehicle)
    p.advance(300)
    assert p.on_ground() and p.truth().on_ground and p.truth_python().on_ground
    assert not p.payload_strikes_vehicle()  # the payload stands on its pedestal
