import numpy as np
import pytest
from arm_sim import seed002_disturbance

from uamctl.config.schema import ConfigError
from uamctl.control.arm.tuning import tune_arm_law
from uamctl.model.arm_plant import ServoArm
from uamctl.model.vehicle import load_vehicle
from uamctl.references.lspb import Lspb

ARM = ServoArm.from_vehicle(load_vehicle())
TRAJ = Lspb([0.0, 0.0, 0.0], [np.pi / 2, np.pi / 2, -np.pi / 2], 1.5)


def test_tuning_finds_the_ntsmc_gain_an_unknown_payload_needs():
    """NTSMC's published ζ = 15 loses the trajectory with an unmodelled 0.15 kg payload and a
    +40 % heavier arm (test_tracking); the tuner, started there, raises ζ and fixes it."""
    plant = ARM.scaled(1.4).with_payload(0.15)
    res = tune_arm_law("ntsmc", ARM, plant, TRAJ, ["zeta"], duration_s=1.8, disturbance=seed002_disturbance,
                       max_evaluations=12, population=4, sigma_log=1.0, seed=3)
    print(f"\nntsmc ζ: 15 -> {res.gains['zeta']:.1f}, fitness {res.initial_fitness:.4f} -> {res.fitness:.4f} in {res.evaluations} runs")
    assert res.gains["zeta"] > 40.0
    assert res.fitness < 0.2 * res.initial_fitness


def test_tuning_rejects_what_it_cannot_tune():
    with pytest.raises(ConfigError, match="positive float"):
        tune_arm_law("ntsmc", ARM, ARM, TRAJ, ["p"], duration_s=0.1)
    with pytest.raises(ConfigError, match="unknown"):
        tune_arm_law("lqr", ARM, ARM, TRAJ, ["k"], duration_s=0.1)
