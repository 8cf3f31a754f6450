"""Noise profiles: the shipped files, the loader's checks, the autopilot mapping, auto's choice."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from vehicle_sim.nav import profile
from vehicle_sim.nav.config import NavConfig


def test_the_sim_profile_is_exactly_the_simulated_flight_computers_configuration():
    # the simulated flight computer runs NavConfig(); `sim` must change nothing in it
    sim = profile.load("sim")
    assert sim.config() == NavConfig()
    assert len(sim.values) >= 15  # the figures are written out, not left implicit


def test_the_real_profile_has_px4_default_like_figures():
    real = profile.load("real").config()
    assert real.accel_noise_mps2_rthz == pytest.approx(0.035)
    assert real.gyro_noise_rad_s_rthz == pytest.approx(1.5e-3)
    assert real.heading_noise_rad > NavConfig().heading_noise_rad
    assert real.gps_pos_noise_min_m >= 0.5 and real.gps_vel_noise_min_mps >= 0.3
    assert real.heading_yaw_only and real.accel_bias_learn_inhibit and real.init_accel_bias_std_mps2 < 0.2
    sim = NavConfig()
    assert not (sim.heading_yaw_only or sim.accel_bias_learn_inhibit)  # both cost the simulated loop roll


def write(tmp_path, text: str):
    path = tmp_path / "mine.toml"
    path.write_text(text)
    return path


def test_a_profile_file_sets_only_what_it_lists(tmp_path):
    p = profile.load(write(tmp_path, 'description = "x"\n[imu]\naccel_noise_mps2_rthz = 0.05\n'
                                     'gps_min_sats = 7\nmag_mode = "heading"\n'))
    cfg = p.config()
    assert (p.name, cfg.accel_noise_mps2_rthz, cfg.gps_min_sats, cfg.mag_mode) == ("mine", 0.05, 7, "heading")
    assert dataclasses.replace(cfg, accel_noise_mps2_rthz=NavConfig().accel_noise_mps2_rthz, gps_min_sats=6,
                               mag_mode="auto") == NavConfig()


@pytest.mark.parametrize("text, message", [
    ("[imu]\naccel_nosie_mps2_rthz = 0.05\n", "unknown key imu.accel_nosie_mps2_rthz"),
    ("field_date = 2020-01-01\n", "unknown key field_date (set by the vehicle's position, not a profile)"),
    ("[imu]\naccel_noise_mps2_rthz = \"high\"\n", "imu.accel_noise_mps2_rthz must be a float, got 'high'"),
    ("gps_min_sats = 6.5\n", "gps_min_sats must be a int, got 6.5"),
    ("gps_delay_compensation = 1\n", "gps_delay_compensation must be a bool, got 1"),
    ("[imu]\ngyro_noise_rad_s_rthz = -1e-3\n", "gyro_noise_rad_s_rthz must be >= 0, got -0.001"),
    ("mag_mode = \"sometimes\"\n", "mag_mode must be auto|heading|3axis, got 'sometimes'"),
    ("baro_noise_m = 1.0\n[baro]\nbaro_noise_m = 2.0\n", "baro.baro_noise_m is set twice"),
    ("[imu\n", "not valid TOML"),
    ("description = 3\n", "description must be a string"),
])
def test_every_key_and_value_is_checked_and_the_error_names_it(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(profile.ProfileError) as err:
        profile.load(path)
    assert str(err.value).startswith(f"profile {path}: ")
    assert message in str(err.value)


def test_an_unknown_profile_name_says_what_exists(tmp_path):
    with pytest.raises(profile.ProfileError, match=r"profile fast: no such profile \(sim, real\) or file"):
        profile.load("fast")


def test_px4_noise_parameters_become_densities_at_ekf2s_100_hz():
    got = profile.from_autopilot({"EKF2_ACC_NOISE": 0.35, "EKF2_GYR_NOISE": 0.015, "EKF2_HEAD_NOISE": 0.3,
                                  "EKF2_BARO_NOISE": 3.5, "EKF2_GPS_V_NOISE": 0.3, "EKF2_GPS_DELAY": 110.0})
    assert got["accel_noise_mps2_rthz"] == (pytest.approx(0.035), "EKF2_ACC_NOISE")
    assert got["gyro_noise_rad_s_rthz"] == (pytest.approx(1.5e-3), "EKF2_GYR_NOISE")
    assert got["heading_noise_rad"] == (0.3, "EKF2_HEAD_NOISE")
    assert got["baro_noise_m"] == (3.5, "EKF2_BARO_NOISE")
    assert got["gps_vel_noise_min_mps"] == (0.3, "EKF2_GPS_V_NOISE")
    assert "mag_noise_gauss" not in got  # not in the table: not invented


def test_ardupilot_parameters_of_the_active_ekf_are_used():
    legacy = profile.from_autopilot({"EKF_ACC_PNOISE": 0.25, "EKF_GBIAS_PNOISE": 1e-6, "EKF_ALT_NOISE": 1.0})
    assert legacy == {"accel_noise_mps2_rthz": (pytest.approx(0.025), "EKF_ACC_PNOISE"),
                      "baro_noise_m": (1.0, "EKF_ALT_NOISE")}  # EKF1's bias noise has another meaning
    both = {"EK2_ACC_P_NSE": 0.6, "EK3_ACC_P_NSE": 0.35}
    assert profile.from_autopilot(both)["accel_noise_mps2_rthz"][1] == "EK3_ACC_P_NSE"
    assert profile.from_autopilot({**both, "AHRS_EKF_TYPE": 2.0})["accel_noise_mps2_rthz"][1] == "EK2_ACC_P_NSE"
    assert profile.from_autopilot({"EK3_ACC_P_NSE": float("nan"), "EK3_ALT_M_NSE": 0.0}) == {}
    assert profile.from_autopilot({"SOMETHING": 1.0}) == {}


def test_vibration_is_the_accelerometer_noise_density_and_auto_chooses_by_it():
    rng = np.random.default_rng(1)
    dt = 0.004
    for density in (0.002, 0.05):
        accel = np.array([0.0, 0.0, -9.8]) + rng.normal(0.0, density / np.sqrt(dt), (5000, 3))
        accel[:, 0] += 2.0 * np.sin(np.arange(5000) * dt)  # a slow manoeuvre does not count
        assert profile.vibration_mps2_rthz(accel, dt) == pytest.approx(density, rel=0.1)
    assert profile.choose(0.002)[0] == "sim" and profile.choose(0.05)[0] == "real"
    assert "vibration 0.0500 m/s^2/sqrt(Hz)" in profile.choose(0.05)[1]
    assert profile.vibration_mps2_rthz(np.zeros((10, 3)), dt) == 0.0  # less than a window
