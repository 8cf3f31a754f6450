"""Wind: a constant mean, turbulent gusts and discrete "1 - cos" gust events.

Turbulence is a linear filter driven by white noise, stepped with its exact
discretisation at the physics rate (docs/sensors-and-vehicle.md section 3):

- ``gauss_markov``: first-order Gauss-Markov per NED axis, sigma and tau given;
- ``dryden``: MIL-F-8785C low-altitude Dryden shaping filters (u first order,
  v and w second order) in wind axes (u along the mean wind, v to its right,
  w down), scale lengths and intensities from W20 and the altitude; the airspeed
  in the filters is max(|mean wind|, 1 m/s) because a hovering vehicle has none;
- ``none``.

Each filter is scaled so its stationary variance is exactly sigma^2 (Van Loan
discretisation of the continuous shaping filter), and the stationary state is
drawn at start, so there is no warm-up transient.

Directions follow the meteorological habit: ``from_deg`` is the direction the
wind blows *from*, clockwise from north (45 = from the north-east).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import scipy.linalg

from vehicle_sim.world.config import check

TURBULENCE_MODELS = ("none", "gauss_markov", "dryden")
_FT = 0.3048


@dataclass(frozen=True, slots=True)
class GustEvent:
    """A discrete 1 - cos gust: v(t) = A/2 (1 - cos(2 pi (t - t0) / d)) for t0 <= t <= t0 + d.

    Attributes:
        t_start_s: start time, s.
        duration_s: length d, s.
        amplitude_mps: peak speed A, m/s.
        from_deg: direction the gust blows from, degrees clockwise from north.
    """

    t_start_s: float = 30.0
    duration_s: float = 2.0
    amplitude_mps: float = 1.5
    from_deg: float = 45.0

    def __post_init__(self) -> None:
        check(self.t_start_s >= 0.0, "t_start_s", "must be >= 0")
        check(self.duration_s > 0.0, "duration_s", "must be > 0")
        check(self.amplitude_mps >= 0.0, "amplitude_mps", "must be >= 0")


@dataclass(frozen=True, slots=True)
class WindConfig:
    """Wind settings of a scenario.

    Attributes:
        mean_speed_mps: constant mean wind speed, m/s.
        mean_from_deg: direction the mean wind blows from, degrees clockwise from north.
        turbulence: one of ``none``, ``gauss_markov``, ``dryden``.
        gm_sigma_horizontal_mps, gm_sigma_vertical_mps: Gauss-Markov gust sigmas, m/s.
        gm_tau_s: Gauss-Markov correlation time, s.
        dryden_w20_mps: Dryden wind speed at 20 ft, m/s (about 3 for a light breeze).
        dryden_altitude_m: altitude at which the Dryden parameters are evaluated, m.
        gusts: discrete 1 - cos gust events.
    """

    mean_speed_mps: float = 0.0
    mean_from_deg: float = 45.0
    turbulence: str = "none"
    gm_sigma_horizontal_mps: float = 0.4
    gm_sigma_vertical_mps: float = 0.2
    gm_tau_s: float = 3.0
    dryden_w20_mps: float = 3.0
    dryden_altitude_m: float = 5.0
    gusts: tuple[GustEvent, ...] = ()

    def __post_init__(self) -> None:
        check(self.mean_speed_mps >= 0.0, "mean_speed_mps", "must be >= 0")
        check(
            self.turbulence in TURBULENCE_MODELS,
            "turbulence",
            f"must be one of {', '.join(TURBULENCE_MODELS)}, got {self.turbulence!r}",
        )
        check(self.gm_sigma_horizontal_mps >= 0.0, "gm_sigma_horizontal_mps", "must be >= 0")
        check(self.gm_sigma_vertical_mps >= 0.0, "gm_sigma_vertical_mps", "must be >= 0")
        check(self.gm_tau_s > 0.0, "gm_tau_s", "must be > 0")
        check(self.dryden_w20_mps >= 0.0, "dryden_w20_mps", "must be >= 0")
        check(self.dryden_altitude_m > 0.0, "dryden_altitude_m", "must be > 0")

    @property
    def mean_ned_mps(self) -> np.ndarray:
        """Mean wind velocity NED (the direction it blows towards), m/s, shape (3,)."""
        return _from_direction(self.mean_from_deg) * self.mean_speed_mps


def _from_direction(from_deg: float) -> np.ndarray:
    """Unit NED vector a wind from ``from_deg`` blows towards."""
    a = math.radians(from_deg)
    return np.array([-math.cos(a), -math.sin(a), 0.0])


def dryden_parameters(w20_mps: float, altitude_m: float) -> tuple[float, float, float, float]:
    """MIL-F-8785C low-altitude intensities and scale lengths.

    Returns:
        (sigma_uv_mps, sigma_w_mps, length_uv_m, length_w_m).
    """
    h_ft = max(altitude_m / _FT, 10.0)
    k = 0.177 + 0.000823 * h_ft
    sigma_w = 0.1 * w20_mps
    return sigma_w / k**0.4, sigma_w, h_ft / k**1.2 * _FT, h_ft * _FT


@dataclass(frozen=True, slots=True)
class TurbulenceFilter:
    """A discrete white-noise-driven linear filter: s' = A s + L xi, gust_ned = C s.

    Attributes:
        a: (n, n) transition; l: (n, n) noise input (xi ~ N(0, I_n)); c: (3, n) output map to NED;
        p0: (n, n) stationary covariance (to draw the initial state).
    """

    a: np.ndarray
    l: np.ndarray
    c: np.ndarray
    p0: np.ndarray


def _discretise(a_c: np.ndarray, b_c: np.ndarray, c_out: np.ndarray, sigma: float, dt_s: float):
    """Exact discretisation of a SISO shaping filter scaled to output variance sigma^2."""
    p_unit = scipy.linalg.solve_continuous_lyapunov(a_c, -b_c @ b_c.T)
    q_c = sigma**2 / float((c_out @ p_unit @ c_out.T)[0, 0]) if sigma > 0 else 0.0
    n = a_c.shape[0]
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n] = -a_c
    big[:n, n:] = q_c * b_c @ b_c.T
    big[n:, n:] = a_c.T
    e = scipy.linalg.expm(big * dt_s)
    a_d = e[n:, n:].T
    q_d = a_d @ e[:n, n:]
    q_d = 0.5 * (q_d + q_d.T)
    eigval, eigvec = np.linalg.eigh(q_d)
    l_d = eigvec @ np.diag(np.sqrt(np.clip(eigval, 0.0, None)))
    return a_d, l_d, q_c * p_unit


def _first_order(tau_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return np.array([[-1.0 / tau_s]]), np.array([[1.0]]), np.array([[1.0 / tau_s]])


def turbulence_filter(wind: WindConfig, dt_s: float) -> TurbulenceFilter:
    """Build the discrete turbulence filter of ``wind`` for a step of dt_s."""
    if wind.turbulence == "none":
        return TurbulenceFilter(np.zeros((0, 0)), np.zeros((0, 0)), np.zeros((3, 0)), np.zeros((0, 0)))
    if wind.turbulence == "gauss_markov":
        sigmas = (wind.gm_sigma_horizontal_mps, wind.gm_sigma_horizontal_mps, wind.gm_sigma_vertical_mps)
        blocks = [(*_first_order(wind.gm_tau_s), s) for s in sigmas]
        rotation = np.eye(3)
    else:
        sigma_uv, sigma_w, length_uv, length_w = dryden_parameters(wind.dryden_w20_mps, wind.dryden_altitude_m)
        airspeed = max(wind.mean_speed_mps, 1.0)
        blocks = [(*_first_order(length_uv / airspeed), sigma_uv)]
        for length, sigma in ((length_uv, sigma_uv), (length_w, sigma_w)):
            t = length / airspeed
            a_c = np.array([[0.0, 1.0], [-1.0 / t**2, -2.0 / t]])
            blocks.append((a_c, np.array([[0.0], [1.0]]), np.array([[1.0 / t**2, math.sqrt(3.0) / t]]), sigma))
        along = _from_direction(wind.mean_from_deg)
        rotation = np.column_stack([along, [-along[1], along[0], 0.0], [0.0, 0.0, 1.0]])
    n = sum(b[0].shape[0] for b in blocks)
    a = np.zeros((n, n))
    l = np.zeros((n, n))
    c = np.zeros((3, n))
    p0 = np.zeros((n, n))
    i = 0
    for axis, (a_c, b_c, c_out, sigma) in enumerate(blocks):
        k = a_c.shape[0]
        a_d, l_d, p_c = _discretise(a_c, b_c, c_out, sigma, dt_s)
        a[i : i + k, i : i + k] = a_d
        l[i : i + k, i : i + k] = l_d
        c[axis, i : i + k] = c_out[0]
        p0[i : i + k, i : i + k] = p_c
        i += k
    return TurbulenceFilter(a, l, rotation @ c, p0)


@numba.njit(cache=True, error_model="numpy")
def wind_step(
    t_s: float,
    state: np.ndarray,
    a: np.ndarray,
    l: np.ndarray,
    c: np.ndarray,
    xi: np.ndarray,
    mean_ned: np.ndarray,
    gusts: np.ndarray,
    out_ned: np.ndarray,
) -> None:
    """Wind at t_s into out_ned, then advance the turbulence state by one step.

    Args:
        t_s: time, s.
        state: turbulence filter state (n,), advanced in place.
        a, l, c: the `TurbulenceFilter` matrices.
        xi: standard normals for this step, one per filter state (n,).
        mean_ned: mean wind NED, m/s (3,).
        gusts: discrete gust events (k, 6): t0, duration, amplitude, dir_n, dir_e, dir_d.
        out_ned: output wind NED, m/s (3,).
    """
    n = state.shape[0]
    for j in range(3):
        acc = mean_ned[j]
        for i in range(n):
            acc += c[j, i] * state[i]
        out_ned[j] = acc
    for g in range(gusts.shape[0]):
        tau = t_s - gusts[g, 0]
        if 0.0 <= tau <= gusts[g, 1]:
            v = 0.5 * gusts[g, 2] * (1.0 - math.cos(2.0 * math.pi * tau / gusts[g, 1]))
            for j in range(3):
                out_ned[j] += v * gusts[g, 3 + j]
    if n > 0:
        new = np.empty(n)
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += a[i, k] * state[k]
            for k in range(l.shape[1]):
                acc += l[i, k] * xi[k]
            new[i] = acc
        for i in range(n):
            state[i] = new[i]


def gust_table(wind: WindConfig) -> np.ndarray:
    """The gust events as the (k, 6) array `wind_step` reads."""
    table = np.zeros((len(wind.gusts), 6))
    for i, g in enumerate(wind.gusts):
        table[i, :3] = g.t_start_s, g.duration_s, g.amplitude_mps
        table[i, 3:] = _from_direction(g.from_deg)
    return table
