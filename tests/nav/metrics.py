"""Error metrics of an estimate history against synthetic or world truth."""

from __future__ import annotations

import numpy as np

from vehicle_sim import geodesy
from vehicle_sim.nav.ins import attitude_error_rad, quat_to_euler, wrap_pi


def errors(hist, truth_t_s, truth_pos, truth_vel, truth_q, home):
    """Per-epoch errors (estimate minus truth) in the truth's NED frame.

    Returns:
        dict with pos (N,3), vel (N,3), att (N,3) rotation vector est-from-true,
        yaw (N,), and the truth indices.
    """
    idx = np.clip(np.searchsorted(truth_t_s, hist.t_s - 1e-9), 0, len(truth_t_s) - 1)
    origin = geodesy.Home(*hist.origin)
    off = geodesy.geodetic_to_ned(origin.lat_deg, origin.lon_deg, origin.alt_amsl_m, home)
    pe = hist.pos_ned_m + off - truth_pos[idx]
    ve = hist.vel_ned_mps - truth_vel[idx]
    ae = np.array([attitude_error_rad(a, b) for a, b in zip(hist.q_wxyz, truth_q[idx])])
    ye = np.array([wrap_pi(quat_to_euler(a)[2] - quat_to_euler(b)[2]) for a, b in zip(hist.q_wxyz, truth_q[idx])])
    tilt = np.array([np.subtract(quat_to_euler(a)[:2], quat_to_euler(b)[:2]) for a, b in zip(hist.q_wxyz, truth_q[idx])])
    return {"pos": pe, "vel": ve, "att": ae, "yaw": ye, "tilt": tilt, "idx": idx}


def rms(a, mask=None, axis=0):
    """Root mean square over epochs (optionally masked)."""
    a = a if mask is None else a[mask]
    return np.sqrt(np.mean(np.square(a), axis=axis))
