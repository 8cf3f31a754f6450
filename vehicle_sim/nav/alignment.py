"""Static alignment: the initial attitude, gyro and accelerometer bias and field reference (4.6).

A window of ``align_time_s`` IMU samples with at least three magnetometer samples,
judged on its means so that real vehicles align: a miscalibrated accelerometer
(|mean f| within ``align_accel_scale_tol`` of 1 g; the offset along the measured
vertical is the initial accelerometer bias) and motors running (each sample only
within the ``align_*_vibration`` bounds) pass; the mean rate must stay below
``align_gyro_tol_rad_s`` and the two halves' mean specific forces must agree within
``align_accel_tol_mps2`` (no sustained acceleration). Then roll and pitch come from
the mean specific force, gyro bias from the mean rate, yaw from the
tilt-compensated mean field plus the declination at the origin (it waits up to
``align_wait_origin_s`` for the origin, else uses ``declination_default_rad``).
The 3-axis field reference is the mean field rotated into NED with that attitude.
Without any magnetometer sample ``align_wait_mag_s`` after the first IMU sample (a
log without a usable compass) the alignment is tilt-only: a placeholder yaw 0, no
field reference, no wait for the origin; the heading comes later from GPS velocity
(``aiding/yaw_gsf.py``).
Until it aligns, ``waiting_reason`` says precisely what it waits for.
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
        x: initial nominal state (16,): attitude and gyro bias set, the accelerometer
            bias when |f| is off 1 g, the rest zero.
        P0_15: initial covariance in the error15 layout (15, 15).
        field_ref_ned_gauss: the expected magnetic field in NED (3,), None when tilt-only.
    """

    x: np.ndarray
    P0_15: np.ndarray
    field_ref_ned_gauss: np.ndarray | None

    @property
    def heading_known(self) -> bool:
        """False for a tilt-only alignment (no magnetometer): the yaw is a placeholder."""
        return self.field_ref_ned_gauss is not None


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
        self._mag_seen = False
        self.waiting_reason = "alignment: no IMU sample yet"

    def add_mag(self, s: MagSample) -> None:
        """Keep a magnetometer sample (the last 500) for the yaw."""
        self._mag.append(s)
        self._mag_seen = True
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
        f_norm, w_norm = float(norm(s.accel_mps2)), float(norm(s.gyro_rad_s))
        if not (abs(f_norm - GRAVITY_MPS2) < c.align_accel_vibration_mps2 and w_norm < c.align_gyro_vibration_rad_s):
            self._imu.clear()
            self.waiting_reason = (f"alignment: moving (|f| {f_norm:.1f} m/s^2, |w| {w_norm:.2f} rad/s beyond the "
                                   "vibration bounds)")
            return None
        span = self._imu[-1].t_s - self._imu[0].t_s + self._imu[0].dt_s
        mags = [m for m in self._mag if m.t_s >= self._imu[0].t_s - c.align_time_s]
        waited = s.t_s - self._t_first_imu_s
        if span + 1e-9 < c.align_time_s:
            self.waiting_reason = f"alignment: {span:.2f} s of steady IMU, needs {c.align_time_s:.1f} s"
            return None
        tilt_only = not self._mag_seen and waited >= c.align_wait_mag_s
        if len(mags) < 3 and not tilt_only:
            self.waiting_reason = (f"alignment: {len(mags)} magnetometer samples in the window, needs 3"
                                   + ("" if self._mag_seen else
                                      f" (tilt-only after {c.align_wait_mag_s:.1f} s without any)"))
            return None
        if not origin_set and waited < c.align_wait_origin_s and not tilt_only:
            self.waiting_reason = (f"alignment: waiting for the GPS origin ({waited:.1f} of "
                                   f"{c.align_wait_origin_s:.1f} s)")
            return None
        f = np.mean([m.accel_mps2 for m in self._imu], axis=0)
        w = np.mean([m.gyro_rad_s for m in self._imu], axis=0)
        if not self._window_still(f, w):
            return None
        roll = math.atan2(-f[1], -f[2])
        pitch = math.atan2(f[0], math.hypot(f[1], f[2]))
        x = np.zeros(st.N_STATES)
        x[st.BG] = w
        f_mean = float(norm(f))
        if abs(f_mean - GRAVITY_MPS2) >= c.align_accel_tol_mps2:  # a scale error: start the bias on it
            x[st.BA] = f * (1.0 - GRAVITY_MPS2 / f_mean)
        self._imu.clear()
        P0 = initial_covariance15(c)
        if tilt_only:
            # The yaw is a placeholder that nothing observes until GPS-velocity heading resets it;
            # its variance stays the usual one, since a wide yaw spread through the sigma points
            # would tilt the SR-CDKF's mean while it coasts without horizontal aiding.
            x[st.QUAT] = quat_from_euler(roll, pitch, 0.0)
            self.waiting_reason = "aligned tilt-only (no magnetometer): the heading comes from GPS velocity"
            return Alignment(x, P0, None)
        mb = np.mean([m.field_body_gauss for m in mags], axis=0)
        yaw = tilt_compensated_heading_rad(mb, roll, pitch, self.declination_rad)
        x[st.QUAT] = quat_from_euler(roll, pitch, yaw)
        R = np.empty((3, 3))
        quat_to_dcm(x[st.QUAT], R)
        self._mag.clear()
        self.waiting_reason = "aligned"
        return Alignment(x, P0, R @ mb)

    def _window_still(self, f_mean: np.ndarray, w_mean: np.ndarray) -> bool:
        """The window's means pass (else ``waiting_reason`` says which test failed)."""
        c = self.cfg
        w = float(norm(w_mean))
        if not w < c.align_gyro_tol_rad_s:
            self.waiting_reason = f"alignment: turning, |mean rate| {w:.3f} rad/s > {c.align_gyro_tol_rad_s} rad/s"
            return False
        scale = abs(float(norm(f_mean)) / GRAVITY_MPS2 - 1.0)
        if not scale < c.align_accel_scale_tol:
            self.waiting_reason = (f"alignment: |mean specific force| {float(norm(f_mean)):.2f} m/s^2 is "
                                   f"{100 * scale:.0f} % off 1 g (> {100 * c.align_accel_scale_tol:.0f} %)")
            return False
        n = len(self._imu) // 2
        first = np.mean([m.accel_mps2 for m in list(self._imu)[:n]], axis=0) if n else f_mean
        second = np.mean([m.accel_mps2 for m in list(self._imu)[n:]], axis=0)
        drift = float(norm(second - first))
        if not drift < c.align_accel_tol_mps2:
            self.waiting_reason = (f"alignment: accelerating, the mean specific force changed {drift:.2f} m/s^2 "
                                   f"within the window (> {c.align_accel_tol_mps2} m/s^2)")
            return False
        return True
