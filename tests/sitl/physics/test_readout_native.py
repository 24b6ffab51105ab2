"""The compiled plant exchange (sitl/physics/_readout.c: truth readout, external forces, motor
write) against the Python code, bit for bit.

Free flight and the gimbal stand, on the ground, climbing with the arm swinging, a payload
grasped and thrown, a motor failed, wind and gusts, a thrust-scale change, disarmed: at every 4 ms
every field of the TruthState must have the same bits (``tobytes``: signed zeros too) with either
readout, and two plants flown side by side, one on the Python code and one on the C, must have
the same bits in MuJoCo's state, ctrl and applied forces. Parametrized over both readouts:
``python`` checks the harness (it must pass trivially), ``native`` is skipped only when the
extension was not built (no C compiler at install time).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from sitl import native
from sitl.physics.plant import Plant, hover_command
from sitl.types import TruthState
from uamctl.model.vehicle import load_vehicle

READOUT = native.load("sitl.physics._readout", force=True)


@pytest.fixture(params=["python", "native"])
def readout(request: pytest.FixtureRequest) -> object:
    if request.param == "python":
        return None
    if READOUT is None:
        pytest.skip("sitl.physics._readout was not built (no C compiler at install time)")
    return READOUT


def _bits(t: TruthState) -> list[tuple[str, bytes | object]]:
    out: list[tuple[str, bytes | object]] = []
    for f in dataclasses.fields(t):
        v = getattr(t, f.name)
        out.append((f.name, v.tobytes() if isinstance(v, np.ndarray) else (type(v), v)))
    return out


@pytest.mark.parametrize("mount", ["free", "gimbal"])
def test_truth_readout_is_bit_identical(readout: object, mount: str) -> None:
    vehicle = load_vehicle()
    plant = Plant(vehicle, seed=3, mount=mount)
    plant._readout = readout
    hover = hover_command(vehicle)
    n = 0
    for k in range(1500):
        u = hover * (1.15 if k < 700 else 0.9)
        plant.set_motor_commands(np.full(4, u), armed=k > 20)
        plant.set_servo_voltages([3.0 * np.sin(0.01 * k + i) for i in range(plant.n_servos)])
        if k == 400:
            plant.attach_payload()
        if k == 900:
            plant.release_payload()
            plant.fail_motor(2, 0.3)
        plant.advance(4)
        got = plant.truth()
        ref = plant.truth_python()
        assert _bits(got) == _bits(ref), f"step {k}"
        assert all(type(x) is float for x in got.position_ned_m.tolist())
        n += 1
    assert n == 1500


def test_truth_readout_refuses_wrong_buffers() -> None:
    if READOUT is None:
        pytest.skip("sitl.physics._readout was not built")
    plant = Plant(load_vehicle(), seed=0)
    args = (plant._qpos, plant._qvel, plant._qacc, plant._sensordata, plant._act, False, 1.5, plant._accel_adr,
            plant._touch_adr, 1.0, 1.0, plant._jq_arm.start, plant._jv_arm.start, plant.n_joints, plant._payload_qpos,
            plant._jq_grip)
    with pytest.raises(ValueError, match="does not fit"):
        READOUT.truth_flat(np.empty(5), *args)
    with pytest.raises(TypeError, match="float64"):
        READOUT.truth_flat(np.empty(30 + 2 * plant.n_joints, dtype=np.float32), *args)
    with pytest.raises(ValueError, match="does not fit"):
        READOUT.truth_flat(np.empty(30 + 2 * plant.n_joints), *args[:7], 10**6, *args[8:])


@pytest.mark.parametrize("mount", ["free", "gimbal"])
def test_plants_on_python_and_c_fly_bit_identically(readout: object, mount: str) -> None:
    from sitl.physics.disturbances import Disturbances

    vehicle = load_vehicle()
    dist = Disturbances(wind_ned_m_s=(2.0, -1.0, 0.3), gust_sigma_m_s=1.5)
    ref = Plant(vehicle, seed=5, mount=mount, disturbances=dist)
    ref._readout = None
    under = Plant(vehicle, seed=5, mount=mount, disturbances=dist)
    under._readout = readout
    hover = hover_command(vehicle)
    for k in range(1200):
        for p in (ref, under):
            if k == 300:
                p.fail_motor(1, 0.5)
            if k == 500:
                p.set_model_error(thrust_scale=0.8)
            if k == 700:
                p.set_joint_load(1, 0.4)
            p.set_motor_commands(np.array([hover * (1.2 + 0.1 * np.sin(0.05 * k + i)) for i in range(4)]),
                                 armed=20 < k < 1100)
            p.set_servo_voltages([2.0 * np.sin(0.02 * k + i) for i in range(p.n_servos)])
            p.advance(4)
        for name in ("qpos", "qvel", "act", "ctrl", "xfrc_applied", "qfrc_applied"):
            a, b = getattr(ref.data, name), getattr(under.data, name)
            assert a.tobytes() == b.tobytes(), f"step {k}: {name} differs"
        assert _bits(ref.truth()) == _bits(under.truth()), f"step {k}"
    assert np.any(ref.data.xfrc_applied[:, 3:6] != 0.0), "no rotor torque was applied"


def test_force_and_motor_writes_refuse_wrong_buffers() -> None:
    if READOUT is None:
        pytest.skip("sitl.physics._readout was not built")
    plant = Plant(load_vehicle(), seed=0)
    with pytest.raises(ValueError, match="does not fit"):
        READOUT.external_forces(np.empty(5), plant._wind_ned, plant._gust_ned, plant._act, plant._ctrl, plant._qvel,
                                plant._xmat_vehicle, 0.1, 1e-5, 900.0, 1.0, 0.05, (1.0, 1.0, -1.0, -1.0), 3)
    with pytest.raises(ValueError, match="fewer than 4"):
        READOUT.motor_ctrl(np.empty(3), (0.5,) * 4, True, 0.3, 0.1, 1.0, (1.0,) * 4)
    with pytest.raises(TypeError):
        READOUT.motor_ctrl(np.empty(8), (0.5,) * 3, True, 0.3, 0.1, 1.0, (1.0,) * 4)
