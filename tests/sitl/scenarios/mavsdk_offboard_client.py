"""A MAVSDK (v4 asyncio) offboard client, run as its own process by the offboard-loss test.

It connects on ``udpin://0.0.0.0:PORT``, streams a position setpoint, starts OFFBOARD, arms,
climbs to 2 m, prints ``READY`` and then keeps streaming until it is killed.
"""

from __future__ import annotations

import asyncio
import sys

from mavsdk.asyncio import ComponentType, Configuration, Mavsdk
from mavsdk.asyncio.plugins.action import ActionAsync
from mavsdk.asyncio.plugins.offboard import OffboardAsync, PositionNedYaw
from mavsdk.asyncio.plugins.telemetry import TelemetryAsync


async def main(port: int) -> None:
    cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
    async with Mavsdk(cfg) as mavsdk:
        await mavsdk.add_any_connection(f"udpin://0.0.0.0:{port}")
        drone = await mavsdk.first_autopilot(timeout_s=20.0)
        if drone is None:
            print("NO_AUTOPILOT", flush=True)
            return
        telemetry, offboard, action = TelemetryAsync(drone), OffboardAsync(drone), ActionAsync(drone)
        async for health in telemetry.subscribe_health():
            if health.is_armable and health.is_local_position_ok:
                break
        await offboard.set_position_ned(PositionNedYaw(0.0, 0.0, -2.0, 0.0))
        await offboard.start()
        await action.arm()
        async for pv in telemetry.subscribe_position_velocity_ned():
            if pv.position.down_m < -1.7:
                break
        print("READY", flush=True)
        while True:
            await asyncio.sleep(1.0)


if __name__ == "__main__":
    asyncio.run(main(int(sys.argv[1])))
