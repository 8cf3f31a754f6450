"""Magnetometer: 3-axis field or heading only (docs/estimator.md 3.2).

3-axis model m = R(q)^T m_n (+ n). Heading model psi(q) against the
tilt-compensated heading psi_m = atan2(-m_h,y, m_h,x) + D, m_h = R_y(theta) R_x(phi) m,
using the *estimated* roll/pitch, so a disturbed field can move yaw only;
``heading_yaw_only`` also keeps the update's gain off the tilt and the
accelerometer bias (``yaw_only_gain_map``).
Field checks: |m| within ``mag_strength_tol_gauss`` of the reference and the
inclination within ``mag_incl_tol_rad``; a failing sample is not fused.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vehicle_sim.nav.aiding.common import AidingSource, AidStatus, on_ground, skipped, try_fuse
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav import state as st
from vehicle_sim.nav.core import FilterCore, covariance15, set_covariance15
from vehicle_sim.nav.ins import SENSOR_HEADING, SENSOR_MAG, norm, quat_to_dcm, quat_to_euler, wrap_pi
from vehicle_sim.quat import quat_from_euler
from vehicle_sim.samples import MagSample


@njit(cache=True, error_model="numpy")
def tilt_compensated_heading_rad(field_body_gauss: np.ndarray, roll_rad: float, pitch_rad: float,
                                 declination_rad: float) -> float:
    """Heading from a body-frame field and a roll/pitch, rad in (-pi, pi]."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    mx, my, mz = field_body_gauss[0], field_body_gauss[1], field_body_gauss[2]
    # R_x(phi) then R_y(theta).
    y1 = cr * my - sr * mz
    z1 = sr * my + cr * mz
    hx = cp * mx + sp * z1
    return wrap_pi(math.atan2(-y1, hx) + declination_rad)


@njit(cache=True, error_model="numpy")
def inclination_rad(field_ned_gauss: np.ndarray) -> float:
    """Dip angle of a field vector, positive down, rad."""
    return math.atan2(field_ned_gauss[2], math.hypot(field_ned_gauss[0], field_ned_gauss[1]))


@njit(cache=True, error_model="numpy")
def field_angles(q_wxyz: np.ndarray, field_body_gauss: np.ndarray, declination_rad: float) -> tuple[float, float]:
    """(inclination of the field rotated to NED, tilt-compensated heading) at attitude q, rad.

    The attitude-dependent half of a magnetometer update in one compiled call:
    it runs for every sample and again in every GPS replay.
    """
    R = np.empty((3, 3))
    quat_to_dcm(q_wxyz, R)
    ned = np.empty(3)
    for i in range(3):
        ned[i] = R[i, 0] * field_body_gauss[0] + R[i, 1] * field_body_gauss[1] + R[i, 2] * field_body_gauss[2]
    roll, pitch, _ = quat_to_euler(q_wxyz)
    return inclination_rad(ned), tilt_compensated_heading_rad(field_body_gauss, roll, pitch, declination_rad)


@njit(cache=True, error_model="numpy")
def yaw_only_gain_map(q_wxyz: np.ndarray, mode: int) -> np.ndarray:
    """Gain map (n, n) of a heading update that moves the yaw and nothing that tilts.

    The attitude rows keep only the rotation about NED down (in error15 the body
    vector u = R^T e_3; in additive16 the quaternion direction Xi(q) u), the gyro
    bias rows only the bias about u, the accelerometer bias rows nothing; position
    and velocity rows stay. A heading then cannot pull the tilt or the horizontal
    accelerometer bias through their cross-covariance with yaw (issue #14 cause 1:
    0.005 -> 0.2 m/s^2 in 0.3 s after takeoff), as EKF2's yaw fusion cannot.
    """
    e15 = mode == st.MODE_ERROR15
    n = st.N_ERR15 if e15 else st.N_STATES
    i_att = st.IE_ATT if e15 else st.I_QUAT
    i_ba = st.IE_BA if e15 else st.I_BA
    i_bg = st.IE_BG if e15 else st.I_BG
    R = np.empty((3, 3))
    quat_to_dcm(q_wxyz, R)
    u = R[2, :].copy()  # NED down in the body frame
    G = np.eye(n)
    for i in range(3):
        G[i_ba + i, i_ba + i] = 0.0
        for j in range(3):
            G[i_bg + i, i_bg + j] = u[i] * u[j]
    if e15:
        for i in range(3):
            for j in range(3):
                G[i_att + i, i_att + j] = u[i] * u[j]
        return G
    qw, qx, qy, qz = q_wxyz[0], q_wxyz[1], q_wxyz[2], q_wxyz[3]
    w = np.array([-qx * u[0] - qy * u[1] - qz * u[2], qw * u[0] - qz * u[1] + qy * u[2],
                  qz * u[0] + qw * u[1] - qx * u[2], -qy * u[0] + qx * u[1] + qw * u[2]])  # Xi(q) u
    ww = w[0] * w[0] + w[1] * w[1] + w[2] * w[2] + w[3] * w[3]
    for i in range(4):
        for j in range(4):
            G[i_att + i, i_att + j] = w[i] * w[j] / ww
    return G


def prepare_mag(
    field_body_gauss: np.ndarray, field_ref_ned_gauss: np.ndarray, full_vector: bool, cfg: NavConfig,
) -> tuple:
    """The state-independent part of a magnetometer update, computed once (replays reuse it).

    Args:
        field_body_gauss: measured field, FRD, gauss (3,).
        field_ref_ned_gauss: expected field in NED, gauss (3,).
        full_vector: fuse the 3-axis vector (else heading only).
        cfg: tuning.

    Returns:
        (field, full_vector, strength_reason, ref_incl_rad, sigma, var, par, decl_rad):
        strength_reason is None when the field strength check passes.
    """
    field = np.asarray(field_body_gauss, dtype=float)
    strength = float(norm(field_body_gauss))
    ref_strength = float(norm(field_ref_ned_gauss))
    strength_reason = None
    if not abs(strength - ref_strength) < cfg.mag_strength_tol_gauss:
        strength_reason = f"mag: strength {strength:.3f} G off reference {ref_strength:.3f} G"
    ref_incl = inclination_rad(field_ref_ned_gauss)
    if full_vector:
        sigma = np.full(3, cfg.mag_noise_gauss)
        par = np.asarray(field_ref_ned_gauss, dtype=float)
        decl = 0.0
    else:
        sigma = np.array([cfg.heading_noise_rad])
        par = np.zeros(1)
        decl = math.atan2(float(field_ref_ned_gauss[1]), float(field_ref_ned_gauss[0]))
    return field, full_vector, strength_reason, ref_incl, sigma, sigma**2, par, decl


def fuse_prepared_mag(filt, prep: tuple, cfg: NavConfig, t_s: float, prev: AidStatus) -> AidStatus:
    """Try one magnetometer update: the attitude-dependent parts (inclination, heading) and the fusion.

    Args:
        filt: the core filter. prep: ``prepare_mag``'s output.
        cfg: tuning. t_s: time, s. prev: previous status (its shape is kept: 3 or 1).
    """
    field, full_vector, strength_reason, ref_incl, sigma, var, par, decl = prep
    incl, heading = field_angles(filt.x[st.QUAT], field, decl)
    incl_ok = abs(incl - ref_incl) < cfg.mag_incl_tol_rad
    if full_vector:
        y = field
        sensor, gate = SENSOR_MAG, cfg.mag_gate_sigma
    else:
        y = np.array([heading])
        sensor, gate = SENSOR_HEADING, cfg.heading_gate_sigma
    if strength_reason is not None:
        return skipped(prev, y, var, strength_reason)
    if not incl_ok:
        return skipped(prev, y, var, f"mag: inclination {math.degrees(incl):.1f} deg off reference")
    gain_map = None if full_vector or not cfg.heading_yaw_only else yaw_only_gain_map(filt.x[st.QUAT], filt.mode)
    return try_fuse(filt, sensor, y, sigma, par, gate, t_s, prev, "mag" if full_vector else "heading", var,
                    gain_map)


class MagAiding(AidingSource):
    """The magnetometer: its field reference, the 3-axis / heading choice and the yaw reset.

    Starting condition: a field reference (set at alignment). Continuing
    conditions (checked per sample in ``fuse_prepared_mag``): field strength and
    inclination near the reference. A heading rejected for ``mag_reset_after_s``
    asks for a yaw reset to the magnetometer (4.5), but only when the converged
    GPS-velocity heading (``yaw_gsf.py``) agrees with it within ``yaw_gsf_agree_rad``:
    a disturbed field rejected for long is still wrong, and resetting to it would
    carry its error into the yaw.
    """

    def __init__(self, board: dict[str, AidStatus], cfg: NavConfig) -> None:
        super().__init__("mag", board, cfg)
        self.field_ref_ned_gauss: np.ndarray | None = None
        self._heading_reject_since_s: float | None = None

    def full_vector(self, x: np.ndarray, accel_lp_mps2: np.ndarray, gyro_lp_rad_s: np.ndarray) -> bool:
        """Fuse the 3-axis vector (else heading only): ``mag_mode``, "auto" meaning ``on_ground``."""
        c = self.cfg
        return c.mag_mode == "3axis" or (c.mag_mode == "auto" and self.on_ground(x, accel_lp_mps2, gyro_lp_rad_s))

    def on_ground(self, x: np.ndarray, accel_lp_mps2: np.ndarray, gyro_lp_rad_s: np.ndarray) -> bool:
        """Where 3-axis mag is safe: ``common.on_ground`` at the alignment's rate tolerance."""
        return on_ground(x, accel_lp_mps2, gyro_lp_rad_s, self.cfg.align_gyro_tol_rad_s)

    def prepare(self, s: MagSample, full: bool) -> tuple:
        """The state-independent part of one sample."""
        return prepare_mag(np.asarray(s.field_body_gauss, dtype=float), self.field_ref_ned_gauss, full, self.cfg)

    def fuse(self, filt, prep: tuple, t_s: float) -> None:
        """Try one update (also in GPS replays)."""
        self.status = fuse_prepared_mag(filt, prep, self.cfg, t_s, self.status)

    def yaw_reset_due(self, t_s: float, full: bool, gps_heading_rad: float | None) -> float | None:
        """The heading to reset the yaw to when it has been rejected too long and GPS velocity agrees, else None.

        Args:
            t_s: time, s. full: this sample was a 3-axis one (no reset then).
            gps_heading_rad: the converged GPS-velocity heading, None while it has not converged.
        """
        m = self.status
        if full or not m.rejected or m.innovation.size != 1:
            self._heading_reject_since_s = None
            return None
        if self._heading_reject_since_s is None:
            self._heading_reject_since_s = t_s
            return None
        if t_s - self._heading_reject_since_s <= self.cfg.mag_reset_after_s:
            return None
        self._heading_reject_since_s = None
        heading = float(m.observation[0])
        if gps_heading_rad is None:
            why = "the GPS-velocity heading has not converged"
        elif abs(wrap_pi(heading - gps_heading_rad)) >= self.cfg.yaw_gsf_agree_rad:
            why = f"the GPS-velocity heading is {math.degrees(wrap_pi(heading - gps_heading_rad)):.0f} deg away"
        else:
            return heading
        self.status = skipped(m, m.observation, m.observation_var, f"heading: rejected too long, no yaw reset ({why})")
        return None

    @staticmethod
    def reset_yaw(filt: FilterCore, yaw_rad: float, yaw_std_rad: float) -> None:
        """Set the yaw (keeping roll/pitch) and its 1-sigma, uncorrelated with the rest."""
        roll, pitch, _ = quat_to_euler(filt.x[st.QUAT])
        x = filt.x.copy()
        x[st.QUAT] = quat_from_euler(roll, pitch, yaw_rad)
        filt.x = x
        P = covariance15(filt)
        ia = st.IE_ATT + 2
        P[ia, :] = 0.0
        P[:, ia] = 0.0
        P[ia, ia] = yaw_std_rad**2
        set_covariance15(filt, P)

    def on_yaw_reset(self) -> None:
        """Record the reset in the status."""
        m = self.status
        self.status = skipped(m, m.observation, m.observation_var, "heading: yaw reset to magnetometer")
