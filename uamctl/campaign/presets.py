"""The studies' campaigns: ``uamctl campaign STUDY`` is the study's experiment under Monte Carlo.

* ``seed000-square`` / ``seed000-spiral`` — UAM-GFTSMC 2022's path at flight level with GFTSMC,
  FTSMC, SMC and the PX4-like PID (the paper's three laws plus the autopilot's), 25 s, from the
  study's initial error, under gusty, mis-modelled conditions (one condition, ``flight_montecarlo``:
  every knob below drawn per run, the study's fixed disturbance at its upper end);
* ``seed001-attitude`` — Messaoui 2023's attitude sinusoids with 130 g at the rear-left rotor, the
  five attitude laws, one period (78.5 s); only the seed varies (sensor noise, gusts: none), so
  its CIs are the spread over seeds of the study's own condition.

Both fly the physics at 1 ms (:data:`PHYSICS_DT_S`).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

from uamctl.campaign.spec import CampaignSpec, LawSpec, Scenario, check_laws, parse_condition
from uamctl.config.schema import ConfigError, load_toml

# Gusty and mis-modelled, around the seed000 study's disturbed condition (mass/inertia +20 %,
# gripper payload, 3 m/s wind, 0.5 m/s gusts), plus what a Pixhawk vehicle adds (estimate noise
# and delay, link latency and loss, a tired motor).
MONTE_CARLO = {
    "wind_speed_m_s": {"uniform": [0.0, 3.0]},
    "wind_direction_deg": {"uniform": [0.0, 360.0]},
    "gust_sigma_m_s": {"uniform": [0.0, 0.5]},
    "gripper_payload": {"bernoulli": 0.5},
    "mass_scale": {"uniform": [0.95, 1.2]},
    "inertia_scale": {"uniform": [0.9, 1.2]},
    "sensor_noise_scale": {"uniform": [0.5, 1.5]},
    "estimator_delay_s": {"uniform": [0.0, 0.02]},
    "link_latency_s": {"uniform": [0.0, 0.012]},
    "link_loss": {"uniform": [0.0, 0.02]},
    "motor_thrust_loss": {"uniform": [0.0, 0.1]},
    "motor_index": {"choice": [0, 1, 2, 3]},
}

PRESETS = ("seed000-square", "seed000-spiral", "seed001-attitude")
# Physics at 1 ms (the SITL's default, PX4 SITL's rate) rather than the studies' 0.5 ms: half the
# cost per run, so that campaigns of hundreds of flights fit a laptop; the studies keep 0.5 ms.
PHYSICS_DT_S = 0.001


def preset(name: str) -> CampaignSpec:
    if name in ("seed000-square", "seed000-spiral"):
        sc = Scenario(mission=name.split("-")[1], level="flight", duration_s=25.0, physics_dt_s=PHYSICS_DT_S)
        laws = tuple(LawSpec(x) for x in ("gftsmc", "ftsmc", "smc", "pid"))
        conds = (parse_condition("flight_montecarlo", MONTE_CARLO, "flight"),)
        notes = ("UAM-GFTSMC 2022's path and initial error at flight level (companion law + IOHTC → PX4 rate loop → "
                 "MuJoCo), every law with the registry's default gains, each run's condition drawn once and met by "
                 "every law.",)
    elif name == "seed001-attitude":
        import math

        sc = Scenario(mission="attitude-sinusoid", level="flight", duration_s=2.0 * math.pi / 0.08, load_kg=0.13,
                      load_rotor=1, hover_height_m=2.0, geofence_m=1.0, physics_dt_s=PHYSICS_DT_S)
        laws = tuple(LawSpec(x) for x in ("pid", "bsc", "ibssmc", "ttc", "iohtc"))
        conds = (parse_condition("flight_load130g", {}, "flight"),)
        notes = ("Messaoui 2023's sinusoids, 130 g at the rear-left rotor, flight level; each run a new seed (the "
                 "SITL estimator's noise, EKF2-like), so the CIs are the spread over seeds.",)
    else:
        raise ConfigError(f"no campaign for study {name!r} (campaigns: {', '.join(PRESETS)}; or a campaign TOML file)")
    check_laws(laws, sc, name)
    return CampaignSpec(name, laws, sc, conds, 0, name, notes)


# The papers' claims a study checks over seeds: (a, b, metric) = "a has the lower metric".
CLAIMS: dict[str, tuple[tuple[str, str, str], ...]] = {
    "seed000-square": (("gftsmc", "ftsmc", "convergence_time_5cm_s"), ("gftsmc", "smc", "convergence_time_5cm_s"),
                       ("gftsmc", "ftsmc", "rms_m"), ("gftsmc", "smc", "rms_m")),
    "seed000-spiral": (("gftsmc", "ftsmc", "rms_m"), ("gftsmc", "smc", "rms_m")),
    "seed001-attitude": (("iohtc", "ibssmc", "iadu_roll"), ("iohtc", "ibssmc", "iadu_pitch"),
                         ("iohtc", "ibssmc", "iadu_yaw"), ("iohtc", "ibssmc", "ise")),
    # Barghandan 2023: the proposed law converges first (< 1.5 s), then ANSMC (3 s), PID never
    "seed004-arm": (("abstgsmc", "ansmc", "convergence_time_s"), ("abstgsmc", "pid", "convergence_time_s"),
                    ("abstgsmc (paper reconstruction)", "ansmc", "convergence_time_s"),
                    ("abstgsmc (tuned)", "ansmc (tuned)", "convergence_time_s"),
                    ("abstgsmc (tuned)", "pid (tuned)", "convergence_time_s"),
                    ("abstgsmc", "ansmc", "steady_rms_second_half"),
                    ("abstgsmc (tuned)", "ansmc (tuned)", "steady_rms_second_half")),
}
# Where a study's claims are judged, if not in every condition (the paper's claim is under its noise).
CLAIM_CONDITIONS: dict[str, tuple[str, ...]] = {"seed004-arm": ("noise", "noise_kf_position")}


def with_tuned(spec: CampaignSpec, gains: Path) -> CampaignSpec:
    """``spec`` plus ``LAW-tuned`` (gains from ``gains``) beside each law ``gains`` has a table for."""
    raw, source = load_toml(gains, "gains file")
    kind = spec.scenario.kind
    tables = raw.get(kind, {})
    if not isinstance(tables, dict):
        raise ConfigError(f"{source}: [{kind}] must be a table")
    laws = list(spec.laws)
    added = [LawSpec(x.law, f"{x.label}-tuned", str(gains.resolve())) for x in spec.laws
             if x.law in tables and not x.gains_path]
    if not added:
        raise ConfigError(f"{source}: no [{kind}.LAW] table for any of the campaign's laws "
                          f"({', '.join(x.law for x in spec.laws)})")
    check_laws(added, spec.scenario, source)
    for a in added:
        laws.insert(laws.index(next(x for x in laws if x.law == a.law and not x.gains_path)) + 1, a)
    return dataclasses.replace(spec, laws=tuple(laws))
