"""Run the real SITL against the real flight core: lockstep in memory, or real time over UDP/pty."""

from __future__ import annotations

import math
import socket
from dataclasses import dataclass, field

import numpy as np

from sitl.links.base import Link
from sitl.simulator import SitlOptions, build_sitl


class MemoryLink(Link):
    """An in-memory link for lockstep runs: the test pushes/pops whole frames, no OS handle."""

    def __init__(self, name: str = "mem") -> None:
        super().__init__(name)
        self.to_sitl: list[bytes] = []
        self.from_sitl: list[bytes] = []

    def _read_os(self, now_s: float) -> list[bytes]:
        out, self.to_sitl = self.to_sitl, []
        return out

    def _write_os(self, data: bytes, now_s: float) -> None:
        self.from_sitl.append(data)

    def close(self) -> None:
        pass


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def build_lockstep(seed: int = 0, **opts):  # noqa: ANN201
    from sitl.mavlink_server import LinkMode, ServerConfig
    from sitl.mavlink_server.server import Px4MavlinkServer

    runtime = build_sitl(SitlOptions(udp=False, seed=seed, **opts))
    sim = runtime.sim
    link = MemoryLink()
    cfg = ServerConfig(mode=LinkMode.ONBOARD, datarate_b_s=4e6, system_id=int(runtime.params.get("MAV_SYS_ID")),
                       name="mem", unix_time_at_boot_s=0.0)
    server = Px4MavlinkServer(sim.stack, runtime.params, sim.telemetry, cfg, statustext_sink=sim.broadcast_statustext)
    sim.add_endpoint(server, link)
    runtime.links["mem"] = link
    return runtime, link


@dataclass
class TruthLog:
    t: list[float] = field(default_factory=list)
    ref: list[tuple[float, float, float]] = field(default_factory=list)
    truth: list[np.ndarray] = field(default_factory=list)
    payload: list[np.ndarray] = field(default_factory=list)
    attached: list[bool] = field(default_factory=list)
    joints: list[np.ndarray] = field(default_factory=list)
    offset: np.ndarray | None = None


def run_lockstep(core, runtime, link, until_s: float, rate_hz: float = 250.0, hook=None) -> TruthLog:
    """Step the SITL and the flight core together; log truth against the mission reference."""
    from uamctl.flight.manager import State

    sim = runtime.sim
    dt = 1.0 / rate_hz
    log = TruthLog()
    # The EKF's origin is home at boot, at ground level; the truth is the body origin, which sits
    # the landing gear's height above the ground: the frames differ by a constant, measured on
    # the ground at take-off.
    offset = None
    k = 0
    while not core.manager.terminal:
        k += 1
        t = k * dt
        if t > until_s:
            break
        sim.step_until(t)
        frames, link.from_sitl = link.from_sitl, []
        for f in frames:
            core.receive_data(f, t)
        if t >= core.next_deadline():
            core.handle_timer(t)
        core.tick(t)
        link.to_sitl.extend(core.data_to_send())
        if hook is not None:
            hook(t, core, sim)
        tr = sim.truth
        if offset is None and core.origin_ned_m is not None and tr is not None:
            offset = np.array(tr.position_ned_m) - np.array(core.origin_ned_m)
            log.offset = offset
        if tr is not None and core.manager.state is State.MISSION and offset is not None:
            ref = core.mission.reference(t - core.phase_start_s, core.origin_ned_m)
            log.t.append(t - core.phase_start_s)
            log.ref.append(ref.position_ned_m)
            log.truth.append(np.array(tr.position_ned_m) - offset)
            log.payload.append(np.array(tr.payload_position_ned_m) - offset)
            log.attached.append(bool(tr.payload_attached))
            log.joints.append(np.array(tr.joint_position_rad))
    return log


def rms_after(log: TruthLog, settle_s: float) -> np.ndarray:
    t = np.array(log.t)
    e = np.array(log.truth) - np.array(log.ref)
    sel = t >= settle_s
    return np.sqrt(np.mean(e[sel] ** 2, axis=0)) if np.any(sel) else np.full(3, math.nan)


class LockstepBusClient:
    """``ArmBus``'s bus client for lockstep runs: the real BusMaster (sans-IO) against the SITL's
    in-process ServoBus, replies delivered at their wire times; every call completes at once."""

    def __init__(self, servo_bus, vehicle, clock) -> None:  # noqa: ANN001
        from uamctl.dynamixel import control_table as ct
        from uamctl.dynamixel.master import BusMaster, MasterConfig

        self.master = BusMaster(MasterConfig(baud=vehicle.servo.baud), table=ct.TABLES[vehicle.servo.model])
        self.servo_bus = servo_bus
        self.clock = clock
        self.transactions = 0

    async def _req(self, submit):  # noqa: ANN001, ANN202
        now = self.clock()
        tx = submit(now)
        self.transactions += 1
        for _ in range(8):
            out = self.master.data_to_send()
            if out:
                for r in self.servo_bus.handle_bytes(out, now):
                    self.master.receive_data(r.data, r.at_s)
            for ev in self.master.events():
                if ev.tx == tx:
                    return ev
            deadline = self.master.next_deadline()
            if deadline is None:
                break
            self.master.handle_timer(deadline)
            for ev in self.master.events():
                if ev.tx == tx:
                    return ev
        raise RuntimeError("bus transaction did not complete")

    async def ping(self, dxl_id):  # noqa: ANN001, ANN201
        return await self._req(lambda now: self.master.ping(dxl_id, now))

    async def read(self, dxl_id, address, length):  # noqa: ANN001, ANN201
        return await self._req(lambda now: self.master.read(dxl_id, address, length, now))

    async def write_item(self, dxl_id, name, value, *, expect_status=True):  # noqa: ANN001, ANN201
        return await self._req(lambda now: self.master.write_item(dxl_id, name, value, now, expect_status=expect_status))

    async def read_state(self, ids, *, fast=False):  # noqa: ANN001, ANN201
        return await self._req(lambda now: self.master.read_state(ids, now, fast=fast))

    async def sync_write_item(self, name, values):  # noqa: ANN001, ANN201
        return await self._req(lambda now: self.master.sync_write_item(name, values, now))


def drive(coro):  # noqa: ANN001, ANN201
    """Run a coroutine that never really suspends (lockstep bus calls) to completion."""
    try:
        coro.send(None)
    except StopIteration as stop:
        return stop.value
    coro.close()
    raise RuntimeError("coroutine suspended in a lockstep run")
