"""GPS receiver, 5-10 Hz (docs/sensors-and-vehicle.md section 4.4)::

    p_gps = p + b + n_p        b: Gauss-Markov per NED axis (sigma_b, T_c)
    v_gps = v + n_v

measured at the epoch (the PPS-aligned true time, ``t_pps_s``) and delivered
``latency_s`` +/- ``latency_jitter_s`` (uniform) later. The world converts the
measured NED position to geodetic with `vehicle_sim.geodesy`; scheduled faults
(loss, jumps) act on the measured value. Defaults: u-blox M8 class accuracy
and 120 ms latency at 5 Hz, the rate of the paper's u-blox 6 era and of PX4
SITL (an M8 runs 5-10 Hz; set rate_hz = 10 for a modern receiver).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from vehicle_sim.world.config import check

S_BIAS = slice(0, 3)
N_STATE = 3
#: Standard normals per epoch: 3 bias drives, 3 position noises, 3 velocity noises.
N_NOISE = 9

P_PHI, P_DRIVE_H, P_DRIVE_V, P_NP_H, P_NP_V, P_NV_H, P_NV_V = 0, 1, 2, 3, 4, 5, 6
N_PARAMS = 7


@dataclass(frozen=True, slots=True)
class GpsConfig:
    """GPS error model and reported quality.

    Attributes:
        rate_hz: navigation rate (5-10 Hz).
        latency_s: mean delay from epoch to arrival, s.
        latency_jitter_s: half-width of the uniform delay jitter, s.
        pos_bias_std_horizontal_m, pos_bias_std_vertical_m: Gauss-Markov position bias sigma, m.
        pos_bias_tau_s: its correlation time, s.
        pos_noise_std_horizontal_m, pos_noise_std_vertical_m: white position noise per fix, m.
        vel_noise_std_horizontal_mps, vel_noise_std_vertical_mps: white velocity noise per fix, m/s.
        eph_m, epv_m, sacc_mps: reported 1-sigma accuracies with a 3D fix.
        satellites: reported satellites used with a 3D fix.
        time_to_first_fix_s: time after boot before the first 3D fix, s.
        sky_satellites_spread: the sky (off at 0; the realistic profile): the satellites
            used wander by this many about ``satellites`` (a random walk, one step per
            ~10 s on average), and eph/epv/sAcc scale as sqrt(satellites / used).
        fix_drops_per_hour: mean rate of short drops to a 2D fix (fix type 2), per hour.
        fix_drop_s: how long a drop lasts, s.
        multipath_height_m, multipath_noise_m: below this height above the ground, extra
            white horizontal noise up to multipath_noise_m at the ground (not in eph: a
            receiver does not know its multipath).
    """

    rate_hz: float = 5.0
    latency_s: float = 0.12
    latency_jitter_s: float = 0.005
    pos_bias_std_horizontal_m: float = 1.0
    pos_bias_std_vertical_m: float = 2.0
    pos_bias_tau_s: float = 60.0
    pos_noise_std_horizontal_m: float = 0.2
    pos_noise_std_vertical_m: float = 0.4
    vel_noise_std_horizontal_mps: float = 0.1
    vel_noise_std_vertical_mps: float = 0.2
    eph_m: float = 1.0
    epv_m: float = 2.0
    sacc_mps: float = 0.15
    satellites: int = 14
    time_to_first_fix_s: float = 0.0
    sky_satellites_spread: int = 0
    fix_drops_per_hour: float = 0.0
    fix_drop_s: float = 3.0
    multipath_height_m: float = 0.0
    multipath_noise_m: float = 0.0

    def __post_init__(self) -> None:
        check(0 <= self.sky_satellites_spread < max(self.satellites, 1), "sky_satellites_spread",
              "must be in [0, satellites)")  # fmt: skip
        check(self.fix_drop_s > 0.0, "fix_drop_s", "must be > 0")
        check(0.0 < self.rate_hz <= 20.0, "rate_hz", f"must be in (0, 20], got {self.rate_hz}")
        check(self.latency_s >= 0.0, "latency_s", f"must be >= 0, got {self.latency_s}")
        check(
            0.0 <= self.latency_jitter_s <= self.latency_s,
            "latency_jitter_s",
            f"must be in [0, latency_s], got {self.latency_jitter_s}",
        )
        check(
            2.0 * self.latency_jitter_s < 1.0 / self.rate_hz,
            "latency_jitter_s",
            "must be under half the fix interval (fixes arrive in order)",
        )
        check(self.pos_bias_tau_s > 0.0, "pos_bias_tau_s", "must be > 0")
        for name in (
            "pos_bias_std_horizontal_m",
            "pos_bias_std_vertical_m",
            "pos_noise_std_horizontal_m",
            "pos_noise_std_vertical_m",
            "vel_noise_std_horizontal_mps",
            "vel_noise_std_vertical_mps",
            "eph_m",
            "epv_m",
            "sacc_mps",
            "time_to_first_fix_s",
            "fix_drops_per_hour",
            "multipath_height_m",
            "multipath_noise_m",
        ):
            check(getattr(self, name) >= 0.0, name, f"must be >= 0, got {getattr(self, name)}")
        check(self.satellites >= 0, "satellites", "must be >= 0")


def gps_params(cfg: GpsConfig) -> np.ndarray:
    """Pack the per-epoch constants for `gps_measure`."""
    phi = math.exp(-1.0 / (cfg.rate_hz * cfg.pos_bias_tau_s))
    p = np.zeros(N_PARAMS)
    p[P_PHI] = phi
    p[P_DRIVE_H] = cfg.pos_bias_std_horizontal_m * math.sqrt(1.0 - phi * phi)
    p[P_DRIVE_V] = cfg.pos_bias_std_vertical_m * math.sqrt(1.0 - phi * phi)
    p[P_NP_H] = cfg.pos_noise_std_horizontal_m
    p[P_NP_V] = cfg.pos_noise_std_vertical_m
    p[P_NV_H] = cfg.vel_noise_std_horizontal_mps
    p[P_NV_V] = cfg.vel_noise_std_vertical_mps
    return p


def gps_init_state(cfg: GpsConfig, rng: np.random.Generator) -> np.ndarray:
    """Draw the stationary initial position bias."""
    sig = np.array([cfg.pos_bias_std_horizontal_m, cfg.pos_bias_std_horizontal_m, cfg.pos_bias_std_vertical_m])
    return sig * rng.standard_normal(3)


@numba.njit(cache=True, error_model="numpy")
def gps_measure(
    pos_ned: np.ndarray,
    vel_ned: np.ndarray,
    s: np.ndarray,
    p: np.ndarray,
    xi: np.ndarray,
    pos_out: np.ndarray,
    vel_out: np.ndarray,
) -> None:
    """One epoch's measured NED position and velocity, then step the bias.

    Args:
        pos_ned, vel_ned: truth at the epoch, m and m/s (3,).
        s: bias state, advanced in place.
        p: `gps_params`.
        xi: N_NOISE standard normals.
        pos_out, vel_out: outputs (3,).
    """
    for i in range(3):
        hv = 0 if i < 2 else 1
        pos_out[i] = pos_ned[i] + s[i] + p[P_NP_H + hv] * xi[3 + i]
        vel_out[i] = vel_ned[i] + p[P_NV_H + hv] * xi[6 + i]
        s[i] = p[P_PHI] * s[i] + p[P_DRIVE_H + hv] * xi[i]
