"""The time update's noise: IMU sigmas and the additive process-noise factor of one window (2.3).

Built once per window length and cached (the live IMU runs at one dt, GPS
replays at a few merged ones): discrete std = density / sqrt(dt) for the IMU,
density * sqrt(dt) for the random walks (biases, optional position, yaw).
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_sim.nav import state as st
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.core import xi
from vehicle_sim.nav.datum import gps_bias_drift_m_rthz
from vehicle_sim.nav.ins import norm


class ProcessNoise:
    """The cached noise factors of one attitude mode.

    Args:
        cfg: tuning. mode: ``state.MODE_*``.
    """

    def __init__(self, cfg: NavConfig, mode: int) -> None:
        self.cfg = cfg
        self.mode = mode
        self._cache: dict[float, tuple[np.ndarray, np.ndarray, int]] = {}

    def factors(self, dt: float) -> tuple[np.ndarray, np.ndarray, int]:
        """(IMU noise sigma (6,), process-noise factor Sq (n, m), column of the yaw random walk)."""
        cached = self._cache.get(dt)
        if cached is not None:
            return cached
        c = self.cfg
        sigma = np.concatenate([np.full(3, c.accel_noise_mps2_rthz), np.full(3, c.gyro_noise_rad_s_rthz)])
        sigma = sigma / math.sqrt(dt)
        n = st.n_err(self.mode)
        blocks = st.err_blocks(self.mode)
        cols = [(blocks["ba"].start + i, c.accel_bias_rw_mps3_rthz * math.sqrt(dt)) for i in range(3)]
        cols += [(blocks["bg"].start + i, c.gyro_bias_rw_rad_s2_rthz * math.sqrt(dt)) for i in range(3)]
        rt = math.sqrt(dt)
        # The GPS bias drift is a horizontal position random walk relative to the datum.
        pos_rw_h = math.hypot(c.pos_rw_horiz_m_rthz, gps_bias_drift_m_rthz(c.gps_pos_bias_std_horiz_m,
                                                                           c.gps_pos_bias_tau_s))
        cols += [(blocks["pos"].start + i, pos_rw_h * rt) for i in range(2)]
        cols += [(blocks["pos"].start + 2, c.pos_rw_vert_m_rthz * rt)]
        Sq_cols = [(row, s) for row, s in cols if s > 0.0]
        Sq = np.zeros((n, len(Sq_cols) + 1))
        for j, (row, s) in enumerate(Sq_cols):
            Sq[row, j] = s
        # Yaw random walk: the body-frame vector whose rotation is about NED down.
        yaw_col = np.zeros(n)
        yaw_col[blocks["att"].start + 2] = 1.0  # additive16: replaced per step in `step`
        Sq[:, -1] = c.yaw_rw_rad_rthz * rt * yaw_col
        if self.mode == st.MODE_ADDITIVE16:
            extra = np.zeros((n, 4))
            extra[st.QUAT, :] = c.quat_noise_additive16 * np.eye(4)
            Sq = np.hstack([Sq, extra])
        if len(self._cache) > 16:
            self._cache.clear()
        self._cache[dt] = (sigma, Sq, len(Sq_cols))
        return sigma, Sq, len(Sq_cols)

    def step(self, dt: float, q_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """IMU noise and additive process-noise factor of one window at attitude q."""
        sigma, Sq, i_yaw = self.factors(dt)
        if self.mode == st.MODE_ADDITIVE16:
            q = q_wxyz / norm(q_wxyz)
            Sq[st.QUAT, i_yaw] = 0.5 * xi(q)[:, 2] * self.cfg.yaw_rw_rad_rthz * math.sqrt(dt)
        return sigma, Sq
