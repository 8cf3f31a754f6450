"""6-DOF quadrotor rigid-body dynamics: the one source of the equations.

State x (17, float64), named slices below: position NED (m), velocity NED (m/s),
attitude quaternion body FRD -> NED, scalar first, angular rate FRD (rad/s) and
the four rotor speeds (rad/s, PX4 motor order). Equations (docs/sensors-and-vehicle.md
section 2)::

    p' = v
    m v' = m g e3 + R(q) (-T e3 + F_aero^b)
    q' = 1/2 q (x) [0, w]
    J w' = tau - w x J w + w x (J_r sum s_i Omega_i e3)
    Omega_i' = (clip(Omega_cmd_i, 0, Omega_max) - Omega_i) / tau_m

with T = sum k_T Omega_i^2, tau from the quad-X geometry, tau_z = kappa sum s_i T_i,
F_aero^b = -m mu_eff [v_rel_x, v_rel_y, 0] - 1/2 rho CdA |v_rel| v_rel,
v_rel = R^T (v - wind) and mu_eff = mu * mean(Omega) / Omega_hover.

The integrator is fixed-step RK4 (command and wind held over the step), the
quaternion renormalised after each step; `step` adds ground contact. All
kernels are numba-compiled (cache=True) and callable from Python, so tests check
exactly the code the world runs.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from vehicle_sim.world.airframe import Airframe

# State indices.
POS = slice(0, 3)
VEL = slice(3, 6)
QUAT = slice(6, 10)
OMEGA = slice(10, 13)
ROTOR = slice(13, 17)
N_STATES = 17
# The same blocks' first indices: compiled kernels index with integers, not slices.
I_POS, I_VEL, I_QUAT, I_OMEGA, I_ROTOR = 0, 3, 6, 10, 13

# Parameter indices (see `airframe_params`).
P_MASS, P_IXX, P_IYY, P_IZZ, P_KT, P_KAPPA, P_A, P_OMEGA_MAX = 0, 1, 2, 3, 4, 5, 6, 7
P_TAU_M, P_MU, P_CDA, P_RHO, P_JR, P_G, P_OMEGA_HOVER = 8, 9, 10, 11, 12, 13, 14
N_PARAMS = 15

#: Time constant with which a landed vehicle levels itself on its legs, s.
GROUND_LEVELLING_TAU_S = 0.1


def airframe_params(airframe: Airframe) -> np.ndarray:
    """Pack an `Airframe` into the kernel parameter vector."""
    p = np.zeros(N_PARAMS)
    p[P_MASS] = airframe.mass_kg
    p[P_IXX], p[P_IYY], p[P_IZZ] = airframe.inertia_kg_m2
    p[P_KT] = airframe.thrust_coeff_n_per_rad2_s2
    p[P_KAPPA] = airframe.yaw_moment_ratio_m
    p[P_A] = airframe.motor_offset_m
    p[P_OMEGA_MAX] = airframe.omega_max_rad_s
    p[P_TAU_M] = airframe.motor_time_constant_s
    p[P_MU] = airframe.rotor_drag_per_s
    p[P_CDA] = airframe.drag_area_m2
    p[P_RHO] = airframe.air_density_kg_m3
    p[P_JR] = airframe.rotor_inertia_kg_m2
    p[P_G] = airframe.gravity_mps2
    p[P_OMEGA_HOVER] = airframe.hover_omega_rad_s
    return p


@numba.njit(cache=True, error_model="numpy")
def sum_sq4(x: np.ndarray, i: int) -> float:
    """x[i]^2 + ... + x[i+3]^2, summed in index order (the rotor thrusts, the quaternion norm)."""
    return x[i] * x[i] + x[i + 1] * x[i + 1] + x[i + 2] * x[i + 2] + x[i + 3] * x[i + 3]


@numba.njit(cache=True, error_model="numpy")
def body_to_ned(q: np.ndarray, v0: float, v1: float, v2: float) -> tuple[float, float, float]:
    """R(q) v for a w-first quaternion q (array with q[0..3]) and a body vector v."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return (
        (1 - 2 * (y * y + z * z)) * v0 + 2 * (x * y - w * z) * v1 + 2 * (x * z + w * y) * v2,
        2 * (x * y + w * z) * v0 + (1 - 2 * (x * x + z * z)) * v1 + 2 * (y * z - w * x) * v2,
        2 * (x * z - w * y) * v0 + 2 * (y * z + w * x) * v1 + (1 - 2 * (x * x + y * y)) * v2,
    )


@numba.njit(cache=True, error_model="numpy")
def ned_to_body(q: np.ndarray, v0: float, v1: float, v2: float) -> tuple[float, float, float]:
    """R(q)^T v for a w-first quaternion q and an NED vector v."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    return (
        (1 - 2 * (y * y + z * z)) * v0 + 2 * (x * y + w * z) * v1 + 2 * (x * z - w * y) * v2,
        2 * (x * y - w * z) * v0 + (1 - 2 * (x * x + z * z)) * v1 + 2 * (y * z + w * x) * v2,
        2 * (x * z + w * y) * v0 + 2 * (y * z - w * x) * v1 + (1 - 2 * (x * x + y * y)) * v2,
    )


@numba.njit(cache=True, error_model="numpy")
def specific_force_body(x: np.ndarray, wind_ned: np.ndarray, p: np.ndarray) -> tuple[float, float, float]:
    """Airborne specific force f^b = (-T e3 + F_aero^b) / m, FRD, m/s^2 (accelerometer truth)."""
    kt = p[P_KT]
    thrust = kt * sum_sq4(x, I_ROTOR)
    q = x[I_QUAT : I_QUAT + 4]
    vr0, vr1, vr2 = ned_to_body(q, x[I_VEL] - wind_ned[0], x[I_VEL + 1] - wind_ned[1], x[I_VEL + 2] - wind_ned[2])
    mean_rotor = 0.25 * (abs(x[I_ROTOR]) + abs(x[I_ROTOR + 1]) + abs(x[I_ROTOR + 2]) + abs(x[I_ROTOR + 3]))
    mu_eff = p[P_MU] * mean_rotor / p[P_OMEGA_HOVER]
    body = 0.5 * p[P_RHO] * p[P_CDA] * math.sqrt(vr0 * vr0 + vr1 * vr1 + vr2 * vr2) / p[P_MASS]
    return (-mu_eff * vr0 - body * vr0, -mu_eff * vr1 - body * vr1, -thrust / p[P_MASS] - body * vr2)


@numba.njit(cache=True, error_model="numpy")
def derivative(x: np.ndarray, cmd: np.ndarray, wind_ned: np.ndarray, p: np.ndarray, xdot: np.ndarray) -> None:
    """xdot = f(x, cmd, wind): the equations of the module docstring.

    Args:
        x: state (17,).
        cmd: commanded rotor speeds, rad/s (4,), clipped to [0, omega_max].
        wind_ned: wind velocity NED, m/s (3,).
        p: parameters from `airframe_params`.
        xdot: output (17,).
    """
    f0, f1, f2 = specific_force_body(x, wind_ned, p)
    a0, a1, a2 = body_to_ned(x[I_QUAT : I_QUAT + 4], f0, f1, f2)
    xdot[I_POS] = x[I_VEL]
    xdot[I_POS + 1] = x[I_VEL + 1]
    xdot[I_POS + 2] = x[I_VEL + 2]
    xdot[I_VEL] = a0
    xdot[I_VEL + 1] = a1
    xdot[I_VEL + 2] = a2 + p[P_G]
    qw, qx, qy, qz = x[I_QUAT], x[I_QUAT + 1], x[I_QUAT + 2], x[I_QUAT + 3]
    wx, wy, wz = x[I_OMEGA], x[I_OMEGA + 1], x[I_OMEGA + 2]
    xdot[I_QUAT] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    xdot[I_QUAT + 1] = 0.5 * (qw * wx + qy * wz - qz * wy)
    xdot[I_QUAT + 2] = 0.5 * (qw * wy - qx * wz + qz * wx)
    xdot[I_QUAT + 3] = 0.5 * (qw * wz + qx * wy - qy * wx)
    kt = p[P_KT]
    t1 = kt * x[I_ROTOR] * x[I_ROTOR]
    t2 = kt * x[I_ROTOR + 1] * x[I_ROTOR + 1]
    t3 = kt * x[I_ROTOR + 2] * x[I_ROTOR + 2]
    t4 = kt * x[I_ROTOR + 3] * x[I_ROTOR + 3]
    a = p[P_A]
    tau_x = a * (-t1 + t2 + t3 - t4)
    tau_y = a * (t1 - t2 + t3 - t4)
    tau_z = p[P_KAPPA] * (t1 + t2 - t3 - t4)
    # Rotor angular momentum along +z (FRD) is -J_r sum s_i Omega_i; gyroscopic torque -w x h_r.
    h_r = p[P_JR] * (x[I_ROTOR] + x[I_ROTOR + 1] - x[I_ROTOR + 2] - x[I_ROTOR + 3])
    tau_x += wy * h_r
    tau_y -= wx * h_r
    ixx, iyy, izz = p[P_IXX], p[P_IYY], p[P_IZZ]
    xdot[I_OMEGA] = (tau_x - (izz - iyy) * wy * wz) / ixx
    xdot[I_OMEGA + 1] = (tau_y - (ixx - izz) * wz * wx) / iyy
    xdot[I_OMEGA + 2] = (tau_z - (iyy - ixx) * wx * wy) / izz
    omax = p[P_OMEGA_MAX]
    for i in range(4):
        c = min(max(cmd[i], 0.0), omax)
        xdot[I_ROTOR + i] = (c - x[I_ROTOR + i]) / p[P_TAU_M]


@numba.njit(cache=True, error_model="numpy")
def normalize_quaternion(x: np.ndarray) -> None:
    """Renormalise x[I_QUAT : I_QUAT + 4] in place."""
    n = math.sqrt(sum_sq4(x, I_QUAT))
    for i in range(I_QUAT, I_QUAT + 4):
        x[i] /= n


@numba.njit(cache=True, error_model="numpy")
def rk4_step(
    x: np.ndarray, cmd: np.ndarray, wind_ned: np.ndarray, dt_s: float, p: np.ndarray, work: np.ndarray
) -> None:
    """Advance x in place by one RK4 step of dt_s (cmd and wind held), then renormalise q.

    Args:
        work: scratch array of shape (5, 17).
    """
    k1, k2, k3, k4, xt = work[0], work[1], work[2], work[3], work[4]
    derivative(x, cmd, wind_ned, p, k1)
    for i in range(N_STATES):
        xt[i] = x[i] + 0.5 * dt_s * k1[i]
    derivative(xt, cmd, wind_ned, p, k2)
    for i in range(N_STATES):
        xt[i] = x[i] + 0.5 * dt_s * k2[i]
    derivative(xt, cmd, wind_ned, p, k3)
    for i in range(N_STATES):
        xt[i] = x[i] + dt_s * k3[i]
    derivative(xt, cmd, wind_ned, p, k4)
    for i in range(N_STATES):
        x[i] += dt_s / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
    normalize_quaternion(x)


@numba.njit(cache=True, error_model="numpy")
def _levelling_rate(x: np.ndarray) -> None:
    """Set the body rate of a landed vehicle: roll/pitch back to level on its legs, no yaw."""
    d0, d1, _ = ned_to_body(x[I_QUAT : I_QUAT + 4], 0.0, 0.0, 1.0)
    k = 1.0 / GROUND_LEVELLING_TAU_S
    x[I_OMEGA] = -k * d1
    x[I_OMEGA + 1] = k * d0
    x[I_OMEGA + 2] = 0.0


@numba.njit(cache=True, error_model="numpy")
def step(
    x: np.ndarray,
    cmd: np.ndarray,
    wind_ned: np.ndarray,
    dt_s: float,
    p: np.ndarray,
    work: np.ndarray,
    on_ground: bool,
    f_body: np.ndarray,
) -> bool:
    """One physics step with ground contact (flat ground at NED down = 0 for the CG).

    A landed vehicle stays put (v = 0), levels itself on its legs and only lifts off
    once the thrust's vertical part exceeds its weight; an airborne vehicle that
    reaches the ground stops there (never falls through), and the specific force of
    that step carries the stop (-v / dt), so the accelerometer sees the touchdown.

    Args:
        x: state, advanced in place.
        on_ground: contact flag before the step.
        f_body: output, specific force after the step, FRD, m/s^2 (3,).

    Returns:
        The contact flag after the step.
    """
    if on_ground:
        # Lift off only when the thrust's vertical component beats gravity.
        derivative(x, cmd, wind_ned, p, work[0])
        if work[0][I_VEL + 2] < 0.0:
            on_ground = False
    stop_n = stop_e = stop_d = 0.0  # the touchdown's deceleration this step, NED, m/s^2
    if on_ground:
        p_n, p_e = x[I_POS], x[I_POS + 1]
        _levelling_rate(x)
        for i in range(I_VEL, I_VEL + 3):
            x[i] = 0.0
        rk4_step(x, cmd, wind_ned, dt_s, p, work)
        x[I_POS], x[I_POS + 1], x[I_POS + 2] = p_n, p_e, 0.0
        for i in range(I_VEL, I_VEL + 3):
            x[i] = 0.0
        _levelling_rate(x)
    else:
        rk4_step(x, cmd, wind_ned, dt_s, p, work)
        if x[I_POS + 2] >= 0.0 and x[I_VEL + 2] >= 0.0:
            stop_n, stop_e, stop_d = -x[I_VEL] / dt_s, -x[I_VEL + 1] / dt_s, -x[I_VEL + 2] / dt_s
            x[I_POS + 2] = 0.0
            for i in range(I_VEL, I_VEL + 3):
                x[i] = 0.0
            on_ground = True
            _levelling_rate(x)
    if on_ground:
        f0, f1, f2 = ned_to_body(x[I_QUAT : I_QUAT + 4], stop_n, stop_e, stop_d - p[P_G])
    else:
        f0, f1, f2 = specific_force_body(x, wind_ned, p)
    f_body[0], f_body[1], f_body[2] = f0, f1, f2
    return on_ground
