"""ArduPilot flight-mode numbers by vehicle type (HEARTBEAT.custom_mode when autopilot = 3).

Copter: ``ArduCopter/mode.h`` ``enum class Number``; Plane: ``ArduPlane/mode.h``
``enum Number``; Rover: ``Rover/mode.h``; Sub: ``ArduSub/defines.h``. Unlike PX4's packed
main/sub mode, ArduPilot's custom_mode is a plain number whose meaning depends on the firmware,
which HEARTBEAT.type tells (a QuadPlane reports fixed wing).
"""

from __future__ import annotations

COPTER = {
    0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL",
    7: "CIRCLE", 9: "LAND", 11: "DRIFT", 13: "SPORT", 14: "FLIP", 15: "AUTOTUNE", 16: "POSHOLD",
    17: "BRAKE", 18: "THROW", 19: "AVOID_ADSB", 20: "GUIDED_NOGPS", 21: "SMART_RTL",
    22: "FLOWHOLD", 23: "FOLLOW", 24: "ZIGZAG", 25: "SYSTEMID", 26: "AUTOROTATE", 27: "AUTO_RTL",
    28: "TURTLE",
}
PLANE = {
    0: "MANUAL", 1: "CIRCLE", 2: "STABILIZE", 3: "TRAINING", 4: "ACRO", 5: "FBWA", 6: "FBWB",
    7: "CRUISE", 8: "AUTOTUNE", 10: "AUTO", 11: "RTL", 12: "LOITER", 13: "TAKEOFF",
    14: "AVOID_ADSB", 15: "GUIDED", 16: "INITIALISING", 17: "QSTABILIZE", 18: "QHOVER",
    19: "QLOITER", 20: "QLAND", 21: "QRTL", 22: "QAUTOTUNE", 23: "QACRO", 24: "THERMAL",
    25: "LOITER_ALT_QLAND",
}
ROVER = {
    0: "MANUAL", 1: "ACRO", 3: "STEERING", 4: "HOLD", 5: "LOITER", 6: "FOLLOW", 7: "SIMPLE",
    8: "DOCK", 9: "CIRCLE", 10: "AUTO", 11: "RTL", 12: "SMART_RTL", 15: "GUIDED", 16: "INITIALISING",
}
SUB = {
    0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 7: "CIRCLE", 9: "SURFACE",
    16: "POSHOLD", 19: "MANUAL", 20: "MOTOR_DETECT",
}

# MAV_TYPE -> (firmware family, mode table)
_FIXED_WING = {1, 16, 19, 20, 21, 22, 23, 24, 25}       # fixed wing, flapping, VTOL types
_COPTER = {2, 3, 4, 13, 14, 15, 29, 35}                  # quad, coax, heli, hexa, octo, tri, dodeca, deca
_ROVER = {10, 11}
_SUB = {12}


def family(mav_type: int) -> tuple[str, dict[int, str]]:
    if mav_type in _FIXED_WING:
        return "ArduPlane", PLANE
    if mav_type in _COPTER:
        return "ArduCopter", COPTER
    if mav_type in _ROVER:
        return "Rover", ROVER
    if mav_type in _SUB:
        return "ArduSub", SUB
    return f"ArduPilot (MAV_TYPE {mav_type})", {}


def mode_name(mav_type: int, custom_mode: int) -> str:
    _, table = family(mav_type)
    return table.get(int(custom_mode), f"MODE_{int(custom_mode)}")
