"""EKF baseline on the same INS model and measurement set (docs/estimator.md 5).

Error-state (error15) EKF with analytic Jacobians (Sola 2017): the nominal state
propagates with ``ins.ins_step``; the error covariance ``P`` (15, 15) with
F = I + Fc dt, where the non-zero blocks of Fc are

    d(dp)/d(dv) = I,   d(dv)/d(dtheta) = -R [a]x,   d(dv)/d(db_a) = -R,
    d(dtheta)/d(dtheta) = -[w]x,   d(dtheta)/d(db_g) = -I,

(plus dt/2 of the velocity rows on position, from the trapezoidal step),

and Q_d = diag(sigma_a^2 dt^2 I, sigma_g^2 dt^2 I) on velocity/attitude (isotropic,
so R drops out) plus the additive bias factor Sq Sq^T. Updates use the Joseph
form (I - KH) P (I - KH)^T + K R K^T. Only the core filter differs from the
SR-CDKF: gating, buffer and resets are shared (``estimator.py``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vehicle_sim.nav import state as st
from vehicle_sim.nav.ins import (
    GATE_FUSE,
    GRAVITY_MPS2,
    HEALTH_BIAS_LIMIT,
    HEALTH_NONFINITE,
    HEALTH_OK,
    SENSOR_ACCEL,
    SENSOR_BARO,
    SENSOR_FLOW,
    SENSOR_GPS_P,
    SENSOR_GPS_PH,
    SENSOR_GPS_PH_V,
    SENSOR_GPS_PV,
    SENSOR_GPS_V,
    SENSOR_HEADING,
    SENSOR_MAG,
    UpdateCandidate,
    biases_within,
    boxplus,
    gate,
    held_gain_map,
    ins_step,
    lowpass_step,
    observe,
    quat_to_dcm,
    wrap_pi,
)

_IP, _IV, _IA, _IBA, _IBG = 0, 3, st.IE_ATT, st.IE_BA, st.IE_BG


@njit(cache=True, error_model="numpy")
def _skew_into(M: np.ndarray, r0: int, c0: int, v0: float, v1: float, v2: float, k: float) -> None:
    """M[r0:r0+3, c0:c0+3] += k [v]x."""
    M[r0, c0 + 1] += -k * v2
    M[r0, c0 + 2] += k * v1
    M[r0 + 1, c0] += k * v2
    M[r0 + 1, c0 + 2] += -k * v0
    M[r0 + 2, c0] += -k * v1
    M[r0 + 2, c0 + 1] += k * v0


@njit(cache=True, error_model="numpy")
def process_jacobian(x: np.ndarray, gyro: np.ndarray, accel: np.ndarray, dt: float) -> np.ndarray:
    """Discrete error-state transition F = I + Fc dt (15, 15)."""
    R = np.empty((3, 3))
    quat_to_dcm(x[st.I_QUAT : st.I_QUAT + 4], R)
    a = accel - x[st.BA]
    w = gyro - x[st.BG]
    F = np.eye(st.N_ERR15)
    for i in range(3):
        F[_IP + i, _IV + i] = dt
        F[_IA + i, _IBG + i] = -dt
        for j in range(3):
            F[_IV + i, _IBA + j] = -R[i, j] * dt
    # -R [a]x: column j of [a]x is a x e_j.
    ax = np.zeros((3, 3))
    _skew_into(ax, 0, 0, a[0], a[1], a[2], 1.0)
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for k in range(3):
                acc += R[i, k] * ax[k, j]
            F[_IV + i, _IA + j] = -acc * dt
    _skew_into(F, _IA, _IA, w[0], w[1], w[2], -dt)
    # Trapezoidal position: p+ = p + (v + v+) dt / 2 adds dt/2 of the velocity rows.
    for i in range(3):
        for j in range(3):
            F[_IP + i, _IA + j] = 0.5 * dt * F[_IV + i, _IA + j]
            F[_IP + i, _IBA + j] = 0.5 * dt * F[_IV + i, _IBA + j]
    return F


@njit(cache=True, error_model="numpy")
def ekf_predict(
    x: np.ndarray, P: np.ndarray, gyro: np.ndarray, accel: np.ndarray, dt: float,
    sigma_noise: np.ndarray, Sq: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """EKF time update (5.1): x+ = f(x), P+ = F P F^T + Q_d."""
    F = process_jacobian(x, gyro, accel, dt)
    x_new = np.empty(st.N_STATES)
    ins_step(x, np.zeros(st.N_NOISE), gyro, accel, dt, x_new)
    P_new = F @ P @ F.T + Sq @ Sq.T
    for i in range(3):
        P_new[_IV + i, _IV + i] += (sigma_noise[i] * dt) ** 2
        P_new[_IA + i, _IA + i] += (sigma_noise[3 + i] * dt) ** 2
    return x_new, 0.5 * (P_new + P_new.T)


@njit(cache=True, error_model="numpy")
def ekf_predict_run(
    x: np.ndarray, P: np.ndarray, gyro: np.ndarray, accel: np.ndarray, dt: np.ndarray, sigma_noise: np.ndarray,
    Sq: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``ekf_predict`` over k consecutive IMU windows in one call; (xs (k, 16), Ps (k, 15, 15))."""
    k = gyro.shape[0]
    xs = np.empty((k, x.shape[0]))
    Ps = np.empty((k, P.shape[0], P.shape[1]))
    for i in range(k):
        x, P = ekf_predict(x, P, gyro[i], accel[i], dt[i], sigma_noise[i], Sq[i])
        xs[i] = x
        Ps[i] = P
    return xs, Ps


@njit(cache=True, error_model="numpy")
def measurement_jacobian(sensor: int, x: np.ndarray, par: np.ndarray, ny: int) -> np.ndarray:
    """Analytic H (ny, 15) of ``ins.observe`` w.r.t. the error15 state (5.2)."""
    H = np.zeros((ny, st.N_ERR15))
    if sensor == SENSOR_GPS_PV or sensor == SENSOR_GPS_P:
        for i in range(3):
            H[i, _IP + i] = 1.0
        if sensor == SENSOR_GPS_PV:
            for i in range(3):
                H[3 + i, _IV + i] = 1.0
        return H
    if sensor == SENSOR_GPS_V:
        for i in range(3):
            H[i, _IV + i] = 1.0
        return H
    if sensor == SENSOR_GPS_PH_V or sensor == SENSOR_GPS_PH:
        H[0, _IP] = 1.0
        H[1, _IP + 1] = 1.0
        if sensor == SENSOR_GPS_PH_V:
            for i in range(3):
                H[2 + i, _IV + i] = 1.0
        return H
    if sensor == SENSOR_BARO:
        H[0, _IP + 2] = -1.0
        return H
    R = np.empty((3, 3))
    quat_to_dcm(x[st.I_QUAT : st.I_QUAT + 4], R)
    if sensor == SENSOR_HEADING:
        den = R[0, 0] ** 2 + R[1, 0] ** 2
        H[0, _IA + 1] = (R[1, 0] * R[0, 2] - R[0, 0] * R[1, 2]) / den
        H[0, _IA + 2] = (R[0, 0] * R[1, 1] - R[1, 0] * R[0, 1]) / den
        return H
    if sensor == SENSOR_ACCEL or sensor == SENSOR_MAG:
        # d(R^T u)/d(dtheta) = [R^T u]x for q = q_hat (x) Exp(dtheta).
        u = np.zeros(3)
        if sensor == SENSOR_ACCEL:
            u[2] = -GRAVITY_MPS2
        else:
            u[:] = par[:3]
        b = R.T @ u
        _skew_into(H, 0, _IA, b[0], b[1], b[2], 1.0)
        if sensor == SENSOR_ACCEL:
            for i in range(3):
                H[i, _IBA + i] = 1.0
        return H
    if sensor == SENSOR_FLOW:
        # h = T v_b, v_b = R^T v: dh/dv = T R^T, dh/d(dtheta) = T [v_b]x.
        vb = R.T @ x[st.VEL]
        T = np.zeros((2, 3))
        T[0, 1] = -1.0 / par[0]
        T[1, 0] = 1.0 / par[0]
        RT = R.T.copy()
        Hv = T @ RT
        vx = np.zeros((3, 3))
        _skew_into(vx, 0, 0, vb[0], vb[1], vb[2], 1.0)
        Ha = T @ vx
        for i in range(2):
            for j in range(3):
                H[i, _IV + j] = Hv[i, j]
                H[i, _IA + j] = Ha[i, j]
    return H


@njit(cache=True, error_model="numpy")
def ekf_measure(
    x: np.ndarray, P: np.ndarray, sensor: int, y: np.ndarray, sigma_y: np.ndarray, par: np.ndarray,
    gain_map: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """EKF measurement update with the Joseph form (5.2), exact for any gain.

    ``gain_map`` (15, 15) maps the gain, K' = G K (consider states, docs/estimator.md 3.3;
    the heading's yaw-only gain).

    Returns:
        (x+, P+, innovation, innovation variances, NIS), not yet committed.
    """
    ny = y.shape[0]
    yhat = np.empty(ny)
    observe(sensor, x, par, yhat)
    nu = y - yhat
    if sensor == SENSOR_HEADING:
        nu[0] = wrap_pi(nu[0])
    H = measurement_jacobian(sensor, x, par, ny)
    Rm = np.diag(sigma_y * sigma_y)
    PHt = P @ H.T
    Pyy = H @ PHt + Rm
    Pyy_inv = np.linalg.inv(Pyy)
    K = PHt @ Pyy_inv
    if gain_map is not None:
        K = gain_map @ K
    IKH = np.eye(st.N_ERR15) - K @ H
    P_new = IKH @ P @ IKH.T + K @ Rm @ K.T
    x_new = np.empty(st.N_STATES)
    boxplus(x, K @ nu, st.MODE_ERROR15, x_new)
    return x_new, 0.5 * (P_new + P_new.T), nu, np.diag(Pyy).copy(), float(nu @ Pyy_inv @ nu)


class InsEkf:
    """The EKF baseline with the same interface as ``ins.InsSrcdkf``.

    Args:
        x: nominal state (16,).
        P: initial error15 covariance (15, 15).
        mode: must be ``state.MODE_ERROR15`` (the baseline is error-state only).

    Raises:
        ValueError: for any other attitude mode.
    """

    kind = "ekf"

    def __init__(self, x: np.ndarray, P: np.ndarray, mode: int) -> None:
        if mode != st.MODE_ERROR15:
            raise ValueError("the EKF baseline implements attitude='error15' only")
        self.mode = mode
        self.n = st.N_ERR15
        self.gain_hold: np.ndarray | None = None  # see ``ins.held_gain_map``
        self.x = np.array(x, dtype=float)
        self.P = np.array(P, dtype=float)

    def covariance(self) -> np.ndarray:
        """Error-space covariance P."""
        return self.P

    def set_covariance(self, P: np.ndarray) -> None:
        """Replace the covariance (resets)."""
        self.P = np.array(P, dtype=float)

    def pos_variances(self) -> np.ndarray:
        """Variances of the N, E, D position errors, m^2."""
        return np.diag(self.P)[st.E_POS].copy()

    def predict(self, gyro: np.ndarray, accel: np.ndarray, dt: float, sigma_noise: np.ndarray,
                Sq: np.ndarray) -> None:
        """Time update over one IMU window."""
        self.x, self.P = ekf_predict(self.x, self.P, gyro, accel, dt, sigma_noise, Sq)

    def predict_run(self, gyro: np.ndarray, accel: np.ndarray, dt: np.ndarray, sigma_noise: np.ndarray,
                    Sq: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Time updates over k stored windows (see ``ekf_predict_run``); the snapshot after each."""
        xs, Ps = ekf_predict_run(self.x, self.P, gyro, accel, dt, sigma_noise, Sq)
        self.x, self.P = xs[-1], Ps[-1]
        return list(zip(xs, Ps))

    def candidate(self, sensor: int, y: np.ndarray, sigma_y: np.ndarray, par: np.ndarray,
                  gain_map: np.ndarray | None = None) -> UpdateCandidate:
        """Compute the update for one measurement without committing it (``gain_map``: see ``ekf_measure``)."""
        G = held_gain_map(self.gain_hold, gain_map)
        x, P, nu, ivar, e = ekf_measure(self.x, self.P, sensor, y, sigma_y, par, G)
        return UpdateCandidate(nu, ivar, e, x, P)

    def gated_update(
        self, sensor: int, y: np.ndarray, sigma_y: np.ndarray, par: np.ndarray, var: np.ndarray,
        gate_sigma: float, gain_map: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, int]:
        """Update, gate and keep the posterior iff the verdict is ``GATE_FUSE``, in one compiled call.

        Returns:
            (innovation, innovation variances, NIS, test ratios, ``GATE_*`` verdict).
        """
        x, P, nu, ivar, e, tr, verdict = ekf_measure_gated(
            self.x, self.P, sensor, y, sigma_y, par, held_gain_map(self.gain_hold, gain_map), var, gate_sigma)
        if verdict == GATE_FUSE:
            self.x, self.P = x, P
        return nu, ivar, e, tr, verdict

    def commit(self, c: UpdateCandidate) -> None:
        """Keep a candidate's posterior."""
        self.x, self.P = c.x, c.cov

    def snapshot(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, P) for the delay buffer."""
        return self.x, self.P

    def restore(self, snap: tuple[np.ndarray, np.ndarray]) -> None:
        """Return to a snapshot."""
        self.x, self.P = snap

    def health(self, accel_limit: float, gyro_limit: float) -> int:
        """``HEALTH_*`` of the current state (see ``ekf_health``)."""
        return ekf_health(self.x, self.P, accel_limit, gyro_limit)

    def imu_tick(self, gyro: np.ndarray, accel: np.ndarray, dt: float, sigma_noise: np.ndarray, Sq: np.ndarray,
                 lowpass: tuple[np.ndarray, np.ndarray, np.ndarray], k_lp: float, accel_limit: float,
                 gyro_limit: float) -> int:
        """Low-pass (in place), time update and ``HEALTH_*`` code of one live IMU sample."""
        self.x, self.P, code = ekf_imu_tick(self.x, self.P, gyro, accel, dt, sigma_noise, Sq, *lowpass, k_lp,
                                            accel_limit, gyro_limit)
        return code


@njit(cache=True, error_model="numpy")
def ekf_measure_gated(
    x: np.ndarray, P: np.ndarray, sensor: int, y: np.ndarray, sigma_y: np.ndarray, par: np.ndarray,
    gain_map: np.ndarray | None, var: np.ndarray, gate_sigma: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, np.ndarray, int]:
    """``ekf_measure`` then ``gate`` in one compiled call (every aiding source's path)."""
    xn, Pn, nu, ivar, e = ekf_measure(x, P, sensor, y, sigma_y, par, gain_map)
    tr, verdict = gate(xn, Pn, nu, ivar, e, var, gate_sigma)
    return xn, Pn, nu, ivar, e, tr, verdict


@njit(cache=True, error_model="numpy")
def ekf_health(x: np.ndarray, P: np.ndarray, accel_limit: float, gyro_limit: float) -> int:
    """``HEALTH_*``: non-finite state or covariance or a non-positive variance, then a bias past its limit."""
    for v in x:
        if not math.isfinite(v):
            return HEALTH_NONFINITE
    n = P.shape[0]
    for i in range(n):
        if not P[i, i] > 0.0:
            return HEALTH_NONFINITE
        for j in range(n):
            if not math.isfinite(P[i, j]):
                return HEALTH_NONFINITE
    return HEALTH_OK if biases_within(x, accel_limit, gyro_limit) else HEALTH_BIAS_LIMIT


@njit(cache=True, error_model="numpy")
def ekf_imu_tick(
    x: np.ndarray, P: np.ndarray, gyro: np.ndarray, accel: np.ndarray, dt: float, sigma_noise: np.ndarray,
    Sq: np.ndarray, accel_lp: np.ndarray, gyro_lp: np.ndarray, gyro_rate_lp: np.ndarray, k_lp: float,
    accel_limit: float, gyro_limit: float,
) -> tuple[np.ndarray, np.ndarray, int]:
    """One live IMU sample in one compiled call: low-pass, time update, health code."""
    lowpass_step(accel_lp, gyro_lp, gyro_rate_lp, gyro, accel, k_lp, dt)
    xn, Pn = ekf_predict(x, P, gyro, accel, dt, sigma_noise, Sq)
    return xn, Pn, ekf_health(xn, Pn, accel_limit, gyro_limit)
