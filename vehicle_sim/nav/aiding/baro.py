"""Barometric height with drift handling (docs/estimator.md 3.5).

Model h_baro = -p_D + offset + n. The offset is zeroed on the ground at
alignment and then re-referenced slowly to the fused height while GPS height
is fused (PX4 learns the same baro bias against GNSS height); it is tracked
outside the filter state, so the 16-state model stays the paper's.
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_sim.nav.aiding.common import AidingSource, AidStatus, skipped, try_fuse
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


class BaroAiding(AidingSource):
    """The barometer: its datum (the offset) and its fusion.

    Starting condition: a datum, from the mean of the last 50 samples before
    alignment or, without any, the first sample after it. A reset of the
    estimate's height (GPS) leaves the datum alone: the barometer still measures
    the same altitude, so it fuses again at once and pulls the estimate with GPS.
    """

    def __init__(self, board: dict[str, AidStatus], cfg: NavConfig) -> None:
        super().__init__("baro", board, cfg)
        self.offset_m = float("nan")  # baro altitude at p_D = 0
        self._before_alignment_m: list[float] = []
        self._last_alt_m = float("nan")

    def starting_conditions_passing(self) -> bool:
        """A datum to measure the height against."""
        return math.isfinite(self.offset_m)

    def add_before_alignment(self, alt_m: float) -> None:
        """Keep a sample (the last 100) for the datum at alignment."""
        self._before_alignment_m.append(alt_m)
        del self._before_alignment_m[:-100]

    def on_alignment(self) -> None:
        """Zero the height at the alignment: the datum is the mean of the last samples."""
        if self._before_alignment_m:
            self.offset_m = float(np.mean(self._before_alignment_m[-50:]))

    def prepare(self, alt_m: float, down_m: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The state-independent part of one sample; the first one sets a missing datum."""
        if not self.starting_conditions_passing():
            self.offset_m = alt_m + down_m
        self._last_alt_m = alt_m
        return prepare_baro(alt_m, self.cfg)

    def fuse(self, filt, prep: tuple[np.ndarray, np.ndarray, np.ndarray], t_s: float) -> None:
        """Try one update against the current datum (also in GPS replays)."""
        self.status = fuse_prepared_baro(filt, *prep, self.offset_m, self.cfg, t_s, self.status)

    def learn_datum(self, alt_m: float, height_est_m: float, gps_height_fused: bool) -> None:
        """Re-reference the datum slowly to the fused height while GPS height is fused."""
        if gps_height_fused:
            self.offset_m = updated_offset_m(self.offset_m, alt_m, height_est_m, 0.02, self.cfg)

    def agrees_against_estimate(self, down_m: float, std_m: float) -> bool:
        """The baro is rejected, and its latest height agrees with a GPS down position of 1-sigma ``std_m``.

        Agreement: within ``gps_pos_gate_sigma`` of their combined noise.
        """
        if not (self.status.rejected and math.isfinite(self._last_alt_m)):
            return False
        combined_m = math.hypot(float(std_m), self.cfg.baro_noise_m)
        return abs((self.offset_m - self._last_alt_m) - float(down_m)) <= self.cfg.gps_pos_gate_sigma * combined_m
