"""FlightData from a MAVLink tlog, PX4 or ArduPilot (their mode numbers differ).

Time base: the autopilot's ``time_boot_ms`` of LOCAL_POSITION_NED / ATTITUDE (sampling time,
free of the ground station's receive jitter); messages without it (HEARTBEAT) are placed with the
median offset between the tlog's receive time and ``time_boot_ms``. A reboot (time_boot_ms going
back) keeps the part before it only, with a note.

Setpoints: PX4 streams POSITION_TARGET_LOCAL_NED and ATTITUDE_TARGET; ArduPilot streams
POSITION_TARGET_GLOBAL_INT (converted to the local NED frame through the origin fitted from
GLOBAL_POSITION_INT ↔ LOCAL_POSITION_NED pairs) and NAV_CONTROLLER_OUTPUT (desired roll/pitch in
degrees, bearing as the desired yaw).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from uamctl.control.rotation import quat_from_euler
from uamctl.logs.tlog import TlogFile
from uamctl.mavlink import px4_modes
from uamctl.replay import ardupilot_modes
from uamctl.replay.flight import FlightData, Signal, find_gaps, find_jumps

MAV_AUTOPILOT_ARDUPILOTMEGA = 3
MAV_AUTOPILOT_PX4 = 12
MAV_AUTOPILOT_INVALID = 8
EARTH_RADIUS_M = 6378137.0
_TYPE_MASK_IGNORE_POS = 0b111


def _autopilot_heartbeats(tlog: TlogFile) -> list[tuple[int, Any]]:
    return [(ts, m) for ts, m in tlog.messages("HEARTBEAT")
            if m.autopilot != MAV_AUTOPILOT_INVALID and m.type not in (6, 18, 26, 27)]  # not GCS/onboard/gimbal/ADSB


def from_tlog(tlog: TlogFile) -> FlightData:
    f = FlightData(source="tlog", path=tlog.path)
    hbs = _autopilot_heartbeats(tlog)
    if not hbs:
        f.note("no autopilot HEARTBEAT in the tlog: autopilot and flight modes unknown")
        ap, mav_type, sysid, compid = None, None, None, None
    else:
        counts: dict[tuple[int, int], int] = {}
        for _, m in hbs:
            k = (m.get_srcSystem(), m.get_srcComponent())
            counts[k] = counts.get(k, 0) + 1
        sysid, compid = max(counts, key=counts.get)  # type: ignore[arg-type]
        hbs = [(ts, m) for ts, m in hbs if (m.get_srcSystem(), m.get_srcComponent()) == (sysid, compid)]
        ap, mav_type = hbs[0][1].autopilot, hbs[0][1].type
        if ap == MAV_AUTOPILOT_PX4:
            f.source, f.autopilot = "px4-tlog", "PX4"
        elif ap == MAV_AUTOPILOT_ARDUPILOTMEGA:
            fam, _ = ardupilot_modes.family(mav_type)
            f.source, f.autopilot = "ardupilot-tlog", fam
        else:
            f.source, f.autopilot = "tlog", f"MAV_AUTOPILOT {ap}"
        f.vehicle_type = f"MAV_TYPE {mav_type}"
        if len(counts) > 1:
            f.note(f"{len(counts)} autopilot components sent HEARTBEAT; using system {sysid} component {compid}")

    def mine(m: Any) -> bool:
        """Sent by the autopilot (not by a companion or GCS sharing its system id)."""
        return sysid is None or (m.get_srcSystem() == sysid and m.get_srcComponent() == compid)

    # time base: time_boot_ms -> tlog time offset
    pairs = [(ts, m.time_boot_ms) for ts, m in tlog.messages("LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT") if mine(m)]
    if not pairs:
        f.note("no LOCAL_POSITION_NED / ATTITUDE: the tlog holds no flown state to replay")
        _modes(f, hbs, ap, mav_type, lambda ts, _m: (ts - tlog.records[0].timestamp_us) / 1e6 if tlog.records else 0.0)
        f.duration_s = (tlog.records[-1].timestamp_us - tlog.records[0].timestamp_us) / 1e6 if tlog.records else 0.0
        return f
    boot = np.array([b for _, b in pairs], dtype=np.int64)
    # A reboot: time_boot_ms falls back by more than 30 s. Smaller steps back are messages that
    # arrived out of order (a radio or UDP backlog): they are re-sorted by time_boot_ms below.
    back = np.flatnonzero(np.diff(boot) < -30000)
    reordered = int((np.diff(boot[: back[0] + 1] if back.size else boot) < 0).sum())
    if reordered:
        f.note(f"{reordered} state message(s) arrived out of order (link backlog); re-sorted by the autopilot's time_boot_ms")
    cut_ts = None
    if back.size:
        cut_ts = pairs[back[0] + 1][0]
        f.note(f"the autopilot rebooted {back.size} time(s) during the tlog (time_boot_ms went back); only the part before the first reboot is replayed")
        pairs = pairs[: back[0] + 1]
        boot = boot[: back[0] + 1]
    offset_us = float(np.median([ts - b * 1000 for ts, b in pairs]))
    t0_ms = int(boot.min())
    f.time_origin_us = int(t0_ms * 1000 + offset_us)
    f.time_origin_is_unix = True

    def t_of_boot(ms: Sequence[int] | np.ndarray) -> np.ndarray:
        return (np.asarray(ms, dtype=np.float64) - t0_ms) / 1000.0

    # Messages without time_boot_ms (HEARTBEAT, NAV_CONTROLLER_OUTPUT) take the time_boot_ms of
    # the autopilot's last timed message before them: receive times in a tlog come in bursts.
    last_boot: dict[int, int] = {}
    cur: int | None = None
    for r in tlog.records:
        m = r.message
        if m is None:
            continue
        b = getattr(m, "time_boot_ms", None) if mine(m) else None
        if isinstance(b, int):
            cur = b
        elif cur is not None:       # also other senders' messages: their clocks are not PX4's
            last_boot[id(m)] = cur

    def t_of_msg(ts: float, m: object) -> float:
        b = last_boot.get(id(m))
        if b is not None:
            return (b - t0_ms) / 1000.0
        return (ts - offset_us) / 1000.0 / 1000.0 - t0_ms / 1000.0

    def collect(name: str) -> list:
        out = []
        for ts, m in tlog.messages(name):
            if cut_ts is not None and ts >= cut_ts:
                break
            if mine(m):
                out.append(m)
        return out

    def signal(name: str, msgs: list, cols: dict[str, Any], times: np.ndarray) -> Signal | None:
        if not msgs:
            return None
        vals = np.column_stack([np.asarray(v, dtype=float) for v in cols.values()])
        order = np.argsort(times, kind="stable")
        t, vals = times[order], vals[order]
        keep = np.ones(t.size, dtype=bool)
        keep[1:] = np.diff(t) > 0
        if (~keep).any():
            f.note(f"{name}: {int((~keep).sum())} repeated sample(s) (same time_boot_ms) ignored")
        return Signal(name, t[keep], vals[keep], tuple(cols))

    lp = collect("LOCAL_POSITION_NED")
    f.position = signal("LOCAL_POSITION_NED", lp, {k: [getattr(m, k) for m in lp] for k in ("x", "y", "z", "vx", "vy", "vz")},
                        t_of_boot([m.time_boot_ms for m in lp]))
    att = collect("ATTITUDE")
    if att:
        q = np.array([quat_from_euler(m.roll, m.pitch, m.yaw) for m in att])
        tt = t_of_boot([m.time_boot_ms for m in att])
        f.attitude = signal("ATTITUDE", att, {"qw": q[:, 0], "qx": q[:, 1], "qy": q[:, 2], "qz": q[:, 3]}, tt)
        f.angular_velocity = signal("ATTITUDE", att, {"p": [m.rollspeed for m in att], "q": [m.pitchspeed for m in att],
                                                      "r": [m.yawspeed for m in att]}, tt)
    else:
        f.note("no ATTITUDE messages: attitude laws cannot be replayed")
    if not lp:
        f.note("no LOCAL_POSITION_NED messages: position laws cannot be replayed")

    if ap == MAV_AUTOPILOT_ARDUPILOTMEGA:
        _ardupilot_setpoints(f, collect, t_of_boot, t_of_msg, tlog, cut_ts, mine)
    else:
        _px4_setpoints(f, collect, t_of_boot)
        _commanded_setpoints(f, tlog, cut_ts, sysid, t_of_msg)
    _modes(f, [(ts, m) for ts, m in hbs if cut_ts is None or ts < cut_ts], ap, mav_type, t_of_msg)
    ends = [s.t_s[-1] for s in (f.position, f.attitude) if s is not None and len(s)]
    f.duration_s = float(max(ends)) if ends else 0.0
    f.modes = [type(m)(m.start_s, min(m.end_s, f.duration_s) if m.end_s > f.duration_s else m.end_s, m.name, m.armed)
               for m in f.modes]
    if f.position is not None and len(f.position) and -f.position.values[0, 2] > 1.0:
        f.note(f"the log starts mid-flight ({-f.position.values[0, 2]:.1f} m above the local origin at the first sample): "
               "replayed laws start with zero integral terms there")
    for s in (f.position, f.attitude):
        if s is not None:
            find_gaps(s, f)
    if f.position is not None:
        find_jumps(f.position, f)
    if tlog.truncated_tail_bytes:
        f.note(f"tlog cut short: the last {tlog.truncated_tail_bytes} bytes are an incomplete record; every complete record was kept")
    if tlog.skipped_bytes:
        f.note(f"tlog damaged: {tlog.skipped_bytes} bytes skipped in {tlog.resyncs} place(s)")
    if tlog.unknown_ids:
        ids = ", ".join(str(i) for i in sorted(tlog.unknown_ids)[:12])
        f.note(f"{sum(tlog.unknown_ids.values())} frame(s) of message ids the common dialect does not define "
               f"({ids}; dialect-specific) were kept undecoded")
    if tlog.bad_frames:
        f.note(f"{tlog.bad_frames} MAVLink frame(s) failed their CRC and were skipped")
    return f


def _px4_setpoints(f: FlightData, collect, t_of_boot) -> None:  # type: ignore[no-untyped-def]
    pt = collect("POSITION_TARGET_LOCAL_NED")
    if pt:
        def masked(m, bit: int, v: float) -> float:  # type: ignore[no-untyped-def]
            return math.nan if m.type_mask & bit else v
        cols = {
            "x": [masked(m, 1, m.x) for m in pt], "y": [masked(m, 2, m.y) for m in pt], "z": [masked(m, 4, m.z) for m in pt],
            "vx": [masked(m, 8, m.vx) for m in pt], "vy": [masked(m, 16, m.vy) for m in pt], "vz": [masked(m, 32, m.vz) for m in pt],
            "ax": [masked(m, 64, m.afx) for m in pt], "ay": [masked(m, 128, m.afy) for m in pt], "az": [masked(m, 256, m.afz) for m in pt],
            "yaw": [masked(m, 1024, m.yaw) for m in pt],
        }
        vals = np.column_stack([np.asarray(v, float) for v in cols.values()])
        t = t_of_boot([m.time_boot_ms for m in pt])
        f.position_setpoint = Signal("POSITION_TARGET_LOCAL_NED", *_increasing(t, vals), tuple(cols))
    else:
        f.note("no POSITION_TARGET_LOCAL_NED in the tlog: no position tracking metrics")
    at = collect("ATTITUDE_TARGET")
    if at:
        t = t_of_boot([m.time_boot_ms for m in at])
        q = np.array([list(m.q) for m in at], float)
        f.attitude_setpoint = Signal("ATTITUDE_TARGET", *_increasing(t, q), ("qw", "qx", "qy", "qz"))
        w = np.array([[m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate] for m in at], float)
        f.rate_setpoint = Signal("ATTITUDE_TARGET", *_increasing(t, w), ("p", "q", "r"))
        th = np.array([[m.thrust] for m in at], float)
        f.thrust_setpoint = Signal("ATTITUDE_TARGET", *_increasing(t, th), ("thrust",))
    else:
        f.note("no ATTITUDE_TARGET in the tlog: no attitude tracking metrics")


def _commanded_setpoints(f: FlightData, tlog: TlogFile, cut_ts: int | None, sysid: int | None, t_of_msg: Any) -> None:
    """The setpoints a companion sent (SET_POSITION_TARGET_LOCAL_NED / SET_ATTITUDE_TARGET to the
    autopilot), used where the autopilot's own target streams are missing: a tlog recorded on
    the companion holds them. Their time_boot_ms is the sender's clock, so they are placed by the
    autopilot's preceding time_boot_ms."""
    def sent(name: str) -> list[tuple[float, Any]]:
        out = []
        for ts, m in tlog.messages(name):
            if cut_ts is not None and ts >= cut_ts:
                break
            if sysid is None or m.target_system in (0, sysid):
                out.append((float(t_of_msg(ts, m)), m))
        return out

    if f.position_setpoint is None:
        sp = sent("SET_POSITION_TARGET_LOCAL_NED")
        if sp:
            def masked(m: Any, bit: int, v: float) -> float:
                return math.nan if m.type_mask & bit else v
            rows = [[masked(m, 1, m.x), masked(m, 2, m.y), masked(m, 4, m.z), masked(m, 8, m.vx), masked(m, 16, m.vy),
                     masked(m, 32, m.vz), masked(m, 64, m.afx), masked(m, 128, m.afy), masked(m, 256, m.afz),
                     masked(m, 1024, m.yaw)] for _, m in sp]
            t = np.array([x for x, _ in sp])
            f.position_setpoint = Signal("SET_POSITION_TARGET_LOCAL_NED", *_increasing(t, np.array(rows, float)),
                                         ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "yaw"))
            f.note(f"position setpoints from the {len(sp)} SET_POSITION_TARGET_LOCAL_NED the companion sent")
    if f.rate_setpoint is None:
        sa = sent("SET_ATTITUDE_TARGET")
        if sa:
            t = np.array([x for x, _ in sa])
            rates = np.array([[math.nan if m.type_mask & 1 else m.body_roll_rate,
                               math.nan if m.type_mask & 2 else m.body_pitch_rate,
                               math.nan if m.type_mask & 4 else m.body_yaw_rate] for _, m in sa], float)
            f.rate_setpoint = Signal("SET_ATTITUDE_TARGET", *_increasing(t, rates), ("p", "q", "r"))
            thrust = np.array([[math.nan if m.type_mask & 64 else m.thrust] for _, m in sa], float)
            f.thrust_setpoint = Signal("SET_ATTITUDE_TARGET", *_increasing(t, thrust), ("thrust",))
            with_q = [(x, m) for x, m in sa if not m.type_mask & 128]
            if f.attitude_setpoint is None and with_q:
                tq = np.array([x for x, _ in with_q])
                f.attitude_setpoint = Signal("SET_ATTITUDE_TARGET", *_increasing(tq, np.array([list(m.q) for _, m in with_q], float)),
                                             ("qw", "qx", "qy", "qz"))
            f.note(f"rate/thrust setpoints from the {len(sa)} SET_ATTITUDE_TARGET the companion sent")


def _increasing(t: np.ndarray, vals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    order = np.argsort(t, kind="stable")
    t, vals = t[order], vals[order]
    keep = np.ones(t.size, dtype=bool)
    keep[1:] = np.diff(t) > 0
    return t[keep], vals[keep]


def _ardupilot_setpoints(f, collect, t_of_boot, t_of_msg, tlog, cut_ts, mine) -> None:  # type: ignore[no-untyped-def]
    gpi = {m.time_boot_ms: m for m in collect("GLOBAL_POSITION_INT")}
    lpn = {m.time_boot_ms: m for m in collect("LOCAL_POSITION_NED")}
    both = sorted(set(gpi) & set(lpn))
    pt = collect("POSITION_TARGET_GLOBAL_INT")
    if pt and both:
        lat0 = np.median([gpi[k].lat * 1e-7 - math.degrees(lpn[k].x / EARTH_RADIUS_M) for k in both])
        coslat = math.cos(math.radians(lat0))
        lon0 = np.median([gpi[k].lon * 1e-7 - math.degrees(lpn[k].y / (EARTH_RADIUS_M * coslat)) for k in both])
        alt0_amsl = np.median([gpi[k].alt / 1000.0 + lpn[k].z for k in both])
        alt0_rel = np.median([gpi[k].relative_alt / 1000.0 + lpn[k].z for k in both])
        rows = []
        for m in pt:
            x = math.radians(m.lat_int * 1e-7 - lat0) * EARTH_RADIUS_M
            y = math.radians(m.lon_int * 1e-7 - lon0) * EARTH_RADIUS_M * coslat
            if m.coordinate_frame in (0, 5):            # MAV_FRAME_GLOBAL(_INT): AMSL
                z = -(m.alt - alt0_amsl)
            elif m.coordinate_frame in (3, 6):          # GLOBAL_RELATIVE_ALT(_INT)
                z = -(m.alt - alt0_rel)
            else:                                       # terrain frames: no terrain model here
                z = math.nan
            ignore_pos = (m.type_mask & _TYPE_MASK_IGNORE_POS) == _TYPE_MASK_IGNORE_POS
            rows.append([math.nan] * 3 + [math.nan] * 6 + [math.nan] if ignore_pos else [x, y, z] + [math.nan] * 7)
        vals = np.array(rows, float)
        t = t_of_boot([m.time_boot_ms for m in pt])
        cols = ("x", "y", "z", "vx", "vy", "vz", "ax", "ay", "az", "yaw")
        f.position_setpoint = Signal("POSITION_TARGET_GLOBAL_INT", *_increasing(t, vals), cols)
        f.note("ArduPilot position target: POSITION_TARGET_GLOBAL_INT converted to local NED with the origin fitted "
               f"from {len(both)} GLOBAL_POSITION_INT/LOCAL_POSITION_NED pairs (flat earth)")
    else:
        f.note("no POSITION_TARGET_GLOBAL_INT (or no GLOBAL_POSITION_INT to place it): no position tracking metrics")
    nco = []
    for ts, m in tlog.messages("NAV_CONTROLLER_OUTPUT"):
        if cut_ts is not None and ts >= cut_ts:
            break
        if mine(m):
            nco.append((t_of_msg(ts, m), m))
    if nco:
        t = np.array([x for x, _ in nco])
        q = np.array([quat_from_euler(math.radians(m.nav_roll), math.radians(m.nav_pitch), math.radians(m.nav_bearing))
                      for _, m in nco])
        f.attitude_setpoint = Signal("NAV_CONTROLLER_OUTPUT", *_increasing(t, q), ("qw", "qx", "qy", "qz"))
        f.note("ArduPilot attitude target: NAV_CONTROLLER_OUTPUT nav_roll/nav_pitch with nav_bearing as the desired yaw "
               "(timed by the autopilot's preceding time_boot_ms; ArduPilot does not stream ATTITUDE_TARGET by default)")
    else:
        f.note("no NAV_CONTROLLER_OUTPUT: no attitude tracking metrics")


def _modes(f: FlightData, hbs: list, ap: int | None, mav_type: int | None, t_of_ts) -> None:  # type: ignore[no-untyped-def]
    from uamctl.replay.flight import ModeSegment

    segs: list[ModeSegment] = []
    for ts, m in hbs:
        if ap == MAV_AUTOPILOT_PX4:
            name = px4_modes.mode_name(m.custom_mode) if m.base_mode & 1 else f"BASE_MODE_{m.base_mode}"
        elif ap == MAV_AUTOPILOT_ARDUPILOTMEGA:
            name = ardupilot_modes.mode_name(mav_type or 0, m.custom_mode)
        else:
            name = f"CUSTOM_{m.custom_mode}"
        armed = bool(m.base_mode & 128)
        t = float(t_of_ts(ts, m))
        if segs and segs[-1].name == name and segs[-1].armed == armed:
            continue
        if segs:
            segs[-1] = ModeSegment(segs[-1].start_s, t, segs[-1].name, segs[-1].armed)
        segs.append(ModeSegment(t, math.inf, name, armed))
    f.modes = segs
