"""Real-time factor of a 60 s headless lockstep hover with the arm moving, plus baselines.

The whole SITL (MuJoCo plant + sensors + PX4 emulation at its 4 ms update + servo firmware
driving the arm) flies an offboard position hold at 2 m while the three arm joints follow slow
sinusoids through their Goal Position. Setpoints are fed in-process at 20 Hz as a MAVSDK client
would send them. Cases (JSON lines ``{"case", "metric", "value", "unit"}``):

- ``bare_mj_step``: ``mujoco.mj_step(model, data, nstep=60000)`` of the same model (motors at
  hover, no Python between steps) — the physics engine's own ceiling;
- ``plant_only``: ``Plant.advance`` batched at the PX4 update interval, inputs held;
- ``sitl_headless``: the SITL without MAVLink links;
- ``sitl_with_mavlink``: the same plus the API link's MAVLink server encoding the Onboard stream
  set (bytes discarded, no socket).
Slowdowns are wall time over ``bare_mj_step``'s for the same 60 s. Run on a shared 2-core machine: numbers vary with load.
"""

from __future__ import annotations

import json
import math
import sys
import time

import mujoco
import numpy as np

from sitl.mavlink_server import Px4MavlinkServer, ServerConfig
from sitl.physics.plant import Plant, hover_command
from sitl.px4.interface import OffboardControlMode, TrajectorySetpoint, VehicleCommand
from sitl.simulator import SitlOptions, build_sitl
from uamctl.dynamixel import control_table as ct
from uamctl.model.vehicle import load_vehicle

SIM_S = 60.0
HOVER_Z_M = -2.0


def emit(case: str, metric: str, value: float, unit: str) -> None:
    print(json.dumps({"case": case, "metric": metric, "value": round(value, 4), "unit": unit}), flush=True)


def goal_ticks(rad: float) -> bytes:
    return int(round(ct.POSITION_CENTER_TICK + rad / ct.POSITION_RAD_PER_TICK)).to_bytes(4, "little", signed=True)


def fly_hover(duration_s: float, with_mavlink: bool, seed: int = 0, physics_dt_s: float = 0.001) -> tuple[float, dict]:
    """Run the hover; returns (wall seconds of the flight, final-state summary)."""
    rt = build_sitl(SitlOptions(udp=False, seed=seed, physics_dt_s=physics_dt_s))
    sim = rt.sim
    stack = sim.stack
    if with_mavlink:
        server = Px4MavlinkServer(stack, rt.params, sim.telemetry, ServerConfig(datarate_b_s=4e6))
        sim.add_endpoint(server, None)
    bus = sim.servo_bus
    devices = [bus.devices[i] for i in bus.ids]
    for d in devices:
        d.write(64, b"\x01", 0.0)             # Torque Enable
    vehicle = sim.plant.vehicle
    home = [lk.home_rad for lk in vehicle.arm.links]
    nan3 = np.full(3, math.nan)

    def setpoint(now: float) -> None:
        sp = TrajectorySetpoint(now, np.array([0.0, 0.0, HOVER_Z_M]), nan3, nan3, 0.0, math.nan)
        stack.on_offboard_setpoint(OffboardControlMode(now, position=True), sp, now)

    sim.run_for(4.0)                           # estimator valid (3 s), home set
    for _ in range(10):                        # stream before switching, as MAVSDK does
        setpoint(sim.time_s)
        sim.run_for(0.05)
    r1 = stack.handle_command(VehicleCommand(176, 1, 6, 0), sim.time_s)
    r2 = stack.handle_command(VehicleCommand(400, 1, 0), sim.time_s)
    t0 = time.perf_counter()
    c0 = time.process_time()
    t_end = sim.time_s + duration_s
    k = 0
    while sim.time_s < t_end - 1e-9:
        now = sim.time_s
        setpoint(now)
        if k % 10 == 0:                        # new arm goals at 2 Hz
            for j, d in enumerate(devices[:3]):
                d.write(116, goal_ticks(home[j] + 0.4 * math.sin(0.5 * now + j)), now)
        k += 1
        sim.step_until(now + 0.05)
        if with_mavlink:
            sim.endpoints[0].server.data_to_send()
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    truth = sim.truth
    est = sim.telemetry.estimate
    # z in the estimator's frame (origin where the vehicle booted), the frame of the setpoint.
    summary = {"mode_ack": int(r1.result), "arm_ack": int(r2.result), "nav_state": int(stack.status().nav_state),
               "armed": stack.status().armed, "z_m": float(est.position_ned_m[2]),
               "joint_rad": [round(float(q), 3) for q in truth.joint_position_rad], "cpu_s": cpu}
    rt.close()
    return wall, summary


def bare_mj_step(n_steps: int, cpu: bool = False) -> float:
    vehicle = load_vehicle(None)
    plant = Plant(vehicle, timestep_s=0.001)
    plant.set_motor_commands(np.full(4, hover_command(vehicle)), armed=True)
    m, d = plant.model, plant.data
    clock = time.process_time if cpu else time.perf_counter
    t0 = clock()
    mujoco.mj_step(m, d, nstep=n_steps)
    return clock() - t0


def plant_only(n_steps: int, batch: int = 4) -> float:
    vehicle = load_vehicle(None)
    plant = Plant(vehicle, timestep_s=0.001)
    plant.set_motor_commands(np.full(4, hover_command(vehicle)), armed=True)
    t0 = time.perf_counter()
    for _ in range(n_steps // batch):
        plant.advance(batch)
    return time.perf_counter() - t0


def main() -> int:
    n = int(SIM_S / 0.001)
    base = bare_mj_step(n)
    emit("bare_mj_step", "real_time_factor", SIM_S / base, "x")
    emit("bare_mj_step", "real_time_factor_cpu", SIM_S / bare_mj_step(n, cpu=True), "x")
    plant = plant_only(n)
    emit("plant_only", "real_time_factor", SIM_S / plant, "x")
    emit("plant_only", "slowdown_vs_bare_mj_step", plant / base, "x")
    for case, mav in (("sitl_headless", False), ("sitl_with_mavlink", True)):
        wall, summary = fly_hover(SIM_S, mav)
        emit(case, "real_time_factor", SIM_S / wall, "x")
        # CPU time of this process: what the numbers are on an unloaded core (the host is shared).
        emit(case, "real_time_factor_cpu", SIM_S / summary["cpu_s"], "x")
        emit(case, "slowdown_vs_bare_mj_step", wall / base, "x")
        emit(case, "hover_z_error", abs(summary["z_m"] - HOVER_Z_M), "m")
        print(json.dumps({"case": case, "metric": "final_state", "value": summary, "unit": ""}), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
