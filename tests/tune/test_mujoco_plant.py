"""The tracking objective on the SITL's MuJoCo arm (``--plant mujoco``) against the closed-form model."""

import math

import pytest

from uamctl.cli.main import main
from uamctl.config.schema import ConfigError
from uamctl.tune.objectives import FAILED, ArmTrackingObjective, scenario


def test_mujoco_and_model_objectives_agree_on_default_gains():
    sc = scenario("seed004-arm")
    on_model = ArmTrackingObjective("pid", sc)({})
    on_mujoco = ArmTrackingObjective("pid", sc, plant="mujoco")({})
    assert math.isfinite(on_mujoco) and 0.0 < on_mujoco < FAILED
    # the same law on two faithful plants of the same arm: same order of magnitude, not identical
    assert on_mujoco == pytest.approx(on_model, rel=0.25)  # measured: 1.528 vs 1.739
    assert on_mujoco != on_model


def test_mujoco_objective_fails_invalid_gains_and_unknown_plant():
    sc = scenario("seed004-arm")
    assert ArmTrackingObjective("ntsmc", sc, plant="mujoco")({"p": 4}) == FAILED  # p must be odd
    with pytest.raises(ConfigError, match="tune plant must be one of model, mujoco"):
        ArmTrackingObjective("pid", sc, plant="sitl")


def test_cli_refuses_mujoco_with_the_step_objective(tmp_path, capsys):
    rc = main(["tune", "pid", "--objective", "step", "--plant", "mujoco", "--out", str(tmp_path / "g.toml")])
    assert rc == 2
    assert "applies to the tracking objective only" in capsys.readouterr().err
