"""The SITL: plant + sensors + PX4 emulation + MAVLink servers + servo bus, in lockstep or real time.

Time is SITL time (``time_s``), counted in whole physics steps so that it never drifts. The inner
loop batches native physics steps (``Plant.advance(n)``) between events; events are

- the PX4 update (sensors -> ``FlightStack.update`` -> motor commands, servo firmware -> servo
  voltages) every ``control_period_s`` (PX4 SITL's 4 ms IMU/rate-loop interval by default);
- MAVLink I/O: incoming packets, stream/heartbeat deadlines of each server, the links' own
  delivery deadlines, and at least every ``io_period_s`` so that a client's packet waits at most
  that long (in SITL time) before the server sees it;
- scheduled control actions (faults at a time).

Lockstep: nothing happens unless a driver calls :meth:`Simulator.step_until` / :meth:`run_for`;
with the same seed and the same inputs the run is bit-for-bit the same. Real time:
:meth:`Simulator.run_realtime` paces the same loop to the wall clock times ``speed_factor``.
"""

from __future__ import annotations

import asyncio
import heapq
import itertools
import math
import os
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Protocol

import numpy as np

from sitl.links.base import Link
from sitl.mavlink_server import Px4MavlinkServer, VehicleTelemetry
from sitl.px4.interface import FlightStack, ManualControl, Severity
from sitl.types import BatteryState, EstimatorOutput, ImuSample, TruthState, Vec
from uamctl.config.schema import param

if TYPE_CHECKING:
    from sitl.control_channel import SimControl
    from sitl.px4.logger import Px4Logger
    from sitl.px4.params import ParamStore
    from sitl.servo.pty_host import PtyServoHost
    from uamctl.model.vehicle import Vehicle

_NEVER = 1 << 62


class PlantLike(Protocol):
    """``sitl.physics.plant.Plant`` as the simulator and the control channel use it."""

    timestep_s: float

    def set_motor_commands(self, u: Vec, armed: bool = True) -> None: ...

    def set_servo_voltages(self, v: Vec) -> None: ...

    def advance(self, n_steps: int = 1) -> None: ...

    def truth(self) -> TruthState: ...

    def servo_positions_rad(self) -> Vec: ...

    def servo_velocities_rad_s(self) -> Vec: ...

    def set_wind(self, wind_ned_m_s: Vec | list[float], gust_sigma_m_s: float | None = None,
                 gust_time_constant_s: float | None = None) -> None: ...

    def fail_motor(self, i: int, thrust_scale: float = 0.0) -> None: ...

    def set_joint_load(self, servo_index: int, torque_nm: float) -> None: ...

    def set_point_mass(self, slot: int, mass_kg: float, position_frd_m: Vec | list[float]) -> None: ...

    def attach_payload(self) -> None: ...

    def release_payload(self) -> None: ...

    def payload_strikes_vehicle(self) -> bool: ...


class SensorsLike(Protocol):
    """IMU, delayed estimator and battery from the truth (``sitl.sensors``)."""

    def sample(
        self, truth: TruthState, motor: Vec, armed: bool, now_s: float
    ) -> tuple[ImuSample, EstimatorOutput | None, BatteryState]: ...


class ServoBusLike(Protocol):
    def voltages(self, joint_pos_rad: Vec, joint_vel_rad_s: Vec, now_s: float) -> Vec: ...


@dataclass(frozen=True, slots=True, kw_only=True)
class SimTiming:
    physics_dt_s: float = param(0.001, unit="s", choices=(0.001, 0.0005), doc="physics step (1 kHz default, 0.5 ms the paper's)")
    control_period_s: float = param(0.004, unit="s", lo=0.0005, hi=0.02, doc="PX4 update interval (PX4 SITL lockstep: 4 ms)")
    servo_period_s: float = param(0.004, unit="s", lo=0.0005, hi=0.02, doc="servo firmware -> voltage update interval")
    io_period_s: float = param(0.004, unit="s", lo=0.0005, hi=0.05, doc="MAVLink I/O tick: longest wait of a packet or stream deadline before it is served")
    rc_period_s: float = param(0.02, unit="s", lo=0.005, hi=0.1, doc="RC input refresh while simulated RC is on (50 Hz)")


@dataclass(slots=True)
class Endpoint:
    """A MAVLink server with the link that carries its bytes."""

    server: Px4MavlinkServer
    link: Link | None    # None: a lockstep driver moves bytes itself (``server.receive_data``)


@dataclass(slots=True)
class SimStats:
    physics_steps: int = 0
    control_updates: int = 0
    io_services: int = 0
    advance_calls: int = 0
    realtime_lag_max_s: float = 0.0
    action_errors: list[str] = field(default_factory=list)


class Simulator:
    def __init__(
        self,
        plant: PlantLike,
        stack: FlightStack,
        sensors: SensorsLike,
        *,
        telemetry: VehicleTelemetry | None = None,
        servo_bus: ServoBusLike | None = None,
        timing: SimTiming | None = None,
    ) -> None:
        self.plant = plant
        self.stack = stack
        self.sensors = sensors
        self.telemetry = telemetry or VehicleTelemetry()
        self.servo_bus = servo_bus
        self.timing = timing or SimTiming(physics_dt_s=plant.timestep_s)
        dt = self.timing.physics_dt_s
        if abs(plant.timestep_s - dt) > 1e-12:
            raise ValueError(f"plant timestep {plant.timestep_s} s differs from SimTiming.physics_dt_s {dt} s")
        self.dt_s = dt
        self._steps = 0
        self._control_every = max(1, round(self.timing.control_period_s / dt))
        self._servo_every = max(1, round(self.timing.servo_period_s / dt))
        self._io_every = max(1, round(self.timing.io_period_s / dt))
        self._rc_every = max(1, round(self.timing.rc_period_s / dt))
        self._next_control = 0
        self._next_servo = 0
        self._next_io = 0
        self._next_rc = 0
        self.endpoints: list[Endpoint] = []
        self.stats = SimStats()
        self._actions: list[tuple[int, int, Callable[[], None]]] = []
        self._action_seq = itertools.count()
        self.rc: ManualControl | None = None
        self._motor = np.zeros(4)
        self._armed = False
        self.truth: TruthState | None = None
        self.statustext_log: deque[tuple[float, int, str]] = deque(maxlen=256)
        self.logger: Px4Logger | None = None   # PX4's logger module (SDLOG_MODE), if one is set up
        self._stop = False

    # ------------------------------------------------------------------ composition
    @property
    def time_s(self) -> float:
        return self._steps * self.dt_s

    def add_endpoint(self, server: Px4MavlinkServer, link: Link | None) -> Endpoint:
        ep = Endpoint(server, link)
        self.endpoints.append(ep)
        self._next_io = min(self._next_io, self._steps)
        return ep

    def broadcast_statustext(self, severity: Severity | int, text: str) -> None:
        """PX4 sends every mavlink_log message on every link (also kept in ``statustext_log``)."""
        self.statustext_log.append((self.time_s, int(severity), text))
        if self.logger is not None:
            self.logger.on_statustext(self.time_s, int(severity), text)
        for ep in self.endpoints:
            ep.server.queue_statustext(severity, text)

    def at(self, t_s: float, action: Callable[[], None]) -> None:
        """Run ``action`` when SITL time reaches ``t_s`` (a fault schedule)."""
        step = max(self._steps, math.ceil(t_s / self.dt_s - 1e-9))
        heapq.heappush(self._actions, (step, next(self._action_seq), action))

    def set_rc(self, manual: ManualControl | None) -> None:
        """Hold simulated RC sticks (refreshed at ``rc_period_s``); ``None`` = RC off (lost)."""
        self.rc = manual

    # ------------------------------------------------------------------ lockstep
    def run_for(self, duration_s: float) -> None:
        self.step_until(self.time_s + duration_s)

    def step_until(self, t_s: float) -> None:
        """Advance to the first physics step at or after ``t_s``."""
        end = math.ceil(t_s / self.dt_s - 1e-9)
        plant = self.plant
        while self._steps < end:
            nxt = min(self._next_control, self._next_servo, self._next_io, end)
            if self.rc is not None:
                nxt = min(nxt, self._next_rc)
            if self._actions:
                nxt = min(nxt, self._actions[0][0])
            n = nxt - self._steps
            if n > 0:
                plant.advance(n)
                self._steps = nxt
                self.stats.physics_steps += n
                self.stats.advance_calls += 1
            s = self._steps
            while self._actions and self._actions[0][0] <= s:
                _, _, action = heapq.heappop(self._actions)
                try:
                    action()
                except (ValueError, KeyError, TypeError) as exc:
                    self.stats.action_errors.append(f"t={self.time_s:.3f}: {exc}")
            if self.rc is not None and s >= self._next_rc:
                rc = self.rc
                sticks = ManualControl(self.time_s, rc.roll, rc.pitch, rc.yaw, rc.throttle)
                self.stack.on_manual_control(sticks, self.time_s)
                for ep in self.endpoints:   # input_rc, which the RC_CHANNELS stream sends
                    ep.server.on_rc_input(sticks, self.time_s)
                self._next_rc = s + self._rc_every
            if s >= self._next_control:
                self._control_update()
                self._next_control = s + self._control_every
            if s >= self._next_servo:
                if self.servo_bus is not None:
                    self._servo_update()
                self._next_servo = s + self._servo_every
            if s >= self._next_io:
                self._next_io = self._service_io()

    def _servo_update(self) -> None:
        """The servo firmware on the joint state, its terminal volts to the plant; on plain lists
        when both sides offer them (``Plant.servo_state_lists``, ``ServoBus.voltages_list``: the
        same floats without three arrays built and taken apart)."""
        plant, bus = self.plant, self.servo_bus
        assert bus is not None
        state = getattr(plant, "servo_state_lists", None)
        as_list = getattr(bus, "voltages_list", None)
        if state is not None and as_list is not None:
            q, qd = state()
            plant.set_servo_voltages(as_list(q, qd, self.time_s))
        else:
            plant.set_servo_voltages(bus.voltages(plant.servo_positions_rad(), plant.servo_velocities_rad_s(), self.time_s))

    def _control_update(self) -> None:
        now = self.time_s
        truth = self.plant.truth()
        self.truth = truth
        imu, est, batt = self.sensors.sample(truth, self._motor, self._armed, now)
        tel = self.telemetry
        tel.imu = imu
        if est is not None:
            tel.estimate = est
        tel.battery = batt
        out = self.stack.update(now, imu, est, batt)
        motor = out.motor
        isf = math.isfinite
        if not all(isf(x) for x in (motor.tolist() if isinstance(motor, np.ndarray) else motor)):
            # The stack must never command NaN; if it does, cut the motors rather than crash.
            motor = np.zeros(4)
            self.broadcast_statustext(Severity.EMERGENCY, "SITL: non-finite motor command, motors stopped")
        self._motor = motor
        self._armed = out.armed
        self.plant.set_motor_commands(motor, out.armed)
        if self.logger is not None:
            self.logger.update(now, imu, est, batt, out, self.stack, self.rc)
        for sev, text in self.stack.drain_messages():
            self.broadcast_statustext(sev, text)
        self.stats.control_updates += 1

    def _service_io(self) -> int:
        """Move bytes between links and servers; returns the step of the next I/O tick.

        I/O runs on a fixed tick (``io_period_s``, by default the PX4 update interval, so the
        physics batches are not split): packets, stream deadlines and link delivery times are
        served at the first tick at or after they fall due, as PX4's MAVLink thread serves them
        on its own loop. Stream rates stay exact on average (deadlines advance by the interval).
        """
        now = self.time_s
        for ep in self.endpoints:
            server, link = ep.server, ep.link
            if link is not None:
                for data in link.receive(now):
                    server.receive_data(data, now)
            if server.next_deadline() <= now:
                server.handle_timer(now)
            if link is not None:
                out = server.datagrams_to_send()
                if out:
                    link.send(out, now)
                else:
                    link.service(now)
        self.stats.io_services += 1
        return self._steps + self._io_every if self.endpoints else _NEVER

    # ------------------------------------------------------------------ real time
    def stop(self) -> None:
        self._stop = True

    async def run_realtime(
        self,
        speed_factor: float = 1.0,
        duration_s: float | None = None,
        on_tick: Callable[[Simulator], None] | None = None,
        max_sleep_s: float = 0.002,
    ) -> None:
        """Pace the lockstep loop to the wall clock: SITL time = start + speed x elapsed wall time.

        If the host cannot keep up, SITL time falls behind and then catches up (physics is never
        skipped); the largest delay of the loop behind its plan is ``stats.realtime_lag_max_s``.
        """
        if not (math.isfinite(speed_factor) and speed_factor > 0):
            raise ValueError(f"speed_factor must be > 0, got {speed_factor!r}")
        self._stop = False
        t0_wall = time.monotonic()
        t0_sim = self.time_s
        end = None if duration_s is None else t0_sim + duration_s

        def wall_clock_s() -> float:
            return t0_sim + (time.monotonic() - t0_wall) * speed_factor

        links = [ep.link for ep in self.endpoints if ep.link is not None]
        for link in links:   # what a link reads arrived at the wall clock's time (Link.receive)
            link.wall_clock_s = wall_clock_s
        try:
            await self._paced(speed_factor, end, on_tick, max_sleep_s, t0_wall, t0_sim)
        finally:
            for link in links:
                link.wall_clock_s = None

    async def _paced(self, speed_factor: float, end: float | None, on_tick: Callable[[Simulator], None] | None,
                     max_sleep_s: float, t0_wall: float, t0_sim: float) -> None:
        planned_s: float | None = None
        while not self._stop:
            target = t0_sim + (time.monotonic() - t0_wall) * speed_factor
            if planned_s is not None and target - planned_s > self.stats.realtime_lag_max_s:
                # How much later (in SITL time) than planned the loop got to run: scheduler
                # stalls and steps that took longer than the time they simulate.
                self.stats.realtime_lag_max_s = target - planned_s
            if end is not None:
                target = min(target, end)
            self.step_until(target)
            if on_tick is not None:
                on_tick(self)
            if end is not None and self.time_s >= end:
                return
            planned_s = min(self._next_io, self._next_control, self._next_servo) * self.dt_s
            now_sim = t0_sim + (time.monotonic() - t0_wall) * speed_factor
            wait_s = min(max((planned_s - now_sim) / speed_factor, 0.0), max_sleep_s)
            planned_s = max(min(planned_s, now_sim + wait_s * speed_factor), self.time_s)
            await asyncio.sleep(wait_s)

    def close(self) -> None:
        if self.logger is not None:
            self.logger.close(self.time_s)
        for ep in self.endpoints:
            ep.server.logs.close()
            if ep.link is not None:
                ep.link.close()


# ====================================================================== assembly
@dataclass(frozen=True, slots=True, kw_only=True)
class SitlOptions:
    """How ``uamctl sitl`` (and tests) assemble the SITL. Defaults are PX4 SITL's."""

    vehicle_path: str | None = param(None, doc="vehicle TOML (None = the built-in default vehicle)")
    params_path: str | None = param(None, doc="QGC .params file applied over PX4's defaults at boot")
    api_port: int = param(14540, lo=1, hi=65535, doc="remote UDP port of the API/offboard link (MAVSDK udpin://0.0.0.0:14540)")
    api_local_port: int = param(14580, lo=0, hi=65535, doc="local UDP port of the API link (0 = any free port)")
    gcs_port: int = param(14550, lo=1, hi=65535, doc="remote UDP port of the GCS link (QGC)")
    gcs_local_port: int = param(18570, lo=0, hi=65535, doc="local UDP port of the GCS link (0 = any free port)")
    udp: bool = param(True, doc="open the two UDP links")
    serial_pty: str | None = param(None, doc="stable symlink path of a serial (TELEM2-like) pty link; None = no serial link")
    serial_baud: int = param(921600, lo=9600, hi=3000000, unit="bit/s", doc="baud rate the serial link is throttled to")
    servo_pty: str | None = param(None, doc="symlink path of the Dynamixel bus pty; None = servos driven in-process only")
    seed: int = param(0, lo=0, doc="seed of every random generator (physics gusts, sensor noise, link faults)")
    physics_dt_s: float = param(0.001, unit="s", choices=(0.001, 0.0005), doc="physics step")
    wind_ned_m_s: tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="m/s", doc="steady wind at start")
    gust_sigma_m_s: float = param(0.0, unit="m/s", lo=0.0, hi=20.0, doc="turbulent gust RMS at start")
    faults: tuple[str, ...] = param((), doc="fault specs (see sitl.control_channel), applied at start or at their @time")
    signing_key_path: str | None = param(None, doc="MAVLink 2 signing key file (32 bytes, or PX4's 40-byte layout)")
    unix_time_at_boot_s: float | None = param(None, unit="s", doc="wall-clock time of SITL t=0 (signing timestamps); None = now")
    mount: str = param("free", choices=("free", "gimbal"),
                       doc="free flight, or a gimbal test stand: body origin pinned, attitude free (sitl.physics.mjcf)")
    stand_height_m: float = param(1.5, unit="m", lo=0.3, hi=10.0, doc="height of the gimbal stand's pivot above the ground")
    stand_friction_nm: float = param(0.02, unit="N*m", lo=0.0, hi=1.0, doc="Coulomb friction of the gimbal stand's bearings, per axis")
    log_dir: str | None = param(None, doc="PX4 logger root (PX4's log/): a ULog per armed period (SDLOG_MODE), served by LOG_REQUEST_*; None = no logger")


@dataclass(slots=True)
class SitlRuntime:
    sim: Simulator
    control: SimControl
    params: ParamStore
    links: dict[str, Link]
    servo_host: PtyServoHost | None = None

    def describe(self) -> list[str]:
        lines = [lk.describe() for lk in self.links.values()]
        if self.servo_host is not None:
            lines.append(f"servo bus: dynamixel pty {self.servo_host.path}")
        return lines

    def close(self) -> None:
        self.sim.close()
        if self.servo_host is not None:
            self.servo_host.stop()


def make_sensors(vehicle: Vehicle, params: ParamStore, seed: int) -> SensorsLike:
    """The sensor models of ``sitl.sensors`` behind the simulator's ``sample`` contract."""
    from sitl.sensors import SensorSuite  # heavy, and owned by the physics helper

    return SensorSuite(vehicle, params=params, seed=seed)


def make_stack(vehicle: Vehicle, params: ParamStore) -> FlightStack:
    from sitl.px4.stack import Px4Stack

    return Px4Stack(params, vehicle)


def build_sitl(options: SitlOptions, *, sensors: SensorsLike | None = None, stack: FlightStack | None = None) -> SitlRuntime:
    """Assemble the SITL from its parts. Raises ``ValueError``/``OSError`` naming the bad option."""
    from sitl.control_channel import SimControl
    from sitl.links.faults import LinkFaults
    from sitl.links.serial_pty import PtySerialLink
    from sitl.links.udp import UdpLink
    from sitl.mavlink_server import LinkMode, ServerConfig
    from sitl.mavlink_server.streams import datarate_bytes_s
    from sitl.physics.disturbances import Disturbances
    from sitl.physics.plant import Plant
    from sitl.px4.params import ParamStore
    from sitl.servo.bus import ServoBus
    from uamctl.mavlink.codec import load_signing_key
    from uamctl.model.vehicle import load_vehicle

    vehicle = load_vehicle(options.vehicle_path)
    params = ParamStore()
    if options.params_path:
        with open(options.params_path, encoding="utf-8") as fh:
            params.load_qgc_params(fh.read())
    key = load_signing_key(options.signing_key_path) if options.signing_key_path else None
    wn, we, wd = options.wind_ned_m_s
    disturbances = Disturbances(wind_ned_m_s=(float(wn), float(we), float(wd)), gust_sigma_m_s=options.gust_sigma_m_s)
    plant = Plant(vehicle, timestep_s=options.physics_dt_s, seed=options.seed, disturbances=disturbances,
                  mount=options.mount, stand_height_m=options.stand_height_m,
                  stand_friction_nm=options.stand_friction_nm)
    sensors = sensors if sensors is not None else make_sensors(vehicle, params, options.seed)
    stack = stack if stack is not None else make_stack(vehicle, params)
    tel = VehicleTelemetry(battery_cells=vehicle.battery.cells, battery_capacity_mah=vehicle.battery.capacity_mah)
    sim = Simulator(plant, stack, sensors, telemetry=tel, servo_bus=None,
                    timing=SimTiming(physics_dt_s=options.physics_dt_s))
    servo_host = None
    if options.servo_pty:
        from sitl.servo.pty_host import PtyServoHost

        # The bus answers in SITL time (its watchdog and reply delays), read from the simulator.
        servo_host = PtyServoHost(ServoBus(vehicle), clock=lambda: sim.time_s, link_path=options.servo_pty)
        servo_host.start()
        sim.servo_bus = servo_host
    else:
        sim.servo_bus = ServoBus(vehicle)
    sysid = int(params.get("MAV_SYS_ID"))
    boot_unix = options.unix_time_at_boot_s if options.unix_time_at_boot_s is not None else time.time()
    links: dict[str, Link] = {}
    logger = None
    if options.log_dir is not None and int(params.get("SDLOG_MODE")) >= 0:
        from sitl.px4.logger import LoggerConfig, Px4Logger

        os.makedirs(options.log_dir, exist_ok=True)
        logger = Px4Logger(
            LoggerConfig(root_dir=options.log_dir, mode=int(params.get("SDLOG_MODE")), unix_time_at_boot_s=boot_unix,
                         system_id=sysid, battery_cells=vehicle.battery.cells),
            params=lambda: {n: params.get(n) for n in params.names()},
        )
        sim.logger = logger

    def set_key_everywhere(key: bytes | None) -> None:
        for ep in sim.endpoints:
            ep.server.set_signing_key(key)

    def add(name: str, link: Link, mode: LinkMode, datarate: float | None, link_id: int) -> None:
        cfg = ServerConfig(mode=mode, datarate_b_s=datarate, system_id=sysid, name=name, signing_key=key,
                           signing_link_id=link_id, unix_time_at_boot_s=boot_unix)
        server = Px4MavlinkServer(stack, params, tel, cfg, statustext_sink=sim.broadcast_statustext,
                                  signing_sink=set_key_everywhere,
                                  setpoint_sink=logger.on_offboard_setpoint if logger is not None else None,
                                  log_root=options.log_dir)
        sim.add_endpoint(server, link)
        links[name] = link

    # Every link direction gets its own generator, all derived from the one seed.
    fault_seeds = iter(np.random.SeedSequence([options.seed, 0x4C494E4B]).generate_state(6))

    def faults() -> tuple[LinkFaults, LinkFaults]:
        return LinkFaults(seed=int(next(fault_seeds))), LinkFaults(seed=int(next(fault_seeds)))

    try:
        if options.udp:
            # PX4 SITL starts its UDP instances with -r 4000000 (4 MB/s).
            fi, fo = faults()
            add("api", UdpLink("api", options.api_local_port, options.api_port, faults_in=fi, faults_out=fo),
                LinkMode.ONBOARD, 4e6, 0)
            fi, fo = faults()
            add("gcs", UdpLink("gcs", options.gcs_local_port, options.gcs_port, faults_in=fi, faults_out=fo),
                LinkMode.NORMAL, 4e6, 1)
        if options.serial_pty:
            # The companion's TELEM2 is MAVLink instance 1: its mode and rate parameters apply.
            fi, fo = faults()
            link = PtySerialLink("serial", options.serial_baud, symlink_path=options.serial_pty, faults_in=fi, faults_out=fo)
            mode = LinkMode.NORMAL if int(params.get("MAV_1_MODE")) == 0 else LinkMode.ONBOARD
            add("serial", link, mode, datarate_bytes_s(int(params.get("MAV_1_RATE")), options.serial_baud), 2)
    except (OSError, ValueError):
        for lk in links.values():
            lk.close()
        if servo_host is not None:
            servo_host.stop()
        raise
    # PX4 announces every parameter change on every link (a set over the API link shows in QGC).
    servers = [ep.server for ep in sim.endpoints]

    def announce(name: str, value: float | int) -> None:
        for server in servers:
            server.announce_param(name)
        if logger is not None:
            logger.on_parameter(name, value, sim.time_s)
    params.add_listener(announce)
    control = SimControl(sim, links)
    runtime = SitlRuntime(sim, control, params, links, servo_host)
    try:
        for spec in options.faults:
            control.apply_fault_spec(spec)
    except ValueError:
        runtime.close()
        raise
    return runtime
