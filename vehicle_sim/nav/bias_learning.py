"""When the accelerometer bias may be learned (EKF2's accelerometer-bias inhibition; issue #14).

The horizontal accelerometer bias is seen only through the tilt against
horizontal aiding. Learned while the vehicle accelerates hard or turns fast,
just after it leaves the ground, or with no horizontal aiding at all, it soaks
up errors that are not bias (vibration rectification, scale factor, the
heading's cross-covariance with yaw), and a wrong horizontal bias is a steady
tilt error for the rest of the flight. While learning is inhibited the
estimator sets ``FilterCore.gain_hold``: every update's gain rows for those
bias states are zero, and the covariance stays exact for that gain (Joseph
form, Joseph-QR), so the bias keeps its uncertainty for when learning resumes.
Thresholds are ``NavConfig.accel_bias_learn_*`` (noise profile figures).
"""

from __future__ import annotations

import numpy as np

from vehicle_sim.nav import state as st
from vehicle_sim.nav.aiding.common import on_ground
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.ins import norm


class AccelBiasLearning:
    """Decides, per IMU sample, which accelerometer-bias states updates may move.

    Args:
        cfg: tuning. mode: ``state.MODE_*`` (the layout of the hold maps).
    """

    def __init__(self, cfg: NavConfig, mode: int) -> None:
        self.cfg = cfg
        ba = st.err_blocks(mode)["ba"]
        keep = np.ones(st.n_err(mode))
        keep[ba] = 0.0
        self._hold_all = np.diag(keep)
        keep[ba.start + 2] = 1.0  # the body-z bias stays observable through baro and GPS height
        self._hold_horizontal = np.diag(keep)
        self._last_on_ground_s: float | None = None
        self.reason = ""

    def hold(self, t_s: float, x: np.ndarray, accel_lp_mps2: np.ndarray, gyro_lp_rad_s: np.ndarray,
             horizontally_aided: bool) -> np.ndarray | None:
        """The gain hold for now (None: learn every bias state); ``reason`` says why it holds.

        Args:
            t_s: time, s. x: the nominal state.
            accel_lp_mps2, gyro_lp_rad_s: the low-passed IMU signals.
            horizontally_aided: GPS or flow fused within the no-aid timeout.
        """
        c = self.cfg
        if not c.accel_bias_learn_inhibit:
            return None
        grounded = on_ground(x, accel_lp_mps2, gyro_lp_rad_s, c.align_gyro_tol_rad_s)
        if grounded:
            self._last_on_ground_s = t_s
        f = float(norm(accel_lp_mps2))
        w = float(norm(gyro_lp_rad_s - x[st.BG]))
        if f > c.accel_bias_learn_accel_lim_mps2:
            self.reason = f"accel bias: not learned, |f| {f:.1f} m/s^2 > {c.accel_bias_learn_accel_lim_mps2}"
            return self._hold_all
        if w > c.accel_bias_learn_gyro_lim_rad_s:
            self.reason = f"accel bias: not learned, |w| {w:.2f} rad/s > {c.accel_bias_learn_gyro_lim_rad_s}"
            return self._hold_all
        if (not grounded and self._last_on_ground_s is not None
                and t_s - self._last_on_ground_s < c.accel_bias_learn_takeoff_s):
            self.reason = "accel bias: not learned just after takeoff"
            return self._hold_all
        if not horizontally_aided:
            self.reason = "accel bias: horizontal axes not learned without horizontal aiding"
            return self._hold_horizontal
        self.reason = ""
        return None
