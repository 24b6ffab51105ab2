"""One contract for every law of a kind: zero in / zero out, finite for every finite input,
reset restores, status fields present, gains from TOML with unknown keys rejected."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from uamctl.config.schema import ConfigError
from uamctl.control.registry import (
    ATTITUDE_LAWS,
    POSITION_LAWS,
    load_gains_file,
    make_attitude_law,
    make_position_law,
)
from uamctl.control.rotation import quat_from_euler, quat_normalize
from uamctl.control.types import (
    AttitudeLaw,
    AttitudeReference,
    AttitudeState,
    LawStatus,
    PositionLaw,
    PositionReference,
    TranslationalState,
)

POS = sorted(POSITION_LAWS)
ATT = sorted(ATTITUDE_LAWS)
STATUS_FIELDS = {f.name for f in dataclasses.fields(LawStatus)}

big = st.floats(allow_nan=False, allow_infinity=False)  # the whole finite range, 1.8e308 included
vec = st.tuples(big, big, big)
small = st.floats(min_value=-50.0, max_value=50.0, allow_nan=False)
dt = st.one_of(st.just(0.0), st.floats(min_value=1e-6, max_value=0.1), st.floats(min_value=0.0, allow_infinity=False))


def test_registry_names():
    assert POS == ["ftsmc", "gftsmc", "pid", "smc"]
    assert ATT == ["bsc", "ibssmc", "iohtc", "pid", "ttc"]


@pytest.mark.parametrize("name", POS)
def test_position_zero_in_zero_out_and_status(name):
    law = make_position_law(name)
    assert isinstance(law, PositionLaw)
    for _ in range(5):
        cmd = law.update(TranslationalState((1.0, -2.0, -3.0), (0.0, 0.0, 0.0)), PositionReference((1.0, -2.0, -3.0)), 0.004)
        assert cmd.acceleration_ned_m_s2 == (0.0, 0.0, 0.0)
        assert cmd.saturated == (False, False, False)
    st_ = law.status()
    assert isinstance(st_, LawStatus) and {f.name for f in dataclasses.fields(st_)} == STATUS_FIELDS
    assert st_.updates == 5


@pytest.mark.parametrize("name", POS)
def test_position_feedforward_passes_through_at_zero_error(name):
    law = make_position_law(name)
    cmd = law.update(
        TranslationalState((0.0, 0.0, -2.0), (1.0, 0.5, 0.0), (0.2, 0.0, -0.3)),
        PositionReference((0.0, 0.0, -2.0), (1.0, 0.5, 0.0), (0.5, -0.25, 0.1)),
        0.004,
    )
    assert cmd.acceleration_ned_m_s2 == pytest.approx((0.3, -0.25, 0.4), abs=1e-12)


@pytest.mark.parametrize("name", POS)
def test_position_reset_restores(name):
    law = make_position_law(name)
    ref = PositionReference((0.0, 0.0, -2.0))
    probe = TranslationalState((0.3, 0.1, -1.5), (0.2, 0.0, 0.1))
    first = law.update(probe, ref, 0.004)
    for i in range(300):
        law.update(TranslationalState((5.0 + i, 2.0, 0.0), (1.0, 0.0, 0.0)), ref, 0.004)
    law.reset()
    assert law.status() == LawStatus(adaptive_gain=law.status().adaptive_gain)
    assert law.update(probe, ref, 0.004) == first


@pytest.mark.parametrize("name", POS)
@settings(max_examples=60, deadline=None)
@given(p=vec, v=vec, rp=vec, rv=vec, ra=vec, d=vec, h=dt)
def test_position_finite_and_within_limits(name, p, v, rp, rv, ra, d, h):
    law = make_position_law(name)
    lim = law.gains.limits
    for _ in range(2):
        cmd = law.update(TranslationalState(p, v, d), PositionReference(rp, rv, ra, 0.0, 0.0), h)
        ax, ay, az = cmd.acceleration_ned_m_s2
        assert all(math.isfinite(x) for x in (ax, ay, az))
        assert math.hypot(ax, ay) <= lim.horizontal_m_s2 * (1 + 1e-12)
        assert -lim.up_m_s2 <= az <= lim.down_m_s2
    # the persistent state stays finite (diagnostics like s may overflow to ±inf at 1e308 inputs)
    assert all(math.isfinite(x) for x in law.status().integral + law.status().adaptive_gain)


@pytest.mark.parametrize("name", POS)
def test_position_degenerate_inputs(name):
    law = make_position_law(name)
    nan = float("nan")
    inf = float("inf")
    for bad in ((nan, 0.0, 0.0), (inf, -inf, 0.0)):
        cmd = law.update(TranslationalState(bad, (0.0, 0.0, 0.0)), PositionReference((0.0, 0.0, 0.0)), 0.004)
        assert all(math.isfinite(x) for x in cmd.acceleration_ned_m_s2)
        if bad[0] != bad[0]:
            assert cmd.saturated[0]  # a NaN axis is replaced and reported
    # and the law recovers: the next good sample is a normal one
    cmd = law.update(TranslationalState((0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), PositionReference((0.0, 0.0, 0.0)), 0.004)
    assert all(math.isfinite(x) for x in cmd.acceleration_ned_m_s2)
    assert law.status().integral == pytest.approx((0.0, 0.0, 0.0), abs=1e-9)


# ---------------------------------------------------------------- attitude laws


def _attitude_law(name, form):
    """The law with ``plant.error_form = form``; None where the law refuses the form (PX4's PID
    takes only its own quaternion error: asserted refused, not silently ignored)."""
    if name == "pid" and form != "quaternion":
        with pytest.raises(ConfigError, match="error_form"):
            make_attitude_law(name, {"plant": {"error_form": form}})
        return None
    return make_attitude_law(name, {"plant": {"error_form": form}})


@pytest.mark.parametrize("name", ATT)
@pytest.mark.parametrize("form", ["quaternion", "euler"])
def test_attitude_zero_in_zero_out_and_status(name, form):
    law = _attitude_law(name, form)
    if law is None:
        return
    assert isinstance(law, AttitudeLaw)
    q = quat_from_euler(0.2, -0.1, 1.0)
    for _ in range(5):
        cmd = law.update(AttitudeState(q, (0.0, 0.0, 0.0)), AttitudeReference(q), 0.004)
        assert cmd.torque_frd_nm == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
        assert cmd.angular_acceleration_frd_rad_s2 == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    st_ = law.status()
    assert isinstance(st_, LawStatus) and {f.name for f in dataclasses.fields(st_)} == STATUS_FIELDS
    assert st_.updates == 5


@pytest.mark.parametrize("name", ATT)
def test_attitude_restoring_sign_on_every_axis(name):
    # a positive error on each axis must give a negative torque on that axis
    for axis in range(3):
        law = make_attitude_law(name)
        e = [0.0, 0.0, 0.0]
        e[axis] = 0.2
        cmd = law.update(AttitudeState(quat_from_euler(*e), (0.0, 0.0, 0.0)), AttitudeReference((1.0, 0.0, 0.0, 0.0)), 0.004)
        assert cmd.torque_frd_nm[axis] < 0.0
        for other in {0, 1, 2} - {axis}:
            assert abs(cmd.torque_frd_nm[other]) < 1e-9


@pytest.mark.parametrize("name", ATT)
def test_attitude_reset_restores(name):
    law = make_attitude_law(name)
    ref = AttitudeReference(quat_from_euler(0.1, 0.0, 0.0))
    probe = AttitudeState(quat_from_euler(0.0, 0.05, 0.0), (0.1, 0.0, -0.2))
    first = law.update(probe, ref, 0.004)
    for _ in range(300):
        law.update(AttitudeState(quat_from_euler(1.0, -0.5, 2.0), (1.0, 0.0, 0.0)), ref, 0.004)
    law.reset()
    assert law.status() == LawStatus()
    assert law.update(probe, ref, 0.004) == first


quat = st.tuples(small, small, small, small).filter(lambda q: sum(x * x for x in q) > 1e-6)


@pytest.mark.parametrize("name", ATT)
@pytest.mark.parametrize("form", ["quaternion", "euler"])
@settings(max_examples=40, deadline=None)
@given(q=quat, qd=quat, w=vec, wd=vec, ad=vec, d=vec, h=dt)
def test_attitude_finite_and_within_limits(name, form, q, qd, w, wd, ad, d, h):
    law = _attitude_law(name, form)
    if law is None:
        return
    mt = law.gains.plant.max_torque_nm
    j = law.gains.plant.inertia_kg_m2
    for _ in range(2):
        cmd = law.update(AttitudeState(q, w, d), AttitudeReference(qd, wd, ad), h)
        for i in range(3):
            assert math.isfinite(cmd.torque_frd_nm[i]) and abs(cmd.torque_frd_nm[i]) <= mt[i]
            assert cmd.angular_acceleration_frd_rad_s2[i] == pytest.approx(cmd.torque_frd_nm[i] / j[i])
    assert all(math.isfinite(x) for x in law.status().integral)


@pytest.mark.parametrize("name", ATT)
def test_attitude_degenerate_inputs(name):
    law = make_attitude_law(name)
    nan = float("nan")
    for q, w in (((0.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), ((1.0, 0.0, 0.0, 0.0), (nan, 0.0, 0.0)),
                 ((nan, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0)), (quat_from_euler(0.0, math.pi / 2, 0.0), (0.0, 0.0, 0.0))):
        cmd = law.update(AttitudeState(q, w), AttitudeReference((1.0, 0.0, 0.0, 0.0)), 0.004)
        assert all(math.isfinite(x) for x in cmd.torque_frd_nm)
    assert all(math.isfinite(x) for x in law.status().integral)


# ---------------------------------------------------------------- gains from TOML


def test_gains_from_toml_file(tmp_path):
    f = tmp_path / "gains.toml"
    f.write_text("[position.gftsmc]\nalpha = 2.0\n[position.gftsmc.limits]\nup_m_s2 = 3.0\n[attitude.iohtc]\nk1 = [40.0, 40.0, 10.0]\n")
    g = load_gains_file(f, "position", "gftsmc")
    assert (g.alpha, g.limits.up_m_s2, g.beta) == (2.0, 3.0, 0.6)
    assert make_position_law("gftsmc", g).gains.alpha == 2.0
    assert load_gains_file(f, "attitude", "iohtc").k1 == (40.0, 40.0, 10.0)
    assert load_gains_file(f, "attitude", "ttc").k1 == (39.7, 39.7, 9.9)  # no table: defaults
    f.write_text("[position.gftsmc]\nalpah = 2.0\n")
    with pytest.raises(ConfigError, match=r"unknown key position\.gftsmc\.alpah"):
        load_gains_file(f, "position", "gftsmc")
    f.write_text("[position.gftsm]\nalpha = 2.0\n")
    with pytest.raises(ConfigError, match=r"unknown position law \[position\.gftsm\]"):
        load_gains_file(f, "position", "gftsmc")
    f.write_text("[position.gftsmc]\nq = 4\n")
    with pytest.raises(ConfigError, match="odd"):
        load_gains_file(f, "position", "gftsmc")
    f.write_text("[position]\ngftsmc = 3\n")
    with pytest.raises(ConfigError, match=r"\[position\.gftsmc\] must be a table"):
        load_gains_file(f, "position", "gftsmc")
    f.write_text("[position.gftsmc\n")
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_gains_file(f, "position", "gftsmc")
    with pytest.raises(ConfigError, match="cannot read"):
        load_gains_file(tmp_path / "nope.toml", "position", "gftsmc")
    with pytest.raises(ConfigError, match="unknown attitude law 'lqr'"):
        make_attitude_law("lqr")


def test_quaternion_input_need_not_be_normalized():
    law = make_attitude_law("iohtc")
    q = quat_from_euler(0.3, 0.0, 0.0)
    a = law.update(AttitudeState(q, (0.0, 0.0, 0.0)), AttitudeReference((1.0, 0.0, 0.0, 0.0)), 0.004)
    law.reset()
    b = law.update(AttitudeState(tuple(3.0 * x for x in q), (0.0, 0.0, 0.0)), AttitudeReference((2.0, 0.0, 0.0, 0.0)), 0.004)
    assert a.torque_frd_nm == pytest.approx(b.torque_frd_nm)
    assert quat_normalize((0.0, 0.0, 0.0, 0.0)) == (1.0, 0.0, 0.0, 0.0)


def test_pid_attitude_refuses_the_euler_error_form_it_cannot_honour():
    # declared-but-ignored is a defect: PX4's PID has its own quaternion error, so 'euler' is refused
    with pytest.raises(ConfigError, match="attitude.pid.plant.error_form = 'euler'"):
        make_attitude_law("pid", {"plant": {"error_form": "euler"}})
    assert make_attitude_law("pid", {"plant": {"error_form": "quaternion"}}).gains.plant.error_form == "quaternion"
