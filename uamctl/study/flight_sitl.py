"""Flight level of the flight studies: the companion's laws through the PX4 emulation, in lockstep.

What a user of a Pixhawk vehicle will see: the companion's control pipeline
(``uamctl.flight.control.LawController`` for position: position law → thrust + attitude →
attitude law → body rates; or an attitude law alone → body rates for Messaoui 2023) sends body-rate +
collective-thrust setpoints (SET_ATTITUDE_TARGET, type_mask 128) to the SITL's PX4 stack
(``sitl.px4.stack.Px4Stack``: commander, rate loop, allocator with PX4's desaturation, real
rotor limits), which drives the MuJoCo rotors of ``sitl.physics.plant.Plant``. The companion
reads PX4's estimate (``EstimatorOutput``: delayed and noisy, as EKF2's), not the truth; the
tracking errors are scored on the physics truth.

Simplifications, stated: the setpoint goes to the stack in-process at the companion's rate
(250 Hz), so there is no MAVLink transport latency or loss, and no flight core (its manager,
fusion, safety): the laws under test alone, fresh at the experiment's t = 0 from a shared hover.
(``sitl.lockstep`` flies the whole companion against the same SITL over encoded MAVLink; the e2e
tests do, and over UDP and a pty too); the arm is held by its servo firmware at the home pose (the servo bus of the SITL), and its
CoM from the servo angles feeds the attitude law's gravity-torque feed-forward as the product's
arm runner does (``ArmComFeed``); PX4 runs
the repository's parameter file for this vehicle (``firmware_params/uam_s500_xl430.params``).

A flight (:func:`prepare_hover`): boot on the ground at the origin, stream zero-thrust rate
setpoints, OFFBOARD, arm, climb with the product's laws (GFTSMC + IOHTC) along a quintic to the
experiment's start point and hover there. Then the law under test starts fresh with the
experiment's reference from its t = 0 (:func:`fly_position`, :func:`fly_attitude`); every law of
a study continues from a forked copy of the same hover (:func:`fork_each`), so all start from the
same state and the take-off is paid once per condition.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uamctl.constants import G0_M_S2
from uamctl.references.base import quintic_blend

COMPANION_PERIOD_S = 0.004
# The Pixhawk configured as the vehicle's users configure it (THR_MDL_FAC = the rotors' curve, so
# the companion's thrust conversion is linear in newtons; MPC_THR_HOVER; rate gains)
FIRMWARE_PARAMS = Path(__file__).resolve().parents[2] / "firmware_params" / "uam_s500_xl430.params"
_BOOT_S = 3.5        # the stack's pre-arm checks pass after this (EKF position valid at 3 s, setpoints streaming)
_CLIMB_S = 4.0
_SETTLE_S = 3.0
_NO_EULER_REF = (math.nan, math.nan, math.nan)  # position level: the attitude reference is internal to the chain


@dataclass(frozen=True, slots=True)
class FlightDisturbance:
    """Truth the companion does not know (applied to the plant before take-off)."""

    mass_scale: float = 1.0
    inertia_scale: float = 1.0
    payload_in_gripper: bool = False
    wind_ned_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_sigma_m_s: float = 0.0
    point_masses: tuple[tuple[float, tuple[float, float, float]], ...] = ()  # (kg, FRD position m)
    sensor_noise_scale: float = 1.0       # × every σ of the SITL estimator's error (sitl.sensors.estimator)
    estimator_delay_s: float = 0.0        # age of the truth the estimate describes
    motor_thrust_scale: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)  # per motor, PX4 order (degradation)


class SetpointLink:
    """The companion → PX4 link of the experiment phase: each setpoint arrives ``latency_ticks``
    companion ticks late, or is lost with probability ``loss`` (seeded); PX4 keeps the last
    setpoint it got, and a loss is also a missing offboard heartbeat (COM_OF_LOSS_T applies)."""

    def __init__(self, latency_s: float = 0.0, loss: float = 0.0, seed: int = 0) -> None:
        if not (math.isfinite(latency_s) and 0.0 <= latency_s <= 1.0):
            raise ValueError(f"link latency must be within 0..1 s, got {latency_s!r}")
        if not (math.isfinite(loss) and 0.0 <= loss < 1.0):
            raise ValueError(f"link loss must be within [0, 1), got {loss!r}")
        self.latency_ticks = int(round(latency_s / COMPANION_PERIOD_S))
        self.loss = float(loss)
        self._rng = np.random.default_rng(seed)
        self._queue: list[tuple[int, tuple[float, float, float], float]] = []
        self._tick = 0
        self.sent = 0
        self.lost = 0

    def send(self, sitl: _Sitl, rates: tuple[float, float, float], thrust_norm: float) -> None:
        """Queue this tick's setpoint and deliver the ones now due (oldest first)."""
        if self.loss > 0.0 and self._rng.uniform() < self.loss:
            self.lost += 1
        else:
            self._queue.append((self._tick + self.latency_ticks, rates, thrust_norm))
        while self._queue and self._queue[0][0] <= self._tick:
            _, r, t = self._queue.pop(0)
            sitl.send_rates(r, t)
            self.sent += 1
        self._tick += 1


@dataclass(frozen=True, slots=True)
class FlightRun:
    """Samples at every companion tick of the experiment phase (t from the experiment's 0)."""

    t_s: np.ndarray
    position_ned_m: np.ndarray      # (N, 3) truth, in the EKF's frame (origin: home at boot)
    position_ref_ned_m: np.ndarray  # (N, 3)
    euler_rad: np.ndarray           # (N, 3) truth, ZYX
    euler_ref_rad: np.ndarray       # (N, 3)
    force_cmd_n: np.ndarray         # (N, 3) position level: flying mass × commanded acceleration (NED, gravity excluded)
    torque_cmd_nm: np.ndarray       # (N, 3) attitude law's torque command (FRD)
    thrust_norm: np.ndarray         # (N,)
    rates_sp_rad_s: np.ndarray      # (N, 3)
    rotor_thrust_n: np.ndarray      # (N, 4) truth thrust of each rotor
    law_saturated: np.ndarray       # (N,) companion side: a law, tilt, thrust or rate clamp active
    motor_saturated: np.ndarray     # (N,) PX4 allocator: a motor at 0 or 1 (thrust or torque not achieved)
    wall_time_s: float
    airborne: bool                  # never touched the ground in the experiment phase
    payload_strike: bool = False    # the gripped payload touched a gear foot or the frame in the experiment phase


class ArmComFeed:
    """The product's arm feed-forward (``ArmSample.com_frd_m`` of ``uamctl.flight.arm.ArmRunner`` → ``LawController.set_arm_com``):
    the arm's CoM from the joint angles the servos report, for the attitude law's gravity torque."""

    def __init__(self, vehicle) -> None:  # type: ignore[no-untyped-def]
        from uamctl.model.kinematics import ArmGeometry

        self.geom = ArmGeometry.from_vehicle(vehicle)

    def com(self, joint_rad: np.ndarray) -> tuple[tuple[float, float, float], float]:
        from uamctl.model.kinematics import arm_com_frd_m

        r = arm_com_frd_m(self.geom, joint_rad)
        return (float(r[0]), float(r[1]), float(r[2])), float(self.geom.mass_kg)

    @staticmethod
    def gravity_torque_frd_nm(com: tuple[tuple[float, float, float], float],
                              q: tuple[float, float, float, float]) -> tuple[float, float, float]:
        """``r_com × (Rᵀ·m·g·e_z)``, the arm weight's torque about the body origin (the same
        expression as ``LawController``'s feed-forward)."""
        (rx, ry, rz), m = com
        w, x, y, z = q
        mg = m * G0_M_S2
        gx, gy, gz = 2 * (x * z - w * y) * mg, 2 * (y * z + w * x) * mg, (1 - 2 * (x * x + y * y)) * mg
        return (ry * gz - rz * gy, rz * gx - rx * gz, rx * gy - ry * gx)


def _euler_of_q(q: np.ndarray) -> tuple[float, float, float]:
    w, x, y, z = (float(c) for c in q)
    return (math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)),
            -math.asin(max(-1.0, min(1.0, 2.0 * (x * z - w * y)))),
            math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))


class _Sitl:
    """The lockstep SITL, booted, with the disturbance applied and helpers to stream setpoints."""

    def __init__(self, seed: int, physics_dt_s: float, disturbance: FlightDisturbance) -> None:
        from sitl.simulator import SitlOptions, build_sitl

        if not FIRMWARE_PARAMS.is_file():
            raise FileNotFoundError(f"{FIRMWARE_PARAMS}: the vehicle's PX4 parameter file is missing")
        self.rt = build_sitl(SitlOptions(udp=False, seed=seed, physics_dt_s=physics_dt_s, params_path=str(FIRMWARE_PARAMS)))
        self.sim = self.rt.sim
        self.stack = self.sim.stack
        self.plant = self.sim.plant
        d = disturbance
        if d.mass_scale != 1.0 or d.inertia_scale != 1.0:
            self.plant.set_model_error(mass_scale=d.mass_scale, inertia_scale=d.inertia_scale)  # type: ignore[attr-defined]
        for slot, (mass, pos) in enumerate(d.point_masses):
            self.plant.set_point_mass(slot, mass, list(pos))
        if d.payload_in_gripper:
            self.plant.attach_payload()
        if any(d.wind_ned_m_s) or d.gust_sigma_m_s:
            self.plant.set_wind(list(d.wind_ned_m_s), gust_sigma_m_s=d.gust_sigma_m_s)
        for i, scale in enumerate(d.motor_thrust_scale):
            if scale != 1.0:
                self.plant.fail_motor(i, thrust_scale=scale)
        if d.sensor_noise_scale != 1.0 or d.estimator_delay_s:
            self._configure_estimator(d.sensor_noise_scale, d.estimator_delay_s)
        self.vehicle = self.plant.vehicle  # type: ignore[attr-defined]
        # sitl.sensors.estimator: the EKF origin is the first truth it sees (the vehicle at rest now)
        self.origin_ned_m = np.asarray(self.plant.truth().position_ned_m, dtype=float).copy()

    def _configure_estimator(self, noise_scale: float, delay_s: float) -> None:
        """Scale every σ of the estimator's error and set its delay, before boot (a fresh error state)."""
        import dataclasses

        est = self.sim.sensors.estimator  # type: ignore[attr-defined]
        c = est.config
        if not (math.isfinite(noise_scale) and 0.0 <= noise_scale <= 10.0):
            raise ValueError(f"sensor noise scale must be within 0..10, got {noise_scale!r}")
        sig = ("position_noise_m", "velocity_noise_m_s", "attitude_noise_rad", "rate_noise_rad_s", "accel_noise_m_s2")
        est.config = dataclasses.replace(c, **{k: getattr(c, k) * noise_scale for k in sig})
        est.set_delay(delay_s)
        est.reset()

    def send_rates(self, rates: tuple[float, float, float], thrust_norm: float) -> None:
        from sitl.px4.interface import OffboardControlMode, RatesSetpoint

        now = self.sim.time_s
        self.stack.on_offboard_setpoint(OffboardControlMode(now, body_rate=True),
                                        RatesSetpoint(now, np.array(rates, dtype=float), np.array((0.0, 0.0, -thrust_norm))), now)

    def boot_and_arm(self) -> None:
        from sitl.px4.interface import VehicleCommand
        from uamctl.mavlink.px4_modes import NavState

        end = self.sim.time_s + _BOOT_S
        while self.sim.time_s < end - 1e-9:
            self.send_rates((0.0, 0.0, 0.0), 0.0)
            self.sim.step_until(self.sim.time_s + 0.02)
        now = self.sim.time_s
        r_mode = self.stack.handle_command(VehicleCommand(176, 1, 6, 0), now)
        r_arm = self.stack.handle_command(VehicleCommand(400, 1, 0), now)
        self.send_rates((0.0, 0.0, 0.0), 0.0)
        self.sim.step_until(self.sim.time_s + COMPANION_PERIOD_S)
        st = self.stack.status()
        if not (st.armed and st.nav_state == NavState.OFFBOARD):
            raise RuntimeError(f"SITL refused OFFBOARD/arm (mode {r_mode.result!r} {r_mode.messages}, "
                               f"arm {r_arm.result!r} {r_arm.messages})")

    def fused_state(self):  # type: ignore[no-untyped-def]
        from uamctl.estimation.fusion import FusedState

        est = self.sim.telemetry.estimate
        if est is None:
            raise RuntimeError("SITL published no estimate")
        now = self.sim.time_s
        return FusedState(now, np.asarray(est.position_ned_m), np.asarray(est.velocity_ned_m_s),
                          np.asarray(est.accel_ned_m_s2), np.asarray(est.q_wxyz),
                          np.asarray(est.angular_velocity_frd_rad_s), now - est.sample_time_s,
                          now - est.sample_time_s, 0.0, bool(est.xy_valid and est.z_valid),
                          bool(est.attitude_valid), True)

    def motor_saturated(self) -> bool:
        st = self.stack.allocator.last_status  # type: ignore[attr-defined]
        return bool(any(st.saturation_positive) or any(st.saturation_negative) or not st.torque_achieved)

    def close(self) -> None:
        self.rt.close()


def _climb_ref(start: np.ndarray, goal: np.ndarray, t: float, yaw: float):  # type: ignore[no-untyped-def]
    from uamctl.control.types import PositionReference

    if t >= _CLIMB_S:
        return PositionReference(tuple(goal), yaw_rad=yaw)
    s, ds, dds = quintic_blend(max(t, 0.0) / _CLIMB_S)
    d = goal - start
    return PositionReference(tuple(start + s * d), tuple(ds / _CLIMB_S * d), tuple(dds / _CLIMB_S**2 * d), yaw, 0.0)


@dataclass
class HoverStart:
    """A booted SITL hovering at the experiment's start point, flown there by the product's laws
    (GFTSMC + IOHTC). Every law of a study starts from the same copy of it (see :func:`fork_each`)."""

    sitl: _Sitl
    controller: object          # the take-off LawController (its hover-thrust estimate is reused)
    frame_offset_ned_m: np.ndarray
    hover_point_ned_m: np.ndarray
    prepare_wall_time_s: float
    arm_feedforward: bool = False

    def close(self) -> None:
        self.sitl.close()


def prepare_hover(hover_point_ned_m: tuple[float, float, float], yaw_rad: float, *, disturbance: FlightDisturbance,
                  seed: int = 0, physics_dt_s: float = 0.0005, height_above_ground: bool = False,
                  arm_feedforward: bool | None = None) -> HoverStart:
    """Boot, arm in OFFBOARD, climb along a quintic and hover at ``hover_point_ned_m`` (EKF frame;
    with ``height_above_ground`` its z is taken as up from the ground under the vehicle).
    ``arm_feedforward``: feed the arm's CoM (gravity torque) to the attitude law; ``None`` follows
    the product's default flight config (``control.arm_feedforward``, "off" since the SITL showed
    it does not help through PX4's body-rate interface); the experiment phase uses the same choice."""
    if arm_feedforward is None:
        from uamctl.app_config import ControlConfig

        arm_feedforward = ControlConfig().arm_feedforward != "off"
    from uamctl.flight.control import LawController

    t_wall = time.perf_counter()
    s = _Sitl(seed, physics_dt_s, disturbance)
    try:
        ctl = LawController("gftsmc", "iohtc", s.vehicle)
        arm = ArmComFeed(s.vehicle) if arm_feedforward else None
        s.boot_and_arm()
        ctl.reset()
        ground = np.asarray(s.fused_state().position_ned_m, dtype=float)
        goal = np.asarray(hover_point_ned_m, dtype=float) + (ground * (0, 0, 1) if height_above_ground else 0.0)
        t_start = s.sim.time_s
        dt = COMPANION_PERIOD_S
        while s.sim.time_s < t_start + _CLIMB_S + _SETTLE_S - 1e-9:
            fs = s.fused_state()
            ctl.set_in_air(bool(-(fs.position_ned_m[2] - ground[2]) > 0.3))
            if arm is not None:
                ctl.set_arm_com(*arm.com(s.plant.servo_positions_rad()[:-1]))
            sp = ctl.update(fs, _climb_ref(ground, goal, s.sim.time_s - t_start, yaw_rad), dt)
            s.send_rates(sp.rates_frd_rad_s, sp.thrust_norm)
            s.sim.step_until(s.sim.time_s + dt)
    except BaseException:
        s.close()
        raise
    # the EKF's origin is the truth position at boot: truth → the companion's frame (the estimate's
    # own wandering error stays in the scored error: the vehicle flies on it)
    return HoverStart(s, ctl, -s.origin_ned_m, goal, time.perf_counter() - t_wall, arm_feedforward)


def fork_each(prepare, runners: list) -> list:  # type: ignore[no-untyped-def,type-arg]
    """``[runner(prepare()) for runner in runners]``, preparing once: each runner continues from a
    forked copy of the prepared state (the whole lockstep SITL is copied exactly, so every law
    starts from the same hover), at most two at a time (the machine's cores). Without ``fork``
    (not Linux/macOS) each runner gets its own ``prepare()`` in this process (same seed, same state)."""
    import multiprocessing as mp

    if "fork" not in mp.get_all_start_methods():
        out = []
        for r in runners:
            prep = prepare()
            try:
                out.append(r(prep))
            finally:
                prep.close()
        return out
    ctx = mp.get_context("fork")
    prep = prepare()
    results: list = [None] * len(runners)  # type: ignore[type-arg]
    try:
        pending = list(enumerate(runners))
        running: list = []  # type: ignore[type-arg]
        while pending or running:
            while pending and len(running) < 2:
                i, r = pending.pop(0)
                rx, tx = ctx.Pipe(duplex=False)

                def child(r=r, tx=tx) -> None:  # type: ignore[no-untyped-def]
                    try:
                        tx.send(("ok", r(prep)))
                    except BaseException as exc:  # reported to the parent, re-raised there
                        tx.send(("error", f"{type(exc).__name__}: {exc}"))
                    finally:
                        tx.close()

                proc = ctx.Process(target=child, daemon=True)
                proc.start()
                tx.close()
                running.append((i, proc, rx))
            i, proc, rx = running.pop(0)
            status, value = rx.recv()
            proc.join()
            if status != "ok":
                raise RuntimeError(f"flight run {i} failed: {value}")
            results[i] = value
    finally:
        prep.close()
    return results


def fork_call(fn, arg):  # type: ignore[no-untyped-def]
    """``fn(arg)`` in a forked child (``os.fork``; the caller's state, e.g. a prepared hover, is
    copied exactly and left untouched), the result pickled back. Works in daemonic worker processes
    (which multiprocessing forbids to have children). Raises RuntimeError with the child's error."""
    import os
    import pickle

    rfd, wfd = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: compute, send, leave without running the parent's cleanup
        os.close(rfd)
        try:
            try:
                payload = pickle.dumps(("ok", fn(arg)))
            except BaseException as exc:  # reported to the parent
                payload = pickle.dumps(("error", f"{type(exc).__name__}: {exc}"))
            with os.fdopen(wfd, "wb") as f:
                f.write(payload)
        finally:
            os._exit(0)
    os.close(wfd)
    with os.fdopen(rfd, "rb") as f:
        data = f.read()
    _, status_code = os.waitpid(pid, 0)
    if not data:
        raise RuntimeError(f"forked run died without a result (wait status {status_code})")
    status, value = pickle.loads(data)
    if status != "ok":
        raise RuntimeError(value)
    return value


LOG_DIR: list[str] = []
"""Where the flight level records its flights (``uamctl study --log-dir``; empty: not recorded)."""


def record_flights_to(log_dir: str | None) -> None:
    """Record every flight-level experiment from now on (in this process and the forked ones)
    with the product's flight recorder, one PX4-named log per law run in ``log_dir``."""
    LOG_DIR[:] = [log_dir] if log_dir else []


def _flight_log(what: str, law: str, now_s: float):  # type: ignore[no-untyped-def]
    if not LOG_DIR:
        return None
    from uamctl.flight.flight_log import open_flight_recorder

    return open_flight_recorder(LOG_DIR[0], now_s, info={"mission": what, "uam_command": "study",
                                                          "uam_study_law": law}).start()


def fly_position(prep: HoverStart, position_law: str, trajectory, duration_s: float, *,  # type: ignore[no-untyped-def]
                 attitude_law: str = "iohtc", position_gains=None, attitude_gains=None,
                 link: SetpointLink | None = None,
                 arm_com_error_frd_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> FlightRun:
    """UAM-GFTSMC 2022's experiment at flight level from ``prep``'s hover: ``position_law`` (+ the
    product's ``attitude_law``) fresh at t = 0, the reference ``trajectory`` from its t = 0.
    ``*_gains``: a gains object or table (None = the registry's defaults); ``link``: latency and
    loss of the setpoints (None = delivered at once); ``arm_com_error_frd_m``: the error of the
    arm CoM the feed-forward is told (only with ``prep.arm_feedforward``)."""
    from uamctl.control.registry import make_attitude_law, make_position_law
    from uamctl.control.types import PositionReference
    from uamctl.flight.control import LawController

    t_wall = time.perf_counter()
    s = prep.sitl
    ctl = LawController(position_law, attitude_law, s.vehicle)
    if position_gains is not None:
        ctl.position_law = make_position_law(position_law, position_gains)
    if attitude_gains is not None:
        ctl.attitude_law = make_attitude_law(attitude_law, attitude_gains)
    if any(arm_com_error_frd_m) and not prep.arm_feedforward:
        raise ValueError("an arm-CoM error needs the arm feed-forward on (prepare_hover(arm_feedforward=True))")
    send = s.send_rates if link is None else (lambda r, t: link.send(s, r, t))
    ctl.hte = prep.controller.hte  # type: ignore[attr-defined]  # the hover thrust learnt so far
    ctl.set_in_air(True)
    arm = ArmComFeed(s.vehicle) if prep.arm_feedforward else None
    mass = ctl.mass_kg
    dt = COMPANION_PERIOD_S
    n = int(round(duration_s / dt))
    rec = _Recorder(n)
    t0 = s.sim.time_s
    log = _flight_log("position experiment", position_law, t0)
    airborne, strike = True, False
    for k in range(n):
        t = k * dt
        ref: PositionReference = trajectory.sample(t)
        fs = s.fused_state()
        if arm is not None:
            (cx, cy, cz), m_arm = arm.com(s.plant.servo_positions_rad()[:-1])
            ex, ey, ez = arm_com_error_frd_m
            ctl.set_arm_com((cx + ex, cy + ey, cz + ez), m_arm)
        sp = ctl.update(fs, ref, dt)
        send(sp.rates_frd_rad_s, sp.thrust_norm)
        acc = ctl.position_law.status().output
        aa = ctl.attitude_law.status().output
        truth = s.plant.truth()
        airborne &= not truth.on_ground
        strike = strike or (truth.payload_attached and s.plant.payload_strikes_vehicle())
        rec.put(k, t, truth, prep.frame_offset_ned_m, ref.position_ned_m, _NO_EULER_REF, np.asarray(acc) * mass, aa,
                sp.rates_frd_rad_s, sp.thrust_norm, truth.rotor_thrust_n, sp.saturated, s.motor_saturated())
        if log is not None:
            from uamctl.flight.flight_log import record_law_tick

            record_law_tick(log, s.sim.time_s, t, fs, ref, ctl.law_status() or (None, None), sp.rates_frd_rad_s,
                            sp.thrust_norm, ctl.attitude_target_q_wxyz, sp.saturated)
        s.sim.step_until(t0 + (k + 1) * dt)
    if log is not None:
        log.close(result="flown (study flight level)" if airborne else "touched the ground")
    return rec.result(time.perf_counter() - t_wall + prep.prepare_wall_time_s, airborne, strike)


class _Recorder:
    def __init__(self, n: int) -> None:
        self.t = np.empty(n)
        self.p, self.pr, self.e, self.er, self.f, self.tq, self.rates = (np.empty((n, 3)) for _ in range(7))
        self.thr = np.empty(n)
        self.motor = np.empty((n, 4))
        self.ls = np.zeros(n, dtype=bool)
        self.ms = np.zeros(n, dtype=bool)

    def put(self, k, t, truth, offset, p_ref, e_ref, force, torque, rates, thrust, motor, law_sat, motor_sat) -> None:  # type: ignore[no-untyped-def]
        self.t[k] = t
        self.p[k] = truth.position_ned_m + offset
        self.pr[k] = p_ref
        self.e[k] = _euler_of_q(truth.q_wxyz)
        self.er[k] = e_ref
        self.f[k] = force
        self.tq[k] = torque
        self.rates[k] = rates
        self.thr[k] = thrust
        self.motor[k] = motor
        self.ls[k] = law_sat
        self.ms[k] = motor_sat

    def result(self, wall: float, airborne: bool, payload_strike: bool) -> FlightRun:
        return FlightRun(self.t, self.p, self.pr, self.e, self.er, self.f, self.tq, self.thr, self.rates, self.motor,
                         self.ls, self.ms, wall, airborne, payload_strike)


@dataclass(frozen=True, slots=True, kw_only=True)
class AltitudeHold:
    """Collective thrust while an attitude law flies alone (Messaoui 2023): a PD on the height error
    over the learnt hover thrust, tilt-compensated. Horizontal position is not held (the
    sinusoids tilt the vehicle, so it drifts, as it would on the paper's reference)."""

    kp_1_s2: float = 2.0
    kd_1_s: float = 2.5
    tilt_floor: float = 0.5   # cos(tilt) below this is not compensated further


def fly_attitude(prep: HoverStart, attitude_law: str, reference, duration_s: float, *,  # type: ignore[no-untyped-def]
                 hold: AltitudeHold | None = None, attitude_gains=None, link: SetpointLink | None = None,
                 arm_com_error_frd_m: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> FlightRun:
    """Messaoui 2023's experiment at flight level from ``prep``'s hover: ``attitude_law`` (fresh) →
    body rates → PX4, collective thrust by :class:`AltitudeHold` about the hover point.
    ``attitude_gains``, ``link``, ``arm_com_error_frd_m``: as :func:`fly_position`."""
    from uamctl.control.rate_command import RateCommandConverter
    from uamctl.control.registry import make_attitude_law
    from uamctl.control.types import AttitudeState

    t_wall = time.perf_counter()
    hold = hold or AltitudeHold()
    s = prep.sitl
    hover = prep.controller.hte.hover_thrust_norm  # type: ignore[attr-defined]  # learnt in the hover
    law = make_attitude_law(attitude_law, attitude_gains)
    rates = RateCommandConverter()
    if any(arm_com_error_frd_m) and not prep.arm_feedforward:
        raise ValueError("an arm-CoM error needs the arm feed-forward on (prepare_hover(arm_feedforward=True))")
    send = s.send_rates if link is None else (lambda r, t: link.send(s, r, t))
    arm = ArmComFeed(s.vehicle) if prep.arm_feedforward else None
    dt = COMPANION_PERIOD_S
    n = int(round(duration_s / dt))
    rec = _Recorder(n)
    t0 = s.sim.time_s
    airborne, strike = True, False
    z_goal = float(prep.hover_point_ned_m[2])
    log = _flight_log("attitude experiment", attitude_law, t0)
    for k in range(n):
        t = k * dt
        ref = reference.sample(t)
        fs = s.fused_state()
        q, w = fs.q_wxyz, fs.angular_velocity_frd_rad_s
        qt = (float(q[0]), float(q[1]), float(q[2]), float(q[3]))
        # the arm's weight is known to the product (feed-forward); the 130 g load is not
        if arm is not None:
            (cx, cy, cz), m_arm = arm.com(s.plant.servo_positions_rad()[:-1])
            ex, ey, ez = arm_com_error_frd_m
            tq_arm = arm.gravity_torque_frd_nm(((cx + ex, cy + ey, cz + ez), m_arm), qt)
        else:
            tq_arm = (0.0, 0.0, 0.0)
        ast = AttitudeState(qt, (float(w[0]), float(w[1]), float(w[2])), tq_arm)
        cmd = law.update(ast, ref, dt)
        rc = rates.update(ast, cmd, dt)
        r22 = 1.0 - 2.0 * (float(q[1]) ** 2 + float(q[2]) ** 2)  # cos φ cos θ
        # height error and climb rate (up positive): a_up = kp·(h_goal − h) − kd·ḣ
        a_up = hold.kp_1_s2 * (float(fs.position_ned_m[2]) - z_goal) + hold.kd_1_s * float(fs.velocity_ned_m_s[2])
        thrust = hover * (1.0 + a_up / G0_M_S2) / max(r22, hold.tilt_floor)
        thrust = min(max(thrust, 0.05), 0.9)
        send(rc.body_rate_frd_rad_s, thrust)
        truth = s.plant.truth()
        airborne &= not truth.on_ground
        strike = strike or (truth.payload_attached and s.plant.payload_strikes_vehicle())
        rec.put(k, t, truth, prep.frame_offset_ned_m, (math.nan, math.nan, math.nan), ref.euler_rad, (0.0, 0.0, 0.0),
                cmd.torque_frd_nm, rc.body_rate_frd_rad_s, thrust, truth.rotor_thrust_n,
                any(cmd.saturated) or any(rc.saturated), s.motor_saturated())
        if log is not None:
            from uamctl.flight.flight_log import record_law_tick

            record_law_tick(log, s.sim.time_s, t, fs, None, (None, law.status()), rc.body_rate_frd_rad_s, thrust,
                            ref.q_wxyz, any(cmd.saturated) or any(rc.saturated))
        s.sim.step_until(t0 + (k + 1) * dt)
    if log is not None:
        log.close(result="flown (study flight level)" if airborne else "touched the ground")
    return rec.result(time.perf_counter() - t_wall + prep.prepare_wall_time_s, airborne, strike)
