"""The arm beside the flight: one SYNC WRITE of goals + one SYNC READ of state per arm cycle.

:class:`ArmRunner` is an asyncio task at ``arm.rate_hz`` (its own absolute-deadline grid, so a
slow servo reply never delays the flight loop, which only reads the newest :class:`ArmState`).
Goals come from the flight core (``core.arm_target()``: the mission's phase, the stowed pose
outside the mission). The gripper is a separate write only when its command changes.

Faults (``ArmBus.supervisor``: hardware error bits, over-temperature margin, servos missing for
several cycles; or our own timeouts) never touch the flight: ``fault_action = "torque_off"``
broadcasts Torque Enable 0 (ArmBus does it on a supervisor fault), ``"hold"`` stops sending new
goals so each servo holds its last one — except after a hardware error or over-temperature,
where ArmBus always cuts torque (a faulted servo is not trusted to hold). The flight manager is
told through ``core.arm_fault`` and the mission continues and lands; a stowed arm is not
required for PX4's landing.
"""

from __future__ import annotations

import asyncio
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from uamctl.app_config import ArmRuntimeConfig
from uamctl.dynamixel.arm_bus import ArmBus, ArmState, ServoBusError
from uamctl.flight.missions import ArmTarget


def grip_tick_for(vehicle: object, object_width_m: float, squeeze_m: float) -> int:
    """Gripper goal that closes the fingers ``squeeze_m`` inside an object of ``object_width_m``:
    enough position error to hold it, far from the stall torque that trips the overload
    shutdown. The finger gap is linear in the servo angle between the vehicle's closed (gap 0)
    and open (``max_opening_m``) ticks (as the SITL's gripper geometry)."""
    g = vehicle.arm.gripper  # type: ignore[attr-defined]
    gap = min(max(object_width_m - squeeze_m, 0.0), g.max_opening_m)
    return round(g.closed_position_tick + (g.open_position_tick - g.closed_position_tick) * gap / g.max_opening_m)


@dataclass
class ArmStats:
    cycles: int = 0
    timeouts: int = 0
    deadline_misses: int = 0
    gripper_commands: int = 0
    gripper_errors: int = 0
    watchdog_rearms: int = 0


class ArmRunner:
    def __init__(self, bus: ArmBus, config: ArmRuntimeConfig, target: Callable[[], ArmTarget],
                 say: Callable[[str], None] | None = None, *, grip_tick: int | None = None) -> None:
        """``grip_tick``: gripper goal for "closed" on an object (see :func:`grip_tick_for`);
        None = the vehicle's fully-closed tick (squeezing an object with it stalls the servo
        into its overload shutdown within about a second)."""
        self.bus = bus
        self.grip_tick = grip_tick
        self.config = config
        self.target = target
        self.say = say or (lambda _m: None)
        self.state: ArmState | None = None
        self.fault: str | None = None
        self.stats = ArmStats()
        self._gripper_closed: bool | None = None
        self._consecutive_timeouts = 0
        self._stop = asyncio.Event()
        # arm CoM for the flight laws' feed-forward: (arm CoM in body FRD, arm mass), at arm rate
        self.com: tuple[tuple[float, float, float], float] | None = None
        self._geom: Any = None   # uamctl.model.kinematics.ArmGeometry once set_vehicle ran
        self._carrying_kg = 0.0

    def set_vehicle(self, vehicle: object, carried_kg: float = 0.0) -> None:
        """Enable the CoM feed-forward (``com``) from the joint angles read each cycle."""
        from uamctl.model.kinematics import ArmGeometry

        self._geom = ArmGeometry.from_vehicle(vehicle).with_payload(carried_kg)  # type: ignore[arg-type]
        self._carrying_kg = carried_kg

    def _update_com(self, state: ArmState) -> None:
        if self._geom is None or not state.complete:
            return
        from uamctl.model.kinematics import arm_com_frd_m

        q = state.joint_pos_rad
        if not all(math.isfinite(x) for x in q):
            return
        r = arm_com_frd_m(self._geom, q)
        self.com = ((float(r[0]), float(r[1]), float(r[2])), float(self._geom.mass_kg))

    def stop(self) -> None:
        self._stop.set()

    def _set_fault(self, reason: str) -> None:
        if self.fault is None:
            self.fault = reason
            self.say(f"arm fault: {reason} → {'torque off' if self.config.fault_action == 'torque_off' else 'hold'}; the flight continues")

    async def cycle(self) -> None:
        """One arm cycle (also driven directly by lockstep tests)."""
        await self._cycle()

    async def _cycle(self) -> None:
        tgt = self.target()
        goals = None if self.fault is not None or tgt.joints_rad is None else tgt.joints_rad
        # the cycle first: after a stall longer than the Bus Watchdog it re-arms the watchdog,
        # without which the servos refuse every goal (data range error)
        state = await self.bus.cycle(goals)
        self.state = state
        self.stats.cycles += 1
        self._update_com(state)
        if self.fault is None and tgt.gripper_closed is not None and tgt.gripper_closed != self._gripper_closed:
            try:
                if tgt.gripper_closed and self.grip_tick is not None:
                    r = await self.bus.client.write_item(self.bus.geometry.gripper_id, "Goal Position", self.grip_tick)
                    if r.timed_out or r.error is None or not r.error.ok:
                        raise ServoBusError(f"gripper goal {self.grip_tick} not accepted")
                else:
                    await self.bus.gripper(open_=not tgt.gripper_closed)
                self._gripper_closed = tgt.gripper_closed
                self.stats.gripper_commands += 1
            except ServoBusError as exc:
                self.stats.gripper_errors += 1
                if self.stats.gripper_errors in (1, 10, 100):
                    self.say(f"arm: gripper command failed ({exc}); retrying next cycle")
                # A tripped Bus Watchdog (the servos saw a gap in our packets) makes every goal a
                # "data range error" until it is cleared: clear and re-arm it, as ArmBus does
                # after gaps it sees itself.
                await self._rearm_watchdog()
        if state.missing_ids:
            self._consecutive_timeouts += 1
            self.stats.timeouts += 1
        else:
            self._consecutive_timeouts = 0
        if self.bus.fault is not None:
            self._set_fault(self.bus.fault)
        elif self._consecutive_timeouts >= self.config.max_consecutive_timeouts:
            self._set_fault(f"servo(s) {', '.join(map(str, state.missing_ids))} not answering")
            if self.config.fault_action == "torque_off":
                await self.bus.torque_off()
        hot = [t for t in state.temperature_c if math.isfinite(t) and t > self.config.max_temperature_c]
        if hot and self.fault is None:
            self._set_fault(f"servo temperature {max(hot):.0f} °C above {self.config.max_temperature_c:.0f} °C")
            if self.config.fault_action == "torque_off":
                await self.bus.torque_off()

    async def _rearm_watchdog(self) -> None:
        from uamctl.dynamixel import control_table as ct

        ticks = round(self.bus.config.watchdog_s / ct.BUS_WATCHDOG_S_PER_TICK)
        if ticks <= 0:
            return
        ids = self.bus.geometry.all_ids
        await self.bus.client.sync_write_item("Bus Watchdog", {i: 0 for i in ids})
        await self.bus.client.sync_write_item("Bus Watchdog", {i: ticks for i in ids})
        self.stats.watchdog_rearms += 1

    async def run(self) -> None:
        loop = asyncio.get_running_loop()
        period = 1.0 / self.config.rate_hz
        t0 = loop.time()
        k = 0
        while not self._stop.is_set():
            try:
                await asyncio.wait_for(self._cycle(), self.config.timeout_s * 4 + 0.05)
            except (TimeoutError, ConnectionError, OSError, ServoBusError) as exc:
                self.stats.timeouts += 1
                self._consecutive_timeouts += 1
                if self._consecutive_timeouts >= self.config.max_consecutive_timeouts:
                    self._set_fault(f"servo bus: {type(exc).__name__} {exc}".strip())
            k += 1
            due = t0 + k * period
            now = loop.time()
            if due <= now:
                skip = int((now - due) / period) + 1
                self.stats.deadline_misses += skip
                k += skip
                due = t0 + k * period
            try:
                await asyncio.wait_for(self._stop.wait(), due - now)
            except TimeoutError:
                pass
