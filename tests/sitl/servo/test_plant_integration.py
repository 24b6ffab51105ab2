"""The emulated servo bus driving the SITL's MuJoCo arm (sitl.physics.plant), as the SITL wires it:
each physics step ``plant.set_servo_voltages(bus.voltages(q, q̇, t))``; commands arrive as bytes."""

from __future__ import annotations

import numpy as np
import pytest

from sitl.physics.plant import Plant
from sitl.servo.bus import ServoBus
from uamctl.dynamixel import control_table as ct
from uamctl.dynamixel import protocol as p
from uamctl.model.vehicle import load_vehicle

VEH = load_vehicle()


def run(plant: Plant, bus: ServoBus, seconds: float) -> None:
    for _ in range(round(seconds / plant.timestep_s)):
        v = bus.voltages(plant.servo_positions_rad(), plant.servo_velocities_rad_s(), plant.time_s)
        plant.set_servo_voltages(v)
        plant.advance(1)


def test_bus_moves_and_holds_the_mujoco_arm():
    plant = Plant(VEH)
    plant.reset()
    bus = ServoBus(VEH, initial_rad=plant.servo_positions_rad())
    home = plant.servo_positions_rad().copy()
    run(plant, bus, 0.05)
    # Torque on everywhere, then goals for the base yaw and the shoulder by SYNC WRITE.
    bus.handle_bytes(p.sync_write(64, 1, {i: b"\x01" for i in bus.ids}), plant.time_s)
    goals_rad = {1: 0.5, 2: 1.0}
    ticks = {i: 2048 + round(g / ct.POSITION_RAD_PER_TICK) for i, g in goals_rad.items()}
    bus.handle_bytes(p.sync_write(116, 4, {i: t.to_bytes(4, "little") for i, t in ticks.items()}), plant.time_s)
    run(plant, bus, 1.5)
    q = plant.servo_positions_rad()
    # Position P only (XL430 default I = 0): gravity leaves a small steady droop, < 2°.
    assert q[0] == pytest.approx(0.5, abs=np.radians(0.5))  # yaw: no gravity load
    assert q[1] == pytest.approx(1.0, abs=np.radians(2.0))
    assert q[2] == pytest.approx(home[2], abs=np.radians(2.0))
    (r,) = bus.handle_bytes(p.read(2, 132, 4), plant.time_s)
    (st,) = p.PacketParser().feed(r.data)
    assert abs(int.from_bytes(st.params, "little", signed=True) - ticks[2]) <= 23  # 2°
    assert all(d.hardware_error == 0 for d in bus.devices.values())
    # Torque off: the unpowered shoulder is back-drivable and falls under gravity.
    bus.handle_bytes(p.write(2, 64, b"\x00"), plant.time_s)
    before = plant.servo_positions_rad()[1]
    run(plant, bus, 0.5)
    assert before - plant.servo_positions_rad()[1] > np.radians(10.0)


def test_external_stall_load_trips_overload_shutdown():
    """A load above stall on the yaw joint (plant.set_joint_load): the servo saturates, holds the
    overload for overload_time_s, then shuts down with Hardware Error bit 5 and lets go."""
    plant = Plant(VEH)
    plant.reset()
    bus = ServoBus(VEH, initial_rad=plant.servo_positions_rad())
    bus.handle_bytes(p.write(1, 64, b"\x01"), 0.0)
    plant.set_joint_load(0, -1.6)  # N·m, beyond the 1.4 N·m stall torque
    dev = bus.devices[1]
    t_trip = None
    for _ in range(3000):
        v = bus.voltages(plant.servo_positions_rad(), plant.servo_velocities_rad_s(), plant.time_s)
        plant.set_servo_voltages(v)
        plant.advance(1)
        if t_trip is None and dev.hardware_error:
            t_trip = plant.time_s
    assert dev.hardware_error == ct.HW_OVERLOAD and not dev.torque_enabled
    # Saturation starts within tens of ms; then overload_time_s (1 s) of >= 90 % stall torque.
    assert VEH.servo.overload_time_s < t_trip < VEH.servo.overload_time_s + 0.2
    (r,) = bus.handle_bytes(p.ping(1), plant.time_s)
    (st,) = p.PacketParser().feed(r.data)
    assert st.error.alert
