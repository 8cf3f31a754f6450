"""Optical flow: truth for pure translation and pure rotation, MAVLink signs, validity."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.world.allan import overlapping_adev
from vehicle_sim.samples import FlowSample
from vehicle_sim.scenario import Faults, FlowDropout, Scenario
from vehicle_sim.world.airframe import Airframe
from vehicle_sim.world.sensors import flow
from vehicle_sim.world.sensors.flow import FlowConfig
from vehicle_sim.world.world import InitialState, World, WorldConfig

IDEAL = FlowConfig(noise_std_rad_s=0.0, scale_error_max=0.0, gyro_noise_std_rad_s=0.0)
CG = 0.15


def _x(height=5.0, vel=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0)):
    x = np.zeros(17)
    x[2] = CG - height
    x[3:6], x[6:10], x[10:13] = vel, q, omega
    return x


def _window(x, cfg=IDEAL, dropout=False, xi=np.zeros(5)):
    """Integrate one 20 ms window of a frozen state through the sensor kernels."""
    acc = np.zeros(flow.N_ACC)
    flow.flow_reset(acc)
    for _ in range(20):
        flow.flow_accumulate(x, CG, 0.001, acc)
    f, g = np.empty(2), np.empty(3)
    q = flow.flow_measure(acc, dropout, np.zeros(1), flow.flow_params(cfg), xi, f, g)
    return f, g, q


def test_translation_along_plus_y_gives_negative_x_flow():
    f, g, q = _window(_x(height=4.0, vel=(0.0, 2.0, 0.0)))
    assert f == pytest.approx([-2.0 / 4.0 * 0.02, 0.0], abs=1e-12)
    assert g == pytest.approx([0.0, 0.0, 0.0])
    assert q == IDEAL.quality_valid


def test_translation_along_plus_x_gives_positive_y_flow():
    f, _, _ = _window(_x(height=4.0, vel=(1.0, 0.0, 0.0)))
    assert f == pytest.approx([0.0, 1.0 / 4.0 * 0.02], abs=1e-12)


def test_translation_is_measured_in_the_body_frame_when_yawed():
    yaw = math.radians(90.0)  # nose east: a northward velocity is body -y
    f, _, _ = _window(_x(height=2.0, vel=(1.0, 0.0, 0.0), q=(math.cos(yaw / 2), 0, 0, math.sin(yaw / 2))))
    assert f == pytest.approx([1.0 / 2.0 * 0.02, 0.0], abs=1e-12)


def test_pure_roll_rate_gives_positive_x_flow_equal_to_the_gyro():
    f, g, _ = _window(_x(omega=(0.5, 0.0, 0.0)))
    assert f == pytest.approx([0.5 * 0.02, 0.0], abs=1e-12)
    assert g == pytest.approx([0.5 * 0.02, 0.0, 0.0], abs=1e-12)


def test_pure_pitch_rate_gives_y_flow_of_the_same_sign():
    f, g, _ = _window(_x(omega=(0.0, -0.3, 0.0)))
    assert f == pytest.approx([0.0, -0.3 * 0.02], abs=1e-12)
    assert g[1] == pytest.approx(-0.3 * 0.02)


def test_tilt_lengthens_the_boresight_range():
    roll = math.radians(30.0)
    x = _x(height=3.0, q=(math.cos(roll / 2), math.sin(roll / 2), 0.0, 0.0))
    assert flow.boresight_range_m(x, CG) == pytest.approx(3.0 / math.cos(roll))


def test_out_of_range_too_fast_or_dropout_reads_quality_zero():
    assert _window(_x(height=0.2))[2] == 0
    assert _window(_x(height=20.0))[2] == 0
    assert _window(_x(height=1.0, vel=(3.0, 0.0, 0.0)))[2] == 0  # 3 rad/s > 2.5 rad/s
    f, _, q = _window(_x(height=5.0, vel=(1.0, 0.0, 0.0)), dropout=True)
    assert q == 0 and np.all(f == 0.0)


def test_flow_noise_on_the_mean_rate_matches_sigma():
    cfg = FlowConfig(scale_error_max=0.0)
    acc = np.zeros(flow.N_ACC)
    flow.flow_reset(acc)
    for _ in range(20):
        flow.flow_accumulate(_x(), CG, 0.001, acc)
    p, s = flow.flow_params(cfg), np.zeros(1)
    n = 20 * 60 * 50
    xi = np.random.default_rng(1).standard_normal((n, 5))
    rates = np.empty((n, 2))
    g = np.empty(3)
    for k in range(n):
        flow.flow_measure(acc, False, s, p, xi[k], rates[k], g)
    rates /= 0.02
    adev = overlapping_adev(rates, 50.0, np.array([1.0]))[0]
    assert adev == pytest.approx(np.full(2, cfg.noise_std_rad_s / math.sqrt(50.0)), rel=0.10)


def test_world_flow_equals_truth_for_steady_translation():
    af = Airframe(rotor_drag_per_s=0.0, drag_area_m2=0.0)
    h = af.hover_omega_rad_s
    w = World(
        WorldConfig(airframe=af, flow=IDEAL),
        initial=InitialState(pos_ned_m=(0.0, 0.0, -3.0), vel_ned_mps=(0.8, -0.4, 0.0), rotor_rad_s=(h,) * 4),
    )
    flows = [s for s in w.advance(1.0, [h] * 4) if isinstance(s, FlowSample)]
    assert len(flows) == 50
    r = 3.0 + af.cg_height_m
    for s in flows:
        assert s.integration_time_s == pytest.approx(0.02)
        assert s.integrated_flow_rad == pytest.approx([0.4 / r * 0.02, 0.8 / r * 0.02], rel=1e-9)
        assert s.quality == 255


def test_world_flow_without_gyro_reports_none_and_dropout_quality_zero():
    scenario = Scenario(faults=Faults(flow_dropout=(FlowDropout(t_start_s=0.5, t_end_s=1.0),)))
    w = World(WorldConfig(flow=FlowConfig(has_gyro=False, min_distance_m=0.1)), scenario=scenario)
    flows = [s for s in w.advance(1.5, [0.0] * 4) if isinstance(s, FlowSample)]
    assert all(s.integrated_gyro_rad is None for s in flows)
    assert all((s.quality == 0) == (0.5 <= s.t_s < 1.0) for s in flows)


def test_world_flow_equals_truth_for_pure_roll():
    af = Airframe(rotor_drag_per_s=0.0, drag_area_m2=0.0)
    h = af.hover_omega_rad_s
    w = World(
        WorldConfig(airframe=af, flow=IDEAL),
        initial=InitialState(pos_ned_m=(0.0, 0.0, -5.0), omega_body_rad_s=(0.4, 0.0, 0.0), rotor_rad_s=(h,) * 4),
    )
    first = next(s for s in w.advance(0.02, [h] * 4) if isinstance(s, FlowSample))
    assert first.integrated_gyro_rad == pytest.approx([0.4 * 0.02, 0.0, 0.0], abs=1e-12)
    assert first.integrated_flow_rad == pytest.approx([0.4 * 0.02, 0.0], rel=2e-3, abs=1e-9)
