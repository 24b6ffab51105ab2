"""PX4-named topics, written beside uamctl's own so PX4's tools plot a uamctl log unchanged.

Names, field names and ULog types are PX4 v1.14/v1.15's ``msg/*.msg`` as PX4's logger writes
them (checked against the format messages of a PX4 v1.15 SITL log,
``tests/data/public_logs/px4_sitl_quad_takeoff_loiter_rtl_v1.15dev.ulg``, by
``tests/logs/test_px4_topics.py``). Each topic carries the fields the companion can know from
the link (a subset, in PX4's order): a field PX4 fills from its own sensors or internal state
that MAVLink does not carry is left out rather than written as a made-up value. Flight Review
and PlotJuggler look fields up by name, so a subset plots.

Which standard plot reads what (Flight Review ``app/plot_app/configured_plots.py``, its loader
``helper.load_ulog_file`` and pyulog's ``PX4ULog.add_roll_pitch_yaw``) is listed in
:data:`FLIGHT_REVIEW_FIELDS`; ``tests/logs/test_px4_topics.py`` checks every one of them in a
uamctl log. Conventions are PX4's: NED, FRD, quaternions (w, x, y, z), SI units, timestamps in µs
of the log's clock; ``vehicle_status.nav_state`` is PX4's ``NAVIGATION_STATE_*``
(:class:`uamctl.mavlink.px4_modes.NavState`), ``arming_state`` 1 disarmed / 2 armed.
"""

from __future__ import annotations

from uamctl.logs.topic_schema import TopicSchema, topic

# vehicle_status constants (msg/VehicleStatus.msg, v1.14/v1.15)
ARMING_STATE_DISARMED = 1
ARMING_STATE_ARMED = 2
VEHICLE_TYPE_ROTARY_WING = 1
MAV_TYPE_QUADROTOR = 2

VEHICLE_LOCAL_POSITION = topic(
    "vehicle_local_position",
    ("uint64_t", "timestamp_sample"),
    ("float", "x"), ("float", "y"), ("float", "z"),
    ("float", "vx"), ("float", "vy"), ("float", "vz"),
    ("float", "ax"), ("float", "ay"), ("float", "az"),
    ("float", "heading"),
    ("bool", "xy_valid"), ("bool", "z_valid"), ("bool", "v_xy_valid"), ("bool", "v_z_valid"),
    doc="PX4's position estimate as received (LOCAL_POSITION_NED; acceleration from HIGHRES_IMU, heading from the attitude)",
)
VEHICLE_ATTITUDE = topic(
    "vehicle_attitude",
    ("uint64_t", "timestamp_sample"),
    ("float", "q", 4),
    doc="PX4's attitude estimate as received (ATTITUDE_QUATERNION), body FRD → NED",
)
VEHICLE_ANGULAR_VELOCITY = topic(
    "vehicle_angular_velocity",
    ("uint64_t", "timestamp_sample"),
    ("float", "xyz", 3),
    doc="PX4's body rates as received (ATTITUDE_QUATERNION rollspeed/pitchspeed/yawspeed), FRD",
)
TRAJECTORY_SETPOINT = topic(
    "trajectory_setpoint",
    ("float", "position", 3), ("float", "velocity", 3), ("float", "acceleration", 3), ("float", "jerk", 3),
    ("float", "yaw"), ("float", "yawspeed"),
    doc="the companion's position reference (NaN = not set, as PX4: uamctl's references have no jerk)",
)
VEHICLE_LOCAL_POSITION_SETPOINT = topic(
    "vehicle_local_position_setpoint",
    ("float", "x"), ("float", "y"), ("float", "z"),
    ("float", "vx"), ("float", "vy"), ("float", "vz"),
    ("float", "acceleration", 3), ("float", "thrust", 3),
    ("float", "yaw"), ("float", "yawspeed"),
    doc="the reference as Flight Review's position and velocity plots read it; thrust = the commanded "
        "normalized thrust vector in NED (NaN when PX4's own position control runs)",
)
VEHICLE_ATTITUDE_SETPOINT = topic(
    "vehicle_attitude_setpoint",
    ("float", "roll_body"), ("float", "pitch_body"), ("float", "yaw_body"), ("float", "yaw_sp_move_rate"),
    ("float", "q_d", 4), ("float", "thrust_body", 3),
    ("bool", "reset_integral"),
    doc="the attitude the companion's laws target (or the attitude sent in SET_ATTITUDE_TARGET), thrust along body -z",
)
VEHICLE_RATES_SETPOINT = topic(
    "vehicle_rates_setpoint",
    ("float", "roll"), ("float", "pitch"), ("float", "yaw"), ("float", "thrust_body", 3),
    ("bool", "reset_integral"),
    doc="the body rates and thrust sent in SET_ATTITUDE_TARGET (type_mask 128)",
)
VEHICLE_STATUS = topic(
    "vehicle_status",
    ("uint64_t", "armed_time"), ("uint64_t", "takeoff_time"), ("uint64_t", "nav_state_timestamp"),
    ("uint8_t", "arming_state"), ("uint8_t", "nav_state"), ("uint8_t", "vehicle_type"),
    ("bool", "failsafe"), ("bool", "failsafe_and_user_took_over"),
    ("bool", "is_vtol"), ("bool", "is_vtol_tailsitter"), ("bool", "in_transition_mode"),
    ("uint8_t", "system_type"), ("uint8_t", "system_id"), ("uint8_t", "component_id"),
    ("bool", "pre_flight_checks_pass"),
    doc="PX4's state as the companion sees it (HEARTBEAT, SYS_STATUS); failsafe = HEARTBEAT system_status CRITICAL",
)
VEHICLE_LAND_DETECTED = topic(
    "vehicle_land_detected",
    ("bool", "maybe_landed"), ("bool", "landed"),
    doc="EXTENDED_SYS_STATE.landed_state: landed = ON_GROUND, maybe_landed = ON_GROUND or LANDING",
)
BATTERY_STATUS = topic(
    "battery_status",
    ("float", "voltage_v"), ("float", "current_a"), ("float", "discharged_mah"), ("float", "remaining"),
    ("bool", "connected"),
    doc="SYS_STATUS battery voltage, current and remaining charge; discharged_mah from BATTERY_STATUS.current_consumed "
        "(NaN until PX4 sends it or when it reports it unknown)",
)
MANUAL_CONTROL_SETPOINT = topic(
    "manual_control_setpoint",
    ("float", "roll"), ("float", "pitch"), ("float", "yaw"), ("float", "throttle"),
    ("float", "aux1"), ("float", "aux2"),
    ("bool", "valid"),
    doc="the pilot's sticks from RC_CHANNELS (channels 1-4 as PX4's default map: roll, pitch, throttle, yaw; "
        "aux1/aux2 channels 5/6), written only when the link carries RC_CHANNELS",
)
INPUT_RC = topic(
    "input_rc",
    ("int32_t", "rssi"),
    ("uint16_t", "values", 18), ("uint8_t", "channel_count"),
    doc="RC_CHANNELS as received (µs per channel), written only when the link carries it",
)

PX4_TOPICS: tuple[TopicSchema, ...] = (
    VEHICLE_LOCAL_POSITION, VEHICLE_ATTITUDE, VEHICLE_ANGULAR_VELOCITY, TRAJECTORY_SETPOINT,
    VEHICLE_LOCAL_POSITION_SETPOINT, VEHICLE_ATTITUDE_SETPOINT, VEHICLE_RATES_SETPOINT, VEHICLE_STATUS,
    VEHICLE_LAND_DETECTED, BATTERY_STATUS, MANUAL_CONTROL_SETPOINT, INPUT_RC,
)

LOGGER_INTERVAL_US: dict[str, int] = {
    "vehicle_local_position": 100_000, "vehicle_attitude": 50_000, "vehicle_angular_velocity": 20_000,
    "trajectory_setpoint": 200_000, "vehicle_local_position_setpoint": 100_000,
    "vehicle_attitude_setpoint": 50_000, "vehicle_rates_setpoint": 20_000, "battery_status": 200_000,
}
"""PX4's logger intervals for these topics (``src/modules/logger/logged_topics.cpp``, the default
profile; the same intervals as the public v1.15 SITL log shows: 96-100 ms, 48-50 ms, 20 ms,
200 ms): the recorder writes the PX4-named topics no more often (their data is in uamctl's own
topics at every sample). vehicle_status, vehicle_land_detected and the RC topics are written on
change (vehicle_status also once a second)."""

LINK_DEPENDENT: frozenset[str] = frozenset({MANUAL_CONTROL_SETPOINT.name, INPUT_RC.name})
"""Written only when the link carries their MAVLink message (RC_CHANNELS): PX4's Onboard set
streams it at 20 Hz (``mavlink_main.cpp``), but only while an RC receiver publishes ``input_rc``
(``streams/RC_CHANNELS.hpp``): a vehicle with a safety pilot's transmitter on, not a PX4 SITL
without RC. The SITL streams it while its emulated RC is on (``--fault rc:R:P:Y:T``)."""

# Fields Flight Review's standard plots read, per topic (configured_plots.py: "Local Position
# X/Y/Z", "Velocity", "Roll/Pitch/Yaw Angle" (roll/pitch/yaw from q and q_d by pyulog's
# add_roll_pitch_yaw), "Roll/Pitch/Yaw Angular Rate", the flight-mode background
# (helper.get_flight_mode_changes: vehicle_status.nav_state), "Failsafe Flags", "Power", the
# VTOL check on vehicle_status, and the manual-control plot when that topic is present).
FLIGHT_REVIEW_FIELDS: dict[str, tuple[str, ...]] = {
    "vehicle_local_position": ("x", "y", "z", "vx", "vy", "vz"),
    "vehicle_local_position_setpoint": ("x", "y", "z", "vx", "vy", "vz"),
    "vehicle_attitude": ("q[0]", "q[1]", "q[2]", "q[3]"),
    "vehicle_attitude_setpoint": ("q_d[0]", "q_d[1]", "q_d[2]", "q_d[3]", "yaw_sp_move_rate"),
    "vehicle_angular_velocity": ("xyz[0]", "xyz[1]", "xyz[2]"),
    "vehicle_rates_setpoint": ("roll", "pitch", "yaw"),
    "vehicle_status": ("nav_state", "arming_state", "failsafe", "failsafe_and_user_took_over", "is_vtol",
                       "vehicle_type", "in_transition_mode"),
    "battery_status": ("voltage_v", "current_a", "discharged_mah", "remaining"),
}
FLIGHT_REVIEW_OPTIONAL_FIELDS: dict[str, tuple[str, ...]] = {
    "manual_control_setpoint": ("roll", "pitch", "yaw", "throttle", "aux1", "aux2"),
}
