"""The SITL's geodetic reference: the world NED origin (on the ground) at PX4 SIH's start location.

``SIH_LOC_LAT0 = 47.397742°``, ``SIH_LOC_LON0 = 8.545594°``, ``SIH_LOC_H0 = 489.4 m`` (Zurich,
PX4's default SITL home). Small offsets are mapped with the same local tangent-plane (azimuthal
equidistant) projection PX4 uses in ``lib/geo`` (``map_projection_reproject``) on a spherical
Earth of radius 6 371 000 m (``CONSTANTS_RADIUS_OF_EARTH``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from uamctl.config.schema import param

EARTH_RADIUS_M = 6371000.0


@dataclass(frozen=True, slots=True, kw_only=True)
class GeoOrigin:
    lat_deg: float = param(47.397742, unit="deg", lo=-90.0, hi=90.0, doc="latitude of the world NED origin (SIH_LOC_LAT0)")
    lon_deg: float = param(8.545594, unit="deg", lo=-180.0, hi=180.0, doc="longitude of the world NED origin (SIH_LOC_LON0)")
    alt_m: float = param(489.4, unit="m", lo=-500.0, hi=9000.0, doc="AMSL altitude of the ground at the origin (SIH_LOC_H0)")


def ned_to_geodetic(origin: GeoOrigin, north_m: float, east_m: float, down_m: float) -> tuple[float, float, float]:
    """PX4 ``map_projection_reproject`` (azimuthal equidistant) plus altitude = alt0 - down."""
    lat0, lon0 = math.radians(origin.lat_deg), math.radians(origin.lon_deg)
    x, y = north_m / EARTH_RADIUS_M, east_m / EARTH_RADIUS_M
    c = math.hypot(x, y)
    if c == 0.0:
        return origin.lat_deg, origin.lon_deg, origin.alt_m - down_m
    sin_c, cos_c = math.sin(c), math.cos(c)
    lat = math.asin(cos_c * math.sin(lat0) + x * sin_c * math.cos(lat0) / c)
    lon = lon0 + math.atan2(y * sin_c, c * math.cos(lat0) * cos_c - x * math.sin(lat0) * sin_c)
    return math.degrees(lat), math.degrees(lon), origin.alt_m - down_m
