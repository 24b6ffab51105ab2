"""Gains TOML written by ``uamctl tune`` and read back by ``study`` / ``fly``.

Layout: one table per law under its kind, the keys being the fields of that law's declared
gains dataclass — ``[arm.ntsmc]`` for the arm laws (``[attitude.iohtc]``, ``[position.gftsmc]``
for the flight laws, as :func:`uamctl.control.registry.load_gains_file` reads them). Loading
validates with :func:`uamctl.config.schema.load_section` (unknown keys, bad types and ranges raise
:class:`ConfigError` naming the dotted key).
"""

from __future__ import annotations

import math
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from uamctl.config.schema import ConfigError, load_section
from uamctl.control.arm.registry import ARM_LAWS


def _value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if not math.isfinite(v):
            raise ValueError(f"gain value {v!r} is not finite")
        return repr(v)
    if isinstance(v, (tuple, list)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to a gains file")


def gains_toml(kind: str, law: str, gains: Mapping[str, Any], comments: list[str] | None = None) -> str:
    lines = [f"# {c}" for c in (comments or [])]
    lines.append(f"[{kind}.{law}]")
    lines += [f"{k} = {_value(v)}" for k, v in gains.items() if v is not None]
    return "\n".join(lines) + "\n"


def write_gains_file(path: Path, kind: str, law: str, gains: Mapping[str, Any], comments: list[str] | None = None) -> None:
    text = gains_toml(kind, law, gains, comments)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    except OSError as exc:
        raise ConfigError(f"{path}: cannot write gains file: {exc.strerror}") from None


def load_arm_gains(path: str | Path, law: str) -> Any:
    """The validated gains dataclass of arm law ``law`` from ``[arm.<law>]`` (defaults if absent)."""
    try:
        _cls, gains_cls = ARM_LAWS[law]
    except KeyError:
        raise ConfigError(f"unknown arm law {law!r}; known: {', '.join(ARM_LAWS)}") from None
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text())
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read gains file: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    arm = raw.get("arm", {})
    if not isinstance(arm, Mapping):
        raise ConfigError(f"{p}: [arm] must be a table")
    unknown = sorted(set(arm) - set(ARM_LAWS))
    if unknown:
        raise ConfigError(f"{p}: unknown arm law [arm.{unknown[0]}] (known: {', '.join(ARM_LAWS)})")
    try:
        return load_section(gains_cls, arm.get(law, {}), prefix=f"arm.{law}")
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None
