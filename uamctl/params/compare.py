"""Vehicle parameters vs a parameter file: what differs, what an apply must set, what needs a reboot."""

from __future__ import annotations

from dataclasses import dataclass

from uamctl.params.client import ParamValue, values_equal
from uamctl.params.px4_metadata import ParamType, get_meta, has_param
from uamctl.params.qgc_file import ParamsFile


@dataclass(frozen=True, slots=True)
class ParamDiff:
    name: str
    file_value: int | float
    file_type: ParamType
    vehicle: ParamValue | None     # None: the vehicle has no such parameter
    line_no: int

    @property
    def problem(self) -> str:
        """Why this entry cannot be applied as is ('' if it can)."""
        if self.vehicle is None:
            return "not on the vehicle (wrong firmware or module not built in)"
        if self.vehicle.type is not self.file_type:
            return f"vehicle has type {self.vehicle.type.name}, file says {self.file_type.name}"
        return ""

    @property
    def reboot_required(self) -> bool:
        return has_param(self.name) and get_meta(self.name).reboot_required


def _short(value: int | float, ptype: ParamType) -> str:
    return str(int(value)) if ptype is ParamType.INT32 else f"{float(value):.7g}"


def differences(params_file: ParamsFile, vehicle: dict[str, ParamValue]) -> list[ParamDiff]:
    """Entries of the file whose value (or type, or existence) differs on the vehicle."""
    out = []
    for e in params_file.entries:
        have = vehicle.get(e.name)
        if have is not None and have.type is e.type and values_equal(have.value, e.value, e.type):
            continue
        out.append(ParamDiff(e.name, e.value, e.type, have, e.line_no))
    return out


def diff_line(d: ParamDiff) -> str:
    if d.problem:
        return f"  {d.name:<16}  line {d.line_no}: {d.problem}"
    v = d.vehicle
    assert v is not None
    return f"  {d.name:<16}  vehicle {_short(v.value, v.type):>12}  file {_short(d.file_value, d.file_type):>12}"
