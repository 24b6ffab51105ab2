"""The PX4 MAVLink endpoint of the SITL: a sans-IO server per link (see ``server.py``)."""

from sitl.mavlink_server.server import Px4MavlinkServer, ServerConfig, ServerStats
from sitl.mavlink_server.streams import LinkMode
from sitl.mavlink_server.telemetry import VehicleTelemetry

__all__ = ["LinkMode", "Px4MavlinkServer", "ServerConfig", "ServerStats", "VehicleTelemetry"]
