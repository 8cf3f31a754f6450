"""Geodesy: NED <-> geodetic conversion and the earth's magnetic field at a place.

This is math, not truth: the world uses it to turn true positions into GPS
fixes, and the estimator uses it to turn GPS fixes back into NED about its own
origin. Conversions go through pymap3d (WGS-84) and the field through ppigrf
(IGRF), the only importers of those two libraries in the project.

Units: degrees for latitude/longitude, metres for heights (WGS-84 ellipsoidal
height, used as AMSL here: the geoid offset is constant over a flight and cancels
between the world and the estimator), gauss for the field (1 G = 1e5 nT).
"""

from __future__ import annotations

import datetime as dt
import functools
import math
from dataclasses import dataclass

import numpy as np

#: The paper's flight site, Nanjing (Liu et al. 2013).
NANJING_LAT_DEG = 32.06
NANJING_LON_DEG = 118.79
NANJING_ALT_AMSL_M = 20.0
#: Default epoch for the geomagnetic field: mid-2013, when the paper flew.
DEFAULT_FIELD_DATE = dt.date(2013, 6, 1)


@dataclass(frozen=True, slots=True)
class Home:
    """A geodetic origin of a local NED frame.

    Attributes:
        lat_deg, lon_deg: WGS-84 latitude / longitude, degrees.
        alt_amsl_m: altitude, m.
        field_date: date at which the geomagnetic field is evaluated.
    """

    lat_deg: float = NANJING_LAT_DEG
    lon_deg: float = NANJING_LON_DEG
    alt_amsl_m: float = NANJING_ALT_AMSL_M
    field_date: dt.date = DEFAULT_FIELD_DATE

    def __post_init__(self) -> None:
        if not -90.0 <= self.lat_deg <= 90.0:
            raise ValueError(f"Home.lat_deg must be in [-90, 90], got {self.lat_deg}")
        if not -180.0 <= self.lon_deg <= 360.0:
            raise ValueError(f"Home.lon_deg must be in [-180, 360], got {self.lon_deg}")
        if not -500.0 <= self.alt_amsl_m <= 10000.0:
            raise ValueError(f"Home.alt_amsl_m must be in [-500, 10000], got {self.alt_amsl_m}")


@dataclass(frozen=True, slots=True)
class MagneticField:
    """The geomagnetic field at one place and date.

    Attributes:
        declination_deg: angle from true north to magnetic north, positive east, degrees.
        inclination_deg: dip angle below the horizontal, positive down, degrees.
        intensity_gauss: total field strength, gauss.
        field_ned_gauss: the field vector in NED, gauss, shape (3,).
    """

    declination_deg: float
    inclination_deg: float
    intensity_gauss: float
    field_ned_gauss: np.ndarray


@functools.cache
def _wgs84():
    """The WGS-84 ellipsoid, built once (pymap3d rebuilds it on every call otherwise)."""
    import pymap3d

    return pymap3d.Ellipsoid.from_name("wgs84")


def geodetic_to_ned(
    lat_deg: float | np.ndarray,
    lon_deg: float | np.ndarray,
    alt_m: float | np.ndarray,
    home: Home,
) -> np.ndarray:
    """Geodetic position(s) to NED about ``home``.

    Args:
        lat_deg, lon_deg: WGS-84 latitude / longitude, degrees (scalars or arrays).
        alt_m: altitude, m (same datum as ``home.alt_amsl_m``).
        home: origin of the NED frame.

    Returns:
        NED position, m: shape (3,) for scalars, (..., 3) for arrays.
    """
    import pymap3d

    n, e, d = pymap3d.geodetic2ned(lat_deg, lon_deg, alt_m, home.lat_deg, home.lon_deg, home.alt_amsl_m, ell=_wgs84())
    return np.stack([np.asarray(n, float), np.asarray(e, float), np.asarray(d, float)], axis=-1)


def ned_to_geodetic(pos_ned_m: np.ndarray, home: Home) -> tuple:
    """NED position(s) about ``home`` to geodetic.

    Args:
        pos_ned_m: NED position, m, shape (3,) or (n, 3).
        home: origin of the NED frame.

    Returns:
        (lat_deg, lon_deg, alt_m): WGS-84 latitude/longitude in degrees, altitude in
        m; floats for one position, arrays of shape (n,) for several.
    """
    import pymap3d

    p = np.asarray(pos_ned_m, dtype=float)
    if p.ndim == 1:
        lat, lon, alt = pymap3d.ned2geodetic(
            float(p[0]), float(p[1]), float(p[2]), home.lat_deg, home.lon_deg, home.alt_amsl_m, ell=_wgs84()
        )
        return float(lat), float(lon), float(alt)
    lat, lon, alt = pymap3d.ned2geodetic(
        p[:, 0], p[:, 1], p[:, 2], home.lat_deg, home.lon_deg, home.alt_amsl_m, ell=_wgs84()
    )
    return np.asarray(lat, float), np.asarray(lon, float), np.asarray(alt, float)


@functools.lru_cache(maxsize=64)
def magnetic_field(lat_deg: float, lon_deg: float, alt_m: float, date: dt.date = DEFAULT_FIELD_DATE) -> MagneticField:
    """The IGRF main field at a place and date (cached: a pure function costing ~12 ms).

    Args:
        lat_deg, lon_deg: geodetic latitude / longitude, degrees.
        alt_m: height, m.
        date: evaluation date.

    Returns:
        Declination, inclination, intensity and the NED vector in gauss.
    """
    import ppigrf

    when = dt.datetime(date.year, date.month, date.day)
    b_e, b_n, b_u = ppigrf.igrf(lon_deg, lat_deg, alt_m / 1000.0, when)
    n_g = float(np.ravel(b_n)[0]) * 1e-5
    e_g = float(np.ravel(b_e)[0]) * 1e-5
    d_g = -float(np.ravel(b_u)[0]) * 1e-5
    horizontal = math.hypot(n_g, e_g)
    field = np.array([n_g, e_g, d_g])
    field.setflags(write=False)
    return MagneticField(
        declination_deg=math.degrees(math.atan2(e_g, n_g)),
        inclination_deg=math.degrees(math.atan2(d_g, horizontal)),
        intensity_gauss=math.sqrt(horizontal**2 + d_g**2),
        field_ned_gauss=field,
    )


def home_magnetic_field(home: Home) -> MagneticField:
    """The geomagnetic field at ``home`` on ``home.field_date``."""
    return magnetic_field(home.lat_deg, home.lon_deg, home.alt_amsl_m, home.field_date)
