"""``uamctl fly``: fly a mission on a PX4 vehicle (or the SITL) over MAVLink, OFFBOARD mode."""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from dataclasses import replace

# LinkStats counters of input the link refused (uamctl.link.client.LinkStats)
_LINK_REFUSALS = ("wrong_peer", "before_lock", "wrong_sysid", "not_autopilot", "unsigned", "bad_signature",
                  "old_timestamp", "bad_crc", "unknown_id", "malformed", "partial", "over_budget_datagrams")

OPERATOR_HELP = """operator commands (one per line on stdin while flying):
  stop     hand over to PX4 Hold (a safe setpoint until PX4 shows it), then land and disarm;
           during a pilot takeover or PX4 failsafe: end uamctl, PX4 keeps its mode
  land     ask PX4 to land now (in flight, after our failsafe, or after PX4's / the pilot's)
  resume   after PX4's failsafe, a pilot takeover or our failsafe: re-enter OFFBOARD, hold the
           position where the vehicle is, then land (refused while the estimate or link is bad)
signals: SIGINT (Ctrl-C) / SIGTERM = stop; a second one while landing is ignored on purpose.
When PX4 takes over (its failsafe, the pilot's mode switch) uamctl stops commanding and says so.
The flight succeeds only if the mission completed and the vehicle ended well: a tip-over
(tilt > safety.crash_tilt_deg), a hard or tilted touchdown fails it, with the numbers."""


def _operator_input(core, say) -> object:
    """Read ``stop`` / ``land`` / ``resume`` lines from stdin without blocking the control loop
    (an asyncio reader); returns an undo, or None when stdin is not readable (closed, a file
    at EOF: nothing to wait for)."""
    import asyncio
    import os

    loop = asyncio.get_running_loop()
    try:
        fd = sys.stdin.fileno()
        os.set_blocking(fd, False)
    except (OSError, ValueError, AttributeError):
        return None
    actions = {"stop": core.request_stop, "land": core.request_land, "resume": core.request_resume}
    buf = bytearray()

    def on_readable() -> None:
        try:
            data = os.read(fd, 4096)
        except BlockingIOError:
            return
        except OSError:
            data = b""
        if not data:  # EOF: no more operator input
            loop.remove_reader(fd)
            return
        buf.extend(data)
        while b"\n" in buf:
            line, _, rest = bytes(buf).partition(b"\n")
            buf[:] = rest
            word = line.decode(errors="replace").strip().lower()
            if not word:
                continue
            act = actions.get(word)
            if act is None:
                say(f"operator: unknown command {word!r} (stop, land, resume)")
            else:
                say(f"operator: {word}")
                act()

    try:
        loop.add_reader(fd, on_readable)
    except (OSError, ValueError, NotImplementedError):
        return None

    def undo() -> None:
        loop.remove_reader(fd)
        os.set_blocking(fd, True)   # stdin is shared with the shell that started us
    return undo


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "fly", help="fly a mission in OFFBOARD mode (take off, mission, land, disarm)",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=OPERATOR_HELP)
    p.add_argument("--connect", metavar="URI", help="serial:///dev/ttyAMA0:921600 | udpin://0.0.0.0:14540 | udpout://HOST:PORT")
    p.add_argument("--mission", required=True, metavar="NAME|FILE",
                   help="hover, square, spiral, pick-and-place, a waypoint .csv, or (on a test stand) attitude[:W[:N]]")
    p.add_argument("--stand", choices=("gimbal",),
                   help="declare that the vehicle is on a gimbal test stand (CoM pinned, attitude free): "
                        "required by --mission attitude (Messaoui 2023's sinusoids), refused by the others")
    p.add_argument("--config", metavar="FILE", help="flight config TOML (default: the built-in one)")
    p.add_argument("--servo-port", metavar="PATH", help="Dynamixel bus of the arm")
    p.add_argument("--log-dir", metavar="DIR", help="write the flight's records here")
    p.add_argument("--forward", action="append", default=[], metavar="URI",
                   help="route the autopilot link to a ground station while flying, both ways, with the laws' "
                        "live values (NAMED_VALUE_FLOAT): udpout://HOST:PORT (QGroundControl listens on 14550) "
                        "or udpin://BIND:PORT; repeatable")
    p.add_argument("--engage", choices=("auto", "pilot"),
                   help="auto (default): uamctl arms, takes off, flies, lands, disarms; pilot: a safety pilot "
                        "takes off and switches to OFFBOARD to hand over, the mission runs from there, uamctl "
                        "holds at its end and never arms or takes off on its own (manager.engage)")
    p.add_argument("--skip-preflight", action="store_true",
                   help="fly without `uamctl preflight`'s checks (said loudly and written into the flight log)")
    p.add_argument("--json", action="store_true", help="machine-readable result on stdout")
    p.set_defaults(func=run)


def _preflight(args: argparse.Namespace, config, mission, servo_port: str, sink, say,
               params_out: dict | None = None) -> bool:
    """``uamctl preflight``'s checks before anything is streamed; the table and the verdict go to
    the operator and into the flight log (``params_out`` gets PX4's parameters as read).
    ``--skip-preflight`` is said loudly and logged too."""
    import time

    if args.skip_preflight:
        msg = "preflight SKIPPED (--skip-preflight): flying without checking the link, PX4, parameters and servos"
        print(f"uamctl fly: WARNING: {msg}", file=sys.stderr, flush=True)
        sink.event(time.monotonic(), msg)
        return True
    from uamctl.cli.preflight import DEFAULT_PARAMS, gather
    from uamctl.flight.runner import run_loop
    from uamctl.params.qgc_file import load_params_file
    from uamctl.preflight.report import Status, passed, table

    expected = load_params_file(DEFAULT_PARAMS) if DEFAULT_PARAMS.exists() else None
    checks = run_loop(gather(config, argparse.Namespace(window=2.0, log_dir=args.log_dir), expected, mission,
                             servo_port, params_out))
    ok = passed(checks)
    if not args.json or not ok:
        print(table(checks), file=sys.stderr, flush=True)
    now = time.monotonic()
    for c in checks:
        if c.status is not Status.PASS:
            sink.event(now, f"preflight {c.status.value}: {c.group} {c.name}: {c.value}")
    verdict = f"preflight {'passed' if ok else 'FAILED'}: {len(checks)} checks"
    sink.event(now, verdict)
    if not ok:
        print("uamctl fly: preflight failed: not flying (fix what the table names; --skip-preflight overrides, "
              "and says so in the log)", file=sys.stderr)
    else:
        say(f"uamctl fly: {verdict}")
    return ok


def _local_problems(args: argparse.Namespace, mission, config) -> list[str]:
    """What is wrong before any link is opened: the mission against the limits, the log directory."""
    from uamctl.preflight.local import check_log_dir, check_mission_limits, log_space_mb

    problems = []
    if not getattr(mission, "requires_stand", False):   # on a stand the vehicle cannot leave the pivot
        problems += check_mission_limits(mission, config.safety, config.control.takeoff_altitude_m)
    if args.log_dir:
        problem = check_log_dir(args.log_dir, log_space_mb(mission.duration_s))
        if problem:
            problems.append(problem)
    return problems


def run(args: argparse.Namespace) -> int:
    from uamctl.app_config import load_flight_config
    from uamctl.config.schema import ConfigError
    from uamctl.flight.core import Controller, Mission
    from uamctl.flight.factory import make_controller, make_mission
    from uamctl.flight.report import BufferedSink, metrics_table, plot, result_dict
    from uamctl.flight.runner import fly, run_loop
    from uamctl.flight.stand import StandAttitudeController
    from uamctl.link.uri import parse_uri

    config = load_flight_config(args.config)
    if args.connect:
        parse_uri(args.connect)
        config = replace(config, link=replace(config.link, connect=args.connect))
    for uri in args.forward:
        if parse_uri(uri).scheme not in ("udpin", "udpout"):
            raise ConfigError(f"--forward {uri}: a ground station is udpout://HOST:PORT or udpin://BIND:PORT")
    if args.engage:
        config = replace(config, manager=replace(config.manager, engage=args.engage))
    servo_port = args.servo_port or (config.arm.servo_port if config.arm.enabled else "")
    from uamctl.flight.missions import AttitudeSinusoidMission, is_attitude_mission
    from uamctl.model.vehicle import load_vehicle

    vehicle = load_vehicle(config.vehicle_file or None)
    mission: Mission
    controller: Controller
    stand: tuple[AttitudeSinusoidMission, StandAttitudeController] | None = None
    if is_attitude_mission(args.mission) or args.stand:
        from uamctl.flight.stand import STAND_WARNING, stand_flight

        stand_mission, stand_controller, config = stand_flight(args.mission, args.stand, config, vehicle)
        mission, controller, stand = stand_mission, stand_controller, (stand_mission, stand_controller)
        print(f"uamctl fly: {STAND_WARNING}", file=sys.stderr, flush=True)
    else:
        mission = make_mission(args.mission, config)
        controller = make_controller(config)
    problems = _local_problems(args, mission, config)
    if problems:
        for msg in problems:
            print(f"uamctl fly: error: {msg}", file=sys.stderr)
        return 2
    buffered = BufferedSink()

    def say(msg: str) -> None:
        if not args.json:
            print(msg, file=sys.stderr, flush=True)

    log_sink = None
    if args.log_dir:
        import time

        from uamctl.flight.flight_log import open_flight_recorder

        try:
            log_sink = open_flight_recorder(
                args.log_dir, time.monotonic(), also=buffered, config=config, say=say,
                info={"mission": mission.name, "uam_command": "fly", "uam_position_law": config.control.position_law,
                      "uam_attitude_law": config.control.attitude_law, "uam_control_mode": config.control.mode})
        except OSError as exc:
            print(f"uamctl fly: error: --log-dir {args.log_dir}: cannot create the flight log ({exc}); "
                  "name a writable directory", file=sys.stderr)
            return 2
    sink = buffered if log_sink is None else log_sink

    say(f"uamctl fly: {mission.name} over {config.link.connect}, {config.control.mode} "
        f"({config.control.position_law}+{config.control.attitude_law}) at {config.control.rate_hz:.0f} Hz")

    async def flight():
        arm_bus = None
        transport = None
        if servo_port:
            from uamctl.dynamixel import control_table as ct
            from uamctl.dynamixel.arm_bus import ArmBus, ArmBusConfig, ServoBusError
            from uamctl.dynamixel.master import BusMaster, MasterConfig
            from uamctl.dynamixel.transport import BusOpenError, SerialBusTransport

            master = BusMaster(MasterConfig(baud=vehicle.servo.baud, timeout_s=config.arm.timeout_s),
                               table=ct.TABLES[vehicle.servo.model])
            try:
                transport = await SerialBusTransport(master, servo_port).open()
                arm_bus = ArmBus.from_vehicle(transport, vehicle, ArmBusConfig(mode=config.arm.joint_mode,
                                                                            health=config.arm.bus_health))
                await arm_bus.setup()
            except (BusOpenError, ServoBusError) as exc:
                if transport is not None:
                    transport.close()
                raise SystemExit(f"uamctl fly: arm servos on {servo_port}: {exc}") from None
            say(f"arm: {len(arm_bus.geometry.all_ids)} servos set up on {servo_port}")
        from uamctl.flight.arm_policy import grip_tick_for

        undo: list[object] = []
        try:
            return await fly(config, mission, controller, say=say, sink=sink, arm_bus=arm_bus,
                             on_core=lambda core: undo.append(_operator_input(core, say)),
                             stow_joints_rad=tuple(lk.home_rad for lk in vehicle.arm.links),
                             payload_mass_kg=vehicle.payload.mass_kg if mission.name == "pick-and-place" else 0.0,
                             grip_tick=grip_tick_for(vehicle, 2 * vehicle.payload.radius_m, config.arm.grip_squeeze_m),
                             vehicle=vehicle, forward=tuple(args.forward))
        finally:
            for u in undo:
                if callable(u):
                    u()
            if transport is not None:
                transport.close()

    px4_params: dict = {}
    preflight_ok = _preflight(args, config, mission, servo_port, sink, say, px4_params)
    if log_sink is not None:   # PX4's parameters as read by the preflight, into the log's definitions
        log_sink.start({name: p.value for name, p in px4_params.items()})
    if not preflight_ok:
        if log_sink is not None:
            log_sink.close(result="not flown: preflight failed")
            say(f"flight log: {log_sink.ulog_path}")
        return 1
    result = None
    try:
        result = run_loop(flight())
    finally:
        if log_sink is not None:
            log_sink.close(result=("not finished (interrupted)" if result is None else
                                   "flight succeeded" if result.success else f"flight FAILED: {result.failure}"))
            say(log_sink.summary())
    assert result is not None
    if log_sink is not None:
        from uamctl.logs.naming import sidecar

        ulg = log_sink.ulog_path
        buffered.write(ulg.parent, prefix=ulg.stem + ".")
        plot(buffered, sidecar(ulg, "png"), f"{mission.name}: {config.control.position_law}+{config.control.attitude_law}")
        sidecar(ulg, "result.json").write_text(json.dumps(result_dict(result) | log_sink.stats_dict(), indent=1))
        say(f"flight log: {ulg} ({ulg.stat().st_size / 1e6:.1f} MB), {ulg.with_suffix('.tlog').name} beside it; "
            f"`uamctl log list {args.log_dir}` lists the flights there")
    attitude = None
    if stand is not None:
        from uamctl.flight.stand import attitude_table, attitude_tracking

        attitude = attitude_tracking(buffered.records(), stand[0], stand[1].heading_rad or 0.0)
    if args.json:
        out_dict = result_dict(result) | (log_sink.stats_dict() if log_sink is not None else {})
        if attitude is not None:
            out_dict["attitude_tracking"] = attitude
        print(json.dumps(out_dict))
    else:
        print(metrics_table(result))
        if attitude is not None:
            print(attitude_table(attitude))
        gated = {k: n for k, n in dataclasses.asdict(result.link.gates).items() if k != "renormalised" and n}
        if gated:
            print("state samples refused by the plausibility gates: " + ", ".join(f"{k} {v}" for k, v in gated.items()))
        rx = dataclasses.asdict(result.link.rx) if result.link.rx is not None else {}
        refused = {k: int(v) for k, v in rx.items() if k in _LINK_REFUSALS and v}
        if refused:
            print("link input refused: " + ", ".join(f"{k} {v}" for k, v in refused.items()))
        if result.link.tlog_unrecorded_frames:
            print(f"flight.tlog: {result.link.tlog_unrecorded_frames} frames over its rate bound not recorded")
        print("flight succeeded" if result.success else f"flight FAILED: {result.failure}")
    return 0 if result.success else 1
