"""Sensor models of the SITL: IMU, EKF-like estimator output, battery, geodetic reference.

Each model is a plain object with ``update(truth, now_s)``; :class:`SensorSuite` composes them
for the simulator (``sample(truth, motor, armed, now_s)``). Time is passed in; every model takes a
seeded random generator, so a run is reproducible.
"""

from sitl.sensors.battery import Battery, BatteryConfig, cell_ocv_v
from sitl.sensors.estimator import Estimator, EstimatorConfig
from sitl.sensors.geo import GeoOrigin, ned_to_geodetic
from sitl.sensors.imu import Imu, ImuConfig
from sitl.sensors.suite import SensorConfig, SensorSuite

__all__ = [
    "Battery", "BatteryConfig", "Estimator", "EstimatorConfig", "GeoOrigin", "Imu", "ImuConfig",
    "SensorConfig", "SensorSuite", "cell_ocv_v", "ned_to_geodetic",
]
