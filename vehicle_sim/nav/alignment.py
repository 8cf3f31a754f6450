"""Static alignment: the initial attitude, gyro bias and field reference from a still second (4.6).

After ``align_time_s`` of stationary IMU (| |f| - g | < ``align_accel_tol_mps2``,
|w| < ``align_gyro_tol_rad_s``) with at least three magnetometer samples: roll and
pitch from the mean specific force, gyro bias from the mean rate, yaw from the
tilt-compensated mean field plus the declination at the origin (it waits up to
``align_wait_origin_s`` for the origin, else uses ``declination_default_rad``).
The 3-axis field reference is the mean field rotated into NED with that attitude.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from vehicle_sim.nav import state as st
from vehicle_sim.nav.aiding.mag import tilt_compensated_heading_rad
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.ins import GRAVITY_MPS2, norm, quat_to_dcm
from vehicle_sim.quat import quat_from_euler
from vehicle_sim.samples import ImuSample, MagSample


@dataclass(frozen=True, slots=True)
class Alignment:
    """The result of an alignment.

    Attributes:
        x: initial nominal state (16,): attitude and gyro bias set, the rest zero.
        P0_15: initial covariance in the error15 layout (15, 15).
        field_ref_ned_gauss: the expected magnetic field in NED (3,).
    """

    x: np.ndarray
    P0_15: np.ndarray
    field_ref_ned_gauss: np.ndarray


def initial_covariance15(c: NavConfig) -> np.ndarray:
    """The initial error15 covariance from the ``init_*_std`` figures (also the divergence reset's)."""
    return np.diag(np.concatenate([
        np.full(3, c.init_pos_std_m), np.full(3, c.init_vel_std_mps),
        [c.init_tilt_std_rad, c.init_tilt_std_rad, c.init_yaw_std_rad],
        np.full(3, c.init_accel_bias_std_mps2), np.full(3, c.init_gyro_bias_std_rad_s),
    ]) ** 2)


class StaticAlignment:
    """Collects IMU and magnetometer samples until the vehicle has been still long enough.

    Args:
        cfg: tuning.
    """

    def __init__(self, cfg: NavConfig) -> None:
        self.cfg = cfg
        self.declination_rad = cfg.declination_default_rad
        self._imu: deque[ImuSample] = deque()
        self._mag: deque[MagSample] = deque()
        self._t_first_imu_s: float | None = None

    def add_mag(self, s: MagSample) -> None:
        """Keep a magnetometer sample (the last 500) for the yaw."""
        self._mag.append(s)
        while len(self._mag) > 500:
            self._mag.popleft()

    def step(self, s: ImuSample, origin_set: bool) -> Alignment | None:
        """Take one IMU sample; the alignment once the still window is complete, else None."""
        c = self.cfg
        if self._t_first_imu_s is None:
            self._t_first_imu_s = s.t_s
        self._imu.append(s)
        while self._imu and self._imu[0].t_s < s.t_s - c.align_time_s:
            self._imu.popleft()
        still = (abs(float(norm(s.accel_mps2)) - GRAVITY_MPS2) < c.align_accel_tol_mps2
                 and float(norm(s.gyro_rad_s)) < c.align_gyro_tol_rad_s)
        if not still:
            self._imu.clear()
            return None
        span = self._imu[-1].t_s - self._imu[0].t_s + self._imu[0].dt_s
        mags = [m for m in self._mag if m.t_s >= self._imu[0].t_s - c.align_time_s]
        waited = s.t_s - self._t_first_imu_s >= c.align_wait_origin_s
        if span + 1e-9 < c.align_time_s or len(mags) < 3 or (not origin_set and not waited):
            return None
        f = np.mean([m.accel_mps2 for m in self._imu], axis=0)
        w = np.mean([m.gyro_rad_s for m in self._imu], axis=0)
        mb = np.mean([m.field_body_gauss for m in mags], axis=0)
        roll = math.atan2(-f[1], -f[2])
        pitch = math.atan2(f[0], math.hypot(f[1], f[2]))
        yaw = tilt_compensated_heading_rad(mb, roll, pitch, self.declination_rad)
        x = np.zeros(st.N_STATES)
        x[st.QUAT] = quat_from_euler(roll, pitch, yaw)
        x[st.BG] = w
        R = np.empty((3, 3))
        quat_to_dcm(x[st.QUAT], R)
        self._imu.clear()
        self._mag.clear()
        return Alignment(x, initial_covariance15(c), R @ mb)
