"""Heading from GPS velocity: a Gaussian-sum bank of yaw hypotheses (PX4 EKF2's ``EKFGSF_yaw`` idea).

Without a compass the heading is observable only through motion: the specific
force rotated into NED under the right yaw, integrated, matches the change of the
GPS velocity. ``yaw_gsf_models`` small EKFs, each on [v_N, v_E, delta_yaw], start
spread evenly round the circle; each IMU sample adds its horizontal specific force,
levelled with the main filter's roll/pitch, to a running sum in a reference frame
whose yaw integrates the gyro (``psi_ref``), so the models' common motion is
integrated once and each model only rotates the sum by its own ``delta_yaw``
(exact: delta is constant between fixes). At each GPS fix (at its PPS time, read
back from a ring of the running sums) every model predicts and updates on the GPS
velocity, and its weight is multiplied by its innovation likelihood. The heading is
the weights' circular mean, its variance the weighted spread plus the models' own.
It has converged when one model holds most of the weight and that variance is small:
hovering leaves every hypothesis equally likely, a few manoeuvres pick one.

Vectorised over the models (numpy, no per-model loop); the per-IMU step is one
compiled call. The estimator runs it only while it needs it: for the heading after a
tilt-only alignment, and while the magnetometer heading is rejected, to check it
before a yaw reset.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vehicle_sim.nav.aiding.gps import GpsAiding, GpsObservation
from vehicle_sim.nav.aiding.mag import MagAiding
from vehicle_sim.nav import state as st
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.core import FilterCore
from vehicle_sim.nav.ins import wrap_pi
from vehicle_sim.samples import GpsSample

#: Ring of running sums: long enough for ``gps_max_delay_s`` at 250 Hz.
_RING = 256
_Q, _BA, _BG = st.I_QUAT, st.I_BA, st.I_BG


@njit(cache=True, error_model="numpy")
def _accumulate(ring: np.ndarray, i: int, t_s: float, x_nav: np.ndarray, gyro_rad_s: np.ndarray,
                accel_mps2: np.ndarray, dt_s: float) -> None:
    """Write row ``i % len(ring)`` = [t, psi_ref, U_N, U_E] from the previous row and one IMU sample.

    x_nav: the main filter's state: its roll/pitch level the force (its yaw is not
    used), its biases correct the raw gyro_rad_s and accel_mps2.
    """
    n = math.sqrt(x_nav[_Q] ** 2 + x_nav[_Q + 1] ** 2 + x_nav[_Q + 2] ** 2 + x_nav[_Q + 3] ** 2)
    w, x, y, z = x_nav[_Q] / n, x_nav[_Q + 1] / n, x_nav[_Q + 2] / n, x_nav[_Q + 3] / n
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
    f0, f1, f2 = accel_mps2[0] - x_nav[_BA], accel_mps2[1] - x_nav[_BA + 1], accel_mps2[2] - x_nav[_BA + 2]
    # levelled force: R_y(pitch) R_x(roll) f, horizontal part
    fy1 = cr * f1 - sr * f2
    fx = cp * f0 + sp * (sr * f1 + cr * f2)
    yaw_rate = (sr * (gyro_rad_s[1] - x_nav[_BG + 1]) + cr * (gyro_rad_s[2] - x_nav[_BG + 2])) / max(cp, 1e-3)
    m = ring.shape[0]
    prev = ring[(i - 1) % m]
    row = ring[i % m]
    psi = prev[1] + 0.5 * yaw_rate * dt_s  # the mid-interval heading rotates the increment
    c, s = math.cos(psi), math.sin(psi)
    row[0] = t_s
    row[1] = prev[1] + yaw_rate * dt_s
    row[2] = prev[2] + (c * fx - s * fy1) * dt_s
    row[3] = prev[3] + (s * fx + c * fy1) * dt_s


class YawGsf:
    """The bank of yaw hypotheses.

    Args:
        cfg: tuning (``yaw_gsf_*``).
    """

    def __init__(self, cfg: NavConfig) -> None:
        self.cfg = cfg
        n = cfg.yaw_gsf_models
        self._ring = np.zeros((_RING, 4))
        self._ring[:, 0] = -math.inf
        self._i = 0
        self._x = np.zeros((n, 3))  # v_N, v_E, delta_yaw per model
        self._P = np.zeros((n, 3, 3))
        self._w = np.full(n, 1.0 / n)
        self._eye = np.tile(np.eye(3), (n, 1, 1))
        self._best = (0.0, 0.0)  # the leading model's heading, rad, and weight
        self._last: np.ndarray | None = None  # the ring row of the last fix: [t, psi_ref, U_N, U_E]
        self._vel_lp = np.zeros(2)  # GPS velocity low-passed over 1 s
        self._t_gps_s = -math.inf
        self.moving = False  # the last fix: above yaw_gsf_moving_mps, or that far from its 1 s low-pass
        self.yaw_rad = 0.0
        self.yaw_var_rad2 = math.inf
        self._reason = "yaw gsf: no GPS velocity yet"

    @property
    def waiting_reason(self) -> str:
        """What the bank says about its heading (formatted on demand: a fix must stay cheap)."""
        if self._reason:
            return self._reason
        yaw, w = self._best
        return (f"yaw gsf: best hypothesis {math.degrees(yaw):.0f} deg holds {100 * w:.0f} % of the weight,"
                f" heading std {math.degrees(math.sqrt(self.yaw_var_rad2)):.0f} deg")

    def add_imu(self, t_s: float, x_nav: np.ndarray, gyro_rad_s: np.ndarray, accel_mps2: np.ndarray,
                dt_s: float) -> None:
        """One raw IMU sample with the main filter's state (attitude and biases)."""
        self._i += 1
        _accumulate(self._ring, self._i, t_s, x_nav, gyro_rad_s, accel_mps2, dt_s)

    @property
    def converged(self) -> bool:
        """One model holds ``yaw_gsf_min_weight`` of the weight and the heading's std is below the limit."""
        c = self.cfg
        return (self._last is not None and float(np.max(self._w)) >= c.yaw_gsf_min_weight
                and self.yaw_var_rad2 < c.yaw_gsf_converged_std_rad**2)

    def heading_rad(self) -> float | None:
        """The converged heading at the latest IMU sample, else None."""
        return self.yaw_now_rad() if self.converged else None

    def heading_reset(self, filt: FilterCore, gps: GpsAiding, obs: GpsObservation, s: GpsSample,
                      t_now_s: float) -> float | None:
        """After a tilt-only alignment: once converged, reset the yaw and position/velocity onto the fix.

        The yaw takes at least ``yaw_gsf_reset_std_min_rad`` of 1-sigma; before that the
        fix is skipped with the bank's state as the reason.

        Returns:
            The change of the down position of the GPS reset, m; None while still waiting.
        """
        yaw = self.heading_rad()
        if yaw is None:
            gps.skip(obs, f"gps: held back until the heading is known ({self.waiting_reason})")
            return None
        MagAiding.reset_yaw(filt, yaw, max(math.sqrt(self.yaw_var_rad2), self.cfg.yaw_gsf_reset_std_min_rad))
        return gps.reset(filt, obs.pos_ned_m, obs.vel_ned_mps, s, t_now_s, "heading from GPS velocity")

    def yaw_now_rad(self) -> float:
        """The heading at the latest IMU sample (the fix's heading carried over the GPS lag by the gyro)."""
        psi_now = self._ring[self._i % _RING, 1]
        return wrap_pi(self.yaw_rad + psi_now - (self._last[1] if self._last is not None else psi_now))

    def add_gps(self, t_pps_s: float, vel_ne_mps: np.ndarray, vel_std_mps: float) -> None:
        """One quality-checked GPS velocity, valid at ``t_pps_s``: predict, update, reweigh."""
        self._track_motion(t_pps_s, np.asarray(vel_ne_mps[:2], dtype=float))
        row = self._row_at(t_pps_s)
        if row is None:
            self._reason = "yaw gsf: fix older than its IMU history"
            return
        if self._last is None or not t_pps_s - self._last[0] < self.cfg.yaw_gsf_max_gap_s:
            self._start(row, vel_ne_mps, vel_std_mps)
            return
        du = row[2:4] - self._last[2:4]
        dt = max(row[0] - self._last[0], 0.0)
        self._last = row
        self._predict(du, dt)
        self._update(np.asarray(vel_ne_mps[:2], dtype=float), vel_std_mps)
        self._compose(row[1])

    def _track_motion(self, t_s: float, v_ne: np.ndarray) -> None:
        k = min(1.0, max(t_s - self._t_gps_s, 0.0))  # 1 s time constant
        self._t_gps_s = t_s
        self._vel_lp += k * (v_ne - self._vel_lp)
        lim = self.cfg.yaw_gsf_moving_mps
        self.moving = bool(math.hypot(v_ne[0], v_ne[1]) > lim or np.hypot(*(v_ne - self._vel_lp)) > lim)

    def _row_at(self, t_s: float) -> np.ndarray | None:
        """The ring row of the latest IMU sample at or before ``t_s`` (a copy), None if outside the ring."""
        t = self._ring[:, 0]
        ok = np.isfinite(t) & (t <= t_s + 1e-9)
        if not ok.any():
            return None
        return self._ring[int(np.argmax(np.where(ok, t, -math.inf)))].copy()

    def _start(self, row: np.ndarray, vel_ne_mps: np.ndarray, vel_std_mps: float) -> None:
        n = self.cfg.yaw_gsf_models
        spacing = 2.0 * math.pi / n
        self._x[:, 0:2] = np.asarray(vel_ne_mps[:2], dtype=float)
        self._x[:, 2] = np.arange(n) * spacing - math.pi - row[1]
        self._P[:] = 0.0
        self._P[:, 0, 0] = self._P[:, 1, 1] = vel_std_mps**2
        self._P[:, 2, 2] = (0.5 * spacing) ** 2
        self._w[:] = 1.0 / n
        self._last = row
        self.yaw_var_rad2 = math.inf
        self._reason = "yaw gsf: started on the first GPS velocity"

    def _predict(self, du: np.ndarray, dt: float) -> None:
        """v += R(delta) dU, with the Jacobian in delta; velocity and heading random walks."""
        c = self.cfg
        cd, sd = np.cos(self._x[:, 2]), np.sin(self._x[:, 2])
        dn = cd * du[0] - sd * du[1]
        de = sd * du[0] + cd * du[1]
        self._x[:, 0] += dn
        self._x[:, 1] += de
        F = self._eye.copy()
        F[:, 0, 2] = -de
        F[:, 1, 2] = dn
        self._P = F @ self._P @ F.transpose(0, 2, 1)
        # white acceleration noise, plus a share of the velocity change itself (scale factor and
        # tilt errors grow with the manoeuvre)
        qv = c.yaw_gsf_accel_noise_mps2_rthz**2 * dt + (c.yaw_gsf_dv_noise_frac * float(np.hypot(*du))) ** 2
        self._P[:, 0, 0] += qv
        self._P[:, 1, 1] += qv
        self._P[:, 2, 2] += c.yaw_gsf_yaw_noise_rad_rthz**2 * dt

    def _update(self, vel_ne_mps: np.ndarray, vel_std_mps: float) -> None:
        """The velocity update of every model; weights times the innovation likelihood."""
        P = self._P
        nu = vel_ne_mps[None, :] - self._x[:, 0:2]
        S = P[:, 0:2, 0:2] + np.eye(2) * vel_std_mps**2
        det = S[:, 0, 0] * S[:, 1, 1] - S[:, 0, 1] * S[:, 1, 0]
        Sinv = np.empty_like(S)
        Sinv[:, 0, 0], Sinv[:, 1, 1] = S[:, 1, 1] / det, S[:, 0, 0] / det
        Sinv[:, 0, 1] = Sinv[:, 1, 0] = -S[:, 0, 1] / det
        nis = np.sum(nu * (Sinv @ nu[:, :, None])[:, :, 0], axis=1)
        # A far-off model (linearised a long way from its truth) takes a bounded step, and
        # its covariance shrinks only as much: its innovation variance is inflated to a
        # test ratio of 5 sigma (PX4's innovation compression).
        inflate = np.maximum(1.0, nis / 25.0)
        K = P[:, :, 0:2] @ (Sinv / inflate[:, None, None])
        self._x += (K @ nu[:, :, None])[:, :, 0]
        self._x[:, 2] = (self._x[:, 2] + math.pi) % (2.0 * math.pi) - math.pi
        IKH = self._eye.copy()
        IKH[:, :, 0:2] -= K
        P = IKH @ P
        self._P = 0.5 * (P + P.transpose(0, 2, 1))
        like = np.exp(-0.5 * np.minimum(nis, 200.0)) / (2.0 * math.pi * np.sqrt(det))
        w = self._w * like
        total = float(w.sum())
        self._w = w / total if total > 1e-300 and np.isfinite(total) else np.full(w.size, 1.0 / w.size)

    def _compose(self, psi_ref: float) -> None:
        """The heading and its variance from the weighted models."""
        yaw = self._x[:, 2] + psi_ref
        w = self._w
        mean = math.atan2(float(w @ np.sin(yaw)), float(w @ np.cos(yaw)))
        d = (yaw - mean + math.pi) % (2.0 * math.pi) - math.pi
        self.yaw_rad = mean
        self.yaw_var_rad2 = float(w @ (self._P[:, 2, 2] + d * d))
        k = int(np.argmax(w))
        self._best = (wrap_pi(float(yaw[k])), float(w[k]))
        self._reason = ""
