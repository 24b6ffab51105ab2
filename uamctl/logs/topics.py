"""uamctl's own logged topics, declared once (names carry units and frames, as in the code).

Frames: world NED, body FRD, quaternions (w, x, y, z). Replay (:mod:`uamctl.replay`) reads these
same declarations, so a rename here cannot silently break it. The law topics are derived from
the laws' ``LawStatus`` (``uamctl.control.types``); a law with extra internals declares its own
topic with :func:`uamctl.logs.topic_schema.schema_from_dataclass` and adds it with
:func:`uamctl_topics`.
"""

from __future__ import annotations

from uamctl.control.types import LawStatus
from uamctl.logs.topic_schema import TopicSchema, schema_from_dataclass, topic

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
# The laws' internals: exactly the fields of the laws' common status() type, so
# ``recorder.record_object("uam_position_law", t_us, law.status())`` logs any law unchanged.
POSITION_LAW = schema_from_dataclass(
    "uam_position_law", LawStatus,
    doc="position law status(): error (m), error rate, sliding variable, integral, adaptive gain, output (m/s²), flags",
)
ATTITUDE_LAW = schema_from_dataclass(
    "uam_attitude_law", LawStatus,
    doc="attitude law status(): error (rad), error rate, sliding variable, integral, adaptive gain, output (rad/s²), flags",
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
