"""A fixed, deterministic sequence of every kind of record the flight recorder takes (all topic
paths: rates, attitude and position setpoints, laws present and absent, NaNs, PX4 telemetry of
every type, state changes, link snapshots, arm cycles with and without the PWM law, events).

``tests/data/flight_recorder_golden.ulg.gz`` is what the recorder wrote from it before its packing
moved from the writer thread to the caller's (``tests/flight/test_recorder_packing.py``
compares the data messages byte for byte). Regenerate only if the log's content is meant to
change: ``python -m tests.flight.recorder_script OUT.ulg && gzip -9 OUT.ulg``.
"""

from __future__ import annotations

import math
import sys

import numpy as np

from uamctl.control.types import LawStatus, PositionReference
from uamctl.flight.flight_log import FlightRecorder, LinkSnapshot
from uamctl.flight.types import (
    ArmRecord,
    CycleRecord,
    RateSetpoint,
    SentSetpoint,
    SetpointKind,
    VehicleView,
)
from uamctl.link.telemetry import (
    AttitudeSample,
    BatterySample,
    ImuSample,
    PositionSample,
    RcSample,
    SystemStatus,
)
from uamctl.mavlink import px4_modes

OFFBOARD = px4_modes.custom_mode_from_name("OFFBOARD")
POSCTL = px4_modes.custom_mode_from_name("POSCTL")
NAN = math.nan


def play(rec: FlightRecorder, t0: float = 100.0, n: int = 600) -> None:
    """Feed ``n`` 250 Hz cycles of records into ``rec`` (started or not)."""
    rng = np.random.default_rng(7)
    for k in range(n):
        t = t0 + k * 0.004 + 1e-5 * (k % 3)
        state = "takeoff" if k < 100 else "mission" if k < 500 else "failsafe_hold"
        if k in (0, 100, 300, 500, 560):
            landed = 1 if k == 0 else 2 if k < 560 else 4
            rec.vehicle(VehicleView(t, k != 300, k < 580, OFFBOARD if k < 500 else POSCTL, 4 if k < 500 else 5,
                                    landed, k > 0, state))
        x = rng.normal(size=12)
        q = np.array([math.cos(0.1 * x[0]), math.sin(0.1 * x[0]), 0.02 * x[1], 0.01 * x[2]])
        q /= np.linalg.norm(q)
        if k % 2 == 0:
            rec.telemetry(ImuSample(t, t, True, np.array([0.1 * x[3], 0.1 * x[4], -9.80665 + 0.1 * x[5]]), x[6:9]))
            rec.telemetry(AttitudeSample(t - 0.002, t, True, q, x[9:12] * 0.1, "ATTITUDE_QUATERNION"))
        if k % 5 == 0:
            pos = np.array([0.05 * x[0], 0.01 * x[1], -2.0 + 0.01 * x[2]])
            rec.telemetry(PositionSample(t - 0.003, t, k != 200, pos, 0.1 * x[3:6], "LOCAL_POSITION_NED"))
        if k % 50 == 0:
            rec.telemetry(SystemStatus(t, True, 1, 1, 16.2 - 1e-3 * k, 0.9, 3.5 if k % 100 else NAN))
            rec.telemetry(BatterySample(t, 12.5 + k * 0.01))
        if k % 20 == 0:
            ch = (1500 + k % 50, 1490, 1000 + k, 1510, 1900, 1100, 1500, 0) if k != 40 else (1500, 1500)
            rec.telemetry(RcSample(t, ch, 200 if k != 60 else -1))
        if k % 250 == 0:
            rec.link(LinkSnapshot(t, 100 + k, 50 + k, k // 100, 1, 4000 + k * 70, 0, 0.1, 0.004,
                                  -7700.0 - t0 if k else NAN, 0.0007, 3, k,
                                  ((31, 10 * k, 100.0), (32, 5 * k, 50.0), (105, 2 * k, 250.0))))
        ref = PositionReference((0.01 * k, 0.0, -2.0), (0.1, 0.0, 0.0), (0.0, 0.0, 0.01 * x[0]), 0.3, 0.02)
        pos_law = LawStatus(tuple(0.05 * x[0:3]), tuple(0.1 * x[3:6]), tuple(x[6:9]), (0.0, 0.1, 0.0),
                            (1.0, 1.0, 2.0), tuple(x[9:12]), (k % 7 == 0, False, False), (False, k % 11 == 0, False),
                            k // 7, k)
        att_law = LawStatus(error=tuple(0.01 * x[3:6]), output=(0.0, 0.0, -0.1 * x[0]), updates=k)
        if k < 50:            # idle: nothing sent, no law
            laws, sent, used_ref = None, None, None
        elif k < 80:          # the level safe setpoint: an attitude, no law status
            laws, used_ref = None, None
            sent = SentSetpoint(82, 3, SetpointKind.ATTITUDE, tuple(q), NAN3 if k % 2 else (0.0, 0.0, 0.0), 0.5)
        elif k < 450:         # the laws: body rates (the attitude they target, NaN now and then)
            laws = (pos_law, att_law) if k % 37 else (None, att_law)
            used_ref = ref
            sent = SentSetpoint(82, 128, SetpointKind.RATES, tuple(q) if k % 13 else (NAN,) * 4,
                                tuple(0.1 * x[0:3]), 0.45 + 0.01 * x[4], saturated=k % 17 == 0,
                                replaced_nonfinite=k % 19 == 0)
        else:                 # PX4's position control: a position setpoint
            laws, used_ref = None, ref
            sent = SentSetpoint(84, 0b110111111000, SetpointKind.POSITION, position_ned_m=ref.position_ned_m,
                                velocity_ned_m_s=ref.velocity_ned_m_s, yaw_rad=0.3, yaw_rate_rad_s=NAN)
        rec.cycle(CycleRecord(t, state, 0.004 * k, ref.position_ned_m, tuple(0.01 * x[0:3]), tuple(0.1 * x[3:6]),
                              tuple(q), RateSetpoint(tuple(0.1 * x[0:3]), 0.45), 0.003, 0.002 if k % 9 else NAN,
                              used_ref, laws, sent, (0.0, 0.0, 0.1) if k % 4 else NAN3, tuple(x[9:12]),
                              k != 200, k != 201))
        rec.loop(t, 0.004 + 1e-6 * x[0], 0.0003, 2e-5, k // 200, k)
        if k % 5 == 0:
            law = None
            if k >= 300:
                law = {"error": tuple(0.01 * x[0:3]), "error_rate": tuple(x[3:6]), "sliding_variable": (0.1, 0.2, 0.3),
                       "integral": (0.0, 0.0, 0.01), "adaptive_gain": (1.0, 1.1, 1.2), "output_nm": tuple(0.1 * x[6:9]),
                       "saturated": (k % 10 == 0, False, True), "saturated_steps": (k // 10,), "updates": (k // 5,)}
            rec.arm(ArmRecord(t, tuple(0.1 * x[0:3]), tuple(x[3:6]), (0.0, 1.2, -0.8), 0.4,
                              None if k < 200 else k % 2 == 0, 0.15 if k > 400 else 0.0,
                              (0.02, 0.0, 0.12) if k > 10 else None, k == 555, (1, 2, 3, 4),
                              (3,) if k % 15 == 0 else (), (4,) if k % 25 == 0 else (), (5.0, 12.0, 8.0, 2.0)[: 3 + k % 2],
                              (36.0, 37.0, 36.0, 35.0), 11.9, k // 5, k // 100, 0, law,
                              (2048, 2100, 1900) if law is not None else ()))
        if k in (100, 500):
            rec.event(t, "flight: → mission (takeoff_reached)" if k == 100 else "flight: → failsafe_hold (geofence)")
    rec.event(t0 + 5.0, "PX4 says: Disarmed by external command")


NAN3 = (NAN, NAN, NAN)


def main(path: str) -> None:
    rec = FlightRecorder(path, None, 100.0, info={"mission": "golden"}, strict=True)
    rec.unix0_s = 1.7e9
    rec.encoder._info["uam_start_unix_us"] = ("uint64_t", 1_700_000_000_000_000)
    rec.start()
    play(rec)
    stats = rec.close(result="flight succeeded")
    assert stats.dropped == stats.rejected == 0, stats.last_error


if __name__ == "__main__":
    main(sys.argv[1])
