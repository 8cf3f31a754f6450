"""The navigation solution: what the estimator publishes to control and the autopilot.

Control and the autopilot fly on this and nothing else (never on truth). A
truth-fed "perfect estimator" for control tests builds the same type.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehicle_sim.nav import health
from vehicle_sim.nav import state as st
from vehicle_sim.nav.ins import norm


@dataclass(frozen=True, slots=True)
class NavSolution:
    """The estimate at one instant.

    Attributes:
        t_s: time of validity, s (flight computer clock).
        pos_ned_m: position NED about the navigation origin, m, shape (3,).
        vel_ned_mps: velocity NED, m/s, shape (3,).
        q_wxyz: attitude body FRD -> NED, scalar first, shape (4,).
        gyro_bias_rad_s: estimated gyro bias, FRD, rad/s, shape (3,); subtract
            it from the raw gyro for the rate loop.
        accel_bias_mps2: estimated accelerometer bias, FRD, m/s^2, shape (3,).
        pos_horiz_accuracy_m: 1-sigma horizontal position accuracy, m.
        pos_vert_accuracy_m: 1-sigma vertical position accuracy, m.
        attitude_valid, velocity_valid, pos_horiz_valid, pos_vert_valid: the
            estimator's own verdict on each part (ESTIMATOR_STATUS flags).
        origin_lat_deg, origin_lon_deg, origin_alt_m: geodetic origin of the NED
            frame, or None before the first good GPS fix.
    """

    t_s: float
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    q_wxyz: np.ndarray
    gyro_bias_rad_s: np.ndarray
    accel_bias_mps2: np.ndarray
    pos_horiz_accuracy_m: float
    pos_vert_accuracy_m: float
    attitude_valid: bool
    velocity_valid: bool
    pos_horiz_valid: bool
    pos_vert_valid: bool
    origin_lat_deg: float | None = None
    origin_lon_deg: float | None = None
    origin_alt_m: float | None = None

    @property
    def healthy(self) -> bool:
        """True when attitude, velocity and position can all be flown on."""
        return (
            self.attitude_valid
            and self.velocity_valid
            and self.pos_horiz_valid
            and self.pos_vert_valid
        )


def solution_validity(fault_flags, age_gps_p_s, age_gps_v_s, age_flow_s, age_baro_s, valid_timeout_s: float):
    """The four validity flags of a `NavSolution`, from how long ago each source fused.

    The one statement of the rule: `Estimator.solution` applies it to scalars and
    batch recorders (the log replay) to whole columns of equal-shape arrays.

    Returns:
        (attitude_valid, velocity_valid, pos_horiz_valid, pos_vert_valid).
    """
    T = valid_timeout_s
    gps_p, gps_v, flow, baro = age_gps_p_s <= T, age_gps_v_s <= T, age_flow_s <= T, age_baro_s <= T
    return (fault_flags & health.FAULT_NONFINITE_RESET) == 0, gps_v | flow, gps_p | flow, gps_p | baro


def position_accuracy_m(pos_variances):
    """1-sigma horizontal and vertical accuracy from the N, E, D variances (..., 3), m."""
    pv = np.asarray(pos_variances, dtype=float)
    if pv.ndim == 1:  # one epoch (the live solution): plain floats
        n, e, d = pv.tolist()
        return math.sqrt(max(n, e)), math.sqrt(d)
    return np.sqrt(np.maximum(pv[..., 0], pv[..., 1])), np.sqrt(pv[..., 2])


def _ro(a: np.ndarray) -> np.ndarray:
    out = np.array(a, dtype=float)
    out.setflags(write=False)
    return out


def _origin(o) -> tuple:
    return (o.lat_deg, o.lon_deg, o.alt_amsl_m) if o else (None, None, None)


def unaligned_solution(t_s: float, origin) -> NavSolution:
    """The solution before alignment: zeros, every validity flag False."""
    z = _ro(np.zeros(3))
    return NavSolution(t_s, z, z, _ro(np.array([1.0, 0, 0, 0])), z, z, float("inf"), float("inf"),
                       False, False, False, False, *_origin(origin))


def aligned_solution(t_s: float, x: np.ndarray, pos_variances_m2: np.ndarray, fault_flags: int, aid: dict,
                     valid_timeout_s: float, origin) -> NavSolution:
    """The solution from the state, its position variances and the aid table (read-only arrays)."""
    xr = _ro(x)
    q = x[st.QUAT] / norm(x[st.QUAT])
    q.setflags(write=False)
    h_acc, v_acc = position_accuracy_m(pos_variances_m2)
    att_ok, vel_ok, pos_h_ok, pos_v_ok = solution_validity(
        fault_flags, t_s - aid["gps_p"].t_last_fuse_s, t_s - aid["gps_v"].t_last_fuse_s,
        t_s - aid["flow"].t_last_fuse_s, t_s - aid["baro"].t_last_fuse_s, valid_timeout_s)
    olat, olon, oalt = _origin(origin)
    return NavSolution(
        t_s=t_s, pos_ned_m=xr[st.POS], vel_ned_mps=xr[st.VEL], q_wxyz=q, gyro_bias_rad_s=xr[st.BG],
        accel_bias_mps2=xr[st.BA], pos_horiz_accuracy_m=float(h_acc), pos_vert_accuracy_m=float(v_acc),
        attitude_valid=bool(att_ok), velocity_valid=bool(vel_ok), pos_horiz_valid=bool(pos_h_ok),
        pos_vert_valid=bool(pos_v_ok), origin_lat_deg=olat, origin_lon_deg=olon, origin_alt_m=oalt,
    )
