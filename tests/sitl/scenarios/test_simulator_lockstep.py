"""The simulator's lockstep loop on the real plant and servo bus with a fake flight stack."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import common as M

from sitl.control_channel import SimControl
from sitl.mavlink_server import Px4MavlinkServer, ServerConfig, VehicleTelemetry
from sitl.physics.plant import Plant
from sitl.px4.params import ParamStore
from sitl.servo.bus import ServoBus
from sitl.simulator import SimTiming, Simulator
from uamctl.model.vehicle import load_vehicle


@pytest.fixture
def make_sim(fake_stack_cls, ideal_sensors):
    return lambda seed=0, with_server=True: _sim(fake_stack_cls, ideal_sensors, seed, with_server)


def _sim(FakeStack, sensors, seed=0, with_server=True):
    vehicle = load_vehicle(None)
    plant = Plant(vehicle, timestep_s=0.001, seed=seed)
    stack = FakeStack()
    tel = VehicleTelemetry()
    sim = Simulator(plant, stack, sensors, telemetry=tel, servo_bus=ServoBus(vehicle), timing=SimTiming())
    server = None
    if with_server:
        server = Px4MavlinkServer(stack, ParamStore(), tel, ServerConfig())
        sim.add_endpoint(server, None)
    return sim, stack, server


def test_lockstep_time_is_exact_and_streams_follow_sim_time(make_sim):
    sim, _stack, server = make_sim()
    parser = M.MAVLink(None)
    counts: dict[str, int] = {}
    for _ in range(20):
        sim.run_for(0.1)
        for m in parser.parse_buffer(server.data_to_send()) or []:
            counts[m.get_type()] = counts.get(m.get_type(), 0) + 1
    assert sim.time_s == 2.0
    assert sim.stats.physics_steps == 2000
    assert sim.stats.control_updates == 501          # 4 ms PX4 update, t = 0 .. 2.0 inclusive
    assert counts["HEARTBEAT"] == 3                  # t = 0, 1, 2
    assert abs(counts["ATTITUDE"] - 200) <= 1
    assert abs(counts["LOCAL_POSITION_NED"] - 60) <= 1


def test_lockstep_deterministic_with_faults_and_arm_moving(make_sim):
    def run():
        sim, _, _ = make_sim(seed=3, with_server=False)
        ctl = SimControl(sim, links={})
        ctl.wind([2.0, 0.0, 0.0], gust_sigma_m_s=1.0, at=0.5)
        ctl.servo_stall(1, 0.3, at=0.2)
        sim.run_for(1.0)
        return sim.truth
    a, b = run(), run()
    np.testing.assert_array_equal(a.position_ned_m, b.position_ned_m)
    np.testing.assert_array_equal(a.joint_position_rad, b.joint_position_rad)


def test_scheduled_action_errors_are_collected_not_raised(make_sim):
    sim, _, _ = make_sim(with_server=False)
    SimControl(sim, links={}).motor_failure(7, at=0.01)
    sim.run_for(0.05)
    assert sim.stats.action_errors and "motor index must be 0..3" in sim.stats.action_errors[0]
    assert math.isclose(sim.time_s, 0.05)


def test_control_api_payload_mass_rc_and_bad_specs(make_sim):
    sim, stack, _ = make_sim(with_server=False)
    ctl = SimControl(sim, links={})
    for dev in sim.servo_bus.devices.values():      # servos hold their pose (torque on), gripper closed
        dev.write(64, b"\x01", 0.0)
    # Mass first: Plant.set_point_mass while the payload is welded breaks the grasp (reported).
    ctl.point_mass(0, 0.13, [-0.18, -0.18, 0.0])
    grip = sim.servo_bus.devices[4]

    def grasp() -> None:
        ctl.payload(True)                         # fingers closed on the payload, welded
        q = sim.plant.servo_positions_rad()[3]    # the gripper servo holds that closed angle
        grip.write(116, int(round(2048 + q / (2 * math.pi / 4096))).to_bytes(4, "little", signed=True), sim.time_s)
    sim.at(0.1, grasp)
    ctl.apply_fault_spec("rc:0:0:0:0.5@0.2")
    sim.run_for(0.5)
    assert sim.truth.payload_attached
    assert stack.manual and stack.manual[-1].throttle == 0.5 and len(stack.manual) >= 14   # 50 Hz from 0.2 s
    ctl.rc_off()
    n = len(stack.manual)
    sim.run_for(0.2)
    assert len(stack.manual) == n
    with pytest.raises(ValueError, match=r"rc sticks: roll/pitch/yaw in -1..1"):
        ctl.apply_fault_spec("rc:2:0:0:0.5")
    with pytest.raises(ValueError, match="no link named 'api'"):
        ctl.apply_fault_spec("link:api:cut:5")
    # Release = weld off and the fingers open (closed fingers would grasp it again).
    assert ctl.apply_json({"cmd": "payload", "attached": False}) == {"ok": True}
    grip.write(116, sim.plant.vehicle.arm.gripper.open_position_tick.to_bytes(4, "little", signed=True), sim.time_s)
    sim.run_for(0.5)
    assert not sim.truth.payload_attached
