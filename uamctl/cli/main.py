"""The one entry point, ``uamctl``. Subcommands are thin ``register``/``run`` layers.

Each module listed in ``COMMANDS`` defines ``register(subparsers) -> None`` (adding its parser and
setting ``func=run``) and ``run(args) -> int``. Modules import their heavy dependencies (MuJoCo,
matplotlib) inside ``run`` so that ``uamctl --help`` and the companion on a Pi stay light.
Only this module calls ``asyncio.run()`` (through the subcommand's ``run``).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from uamctl.config.schema import ConfigError

# Subcommand modules, in --help order.
COMMANDS: tuple[str, ...] = (
    "uamctl.cli.fly",
    "uamctl.cli.demo",
    "uamctl.cli.vehicle",
    "uamctl.cli.study",
    "uamctl.cli.params",
    "uamctl.cli.log",
    "uamctl.cli.replay",
    "uamctl.cli.sitl",
    "uamctl.cli.arm",
    "uamctl.cli.armcheck",
    "uamctl.cli.laws",
    "uamctl.cli.tune",
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="uamctl",
        description="Flight software for an unmanned aerial manipulator (PX4 offboard, GFTSMC/IOHTC).",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        return int(args.func(args))
    except ConfigError as exc:
        print(f"uamctl: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("uamctl: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:
        # Output piped into `head` and the reader went away: not an error of ours.
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
