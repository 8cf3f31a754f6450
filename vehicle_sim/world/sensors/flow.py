"""Optical flow, 20-50 Hz, integrated like PX4FLOW / MAVLink OPTICAL_FLOW_RAD.

Truth LOS rates for a down-looking sensor aligned with the body, over flat
ground (docs/estimator.md section 3.4)::

    F_x = w_x - v_y^b / r        F_y = w_y + v_x^b / r

with v^b = R(q)^T v the ground velocity in the body frame and r = h_agl /
(cos(roll) cos(pitch)) the range along the boresight. So a right-handed rotation
about +x gives positive x flow, translation along +y negative x flow (MAVLink).
Rates are integrated over the window at the physics rate, then scaled by
(1 + s_f) (lens scale, drawn once, uniform +/- ``scale_error_max``) with white
noise of ``noise_std_rad_s`` on the mean rate. The flow gyro integrates the true
rate plus its own noise. Quality is 0 and the flow zero when the range is
outside [min, max], the rate beyond ``max_rate_rad_s``, or in a dropout.
Defaults: PX4FLOW class with a lidar for range.

Quality (off by default, 255 over flat ground; the realistic profile): the
image's quality is ``quality_valid`` x texture x light x a height taper that
falls linearly to 0 from ``quality_full_near_m`` down to ``min_distance_m``
(out of focus, the pattern larger than the window) and from
``quality_full_far_m`` up to ``max_distance_m`` (the texture finer than a
pixel), so `flow_quality_fraction`; the white noise grows as 1 / fraction (up
to 10x) and a window whose quality rounds to 0 is invalid. The flight computer
sees the quality in the sample, as a real sensor reports it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from vehicle_sim.world.config import check
from vehicle_sim.world.dynamics import I_OMEGA, I_POS, I_QUAT, I_VEL

# Accumulator layout (reset every window).
A_FLOW = slice(0, 2)
A_GYRO = slice(2, 5)
A_TIME, A_MAX_RATE, A_MIN_RANGE, A_MAX_RANGE = 5, 6, 7, 8
N_ACC = 9
S_SCALE = 0
N_STATE = 1
#: Standard normals per sample: 2 flow, 3 gyro.
N_NOISE = 5

P_SIG, P_GYRO_SIG, P_MAX_RATE, P_MIN_R, P_MAX_R, P_QUALITY = 0, 1, 2, 3, 4, 5
P_Q_MODEL, P_Q_SURFACE, P_Q_NEAR, P_Q_FAR = 6, 7, 8, 9
N_PARAMS = 10
#: Largest noise growth at low quality.
MAX_NOISE_GROWTH = 10.0


@dataclass(frozen=True, slots=True)
class FlowConfig:
    """Optical-flow sensor model.

    Attributes:
        rate_hz: output rate (20-50 Hz); the window is 1 / rate_hz.
        noise_std_rad_s: white noise on the window-mean flow rate, rad/s.
        scale_error_max: lens scale error bound, drawn uniform in [-max, max].
        max_rate_rad_s: largest measurable flow rate, rad/s.
        min_distance_m, max_distance_m: valid range along the boresight, m.
        has_gyro: whether the module has its own gyro (PX4FLOW yes, PMW3901 no).
        gyro_noise_std_rad_s: white noise on the flow gyro's window-mean rate, rad/s.
        quality_valid: quality reported for a valid window (1-255) on a perfect surface.
        texture, light: the surface's texture and its light, fractions of the ideal (0-1].
        quality_full_near_m, quality_full_far_m: the boresight ranges between which the
            quality is full; it tapers to 0 at min_distance_m and max_distance_m (both 0:
            no taper, the default).
    """

    rate_hz: float = 50.0
    noise_std_rad_s: float = 0.05
    scale_error_max: float = 0.05
    max_rate_rad_s: float = 2.5
    min_distance_m: float = 0.3
    max_distance_m: float = 15.0
    has_gyro: bool = True
    gyro_noise_std_rad_s: float = 0.005
    quality_valid: int = 255
    texture: float = 1.0
    light: float = 1.0
    quality_full_near_m: float = 0.0
    quality_full_far_m: float = 0.0

    def __post_init__(self) -> None:
        check(20.0 <= self.rate_hz <= 100.0, "rate_hz", f"must be in [20, 100], got {self.rate_hz}")
        check(self.noise_std_rad_s >= 0.0, "noise_std_rad_s", "must be >= 0")
        check(0.0 <= self.scale_error_max < 1.0, "scale_error_max", "must be in [0, 1)")
        check(self.max_rate_rad_s > 0.0, "max_rate_rad_s", "must be > 0")
        check(self.min_distance_m >= 0.0, "min_distance_m", "must be >= 0")
        check(self.max_distance_m > self.min_distance_m, "max_distance_m", "must be > min_distance_m")
        check(self.gyro_noise_std_rad_s >= 0.0, "gyro_noise_std_rad_s", "must be >= 0")
        check(1 <= self.quality_valid <= 255, "quality_valid", "must be in [1, 255]")
        for name in ("texture", "light"):
            check(0.0 < getattr(self, name) <= 1.0, name, f"must be in (0, 1], got {getattr(self, name)}")
        if self.quality_model:
            check(
                self.min_distance_m < self.quality_full_near_m < self.quality_full_far_m < self.max_distance_m,
                "quality_full_near_m",
                "quality_full_near_m and quality_full_far_m must lie strictly between min_ and max_distance_m",
            )

    @property
    def quality_model(self) -> bool:
        """Whether the quality tapers with height (else it is quality_valid x texture x light only)."""
        return self.quality_full_near_m > 0.0 or self.quality_full_far_m > 0.0


def flow_params(cfg: FlowConfig) -> np.ndarray:
    """Pack the per-sample constants for `flow_measure`."""
    p = np.zeros(N_PARAMS)
    p[P_SIG] = cfg.noise_std_rad_s
    p[P_GYRO_SIG] = cfg.gyro_noise_std_rad_s
    p[P_MAX_RATE] = cfg.max_rate_rad_s
    p[P_MIN_R] = cfg.min_distance_m
    p[P_MAX_R] = cfg.max_distance_m
    p[P_QUALITY] = cfg.quality_valid
    p[P_Q_MODEL] = 1.0 if cfg.quality_model or cfg.texture < 1.0 or cfg.light < 1.0 else 0.0
    p[P_Q_SURFACE] = cfg.texture * cfg.light
    p[P_Q_NEAR] = cfg.quality_full_near_m
    p[P_Q_FAR] = cfg.quality_full_far_m
    return p


def flow_init_state(cfg: FlowConfig, rng: np.random.Generator) -> np.ndarray:
    """Draw the lens scale error."""
    s = np.zeros(N_STATE)
    s[S_SCALE] = rng.uniform(-cfg.scale_error_max, cfg.scale_error_max)
    return s


def flow_reset(acc: np.ndarray) -> None:
    """Empty a window accumulator."""
    acc[:] = 0.0
    acc[A_MIN_RANGE] = np.inf


@numba.njit(cache=True, error_model="numpy")
def boresight_range_m(x: np.ndarray, cg_height_m: float) -> float:
    """Range from the CG to flat ground along body +z, m; inf when looking at the sky."""
    cos_tilt = 1.0 - 2.0 * (x[I_QUAT + 1] * x[I_QUAT + 1] + x[I_QUAT + 2] * x[I_QUAT + 2])
    height = cg_height_m - x[I_POS + 2]
    if cos_tilt <= 1e-3:
        return math.inf
    return max(height, 0.0) / cos_tilt


@numba.njit(cache=True, error_model="numpy")
def los_rate(x: np.ndarray, cg_height_m: float) -> tuple[float, float]:
    """True flow rates (F_x, F_y), rad/s, from the state x (see module docstring)."""
    r = max(boresight_range_m(x, cg_height_m), 1e-3)
    w, qx, qy, qz = x[I_QUAT], x[I_QUAT + 1], x[I_QUAT + 2], x[I_QUAT + 3]
    v0, v1, v2 = x[I_VEL], x[I_VEL + 1], x[I_VEL + 2]
    vbx = (1 - 2 * (qy * qy + qz * qz)) * v0 + 2 * (qx * qy + w * qz) * v1 + 2 * (qx * qz - w * qy) * v2
    vby = 2 * (qx * qy - w * qz) * v0 + (1 - 2 * (qx * qx + qz * qz)) * v1 + 2 * (qy * qz + w * qx) * v2
    return x[I_OMEGA] - vby / r, x[I_OMEGA + 1] + vbx / r


@numba.njit(cache=True, error_model="numpy")
def flow_accumulate(x: np.ndarray, cg_height_m: float, dt_s: float, acc: np.ndarray) -> None:
    """Add one physics step of truth to the window accumulator."""
    fx, fy = los_rate(x, cg_height_m)
    acc[0] += fx * dt_s
    acc[1] += fy * dt_s
    for i in range(3):
        acc[2 + i] += x[I_OMEGA + i] * dt_s
    acc[A_TIME] += dt_s
    acc[A_MAX_RATE] = max(acc[A_MAX_RATE], math.sqrt(fx * fx + fy * fy))
    r = boresight_range_m(x, cg_height_m)
    acc[A_MIN_RANGE] = min(acc[A_MIN_RANGE], r)
    acc[A_MAX_RANGE] = max(acc[A_MAX_RANGE], r)


@numba.njit(cache=True, error_model="numpy")
def flow_quality_fraction(min_range_m: float, max_range_m: float, p: np.ndarray) -> float:
    """Quality / quality_valid of a window seeing ranges [min_range_m, max_range_m] (quality model on)."""
    q = p[P_Q_SURFACE]
    if p[P_Q_NEAR] > 0.0 and min_range_m < p[P_Q_NEAR]:
        q *= max(min_range_m - p[P_MIN_R], 0.0) / (p[P_Q_NEAR] - p[P_MIN_R])
    if p[P_Q_FAR] > 0.0 and max_range_m > p[P_Q_FAR]:
        q *= max(p[P_MAX_R] - max_range_m, 0.0) / (p[P_MAX_R] - p[P_Q_FAR])
    return q


@numba.njit(cache=True, error_model="numpy")
def flow_measure(
    acc: np.ndarray,
    dropout: bool,
    s: np.ndarray,
    p: np.ndarray,
    xi: np.ndarray,
    flow_out: np.ndarray,
    gyro_out: np.ndarray,
) -> int:
    """Close a window: measured integrated flow and gyro, rad; returns the quality 0-255.

    Args:
        acc: the window accumulator (`flow_accumulate`), not reset here.
        dropout: a scheduled flow dropout covers this window.
        s: per-run state (`flow_init_state`).
        p: `flow_params`.
        xi: N_NOISE standard normals.
        flow_out: integrated flow about x, y, rad (2,).
        gyro_out: integrated flow-gyro about x, y, z, rad (3,).
    """
    t = acc[A_TIME]
    for i in range(3):
        gyro_out[i] = acc[2 + i] + p[P_GYRO_SIG] * t * xi[2 + i]
    valid = (
        not dropout
        and acc[A_MIN_RANGE] >= p[P_MIN_R]
        and acc[A_MAX_RANGE] <= p[P_MAX_R]
        and acc[A_MAX_RATE] <= p[P_MAX_RATE]
    )
    sig = p[P_SIG]
    quality = int(p[P_QUALITY])
    if valid and p[P_Q_MODEL] != 0.0:
        fraction = flow_quality_fraction(acc[A_MIN_RANGE], acc[A_MAX_RANGE], p)
        quality = int(round(p[P_QUALITY] * fraction))
        valid = quality >= 1
        sig = p[P_SIG] * min(1.0 / max(fraction, 1e-9), MAX_NOISE_GROWTH)
    if not valid:
        flow_out[0] = 0.0
        flow_out[1] = 0.0
        return 0
    for i in range(2):
        flow_out[i] = (1.0 + s[S_SCALE]) * acc[i] + sig * t * xi[i]
    return quality
