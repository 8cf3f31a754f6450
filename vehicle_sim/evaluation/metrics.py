"""Accuracy metrics of `vehicle-sim eval`, as pure functions on time histories.

Everything here takes plain arrays (NED metres, m/s, w-first quaternions) so the
same code scores simulated flights, replayed logs and crafted test histories.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class HoverStats:
    """Scatter of a position history about a hover point (the paper's fig. 10 measure).

    The 1-sigma figures are RMS deviations about the hover point itself (not about
    the mean), so a steady offset counts against the hold, as it does in the paper.
    """

    north_1sigma_m: float
    east_1sigma_m: float
    down_1sigma_m: float
    max_horizontal_m: float
    max_speed_mps: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def hover_stats(pos_ned_m: np.ndarray, vel_ned_mps: np.ndarray, hover_point_ned_m: np.ndarray) -> HoverStats:
    """Scatter about a hover point.

    Args:
        pos_ned_m: positions, shape (N, 3), m.
        vel_ned_mps: velocities, shape (N, 3), m/s.
        hover_point_ned_m: the commanded hover point, shape (3,), m.

    Returns:
        Per-axis RMS deviation, the largest horizontal distance and the largest speed.
    """
    d = np.asarray(pos_ned_m, float) - np.asarray(hover_point_ned_m, float)
    rms = np.sqrt(np.mean(d**2, axis=0))
    return HoverStats(
        north_1sigma_m=float(rms[0]),
        east_1sigma_m=float(rms[1]),
        down_1sigma_m=float(rms[2]),
        max_horizontal_m=float(np.max(np.hypot(d[:, 0], d[:, 1]))),
        max_speed_mps=float(np.max(np.linalg.norm(vel_ned_mps, axis=1))),
    )


def rmse(error: np.ndarray) -> np.ndarray:
    """Root-mean-square of an error history per column; shape (N, k) -> (k,)."""
    e = np.asarray(error, float)
    return np.sqrt(np.mean(e**2, axis=0))


def quat_to_euler_rad(q_wxyz: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (ZYX, body FRD -> NED) of quaternions; shape (N, 4) -> (N, 3), rad."""
    q = np.asarray(q_wxyz, float)
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    roll = np.arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.column_stack([roll, pitch, yaw])


def wrap_pi(angle_rad: np.ndarray) -> np.ndarray:
    """Wrap angles to [-pi, pi)."""
    return (np.asarray(angle_rad) + np.pi) % (2 * np.pi) - np.pi


def attitude_error_deg(q_est_wxyz: np.ndarray, q_true_wxyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Attitude error of an estimate against truth.

    Returns:
        (euler_error_deg, angle_deg): roll/pitch/yaw differences wrapped to
        +/-180 deg, shape (N, 3), and the total rotation angle between the two
        attitudes, shape (N,).
    """
    e = np.degrees(wrap_pi(quat_to_euler_rad(q_est_wxyz) - quat_to_euler_rad(q_true_wxyz)))
    dot = np.abs(np.sum(np.asarray(q_est_wxyz, float) * np.asarray(q_true_wxyz, float), axis=1))
    angle = np.degrees(2 * np.arccos(np.clip(dot, 0.0, 1.0)))
    return e, angle


def nees(error: np.ndarray, covariance: np.ndarray) -> np.ndarray:
    """Normalised estimation error squared e^T P^-1 e per epoch; (N, n), (N, n, n) -> (N,)."""
    e = np.asarray(error, float)
    sol = np.linalg.solve(np.asarray(covariance, float), e[:, :, None])[:, :, 0]
    return np.sum(e * sol, axis=1)


def distance_to_polyline(points_ne_m: np.ndarray, route_ne_m: np.ndarray) -> np.ndarray:
    """Horizontal distance of each point to the nearest segment of a route.

    Args:
        points_ne_m: positions, shape (N, 2), m.
        route_ne_m: route vertices in flight order, shape (M, 2), M >= 1, m.

    Returns:
        Distances, shape (N,), m.
    """
    p = np.asarray(points_ne_m, float)[:, None, :]
    r = np.asarray(route_ne_m, float)
    if len(r) == 1:
        return np.linalg.norm(p[:, 0, :] - r[0], axis=1)
    a, b = r[:-1][None], r[1:][None]
    ab = b - a
    len2 = np.maximum(np.sum(ab * ab, axis=2), 1e-12)
    t = np.clip(np.sum((p - a) * ab, axis=2) / len2, 0.0, 1.0)
    closest = a + t[..., None] * ab
    return np.min(np.linalg.norm(p - closest, axis=2), axis=1)


def closest_approach_m(points_ne_m: np.ndarray, waypoints_ne_m: np.ndarray) -> np.ndarray:
    """For each waypoint, the closest horizontal distance the track came to it; shape (M,)."""
    p = np.asarray(points_ne_m, float)[:, None, :]
    w = np.asarray(waypoints_ne_m, float)[None]
    return np.min(np.linalg.norm(p - w, axis=2), axis=0)


def outage_drift_m(t_s: np.ndarray, horizontal_error_m: np.ndarray, t_start_s: float, t_end_s: float) -> float:
    """Largest horizontal estimation error during an outage minus its value when it began."""
    t = np.asarray(t_s, float)
    err = np.asarray(horizontal_error_m, float)
    inside = (t >= t_start_s) & (t <= t_end_s)
    if not np.any(inside):
        raise ValueError(f"no samples inside the outage {t_start_s}..{t_end_s} s")
    start = err[np.argmax(inside)]
    return float(np.max(err[inside]) - start)


def quat_multiply_wxyz(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a (x) b of w-first quaternions, row-wise; (N, 4), (N, 4) -> (N, 4)."""
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    aw, ax, ay, az = a[:, 0], a[:, 1], a[:, 2], a[:, 3]
    bw, bx, by, bz = b[:, 0], b[:, 1], b[:, 2], b[:, 3]
    return np.column_stack([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ])


def attitude_error_rotvec(q_est_wxyz: np.ndarray, q_true_wxyz: np.ndarray) -> np.ndarray:
    """The error15 attitude error dtheta = Log(q_est^-1 (x) q_true), body frame; (N, 3), rad.

    This is the filter's own error definition (q_true = q_est (x) Exp(dtheta)),
    so it pairs with the attitude block of its covariance.
    """
    q_est = np.asarray(q_est_wxyz, float)
    conj = q_est * np.array([1.0, -1.0, -1.0, -1.0])
    d = quat_multiply_wxyz(conj, q_true_wxyz)
    d = np.where(d[:, :1] < 0.0, -d, d)  # shortest rotation
    v = d[:, 1:]
    s = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(s, d[:, 0])
    scale = np.where(s > 1e-12, angle / np.maximum(s, 1e-12), 2.0)
    return v * scale[:, None]


def hold_mask(t_s: np.ndarray, setpoint_ned_m: np.ndarray, in_air: np.ndarray, settle_s: float = 5.0,
              tol_m: float = 1e-3) -> np.ndarray:
    """Samples of a hold: in the air with the position setpoint still for at least `settle_s`.

    Args:
        t_s: (N,) sample times, s.
        setpoint_ned_m: (N, 3) position setpoint, m.
        in_air: (N,) bool.
        settle_s: how long the setpoint must have been still, s.
        tol_m: largest setpoint step between samples that counts as still, m.

    Returns:
        (N,) bool mask.
    """
    t = np.asarray(t_s, float)
    sp = np.asarray(setpoint_ned_m, float)
    air = np.asarray(in_air, bool)
    mask = np.zeros(len(t), bool)
    t_still = -np.inf
    for i in range(len(t)):
        still = i > 0 and air[i] and air[i - 1] and float(np.max(np.abs(sp[i] - sp[i - 1]))) < tol_m
        if not still:
            t_still = t[i]
        mask[i] = still and t[i] - t_still >= settle_s
    return mask
