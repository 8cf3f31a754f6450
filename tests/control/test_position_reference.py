"""The compiled position/velocity loop against a plain-numpy reference of the same controller.

The reference follows the module docstring with vectors (numpy clips and norms,
scipy's rotation for the attitude setpoint) instead of the kernel's unrolled
scalars, and is stepped side by side with the kernel over random flights, so a
slip in an index or a limit shows as a difference.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

from vehicle_sim.control.gains import ControlGains
from vehicle_sim.control.position import N_POS_OUT, N_POS_STATE, position_step
from vehicle_sim.control.vehicle import GRAVITY_MPS2, VehicleModel

GAINS = ControlGains()
VEH = VehicleModel()
DT = 0.02


class ReferencePositionLoop:
    """Position PI -> velocity PID -> thrust vector -> attitude setpoint, in numpy."""

    def __init__(self) -> None:
        self.pos_i = np.zeros(3)
        self.vel_i = np.zeros(3)
        self.vel_prev: np.ndarray | None = None
        self.vel_dot = np.zeros(3)

    def step(self, p_sp, v_ff, a_ff, yaw, pos, vel, integrate=True):
        g, m = GAINS, VEH.mass_kg
        if self.vel_prev is None:
            self.vel_prev = vel.copy()
        e_p = p_sp - pos
        kp = np.array([g.pos_p_xy, g.pos_p_xy, g.pos_p_z])
        ki = np.array([g.pos_i_xy, g.pos_i_xy, g.pos_i_z])
        v_des = v_ff + kp * e_p + ki * self.pos_i
        speed = np.linalg.norm(v_des[:2])
        xy_limited = speed > g.vel_max_xy_mps
        if xy_limited:
            v_des[:2] *= g.vel_max_xy_mps / speed
        vz = float(np.clip(v_des[2], -g.vel_max_up_mps, g.vel_max_down_mps))
        z_limited = vz != v_des[2]
        v_des[2] = vz
        if integrate and not xy_limited:
            imax = g.pos_i_limit_mps / g.pos_i_xy
            self.pos_i[:2] = np.clip(self.pos_i[:2] + e_p[:2] * DT, -imax, imax)
        if integrate and not z_limited:
            imax = g.pos_i_limit_mps / g.pos_i_z
            self.pos_i[2] = np.clip(self.pos_i[2] + e_p[2] * DT, -imax, imax)
        alpha = 1.0 - math.exp(-2.0 * math.pi * g.vel_d_lpf_hz * DT)
        self.vel_dot += alpha * ((vel - self.vel_prev) / DT - self.vel_dot)
        self.vel_prev = vel.copy()
        e_v = v_des - vel
        kpv = np.array([g.vel_p_xy, g.vel_p_xy, g.vel_p_z])
        kiv = np.array([g.vel_i_xy, g.vel_i_xy, g.vel_i_z])
        kdv = np.array([g.vel_d_xy, g.vel_d_xy, g.vel_d_z])
        a_des = kpv * e_v + kiv * self.vel_i - kdv * self.vel_dot + a_ff
        t_all = 4.0 * VEH.motor_thrust_max_n
        t_max, t_min = g.thrust_max_frac * t_all, g.thrust_min_frac * t_all
        force = m * (a_des - [0.0, 0.0, GRAVITY_MPS2])
        fz = float(np.clip(force[2], -t_max, -t_min))
        z_sat = fz != force[2]
        force[2] = fz
        fh_max = min(-fz * math.tan(g.tilt_max_rad), math.sqrt(max(t_max**2 - fz**2, 0.0)))
        fh = np.linalg.norm(force[:2])
        xy_sat = fh > fh_max
        if xy_sat:
            force[:2] *= fh_max / fh
        if integrate:
            if not xy_sat or e_v[:2] @ force[:2] < 0.0:
                imax = g.vel_i_limit_xy_mps2 / g.vel_i_xy
                self.vel_i[:2] = np.clip(self.vel_i[:2] + e_v[:2] * DT, -imax, imax)
            pushing = (fz <= -t_max and e_v[2] < 0.0) or (fz >= -t_min and e_v[2] > 0.0)
            if not (z_sat and pushing):
                imax = g.vel_i_limit_z_mps2 / g.vel_i_z
                self.vel_i[2] = np.clip(self.vel_i[2] + e_v[2] * DT, -imax, imax)
        z_b = -force / np.linalg.norm(force)
        y_b = np.cross(z_b, [math.cos(yaw), math.sin(yaw), 0.0])
        y_b /= np.linalg.norm(y_b)
        x_b = np.cross(y_b, z_b)
        q_xyzw = Rotation.from_matrix(np.column_stack([x_b, y_b, z_b])).as_quat()
        q = np.roll(q_xyzw, 1) * (1 if q_xyzw[3] >= 0 else -1)
        return np.concatenate([force, q, v_des, force / m + [0.0, 0.0, GRAVITY_MPS2]])


def test_the_compiled_position_loop_equals_the_reference_over_random_flights():
    rng = np.random.default_rng(11)
    for _ in range(20):
        ref = ReferencePositionLoop()
        state, out = np.zeros(N_POS_STATE), np.zeros(N_POS_OUT)
        pos, vel = rng.uniform(-20, 20, 3) - [0, 0, 10], rng.uniform(-3, 3, 3)
        p_sp = pos + rng.uniform(-15, 15, 3)
        v_ff, a_ff, yaw = rng.uniform(-1, 1, 3), rng.uniform(-0.5, 0.5, 3), rng.uniform(-math.pi, math.pi)
        for _ in range(100):
            pos = pos + vel * DT
            vel = vel + rng.normal(0.0, 0.2, 3)
            position_step(
                p_sp, v_ff, a_ff, yaw, True, True, pos, vel, True, state, GAINS.as_array(), VEH.as_array(), DT, out
            )
            np.testing.assert_allclose(out, ref.step(p_sp, v_ff, a_ff, yaw, pos, vel), rtol=1e-9, atol=1e-9)
