"""Laws by name, with gains from TOML (unknown keys rejected with the dotted key name).

    law = make_position_law("gftsmc")                     # default gains
    law = make_position_law("gftsmc", {"alpha": 2.0})     # a parsed TOML table
    law = make_attitude_law("iohtc", IohtcGains(k=3.0))   # a gains object

A TOML file for a flight holds ``[position.gftsmc]`` / ``[attitude.iohtc]`` tables;
``load_gains_file`` reads the table of the chosen law from such a file.
"""

from __future__ import annotations

import tomllib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from uamctl.config.schema import ConfigError, load_section
from uamctl.control.bsc import Bsc, BscGains
from uamctl.control.ftsmc import Ftsmc, FtsmcGains
from uamctl.control.generalized import GENERALIZED_LAWS
from uamctl.control.gftsmc import Gftsmc, GftsmcGains
from uamctl.control.ibssmc import Ibssmc, IbssmcGains
from uamctl.control.iohtc import Iohtc, IohtcGains
from uamctl.control.pid_attitude import PidAttitude, PidAttitudeGains
from uamctl.control.pid_position import PidPosition, PidPositionGains
from uamctl.control.smc import AdaptiveSmc, SmcGains
from uamctl.control.ttc import Ttc, TtcGains
from uamctl.control.types import AttitudeLaw, GeneralizedLaw, PositionLaw


@dataclass(frozen=True, slots=True)
class LawEntry:
    gains_type: type
    factory: Callable[[Any], Any]
    summary: str


POSITION_LAWS: Mapping[str, LawEntry] = {
    "gftsmc": LawEntry(GftsmcGains, Gftsmc, "global fast terminal SMC (seed 000; default)"),
    "ftsmc": LawEntry(FtsmcGains, Ftsmc, "fast terminal SMC (seed 000 baseline)"),
    "smc": LawEntry(SmcGains, AdaptiveSmc, "adaptive linear SMC, Lippiello & Ruggiero (seed 000 baseline)"),
    "pid": LawEntry(PidPositionGains, PidPosition, "PX4-like position P + velocity PID (MPC_* defaults)"),
}

ATTITUDE_LAWS: Mapping[str, LawEntry] = {
    "iohtc": LawEntry(IohtcGains, Iohtc, "improved optimized homogeneous twisting (seed 001; default)"),
    "ttc": LawEntry(TtcGains, Ttc, "traditional twisting (seed 001 baseline)"),
    "pid": LawEntry(PidAttitudeGains, PidAttitude, "PX4 attitude P + rate PID (MC_* defaults)"),
    "bsc": LawEntry(BscGains, Bsc, "backstepping (seed 001 baseline)"),
    "ibssmc": LawEntry(IbssmcGains, Ibssmc, "integral backstepping SMC, Falcón et al. 2019 (seed 001 baseline)"),
}

DEFAULT_POSITION_LAW = "gftsmc"
DEFAULT_ATTITUDE_LAW = "iohtc"


def _entry(table: Mapping[str, LawEntry], kind: str, name: str) -> LawEntry:
    try:
        return table[name]
    except KeyError:
        raise ConfigError(f"unknown {kind} law {name!r} (known: {', '.join(table)})") from None


def _gains(entry: LawEntry, kind: str, name: str, gains: Any) -> Any:
    if gains is None:
        return entry.gains_type()
    if isinstance(gains, entry.gains_type):
        return gains
    if isinstance(gains, Mapping):
        return load_section(entry.gains_type, gains, prefix=f"{kind}.{name}")
    raise TypeError(f"{kind} law {name!r} takes {entry.gains_type.__name__}, a mapping or None, not {type(gains).__name__}")


def make_position_law(name: str, gains: Any = None) -> PositionLaw:
    entry = _entry(POSITION_LAWS, "position", name)
    return entry.factory(_gains(entry, "position", name, gains))


def make_attitude_law(name: str, gains: Any = None) -> AttitudeLaw:
    entry = _entry(ATTITUDE_LAWS, "attitude", name)
    return entry.factory(_gains(entry, "attitude", name, gains))


def make_generalized_law(name: str, gains: Any = None) -> GeneralizedLaw:
    """Seed 000's laws over ξ for the paper-level study (``uamctl.control.generalized``)."""
    table = {k: LawEntry(g, f, "") for k, (g, f) in GENERALIZED_LAWS.items()}
    entry = _entry(table, "generalized", name)
    return entry.factory(_gains(entry, "generalized", name, gains))


def load_gains_file(path: str | Path, kind: str, name: str) -> Any:
    """Gains of law ``name`` of ``kind`` ("position" | "attitude") from ``[kind.name]`` in a TOML
    file; a missing table gives the defaults, any other table under ``[kind]`` is an error."""
    table = {"position": POSITION_LAWS, "attitude": ATTITUDE_LAWS}.get(kind)
    if table is None:
        raise ValueError(f"kind must be 'position' or 'attitude', not {kind!r}")
    entry = _entry(table, kind, name)
    p = Path(path)
    try:
        raw = tomllib.loads(p.read_text())
    except OSError as exc:
        raise ConfigError(f"{p}: cannot read gains file: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{p}: not valid TOML: {exc}") from None
    section = raw.get(kind, {})
    if not isinstance(section, Mapping):
        raise ConfigError(f"{p}: [{kind}] must be a table")
    unknown = sorted(set(section) - set(table))
    if unknown:
        raise ConfigError(f"{p}: unknown {kind} law [{kind}.{unknown[0]}] (known: {', '.join(table)})")
    table_raw = section.get(name, {})
    if not isinstance(table_raw, Mapping):
        raise ConfigError(f"{p}: [{kind}.{name}] must be a table, got {type(table_raw).__name__}")
    try:
        return _gains(entry, kind, name, table_raw)
    except ConfigError as exc:
        raise ConfigError(f"{p}: {exc}") from None
