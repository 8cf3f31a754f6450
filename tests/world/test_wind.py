"""Wind: mean, turbulence statistics and discrete gusts."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vehicle_sim.scenario import Scenario
from vehicle_sim.world.wind import GustEvent, WindConfig, dryden_parameters, gust_table, turbulence_filter, wind_step


def _series(cfg: WindConfig, n: int, dt: float = 0.001, seed: int = 0) -> np.ndarray:
    f = turbulence_filter(cfg, dt)
    k = f.a.shape[0]
    rng = np.random.default_rng(seed)
    state = np.linalg.cholesky(f.p0 + 1e-18 * np.eye(k)) @ rng.standard_normal(k) if k else np.zeros(0)
    xi = rng.standard_normal((n, max(k, 1)))
    out = np.empty((n, 3))
    gusts = gust_table(cfg)
    mean = cfg.mean_ned_mps
    for i in range(n):
        wind_step(i * dt, state, f.a, f.l, f.c, xi[i, :k], mean, gusts, out[i])
    return out


def test_mean_wind_from_the_north_east_blows_towards_the_south_west():
    w = WindConfig(mean_speed_mps=2.0, mean_from_deg=45.0)
    assert w.mean_ned_mps == pytest.approx([-math.sqrt(2.0), -math.sqrt(2.0), 0.0])
    assert _series(w, 10)[-1] == pytest.approx(w.mean_ned_mps)


def test_gauss_markov_gusts_have_the_configured_sigma_and_correlation():
    cfg = WindConfig(turbulence="gauss_markov", gm_tau_s=0.5)
    out = _series(cfg, 400_000, dt=0.005)  # 2000 s = 4000 tau
    assert out.std(axis=0) == pytest.approx([0.4, 0.4, 0.2], rel=0.06)
    lag = 100  # 0.5 s = tau
    corr = np.mean(out[:-lag, 0] * out[lag:, 0]) / out[:, 0].var()
    assert corr == pytest.approx(math.exp(-1.0), abs=0.06)


def test_dryden_parameters_match_mil_f_8785c_for_a_light_breeze():
    sigma_uv, sigma_w, length_uv, length_w = dryden_parameters(3.0, 5.0)
    assert sigma_w == pytest.approx(0.3)
    assert sigma_uv == pytest.approx(0.58, abs=0.01)
    assert length_uv == pytest.approx(37.0, abs=1.0)
    assert length_w == pytest.approx(5.0)


def test_dryden_turbulence_has_the_mil_intensities_along_the_mean_wind():
    cfg = WindConfig(mean_speed_mps=5.0, mean_from_deg=0.0, turbulence="dryden", dryden_altitude_m=2.0)
    sigma_uv, sigma_w, _, _ = dryden_parameters(cfg.dryden_w20_mps, cfg.dryden_altitude_m)
    out = _series(cfg, 300_000, dt=0.01) - cfg.mean_ned_mps
    assert out.std(axis=0) == pytest.approx([sigma_uv, sigma_uv, sigma_w], rel=0.12)


def test_one_minus_cosine_gust_peaks_at_its_amplitude_mid_event():
    cfg = WindConfig(gusts=(GustEvent(t_start_s=1.0, duration_s=2.0, amplitude_mps=1.5, from_deg=90.0),))
    out = _series(cfg, 4000)
    assert out[999] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    assert out[2000] == pytest.approx([0.0, -1.5, 0.0], abs=1e-9)
    assert out[3500] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)


def test_scenario_default_is_still_air():
    assert Scenario().wind.turbulence == "none" and Scenario().wind.mean_speed_mps == 0.0
