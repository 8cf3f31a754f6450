"""Battery: a LiPo pack with an open-circuit-voltage curve and internal resistance.

Electrical power is the rotors' mechanical power k_Q Omega^3 = kappa k_T Omega^3
each, over the motor+ESC efficiency; the terminal voltage solves
V = E(soc) - I R with I = P / V, and the charge drawn includes the avionics.

A depleted pack sags and limits thrust. Past the usable capacity (soc 0, the
empty cell's 3.3 V) the last :data:`RESERVE_SOC` of charge comes out with the
open-circuit voltage collapsing linearly to zero, and a motor's top speed
follows the terminal voltage: ``omega_max * min(1, V / (cells * 3.3 V))``
(`omega_limit_fraction`). With 15 % or more left that fraction is 1 even at
full throttle, so a healthy pack flies exactly as before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from vehicle_sim.world.config import check

#: LiPo cell open-circuit voltage against state of charge.
OCV_SOC = np.array([0.0, 0.05, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0])
OCV_CELL_V = np.array([3.30, 3.50, 3.60, 3.68, 3.73, 3.77, 3.80, 3.84, 3.90, 3.97, 4.08, 4.20])

#: Charge left beyond the usable capacity (soc 0 -> -RESERVE_SOC), as a fraction of it.
RESERVE_SOC = 0.1
#: Cell voltage down to which the motors still reach omega_max (the empty cell's).
FULL_SPEED_CELL_V = 3.30

S_SOC, S_VOLTAGE, S_CURRENT, S_MOTOR_CURRENT = 0, 1, 2, 3
N_STATE = 4
P_CELLS, P_CAPACITY_C, P_R, P_EFF, P_AVIONICS, P_KAPPA_KT = 0, 1, 2, 3, 4, 5
N_PARAMS = 6


@dataclass(frozen=True, slots=True)
class BatteryConfig:
    """Battery pack.

    Attributes:
        cells: LiPo cells in series.
        capacity_mah: usable capacity, mAh.
        internal_resistance_ohm: pack resistance, ohm.
        motor_efficiency: motor + ESC efficiency, mechanical / electrical.
        avionics_current_a: constant draw of the electronics, A.
        initial_remaining: state of charge at start, 0-1.
    """

    cells: int = 4
    capacity_mah: float = 5000.0
    internal_resistance_ohm: float = 0.025
    motor_efficiency: float = 0.7
    avionics_current_a: float = 0.5
    initial_remaining: float = 1.0

    def __post_init__(self) -> None:
        check(self.cells >= 1, "cells", f"must be >= 1, got {self.cells}")
        check(self.capacity_mah > 0.0, "capacity_mah", "must be > 0")
        check(self.internal_resistance_ohm >= 0.0, "internal_resistance_ohm", "must be >= 0")
        check(0.0 < self.motor_efficiency <= 1.0, "motor_efficiency", "must be in (0, 1]")
        check(self.avionics_current_a >= 0.0, "avionics_current_a", "must be >= 0")
        check(0.0 <= self.initial_remaining <= 1.0, "initial_remaining", "must be in [0, 1]")


def battery_params(cfg: BatteryConfig, kappa_m: float, k_thrust: float) -> np.ndarray:
    """Pack the constants for `battery_step`."""
    p = np.zeros(N_PARAMS)
    p[P_CELLS] = cfg.cells
    p[P_CAPACITY_C] = cfg.capacity_mah * 3.6
    p[P_R] = cfg.internal_resistance_ohm
    p[P_EFF] = cfg.motor_efficiency
    p[P_AVIONICS] = cfg.avionics_current_a
    p[P_KAPPA_KT] = kappa_m * k_thrust
    return p


def battery_init_state(cfg: BatteryConfig) -> np.ndarray:
    """The pack at rest at its initial charge."""
    s = np.zeros(N_STATE)
    s[S_SOC] = cfg.initial_remaining
    s[S_VOLTAGE] = cfg.cells * float(np.interp(cfg.initial_remaining, OCV_SOC, OCV_CELL_V))
    return s


@numba.njit(cache=True, error_model="numpy")
def open_circuit_v(soc: float, cells: float) -> float:
    """Pack open-circuit voltage at a state of charge, V (collapsing below soc 0)."""
    if soc < 0.0:
        return cells * OCV_CELL_V[0] * max(1.0 + soc / RESERVE_SOC, 0.0)
    return cells * np.interp(min(soc, 1.0), OCV_SOC, OCV_CELL_V)


@numba.njit(cache=True, error_model="numpy")
def omega_limit_fraction(s: np.ndarray, p: np.ndarray) -> float:
    """The fraction of omega_max the motors reach on the pack's terminal voltage now (<= 1)."""
    return min(1.0, max(s[S_VOLTAGE], 0.0) / (p[P_CELLS] * FULL_SPEED_CELL_V))


@numba.njit(cache=True, error_model="numpy")
def battery_step(rotor_rad_s: np.ndarray, dt_s: float, s: np.ndarray, p: np.ndarray) -> None:
    """Draw one step's charge for the rotors' power; updates soc, voltage and currents."""
    mech_w = 0.0
    for i in range(4):
        w = abs(rotor_rad_s[i])
        mech_w += p[P_KAPPA_KT] * w * w * w
    power_w = mech_w / p[P_EFF]
    e = open_circuit_v(s[S_SOC], p[P_CELLS])
    disc = e * e - 4.0 * power_w * p[P_R]
    # Past the maximum-power point the pack collapses: hold it there rather than go complex.
    v = 0.5 * (e + math.sqrt(max(disc, 0.0)))
    motor_a = power_w / v if v > 0.0 else 0.0
    current = motor_a + p[P_AVIONICS]
    s[S_VOLTAGE] = e - current * p[P_R]
    s[S_CURRENT] = current
    s[S_MOTOR_CURRENT] = motor_a
    s[S_SOC] = max(s[S_SOC] - current * dt_s / p[P_CAPACITY_C], -RESERVE_SOC)
