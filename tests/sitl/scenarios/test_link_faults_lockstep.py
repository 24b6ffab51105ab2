"""Lockstep SITL with the real PX4 stack over a real UDP link: an offboard client loses the link
(cut through the control API), PX4 falls back to Hold after COM_OF_LOSS_T, returns to OFFBOARD
when the stream resumes, and a COM_OF_LOSS_T changed over MAVLink changes the loss time."""

from __future__ import annotations

import socket

import pytest
from pymavlink.dialects.v20 import common as M

from sitl.simulator import SitlOptions, build_sitl
from uamctl.mavlink.px4_modes import NavState

pytestmark = pytest.mark.timeout(120)


class UdpClient:
    def __init__(self) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.mav = M.MAVLink(None, srcSystem=255, srcComponent=190)
        self.parser = M.MAVLink(None)
        self.target = None

    def send(self, msg) -> None:
        self.sock.sendto(bytes(msg.pack(self.mav)), self.target)

    def recv(self) -> list:
        out = []
        while True:
            try:
                data = self.sock.recv(65535)
            except BlockingIOError:
                return out
            out += [m for m in (self.parser.parse_buffer(data) or []) if m.get_type() != "BAD_DATA"]


def test_link_cut_offboard_loss_hold_resume_and_param_change():
    client = UdpClient()
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    rt = build_sitl(SitlOptions(api_port=client.port, api_local_port=0, gcs_port=gcs.getsockname()[1],
                                gcs_local_port=0, seed=1))
    try:
        sim, stack = rt.sim, rt.sim.stack
        client.target = rt.links["api"].local_address
        received: list = []
        gcs.setblocking(False)
        gcs_parser, on_gcs = M.MAVLink(None), []

        def drain_gcs() -> None:
            while True:
                try:
                    on_gcs.extend(gcs_parser.parse_buffer(gcs.recv(65535)) or [])
                except BlockingIOError:
                    return

        def fly(duration_s: float) -> None:
            end = sim.time_s + duration_s
            while sim.time_s < end - 1e-9:
                client.send(M.MAVLink_set_position_target_local_ned_message(
                    0, 1, 1, 1, 2552, 0.0, 0.0, -2.0, 0, 0, 0, 0, 0, 0, 0.0, 0.0))
                sim.step_until(sim.time_s + 0.05)
                received.extend(client.recv())
                drain_gcs()

        def nav_after(duration_s: float, want: int) -> float | None:
            t0 = sim.time_s
            while sim.time_s - t0 < duration_s:
                fly(0.05)
                if stack.status().nav_state == want:
                    return sim.time_s - t0
            return None

        fly(4.0)
        assert any(m.get_type() == "HEARTBEAT" for m in received)
        client.send(M.MAVLink_command_long_message(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0))
        fly(0.2)
        client.send(M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))
        t_climb = sim.time_s
        while abs(sim.telemetry.estimate.position_ned_m[2] + 2.0) > 0.2:
            fly(0.1)
            assert sim.time_s - t_climb < 12.0, "did not reach the 2 m setpoint"
        fly(1.0)
        acks = {(a.command, a.result) for a in received if a.get_type() == "COMMAND_ACK"}
        assert (176, 0) in acks and (400, 0) in acks
        st = stack.status()
        assert st.armed and st.nav_state == NavState.OFFBOARD

        # Cut the API link for 3 s: no setpoint reaches PX4 -> Hold after COM_OF_LOSS_T (1 s).
        rt.control.link_cut("api", 3.0)
        t_loss = nav_after(2.5, NavState.AUTO_LOITER)
        assert t_loss is not None and 1.0 <= t_loss <= 1.25
        assert stack.status().failsafe and stack.status().armed
        # Link back, stream resumes, no takeover: PX4 returns to OFFBOARD by itself.
        t_back = nav_after(3.0, NavState.OFFBOARD)
        assert t_back is not None
        assert rt.links["api"].stats.dropped_in > 0 and rt.links["api"].stats.dropped_out > 0

        # COM_OF_LOSS_T = 0.3 s over MAVLink: the next loss is detected correspondingly sooner.
        client.send(M.MAVLink_param_set_message(1, 1, b"COM_OF_LOSS_T", 0.3, 9))
        fly(1.0)
        echo = [m for m in received if m.get_type() == "PARAM_VALUE" and m.param_id == "COM_OF_LOSS_T"]
        assert len(echo) == 1 and echo[-1].param_value == pytest.approx(0.3)
        # ... and announced on the GCS link, as PX4 does for every parameter change.
        assert [m.param_value for m in on_gcs if m.get_type() == "PARAM_VALUE"] == [pytest.approx(0.3)]
        rt.control.link_cut("api")              # for good
        t_loss2 = nav_after(2.0, NavState.AUTO_LOITER)
        assert t_loss2 is not None and 0.3 <= t_loss2 <= 0.55
    finally:
        rt.close()
        gcs.close()
        client.sock.close()


def test_setup_signing_on_api_link_signs_every_link():
    client = UdpClient()
    gcs = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs.bind(("127.0.0.1", 0))
    rt = build_sitl(SitlOptions(api_port=client.port, api_local_port=0, gcs_port=gcs.getsockname()[1], gcs_local_port=0))
    try:
        client.target = rt.links["api"].local_address
        rt.sim.run_for(0.5)
        client.send(M.MAVLink_setup_signing_message(1, 1, list(range(32)), 1))
        rt.sim.run_for(0.1)
        assert [ep.server.codec.signing_enabled for ep in rt.sim.endpoints] == [True, True]
        client.recv()
        client.send(M.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0))   # unsigned now
        rt.sim.run_for(0.1)
        assert not [m for m in client.recv() if m.get_type() == "COMMAND_ACK"]
        assert not rt.sim.stack.status().armed
    finally:
        rt.close()
        gcs.close()
        client.sock.close()
