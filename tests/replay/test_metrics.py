"""The comparison metrics against known errors."""

from __future__ import annotations

import dataclasses
from types import MappingProxyType

import numpy as np
import pytest

from vehicle_sim.replay.logdata import OnboardEstimate, euler_to_q_wxyz
from vehicle_sim.replay.metrics import compare, interp_quaternions, tilt_error_rad
from vehicle_sim.replay.run import AID_SOURCES, VALID_FLAGS, AidEvents, ReplayResult

T = np.arange(0.0, 60.0, 0.01)


def result(q, pos, vel) -> ReplayResult:
    n = T.size
    empty = AidEvents(np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool))
    zeros = MappingProxyType({k: 0 for k in AID_SOURCES})
    return ReplayResult(
        "srcdkf", "error15", T, q, pos, vel, np.zeros(n, int), np.ones((n, len(VALID_FLAGS)), bool),
        np.zeros((n, 2)), np.full((n, len(AID_SOURCES)), np.nan), np.full((n, len(AID_SOURCES)), np.nan),
        MappingProxyType({k: empty for k in AID_SOURCES}), None, zeros, zeros, MappingProxyType({}), 0, 0,
        True, 1.0,
    )


def onboard(q, pos, vel, step: int = 5) -> OnboardEstimate:
    return OnboardEstimate(T[::step], q[::step], pos[::step], vel[::step], "test")


def motion():
    roll = np.radians(10.0) * np.sin(0.5 * T)
    pitch = np.radians(5.0) * np.cos(0.3 * T)
    yaw = np.radians(170.0) + 0.2 * T  # crosses +-180 deg
    pos = np.column_stack([np.sin(0.1 * T) * 20, T, -5 + np.cos(T)])
    vel = np.column_stack([2 * np.cos(0.1 * T), np.ones_like(T), -np.sin(T)])
    return roll, pitch, yaw, pos, vel


def test_identical_estimates_score_zero():
    roll, pitch, yaw, pos, vel = motion()
    q = euler_to_q_wxyz(roll, pitch, yaw)
    m = compare(result(q, pos, vel), onboard(q, pos, vel))
    assert m.tilt_rmse_deg < 0.05 and m.yaw_rmse_deg < 0.05
    assert m.hpos_rmse_m < 0.01 and m.vpos_rmse_m < 0.01 and m.vel_rmse_mps < 0.01


def test_constant_yaw_and_position_offsets_are_removed_but_tilt_is_not():
    roll, pitch, yaw, pos, vel = motion()
    q_ref = euler_to_q_wxyz(roll, pitch, yaw)
    q = euler_to_q_wxyz(roll + np.radians(1.0), pitch, yaw + np.radians(25.0))
    m = compare(result(q, pos + [7.0, -3.0, 2.0], vel + [0.3, 0.0, 0.4]), onboard(q_ref, pos, vel))
    assert m.yaw_offset_deg == pytest.approx(25.0, abs=0.2)
    assert m.yaw_rmse_deg < 0.3
    assert m.tilt_rmse_deg == pytest.approx(1.0, abs=0.05)
    assert m.hpos_rmse_m < 0.01 and m.vpos_rmse_m < 0.01
    assert m.vel_rmse_mps == pytest.approx(0.5, abs=0.01)


def test_varying_errors_give_their_rms():
    roll, pitch, yaw, pos, vel = motion()
    q_ref = euler_to_q_wxyz(roll, pitch, yaw)
    wobble = np.radians(2.0) * np.sin(2 * np.pi * T / 10.0)  # RMS sqrt(2) deg
    q = euler_to_q_wxyz(roll, pitch, yaw + wobble)
    east_err = 3.0 * np.sin(2 * np.pi * T / 15.0)  # RMS 3/sqrt(2) m
    m = compare(result(q, pos + np.column_stack([0 * T, east_err, 0 * T]), vel), onboard(q_ref, pos, vel))
    assert m.yaw_rmse_deg == pytest.approx(np.sqrt(2.0), rel=0.02)
    assert m.hpos_rmse_m == pytest.approx(3.0 / np.sqrt(2.0), rel=0.02)
    assert m.tilt_rmse_deg < 0.05


def test_a_placeholder_yaw_before_the_heading_is_known_is_not_scored_but_its_tilt_is():
    roll, pitch, yaw, pos, vel = motion()
    q_ref = euler_to_q_wxyz(roll, pitch, yaw)
    known = T >= 20.0  # a tilt-only alignment: yaw 0 until the heading from GPS velocity at 20 s
    q = euler_to_q_wxyz(roll + np.radians(1.0), pitch, np.where(known, yaw, 0.0))
    r = dataclasses.replace(result(q, pos, vel), heading_known=known)
    m = compare(r, onboard(q_ref, pos, vel))
    assert m.yaw_rmse_deg < 0.3 and m.tilt_rmse_deg == pytest.approx(1.0, abs=0.05)
    assert compare(result(q, pos, vel), onboard(q_ref, pos, vel)).yaw_rmse_deg > 30.0  # scored, it would dominate


def test_rows_without_an_estimate_are_left_out_and_no_overlap_is_nan():
    roll, pitch, yaw, pos, vel = motion()
    q = euler_to_q_wxyz(roll, pitch, yaw)
    q_nan = q.copy()
    q_nan[:3000] = np.nan
    m = compare(result(q_nan, np.full_like(pos, np.nan), vel), onboard(q, pos, vel))
    assert m.n_attitude == pytest.approx(3000, abs=10)
    assert np.isnan(m.hpos_rmse_m) and m.n_position == 0


def test_quaternion_interpolation_takes_the_short_way_and_tilt_ignores_yaw():
    qa = euler_to_q_wxyz(np.zeros(2), np.zeros(2), np.radians([0.0, 20.0]))
    qb = qa.copy()
    qb[1] *= -1.0  # the same attitude, other sign
    mid = interp_quaternions(np.array([0.5]), np.array([0.0, 1.0]), qb)
    np.testing.assert_allclose(np.abs(mid[0]), euler_to_q_wxyz(np.zeros(1), np.zeros(1), np.radians([10.0]))[0],
                               atol=1e-3)
    tilted = euler_to_q_wxyz(np.radians([3.0]), np.zeros(1), np.radians([90.0]))
    assert np.degrees(tilt_error_rad(tilted, qa[:1]))[0] == pytest.approx(3.0, abs=1e-6)
