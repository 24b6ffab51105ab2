"""The values that flow through the flight package: setpoints, the arm's targets and samples, the
cycle record, and the kinds of what the flight core records.

The flight core, the arm runner and the controllers exchange only these (frozen, slotted), so the
data path from the servos and the link to the wire is typed end to end.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import ClassVar

from uamctl.control.types import LawStatus, PositionReference, Vec3

NAN3: Vec3 = (math.nan, math.nan, math.nan)
NAN4 = (math.nan, math.nan, math.nan, math.nan)


class SetpointKind(enum.StrEnum):
    """Which MAVLink setpoint a controller produces (the tag of :data:`Setpoint`)."""

    RATES = "rates"          # SET_ATTITUDE_TARGET, body rates + thrust (type_mask 128)
    POSITION = "position"    # SET_POSITION_TARGET_LOCAL_NED (PX4's own position control)
    ATTITUDE = "attitude"    # SET_ATTITUDE_TARGET, attitude + thrust (type_mask 3): the safe level setpoint


@dataclass(frozen=True, slots=True)
class RateSetpoint:
    """Body rates (FRD, rad/s) and normalized collective thrust [0, 1]."""

    kind: ClassVar[SetpointKind] = SetpointKind.RATES
    rates_frd_rad_s: Vec3
    thrust_norm: float
    saturated: bool = False
    replaced_nonfinite: bool = False


@dataclass(frozen=True, slots=True)
class PositionSetpoint:
    """A local NED position target (with optional velocity feed-forward) and heading."""

    kind: ClassVar[SetpointKind] = SetpointKind.POSITION
    position_ned_m: Vec3
    yaw_rad: float = 0.0
    velocity_ned_m_s: Vec3 | None = None


@dataclass(frozen=True, slots=True)
class AttitudeSetpoint:
    """An attitude (NED → body FRD, w x y z) and normalized collective thrust [0, 1]: the safe
    setpoint (level, hover thrust) flown by PX4's own attitude loop."""

    kind: ClassVar[SetpointKind] = SetpointKind.ATTITUDE
    q_wxyz: tuple[float, float, float, float]
    thrust_norm: float


Setpoint = RateSetpoint | PositionSetpoint | AttitudeSetpoint


@dataclass(frozen=True, slots=True)
class ArmTarget:
    """What the arm should do now: joint targets (rad) and gripper command (None = leave as is),
    and the payload mass the gripper holds (kg; the flight core sets it from the vehicle's payload
    while a grasp is commanded in the mission, missions leave it 0)."""

    joints_rad: tuple[float, ...] | None = None
    gripper_closed: bool | None = None
    carried_kg: float = 0.0


@dataclass(frozen=True, slots=True)
class ArmSample:
    """The arm's newest measured state, for the flight laws' coupling feed-forward.

    ``time_s`` is the time of the joint read the kinematics come from: a new ``time_s`` is a new
    measurement. ``joint_acc_rad_s2`` is the difference of consecutive velocities through a
    first-order low-pass (``arm.accel_filter_hz``): the servos report velocity quantized to
    0.024 rad/s, so the raw difference at 50 Hz jumps in 1.2 rad/s² steps. ``com_frd_m`` is the
    arm's CoM (payload included) in body FRD relative to the body origin (None before a complete
    read), ``arm_mass_kg`` its mass. ``fault`` is the arm's first fault (it has acted on it).
    """

    time_s: float
    joint_pos_rad: tuple[float, ...]
    joint_vel_rad_s: tuple[float, ...]
    joint_acc_rad_s2: tuple[float, ...]
    com_frd_m: Vec3 | None
    arm_mass_kg: float
    carried_kg: float
    fault: str | None = None

    @property
    def has_kinematics(self) -> bool:
        """False until the first complete, finite joint read (then ``time_s`` is NaN)."""
        return bool(self.joint_pos_rad)


@dataclass(frozen=True, slots=True)
class SentSetpoint:
    """A setpoint as it went on the wire: the MAVLink message, its type_mask and the numbers in
    it (NaN for what the message does not carry). ``q_wxyz`` of a body-rate message (which PX4
    ignores) is the attitude the companion's laws were tracking, NaN if none."""

    message_id: int            # 82 SET_ATTITUDE_TARGET, 84 SET_POSITION_TARGET_LOCAL_NED
    type_mask: int
    kind: SetpointKind
    q_wxyz: tuple[float, float, float, float] = NAN4
    body_rate_frd_rad_s: Vec3 = NAN3
    thrust_norm: float = math.nan
    position_ned_m: Vec3 = NAN3
    velocity_ned_m_s: Vec3 = NAN3
    yaw_rad: float = math.nan
    yaw_rate_rad_s: float = math.nan
    saturated: bool = False
    replaced_nonfinite: bool = False


@dataclass(frozen=True, slots=True)
class CycleRecord:
    """One control cycle, for logs and metrics. The fields after ``attitude_age_s`` are for the
    flight recorder (defaults: not known to the producer)."""

    time_s: float
    state: str
    phase_time_s: float
    reference_ned_m: Vec3
    position_ned_m: Vec3
    velocity_ned_m_s: Vec3
    q_wxyz: tuple[float, float, float, float]
    setpoint: Setpoint | None
    position_age_s: float
    attitude_age_s: float
    reference: PositionReference | None = None
    """The full reference the law ran on (derivatives, yaw), None when no law ran."""
    laws: tuple[LawStatus | None, LawStatus | None] | None = None
    """(position, attitude) laws' status() after this cycle's update, None when none ran (an
    attitude law flying alone: position None)."""
    sent: SentSetpoint | None = None
    acceleration_ned_m_s2: Vec3 = NAN3
    angular_velocity_frd_rad_s: Vec3 = NAN3
    position_valid: bool = True
    attitude_valid: bool = True


@dataclass(frozen=True, slots=True)
class VehicleView:
    """PX4's state as the companion sees it (HEARTBEAT, SYS_STATUS, EXTENDED_SYS_STATE) and the
    app's own state: recorded on every change."""

    time_s: float
    connected: bool
    armed: bool
    custom_mode: int
    system_status: int
    landed_state: int
    prearm_ok: bool
    app_state: str
    sysid: int = 1
    compid: int = 1


@dataclass(frozen=True, slots=True)
class ArmRecord:
    """One arm cycle for the flight log: the joint read, the goals, the gripper, the payload,
    each servo's status and the bus counters; in PWM mode the arm law's status and PWM."""

    time_s: float
    joint_pos_rad: tuple[float, ...]
    joint_vel_rad_s: tuple[float, ...]
    goal_rad: tuple[float, ...]
    gripper_pos_rad: float
    gripper_closed: bool | None
    carried_kg: float
    com_frd_m: Vec3 | None
    fault: bool
    servo_ids: tuple[int, ...]
    alert_ids: tuple[int, ...]
    missing_ids: tuple[int, ...]
    load_pct: tuple[float, ...]
    temperature_c: tuple[float, ...]
    input_voltage_v: float
    bus_cycles: int
    bus_misses: int
    timeouts: int
    law: dict[str, tuple[float, ...]] | None = None
    """PWM mode: the arm law's ``JointLawStatus`` fields as tuples (``saturated_steps`` and
    ``updates`` as 1-tuples)."""
    pwm_tick: tuple[int, ...] = ()


class FrameDirection(enum.StrEnum):
    """A MAVLink frame's direction on the link, as the .tlog records both."""

    RX = "rx"
    TX = "tx"


FRAME_DIRECTIONS: dict[str, FrameDirection] = {d.value: d for d in FrameDirection}
"""The transports' tap direction ("rx"/"tx") → :class:`FrameDirection`, for the per-frame path (a
lookup here costs ~35 ns, ``FrameDirection(d)`` ~0.8 µs: several frames a control cycle)."""
