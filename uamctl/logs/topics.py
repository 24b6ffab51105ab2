"""uamctl's own logged topics, declared once (names carry units and frames, as in the code).

Frames: world NED, body FRD, quaternions (w, x, y, z). Replay (:mod:`uamctl.replay`) reads these
same declarations, so a rename here cannot silently break it. A law's internals whose fields are
known only at run time are declared with :func:`uamctl.logs.topic_schema.schema_from_dataclass`
on the law's ``status()`` type and added to :func:`uamctl_topics`' list.
"""

from __future__ import annotations

from uamctl.logs.topic_schema import TopicSchema, topic

ESTIMATED_STATE = topic(
    "uam_estimated_state",
    ("float", "position_ned_m", 3),
    ("float", "velocity_ned_m_s", 3),
    ("float", "q_wxyz", 4),
    ("float", "angular_velocity_frd_rad_s", 3),
    ("uint64_t", "sample_timestamp_us"),
    doc="vehicle state the laws saw (from PX4's LOCAL_POSITION_NED / ATTITUDE_QUATERNION)",
)
REFERENCE = topic(
    "uam_reference",
    ("float", "position_ned_m", 3),
    ("float", "velocity_ned_m_s", 3),
    ("float", "acceleration_ned_m_s2", 3),
    ("float", "yaw_rad"),
    ("float", "yaw_rate_rad_s"),
    doc="trajectory reference in force",
)
POSITION_LAW = topic(
    "uam_position_law",
    ("float", "error_ned_m", 3),
    ("float", "sliding_variable", 3),
    ("float", "integral_term", 3),
    ("float", "acceleration_cmd_ned_m_s2", 3),
    ("bool", "saturated"),
    doc="position law internals (generic; a law with other internals declares its own topic)",
)
ATTITUDE_LAW = topic(
    "uam_attitude_law",
    ("float", "error_rpy_rad", 3),
    ("float", "sliding_variable", 3),
    ("float", "integral_term", 3),
    ("float", "rate_cmd_frd_rad_s", 3),
    ("bool", "saturated"),
    doc="attitude law internals",
)
COMMAND = topic(
    "uam_command",
    ("float", "q_wxyz", 4),
    ("float", "body_rate_frd_rad_s", 3),
    ("float", "thrust_norm"),
    ("uint8_t", "type_mask"),
    ("uint8_t", "kind"),
    doc="setpoint sent to PX4; kind 0 = SET_ATTITUDE_TARGET, 1 = SET_POSITION_TARGET_LOCAL_NED",
)
ARM_JOINTS = topic(
    "uam_arm_joints",
    ("float", "position_rad", 3),
    ("float", "velocity_rad_s", 3),
    ("float", "goal_rad", 3),
    ("float", "gripper_position_rad"),
    ("float", "gripper_goal_rad"),
    doc="arm joint states and goals (joint order as vehicle.arm.links)",
)
SERVO_STATUS = topic(
    "uam_servo_status",
    ("uint8_t", "servo_id", 4),
    ("uint8_t", "hardware_error", 4),
    ("float", "present_current_a", 4),
    ("float", "present_voltage_v", 4),
    ("uint8_t", "present_temperature_c", 4),
    ("uint32_t", "bus_errors"),
    doc="Dynamixel status per servo (arm joints then gripper)",
)
LOOP_TIMING = topic(
    "uam_loop_timing",
    ("float", "dt_s"),
    ("float", "compute_s"),
    ("float", "jitter_s"),
    ("uint32_t", "overruns"),
    doc="control loop period, compute time and overruns",
)
LINK_STATS = topic(
    "uam_link_stats",
    ("uint32_t", "messages_in"),
    ("uint32_t", "messages_out"),
    ("uint32_t", "bad_frames"),
    ("uint32_t", "lost_messages"),
    ("float", "heartbeat_age_s"),
    ("float", "state_age_s"),
    doc="MAVLink link statistics",
)
MODE = topic(
    "uam_mode",
    ("uint8_t", "nav_state"),
    ("uint8_t", "arming_state"),
    ("uint8_t", "app_state"),
    ("bool", "failsafe"),
    doc="PX4 nav_state (uamctl.mavlink.px4_modes.NavState) as seen in HEARTBEAT, and the app's own state",
)

UAMCTL_TOPICS: tuple[TopicSchema, ...] = (
    ESTIMATED_STATE, REFERENCE, POSITION_LAW, ATTITUDE_LAW, COMMAND, ARM_JOINTS, SERVO_STATUS,
    LOOP_TIMING, LINK_STATS, MODE,
)


def uamctl_topics(*extra: TopicSchema) -> tuple[TopicSchema, ...]:
    """The standard topics plus any extra ones (e.g. a law's own status schema)."""
    names = {t.name for t in UAMCTL_TOPICS}
    for t in extra:
        if t.name in names:
            raise ValueError(f"topic {t.name} clashes with a standard uamctl topic")
    return UAMCTL_TOPICS + tuple(extra)
