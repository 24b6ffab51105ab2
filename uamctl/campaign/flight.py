"""One campaign run on uamctl's plant: a law flies the scenario's mission under one sampled condition.

:class:`FlightTask` is the picklable task :func:`uamctl.campaign.engine.run_paired` sends to the
workers. Every knob of :data:`uamctl.campaign.spec.KNOBS` is applied here:

* wind (speed, direction, gusts), the gripper payload, mass and inertia errors: on the MuJoCo plant
  before take-off (:class:`uamctl.study.flight_sitl.FlightDisturbance`, the studies' own);
* the point-mass payload (mass, FRD offset): ``Plant.set_point_mass``;
* sensor noise and estimator delay: the SITL estimator's σ's and delay, before boot;
* motor degradation: ``Plant.fail_motor`` on one motor, from boot;
* link latency and loss: the experiment phase's companion → PX4 setpoints
  (:class:`uamctl.study.flight_sitl.SetpointLink`);
* arm-CoM error: the error of the arm CoM the attitude law's feed-forward is told (the scenario
  must fly with ``arm_feedforward = true``; the spec refuses it otherwise);
* the seed: every random generator of the SITL (gusts, sensor noise) and the link's loss.

Take-off and hover are flown once per run by the product's laws (GFTSMC + IOHTC) under the run's
condition; every law continues from a forked copy of that hover (:meth:`FlightTask.run_group`), so
paired laws start from the identical state; the law under test starts at the experiment's t = 0.
Scored on the physics truth. Position missions report UAM-GFTSMC 2022's
metrics (``uamctl.study.seed000.trace_metrics``) plus 3-D RMS/max error and Σ IADU; the attitude
mission Messaoui 2023's ISE and IADU per axis. Failure flags (0/1): ``fail_geofence`` (position:
the 3-D error ever beyond ``geofence_m``; attitude mission, which lets the vehicle drift
horizontally by design: the height error), ``fail_saturation`` (PX4's allocator saturated longer
than ``saturation_limit_s``), ``fail_crash`` (ground contact, a tilt beyond ``tilt_limit_deg`` or a
non-finite state), ``fail_payload_strike`` (flight level: the gripped payload touched a landing-gear foot or
the frame, swung into the gear at a large tilt, say).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from uamctl.campaign.engine import RunTask
from uamctl.campaign.spec import LawSpec, Scenario

AXES3 = ("x", "y", "z")
ATT_AXES = ("roll", "pitch", "yaw")


def _trajectory(mission: str):  # type: ignore[no-untyped-def]
    if mission == "square":
        from uamctl.references.square import SquareTrajectory

        return SquareTrajectory()
    from uamctl.references.spiral import SpiralTrajectory

    return SpiralTrajectory()


def _wind(sample: Mapping[str, Any]) -> tuple[float, float, float]:
    v, d = float(sample["wind_speed_m_s"]), math.radians(float(sample["wind_direction_deg"]))
    return (v * math.cos(d), v * math.sin(d), 0.0)


def flight_disturbance(sample: Mapping[str, Any], extra_point_masses: tuple = ()):  # type: ignore[no-untyped-def,type-arg]
    from uamctl.study.flight_sitl import FlightDisturbance

    pm = tuple(extra_point_masses)
    if float(sample["payload_kg"]) > 0.0:
        pm += ((float(sample["payload_kg"]), tuple(float(x) for x in sample["payload_offset_frd_m"])),)
    motors = [1.0, 1.0, 1.0, 1.0]
    motors[int(sample["motor_index"])] = 1.0 - float(sample["motor_thrust_loss"])
    return FlightDisturbance(mass_scale=float(sample["mass_scale"]), inertia_scale=float(sample["inertia_scale"]),
                             payload_in_gripper=bool(sample["gripper_payload"]), wind_ned_m_s=_wind(sample),
                             gust_sigma_m_s=float(sample["gust_sigma_m_s"]), point_masses=pm,
                             sensor_noise_scale=float(sample["sensor_noise_scale"]),
                             estimator_delay_s=float(sample["estimator_delay_s"]),
                             motor_thrust_scale=(motors[0], motors[1], motors[2], motors[3]))


def _spec(law: Any) -> LawSpec:
    return law if isinstance(law, LawSpec) else LawSpec(str(law))


def _gains(spec: LawSpec, kind: str):  # type: ignore[no-untyped-def]
    if not spec.gains_path:
        return None
    from uamctl.control.registry import load_gains_file

    return load_gains_file(spec.gains_path, kind, spec.law)


def _max_tilt_deg(euler: np.ndarray) -> float:
    # tilt = angle between body z and vertical: cos(tilt) = cos φ cos θ
    c = np.cos(euler[:, 0]) * np.cos(euler[:, 1])
    return float(np.degrees(np.arccos(np.clip(np.min(c), -1.0, 1.0)))) if c.size else 0.0


@dataclass(frozen=True, slots=True)
class FlightTask:
    """``FlightTask(scenario, duration_s)(RunTask) -> metrics`` (the law: a :class:`LawSpec`)."""

    scenario: Scenario
    duration_s: float

    def __call__(self, t: RunTask) -> dict[str, float]:
        return self.run_group([t])[_spec(t.law).label]

    def run_group(self, tasks: list[RunTask]) -> dict[str, Any]:
        """Every law of one run (one sample): the take-off and hover are flown once and each law
        continues from a forked copy of it (:func:`uamctl.study.flight_sitl.fork_call`: the whole
        lockstep SITL copied, so each law starts from the identical state). ``{label: metrics}``; a
        law whose flight raised gets its error text instead (the others keep their results)."""
        sample = tasks[0].sample
        if any(t.sample != sample for t in tasks):
            raise ValueError("a run group must share one sample")
        laws = [_spec(t.law) for t in tasks]
        sc = self.scenario
        if sc.level == "model":
            return {x.label: self._model(x, sample) for x in laws}
        import os

        from uamctl.study.flight_sitl import fork_call

        out: dict[str, Any] = {}
        if not hasattr(os, "fork"):  # no fork (Windows): each law from its own take-off (same seed, same state)
            for x in laws:
                prep = self._prepare(sample)
                try:
                    out[x.label] = self._fly_and_score((prep, x, sample))
                finally:
                    prep.close()
            return out
        prep = self._prepare(sample)
        try:
            for x in laws:
                try:
                    out[x.label] = fork_call(self._fly_and_score, (prep, x, sample))
                except RuntimeError as exc:
                    out[x.label] = f"{x.label}: {exc}"
        finally:
            prep.close()
        return out

    def _prepare(self, sample: Mapping[str, Any]):  # type: ignore[no-untyped-def]
        from uamctl.study.flight_sitl import prepare_hover

        sc = self.scenario
        if sc.kind == "attitude":
            from sitl.physics.disturbances import mass_at_rotor
            from uamctl.model.vehicle import load_vehicle
            from uamctl.references.attitude_sinusoid import AttitudeSinusoid

            extra: tuple[tuple[float, tuple[float, ...]], ...] = ()
            if sc.load_kg > 0.0:
                pm = mass_at_rotor(load_vehicle(), sc.load_rotor, sc.load_kg)
                extra = ((pm.mass_kg, tuple(pm.position_frd_m)),)
            yaw0 = AttitudeSinusoid().euler(0.0)[0][2]
            return prepare_hover((0.0, 0.0, -sc.hover_height_m), yaw0, disturbance=flight_disturbance(sample, extra),
                                 seed=int(sample["seed"]), physics_dt_s=sc.physics_dt_s, height_above_ground=True,
                                 arm_feedforward=sc.arm_feedforward)
        r0 = _trajectory(sc.mission).sample(0.0)
        start = tuple(a + b for a, b in zip(r0.position_ned_m, sc.initial_offset_ned_m, strict=True))
        return prepare_hover(start, r0.yaw_rad, disturbance=flight_disturbance(sample), seed=int(sample["seed"]),
                             physics_dt_s=sc.physics_dt_s, arm_feedforward=sc.arm_feedforward)

    def _fly_and_score(self, args) -> dict[str, float]:  # type: ignore[no-untyped-def]
        prep, law, sample = args
        if self.scenario.kind == "attitude":
            return self._attitude(prep, law, sample)
        return self._position(prep, law, sample)

    def _link(self, sample: Mapping[str, Any]):  # type: ignore[no-untyped-def]
        from uamctl.study.flight_sitl import SetpointLink

        if not (sample["link_latency_s"] or sample["link_loss"]):
            return None
        return SetpointLink(float(sample["link_latency_s"]), float(sample["link_loss"]), seed=int(sample["seed"]) + 1)

    def _position(self, prep, law: LawSpec, sample: Mapping[str, Any]) -> dict[str, float]:  # type: ignore[no-untyped-def]
        from uamctl.study.flight_sitl import fly_position
        from uamctl.study.seed000 import Trace, trace_metrics

        sc = self.scenario
        traj = _trajectory(sc.mission)
        f = fly_position(prep, law.law, traj, self.duration_s, attitude_law=sc.attitude_law,
                         position_gains=_gains(law, "position"), link=self._link(sample),
                         arm_com_error_frd_m=tuple(sample["arm_com_error_frd_m"]))
        err = f.position_ned_m - f.position_ref_ned_m
        m = trace_metrics(Trace(f.t_s, err, f.position_ned_m, f.position_ref_ned_m, f.force_cmd_n, f.law_saturated,
                                f.motor_saturated, f.wall_time_s))
        d3 = np.linalg.norm(err, axis=1)
        finite = bool(np.all(np.isfinite(err)))
        m["rms_m"] = float(np.sqrt(np.mean(d3 ** 2))) if finite else math.inf
        m["max_error_m"] = float(np.max(d3)) if finite else math.inf
        m["input_variation"] = m["input_variation_x"] + m["input_variation_y"] + m["input_variation_z"]
        tilt = _max_tilt_deg(f.euler_rad)
        m["max_tilt_deg"] = tilt
        m["fail_geofence"] = float(not finite or m["max_error_m"] > sc.geofence_m)
        m["fail_saturation"] = float(m["motor_saturation_time_s"] > sc.saturation_limit_s)
        m["fail_crash"] = float(not finite or not f.airborne or tilt > sc.tilt_limit_deg)
        m["fail_payload_strike"] = float(f.payload_strike)
        return m

    def _attitude(self, prep, law: LawSpec, sample: Mapping[str, Any]) -> dict[str, float]:  # type: ignore[no-untyped-def]
        from uamctl.analysis.metrics import iadu, ise, rms, saturation_time
        from uamctl.references.attitude_sinusoid import AttitudeSinusoid
        from uamctl.study.flight_sitl import fly_attitude

        sc = self.scenario
        ref = AttitudeSinusoid()
        z_goal = float(prep.hover_point_ned_m[2])
        f = fly_attitude(prep, law.law, ref, self.duration_s, attitude_gains=_gains(law, "attitude"),
                         link=self._link(sample), arm_com_error_frd_m=tuple(sample["arm_com_error_frd_m"]))
        e = (f.euler_rad - f.euler_ref_rad + np.pi) % (2 * np.pi) - np.pi
        finite = bool(np.all(np.isfinite(e)))
        m: dict[str, float] = {}
        v_ise, v_iadu, v_rms = (np.atleast_1d(ise(f.t_s, e)), np.atleast_1d(iadu(f.t_s, f.torque_cmd_nm)),
                                np.atleast_1d(rms(e)))
        for i, ax in enumerate(ATT_AXES):
            m[f"ise_{ax}"] = float(v_ise[i])
            m[f"iadu_{ax}"] = float(v_iadu[i])
            m[f"rms_{ax}_rad"] = float(v_rms[i])
            m[f"max_abs_error_{ax}_rad"] = float(np.max(np.abs(e[:, i])))
        m["ise"] = float(np.sum(v_ise))
        m["iadu"] = float(np.sum(v_iadu))
        m["rms_rad"] = float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))
        m["saturation_time_s"] = saturation_time(f.t_s, f.law_saturated)
        m["motor_saturation_time_s"] = saturation_time(f.t_s, f.motor_saturated)
        # position and hover point are both in the EKF frame (height above the ground at boot)
        z_err = np.abs(f.position_ned_m[:, 2] - z_goal)
        m["max_height_error_m"] = float(np.max(z_err)) if finite else math.inf
        tilt = _max_tilt_deg(f.euler_rad)
        m["max_tilt_deg"] = tilt
        m["fail_geofence"] = float(not finite or m["max_height_error_m"] > sc.geofence_m)
        m["fail_saturation"] = float(m["motor_saturation_time_s"] > sc.saturation_limit_s)
        m["fail_crash"] = float(not finite or not f.airborne or tilt > sc.tilt_limit_deg)
        m["fail_payload_strike"] = float(f.payload_strike)
        return m

    def _model(self, law: LawSpec, sample: Mapping[str, Any]) -> dict[str, float]:
        from uamctl.study.flight_model import ModelDisturbance, run_model_level
        from uamctl.study.seed000 import Trace, trace_metrics

        sc = self.scenario
        d = ModelDisturbance(mass_scale=float(sample["mass_scale"]), inertia_scale=float(sample["inertia_scale"]),
                             payload_in_gripper=bool(sample["gripper_payload"]), wind_ned_m_s=_wind(sample),
                             gust_sigma_m_s=float(sample["gust_sigma_m_s"]))
        r = run_model_level(law.law, _trajectory(sc.mission), self.duration_s, disturbance=d,
                            initial_offset_ned_m=sc.initial_offset_ned_m, seed=int(sample["seed"]))
        err = r.error[:, 0:3]
        m = trace_metrics(Trace(r.t_s, err, r.xi[:, 0:3], r.xi_ref[:, 0:3], r.tau[:, 0:3], r.beyond_limits,
                                r.beyond_limits, r.wall_time_s, input_net=r.tau[:, 0:3] - r.gravity[:, 0:3]))
        d3 = np.linalg.norm(err, axis=1)
        finite = bool(np.all(np.isfinite(err)))
        m["rms_m"] = float(np.sqrt(np.mean(d3 ** 2))) if finite else math.inf
        m["max_error_m"] = float(np.max(d3)) if finite else math.inf
        m["input_variation"] = m["input_variation_x"] + m["input_variation_y"] + m["input_variation_z"]
        m["fail_geofence"] = float(not finite or m["max_error_m"] > sc.geofence_m)
        m["fail_saturation"] = float(m["saturation_time_s"] > sc.saturation_limit_s)
        m["fail_crash"] = float(not finite)
        return m
