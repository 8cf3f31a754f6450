"""WGS-84 north/east metres about a reference point, through pymap3d (its one importer in groundnav).

The planner's distances and flight-time estimate and the map's local plot use the
local tangent plane at a reference (planned home, or the vehicle), the same NED
frame the vehicle's own geodesy uses, instead of a flat Earth of one mean radius
(which reads 0.015 % long north at 47° latitude: 15 cm per kilometre).
"""

from __future__ import annotations

import numpy as np
import pymap3d


def geodetic_to_local_ne(lat_deg: float, lon_deg: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    """North/east metres of a point from a reference, on the WGS-84 tangent plane at the reference.

    Args:
        lat_deg, lon_deg: the point, deg.
        lat0_deg, lon0_deg: the reference, deg.
    """
    north_m, east_m, _ = pymap3d.geodetic2ned(lat_deg, lon_deg, 0.0, lat0_deg, lon0_deg, 0.0)
    return float(north_m), float(east_m)


def geodetic_to_local_ne_many(lat_deg: np.ndarray, lon_deg: np.ndarray, lat0_deg: float, lon0_deg: float) -> np.ndarray:
    """`geodetic_to_local_ne` of many points at once, (N, 2) m (north, east)."""
    lat = np.asarray(lat_deg, float)
    if not lat.size:
        return np.zeros((0, 2))
    north_m, east_m, _ = pymap3d.geodetic2ned(lat, np.asarray(lon_deg, float), 0.0, lat0_deg, lon0_deg, 0.0)
    return np.column_stack([np.atleast_1d(north_m), np.atleast_1d(east_m)])


def local_ne_to_geodetic(north_m: float, east_m: float, lat0_deg: float, lon0_deg: float) -> tuple[float, float]:
    """Latitude/longitude, deg, of the point north/east metres from a reference (on its tangent plane)."""
    lat_deg, lon_deg, _ = pymap3d.ned2geodetic(north_m, east_m, 0.0, lat0_deg, lon0_deg, 0.0)
    return float(lat_deg), float(lon_deg)
