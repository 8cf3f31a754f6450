import numpy as np
import pytest

from vehicle_sim.control.mixer import allocation_matrix, mix
from vehicle_sim.control.vehicle import VehicleModel

VEH = VehicleModel()
V = VEH.as_array()


def _thrusts(omega: np.ndarray) -> np.ndarray:
    return VEH.thrust_coeff_n_per_rad2_s2 * omega**2


def test_allocation_inverse_round_trip_is_identity():
    m = allocation_matrix(VEH.arm_offset_m, VEH.torque_ratio_m)
    assert np.allclose(m @ np.linalg.inv(m), np.eye(4))


def test_unsaturated_mix_reproduces_thrust_and_torques():
    omega = np.zeros(4)
    cmd = np.array([17.6, 0.3, -0.2, 0.05])
    kept = mix(*cmd, V, omega)
    m = allocation_matrix(VEH.arm_offset_m, VEH.torque_ratio_m)
    assert kept == 1.0
    assert np.allclose(m @ _thrusts(omega), cmd, atol=1e-9)


def test_pure_roll_torque_raises_m2_m3_and_lowers_m1_m4():
    omega = np.zeros(4)
    mix(17.6, 0.5, 0.0, 0.0, V, omega)
    t = _thrusts(omega)
    assert t[1] > 4.4 and t[2] > 4.4
    assert t[0] < 4.4 and t[3] < 4.4


def test_saturation_keeps_roll_pitch_and_drops_yaw_first():
    omega = np.zeros(4)
    kept = mix(34.0, 1.0, 0.0, 0.3, V, omega)
    t = _thrusts(omega)
    a = VEH.arm_offset_m
    tau_x = a * (-t[0] + t[1] + t[2] - t[3])
    assert tau_x == pytest.approx(1.0, rel=1e-6)
    assert 0.0 <= kept < 1.0
    assert t.max() <= VEH.motor_thrust_max_n + 1e-9


def test_roll_pitch_beyond_range_is_scaled_not_clipped_unevenly():
    omega = np.zeros(4)
    mix(17.6, 10.0, 5.0, 0.0, V, omega)
    t = _thrusts(omega)
    a = VEH.arm_offset_m
    tau_x = a * (-t[0] + t[1] + t[2] - t[3])
    tau_y = a * (t[0] - t[1] + t[2] - t[3])
    assert tau_x / tau_y == pytest.approx(2.0, rel=1e-6)
    assert t.min() >= 0.05 * VEH.motor_thrust_max_n - 1e-9


def test_hover_trim_is_about_420_rad_s():
    omega = np.zeros(4)
    mix(VEH.hover_thrust_n, 0.0, 0.0, 0.0, V, omega)
    assert np.allclose(omega, VEH.hover_omega_rad_s)
    assert 400 < omega[0] < 440
