"""IMU error model: Allan-deviation checks of the noise conventions and the bias terms."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tests.world.allan import overlapping_adev
from vehicle_sim.world.sensors.imu import (
    ImuConfig,
    imu_bias,
    imu_init_state,
    imu_measure,
    imu_params,
    static_error_series,
)

#: Every bias term off: only white noise (and, where a test turns it on, the random walk).
QUIET = ImuConfig(
    gyro_bias_turn_on_std_rad_s=0.0,
    gyro_bias_gm_std_rad_s=0.0,
    gyro_bias_rw_rad_s2_sqrt_hz=0.0,
    gyro_temp_coeff_std_rad_s_per_c=0.0,
    accel_bias_turn_on_std_mps2=0.0,
    accel_bias_gm_std_mps2=0.0,
    accel_bias_rw_mps3_sqrt_hz=0.0,
    accel_temp_coeff_std_mps2_per_c=0.0,
)


def test_white_noise_allan_deviation_at_1s_equals_density():
    cfg = QUIET
    gyro, accel = static_error_series(cfg, 300_000, np.random.default_rng(1))  # 20 min at 250 Hz
    adev = overlapping_adev(np.hstack([gyro, accel]), cfg.rate_hz, np.array([1.0]))[0]
    assert adev[:3] == pytest.approx(np.full(3, cfg.gyro_noise_density_rad_s_sqrt_hz), rel=0.10)
    assert adev[3:] == pytest.approx(np.full(3, cfg.accel_noise_density_mps2_sqrt_hz), rel=0.10)


def test_white_noise_allan_slope_is_minus_one_half():
    cfg = QUIET
    gyro, _ = static_error_series(cfg, 300_000, np.random.default_rng(2))
    taus = np.array([0.02, 0.5])
    adev = overlapping_adev(gyro, cfg.rate_hz, taus)
    slope = np.log(adev[1] / adev[0]) / np.log(taus[1] / taus[0])
    assert np.all(np.abs(slope + 0.5) < 0.05)


def test_discrete_sigma_uses_sqrt_rate_convention():
    cfg = ImuConfig()
    assert cfg.gyro_noise_std_rad_s == pytest.approx(8.7e-5 * np.sqrt(250.0))
    assert cfg.accel_noise_std_mps2 == pytest.approx(0.0617, rel=0.01)


def test_bias_random_walk_allan_deviation_grows_as_k_sqrt_tau_over_3():
    k_gyro, k_accel = 2.0e-4, 2.0e-3
    cfg = dataclasses.replace(QUIET, gyro_bias_rw_rad_s2_sqrt_hz=k_gyro, accel_bias_rw_mps3_sqrt_hz=k_accel)
    gyro, accel = static_error_series(cfg, 2 * 3600 * 250, np.random.default_rng(3))  # 2 simulated hours
    taus = np.array([60.0, 120.0, 240.0])
    adev = overlapping_adev(np.hstack([gyro, accel]), cfg.rate_hz, taus)
    white = np.r_[np.full(3, cfg.gyro_noise_density_rad_s_sqrt_hz), np.full(3, cfg.accel_noise_density_mps2_sqrt_hz)]
    rw_only = np.sqrt(np.maximum(adev**2 - (white / np.sqrt(taus[:, None])) ** 2, 0.0))
    k_est = (rw_only / np.sqrt(taus[:, None] / 3.0)).mean(axis=0)
    assert k_est[:3] == pytest.approx(np.full(3, k_gyro), rel=0.30)
    assert k_est[3:] == pytest.approx(np.full(3, k_accel), rel=0.30)


def test_gauss_markov_bias_allan_peak_is_062_sigma_near_two_tc():
    sigma, tc = 2.0e-3, 10.0
    cfg = dataclasses.replace(
        QUIET, gyro_bias_gm_std_rad_s=sigma, gyro_bias_gm_tau_s=tc, gyro_noise_density_rad_s_sqrt_hz=1e-6
    )
    gyro, _ = static_error_series(cfg, int(100 * tc * 250), np.random.default_rng(4))
    taus = np.array([10.0, 15.0, 19.0, 25.0, 30.0])
    adev = overlapping_adev(gyro, cfg.rate_hz, taus).mean(axis=1)
    assert adev.max() == pytest.approx(0.62 * sigma, rel=0.25)


def test_temperature_coefficient_shifts_the_gyro_bias():
    cfg = dataclasses.replace(QUIET, gyro_temp_coeff_std_rad_s_per_c=1e-3)
    rng = np.random.default_rng(5)
    s = imu_init_state(cfg, rng)
    p = imu_params(cfg)
    cold, hot = np.empty(3), np.empty(3)
    accel = np.empty(3)
    imu_bias(s, p, cfg.temp_calibration_c, cold, accel)
    imu_bias(s, p, cfg.temp_calibration_c + 20.0, hot, accel)
    assert np.allclose(cold, 0.0)
    assert np.allclose(hot, 20.0 * s[24:27])
    assert np.any(np.abs(hot) > 1e-4)


def test_scale_factor_and_misalignment_apply_to_the_true_rate():
    cfg = dataclasses.replace(
        QUIET, gyro_noise_density_rad_s_sqrt_hz=0.0, gyro_scale_std=0.01, gyro_misalignment_std=0.01
    )
    s = imu_init_state(cfg, np.random.default_rng(6))
    p = imu_params(cfg)
    omega = np.array([1.0, -0.5, 0.25])
    gyro, accel = np.empty(3), np.empty(3)
    imu_measure(omega, np.zeros(3), cfg.temp_calibration_c, s, p, np.zeros(18), gyro, accel)
    expected = s[0:9].reshape(3, 3) @ omega
    assert gyro == pytest.approx(expected, abs=1e-12)
    assert not np.allclose(gyro, omega, atol=1e-4)


def test_outputs_saturate_at_full_scale():
    cfg = QUIET
    s = imu_init_state(cfg, np.random.default_rng(7))
    gyro, accel = np.empty(3), np.empty(3)
    imu_measure(np.array([100.0, 0, 0]), np.array([0, 0, -200.0]), 25.0, s, imu_params(cfg), np.zeros(18), gyro, accel)
    assert gyro[0] == pytest.approx(cfg.gyro_range_rad_s)
    assert accel[2] == pytest.approx(-cfg.accel_range_mps2)
