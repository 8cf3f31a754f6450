"""The realistic profile's baro, flow, IMU low-pass and magnetic anomalies, each against its equation."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vehicle_sim.samples import BaroSample, MagSample
from vehicle_sim.scenario import Faults, MagAnomaly, Scenario
from vehicle_sim.world import engine
from vehicle_sim.world.config import ConfigError
from vehicle_sim.world.sensors import baro, flow, imu, mag
from vehicle_sim.world.sensors.baro import BaroConfig
from vehicle_sim.world.sensors.flow import FlowConfig
from vehicle_sim.world.sensors.imu import ImuConfig
from vehicle_sim.world.world import InitialState, World, WorldConfig

G = 9.80665
REAL = WorldConfig.for_profile("realistic")


def test_paper_turns_every_new_effect_off():
    paper = WorldConfig()
    assert not paper.baro.airframe_errors and not paper.imu.dlpf and not paper.flow.quality_model
    assert REAL.baro.airframe_errors and REAL.imu.dlpf and REAL.flow.quality_model
    p = flow.flow_params(paper.flow)
    assert p[flow.P_Q_MODEL] == 0.0 and imu.imu_params(paper.imu)[imu.P_VIB_ON] == 0.0
    assert World()._par[engine.P_BARO_AIRFRAME] == 0.0


def test_baro_prop_wash_scales_with_thrust_and_the_static_error_with_airspeed_squared():
    cfg = BaroConfig(prop_wash_m=0.3, pressure_coeff_fwd=0.25, pressure_coeff_back=0.1, pressure_coeff_side=0.2)
    p = baro.baro_params(cfg)
    still = np.zeros(3)
    assert baro.baro_airframe_error_m(1.0, still, p) == pytest.approx(0.3)
    assert baro.baro_airframe_error_m(0.5, still, p) == pytest.approx(0.15)
    assert baro.baro_airframe_error_m(0.0, still, p) == 0.0
    # dh = -C v^2 / (2 g): 8 m/s forward with C = 0.25 reads 0.82 m low.
    assert baro.baro_airframe_error_m(0.0, np.array([8.0, 0, 0]), p) == pytest.approx(-0.25 * 64 / (2 * G))
    assert baro.baro_airframe_error_m(0.0, np.array([-8.0, 0, 0]), p) == pytest.approx(-0.1 * 64 / (2 * G))
    assert baro.baro_airframe_error_m(0.0, np.array([0, -4.0, 0]), p) == pytest.approx(-0.2 * 16 / (2 * G))
    with pytest.raises(ConfigError, match="pressure_coeff_fwd"):
        BaroConfig(pressure_coeff_fwd=50.0)


def test_baro_in_the_realistic_world_reads_the_prop_wash_in_hover():
    """Held at 20 m with hover thrust in still air: the mean baro error is the datum + drift + prop wash."""
    h = REAL.airframe.hover_omega_rad_s
    runs = {}
    no_wash = dataclasses.replace(REAL, baro=dataclasses.replace(REAL.baro, prop_wash_m=0.0))
    for name, cfg in (("real", REAL), ("no_wash", no_wash)):
        w = World(cfg, seed=2, initial=InitialState(pos_ned_m=(0, 0, -20.0), rotor_rad_s=(h,) * 4))
        alts = [s.alt_m for s in w.advance(0.5, [h] * 4) if isinstance(s, BaroSample)]
        runs[name] = np.mean(alts)
    assert runs["real"] - runs["no_wash"] == pytest.approx(0.3, abs=0.02)


def test_dlpf_is_a_unit_gain_butterworth_with_its_cutoff_at_minus_3_db():
    c = np.array(imu.butterworth2(188.0, 1000.0))
    assert c[:3].sum() / (1.0 + c[3] + c[4]) == pytest.approx(1.0)

    def gain(f_hz: float) -> float:
        z = np.zeros(2)
        t = np.arange(4000) / 1000.0
        y = np.array([imu._biquad(u, c, z, 0) for u in np.sin(2 * math.pi * f_hz * t)])
        return y[2000:].std() / np.sin(2 * math.pi * f_hz * t[2000:]).std()

    assert gain(188.0) == pytest.approx(1 / math.sqrt(2), rel=0.02)
    assert gain(10.0) == pytest.approx(1.0, rel=0.01)
    assert gain(268.0) < 0.5  # the blade pass's second harmonic
    assert imu.butterworth2(0.0, 1000.0) == (1.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ConfigError, match="gyro_dlpf_hz"):
        ImuConfig(gyro_dlpf_hz=600.0)


def test_dlpf_starts_settled_on_the_truth():
    p = imu.imu_params(ImuConfig(gyro_dlpf_hz=188.0, accel_dlpf_hz=184.0))
    state = np.zeros(imu.N_VIB_STATE)
    omega, force = np.array([0.1, -0.2, 0.3]), np.array([0.5, 0.0, -G])
    imu.dlpf_settle(state, p, omega, force)
    gs, acc = np.zeros(3), np.zeros(3)
    imu.imu_vibrate(np.zeros(4), 0.001, state, p, omega, force, gs, acc)
    np.testing.assert_allclose(gs, omega, atol=1e-12)
    np.testing.assert_allclose(acc, force, atol=1e-12)


def test_flow_quality_falls_near_and_far_from_the_ground_and_the_noise_grows():
    cfg = REAL.flow
    p = flow.flow_params(cfg)
    surface = cfg.texture * cfg.light
    assert flow.flow_quality_fraction(5.0, 5.0, p) == pytest.approx(surface)
    mid_near = 0.5 * (cfg.min_distance_m + cfg.quality_full_near_m)
    mid_far = 0.5 * (cfg.quality_full_far_m + cfg.max_distance_m)
    assert flow.flow_quality_fraction(mid_near, mid_near, p) == pytest.approx(0.5 * surface)
    assert flow.flow_quality_fraction(mid_far, mid_far, p) == pytest.approx(0.5 * surface)

    def window(range_m: float, xi: np.ndarray) -> tuple[int, np.ndarray]:
        acc = np.zeros(flow.N_ACC)
        acc[flow.A_TIME] = 0.02
        acc[flow.A_MIN_RANGE] = acc[flow.A_MAX_RANGE] = range_m
        out, gyro = np.zeros(2), np.zeros(3)
        return flow.flow_measure(acc, False, np.zeros(1), p, xi, out, gyro), out

    q5, f5 = window(5.0, np.ones(flow.N_NOISE))
    q_near, f_near = window(mid_near, np.ones(flow.N_NOISE))
    assert q5 == round(cfg.quality_valid * surface) and q_near == round(cfg.quality_valid * 0.5 * surface)
    assert f_near[0] == pytest.approx(2.0 * f5[0])  # half the quality, twice the noise
    assert window(cfg.min_distance_m + 1e-4, np.ones(flow.N_NOISE))[0] == 0  # rounds to 0: invalid
    # The paper's sensor: 255 over any height in range, noise as configured.
    pp = flow.flow_params(FlowConfig())
    acc = np.zeros(flow.N_ACC)
    acc[flow.A_TIME], acc[flow.A_MIN_RANGE], acc[flow.A_MAX_RANGE] = 0.02, 0.4, 0.4
    assert flow.flow_measure(acc, False, np.zeros(1), pp, np.zeros(flow.N_NOISE), np.zeros(2), np.zeros(3)) == 255
    with pytest.raises(ConfigError, match="quality_full_near_m"):
        FlowConfig(quality_full_near_m=0.2, quality_full_far_m=8.0)


def test_mag_anomaly_falls_off_like_a_dipole_and_turns_with_the_body():
    places = np.array([[10.0, 0.0, 0.0, 2.0, 0.05, -0.02, 0.01]])
    level, yaw90 = np.array([1.0, 0, 0, 0]), np.array([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])
    out = np.zeros(3)
    mag.mag_anomaly_body(np.array([10.0, 0, 0]), level, places, out)
    np.testing.assert_allclose(out, [0.05, -0.02, 0.01])
    out = np.zeros(3)
    mag.mag_anomaly_body(np.array([10.0, 2.0, 0]), level, places, out)  # one radius away
    np.testing.assert_allclose(out, np.array([0.05, -0.02, 0.01]) * 2**-1.5)
    out = np.zeros(3)
    mag.mag_anomaly_body(np.array([10.0, 0, 0]), yaw90, places, out)  # nose east: north is body -y
    np.testing.assert_allclose(out, [-0.02, -0.05, 0.01], atol=1e-12)
    with pytest.raises(ConfigError, match="radius_m"):
        MagAnomaly(radius_m=0.0)


def test_a_scenario_anomaly_shows_in_the_magnetometer_where_the_vehicle_is():
    h = WorldConfig().airframe.hover_omega_rad_s
    here = Scenario(faults=Faults(mag_anomaly=(MagAnomaly(north_m=0.0, east_m=0.0, down_m=-5.0, radius_m=2.0,
                                                          field_ned_gauss=(0.04, 0.0, 0.0)),)))  # fmt: skip
    far = Scenario(faults=Faults(mag_anomaly=(MagAnomaly(north_m=500.0, field_ned_gauss=(0.04, 0.0, 0.0)),)))

    def mean_mag(scenario: Scenario) -> np.ndarray:
        w = World(seed=1, scenario=scenario, initial=InitialState(pos_ned_m=(0, 0, -5.0), rotor_rad_s=(h,) * 4))
        return np.mean([s.field_body_gauss for s in w.advance(0.2, [h] * 4) if isinstance(s, MagSample)], axis=0)

    d_here, d_far = mean_mag(here) - mean_mag(Scenario()), mean_mag(far) - mean_mag(Scenario())
    assert d_here[0] == pytest.approx(0.04, abs=0.004) and np.linalg.norm(d_far) < 1e-6


def test_a_dlpf_runs_at_the_physics_rate_or_the_config_says_why():
    with pytest.raises(ConfigError, match="imu.internal_rate_hz"):
        WorldConfig(physics_rate_hz=500.0, imu=ImuConfig(gyro_dlpf_hz=100.0))
    assert WorldConfig(physics_rate_hz=500.0, imu=ImuConfig(gyro_dlpf_hz=100.0, internal_rate_hz=500.0)).imu.dlpf
