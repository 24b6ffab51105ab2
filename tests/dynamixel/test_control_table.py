"""Control tables against the SDK's bundled .model files (an independent ROBOTIS source)."""

from __future__ import annotations

from pathlib import Path

import dynamixel_easy_sdk
import pytest

from uamctl.dynamixel.control_table import XL330_M288, XL430_W250

MODELS = Path(dynamixel_easy_sdk.__file__).parent / "control_table"


def _sdk_items(fname: str) -> dict[str, tuple[int, int]]:
    out: dict[str, tuple[int, int]] = {}
    section = None
    for line in (MODELS / fname).read_text().splitlines():
        if line.startswith("["):
            section = line
            continue
        if section == "[control table]" and line and line[0].isdigit():
            addr, size, name = line.split("\t")
            out.setdefault(name, (int(addr), int(size)))
    return out


@pytest.mark.parametrize(("table", "fname"), [(XL430_W250, "xl430_w250.model"), (XL330_M288, "xl330_m288.model")])
def test_addresses_and_sizes_match_sdk_model(table, fname):
    sdk = _sdk_items(fname)
    checked = 0
    for name, (addr, size) in sdk.items():
        if name.startswith("Indirect") and (not name[-1].isdigit() or table is XL330_M288):
            continue  # SDK aliases ("Indirect Data Read"); XL330 indirect items not declared
        it = table[name]
        assert (it.address, it.size) == (addr, size), name
        checked += 1
    assert checked >= 44


def test_xl430_specifics():
    t = XL430_W250
    assert t.model_number == 1060
    assert t.at(126).name == "Present Load" and t.at(126).unit == "0.1 %"
    assert t.at(38) is None and t.at(102) is None
    assert (t["Position P Gain"].initial, t["Position I Gain"].initial, t["Position D Gain"].initial) == (640, 0, 4000)
    assert t.baud_code(57600) == 1 and t.baud_code(4_500_000) == 7
    assert t["Goal Position"].encode(-1) == b"\xff\xff\xff\xff"
    assert t["Present Position"].decode(b"\xa6\x00\x00\x00") == 166


def test_xl330_specifics():
    t = XL330_M288
    assert t.model_number == 1200
    assert t.at(126).name == "Present Current"
    assert t["Current Limit"].initial == 1750
    with pytest.raises(ValueError, match="no baud rate"):
        t.baud_code(4_500_000)
