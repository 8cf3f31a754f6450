"""Power module: pack voltage and current ADC with a coulomb-counting fuel gauge, 10 Hz::

    voltage = V_true + n_V,   current = I_true + n_I,
    remaining_k = remaining_{k-1} - current_k T / C

- V_true, I_true: the battery model's terminal voltage and total current
  (`vehicle_sim.world.battery`);
- n_V, n_I: white ADC noise, sigma per sample;
- the gauge starts at the pack's true initial charge (a smart battery knows
  its charge when plugged in) and integrates the measured current over each
  sample period T against the capacity C, clamped to [0, 1], so its error is
  the random walk of the current noise.

Defaults: a hall-effect power module (ACSP7 / Holybro PM07 class) on a 12-bit ADC.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np

from vehicle_sim.world import battery
from vehicle_sim.world.config import check

S_REMAINING = 0
N_STATE = 1
N_NOISE = 2

P_SIG_V, P_SIG_I, P_CHARGE_PER_A = 0, 1, 2
N_PARAMS = 3


@dataclass(frozen=True, slots=True)
class PowerModuleConfig:
    """Power-module model.

    Attributes:
        rate_hz: output rate.
        voltage_noise_std_v: voltage ADC noise, V (1 sigma per sample).
        current_noise_std_a: current ADC noise, A (1 sigma per sample).
    """

    rate_hz: float = 10.0
    voltage_noise_std_v: float = 0.01
    current_noise_std_a: float = 0.05

    def __post_init__(self) -> None:
        check(self.rate_hz > 0.0, "rate_hz", f"must be > 0, got {self.rate_hz}")
        check(self.voltage_noise_std_v >= 0.0, "voltage_noise_std_v", "must be >= 0")
        check(self.current_noise_std_a >= 0.0, "current_noise_std_a", "must be >= 0")


def power_params(cfg: PowerModuleConfig, pack: battery.BatteryConfig) -> np.ndarray:
    """Pack the constants for `power_measure` (the gauge's charge fraction per amp per sample)."""
    p = np.zeros(N_PARAMS)
    p[P_SIG_V] = cfg.voltage_noise_std_v
    p[P_SIG_I] = cfg.current_noise_std_a
    p[P_CHARGE_PER_A] = 1.0 / (cfg.rate_hz * pack.capacity_mah * 3.6)
    return p


def power_init_state(pack: battery.BatteryConfig) -> np.ndarray:
    """The gauge at the pack's initial charge."""
    s = np.zeros(N_STATE)
    s[S_REMAINING] = pack.initial_remaining
    return s


@numba.njit(cache=True, error_model="numpy")
def power_measure(bat_s: np.ndarray, s: np.ndarray, p: np.ndarray, xi: np.ndarray, out: np.ndarray) -> None:
    """One reading of the battery state ``bat_s``; writes (voltage V, current A, remaining) to out."""
    current = bat_s[battery.S_CURRENT] + p[P_SIG_I] * xi[1]
    s[S_REMAINING] = min(max(s[S_REMAINING] - current * p[P_CHARGE_PER_A], 0.0), 1.0)
    out[0] = bat_s[battery.S_VOLTAGE] + p[P_SIG_V] * xi[0]
    out[1] = current
    out[2] = s[S_REMAINING]
