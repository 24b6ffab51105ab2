"""PX4's MAVLink stream table: which messages a link streams at which nominal rate, and how the
rates are scaled to the link budget.

Rates are from PX4 ``src/modules/mavlink/mavlink_main.cpp`` (``configure_streams_to_default``):
the Onboard set (``MAV_x_MODE = 2``, :1491-1563) for the API link and the Normal set (:1422-1489)
for the GCS link (docs/px4-behaviour.md §8). Only the streams this SITL implements are listed; a PX4
stream it does not implement is "unknown" here (SET_MESSAGE_INTERVAL answers FAILED, as PX4
does for an id it has no stream for).

``rate_multiplier`` is ``Mavlink::update_rate_mult()`` (:1296-1330): every non-constant stream's
interval is divided by ``(datarate - const_rate) / sum_rate``, capped at 1 without flow control.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from enum import Enum

from pymavlink.dialects.v20 import common as mavlink

# MAVLink 2 header (10) + checksum (2); signing would add 13.
MAVLINK2_NON_PAYLOAD_BYTES = 12
# PX4 limits the multiplier from below so that no stream stops entirely.
MIN_RATE_MULT = 0.0005
# "unlimited" streams (-1 in PX4) send on every source update; these are the source rates in this
# SITL (GPS 8 Hz as PX4 SIH's sensor_gps_sim, docs/px4-behaviour.md §12).
GPS_UPDATE_HZ = 8.0


class LinkMode(Enum):
    ONBOARD = "onboard"   # MAV_x_MODE 2: the API/offboard link (PX4 SITL 14580 -> 14540)
    NORMAL = "normal"     # MAV_x_MODE 0: the GCS link (PX4 SITL 18570 -> 14550)


M = mavlink
ONBOARD_RATES_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_TIMESYNC: 10.0,
    M.MAVLINK_MSG_ID_HIGHRES_IMU: 50.0,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0,
    M.MAVLINK_MSG_ID_ATTITUDE: 100.0,
    M.MAVLINK_MSG_ID_ODOMETRY: 30.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_ATTITUDE_TARGET: 10.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
    M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 1.0,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 50.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: GPS_UPDATE_HZ,        # "unlimited" in PX4
    M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 10.0,
    M.MAVLINK_MSG_ID_RC_CHANNELS: 20.0,   # sent only while an RC receiver delivers (input_rc updates)
    M.MAVLINK_MSG_ID_SYS_STATUS: 5.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 10.0,
}

NORMAL_RATES_HZ: dict[int, float] = {
    M.MAVLINK_MSG_ID_ATTITUDE: 15.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 10.0,
    M.MAVLINK_MSG_ID_ATTITUDE_TARGET: 2.0,
    M.MAVLINK_MSG_ID_BATTERY_STATUS: 0.5,
    M.MAVLINK_MSG_ID_ESTIMATOR_STATUS: 0.5,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 1.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 5.0,
    M.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    M.MAVLINK_MSG_ID_HOME_POSITION: 0.5,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 1.0,
    M.MAVLINK_MSG_ID_POSITION_TARGET_LOCAL_NED: 1.5,
    M.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    M.MAVLINK_MSG_ID_VFR_HUD: 4.0,
}

# Streams that exist but are in no default set: only SET_MESSAGE_INTERVAL / REQUEST_MESSAGE
# start them (ACTUATOR_OUTPUT_STATUS, docs/px4-behaviour.md §8).
ON_REQUEST_ONLY: frozenset[int] = frozenset({M.MAVLINK_MSG_ID_ACTUATOR_OUTPUT_STATUS})

# Every id this SITL can stream (HEARTBEAT is constant and handled apart).
STREAMABLE: frozenset[int] = frozenset(ONBOARD_RATES_HZ) | frozenset(NORMAL_RATES_HZ) | ON_REQUEST_ONLY

# STATUSTEXT is a 20 Hz queue stream on every link (mavlink_main.cpp:2307-2318).
STATUSTEXT_HZ = 20.0
HEARTBEAT_HZ = 1.0


def default_rates(mode: LinkMode) -> dict[int, float]:
    return dict(ONBOARD_RATES_HZ if mode is LinkMode.ONBOARD else NORMAL_RATES_HZ)


def frame_size_bytes(msg_id: int) -> int:
    """Wire size of one MAVLink 2 frame of ``msg_id`` (full payload; PX4's ``get_size()``)."""
    cls = mavlink.mavlink_map[msg_id]
    return int(cls.unpacker.size) + MAVLINK2_NON_PAYLOAD_BYTES


def datarate_bytes_s(mav_rate_param: int, baud: int | None) -> float | None:
    """PX4's link budget: ``MAV_x_RATE`` B/s, 0 meaning ``baud/20`` (half the UART's 10-bit bytes).

    ``None`` when the link has no budget (a UDP link with MAV_x_RATE 0 has no baud: PX4 SITL
    starts its UDP instances with ``-r 4000000``; callers pass that as ``mav_rate_param``).
    """
    if mav_rate_param > 0:
        return float(mav_rate_param)
    if baud is None or baud <= 0:
        return None
    return baud / 20.0


def rate_multiplier(
    rates_hz: Mapping[int, float],
    datarate_b_s: float | None,
    const_streams: Iterable[tuple[int, float]] = ((M.MAVLINK_MSG_ID_HEARTBEAT, HEARTBEAT_HZ),),
    flow_control: bool = False,
) -> float:
    """``Mavlink::update_rate_mult()``: the factor every non-constant stream rate is multiplied by."""
    if datarate_b_s is None:
        return 1.0
    const_rate = sum(frame_size_bytes(i) * hz for i, hz in const_streams if hz > 0)
    rate = sum(frame_size_bytes(i) * hz for i, hz in rates_hz.items() if hz > 0)
    if rate <= 0:
        return 1.0
    mult = (datarate_b_s - const_rate) / rate
    if not flow_control:
        mult = min(1.0, mult)
    return max(MIN_RATE_MULT, mult)


@dataclass(slots=True)
class StreamState:
    """One configured stream: its nominal rate and when it is next due (SITL seconds)."""

    msg_id: int
    rate_hz: float
    next_due_s: float
