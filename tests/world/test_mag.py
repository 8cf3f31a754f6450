"""Magnetometer: earth field truth at home, noise statistics, iron and disturbance terms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tests.world.allan import overlapping_adev
from vehicle_sim.samples import MagSample
from vehicle_sim.scenario import Faults, MagDisturbance, Scenario
from vehicle_sim.world.sensors.mag import MagConfig, mag_init_state, mag_measure, mag_params
from vehicle_sim.world.world import InitialState, World, WorldConfig

IDEAL = MagConfig(
    noise_std_gauss=0.0,
    hard_iron_std_gauss=0.0,
    soft_iron_diag_std=0.0,
    soft_iron_offdiag_std=0.0,
    current_coeff_gauss_per_a=0.0,
)


def _mags(world: World, t_end: float) -> list[MagSample]:
    return [s for s in world.advance(t_end, [0.0] * 4) if isinstance(s, MagSample)]


def test_level_truth_field_has_home_intensity_and_inclination():
    w = World(WorldConfig(mag=IDEAL))
    m = _mags(w, 0.5)[-1].field_body_gauss
    assert np.linalg.norm(m) == pytest.approx(0.497, abs=0.001)
    assert math.degrees(math.atan2(m[2], math.hypot(m[0], m[1]))) == pytest.approx(48.4, abs=0.1)
    assert m == pytest.approx(w.magnetic_field.field_ned_gauss, abs=1e-12)


def test_heading_east_rotates_the_horizontal_field_into_body_minus_y():
    yaw = math.radians(90.0)
    w = World(WorldConfig(mag=IDEAL), initial=InitialState(q_wxyz=(math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))))
    m = _mags(w, 0.1)[-1].field_body_gauss
    n, e, d = w.magnetic_field.field_ned_gauss
    assert m == pytest.approx([e, -n, d], abs=1e-9)


def test_white_noise_allan_deviation_matches_configured_sigma():
    cfg = MagConfig(hard_iron_std_gauss=0.0, soft_iron_diag_std=0.0, soft_iron_offdiag_std=0.0)
    s = mag_init_state(cfg, np.random.default_rng(1))
    p = mag_params(cfg)
    n = int(20 * 60 * cfg.rate_hz)
    xi = np.random.default_rng(2).standard_normal((n, 3))
    field = np.array([0.3, 0.0, 0.4])
    out = np.empty((n, 3))
    zero = np.zeros(3)
    for k in range(n):
        mag_measure(field, 0.0, zero, s, p, xi[k], out[k])
    adev = overlapping_adev(out, cfg.rate_hz, np.array([1.0]))[0]
    assert adev == pytest.approx(np.full(3, cfg.noise_std_gauss / math.sqrt(cfg.rate_hz)), rel=0.10)


def test_hard_and_soft_iron_and_motor_current_enter_as_modelled():
    cfg = MagConfig(noise_std_gauss=0.0, hard_iron_std_gauss=0.1, soft_iron_diag_std=0.03, soft_iron_offdiag_std=0.02)
    s = mag_init_state(cfg, np.random.default_rng(3))
    w_soft = s[0:9].reshape(3, 3)
    assert w_soft == pytest.approx(w_soft.T)
    out = np.empty(3)
    field = np.array([0.33, -0.03, 0.37])
    mag_measure(field, 20.0, np.zeros(3), s, mag_params(cfg), np.zeros(3), out)
    expected = w_soft @ field + s[9:12] + 20.0 * cfg.current_coeff_gauss_per_a * np.array([0.0, 0.0, 1.0])
    assert out == pytest.approx(expected, abs=1e-12)


def test_disturbance_event_steps_the_field_along_a_body_axis():
    scenario = Scenario(
        faults=Faults(mag_disturbance=(MagDisturbance(t_start_s=1.0, t_end_s=2.0, axis="x", magnitude_gauss=0.15),))
    )
    w = World(WorldConfig(mag=IDEAL), scenario=scenario)
    mags = _mags(w, 3.0)
    before = [m for m in mags if m.t_s < 1.0][-1].field_body_gauss
    during = [m for m in mags if 1.0 <= m.t_s < 2.0][-1].field_body_gauss
    after = [m for m in mags if m.t_s >= 2.0][-1].field_body_gauss
    assert during - before == pytest.approx([0.15, 0.0, 0.0], abs=1e-12)
    assert after == pytest.approx(before, abs=1e-12)
