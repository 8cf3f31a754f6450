"""The compiled rigid-body kernels against a plain-numpy reference of the same equations.

The reference is written from the equations in `dynamics`'s docstring with
numpy vectors and scipy's rotation (scalar last, so the quaternion order is
converted explicitly), independently of the scalar-unrolled kernels, as the
SR-CDKF is checked against a Kalman filter.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from vehicle_sim.world import dynamics
from vehicle_sim.world.airframe import Airframe

AF = Airframe()
P = dynamics.airframe_params(AF)
#: PX4 quad-X: motor positions (x forward, y right) in units of the motor offset, and spin signs.
MOTOR_XY = np.array([[1, 1], [-1, -1], [1, -1], [-1, 1]], float)
SPIN = np.array([1.0, 1.0, -1.0, -1.0])  # +1 counter-clockwise seen from above


def reference_derivative(x: np.ndarray, cmd: np.ndarray, wind: np.ndarray) -> np.ndarray:
    """xdot of the airborne vehicle, from the docstring's equations."""
    pos, vel, q, w, rotor = x[0:3], x[3:6], x[6:10], x[10:13], x[13:17]
    R = Rotation.from_quat([q[1], q[2], q[3], q[0]]).as_matrix()  # body -> NED
    thrusts = AF.thrust_coeff_n_per_rad2_s2 * rotor**2
    v_rel = R.T @ (vel - wind)
    mu_eff = AF.rotor_drag_per_s * np.mean(np.abs(rotor)) / AF.hover_omega_rad_s
    f_aero = -AF.mass_kg * mu_eff * np.array([v_rel[0], v_rel[1], 0.0])
    f_aero -= 0.5 * AF.air_density_kg_m3 * AF.drag_area_m2 * np.linalg.norm(v_rel) * v_rel
    force_body = np.array([0.0, 0.0, -thrusts.sum()]) + f_aero
    acc = AF.gravity_mps2 * np.array([0.0, 0.0, 1.0]) + R @ force_body / AF.mass_kg
    q_dot = 0.5 * _hamilton(q, np.concatenate(([0.0], w)))
    a = AF.motor_offset_m
    arm = np.column_stack([MOTOR_XY * a, np.zeros(4)])  # motor positions, FRD, m
    tau = sum(np.cross(r, [0.0, 0.0, -t]) for r, t in zip(arm, thrusts))
    tau[2] = AF.yaw_moment_ratio_m * (SPIN * thrusts).sum()
    h_rotor = np.array([0.0, 0.0, -AF.rotor_inertia_kg_m2 * (SPIN * rotor).sum()])
    J = np.diag(AF.inertia_kg_m2)
    w_dot = np.linalg.solve(J, tau - np.cross(w, J @ w) - np.cross(w, h_rotor))
    rotor_dot = (np.clip(cmd, 0.0, AF.omega_max_rad_s) - rotor) / AF.motor_time_constant_s
    return np.concatenate([vel, acc, q_dot, w_dot, rotor_dot])


def _hamilton(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, av = a[0], a[1:]
    bw, bv = b[0], b[1:]
    return np.concatenate(([aw * bw - av @ bv], aw * bv + bw * av + np.cross(av, bv)))


def reference_rk4(x: np.ndarray, cmd: np.ndarray, wind: np.ndarray, dt: float) -> np.ndarray:
    k1 = reference_derivative(x, cmd, wind)
    k2 = reference_derivative(x + 0.5 * dt * k1, cmd, wind)
    k3 = reference_derivative(x + 0.5 * dt * k2, cmd, wind)
    k4 = reference_derivative(x + dt * k3, cmd, wind)
    out = x + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
    out[6:10] /= np.linalg.norm(out[6:10])
    return out


def _random_flight_states(n: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = rng.standard_normal(4)
        x = np.concatenate([
            rng.uniform(-50, 50, 3) - [0, 0, 60], rng.uniform(-8, 8, 3), q / np.linalg.norm(q),
            rng.uniform(-3, 3, 3), rng.uniform(250, 600, 4),
        ])  # fmt: skip
        yield x, rng.uniform(-50, 700, 4), rng.uniform(-6, 6, 3)


def test_the_compiled_derivative_equals_the_reference_equations():
    out = np.empty(dynamics.N_STATES)
    for x, cmd, wind in _random_flight_states(50):
        dynamics.derivative(x, cmd, wind, P, out)
        np.testing.assert_allclose(out, reference_derivative(x, cmd, wind), rtol=1e-12, atol=1e-9)


def test_the_compiled_rk4_step_equals_the_reference_step():
    work = np.zeros((5, dynamics.N_STATES))
    for x, cmd, wind in _random_flight_states(50, seed=4):
        expected = reference_rk4(x, cmd, wind, 1e-3)
        got = x.copy()
        dynamics.rk4_step(got, cmd, wind, 1e-3, P, work)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-10)  # rounding of O(10) terms


def test_the_reference_catches_a_wrong_sign():
    """The comparison has teeth: a flipped yaw-moment ratio shows at once."""
    x, cmd, wind = next(_random_flight_states(1, seed=5))
    x[13:17] = [300.0, 320.0, 500.0, 520.0]  # a strong yaw torque
    wrong = P.copy()
    wrong[dynamics.P_KAPPA] *= -1
    out = np.empty(dynamics.N_STATES)
    dynamics.derivative(x, cmd, wind, wrong, out)
    with pytest.raises(AssertionError):
        np.testing.assert_allclose(out, reference_derivative(x, cmd, wind), rtol=1e-9)
