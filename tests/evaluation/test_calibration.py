"""The calibration figures: measured right on crafted flights, and finite on a real log."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_sim.evaluation import calibration as cal
from vehicle_sim.samples import GpsSample, ImuSample, MagSample


def _flight(seconds: float, alt_m: float, accel_z, gyro, mag_err_deg, gps_noise_m: float, seed: int = 0):
    rng = np.random.default_rng(seed)
    t_imu = np.arange(0.0, seconds, 1.0 / 50.0)
    samples: list[object] = []
    for t in t_imu:
        samples.append(ImuSample(t, 0.02, np.full(3, gyro(t)), np.array([0.0, 0.0, -9.8 + accel_z(t)])))
    for k, t in enumerate(np.arange(0.0, seconds, 0.1)):
        az = math.radians(mag_err_deg if k % 2 else -mag_err_deg)
        samples.append(MagSample(t, np.array([0.3 * math.cos(az), 0.3 * math.sin(az), 0.4])))
    for t in np.arange(0.0, seconds, 0.2):
        dn, de = gps_noise_m * rng.standard_normal(2)
        lat = 32.0 + dn / 111_320.0
        lon = 118.0 + de / (111_320.0 * math.cos(math.radians(32.0)))
        samples.append(GpsSample(t, t, lat, lon, 20.0, np.zeros(3), 3, 10, 1.0, 2.0, 0.2))
    tt = np.arange(0.0, seconds, 0.02)
    ref = cal.Reference(tt, np.tile([1.0, 0.0, 0.0, 0.0], (len(tt), 1)), np.full(len(tt), alt_m), np.zeros(len(tt)))
    return sorted(samples, key=lambda s: s.t_s), ref


def test_hover_vibration_and_heading_scatter_are_measured_against_the_reference():
    samples, ref = _flight(60.0, 5.0, lambda t: 0.8 * math.sin(2 * math.pi * 7.0 * t),
                           lambda t: 0.05 * math.sin(2 * math.pi * 11.0 * t), 4.0, 0.0)  # fmt: skip
    f = cal.measure(samples, ref, imu_filtered=True)
    assert f.vibration_accel_mps2 == pytest.approx(0.8 / math.sqrt(2), rel=0.03)
    assert f.vibration_gyro_rad_s == pytest.approx(0.05 * math.sqrt(3 / 2), rel=0.03)
    assert f.heading_scatter_deg == pytest.approx(4.0, rel=0.02) and f.heading_max_deg == pytest.approx(4.0, rel=0.02)
    assert math.isnan(f.gps_rest_std_m)  # a shaking gyro is never at rest
    assert f.hover_s == pytest.approx(60.0, abs=0.1)


def test_gps_noise_is_measured_at_rest_only():
    samples, ref = _flight(60.0, 0.0, lambda t: 0.0, lambda t: 0.0, 0.0, 0.3)
    f = cal.measure(samples, ref, imu_filtered=True)
    assert f.gps_rest_std_m == pytest.approx(0.3, rel=0.15)
    assert math.isnan(f.vibration_accel_mps2) and f.rest_s >= 50.0


def test_the_simulated_imu_goes_through_the_logging_low_pass():
    """A 100 Hz shake at 250 Hz survives as ~4 % after the 20 Hz low-pass and the 50 Hz decimation."""
    t = np.arange(0.0, 20.0, 1 / 250)
    x = np.sin(2 * np.pi * 100.0 * t)[:, None] * np.ones(3)
    y = cal.lowpass_decimate(x, 250.0)
    assert len(y) == len(t) // 5
    assert y[50:].std() < 0.1 * x.std()


def test_pooling_weights_by_seconds():
    a = cal.Figures(1.0, 0.1, 2.0, 5.0, math.nan, 10.0, 10.0, 0.0)
    b = cal.Figures(2.0, 0.1, 4.0, 9.0, 0.2, 30.0, 10.0, 20.0)
    p = cal.pooled([a, b])
    assert p.vibration_accel_mps2 == pytest.approx(math.sqrt((1 * 10 + 4 * 30) / 40))
    assert p.heading_max_deg == 9.0 and p.gps_rest_std_m == pytest.approx(0.2)


@pytest.mark.skipif(not cal.REAL_LOG_DIR.is_dir(), reason="../shared/data/real-flights/ is not here")
def test_a_real_log_gives_finite_figures():
    f = cal.real_figures(cal.REAL_LOG_DIR / "arducopter_pxf_20141114_118.BIN")
    assert f.hover_s > 60.0 and 0.05 < f.vibration_accel_mps2 < 5.0
    assert 1.0 < f.heading_scatter_deg < 20.0 and 0.01 < f.gps_rest_std_m < 3.0
