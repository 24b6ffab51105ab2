"""The emulated servo's firmware PID closing the loop on a MuJoCo joint (the engine is the plant).

The joint: a hinge with the servo's reflected rotor inertia as ``armature``, the motor's total
damping (back-EMF + friction) as joint ``damping`` and a ``general`` actuator of gain Kt·n/R on the
terminal voltage — the same native torque law the SITL plant uses. A 45° step must settle, and
cannot be faster than the no-load speed allows.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from sitl.servo.device import EmulatedServo
from uamctl.dynamixel import control_table as ct
from uamctl.dynamixel import protocol as p
from uamctl.model.servo_motor import MotorConstants
from uamctl.model.vehicle import load_vehicle

MOTOR = MotorConstants.from_vehicle(load_vehicle())
LOAD_INERTIA = 1.0e-3  # kg m^2 about the joint: ~0.1 kg at 0.1 m


def _model() -> mujoco.MjModel:
    xml = f"""
    <mujoco>
      <option timestep="0.0005" gravity="0 0 0" integrator="implicitfast"/>
      <worldbody>
        <body name="link">
          <joint name="j" type="hinge" axis="0 0 1" armature="{MOTOR.reflected_inertia_kg_m2}"
                 damping="{MOTOR.damping_nm_s}"/>
          <inertial pos="0 0 0" mass="0.1" diaginertia="{LOAD_INERTIA} {LOAD_INERTIA} {LOAD_INERTIA}"/>
        </body>
      </worldbody>
      <actuator>
        <general joint="j" gainprm="{MOTOR.torque_per_volt_nm_v}" ctrllimited="true"
                 ctrlrange="{-MOTOR.supply_v} {MOTOR.supply_v}"/>
      </actuator>
    </mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def _write(dev: EmulatedServo, addr: int, data: bytes, t: float) -> None:
    assert dev.handle(p.Instruction.WRITE, addr.to_bytes(2, "little") + data, t, broadcast=False) == dev.status()


@pytest.mark.parametrize("profile_velocity", [0, 100])
def test_position_pid_moves_joint_to_goal(profile_velocity):
    m = _model()
    d = mujoco.MjData(m)
    dev = EmulatedServo(1, MOTOR)
    dev.place(0.0)
    goal_tick = 2048 + 512  # +45°
    goal_rad = 512 * ct.POSITION_RAD_PER_TICK
    _write(dev, 112, profile_velocity.to_bytes(4, "little"), 0.0)
    _write(dev, 64, b"\x01", 0.0)
    _write(dev, 116, goal_tick.to_bytes(4, "little"), 0.0)
    t_in_band = None
    peak = 0.0
    for k in range(int(1.5 / m.opt.timestep)):
        t = k * m.opt.timestep
        d.ctrl[0] = dev.step(float(d.qpos[0]), float(d.qvel[0]), t)
        mujoco.mj_step(m, d)
        peak = max(peak, float(d.qpos[0]))
        if t_in_band is None and abs(d.qpos[0] - goal_rad) < math.radians(1.0):
            t_in_band = t
    # Cannot beat the no-load speed; the profile (100 x 0.229 rpm = 2.40 rad/s) slows it further.
    v_max = MOTOR.no_load_speed_rad_s if profile_velocity == 0 else profile_velocity * ct.VELOCITY_RAD_S_PER_TICK
    assert t_in_band is not None
    assert t_in_band > 0.9 * goal_rad / v_max
    assert t_in_band < goal_rad / v_max + 0.25
    assert peak < goal_rad + math.radians(3.0)  # overshoot under 3°
    dev.publish(1.5)
    assert abs(dev.get("Present Position") - goal_tick) <= 2
    assert dev.get("Moving") == 0 and dev.get("Moving Status") & 0x01


def test_pwm_mode_reaches_no_load_speed():
    """PWM 885 on a free joint: the steady speed is the datasheet no-load speed (MuJoCo's own
    integration of the torque law, not our formula)."""
    m = _model()
    d = mujoco.MjData(m)
    dev = EmulatedServo(1, MOTOR)
    dev.place(0.0)
    _write(dev, 11, b"\x10", 0.0)
    _write(dev, 64, b"\x01", 0.0)
    _write(dev, 100, (885).to_bytes(2, "little"), 0.0)
    for k in range(int(0.5 / m.opt.timestep)):
        d.ctrl[0] = dev.step(float(d.qpos[0]), float(d.qvel[0]), k * m.opt.timestep)
        mujoco.mj_step(m, d)
    assert d.qvel[0] == pytest.approx(MOTOR.no_load_speed_rad_s, rel=2e-3)
    dev.publish(0.5)
    assert dev.get("Present Velocity") == round(MOTOR.no_load_speed_rad_s / ct.VELOCITY_RAD_S_PER_TICK)
    # No-load current: the motor torque K·i only balances the motor-side friction B·n·ω0.
    b = load_vehicle().servo.motor_damping_nm_s
    i0 = b * MOTOR.gear_ratio * MOTOR.no_load_speed_rad_s / MOTOR.ke_v_s_rad
    np.testing.assert_allclose(dev.current_a, i0, rtol=0.02)


def test_velocity_mode_pi_reaches_goal_velocity():
    m = _model()
    d = mujoco.MjData(m)
    dev = EmulatedServo(1, MOTOR)
    dev.place(0.0)
    _write(dev, 11, b"\x01", 0.0)
    _write(dev, 64, b"\x01", 0.0)
    _write(dev, 104, (100).to_bytes(4, "little"), 0.0)  # 100 x 0.229 rpm = 2.398 rad/s
    for k in range(int(2.0 / m.opt.timestep)):
        d.ctrl[0] = dev.step(float(d.qpos[0]), float(d.qvel[0]), k * m.opt.timestep)
        mujoco.mj_step(m, d)
    assert d.qvel[0] == pytest.approx(100 * ct.VELOCITY_RAD_S_PER_TICK, rel=0.01)
    # More than the free-running voltage for that speed is not needed: PI, no overshoot in volts.
    assert 0.0 < d.ctrl[0] < MOTOR.supply_v
