"""Downward range finder (small lidar), 20-50 Hz (docs/sensors-and-vehicle.md section 4.6).

distance = r + n, n ~ N(0, (sigma_0 + k r)^2), with r the true range along body
+z to flat ground. Outside [min, max] the reading is clamped to the limit and
flagged invalid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from vehicle_sim.world.config import check

N_NOISE = 1
P_SIG0, P_SIGK, P_MIN, P_MAX = 0, 1, 2, 3
N_PARAMS = 4


@dataclass(frozen=True, slots=True)
class RangeFinderConfig:
    """Range-finder model.

    Attributes:
        rate_hz: output rate.
        min_distance_m, max_distance_m: valid range, m.
        noise_std_m: constant part of the noise sigma, m.
        noise_range_fraction: range-proportional part of the noise sigma.
    """

    rate_hz: float = 50.0
    min_distance_m: float = 0.1
    max_distance_m: float = 15.0
    noise_std_m: float = 0.02
    noise_range_fraction: float = 0.01

    def __post_init__(self) -> None:
        check(self.rate_hz > 0.0, "rate_hz", f"must be > 0, got {self.rate_hz}")
        check(self.min_distance_m >= 0.0, "min_distance_m", "must be >= 0")
        check(self.max_distance_m > self.min_distance_m, "max_distance_m", "must be > min_distance_m")
        check(self.noise_std_m >= 0.0, "noise_std_m", "must be >= 0")
        check(self.noise_range_fraction >= 0.0, "noise_range_fraction", "must be >= 0")


def range_params(cfg: RangeFinderConfig) -> np.ndarray:
    """Pack the constants for `range_measure`."""
    return np.array([cfg.noise_std_m, cfg.noise_range_fraction, cfg.min_distance_m, cfg.max_distance_m])


@numba.njit(cache=True, error_model="numpy")
def range_measure(true_range_m: float, p: np.ndarray, xi: np.ndarray) -> tuple[float, bool]:
    """One reading from the true boresight range: (distance_m, valid)."""
    if true_range_m < p[P_MIN]:
        return p[P_MIN], False
    if true_range_m > p[P_MAX]:
        return p[P_MAX], False
    d = true_range_m + (p[P_SIG0] + p[P_SIGK] * true_range_m) * xi[0]
    return min(max(d, p[P_MIN]), p[P_MAX]), True
