"""A logged topic declared once: its ULog format string, its binary layout, its packer.

A :class:`TopicSchema` is the ULog ``F`` message of one topic plus a precompiled ``struct`` that
packs a record. ``uint64_t timestamp`` (µs) is always the first field, as PX4 and Flight Review
expect; the other fields are ULog basic types, scalars or fixed arrays. Array fields appear in
readers as ``name[0]``, ``name[1]``... (pyulog's flattening, which ours follows).
"""

from __future__ import annotations

import dataclasses
import re
import struct
import typing
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from uamctl.logs.ulog_format import BASIC_TYPES

_NAME_RE = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True, slots=True)
class FieldSpec:
    """One field: a ULog basic type, a name, and an array length (0 = scalar)."""

    type_name: str
    name: str
    count: int = 0

    def __post_init__(self) -> None:
        if self.type_name not in BASIC_TYPES:
            raise ValueError(f"field {self.name}: {self.type_name!r} is not a ULog basic type")
        if not _NAME_RE.match(self.name) or self.name == "timestamp":
            raise ValueError(f"field name {self.name!r} is not a valid (non-timestamp) identifier")
        if not 0 <= self.count <= 4096:
            raise ValueError(f"field {self.name}: array length {self.count} out of range")
        if self.type_name == "char" and self.count == 0:
            raise ValueError(f"field {self.name}: char fields must be arrays (char[N])")

    @property
    def ulog_type(self) -> str:
        return f"{self.type_name}[{self.count}]" if self.count else self.type_name

    @property
    def size(self) -> int:
        return BASIC_TYPES[self.type_name][1] * max(self.count, 1)


@dataclass(frozen=True, slots=True)
class TopicSchema:
    """A topic's name and fields (the timestamp is implicit and first)."""

    name: str
    fields: tuple[FieldSpec, ...]
    doc: str = ""
    # Bytes of trailing padding PX4's struct has: declared in the format (``uint8_t[N] _padding0``)
    # but not logged, as PX4's logger writes its topics (readers accept the shorter record).
    trailing_padding: int = 0
    _struct: struct.Struct = field(init=False, repr=False, compare=False)
    _arrays: tuple[int, ...] = field(init=False, repr=False, compare=False)
    _counts: tuple[int, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not _NAME_RE.match(self.name):
            raise ValueError(f"topic name {self.name!r} is not a valid identifier")
        names = [f.name for f in self.fields]
        if len(set(names)) != len(names):
            raise ValueError(f"topic {self.name}: duplicate field names")
        if not 0 <= self.trailing_padding < 8:
            raise ValueError(f"topic {self.name}: trailing padding {self.trailing_padding} must be 0..7 bytes")
        codes = ["<Q"]
        for f in self.fields:
            code = BASIC_TYPES[f.type_name][0]
            if f.type_name == "char":
                codes.append(f"{f.count}s")
            else:
                codes.append(f"{f.count}{code}" if f.count else code)
        object.__setattr__(self, "_struct", struct.Struct("".join(codes)))
        object.__setattr__(
            self, "_arrays", tuple(i for i, f in enumerate(self.fields) if f.count and f.type_name != "char")
        )
        # per field: array length to flatten (0 = scalar or char string, packed as one value)
        object.__setattr__(self, "_counts", tuple(0 if f.type_name == "char" else f.count for f in self.fields))

    @property
    def format_string(self) -> str:
        """The payload of the ULog ``F`` message."""
        body = "".join(f"{f.ulog_type} {f.name};" for f in self.fields)
        if self.trailing_padding:
            body += f"uint8_t[{self.trailing_padding}] _padding0;"
        return f"{self.name}:uint64_t timestamp;{body}"

    @property
    def size(self) -> int:
        """Bytes of one record (timestamp included)."""
        return self._struct.size

    def flat_field_names(self) -> list[str]:
        """Column names as readers show them (``timestamp``, ``q[0]`` ...)."""
        out = ["timestamp"]
        for f in self.fields:
            if f.count and f.type_name != "char":
                out.extend(f"{f.name}[{i}]" for i in range(f.count))
            else:
                out.append(f.name)
        return out

    @property
    def struct_format(self) -> str:
        """The record's ``struct`` format (little endian, timestamp first, arrays as counts)."""
        return self._struct.format

    def flatten(self, timestamp_us: int, values: Sequence[Any]) -> list[Any]:
        """``[timestamp, *fields]`` with each array field's elements in its place: the values
        :attr:`struct_format` packs. ``values`` holds one entry per field (a sequence for arrays).

        Raises ``ValueError`` naming the topic and field when an array has the wrong length."""
        if len(values) != len(self.fields):
            raise ValueError(f"{self.name}: expected {len(self.fields)} values, got {len(values)}")
        if not self._arrays:
            return [timestamp_us, *values]
        flat: list[Any] = [timestamp_us]
        for v, n in zip(values, self._counts, strict=True):
            if n:
                if len(v) != n:
                    name = self.fields[self._counts.index(n)].name
                    raise ValueError(f"{self.name}: array field (e.g. {name}) expected {n} values, got {len(v)}")
                flat.extend(v)
            else:
                flat.append(v)
        return flat

    def flatten_object(self, timestamp_us: int, obj: Any) -> list[Any]:
        """:meth:`flatten` of the attributes of ``obj`` named like the fields (a law's status)."""
        try:
            values = [getattr(obj, f.name) for f in self.fields]
        except AttributeError as exc:
            raise ValueError(f"{self.name}: record object lacks a field ({exc})") from None
        return self.flatten(timestamp_us, values)

    def pack(self, timestamp_us: int, values: Sequence[Any]) -> bytes:
        """Pack one record; ``values`` holds one entry per field (a sequence for arrays).

        Raises ``ValueError`` naming the topic and field when a value does not fit its type:
        a wrong record is a bug in the caller.
        """
        flat = self.flatten(timestamp_us, values)
        try:
            return self._struct.pack(*flat)
        except struct.error as exc:
            raise ValueError(f"{self.name}: a value does not fit its field type ({exc})") from None

    def pack_object(self, timestamp_us: int, obj: Any) -> bytes:
        """Pack the attributes of ``obj`` named like the fields (a dataclass of the law's status)."""
        flat = self.flatten_object(timestamp_us, obj)
        try:
            return self._struct.pack(*flat)
        except struct.error as exc:
            raise ValueError(f"{self.name}: a value does not fit its field type ({exc})") from None


def topic(name: str, *fields: tuple[str, str] | tuple[str, str, int], doc: str = "") -> TopicSchema:
    """Shorthand: ``topic("uam_x", ("float", "a"), ("float", "q", 4))``."""
    return TopicSchema(name, tuple(FieldSpec(*f) for f in fields), doc=doc)


_PY_TO_ULOG = {float: "float", int: "int32_t", bool: "bool"}


def schema_from_dataclass(name: str, cls: type, doc: str = "") -> TopicSchema:
    """Derive a schema from a dataclass whose fields are float/int/bool or fixed tuples of them.

    Lets a law's ``status()`` dataclass be logged without restating its fields. Floats are
    logged as ``float`` (32-bit, what PX4 logs), ints as ``int32_t``.
    """
    if not dataclasses.is_dataclass(cls):
        raise TypeError(f"{cls!r} is not a dataclass")
    hints = typing.get_type_hints(cls)
    specs = []
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        if f.name == "timestamp":
            continue
        if tp in _PY_TO_ULOG:
            specs.append(FieldSpec(_PY_TO_ULOG[tp], f.name))
            continue
        if typing.get_origin(tp) is tuple:
            args = typing.get_args(tp)
            if args and Ellipsis not in args and len(set(args)) == 1 and args[0] in _PY_TO_ULOG:
                specs.append(FieldSpec(_PY_TO_ULOG[args[0]], f.name, len(args)))
                continue
        raise TypeError(f"{cls.__name__}.{f.name}: type {tp!r} cannot be logged (use float/int/bool or fixed tuples)")
    return TopicSchema(name, tuple(specs), doc=doc)
