"""Quaternion helpers: q_wxyz, body FRD -> NED, ZYX Euler angles.

Math, not truth (like `geodesy`): the flight computer and the MAVLink layer
use it on estimates, tests on truth. Quaternions are scalar first, as MAVLink's
ATTITUDE_QUATERNION (scipy and RotorPy are scalar last); Euler angles are ZYX
(yaw, then pitch, then roll about the new axes), rad.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True, error_model="numpy")
def qmul_wxyz(aw, ax, ay, az, bw, bx, by, bz):
    """Hamilton product a (x) b of two scalar-first quaternions given as components.

    A numba kernel on scalars, so hot loops build no temporary arrays.

    Returns:
        (w, x, y, z) of the product.
    """
    return (
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    )


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> np.ndarray:
    """Body->NED unit quaternion q_wxyz (4,) from ZYX Euler angles, rad."""
    cr, sr = math.cos(roll_rad / 2), math.sin(roll_rad / 2)
    cp, sp = math.cos(pitch_rad / 2), math.sin(pitch_rad / 2)
    cy, sy = math.cos(yaw_rad / 2), math.sin(yaw_rad / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def quat_to_euler(q_wxyz: np.ndarray) -> tuple[float, float, float]:
    """ZYX Euler angles (roll, pitch, yaw), rad, of a body->NED quaternion.

    Args:
        q_wxyz: (4,) unit quaternion, scalar first; used as given, so normalise
            one that may have drifted (``q / |q|``) first.

    Returns:
        (roll_rad, pitch_rad, yaw_rad); pitch in [-pi/2, pi/2], the others in (-pi, pi].
    """
    w, x, y, z = (float(v) for v in q_wxyz)
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b of two 3-vectors, bit for bit np.cross's arithmetic without its axis handling (most of its cost)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])
