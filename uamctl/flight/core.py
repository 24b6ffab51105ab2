"""The flight core: link client + fusion + flight manager + controller + safety, sans-IO.

``FlightCore`` owns no socket and no clock. It is the link transport's endpoint: the asyncio
runner (``runner.py``) hands its transport the core itself, which feeds it bytes
(``receive_data``), calls ``handle_timer(now)`` at ``next_deadline()`` and writes
``data_to_send()``; the runner calls ``tick(now, arm_sample)`` at the control rate with the arm
runner's newest :class:`~uamctl.flight.types.ArmSample`. A lockstep test does the same with time
advanced by hand: production and tests take the same path in. What it records goes to one seam,
a :class:`RecordSink` (cycles, events, frames).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np

from uamctl.app_config import FlightConfig
from uamctl.control.rate_command import attitude_target_for_rates
from uamctl.control.types import ZERO3, LawStatus, PositionReference, Vec3
from uamctl.estimation.fusion import FusedState, StateFusion
from uamctl.flight import safety
from uamctl.flight.control import (
    Px4PositionController,
    clamp_rates,
    level_attitude,
    setpoint_finite,
    yaw_of,
)
from uamctl.flight.gcs import gcs_request
from uamctl.flight.manager import (
    FlightInputs,
    FlightManager,
    Request,
    RequestKind,
    SetpointSource,
    State,
)
from uamctl.flight.missions import Takeoff
from uamctl.flight.types import (
    NAN3,
    NAN4,
    ArmRecord,
    ArmSample,
    ArmTarget,
    AttitudeSetpoint,
    CycleRecord,
    FrameDirection,
    PositionSetpoint,
    RateSetpoint,
    SentSetpoint,
    Setpoint,
    SetpointKind,
    VehicleView,
)
from uamctl.link.client import (
    ATTITUDE_TARGET_ATTITUDE_YAW_FF,
    ATTITUDE_TARGET_RATES_ONLY,
    POSITION_TARGET_POS_VEL_YAW,
    POSITION_TARGET_POSITION_YAW,
    Address,
    MavlinkClient,
)
from uamctl.link.events import (
    CommandFinished,
    Connected,
    ConnectionLost,
    LinkDegraded,
    LinkEvent,
    StatusText,
    StreamLate,
    Telemetry,
    VehicleStateChanged,
)
from uamctl.link.telemetry import (
    BatterySample,
    EstimatorFlags,
    LandedStateSample,
    RcSample,
    SystemStatus,
)
from uamctl.mavlink import px4_modes
from uamctl.mavlink.codec import SigningConfig
from uamctl.model.feedforward import ArmFeedForwardModel
from uamctl.model.vehicle import Vehicle

MSG_SET_ATTITUDE_TARGET = 82
MSG_SET_POSITION_TARGET_LOCAL_NED = 84
MAV_LANDED_STATE_ON_GROUND = 1
MAV_LANDED_STATE_IN_AIR = 2
EVENTS_KEPT = 2000
MAV_STATE_CRITICAL = 5  # HEARTBEAT.system_status while a PX4 failsafe is active
ARM_FF_STALE_S = 0.25
"""No new arm sample for this long (12 cycles at 50 Hz) → the arm feed-forward is dropped."""


class Mission(Protocol):
    name: str
    duration_s: float

    def reference(self, t_s: float, origin_ned_m: Vec3) -> PositionReference: ...
    def arm_target(self, t_s: float) -> ArmTarget: ...


class Controller(Protocol):
    """Everything the flight core calls on a controller (``uamctl.flight.control``)."""

    kind: SetpointKind
    arm_ff: tuple[Vec3, Vec3] | None
    """The arm feed-forward (NED acceleration, FRD torque) held since ``set_arm_feedforward``."""

    def reset(self) -> None: ...
    def idle(self, state: FusedState) -> Setpoint: ...
    def update(self, state: FusedState, ref: PositionReference, dt_s: float) -> Setpoint: ...
    def set_in_air(self, in_air: bool) -> None: ...
    def set_carried_mass(self, extra_kg: float) -> None: ...
    def set_arm_com(self, com_frd_m: Vec3 | None, arm_mass_kg: float) -> None: ...
    def set_arm_feedforward(self, acceleration_ned_m_s2: Vec3 | None, torque_frd_nm: Vec3 = ZERO3) -> None: ...
    def law_status(self) -> tuple[LawStatus, LawStatus] | None:
        """(position, attitude) law internals for live telemetry; None when PX4 runs the laws."""
    @property
    def safe_thrust_norm(self) -> float | None:
        """Hover thrust for the level safe setpoint; None: PX4's position control holds instead."""


class RecordSink(Protocol):
    """Where the flight's records go (in memory, a ULog, a .tlog); never blocks the loop."""

    def cycle(self, record: CycleRecord) -> None: ...
    def event(self, now_s: float, text: str) -> None: ...
    def frame(self, direction: FrameDirection, now_s: float, frame: bytes) -> None: ...


@runtime_checkable
class FlightRecordHooks(Protocol):
    """What a flight recorder takes beyond the cycles (``uamctl.flight.flight_log.FlightRecorder``):
    each called at its natural rate, each cheap (an append; the recorder packs off-thread)."""

    def telemetry(self, sample: object) -> None: ...
    def vehicle(self, view: VehicleView) -> None: ...
    def link(self, snapshot: Any) -> None: ...
    def loop(self, now_s: float, dt_s: float, compute_s: float, jitter_s: float, overruns: int, cycle: int) -> None: ...
    def arm(self, record: ArmRecord) -> None: ...


class NullSink:
    def cycle(self, record: CycleRecord) -> None:
        pass

    def event(self, now_s: float, text: str) -> None:
        pass

    def frame(self, direction: FrameDirection, now_s: float, frame: bytes) -> None:
        pass


@dataclass
class Tracking:
    """Mission-phase tracking samples (preallocated for the mission and written at once, so the
    memory is resident from the start: no allocation and no growth in flight)."""

    capacity: int
    n: int = 0
    t: np.ndarray = field(init=False)
    ref: np.ndarray = field(init=False)
    est: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        self.t = np.full(self.capacity, math.nan)
        self.ref = np.full((self.capacity, 3), math.nan)
        self.est = np.full((self.capacity, 3), math.nan)

    def add(self, t: float, ref: tuple[float, float, float], est: np.ndarray) -> None:
        if self.n < self.capacity:
            self.t[self.n] = t
            self.ref[self.n] = ref
            self.est[self.n] = est
            self.n += 1


class FlightCore:
    def __init__(self, config: FlightConfig, mission: Mission, controller: Controller | None, now_s: float,
                 *, signing: SigningConfig | None = None, sink: RecordSink | None = None,
                 say: Callable[[str], None] | None = None, unix_time_s: float | None = None,
                 stow_joints_rad: tuple[float, ...] | None = None, payload_mass_kg: float = 0.0,
                 vehicle: Vehicle | None = None) -> None:
        """``vehicle``: the arm's model for ``control.arm_feedforward = "full"`` (without it the
        arm's coupling falls back to the gravity torque of the sample's CoM)."""
        self.config = config
        self.mission = mission
        self.controller: Controller = controller or Px4PositionController()
        self.client = MavlinkClient(config.link, now_s, signing, unix_time_s)
        self.fusion = StateFusion(config.fusion)
        self.manager = FlightManager(config.manager)
        self.takeoff = Takeoff(config.control.takeoff_altitude_m, config.control.takeoff_duration_s)
        self.sink: RecordSink = sink if sink is not None else NullSink()
        self._null_sink = isinstance(self.sink, NullSink)
        self.recorder: FlightRecordHooks | None = sink if isinstance(sink, FlightRecordHooks) else None
        self._vehicle_key: tuple[object, ...] = ()
        self._next_link_s = now_s
        self.last_sent: SentSetpoint | None = None
        self._law_ref: PositionReference | None = None   # the reference a law ran on this cycle
        self.say = say or (lambda _msg: None)
        self.prearm_ok = False
        self.landed_state = 0
        self.origin_ned_m: tuple[float, float, float] | None = None
        self.phase_start_s = math.nan
        self.hold_position_ned_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
        self.hold_yaw_rad = 0.0
        self.stop_requested = False
        self.resume_requested = False
        self.land_requested = False
        self.safety_violation = ""
        self.law_fault = ""   # latched: the law's output was not finite (cleared by a resume)
        self.safe_cycles = 0
        self._safe_active = False
        self._safe_hold: tuple[tuple[float, float, float], float] | None = None
        self._last_valid: FusedState | None = None   # the newest valid estimate (_last_valid_hold)
        self._phase_t_at_interrupt = 0.0
        self._mission_resume_t_s = 0.0   # engage = pilot: mission time where a takeover interrupted it
        self.outcome = safety.OutcomeMonitor(config.safety)
        self._tickets: dict[int, Request] = {}
        self._last_tick_s = math.nan
        self.cycles = 0
        self.setpoint_errors = 0
        self.last_setpoint: Setpoint | None = None
        capacity = int((mission.duration_s + 60.0) * config.control.rate_hz) + 16
        self.tracking = Tracking(capacity)
        # the flight's messages for the result (the sink has them all): a flapping link must
        # not grow the process in flight
        self.events_seen: deque[str] = deque(maxlen=EVENTS_KEPT)
        self.stow_joints_rad = stow_joints_rad
        self.payload_mass_kg = payload_mass_kg
        self._carrying = False
        self.vehicle = vehicle
        self.arm_fault: str | None = None   # the arm's first fault, as its samples report it
        self._now_s = now_s
        self._ff_model: ArmFeedForwardModel | None = None
        self._ff_sample_time_s = math.nan   # the arm sample last evaluated (its read time)
        self._ff_seen_s = math.nan
        self.arm_ff_evaluations = 0
        self.arm_ff_errors = 0

    # ---- sans-IO surface (link) -------------------------------------------------------------
    def receive_data(self, data: bytes, now_s: float) -> None:
        self.client.receive_data(data, now_s)
        self._on_events(self.client.events(), now_s)

    def receive_datagram(self, data: bytes, now_s: float, source: Address | None = None) -> bool:
        """One UDP datagram (``MavlinkClient.receive_datagram``: parsed on its own, from the locked
        autopilot's address); False when dropped unparsed (wrong peer, over the receive budget)."""
        parsed = self.client.receive_datagram(data, now_s, source)
        if parsed:
            self._on_events(self.client.events(), now_s)
        return parsed

    @property
    def peer(self) -> Address | None:
        """The autopilot's locked UDP address (the transport answers it)."""
        return self.client.peer

    def accepted_frames(self) -> list[tuple[float, bytes]]:
        """The frames the client accepted since the last call (for the .tlog tap)."""
        return self.client.accepted_frames()

    def handle_timer(self, now_s: float) -> None:
        self.client.handle_timer(now_s)
        self._on_events(self.client.events(), now_s)

    def next_deadline(self) -> float:
        return self.client.next_deadline()

    def data_to_send(self) -> list[bytes]:
        return self.client.data_to_send()

    def _on_events(self, events: list[LinkEvent], now_s: float) -> None:
        for ev in events:
            if isinstance(ev, Telemetry):
                s = ev.sample
                if isinstance(s, SystemStatus):
                    self.prearm_ok = s.prearm_ok
                elif isinstance(s, LandedStateSample):
                    self.landed_state = s.landed_state
                elif not isinstance(s, (BatterySample, RcSample)):
                    self.fusion.add(s)
                if self.recorder is not None and not isinstance(s, (LandedStateSample, EstimatorFlags)):
                    self.recorder.telemetry(s)
                continue
            self._note(ev)
            if isinstance(ev, CommandFinished):
                req = self._tickets.pop(ev.ticket, None)
                if req is not None:
                    if not ev.ok:
                        self.say(f"PX4 refused {req.kind} {req.mode}: {ev.describe()}".replace("  ", " "))
                    self.manager.on_command_result(req, ev.ok, ev.describe(), ev.time_s)

    def _note(self, ev: LinkEvent) -> None:
        if isinstance(ev, Telemetry):   # samples are state, not news
            return
        text = ""
        if isinstance(ev, Connected):
            text = f"connected to PX4 (sysid {ev.system_id}, compid {ev.component_id})"
            if ev.peer is not None:
                text += f" at {ev.peer[0]}:{ev.peer[1]} (only this address is listened to)"
        elif isinstance(ev, ConnectionLost):
            text = f"PX4 heartbeat lost ({ev.silent_s:.1f} s silent)"
        elif isinstance(ev, VehicleStateChanged):
            text = f"PX4: {'armed' if ev.armed else 'disarmed'}, mode {ev.mode_name}, status {ev.system_status}"
        elif isinstance(ev, StatusText):
            text = f"PX4 says: {ev.text}"
        elif isinstance(ev, StreamLate):
            text = f"stream {ev.name} late: {ev.age_s * 1e3:.0f} ms old, {ev.measured_hz:.0f}/{ev.expected_hz:.0f} Hz"
        elif isinstance(ev, LinkDegraded):
            text = "link degraded: " + ", ".join(ev.late_streams) if ev.degraded else "link recovered"
        if text:
            self.events_seen.append(text)
            self.say(text)
            self.sink.event(ev.time_s, text)

    # ---- user requests ----------------------------------------------------------------------
    def request_stop(self) -> None:
        self.stop_requested = True

    def request_resume(self) -> None:
        self.resume_requested = True

    def request_land(self) -> None:
        self.land_requested = True

    def gcs_frame(self, frame: bytes, now_s: float) -> None:
        """A ground station's frame on its way to PX4 (``fly --forward``): the operator choosing
        Offboard there is a ``resume`` when uamctl is out of the loop (``uamctl.flight.gcs``)."""
        lk = self.config.link
        if gcs_request(frame, (lk.target_system, lk.target_component)) != "resume":
            return
        # (in PX4_FAILSAFE the safe setpoint still streams: PX4 accepts the forwarded request itself)
        if self.manager.state in (State.PILOT, State.FAILSAFE_HOLD):
            self._tell(now_s, "operator (ground station): Offboard selected → resume")
            self.request_resume()

    # ---- the control cycle ------------------------------------------------------------------
    def _reference(self, state: State, now_s: float) -> PositionReference | None:
        t = now_s - self.phase_start_s
        if state is State.TAKEOFF and self.origin_ned_m is not None:
            return self.takeoff.reference(t, self.origin_ned_m)
        if state is State.MISSION and self.origin_ned_m is not None:
            return self.mission.reference(t, self.origin_ned_m)
        if state is State.HOLD_END and self.origin_ned_m is not None:
            return self.mission.reference(self.mission.duration_s, self.origin_ned_m)   # its last point
        if state in (State.REENTER_STREAM, State.REENTER, State.RESUMED):
            return PositionReference(self.hold_position_ned_m, yaw_rad=self.hold_yaw_rad)
        return None

    def arm_target(self) -> ArmTarget:
        """What the arm should do now: the mission's phase in MISSION, else stowed (gripper as
        is), with the payload's mass while a grasp is commanded (``payload_mass_kg``)."""
        if self.manager.state is not State.MISSION:
            return ArmTarget(self.stow_joints_rad, None)
        tgt = self.mission.arm_target(self._now_s - self.phase_start_s)
        if self.payload_mass_kg > 0.0 and tgt.gripper_closed:
            return replace(tgt, carried_kg=self.payload_mass_kg)
        return tgt

    def _update_carried_mass(self) -> None:
        """A known payload grasped/released: tell the thrust conversion at once (the hover-thrust
        EKF would find it too, but seconds later and after an altitude dip). The arm learns it
        from :meth:`arm_target` (its CoM with the payload)."""
        carrying = self.arm_target().carried_kg > 0.0
        if carrying != self._carrying:
            self._carrying = carrying
            self.controller.set_carried_mass(self.payload_mass_kg if carrying else 0.0)
            self.say(f"flight: payload {'grasped' if carrying else 'released'} ({self.payload_mass_kg:.3f} kg)")

    def _update_arm_feedforward(self, est: FusedState, now_s: float, arm: ArmSample) -> None:
        """The arm's coupling into the flight laws (``control.arm_feedforward``).

        "full": ``ArmFeedForwardModel.evaluate`` on each new arm sample (the arm cycle rate, 50 Hz
        by default; ~44 µs a call, so not at the 250 Hz control rate) with the body's attitude,
        rates and acceleration of this cycle, held until the next sample; dropped when the arm
        has sent nothing new for ``ARM_FF_STALE_S`` (a dead bus must not leave a swing's reaction
        force in the laws). The body's angular acceleration is taken as zero (no clean
        measurement; its term is the arm's small inertia about the origin). Until the first
        sample, and in "gravity" mode, the arm weight's torque from its CoM. Only a rate
        controller has laws to feed (PX4's position control rejects the arm itself).
        """
        mode = self.config.control.arm_feedforward
        if mode == "off" or self.controller.kind is not SetpointKind.RATES:
            return
        if mode == "full" and self.vehicle is not None and arm.has_kinematics:
            if arm.time_s != self._ff_sample_time_s:
                self._ff_sample_time_s = arm.time_s
                self._ff_seen_s = now_s
                if est.attitude_valid:
                    self._evaluate_arm_feedforward(arm, est, self.vehicle)
            elif now_s - self._ff_seen_s > ARM_FF_STALE_S and self.controller.arm_ff is not None:
                self.controller.set_arm_feedforward(None)
            if self.controller.arm_ff is not None:
                return
        if arm.com_frd_m is not None:
            self.controller.set_arm_com(arm.com_frd_m, arm.arm_mass_kg)

    def _evaluate_arm_feedforward(self, arm: ArmSample, est: FusedState, vehicle: Vehicle) -> None:
        model = self._ff_model
        if model is None or model.payload_kg != arm.carried_kg:
            model = self._ff_model = ArmFeedForwardModel(vehicle, arm.carried_kg)
        acc = est.acceleration_ned_m_s2 if est.imu_valid else (0.0, 0.0, 0.0)
        try:
            ff = model.evaluate(arm.joint_pos_rad, arm.joint_vel_rad_s, arm.joint_acc_rad_s2, est.q_wxyz,
                                est.angular_velocity_frd_rad_s, (0.0, 0.0, 0.0), acc)
            self.controller.set_arm_feedforward(ff.disturbance_acceleration_ned_m_s2, ff.disturbance_torque_frd_nm)
            self.arm_ff_evaluations += 1
        except ValueError as exc:
            # a degenerate attitude or a non-finite result: no feed-forward rather than a wrong one
            self.controller.set_arm_feedforward(None)
            self.arm_ff_errors += 1
            if self.arm_ff_errors in (1, 100):
                self.say(f"flight: arm feed-forward dropped ({exc})")

    def _note_arm_fault(self, arm: ArmSample) -> None:
        """The arm's fault, once, among the flight's messages (the arm runner has acted on it and
        logged it; the flight continues: a stowed arm is not required for PX4's landing)."""
        if arm.fault is not None and self.arm_fault is None:
            self.arm_fault = arm.fault
            self.events_seen.append(f"arm fault: {arm.fault}")

    def tick(self, now_s: float, arm: ArmSample | None = None) -> None:
        """One control cycle; ``arm`` is the arm runner's newest sample (None without an arm)."""
        self._now_s = now_s
        if self.payload_mass_kg > 0.0:
            self._update_carried_mass()
        dt = now_s - self._last_tick_s if math.isfinite(self._last_tick_s) else 1.0 / self.config.control.rate_hz
        dt = min(max(dt, 1e-4), 0.05)
        self._last_tick_s = now_s
        self.cycles += 1
        est = self.fusion.state(now_s)
        st = self.manager.state
        if arm is not None:
            self._note_arm_fault(arm)
            self._update_arm_feedforward(est, now_s, arm)
        self.controller.set_in_air(self.landed_state == MAV_LANDED_STATE_IN_AIR)
        takeoff_reached = False
        if st is State.TAKEOFF and self.origin_ned_m is not None:
            target_z = self.origin_ned_m[2] - self.takeoff.altitude_m
            takeoff_reached = (now_s - self.phase_start_s >= self.takeoff.duration_s
                               and abs(est.position_ned_m[2] - target_z) < self.config.control.takeoff_tolerance_m)
        mission_finished = st is State.MISSION and now_s - self.phase_start_s >= self.mission.duration_s
        violation = ""
        if est.valid:
            self._last_valid = est
        if st in (State.TAKEOFF, State.MISSION, State.RESUMED) and self.origin_ned_m is not None and est.valid:
            violation = safety.check(self.config.safety, est, self.origin_ned_m,
                                     floor_active=st is not State.TAKEOFF)
        if self.origin_ned_m is not None and est.valid:
            crash = self.outcome.update(est, now_s, self.landed_state == MAV_LANDED_STATE_ON_GROUND,
                                        self.origin_ned_m)
            if crash:
                self.manager.vehicle_failure(crash)
                self._tell(now_s, f"flight: {crash}")
        inputs = FlightInputs(
            now_s=now_s, connected=self.client.connected, armed=self.client.armed,
            in_offboard=self.client.in_offboard, mode_name=self.client.mode_name, prearm_ok=self.prearm_ok,
            landed=self.landed_state == MAV_LANDED_STATE_ON_GROUND, estimate_valid=est.valid,
            link_degraded=self.client.degraded, takeoff_reached=takeoff_reached,
            mission_finished=mission_finished, safety_violation=violation,
            stop_requested=self.stop_requested, resume_requested=self.resume_requested,
            land_requested=self.land_requested, px4_failsafe=self.client.system_status == MAV_STATE_CRITICAL,
            law_fault=self.law_fault)
        out = self.manager.step(inputs)
        for tr in out.transitions:
            self._on_transition(tr.source, tr.target, tr.trigger, tr.detail, now_s, est)
        for req in out.requests:
            self._send_request(req, now_s)
        setpoint = None
        ref = None
        self._law_ref = None
        src = out.setpoint
        if src is SetpointSource.IDLE:
            setpoint = self.controller.idle(est)
        elif src is SetpointSource.LAW:
            ref = self._reference(out.state, now_s)
            if ref is not None:
                setpoint = self._law(est, ref, dt, now_s)
        elif src is SetpointSource.SAFE:
            setpoint = self._safe_setpoint(est, dt, now_s)
        elif src is SetpointSource.HOLD_HERE:
            setpoint = self._proof_of_life(est)
        self._safe_active = src is SetpointSource.SAFE
        if setpoint is not None:
            self._send_setpoint(setpoint, now_s, in_flight=src is not SetpointSource.IDLE, est=est)
        if ref is not None and out.state is State.MISSION:
            self.tracking.add(now_s - self.phase_start_s, ref.position_ned_m, est.position_ned_m)
        if self._null_sink:
            return
        if self.recorder is not None:
            self._record_state(now_s, out.state)
        p, v, q = est.position_ned_m, est.velocity_ned_m_s, est.q_wxyz
        a, w = est.acceleration_ned_m_s2, est.angular_velocity_frd_rad_s
        law_ref = self._law_ref
        laws = self.controller.law_status() if law_ref is not None and self.recorder is not None else None
        self.sink.cycle(CycleRecord(
            now_s, out.state.value, now_s - self.phase_start_s,
            ref.position_ned_m if ref is not None else (math.nan, math.nan, math.nan),
            (float(p[0]), float(p[1]), float(p[2])), (float(v[0]), float(v[1]), float(v[2])),
            (float(q[0]), float(q[1]), float(q[2]), float(q[3])), setpoint, est.position_age_s, est.attitude_age_s,
            law_ref, laws, self.last_sent if setpoint is not None else None,
            (float(a[0]), float(a[1]), float(a[2])) if est.imu_valid else NAN3,
            (float(w[0]), float(w[1]), float(w[2])), bool(est.position_valid), bool(est.attitude_valid)))

    def _record_state(self, now_s: float, state: State) -> None:
        """PX4's state as seen and the app's, on every change; the link's counters once a second."""
        c = self.client
        assert self.recorder is not None
        key = (c.connected, c.armed, c.custom_mode, c.system_status, self.landed_state, self.prearm_ok, state)
        if key != self._vehicle_key:
            self._vehicle_key = key
            self.recorder.vehicle(VehicleView(now_s, c.connected, c.armed, c.custom_mode, c.system_status,
                                              self.landed_state, self.prearm_ok, state.value,
                                              self.config.link.target_system, self.config.link.target_component))
        if now_s >= self._next_link_s:
            self._next_link_s = max(self._next_link_s + 1.0, now_s)
            self.recorder.link(self.link_snapshot(now_s))

    def link_snapshot(self, now_s: float) -> Any:
        from uamctl.flight.flight_log import LinkSnapshot

        c = self.client
        st = c.codec.stats
        rx = c.link_stats()
        refused = (rx.wrong_peer + rx.before_lock + rx.wrong_sysid + rx.not_autopilot + rx.unsigned + rx.bad_signature
                   + rx.old_timestamp + rx.over_budget_datagrams)
        est_age = min(self.fusion.state(now_s).position_age_s, 1e9)
        streams = tuple((s.msg_id, s.count, s.expected_hz) for s in c.streams.streams.values())
        return LinkSnapshot(now_s, st.messages_in, st.messages_out, st.bad_frames, c.lost_messages, st.bytes_in, refused,
                            now_s - c.last_heartbeat_s if math.isfinite(c.last_heartbeat_s) else math.inf,
                            est_age, c.timesync.offset_s, c.timesync.rtt_s, c.timesync.replies, c.setpoints_sent,
                            streams)

    def _tell(self, now_s: float, msg: str) -> None:
        self.events_seen.append(msg)
        self.say(msg)
        self.sink.event(now_s, msg)

    def _law(self, est: FusedState, ref: PositionReference, dt: float, now_s: float) -> Setpoint:
        """The controller on ``ref``; a non-finite output is never sent, nor replaced by a number:
        the level safe setpoint goes out and the fault (latched) makes the manager fail safe."""
        sp = self.controller.update(est, ref, dt)
        self._law_ref = ref
        if setpoint_finite(sp):
            return sp
        if not self.law_fault:
            self.law_fault = f"{self.controller.kind} law output not finite ({sp})"
            self._tell(now_s, f"flight: {self.law_fault}: level attitude, failsafe")
        return self._level_setpoint(est)

    def _last_valid_hold(self) -> tuple[tuple[float, float, float], float] | None:
        """Where (position, heading) the newest valid estimate put the vehicle: worked out only
        when a hold needs it, not every cycle."""
        est = self._last_valid
        if est is None:
            return None
        p = est.position_ned_m
        return (float(p[0]), float(p[1]), float(p[2])), yaw_of(est.q_wxyz)

    def _level_setpoint(self, est: FusedState) -> Setpoint:
        hold = self._safe_hold or self._last_valid_hold()
        yaw = hold[1] if hold is not None else (yaw_of(est.q_wxyz) if est.attitude_valid else 0.0)
        hover = self.controller.safe_thrust_norm
        if hover is None:  # PX4's position control: hold where we last knew we were
            pos = hold[0] if hold is not None else (0.0, 0.0, 0.0)
            return PositionSetpoint(pos, yaw_rad=yaw)
        return level_attitude(yaw, float(hover))

    def _safe_setpoint(self, est: FusedState, dt: float, now_s: float) -> Setpoint:
        """Hold where the vehicle is (the law on a fixed reference) while the estimate is valid and
        the law healthy; otherwise level attitude with hover thrust (PX4's attitude loop)."""
        if not self._safe_active:
            self._safe_hold = self._last_valid_hold()
            self.safe_cycles = 0
        self.safe_cycles += 1
        if est.valid and not self.law_fault and self._safe_hold is not None:
            pos, yaw = self._safe_hold
            return self._law(est, PositionReference(pos, yaw_rad=yaw), dt, now_s)
        return self._level_setpoint(est)

    def _send_setpoint(self, sp: Setpoint, now_s: float, in_flight: bool, est: FusedState) -> None:
        """Send ``sp``; what went on the wire is ``last_sent`` (for the flight log)."""
        sent: SentSetpoint
        try:
            if isinstance(sp, AttitudeSetpoint):
                s = self.config.safety
                thrust = min(max(sp.thrust_norm, s.min_thrust_norm), s.max_thrust_norm)
                self.client.send_attitude_target(now_s, sp.q_wxyz, thrust, 0.0)
                sent = SentSetpoint(MSG_SET_ATTITUDE_TARGET, ATTITUDE_TARGET_ATTITUDE_YAW_FF, SetpointKind.ATTITUDE,
                                    sp.q_wxyz, NAN3, thrust, yaw_rate_rad_s=0.0)
            elif isinstance(sp, RateSetpoint):
                sp = clamp_rates(sp, self.config.safety, in_flight)
                if in_flight and self.config.control.setpoint_type == "attitude":
                    q_sp, yaw_ff = attitude_target_for_rates(tuple(est.q_wxyz.tolist()), sp.rates_frd_rad_s,  # type: ignore[arg-type]
                                                             self.config.control.px4_attitude_p)
                    self.client.send_attitude_target(now_s, q_sp, sp.thrust_norm, yaw_ff)
                    sent = SentSetpoint(MSG_SET_ATTITUDE_TARGET, ATTITUDE_TARGET_ATTITUDE_YAW_FF, SetpointKind.ATTITUDE,
                                        tuple(q_sp), NAN3, sp.thrust_norm, yaw_rate_rad_s=yaw_ff,  # type: ignore[arg-type]
                                        saturated=sp.saturated, replaced_nonfinite=sp.replaced_nonfinite)
                else:
                    self.client.send_attitude_rate(now_s, sp.rates_frd_rad_s, sp.thrust_norm)
                    target = getattr(self.controller, "attitude_target_q_wxyz", None) if in_flight else None
                    sent = SentSetpoint(MSG_SET_ATTITUDE_TARGET, ATTITUDE_TARGET_RATES_ONLY, SetpointKind.RATES,
                                        target if target is not None else NAN4, sp.rates_frd_rad_s, sp.thrust_norm,
                                        saturated=sp.saturated, replaced_nonfinite=sp.replaced_nonfinite)
            else:
                self.client.send_position_target(now_s, sp.position_ned_m, sp.yaw_rad, sp.velocity_ned_m_s)
                v = sp.velocity_ned_m_s
                sent = SentSetpoint(MSG_SET_POSITION_TARGET_LOCAL_NED,
                                    POSITION_TARGET_POSITION_YAW if v is None else POSITION_TARGET_POS_VEL_YAW,
                                    SetpointKind.POSITION, position_ned_m=sp.position_ned_m,
                                    velocity_ned_m_s=NAN3 if v is None else v, yaw_rad=sp.yaw_rad)
            self.last_setpoint = sp
            self.last_sent = sent
        except ValueError as exc:
            # our bug (a non-finite command slipped through): nothing goes out this cycle;
            # PX4 tolerates a missed setpoint (COM_OF_LOSS_T = 1 s), and the count shows it
            self.setpoint_errors += 1
            self.sink.event(now_s, f"setpoint refused: {exc}")

    def _send_request(self, req: Request, now_s: float) -> None:
        if req.kind is RequestKind.MODE:
            ticket = self.client.request_mode(px4_modes.custom_mode_from_name(req.mode), now_s)
        elif req.kind is RequestKind.ARM:
            ticket = self.client.arm(now_s)
        else:
            ticket = self.client.disarm(now_s)
        self._tickets[ticket] = req

    def _proof_of_life(self, est: FusedState) -> Setpoint:
        """What PX4 flies in the up to one second (its 1 Hz HEARTBEAT) between the pilot's switch to
        OFFBOARD and our seeing it: level attitude at the present heading with hover thrust in the
        air (PX4's attitude loop holds it: benign), zero thrust on the ground (a switch on the ground
        does not lift off). The law is not run meanwhile (its integrators would wind up against
        PX4's own control); it starts from a reset at the engagement."""
        self.controller.reset()
        if self.landed_state != MAV_LANDED_STATE_IN_AIR:
            return self.controller.idle(est)
        self._safe_hold = None
        return self._level_setpoint(est)

    def _engage(self, now_s: float, est: FusedState) -> None:
        """The safety pilot switched to OFFBOARD: the mission (from where it was interrupted, or
        from its start) is placed so that its reference starts where the vehicle is."""
        t = self._mission_resume_t_s
        start = self.mission.reference(t, (0.0, 0.0, 0.0)).position_ned_m
        p = est.position_ned_m
        self.origin_ned_m = (float(p[0]) - start[0], float(p[1]) - start[1], float(p[2]) - start[2])
        self.phase_start_s = now_s - t
        self.controller.reset()
        self._tell(now_s, f"flight: engaged by the pilot at N {p[0]:+.2f} E {p[1]:+.2f} D {p[2]:+.2f} m, "
                          f"mission {self.mission.name} from t = {t:.1f} s")

    def _on_transition(self, source: State, target: State, trigger: str, detail: str, now_s: float,
                       est: FusedState) -> None:
        self._tell(now_s, f"flight: → {target.value} ({trigger}{': ' + detail if detail else ''})")
        p = est.position_ned_m
        if target is State.PX4_FAILSAFE:
            self._phase_t_at_interrupt = now_s - self.phase_start_s
            self._tell(now_s, f"flight: PX4 failsafe ({self.client.mode_name}): streaming a safe setpoint for "
                              f"{self.config.manager.px4_failsafe_grace_s:.1f} s for PX4 to return to OFFBOARD")
        if source is State.ENGAGE_WAIT and target is State.MISSION:
            self._engage(now_s, est)
            return
        if source is State.MISSION and target in (State.PILOT, State.FAILSAFE_HOLD):
            self._mission_resume_t_s = now_s - self.phase_start_s   # a pilot's re-engagement continues here
        if target is State.HOLD_END:
            self._tell(now_s, "flight: mission complete, holding position: the pilot may take over")
            self.client.send_statustext(now_s, "uamctl: mission complete, holding. Take over.")
        if target is State.ENGAGE_WAIT:
            self.resume_requested = False
            self.client.send_statustext(now_s, "uamctl: ready, switch to OFFBOARD to hand over")
        if source is State.PX4_FAILSAFE and target in (State.TAKEOFF, State.MISSION, State.RESUMED):
            # PX4 is back in OFFBOARD: the interrupted phase goes on where it was
            self.phase_start_s = now_s - self._phase_t_at_interrupt
            return
        self.phase_start_s = now_s
        if target in (State.PILOT, State.FAILSAFE_HOLD):
            self._tell(now_s, f"flight: PX4 has control ({self.client.mode_name}); operator: 'resume' re-enters "
                              "OFFBOARD and holds here, 'land' asks PX4 to land, 'stop' ends uamctl")
        if target in (State.DONE, State.FAILED):
            self._tell(now_s, f"flight: vehicle {self.outcome.summary()}")
        if target is State.LANDING:
            self.land_requested = False
        if target is State.TAKEOFF:
            self.origin_ned_m = (float(p[0]), float(p[1]), float(p[2]))
            self.controller.reset()
        elif target is State.MISSION:
            pass
        elif target is State.REENTER_STREAM:
            self.hold_position_ned_m = (float(p[0]), float(p[1]), float(p[2]))
            self.hold_yaw_rad = yaw_of(est.q_wxyz)
            self.controller.reset()
            self.resume_requested = False
            self.law_fault = ""   # the operator chose to try the law again, from a reset
        elif target is State.PILOT:
            self.resume_requested = False
            self.land_requested = False
