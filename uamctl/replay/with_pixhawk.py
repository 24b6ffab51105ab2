"""Both sides of the link on one time base: the companion's ULog beside the Pixhawk's own.

``uamctl replay COMPANION.ulg --with PIXHAWK.ulg`` puts the two logs on PX4's clock and shows
what the companion commanded beside what PX4 did with it.

**Time base.** The companion logs ``uam_link_stats.timesync_offset_s`` once a second: PX4's boot
clock minus the log's clock, from MAVLink TIMESYNC (the minimum-round-trip sample), so PX4's time
of a companion sample is ``t_log + offset``. The median of the logged offsets is used (their
spread is reported: it is the clocks' drift plus the estimator's noise). A companion log without
TIMESYNC is aligned on the setpoints themselves (below): the offset is then the smallest
send-to-receipt difference, so latencies are relative to the fastest message, and that is said.

**Matching setpoints.** In OFFBOARD with body rates, PX4's ``vehicle_rates_setpoint`` is what
``mavlink_receiver`` published on receipt of SET_ATTITUDE_TARGET: the float32 values the
companion sent, stamped with PX4's receipt time. Each of PX4's records is matched to the
companion's ``uam_command`` with bit-identical roll/pitch/yaw rates and thrust (values sent once
only; a repeated value is ambiguous and skipped), which gives, per message, the one-way latency
``t_px4_receipt − (t_sent + offset)`` (``t_sent`` is the start of the control cycle that computed
it: the cycle's compute time, the link and PX4's input polling are all in it).

**Comparison** (on PX4's clock, where both logs have data): the rate the companion commanded,
PX4's rate setpoint and PX4's measured rate (``vehicle_angular_velocity``) per axis, the
commanded collective thrust against PX4's thrust setpoint and the mean motor command
(``actuator_motors``). Numbers: how many of PX4's OFFBOARD rate setpoints are a sent command bit
for bit (and how many were never sent: PX4 flying on something else), RMS per axis of PX4's
measured rate against the command (shifted by the median latency) and against PX4's own
setpoint (PX4's rate loop), latency p50/p95/max, TIMESYNC RTT p50/max. (A setpoint-minus-command
RMS is not given: for the matched setpoints it is zero by construction, and on commands that
change every cycle a latency jitter of one tick makes it large without saying anything.)
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field

import numpy as np

from uamctl.logs.ulog_reader import TopicData, ULogFile, read_ulog
from uamctl.mavlink.px4_modes import NavState


class WithError(ValueError):
    """The logs cannot be put side by side (named in the message)."""


@dataclass(frozen=True, slots=True)
class TimeBase:
    offset_us: float          # PX4 time = companion log time + offset (the median; see to_px4_us)
    method: str               # "timesync" or "matched setpoints"
    offset_spread_us: float   # max - min of the logged offsets (timesync)
    rtt_s: np.ndarray         # TIMESYNC round trips logged (may be empty)
    sample_t_us: np.ndarray = field(default_factory=lambda: np.array([]))   # log time of each offset
    sample_offset_us: np.ndarray = field(default_factory=lambda: np.array([]))

    def to_px4_us(self, t_log_us: np.ndarray) -> np.ndarray:
        """PX4's time of companion log times: the logged offsets interpolated (the two clocks drift
        apart when the autopilot's clock runs slow or fast, e.g. a SITL behind the wall clock)."""
        if self.sample_t_us.size >= 2:
            return t_log_us + np.interp(t_log_us, self.sample_t_us, self.sample_offset_us)
        return t_log_us + self.offset_us


@dataclass(slots=True)
class Series:
    t_s: np.ndarray           # PX4 clock, seconds since PX4's boot
    values: np.ndarray        # (n, k)


@dataclass(slots=True)
class SideBySide:
    companion_path: str
    pixhawk_path: str
    base: TimeBase
    commanded_rates: Series
    commanded_thrust: Series
    px4_rates_sp: Series
    px4_thrust_sp: Series
    px4_rates: Series
    px4_motors: Series
    latency_s: np.ndarray            # per matched setpoint
    latency_t_s: np.ndarray          # its PX4 receipt time
    matched: int = 0
    px4_setpoints: int = 0
    px4_setpoints_in_window: int = 0     # while PX4 was in OFFBOARD (its nav_state) and commands came
    ambiguous: int = 0                   # of those, values the companion sent more than once
    not_sent: int = 0                    # of those, values the companion never sent
    window_s: tuple[float, float] = (math.nan, math.nan)
    rate_rms_rad_s: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    px4_tracking_rms_rad_s: tuple[float, float, float] = (math.nan, math.nan, math.nan)
    shift_s: float = 0.0
    thrust_vs_motor_mean: float = math.nan
    notes: list[str] = field(default_factory=list)


def _need(log: ULogFile, name: str, what: str) -> TopicData:
    t = log.topic(name)
    if t is None or len(t) == 0:
        raise WithError(f"{log.path}: no {name} records ({what})")
    return t


def _col(t: TopicData, name: str) -> np.ndarray:
    if not t.has(name):
        raise WithError(f"topic {t.name} has no field {name}")
    return np.asarray(t.data[name])


def _keys(roll: np.ndarray, pitch: np.ndarray, yaw: np.ndarray, thrust: np.ndarray) -> list[bytes]:
    stack = np.stack([roll.astype(np.float32), pitch.astype(np.float32), yaw.astype(np.float32),
                      thrust.astype(np.float32)], axis=1)
    return [row.tobytes() for row in stack]


def _commands(companion: ULogFile) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body-rate commands: time (µs, log clock), rates (n, 3) rad/s, thrust (n,) 0..1."""
    cmd = _need(companion, "uam_command", "the setpoints the companion sent")
    t = cmd.timestamp_us.astype(np.float64)
    rates = cmd.vector("body_rate_frd_rad_s", 3)
    if rates is None:
        raise WithError(f"{companion.path}: uam_command has no body_rate_frd_rad_s")
    thrust = _col(cmd, "thrust_norm").astype(np.float64)
    kind = _col(cmd, "kind") if cmd.has("kind") else np.zeros(len(t))
    ok = (kind == 0) & np.all(np.isfinite(rates), axis=1) & np.isfinite(thrust)
    if not np.any(ok):
        raise WithError(f"{companion.path}: no body-rate setpoints (SET_ATTITUDE_TARGET rates + thrust) were sent")
    return t[ok], rates[ok], thrust[ok]


def _px4_rates_sp(pixhawk: ULogFile) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    sp = _need(pixhawk, "vehicle_rates_setpoint", "PX4's rate setpoint")
    t = sp.timestamp_us.astype(np.float64)
    rates = np.stack([_col(sp, "roll"), _col(sp, "pitch"), _col(sp, "yaw")], axis=1).astype(np.float64)
    thrust = -np.asarray(sp.data.get("thrust_body[2]", np.full(len(t), np.nan)), dtype=np.float64)
    return t, rates, thrust


def _match(c_t: np.ndarray, c_rates: np.ndarray, c_thrust: np.ndarray, p_t: np.ndarray, p_rates: np.ndarray,
           p_thrust: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pairs (companion index, PX4 index) of bit-identical setpoints sent once, and per PX4
    record how often its value was sent (0: never, as from PX4's own attitude controller)."""
    ckeys = _keys(c_rates[:, 0], c_rates[:, 1], c_rates[:, 2], c_thrust)
    count: dict[bytes, int] = {}
    where: dict[bytes, int] = {}
    for i, k in enumerate(ckeys):
        count[k] = count.get(k, 0) + 1
        where[k] = i
    pkeys = _keys(p_rates[:, 0], p_rates[:, 1], p_rates[:, 2], p_thrust)
    ci, pi = [], []
    sent = np.zeros(len(pkeys), dtype=np.int64)
    for j, k in enumerate(pkeys):
        sent[j] = count.get(k, 0)
        if sent[j] == 1:
            ci.append(where[k])
            pi.append(j)
    return np.asarray(ci, dtype=np.int64), np.asarray(pi, dtype=np.int64), sent


def time_base(companion: ULogFile, c_t: np.ndarray, p_t: np.ndarray, ci: np.ndarray, pi: np.ndarray) -> TimeBase:
    ls = companion.topic("uam_link_stats")
    rtt = np.array([])
    if ls is not None and ls.has("timesync_offset_s"):
        off = np.asarray(ls.data["timesync_offset_s"], dtype=np.float64)
        if ls.has("timesync_rtt_s"):
            r = np.asarray(ls.data["timesync_rtt_s"], dtype=np.float64)
            rtt = r[np.isfinite(r)]
        ok = np.isfinite(off)
        t_off = ls.timestamp_us.astype(np.float64)[ok]
        off = off[ok]
        if off.size:
            return TimeBase(float(np.median(off)) * 1e6, "timesync", float(off.max() - off.min()) * 1e6, rtt,
                            t_off, off * 1e6)
    if ci.size == 0:
        raise WithError("the companion log has no TIMESYNC offset and no setpoint of it appears in PX4's "
                        "vehicle_rates_setpoint: the logs cannot be aligned (same flight? OFFBOARD body rates?)")
    diffs = p_t[pi] - c_t[ci]
    return TimeBase(float(np.min(diffs)), "matched setpoints", math.nan, rtt)


def _interp(t_src: np.ndarray, v: np.ndarray, t: np.ndarray) -> np.ndarray:
    if v.ndim == 1:
        return np.interp(t, t_src, v, left=np.nan, right=np.nan)
    return np.stack([np.interp(t, t_src, v[:, k], left=np.nan, right=np.nan) for k in range(v.shape[1])], axis=1)


def side_by_side(companion_path: str, pixhawk_path: str) -> SideBySide:
    companion = read_ulog(companion_path)
    pixhawk = read_ulog(pixhawk_path)
    c_t, c_rates, c_thrust = _commands(companion)
    p_t, p_rates, p_thrust = _px4_rates_sp(pixhawk)
    ci, pi, sent = _match(c_t, c_rates, c_thrust, p_t, p_rates, p_thrust)
    base = time_base(companion, c_t, p_t, ci, pi)
    notes: list[str] = []
    if base.method != "timesync":
        notes.append("no TIMESYNC offset in the companion log: aligned on matched setpoints, so the latencies are "
                     "relative to the fastest message (add its minimum one-way delay)")
    c_px4_us = base.to_px4_us(c_t)
    c_px4_s = c_px4_us / 1e6
    p_s = p_t / 1e6
    av = _need(pixhawk, "vehicle_angular_velocity", "PX4's measured body rates")
    av_t = av.timestamp_us.astype(np.float64) / 1e6
    av_xyz = av.vector("xyz", 3)
    if av_xyz is None:
        raise WithError(f"{pixhawk_path}: vehicle_angular_velocity has no xyz")
    mot = pixhawk.topic("actuator_motors")
    if mot is not None and len(mot):
        m_t = mot.timestamp_us.astype(np.float64) / 1e6
        controls = [np.asarray(mot.data[f"control[{i}]"], dtype=np.float64) for i in range(4) if mot.has(f"control[{i}]")]
        m_v = np.stack(controls, axis=1) if controls else np.zeros((len(m_t), 0))
    else:
        m_t, m_v = np.array([]), np.zeros((0, 4))
        notes.append("PX4's log has no actuator_motors")
    latency = (p_t[pi] - c_px4_us[ci]) / 1e6
    out = SideBySide(
        companion_path, pixhawk_path, base,
        Series(c_px4_s, c_rates), Series(c_px4_s, c_thrust[:, None]),
        Series(p_s, p_rates), Series(p_s, p_thrust[:, None]),
        Series(av_t, av_xyz.astype(np.float64)), Series(m_t, m_v),
        latency, p_s[pi], matched=int(ci.size), px4_setpoints=int(len(p_t)), notes=notes,
    )
    lo = max(c_px4_s[0], av_t[0])
    hi = min(c_px4_s[-1], av_t[-1])
    if not hi > lo:
        raise WithError(f"the logs do not overlap on PX4's clock (companion {c_px4_s[0]:.1f}-{c_px4_s[-1]:.1f} s, "
                        f"PX4 {av_t[0]:.1f}-{av_t[-1]:.1f} s after its boot): are they of the same flight?")
    out.window_s = (float(lo), float(hi))
    offboard = _in_offboard(pixhawk, p_t)
    window = offboard & (p_s >= c_px4_s[0]) & (p_s <= c_px4_s[-1] + 0.1)
    out.px4_setpoints_in_window = int(np.count_nonzero(window))
    out.ambiguous = int(np.count_nonzero(window & (sent > 1)))
    out.not_sent = int(np.count_nonzero(window & (sent == 0)))
    grid = np.arange(lo, hi, 0.004)
    # the commands as PX4 had them: shifted by the median setpoint latency
    shift = float(np.median(latency)) if latency.size else 0.0
    out.shift_s = shift
    cmd_at_px4 = c_px4_s + shift
    meas_g = _interp(av_t, av_xyz.astype(np.float64), grid)
    err = meas_g - _interp_hold(cmd_at_px4, c_rates, grid)
    out.rate_rms_rad_s = _rms3(err)
    sp_in = window & (p_s >= lo) & (p_s <= hi)
    if np.any(sp_in):
        out.px4_tracking_rms_rad_s = _rms3(_interp(av_t, av_xyz.astype(np.float64), p_s[sp_in]) - p_rates[sp_in])
    if m_v.shape[1] == 4 and len(m_t):
        mean_motor = _interp(m_t, np.nanmean(m_v, axis=1), grid)
        thr = _interp_hold(cmd_at_px4, c_thrust, grid)
        ok = np.isfinite(mean_motor) & np.isfinite(thr)
        if np.any(ok):
            out.thrust_vs_motor_mean = float(np.mean(mean_motor[ok] - thr[ok]))
    return out


def _in_offboard(pixhawk: ULogFile, t_us: np.ndarray) -> np.ndarray:
    """Whether PX4's nav_state was OFFBOARD at each time (vehicle_status, held between records)."""
    st = pixhawk.topic("vehicle_status")
    if st is None or len(st) == 0 or not st.has("nav_state"):
        return np.ones(len(t_us), dtype=bool)
    idx = np.searchsorted(st.timestamp_us.astype(np.float64), t_us, side="right") - 1
    nav = np.asarray(st.data["nav_state"])[np.clip(idx, 0, len(st) - 1)]
    return (nav == NavState.OFFBOARD) & (idx >= 0)


def _rms3(err: np.ndarray) -> tuple[float, float, float]:
    r = [float(np.sqrt(np.nanmean(err[:, k] ** 2))) if np.any(np.isfinite(err[:, k])) else math.nan for k in range(3)]
    return r[0], r[1], r[2]


def _interp_hold(t_src: np.ndarray, v: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The setpoint in force at ``t`` (zero-order hold: a setpoint holds until the next one)."""
    idx = np.searchsorted(t_src, t, side="right") - 1
    out = v[np.clip(idx, 0, len(v) - 1)].astype(np.float64)
    out[idx < 0] = np.nan
    return out


def _pct(a: np.ndarray, q: float) -> float:
    return float(np.percentile(a, q)) if a.size else math.nan


def report_lines(s: SideBySide) -> list[str]:
    b = s.base
    lines = [f"companion {s.companion_path} beside PX4 {s.pixhawk_path}"]
    if b.method == "timesync":
        lines.append(f"time base: TIMESYNC, PX4 clock = companion log clock {'+' if b.offset_us >= 0 else '−'} {abs(b.offset_us) / 1e6:.6f} s "
                     f"(logged offsets spread {b.offset_spread_us / 1e3:.3f} ms)")
    else:
        lines.append(f"time base: matched setpoints, PX4 clock = companion log clock {'+' if b.offset_us >= 0 else '−'} {abs(b.offset_us) / 1e6:.6f} s")
    lo, hi = s.window_s
    lines.append(f"overlap on PX4's clock: {lo:.2f} – {hi:.2f} s ({hi - lo:.1f} s)")
    lines.append(f"PX4 rate setpoints logged in OFFBOARD while the companion sent body rates: "
                 f"{s.px4_setpoints_in_window} ({s.px4_setpoints} in all): {s.matched} equal to one sent command "
                 f"bit for bit, {s.ambiguous} equal to a value sent more than once, {s.not_sent} never sent")
    lines.append(f"body rates, rad/s RMS (commands shifted by the median latency, {s.shift_s * 1e3:.1f} ms)"
                 "      roll     pitch       yaw")
    lines.append("  PX4 measured rate − companion command               " + "".join(f"{x:10.4f}" for x in s.rate_rms_rad_s))
    lines.append("  PX4 measured rate − PX4 rate setpoint (PX4's loop)  " + "".join(f"{x:10.4f}" for x in s.px4_tracking_rms_rad_s))
    if math.isfinite(s.thrust_vs_motor_mean):
        lines.append(f"thrust: mean motor command − commanded collective thrust {s.thrust_vs_motor_mean:+.4f} "
                     "(PX4's thrust curve and idle raise the motor commands above the collective)")
    lat = s.latency_s * 1e3
    if lat.size:
        lines.append(f"setpoint latency (cycle start → PX4 receipt), ms: p50 {_pct(lat, 50):.2f}  p95 "
                     f"{_pct(lat, 95):.2f}  max {float(lat.max()):.2f}  min {float(lat.min()):.2f}  (n={lat.size})")
    if b.rtt_s.size:
        r = b.rtt_s * 1e3
        lines.append(f"TIMESYNC round trip, ms: p50 {_pct(r, 50):.2f}  max {float(r.max()):.2f}  (n={r.size})")
    lines += [f"note: {n}" for n in s.notes]
    return lines


def write_plots(s: SideBySide, out_dir: str) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    os.makedirs(out_dir, exist_ok=True)
    lo, hi = s.window_s
    paths = []
    fig, axes = plt.subplots(4, 1, figsize=(11, 10), sharex=True)
    names = ("roll rate", "pitch rate", "yaw rate")
    for k, ax in enumerate(axes[:3]):
        ax.step(s.commanded_rates.t_s, s.commanded_rates.values[:, k], where="post", lw=1.0,
                label="companion commanded", color="C0")
        ax.plot(s.px4_rates_sp.t_s, s.px4_rates_sp.values[:, k], ".", ms=3, label="PX4 vehicle_rates_setpoint",
                color="C1")
        ax.plot(s.px4_rates.t_s, s.px4_rates.values[:, k], lw=0.8, label="PX4 measured (vehicle_angular_velocity)",
                color="C2")
        ax.set_ylabel(f"{names[k]} (rad/s)")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8, loc="upper right")
    ax = axes[3]
    ax.step(s.commanded_thrust.t_s, s.commanded_thrust.values[:, 0], where="post", lw=1.0,
            label="companion commanded thrust", color="C0")
    ax.plot(s.px4_thrust_sp.t_s, s.px4_thrust_sp.values[:, 0], ".", ms=3, label="PX4 −thrust_body[2]", color="C1")
    if s.px4_motors.values.shape[1]:
        for i in range(s.px4_motors.values.shape[1]):
            ax.plot(s.px4_motors.t_s, s.px4_motors.values[:, i], lw=0.7, alpha=0.7,
                    label="PX4 actuator_motors" if i == 0 else None, color=f"C{3 + i}")
    ax.set_ylabel("thrust / motor (0..1)")
    ax.set_xlabel("PX4 time since boot (s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    for a in axes:
        a.set_xlim(lo, hi)
    fig.suptitle(f"companion commands beside PX4 ({s.base.method} time base)")
    fig.tight_layout()
    p = os.path.join(out_dir, "with_pixhawk_rates_thrust.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 3.8))
    lat = s.latency_s * 1e3
    if lat.size:
        a1.plot(s.latency_t_s, lat, ".", ms=3)
        a2.hist(lat, bins=40)
    a1.set_xlabel("PX4 time since boot (s)")
    a1.set_ylabel("setpoint latency (ms)")
    a1.grid(alpha=0.3)
    a2.set_xlabel("setpoint latency (ms): companion cycle start → PX4 receipt")
    a2.set_ylabel("setpoints")
    if s.base.rtt_s.size:
        a2.axvline(float(np.median(s.base.rtt_s)) * 1e3 / 2, color="C3", ls="--", label="TIMESYNC RTT/2 (median)")
        a2.legend(fontsize=8)
    fig.tight_layout()
    p = os.path.join(out_dir, "with_pixhawk_latency.png")
    fig.savefig(p, dpi=110)
    plt.close(fig)
    paths.append(p)
    return paths
