"""Optical flow with range finder: horizontal body velocity (docs/estimator.md 3.4).

Measured translational flow rate y = F - w_xy (MAVLink convention, body rate
removed with the sensor's gyro, else the IMU's), model
h(x) = [-v^b_y / r, v^b_x / r], v^b = R(q)^T v, r the range along the boresight.
Noise grows from ``flow_noise_min_rad_s`` at quality 255 to ``flow_noise_max_rad_s``
at quality 0 (PX4 EKF2_OF_N_MIN/MAX).
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from vehicle_sim.nav.aiding.common import AidingSource, AidStatus, skipped, try_fuse
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav import state as st
from vehicle_sim.nav.ins import SENSOR_FLOW, quat_to_euler
from vehicle_sim.samples import FlowSample


def prepare_flow(
    flow_rate_rad_s: np.ndarray, body_rate_rad_s: np.ndarray, range_m: float, quality: int,
    tilt_rad: float, cfg: NavConfig,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str | None]:
    """The state-independent part of a flow update, computed once per sample (replays reuse it).

    Args:
        flow_rate_rad_s: mean flow rate over the window, x/y (2,).
        body_rate_rad_s: mean body rate about x/y over the same window (2,).
        range_m: range along the boresight, m (negative or NaN: unknown).
        quality: 0..255. tilt_rad: estimated tilt from level. cfg: tuning.

    Returns:
        (y, sigma, var, par, skip_reason): skip_reason is None when the sample is valid.
    """
    y = np.asarray(flow_rate_rad_s, dtype=float) - np.asarray(body_rate_rad_s, dtype=float)
    q = min(max(quality, 0), 255) / 255.0
    s = cfg.flow_noise_max_rad_s - q * (cfg.flow_noise_max_rad_s - cfg.flow_noise_min_rad_s)
    sigma = np.array([s, s])
    var = sigma * sigma
    par = np.array([range_m])
    if quality < cfg.flow_min_quality:
        return y, sigma, var, par, f"flow: quality {quality} too low"
    if not (math.isfinite(range_m) and cfg.flow_min_range_m <= range_m <= cfg.flow_max_range_m):
        return y, sigma, var, par, f"flow: range {range_m:.2f} m outside the valid band"
    if max(abs(float(flow_rate_rad_s[0])), abs(float(flow_rate_rad_s[1]))) > cfg.flow_max_rate_rad_s:
        return y, sigma, var, par, "flow: rate above the sensor maximum"
    if tilt_rad > cfg.flow_max_tilt_rad:
        return y, sigma, var, par, "flow: tilt too large"
    return y, sigma, var, par, None


def fuse_prepared_flow(
    filt, prep: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, str | None], cfg: NavConfig, t_s: float,
    prev: AidStatus,
) -> AidStatus:
    """Try one flow update from ``prepare_flow``'s output.

    Args:
        filt: the core filter. prep: ``prepare_flow``'s output.
        cfg: tuning. t_s: time, s. prev: previous status.
    """
    y, sigma, var, par, skip_reason = prep
    if skip_reason is not None:
        return skipped(prev, y, var, skip_reason)
    return try_fuse(filt, SENSOR_FLOW, y, sigma, par, cfg.flow_gate_sigma, t_s, prev, "flow", var)


class FlowAiding(AidingSource):
    """Optical flow: the IMU rates a sensor without a gyro needs, and its fusion.

    Starting and continuing conditions are the same (``prepare_flow``'s skip
    reasons): quality, a range in the valid band, a rate the sensor can measure,
    a tilt the model holds at.
    """

    def __init__(self, board: dict[str, AidStatus], cfg: NavConfig) -> None:
        super().__init__("flow", board, cfg)
        self._gyro_hist: deque[tuple[float, np.ndarray]] = deque(maxlen=64)  # raw rates, for a flow sensor without gyro

    def add_imu(self, t_s: float, gyro_rad_s: np.ndarray) -> None:
        """Remember one raw IMU rate."""
        self._gyro_hist.append((t_s, gyro_rad_s))

    def prepare(self, filt, s: FlowSample, range_m: float) -> tuple:
        """The state-independent part of one sample (``range_m``: the range finder's, for a flow without one)."""
        T = s.integration_time_s
        rate = np.asarray(s.integrated_flow_rad, dtype=float) / T
        if s.integrated_gyro_rad is not None:
            body = np.asarray(s.integrated_gyro_rad, dtype=float)[:2] / T
        else:
            ws = [g for t, g in self._gyro_hist if s.t_s - T - 1e-9 <= t <= s.t_s + 1e-9]
            body = (np.mean(ws, axis=0) - filt.x[st.BG])[:2] if ws else np.zeros(2)
        rng = s.distance_m if s.distance_m >= 0.0 else range_m
        roll, pitch, _ = quat_to_euler(filt.x[st.QUAT])
        tilt = math.acos(max(-1.0, min(1.0, math.cos(roll) * math.cos(pitch))))
        return prepare_flow(rate, body, rng, s.quality, tilt, self.cfg)

    def fuse(self, filt, prep: tuple, t_s: float) -> None:
        """Try one update (also in GPS replays)."""
        self.status = fuse_prepared_flow(filt, prep, self.cfg, t_s, self.status)
