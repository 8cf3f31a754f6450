"""Synthetic stationary flight logs (ULog and DataFlash) with a known attitude, for replay tests."""

from __future__ import annotations

import numpy as np

from tests.replay.dataflash_writer import DataFlashWriter
from tests.replay.ulog_writer import ULogWriter
from vehicle_sim.replay.logdata import euler_to_q_wxyz

G_MPS2 = 9.80665
FIELD_NED_GAUSS = np.array([0.216, 0.009, 0.42])
ROLL_DEG, PITCH_DEG, YAW_DEG = 2.0, -1.0, 30.0
LAT_DEG, LON_DEG, ALT_M = 47.397742, 8.545594, 488.0
T0_S = 20.0


def attitude():
    """(q_wxyz, C_b^n) of the synthetic vehicle."""
    q = euler_to_q_wxyz(*np.radians([[ROLL_DEG], [PITCH_DEG], [YAW_DEG]]))[0]
    w, x, y, z = q
    r = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
    return q, r


def _streams(duration_s: float, seed: int):
    rng = np.random.default_rng(seed)
    q, r = attitude()
    n = int(duration_s * 250)
    t_imu = T0_S + np.arange(n) * 0.004
    accel = r.T @ np.array([0.0, 0.0, -G_MPS2]) + rng.normal(0, 0.03, (n, 3))
    gyro = np.array([0.002, -0.001, 0.0015]) + rng.normal(0, 0.003, (n, 3))
    t_mag = t_imu[::5]
    mag = r.T @ FIELD_NED_GAUSS + rng.normal(0, 0.002, (t_mag.size, 3))
    t_gps = t_imu[::50] + 0.001
    return q, t_imu, gyro, accel, t_mag, mag, t_gps, rng


def stationary_ulog(duration_s: float = 9.0, with_gps: bool = True, seed: int = 0,
                    glitch_north_m: float = 0.0) -> bytes:
    """A PX4 ULog of a vehicle sitting still, with EKF2-like onboard output equal to the truth.

    `glitch_north_m` moves the GPS fixes between 25 and 26 s north by that much.
    """
    q, t_imu, gyro, accel, t_mag, mag, t_gps, rng = _streams(duration_s, seed)
    us = lambda t: int(round(t * 1e6))  # noqa: E731
    w = ULogWriter(us(T0_S - 1.0))
    w.param("EKF2_GPS_DELAY", 110.0)
    w.topic("sensor_combined", [
        ("float[3]", "gyro_rad"), ("uint32_t", "gyro_integral_dt"),
        ("int32_t", "accelerometer_timestamp_relative"), ("float[3]", "accelerometer_m_s2"),
        ("uint32_t", "accelerometer_integral_dt")])
    w.topic("vehicle_magnetometer", [("uint64_t", "timestamp_sample"), ("float[3]", "magnetometer_ga")])
    w.topic("vehicle_air_data", [("uint64_t", "timestamp_sample"), ("float", "baro_alt_meter"),
                                 ("float", "baro_pressure_pa")])
    w.topic("vehicle_attitude", [("uint64_t", "timestamp_sample"), ("float[4]", "q")])
    w.topic("vehicle_local_position", [
        ("uint64_t", "timestamp_sample"), ("float", "x"), ("float", "y"), ("float", "z"), ("float", "vx"),
        ("float", "vy"), ("float", "vz"), ("bool", "xy_valid"), ("bool", "z_valid"),
        ("bool", "v_xy_valid"), ("bool", "v_z_valid")])
    if with_gps:
        w.topic("vehicle_gps_position", [
            ("double", "latitude_deg"), ("double", "longitude_deg"), ("double", "altitude_msl_m"),
            ("float", "eph"), ("float", "epv"), ("float", "s_variance_m_s"), ("float", "vel_n_m_s"),
            ("float", "vel_e_m_s"), ("float", "vel_d_m_s"), ("uint8_t", "fix_type"), ("uint8_t", "satellites_used")])
    k_mag = k_gps = 0
    for i, t in enumerate(t_imu):
        w.write("sensor_combined", {"timestamp": us(t), "gyro_rad": gyro[i], "gyro_integral_dt": 4000,
                                    "accelerometer_m_s2": accel[i], "accelerometer_integral_dt": 4000})
        if k_mag < t_mag.size and t_mag[k_mag] <= t:
            w.write("vehicle_magnetometer", {"timestamp": us(t) + 50, "timestamp_sample": us(t_mag[k_mag]),
                                             "magnetometer_ga": mag[k_mag]})
            w.write("vehicle_air_data", {"timestamp": us(t) + 60, "timestamp_sample": us(t),
                                         "baro_alt_meter": ALT_M + rng.normal(0, 0.1), "baro_pressure_pa": 95598.0})
            w.write("vehicle_attitude", {"timestamp": us(t) + 70, "timestamp_sample": us(t), "q": q})
            w.write("vehicle_local_position", {
                "timestamp": us(t) + 80, "timestamp_sample": us(t), "x": 3.0, "y": -1.0, "z": 0.5,
                "xy_valid": True, "z_valid": True, "v_xy_valid": True, "v_z_valid": True})
            k_mag += 1
        if with_gps and k_gps < t_gps.size and t_gps[k_gps] <= t:
            glitch_deg = glitch_north_m / 111_195.0 if 25.0 <= t_gps[k_gps] < 26.0 else 0.0
            w.write("vehicle_gps_position", {
                "timestamp": us(t_gps[k_gps]), "latitude_deg": LAT_DEG + glitch_deg + rng.normal(0, 2e-6),
                "longitude_deg": LON_DEG + rng.normal(0, 2e-6), "altitude_msl_m": ALT_M + rng.normal(0, 0.2),
                "eph": 0.8, "epv": 1.2, "s_variance_m_s": 0.2, "vel_n_m_s": rng.normal(0, 0.05),
                "vel_e_m_s": rng.normal(0, 0.05), "vel_d_m_s": rng.normal(0, 0.05), "fix_type": 3,
                "satellites_used": 12})
            k_gps += 1
    return w.to_bytes()


def stationary_dataflash(duration_s: float = 9.0, seed: int = 0) -> bytes:
    """An ArduPilot DataFlash log of a vehicle sitting still; ATT and XKF1 equal the truth."""
    q, t_imu, gyro, accel, t_mag, mag, t_gps, rng = _streams(duration_s, seed)
    us = lambda t: int(round(t * 1e6))  # noqa: E731
    w = DataFlashWriter()
    w.define("PARM", "QNf", "TimeUS,Name,Value")
    w.define("IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.define("MAG", "QBhhh", "TimeUS,I,MagX,MagY,MagZ")
    w.define("BARO", "QBffc", "TimeUS,I,Alt,Press,Temp")
    w.define("GPS", "QBBIHBcLLeffff", "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw")
    w.define("GPA", "QBCCCC", "TimeUS,I,VDop,HAcc,VAcc,SAcc")
    w.define("ATT", "QccccCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw")
    w.define("XKF1", "QBccCfffffff", "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD")
    w.write("PARM", TimeUS=0, Name="EK3_GPS_DELAY", Value=120.0)
    k_mag = k_gps = 0
    for i, t in enumerate(t_imu):
        w.write("IMU", TimeUS=us(t), I=0, GyrX=gyro[i, 0], GyrY=gyro[i, 1], GyrZ=gyro[i, 2],
                AccX=accel[i, 0], AccY=accel[i, 1], AccZ=accel[i, 2])
        if k_mag < t_mag.size and t_mag[k_mag] <= t:
            m = mag[k_mag] * 1000.0
            w.write("MAG", TimeUS=us(t), I=0, MagX=m[0], MagY=m[1], MagZ=m[2])
            w.write("BARO", TimeUS=us(t), I=0, Alt=rng.normal(0, 0.1), Press=95598.0, Temp=20.0)
            w.write("ATT", TimeUS=us(t), Roll=ROLL_DEG, Pitch=PITCH_DEG, Yaw=YAW_DEG)
            w.write("XKF1", TimeUS=us(t), C=0, Roll=ROLL_DEG, Pitch=PITCH_DEG, Yaw=YAW_DEG, PN=3.0, PE=-1.0, PD=0.5)
            k_mag += 1
        if k_gps < t_gps.size and t_gps[k_gps] <= t:
            w.write("GPS", TimeUS=us(t_gps[k_gps]), I=0, Status=3, GMS=100_000 + 200 * k_gps, GWk=2300, NSats=12,
                    HDop=0.7, Lat=LAT_DEG + rng.normal(0, 2e-6), Lng=LON_DEG + rng.normal(0, 2e-6),
                    Alt=ALT_M + rng.normal(0, 0.2), Spd=0.02, GCrs=45.0, VZ=0.0)
            w.write("GPA", TimeUS=us(t_gps[k_gps]), I=0, VDop=1.0, HAcc=0.8, VAcc=1.2, SAcc=0.2)
            k_gps += 1
    return w.to_bytes()
