"""A PX4 tlog (as QGC records it) built frame by frame: PX4 mode names, setpoints, closed-form errors."""

from __future__ import annotations

import io
import math

import pytest

from uamctl.logs.tlog import TlogWriter, read_tlog
from uamctl.mavlink import px4_modes
from uamctl.mavlink.codec import MavCodec, message_class
from uamctl.replay.extract_tlog import from_tlog
from uamctl.replay.pipeline import replay

T0_US = 1_700_000_000_000_000


def _px4_tlog() -> bytes:
    px4, gcs = MavCodec(1, 1), MavCodec(255, 190)
    buf = io.BytesIO()
    w = TlogWriter(buf)
    loiter = px4_modes.custom_mode_from_name("AUTO.LOITER")
    offboard = px4_modes.custom_mode_from_name("OFFBOARD")
    for k in range(400):                       # 20 s at 20 Hz
        boot_ms = 50_000 + 50 * k
        ts = T0_US + k * 50_000 + 7_000        # the GCS receives 7 ms later
        if k % 20 == 0:
            mode = loiter if k < 100 else offboard
            base = 157 if k < 100 else 129     # custom mode + armed (+ other bits)
            w.write(ts, px4.encode(message_class("HEARTBEAT")(2, 12, base, mode, 4, 3)))
            w.write(ts, gcs.encode(message_class("HEARTBEAT")(6, 8, 0, 0, 4, 3)))   # the GCS's own: ignored
        w.write(ts, px4.encode(message_class("LOCAL_POSITION_NED")(boot_ms, 0.25, -1.0, -3.0, 0.0, 0.0, 0.0)))
        w.write(ts, px4.encode(message_class("ATTITUDE")(boot_ms, 0.05, 0.0, 1.0, 0.0, 0.0, 0.0)))
        # x, y, z set; velocity/acceleration ignored (type_mask bits 3..8), yaw set
        w.write(ts, px4.encode(message_class("POSITION_TARGET_LOCAL_NED")(boot_ms, 1, 0b0000_0001_1111_1000, 0.0, -1.0, -3.0,
                                                                          0, 0, 0, 0, 0, 0, 1.0, 0.0)))
        q = (math.cos(0.5), 0.0, 0.0, math.sin(0.5))
        w.write(ts, px4.encode(message_class("ATTITUDE_TARGET")(boot_ms, 0, list(q), 0.0, 0.0, 0.0, 0.5)))
    return buf.getvalue()


def test_px4_tlog_is_replayed() -> None:
    f = from_tlog(read_tlog(_px4_tlog()))
    assert f.source == "px4-tlog" and f.autopilot == "PX4"
    assert [(m.name, m.armed) for m in f.modes] == [("AUTO.LOITER", True), ("OFFBOARD", True)]
    # placed on the autopilot clock: the time_boot_ms of the last timed message before it (k = 99)
    assert f.modes[1].start_s == pytest.approx(4.95, abs=1e-6)
    assert len(f.position) == 400 and f.duration_s == pytest.approx(19.95)
    assert math.isnan(f.position_setpoint.values[0, 3])            # masked velocity → NaN
    r = replay(f, [])
    pos = r.tracking["position_m"]
    assert pos["x"]["rms"] == pytest.approx(0.25, rel=1e-6) and pos["y"]["rms"] == pytest.approx(0.0, abs=1e-9)
    assert pos["x"]["iae"] == pytest.approx(0.25 * 19.95, rel=1e-6)
    # attitude: roll 0.05 rad about the same yaw (1.0) as the target → 0.05 rad error about body x
    att = r.tracking["attitude_rad"]
    assert att["roll"]["rms"] == pytest.approx(0.05, rel=1e-4)
    assert att["yaw"]["rms"] == pytest.approx(0.0, abs=1e-6)
    assert r.vehicle_effort["thrust_setpoint_norm"]["peak_abs"] == [pytest.approx(0.5)]


def test_companion_tlog_uses_the_commanded_setpoints() -> None:
    """A tlog recorded on the companion: PX4 streams no targets, the companion's commands are there."""
    px4, app = MavCodec(1, 1), MavCodec(1, 191)
    buf = io.BytesIO()
    w = TlogWriter(buf)
    offboard = px4_modes.custom_mode_from_name("OFFBOARD")
    for k in range(200):
        ts = T0_US + k * 20_000
        if k % 50 == 0:
            w.write(ts, px4.encode(message_class("HEARTBEAT")(2, 12, 129, offboard, 4, 3)))
            w.write(ts, app.encode(message_class("HEARTBEAT")(18, 8, 0, 0, 4, 3)))
        w.write(ts, px4.encode(message_class("LOCAL_POSITION_NED")(10_000 + 20 * k, 0.0, 0.0, -2.1, 0, 0, 0)))
        w.write(ts, px4.encode(message_class("ATTITUDE")(10_000 + 20 * k, 0.0, 0.0, 0.0, 0, 0, 0)))
        # the companion's clock is far from PX4's: must not move the time base
        w.write(ts + 1000, app.encode(message_class("SET_POSITION_TARGET_LOCAL_NED")(
            999_000 + 20 * k, 1, 1, 1, 0b0000_1111_1111_1000, 0.0, 0.0, -2.0, 0, 0, 0, 0, 0, 0, 0.0, 0.0)))
        w.write(ts + 2000, app.encode(message_class("SET_ATTITUDE_TARGET")(
            999_000 + 20 * k, 1, 1, 128, [1, 0, 0, 0], 0.0, 0.1, 0.0, 0.47)))
    f = from_tlog(read_tlog(buf.getvalue()))
    assert [m.name for m in f.modes] == ["OFFBOARD"]
    assert f.duration_s == pytest.approx(3.98)
    assert any("SET_POSITION_TARGET_LOCAL_NED the companion sent" in n for n in f.notes)
    assert f.attitude_setpoint is None and f.rate_setpoint.values[0, 1] == pytest.approx(0.1)
    assert f.thrust_setpoint.values[5, 0] == pytest.approx(0.47)
    r = replay(f, [])
    assert r.tracking["position_m"]["z"]["rms"] == pytest.approx(0.1, rel=1e-5)
