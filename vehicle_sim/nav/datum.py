"""Datum errors the 16 states cannot separate, as consider covariance (README, NEES).

The filter's position follows the GPS, so it inherits the receiver's slow
Gauss-Markov bias b (sigma_b, tau); its height is the baro referenced to the
origin fix's GPS height; its in-flight yaw is the magnetometer's, offset by the
residual field after calibration; its accelerometer bias is the effective one,
which differs from the additive bias by the scale/misalignment error times the
specific force. No measurement of the paper's model separates these, so a
Schmidt (consider) filter would leave the estimate unchanged and add their
covariance: ``covariance() = P_filter + P_datum``. Inside the filter the GPS is
the white part of its error and the bias's drift is a position random walk.
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_sim.nav import state as st
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.ins import GRAVITY_MPS2, quat_to_dcm


def gps_bias_drift_m_rthz(bias_std_m: float, tau_s: float) -> float:
    """Random-walk density of a Gauss-Markov bias over times << tau: sqrt(2 sigma^2 / tau), m/sqrt(s)."""
    return math.sqrt(2.0 * bias_std_m * bias_std_m / tau_s)


def gps_white_std_m(reported_std_m: float, bias_std_m: float, floor_m: float) -> float:
    """The white part of a reported GPS accuracy (eph or sacc-like total minus the bias), floored, m."""
    return max(math.sqrt(max(reported_std_m * reported_std_m - bias_std_m * bias_std_m, 0.0)), floor_m)


def gps_datum_variances_m2(cfg: NavConfig) -> np.ndarray:
    """Variances of the GPS bias the position inherits, N/E/D, m^2 (3,)."""
    h, v = cfg.gps_pos_bias_std_horiz_m, cfg.gps_pos_bias_std_vert_m
    return np.array([h * h, h * h, v * v])


def datum_covariance15(cfg: NavConfig, q_wxyz: np.ndarray, field_ref_ned: np.ndarray | None) -> np.ndarray:
    """Consider covariance of the datum errors in the error15 layout (15, 15).

    Args:
        cfg: tuning (the sensor-class datum figures).
        q_wxyz: current attitude (4,).
        field_ref_ned: the magnetometer reference field, G (3,), or None before alignment.
    """
    P = np.zeros((st.N_ERR15, st.N_ERR15))
    P[st.E_POS, st.E_POS] = np.diag(gps_datum_variances_m2(cfg))
    R = np.empty((3, 3))
    quat_to_dcm(np.asarray(q_wxyz, dtype=float), R)
    down_b = R[2]  # NED down in body axes: the error15 yaw direction
    if field_ref_ned is not None:
        b_h = math.hypot(field_ref_ned[0], field_ref_ned[1])
        if b_h > 0.0:
            yaw_std = cfg.mag_residual_gauss / b_h
            P[st.E_ATT, st.E_ATT] = yaw_std * yaw_std * np.outer(down_b, down_b)
    # Hover specific force in body axes; scale errors act along it, misalignment across it.
    f2 = (GRAVITY_MPS2 * down_b) ** 2
    s2, m2 = cfg.accel_scale_std**2, cfg.accel_misalignment_std**2
    P[st.E_BA, st.E_BA] = np.diag(s2 * f2 + m2 * (f2.sum() - f2))
    return P
