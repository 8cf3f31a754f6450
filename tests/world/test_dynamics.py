"""Rigid-body dynamics: equilibria, conservation laws, integrator order and ground contact."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vehicle_sim.world import dynamics
from vehicle_sim.world.airframe import Airframe
from vehicle_sim.world.world import InitialState, World

NO_DRAG = Airframe(rotor_drag_per_s=0.0, drag_area_m2=0.0)


def _state(pos=(0.0, 0.0, -10.0), vel=(0.0, 0.0, 0.0), q=(1.0, 0.0, 0.0, 0.0), omega=(0.0, 0.0, 0.0), rotor=(0.0,) * 4):
    x = np.zeros(dynamics.N_STATES)
    x[dynamics.POS], x[dynamics.VEL], x[dynamics.QUAT] = pos, vel, q
    x[dynamics.OMEGA], x[dynamics.ROTOR] = omega, rotor
    return x


def _integrate(x, cmd, p, dt, t_end, wind=np.zeros(3)):
    work = np.zeros((5, dynamics.N_STATES))
    cmd = np.asarray(cmd, float)
    for _ in range(int(round(t_end / dt))):
        dynamics.rk4_step(x, cmd, wind, dt, p, work)
    return x


def _dcm(q):
    out = np.empty((3, 3))
    for i, e in enumerate(np.eye(3)):
        out[:, i] = dynamics.body_to_ned(q, *e)
    return out


def test_hover_total_thrust_equals_weight_at_about_420_rad_s():
    af = Airframe()
    omega_h = af.hover_omega_rad_s
    assert omega_h == pytest.approx(420.0, rel=0.01)
    assert 4 * af.thrust_coeff_n_per_rad2_s2 * omega_h**2 == pytest.approx(af.mass_kg * af.gravity_mps2)
    p = dynamics.airframe_params(af)
    x = _state(rotor=(omega_h,) * 4)
    xdot = np.zeros(dynamics.N_STATES)
    dynamics.derivative(x, np.full(4, omega_h), np.zeros(3), p, xdot)
    assert np.abs(xdot[3:6]).max() < 1e-12
    assert np.abs(xdot[10:13]).max() < 1e-12
    assert dynamics.specific_force_body(x, np.zeros(3), p) == pytest.approx((0.0, 0.0, -af.gravity_mps2))


def test_hover_holds_position_in_the_world():
    af = Airframe()
    w = World(initial=InitialState(pos_ned_m=(0.0, 0.0, -5.0), rotor_rad_s=(af.hover_omega_rad_s,) * 4))
    w.advance(5.0, [af.hover_omega_rad_s] * 4)
    truth = w.truth
    assert truth.pos_ned_m == pytest.approx([0.0, 0.0, -5.0], abs=1e-9)
    assert truth.specific_force_body_mps2 == pytest.approx([0.0, 0.0, -af.gravity_mps2], abs=1e-9)
    assert not truth.on_ground


def test_free_fall_follows_half_g_t_squared_and_reads_zero_specific_force():
    af = NO_DRAG
    p = dynamics.airframe_params(af)
    x = _integrate(_state(pos=(0.0, 0.0, -100.0)), np.zeros(4), p, 0.001, 3.0)
    assert x[2] == pytest.approx(-100.0 + 0.5 * af.gravity_mps2 * 9.0, abs=1e-9)
    assert x[5] == pytest.approx(af.gravity_mps2 * 3.0, abs=1e-9)
    assert dynamics.specific_force_body(x, np.zeros(3), p) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)


def test_free_fall_with_body_drag_approaches_terminal_speed():
    af = Airframe(rotor_drag_per_s=0.0)
    p = dynamics.airframe_params(af)
    x = _integrate(_state(pos=(0.0, 0.0, -5000.0)), np.zeros(4), p, 0.002, 60.0)
    v_terminal = math.sqrt(2 * af.mass_kg * af.gravity_mps2 / (af.air_density_kg_m3 * af.drag_area_m2))
    assert x[5] == pytest.approx(v_terminal, rel=0.01)


def test_torque_free_rotation_conserves_angular_momentum_and_energy():
    af = dataclasses.replace(NO_DRAG, inertia_kg_m2=(0.03, 0.04, 0.05))
    p = dynamics.airframe_params(af)
    inertia = np.array(af.inertia_kg_m2)
    omega0 = np.array([1.0, 2.0, 0.5])
    x = _state(omega=tuple(omega0))
    h0 = _dcm(x[6:10]) @ (inertia * omega0)
    e0 = 0.5 * omega0 @ (inertia * omega0)
    _integrate(x, np.zeros(4), p, 0.001, 10.0)
    w = x[10:13]
    assert _dcm(x[6:10]) @ (inertia * w) == pytest.approx(h0, rel=1e-8, abs=1e-10)
    assert 0.5 * w @ (inertia * w) == pytest.approx(e0, rel=1e-8)
    assert not np.allclose(w, omega0, atol=0.1)  # the intermediate-axis motion really tumbles


def test_rk4_error_shrinks_16x_when_the_step_halves():
    p = dynamics.airframe_params(Airframe())
    cmd = np.array([500.0, 380.0, 450.0, 430.0])

    def run(dt):
        x = _state(vel=(2.0, -1.0, 0.5), omega=(0.3, -0.2, 0.1), rotor=(420.0, 400.0, 410.0, 430.0))
        return _integrate(x, cmd, p, dt, 0.4, wind=np.array([1.0, 2.0, 0.0]))

    ref = run(0.004 / 32)
    errors = [np.abs(run(dt) - ref).max() for dt in (0.008, 0.004, 0.002)]
    ratios = [errors[0] / errors[1], errors[1] / errors[2]]
    assert all(12.0 < r < 20.0 for r in ratios), ratios


def test_motor_speed_follows_command_with_first_order_lag_and_saturates():
    af = NO_DRAG
    p = dynamics.airframe_params(af)
    x = _integrate(_state(), np.full(4, 1000.0), p, 0.001, af.motor_time_constant_s)
    assert x[13] == pytest.approx(af.omega_max_rad_s * (1 - math.exp(-1.0)), rel=1e-6)
    x = _integrate(x, np.full(4, 1000.0), p, 0.001, 1.0)
    assert x[13:17] == pytest.approx(np.full(4, af.omega_max_rad_s), rel=1e-6)


def test_pure_roll_torque_from_left_motors_rolls_right_and_yaw_from_ccw_motors_yaws_right():
    af = Airframe()
    p = dynamics.airframe_params(af)
    h = af.hover_omega_rad_s
    xdot = np.zeros(dynamics.N_STATES)
    # M2 (rear-left) and M3 (front-left) faster: left side lifts, roll right (+x).
    x = _state(rotor=(h - 10, h + 10, h + 10, h - 10))
    dynamics.derivative(x, x[13:17].copy(), np.zeros(3), p, xdot)
    assert xdot[10] > 0 and abs(xdot[11]) < 1e-9 and abs(xdot[12]) < 1e-9
    # CCW props M1, M2 faster: reaction yaws nose-right (+z).
    x = _state(rotor=(h + 10, h + 10, h - 10, h - 10))
    dynamics.derivative(x, x[13:17].copy(), np.zeros(3), p, xdot)
    assert xdot[12] > 0 and abs(xdot[10]) < 1e-9 and abs(xdot[11]) < 1e-9


def test_vehicle_rests_on_the_ground_below_hover_thrust():
    af = Airframe()
    w = World()
    w.advance(3.0, [0.9 * af.hover_omega_rad_s] * 4)
    truth = w.truth
    assert truth.on_ground
    assert truth.pos_ned_m == pytest.approx([0.0, 0.0, 0.0])
    assert truth.vel_ned_mps == pytest.approx([0.0, 0.0, 0.0])
    assert truth.specific_force_body_mps2 == pytest.approx([0.0, 0.0, -af.gravity_mps2])


def test_vehicle_takes_off_above_hover_thrust():
    af = Airframe()
    w = World()
    w.advance(2.0, [1.1 * af.hover_omega_rad_s] * 4)
    truth = w.truth
    assert not truth.on_ground
    assert truth.pos_ned_m[2] < -0.5 and truth.vel_ned_mps[2] < 0.0


def test_landing_never_goes_below_ground_and_comes_to_rest_level():
    tilt = math.radians(5.0)
    w = World(
        initial=InitialState(
            pos_ned_m=(0.0, 0.0, -2.0),
            q_wxyz=(math.cos(tilt / 2), math.sin(tilt / 2), 0.0, 0.0),
            rotor_rad_s=(300.0,) * 4,
        )
    )
    lowest = 0.0
    for i in range(1, 1001):
        w.advance(i * 0.004, [300.0] * 4)
        lowest = max(lowest, float(w.truth.pos_ned_m[2]))
    truth = w.truth
    assert lowest <= 0.0
    assert truth.on_ground
    assert truth.vel_ned_mps == pytest.approx([0.0, 0.0, 0.0])
    assert abs(truth.q_wxyz[1]) < 1e-3  # levelled on its legs
