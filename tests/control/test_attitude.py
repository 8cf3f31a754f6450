import math

import numpy as np
import pytest

from vehicle_sim.control.attitude import (
    MOTORS_FLY,
    MOTORS_IDLE,
    MOTORS_OFF,
    N_ATT_LOG,
    N_ATT_STATE,
    attitude_error,
    attitude_step,
    propagate_attitude,
    quat_dcm_z,
)
from vehicle_sim.control.gains import ControlGains
from vehicle_sim.control.vehicle import VehicleModel
from vehicle_sim.quat import quat_from_euler, quat_to_euler

LEVEL = np.array([1.0, 0.0, 0.0, 0.0])


def test_small_roll_error_is_the_roll_angle():
    e = attitude_error(LEVEL, quat_from_euler(0.1, 0.0, 0.0), 0.4)
    assert e[0] == pytest.approx(0.1, rel=1e-3)
    assert abs(e[1]) < 1e-9 and abs(e[2]) < 1e-9


def test_yaw_error_keeps_its_gain_meaning_despite_the_weight():
    e = attitude_error(LEVEL, quat_from_euler(0.0, 0.0, 0.1), 0.4)
    assert e[2] == pytest.approx(0.1, rel=1e-2)


def test_with_zero_yaw_weight_only_the_thrust_axis_error_remains():
    q_des = quat_from_euler(0.3, 0.0, 1.0)
    e = np.array(attitude_error(LEVEL, q_des, 0.0))
    tilt = math.acos(quat_dcm_z(*q_des)[2])
    assert e[2] == pytest.approx(0.0, abs=1e-12)
    assert np.linalg.norm(e) == pytest.approx(2.0 * math.sin(tilt / 2.0))


def _step(mode, q_des, q, gyro, state=None):
    veh = VehicleModel()
    omega = np.zeros(4)
    log = np.zeros(N_ATT_LOG)
    state = np.zeros(N_ATT_STATE) if state is None else state
    pos_out = np.zeros(13)
    pos_out[2] = -veh.hover_thrust_n
    pos_out[3:7] = q_des
    attitude_step(
        mode, pos_out, q, gyro, np.zeros(3), True, state, ControlGains().as_array(), veh.as_array(),
        0.004, omega, log,
    )
    return omega, log, state


def test_disarmed_motors_are_stopped_and_idle_spins_slowly():
    omega, _, _ = _step(MOTORS_OFF, LEVEL, LEVEL, np.zeros(3))
    assert np.all(omega == 0.0)
    omega, _, _ = _step(MOTORS_IDLE, LEVEL, LEVEL, np.zeros(3))
    assert np.all(omega > 0.0) and np.all(omega < 200.0)


def test_roll_error_commands_a_roll_torque_of_the_right_sign():
    _, log, _ = _step(MOTORS_FLY, quat_from_euler(0.1, 0.0, 0.0), LEVEL, np.zeros(3))
    assert log[0] > 0.0  # roll rate setpoint
    assert log[3] > 0.0  # roll torque


def test_rate_setpoint_is_limited():
    _, log, _ = _step(MOTORS_FLY, quat_from_euler(math.radians(170), 0.0, 0.0), LEVEL, np.zeros(3))
    assert abs(log[0]) <= math.radians(220.0) + 1e-9


def test_angle_integrator_is_clamped():
    state = np.zeros(N_ATT_STATE)
    q_des = quat_from_euler(0.2, 0.0, 0.0)
    for _ in range(5000):
        _, log, state = _step(MOTORS_FLY, q_des, LEVEL, np.zeros(3), state)
    g = ControlGains()
    assert g.att_i * state[0] == pytest.approx(g.att_i_limit_rad_s)


def test_non_finite_attitude_never_reaches_the_motors():
    q_nan = np.array([np.nan, 0.0, 0.0, 0.0])
    omega, _, state = _step(MOTORS_FLY, LEVEL, q_nan, np.zeros(3))
    veh = VehicleModel()
    assert np.allclose(omega, veh.hover_omega_rad_s)
    assert np.all(state == 0.0)


def test_propagation_integrates_a_constant_bias_corrected_rate():
    q = LEVEL.copy()
    gyro = np.array([0.0, 0.0, 0.5 + 0.01])
    bias = np.array([0.0, 0.0, 0.01])
    for _ in range(250):
        propagate_attitude(q, gyro, bias, 0.004)
    assert quat_to_euler(q) == pytest.approx((0.0, 0.0, 0.5), abs=1e-9)
    assert np.linalg.norm(q) == pytest.approx(1.0)
