"""Unit and frame conversions, message by message (vehicle_sim/companion/convert.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_sim.companion.convert import CONVERSIONS, MAX_IMU_DT_S, MAX_STEP_S, Converter, message_time_s
from vehicle_sim.mavlink.wire import mav
from vehicle_sim.samples import BaroSample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample
from vehicle_sim.world.sensors.baro import pressure_pa


def _highres(t_us: int, mag=(0.2, 0.0, 0.4), bits=0x1FF):
    return mav.MAVLink_highres_imu_message(t_us, 0.1, -0.2, -9.8, 0.01, 0.02, -0.03, *mag, 1000.0, 0.0, 0.0,
                                           31.5, bits, 0)


def _convert(conv: Converter, msg):
    method, field, scale = CONVERSIONS[msg.get_type()]
    return method(conv, msg, getattr(msg, field) * scale)


def test_highres_imu_is_a_window_since_the_previous_one_in_si_units_frd():
    conv = Converter(0.11)
    assert [type(s) for s in _convert(conv, _highres(1_000_000))] == [MagSample]  # first one opens the window
    out = _convert(conv, _highres(1_004_000, mag=(0.21, 0.0, 0.4)))
    imu = next(s for s in out if isinstance(s, ImuSample))
    assert imu.t_s == pytest.approx(1.004) and imu.dt_s == pytest.approx(0.004)
    np.testing.assert_allclose(imu.accel_mps2, [0.1, -0.2, -9.8], rtol=1e-6)
    np.testing.assert_allclose(imu.gyro_rad_s, [0.01, 0.02, -0.03], rtol=1e-6)
    assert imu.temperature_c == pytest.approx(31.5)
    mag = next(s for s in out if isinstance(s, MagSample))
    np.testing.assert_allclose(mag.field_body_gauss, [0.21, 0.0, 0.4], rtol=1e-6)


def test_highres_imu_repeating_the_magnetometer_gives_no_new_mag_sample():
    conv = Converter(0.11)
    _convert(conv, _highres(0))
    assert [type(s) for s in _convert(conv, _highres(4000))] == [ImuSample]  # same field: not new
    assert [type(s) for s in _convert(conv, _highres(8000, mag=(0.3, 0, 0), bits=0x3F))] == [ImuSample]  # not updated


def test_a_50_hz_imu_gives_20_ms_windows_and_a_hole_gives_none():
    conv = Converter(0.11)
    _convert(conv, _highres(0))
    imu = [s for s in _convert(conv, _highres(20_000)) if isinstance(s, ImuSample)]
    assert imu[0].dt_s == pytest.approx(0.02)
    after_hole = int((0.02 + MAX_IMU_DT_S + 0.01) * 1e6)
    assert not [s for s in _convert(conv, _highres(after_hole)) if isinstance(s, ImuSample)]


def test_a_0_33_s_hole_is_integrated_in_full_in_short_windows_along_the_line_between_the_samples():
    # a loaded autopilot's stream: skipping the hole (as before) lost 0.33 s of turn
    conv = Converter(0.11)
    yaw_rate = lambda t_us, r: mav.MAVLink_highres_imu_message(  # noqa: E731
        t_us, 0.0, 0.0, -9.8, 0.0, 0.0, r, 0.2, 0.0, 0.4, 1000.0, 0.0, 0.0, 25.0, 0x3F, 0)
    _convert(conv, yaw_rate(1_000_000, 0.0))
    imu = [s for s in _convert(conv, yaw_rate(1_330_000, 1.0)) if isinstance(s, ImuSample)]
    dts = np.array([s.dt_s for s in imu])
    assert np.all(dts <= MAX_STEP_S) and dts.sum() == pytest.approx(0.33)
    assert imu[-1].t_s == pytest.approx(1.33) and np.all(np.diff([s.t_s for s in imu]) > 0)
    assert sum(s.dt_s * s.gyro_rad_s[2] for s in imu) == pytest.approx(0.5 * 0.33)  # the ramp's area


def test_scaled_imu_is_milli_g_milli_rad_and_milli_gauss():
    conv = Converter(0.11)
    msg = mav.MAVLink_scaled_imu_message(1000, 0, 0, -1000, 10, 0, 0, 200, 0, 400, 0)
    _convert(conv, msg)
    out = _convert(conv, mav.MAVLink_scaled_imu_message(1004, 0, 0, -1000, 10, 0, 0, 201, 0, 400, 0))
    imu = next(s for s in out if isinstance(s, ImuSample))
    np.testing.assert_allclose(imu.accel_mps2, [0, 0, -9.80665])
    np.testing.assert_allclose(imu.gyro_rad_s, [0.01, 0, 0])
    np.testing.assert_allclose(next(s for s in out if isinstance(s, MagSample)).field_body_gauss, [0.201, 0, 0.4])


def _gps(t_us, lat=321234567, alt_mm=15_250, vel=500, cog=9000, fix=3):
    return mav.MAVLink_gps_raw_int_message(t_us, fix, lat, 1187654321, alt_mm, 80, 150, vel, cog, 12, 0,
                                           700, 1200, 300, 0, 0)


def test_gps_raw_int_degE7_mm_and_course_speed_to_ned_velocity():
    conv = Converter(0.12)
    (g,) = _convert(conv, _gps(5_000_000))
    assert isinstance(g, GpsSample)
    assert g.lat_deg == pytest.approx(32.1234567) and g.lon_deg == pytest.approx(118.7654321)
    assert g.alt_amsl_m == pytest.approx(15.25)
    np.testing.assert_allclose(g.vel_ned_mps, [0.0, 5.0, 0.0], atol=1e-9)  # 5 m/s due east
    assert g.t_s - g.t_pps_s == pytest.approx(0.12)
    assert (g.eph_m, g.epv_m, g.sacc_mps) == pytest.approx((0.7, 1.2, 0.3))  # h_acc / v_acc / vel_acc, mm
    assert g.fix_type == 3 and g.satellites == 12


def test_gps_raw_int_repeated_fix_is_one_sample_and_no_fix_is_none():
    conv = Converter(0.11)
    assert len(_convert(conv, _gps(1_000_000))) == 1
    assert _convert(conv, _gps(1_020_000)) == []  # the stream repeats the receiver's last fix
    assert _convert(conv, _gps(1_200_000, fix=1)) == []


def test_gps_vertical_velocity_is_the_slope_of_the_fixes_altitudes():
    conv = Converter(0.11)
    out = []
    for k in range(6):  # climbing 2 m/s at 5 Hz
        out += _convert(conv, _gps(k * 200_000, lat=321234567 + k, alt_mm=10_000 + k * 400))
    assert out[-1].vel_ned_mps[2] == pytest.approx(-2.0)


def test_scaled_pressure_hpa_is_isa_pressure_altitude():
    conv = Converter(0.11)
    (b,) = _convert(conv, mav.MAVLink_scaled_pressure_message(2000, pressure_pa(120.0) / 100.0, 0.0, 2150))
    assert isinstance(b, BaroSample)
    assert b.alt_m == pytest.approx(120.0, abs=0.05) and b.temperature_c == pytest.approx(21.5)
    assert b.t_s == pytest.approx(2.0)


def test_optical_flow_rad_and_downward_distance_sensor():
    conv = Converter(0.11)
    msg = mav.MAVLink_optical_flow_rad_message(3_000_000, 0, 20_000, 0.01, -0.02, 0.001, 0.002, 0.003, 2500, 200,
                                               0, 2.5)
    (f,) = _convert(conv, msg)
    assert isinstance(f, FlowSample) and f.integration_time_s == pytest.approx(0.02)
    np.testing.assert_allclose(f.integrated_flow_rad, [0.01, -0.02], rtol=1e-6)
    np.testing.assert_allclose(f.integrated_gyro_rad, [0.001, 0.002, 0.003], rtol=1e-6)
    assert f.quality == 200 and f.distance_m == pytest.approx(2.5)
    down = mav.MAVLink_distance_sensor_message(3000, 10, 800, 235, 0, 0, 25, 255, 0, 0, [0, 0, 0, 0], 100)
    (r,) = _convert(conv, down)
    assert isinstance(r, RangeSample) and r.distance_m == pytest.approx(2.35) and r.valid
    assert (r.min_distance_m, r.max_distance_m) == pytest.approx((0.1, 8.0))
    out_of_range = mav.MAVLink_distance_sensor_message(3010, 10, 800, 801, 0, 0, 25, 255, 0, 0, [0, 0, 0, 0], 0)
    assert not _convert(conv, out_of_range)[0].valid
    forward = mav.MAVLink_distance_sensor_message(3020, 10, 800, 235, 0, 0, 0, 255, 0, 0, [0, 0, 0, 0], 100)
    assert _convert(conv, forward) == []


def test_message_time_prefers_time_usec():
    assert message_time_s(_highres(1_500_000)) == pytest.approx(1.5)
    assert message_time_s(mav.MAVLink_scaled_pressure_message(2500, 1000.0, 0.0, 0)) == pytest.approx(2.5)
    assert message_time_s(mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)) is None
    assert math.isfinite(message_time_s(_gps(1)))
