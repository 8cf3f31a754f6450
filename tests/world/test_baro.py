"""Barometer: noise, random-walk drift, ground effect and spikes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.world.allan import overlapping_adev
from vehicle_sim.samples import BaroSample
from vehicle_sim.scenario import BaroSpike, Faults, Scenario
from vehicle_sim.world.sensors.baro import BaroConfig, baro_init_state, baro_measure, baro_params, pressure_pa
from vehicle_sim.world.world import InitialState, World, WorldConfig


def _series(cfg: BaroConfig, n: int, seed: int) -> np.ndarray:
    s = baro_init_state(cfg, np.random.default_rng(seed))
    p = baro_params(cfg)
    xi = np.random.default_rng(seed + 100).standard_normal((n, 2))
    return np.array([baro_measure(0.0, 10.0, 1.0, 0.0, s, p, xi[k]) for k in range(n)])


def test_white_noise_allan_deviation_matches_configured_sigma():
    cfg = BaroConfig(drift_rw_m_per_sqrt_s=0.0, offset_std_m=0.0)
    alt = _series(cfg, int(20 * 60 * cfg.rate_hz), 1)
    adev = overlapping_adev(alt, cfg.rate_hz, np.array([1.0]))[0]
    assert adev == pytest.approx(cfg.noise_std_m / math.sqrt(cfg.rate_hz), rel=0.10)


def test_drift_random_walk_grows_as_k_sqrt_t():
    cfg = BaroConfig(noise_std_m=0.0, offset_std_m=0.0, drift_rw_m_per_sqrt_s=0.015)
    n_runs, t_s = 400, 60.0
    n = int(t_s * cfg.rate_hz)
    finals = np.array([_series(cfg, n, seed)[-1] for seed in range(n_runs)])
    assert finals.std() == pytest.approx(cfg.drift_rw_m_per_sqrt_s * math.sqrt(t_s), rel=0.15)


def test_ground_effect_reads_low_near_the_ground_only_with_thrust():
    cfg = BaroConfig(noise_std_m=0.0, offset_std_m=0.0, drift_rw_m_per_sqrt_s=0.0, ground_effect_m=1.0)
    s = baro_init_state(cfg, np.random.default_rng(0))
    p = baro_params(cfg)
    zero = np.zeros(2)
    assert baro_measure(20.0, 0.0, 1.0, 0.0, s, p, zero) == pytest.approx(19.0)
    assert baro_measure(20.0, 0.25, 1.0, 0.0, s, p, zero) == pytest.approx(19.5)
    assert baro_measure(20.0, 0.0, 0.0, 0.0, s, p, zero) == pytest.approx(20.0)
    assert baro_measure(20.0, 1.0, 1.0, 0.0, s, p, zero) == pytest.approx(20.0)


def test_pressure_follows_the_isa_troposphere():
    assert pressure_pa(0.0) == pytest.approx(101325.0)
    assert pressure_pa(1000.0) == pytest.approx(89874.6, rel=1e-4)


def test_world_baro_reads_home_altitude_plus_height_and_applies_spikes():
    cfg = WorldConfig(baro=BaroConfig(noise_std_m=0.0, offset_std_m=0.0, drift_rw_m_per_sqrt_s=0.0))
    scenario = Scenario(faults=Faults(baro_spike=(BaroSpike(t_s=1.0, duration_s=0.5, magnitude_m=5.0),)))
    hover = cfg.airframe.hover_omega_rad_s
    w = World(cfg, scenario=scenario, initial=InitialState(pos_ned_m=(0.0, 0.0, -5.0), rotor_rad_s=(hover,) * 4))
    baros = [s for s in w.advance(2.0, [hover] * 4) if isinstance(s, BaroSample)]
    assert len(baros) == 100
    expected = w.home.alt_amsl_m + 5.0
    for b in baros:
        spike = 5.0 if 1.0 <= b.t_s < 1.5 else 0.0
        assert b.alt_m == pytest.approx(expected + spike, abs=1e-9)
