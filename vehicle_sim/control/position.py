"""Position PI and velocity PID -> thrust vector -> attitude setpoint (50 Hz).

``v_des = K_p (p_sp - p) + K_i int(p_sp - p) + v_ff`` limited to the speed and
climb limits; ``a_des = K_p,v e_v + K_i,v int(e_v) - K_d,v dv/dt + a_ff``; the
thrust force ``F = m (a_des - g e3)`` (NED) is limited to the collective range
with vertical priority and to the tilt limit; the body z axis setpoint is
-F/|F| and the attitude setpoint is built from it and the yaw setpoint (PX4
``bodyzToAttitude``). Anti-windup: the position integrator freezes while the
velocity setpoint is limited, the velocity integrators only integrate errors
that would reduce a saturation, and both are clamped.
"""

from __future__ import annotations

import math

from numba import njit

from vehicle_sim.control.gains import (
    G_POS_I_LIM,
    G_POS_I_XY,
    G_POS_I_Z,
    G_POS_P_XY,
    G_POS_P_Z,
    G_THR_MAX,
    G_THR_MIN,
    G_TILT_MAX,
    G_VEL_D_LPF,
    G_VEL_D_XY,
    G_VEL_D_Z,
    G_VEL_I_LIM_XY,
    G_VEL_I_LIM_Z,
    G_VEL_I_XY,
    G_VEL_I_Z,
    G_VEL_MAX_DN,
    G_VEL_MAX_UP,
    G_VEL_MAX_XY,
    G_VEL_P_XY,
    G_VEL_P_Z,
)
from vehicle_sim.control.vehicle import GRAVITY_MPS2, V_MASS, V_TMAX

# Layout of the position controller's state vector (first index of each 3-vector).
S_POS_I = 0  # position integrators, m s
S_VEL_I = 3  # velocity integrators, m
S_VEL_PREV = 6  # last velocity, m/s (for the derivative)
S_VEL_DOT = 9  # low-passed velocity derivative, m/s^2
S_PRIMED = 12  # 1 once S_VEL_PREV holds a velocity
N_POS_STATE = 13

# Layout of the position controller's output vector.
O_THRUST_NED = 0  # thrust force NED, N (3)
O_Q_DES = 3  # attitude setpoint, q_wxyz (4)
O_VEL_DES = 7  # velocity setpoint NED, m/s (3)
O_ACC_DES = 10  # acceleration setpoint NED, m/s^2 (3)
N_POS_OUT = 13


@njit(cache=True, error_model="numpy")
def _clamp(x, lo, hi):
    return min(max(x, lo), hi)


@njit(cache=True, error_model="numpy")
def body_z_to_quat(zx, zy, zz, yaw_rad, out, offset):
    """Attitude whose body z axis is the unit vector z and whose heading is yaw.

    Writes the scalar-first quaternion body->NED into out[offset:offset + 4].
    """
    # y_b is perpendicular to z and to the yaw direction x_c = (cos, sin, 0).
    xc0 = math.cos(yaw_rad)
    xc1 = math.sin(yaw_rad)
    y0 = zy * 0.0 - zz * xc1
    y1 = zz * xc0 - zx * 0.0
    y2 = zx * xc1 - zy * xc0
    ny = math.sqrt(y0 * y0 + y1 * y1 + y2 * y2)
    if ny < 1e-6:
        # Thrust axis horizontal along the heading: any perpendicular will do.
        y0, y1, y2 = -xc1, xc0, 0.0
    else:
        y0 /= ny
        y1 /= ny
        y2 /= ny
    x0 = y1 * zz - y2 * zy
    x1 = y2 * zx - y0 * zz
    x2 = y0 * zy - y1 * zx
    # Rotation matrix columns x, y, z -> quaternion (Shepperd's method).
    r00, r11, r22 = x0, y1, zz
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        w = 0.25 * s
        qx = (y2 - zy) / s
        qy = (zx - x2) / s
        qz = (x1 - y0) / s
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        w = (y2 - zy) / s
        qx = 0.25 * s
        qy = (y0 + x1) / s
        qz = (zx + x2) / s
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        w = (zx - x2) / s
        qx = (y0 + x1) / s
        qy = 0.25 * s
        qz = (zy + y2) / s
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        w = (x1 - y0) / s
        qx = (zx + x2) / s
        qy = (zy + y2) / s
        qz = 0.25 * s
    if w < 0.0:
        w, qx, qy, qz = -w, -qx, -qy, -qz
    out[offset] = w
    out[offset + 1] = qx
    out[offset + 2] = qy
    out[offset + 3] = qz


@njit(cache=True, error_model="numpy")
def position_step(
    p_sp, v_ff, a_ff, yaw_sp_rad, xy_pos_mode, z_pos_mode, pos, vel, integrate, state, gains,
    vehicle, dt_s, out,
):
    """One 50 Hz tick of the position and velocity loops.

    Args:
        p_sp: (3,) position setpoint NED, m.
        v_ff: (3,) velocity feed-forward NED, m/s (the whole setpoint on a
            channel whose position mode is off).
        a_ff: (3,) acceleration feed-forward NED, m/s^2.
        yaw_sp_rad: heading setpoint.
        xy_pos_mode, z_pos_mode: close the position loop horizontally / vertically.
        pos, vel: (3,) estimated position and velocity NED.
        integrate: False holds all integrators (on the ground).
        state: (N_POS_STATE,) controller memory, updated in place.
        gains: `ControlGains.as_array()`.
        vehicle: `VehicleModel.as_array()`.
        dt_s: tick length.
        out: (N_POS_OUT,) thrust force NED (N), q_des, v_des, a_des.
    """
    m = vehicle[V_MASS]
    if state[S_PRIMED] == 0.0:
        state[S_VEL_PREV] = vel[0]
        state[S_VEL_PREV + 1] = vel[1]
        state[S_VEL_PREV + 2] = vel[2]
        state[S_PRIMED] = 1.0
    ex = p_sp[0] - pos[0]
    ey = p_sp[1] - pos[1]
    ez = p_sp[2] - pos[2]
    vx = v_ff[0]
    vy = v_ff[1]
    vz = v_ff[2]
    if xy_pos_mode:
        vx += gains[G_POS_P_XY] * ex + gains[G_POS_I_XY] * state[S_POS_I]
        vy += gains[G_POS_P_XY] * ey + gains[G_POS_I_XY] * state[S_POS_I + 1]
    if z_pos_mode:
        vz += gains[G_POS_P_Z] * ez + gains[G_POS_I_Z] * state[S_POS_I + 2]
    vh = math.sqrt(vx * vx + vy * vy)
    vmax = gains[G_VEL_MAX_XY]
    xy_limited = vh > vmax
    if xy_limited:
        vx *= vmax / vh
        vy *= vmax / vh
    vz_lim = _clamp(vz, -gains[G_VEL_MAX_UP], gains[G_VEL_MAX_DN])
    z_limited = vz_lim != vz
    vz = vz_lim
    lim_p = gains[G_POS_I_LIM]
    if integrate and xy_pos_mode and not xy_limited and gains[G_POS_I_XY] > 0.0:
        imax = lim_p / gains[G_POS_I_XY]
        state[S_POS_I] = _clamp(state[S_POS_I] + ex * dt_s, -imax, imax)
        state[S_POS_I + 1] = _clamp(state[S_POS_I + 1] + ey * dt_s, -imax, imax)
    if integrate and z_pos_mode and not z_limited and gains[G_POS_I_Z] > 0.0:
        imax = lim_p / gains[G_POS_I_Z]
        state[S_POS_I + 2] = _clamp(state[S_POS_I + 2] + ez * dt_s, -imax, imax)
    # Low-passed velocity derivative for the D term.
    alpha = 1.0 - math.exp(-2.0 * math.pi * gains[G_VEL_D_LPF] * dt_s)
    for i in range(3):
        state[S_VEL_DOT + i] += alpha * ((vel[i] - state[S_VEL_PREV + i]) / dt_s - state[S_VEL_DOT + i])
        state[S_VEL_PREV + i] = vel[i]
    evx = vx - vel[0]
    evy = vy - vel[1]
    evz = vz - vel[2]
    ax = gains[G_VEL_P_XY] * evx + gains[G_VEL_I_XY] * state[S_VEL_I] - gains[G_VEL_D_XY] * state[S_VEL_DOT]
    ay = gains[G_VEL_P_XY] * evy + gains[G_VEL_I_XY] * state[S_VEL_I + 1] - gains[G_VEL_D_XY] * state[S_VEL_DOT + 1]
    az = gains[G_VEL_P_Z] * evz + gains[G_VEL_I_Z] * state[S_VEL_I + 2] - gains[G_VEL_D_Z] * state[S_VEL_DOT + 2]
    ax += a_ff[0]
    ay += a_ff[1]
    az += a_ff[2]
    # Thrust force NED, vertical first.
    t_all = 4.0 * vehicle[V_TMAX]
    t_max = gains[G_THR_MAX] * t_all
    t_min = gains[G_THR_MIN] * t_all
    fx = m * ax
    fy = m * ay
    fz = m * (az - GRAVITY_MPS2)
    fz_lim = _clamp(fz, -t_max, -t_min)
    z_sat = fz_lim != fz
    fz = fz_lim
    fh_max = min(-fz * math.tan(gains[G_TILT_MAX]), math.sqrt(max(t_max * t_max - fz * fz, 0.0)))
    fh = math.sqrt(fx * fx + fy * fy)
    xy_sat = fh > fh_max
    if xy_sat:
        fx *= fh_max / fh
        fy *= fh_max / fh
    if integrate:
        # Integrate only errors that do not push further into a saturation.
        if gains[G_VEL_I_XY] > 0.0 and (not xy_sat or evx * fx + evy * fy < 0.0):
            imax = gains[G_VEL_I_LIM_XY] / gains[G_VEL_I_XY]
            state[S_VEL_I] = _clamp(state[S_VEL_I] + evx * dt_s, -imax, imax)
            state[S_VEL_I + 1] = _clamp(state[S_VEL_I + 1] + evy * dt_s, -imax, imax)
        z_pushing = (fz <= -t_max and evz < 0.0) or (fz >= -t_min and evz > 0.0)
        if gains[G_VEL_I_Z] > 0.0 and not (z_sat and z_pushing):
            imax = gains[G_VEL_I_LIM_Z] / gains[G_VEL_I_Z]
            state[S_VEL_I + 2] = _clamp(state[S_VEL_I + 2] + evz * dt_s, -imax, imax)
    fn = math.sqrt(fx * fx + fy * fy + fz * fz)
    if not math.isfinite(fn) or not math.isfinite(yaw_sp_rad):
        # A non-finite input: ask for level hover thrust and forget the loop memory.
        for i in range(N_POS_STATE):
            state[i] = 0.0
        fx, fy, fz = 0.0, 0.0, -m * GRAVITY_MPS2
        fn = -fz
        vx = vy = vz = 0.0
        yaw_sp_rad = 0.0
    body_z_to_quat(-fx / fn, -fy / fn, -fz / fn, yaw_sp_rad, out, O_Q_DES)
    out[O_THRUST_NED] = fx
    out[O_THRUST_NED + 1] = fy
    out[O_THRUST_NED + 2] = fz
    out[O_VEL_DES] = vx
    out[O_VEL_DES + 1] = vy
    out[O_VEL_DES + 2] = vz
    out[O_ACC_DES] = fx / m
    out[O_ACC_DES + 1] = fy / m
    out[O_ACC_DES + 2] = fz / m + GRAVITY_MPS2
