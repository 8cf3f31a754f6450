"""Accelerometer gravity attitude update, gated on quasi-static flight (docs/estimator.md 3.1).

Model f = R(q)^T [0, 0, -g] + b_a + n. Fused only while the low-pass-filtered
signals satisfy | |f| - g | < sigma_a, |w| < sigma_g and |dw/dt| < sigma_w
(the seed's thresholds; parameters in ``NavConfig``). ``accel_mode`` chooses
the paper's always-on gating, PX4's "only without horizontal aiding", or off.
"""

from __future__ import annotations

import numpy as np

from vehicle_sim.nav.aiding.common import AidingSource, AidStatus, skipped, try_fuse
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.ins import GRAVITY_MPS2, SENSOR_ACCEL, norm

_NO_PAR = np.zeros(1)


def prepare_accel(
    accel_lp_mps2: np.ndarray, gyro_lp_norm_rad_s: float, gyro_rate_lp_norm_rad_s2: float,
    horizontally_aided: bool, hold_reason: str | None, cfg: NavConfig,
) -> tuple[np.ndarray, np.ndarray, str | None]:
    """The state-independent part of a gravity update, computed once (replays reuse it).

    Args:
        accel_lp_mps2: low-pass specific force, FRD (3,).
        gyro_lp_norm_rad_s: |low-pass body rate|.
        gyro_rate_lp_norm_rad_s2: |low-pass angular acceleration|.
        horizontally_aided: GPS or flow fused within the no-aid timeout.
        hold_reason: why the update is held now (after an impact, moving before the heading
            is known), None when it is not.
        cfg: tuning.

    Returns:
        (y, var, skip_reason): skip_reason is None when the gating passes.
    """
    var = np.full(3, cfg.accel_noise_mps2**2)
    if cfg.accel_mode == "off":
        return accel_lp_mps2, var, "accel: disabled"
    if cfg.accel_mode == "unaided" and horizontally_aided:
        return accel_lp_mps2, var, "accel: off while horizontally aided"
    if hold_reason is not None:
        return accel_lp_mps2, var, hold_reason
    static_ok = abs(float(norm(accel_lp_mps2)) - GRAVITY_MPS2) < cfg.accel_sigma_a_mps2
    rate_ok = gyro_lp_norm_rad_s < cfg.accel_sigma_g_rad_s
    rate_rate_ok = gyro_rate_lp_norm_rad_s2 < cfg.accel_sigma_w_rad_s2
    if not (static_ok and rate_ok and rate_rate_ok):
        return accel_lp_mps2, var, "accel: not quasi-static, skipped"
    return accel_lp_mps2, var, None


def fuse_prepared_accel(
    filt, prep: tuple[np.ndarray, np.ndarray, str | None], cfg: NavConfig, t_s: float, prev: AidStatus,
) -> AidStatus:
    """Try one gravity update from ``prepare_accel``'s output.

    Args:
        filt: the core filter. prep: ``prepare_accel``'s output.
        cfg: tuning. t_s: time, s. prev: previous status.
    """
    y, var, skip_reason = prep
    if skip_reason is not None:
        return skipped(prev, y, var, skip_reason)
    sigma = np.full(3, cfg.accel_noise_mps2)
    return try_fuse(filt, SENSOR_ACCEL, y, sigma, _NO_PAR, cfg.accel_gate_sigma, t_s, prev, "accel")


class AccelAiding(AidingSource):
    """The gravity update: its rate (``accel_period_s``) and its gating (``prepare_accel``).

    Continuing conditions: the quasi-static tests on the low-passed signals, no
    recent impact, and the ``accel_mode`` choice.
    """

    def __init__(self, board: dict[str, AidStatus], cfg: NavConfig) -> None:
        super().__init__("accel", board, cfg)
        self._next_t_s = 0.0

    def due(self, t_s: float) -> bool:
        """True once per ``accel_period_s``."""
        if t_s < self._next_t_s:
            return False
        self._next_t_s = t_s + self.cfg.accel_period_s
        return True

    def fuse(self, filt, prep: tuple[np.ndarray, np.ndarray, str | None], t_s: float) -> None:
        """Try one update from ``prepare_accel``'s output (also in GPS replays)."""
        self.status = fuse_prepared_accel(filt, prep, self.cfg, t_s, self.status)
