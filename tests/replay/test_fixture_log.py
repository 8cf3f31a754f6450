"""The public PX4 SITL fixture log reads into physically sensible samples."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from vehicle_sim.replay.formats import read_log
from vehicle_sim.samples import BaroSample, GpsSample, ImuSample, MagSample

FIXTURE = Path(__file__).resolve().parents[1] / "data" / "px4_sitl_takeoff_land.ulg"
#: PX4 SITL's default home (Zurich), where the fixture was flown.
HOME_LAT_DEG, HOME_LON_DEG, HOME_ALT_M = 47.397742, 8.545594, 488.0


@pytest.fixture(scope="module")
def log():
    return read_log(FIXTURE)


def of(log, kind):
    return [s for s in log.samples if isinstance(s, kind)]


def test_fixture_reads_every_sensor_it_carries(log):
    assert dict(log.sources) == {
        "imu": "sensor_combined.gyro_rad", "mag": "vehicle_magnetometer",
        "baro": "vehicle_air_data", "gps": "vehicle_gps_position",
    }
    assert log.warnings == ()
    assert (log.gps_delay_s, log.gps_delay_source) == (pytest.approx(0.110), "EKF2_GPS_DELAY")


def test_sample_times_are_monotonic_and_the_imu_runs_at_250_hz(log):
    t = np.array([s.t_s for s in log.samples])
    assert np.all(np.diff(t) >= 0.0)
    imu_t = np.array([s.t_s for s in of(log, ImuSample)])
    assert np.all(np.diff(imu_t) > 0.0)
    assert np.median(np.diff(imu_t)) == pytest.approx(0.004, abs=1e-6)
    assert imu_t[-1] - imu_t[0] == pytest.approx(31.1, abs=0.2)


def test_accelerometer_reads_gravity_and_gyro_reads_zero_at_rest(log):
    imu = of(log, ImuSample)
    rest = [s for s in imu if s.t_s < imu[0].t_s + 5.0]
    accel = np.array([s.accel_mps2 for s in rest])
    gyro = np.array([s.gyro_rad_s for s in rest])
    assert np.linalg.norm(accel.mean(axis=0)) == pytest.approx(9.80665, abs=0.05)
    assert accel.mean(axis=0)[2] < -9.7  # FRD: z points down, specific force up
    assert np.linalg.norm(gyro.mean(axis=0)) < 0.01


def test_magnetometer_sees_the_earth_field_in_gauss(log):
    field = np.array([s.field_body_gauss for s in of(log, MagSample)])
    strength = np.linalg.norm(field, axis=1)
    assert 0.40 < np.median(strength) < 0.55  # Zurich: about 0.48 G
    assert np.median(field[:, 2]) > 0.3  # northern hemisphere: the field dips down


def test_gps_fixes_are_near_the_logs_home_and_baro_agrees_with_gps_altitude(log):
    fixes = [g for g in of(log, GpsSample) if g.fix_type >= 3]
    assert len(fixes) > 300
    lat = np.array([g.lat_deg for g in fixes])
    lon = np.array([g.lon_deg for g in fixes])
    north_m = (lat - HOME_LAT_DEG) * 111_195.0
    east_m = (lon - HOME_LON_DEG) * 111_195.0 * np.cos(np.radians(HOME_LAT_DEG))
    assert np.max(np.hypot(north_m, east_m)) < 5.0
    assert np.median([g.alt_amsl_m for g in fixes]) == pytest.approx(HOME_ALT_M, abs=3.0)
    assert all(g.t_s - g.t_pps_s == pytest.approx(0.110) for g in fixes)
    baro_alt = np.median([b.alt_m for b in of(log, BaroSample)])
    assert baro_alt == pytest.approx(HOME_ALT_M, abs=10.0)
    assert log.first_fix is fixes[0]


def test_onboard_estimate_is_ekf2_attitude_and_local_position(log):
    ob = log.onboard
    assert ob.source == "vehicle_attitude+vehicle_local_position"
    assert np.all(np.diff(ob.t_s) > 0)
    np.testing.assert_allclose(np.linalg.norm(ob.q_wxyz, axis=1), 1.0, atol=1e-5)
    # the flight climbs to about 2 m and lands again
    assert np.nanmin(ob.pos_ned_m[:, 2]) == pytest.approx(-2.16, abs=0.1)
