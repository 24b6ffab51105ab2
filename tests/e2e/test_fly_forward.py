"""A ground station through the companion while it flies: ``fly(..., forward=...)`` against the
real-time SITL, a pymavlink GCS on the forward port (QGroundControl's part)."""

from __future__ import annotations

import asyncio
import socket
from collections import Counter
from collections.abc import Awaitable, Callable
from dataclasses import replace
from typing import Any

import pytest
from pymavlink.dialects.v20 import common as mavlink

from sitl.process import free_udp_port
from uamctl.app_config import FlightConfig
from uamctl.flight import missions
from uamctl.flight.factory import make_controller

HOLD = 4 << 16 | 3 << 24   # px4_custom_mode.h: AUTO (4), sub-mode LOITER (3): QGC's "Hold"


async def _serve_gcs(port: int, until: asyncio.Event, act: Callable[[float, Callable[[Any], None]], None],
                     on_message: Callable[[Any], None]) -> None:
    """A ground station on ``port`` (where the companion's --forward sends), answering to where the
    traffic came from: its HEARTBEAT every 0.5 s, ``act(now, send)`` each turn once it has a peer
    (``send`` packs a pymavlink message to it), ``on_message`` for every message received."""
    loop = asyncio.get_running_loop()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))
    sock.setblocking(False)
    mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    peer = None
    next_hb = 0.0

    def send(msg: Any) -> None:
        sock.sendto(msg.pack(mav), peer)

    try:
        while not until.is_set():
            now = loop.time()
            if peer is not None:
                if now >= next_hb:
                    send(mav.heartbeat_encode(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 4))
                    next_hb = now + 0.5
                act(now, send)
            try:
                data, addr = sock.recvfrom(65536)
            except BlockingIOError:
                await asyncio.sleep(0.003)
                continue
            peer = addr
            for msg in mav.parse_buffer(data) or []:
                on_message(msg)
    finally:
        sock.close()


async def _gcs(port: int, state: dict, until: asyncio.Event) -> None:
    """Read the forwarded streams, ask a parameter, then command Hold in the mission."""
    def act(now: float, send: Callable[[Any], None]) -> None:
        if state["named"].get("ps_z", 0) > 20 and not state["asked_param"]:
            send(mavlink.MAVLink_param_request_read_message(1, 1, b"MPC_THR_HOVER", -1))
            state["asked_param"] = True
        if state["param"] is not None and state["in_mission"] and not state["asked_mode"]:
            send(mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 4, 3, 0, 0, 0, 0))
            state["asked_mode"] = True

    def on_message(msg: Any) -> None:
        t = msg.get_type()
        src = (msg.get_srcSystem(), msg.get_srcComponent())
        state["types"][(*src, t)] += 1
        if t in ("ATTITUDE_QUATERNION", "HIGHRES_IMU"):
            state["stamped"][bytes(msg.get_msgbuf())] += 1
        elif t == "NAMED_VALUE_FLOAT":
            state["named"][msg.name] = state["named"].get(msg.name, 0) + 1
        elif t == "PARAM_VALUE" and msg.param_id == "MPC_THR_HOVER":
            state["param"] = msg.param_value
        elif t == "COMMAND_ACK" and msg.command == mavlink.MAV_CMD_DO_SET_MODE:
            state["ack"] = msg.result
        elif t == "HEARTBEAT" and src == (1, 1) and msg.custom_mode == HOLD:
            state["hold_seen"] = True

    await _serve_gcs(port, until, act, on_message)


async def _fly_with_gcs(*, seed: int, hover_s: float, timeout_s: float,
                        gcs: Callable[[int, asyncio.Event], Awaitable[None]],
                        watch: Callable[[list, asyncio.Event], Awaitable[None]], **manager: Any) -> tuple:
    """A real-time SITL, ``fly`` hovering at 1.5 m with ``--forward`` to a GCS port served by ``gcs``,
    and ``watch`` looking at the flight core; everything stopped at the end. (result, cores, runtime)."""
    from sitl.simulator import SitlOptions, build_sitl
    from uamctl.flight.runner import fly

    api, gcs_port = free_udp_port(), free_udp_port()
    runtime = build_sitl(SitlOptions(api_port=api, api_local_port=0, gcs_port=free_udp_port(), gcs_local_port=0,
                                     seed=seed))
    sim = runtime.sim
    sim_task = asyncio.create_task(sim.run_realtime(1.0))
    cfg = FlightConfig()
    cfg = replace(cfg, link=replace(cfg.link, connect=f"udpin://127.0.0.1:{api}"),
                  control=replace(cfg.control, takeoff_altitude_m=1.5, takeoff_duration_s=3.0),
                  manager=replace(cfg.manager, **manager))
    stop = asyncio.Event()
    cores: list = []
    gcs_task = asyncio.create_task(gcs(gcs_port, stop))
    watch_task = asyncio.create_task(watch(cores, stop))
    try:
        result = await asyncio.wait_for(
            fly(cfg, missions.hover(1.5, hover_s), make_controller(cfg), handle_signals=False, on_core=cores.append,
                forward=(f"udpout://127.0.0.1:{gcs_port}",)), timeout_s)
    finally:
        stop.set()
        await gcs_task
        await watch_task
        sim.stop()
        await sim_task
        runtime.close()
        if cores:
            print([(round(h.time_s, 1), h.target.value, h.detail) for h in cores[0].manager.history])
    return result, cores, runtime


async def test_ground_station_through_the_companion_in_flight() -> None:
    pytest.importorskip("mujoco")
    from uamctl.flight.manager import State

    state: dict = {"types": Counter(), "stamped": Counter(), "named": {}, "param": None, "ack": None,
                   "hold_seen": False, "asked_param": False, "asked_mode": False, "in_mission": False}

    async def watch(cores: list, stop: asyncio.Event) -> None:
        while not stop.is_set():
            if cores:
                core = cores[0]
                state["in_mission"] = core.manager.state is State.MISSION
                if core.manager.state is State.PILOT:
                    core.request_stop()       # the GCS took the vehicle: the operator ends uamctl
            await asyncio.sleep(0.02)

    result, cores, runtime = await _fly_with_gcs(
        seed=3, hover_s=20.0, timeout_s=120.0, gcs=lambda port, stop: _gcs(port, state, stop), watch=watch)
    types = state["types"]
    assert types[(1, 1, "HEARTBEAT")] >= 5 and types[(1, 191, "HEARTBEAT")] >= 5
    for name in ("pe_x", "ps_z", "pu_z", "ae_r", "as_p", "au_y", "dt_ms", "cmp_ms"):
        assert state["named"].get(name, 0) >= 20, (name, state["named"])       # 10 Hz law telemetry
    assert types[(1, 191, "DEBUG_FLOAT_ARRAY")] >= 20
    assert state["param"] == pytest.approx(runtime.params.get("MPC_THR_HOVER"), rel=1e-6)
    assert state["ack"] == mavlink.MAV_RESULT_ACCEPTED and state["hold_seen"]   # Hold, commanded through the Pi
    assert types[(1, 191, "SET_ATTITUDE_TARGET")] == 0         # setpoints stay on the vehicle link
    assert max(state["stamped"].values()) == 1                  # no frame duplicated or looped
    # the companion saw the GCS's mode change as a takeover and stopped commanding at once
    assert any(h.target is State.PILOT for h in cores[0].manager.history)
    assert not result.success


OFFBOARD = 6 << 16   # px4_custom_mode.h: main mode OFFBOARD (6)


async def _resuming_gcs(port: int, state: dict, until: asyncio.Event) -> None:
    """QGroundControl's part: Hold in the mission (uamctl steps out), then Offboard (resume)."""
    next_offboard = 0.0

    def act(now: float, send: Callable[[Any], None]) -> None:
        nonlocal next_offboard
        if state["core_state"] == "mission" and not state["asked_hold"]:
            send(mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 4, 3, 0, 0, 0, 0))
            state["asked_hold"] = True
        # QGC's mode menu: Offboard, again each second until PX4 shows it (the first is denied)
        if (state["asked_hold"] and state["core_state"] in ("pilot", "reenter_stream", "reenter")
                and not state["offboard_again"] and now >= next_offboard):
            send(mavlink.MAVLink_command_long_message(1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, 1, 6, 0, 0, 0, 0, 0))
            state["offboard_requests"] += 1
            next_offboard = now + 1.0

    def on_message(msg: Any) -> None:
        if msg.get_type() == "HEARTBEAT" and (msg.get_srcSystem(), msg.get_srcComponent()) == (1, 1):
            if msg.custom_mode == HOLD:
                state["hold_seen"] = True
            elif msg.custom_mode == OFFBOARD and state["offboard_requests"]:
                state["offboard_again"] = True

    await _serve_gcs(port, until, act, on_message)


async def test_ground_station_selects_offboard_to_resume_after_taking_the_vehicle() -> None:
    """Issue 9: after PX4 left OFFBOARD (here the GCS's Hold; PX4's own failsafe ends the same way,
    in PILOT) the operator resumes from QGroundControl by choosing Offboard: uamctl streams again,
    PX4 returns to OFFBOARD, uamctl holds there and lands."""
    pytest.importorskip("mujoco")
    from uamctl.flight.manager import State

    state: dict = {"core_state": "", "asked_hold": False, "hold_seen": False, "offboard_requests": 0,
                   "offboard_again": False}

    async def watch(cores: list, stop: asyncio.Event) -> None:
        while not stop.is_set():
            if cores:
                state["core_state"] = cores[0].manager.state.value
            await asyncio.sleep(0.02)

    result, cores, runtime = await _fly_with_gcs(
        seed=4, hover_s=30.0, timeout_s=150.0, gcs=lambda port, stop: _resuming_gcs(port, state, stop),
        watch=watch, reentry_hover_s=2.0)
    sim = runtime.sim
    targets = [h.target for h in cores[0].manager.history]
    assert State.PILOT in targets and State.RESUMED in targets, targets
    assert targets.index(State.RESUMED) > targets.index(State.PILOT)
    assert state["hold_seen"] and state["offboard_again"] and state["offboard_requests"] >= 1
    assert any("ground station" in e for e in cores[0].events_seen)
    assert result.final_state == "done" and not sim.stack.status().armed and sim.truth.on_ground
