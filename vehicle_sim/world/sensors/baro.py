"""Barometer at 50 Hz (docs/sensors-and-vehicle.md section 4.5)::

    alt = alt_true + b_0 + b_RW(t) + ground_effect + spike(t) + n

- b_0: datum offset drawn once (weather and absolute accuracy);
- b_RW: random-walk drift, b' = b + K sqrt(dt) xi;
- ground effect: below ``ground_effect_height_m`` the rotor wash raises the
  static pressure, -A (1 - h / h_ge) scaled by the thrust fraction T / (m g)
  (capped at 1), so a vehicle with its motors off reads true;
- spike(t): scheduled baro faults;
- n: white noise, sigma per sample.

Off by default (the ``realistic`` world profile turns them on), the airframe's
errors around the sensor, `baro_airframe_error_m`, added to the spike:

- prop wash: the rotors' downwash past the board lowers the static pressure in
  the fuselage, a reading high by ``prop_wash_m`` at hover thrust, scaled by the
  thrust fraction, so it steps in at take-off and moves with every climb;
- static-pressure (position) error with airspeed: dp = C_i q on each body axis,
  q = rho v_i^2 / 2 from the air-relative velocity, as ArduPilot's
  ``BARO1_WCF_*`` / PX4's ``EKF2_PCOEF_*`` model it; dh = -dp / (rho g) =
  -C_i v_i^2 / (2 g) (rho cancels), C_x differing forward and backward.

Pressure follows the ISA troposphere from the measured altitude. Defaults:
MS5611 class at OSR 4096.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from vehicle_sim.world.config import check

S_OFFSET, S_DRIFT = 0, 1
N_STATE = 2
N_NOISE = 2

P_SIG, P_RW, P_GE_A, P_GE_H, P_PW, P_PCOEF_FWD, P_PCOEF_BCK, P_PCOEF_SIDE, P_PCOEF_VERT = range(9)
N_PARAMS = 9
G_MPS2 = 9.80665


@dataclass(frozen=True, slots=True)
class BaroConfig:
    """Barometer error model.

    Attributes:
        rate_hz: output rate.
        noise_std_m: white noise per sample, 1 sigma, m.
        drift_rw_m_per_sqrt_s: random-walk drift K, m/sqrt(s).
        offset_std_m: datum offset drawn once, 1 sigma, m.
        ground_effect_m: A, the low reading at the ground under full hover thrust, m;
            negative for a baro mounted where rotor wash lowers the pressure.
        ground_effect_height_m: height below which ground effect acts, m.
        temperature_c: sensor temperature, deg C.
        prop_wash_m: reading high at hover thrust from the rotors' downwash, m (0: none).
        pressure_coeff_fwd, pressure_coeff_back, pressure_coeff_side, pressure_coeff_vert:
            static-pressure error / dynamic pressure for air flowing along body +x, -x,
            +-y and +-z (positive: pressure reads high, altitude low; 0: none).
    """

    rate_hz: float = 50.0
    noise_std_m: float = 0.1
    drift_rw_m_per_sqrt_s: float = 0.015
    offset_std_m: float = 1.0
    ground_effect_m: float = 1.0
    ground_effect_height_m: float = 0.5
    temperature_c: float = 25.0
    prop_wash_m: float = 0.0
    pressure_coeff_fwd: float = 0.0
    pressure_coeff_back: float = 0.0
    pressure_coeff_side: float = 0.0
    pressure_coeff_vert: float = 0.0

    def __post_init__(self) -> None:
        check(self.rate_hz > 0.0, "rate_hz", f"must be > 0, got {self.rate_hz}")
        for name in ("noise_std_m", "drift_rw_m_per_sqrt_s", "offset_std_m"):
            check(getattr(self, name) >= 0.0, name, f"must be >= 0, got {getattr(self, name)}")
        check(self.ground_effect_height_m > 0.0, "ground_effect_height_m", "must be > 0")
        for name in ("prop_wash_m", "pressure_coeff_fwd", "pressure_coeff_back", "pressure_coeff_side",
                     "pressure_coeff_vert"):  # fmt: skip
            check(abs(getattr(self, name)) <= 5.0, name, f"must be within +-5, got {getattr(self, name)}")

    @property
    def airframe_errors(self) -> bool:
        """Whether prop wash or the static-pressure error is on (`baro_airframe_error_m`)."""
        return any((self.prop_wash_m, self.pressure_coeff_fwd, self.pressure_coeff_back, self.pressure_coeff_side,
                    self.pressure_coeff_vert))  # fmt: skip


def baro_params(cfg: BaroConfig) -> np.ndarray:
    """Pack the per-sample constants for `baro_measure`."""
    p = np.zeros(N_PARAMS)
    p[P_SIG] = cfg.noise_std_m
    p[P_RW] = cfg.drift_rw_m_per_sqrt_s * math.sqrt(1.0 / cfg.rate_hz)
    p[P_GE_A] = cfg.ground_effect_m
    p[P_GE_H] = cfg.ground_effect_height_m
    p[P_PW] = cfg.prop_wash_m
    p[P_PCOEF_FWD] = cfg.pressure_coeff_fwd
    p[P_PCOEF_BCK] = cfg.pressure_coeff_back
    p[P_PCOEF_SIDE] = cfg.pressure_coeff_side
    p[P_PCOEF_VERT] = cfg.pressure_coeff_vert
    return p


def baro_init_state(cfg: BaroConfig, rng: np.random.Generator) -> np.ndarray:
    """Draw the per-run datum offset."""
    s = np.zeros(N_STATE)
    s[S_OFFSET] = cfg.offset_std_m * rng.standard_normal()
    return s


@numba.njit(cache=True, error_model="numpy")
def pressure_pa(alt_m: float) -> float:
    """ISA troposphere static pressure at a pressure altitude, Pa."""
    return 101325.0 * (1.0 - 2.25577e-5 * alt_m) ** 5.25588


@numba.njit(cache=True, error_model="numpy")
def baro_measure(
    alt_true_m: float,
    height_agl_m: float,
    thrust_fraction: float,
    spike_m: float,
    s: np.ndarray,
    p: np.ndarray,
    xi: np.ndarray,
) -> float:
    """One barometric altitude sample, m (then steps the drift).

    Args:
        alt_true_m: true altitude AMSL, m.
        height_agl_m: rotor height above ground, m.
        thrust_fraction: total thrust / weight.
        spike_m: scheduled fault offset, m.
        s: per-run state, drift advanced in place.
        p: `baro_params`.
        xi: N_NOISE standard normals.
    """
    ge = 0.0
    if height_agl_m < p[P_GE_H]:
        ge = -p[P_GE_A] * (1.0 - max(height_agl_m, 0.0) / p[P_GE_H]) * min(max(thrust_fraction, 0.0), 1.0)
    alt = alt_true_m + s[S_OFFSET] + s[S_DRIFT] + ge + spike_m + p[P_SIG] * xi[0]
    s[S_DRIFT] += p[P_RW] * xi[1]
    return alt


@numba.njit(cache=True, error_model="numpy")
def baro_airframe_error_m(thrust_fraction: float, v_air_body_mps: np.ndarray, p: np.ndarray) -> float:
    """The airframe's altitude error at the sensor (prop wash + static-pressure error), m.

    Args:
        thrust_fraction: total thrust / weight.
        v_air_body_mps: velocity relative to the air, body FRD, m/s (3,).
        p: `baro_params`.
    """
    vx, vy, vz = v_air_body_mps[0], v_air_body_mps[1], v_air_body_mps[2]
    cx = p[P_PCOEF_FWD] if vx >= 0.0 else p[P_PCOEF_BCK]
    dp_over_q = cx * vx * vx + p[P_PCOEF_SIDE] * vy * vy + p[P_PCOEF_VERT] * vz * vz
    return p[P_PW] * min(max(thrust_fraction, 0.0), 1.5) - dp_over_q / (2.0 * G_MPS2)
