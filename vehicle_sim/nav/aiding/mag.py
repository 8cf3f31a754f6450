"""Magnetometer: 3-axis field or heading only (estimator.md 3.2).

3-axis model m = R(q)^T m_n (+ n). Heading model psi(q) against the
tilt-compensated heading psi_m = atan2(-m_h,y, m_h,x) + D, m_h = R_y(theta) R_x(phi) m,
using the *estimated* roll/pitch, so a disturbed field can move yaw only.
Field checks: |m| within ``mag_strength_tol_gauss`` of the reference and the
inclination within ``mag_incl_tol_rad``; a failing sample is not fused.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vehicle_sim.nav.aiding.common import AidStatus, skipped, try_fuse
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav import state as st
from vehicle_sim.nav.ins import SENSOR_HEADING, SENSOR_MAG, norm, quat_to_dcm, quat_to_euler, wrap_pi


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
    return try_fuse(filt, sensor, y, sigma, par, gate, t_s, prev, "mag" if full_vector else "heading", var)
