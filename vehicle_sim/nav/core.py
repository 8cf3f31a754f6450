"""The filter-core protocol the aiding code is written against, and its error15-layout resets.

``ins.InsSrcdkf`` (the SR-CDKF) and ``ekf.InsEkf`` (the EKF baseline) both implement
``FilterCore``: a nominal state, a covariance in the error space of their attitude
mode, time updates, measurement candidates, gated updates and snapshots. Aiding
sources and resets use only this, so they are written once for both filters.
Resets edit the covariance in the error15 layout (p, v, dtheta, b_a, b_g);
``covariance15`` / ``set_covariance15`` map it from and to additive16 (2.2).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from vehicle_sim.nav import state as st
from vehicle_sim.nav.ins import UpdateCandidate, norm


class FilterCore(Protocol):
    """What the estimator and the aiding sources need of a core filter."""

    kind: str
    mode: int
    x: np.ndarray
    gain_hold: np.ndarray | None  # states no update may move for now (``ins.held_gain_map``)

    def covariance(self) -> np.ndarray: ...

    def set_covariance(self, P: np.ndarray) -> None: ...

    def pos_variances(self) -> np.ndarray: ...

    def predict(self, gyro: np.ndarray, accel: np.ndarray, dt: float, sigma_noise: np.ndarray,
                Sq: np.ndarray) -> None: ...

    def predict_run(self, gyro: np.ndarray, accel: np.ndarray, dt: np.ndarray, sigma_noise: np.ndarray,
                    Sq: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]: ...

    def candidate(self, sensor: int, y: np.ndarray, sigma_y: np.ndarray, par: np.ndarray,
                  gain_map: np.ndarray | None = None) -> UpdateCandidate: ...

    def gated_update(
        self, sensor: int, y: np.ndarray, sigma_y: np.ndarray, par: np.ndarray, var: np.ndarray,
        gate_sigma: float, gain_map: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, int]: ...

    def commit(self, c: UpdateCandidate) -> None: ...

    def snapshot(self) -> tuple[np.ndarray, np.ndarray]: ...

    def restore(self, snap: tuple[np.ndarray, np.ndarray]) -> None: ...

    def health(self, accel_limit: float, gyro_limit: float) -> int: ...

    def imu_tick(self, gyro: np.ndarray, accel: np.ndarray, dt: float, sigma_noise: np.ndarray, Sq: np.ndarray,
                 lowpass: tuple[np.ndarray, np.ndarray, np.ndarray], k_lp: float, accel_limit: float,
                 gyro_limit: float) -> int: ...


def covariance15(filt: FilterCore) -> np.ndarray:
    """The filter's own covariance in the error15 layout (what resets edit).

    In additive16 the quaternion block is mapped with P_theta = 4 Xi^T P_q Xi (2.2).
    """
    P = filt.covariance()
    if filt.mode == st.MODE_ERROR15:
        return P
    T = map15_to16(filt.x[st.QUAT])
    # P_theta = 4 Xi^T P_q Xi: the pseudo-inverse of 1/2 Xi is 2 Xi^T for unit q.
    Tinv = T.T.copy()
    Tinv[st.E_ATT, st.QUAT] *= 4.0
    return Tinv @ P @ Tinv.T


def set_covariance15(filt: FilterCore, P15: np.ndarray) -> None:
    """Set the filter covariance from an error15-layout matrix."""
    P15 = 0.5 * (P15 + P15.T)
    filt.set_covariance(to_mode(P15, filt.x[st.QUAT], filt.mode))


def to_mode(P15: np.ndarray, q_wxyz: np.ndarray, mode: int) -> np.ndarray:
    """An error15 covariance in the error space of ``mode`` (at attitude q for additive16)."""
    if mode == st.MODE_ERROR15:
        return P15
    T = map15_to16(q_wxyz)
    return T @ P15 @ T.T + 1e-12 * np.eye(st.N_STATES)


def map15_to16(q_wxyz: np.ndarray) -> np.ndarray:
    """(16, 15) map of an error15 perturbation to additive16: dq = 1/2 Xi(q) dtheta (2.2)."""
    q = q_wxyz / norm(q_wxyz)
    T = np.zeros((st.N_STATES, st.N_ERR15))
    for full, err in ((st.POS, st.E_POS), (st.VEL, st.E_VEL), (st.BA, st.E_BA), (st.BG, st.E_BG)):
        T[full, err] = np.eye(3)
    T[st.QUAT, st.E_ATT] = 0.5 * xi(q)
    return T


def xi(q: np.ndarray) -> np.ndarray:
    """Xi(q) (4, 3): q (x) [0, w] = Xi(q) w (2.2)."""
    w, x, y, z = q
    return np.array([[-x, -y, -z], [w, -z, y], [z, w, -x], [-y, x, w]])
