"""The flight log of a SITL flight with the arm moving: every declared topic written, at the
expected counts, no NaN where a value exists, pyulog and our reader agreeing on every number,
and every field Flight Review's standard plots read present (pyulog's PX4ULog derives the
angles as Flight Review does).

The companion flies the lockstep SITL (``sitl.lockstep``: PX4 emulation over encoded MAVLink,
MuJoCo physics, the XL430 emulation through the real Dynamixel master) with the wiring of
``uamctl.flight.runner.fly``: the recorder is the core's sink, gets the arm runner's records and
the loop's timing after every tick.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
import pytest
from pyulog import ULog
from pyulog.px4 import PX4ULog

from sitl.lockstep import Lockstep, LockstepBusClient, drive
from sitl.px4.interface import ManualControl
from uamctl.app_config import FlightConfig
from uamctl.control.types import PositionReference
from uamctl.flight.arm import ArmRunner
from uamctl.flight.core import FlightCore
from uamctl.flight.factory import make_controller
from uamctl.flight.flight_log import FLIGHT_TOPICS, FlightRecorder
from uamctl.flight.types import ArmTarget
from uamctl.logs import px4_topics as P
from uamctl.logs import topics as T
from uamctl.logs.ulog_reader import read_ulog

pytestmark = pytest.mark.slow

POSE_A = (1.0, 1.2, -0.8)
POSE_B = (-1.0, 0.2, 0.6)

# Fields that are NaN by their definition somewhere in a flight (the reason beside each); every
# other field of every topic must be finite in every record.
NAN_ALLOWED = {
    "trajectory_setpoint": {"jerk[0]", "jerk[1]", "jerk[2]"},   # PX4's "not set": no jerk in our references
    # the fields a message does not carry (position targets have no rates, rates no position)
    "uam_command": {"position_ned_m[0]", "position_ned_m[1]", "position_ned_m[2]", "velocity_ned_m_s[0]",
                    "velocity_ned_m_s[1]", "velocity_ned_m_s[2]", "yaw_rad", "yaw_rate_rad_s",
                    "q_wxyz[0]", "q_wxyz[1]", "q_wxyz[2]", "q_wxyz[3]"},   # q: idle on the ground, no law ran
    "uam_estimated_state": {"acceleration_ned_m_s2[0]", "acceleration_ned_m_s2[1]", "acceleration_ned_m_s2[2]",
                            "position_age_s", "attitude_age_s"},   # before the first IMU / state sample
    "uam_link_stats": {"timesync_offset_s", "timesync_rtt_s", "state_age_s", "heartbeat_age_s"},  # before replies
    "battery_status": {"discharged_mah"},   # until PX4's 0.5 Hz BATTERY_STATUS
    "vehicle_local_position": {"ax", "ay", "az", "heading"},   # the first sample, before an attitude/IMU sample
    "vehicle_local_position_setpoint": {"thrust[0]", "thrust[1]", "thrust[2]"},
}


@dataclass
class SwingHover:
    altitude_m: float
    stow: tuple[float, ...]
    name: str = "swing-hover"
    duration_s: float = 7.0

    def reference(self, t_s: float, origin_ned_m: tuple[float, float, float]) -> PositionReference:
        o = origin_ned_m
        return PositionReference((o[0], o[1], o[2] - self.altitude_m), yaw_rad=0.2)

    def arm_target(self, t_s: float) -> ArmTarget:
        if t_s < 1.0 or t_s >= 6.0:
            return ArmTarget(self.stow, t_s >= 3.0)
        return ArmTarget(POSE_A if int(t_s / 1.2) % 2 == 0 else POSE_B, t_s >= 3.0)


class RecordedCore:
    """The runner's wiring in lockstep: the core's tick, its loop timing to the recorder
    (``FixedRateLoop(on_cycle=...)``), the arm every fifth tick (50 Hz) after it."""

    def __init__(self, core: FlightCore, arm: ArmRunner, rec: FlightRecorder, rate_hz: float) -> None:
        self.core, self.arm, self.rec, self.period = core, arm, rec, 1.0 / rate_hz
        self.k = 0
        self.receive_data, self.data_to_send = core.receive_data, core.data_to_send
        self.next_deadline, self.handle_timer = core.next_deadline, core.handle_timer

    def tick(self, now_s: float) -> None:
        c0 = time.perf_counter()
        self.core.tick(now_s, self.arm.sample)
        self.rec.loop(now_s, self.period, time.perf_counter() - c0, 0.0, 0, self.k)
        self.k += 1
        if self.k % 5 == 0:
            drive(self.arm.cycle())


@pytest.fixture(scope="module")
def flown(tmp_path_factory):
    from uamctl.dynamixel.arm_bus import ArmBus
    from uamctl.model.vehicle import load_vehicle

    out = tmp_path_factory.mktemp("flightlog")
    cfg = FlightConfig()
    cfg = replace(cfg, control=replace(cfg.control, takeoff_altitude_m=1.5, takeoff_duration_s=3.0),
                  arm=replace(cfg.arm, max_joint_speed_rad_s=3.0))
    v = load_vehicle()
    with Lockstep(seed=4) as ls:
        # a safety pilot's transmitter on, sticks neutral (throttle centred): RC_CHANNELS streams
        ls.sim.set_rc(ManualControl(0.0, 0.0, 0.0, 0.0, 0.5))
        client = LockstepBusClient(ls.sim.servo_bus, v, lambda: ls.sim.time_s)
        bus = ArmBus.from_vehicle(client, v)
        drive(bus.setup())
        stow = tuple(lk.home_rad for lk in v.arm.links)
        rec = FlightRecorder(out / "f.ulg", out / "f.tlog", 0.0, config=cfg, strict=True,
                             info={"mission": "swing-hover"}).start({"COM_OF_LOSS_T": 0.2})
        core = FlightCore(cfg, SwingHover(1.5, stow), make_controller(cfg), 0.0, sink=rec, stow_joints_rad=stow,
                          vehicle=v, unix_time_s=0.0)
        arm = ArmRunner(bus, cfg.arm, core.arm_target, v, event=rec.event, record=rec.arm)
        ls.run(RecordedCore(core, arm, rec, cfg.control.rate_hz), 45.0, done=lambda: core.manager.terminal)
    stats = rec.close(result="flight succeeded" if core.manager.success else f"flight FAILED: {core.manager.failure}")
    assert core.manager.success, core.manager.failure
    assert stats.dropped == stats.rejected == stats.write_errors == 0, stats.last_error
    return out / "f.ulg", core, arm


def test_every_declared_topic_is_written_at_its_rate(flown) -> None:
    path, core, arm = flown
    u = ULog(str(path))
    counts = {d.name: len(d.data["timestamp"]) for d in u.data_list}
    expected = {t.name for t in FLIGHT_TOPICS} - T.PWM_TOPICS   # the RC topics too: the pilot's RC is on
    missing = sorted(expected - set(counts))
    assert not missing, f"declared but never written in a SITL flight: {missing}"
    for name in T.CONTROL_RATE_TOPICS:          # every control cycle (uam_command: every one that sent)
        n = core.cycles if name != T.COMMAND.name else core.client.setpoints_sent
        assert abs(counts[name] - n) <= 0.02 * n, (name, counts[name], n)
    for name in T.ARM_TOPICS:
        assert abs(counts[name] - arm.stats.cycles) <= 0.02 * arm.stats.cycles, (name, counts[name], arm.stats.cycles)
    law_cycles = counts[T.REFERENCE.name]       # a law ran: take-off, mission, landing hand-over
    assert law_cycles > 250 * (3.0 + 7.0)
    for name in (T.POSITION_LAW.name, T.ATTITUDE_LAW.name):
        assert counts[name] == law_cycles, name
    # the PX4-named topics at PX4's logger rates (P.LOGGER_INTERVAL_US), over the span they exist
    for name, interval_us in P.LOGGER_INTERVAL_US.items():
        ts = u.get_dataset(name).data["timestamp"].astype(np.int64)
        gaps = np.diff(ts)
        # never closer than PX4's interval; the next sample after it (samples come at 50-100 Hz and
        # are received on the 4 ms control grid in lockstep) at most a quarter later
        assert gaps.min() >= interval_us and np.median(gaps) <= 1.25 * interval_us, (name, np.median(gaps))
        assert len(ts) >= 0.75 * (ts[-1] - ts[0]) / interval_us, name
    assert abs(counts[T.LINK_STATS.name] - core.cycles / 250) <= 2           # once a second
    # RC_CHANNELS at PX4's 20 Hz (Onboard set): the neutral sticks, as PX4's manual_control_setpoint has them
    for name in P.LINK_DEPENDENT:
        assert abs(counts[name] - core.cycles / 250 * 20) <= 0.05 * core.cycles / 250 * 20 + 2, (name, counts[name])
    rc = u.get_dataset(P.INPUT_RC.name).data
    assert set(rc["channel_count"].tolist()) == {8} and set(rc["values[2]"].tolist()) == {1500}
    mc = u.get_dataset(P.MANUAL_CONTROL_SETPOINT.name).data
    for axis in ("roll", "pitch", "yaw", "throttle"):
        assert set(mc[axis].tolist()) == {0.0}, axis
    assert mc["valid"].all()
    # PX4's state as seen: the nav_states flown (OFFBOARD, then AUTO.LAND) and armed
    nav = set(u.get_dataset("vehicle_status").data["nav_state"].tolist())
    assert {14, 18} <= nav
    assert 2 in set(u.get_dataset("uam_mode").data["arming_state"].tolist())
    # the arm moved, the gripper closed, both logged
    j = u.get_dataset(T.ARM_JOINTS.name).data
    assert np.ptp(j["position_rad[0]"]) > 1.5 and 1 in set(j["gripper_closed"].tolist())
    s = u.get_dataset(T.SERVO_STATUS.name).data
    assert set(s["servo_id[3]"].tolist()) == {4} and s["answered[0]"].all() and np.isfinite(s["input_voltage_v"]).all()
    # TIMESYNC ran: offset and RTT recorded
    ls = u.get_dataset(T.LINK_STATS.name).data
    assert np.isfinite(ls["timesync_offset_s"][-1]) and 0 < ls["timesync_rtt_s"][-1] < 0.05
    assert ls["stream_rate_hz[0]"][-3] > 80     # ATTITUDE_QUATERNION achieved (100 Hz asked)


def test_no_nan_where_a_value_exists_and_both_readers_agree(flown) -> None:
    path, core, _ = flown
    u, ours = ULog(str(path)), read_ulog(path)
    assert sorted(d.name for d in u.data_list) == sorted(ours.topic_names())
    for d in u.data_list:
        mine = ours.topic(d.name)
        assert mine is not None and sorted(mine.data) == sorted(d.data), d.name
        allowed = NAN_ALLOWED.get(d.name, set())
        for field, values in d.data.items():
            np.testing.assert_array_equal(np.asarray(mine.data[field]), values, err_msg=f"{d.name}.{field}")
            if values.dtype.kind == "f" and field not in allowed:
                assert np.isfinite(values).all(), f"{d.name}.{field}: {int((~np.isfinite(values)).sum())} NaN"
    # where NaN is allowed, it is only where the value does not exist
    cmd = u.get_dataset(T.COMMAND.name).data
    rates = cmd["kind"] == 0
    assert np.isfinite(cmd["body_rate_frd_rad_s[0]"][rates]).all() and np.isfinite(cmd["thrust_norm"]).all()
    in_law = rates & (cmd["thrust_norm"] > 0.2)
    assert np.isfinite(cmd["q_wxyz[0]"][in_law]).all()     # the laws' attitude target, in flight
    assert set(cmd["message_id"].tolist()) == {82} and set(cmd["type_mask"][rates].tolist()) == {128}
    es = u.get_dataset(T.ESTIMATED_STATE.name).data
    flying = es["position_valid"].astype(bool)
    assert np.isfinite(es["acceleration_ned_m_s2[2]"][flying]).all()
    ref = u.get_dataset(T.REFERENCE.name).data
    assert np.isfinite(ref["yaw_rad"]).all() and np.isfinite(ref["velocity_ned_m_s[2]"]).all()
    assert np.isclose(ref["yaw_rad"], 0.2).mean() > 0.5         # the mission's heading, not a NaN or 0


def test_flight_review_standard_plots_find_every_field(flown) -> None:
    """The fields Flight Review's position, velocity, attitude, rate, mode and power plots read
    (uamctl.logs.px4_topics.FLIGHT_REVIEW_FIELDS), loaded as Flight Review loads a log: pyulog
    with its topic filter, then PX4ULog.add_roll_pitch_yaw for the angles."""
    path, _, _ = flown
    flight_review_filter = sorted(set(P.FLIGHT_REVIEW_FIELDS) | set(P.FLIGHT_REVIEW_OPTIONAL_FIELDS))
    u = ULog(str(path), flight_review_filter, disable_str_exceptions=True)
    PX4ULog(u).add_roll_pitch_yaw()
    for topic, fields in P.FLIGHT_REVIEW_FIELDS.items():
        d = u.get_dataset(topic)
        for f in fields:
            assert f in d.data, f"{topic}.{f}"
            if d.data[f].dtype.kind == "f":
                assert np.isfinite(d.data[f]).any(), f"{topic}.{f} all NaN"
    att, sp = u.get_dataset("vehicle_attitude").data, u.get_dataset("vehicle_attitude_setpoint").data
    for axis in ("roll", "pitch", "yaw"):
        assert axis in att and f"{axis}_d" in sp
    # the setpoint heading the laws tracked is the mission's 0.2 rad
    assert abs(np.median(sp["yaw_d"]) - 0.2) < 0.05 and abs(np.median(att["yaw"]) - 0.2) < 0.1
    modes = u.get_dataset("vehicle_status").list_value_changes("nav_state")
    assert [m for _, m in modes][:1] == [4] and 14 in [m for _, m in modes]   # AUTO.LOITER → OFFBOARD
    assert not math.isnan(u.get_dataset("battery_status").data["voltage_v"][0])
