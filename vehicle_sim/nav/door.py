"""The estimator's door: every sample is checked before anything else sees it.

Non-finite or out-of-range values, bad IMU windows, IMU time not increasing and
unknown types are refused with a one-line reason (the estimator counts them).
"""

from __future__ import annotations

import math

import numpy as np

from vehicle_sim.samples import BaroSample, BatterySample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample


def _finite(*values: float) -> bool:
    for v in values:
        if not math.isfinite(float(v)):
            return False
    return True


def _finite_vec(v: np.ndarray | None, shape: tuple[int, ...], bound: float) -> bool:
    """Shape, numeric dtype, and every element finite with |e| < bound."""
    if v is None:
        return True
    a = v if type(v) is np.ndarray else np.asarray(v)
    if a.shape != shape or a.dtype.kind not in "fiu":
        return False
    for e in a.tolist():
        if not abs(e) < bound:  # also False for NaN and inf
            return False
    return True


def refusal(s: object, last_imu_t_s: float | None) -> str | None:
    """Why a sample is refused (non-finite, out of range, IMU time not increasing, unknown type), or None."""
    if isinstance(s, ImuSample):
        if not (_finite(s.t_s, s.dt_s, s.temperature_c) and 0.0 < s.dt_s <= 0.1):
            return "imu: bad time or window"
        if not (_finite_vec(s.gyro_rad_s, (3,), 50.0) and _finite_vec(s.accel_mps2, (3,), 250.0)):
            return "imu: non-finite or out-of-range vector"
        if last_imu_t_s is not None and s.t_s <= last_imu_t_s:
            return "imu: time not increasing"
        return None
    if isinstance(s, MagSample):
        ok = _finite(s.t_s) and _finite_vec(s.field_body_gauss, (3,), 4.0)
        return None if ok else "mag: non-finite or out-of-range field"
    if isinstance(s, GpsSample):
        ok = (_finite(s.t_s, s.t_pps_s, s.lat_deg, s.lon_deg, s.alt_amsl_m, s.eph_m, s.epv_m, s.sacc_mps)
              and -90.0 <= s.lat_deg <= 90.0 and -180.0 <= s.lon_deg <= 360.0
              and -1000.0 < s.alt_amsl_m < 20000.0 and _finite_vec(s.vel_ned_mps, (3,), 150.0)
              and 0.0 <= s.eph_m < 1e4 and 0.0 <= s.epv_m < 1e4 and 0.0 <= s.sacc_mps < 1e3
              and s.t_pps_s <= s.t_s + 1e-6)
        return None if ok else "gps: non-finite or out-of-range fix"
    if isinstance(s, BaroSample):
        ok = _finite(s.t_s, s.alt_m) and -1000.0 < s.alt_m < 20000.0
        return None if ok else "baro: non-finite or out-of-range altitude"
    if isinstance(s, FlowSample):
        ok = (_finite(s.t_s, s.integration_time_s, s.distance_m) and 0.0 < s.integration_time_s <= 1.0
              and _finite_vec(s.integrated_flow_rad, (2,), 100.0)
              and _finite_vec(s.integrated_gyro_rad, (3,), 100.0) and abs(s.distance_m) < 1e4)
        return None if ok else "flow: non-finite or out-of-range values"
    if isinstance(s, RangeSample):
        ok = _finite(s.t_s, s.distance_m, s.min_distance_m, s.max_distance_m) and abs(s.distance_m) < 1e4
        return None if ok else "range: non-finite or out-of-range distance"
    return None if isinstance(s, BatterySample) else f"unknown sample type {type(s).__name__}"
