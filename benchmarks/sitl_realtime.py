"""Real-time factor of a 60 s headless lockstep hover with the arm moving, plus baselines.

The whole SITL (MuJoCo plant + sensors + PX4 emulation at its 4 ms update + servo firmware
driving the arm) flies an offboard position hold at 2 m while the three arm joints follow slow
sinusoids through their Goal Position. Setpoints are fed in-process at 20 Hz as a MAVSDK client
would send them. Cases (JSON lines ``{"case", "metric", "value", "unit"}``), each in wall time and
in this process's CPU time (``_cpu``; the steadier figure on a shared host), best of ``REPEATS``:

- ``bare_mj_step``: ``mujoco.mj_step(model, data, nstep=60000)`` of the same model (motors at
  hover, no Python between steps), measured in this run — the physics engine's own ceiling and
  a baseline of every ratio (it starts on the ground: contacts until the thrust lifts it);
- ``bare_mj_step_airborne``: the same in hover at 2 m with the rotors spun up (the state the
  SITL's hover is in), the other baseline;
- ``plant_only``: ``Plant.advance`` batched at the PX4 update interval, inputs held;
- ``sitl_headless``: the SITL without MAVLink links; ``physics_in_sitl`` is the CPU time its
  ``Plant.advance`` calls took inside that flight (the same native steps, but between Python
  work: the floor of the SITL at this update rate);
- ``sitl_with_mavlink``: the same plus the API link's MAVLink server encoding the Onboard stream
  set (bytes discarded, no socket).

Per SITL case: ``real_time_factor`` (60 s over the flight's time), ``slowdown_vs_bare_mj_step``
(flight time over bare_mj_step's for the same 60 s) and ``goal_fraction`` (real-time factor over
issue 2's goal of 50×).
"""

from __future__ import annotations

import json
import math
import sys
import time

import mujoco
import numpy as np
from _common import emit

from sitl.mavlink_server import Px4MavlinkServer, ServerConfig
from sitl.physics.plant import Plant, hover_command
from sitl.px4.interface import OffboardControlMode, TrajectorySetpoint, VehicleCommand
from sitl.simulator import SitlOptions, build_sitl
from uamctl.dynamixel import control_table as ct
from uamctl.model.vehicle import load_vehicle

SIM_S = 60.0
HOVER_Z_M = -2.0
GOAL_X = 50.0
REPEATS = 3  # best of: the host is shared, the minimum is the least disturbed run


def goal_ticks(rad: float) -> bytes:
    return int(round(ct.POSITION_CENTER_TICK + rad / ct.POSITION_RAD_PER_TICK)).to_bytes(4, "little", signed=True)


def fly_hover(duration_s: float, with_mavlink: bool, seed: int = 0, physics_dt_s: float = 0.001,
              time_physics: bool = False, record: list[np.ndarray] | None = None) -> tuple[float, dict]:
    """Run the hover; returns (wall seconds of the flight, final-state summary with ``cpu_s``, the
    thread CPU time of the flight, and with ``time_physics`` ``physics_cpu_s``, that of its
    ``Plant.advance`` calls: two clock reads per call, so not in the headline runs). ``record``:
    a list that gets the truth (time, position, velocity, attitude, rates, joints, rotors) and
    the servos' voltages after every 50 ms of the flight (the equality tests compare flights)."""
    rt = build_sitl(SitlOptions(udp=False, seed=seed, physics_dt_s=physics_dt_s))
    sim = rt.sim
    stack = sim.stack
    if with_mavlink:
        server = Px4MavlinkServer(stack, rt.params, sim.telemetry, ServerConfig(datarate_b_s=4e6))
        sim.add_endpoint(server, None)
    physics_ns = [0]
    advance = sim.plant.advance

    def timed_advance(n_steps: int = 1) -> None:
        t = time.thread_time_ns()
        advance(n_steps)
        physics_ns[0] += time.thread_time_ns() - t
    if time_physics:
        sim.plant.advance = timed_advance  # type: ignore[method-assign]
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
    physics_ns[0] = 0
    t0 = time.perf_counter()
    c0 = time.thread_time()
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
        if record is not None:
            tr = sim.truth
            record.append(np.concatenate(([tr.time_s], tr.position_ned_m, tr.velocity_ned_m_s, tr.q_wxyz,
                                          tr.angular_velocity_frd_rad_s, tr.joint_position_rad, tr.joint_velocity_rad_s,
                                          tr.rotor_thrust_n, [d.voltage_v for d in devices],
                                          [d.temperature_c for d in devices])))
        if with_mavlink:
            sim.endpoints[0].server.data_to_send()
    wall = time.perf_counter() - t0
    cpu = time.thread_time() - c0
    truth = sim.truth
    est = sim.telemetry.estimate
    # z in the estimator's frame (origin where the vehicle booted), the frame of the setpoint.
    summary = {"mode_ack": int(r1.result), "arm_ack": int(r2.result), "nav_state": int(stack.status().nav_state),
               "armed": stack.status().armed, "z_m": float(est.position_ned_m[2]),
               "joint_rad": [round(float(q), 3) for q in truth.joint_position_rad], "cpu_s": cpu,
               "physics_cpu_s": physics_ns[0] * 1e-9 if time_physics else math.nan}
    rt.close()
    return wall, summary


def bare_mj_step(n_steps: int) -> tuple[float, float]:
    """(wall s, CPU s) of ``n_steps`` native steps of the same model, motors at hover."""
    vehicle = load_vehicle(None)
    plant = Plant(vehicle, timestep_s=0.001)
    plant.set_motor_commands(np.full(4, hover_command(vehicle)), armed=True)
    m, d = plant.model, plant.data
    t0, c0 = time.perf_counter(), time.thread_time()
    mujoco.mj_step(m, d, nstep=n_steps)
    return time.perf_counter() - t0, time.thread_time() - c0


def bare_mj_step_airborne(n_steps: int, chunk: int = 100) -> tuple[float, float]:
    """(wall s, CPU s) of ``n_steps`` native steps in hover at 2 m, rotors spun up, no contact:
    the physics state the SITL's hover is in. Open loop the vehicle would drift to the ground in
    60 s, so every ``chunk`` steps the state is put back (``mj_copyData``, ~1 % of the chunk)."""
    vehicle = load_vehicle(None)
    plant = Plant(vehicle, timestep_s=0.001)
    plant.reset(position_ned_m=(0.0, 0.0, HOVER_Z_M))
    plant.set_motor_commands(np.full(4, hover_command(vehicle)), armed=True)
    m, d = plant.model, plant.data
    d.act[0:4] = d.ctrl[0:4]
    mujoco.mj_forward(m, d)
    start = mujoco.MjData(m)
    mujoco.mj_copyData(start, m, d)
    t0, c0 = time.perf_counter(), time.thread_time()
    for _ in range(n_steps // chunk):
        mujoco.mj_copyData(d, m, start)
        mujoco.mj_step(m, d, nstep=chunk)
    return time.perf_counter() - t0, time.thread_time() - c0


def plant_only(n_steps: int, batch: int = 4) -> tuple[float, float]:
    vehicle = load_vehicle(None)
    plant = Plant(vehicle, timestep_s=0.001)
    plant.set_motor_commands(np.full(4, hover_command(vehicle)), armed=True)
    t0, c0 = time.perf_counter(), time.thread_time()
    for _ in range(n_steps // batch):
        plant.advance(batch)
    return time.perf_counter() - t0, time.thread_time() - c0


def emit_pair(case: str, metric: str, wall_value: float, cpu_value: float, unit: str) -> None:
    emit(case, metric, wall_value, unit, digits=4)
    emit(case, metric + "_cpu", cpu_value, unit, digits=4)


def main(argv: list[str] | None = None) -> int:
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="10 s flights, best of 1 (a smoke run)")
    ap.add_argument("--repeats", type=int, default=REPEATS, help="best of this many runs per case")
    args = ap.parse_args(argv)
    sim_s, repeats = (10.0, 1) if args.quick else (SIM_S, max(1, args.repeats))
    n = int(sim_s / 0.001)
    base = [bare_mj_step(n) for _ in range(repeats)]
    base_wall, base_cpu = min(b[0] for b in base), min(b[1] for b in base)
    emit_pair("bare_mj_step", "real_time_factor", sim_s / base_wall, sim_s / base_cpu, "x")
    emit_pair("bare_mj_step", "time_per_step", base_wall / n * 1e6, base_cpu / n * 1e6, "us")
    air = [bare_mj_step_airborne(n) for _ in range(repeats)]
    air_wall, air_cpu = min(b[0] for b in air), min(b[1] for b in air)
    emit_pair("bare_mj_step_airborne", "real_time_factor", sim_s / air_wall, sim_s / air_cpu, "x")
    emit_pair("bare_mj_step_airborne", "time_per_step", air_wall / n * 1e6, air_cpu / n * 1e6, "us")
    plant = [plant_only(n) for _ in range(repeats)]
    p_wall, p_cpu = min(p[0] for p in plant), min(p[1] for p in plant)
    emit_pair("plant_only", "real_time_factor", sim_s / p_wall, sim_s / p_cpu, "x")
    emit_pair("plant_only", "slowdown_vs_bare_mj_step", p_wall / base_wall, p_cpu / base_cpu, "x")
    for case, mav in (("sitl_headless", False), ("sitl_with_mavlink", True)):
        runs = [fly_hover(sim_s, mav) for _ in range(repeats)]
        wall = min(r[0] for r in runs)
        best = min((r[1] for r in runs), key=lambda s: s["cpu_s"])
        cpu = best["cpu_s"]
        emit_pair(case, "real_time_factor", sim_s / wall, sim_s / cpu, "x")
        emit_pair(case, "time_per_step", wall / n * 1e6, cpu / n * 1e6, "us")
        emit_pair(case, "slowdown_vs_bare_mj_step", wall / base_wall, cpu / base_cpu, "x")
        emit_pair(case, "slowdown_vs_bare_mj_step_airborne", wall / air_wall, cpu / air_cpu, "x")
        emit_pair(case, "goal_fraction", sim_s / wall / GOAL_X, sim_s / cpu / GOAL_X, "")
        if not mav:
            timed = [fly_hover(sim_s, False, time_physics=True)[1] for _ in range(repeats)]
            sel = min(timed, key=lambda s: s["cpu_s"])
            phys, timed_cpu = sel["physics_cpu_s"], sel["cpu_s"]
            emit("physics_in_sitl", "time_per_step_cpu", phys / n * 1e6, "us", digits=4)
            emit("physics_in_sitl", "share_of_sitl_cpu", phys / timed_cpu, "", digits=4)
            emit("physics_in_sitl", "slowdown_vs_bare_mj_step_cpu", phys / base_cpu, "x", digits=4)
            emit("physics_in_sitl", "slowdown_vs_bare_mj_step_airborne_cpu", phys / air_cpu, "x", digits=4)
            # with every Python part free, the SITL could run no faster than its physics
            emit("physics_in_sitl", "real_time_factor_cpu", sim_s / phys, "x", digits=4)
        emit(case, "hover_z_error", abs(best["z_m"] - HOVER_Z_M), "m", digits=4)
        print(json.dumps({"case": case, "metric": "final_state", "value": best, "unit": ""}), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
