"""The compiled servo firmware step (sitl/servo/_firmware.c) against the Python one, bit for bit.

Two identical buses get the same seeded sequence of control-table changes (operating modes,
torque on and off, profiles, gains, drive direction, homing, Bus Watchdog timeouts, a low
supply, near-limit temperatures, overload) and the same joint states; one is stepped by the
Python loop, the other by the implementation under test. After every step every attribute of
every servo (control table bytes, trajectory, integral, temperature, errors, ...) and every
returned voltage must be equal. A flight with the arm moving is flown with each implementation
and its truth compared to the Python one's at every control tick.

Parametrized over both implementations: ``python`` checks the harness itself (it must pass
trivially), ``native`` is skipped only when the extension was not built (no C compiler at
install time); ``pip install -e .`` builds it.
"""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from sitl.servo import firmware_bank
from sitl.servo.bus import ServoBus
from uamctl.dynamixel import control_table as ct
from uamctl.model.vehicle import load_vehicle

VEH = load_vehicle()
NATIVE = firmware_bank.load_native(force=True)


@pytest.fixture(params=["python", "native"])
def impl(request: pytest.FixtureRequest) -> firmware_bank.StepServos:
    if request.param == "python":
        return firmware_bank.step_servos_python
    if NATIVE is None:
        pytest.skip("sitl.servo._firmware was not built (no C compiler at install time)")
    return NATIVE


def _state(bus: ServoBus) -> list[dict[str, object]]:
    out = []
    for dev in bus._order:
        d = dict(vars(dev))
        d["mem"] = bytes(d["mem"])
        d.pop("parser", None)
        out.append(d)
    return out


def _same(a: list[dict[str, object]], b: list[dict[str, object]]) -> list[str]:
    diffs = []
    for k, (da, db) in enumerate(zip(a, b, strict=True)):
        for name in da:
            x, y = da[name], db[name]
            if isinstance(x, float) and isinstance(y, float) and math.isnan(x) and math.isnan(y):
                continue
            if x != y or type(x) is not type(y) and not (isinstance(x, (int, float)) and isinstance(y, (int, float))):
                diffs.append(f"servo {k} {name}: {x!r} != {y!r}")
    return diffs


def _perturb(rng: random.Random, buses: tuple[ServoBus, ServoBus], now: float) -> None:
    """One random change, applied the same way to both buses."""
    choice = rng.randrange(12)
    k = rng.randrange(4)
    v = rng.random()
    for bus in buses:
        dev = bus._order[k]
        if choice == 0:   # torque on / off
            dev.mem[64] = 0 if dev.mem[64] else 1
        elif choice == 1:   # operating mode (position, extended position, velocity, PWM)
            dev._set("Operating Mode", (ct.MODE_POSITION, ct.MODE_EXTENDED_POSITION, ct.MODE_VELOCITY, ct.MODE_PWM)[int(v * 4)])
        elif choice == 2:
            dev._set("Goal Position", 2048 + int((v - 0.5) * 3000))
            dev._goal_written = True
        elif choice == 3:   # a profile, or none
            dev._set("Profile Velocity", 0 if v < 0.4 else int(v * 200))
            dev._set("Profile Acceleration", 0 if v < 0.6 else int(v * 100))
        elif choice == 4:
            dev._set("Goal PWM", int((v - 0.5) * 1700))
        elif choice == 5:
            dev._set("Drive Mode", int(v * 2))
            dev._set("Homing Offset", int((v - 0.5) * 400))
        elif choice == 6:   # Bus Watchdog armed, the last instruction long ago or just now
            dev._set("Bus Watchdog", int(v * 10))
            dev._last_instruction_s = now - (0.5 if v < 0.5 else 0.001)
        elif choice == 7:   # supply sag below the Min Voltage Limit, or back
            dev.supply_v = 5.0 if v < 0.3 else 12.0
        elif choice == 8:   # close to the Temperature Limit (72 °C), sometimes over it
            dev.temperature_c = 60.0 + 13.0 * v
        elif choice == 9:
            dev._set("Goal Velocity", int((v - 0.5) * 400))
        elif choice == 10:   # gains
            dev._set("Position P Gain", int(v * 3000))
            dev._set("Position I Gain", int(v * 500))
            dev._set("Feedforward 1st Gain", int(v * 50))
            dev._set("Feedforward 2nd Gain", int(v * 50))
        else:   # a shutdown cleared by a REBOOT
            dev._boot(now)
        dev._reload()


@pytest.mark.parametrize("seed", range(6))
def test_firmware_step_is_bit_identical_to_python(impl: firmware_bank.StepServos, seed: int) -> None:
    rng = random.Random(seed)
    ref, under = ServoBus(VEH), ServoBus(VEH)
    now = 0.0
    q = [0.1, 1.4, -2.2, 0.3]
    qd = [0.0] * 4
    seen: set[tuple[int, int]] = set()
    faults = watchdog = 0
    for step in range(2000):
        now += 0.004 if rng.random() > 0.02 else -0.001   # a step back in time: dt clipped to 0
        if rng.random() < 0.15:
            _perturb(rng, (ref, under), now)
        q = [x + 0.02 * (rng.random() - 0.5) for x in q]
        qd = [(rng.random() - 0.5) * (40.0 if rng.random() < 0.05 else 4.0) for _ in qd]
        seen |= {(dev._mode, dev.mem[64]) for dev in ref._order}
        faults += sum(1 for dev in ref._order if dev.mem[70])
        watchdog += sum(1 for dev in ref._order if dev._watchdog_error)
        v_ref = firmware_bank.step_servos_python(ref._order, q, qd, now)
        v = impl(under._order, list(q), list(qd), now)
        assert v == v_ref, f"step {step}"
        assert all(type(x) is float for x in v)
        diffs = _same(_state(ref), _state(under))
        assert not diffs, f"step {step}: {diffs[:5]}"
    # the scenarios reached the paths they are for: torque off, and on in the position, velocity
    # (Python's _control) and PWM modes; hardware errors; a Bus Watchdog that fired
    modes_on = {m for m, torque in seen if torque == 1}
    assert {ct.MODE_POSITION, ct.MODE_VELOCITY, ct.MODE_PWM} <= modes_on, seen
    assert any(torque == 0 for _, torque in seen), seen
    assert faults > 0 and watchdog > 0, (faults, watchdog)
    print(f"seed {seed}: {sorted(seen)}, {faults} servo-steps with a hardware error, {watchdog} with a watchdog error")


def test_non_finite_joint_state_raises(impl: firmware_bank.StepServos) -> None:
    bus = ServoBus(VEH)
    impl(bus._order, [0.0] * 4, [0.0] * 4, 0.0)
    with pytest.raises(ValueError, match="non-finite"):
        impl(bus._order, [0.0, math.nan, 0.0, 0.0], [0.0] * 4, 0.004)
    with pytest.raises(ValueError):
        impl(bus._order, [0.0] * 3, [0.0] * 3, 0.008)


def test_flight_with_the_arm_moving_is_bit_identical(impl: firmware_bank.StepServos, monkeypatch: pytest.MonkeyPatch) -> None:
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "benchmarks"))
    try:
        from sitl_realtime import fly_hover
    finally:
        sys.path.pop(0)

    def fly(step: firmware_bank.StepServos) -> list[np.ndarray]:
        monkeypatch.setattr(firmware_bank, "step_servos", step)   # what ServoBus takes at construction
        rows: list[np.ndarray] = []
        fly_hover(3.0, False, record=rows)
        return rows

    ref = fly(firmware_bank.step_servos_python)
    got = fly(impl)
    assert len(ref) == len(got) == 60
    for k, (a, b) in enumerate(zip(ref, got, strict=True)):
        assert np.array_equal(a, b), f"tick {k}: {a} != {b}"


def test_voltages_list_takes_any_sequence_and_matches_voltages(impl: firmware_bank.StepServos) -> None:
    a, b = ServoBus(VEH), ServoBus(VEH)
    a.step_servos = b.step_servos = impl
    for k in range(5):
        q, qd = (0.1, 1.4, -2.2, 0.3 + 0.01 * k), np.full(4, 0.02)
        assert a.voltages_list(q, qd, 0.004 * k) == b.voltages(np.array(q), qd, 0.004 * k).tolist()
    with pytest.raises(ValueError, match="need 4"):
        a.voltages_list([0.0] * 3, [0.0] * 3, 1.0)
