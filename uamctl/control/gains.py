"""One registry shape and one gains-file reader for every kind of law (position, attitude, arm).

A registry maps a law's name to its :class:`LawEntry` (gains dataclass, factory, one-line
summary): ``uamctl.control.registry`` holds the position and attitude laws,
``uamctl.control.arm.registry`` the arm laws. A gains file (``uamctl tune`` writes one) holds
``[KIND.LAW]`` tables whose keys are the fields of that law's gains dataclass;
:func:`read_gains_table` reads one such table and validates it with
:func:`uamctl.config.schema.load_section`, so an unknown key, a bad type or an out-of-range value
fails naming the file, the table and the key.

A per-axis gain (:data:`uamctl.control.types.Axis3`) may be written as one number, meaning that
value on every axis: files written while a law's gain was one scalar (IBSSMC's before it became
per axis, e.g. a ``uamctl tune --compare iohtc,ibssmc`` file of that time) load with the meaning
they had (:func:`per_axis_scalars`).
"""

from __future__ import annotations

import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uamctl.config.schema import ConfigError, load_section, load_toml
from uamctl.control.types import Axis3


@dataclass(frozen=True, slots=True)
class LawEntry:
    gains_type: type
    factory: Callable[..., Any]
    summary: str


def law_entry(table: Mapping[str, LawEntry], kind: str, name: str) -> LawEntry:
    try:
        return table[name]
    except KeyError:
        raise ConfigError(f"unknown {kind} law {name!r} (known: {', '.join(table)})") from None


def gains_of(entry: LawEntry, kind: str, name: str, gains: Any) -> Any:
    """The law's gains dataclass from ``None`` (the defaults), an instance, or a parsed TOML table."""
    if gains is None:
        return entry.gains_type()
    if isinstance(gains, entry.gains_type):
        return gains
    if isinstance(gains, Mapping):
        return load_section(entry.gains_type, per_axis_scalars(entry.gains_type, gains), prefix=f"{kind}.{name}")
    raise TypeError(f"{kind} law {name!r} takes {entry.gains_type.__name__}, a mapping or None, not {type(gains).__name__}")


def per_axis_scalars(gains_type: type, table: Mapping[str, Any]) -> dict[str, Any]:
    """``table`` with each number given for a per-axis (:data:`Axis3`) field repeated on the three
    axes; everything else as it is (and validated by ``load_section`` as usual)."""
    hints = typing.get_type_hints(gains_type)
    return {k: [v, v, v] if hints.get(k) == Axis3 and isinstance(v, (int, float)) and not isinstance(v, bool) else v
            for k, v in table.items()}


def read_gains_table(path: str | Path, table: Mapping[str, LawEntry], kind: str, name: str) -> Any:
    """Gains of law ``name`` of ``kind`` from ``[kind.name]`` of the TOML file at ``path``; a missing
    table gives the defaults; a ``[kind.X]`` table of a law that does not exist is an error."""
    entry = law_entry(table, kind, name)
    raw, source = load_toml(path, "gains file")
    section = raw.get(kind, {})
    if not isinstance(section, Mapping):
        raise ConfigError(f"{source}: [{kind}] must be a table")
    unknown = sorted(set(section) - set(table))
    if unknown:
        raise ConfigError(f"{source}: unknown {kind} law [{kind}.{unknown[0]}] (known: {', '.join(table)})")
    law_table = section.get(name, {})
    if not isinstance(law_table, Mapping):
        raise ConfigError(f"{source}: [{kind}.{name}] must be a table, got {type(law_table).__name__}")
    try:
        return gains_of(entry, kind, name, law_table)
    except ConfigError as exc:
        raise ConfigError(f"{source}: {exc}") from None
