"""The arm's servo bus: emulated servos on one half-duplex Protocol 2.0 line, driven by physics.

``ServoBus`` owns one :class:`~sitl.servo.device.EmulatedServo` per arm joint then the gripper
(servo-ID order of the vehicle file, the physics plant's order). Two inputs, both with time:

* ``voltages(joint_pos_rad, joint_vel_rad_s, now_s) -> ndarray`` — each physics step: the
  servos' firmware runs on the measured joint state and returns terminal volts, which the plant
  applies natively (``Plant.set_servo_voltages``).
* ``handle_bytes(data, now_s) -> list[TimedReply]`` — bytes from the master; the replies with the
  time each one has fully left the servo: the instruction's own airtime (a PTY delivers it at
  once), then per reply its Return Delay Time after the previous packet on the bus plus its
  transmission time at the bus baud (10 bits per byte, 8N1). Broadcast rules: only
  PING, SYNC READ, BULK READ (and the Fast variants) answer a broadcast; a broadcast PING is
  answered in ascending ID order; SYNC/BULK READ in the order the IDs are listed.

Without a physics engine (bench use of the pty host, SDK tests) a :class:`BenchPlant` can be
attached: each joint is a rotor + load inertia with the motor's damping, integrated lazily up to
``now_s`` in 1 ms steps whenever bytes arrive (its state is only observable through packets, so
catching up on demand is exact to the step size and needs no periodic thread).

Bytes that are not a valid packet are counted (``parser.stats``) and, as on a real servo, a packet
with a bad CRC addressed to a servo gets a CRC Error status from it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sitl.links.faults import ServoLineFaults
from uamctl.dynamixel import control_table as ct
from uamctl.dynamixel.protocol import (
    BROADCAST_ID,
    INTER_BYTE_TIMEOUT_S,
    BadFrame,
    ErrorNumber,
    Instruction,
    InstructionPacket,
    PacketParser,
    build_fast_status,
    crc16,
)
from uamctl.model.servo_motor import MotorConstants, output_torque_nm
from uamctl.model.vehicle import Vehicle

from . import firmware_bank
from .device import EmulatedServo, ServoEmulatorConfig

BITS_PER_BYTE = 10  # 8N1


@dataclass(frozen=True, slots=True)
class TimedReply:
    at_s: float
    """When the last byte has left the servo (bus time)."""
    data: bytes


def arm_servo_ids(vehicle: Vehicle) -> tuple[int, ...]:
    """Servo IDs in joint order: the arm links, then the gripper."""
    return tuple(lk.servo_id for lk in vehicle.arm.links) + (vehicle.arm.gripper.servo_id,)


class BenchPlant:
    """Joints without a physics engine: ``(J_rotor n² + J_load) q̈ = τ(V, q̇)``, limits as stops."""

    def __init__(self, motor: MotorConstants, n: int, *, load_inertia_kg_m2: float = 1.0e-3,
                 lower_rad: ArrayLike | None = None, upper_rad: ArrayLike | None = None,
                 initial_rad: ArrayLike | None = None) -> None:
        self.motor = motor
        self.inertia_kg_m2 = motor.reflected_inertia_kg_m2 + load_inertia_kg_m2
        self.pos_rad = np.zeros(n) if initial_rad is None else np.array(initial_rad, dtype=float)
        self.vel_rad_s = np.zeros(n)
        self.lower_rad = np.full(n, -np.pi) if lower_rad is None else np.asarray(lower_rad, float)
        self.upper_rad = np.full(n, np.pi) if upper_rad is None else np.asarray(upper_rad, float)
        self.external_torque_nm = np.zeros(n)

    def step(self, voltages_v: np.ndarray, dt: float) -> None:
        tau = output_torque_nm(self.motor, voltages_v, self.vel_rad_s) + self.external_torque_nm
        self.vel_rad_s = self.vel_rad_s + dt * tau / self.inertia_kg_m2
        self.pos_rad = self.pos_rad + dt * self.vel_rad_s
        hit = (self.pos_rad < self.lower_rad) | (self.pos_rad > self.upper_rad)
        self.pos_rad = np.clip(self.pos_rad, self.lower_rad, self.upper_rad)
        self.vel_rad_s = np.where(hit, 0.0, self.vel_rad_s)


class ServoBus:
    """Emulated servos sharing one bus (see module docstring)."""

    BENCH_STEP_S = 0.001
    MAX_CATCH_UP_S = 5.0

    def __init__(
        self,
        vehicle: Vehicle,
        *,
        config: ServoEmulatorConfig | None = None,
        return_delay_tick: int | None = None,
        baud: int | None = None,
        bench: bool = False,
        initial_rad: ArrayLike | None = None,
    ) -> None:
        self.vehicle = vehicle
        self.motor = MotorConstants.from_vehicle(vehicle)
        self.ids = arm_servo_ids(vehicle)
        table = ct.TABLES[vehicle.servo.model]
        cfg = config or ServoEmulatorConfig.from_vehicle_servo(vehicle.servo)
        self.baud = vehicle.servo.baud if baud is None else baud
        """The servos' configured baud (their Baud Rate register) and the bus timing default."""
        eeprom: dict[str, int] = {"Baud Rate": table.baud_code(self.baud)}
        if return_delay_tick is not None:
            eeprom["Return Delay Time"] = return_delay_tick
        # By the vehicle file's IDs (for the simulator and fault injection); the bus itself
        # addresses servos by their live ID register.
        self.devices: dict[int, EmulatedServo] = {
            i: EmulatedServo(i, self.motor, table=table, config=cfg, eeprom=eeprom) for i in self.ids
        }
        self._order = [self.devices[i] for i in self.ids]
        self.step_servos: firmware_bank.StepServos = firmware_bank.step_servos
        """The firmware step of the whole bus (compiled if built: ``sitl.servo.firmware_bank``)."""
        self._line_baud = self.baud
        self.parser = PacketParser(inter_byte_timeout_s=INTER_BYTE_TIMEOUT_S)
        self.line = ServoLineFaults()
        """Return-line faults (noise, silence) applied to every reply; set by the control channel."""
        self.sdk_unstuffed_packets = 0
        """Instruction packets dropped because their body had an unstuffed FF FF FD (the
        Python SDK's tx defect, docs/dynamixel.md §5)."""
        self.bench: BenchPlant | None = None
        self._bench_time_s: float | None = None
        if initial_rad is None:
            initial_rad = [lk.home_rad for lk in vehicle.arm.links] + [
                (vehicle.arm.gripper.open_position_tick - ct.POSITION_CENTER_TICK) * ct.POSITION_RAD_PER_TICK]
        init = np.asarray(initial_rad, dtype=float)
        if init.shape != (len(self.ids),):
            raise ValueError(f"initial_rad: need {len(self.ids)} angles, got {init.shape}")
        for dev, q in zip(self._order, init, strict=True):
            dev.place(float(q))
        if bench:
            lo = [lk.lower_rad for lk in vehicle.arm.links] + [-np.pi]
            hi = [lk.upper_rad for lk in vehicle.arm.links] + [np.pi]
            self.bench = BenchPlant(self.motor, len(self.ids), lower_rad=lo, upper_rad=hi, initial_rad=init)

    # ---------------------------------------------------------------- physics side
    def voltages(self, joint_pos_rad: ArrayLike, joint_vel_rad_s: ArrayLike, now_s: float) -> np.ndarray:
        """Run every servo's firmware on the joint state; terminal volts in servo-ID order."""
        q = np.asarray(joint_pos_rad, dtype=float)
        qd = np.asarray(joint_vel_rad_s, dtype=float)
        if q.shape != (len(self.ids),) or qd.shape != q.shape:
            raise ValueError(f"voltages: need {len(self.ids)} joint angles and speeds, got {q.shape}, {qd.shape}")
        return np.array(self.step_servos(self._order, q.tolist(), qd.tolist(), now_s))

    def voltages_list(self, joint_pos_rad: Sequence[float], joint_vel_rad_s: Sequence[float], now_s: float) -> list[float]:
        """:meth:`voltages` on plain lists (the simulator's path: no array in, none out; another
        sequence is copied to a list first)."""
        if len(joint_pos_rad) != len(self.ids) or len(joint_vel_rad_s) != len(self.ids):
            raise ValueError(f"voltages: need {len(self.ids)} joint angles and speeds, got {len(joint_pos_rad)}, {len(joint_vel_rad_s)}")
        q = joint_pos_rad if type(joint_pos_rad) is list else [float(x) for x in joint_pos_rad]
        qd = joint_vel_rad_s if type(joint_vel_rad_s) is list else [float(x) for x in joint_vel_rad_s]
        return self.step_servos(self._order, q, qd, now_s)

    def advance_bench(self, now_s: float) -> None:
        """Integrate the bench plant up to ``now_s`` (no-op without one)."""
        plant = self.bench
        if plant is None:
            return
        if self._bench_time_s is None:
            self._bench_time_s = now_s
            self.voltages(plant.pos_rad, plant.vel_rad_s, now_s)
            return
        t = self._bench_time_s
        if now_s - t > self.MAX_CATCH_UP_S:
            t = now_s - self.MAX_CATCH_UP_S
        h = self.BENCH_STEP_S
        while t + h <= now_s:
            t += h
            v = self.voltages(plant.pos_rad, plant.vel_rad_s, t)
            plant.step(v, h)
        self._bench_time_s = t

    # ---------------------------------------------------------------- bus side
    def _airtime_s(self, n_bytes: int) -> float:
        return n_bytes * BITS_PER_BYTE / self._line_baud

    def _find(self, dxl_id: int) -> EmulatedServo | None:
        """The servo that answers to ``dxl_id`` now (IDs can be rewritten over the bus) and hears
        the line's baud rate (a servo set to another baud sees only garbage)."""
        for dev in self._order:
            if dev.dxl_id == dxl_id and dev.baud == self._line_baud:
                return dev
        return None

    def handle_bytes(self, data: bytes, now_s: float, *, line_baud: int | None = None) -> list[TimedReply]:
        """Feed master bytes; the servos' replies with their completion times.

        ``line_baud``: the master's baud if known (the PTY host reads it from the terminal
        settings the master's pyserial made); default ``self.baud``.
        """
        self._line_baud = self.baud if line_baud is None else line_baud
        self.advance_bench(now_s)
        replies: list[TimedReply] = []
        # A PTY delivers a write at once; on a wire the instruction itself takes its airtime.
        t = now_s + self._airtime_s(len(data))
        for ev in self.parser.feed(data, now_s):
            if isinstance(ev, BadFrame):
                if ev.reason == "stuffing":
                    self.sdk_unstuffed_packets += 1
                dev = self._find(ev.dxl_id) if ev.reason == "crc" and ev.dxl_id is not None else None
                if dev is not None and dev.status_return_level >= 2:
                    payload = dev.status(ErrorNumber.CRC)
                    t += dev.return_delay_s + self._airtime_s(len(payload))
                    replies.append(TimedReply(t, payload))
                continue
            if not isinstance(ev, InstructionPacket):
                continue  # status packets from another master: not for us
            for dev, payload in self._dispatch(ev, now_s):
                t += dev.return_delay_s
                t += self._airtime_s(len(payload))
                replies.append(TimedReply(t, payload))
        return [TimedReply(r.at_s, d) for r in replies if (d := self.line.reply(r.data, r.at_s)) is not None]

    def _dispatch(self, pkt: InstructionPacket, now_s: float) -> list[tuple[EmulatedServo, bytes]]:
        inst, params = pkt.instruction, pkt.params
        if pkt.dxl_id != BROADCAST_ID:
            dev = self._find(pkt.dxl_id)
            if dev is None or inst in (Instruction.SYNC_READ, Instruction.SYNC_WRITE, Instruction.BULK_READ,
                                       Instruction.BULK_WRITE, Instruction.FAST_SYNC_READ, Instruction.FAST_BULK_READ):
                return []
            reply = dev.handle(inst, params, now_s, broadcast=False)
            return [] if reply is None else [(dev, reply)]
        if inst in (Instruction.SYNC_READ, Instruction.FAST_SYNC_READ):
            if len(params) < 5:
                return []
            addr, length = int.from_bytes(params[0:2], "little"), int.from_bytes(params[2:4], "little")
            return self._multi_read([(i, addr, length) for i in params[4:]], now_s,
                                    fast=inst == Instruction.FAST_SYNC_READ)
        if inst in (Instruction.BULK_READ, Instruction.FAST_BULK_READ):
            if len(params) % 5 or not params:
                return []
            items = [(params[k], int.from_bytes(params[k + 1:k + 3], "little"), int.from_bytes(params[k + 3:k + 5], "little"))
                     for k in range(0, len(params), 5)]
            if len({i for i, _, _ in items}) != len(items):
                return []
            return self._multi_read(items, now_s, fast=inst == Instruction.FAST_BULK_READ)
        if inst == Instruction.SYNC_WRITE:
            if len(params) < 4:
                return []
            addr, length = int.from_bytes(params[0:2], "little"), int.from_bytes(params[2:4], "little")
            body = params[4:]
            if length == 0 or len(body) % (length + 1):
                return []
            for k in range(0, len(body), length + 1):
                dev = self._find(body[k])
                if dev is not None:
                    dev.touch(now_s)
                    dev.write(addr, body[k + 1:k + 1 + length], now_s)
            return []
        if inst == Instruction.BULK_WRITE:
            k = 0
            chunks = []
            while k + 5 <= len(params):
                i, addr, n = params[k], int.from_bytes(params[k + 1:k + 3], "little"), int.from_bytes(params[k + 3:k + 5], "little")
                if k + 5 + n > len(params):
                    return []
                chunks.append((i, addr, params[k + 5:k + 5 + n]))
                k += 5 + n
            if k != len(params):
                return []
            for i, addr, d in chunks:
                dev = self._find(i)
                if dev is not None:
                    dev.touch(now_s)
                    dev.write(addr, d, now_s)
            return []
        out = []
        for dev in sorted((d for d in self._order if d.baud == self._line_baud), key=lambda d: d.dxl_id):
            reply = dev.handle(inst, params, now_s, broadcast=True)
            if reply is not None:
                out.append((dev, reply))
        return out

    def _multi_read(self, items: list[tuple[int, int, int]], now_s: float, *, fast: bool) -> list[tuple[EmulatedServo, bytes]]:
        out: list[tuple[EmulatedServo, bytes]] = []
        fast_entries: list[tuple[int, int, bytes]] = []
        first: EmulatedServo | None = None
        for i, addr, length in items:
            dev = self._find(i)
            if dev is None:
                if fast:
                    break  # the chain stops: the reply is cut short (the master sees a bad frame)
                continue
            dev.touch(now_s)
            if not dev.answers(Instruction.SYNC_READ):
                continue
            if fast and addr + length > dev.table.size:
                break   # no data to stand in for: a Fast Read past the control table is not answered
            err, data = dev.read(addr, length, now_s)
            if err:
                data = bytes(length) if fast else b""
            if fast:
                first = first or dev
                fast_entries.append((dev.dxl_id, dev.error_byte(err), data))
            else:
                out.append((dev, dev.status(err, data)))
        if fast and fast_entries:
            if len(fast_entries) < len(items):
                frame = _partial_fast_status(fast_entries, 1 + sum(n + 4 for _, _, n in items))
            else:
                frame = build_fast_status(fast_entries)
            assert first is not None
            return [(first, frame)]
        return out

    # ---------------------------------------------------------------- introspection
    def device_for_joint(self, index: int) -> EmulatedServo:
        return self._order[index]


def _partial_fast_status(entries: list[tuple[int, int, bytes]], full_length: int) -> bytes:
    """A Fast Read reply cut short by a missing servo: the first servo announced LEN for every
    requested ID, the bytes stop after the last servo that answered (the master times out)."""
    out = bytearray(b"\xff\xff\xfd\x00" + bytes((BROADCAST_ID,)) + full_length.to_bytes(2, "little") + b"\x55")
    for dxl_id, err, data in entries:
        out += bytes((err, dxl_id)) + data
        out += crc16(out).to_bytes(2, "little")
    return bytes(out)


