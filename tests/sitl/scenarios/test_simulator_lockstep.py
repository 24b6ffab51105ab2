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
