"""16-state strapdown model and the compiled SR-CDKF INS filter (docs/estimator.md 2, 3).

Nominal state ``x`` (16,) as in ``state.py``; the factor ``S`` is (n, n) in the
error space of the attitude mode (15 for error15, 16 for additive16).

Process model per IMU window (2.3), with a = f - b_a - n_a, w = w_m - b_g - n_g::

    v+ = v + (R(q) a + g e3) dt,  p+ = p + (v + v+) dt / 2,  q+ = q (x) Exp(w dt)

The IMU noise ``[n_a, n_g]`` is augmented into the sigma points (it passes
through R(q) and the quaternion); the bias random walks ``b+ = b + n_b`` are
additive and linear, so their factor joins the QR as extra columns (exact, 1.5).

Measurement models ``observe`` (3.1-3.5), all with additive noise:
accel ``R^T [0,0,-g] + b_a``; mag ``R^T m_n``; heading ``psi(q)``; GPS ``p, v``;
baro ``-p_D + offset``; flow ``[-v^b_y / r, v^b_x / r]`` (the translational part
of the MAVLink-convention flow rate, body rate removed).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit


from vehicle_sim.nav import state as st
from vehicle_sim.nav.srcdkf import H_STEP, nis, predict_factor, row_sq_norms, tria, update_factor

GRAVITY_MPS2 = 9.80665

# Measurement model identifiers (the seed's per-sensor measurement matrix).
SENSOR_ACCEL = 0
SENSOR_MAG = 1
SENSOR_HEADING = 2
SENSOR_GPS_PV = 3
SENSOR_GPS_P = 4
SENSOR_GPS_V = 5
SENSOR_BARO = 6
SENSOR_FLOW = 7
SENSOR_GPS_PH_V = 8  # horizontal position and velocity: a fix whose down position failed its gate
SENSOR_GPS_PH = 9  # horizontal position alone
SENSOR_DIM = {0: 3, 1: 3, 2: 1, 3: 6, 4: 3, 5: 3, 6: 1, 7: 2, 8: 5, 9: 2}

_IP, _IV, _IQ, _IBA, _IBG = st.I_POS, st.I_VEL, st.I_QUAT, st.I_BA, st.I_BG


# ---------------------------------------------------------------- quaternions
@njit(cache=True, error_model="numpy", inline="always")
def _qmul(aw, ax, ay, az, bw, bx, by, bz):
    """Hamilton product on scalars (no temporaries in the hot loops)."""
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


@njit(cache=True, error_model="numpy", inline="always")
def _qexp(tx, ty, tz):
    """Exp of a rotation vector on scalars.

    Below 0.02 rad the Taylor series (truncation < 2e-15) replaces sin/cos:
    sigma-point spreads and IMU steps live there, and it halves the cost.
    """
    a2 = tx * tx + ty * ty + tz * tz
    if a2 < 4e-4:
        c = 1.0 - a2 / 8.0 + a2 * a2 / 384.0
        k = 0.5 - a2 / 48.0 + a2 * a2 / 3840.0
        return c, k * tx, k * ty, k * tz
    ang = math.sqrt(a2)
    k = math.sin(0.5 * ang) / ang
    return math.cos(0.5 * ang), k * tx, k * ty, k * tz


@njit(cache=True, error_model="numpy")
def quat_mul(a: np.ndarray, b: np.ndarray, out: np.ndarray) -> None:
    """Hamilton product a (x) b (scalar first) into ``out``."""
    aw, ax, ay, az = a[0], a[1], a[2], a[3]
    bw, bx, by, bz = b[0], b[1], b[2], b[3]
    out[0] = aw * bw - ax * bx - ay * by - az * bz
    out[1] = aw * bx + ax * bw + ay * bz - az * by
    out[2] = aw * by - ax * bz + ay * bw + az * bx
    out[3] = aw * bz + ax * by - ay * bx + az * bw


@njit(cache=True, error_model="numpy")
def quat_log(q: np.ndarray, out: np.ndarray) -> None:
    """Log of a unit quaternion into a rotation vector (rad), shortest way round."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    vn = math.sqrt(x * x + y * y + z * z)
    if vn < 1e-12:
        k = 2.0 / w if w > 0.0 else 0.0
    else:
        k = 2.0 * math.atan2(vn, w) / vn
    out[0] = k * x
    out[1] = k * y
    out[2] = k * z


@njit(cache=True, error_model="numpy")
def quat_to_dcm(q: np.ndarray, R: np.ndarray) -> None:
    """R(q/|q|) = C_b^n into ``R`` (3, 3) (2.2)."""
    n = math.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
    w, x, y, z = q[0] / n, q[1] / n, q[2] / n, q[3] / n
    R[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    R[0, 1] = 2.0 * (x * y - w * z)
    R[0, 2] = 2.0 * (x * z + w * y)
    R[1, 0] = 2.0 * (x * y + w * z)
    R[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    R[1, 2] = 2.0 * (y * z - w * x)
    R[2, 0] = 2.0 * (x * z - w * y)
    R[2, 1] = 2.0 * (y * z + w * x)
    R[2, 2] = 1.0 - 2.0 * (x * x + y * y)


@njit(cache=True, error_model="numpy")
def quat_yaw(q: np.ndarray) -> float:
    """ZYX yaw of q, rad in (-pi, pi]."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def norm(v: np.ndarray) -> float:
    """Euclidean norm of a small vector: ``np.linalg.norm`` bit for bit, without its overhead."""
    a = np.asarray(v, dtype=float)
    return math.sqrt(a.dot(a))


@njit(cache=True, error_model="numpy")
def quat_to_euler(q_wxyz: np.ndarray) -> tuple[float, float, float]:
    """q_wxyz (normalised here, as the filter's may have drifted) to ZYX (roll, pitch, yaw), rad.

    Compiled, the same expressions as ``vehicle_sim.quat.quat_to_euler``: the
    aiding sources call it on every mag, flow and range sample.
    """
    n = math.sqrt(q_wxyz[0] * q_wxyz[0] + q_wxyz[1] * q_wxyz[1] + q_wxyz[2] * q_wxyz[2] + q_wxyz[3] * q_wxyz[3])
    w, x, y, z = q_wxyz[0] / n, q_wxyz[1] / n, q_wxyz[2] / n, q_wxyz[3] / n
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def attitude_error_rad(q_est_wxyz: np.ndarray, q_true_wxyz: np.ndarray) -> np.ndarray:
    """Body-frame rotation vector Log(q_est^-1 (x) q_true), rad (4.2)."""
    qi = np.array(q_est_wxyz, dtype=float) / np.linalg.norm(q_est_wxyz)
    qi[1:] = -qi[1:]
    dq = np.empty(4)
    quat_mul(qi, np.asarray(q_true_wxyz, dtype=float), dq)
    out = np.empty(3)
    quat_log(dq, out)
    return out


@njit(cache=True, error_model="numpy")
def lowpass_step(
    accel_lp: np.ndarray, gyro_lp: np.ndarray, gyro_rate_lp: np.ndarray, gyro: np.ndarray, accel: np.ndarray,
    k: float, dt: float,
) -> None:
    """First-order low-pass of specific force, body rate and its derivative, in place (3.1 gating)."""
    for i in range(3):
        prev = gyro_lp[i]
        accel_lp[i] += k * (accel[i] - accel_lp[i])
        gyro_lp[i] += k * (gyro[i] - gyro_lp[i])
        gyro_rate_lp[i] += k * ((gyro_lp[i] - prev) / dt - gyro_rate_lp[i])


# ------------------------------------------------------------ manifold hooks
@njit(cache=True, error_model="numpy")
def boxplus(x: np.ndarray, d: np.ndarray, mode: int, out: np.ndarray) -> None:
    """out = x (+) d: additive except the error15 attitude, q (x) Exp(dtheta)."""
    if mode == st.MODE_ADDITIVE16:
        for i in range(st.N_STATES):
            out[i] = x[i] + d[i]
        return
    for i in range(6):
        out[i] = x[i] + d[i]
    ew, ex, ey, ez = _qexp(d[st.IE_ATT], d[st.IE_ATT + 1], d[st.IE_ATT + 2])
    qw, qx, qy, qz = _qmul(x[_IQ], x[_IQ + 1], x[_IQ + 2], x[_IQ + 3], ew, ex, ey, ez)
    out[_IQ], out[_IQ + 1], out[_IQ + 2], out[_IQ + 3] = qw, qx, qy, qz
    for i in range(6):
        out[_IBA + i] = x[_IBA + i] + d[st.IE_BA + i]


@njit(cache=True, error_model="numpy")
def boxminus(x1: np.ndarray, x0: np.ndarray, mode: int, out: np.ndarray) -> None:
    """out = x1 (-) x0, the inverse of ``boxplus``."""
    if mode == st.MODE_ADDITIVE16:
        for i in range(st.N_STATES):
            out[i] = x1[i] - x0[i]
        return
    for i in range(6):
        out[i] = x1[i] - x0[i]
    w, x, y, z = _qmul(x0[_IQ], -x0[_IQ + 1], -x0[_IQ + 2], -x0[_IQ + 3],
                       x1[_IQ], x1[_IQ + 1], x1[_IQ + 2], x1[_IQ + 3])
    if w < 0.0:
        w, x, y, z = -w, -x, -y, -z
    v2 = x * x + y * y + z * z
    if v2 < 1e-4 * w * w:
        # 2 atan(t)/t series, t = |v|/w < 0.01: truncation < 1e-17.
        t2 = v2 / (w * w)
        k = 2.0 / w * (1.0 - t2 / 3.0 + t2 * t2 / 5.0 - t2 * t2 * t2 / 7.0)
    else:
        vn = math.sqrt(v2)
        k = 2.0 * math.atan2(vn, w) / vn
    out[st.IE_ATT] = k * x
    out[st.IE_ATT + 1] = k * y
    out[st.IE_ATT + 2] = k * z
    for i in range(6):
        out[st.IE_BA + i] = x1[_IBA + i] - x0[_IBA + i]


# ---------------------------------------------------------------- process f
@njit(cache=True, error_model="numpy")
def ins_step(
    x: np.ndarray, noise: np.ndarray, gyro: np.ndarray, accel: np.ndarray, dt: float, out: np.ndarray
) -> None:
    """One strapdown step x -> out with IMU noise [n_a, n_g] (2.3)."""
    qw, qx, qy, qz = x[_IQ], x[_IQ + 1], x[_IQ + 2], x[_IQ + 3]
    inv = 1.0 / math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
    w, i, j, k = qw * inv, qx * inv, qy * inv, qz * inv
    ax = accel[0] - x[_IBA] - noise[0]
    ay = accel[1] - x[_IBA + 1] - noise[1]
    az = accel[2] - x[_IBA + 2] - noise[2]
    # a_n = R(q) a + g e3, R written out (2.2).
    an0 = (1.0 - 2.0 * (j * j + k * k)) * ax + 2.0 * (i * j - w * k) * ay + 2.0 * (i * k + w * j) * az
    an1 = 2.0 * (i * j + w * k) * ax + (1.0 - 2.0 * (i * i + k * k)) * ay + 2.0 * (j * k - w * i) * az
    an2 = 2.0 * (i * k - w * j) * ax + 2.0 * (j * k + w * i) * ay + (1.0 - 2.0 * (i * i + j * j)) * az + GRAVITY_MPS2
    v0, v1, v2 = x[_IV], x[_IV + 1], x[_IV + 2]
    out[_IV] = v0 + an0 * dt
    out[_IV + 1] = v1 + an1 * dt
    out[_IV + 2] = v2 + an2 * dt
    out[_IP] = x[_IP] + 0.5 * (v0 + out[_IV]) * dt
    out[_IP + 1] = x[_IP + 1] + 0.5 * (v1 + out[_IV + 1]) * dt
    out[_IP + 2] = x[_IP + 2] + 0.5 * (v2 + out[_IV + 2]) * dt
    ew, ex, ey, ez = _qexp(
        (gyro[0] - x[_IBG] - noise[3]) * dt,
        (gyro[1] - x[_IBG + 1] - noise[4]) * dt,
        (gyro[2] - x[_IBG + 2] - noise[5]) * dt,
    )
    out[_IQ], out[_IQ + 1], out[_IQ + 2], out[_IQ + 3] = _qmul(qw, qx, qy, qz, ew, ex, ey, ez)
    for n in range(6):
        out[_IBA + n] = x[_IBA + n]


@njit(cache=True, error_model="numpy")
def additive16_guard(x: np.ndarray, S: np.ndarray) -> np.ndarray:
    """Normalise q and project S on the tangent space with a radial floor (2.4)."""
    qn = math.sqrt(x[_IQ] ** 2 + x[_IQ + 1] ** 2 + x[_IQ + 2] ** 2 + x[_IQ + 3] ** 2)
    for i in range(4):
        x[_IQ + i] /= qn
    n = S.shape[0]
    M = np.zeros((n, n + 1))
    for i in range(n):
        for j in range(n):
            M[i, j] = S[i, j]
    for j in range(n):
        dot = 0.0
        for k in range(4):
            dot += x[_IQ + k] * S[_IQ + k, j]
        for k in range(4):
            M[_IQ + k, j] -= x[_IQ + k] * dot
    for k in range(4):
        M[_IQ + k, n] = 1e-6 * x[_IQ + k]
    return tria(M)


@njit(cache=True, error_model="numpy")
def srcdkf_predict(
    x: np.ndarray,
    S: np.ndarray,
    mode: int,
    gyro: np.ndarray,
    accel: np.ndarray,
    dt: float,
    sigma_noise: np.ndarray,
    Sq: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """SR-CDKF time update over one IMU window (1.3).

    Args:
        x: nominal state (16,). S: factor (n, n).
        mode: attitude mode (``state.MODE_*``).
        gyro, accel: IMU means over the window, FRD, rad/s and m/s^2.
        dt: window, s.
        sigma_noise: discrete std of [n_a(3), n_g(3)] for this window.
        Sq: (n, nq) factor of the additive process noise for this window.

    Returns:
        (x^-, S^-).
    """
    n = S.shape[0]
    L = n + st.N_NOISE
    npts = 2 * L + 1
    h = H_STEP
    Xp = np.empty((npts, st.N_STATES))
    xs = np.empty(st.N_STATES)
    d = np.zeros(n)
    nz = np.zeros(st.N_NOISE)
    ins_step(x, nz, gyro, accel, dt, Xp[0])
    for k in range(2 * L):
        col = k % L
        sgn = h if k < L else -h
        if col < n:
            for r in range(n):
                d[r] = sgn * S[r, col]
            boxplus(x, d, mode, xs)
            ins_step(xs, nz, gyro, accel, dt, Xp[1 + k])
        else:
            nz[col - n] = sgn * sigma_noise[col - n]
            ins_step(x, nz, gyro, accel, dt, Xp[1 + k])
            nz[col - n] = 0.0
    D = np.empty((npts, n))
    for i in range(npts):
        boxminus(Xp[i], Xp[0], mode, D[i])
    mean, S_new = predict_factor(D, Sq, h)
    x_new = np.empty(st.N_STATES)
    boxplus(Xp[0], mean, mode, x_new)
    if mode == st.MODE_ADDITIVE16:
        S_new = additive16_guard(x_new, S_new)
    return x_new, S_new


@njit(cache=True, error_model="numpy")
def srcdkf_predict_run(
    x: np.ndarray, S: np.ndarray, mode: int, gyro: np.ndarray, accel: np.ndarray, dt: np.ndarray,
    sigma_noise: np.ndarray, Sq: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """``srcdkf_predict`` over k consecutive IMU windows in one call (the delayed-GPS replay).

    Args:
        x, S, mode: state, factor and attitude mode before the first window.
        gyro, accel: (k, 3). dt: (k,). sigma_noise: (k, 6). Sq: (k, n, nq).

    Returns:
        (xs (k, 16), Ss (k, n, n)): the state and factor after each window.
    """
    k = gyro.shape[0]
    xs = np.empty((k, x.shape[0]))
    Ss = np.empty((k, S.shape[0], S.shape[1]))
    for i in range(k):
        x, S = srcdkf_predict(x, S, mode, gyro[i], accel[i], dt[i], sigma_noise[i], Sq[i])
        xs[i] = x
        Ss[i] = S
    return xs, Ss


# ---------------------------------------------------------- observations h
@njit(cache=True, error_model="numpy")
def observe(sensor: int, x: np.ndarray, par: np.ndarray, out: np.ndarray) -> None:
    """Predicted observation of ``sensor`` for state x into ``out`` (3.1-3.5).

    ``par``: mag -> m_n (3, gauss); baro -> [offset_m]; flow -> [range_m].
    """
    if sensor == SENSOR_GPS_PV or sensor == SENSOR_GPS_P:
        for i in range(3):
            out[i] = x[_IP + i]
        if sensor == SENSOR_GPS_PV:
            for i in range(3):
                out[3 + i] = x[_IV + i]
        return
    if sensor == SENSOR_GPS_V:
        for i in range(3):
            out[i] = x[_IV + i]
        return
    if sensor == SENSOR_GPS_PH_V or sensor == SENSOR_GPS_PH:
        out[0] = x[_IP]
        out[1] = x[_IP + 1]
        if sensor == SENSOR_GPS_PH_V:
            for i in range(3):
                out[2 + i] = x[_IV + i]
        return
    if sensor == SENSOR_BARO:
        out[0] = -x[_IP + 2] + par[0]
        return
    if sensor == SENSOR_HEADING:
        out[0] = quat_yaw(x[_IQ : _IQ + 4])
        return
    R = np.empty((3, 3))
    quat_to_dcm(x[_IQ : _IQ + 4], R)
    if sensor == SENSOR_ACCEL:
        for i in range(3):
            out[i] = -GRAVITY_MPS2 * R[2, i] + x[_IBA + i]
    elif sensor == SENSOR_MAG:
        for i in range(3):
            out[i] = R[0, i] * par[0] + R[1, i] * par[1] + R[2, i] * par[2]
    elif sensor == SENSOR_FLOW:
        vbx = R[0, 0] * x[_IV] + R[1, 0] * x[_IV + 1] + R[2, 0] * x[_IV + 2]
        vby = R[0, 1] * x[_IV] + R[1, 1] * x[_IV + 1] + R[2, 1] * x[_IV + 2]
        out[0] = -vby / par[0]
        out[1] = vbx / par[0]


@njit(cache=True, error_model="numpy")
def last_observed_row(sensor: int, mode: int) -> int:
    """The last error-state row ``observe`` depends on for ``sensor`` (p 0-2, v 3-5, attitude, b_a)."""
    att_end = st.IE_ATT + 2 if mode == st.MODE_ERROR15 else _IQ + 3
    if sensor == SENSOR_GPS_P or sensor == SENSOR_BARO:
        return _IP + 2
    if sensor == SENSOR_GPS_PH:
        return _IP + 1
    if sensor == SENSOR_GPS_PV or sensor == SENSOR_GPS_V or sensor == SENSOR_GPS_PH_V:
        return _IV + 2
    if sensor == SENSOR_ACCEL:
        return att_end + 3  # the accelerometer bias follows the attitude in both layouts
    return att_end  # heading, 3-axis mag, flow: attitude (and velocity, range) only


@njit(cache=True, error_model="numpy")
def wrap_pi(a: float) -> float:
    """Wrap an angle to (-pi, pi]."""
    return a - 2.0 * math.pi * math.floor((a + math.pi) / (2.0 * math.pi))


@njit(cache=True, error_model="numpy")
def srcdkf_measure(
    x: np.ndarray, S: np.ndarray, mode: int, sensor: int, y: np.ndarray, sigma_y: np.ndarray,
    par: np.ndarray, downdate: bool = False, gain_map: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
    """SR-CDKF measurement update of one sensor, additive noise (1.4, 1.5).

    Args:
        x, S, mode: prior state, factor, attitude mode.
        sensor: ``SENSOR_*``. y: measurement (ny,). sigma_y: its 1-sigma noise (ny,).
        par: model parameters (see ``observe``).
        downdate: thesis Cholesky downdate instead of the Joseph-QR factor.
        gain_map: (n, n) map of the gain, K' = G K (``srcdkf.update_factor``; None: K as it is).

    Returns:
        (x+, S+, innovation nu, innovation variances, NIS); the caller gates
        and decides whether to keep x+, S+.
    """
    n = S.shape[0]
    ny = y.shape[0]
    npts = 2 * n + 1
    h = H_STEP
    Y = np.empty((npts, ny))
    xs = np.empty(st.N_STATES)
    d = np.zeros(n)
    observe(sensor, x, par, Y[0])
    last = last_observed_row(sensor, mode)
    for k in range(2 * n):
        col = k % n
        if col > last:
            # S is lower triangular: this column moves only rows the sensor does not
            # see, so its sigma points observe exactly what the central point does.
            Y[1 + k] = Y[0]
            continue
        sgn = h if k < n else -h
        for r in range(n):
            d[r] = sgn * S[r, col]
        boxplus(x, d, mode, xs)
        observe(sensor, xs, par, Y[1 + k])
    yy = y.copy()
    if sensor == SENSOR_HEADING:
        # Angles are averaged about the central point (ReBEL-style, 3.2).
        for i in range(1, npts):
            Y[i, 0] = Y[0, 0] + wrap_pi(Y[i, 0] - Y[0, 0])
        yy[0] = Y[0, 0] + wrap_pi(y[0] - Y[0, 0])
    Sn = np.zeros((ny, ny))
    for i in range(ny):
        Sn[i, i] = sigma_y[i]
    dx, S_new, nu, Sy, _ = update_factor(S, Y, yy, Sn, h, downdate, gain_map)
    x_new = np.empty(st.N_STATES)
    boxplus(x, dx, mode, x_new)
    if mode == st.MODE_ADDITIVE16:
        S_new = additive16_guard(x_new, S_new)
    return x_new, S_new, nu, row_sq_norms(Sy), nis(Sy, nu)


# ------------------------------------------------------------ Python wrapper
def held_gain_map(hold: np.ndarray | None, gain_map: np.ndarray | None) -> np.ndarray | None:
    """The gain map of one update under the core's ``gain_hold``: hold G (either may be None).

    ``gain_hold`` (n, n), set by the estimator, holds states no update may move for
    now (the accelerometer bias while its learning is inhibited); ``gain_map`` is
    the update's own (a consider update, the heading's yaw-only gain).
    """
    if hold is None:
        return gain_map
    return hold if gain_map is None else hold @ gain_map


@dataclass(frozen=True, slots=True)
class UpdateCandidate:
    """A computed but not yet committed measurement update.

    Attributes:
        innovation: y - y_hat (ny,). innovation_var: diag of P_yy (ny,).
        nis: nu^T P_yy^-1 nu. x, cov: posterior state and covariance factor
            (S for the SR-CDKF, P for the EKF).
    """

    innovation: np.ndarray
    innovation_var: np.ndarray
    nis: float
    x: np.ndarray
    cov: np.ndarray


class InsSrcdkf:
    """The SR-CDKF on the 16-state INS model: state, factor and compiled steps.

    Args:
        x: nominal state (16,).
        P: initial covariance in the error space of ``mode``.
        mode: ``state.MODE_ERROR15`` or ``state.MODE_ADDITIVE16``.
        downdate: measurement updates by Cholesky downdate (thesis) instead of Joseph-QR.
    """

    kind = "srcdkf"

    def __init__(self, x: np.ndarray, P: np.ndarray, mode: int, downdate: bool = False) -> None:
        self.mode = mode
        self.downdate = downdate
        self.gain_hold: np.ndarray | None = None  # see ``held_gain_map``
        self.n = st.n_err(mode)
        self.x = np.array(x, dtype=float)
        self.S = np.linalg.cholesky(P)

    def covariance(self) -> np.ndarray:
        """Error-space covariance P = S S^T."""
        return self.S @ self.S.T

    def set_covariance(self, P: np.ndarray) -> None:
        """Replace the covariance (resets)."""
        self.S = np.linalg.cholesky(P)

    def pos_variances(self) -> np.ndarray:
        """Variances of the N, E, D position errors (row norms of S), m^2."""
        return row_sq_norms(self.S[st.POS])

    def predict(self, gyro: np.ndarray, accel: np.ndarray, dt: float, sigma_noise: np.ndarray,
                Sq: np.ndarray) -> None:
        """Time update over one IMU window (see ``srcdkf_predict``)."""
        self.x, self.S = srcdkf_predict(self.x, self.S, self.mode, gyro, accel, dt, sigma_noise, Sq)

    def predict_run(self, gyro: np.ndarray, accel: np.ndarray, dt: np.ndarray, sigma_noise: np.ndarray,
                    Sq: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Time updates over k stored windows (see ``srcdkf_predict_run``); the snapshot after each."""
        xs, Ss = srcdkf_predict_run(self.x, self.S, self.mode, gyro, accel, dt, sigma_noise, Sq)
        self.x, self.S = xs[-1], Ss[-1]
        return list(zip(xs, Ss))

    def candidate(self, sensor: int, y: np.ndarray, sigma_y: np.ndarray, par: np.ndarray,
                  gain_map: np.ndarray | None = None) -> UpdateCandidate:
        """Compute the update for one measurement without committing it (``gain_map``: see ``update_factor``)."""
        x, S, nu, ivar, e = srcdkf_measure(self.x, self.S, self.mode, sensor, y, sigma_y, par, self.downdate,
                                           held_gain_map(self.gain_hold, gain_map))
        return UpdateCandidate(nu, ivar, e, x, S)

    def gated_update(
        self, sensor: int, y: np.ndarray, sigma_y: np.ndarray, par: np.ndarray, var: np.ndarray,
        gate_sigma: float, gain_map: np.ndarray | None = None,
    ) -> tuple[np.ndarray, np.ndarray, float, np.ndarray, int]:
        """Update, gate and keep the posterior iff the verdict is ``GATE_FUSE``, in one compiled call.

        Returns:
            (innovation, innovation variances, NIS, test ratios, ``GATE_*`` verdict).
        """
        G = held_gain_map(self.gain_hold, gain_map)
        x, S, nu, ivar, e, tr, verdict = srcdkf_measure_gated(
            self.x, self.S, self.mode, sensor, y, sigma_y, par, self.downdate, G, var, gate_sigma)
        if verdict == GATE_FUSE:
            self.x, self.S = x, S
        return nu, ivar, e, tr, verdict

    def commit(self, c: UpdateCandidate) -> None:
        """Keep a candidate's posterior."""
        self.x, self.S = c.x, c.cov

    def snapshot(self) -> tuple[np.ndarray, np.ndarray]:
        """(x, S) for the delay buffer (arrays are replaced, never mutated in place)."""
        return self.x, self.S

    def restore(self, snap: tuple[np.ndarray, np.ndarray]) -> None:
        """Return to a snapshot."""
        self.x, self.S = snap

    def health(self, accel_limit: float, gyro_limit: float) -> int:
        """``HEALTH_*`` of the current state (see ``srcdkf_health``)."""
        return srcdkf_health(self.x, self.S, accel_limit, gyro_limit)

    def imu_tick(self, gyro: np.ndarray, accel: np.ndarray, dt: float, sigma_noise: np.ndarray, Sq: np.ndarray,
                 lowpass: tuple[np.ndarray, np.ndarray, np.ndarray], k_lp: float, accel_limit: float,
                 gyro_limit: float) -> int:
        """Low-pass (in place), time update and ``HEALTH_*`` code of one live IMU sample."""
        self.x, self.S, code = srcdkf_imu_tick(self.x, self.S, self.mode, gyro, accel, dt, sigma_noise, Sq,
                                               *lowpass, k_lp, accel_limit, gyro_limit)
        return code


@njit(cache=True, error_model="numpy")
def biases_within(x: np.ndarray, accel_limit: float, gyro_limit: float) -> bool:
    """True when every bias component lies inside its learning limit (4.4)."""
    for i in range(3):
        if abs(x[_IBA + i]) > accel_limit or abs(x[_IBG + i]) > gyro_limit:
            return False
    return True


@njit(cache=True, error_model="numpy")
def factor_ok(x: np.ndarray, S: np.ndarray) -> bool:
    """x and S finite, S's diagonal positive and not singular relative to its largest entry."""
    for v in x:
        if not math.isfinite(v):
            return False
    dmax = 0.0
    dmin = math.inf
    n = S.shape[0]
    for i in range(n):
        for j in range(i + 1):
            if not math.isfinite(S[i, j]):
                return False
        d = abs(S[i, i])
        dmax = max(dmax, d)
        dmin = min(dmin, d)
    return dmin > 1e-12 * dmax and dmax > 0.0


GATE_FUSE = 0
GATE_NONFINITE = 1
GATE_BELOW_NOISE = 2
GATE_REJECTED = 3


@njit(cache=True, error_model="numpy")
def gate(
    x: np.ndarray, cov: np.ndarray, nu: np.ndarray, ivar: np.ndarray, nis_value: float, var: np.ndarray,
    gate_sigma: float,
) -> tuple[np.ndarray, int]:
    """Test ratios and verdict (``GATE_*``) of one candidate, in ``aiding.common.try_fuse``'s order of checks.

    The ratios are ``aiding.common.test_ratios``' (zeros for a non-finite update).
    """
    ny = nu.shape[0]
    tr = np.zeros(ny)
    if not (factor_ok(x, cov) and math.isfinite(nis_value)):
        return tr, GATE_NONFINITE
    g2 = gate_sigma**2
    below = False
    rejected = False
    for i in range(ny):
        v = ivar[i]
        below = below or v < var[i] * (1.0 - 1e-9)
        if v < 1e-300:
            v = 1e-300
        tr[i] = nu[i] ** 2 / (g2 * v)
        rejected = rejected or tr[i] > 1.0
    if below:
        return tr, GATE_BELOW_NOISE
    return tr, GATE_REJECTED if rejected else GATE_FUSE


@njit(cache=True, error_model="numpy")
def srcdkf_measure_gated(
    x: np.ndarray, S: np.ndarray, mode: int, sensor: int, y: np.ndarray, sigma_y: np.ndarray, par: np.ndarray,
    downdate: bool, gain_map: np.ndarray | None, var: np.ndarray, gate_sigma: float,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, np.ndarray, int]:
    """``srcdkf_measure`` then ``gate`` in one compiled call (every aiding source's path)."""
    xn, Sn, nu, ivar, e = srcdkf_measure(x, S, mode, sensor, y, sigma_y, par, downdate, gain_map)
    tr, verdict = gate(xn, Sn, nu, ivar, e, var, gate_sigma)
    return xn, Sn, nu, ivar, e, tr, verdict


HEALTH_OK = 0
HEALTH_NONFINITE = 1
HEALTH_BIAS_LIMIT = 2


@njit(cache=True, error_model="numpy")
def srcdkf_health(x: np.ndarray, S: np.ndarray, accel_limit: float, gyro_limit: float) -> int:
    """``HEALTH_*`` after a step: non-finite or singular factor first, then a bias past its limit."""
    if not factor_ok(x, S):
        return HEALTH_NONFINITE
    return HEALTH_OK if biases_within(x, accel_limit, gyro_limit) else HEALTH_BIAS_LIMIT


@njit(cache=True, error_model="numpy")
def srcdkf_imu_tick(
    x: np.ndarray, S: np.ndarray, mode: int, gyro: np.ndarray, accel: np.ndarray, dt: float,
    sigma_noise: np.ndarray, Sq: np.ndarray, accel_lp: np.ndarray, gyro_lp: np.ndarray,
    gyro_rate_lp: np.ndarray, k_lp: float, accel_limit: float, gyro_limit: float,
) -> tuple[np.ndarray, np.ndarray, int]:
    """One live IMU sample in one compiled call: low-pass, time update, health code."""
    lowpass_step(accel_lp, gyro_lp, gyro_rate_lp, gyro, accel, k_lp, dt)
    xn, Sn = srcdkf_predict(x, S, mode, gyro, accel, dt, sigma_noise, Sq)
    return xn, Sn, srcdkf_health(xn, Sn, accel_limit, gyro_limit)


@njit(cache=True, error_model="numpy")
def merge_windows(
    gyro: np.ndarray, accel: np.ndarray, dt: np.ndarray, max_window_s: float, alone: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Group consecutive IMU windows into merges of at most ``max_window_s`` (the GPS replay).

    Args:
        gyro, accel: (k, 3) window means. dt: (k,) windows, s. max_window_s: merge limit
            (a window longer than it stays alone). alone: (k,) windows never merged.

    Returns:
        (gyro, accel, dt, ends) per merge: dt-weighted mean rates (summed delta-angles and
        delta-velocities over the summed window) and the index after each merge's last
        window; a merge of one window keeps its inputs exactly.
    """
    k = dt.shape[0]
    limit = max_window_s + 1e-9
    ends = np.empty(k, np.int64)
    c = 0
    span = 0.0
    for i in range(k):
        if i > 0 and (span + dt[i] > limit or alone[i] or alone[i - 1]):
            ends[c] = i
            c += 1
            span = 0.0
        span += dt[i]
    ends[c] = k
    c += 1
    g = np.empty((c, 3))
    a = np.empty((c, 3))
    d = np.empty(c)
    start = 0
    for m in range(c):
        end = ends[m]
        if end - start == 1:
            g[m], a[m], d[m] = gyro[start], accel[start], dt[start]
        else:
            total = 0.0
            for j in range(3):
                g[m, j] = 0.0
                a[m, j] = 0.0
            for i in range(start, end):
                total += dt[i]
                for j in range(3):
                    g[m, j] += dt[i] * gyro[i, j]
                    a[m, j] += dt[i] * accel[i, j]
            for j in range(3):
                g[m, j] /= total
                a[m, j] /= total
            d[m] = total
        start = end
    return g, a, d, ends[:c].copy()
