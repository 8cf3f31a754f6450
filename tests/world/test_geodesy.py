"""Geodesy: NED <-> geodetic round trips and the geomagnetic field at the paper's site."""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from vehicle_sim.geodesy import Home, geodetic_to_ned, home_magnetic_field, magnetic_field, ned_to_geodetic


def test_ned_geodetic_round_trip_is_sub_millimetre():
    home = Home()
    for p in ([0.0, 0.0, 0.0], [30.0, -15.0, -5.0], [1200.0, 800.0, -120.0]):
        lat, lon, alt = ned_to_geodetic(np.array(p), home)
        assert geodetic_to_ned(lat, lon, alt, home) == pytest.approx(p, abs=1e-3)


def test_one_degree_of_latitude_is_about_111_km_north():
    home = Home()
    n, e, d = geodetic_to_ned(home.lat_deg + 0.01, home.lon_deg, home.alt_amsl_m, home)
    assert n == pytest.approx(1109.0, rel=0.005) and abs(e) < 1e-6


def test_geodetic_to_ned_accepts_arrays():
    home = Home()
    out = geodetic_to_ned(np.array([32.06, 32.061]), np.array([118.79, 118.79]), np.array([20.0, 20.0]), home)
    assert out.shape == (2, 3)


def test_nanjing_2013_field_matches_igrf():
    f = home_magnetic_field(Home())
    assert f.field_ned_gauss == pytest.approx([0.329, -0.031, 0.372], abs=0.001)
    assert f.intensity_gauss == pytest.approx(0.497, abs=0.001)
    assert f.declination_deg == pytest.approx(-5.36, abs=0.02)
    assert f.inclination_deg == pytest.approx(48.4, abs=0.05)


def test_field_changes_with_place_and_date():
    south = magnetic_field(-33.9, 151.2, 0.0, dt.date(2020, 1, 1))
    assert south.inclination_deg < -50.0
    assert magnetic_field(32.06, 118.79, 20.0, dt.date(2024, 1, 1)).declination_deg != pytest.approx(-5.36, abs=1e-3)


def test_home_rejects_impossible_coordinates():
    with pytest.raises(ValueError, match="lat_deg"):
        Home(lat_deg=95.0)


def test_ned_to_geodetic_of_several_points_equals_one_at_a_time():
    home = Home()
    pts = np.array([[10.0, -3.0, -5.0], [250.0, 40.0, 2.0]])
    lat, lon, alt = ned_to_geodetic(pts, home)
    for i, p in enumerate(pts):
        assert (lat[i], lon[i], alt[i]) == ned_to_geodetic(p, home)
