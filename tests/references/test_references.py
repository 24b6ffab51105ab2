"""Reference generators: derivatives consistent (central differences), smooth, paper values."""

from __future__ import annotations

import math

import pytest

from uamctl.references.attitude_sinusoid import AttitudeSinusoid
from uamctl.references.base import PositionTrajectory
from uamctl.references.hover import HoverTrajectory
from uamctl.references.spiral import SpiralTrajectory
from uamctl.references.square import SquareParams, SquareTrajectory
from uamctl.references.waypoints import WaypointFileError, load_waypoints, parse_waypoints

H = 1e-5


def _check_derivatives(traj, times, tol=1e-5):
    for t in times:
        r0, rm, rp = traj.sample(t), traj.sample(t - H), traj.sample(t + H)
        for i in range(3):
            v_fd = (rp.position_ned_m[i] - rm.position_ned_m[i]) / (2 * H)
            a_fd = (rp.velocity_ned_m_s[i] - rm.velocity_ned_m_s[i]) / (2 * H)
            assert r0.velocity_ned_m_s[i] == pytest.approx(v_fd, abs=tol)
            assert r0.acceleration_ned_m_s2[i] == pytest.approx(a_fd, abs=tol)


def test_hover():
    traj = HoverTrajectory()
    assert isinstance(traj, PositionTrajectory)
    r = traj.sample(123.0)
    assert r.position_ned_m == (0.0, 0.0, -2.0) and r.velocity_ned_m_s == (0.0, 0.0, 0.0)


def test_square_seed000_geometry_and_smoothness():
    traj = SquareTrajectory()
    assert isinstance(traj, PositionTrajectory)
    side = traj.params.side_time_s
    corners = [traj.sample(k * side).position_ned_m for k in range(5)]
    assert corners == [(0.0, 0.0, -2.0), (2.0, 0.0, -2.0), (2.0, 2.0, -2.0), (0.0, 2.0, -2.0), (0.0, 0.0, -2.0)]
    for k in range(5):  # at rest at the corners: velocity and acceleration continuous through them
        r = traj.sample(k * side)
        assert r.velocity_ned_m_s == pytest.approx((0, 0, 0), abs=1e-12)
        assert r.acceleration_ned_m_s2 == pytest.approx((0, 0, 0), abs=1e-12)
    _check_derivatives(traj, [0.3, 2.9, 6.0 + 1e-3, 7.7, 13.1, 20.0, 23.99])
    # on the square: every point lies on one of its sides
    for t in [i * 0.37 for i in range(65)]:
        x, y, z = traj.sample(t).position_ned_m
        assert z == -2.0
        assert min(abs(x), abs(x - 2.0), abs(y), abs(y - 2.0)) < 1e-12
    # peak speed of a quintic: 1.875·L/T
    assert max(math.hypot(*traj.sample(t).velocity_ned_m_s[:2]) for t in [3.0, 9.0]) == pytest.approx(1.875 * 2.0 / side)


def test_square_with_climb_and_laps():
    traj = SquareTrajectory(SquareParams(climb_time_s=4.0, laps=2))
    assert traj.duration_s == pytest.approx(4.0 + 8 * traj.params.side_time_s)
    assert traj.sample(0.0).position_ned_m == (0.0, 0.0, 0.0)
    assert traj.sample(4.0).position_ned_m == pytest.approx((0.0, 0.0, -2.0))
    assert traj.sample(1e6).position_ned_m == (0.0, 0.0, -2.0)
    _check_derivatives(traj, [1.0, 2.0, 3.5])


def test_spiral_starts_at_rest_and_is_consistent():
    traj = SpiralTrajectory()
    r = traj.sample(0.0)
    assert r.position_ned_m == pytest.approx((0.0, 0.0, -2.0))
    assert r.velocity_ned_m_s == pytest.approx((0.0, 0.0, 0.0)) and r.acceleration_ned_m_s2 == pytest.approx((0.0, 0.0, 0.0))
    _check_derivatives(traj, [0.5, 2.0, 3.999, 4.001, 10.0, 30.0])
    p = traj.params
    for t in (10.0, 20.0):
        x, y, z = traj.sample(t).position_ned_m
        assert math.hypot(x + p.radius_m, y) == pytest.approx(p.radius_m)  # on the circle
        assert traj.sample(t).velocity_ned_m_s[2] == pytest.approx(-p.climb_rate_m_s)
        assert math.hypot(*traj.sample(t).velocity_ned_m_s[:2]) == pytest.approx(p.radius_m * p.angular_rate_rad_s)


def test_attitude_sinusoid_seed001_values_and_derivatives():
    ref = AttitudeSinusoid()
    t = 12.0
    th, dth, ddth = ref.euler(t)
    assert th == pytest.approx((math.radians(10 * math.sin(0.96)), math.radians(-10 * math.sin(0.96)), math.radians(-7.5 * math.cos(0.96))))
    a, b = ref.euler(t - H), ref.euler(t + H)
    for i in range(3):
        assert dth[i] == pytest.approx((b[0][i] - a[0][i]) / (2 * H), rel=1e-6)
        assert ddth[i] == pytest.approx((b[1][i] - a[1][i]) / (2 * H), rel=1e-5)
    r = ref.sample(t)
    assert r.euler_rad == th and r.q_wxyz == pytest.approx(ref.sample(t).q_wxyz)


CSV = """# pick and place
t,x,y,z,yaw,shoulder,elbow,wrist
0,0,0,-2,3.0,0,1.45,-2.4

2,1,0,-2,-3.0,0,0.8,-1.2
5,1,1,-2.5,-3.0,0.5,0.8,-1.2
"""


@pytest.mark.parametrize("interp", ["stop", "spline"])
def test_waypoints_pass_through_and_are_consistent(interp):
    traj = parse_waypoints(CSV, "pp.csv", interp)
    assert traj.joint_names == ("shoulder", "elbow", "wrist")
    s = traj.sample_all(2.0)
    assert s.position.position_ned_m == pytest.approx((1.0, 0.0, -2.0))
    assert s.joint_position_rad == pytest.approx((0.0, 0.8, -1.2))
    # yaw unwrapped: 3.0 → −3.0 is a +0.28 rad turn, not −6
    assert s.position.yaw_rad == pytest.approx(-3.0 + 2 * math.pi)
    assert traj.sample(-1.0).position_ned_m == (0.0, 0.0, -2.0) and traj.sample(9.0).velocity_ned_m_s == (0.0, 0.0, 0.0)
    _check_derivatives(traj, [0.5, 1.5, 3.0, 4.9], tol=1e-4)
    if interp == "stop":
        assert s.position.velocity_ned_m_s == pytest.approx((0.0, 0.0, 0.0))
        xs = [traj.sample(t / 10).position_ned_m[0] for t in range(0, 21)]
        assert all(0.0 <= x <= 1.0 for x in xs)  # no overshoot between waypoints
    else:
        assert traj.sample(0.0).velocity_ned_m_s == pytest.approx((0.0, 0.0, 0.0))  # clamped ends


@pytest.mark.parametrize("text, match", [
    ("", r"no header"),
    ("t,x,y,yaw,z\n0,0,0,0,0\n1,0,0,0,0\n", r"w\.csv:1: header must start with t,x,y,z,yaw"),
    ("t,x,y,z,yaw\n0,0,0,0,0\n", r"w\.csv:1: need at least two waypoints"),
    ("t,x,y,z,yaw\n0,0,0,0,0\n1,0,0,0\n", r"w\.csv:3: expected 5 values"),
    ("t,x,y,z,yaw\n0,0,0,0,0\n\n1,0,abc,0,0\n", r"w\.csv:4: column y: 'abc' is not a number"),
    ("t,x,y,z,yaw\n0,0,0,0,0\n1,0,nan,0,0\n", r"w\.csv:3: column y: 'nan' is not finite"),
    ("t,x,y,z,yaw\n0,0,0,0,0\n0,1,0,0,0\n", r"w\.csv:3: t = 0.0 s does not increase"),
    ("t,x,y,z,yaw,a,a\n0,0,0,0,0,0,0\n1,0,0,0,0,0,0\n", r"duplicate joint column"),
])
def test_waypoint_errors_name_the_line(text, match):
    with pytest.raises(WaypointFileError, match=match):
        parse_waypoints(text, "w.csv")


def test_waypoint_file_io(tmp_path):
    f = tmp_path / "w.csv"
    f.write_text(CSV)
    assert load_waypoints(f).duration_s == 5.0
    with pytest.raises(WaypointFileError, match="cannot read"):
        load_waypoints(tmp_path / "missing.csv")
    f.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(WaypointFileError):
        load_waypoints(f)
