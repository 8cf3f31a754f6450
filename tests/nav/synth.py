"""A small synthetic flight for the nav unit tests (no world needed).

Truth is an analytic trajectory; attitude follows the thrust direction like a
quadrotor's. The IMU specific force is built so the filter's discrete model is
exact up to noise, which keeps these tests about the filter, not the integrator.
Scenario tests against the real world live in test_scenarios.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from vehicle_sim import geodesy
from vehicle_sim.nav.ins import GRAVITY_MPS2, quat_log, quat_mul
from vehicle_sim.quat import cross3
from vehicle_sim.samples import BaroSample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample

HOME = geodesy.Home()
FIELD_NED_G = np.array(geodesy.home_magnetic_field(HOME).field_ned_gauss)


@dataclass
class SynthOptions:
    """Knobs of the synthetic flight."""

    duration_s: float = 60.0
    still_s: float = 6.0
    radius_m: float = 8.0
    speed_mps: float = 2.0
    height_m: float = 5.0
    gyro_noise: float = 1.4e-3
    accel_noise: float = 0.06
    gyro_bias: tuple = (0.004, -0.003, 0.002)
    accel_bias: tuple = (0.05, -0.04, 0.03)
    gps_lag_s: float = 0.12
    gps_rate_hz: float = 5.0
    gps_white_m: float = 0.2
    gps_bias_m: tuple = (0.0, 0.0, 0.0)
    gps_outage: tuple | None = None
    gps_jump: tuple | None = None  # (t0, t1, offset_north_m[, offset_down_m])
    mag_disturb: tuple | None = None  # (t0, t1, gauss along body x)
    baro_spike: tuple | None = None  # (t, metres)
    flow: bool = True
    seed: int = 0
    extra: dict = field(default_factory=dict)


def _q_from_dcm(R: np.ndarray) -> np.ndarray:
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    w = math.sqrt(max(1.0 + tr, 1e-12)) / 2.0
    q = np.array([w, (R[2, 1] - R[1, 2]) / (4 * w), (R[0, 2] - R[2, 0]) / (4 * w), (R[1, 0] - R[0, 1]) / (4 * w)])
    return q / np.linalg.norm(q)


def _truth(t: np.ndarray, o: SynthOptions) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration (NED) and yaw at times t."""
    tau = np.clip(t - o.still_s, 0.0, None)
    T = 3.0
    sx = tau / T
    ex = np.exp(-sx)
    ramp = 1.0 - (1.0 + sx) * ex  # smooth start: zero velocity at take-off
    ramp_d = sx / T * ex
    ramp_dd = (1.0 - sx) * ex / T**2 * (tau > 0)
    w = o.speed_mps / o.radius_m
    ph = w * (tau - T * (2.0 - (2.0 + sx) * ex))
    phd = w * ramp
    phdd = w * ramp_d
    r = o.radius_m * ramp
    rd = o.radius_m * ramp_d
    rdd = o.radius_m * ramp_dd
    n = r * np.sin(ph)
    e = r * (1 - np.cos(ph))
    nd = rd * np.sin(ph) + r * np.cos(ph) * phd
    ed = rd * (1 - np.cos(ph)) + r * np.sin(ph) * phd
    ndd = rdd * np.sin(ph) + 2 * rd * np.cos(ph) * phd + r * (-np.sin(ph) * phd**2 + np.cos(ph) * phdd)
    edd = rdd * (1 - np.cos(ph)) + 2 * rd * np.sin(ph) * phd + r * (np.cos(ph) * phd**2 + np.sin(ph) * phdd)
    d = -o.height_m * ramp
    dd = -o.height_m * ramp_d
    ddd = -o.height_m * ramp_dd
    yaw = 0.3 + 0.5 * ph
    return (np.stack([n, e, d], 1), np.stack([nd, ed, dd], 1), np.stack([ndd, edd, ddd], 1), yaw)


def _attitude(acc: np.ndarray, yaw: float) -> np.ndarray:
    f = acc - np.array([0, 0, GRAVITY_MPS2])
    zb = -f / np.linalg.norm(f)  # body z (down) is opposite the specific force
    xc = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    yb = cross3(zb, xc)
    yb /= np.linalg.norm(yb)
    xb = cross3(yb, zb)
    return _q_from_dcm(np.column_stack([xb, yb, zb]))


@dataclass
class SynthFlight:
    """Samples in arrival order plus truth at the IMU times."""

    samples: list
    t_s: np.ndarray
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    q_wxyz: np.ndarray
    gps_pos_ned_m: np.ndarray
    gps_t_s: np.ndarray


def _dcm(q: np.ndarray) -> np.ndarray:
    w, x, y, z = q
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def make_flight(o: SynthOptions | None = None) -> SynthFlight:
    """Generate a flight: still on the ground, take-off to ``height_m``, circling."""
    o = o or SynthOptions()
    rng = np.random.default_rng(o.seed)
    dt = 0.004
    t = np.arange(0.0, o.duration_s + dt / 2, dt)
    pos, vel, acc, yaw = _truth(t, o)
    q = np.array([_attitude(acc[k], yaw[k]) for k in range(len(t))])
    samples: list[tuple[float, int, object]] = []
    bg, ba = np.array(o.gyro_bias), np.array(o.accel_bias)
    gyro_true = np.zeros((len(t), 3))
    qi = np.empty(4)
    dq = np.empty(4)
    for k in range(1, len(t)):
        qi[:] = q[k - 1]
        qi[1:] *= -1
        quat_mul(qi, q[k], dq)
        w = np.empty(3)
        quat_log(dq, w)
        gyro_true[k] = w / dt
        f = _dcm(q[k - 1]).T @ ((vel[k] - vel[k - 1]) / dt - np.array([0, 0, GRAVITY_MPS2]))
        g = gyro_true[k] + bg + rng.normal(0, o.gyro_noise, 3)
        a = f + ba + rng.normal(0, o.accel_noise, 3)
        samples.append((t[k], 0, ImuSample(t[k], dt, g, a)))
        if k % 5 == 0:
            m = _dcm(q[k]).T @ FIELD_NED_G + rng.normal(0, 0.002, 3)
            if o.mag_disturb and o.mag_disturb[0] <= t[k] < o.mag_disturb[1]:
                m = m + np.array([o.mag_disturb[2], 0, 0])
            samples.append((t[k], 1, MagSample(t[k], m)))
            alt = -pos[k, 2] + 0.1 * rng.normal() + HOME.alt_amsl_m
            if o.baro_spike and abs(t[k] - o.baro_spike[0]) < 0.01:
                alt += o.baro_spike[1]
            samples.append((t[k], 2, BaroSample(t[k], alt, 101325.0)))
            if o.flow:
                R = _dcm(q[k])
                rng_m = (-pos[k, 2] + 0.1) / max(R[2, 2], 0.3)
                vb = R.T @ vel[k]
                wm = gyro_true[k - 4 : k + 1].mean(axis=0)
                fr = np.array([wm[0] - vb[1] / rng_m, wm[1] + vb[0] / rng_m]) + rng.normal(0, 0.05, 2)
                valid = 0.3 <= rng_m <= 5.0
                samples.append((t[k], 3, FlowSample(t[k], 0.02, fr * 0.02, wm * 0.02, 255 if valid else 0, -1.0)))
                samples.append((t[k], 4, RangeSample(t[k], rng_m + rng.normal(0, 0.02), 0.1, 8.0, 0.1 <= rng_m <= 8.0)))
    gps_t, gps_p = [], []
    period = 1.0 / o.gps_rate_hz
    te = period
    bias = np.array(o.gps_bias_m, dtype=float)
    while te < o.duration_s - o.gps_lag_s:
        k = int(round(te / dt))
        p = pos[k] + bias + rng.normal(0, [o.gps_white_m, o.gps_white_m, 2 * o.gps_white_m])
        if o.gps_jump and o.gps_jump[0] <= te < o.gps_jump[1]:
            p = p + np.array([o.gps_jump[2], 0, o.gps_jump[3] if len(o.gps_jump) > 3 else 0.0])
        v = vel[k] + rng.normal(0, [0.1, 0.1, 0.2])
        out = o.gps_outage and o.gps_outage[0] <= te < o.gps_outage[1]
        if not out:
            lat, lon, alt = geodesy.ned_to_geodetic(p, HOME)
            ta = te + o.gps_lag_s
            samples.append((ta, 5, GpsSample(ta, te, lat, lon, alt, v, 3, 12, 0.8, 1.5, 0.2)))
            gps_t.append(te)
            gps_p.append(p)
        te += period
    samples.sort(key=lambda s: (s[0], s[1]))
    return SynthFlight([s[2] for s in samples], t, pos, vel, q, np.array(gps_p), np.array(gps_t))
