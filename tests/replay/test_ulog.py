"""ULog reading: every PX4 topic / field variant lands in the right sample, in SI units."""

from __future__ import annotations

import datetime as dt
import math

import numpy as np
import pytest

from tests.replay.ulog_writer import ULogWriter
from vehicle_sim.replay.logdata import LogReadError, pressure_to_alt_m
from vehicle_sim.replay.ulog import read_ulog
from vehicle_sim.samples import (
    BaroSample,
    FlowSample,
    GpsSample,
    ImuSample,
    MagSample,
    RangeSample,
)

T0_US = 10_000_000
IMU_FIELDS_NEW = [
    ("float[3]", "gyro_rad"), ("uint32_t", "gyro_integral_dt"),
    ("int32_t", "accelerometer_timestamp_relative"), ("float[3]", "accelerometer_m_s2"),
    ("uint32_t", "accelerometer_integral_dt"),
]


def write_imu(w: ULogWriter, n: int = 50, gyro=(0.01, -0.02, 0.03), accel=(0.1, 0.2, -9.8),
              period_us: int = 4000) -> None:
    w.topic("sensor_combined", IMU_FIELDS_NEW)
    for i in range(n):
        w.write("sensor_combined", {
            "timestamp": T0_US + i * period_us, "gyro_rad": gyro, "gyro_integral_dt": period_us,
            "accelerometer_m_s2": accel, "accelerometer_integral_dt": period_us,
        })


def save(tmp_path, w: ULogWriter, name: str = "log.ulg"):
    path = tmp_path / name
    path.write_bytes(w.to_bytes())
    return path


def of(log, kind):
    return [s for s in log.samples if isinstance(s, kind)]


def test_new_sensor_combined_gives_imu_in_si_with_integral_dt_in_us(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w)
    log = read_ulog(save(tmp_path, w))
    imu = of(log, ImuSample)
    assert len(imu) == 50
    assert imu[0].t_s == pytest.approx(10.0)
    assert imu[1].dt_s == pytest.approx(0.004)
    np.testing.assert_allclose(imu[3].gyro_rad_s, [0.01, -0.02, 0.03], rtol=1e-6)
    np.testing.assert_allclose(imu[3].accel_mps2, [0.1, 0.2, -9.8], rtol=1e-6)
    assert not imu[3].gyro_rad_s.flags.writeable
    assert log.sources["imu"] == "sensor_combined.gyro_rad"


def test_old_sensor_combined_reads_gyro_rad_s_dt_in_seconds_and_embedded_mag_baro(tmp_path):
    w = ULogWriter(T0_US)
    w.topic("sensor_combined", [
        ("float[3]", "gyro_rad_s"), ("float", "gyro_integral_dt"),
        ("int32_t", "accelerometer_timestamp_relative"), ("float[3]", "accelerometer_m_s2"),
        ("float", "accelerometer_integral_dt"), ("int32_t", "magnetometer_timestamp_relative"),
        ("float[3]", "magnetometer_ga"), ("int32_t", "baro_timestamp_relative"),
        ("float", "baro_alt_meter"), ("float", "baro_temp_celcius"),
    ])
    for i in range(40):
        t_us = T0_US + i * 4000
        # the mag is new every 5th IMU row (its relative stamp points at the same instant),
        # the baro every 10th; before the first reading the stamp is invalid
        mag_t = T0_US + (i // 5) * 20000
        baro_t = T0_US + (i // 10) * 40000
        w.write("sensor_combined", {
            "timestamp": t_us, "gyro_rad_s": (0.0, 0.0, 0.5), "gyro_integral_dt": 0.004,
            "accelerometer_m_s2": (0.0, 0.0, -9.81), "accelerometer_integral_dt": 0.004,
            "magnetometer_timestamp_relative": mag_t - t_us,
            "magnetometer_ga": (0.2 + 0.01 * (i // 5), 0.0, 0.4),
            "baro_timestamp_relative": 2147483647 if i < 3 else baro_t - t_us,
            "baro_alt_meter": 400.0 + (i // 10), "baro_temp_celcius": 30.0,
        })
    log = read_ulog(save(tmp_path, w))
    imu = of(log, ImuSample)
    assert imu[5].dt_s == pytest.approx(0.004)
    assert imu[5].gyro_rad_s[2] == pytest.approx(0.5)
    mag = of(log, MagSample)
    assert [m.t_s for m in mag] == pytest.approx([10.0 + 0.02 * k for k in range(8)])
    assert mag[3].field_body_gauss[0] == pytest.approx(0.23)
    baro = of(log, BaroSample)
    # the first baro reading (at 10.0 s) is only announced from row 3 on, still at 10.0 s
    assert [b.t_s for b in baro] == pytest.approx([10.0, 10.04, 10.08, 10.12])
    assert baro[2].alt_m == pytest.approx(402.0)
    assert baro[2].temperature_c == pytest.approx(30.0)
    assert pressure_to_alt_m(np.array([baro[2].pressure_pa]))[0] == pytest.approx(402.0, abs=0.01)
    assert log.sources["mag"] == "sensor_combined.magnetometer_ga"
    assert log.sources["baro"] == "sensor_combined.baro_alt_meter"


def test_vehicle_imu_is_used_when_sensor_combined_is_absent(tmp_path):
    w = ULogWriter(T0_US)
    w.topic("vehicle_imu", [
        ("uint64_t", "timestamp_sample"), ("float[3]", "delta_angle"), ("float[3]", "delta_velocity"),
        ("uint16_t", "delta_angle_dt"), ("uint16_t", "delta_velocity_dt"),
    ])
    for i in range(20):
        w.write("vehicle_imu", {
            "timestamp": T0_US + i * 5000 + 300, "timestamp_sample": T0_US + i * 5000,
            "delta_angle": (0.0005, 0.0, 0.0), "delta_velocity": (0.0, 0.0, -0.049),
            "delta_angle_dt": 5000, "delta_velocity_dt": 5000,
        })
    imu = of(read_ulog(save(tmp_path, w)), ImuSample)
    assert imu[2].t_s == pytest.approx(10.01)
    assert imu[2].gyro_rad_s[0] == pytest.approx(0.1)
    assert imu[2].accel_mps2[2] == pytest.approx(-9.8, rel=1e-5)


def test_timestamp_sample_is_honoured_and_zero_means_absent(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w)
    w.topic("vehicle_magnetometer", [("uint64_t", "timestamp_sample"), ("float[3]", "magnetometer_ga")])
    w.write("vehicle_magnetometer", {"timestamp": T0_US + 64000, "timestamp_sample": T0_US + 1000,
                                     "magnetometer_ga": (0.2, 0.01, 0.42)})
    w.write("vehicle_magnetometer", {"timestamp": T0_US + 80000, "timestamp_sample": 0,
                                     "magnetometer_ga": (0.2, 0.01, 0.42)})
    mag = of(read_ulog(save(tmp_path, w)), MagSample)
    assert [m.t_s for m in mag] == pytest.approx([10.001, 10.08])
    np.testing.assert_allclose(mag[0].field_body_gauss, [0.2, 0.01, 0.42], rtol=1e-6)


def test_sensor_mag_is_the_fallback_magnetometer(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w)
    w.topic("sensor_mag", [("uint64_t", "timestamp_sample"), ("float", "x"), ("float", "y"), ("float", "z")])
    w.write("sensor_mag", {"timestamp": T0_US + 500, "timestamp_sample": T0_US + 400,
                           "x": 0.1, "y": -0.2, "z": 0.3})
    log = read_ulog(save(tmp_path, w))
    (mag,) = of(log, MagSample)
    np.testing.assert_allclose(mag.field_body_gauss, [0.1, -0.2, 0.3], rtol=1e-6)
    assert log.sources["mag"] == "sensor_mag"


def test_vehicle_air_data_gives_baro_altitude_pressure_and_temperature(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w)
    w.topic("vehicle_air_data", [("uint64_t", "timestamp_sample"), ("float", "baro_alt_meter"),
                                 ("float", "baro_temp_celcius"), ("float", "baro_pressure_pa")])
    w.write("vehicle_air_data", {"timestamp": T0_US + 9000, "timestamp_sample": T0_US + 8000,
                                 "baro_alt_meter": 488.0, "baro_temp_celcius": 21.5,
                                 "baro_pressure_pa": 95598.0})
    (baro,) = of(read_ulog(save(tmp_path, w)), BaroSample)
    assert (baro.t_s, baro.alt_m, baro.pressure_pa, baro.temperature_c) == pytest.approx(
        (10.008, 488.0, 95598.0, 21.5))


@pytest.mark.parametrize("pressure, expected_pa", [(95598.0, 95598.0), (955.98, 95598.0)])
def test_sensor_baro_pressure_in_pa_or_old_hpa_becomes_pa_and_isa_altitude(tmp_path, pressure, expected_pa):
    w = ULogWriter(T0_US)
    write_imu(w)
    w.topic("sensor_baro", [("uint64_t", "timestamp_sample"), ("float", "pressure"), ("float", "temperature")])
    w.write("sensor_baro", {"timestamp": T0_US + 100, "timestamp_sample": T0_US + 50,
                            "pressure": pressure, "temperature": 15.0})
    log = read_ulog(save(tmp_path, w))
    (baro,) = of(log, BaroSample)
    assert baro.pressure_pa == pytest.approx(expected_pa, rel=1e-6)
    # ISA: 95598 Pa is about 488 m above 1013.25 hPa
    assert baro.alt_m == pytest.approx(488.0, abs=1.0)
    assert log.sources["baro"] == "sensor_baro"


GPS_COMMON = [("float", "eph"), ("float", "epv"), ("float", "s_variance_m_s"), ("float", "vel_n_m_s"),
              ("float", "vel_e_m_s"), ("float", "vel_d_m_s"), ("uint8_t", "fix_type"),
              ("uint8_t", "satellites_used")]
GPS_VALUES = {"eph": 0.9, "epv": 1.4, "s_variance_m_s": 0.3, "vel_n_m_s": 1.0, "vel_e_m_s": -2.0,
              "vel_d_m_s": 0.5, "fix_type": 3, "satellites_used": 14}


def test_old_gps_in_integer_1e7_degrees_and_mm_altitude(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w)
    w.param("EKF2_GPS_DELAY", 150.0)
    w.topic("vehicle_gps_position", [("int32_t", "lat"), ("int32_t", "lon"), ("int32_t", "alt"), *GPS_COMMON])
    w.write("vehicle_gps_position", {"timestamp": T0_US + 100000, "lat": 473977422, "lon": -85455939,
                                     "alt": 487993, **GPS_VALUES})
    log = read_ulog(save(tmp_path, w))
    (gps,) = of(log, GpsSample)
    assert (gps.lat_deg, gps.lon_deg, gps.alt_amsl_m) == pytest.approx((47.3977422, -8.5455939, 487.993))
    assert gps.t_s == pytest.approx(10.1)
    assert gps.t_s - gps.t_pps_s == pytest.approx(0.150)
    np.testing.assert_allclose(gps.vel_ned_mps, [1.0, -2.0, 0.5], rtol=1e-6)
    assert (gps.fix_type, gps.satellites) == (3, 14)
    assert (gps.eph_m, gps.epv_m, gps.sacc_mps) == pytest.approx((0.9, 1.4, 0.3))
    assert log.gps_delay_source == "EKF2_GPS_DELAY"
    assert log.first_fix == gps


def test_new_sensor_gps_in_float_degrees_is_valid_the_delay_before_its_timestamp(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w)
    w.topic("sensor_gps", [("uint64_t", "timestamp_sample"), ("uint64_t", "time_utc_usec"), ("double", "latitude_deg"),
                           ("double", "longitude_deg"), ("double", "altitude_msl_m"), *GPS_COMMON])
    w.write("sensor_gps", {"timestamp": T0_US + 100000, "timestamp_sample": T0_US + 80000,
                           "time_utc_usec": 1710773351206000,
                           "latitude_deg": -33.123456789, "longitude_deg": 151.987654321,
                           "altitude_msl_m": 12.5, **GPS_VALUES})
    log = read_ulog(save(tmp_path, w), gps_delay_ms=50.0)
    (gps,) = of(log, GpsSample)
    assert (gps.lat_deg, gps.lon_deg, gps.alt_amsl_m) == pytest.approx((-33.123456789, 151.987654321, 12.5))
    assert gps.t_s == pytest.approx(10.1)
    assert gps.t_pps_s == pytest.approx(10.1 - 0.05)  # EKF2 ignores timestamp_sample for GPS
    assert (log.sources["gps"], log.gps_delay_source) == ("sensor_gps", "override")
    assert log.utc_date == dt.date(2024, 3, 18)


def test_gps_delay_defaults_to_110_ms_without_the_parameter(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w)
    log = read_ulog(save(tmp_path, w))
    assert (log.gps_delay_s, log.gps_delay_source) == (pytest.approx(0.110), "default")
    assert log.first_fix is None


def test_gps_without_a_fix_is_kept_but_is_not_the_first_fix(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w)
    w.topic("vehicle_gps_position", [("double", "latitude_deg"), ("double", "longitude_deg"),
                                     ("double", "altitude_msl_m"), *GPS_COMMON])
    w.write("vehicle_gps_position", {"timestamp": T0_US + 1000, "latitude_deg": float("nan"),
                                     "longitude_deg": float("nan"), "altitude_msl_m": float("nan"),
                                     **{**GPS_VALUES, "fix_type": 0}})
    w.write("vehicle_gps_position", {"timestamp": T0_US + 2000, "latitude_deg": 47.0,
                                     "longitude_deg": 8.0, "altitude_msl_m": 400.0, **GPS_VALUES})
    log = read_ulog(save(tmp_path, w))
    gps = of(log, GpsSample)
    assert [g.fix_type for g in gps] == [0, 3]
    assert all(math.isfinite(g.lat_deg) for g in gps)
    assert log.first_fix is gps[1]


def _flow_log(tmp_path, topic: str, sign: float, with_gyro: bool, gyro_sign: float = 1.0):
    """Hover with a 1 Hz roll/pitch wobble: the flow integrals track the rotation."""
    w = ULogWriter(T0_US)
    w.topic("sensor_combined", IMU_FIELDS_NEW)
    period_us, n = 4000, 1000
    rate = lambda t: 0.3 * np.array([np.sin(2 * np.pi * t), np.cos(2 * np.pi * t), 0.0])  # noqa: E731
    for i in range(n):
        t = i * period_us / 1e6
        w.write("sensor_combined", {"timestamp": T0_US + i * period_us, "gyro_rad": rate(t),
                                    "gyro_integral_dt": period_us, "accelerometer_m_s2": (0, 0, -9.81),
                                    "accelerometer_integral_dt": period_us})
    if topic == "optical_flow":
        w.topic(topic, [("float", "pixel_flow_x_integral"), ("float", "pixel_flow_y_integral"),
                        ("float", "gyro_x_rate_integral"), ("float", "gyro_y_rate_integral"),
                        ("float", "gyro_z_rate_integral"), ("float", "ground_distance_m"),
                        ("uint32_t", "integration_timespan"), ("uint8_t", "quality")])
    else:
        w.topic(topic, [("uint64_t", "timestamp_sample"), ("float[2]", "pixel_flow"),
                        ("float[3]", "delta_angle"), ("float", "distance_m"),
                        ("uint32_t", "integration_timespan_us"), ("uint8_t", "quality")])
    for k in range(1, 100):
        t_end = k * 0.04
        d = rate(t_end - 0.02) * 0.04
        gyro = gyro_sign * d if with_gyro else np.full(3, np.nan)
        if topic == "optical_flow":
            w.write(topic, {"timestamp": T0_US + int(t_end * 1e6), "pixel_flow_x_integral": sign * d[0],
                            "pixel_flow_y_integral": sign * d[1], "gyro_x_rate_integral": gyro[0],
                            "gyro_y_rate_integral": gyro[1], "gyro_z_rate_integral": gyro[2],
                            "ground_distance_m": 1.5, "integration_timespan": 40000, "quality": 200})
        else:
            w.write(topic, {"timestamp": T0_US + int(t_end * 1e6) + 500,
                            "timestamp_sample": T0_US + int(t_end * 1e6), "pixel_flow": sign * d[:2],
                            "delta_angle": gyro, "distance_m": 1.5, "integration_timespan_us": 40000,
                            "quality": 200})
    return read_ulog(save(tmp_path, w))


@pytest.mark.parametrize("topic", ["vehicle_optical_flow", "sensor_optical_flow", "optical_flow"])
def test_flow_topics_give_mavlink_convention_flow_samples(tmp_path, topic):
    log = _flow_log(tmp_path, topic, sign=1.0, with_gyro=True)
    flow = of(log, FlowSample)
    assert len(flow) == 99
    f = flow[10]
    assert f.t_s == pytest.approx(10.44)
    assert f.integration_time_s == pytest.approx(0.04)
    assert (f.quality, f.distance_m) == (200, pytest.approx(1.5))
    np.testing.assert_allclose(f.integrated_flow_rad, f.integrated_gyro_rad[:2], atol=1e-7)
    assert log.sources["flow"] == topic
    assert not any("negated" in w for w in log.warnings)


def test_flow_with_the_opposite_sign_convention_is_negated_against_the_imu(tmp_path):
    log = _flow_log(tmp_path, "vehicle_optical_flow", sign=-1.0, with_gyro=False)
    flow = of(log, FlowSample)
    assert flow[10].integrated_gyro_rad is None
    # after the fix, flow follows the IMU's rotation as MAVLink's convention says
    imu = of(log, ImuSample)
    t_imu = np.array([s.t_s for s in imu])
    gx = np.array([s.gyro_rad_s[0] for s in imu])
    expected = np.interp([s.t_s - 0.02 for s in flow], t_imu, gx) * 0.04
    got = np.array([s.integrated_flow_rad[0] for s in flow])
    assert np.corrcoef(expected, got)[0, 1] > 0.99
    assert any("negated" in w for w in log.warnings)


def test_flow_gyro_with_the_opposite_sign_is_negated_on_its_own(tmp_path):
    log = _flow_log(tmp_path, "sensor_optical_flow", sign=1.0, with_gyro=True, gyro_sign=-1.0)
    f = of(log, FlowSample)[10]
    np.testing.assert_allclose(f.integrated_gyro_rad[:2], f.integrated_flow_rad, atol=1e-7)
    assert [w for w in log.warnings if "negated" in w] == [
        "sensor_optical_flow: flow-gyro sign is opposite to the IMU's; negated"]


def test_downward_distance_sensor_gives_range_samples_with_validity(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w)
    fields = [("float", "min_distance"), ("float", "max_distance"), ("float", "current_distance"),
              ("int8_t", "signal_quality"), ("uint8_t", "orientation")]
    w.topic("distance_sensor", fields, multi_id=0)
    w.topic("distance_sensor", fields, multi_id=1)
    w.write("distance_sensor", {"timestamp": T0_US, "min_distance": 0.2, "max_distance": 8.0,
                                "current_distance": 3.0, "signal_quality": 100, "orientation": 0},
            multi_id=0)
    for i, (d, q) in enumerate([(1.2, 100), (9.0, 100), (1.3, 0), (1.4, -1)]):
        w.write("distance_sensor", {"timestamp": T0_US + 1000 * (i + 1), "min_distance": 0.1,
                                    "max_distance": 8.0, "current_distance": d, "signal_quality": q,
                                    "orientation": 25}, multi_id=1)
    rng = of(read_ulog(save(tmp_path, w)), RangeSample)
    assert [r.distance_m for r in rng] == pytest.approx([1.2, 9.0, 1.3, 1.4])
    assert [r.valid for r in rng] == [True, False, False, True]
    assert (rng[0].min_distance_m, rng[0].max_distance_m) == pytest.approx((0.1, 8.0))


def test_onboard_estimate_from_attitude_and_valid_local_position(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w)
    w.topic("vehicle_attitude", [("uint64_t", "timestamp_sample"), ("float[4]", "q")])
    w.topic("vehicle_local_position", [
        ("uint64_t", "timestamp_sample"), ("float", "x"), ("float", "y"), ("float", "z"),
        ("float", "vx"), ("float", "vy"), ("float", "vz"), ("bool", "xy_valid"), ("bool", "z_valid"),
        ("bool", "v_xy_valid"), ("bool", "v_z_valid")])
    half = math.radians(30.0) / 2
    for i in range(10):
        t_us = T0_US + i * 20000
        w.write("vehicle_attitude", {"timestamp": t_us + 100, "timestamp_sample": t_us,
                                     "q": (math.cos(half), 0.0, 0.0, math.sin(half))})
        w.write("vehicle_local_position", {
            "timestamp": t_us + 100, "timestamp_sample": t_us, "x": 1.0 * i, "y": 2.0, "z": -3.0,
            "vx": 50.0, "vy": 0.0, "vz": 0.0, "xy_valid": i >= 2, "z_valid": True,
            "v_xy_valid": True, "v_z_valid": True})
    onboard = read_ulog(save(tmp_path, w)).onboard
    assert onboard.t_s[1] == pytest.approx(10.02)
    np.testing.assert_allclose(onboard.q_wxyz[3], [math.cos(half), 0, 0, math.sin(half)], rtol=1e-6)
    assert np.isnan(onboard.pos_ned_m[1, 0]) and onboard.pos_ned_m[1, 2] == pytest.approx(-3.0)
    np.testing.assert_allclose(onboard.pos_ned_m[5], [5.0, 2.0, -3.0], rtol=1e-6)
    assert onboard.vel_ned_mps[5, 0] == pytest.approx(50.0)
    assert onboard.source == "vehicle_attitude+vehicle_local_position"


def test_log_without_imu_names_what_it_looked_for(tmp_path):
    w = ULogWriter(T0_US)
    w.topic("vehicle_air_data", [("float", "baro_alt_meter")])
    w.write("vehicle_air_data", {"timestamp": T0_US, "baro_alt_meter": 10.0})
    with pytest.raises(LogReadError, match="no IMU data.*sensor_combined.*vehicle_air_data"):
        read_ulog(save(tmp_path, w))


def test_log_cut_inside_its_definitions_is_a_clear_truncation_error(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w)
    blob = w.to_bytes()
    path = tmp_path / "cut.ulg"
    path.write_bytes(blob[:40])
    with pytest.raises(LogReadError, match="truncated ULog: the file ends at byte 40, before any logged data"):
        read_ulog(path)


def test_log_cut_inside_its_data_replays_what_precedes_the_cut_with_a_warning(tmp_path):
    w = ULogWriter(T0_US)
    write_imu(w, n=50)
    path = tmp_path / "cut.ulg"
    path.write_bytes(w.to_bytes()[:-10])
    log = read_ulog(path)
    assert log.count(ImuSample) == 49
    assert any("truncated ULog" in x for x in log.warnings)


def test_header_only_log_says_it_holds_no_imu_data(tmp_path):
    path = tmp_path / "hdr.ulg"
    path.write_bytes(ULogWriter(T0_US).to_bytes())
    with pytest.raises(LogReadError, match="no IMU data.*topics read: none"):
        read_ulog(path)


def test_non_finite_and_backward_imu_rows_are_dropped_and_reported(tmp_path):
    w = ULogWriter(T0_US)
    w.topic("sensor_combined", IMU_FIELDS_NEW)
    for i, t in enumerate([0, 4000, 8000, 6000, 12000, 16000]):
        gyro = (float("nan"), 0, 0) if i == 4 else (0, 0, 0)
        w.write("sensor_combined", {"timestamp": T0_US + t, "gyro_rad": gyro, "gyro_integral_dt": 4000,
                                    "accelerometer_m_s2": (0, 0, -9.8), "accelerometer_integral_dt": 4000})
    log = read_ulog(save(tmp_path, w))
    assert [s.t_s for s in log.samples] == pytest.approx([10.0, 10.004, 10.008, 10.016])
    assert "imu: dropped 1 rows with a duplicated or backwards timestamp" in log.warnings
    assert "imu: dropped 1 rows with a missing or invalid value" in log.warnings
