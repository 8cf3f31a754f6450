"""The navigation solution: what the estimator publishes to control and the autopilot.

Control and the autopilot fly on this and nothing else (never on truth). A
truth-fed "perfect estimator" for control tests builds the same type.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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
