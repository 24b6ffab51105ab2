"""Gains TOML written by ``uamctl tune`` (read back by ``study`` / ``fly`` / ``laws --check``).

Layout: one table per law under its kind, the keys being the fields of that law's declared
gains dataclass — ``[arm.ntsmc]`` for the arm laws, ``[attitude.iohtc]`` / ``[position.gftsmc]``
for the flight laws. Reading is :func:`uamctl.control.registry.load_gains_file` (the control
layer's, so the flight code reads gains without importing the tuner).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uamctl.config.schema import ConfigError


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"gain value {v!r} is not finite")
        return repr(v)
    if isinstance(v, str):
        if any(c in v for c in '"\\\n'):
            raise ValueError(f"gain value {v!r}: quotes, backslashes and newlines are not written")
        return f'"{v}"'
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to a gains file")


def gains_toml(kind: str, law: str, gains: Mapping[str, Any], comments: list[str] | None = None) -> str:
    lines = [f"# {c}" for c in (comments or [])]
    lines.append(f"[{kind}.{law}]")
    lines += [f"{k} = {_value(v)}" for k, v in gains.items() if v is not None]
    return "\n".join(lines) + "\n"


def write_gains_file(path: Path, kind: str, law: str, gains: Mapping[str, Any], comments: list[str] | None = None) -> None:
    write_text(path, gains_toml(kind, law, gains, comments))


def write_text(path: Path, text: str) -> None:
    """Write a gains file's text (one or several ``[kind.law]`` tables); ConfigError if it cannot."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write gains file: {exc.strerror}") from None


def file_header(path: Path) -> list[str]:
    """The first comment block of a gains file (how it was made, its objectives), one entry a line."""
    lines: list[str] = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            if lines:
                break
            continue
        lines.append(line.lstrip("# ").strip())
    return lines
