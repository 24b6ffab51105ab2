"""``uamctl demo``: start the built-in SITL, fly UAM-GFTSMC 2022's square with GFTSMC + IOHTC over the
real MAVLink link (UDP, PX4 SITL's ports), print the metrics, write logs and a plot.

The SITL runs as a subprocess (``uamctl sitl`` with PX4 SITL's defaults: it sends to
127.0.0.1:14540, where ``udpin://`` listens), so the companion sees exactly what it would see
from PX4 SITL. Exit 0 only if the flight succeeded.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

RMS_BOUND_M = 0.1
PIXHAWK_LOG_DIR = "pixhawk"
"""Where in ``--out`` the SITL's PX4 logger writes its ULog per armed period (the Pixhawk's side)."""


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("demo", help="fly UAM-GFTSMC 2022's square on the built-in SITL and report the metrics")
    p.add_argument("--out", metavar="DIR", default="demo-out", help="where the logs and the plot go (default: demo-out)")
    p.add_argument("--port", type=int, default=14540, help="API link UDP port (PX4 SITL: 14540)")
    p.add_argument("--json", action="store_true", help="machine-readable result on stdout")
    p.set_defaults(func=run)


def _start_sitl(port: int, log_path: Path, px4_log_dir: Path) -> subprocess.Popen:
    from uamctl.cli.main import COMMANDS

    if "uamctl.cli.sitl" not in COMMANDS or importlib.util.find_spec("uamctl.cli.sitl") is None:
        raise RuntimeError("the built-in SITL (`uamctl sitl`) is not part of this installation; "
                           "install uamctl with its [sim] extra")
    cmd = [sys.executable, "-m", "uamctl", "sitl", "--log-dir", str(px4_log_dir)]
    if port != 14540:
        cmd += ["--api-port", str(port)]
    log = log_path.open("wb")
    return subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, start_new_session=True)


def pixhawk_logs(sitl_log: Path) -> list[Path]:
    """The ULogs the SITL's PX4 logger closed, as its output names them
    (``logger: t=… closed PATH (N bytes)``), that exist."""
    try:
        text = sitl_log.read_text(errors="replace")
    except OSError:
        return []
    out = []
    for line in text.splitlines():
        if line.startswith("logger: t=") and " closed " in line:
            path = Path(line.split(" closed ", 1)[1].rsplit(" (", 1)[0])
            if path.is_file():
                out.append(path)
    return out


def run(args: argparse.Namespace) -> int:
    import asyncio
    import importlib.util

    if importlib.util.find_spec("mujoco") is None:   # the SITL runs in a child process: say it here
        raise ModuleNotFoundError("No module named 'mujoco'", name="mujoco")

    from uamctl.app_config import load_flight_config
    from uamctl.flight import missions
    from uamctl.flight.factory import make_controller
    from uamctl.flight.flight_log import open_flight_recorder
    from uamctl.flight.report import BufferedSink, metrics_table, plot, result_dict
    from uamctl.flight.runner import fly, run_loop
    from uamctl.logs.naming import sidecar

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    config = load_flight_config(None)
    config = replace(config, control=replace(config.control, mode="laws", position_law="gftsmc", attitude_law="iohtc"),
                     link=replace(config.link, connect=f"udpin://127.0.0.1:{args.port}"))

    def say(msg: str) -> None:
        if not args.json:
            print(msg, file=sys.stderr, flush=True)

    t0 = time.monotonic()
    try:
        sitl = _start_sitl(args.port, out / "sitl.log", out / PIXHAWK_LOG_DIR)
    except RuntimeError as exc:
        print(f"uamctl demo: {exc}", file=sys.stderr)
        return 1
    say(f"uamctl demo: SITL started (pid {sitl.pid}); flying the 2 m square at 2 m with GFTSMC + IOHTC")
    mission = missions.square(config.control.takeoff_altitude_m, 2.0, edge_s=config.control.square_edge_s)
    buffered = BufferedSink()
    sink = open_flight_recorder(out, time.monotonic(), also=buffered, config=config, say=say,
                                info={"ver_sw": "uamctl demo", "mission": mission.name, "uam_command": "demo",
                                      "uam_position_law": "gftsmc", "uam_attitude_law": "iohtc",
                                      "uam_control_mode": "laws"}).start()

    async def flight():
        cores = []

        async def watch_sitl() -> None:
            while sitl.poll() is None:
                await asyncio.sleep(0.5)
            say(f"uamctl demo: the SITL exited (code {sitl.returncode}); see {out / 'sitl.log'}")
            for core in cores:
                core.request_stop()
                core.manager.failure = core.manager.failure or "the SITL process exited"
                core.manager.config = replace(core.manager.config, connect_timeout_s=1.0)

        watcher = asyncio.create_task(watch_sitl())
        result = None
        try:
            result = await fly(config, mission, make_controller(config), say=say, sink=sink, on_core=cores.append)
            return result
        finally:
            watcher.cancel()
            sink.close(result="not finished (interrupted)" if result is None else
                       "flight succeeded" if result.success else f"flight FAILED: {result.failure}")
            say(sink.summary())

    try:
        result = run_loop(flight())
    finally:
        if sitl.poll() is None:
            os.killpg(sitl.pid, signal.SIGINT)
            try:
                sitl.wait(10)
            except subprocess.TimeoutExpired:
                os.killpg(sitl.pid, signal.SIGKILL)
                sitl.wait()
    ulg = sink.ulog_path
    paths = [*sink.paths, *buffered.write(ulg.parent, prefix=ulg.stem + ".")]
    pixhawk = pixhawk_logs(out / "sitl.log")
    png = plot(buffered, sidecar(ulg, "png"), "UAM-GFTSMC 2022 square: GFTSMC + IOHTC on the SITL")
    summary = result_dict(result) | sink.stats_dict()
    summary["rms_bound_m"] = RMS_BOUND_M
    summary["within_bound"] = bool(result.tracking.rms_norm_m < RMS_BOUND_M)
    summary["wall_time_s"] = time.monotonic() - t0
    summary["pixhawk_logs"] = [str(p) for p in pixhawk]
    sidecar(ulg, "result.json").write_text(json.dumps(summary, indent=1))
    ok = result.success
    if args.json:
        print(json.dumps(summary))
    else:
        print(metrics_table(result))
        print(f"logs: {', '.join(str(p) for p in paths)}" + (f", plot: {png}" if png else ""))
        if pixhawk:
            print(f"the SITL's own (Pixhawk-side) log: {', '.join(str(p) for p in pixhawk)} "
                  f"(`uamctl replay {ulg} --with {pixhawk[-1]}` puts both sides on one time base)")
        else:
            print(f"the SITL wrote no Pixhawk-side log (never armed?); see {out / 'sitl.log'}")
        print("demo: flight succeeded" if ok else f"demo: flight FAILED: {result.failure}")
    return 0 if ok else 1
