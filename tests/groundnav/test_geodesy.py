"""The ground station's local plane is WGS-84, checked against the ellipsoid's own radii of curvature."""

from __future__ import annotations

import math

import numpy as np
import pytest

from groundnav.model.geodesy import geodetic_to_local_ne, geodetic_to_local_ne_many, local_ne_to_geodetic

A_M = 6_378_137.0  # WGS-84 semi-major axis
E2 = 6.694_379_990_14e-3  # WGS-84 first eccentricity squared
LAT0, LON0 = 47.3977, 8.5456


def _radii_m(lat_deg: float) -> tuple[float, float]:
    """Meridian and prime-vertical radii of curvature at a latitude, m."""
    s2 = math.sin(math.radians(lat_deg)) ** 2
    return A_M * (1 - E2) / (1 - E2 * s2) ** 1.5, A_M / math.sqrt(1 - E2 * s2)


def test_small_offsets_follow_the_ellipsoids_radii_of_curvature():
    meridian_m, prime_m = _radii_m(LAT0)
    d_deg = 1e-3  # about 110 m
    north_m, east_m = geodetic_to_local_ne(LAT0 + d_deg, LON0, LAT0, LON0)
    assert north_m == pytest.approx(meridian_m * math.radians(d_deg), abs=2e-3)  # a 6371 km sphere: 1.7 cm off
    assert abs(east_m) < 1e-3
    north_m, east_m = geodetic_to_local_ne(LAT0, LON0 + d_deg, LAT0, LON0)
    assert east_m == pytest.approx(prime_m * math.cos(math.radians(LAT0)) * math.radians(d_deg), abs=2e-3)


def test_many_points_equal_one_at_a_time_and_the_inverse_round_trips():
    lat = LAT0 + np.array([0.0, 1e-3, -2e-3, 5e-4])
    lon = LON0 + np.array([0.0, -1e-3, 3e-3, 2e-4])
    ne = geodetic_to_local_ne_many(lat, lon, LAT0, LON0)
    for (n, e), la, lo in zip(ne, lat, lon):
        assert (n, e) == pytest.approx(geodetic_to_local_ne(la, lo, LAT0, LON0), abs=1e-9)
        assert local_ne_to_geodetic(n, e, LAT0, LON0) == pytest.approx((la, lo), abs=1e-9)
    assert geodetic_to_local_ne_many([], [], LAT0, LON0).shape == (0, 2)
