"""Replay on the real public logs (nobody here wrote them), whole, cut short and damaged."""

from __future__ import annotations

import json

import numpy as np
import pytest
from pymavlink import mavutil  # tests only: an independent table of ArduPlane mode numbers

from uamctl.cli.main import main
from uamctl.logs.tlog import read_tlog
from uamctl.replay import ardupilot_modes
from uamctl.replay.extract_tlog import from_tlog
from uamctl.replay.pipeline import ReplayError, load_flight, replay, resolve_laws


def test_px4_ulog_modes_state_and_setpoints(px4_ulog) -> None:
    f = load_flight(px4_ulog)
    assert f.source == "px4-ulog" and f.autopilot == "PX4 v1.15.0-dev"
    assert [(m.name, m.armed) for m in f.modes] == [
        ("AUTO_LOITER", False), ("AUTO_TAKEOFF", True), ("AUTO_LOITER", True), ("AUTO_RTL", True), ("AUTO_LOITER", False)]
    assert f.time_origin_is_unix and any("UNIX epoch" in n for n in f.notes)
    assert len(f.position) == 313 and len(f.attitude) == 622 and len(f.angular_velocity) == 1558
    assert f.duration_s == pytest.approx(31.36, abs=0.01)
    # takeoff: the vehicle climbs to the highest altitude setpoint PX4 gave (2.19 m above origin)
    armed = f.armed_at(f.position.t_s)
    sp_z = f.position_setpoint.values[:, 2]
    assert -np.nanmin(sp_z) == pytest.approx(2.19, abs=0.01)
    assert -f.position.values[armed, 2].min() == pytest.approx(-np.nanmin(sp_z), abs=0.05)
    assert any("velocity-controlled takeoff" in n for n in f.notes)


def test_px4_ulog_replay_with_registry_laws(px4_ulog) -> None:
    r = replay(load_flight(px4_ulog), resolve_laws(["gftsmc", "iohtc", "pid"]))
    pos = r.tracking["position_m"]
    assert pos["x"]["rms"] < 0.05 and pos["y"]["rms"] < 0.05      # PX4 holds x/y within centimetres
    assert 0.05 < pos["z"]["rms"] < 0.5                              # the climb lags its setpoint
    assert r.tracking["attitude_rad"]["angle"]["rms"] < np.radians(1.0)
    names = [(s["kind"], s["law"]) for s in r.law_summaries]
    assert names == [("position", "gftsmc"), ("attitude", "iohtc"), ("position", "pid"), ("attitude", "pid")]
    for s in r.law_summaries:
        assert s["samples"] > 100 and s["failures"] == 0
    # PX4's own (PID) position law replayed open loop stays close to what PX4 commanded in x/y
    pid = r.law_summaries[2]
    assert max(pid["rms_difference_vs_autopilot_command"][:2]) < 0.1


def test_ardupilot_tlog_modes_by_vehicle_type(ardupilot_tlog) -> None:
    f = from_tlog(read_tlog(ardupilot_tlog))
    assert f.source == "ardupilot-tlog" and f.autopilot == "ArduPlane"
    assert [(m.name, m.armed) for m in f.modes] == [
        ("QLOITER", True), ("CIRCLE", True), ("GUIDED", True), ("QLAND", True), ("QLAND", False)]
    assert f.modes[1].start_s == pytest.approx(39.8, abs=0.5)
    assert any("starts mid-flight" in n for n in f.notes)
    assert any("jumped" in n for n in f.notes)       # the local origin moves at the landing
    # our tables against pymavlink's (independent) ones, for every number both define
    for num, name in mavutil.mode_mapping_apm.items():
        if num in ardupilot_modes.PLANE:
            assert ardupilot_modes.PLANE[num].replace("_", "") == name.replace("_", ""), num
    for num, name in mavutil.mode_mapping_acm.items():
        if num in ardupilot_modes.COPTER:
            assert ardupilot_modes.COPTER[num] == name, num
    # the same custom_mode means different modes on Copter and Plane
    assert ardupilot_modes.mode_name(2, 15) == "AUTOTUNE" and ardupilot_modes.mode_name(1, 15) == "GUIDED"


def test_ardupilot_tlog_replay(ardupilot_tlog) -> None:
    r = replay(load_flight(ardupilot_tlog), resolve_laws(["gftsmc", "iohtc"]))
    assert r.tracking["position_m"]["norm"]["samples"] > 600
    assert set(r.tracking["position_rms_by_mode_m"]) == {"QLOITER", "CIRCLE", "GUIDED", "QLAND"}
    assert all(s["samples"] > 300 and s["failures"] == 0 for s in r.law_summaries)
    json.dumps(r.to_dict(), allow_nan=False)


@pytest.mark.parametrize("fraction", [0.35, 0.8])
def test_px4_ulog_cut_short(px4_ulog, tmp_path, fraction) -> None:
    data = px4_ulog.read_bytes()
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(data[: int(len(data) * fraction)])
    f = load_flight(cut)
    assert any("cut short" in n for n in f.notes)
    assert f.duration_s < 31.36 * fraction + 3
    r = replay(f, resolve_laws(["gftsmc"]))
    assert r.law_summaries[0]["failures"] == 0


def test_damaged_logs_still_replay(px4_ulog, ardupilot_tlog, tmp_path) -> None:
    data = bytearray(px4_ulog.read_bytes())
    data[400_000:400_300] = b"\xaa" * 300
    bad = tmp_path / "bad.ulg"
    bad.write_bytes(bytes(data))
    f = load_flight(bad)
    assert any("corrupted in" in n for n in f.notes)
    assert len(f.position) >= 300
    t = bytearray(ardupilot_tlog.read_bytes())
    t[300_000:300_500] = bytes(500)
    badt = tmp_path / "bad.tlog"
    badt.write_bytes(bytes(t[: len(t) - 77]))
    f2 = load_flight(badt)
    assert any("tlog damaged" in n for n in f2.notes) and any("cut short" in n for n in f2.notes)
    assert len(f2.position) > 790


def test_not_a_log_is_a_clear_error(tmp_path, capsys) -> None:
    p = tmp_path / "notes.txt"
    p.write_text("hello, this is not a flight log\n" * 20)
    with pytest.raises(ReplayError, match="neither a ULog nor a MAVLink tlog"):
        load_flight(p)
    assert main(["replay", str(p)]) == 2
    assert "neither a ULog nor a MAVLink tlog" in capsys.readouterr().err
    assert main(["replay", str(tmp_path / "missing.ulg")]) == 2
    assert "cannot read" in capsys.readouterr().err
    assert main(["replay", str(p), "--law", "nosuchlaw"]) == 2
    assert "unknown law 'nosuchlaw'" in capsys.readouterr().err


def test_cli_replay_writes_plots_and_json(px4_ulog, tmp_path, capsys) -> None:
    out, js = tmp_path / "plots", tmp_path / "r.json"
    assert main(["replay", str(px4_ulog), "--law", "gftsmc", "--law", "attitude:pid", "--out", str(out), "--json", str(js)]) == 0
    text = capsys.readouterr().out
    assert "modes: AUTO_LOITER@0.0s → AUTO_TAKEOFF@15.2s" in text
    assert "law position:gftsmc:" in text and "law attitude:pid:" in text
    d = json.loads(js.read_text())
    assert d["source"] == "px4-ulog" and d["samples"]["attitude"] == 622
    assert [m["mode"] for m in d["modes"]][:2] == ["AUTO_LOITER", "AUTO_TAKEOFF"]
    pngs = sorted(p.name for p in out.iterdir())
    assert pngs == ["attitude.png", "attitude_laws.png", "position.png", "position_laws.png", "tracking_error.png"]
    assert all((out / n).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for n in pngs)
