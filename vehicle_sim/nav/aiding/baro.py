"""Barometric height with drift handling (estimator.md 3.5).

Model h_baro = -p_D + offset + n. The offset is zeroed on the ground at
alignment and then re-referenced slowly to the fused height while GPS height
is fused (PX4 learns the same baro bias against GNSS height); it is tracked
outside the filter state, so the 16-state model stays the paper's.
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_sim.nav.aiding.common import AidStatus, skipped, try_fuse
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.ins import SENSOR_BARO


def prepare_baro(alt_m: float, cfg: NavConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Measurement, 1-sigma and variance arrays of one sample, built once (replays reuse them)."""
    sigma = np.array([cfg.baro_noise_m])
    return np.array([alt_m]), sigma, sigma * sigma


def fuse_prepared_baro(
    filt, y: np.ndarray, sigma: np.ndarray, var: np.ndarray, offset_m: float, cfg: NavConfig, t_s: float,
    prev: AidStatus,
) -> AidStatus:
    """Try one barometer update.

    Args:
        filt: the core filter. y, sigma, var: ``prepare_baro``'s arrays.
        offset_m: baro altitude that corresponds to p_D = 0, m (the current one).
        cfg: tuning. t_s: time, s. prev: previous status.
    """
    if not math.isfinite(offset_m):
        return skipped(prev, y, var, "baro: no reference yet")
    return try_fuse(filt, SENSOR_BARO, y, sigma, np.array([offset_m]), cfg.baro_gate_sigma, t_s, prev, "baro", var)


def updated_offset_m(offset_m: float, alt_m: float, height_est_m: float, dt_s: float, cfg: NavConfig) -> float:
    """Move the baro offset toward (baro - fused height) with time constant ``baro_offset_tau_s``."""
    if cfg.baro_offset_tau_s <= 0.0:
        return offset_m
    k = min(1.0, dt_s / cfg.baro_offset_tau_s)
    return offset_m + k * ((alt_m - height_est_m) - offset_m)
