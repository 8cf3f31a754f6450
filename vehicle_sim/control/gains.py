"""Controller gains and limits (docs/sensors-and-vehicle.md section 6.2), in physical units.

The flight computer builds one `ControlGains` from the parameter table
(`autopilot.params`); the compiled kernels take `as_array()` and read it through
the ``G_*`` indices, defined once here.
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass

import numpy as np


@dataclass(frozen=True, slots=True)
class ControlGains:
    """Gains and limits of the position, velocity, attitude and rate loops.

    Attributes:
        pos_p_xy, pos_p_z: position P, 1/s.
        pos_i_xy, pos_i_z: position I, 1/s^2 (anti-windup: frozen while the
            velocity setpoint is limited, clamped to pos_i_limit_mps).
        pos_i_limit_mps: largest velocity the position integrator may add, m/s.
        vel_max_xy_mps: horizontal speed limit.
        vel_max_up_mps, vel_max_down_mps: climb and descent limits, m/s.
        vel_p_xy, vel_i_xy, vel_d_xy: horizontal velocity PID (1/s, 1/s^2, -).
        vel_p_z, vel_i_z, vel_d_z: vertical velocity PID.
        vel_i_limit_xy_mps2, vel_i_limit_z_mps2: largest integrator acceleration.
        vel_d_lpf_hz: low-pass on the velocity derivative.
        tilt_max_rad: tilt limit.
        thrust_min_frac, thrust_max_frac: collective limits, fraction of 4 x T_max.
        att_p_roll, att_p_pitch, att_p_yaw: angle P, 1/s.
        att_i: angle I, 1/s^2, clamped to att_i_limit_rad_s.
        att_i_limit_rad_s: largest rate the angle integrator may add.
        yaw_weight: yaw priority against roll/pitch (PX4 MC_YAW_WEIGHT).
        rate_max_roll_rad_s, rate_max_pitch_rad_s, rate_max_yaw_rad_s: rate limits.
        rate_p_rp, rate_d_rp: roll/pitch rate P (1/s) and D (-), torque = J * (...).
        rate_p_yaw, rate_d_yaw: yaw rate P and D.
        rate_d_lpf_hz: low-pass on the rate derivative.
    """

    pos_p_xy: float = 0.95
    pos_p_z: float = 1.0
    pos_i_xy: float = 0.05
    pos_i_z: float = 0.05
    pos_i_limit_mps: float = 0.3
    vel_max_xy_mps: float = 2.5
    vel_max_up_mps: float = 1.0
    vel_max_down_mps: float = 0.5
    vel_p_xy: float = 1.8
    vel_i_xy: float = 0.4
    vel_d_xy: float = 0.2
    vel_p_z: float = 4.0
    vel_i_z: float = 2.0
    vel_d_z: float = 0.0
    vel_i_limit_xy_mps2: float = 3.0
    vel_i_limit_z_mps2: float = 4.0
    vel_d_lpf_hz: float = 5.0
    tilt_max_rad: float = math.radians(35.0)
    thrust_min_frac: float = 0.1
    thrust_max_frac: float = 0.9
    att_p_roll: float = 6.5
    att_p_pitch: float = 6.5
    att_p_yaw: float = 2.8
    att_i: float = 0.3
    att_i_limit_rad_s: float = 0.3
    yaw_weight: float = 0.4
    rate_max_roll_rad_s: float = math.radians(220.0)
    rate_max_pitch_rad_s: float = math.radians(220.0)
    rate_max_yaw_rad_s: float = math.radians(200.0)
    rate_p_rp: float = 20.0
    rate_d_rp: float = 0.4
    rate_p_yaw: float = 4.0
    rate_d_yaw: float = 0.0
    rate_d_lpf_hz: float = 30.0

    def as_array(self) -> np.ndarray:
        """The values in field order, the layout the ``G_*`` indices address."""
        return np.array(astuple(self), dtype=np.float64)


(
    G_POS_P_XY,
    G_POS_P_Z,
    G_POS_I_XY,
    G_POS_I_Z,
    G_POS_I_LIM,
    G_VEL_MAX_XY,
    G_VEL_MAX_UP,
    G_VEL_MAX_DN,
    G_VEL_P_XY,
    G_VEL_I_XY,
    G_VEL_D_XY,
    G_VEL_P_Z,
    G_VEL_I_Z,
    G_VEL_D_Z,
    G_VEL_I_LIM_XY,
    G_VEL_I_LIM_Z,
    G_VEL_D_LPF,
    G_TILT_MAX,
    G_THR_MIN,
    G_THR_MAX,
    G_ATT_P_ROLL,
    G_ATT_P_PITCH,
    G_ATT_P_YAW,
    G_ATT_I,
    G_ATT_I_LIM,
    G_YAW_WEIGHT,
    G_RATE_MAX_ROLL,
    G_RATE_MAX_PITCH,
    G_RATE_MAX_YAW,
    G_RATE_P_RP,
    G_RATE_D_RP,
    G_RATE_P_YAW,
    G_RATE_D_YAW,
    G_RATE_D_LPF,
) = range(34)
N_GAINS = 34
