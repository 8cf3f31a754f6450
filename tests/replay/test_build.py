"""Column arrays -> samples: row filtering, window lengths, and the flow sign check."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_sim.replay import build


def test_imu_window_length_falls_back_to_the_time_step_when_missing_or_bad():
    t = np.array([1.0, 1.004, 1.008, 1.012])
    dt = np.array([np.nan, 0.0, 0.004, 5.0])
    built = build.imu(t, dt, np.zeros((4, 3)), np.tile([0.0, 0.0, -9.81], (4, 1)))
    assert [s.dt_s for s in built.samples] == pytest.approx([0.004, 0.004, 0.004, 0.004])
    assert built.dropped == 0


def test_gps_without_a_fix_carries_no_position_but_keeps_its_place_in_time():
    nan = np.nan
    built = build.gps(
        t_s=np.array([1.0, 2.0]), delay_s=0.1, lat_deg=np.array([nan, 47.0]), lon_deg=np.array([nan, 8.0]),
        alt_amsl_m=np.array([nan, 400.0]), vel_ned_mps=np.full((2, 3), nan), fix_type=np.array([0, 3]),
        satellites=np.array([0, 9]), eph_m=np.array([nan, 1.0]), epv_m=np.array([nan, 2.0]),
        sacc_mps=np.array([-1.0, 0.3]))
    first, second = built.samples
    assert (first.fix_type, first.lat_deg, first.eph_m) == (0, 0.0, 99.0)
    assert (second.lat_deg, second.t_pps_s, second.eph_m) == (47.0, pytest.approx(1.9), 1.0)
    # no velocity in the log: zero, with a speed accuracy no quality check accepts
    np.testing.assert_array_equal(second.vel_ned_mps, 0.0)
    assert second.sacc_mps == 99.0


def _rotation(n: int = 400):
    t_imu = np.arange(0.0, 4.0, 0.004)
    gyro = np.column_stack([0.4 * np.sin(2 * np.pi * t_imu), 0.4 * np.cos(3 * t_imu), np.zeros_like(t_imu)])
    t_flow = np.arange(0.04, 4.0, 0.04)
    dt = np.full(t_flow.size, 0.04)
    rot = np.column_stack([np.interp(t_flow, t_imu, gyro[:, j]) * dt for j in range(2)])
    return t_imu, gyro, t_flow, dt, rot


def test_flow_sign_check_confirms_and_detects_the_convention():
    t_imu, gyro, t_flow, dt, rot = _rotation()
    assert list(build.flow_sign_vs_imu(t_flow, dt, rot, t_imu, gyro)) == [1.0, 1.0]
    flipped = rot * [-1.0, 1.0]
    assert list(build.flow_sign_vs_imu(t_flow, dt, flipped, t_imu, gyro)) == [-1.0, 1.0]


def test_flow_sign_check_does_not_overrule_on_weak_evidence():
    t_imu, gyro, t_flow, dt, rot = _rotation()
    translation = np.random.default_rng(3).normal(0.0, 0.05, rot.shape)  # swamps the rotation
    assert list(build.flow_sign_vs_imu(t_flow, dt, -rot + translation, t_imu, gyro)) == [0.0, 0.0]
    few = slice(0, 20)
    assert list(build.flow_sign_vs_imu(t_flow[few], dt[few], -rot[few], t_imu, gyro)) == [0.0, 0.0]
