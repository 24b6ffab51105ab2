"""Transports of the SITL's MAVLink servers: UDP (PX4 SITL ports) and a throttled serial pty."""

from sitl.links.base import Link, LinkStats
from sitl.links.faults import LinkFaultConfig, LinkFaults
from sitl.links.serial_pty import PtySerialLink
from sitl.links.udp import PX4_SITL_API, PX4_SITL_GCS, UdpLink

__all__ = ["PX4_SITL_API", "PX4_SITL_GCS", "Link", "LinkFaultConfig", "LinkFaults", "LinkStats", "PtySerialLink", "UdpLink"]
