"""Quad-X mixer (PX4 numbering, FRD) with desaturation that keeps roll/pitch before yaw.

Motors: M1 front-right CCW, M2 rear-left CCW, M3 front-left CW, M4 rear-right CW
(docs/sensors-and-vehicle.md section 6.3). Forward map, per-motor thrusts T_i:

    T     = T1 + T2 + T3 + T4
    tau_x = a (-T1 + T2 + T3 - T4)
    tau_y = a ( T1 - T2 + T3 - T4)
    tau_z = kappa (T1 + T2 - T3 - T4)

Desaturation order: roll/pitch first (scaled down only if their spread alone
exceeds the thrust range), then the collective is shifted into range, then yaw
is scaled down to what is left; finally each T_i is clipped and
omega_i = sqrt(T_i / k_T).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vehicle_sim.control.vehicle import V_ARM, V_KAPPA, V_KT, V_TMAX, V_TMIN

#: Signs of (tau_x, tau_y, tau_z) in each motor's thrust, rows M1..M4.
MOTOR_SIGNS = np.array(
    [[-1.0, 1.0, 1.0], [1.0, -1.0, 1.0], [1.0, 1.0, -1.0], [-1.0, -1.0, -1.0]]
)


def allocation_matrix(arm_offset_m: float, torque_ratio_m: float) -> np.ndarray:
    """The forward map: [T, tau_x, tau_y, tau_z] = M @ [T1, T2, T3, T4].

    Args:
        arm_offset_m: motor offset a along body x and y, m.
        torque_ratio_m: kappa = k_Q / k_T, m.

    Returns:
        4x4 matrix.
    """
    m = np.ones((4, 4))
    m[1] = arm_offset_m * MOTOR_SIGNS[:, 0]
    m[2] = arm_offset_m * MOTOR_SIGNS[:, 1]
    m[3] = torque_ratio_m * MOTOR_SIGNS[:, 2]
    return m


@njit(cache=True, error_model="numpy")
def mix(thrust_n, tau_x, tau_y, tau_z, vehicle, omega_out):
    """Motor speeds for a collective thrust and body torques, desaturated.

    Args:
        thrust_n: collective thrust, N.
        tau_x, tau_y, tau_z: body torques FRD, N m.
        vehicle: `VehicleModel.as_array()`.
        omega_out: (4,) output, motor speed commands M1..M4, rad/s.

    Returns:
        The fraction of the yaw torque that was kept (1.0 when unsaturated).
    """
    a = vehicle[V_ARM]
    kappa = vehicle[V_KAPPA]
    lo = vehicle[V_TMIN]
    hi = vehicle[V_TMAX]
    rx = tau_x / (4.0 * a)
    ry = tau_y / (4.0 * a)
    yz = tau_z / (4.0 * kappa)
    rp0 = -rx + ry
    rp1 = rx - ry
    rp2 = rx + ry
    rp3 = -rx - ry
    rp_max = max(max(rp0, rp1), max(rp2, rp3))
    rp_min = min(min(rp0, rp1), min(rp2, rp3))
    spread = rp_max - rp_min
    span = hi - lo
    if spread > span:
        # Roll/pitch alone exceed the range: keep their ratio, fill the range.
        k = span / spread
        rp0 *= k
        rp1 *= k
        rp2 *= k
        rp3 *= k
        rp_min *= k
        base = lo - rp_min
    else:
        base = thrust_n / 4.0
        if base + rp_max > hi:
            base = hi - rp_max
        if base + rp_min < lo:
            base = lo - rp_min
    u0 = base + rp0
    u1 = base + rp1
    u2 = base + rp2
    u3 = base + rp3
    # Yaw: M1, M2 take +yz, M3, M4 take -yz; keep the largest fraction that fits.
    s = 1.0
    if yz > 0.0:
        s = min(s, (hi - max(u0, u1)) / yz, (min(u2, u3) - lo) / yz)
    elif yz < 0.0:
        s = min(s, (min(u0, u1) - lo) / -yz, (hi - max(u2, u3)) / -yz)
    s = max(s, 0.0)
    u0 += s * yz
    u1 += s * yz
    u2 -= s * yz
    u3 -= s * yz
    kt = vehicle[V_KT]
    omega_out[0] = math.sqrt(min(max(u0, lo), hi) / kt)
    omega_out[1] = math.sqrt(min(max(u1, lo), hi) / kt)
    omega_out[2] = math.sqrt(min(max(u2, lo), hi) / kt)
    omega_out[3] = math.sqrt(min(max(u3, lo), hi) / kt)
    return s
