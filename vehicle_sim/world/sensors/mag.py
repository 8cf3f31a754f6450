"""Magnetometer at 50 Hz (docs/sensors-and-vehicle.md section 4.3)::

    m = W (R(q)^T m^n) + b_hi + k_I I_motor d_I + d(t) + n

- m^n: the geomagnetic field at home (IGRF via `vehicle_sim.geodesy`), gauss;
- W: symmetric soft-iron matrix, b_hi: hard-iron offset, both drawn once
  (defaults are the residuals after the paper's multi-position calibration);
- k_I I_motor d_I: motor-current interference along a fixed body direction;
- d(t): scheduled disturbance events (a field step along a body axis);
- n: white noise, sigma per sample (the Allan deviation at 1 s is sigma / sqrt(f_s));
- r(t) (off by default; the realistic profile): a Gauss-Markov residual per body
  axis for the interference no calibration removes (ESC and wiring currents that
  do not follow the total current, nearby structures), `mag_residual_step`;
- local anomalies (a scenario's ``[[faults.mag_anomaly]]``): a field fixed in
  NED at a place, falling off like a dipole's, `mag_anomaly_body`.

Defaults: HMC5883L class (2013 era).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from vehicle_sim.world.config import check
from vehicle_sim.world.dynamics import ned_to_body

S_SOFT_IRON = slice(0, 9)  # W, row-major
S_HARD_IRON = slice(9, 12)
S_RESIDUAL = slice(12, 15)
N_STATE = 15
N_NOISE = 3
#: Extra standard normals per sample when the residual is on.
N_RESIDUAL_NOISE = 3

P_SIG, P_KI, P_DIR, P_RES_PHI, P_RES_DRIVE = 0, 1, slice(2, 5), 5, 6
N_PARAMS = 7


@dataclass(frozen=True, slots=True)
class MagConfig:
    """Magnetometer error model.

    Attributes:
        rate_hz: output rate.
        noise_std_gauss: white noise per sample, 1 sigma, gauss.
        hard_iron_std_gauss: hard-iron offset per axis, 1 sigma, drawn once.
        soft_iron_diag_std: soft-iron diagonal error (W_ii - 1), 1 sigma.
        soft_iron_offdiag_std: soft-iron off-diagonal terms, 1 sigma (W symmetric).
        current_coeff_gauss_per_a: motor-current interference k_I, gauss per ampere.
        current_direction_body: body direction of that interference (normalised), FRD.
        residual_std_gauss: Gauss-Markov interference residual per axis, 1 sigma (0: none).
        residual_tau_s: its correlation time, s.
    """

    rate_hz: float = 50.0
    noise_std_gauss: float = 0.002
    hard_iron_std_gauss: float = 0.007
    soft_iron_diag_std: float = 0.005
    soft_iron_offdiag_std: float = 0.003
    current_coeff_gauss_per_a: float = 0.001
    current_direction_body: tuple[float, float, float] = (0.0, 0.0, 1.0)
    residual_std_gauss: float = 0.0
    residual_tau_s: float = 2.0

    def __post_init__(self) -> None:
        check(self.rate_hz > 0.0, "rate_hz", f"must be > 0, got {self.rate_hz}")
        check(self.residual_tau_s > 0.0, "residual_tau_s", f"must be > 0, got {self.residual_tau_s}")
        for name in ("noise_std_gauss", "hard_iron_std_gauss", "soft_iron_diag_std", "soft_iron_offdiag_std",
                     "residual_std_gauss"):  # fmt: skip
            check(getattr(self, name) >= 0.0, name, f"must be >= 0, got {getattr(self, name)}")
        check(
            math.hypot(*self.current_direction_body) > 0.0,
            "current_direction_body",
            "must be a non-zero vector",
        )


def mag_params(cfg: MagConfig) -> np.ndarray:
    """Pack the per-sample constants for `mag_measure`."""
    p = np.zeros(N_PARAMS)
    p[P_SIG] = cfg.noise_std_gauss
    p[P_KI] = cfg.current_coeff_gauss_per_a
    d = np.asarray(cfg.current_direction_body, float)
    p[P_DIR] = d / np.linalg.norm(d)
    phi = math.exp(-1.0 / (cfg.rate_hz * cfg.residual_tau_s))
    p[P_RES_PHI] = phi
    p[P_RES_DRIVE] = cfg.residual_std_gauss * math.sqrt(1.0 - phi * phi)
    return p


def mag_init_state(cfg: MagConfig, rng: np.random.Generator) -> np.ndarray:
    """Draw the per-run soft- and hard-iron errors (and the residual's stationary start)."""
    off = cfg.soft_iron_offdiag_std * rng.standard_normal(3)
    w = np.diag(1.0 + cfg.soft_iron_diag_std * rng.standard_normal(3))
    w[0, 1] = w[1, 0] = off[0]
    w[0, 2] = w[2, 0] = off[1]
    w[1, 2] = w[2, 1] = off[2]
    s = np.zeros(N_STATE)
    s[S_SOFT_IRON] = w.ravel()
    s[S_HARD_IRON] = cfg.hard_iron_std_gauss * rng.standard_normal(3)
    if cfg.residual_std_gauss > 0.0:  # drawn only when on, so the paper world's draws stay as they were
        s[S_RESIDUAL] = cfg.residual_std_gauss * rng.standard_normal(3)
    return s


@numba.njit(cache=True, error_model="numpy")
def mag_residual_step(s: np.ndarray, p: np.ndarray, xi: np.ndarray, disturbance_body: np.ndarray) -> None:
    """Step the Gauss-Markov residual with N_RESIDUAL_NOISE normals, then add it to disturbance_body (3,)."""
    for i in range(3):
        s[12 + i] = p[P_RES_PHI] * s[12 + i] + p[P_RES_DRIVE] * xi[i]
        disturbance_body[i] += s[12 + i]


@numba.njit(cache=True, error_model="numpy")
def mag_measure(
    field_body: np.ndarray,
    motor_current_a: float,
    disturbance_body: np.ndarray,
    s: np.ndarray,
    p: np.ndarray,
    xi: np.ndarray,
    out: np.ndarray,
) -> None:
    """One magnetometer sample.

    Args:
        field_body: true earth field in the body frame, R^T m^n, gauss (3,).
        motor_current_a: total motor current, A.
        disturbance_body: scheduled external disturbance, body frame, gauss (3,).
        s: per-run state (`mag_init_state`).
        p: `mag_params`.
        xi: N_NOISE standard normals.
        out: measured field, FRD, gauss (3,).
    """
    for i in range(3):
        m = s[3 * i] * field_body[0] + s[3 * i + 1] * field_body[1] + s[3 * i + 2] * field_body[2]
        out[i] = m + s[9 + i] + p[P_KI] * motor_current_a * p[2 + i] + disturbance_body[i] + p[P_SIG] * xi[i]


@numba.njit(cache=True, error_model="numpy")
def mag_anomaly_body(pos_ned_m: np.ndarray, q: np.ndarray, places: np.ndarray, disturbance_body: np.ndarray) -> None:
    """Add the local anomalies' field at pos_ned_m, rotated into the body by q (body -> NED), to disturbance_body.

    Args:
        pos_ned_m: the vehicle's position about home, m (3,).
        q: attitude quaternion body -> NED, scalar first (4,).
        places: one row per anomaly: north, east, down, radius (m), field N, E, D at the centre (G).
        disturbance_body: gauss (3,), added to.
    """
    bn = be = bd = 0.0
    for k in range(places.shape[0]):
        dn = pos_ned_m[0] - places[k, 0]
        de = pos_ned_m[1] - places[k, 1]
        dd = pos_ned_m[2] - places[k, 2]
        u = (dn * dn + de * de + dd * dd) / (places[k, 3] * places[k, 3])
        w = (1.0 + u) ** -1.5
        bn += w * places[k, 4]
        be += w * places[k, 5]
        bd += w * places[k, 6]
    b0, b1, b2 = ned_to_body(q, bn, be, bd)
    disturbance_body[0] += b0
    disturbance_body[1] += b1
    disturbance_body[2] += b2
