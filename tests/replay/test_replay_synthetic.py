"""Replay on small logs whose answers are known in closed form (layouts, messy timestamps)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from synthetic_logs import px4_like_log

from uamctl.control.types import AccelerationCommand, LawStatus
from uamctl.logs.ulog_reader import read_ulog
from uamctl.replay.extract_ulog import from_ulog
from uamctl.replay.pipeline import LawSpec, replay


class PLaw:
    """A trivial position law for the pipeline tests: a = −k·e (e = measured − desired)."""

    name = "p"

    def __init__(self, k: float = 2.0) -> None:
        self.k = k
        self.resets = 0
        self._e = (0.0, 0.0, 0.0)

    def reset(self) -> None:
        self.resets += 1

    def update(self, state, reference, dt_s):  # type: ignore[no-untyped-def]
        assert 0 < dt_s <= 0.5
        self._e = tuple(p - r for p, r in zip(state.position_ned_m, reference.position_ned_m, strict=True))
        return AccelerationCommand(tuple(-self.k * e for e in self._e))

    def status(self) -> LawStatus:
        return LawStatus(error=self._e)


def _flight(data: bytes):  # type: ignore[no-untyped-def]
    return from_ulog(read_ulog(data))


def test_constant_error_gives_closed_form_metrics() -> None:
    f = _flight(px4_like_log(error_x_m=0.1, seconds=10.0))
    r = replay(f, [LawSpec("position", "p", PLaw)])
    x = r.tracking["position_m"]["x"]
    # armed from 0 to 9.999 s: 500 samples at 50 Hz, the last sample at 9.98 s
    assert x["samples"] == 500
    assert x["rms"] == pytest.approx(0.1, rel=1e-6)
    assert x["iae"] == pytest.approx(0.1 * 9.98, rel=1e-6)
    assert x["ise"] == pytest.approx(0.01 * 9.98, rel=1e-6)
    assert x["itae"] == pytest.approx(0.1 * 9.98**2 / 2, rel=1e-6)
    assert r.tracking["position_m"]["y"]["rms"] == pytest.approx(0.0, abs=1e-6)
    assert r.tracking["attitude_rad"]["angle"]["rms"] == pytest.approx(0.0, abs=1e-6)
    run = r.laws[0]
    np.testing.assert_allclose(run.command[:, 0], -0.2, rtol=1e-6)
    assert run.resets == 0
    assert r.law_summaries[0]["effort"]["iadu"][0] == pytest.approx(0.0, abs=1e-9)
    assert [m.name for m in f.modes] == ["AUTO_LOITER", "AUTO_LOITER"]
    assert [m.armed for m in f.modes] == [True, False]


def test_old_px4_layout_is_read() -> None:
    f = _flight(px4_like_log(old_layout=True, error_x_m=0.2))
    assert any("pre-1.7 layout" in n for n in f.notes)
    assert any("body rates from vehicle_attitude" in n for n in f.notes)
    np.testing.assert_allclose(f.attitude.values[10], (math.cos(0.25), 0, 0, math.sin(0.25)), atol=1e-6)
    r = replay(f, [LawSpec("position", "p", PLaw)])
    assert r.tracking["position_m"]["x"]["rms"] == pytest.approx(0.2, rel=1e-6)
    assert "attitude_rad" not in r.tracking     # no attitude setpoint in that layout: said so
    assert any("no attitude setpoint logged" in n for n in f.notes)


def test_stray_timestamps_are_dropped_with_notes() -> None:
    f = _flight(px4_like_log(stray=True))
    notes = " | ".join(f.notes)
    assert "1 sample(s) with timestamp 0 ignored" in notes
    assert "stray timestamps" in notes
    assert "going back in time" in notes
    assert len(f.position) == 500
    assert np.all(f.position.values[:, 0] == pytest.approx(1.1))


def test_dropout_resets_the_law_and_is_not_integrated() -> None:
    f = _flight(px4_like_log(gap=(4.0, 2.0), error_x_m=0.1))
    assert any("1 dropout(s), longest 2.02 s" in n for n in f.notes)
    spec_law = PLaw()
    r = replay(f, [LawSpec("position", "p", lambda: spec_law)])
    x = r.tracking["position_m"]["x"]
    # two stretches: 0..3.98 s and 6.0..9.98 s; nothing integrated over the hole
    assert x["iae"] == pytest.approx(0.1 * (3.98 + 3.98), rel=1e-6)
    assert x["covered_s"] == pytest.approx(7.96, rel=1e-6)
    assert r.laws[0].resets == 1 and spec_law.resets == 2   # initial reset + the one at the gap


def test_missing_setpoints_give_a_clear_partial_result() -> None:
    f = _flight(px4_like_log(with_setpoints=False))
    r = replay(f, [LawSpec("position", "p", PLaw)])
    assert "position_m" not in r.tracking
    assert any("no position setpoint logged" in n for n in f.notes)
    assert r.law_summaries[0]["samples"] == 0
    assert "no logged position setpoint" in r.law_summaries[0]["notes"][0]
    assert len(f.position) == 500        # the flown state is still there


def test_law_that_raises_does_not_stop_the_replay() -> None:
    class Broken(PLaw):
        def update(self, state, reference, dt_s):  # type: ignore[no-untyped-def]
            if state.position_ned_m[0] > 0:
                raise ValueError("boom")
            return super().update(state, reference, dt_s)

    r = replay(_flight(px4_like_log()), [LawSpec("position", "broken", Broken)])
    assert r.laws[0].failures == 500
    assert "first: ValueError: boom" in r.law_summaries[0]["notes"][-1]


def test_json_has_no_nan() -> None:
    import json

    r = replay(_flight(px4_like_log(with_setpoints=False)), [LawSpec("position", "p", PLaw)])
    text = json.dumps(r.to_dict(), allow_nan=False)
    assert '"source": "px4-ulog"' in text


def test_logged_reference_mission_follows_the_log() -> None:
    from uamctl.replay.sitl_refly import (
        LEAD_IN_S,
        LoggedReferenceMission,
        ReflyError,
        logged_reference,
    )

    f = _flight(px4_like_log(altitude_m=0.0, seconds=6.0))
    ref, notes = logged_reference(f, max_s=120.0)
    assert any("raised to 0.5 m" in n for n in notes)      # a ground-level reference is lifted
    m = LoggedReferenceMission(ref, takeoff_altitude_m=0.5)
    origin = (10.0, 20.0, 0.0)
    start = m.reference(0.0, origin)
    assert start.position_ned_m == pytest.approx((10.0, 20.0, -0.5))
    mid = m.reference(LEAD_IN_S + 1.0, origin)
    # the log's setpoint (1, 2, 0) relative to its take-off point (1.1, 2, 0): (-0.1, 0, -0.5 raised)
    assert mid.position_ned_m == pytest.approx((9.9, 20.0, -0.5))
    assert mid.yaw_rad == pytest.approx(0.5)
    with pytest.raises(ReflyError, match="no position reference"):
        logged_reference(_flight(px4_like_log(with_setpoints=False)), 120.0)


def test_laws_at_a_fixed_rate_on_interpolated_states() -> None:
    f = _flight(px4_like_log(error_x_m=0.1, seconds=4.0, gap=(2.0, 1.0)))
    r = replay(f, [LawSpec("position", "p", PLaw)], law_rate_hz=250.0)
    run = r.laws[0]
    ran = np.isfinite(run.command[:, 0])
    # 0..1.98 s and 3.0..3.98 s at 250 Hz; nothing invented across the 1 s dropout
    assert abs(int(ran.sum()) - (496 + 246)) <= 1   # ±1: grid points landing exactly on a stretch end
    assert not ran[(run.t_s > 1.98) & (run.t_s < 3.0)].any()
    np.testing.assert_allclose(run.command[ran, 0], -0.2, rtol=1e-6)
    assert run.resets == 1
    assert "run at 250 Hz" in r.law_summaries[0]["notes"][-1]


def test_quaternion_interpolation_aligns_signs() -> None:
    from uamctl.replay.flight import Signal
    from uamctl.replay.open_loop import _interp_quaternions

    c, s = math.cos(0.1), math.sin(0.1)
    att = Signal("q", np.array([0.0, 1.0]), np.array([[c, 0, 0, s], [-c, 0, 0, -s]]), ("qw", "qx", "qy", "qz"))
    q = _interp_quaternions(att, np.array([0.5]), 2.0)
    np.testing.assert_allclose(q[0], (c, 0, 0, s), atol=1e-12)   # not the zero-crossing average
