"""Logs as they come off real vehicles: the replay says what is wrong and estimates what it can.

Each case is a small crafted log (a vehicle at rest for 6 s: without GPS the filter waits 5 s for an origin) with one defect: an
empty topic, a barometer that never produced a reading (the PX4 bench log whose
every ``baro_timestamp_relative`` is INT32_MAX), no GPS, a truncated file,
timestamps that repeat or go back, an all-zero magnetometer, a second IMU. The
replay must exit 0 with one clear line about the defect (or 1 with the reason
when nothing at all can be estimated), never with a traceback.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from tests.replay.dataflash_writer import DataFlashWriter
from tests.replay.synthetic import ALT_M, FIELD_NED_GAUSS, G_MPS2, LAT_DEG, LON_DEG, attitude
from tests.replay.test_replay import run_cli
from tests.replay.ulog_writer import ULogWriter

INT32_MAX = 2147483647
T0_US = 20_000_000
PERIOD_US = 4000


def _still(n: int, seed: int = 0):
    """Specific force, rates and field of a vehicle at rest at the synthetic attitude."""
    rng = np.random.default_rng(seed)
    _, r = attitude()
    accel = r.T @ np.array([0.0, 0.0, -G_MPS2]) + rng.normal(0, 0.03, (n, 3))
    gyro = rng.normal(0, 0.003, (n, 3))
    mag = r.T @ FIELD_NED_GAUSS + rng.normal(0, 0.002, (n, 3))
    return accel, gyro, mag


def bench_ulog(duration_s: float = 6.0, baro: str = "ok", gps: str = "ok", backwards: bool = False) -> bytes:
    """An old-style PX4 log: sensor_combined carries the IMU, the magnetometer and the barometer.

    Args:
        baro: "ok", "never" (every baro_timestamp_relative INT32_MAX) or "nan" (NaN altitudes).
        gps: "ok", "none" (no GPS topic) or "empty" (the topic declared, no message logged).
        backwards: the IMU clock repeats one stamp and steps back once.
    """
    n = int(duration_s * 1e6 / PERIOD_US)
    accel, gyro, mag = _still(n)
    w = ULogWriter(T0_US - 1_000_000)
    w.param("EKF2_GPS_DELAY", 110.0)
    w.topic("sensor_combined", [
        ("float[3]", "gyro_rad"), ("uint32_t", "gyro_integral_dt"), ("float[3]", "accelerometer_m_s2"),
        ("int32_t", "magnetometer_timestamp_relative"), ("float[3]", "magnetometer_ga"),
        ("int32_t", "baro_timestamp_relative"), ("float", "baro_alt_meter")])
    if gps != "none":
        w.topic("vehicle_gps_position", [
            ("double", "latitude_deg"), ("double", "longitude_deg"), ("double", "altitude_msl_m"),
            ("float", "eph"), ("float", "epv"), ("float", "s_variance_m_s"), ("uint8_t", "fix_type"),
            ("uint8_t", "satellites_used")])
    times = T0_US + PERIOD_US * np.arange(n)
    if backwards:
        times[100] = times[99]  # a repeated stamp
        times[200:] -= 3 * PERIOD_US  # the clock steps back 12 ms
    for i, t in enumerate(times.tolist()):
        baro_rel = {"ok": 0, "nan": 0, "never": INT32_MAX}[baro]
        w.write("sensor_combined", {
            "timestamp": t, "gyro_rad": gyro[i], "gyro_integral_dt": PERIOD_US, "accelerometer_m_s2": accel[i],
            "magnetometer_timestamp_relative": 0, "magnetometer_ga": mag[i],
            "baro_timestamp_relative": baro_rel,
            "baro_alt_meter": float("nan") if baro == "nan" else ALT_M + 0.1 * np.sin(i)})
        if gps == "ok" and i % 50 == 0:
            w.write("vehicle_gps_position", {
                "timestamp": t, "latitude_deg": LAT_DEG, "longitude_deg": LON_DEG, "altitude_msl_m": ALT_M,
                "eph": 0.8, "epv": 1.2, "s_variance_m_s": 0.2, "fix_type": 3, "satellites_used": 12})
    return w.to_bytes()


def replay(tmp_path, capsys, content: bytes, name: str = "bench.ulg", *args: str):
    path = tmp_path / name
    path.write_bytes(content)
    code = run_cli(path, "--estimator", "both", "--json", tmp_path / "m.json", *args)
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return code, out, err


def aligned(tmp_path) -> list[bool]:
    return [s["aligned_at_s"] is not None for s in json.loads((tmp_path / "m.json").read_text())]


def test_a_barometer_that_never_produced_a_reading_is_an_absent_sensor(tmp_path, capsys):
    # the PX4 bench log: "cannot reshape array of size 0 into shape (0,newaxis)" before
    code, out, _ = replay(tmp_path, capsys, bench_ulog(baro="never"))
    assert code == 0
    assert out.count("baro_timestamp_relative is invalid") == 1
    assert "absent: baro (sensor_combined.baro_alt_meter: every one of its 1500 baro_timestamp_relative is" \
           " invalid (INT32_MAX))" in out
    assert aligned(tmp_path) == [True, True]


def test_an_all_invalid_barometer_is_an_absent_sensor(tmp_path, capsys):
    code, out, _ = replay(tmp_path, capsys, bench_ulog(baro="nan"))
    assert code == 0
    assert "absent: baro (sensor_combined.baro_alt_meter: all 1500 barometer rows invalid)" in out
    assert aligned(tmp_path) == [True, True]


@pytest.mark.parametrize("gps, why", [("none", "not in the log"), ("empty", "not in the log")])
def test_without_gps_the_replay_is_attitude_only_and_says_so(tmp_path, capsys, gps, why):
    code, out, _ = replay(tmp_path, capsys, bench_ulog(gps=gps))
    assert code == 0
    assert f"absent: gps ({why})" in out
    assert "srcdkf: no position aiding in the log: attitude only" in out
    assert aligned(tmp_path) == [True, True]


def test_a_truncated_log_replays_up_to_the_cut(tmp_path, capsys):
    code, out, _ = replay(tmp_path, capsys, bench_ulog()[:-7])
    assert code == 0
    assert "warning: truncated ULog: the last message is cut" in out
    assert aligned(tmp_path) == [True, True]


def test_repeated_and_backwards_timestamps_are_dropped_and_counted(tmp_path, capsys):
    code, out, _ = replay(tmp_path, capsys, bench_ulog(backwards=True))
    assert code == 0
    # the repeated stamp, and the three rows the clock went back over
    assert "warning: imu: dropped 4 rows with a duplicated or backwards timestamp" in out
    assert aligned(tmp_path) == [True, True]


def test_a_log_without_imu_data_cannot_be_estimated_and_says_why(tmp_path, capsys):
    w = ULogWriter(T0_US)
    w.topic("vehicle_gps_position", [("double", "latitude_deg"), ("double", "longitude_deg"),
                                     ("double", "altitude_msl_m"), ("uint8_t", "fix_type")])
    w.write("vehicle_gps_position", {"timestamp": T0_US, "latitude_deg": LAT_DEG, "longitude_deg": LON_DEG,
                                     "altitude_msl_m": ALT_M, "fix_type": 3})
    code, out, err = replay(tmp_path, capsys, w.to_bytes())
    assert code == 1
    assert err.startswith("vehicle-sim replay: nothing to estimate: bench.ulg: no IMU data")


def _dataflash(zero_mag: bool, second_imu: bool, n: int = 1500, hole_after: int = 0, stuck_mag: bool = False) -> bytes:
    """A DataFlash log at rest: IMU (+ IMU2), MAG; `hole_after` > 0: the IMU stops for 3 s after that row."""
    accel, gyro, mag = _still(n)
    w = DataFlashWriter()
    w.define("IMU", "Qffffff", "TimeUS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.define("IMU2", "Qffffff", "TimeUS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.define("MAG", "Qhhh", "TimeUS,MagX,MagY,MagZ")
    for i in range(n):
        t = T0_US + PERIOD_US * i + (3_000_000 if hole_after and i > hole_after else 0)
        values = dict(GyrX=gyro[i, 0], GyrY=gyro[i, 1], GyrZ=gyro[i, 2],
                      AccX=accel[i, 0], AccY=accel[i, 1], AccZ=accel[i, 2])
        w.write("IMU", TimeUS=t, **values)
        if second_imu:
            w.write("IMU2", TimeUS=t, **values)
        if i % 5 == 0:
            m = np.zeros(3) if zero_mag else np.array([-36.0, 1.0, -56.0]) if stuck_mag else mag[i] * 1000.0
            w.write("MAG", TimeUS=t, MagX=m[0], MagY=m[1], MagZ=m[2])
    return w.to_bytes()


def test_an_all_zero_magnetometer_is_absent_and_the_filter_aligns_on_tilt_only(tmp_path, capsys):
    # the real gps_issues flight logs MAG as zeros throughout: without a compass the filter aligns
    # on gravity alone (its heading would come from GPS velocity in flight; this log has no GPS)
    code, out, _ = replay(tmp_path, capsys, _dataflash(zero_mag=True, second_imu=False), "zero_mag.bin")
    assert "absent: mag (MAG: every one of its 300 magnetometer readings is zero)" in out
    assert code == 0 and aligned(tmp_path) == [True, True]
    assert "no position aiding in the log: attitude only" in out


def test_a_stuck_magnetometer_is_absent_and_the_filter_aligns_on_tilt_only(tmp_path, capsys):
    # the real 20150331_83 flight logs the same field (its compass offsets) 786 times
    content = _dataflash(zero_mag=False, second_imu=False, stuck_mag=True)
    code, out, _ = replay(tmp_path, capsys, content, "stuck.bin")
    assert "absent: mag (MAG: every one of its 300 magnetometer readings is the same)" in out
    assert code == 0 and aligned(tmp_path) == [True, True]


def test_a_second_imu_is_named_and_the_first_one_used(tmp_path, capsys):
    code, out, _ = replay(tmp_path, capsys, _dataflash(zero_mag=False, second_imu=True), "two_imus.bin")
    assert code == 0
    assert "warning: IMU2 (a second IMU) is in the log; the replay uses the first" in out
    assert "absent: baro (not in the log); gps (not in the log)" in out
    assert aligned(tmp_path) == [True, True]


def test_a_hole_in_the_imu_data_is_named_and_the_filter_starts_again_after_it(tmp_path, capsys):
    # real ArduCopter logs stop logging IMU for 10-50 s in flight; the filter cannot coast that long
    from vehicle_sim.replay.formats import read_log
    from vehicle_sim.samples import ImuSample

    content = _dataflash(zero_mag=False, second_imu=False, n=3000, hole_after=1000)
    code, out, _ = replay(tmp_path, capsys, content, "hole.bin")
    assert code == 0
    assert "warning: imu: 1 holes in the data, longest 3.0 s after 24.0 s; the replay restarts the filter" \
           " after any longer than 1 s" in out
    summaries = json.loads((tmp_path / "m.json").read_text())
    assert [s["restarts"] for s in summaries] == [1, 1]
    # the sample after the hole stands for one period, not for the 3 s the log skipped
    imu = [s for s in read_log(tmp_path / "hole.bin").samples if isinstance(s, ImuSample)]
    assert max(s.dt_s for s in imu) == pytest.approx(0.004)
