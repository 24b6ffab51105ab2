"""Emulated XL430 semantics: every error code, broadcast and Status Return Level rules, shutdown,
watchdog, timing. Pure: bytes in, bytes out, time advanced by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sitl.servo.bus import ServoBus
from sitl.servo.device import EmulatedServo, ServoEmulatorConfig
from uamctl.dynamixel import control_table as ct
from uamctl.dynamixel import protocol as p
from uamctl.model.servo_motor import MotorConstants
from uamctl.model.vehicle import load_vehicle

VEH = load_vehicle()


def bus(**kw) -> ServoBus:
    return ServoBus(VEH, **kw)


def status(b: ServoBus, pkt: bytes, now: float = 0.0) -> list[p.StatusPacket]:
    out = []
    for r in b.handle_bytes(pkt, now):
        out += [e for e in p.PacketParser().feed(r.data) if isinstance(e, p.StatusPacket)]
    return out


def err(b: ServoBus, pkt: bytes, now: float = 0.0) -> int:
    (s,) = status(b, pkt, now)
    return s.error_byte


def u32(v: int) -> bytes:
    return v.to_bytes(4, "little", signed=True)


def test_ping_reports_xl430_model_and_firmware():
    (s,) = status(bus(), p.ping(3))
    assert s.dxl_id == 3 and s.error_byte == 0
    assert s.params == (1060).to_bytes(2, "little") + bytes((46,))


def test_absent_id_is_silent():
    assert bus().handle_bytes(p.ping(9), 0.0) == []


def test_read_present_position_matches_home_pose():
    b = bus()
    (s,) = status(b, p.read(2, 132, 4))
    tick = int.from_bytes(s.params, "little", signed=True)
    assert tick == round(2048 + 1.45 / ct.POSITION_RAD_PER_TICK)


def test_error_codes():
    b = bus()
    # 0x02 Instruction Error: unknown instruction, and ACTION without REG_WRITE.
    assert err(b, p.build_packet(1, 0x7E)) == p.ErrorNumber.INSTRUCTION
    assert err(b, p.action(1)) == p.ErrorNumber.INSTRUCTION
    # 0x03 CRC Error: a corrupted packet addressed to the servo.
    bad = bytearray(p.write(1, 65, b"\x01"))
    bad[-1] ^= 0xFF
    assert err(b, bytes(bad)) == p.ErrorNumber.CRC
    # 0x04 Data Range Error: static range, dynamic range (Goal PWM within ±PWM Limit), positions.
    assert err(b, p.write(1, 65, b"\x02")) == p.ErrorNumber.DATA_RANGE
    assert err(b, p.write(1, 100, (886).to_bytes(2, "little"))) == p.ErrorNumber.DATA_RANGE
    assert err(b, p.write(1, 100, (-885).to_bytes(2, "little", signed=True))) == 0
    assert err(b, p.write(1, 116, u32(4096))) == p.ErrorNumber.DATA_RANGE
    assert err(b, p.write(1, 11, b"\x05")) == p.ErrorNumber.DATA_RANGE  # no current-based mode on XL430
    # 0x05 Data Length Error: partial item, zero-length read.
    assert err(b, p.write(1, 116, b"\x00\x02")) == p.ErrorNumber.DATA_LENGTH
    assert err(b, p.write(1, 117, b"\x00\x02\x00")) == p.ErrorNumber.DATA_LENGTH
    assert err(b, p.read(1, 132, 0)) == p.ErrorNumber.DATA_LENGTH
    # 0x07 Access Error: read-only, reserved, beyond the table, EEPROM with torque on.
    assert err(b, p.write(1, 132, u32(0))) == p.ErrorNumber.ACCESS
    assert err(b, p.write(1, 14, b"\x00")) == p.ErrorNumber.ACCESS
    assert err(b, p.read(1, 660, 10)) == p.ErrorNumber.ACCESS
    assert err(b, p.write(1, 64, b"\x01")) == 0
    assert err(b, p.write(1, 11, b"\x10")) == p.ErrorNumber.ACCESS
    assert err(b, p.write(1, 7, b"\x09")) == p.ErrorNumber.ACCESS
    assert err(b, p.write(1, 64, b"\x00")) == 0
    assert err(b, p.write(1, 11, b"\x10")) == 0
    (s,) = status(b, p.read(1, 11, 1))
    assert s.params == b"\x10"


def test_failed_write_changes_nothing():
    b = bus()
    before = status(b, p.read(1, 100, 20))[0].params
    # Goal Velocity ok but Profile Acceleration out of range in one write: nothing applied.
    assert err(b, p.write(1, 104, u32(100) + u32(40_000))) == p.ErrorNumber.DATA_RANGE
    assert status(b, p.read(1, 100, 20))[0].params == before
    # XL430 has no Goal Current: bytes 102-103 are reserved, a write spanning them is refused.
    assert err(b, p.write(1, 100, bytes(8))) == p.ErrorNumber.ACCESS


def test_reserved_bytes_read_as_zero():
    (s,) = status(bus(), p.read(1, 0, 20))
    assert s.params[:2] == (1060).to_bytes(2, "little")
    assert s.params[7] == 1 and s.params[14:20] == bytes(6)


def test_status_return_level_and_broadcast_rules():
    b = bus()
    assert b.handle_bytes(p.write(p.BROADCAST_ID, 65, b"\x01"), 0.0) == []  # broadcast write: silent
    assert all(status(b, p.read(i, 65, 1))[0].params == b"\x01" for i in b.ids)
    assert err(b, p.write(2, 68, b"\x01")) == 0
    assert b.handle_bytes(p.write(2, 65, b"\x00"), 0.0) == []  # SRL 1: no status for WRITE
    assert status(b, p.read(2, 65, 1))[0].params == b"\x00"  # ...but READ answers
    assert b.handle_bytes(p.write(2, 68, b"\x00"), 0.0) == []  # answered per the old level (1)
    assert b.handle_bytes(p.read(2, 65, 1), 0.0) == []  # SRL 0: READ silent
    assert status(b, p.ping(2))[0].dxl_id == 2  # PING always answered
    # Broadcast PING: every servo, ascending ID.
    assert [s.dxl_id for s in status(b, p.ping(p.BROADCAST_ID))] == [1, 2, 3, 4]


def test_reply_timing_follows_return_delay_and_baud():
    b = bus()  # default Return Delay Time 250 = 500 us, 1 Mbps
    (r,) = b.handle_bytes(p.ping(1), 10.0)
    assert r.at_s == pytest.approx(10.0 + 10e-5 + 500e-6 + 14e-5)  # 10 B in, delay, 14 B out
    replies = b.handle_bytes(p.sync_read(132, 4, [3, 1]), 20.0)
    assert [e.dxl_id for r in replies for e in p.PacketParser().feed(r.data)] == [3, 1]
    assert replies[1].at_s == pytest.approx(20.0 + 16e-5 + 2 * (500e-6 + 15e-5))
    b0 = bus(return_delay_tick=0)
    (r,) = b0.handle_bytes(p.ping(1), 0.0)
    assert r.at_s == pytest.approx(24e-5)


def test_sync_write_bulk_read_and_fast_sync_read():
    b = bus()
    b.handle_bytes(p.sync_write(116, 4, {1: u32(1000), 3: u32(3000)}), 0.0)
    sts = status(b, p.bulk_read([(1, 116, 4), (3, 116, 4), (2, 146, 1)]))
    assert [(s.dxl_id, s.params) for s in sts] == [(1, u32(1000)), (3, u32(3000)), (2, b"\x19")]
    (r,) = b.handle_bytes(p.sync_read(116, 4, [1, 3], fast=True), 0.0)
    (ev,) = p.PacketParser().feed(r.data)
    entries = p.split_fast_status(ev.frame, [4, 4])
    assert [(e.dxl_id, e.data, e.crc_ok) for e in entries] == [(1, u32(1000), True), (3, u32(3000), True)]
    # A missing ID cuts a Fast Sync Read short: the master cannot parse it (no full frame).
    (r,) = b.handle_bytes(p.sync_read(116, 4, [1, 9, 3], fast=True), 0.0)
    assert p.PacketParser().feed(r.data) == []
    b.handle_bytes(p.bulk_write([(1, 65, b"\x01"), (2, 116, u32(2100))]), 0.0)
    assert status(b, p.read(1, 65, 1))[0].params == b"\x01"
    assert status(b, p.read(2, 116, 4))[0].params == u32(2100)


def test_reg_write_action():
    b = bus()
    assert err(b, p.reg_write(1, 65, b"\x01")) == 0
    assert status(b, p.read(1, 69, 1))[0].params == b"\x01"
    assert status(b, p.read(1, 65, 1))[0].params == b"\x00"
    assert b.handle_bytes(p.action(p.BROADCAST_ID), 0.0) == []
    assert status(b, p.read(1, 65, 1))[0].params == b"\x01"
    assert status(b, p.read(1, 69, 1))[0].params == b"\x00"


def test_factory_reset_and_reboot():
    b = bus()
    assert err(b, p.write(2, 9, b"\x00")) == 0
    assert err(b, p.write(2, 65, b"\x01")) == 0
    assert err(b, p.reboot(2)) == 0
    assert status(b, p.read(2, 65, 1))[0].params == b"\x00"  # RAM back to initial
    assert status(b, p.read(2, 9, 1))[0].params == b"\x00"  # EEPROM kept
    assert err(b, p.factory_reset(2, p.FactoryResetOption.ALL_BUT_ID_AND_BAUD)) == 0
    assert status(b, p.read(2, 9, 1))[0].params == bytes((250,))
    assert status(b, p.ping(2))[0].dxl_id == 2
    # "All but ID" also resets the baud to the factory 57600: deaf at 1 Mbps, there at 57600.
    assert err(b, p.factory_reset(2, p.FactoryResetOption.ALL_BUT_ID)) == 0
    assert b.handle_bytes(p.ping(2), 0.0) == []
    (r,) = b.handle_bytes(p.ping(2), 0.0, line_baud=57600)
    assert p.PacketParser().feed(r.data)[0].dxl_id == 2
    assert err(b, p.write(3, 64, b"\x01")) == 0
    assert err(b, p.factory_reset(3, p.FactoryResetOption.ALL)) == p.ErrorNumber.ACCESS


def _stall(dev: EmulatedServo, seconds: float, t0: float = 0.0, dt: float = 0.001) -> float:
    """Hold the joint still while the servo pushes toward a far goal."""
    t = t0
    for _ in range(int(seconds / dt)):
        t += dt
        dev.step(0.0, 0.0, t)
    return t


def test_overload_shutdown_and_reboot():
    b = bus(return_delay_tick=0)
    dev = b.devices[2]
    dev.place(0.0)
    assert err(b, p.write(2, 64, b"\x01")) == 0
    assert err(b, p.write(2, 116, u32(3000))) == 0  # 952 ticks away: full PWM into a blocked joint
    t = _stall(dev, 0.5)
    assert dev.hardware_error == 0 and dev.torque_enabled
    t = _stall(dev, 0.6, t)
    assert dev.hardware_error == ct.HW_OVERLOAD and not dev.torque_enabled
    assert dev.step(0.0, 0.0, t + 0.001) == 0.0  # open bridge at rest: no voltage
    (s,) = status(b, p.read(2, 70, 1), t)
    assert s.error_byte == p.ALERT_BIT and s.params == bytes((ct.HW_OVERLOAD,))
    assert err(b, p.write(2, 64, b"\x01"), t) == p.ALERT_BIT | p.ErrorNumber.RESULT_FAIL
    assert err(b, p.reboot(2), t) == p.ALERT_BIT  # status sent before the reboot
    assert err(b, p.write(2, 64, b"\x01"), t) == 0


def test_overheat_from_i2r_heating():
    cfg = ServoEmulatorConfig(overload_time_s=600.0)
    motor = MotorConstants.from_vehicle(VEH)
    dev = EmulatedServo(1, motor, config=cfg)
    dev.place(0.0)
    dev.handle(p.Instruction.WRITE, (64).to_bytes(2, "little") + b"\x01", 0.0, broadcast=False)
    dev.handle(p.Instruction.WRITE, (116).to_bytes(2, "little") + u32(4000), 0.0, broadcast=False)
    # Blocked joint at full PWM = stall current. Closed form:
    # T(t) = Ta + P R_th (1 - exp(-t / (R_th C))); the 1 °C reading hits 72 at T = 71.5 °C.
    p_w = motor.stall_current_a**2 * motor.resistance_ohm
    tau = cfg.thermal_resistance_k_w * cfg.thermal_capacity_j_k
    t_trip = -tau * math.log(1 - (71.5 - cfg.ambient_c) / (p_w * cfg.thermal_resistance_k_w))
    t, dt = 0.0, 0.01
    while dev.hardware_error == 0 and t < 120.0:
        t += dt
        dev.step(0.0, 0.0, t)
    assert t == pytest.approx(t_trip, abs=0.05)
    assert 30.0 < t_trip < 60.0
    assert dev.hardware_error == ct.HW_OVERHEATING and not dev.torque_enabled
    dev.publish(t)
    assert dev.get("Present Temperature") == 72
    # Torque off: it cools toward ambient, but the error stays until REBOOT.
    for _ in range(1000):
        t += dt
        dev.step(0.0, 0.0, t)
    assert dev.temperature_c < 71.0 and dev.hardware_error == ct.HW_OVERHEATING


def test_bus_watchdog():
    b = bus(return_delay_tick=0)
    dev = b.devices[1]
    dev.place(0.0)
    assert err(b, p.write(1, 98, b"\x05"), 0.0) == 0  # 100 ms
    assert err(b, p.write(1, 64, b"\x01"), 0.0) == 0
    assert err(b, p.write(1, 116, u32(2500)), 0.0) == 0
    for k in range(1, 90):
        dev.step(0.0, 0.0, k * 0.001)
    status(b, p.read(1, 132, 4), 0.09)  # traffic feeds the watchdog
    for k in range(90, 180):
        dev.step(0.0, 0.0, k * 0.001)
    assert dev.get("Bus Watchdog") == 5
    for k in range(180, 200):
        dev.step(0.0, 0.0, k * 0.001)
    assert dev.get("Bus Watchdog") == -1
    assert dev.get("Goal Position") == 2048  # stopped where it is
    assert err(b, p.write(1, 116, u32(2500)), 0.2) == p.ErrorNumber.DATA_RANGE
    assert err(b, p.write(1, 98, b"\x00"), 0.2) == 0
    assert err(b, p.write(1, 116, u32(2500)), 0.2) == 0


def test_pwm_mode_voltage_and_torque_off_back_emf():
    motor = MotorConstants.from_vehicle(VEH)
    dev = EmulatedServo(1, motor)
    dev.place(0.0)
    assert dev.step(0.0, 2.0, 0.0) == pytest.approx(motor.ke_v_s_rad * motor.gear_ratio * 2.0)
    w = lambda a, d: dev.handle(p.Instruction.WRITE, a.to_bytes(2, "little") + d, 0.0, broadcast=False)  # noqa: E731
    w(11, b"\x10")
    w(64, b"\x01")
    w(100, (-442).to_bytes(2, "little", signed=True))
    assert dev.step(0.0, 0.0, 0.001) == pytest.approx(-442 / 885 * 11.1)
    dev.publish(0.001)
    assert dev.get("Present PWM") == -442
    assert dev.get("Present Load") == round(1000 * (-442 / 885))
    assert dev.get("Present Input Voltage") == 111


def test_id_rewrite_over_the_bus():
    b = bus()
    (s,) = status(b, p.write(4, 7, b"\x09"))
    assert (s.dxl_id, s.error_byte) == (4, 0)  # answered under the ID it was sent to (SDK waits for it)
    assert b.handle_bytes(p.ping(4), 0.0) == []
    assert status(b, p.ping(9))[0].params[:2] == (1060).to_bytes(2, "little")


def test_reverse_drive_mode_flips_direction():
    b = bus()
    dev = b.devices[1]
    dev.place(0.3)
    assert err(b, p.write(1, 10, b"\x01")) == 0
    (s,) = status(b, p.read(1, 132, 4))
    assert int.from_bytes(s.params, "little", signed=True) == round(2048 - 0.3 / ct.POSITION_RAD_PER_TICK)


def test_garbage_and_sdk_unstuffed_packets_are_counted_not_answered():
    b = bus()
    assert b.handle_bytes(bytes(range(50)), 0.0) == []
    assert b.handle_bytes(bytes.fromhex("ff ff fd 00 01 09 00 03 74 00 ff ff fd 00 c9 07"), 0.0) == []
    assert b.sdk_unstuffed_packets == 1
    assert b.parser.stats.garbage_bytes > 0
    assert status(b, p.ping(1))[0].dxl_id == 1


def test_voltages_shape_and_finiteness():
    b = bus()
    v = b.voltages(np.zeros(4), np.zeros(4), 0.0)
    assert v.shape == (4,) and np.all(v == 0.0)
    with pytest.raises(ValueError):
        b.voltages(np.zeros(3), np.zeros(3), 0.0)
    with pytest.raises(ValueError):
        b.voltages(np.array([np.nan, 0, 0, 0]), np.zeros(4), 0.0)


def test_xl330_current_modes():
    motor = MotorConstants.from_vehicle(VEH)
    # An XL330 on the 11.1 V bus is over its Max Voltage Limit (7.0 V): input-voltage shutdown.
    hot = EmulatedServo(1, motor, table=ct.XL330_M288)
    hot.step(0.0, 0.0, 0.0)
    assert hot.hardware_error == ct.HW_INPUT_VOLTAGE
    dev = EmulatedServo(1, motor, table=ct.XL330_M288, supply_v=5.0)
    dev.place(0.0)
    w = lambda a, d: dev.handle(p.Instruction.WRITE, a.to_bytes(2, "little") + d, 0.0, broadcast=False)  # noqa: E731
    assert w(11, b"\x00") == dev.status()
    assert w(64, b"\x01") == dev.status()
    assert p.PacketParser().feed(w(102, (1800).to_bytes(2, "little")))[0].error.number == p.ErrorNumber.DATA_RANGE
    w(102, (200).to_bytes(2, "little", signed=True))
    dev.step(0.0, 0.0, 0.001)
    assert dev.current_a == pytest.approx(0.2)
    dev.step(0.0, 0.5, 0.002)  # moving: the current loop adds the back-EMF
    assert dev.current_a == pytest.approx(0.2)
    dev.publish(0.002)
    assert dev.get("Present Current") == 200 and dev.hardware_error == 0
    # Current-based position: the position PID, with |i| clipped to Goal Current.
    w(64, b"\x00")
    w(11, b"\x05")
    w(64, b"\x01")
    w(102, (100).to_bytes(2, "little", signed=True))
    w(116, (3000).to_bytes(4, "little"))
    dev.step(0.0, 0.0, 0.003)
    assert dev.current_a == pytest.approx(0.1)
