"""``python -m sitl`` = ``uamctl sitl`` (same options)."""

from uamctl.cli.main import main

raise SystemExit(main(["sitl", *__import__("sys").argv[1:]]))
