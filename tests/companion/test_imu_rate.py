"""The IMU stream's density, said when sparser than asked (vehicle_sim/companion/imu_rate.py)."""

from __future__ import annotations

import numpy as np

from vehicle_sim.companion.imu_rate import WINDOW_S, ImuRate


def test_a_50_hz_stream_with_holes_is_said_once_and_a_dense_one_again():
    r = ImuRate(250.0)
    t = np.arange(0.0, 2 * WINDOW_S + 0.1, 0.02)
    t = t[(t % 2.0) >= 0.3]  # 0.3 s holes every 2 s
    said = [x for x in map(r.observe, t) if x is not None]
    assert len(said) == 1 and said[0].startswith("imu: 4") and "250 Hz asked" in said[0]
    assert r.sparse and 40.0 < r.rate_hz < 45.0 and 0.3 < r.longest_s < 0.36
    dense = t[-1] + np.arange(1, int(2 * WINDOW_S / 0.004)) * 0.004
    said = [x for x in map(r.observe, dense) if x is not None]
    assert said == ["imu: 250 Hz of new samples again"] and not r.sparse
