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
    ("float", "acceleration_ned_m_s2", 3),
    ("float", "q_wxyz", 4),
    ("float", "angular_velocity_frd_rad_s", 3),
    ("uint64_t", "sample_timestamp_us"),
    ("float", "position_age_s"),
    ("float", "attitude_age_s"),
    ("bool", "position_valid"),
    ("bool", "attitude_valid"),
    doc="vehicle state the laws saw (the fusion of PX4's LOCAL_POSITION_NED / ATTITUDE_QUATERNION / HIGHRES_IMU); "
        "sample_timestamp_us = when the position sample was taken (log clock)",
)
REFERENCE = topic(
    "uam_reference",
    ("float", "position_ned_m", 3),
    ("float", "velocity_ned_m_s", 3),
    ("float", "acceleration_ned_m_s2", 3),
    ("float", "yaw_rad"),
    ("float", "yaw_rate_rad_s"),
    doc="trajectory reference in force (the mission's, or the hold point of a safe setpoint), written when a law runs",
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
ARM_LAW = topic(
    "uam_arm_law",
    ("float", "error", 3),
    ("float", "error_rate", 3),
    ("float", "sliding_variable", 3),
    ("float", "integral", 3),
    ("float", "adaptive_gain", 3),
    ("float", "output_nm", 3),
    ("bool", "saturated", 3),
    ("int32_t", "pwm_tick", 3),
    ("int32_t", "saturated_steps"),
    ("int32_t", "updates"),
    doc="arm joint law status() in PWM mode (arm.joint_mode = pwm), at the arm rate: error (rad), error rate (rad/s), "
        "sliding variable, integral, adaptive gain, output torque (N·m), saturation, the Goal PWM it asked for",
)
COMMAND = topic(
    "uam_command",
    ("float", "q_wxyz", 4),
    ("float", "body_rate_frd_rad_s", 3),
    ("float", "thrust_norm"),
    ("uint16_t", "type_mask"),
    ("uint8_t", "kind"),
    ("uint16_t", "message_id"),
    ("float", "position_ned_m", 3),
    ("float", "velocity_ned_m_s", 3),
    ("float", "yaw_rad"),
    ("float", "yaw_rate_rad_s"),
    ("bool", "saturated"),
    ("bool", "replaced_nonfinite"),
    doc="setpoint sent to PX4, as it went on the wire: message_id 82 = SET_ATTITUDE_TARGET (kind 0 = body rates + "
        "thrust, type_mask 128; kind 2 = attitude + thrust, type_mask 3), 84 = SET_POSITION_TARGET_LOCAL_NED (kind 1). "
        "q_wxyz: the attitude sent (kind 2) or, for body rates, the attitude the companion's laws target; "
        "fields the message does not carry are NaN",
)
ARM_JOINTS = topic(
    "uam_arm_joints",
    ("float", "position_rad", 3),
    ("float", "velocity_rad_s", 3),
    ("float", "goal_rad", 3),
    ("float", "gripper_position_rad"),
    ("int8_t", "gripper_closed"),
    ("float", "carried_kg"),
    ("float", "com_frd_m", 3),
    ("bool", "fault"),
    doc="arm joint states and goals at the arm rate (joint order as vehicle.arm.links); gripper_closed: the gripper "
        "command (1 closed, 0 open, -1 none yet); carried_kg: the payload the gripper holds; com_frd_m: the arm's CoM",
)
SERVO_STATUS = topic(
    "uam_servo_status",
    ("uint8_t", "servo_id", 4),
    ("bool", "hardware_error", 4),
    ("bool", "answered", 4),
    ("float", "present_load_pct", 4),
    ("float", "present_temperature_c", 4),
    ("float", "input_voltage_v"),
    ("uint32_t", "bus_cycles"),
    ("uint32_t", "bus_misses"),
    ("uint32_t", "timeouts"),
    doc="Dynamixel status per servo (arm joints then gripper) at the arm rate: hardware_error = the status packet's "
        "Alert bit (Hardware Error Status set), answered = an intact reply this cycle, Present Load (% of the "
        "maximum torque: what the XL430 reports instead of a current), Present Temperature, the bus's Present Input "
        "Voltage; bus_misses = replies missed since start, timeouts = whole bus cycles that timed out",
)
LOOP_TIMING = topic(
    "uam_loop_timing",
    ("float", "dt_s"),
    ("float", "compute_s"),
    ("float", "jitter_s"),
    ("uint32_t", "overruns"),
    ("uint32_t", "cycle"),
    doc="every control cycle: period since the previous start, compute time of the previous cycle, lateness of this "
        "start behind its deadline, deadlines missed since start, cycle number",
)
MAX_STREAMS = 12
LINK_STATS = topic(
    "uam_link_stats",
    ("uint32_t", "messages_in"),
    ("uint32_t", "messages_out"),
    ("uint32_t", "bad_frames"),
    ("uint32_t", "lost_messages"),
    ("uint32_t", "bytes_in"),
    ("uint32_t", "refused"),
    ("float", "heartbeat_age_s"),
    ("float", "state_age_s"),
    ("double", "timesync_offset_s"),
    ("float", "timesync_rtt_s"),
    ("uint32_t", "timesync_replies"),
    ("uint32_t", "setpoints_sent"),
    ("uint32_t", "stream_msg_id", MAX_STREAMS),
    ("float", "stream_rate_hz", MAX_STREAMS),
    ("float", "stream_expected_hz", MAX_STREAMS),
    doc="MAVLink link statistics once a second, counts since start: messages_in/out, bad_frames (CRC, unknown id, "
        "malformed, partial), lost_messages (gaps in the autopilot's sequence numbers), refused (wrong peer, ids, "
        "signature, budget); timesync_offset_s = PX4's clock − ours (TIMESYNC, minimum-RTT sample; NaN before the "
        "first reply), timesync_rtt_s its round trip; per requested stream (slot order as link.streams, unused "
        "slots id 0): its message id, the rate achieved over the last second and the rate asked for",
)
MODE = topic(
    "uam_mode",
    ("uint8_t", "nav_state"),
    ("uint8_t", "arming_state"),
    ("uint8_t", "app_state"),
    ("bool", "failsafe"),
    ("uint32_t", "custom_mode"),
    ("uint8_t", "system_status"),
    ("uint8_t", "landed_state"),
    doc="on every change: PX4's nav_state (uamctl.mavlink.px4_modes.NavState; 255 before the first HEARTBEAT) and "
        "arming_state (1 disarmed, 2 armed, 0 unknown) as seen in HEARTBEAT, the app's state (index into the "
        "uam_app_states info), failsafe (PX4's: HEARTBEAT system_status CRITICAL, or the app's failsafe hold), "
        "HEARTBEAT custom_mode and system_status, EXTENDED_SYS_STATE landed_state",
)

UAMCTL_TOPICS: tuple[TopicSchema, ...] = (
    ESTIMATED_STATE, REFERENCE, POSITION_LAW, ATTITUDE_LAW, ARM_LAW, COMMAND, ARM_JOINTS, SERVO_STATUS,
    LOOP_TIMING, LINK_STATS, MODE,
)

CONTROL_RATE_TOPICS: frozenset[str] = frozenset({ESTIMATED_STATE.name, COMMAND.name, LOOP_TIMING.name})
"""Written on every control cycle (the 2 % record-count check of the flight-log test)."""
ARM_TOPICS: frozenset[str] = frozenset({ARM_JOINTS.name, SERVO_STATUS.name})
"""Written on every arm cycle when the flight has an arm."""
PWM_TOPICS: frozenset[str] = frozenset({ARM_LAW.name})
"""Written only with arm.joint_mode = pwm (the companion's arm law)."""


def uamctl_topics(*extra: TopicSchema) -> tuple[TopicSchema, ...]:
    """The standard topics plus any extra ones (e.g. a law's own status schema)."""
    names = {t.name for t in UAMCTL_TOPICS}
    for t in extra:
        if t.name in names:
            raise ValueError(f"topic {t.name} clashes with a standard uamctl topic")
    return UAMCTL_TOPICS + tuple(extra)
