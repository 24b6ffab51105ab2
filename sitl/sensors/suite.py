"""All of the SITL's sensor models behind one call: ``SensorSuite.sample(truth, motor, armed, now_s)``.

Composition of :class:`~sitl.sensors.imu.Imu` (every call), :class:`~sitl.sensors.estimator.Estimator`
(at its publish rate; ``None`` in between) and :class:`~sitl.sensors.battery.Battery` (at
``battery_rate_hz``; the last state in between). One seeded generator per model, all spawned from
``seed``, so changing one model's configuration does not change another's noise.
When a PX4 parameter store is given, the battery's PX4-side settings (``BAT1_V_EMPTY``,
``BAT1_V_CHARGED``, ``BAT1_CAPACITY``) are read from it and followed when they change.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from sitl.sensors.battery import Battery, BatteryConfig
from sitl.sensors.estimator import Estimator, EstimatorConfig
from sitl.sensors.geo import GeoOrigin
from sitl.sensors.imu import Imu, ImuConfig
from sitl.types import BatteryState, EstimatorOutput, ImuSample, TruthState, Vec
from uamctl.config.schema import param
from uamctl.model.vehicle import Vehicle


@dataclass(frozen=True, slots=True, kw_only=True)
class SensorConfig:
    imu: ImuConfig = param(ImuConfig(), doc="IMU noise and bias")
    estimator: EstimatorConfig = param(EstimatorConfig(), doc="estimator rate, delay, error, init time")
    battery: BatteryConfig = param(BatteryConfig(), doc="battery model")
    geo: GeoOrigin = param(GeoOrigin(), doc="geodetic position of the world origin")
    battery_rate_hz: float = param(20.0, unit="Hz", lo=1.0, hi=1000.0, doc="battery_status update rate")


class SensorSuite:
    def __init__(self, vehicle: Vehicle, *, params: Any = None, config: SensorConfig | None = None, seed: int = 0) -> None:
        self.config = config or SensorConfig()
        self._params = params
        self._params_version: object = None
        imu_rng, est_rng = (np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(2))
        c = self.config
        self.imu = Imu(dataclasses.replace(c.imu, latitude_deg=c.geo.lat_deg), imu_rng)
        self.estimator = Estimator(c.estimator, est_rng, geo=c.geo, gear_height_m=vehicle.landing_gear.height_m)
        self.battery = Battery(vehicle, c.battery)
        self._battery_period_s = 1.0 / c.battery_rate_hz
        self._next_battery_s: float | None = None
        self._battery_state: BatteryState | None = None
        self._follow_params()

    def _follow_params(self) -> None:
        p = self._params
        if p is None:
            return
        version = getattr(p, "version", None)
        if version is not None and version == self._params_version:
            return
        self._params_version = version
        b = self.battery
        b.config = dataclasses.replace(
            b.config,
            v_empty_cell_v=float(p.get("BAT1_V_EMPTY")),
            v_charged_cell_v=float(p.get("BAT1_V_CHARGED")),
            px4_capacity_mah=float(p.get("BAT1_CAPACITY")),
        )

    def reset(self) -> None:
        self.imu.reset()
        self.estimator.reset()
        self.battery.reset()
        self._next_battery_s = None
        self._battery_state = None

    def sample(self, truth: TruthState, motor: Vec, armed: bool, now_s: float) -> tuple[ImuSample, EstimatorOutput | None, BatteryState]:
        """One control tick: the IMU sample, the estimator output if one is due, the battery state.

        ``motor``/``armed`` are what the flight stack last commanded; the models use the truth's rotor
        state (what the motors really do) instead, and take them for the contract only.
        """
        imu = self.imu.update(truth, now_s)
        est = self.estimator.update(truth, now_s)
        nxt = self._next_battery_s
        if nxt is None or self._battery_state is None or now_s + 1e-9 >= nxt:
            self._follow_params()
            self._battery_state = self.battery.update(truth, now_s)
            period = self._battery_period_s
            # on the rate's grid from the first sample, skipping missed slots
            nxt = now_s if nxt is None else nxt
            self._next_battery_s = nxt + period * (int((now_s - nxt) / period + 1e-9) + 1)
        return imu, est, self._battery_state
