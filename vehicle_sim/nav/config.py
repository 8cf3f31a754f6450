"""Estimator tuning: one frozen dataclass, validated once (docs/estimator.md 2.5, 3, 4).

Filter noise is tuning, not truth: it is larger than the sensor datasheets to
cover vibration, quantisation and model error. Gates are in standard deviations
(PX4 convention), test ratio = nu^2 / (gate^2 * innovation variance).
"""

from __future__ import annotations

import dataclasses
import datetime as dt
import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class NavConfig:
    """Estimator parameters; units in every name.

    Attributes are grouped by source; see the README for the meaning of each.
    """

    # SR-CDKF measurement factor: "joseph_qr" (cannot fail, default) or "downdate" (thesis).
    srcdkf_update: str = "joseph_qr"
    # Process noise (densities; discrete std = density / sqrt(dt), 2.3).
    gyro_noise_rad_s_rthz: float = 3e-4
    accel_noise_mps2_rthz: float = 1.2e-2
    gyro_bias_rw_rad_s2_rthz: float = 1e-4
    accel_bias_rw_mps3_rthz: float = 6e-4
    quat_noise_additive16: float = 1e-5
    # Optional random walks standing in for correlated sensor errors the 16 states
    # do not model (GPS Gauss-Markov bias, baro datum drift, mag hard-iron/motor
    # field); they buy consistency at the price of smoothing (README, NEES).
    pos_rw_horiz_m_rthz: float = 0.0
    pos_rw_vert_m_rthz: float = 0.0
    yaw_rw_rad_rthz: float = 0.01
    # Datum errors the 16 states cannot separate (README, NEES; docs/sensors-and-vehicle.md 4.1,
    # 4.3, 4.4): the GPS Gauss-Markov position bias (u-blox M8 class), the residual
    # magnetometer field after calibration (5-10 mG) and the accelerometer scale factor
    # and misalignment after calibration. The filter runs relative to these datums and
    # `covariance()` adds them as consider terms; the GPS bias's drift 2 sigma^2 / tau
    # is also the horizontal position random walk.
    gps_pos_bias_std_horiz_m: float = 1.0
    gps_pos_bias_std_vert_m: float = 2.0
    gps_pos_bias_tau_s: float = 60.0
    mag_residual_gauss: float = 0.01
    accel_scale_std: float = 0.005
    accel_misalignment_std: float = 0.002
    # Bias learning limits (4.4).
    gyro_bias_limit_rad_s: float = 0.15
    accel_bias_limit_mps2: float = 0.6
    # Accelerometer-bias learning inhibited (EKF2's EKF2_ABL_ACCLIM / EKF2_ABL_GYRLIM idea,
    # nav.bias_learning): above these low-passed |f| and |w|, for accel_bias_learn_takeoff_s
    # after leaving the ground, and (horizontal axes) without horizontal aiding.
    accel_bias_learn_inhibit: bool = False
    accel_bias_learn_accel_lim_mps2: float = 25.0
    accel_bias_learn_gyro_lim_rad_s: float = 3.0
    accel_bias_learn_takeoff_s: float = 5.0
    # Initial uncertainty (4.6).
    init_tilt_std_rad: float = 0.05
    init_yaw_std_rad: float = 0.15
    init_pos_std_m: float = 0.5
    init_vel_std_mps: float = 0.3
    init_gyro_bias_std_rad_s: float = 0.01
    init_accel_bias_std_mps2: float = 0.2
    # Static alignment (4.6).
    align_time_s: float = 1.0
    align_accel_tol_mps2: float = 0.49
    align_gyro_tol_rad_s: float = 0.05
    align_wait_origin_s: float = 5.0
    # The still window is judged on its means, so a miscalibrated accelerometer (|f|
    # off 1 g by up to align_accel_scale_tol, its offset taken as the initial bias) and
    # motors running (vibration below the *_vibration bounds) still align; the window's
    # two halves must agree within align_accel_tol_mps2 (no sustained acceleration).
    align_accel_scale_tol: float = 0.15
    align_accel_vibration_mps2: float = 5.0
    align_gyro_vibration_rad_s: float = 1.0
    # No magnetometer sample this long after the first IMU sample: align on tilt alone
    # (a placeholder yaw 0, no field reference) and hold the GPS back until the heading
    # comes from GPS velocity (aiding/yaw_gsf.py).
    align_wait_mag_s: float = 3.0
    # Heading from GPS velocity (aiding/yaw_gsf.py, PX4 EKF2's EKFGSF_yaw): models spread
    # round the circle; their horizontal acceleration and heading random walks; converged
    # when one model holds yaw_gsf_min_weight of the weight and the heading's std is below
    # yaw_gsf_converged_std_rad; restarted after a GPS gap of yaw_gsf_max_gap_s. A yaw reset
    # to the magnetometer needs the converged heading within yaw_gsf_agree_rad of it.
    yaw_gsf_models: int = 5
    yaw_gsf_accel_noise_mps2_rthz: float = 0.5
    yaw_gsf_dv_noise_frac: float = 0.1
    yaw_gsf_yaw_noise_rad_rthz: float = 0.02
    yaw_gsf_min_weight: float = 0.5
    yaw_gsf_converged_std_rad: float = math.radians(10.0)
    yaw_gsf_max_gap_s: float = 1.0
    yaw_gsf_agree_rad: float = math.radians(15.0)
    # The yaw reset from it takes at least this 1-sigma: the bank takes the main filter's
    # tilt as exact, so its own variance is optimistic after a manoeuvre.
    yaw_gsf_reset_std_min_rad: float = math.radians(15.0)
    # Before the heading is known the gravity update waits while the GPS ground speed, or
    # its change over the last second, is above this.
    yaw_gsf_moving_mps: float = 0.3
    # Accelerometer gravity update (3.1): "always" (paper, gated), "unaided" (PX4), "off".
    accel_mode: str = "always"
    accel_noise_mps2: float = 0.5
    accel_gate_sigma: float = 3.0
    accel_sigma_a_mps2: float = 0.49
    accel_sigma_g_rad_s: float = 0.15
    accel_sigma_w_rad_s2: float = 1.5
    accel_lowpass_tau_s: float = 0.2
    accel_period_s: float = 0.1
    # An IMU sample this far from 1 g is an impact (a touchdown, a knock, likely clipped):
    # it is propagated on the last ordinary specific force with the accelerometer noise
    # covering the difference, and the gravity update waits until the low-pass forgot it.
    accel_impact_mps2: float = 19.6
    accel_impact_hold_s: float = 1.0
    # Magnetometer (3.2): "auto" (3-axis at rest, heading in flight), "heading", "3axis".
    mag_mode: str = "auto"
    mag_noise_gauss: float = 0.015
    mag_gate_sigma: float = 3.0
    heading_noise_rad: float = 0.05
    heading_gate_sigma: float = 3.0
    mag_strength_tol_gauss: float = 0.2
    mag_incl_tol_rad: float = math.radians(20.0)
    mag_reset_after_s: float = 5.0
    # The heading update moves only the yaw (and the gyro bias about the vertical):
    # its gain rows for tilt and accelerometer bias are zeroed (aiding.mag.yaw_only_gain_map).
    heading_yaw_only: bool = False
    field_date: dt.date = dt.date(2013, 6, 1)
    declination_default_rad: float = 0.0
    # GPS (3.3).
    gps_pos_noise_min_m: float = 0.5
    gps_vel_noise_min_mps: float = 0.3
    gps_pos_gate_sigma: float = 5.0
    gps_vel_gate_sigma: float = 5.0
    gps_min_fix_type: int = 3
    gps_min_sats: int = 6
    gps_max_eph_m: float = 3.0
    gps_max_sacc_mps: float = 0.5
    gps_origin_checks: int = 5
    gps_reset_timeout_s: float = 7.0
    # ... and only when the fixes over the rejection window moved as their own velocity and
    # the INS say, within gps_reset_consistency_m + gps_reset_consistency_mps * window
    # (aiding.gps.reset_inconsistency); a gap longer than gps_reset_max_gap_s starts the window.
    gps_reset_consistency_m: float = 5.0
    gps_reset_consistency_mps: float = 0.5
    gps_reset_max_gap_s: float = 1.0
    # A down position rejected this long while the baro agrees with it against the
    # estimate resets the height to the fix (alone, after gps_reset_timeout_s).
    gps_height_reset_s: float = 1.0
    gps_max_delay_s: float = 0.5
    gps_delay_compensation: bool = True
    # Longest stretch of IMU windows a GPS replay integrates in one time update
    # (0: each window exactly as live); 0.02 s spans the 50 Hz aiding interval.
    gps_replay_window_s: float = 0.02
    # False: GPS is a consider (Schmidt) update that never moves the attitude (3.3 Ambiguity).
    gps_updates_attitude: bool = True
    # Barometer (3.5).
    baro_noise_m: float = 0.3
    baro_gate_sigma: float = 5.0
    baro_offset_tau_s: float = 200.0
    # Optical flow (3.4).
    flow_noise_min_rad_s: float = 0.15
    flow_noise_max_rad_s: float = 0.5
    flow_gate_sigma: float = 3.0
    flow_min_quality: int = 1
    flow_max_rate_rad_s: float = 2.5
    flow_min_range_m: float = 0.1
    flow_max_range_m: float = 30.0
    flow_max_tilt_rad: float = math.radians(45.0)
    range_max_age_s: float = 0.2
    # Range finder, monitored against height for hagl_ratio (not fused). The ground's
    # height in the navigation frame is tracked as a random walk (PX4's terrain
    # estimate): the frame's vertical datum drifts with the GPS bias, through the baro
    # offset, by ~0.4 m/sqrt(s) (2 m, 60 s Gauss-Markov), and real ground is not flat.
    range_noise_m: float = 0.02
    range_noise_frac: float = 0.01
    hagl_gate_sigma: float = 5.0
    hagl_ground_rw_m_rthz: float = 0.3
    # Health (4.5).
    no_aid_timeout_s: float = 1.0
    valid_timeout_s: float = 5.0
    # Delay buffer (3.3): slots at IMU rate.
    buffer_slots: int = 128

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"NavConfig.{f.name} must be finite, got {v}")
            signed = f.name == "declination_default_rad"
            if isinstance(v, (int, float)) and not isinstance(v, bool) and v < 0 and not signed:
                raise ValueError(f"NavConfig.{f.name} must be >= 0, got {v}")
        if self.accel_mode not in ("always", "unaided", "off"):
            raise ValueError(f"NavConfig.accel_mode must be always|unaided|off, got {self.accel_mode!r}")
        if self.mag_mode not in ("auto", "heading", "3axis"):
            raise ValueError(f"NavConfig.mag_mode must be auto|heading|3axis, got {self.mag_mode!r}")
        if self.srcdkf_update not in ("joseph_qr", "downdate"):
            raise ValueError(f"NavConfig.srcdkf_update must be joseph_qr|downdate, got {self.srcdkf_update!r}")
        if self.gps_pos_bias_tau_s <= 0.0:
            raise ValueError(f"NavConfig.gps_pos_bias_tau_s must be > 0, got {self.gps_pos_bias_tau_s}")
        if self.yaw_gsf_models < 3:
            raise ValueError(f"NavConfig.yaw_gsf_models must be >= 3, got {self.yaw_gsf_models}")
        if self.buffer_slots < 8:
            raise ValueError(f"NavConfig.buffer_slots must be >= 8, got {self.buffer_slots}")
