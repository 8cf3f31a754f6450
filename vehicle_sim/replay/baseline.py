"""A Madgwick MARG filter on the log's own samples: the baseline each replay figure stands beside.

A complementary filter of this kind is what a navigation filter must beat on
attitude; running it on exactly the samples the estimator gets makes the
comparison fair. It uses the `ahrs` package (the ``dev`` extra only): without
it `madgwick` returns None and the replay simply has no baseline.

Madgwick's frames: the Earth frame has z along the specific force at rest
and x to magnetic north (NWU), the sensor frame z up (FLU); FRD/NED data go in
as (x, -y, -z) and the quaternion comes back the same way, ``[w, x, -y, -z]``.
It starts at the attitude the first second of accelerometer and magnetometer
data give (TRIAD), so it needs no convergence time, and starts again so after
every hole in the IMU data the replay restarts its own filter at.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehicle_sim.replay.logdata import RESTART_AFTER_GAP_S, LogData
from vehicle_sim.samples import ImuSample, MagSample

#: Madgwick's MARG gain (the ahrs default, from his report: 0.041).
MADGWICK_GAIN = 0.041
_INIT_WINDOW_S = 1.0
_FLIP = np.array([1.0, -1.0, -1.0])
_FLIP_Q = np.array([1.0, 1.0, -1.0, -1.0])


@dataclass(frozen=True, slots=True)
class Baseline:
    """The baseline filter's attitude at every IMU sample.

    Attributes:
        name: the filter, ``"madgwick"``.
        t_s: IMU sample times, s, (N,).
        q_wxyz: attitude body FRD -> NED (magnetic north), (N, 4).
    """

    name: str
    t_s: np.ndarray
    q_wxyz: np.ndarray


def _triad_q_wxyz(accel_mps2: np.ndarray, field_gauss: np.ndarray) -> np.ndarray:
    """Body FRD -> NED (magnetic) quaternion from one specific force and one field."""
    from scipy.spatial.transform import Rotation

    down = -accel_mps2 / np.linalg.norm(accel_mps2)
    east = np.cross(down, field_gauss)
    east /= np.linalg.norm(east)
    north = np.cross(east, down)
    x, y, z, w = Rotation.from_matrix(np.vstack([north, east, down])).as_quat()
    return np.array([w, x, y, z])


def madgwick(log: LogData, t_from_s: float | None = None, t_to_s: float | None = None) -> Baseline | None:
    """Run Madgwick's MARG filter over the log's IMU and magnetometer samples.

    Args:
        log: the log.
        t_from_s, t_to_s: the replay's window on the log's clock, s (None: unbounded).

    Returns:
        The attitude history, or None without the `ahrs` package or without
        magnetometer data.
    """
    try:
        from ahrs.filters import Madgwick
    except ImportError:
        return None
    lo = -np.inf if t_from_s is None else t_from_s
    hi = np.inf if t_to_s is None else t_to_s
    inside = [s for s in log.samples if lo <= s.t_s <= hi]
    imu = [s for s in inside if isinstance(s, ImuSample)]
    mags = [s for s in inside if isinstance(s, MagSample)]
    if not imu or not mags:
        return None
    t = np.array([s.t_s for s in imu])
    dt = np.array([s.dt_s for s in imu])
    gyro = np.array([s.gyro_rad_s for s in imu]) * _FLIP
    accel = np.array([s.accel_mps2 for s in imu]) * _FLIP
    t_mag = np.array([s.t_s for s in mags])
    field = np.array([s.field_body_gauss for s in mags]) * _FLIP
    # the latest magnetometer reading at each IMU sample (-1: none yet)
    last_mag = np.searchsorted(t_mag, t, side="right") - 1
    out = np.full((t.size, 4), np.nan)
    # a fresh start after each hole in the IMU data, as the replay's own filter
    starts = np.concatenate([[0], np.flatnonzero(np.diff(t) > RESTART_AFTER_GAP_S) + 1, [t.size]])
    filt = Madgwick(gain=MADGWICK_GAIN)
    for lo, hi in zip(starts[:-1], starts[1:]):
        first = lo + int(np.argmax(last_mag[lo:hi] >= 0))
        if last_mag[first] < 0:
            continue
        init = (t[lo:hi] >= t[first]) & (t[lo:hi] < t[first] + _INIT_WINDOW_S)
        in_window = (t_mag >= t[first]) & (t_mag < t[first] + _INIT_WINDOW_S)
        m0 = field[in_window].mean(axis=0) if in_window.any() else field[last_mag[first]]
        q = _triad_q_wxyz(accel[lo:hi][init].mean(axis=0) * _FLIP, m0 * _FLIP) * _FLIP_Q
        for i in range(first, hi):
            q = filt.updateMARG(q, gyr=gyro[i], acc=accel[i], mag=field[last_mag[i]], dt=dt[i])
            out[i] = q
    out *= _FLIP_Q
    return Baseline("madgwick", t, np.where(out[:, :1] < 0.0, -out, out))
