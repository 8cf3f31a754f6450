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

from vehicle_sim.nav.aiding.common import AidStatus, skipped, try_fuse
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav import state as st
from vehicle_sim.nav.ins import SENSOR_HEADING, SENSOR_MAG, norm, quat_to_dcm, quat_to_euler, wrap_pi


def tilt_compensated_heading_rad(field_body_gauss: np.ndarray, roll_rad: float, pitch_rad: float,
                                 declination_rad: float) -> float:
    """Heading from a body-frame field and a roll/pitch, rad in (-pi, pi]."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    mx, my, mz = (float(v) for v in field_body_gauss)
    # R_x(phi) then R_y(theta).
    y1 = cr * my - sr * mz
    z1 = sr * my + cr * mz
    hx = cp * mx + sp * z1
    return wrap_pi(math.atan2(-y1, hx) + declination_rad)


def inclination_rad(field_ned_gauss: np.ndarray) -> float:
    """Dip angle of a field vector, positive down, rad."""
    return math.atan2(float(field_ned_gauss[2]), math.hypot(float(field_ned_gauss[0]), float(field_ned_gauss[1])))


def fuse_mag(
    filt, field_body_gauss: np.ndarray, field_ref_ned_gauss: np.ndarray, full_vector: bool,
    cfg: NavConfig, t_s: float, prev: AidStatus,
) -> AidStatus:
    """Try one magnetometer update.

    Args:
        filt: the core filter.
        field_body_gauss: measured field, FRD, gauss (3,).
        field_ref_ned_gauss: expected field in NED, gauss (3,).
        full_vector: fuse the 3-axis vector (else heading only).
        cfg: tuning. t_s: time, s. prev: previous status (its shape is kept: 3 or 1).
    """
    strength = float(norm(field_body_gauss))
    ref_strength = float(norm(field_ref_ned_gauss))
    R = np.empty((3, 3))
    quat_to_dcm(filt.x[st.QUAT], R)
    incl = inclination_rad(R @ field_body_gauss)
    strength_ok = abs(strength - ref_strength) < cfg.mag_strength_tol_gauss
    incl_ok = abs(incl - inclination_rad(field_ref_ned_gauss)) < cfg.mag_incl_tol_rad
    if full_vector:
        y = np.asarray(field_body_gauss, dtype=float)
        sigma = np.full(3, cfg.mag_noise_gauss)
        sensor, gate, par = SENSOR_MAG, cfg.mag_gate_sigma, np.asarray(field_ref_ned_gauss, dtype=float)
    else:
        roll, pitch, _ = quat_to_euler(filt.x[st.QUAT])
        decl = math.atan2(float(field_ref_ned_gauss[1]), float(field_ref_ned_gauss[0]))
        y = np.array([tilt_compensated_heading_rad(field_body_gauss, roll, pitch, decl)])
        sigma = np.array([cfg.heading_noise_rad])
        sensor, gate, par = SENSOR_HEADING, cfg.heading_gate_sigma, np.zeros(1)
    if not strength_ok:
        return skipped(prev, y, sigma**2, f"mag: strength {strength:.3f} G off reference {ref_strength:.3f} G")
    if not incl_ok:
        return skipped(prev, y, sigma**2, f"mag: inclination {math.degrees(incl):.1f} deg off reference")
    return try_fuse(filt, sensor, y, sigma, par, gate, t_s, prev, "mag" if full_vector else "heading")

