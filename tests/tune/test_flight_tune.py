"""Tuning the flight laws: search spaces, per-axis gains, objective scoring, the CLI's choices."""

import math

import numpy as np
import pytest

from uamctl.cli.main import main
from uamctl.cli.tune import target
from uamctl.config.schema import ConfigError
from uamctl.control.registry import make_attitude_law, make_position_law
from uamctl.study.flight_sitl import FlightRun
from uamctl.tune.flight import (
    FAILED,
    AttitudeStepObjective,
    PositionTrackingObjective,
    StepReference,
)
from uamctl.tune.search import FLIGHT_TUNABLE, Assembled, assemble, flight_search_space


@pytest.mark.parametrize(("kind", "law"), sorted(FLIGHT_TUNABLE))
def test_every_flight_law_has_a_search_space_its_registry_accepts(kind, law):
    dims = flight_search_space(kind, law)
    assert dims and all(0 < d.lo <= d.start <= d.hi for d in dims)
    lows = assemble(kind, law, {d.name: d.lo for d in dims})
    highs = assemble(kind, law, {d.name: d.hi for d in dims})
    make = make_attitude_law if kind == "attitude" else make_position_law
    make(law, lows)      # the box's corners validate
    make(law, highs)


def test_per_axis_gains_share_roll_and_pitch():
    g = assemble("attitude", "iohtc", {"k1[rp]": 50.0, "k1[yaw]": 12.0, "k[rp]": 3.0})
    assert g["k1"] == [50.0, 50.0, 12.0]
    assert g["k"] == [3.0, 3.0, 0.5]          # yaw not searched: its default
    seen = []
    Assembled(seen.append, "attitude", "iohtc")({"k4[yaw]": 0.5})
    assert seen == [{"k4": [2.2, 2.2, 0.5]}]
    # IBSSMC searches per axis like IOHTC (the same tuning freedom: ten dimensions each)
    assert len(flight_search_space("attitude", "ibssmc")) == len(flight_search_space("attitude", "iohtc")) == 10
    assert assemble("attitude", "ibssmc", {"c2[yaw]": 4.0})["c2"] == [10.0, 10.0, 4.0]


def test_bad_flight_bounds_are_refused():
    with pytest.raises(ConfigError, match="not a tunable gain"):
        flight_search_space("attitude", "ibssmc", {"kp": (1.0, 2.0)})
    with pytest.raises(ConfigError, match="leave the declared range"):
        flight_search_space("position", "pid", {"xy_p": (0.5, 5.0)})   # MPC_XY_P ≤ 2


def test_target_picks_plant_kind_and_objective():
    assert target("iohtc", None, None) == target("iohtc", "step", "flight")
    assert target("iohtc", None, None).kind == "attitude"
    assert target("gftsmc", None, None).kind == "position"
    assert target("pid", None, None).kind == "arm"                       # pid is the arm's unless flight
    assert target("pid", "step", "flight").kind == "attitude"
    assert target("pid", "tracking", "flight").kind == "position"
    with pytest.raises(ConfigError, match="attitude law: its flight objective is step"):
        target("iohtc", "tracking", None)
    with pytest.raises(ConfigError, match="flight law: tune it on --plant flight"):
        target("gftsmc", None, "model")


def _run(t, euler, torque, airborne=True):
    n = t.size
    z3 = np.zeros((n, 3))
    return FlightRun(t, z3, z3, euler, z3, z3, torque, np.zeros(n), z3, np.zeros((n, 4)), np.zeros(n, bool),
                     np.zeros(n, bool), 0.0, airborne)


def test_step_score_meets_the_bounds_for_a_first_order_response_and_fails_a_crash():
    t = np.arange(0.0, 5.0, 0.004)
    o = AttitudeStepObjective("iohtc", step_rad=(0.2, 0.0, 0.0))
    ref = StepReference((0.0, 0.0, 0.0), (0.2, 0.0, 0.0))
    eul = np.zeros((t.size, 3))
    eul[:, 0] = 0.2 * (1.0 - np.exp(-t / 0.3))     # rise 0.48 s, settles in 1.2 s, no overshoot
    s = o.score(_run(t, eul, np.zeros((t.size, 3))), ref)
    # every CSRC bound holds; what remains is the CAR term: max(e^(−t/2) − e^(−t/0.3)) at
    # t* = ln(2/0.3)/(1/0.3 − 1/2) = 0.670 s is 0.6082 of the step, less the 1 % tolerance of r(t*)
    assert s["violations"] == pytest.approx(0.6082 - 0.01 * (1.0 - math.exp(-0.670 / 2.0)), abs=1e-3)
    slow = eul.copy()
    slow[:, 0] = 0.2 * (1.0 - np.exp(-t / 1.5))     # settles in ~5.9 s: violates the 2 s bound
    assert o.score(_run(t, slow, np.zeros((t.size, 3))), ref)["violations"] > s["violations"] + 1.0
    assert o.score(_run(t, eul, np.zeros((t.size, 3)), airborne=False), ref)["J"] == FAILED
    eul[10, 1] = math.nan
    assert o.score(_run(t, eul, np.zeros((t.size, 3))), ref)["J"] == FAILED


def test_refused_gains_score_failed_without_flying():
    assert AttitudeStepObjective("ibssmc").evaluate({"lam": -1.0}, 0)["J"] == FAILED
    assert PositionTrackingObjective("gftsmc").evaluate({"q": 4}, 0)["J"] == FAILED


def test_cli_tune_compare_refuses_mixed_kinds_and_bad_names(tmp_path, capsys):
    assert main(["tune", "--compare", "iohtc,gftsmc", "--out", str(tmp_path / "g.toml")]) == 2
    assert "share a kind and an objective" in capsys.readouterr().err
    assert main(["tune", "--compare", "iohtc,iohtc"]) == 2
    assert "named twice" in capsys.readouterr().err
    assert main(["tune", "iohtc", "--compare", "iohtc,ttc"]) == 2
    assert main(["tune"]) == 2
    assert "name a law to tune" in capsys.readouterr().err
    assert main(["tune", "iohtc", "--seeds", "0"]) == 2
    for bad in ("1,1", "-1", "a", "0,-2", ""):
        assert main(["tune", "iohtc", "--seeds", bad]) == 2, bad


def test_tune_seed_sets_are_explicit_and_default_to_three():
    from uamctl.cli.tune import DEFAULT_SEEDS, seed_set, seeds_text

    assert DEFAULT_SEEDS == (0, 1, 2)
    assert seed_set("4") == (0, 1, 2, 3) and seeds_text((0, 1, 2, 3)) == "4"
    assert seed_set("3,7, 9") == (3, 7, 9) and seeds_text((3, 7, 9)) == "3,7,9"
    assert seed_set(seeds_text((5,))) == (5,) and seed_set("5,") == (5,)


def test_position_tracking_flies_the_square_or_the_spiral_only(tmp_path, capsys):
    assert PositionTrackingObjective("gftsmc", mission="spiral").mission == "spiral"
    with pytest.raises(ConfigError, match="must be one of square, spiral"):
        PositionTrackingObjective("gftsmc", mission="circle")
    with pytest.raises(ConfigError, match="positive number of seconds"):
        PositionTrackingObjective("gftsmc", duration_s=0.0)
    # --mission is the position laws' option: refused for the attitude (and arm) laws, not ignored
    assert main(["tune", "iohtc", "--mission", "spiral", "--out", str(tmp_path / "g.toml")]) == 2
    assert "--mission applies to the position laws" in capsys.readouterr().err
    assert main(["tune", "ntsmc", "--mission", "square", "--out", str(tmp_path / "g.toml")]) == 2
    assert "--mission applies to the position laws" in capsys.readouterr().err


def test_the_cli_tunes_on_the_mission_it_is_given(monkeypatch, tmp_path):
    import argparse

    from uamctl.cli import tune as cli_tune

    args = argparse.Namespace(seeds=(0, 1), mission="spiral")
    obj = cli_tune._objective(cli_tune.target("gftsmc", "tracking", None), args)
    assert obj.objective.mission == "spiral" and obj.objective.seeds == (0, 1)
    assert "12 s of the spiral" in cli_tune._describe(cli_tune.target("gftsmc", "tracking", None), args)
    args = argparse.Namespace(seeds=(0,), mission=None)
    assert cli_tune._objective(cli_tune.target("ftsmc", "tracking", None), args).objective.mission == "square"
