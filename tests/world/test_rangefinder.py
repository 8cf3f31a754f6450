"""Range finder: noise model, limits and validity."""

from __future__ import annotations

import numpy as np
import pytest

from vehicle_sim.samples import RangeSample
from vehicle_sim.world.sensors.rangefinder import RangeFinderConfig, range_measure, range_params
from vehicle_sim.world.world import InitialState, World, WorldConfig


def test_noise_sigma_grows_with_range():
    cfg = RangeFinderConfig()
    p = range_params(cfg)
    rng = np.random.default_rng(0)
    for r in (1.0, 10.0):
        d = np.array([range_measure(r, p, rng.standard_normal(1))[0] for _ in range(20000)])
        assert d.mean() == pytest.approx(r, abs=0.002)
        assert d.std() == pytest.approx(cfg.noise_std_m + cfg.noise_range_fraction * r, rel=0.05)


def test_outside_the_limits_reads_the_limit_and_invalid():
    p = range_params(RangeFinderConfig())
    assert range_measure(0.05, p, np.zeros(1)) == (0.1, False)
    assert range_measure(20.0, p, np.zeros(1)) == (15.0, False)
    assert range_measure(5.0, p, np.zeros(1)) == (5.0, True)


def test_world_range_on_the_ground_is_the_cg_height_and_valid():
    cfg = WorldConfig(range_finder=RangeFinderConfig(noise_std_m=0.0, noise_range_fraction=0.0))
    w = World(cfg)
    ranges = [s for s in w.advance(0.2, [0.0] * 4) if isinstance(s, RangeSample)]
    assert len(ranges) == 10
    assert all(s.valid and s.distance_m == pytest.approx(cfg.airframe.cg_height_m) for s in ranges)
    high = World(cfg, initial=InitialState(pos_ned_m=(0.0, 0.0, -30.0)))
    assert not [s for s in high.advance(0.1, [0.0] * 4) if isinstance(s, RangeSample)][-1].valid
