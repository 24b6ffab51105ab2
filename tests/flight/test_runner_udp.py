"""The asyncio runner over a real UDP socket against the PX4 stand-in, in real time."""

import asyncio
from dataclasses import replace

from sim_px4 import SimPx4

from uamctl.app_config import FlightConfig
from uamctl.flight.missions import hover
from uamctl.flight.runner import fly
from uamctl.link.config import DEFAULT_STREAMS


class _SimServer(asyncio.DatagramProtocol):
    def __init__(self, sim):
        self.sim, self.peer, self.transport = sim, None, None

    def connection_made(self, transport):
        self.transport = transport

    def datagram_received(self, data, addr):
        self.peer = addr
        for f in self.sim.receive([data]):
            self.transport.sendto(f, addr)


async def _run_sim(server, sim, stop):
    loop = asyncio.get_running_loop()
    t0 = loop.time()
    while not stop.is_set():
        await asyncio.sleep(0.004)
        target = loop.time() - t0
        while sim.t < target:
            sim.step(0.004)
        if server.peer is not None:
            for f in sim.outgoing():
                server.transport.sendto(f, server.peer)


async def test_hover_flight_over_udp_in_real_time():
    loop = asyncio.get_running_loop()
    sim = SimPx4()
    transport, server = await loop.create_datagram_endpoint(lambda: _SimServer(sim), local_addr=("127.0.0.1", 0))
    port = transport.get_extra_info("sockname")[1]
    stop = asyncio.Event()
    task = asyncio.create_task(_run_sim(server, sim, stop))
    cfg = FlightConfig()
    cfg = replace(cfg, control=replace(cfg.control, mode="px4_position", takeoff_altitude_m=1.0, takeoff_duration_s=2.0),
                  link=replace(cfg.link, connect=f"udpout://127.0.0.1:{port}", streams=DEFAULT_STREAMS))
    try:
        result = await asyncio.wait_for(fly(cfg, hover(1.0, 1.0), None, handle_signals=False), 40.0)
    finally:
        stop.set()
        await task
        transport.close()
    assert result.success, result.failure
    assert result.final_state == "done" and not sim.armed
    assert result.timing.ticks > 250 * 5
    assert result.link["setpoints_sent"] > 250 * 3
    assert 0 < result.link["timesync_rtt_s"] < 0.05
