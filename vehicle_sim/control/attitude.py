"""Attitude control at IMU rate: angle PID (outer), rate PD (inner), then the mixer.

Outer loop (PX4 `AttitudeControl`): the reduced attitude that only tilts the
thrust axis is tracked first and the yaw part is mixed in with weight
``yaw_weight``; ``omega_des = K_att * 2 sign(q_e,w) q_e,v + K_i * int(e)``, with
q_e = q^-1 (x) q_des, clamped to the rate limits. Inner loop in physical units:
``tau = J (K_p e_omega - K_d d(omega)/dt) + omega x J omega`` on the
bias-corrected gyro. The collective is the thrust vector projected on the
current body z axis, T = -F . (R e3), so height holds through tilt transients.
"""

from __future__ import annotations

import math

from numba import njit

from vehicle_sim.control.gains import (
    G_ATT_I,
    G_ATT_I_LIM,
    G_ATT_P_PITCH,
    G_ATT_P_ROLL,
    G_ATT_P_YAW,
    G_RATE_D_LPF,
    G_RATE_D_RP,
    G_RATE_D_YAW,
    G_RATE_MAX_PITCH,
    G_RATE_MAX_ROLL,
    G_RATE_MAX_YAW,
    G_RATE_P_RP,
    G_RATE_P_YAW,
    G_THR_MAX,
    G_THR_MIN,
    G_YAW_WEIGHT,
    N_GAINS,
)
from vehicle_sim.control.mixer import mix
from vehicle_sim.control.position import N_POS_OUT, O_Q_DES, O_THRUST_NED
from vehicle_sim.control.vehicle import (
    N_VEHICLE,
    V_HOVER_OMEGA,
    V_JX,
    V_JY,
    V_JZ,
    V_KT,
    V_TIDLE,
    V_TMAX,
)
from vehicle_sim.quat import qmul_wxyz

# Motor modes for `attitude_step`.
MOTORS_OFF, MOTORS_IDLE, MOTORS_FLY = 0, 1, 2

# Layout of the attitude controller's state vector.
S_ATT_I = 0  # angle integrators, rad s (3)
S_GYRO_PREV = 3  # last bias-corrected rate, rad/s (3)
S_GYRO_DOT = 6  # low-passed rate derivative, rad/s^2 (3)
S_PRIMED = 9  # 1 once S_GYRO_PREV holds a rate
N_ATT_STATE = 10

# Layout of the attitude controller's log output.
L_RATE_SP = 0  # rate setpoint, rad/s (3)
L_TORQUE = 3  # torque, N m (3)
L_THRUST = 6
L_YAW_KEPT = 7
N_ATT_LOG = 8

# Layout of `attitude_tick`'s buffer: every array `attitude_step` reads or writes
# but the inputs, packed in one (each array argument of a compiled call costs
# dispatch time, and the call runs at 250 Hz).
B_POS_OUT = 0
B_STATE = B_POS_OUT + N_POS_OUT
B_GAINS = B_STATE + N_ATT_STATE
B_VEHICLE = B_GAINS + N_GAINS
B_OMEGA = B_VEHICLE + N_VEHICLE
B_LOG = B_OMEGA + 4
N_BUF = B_LOG + N_ATT_LOG


@njit(cache=True, error_model="numpy")
def quat_dcm_z(q0, q1, q2, q3):
    """Third column of R(q) (body z axis in NED) for a unit quaternion body->NED."""
    return (
        2.0 * (q1 * q3 + q0 * q2),
        2.0 * (q2 * q3 - q0 * q1),
        q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3,
    )


@njit(cache=True, error_model="numpy")
def _normalise4(q0, q1, q2, q3):
    n = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    return q0 / n, q1 / n, q2 / n, q3 / n


@njit(cache=True, error_model="numpy")
def attitude_error(q, q_des, yaw_weight):
    """PX4's yaw-deprioritised attitude error 2 sign(q_e,w) q_e,v, rad, body FRD.

    Args:
        q: (4,) current attitude body->NED, scalar first.
        q_des: (4,) desired attitude.
        yaw_weight: 0..1, how much of the yaw error is kept relative to tilt.

    Returns:
        (ex, ey, ez) with the yaw component already divided back by yaw_weight's
        scaling (so the yaw gain keeps its meaning, as in PX4).
    """
    c0, c1, c2, c3 = _normalise4(q[0], q[1], q[2], q[3])
    d0, d1, d2, d3 = _normalise4(q_des[0], q_des[1], q_des[2], q_des[3])
    ez0, ez1, ez2 = quat_dcm_z(c0, c1, c2, c3)
    dz0, dz1, dz2 = quat_dcm_z(d0, d1, d2, d3)
    # Shortest rotation taking the current thrust axis onto the desired one (NED).
    cx = ez1 * dz2 - ez2 * dz1
    cy = ez2 * dz0 - ez0 * dz2
    cz = ez0 * dz1 - ez1 * dz0
    dot = ez0 * dz0 + ez1 * dz1 + ez2 * dz2
    r0, r1, r2, r3 = _normalise4(dot + 1.0, cx, cy, cz)
    if abs(r1) > 1.0 - 1e-5 or abs(r2) > 1.0 - 1e-5:
        red0, red1, red2, red3 = d0, d1, d2, d3
    else:
        red0, red1, red2, red3 = qmul_wxyz(r0, r1, r2, r3, c0, c1, c2, c3)
    # Yaw left between the reduced and the full setpoint, scaled by the weight.
    m0, m1, m2, m3 = qmul_wxyz(red0, -red1, -red2, -red3, d0, d1, d2, d3)
    if m0 < 0.0:
        m0, m1, m2, m3 = -m0, -m1, -m2, -m3
    m0 = min(max(m0, -1.0), 1.0)
    m3 = min(max(m3, -1.0), 1.0)
    w = min(max(yaw_weight, 0.0), 1.0)
    y0 = math.cos(w * math.acos(m0))
    y3 = math.sin(w * math.asin(m3))
    f0, f1, f2, f3 = qmul_wxyz(red0, red1, red2, red3, y0, 0.0, 0.0, y3)
    e0, e1, e2, e3 = qmul_wxyz(c0, -c1, -c2, -c3, f0, f1, f2, f3)
    if e0 < 0.0:
        e1, e2, e3 = -e1, -e2, -e3
    ez = 2.0 * e3
    if w > 1e-4:
        ez /= w
    return 2.0 * e1, 2.0 * e2, ez


@njit(cache=True, error_model="numpy")
def attitude_step(
    motor_mode, pos_out, q, gyro_raw_rad_s, gyro_bias_rad_s, integrate, state, gains, vehicle,
    dt_s, omega_out, log_out,
):
    """One 250 Hz tick: angle PID -> rate PD -> mixer -> motor speeds.

    Args:
        motor_mode: MOTORS_OFF (0 rad/s), MOTORS_IDLE (idle spin, state reset)
            or MOTORS_FLY.
        pos_out: the position loop's output (`position` layout): the desired
            thrust force NED in [0:3] (N, F_z < 0 is up) and the attitude setpoint
            body->NED, scalar first, in [3:7].
        q: (4,) estimated attitude.
        gyro_raw_rad_s: (3,) gyro reading, body FRD.
        gyro_bias_rad_s: (3,) its estimated bias (subtracted here).
        integrate: False holds the angle integrator (on the ground, spool-up).
        state: (N_ATT_STATE,) controller memory, updated in place.
        gains: `ControlGains.as_array()`.
        vehicle: `VehicleModel.as_array()`.
        dt_s: tick length.
        omega_out: (4,) output, motor speed commands M1..M4, rad/s.
        log_out: (N_ATT_LOG,) output: rate setpoint, torque, collective, yaw kept.
    """
    if motor_mode != MOTORS_FLY:
        for i in range(N_ATT_STATE):
            state[i] = 0.0
        for i in range(N_ATT_LOG):
            log_out[i] = 0.0
        w = 0.0
        if motor_mode == MOTORS_IDLE:
            w = math.sqrt(vehicle[V_TIDLE] / vehicle[V_KT])
        for i in range(4):
            omega_out[i] = w
        return
    ex, ey, ez = attitude_error(q, pos_out[O_Q_DES : O_Q_DES + 4], gains[G_YAW_WEIGHT])
    ki = gains[G_ATT_I]
    lim_i = gains[G_ATT_I_LIM]
    if integrate and ki > 0.0:
        imax = lim_i / ki
        state[S_ATT_I] = min(max(state[S_ATT_I] + ex * dt_s, -imax), imax)
        state[S_ATT_I + 1] = min(max(state[S_ATT_I + 1] + ey * dt_s, -imax), imax)
        state[S_ATT_I + 2] = min(max(state[S_ATT_I + 2] + ez * dt_s, -imax), imax)
    rmax_x = gains[G_RATE_MAX_ROLL]
    rmax_y = gains[G_RATE_MAX_PITCH]
    rmax_z = gains[G_RATE_MAX_YAW]
    wx = min(max(gains[G_ATT_P_ROLL] * ex + ki * state[S_ATT_I], -rmax_x), rmax_x)
    wy = min(max(gains[G_ATT_P_PITCH] * ey + ki * state[S_ATT_I + 1], -rmax_y), rmax_y)
    wz = min(max(gains[G_ATT_P_YAW] * ez + ki * state[S_ATT_I + 2], -rmax_z), rmax_z)
    gx = gyro_raw_rad_s[0] - gyro_bias_rad_s[0]
    gy = gyro_raw_rad_s[1] - gyro_bias_rad_s[1]
    gz = gyro_raw_rad_s[2] - gyro_bias_rad_s[2]
    if state[S_PRIMED] == 0.0:
        state[S_GYRO_PREV] = gx
        state[S_GYRO_PREV + 1] = gy
        state[S_GYRO_PREV + 2] = gz
        state[S_PRIMED] = 1.0
    # First-order low-pass on the gyro derivative (the D term's noise filter).
    alpha = 1.0 - math.exp(-2.0 * math.pi * gains[G_RATE_D_LPF] * dt_s)
    state[S_GYRO_DOT] += alpha * ((gx - state[S_GYRO_PREV]) / dt_s - state[S_GYRO_DOT])
    state[S_GYRO_DOT + 1] += alpha * ((gy - state[S_GYRO_PREV + 1]) / dt_s - state[S_GYRO_DOT + 1])
    state[S_GYRO_DOT + 2] += alpha * ((gz - state[S_GYRO_PREV + 2]) / dt_s - state[S_GYRO_DOT + 2])
    state[S_GYRO_PREV] = gx
    state[S_GYRO_PREV + 1] = gy
    state[S_GYRO_PREV + 2] = gz
    jx = vehicle[V_JX]
    jy = vehicle[V_JY]
    jz = vehicle[V_JZ]
    ax = gains[G_RATE_P_RP] * (wx - gx) - gains[G_RATE_D_RP] * state[S_GYRO_DOT]
    ay = gains[G_RATE_P_RP] * (wy - gy) - gains[G_RATE_D_RP] * state[S_GYRO_DOT + 1]
    az = gains[G_RATE_P_YAW] * (wz - gz) - gains[G_RATE_D_YAW] * state[S_GYRO_DOT + 2]
    # tau = J alpha + omega x J omega
    tx = jx * ax + (gy * jz * gz - gz * jy * gy)
    ty = jy * ay + (gz * jx * gx - gx * jz * gz)
    tz = jz * az + (gx * jy * gy - gy * jx * gx)
    bz0, bz1, bz2 = quat_dcm_z(q[0], q[1], q[2], q[3])
    f = O_THRUST_NED
    thrust = -(pos_out[f] * bz0 + pos_out[f + 1] * bz1 + pos_out[f + 2] * bz2)
    t_all = 4.0 * vehicle[V_TMAX]
    thrust = min(max(thrust, gains[G_THR_MIN] * t_all), gains[G_THR_MAX] * t_all)
    kept = mix(thrust, tx, ty, tz, vehicle, omega_out)
    if not (
        math.isfinite(omega_out[0]) and math.isfinite(omega_out[1])
        and math.isfinite(omega_out[2]) and math.isfinite(omega_out[3])
    ):
        # A non-finite input (never expected from the estimator): hold the hover
        # speed with no torque rather than send NaN, and restart the loop memory.
        w = vehicle[V_HOVER_OMEGA]
        for i in range(4):
            omega_out[i] = w
        for i in range(N_ATT_STATE):
            state[i] = 0.0
        tx = ty = tz = 0.0
        kept = 0.0
    log_out[L_RATE_SP] = wx
    log_out[L_RATE_SP + 1] = wy
    log_out[L_RATE_SP + 2] = wz
    log_out[L_TORQUE] = tx
    log_out[L_TORQUE + 1] = ty
    log_out[L_TORQUE + 2] = tz
    log_out[L_THRUST] = thrust
    log_out[L_YAW_KEPT] = kept


@njit(cache=True, error_model="numpy")
def propagate_attitude(q, gyro_raw_rad_s, gyro_bias_rad_s, dt_s):
    """Advance q (body->NED, scalar first) in place by one IMU window of bias-corrected rate.

    q <- q (x) exp(theta / 2), theta = (gyro - bias) dt: the same strapdown step
    the estimator's time update takes, used between navigation refreshes.
    """
    tx = (gyro_raw_rad_s[0] - gyro_bias_rad_s[0]) * dt_s
    ty = (gyro_raw_rad_s[1] - gyro_bias_rad_s[1]) * dt_s
    tz = (gyro_raw_rad_s[2] - gyro_bias_rad_s[2]) * dt_s
    angle = math.sqrt(tx * tx + ty * ty + tz * tz)
    if angle > 1e-12:
        k = math.sin(0.5 * angle) / angle
        d0, d1, d2, d3 = math.cos(0.5 * angle), tx * k, ty * k, tz * k
    else:
        d0, d1, d2, d3 = 1.0, 0.5 * tx, 0.5 * ty, 0.5 * tz
    r0, r1, r2, r3 = qmul_wxyz(q[0], q[1], q[2], q[3], d0, d1, d2, d3)
    r0, r1, r2, r3 = _normalise4(r0, r1, r2, r3)
    q[0] = r0
    q[1] = r1
    q[2] = r2
    q[3] = r3


@njit(cache=True, error_model="numpy")
def attitude_tick(propagate, motor_mode, q, gyro_raw_rad_s, gyro_bias_rad_s, integrate, dt_s, buf):
    """`propagate_attitude` (if propagate) then `attitude_step`, in one compiled call.

    Args:
        propagate: first advance q in place by this IMU window (between navigation refreshes).
        motor_mode, q, gyro_raw_rad_s, gyro_bias_rad_s, integrate, dt_s: as for `attitude_step`.
        buf: (N_BUF,) pos_out, state, gains, vehicle, omega_out and log_out of
            `attitude_step` at the B_* offsets.
    """
    if propagate:
        propagate_attitude(q, gyro_raw_rad_s, gyro_bias_rad_s, dt_s)
    attitude_step(
        motor_mode, buf[B_POS_OUT:B_STATE], q, gyro_raw_rad_s, gyro_bias_rad_s, integrate, buf[B_STATE:B_GAINS],
        buf[B_GAINS:B_VEHICLE], buf[B_VEHICLE:B_OMEGA], dt_s, buf[B_OMEGA:B_LOG], buf[B_LOG:N_BUF],
    )
