"""DataFlash reading: new (TimeUS) and old (TimeMS) layouts, units, instances, onboard EKF."""

from __future__ import annotations

import datetime as dt
import math

import numpy as np
import pytest

from tests.replay.dataflash_writer import DataFlashWriter
from vehicle_sim.replay.dataflash import read_dataflash
from vehicle_sim.replay.logdata import LogReadError
from vehicle_sim.samples import BaroSample, GpsSample, ImuSample, MagSample

T0_US = 5_000_000


def new_layout(n_imu: int = 400, ekf_type: float = 3.0) -> DataFlashWriter:
    """A modern log: TimeUS everywhere, instance fields, GPS + GPA, ATT, XKF1 and NKF1."""
    w = DataFlashWriter()
    w.define("PARM", "QNf", "TimeUS,Name,Value")
    w.define("IMU", "QBffffffIIfBBHH", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz")
    w.define("MAG", "QBhhhhhhhhhBI", "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S")
    w.define("BARO", "QBfffcfIffB", "TimeUS,I,Alt,AltAMSL,Press,Temp,CRt,SMS,Offset,GndTemp,Health")
    w.define("GPS", "QBBIHBcLLeffffB", "TimeUS,I,Status,GMS,GWk,NSats,HDop,Lat,Lng,Alt,Spd,GCrs,VZ,Yaw,U")
    w.define("GPA", "QBCCCCfBIH", "TimeUS,I,VDop,HAcc,VAcc,SAcc,YAcc,VV,SMS,Delta")
    w.define("ATT", "QccccCCCCB", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw,AEKF")
    kf = "QBccCfffffffccce"
    kf_cols = "TimeUS,C,Roll,Pitch,Yaw,VN,VE,VD,dPD,PN,PE,PD,GX,GY,GZ,OH"
    w.define("XKF1", kf, kf_cols)
    w.define("NKF1", kf, kf_cols)
    w.write("PARM", TimeUS=0, Name="AHRS_EKF_TYPE", Value=ekf_type)
    w.write("PARM", TimeUS=0, Name="EK3_GPS_DELAY", Value=220.0)
    w.write("PARM", TimeUS=0, Name="EK2_GPS_DELAY", Value=180.0)
    for i in range(n_imu):
        t = T0_US + i * 2500
        for inst, gx in ((0, 0.01), (1, 9.0)):
            w.write("IMU", TimeUS=t, I=inst, GyrX=gx, GyrY=-0.02, GyrZ=0.03, AccX=0.1, AccY=0.2,
                    AccZ=-9.8, T=35.0)
        if i % 8 == 0:
            for inst in (0, 1):
                w.write("MAG", TimeUS=t + 100, I=inst, MagX=210 + inst, MagY=-15, MagZ=420, Health=1)
        if i % 20 == 0:
            w.write("BARO", TimeUS=t + 200, I=0, Alt=1.25, AltAMSL=489.0, Press=95580.0, Temp=22.5,
                    Health=1)
        if i % 80 == 0:
            w.write("GPS", TimeUS=t + 300, I=0, Status=3, GMS=1000, GWk=2300, NSats=15, HDop=0.7,
                    Lat=-35.3632621, Lng=149.1652374, Alt=584.07, Spd=2.0, GCrs=90.0, VZ=-0.5, U=1)
            w.write("GPA", TimeUS=t + 300, I=0, VDop=1.1, HAcc=0.6, VAcc=0.9, SAcc=0.2)
            w.write("ATT", TimeUS=t + 400, Roll=10.0, Pitch=-5.0, Yaw=270.0)
            for name, pn in (("XKF1", 3.0), ("NKF1", -7.0)):
                w.write(name, TimeUS=t + 400, C=0, Roll=10.0, Pitch=-5.0, Yaw=270.0, VN=1.0, VE=2.0,
                        VD=-0.5, PN=pn, PE=4.0, PD=-10.0)
                w.write(name, TimeUS=t + 400, C=1, PN=99.0, PE=99.0, PD=99.0)
    return w


def save(tmp_path, w: DataFlashWriter, name: str = "log.BIN", cut: int = 0):
    path = tmp_path / name
    blob = w.to_bytes()
    path.write_bytes(blob[: len(blob) - cut] if cut else blob)
    return path


def of(log, kind):
    return [s for s in log.samples if isinstance(s, kind)]


def test_imu_uses_instance_0_timeus_and_step_lengths(tmp_path):
    log = read_dataflash(save(tmp_path, new_layout()))
    imu = of(log, ImuSample)
    assert len(imu) == 400
    assert imu[0].t_s == pytest.approx(5.0)
    assert imu[10].dt_s == pytest.approx(0.0025)
    np.testing.assert_allclose(imu[10].gyro_rad_s, [0.01, -0.02, 0.03], rtol=1e-6)
    np.testing.assert_allclose(imu[10].accel_mps2, [0.1, 0.2, -9.8], rtol=1e-6)


def test_mag_in_milligauss_becomes_gauss(tmp_path):
    mag = of(read_dataflash(save(tmp_path, new_layout())), MagSample)
    assert len(mag) == 50
    np.testing.assert_allclose(mag[0].field_body_gauss, [0.210, -0.015, 0.420])
    assert mag[0].t_s == pytest.approx(5.0001)


def test_baro_altitude_pressure_and_temperature(tmp_path):
    baro = of(read_dataflash(save(tmp_path, new_layout())), BaroSample)
    assert (baro[1].t_s, baro[1].alt_m, baro[1].pressure_pa, baro[1].temperature_c) == pytest.approx(
        (5.0502, 1.25, 95580.0, 22.5))


def test_gps_position_velocity_from_course_and_accuracy_from_gpa(tmp_path):
    log = read_dataflash(save(tmp_path, new_layout()))
    gps = of(log, GpsSample)
    assert len(gps) == 5
    g = gps[1]
    assert (g.lat_deg, g.lon_deg, g.alt_amsl_m) == pytest.approx((-35.3632621, 149.1652374, 584.07))
    np.testing.assert_allclose(g.vel_ned_mps, [0.0, 2.0, -0.5], atol=1e-6)
    assert (g.fix_type, g.satellites) == (3, 15)
    assert (g.eph_m, g.epv_m, g.sacc_mps) == pytest.approx((0.6, 0.9, 0.2))
    assert g.t_s == pytest.approx(5.2003)
    assert log.sources["gps"] == "GPS+GPA"
    assert log.first_fix == gps[0]


@pytest.mark.parametrize("ekf_type, delay_s, source, pn", [
    (3.0, 0.220, "EK3_GPS_DELAY", 3.0), (2.0, 0.180, "EK2_GPS_DELAY", -7.0)])
def test_active_ekf_chooses_the_gps_delay_and_the_onboard_position(tmp_path, ekf_type, delay_s, source, pn):
    log = read_dataflash(save(tmp_path, new_layout(ekf_type=ekf_type)))
    assert (log.gps_delay_s, log.gps_delay_source) == (pytest.approx(delay_s), source)
    g = of(log, GpsSample)[0]
    assert g.t_s - g.t_pps_s == pytest.approx(delay_s)
    onboard = log.onboard
    np.testing.assert_allclose(onboard.pos_ned_m[1], [pn, 4.0, -10.0], rtol=1e-6)
    np.testing.assert_allclose(onboard.vel_ned_mps[1], [1.0, 2.0, -0.5], rtol=1e-6)


def test_att_euler_degrees_become_the_body_to_ned_quaternion(tmp_path):
    log = read_dataflash(save(tmp_path, new_layout()))
    onboard = log.onboard
    assert (onboard.source, onboard.reference) == ("XKF1", "XKF1 (EKF)")
    assert (log.second_opinion.source, log.second_opinion.reference) == ("ATT", "ATT (DCM)")
    roll, pitch, yaw = np.radians([10.0, -5.0, 270.0])
    q = onboard.q_wxyz[0]
    # rebuild the rotation and compare with Rz(yaw) Ry(pitch) Rx(roll)
    w, x, y, z = q
    r_q = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])
    cr, sr, cp, sp, cy, sy = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch), math.cos(yaw), math.sin(yaw)
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    np.testing.assert_allclose(r_q, rz @ ry @ rx, atol=1e-6)
    assert w >= 0.0


def test_old_layout_uses_timems_and_the_old_gps_boot_time_t(tmp_path):
    w = DataFlashWriter()
    w.define("PARM", "Nf", "Name,Value")
    w.define("IMU", "Iffffff", "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.define("GPS", "BIHBcLLeeEefI", "Status,TimeMS,Week,NSats,HDop,Lat,Lng,RelAlt,Alt,Spd,GCrs,VZ,T")
    w.define("ATT", "IccccCC", "TimeMS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw")
    w.define("EKF1", "IccCffffffccc", "TimeMS,Roll,Pitch,Yaw,VN,VE,VD,PN,PE,PD,GX,GY,GZ")
    w.write("PARM", Name="EK2_GPS_DELAY", Value=200.0)
    for i in range(100):
        w.write("IMU", TimeMS=2000 + 20 * i, GyrZ=0.1, AccZ=-9.81)
        if i % 10 == 0:
            # TimeMS here is GPS time of week (ms); the boot time is T
            w.write("GPS", Status=3, TimeMS=345_600_000 + 20 * i, Week=1800, NSats=9, HDop=1.2,
                    Lat=51.5, Lng=-0.12, RelAlt=3.0, Alt=40.0, Spd=1.0, GCrs=0.0, VZ=0.0, T=2000 + 20 * i)
            w.write("ATT", TimeMS=2000 + 20 * i, Roll=0.0, Pitch=0.0, Yaw=90.0)
            w.write("EKF1", TimeMS=2000 + 20 * i, VN=1.0, PN=0.5 * i)
    log = read_dataflash(save(tmp_path, w, "old.bin"))
    imu = of(log, ImuSample)
    assert imu[5].t_s == pytest.approx(2.1)
    assert imu[5].dt_s == pytest.approx(0.02)
    gps = of(log, GpsSample)
    assert [g.t_s for g in gps[:3]] == pytest.approx([2.0, 2.2, 2.4])
    assert gps[0].t_s - gps[0].t_pps_s == pytest.approx(0.2)
    assert gps[0].eph_m == pytest.approx(0.5)  # no GPA: ArduPilot's default EKF_POSNE_NOISE, not HDop
    np.testing.assert_allclose(gps[0].vel_ned_mps, [1.0, 0.0, 0.0], atol=1e-9)
    assert log.onboard.source == "EKF1"
    assert log.onboard.pos_ned_m[2, 0] == pytest.approx(10.0)
    # old GPS: Week 1800, TimeMS 345600000 ms (4 days) into it
    assert log.utc_date == dt.date(1980, 1, 6) + dt.timedelta(days=1800 * 7 + 4)


def test_pos_message_is_the_position_fallback(tmp_path):
    w = DataFlashWriter()
    w.define("IMU", "Qffffff", "TimeUS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.define("POS", "QLLfff", "TimeUS,Lat,Lng,Alt,RelHomeAlt,RelOriginAlt")
    for i in range(50):
        w.write("IMU", TimeUS=1_000_000 + 10_000 * i, AccZ=-9.81)
        w.write("POS", TimeUS=1_000_000 + 10_000 * i, Lat=47.0 + 1e-5 * i, Lng=8.0, Alt=400.0)
    onboard = read_dataflash(save(tmp_path, w)).onboard
    assert onboard.source == "POS"
    assert onboard.pos_ned_m[10, 0] == pytest.approx(10 * 1e-5 * 111_195, rel=0.01)
    assert np.isnan(onboard.q_wxyz).all() and np.isnan(onboard.vel_ned_mps).all()


def test_truncated_log_replays_the_complete_messages_with_a_warning(tmp_path):
    log = read_dataflash(save(tmp_path, new_layout(), cut=7))
    assert any("truncated DataFlash" in x for x in log.warnings)
    assert log.count(ImuSample) >= 399


def test_log_without_imu_names_the_messages_it_found(tmp_path):
    w = DataFlashWriter()
    w.define("BARO", "Qff", "TimeUS,Alt,Press")
    w.write("BARO", TimeUS=1, Alt=1.0, Press=1e5)
    with pytest.raises(LogReadError, match="no IMU data.*BARO"):
        read_dataflash(save(tmp_path, w))


def test_log_cut_inside_its_formats_says_it_is_truncated(tmp_path):
    blob = new_layout().to_bytes()
    path = tmp_path / "cut.bin"
    path.write_bytes(blob[:300])
    with pytest.raises(LogReadError, match=r"no IMU data \(the file is truncated\)"):
        read_dataflash(path)


def test_flight_date_comes_from_the_gps_week(tmp_path):
    log = read_dataflash(save(tmp_path, new_layout()))
    # GPS week 2300, 1 s into it: Sunday 2024-02-04
    assert log.utc_date == dt.date(2024, 2, 4)


def _flow_range_log(sign: float) -> DataFlashWriter:
    w = DataFlashWriter()
    w.define("IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.define("OF", "QBffff", "TimeUS,Qual,flowX,flowY,bodyX,bodyY")
    w.define("RFND", "QBCBB", "TimeUS,Instance,Dist,Stat,Orient")
    for i in range(1000):
        t = i * 0.004
        w.write("IMU", TimeUS=T0_US + int(i * 4000), I=0, GyrX=0.3 * math.sin(2 * math.pi * t),
                GyrY=0.3 * math.cos(2 * math.pi * t), AccZ=-9.81)
        if i % 10 == 5:
            w.write("OF", TimeUS=T0_US + int(i * 4000), Qual=180, flowX=sign * 0.3 * math.sin(2 * math.pi * t),
                    flowY=sign * 0.3 * math.cos(2 * math.pi * t))
            for inst, orient, dist, stat in ((0, 0, 7.0, 4), (1, 25, 1.25, 4 if i < 500 else 3)):
                w.write("RFND", TimeUS=T0_US + int(i * 4000), Instance=inst, Dist=dist, Stat=stat, Orient=orient)
    return w


def test_of_flow_rates_become_integrated_flow_samples_in_the_mavlink_convention(tmp_path):
    from vehicle_sim.samples import FlowSample

    for sign in (1.0, -1.0):
        log = read_dataflash(save(tmp_path, _flow_range_log(sign), name=f"f{sign}.bin"))
        flow = of(log, FlowSample)
        assert len(flow) == 100 and log.sources["flow"] == "OF"
        f = flow[20]
        assert f.integration_time_s == pytest.approx(0.04)
        assert f.integrated_gyro_rad is None and f.quality == 180
        expected = 0.3 * math.sin(2 * math.pi * (f.t_s - 5.0)) * 0.04
        assert f.integrated_flow_rad[0] == pytest.approx(expected, abs=1e-6)  # negated back when sign < 0
        assert any("negated" in x for x in log.warnings) == (sign < 0)


def test_rfnd_gives_the_downward_range_finder_with_its_status(tmp_path):
    from vehicle_sim.samples import RangeSample

    log = read_dataflash(save(tmp_path, _flow_range_log(1.0)))
    rng = of(log, RangeSample)
    # instance 0 looks forward: the downward one is instance 1
    assert len(rng) == 100 and log.sources["range"] == "RFND"
    assert all(r.distance_m == pytest.approx(1.25) for r in rng)
    assert [r.valid for r in rng] == [True] * 50 + [False] * 50


def legacy_ekf_log(n_imu: int = 200, nsats: tuple[int, ...] = (9,), ekf1: bool = True) -> DataFlashWriter:
    """An ArduCopter 3.2 log: TimeMS, EKF_* parameters, GPS with HDop only (no GPA), EKF1 and ATT."""
    w = DataFlashWriter()
    w.define("PARM", "Nf", "Name,Value")
    w.define("IMU", "Iffffff", "TimeMS,GyrX,GyrY,GyrZ,AccX,AccY,AccZ")
    w.define("GPS", "BIHBcLLeeEefI", "Status,TimeMS,Week,NSats,HDop,Lat,Lng,RelAlt,Alt,Spd,GCrs,VZ,T")
    w.define("ATT", "IccccCCCC", "TimeMS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw")
    w.define("EKF1", "IccCffffffccc", "TimeMS,Roll,Pitch,Yaw,VN,VE,VD,PN,PE,PD,GX,GY,GZ")
    for name, value in (("EKF_POS_DELAY", 220.0), ("EKF_VEL_DELAY", 220.0), ("EKF_POSNE_NOISE", 0.6),
                        ("EKF_VELNE_NOISE", 0.45), ("EKF_ACC_PNOISE", 0.25)):
        w.write("PARM", Name=name, Value=value)
    for i in range(n_imu):
        t_ms = 1000 + 20 * i
        w.write("IMU", TimeMS=t_ms, AccZ=-9.8)
        if i % 10 == 0:
            k = i // 10
            w.write("GPS", Status=3, TimeMS=100_000 + 200 * k, Week=1818, NSats=nsats[k % len(nsats)], HDop=1.6,
                    Lat=42.8458, Lng=-2.6885, Alt=521.4, Spd=0.0, GCrs=0.0, VZ=0.0, T=t_ms)
            # DCM and the EKF disagree by 3 degrees of roll: the EKF is the reference
            w.write("ATT", TimeMS=t_ms, Roll=4.0, Pitch=-2.0, Yaw=90.0)
            if ekf1:
                w.write("EKF1", TimeMS=t_ms, Roll=1.0, Pitch=-2.0, Yaw=90.0, PN=1.0, PE=2.0, PD=-3.0)
    return w


def test_legacy_ekf_delay_parameter_sets_the_gps_delay(tmp_path):
    log = read_dataflash(save(tmp_path, legacy_ekf_log()))
    assert (log.gps_delay_s, log.gps_delay_source) == (pytest.approx(0.220), "EKF_POS_DELAY")
    g = of(log, GpsSample)[0]
    assert g.t_s - g.t_pps_s == pytest.approx(0.220)


def test_without_receiver_accuracy_the_gps_noise_is_ardupilots_rule_not_hdop(tmp_path):
    log = read_dataflash(save(tmp_path, legacy_ekf_log(nsats=(9, 5, 4))))
    gps = of(log, GpsSample)
    # EKF_POSNE_NOISE 0.6 m and EKF_VELNE_NOISE 0.45 m/s, x1.4 at 5 satellites, x2 below; HDop 1.6 unused
    assert [(g.satellites, g.eph_m, g.epv_m, g.sacc_mps) for g in gps[:3]] == [
        (9, pytest.approx(0.6), pytest.approx(0.9), pytest.approx(0.45)),
        (5, pytest.approx(0.84), pytest.approx(1.26), pytest.approx(0.63)),
        (4, pytest.approx(1.2), pytest.approx(1.8), pytest.approx(0.9)),
    ]
    assert "EKF_POSNE_NOISE 0.6 m, EKF_VELNE_NOISE 0.45 m/s" in log.gps_accuracy
    assert "no accuracy check" in log.gps_accuracy


def test_the_replay_makes_no_accuracy_check_where_the_receiver_reports_none(tmp_path):
    from vehicle_sim.replay.run import nav_config

    log = read_dataflash(save(tmp_path, legacy_ekf_log(nsats=(9, 4))))
    cfg = nav_config(log)
    # the sAcc the rule gives a 4-satellite fix (0.9 m/s) passes; 0.5 m/s was the default limit
    assert cfg.gps_max_sacc_mps == pytest.approx(0.9) and cfg.gps_max_eph_m == 3.0
    with_gpa = read_dataflash(save(tmp_path, new_layout(), "gpa.BIN"))
    assert with_gpa.gps_accuracy == "" and nav_config(with_gpa).gps_max_sacc_mps == 0.5


def test_the_ekf_is_the_attitude_reference_and_dcm_the_second_opinion(tmp_path):
    from vehicle_sim.replay.metrics import tilt_error_rad

    log = read_dataflash(save(tmp_path, legacy_ekf_log()))
    assert (log.onboard.reference, log.second_opinion.reference) == ("EKF1 (EKF)", "ATT (DCM)")
    gap = np.degrees(tilt_error_rad(log.onboard.q_wxyz[:1], log.second_opinion.q_wxyz[:1]))
    assert gap == pytest.approx([3.0], abs=0.01)
    np.testing.assert_allclose(log.onboard.pos_ned_m[0], [1.0, 2.0, -3.0], rtol=1e-6)
    # without an EKF message, DCM is the reference and there is no second opinion
    dcm_only = read_dataflash(save(tmp_path, legacy_ekf_log(ekf1=False), "dcm.BIN"))
    assert (dcm_only.onboard.reference, dcm_only.second_opinion) == ("ATT (DCM)", None)
