"""Offline runner: feed a recorded sample stream through a filter, get the estimate history.

Works on any sequence of ``vehicle_sim.samples`` objects in arrival order (a
world recording now, a real log later). No truth is involved.
"""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.nav.state import N_ERR15
from vehicle_sim.samples import ImuSample


@dataclass(frozen=True, slots=True)
class EstimateHistory:
    """Estimates recorded after every ``every_n_imu``-th IMU sample once aligned.

    Attributes:
        t_s (N,), pos_ned_m (N, 3), vel_ned_mps (N, 3), q_wxyz (N, 4),
        gyro_bias_rad_s (N, 3), accel_bias_mps2 (N, 3): the estimate.
        cov (N, 15, 15): error15-layout covariance.
        flags (N,): ESTIMATOR_STATUS flags. ratios (N, 5): vel, pos_horiz,
        pos_vert, mag, hagl ratios. origin: (lat_deg, lon_deg, alt_m) or None.
        cpu_s: process CPU time spent inside the estimator.
        refused: samples refused at the door. resets: divergence resets.
    """

    t_s: np.ndarray
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    q_wxyz: np.ndarray
    gyro_bias_rad_s: np.ndarray
    accel_bias_mps2: np.ndarray
    cov: np.ndarray
    flags: np.ndarray
    ratios: np.ndarray
    origin: tuple[float, float, float] | None
    cpu_s: float
    refused: int
    resets: int


def run(
    samples: Iterable[object],
    kind: str = "srcdkf",
    attitude: str = "error15",
    config: NavConfig | None = None,
    naive_gps: bool = False,
    every_n_imu: int = 1,
    estimator: Estimator | None = None,
) -> EstimateHistory:
    """Run one filter over a sample stream.

    Args:
        samples: sensor samples in arrival order.
        kind, attitude, config, naive_gps: see ``Estimator``.
        every_n_imu: record every n-th IMU sample (after it is handled).
        estimator: use this estimator instead of building one.

    Returns:
        The estimate history.
    """
    est = estimator or Estimator(kind=kind, attitude=attitude, config=config, naive_gps=naive_gps)
    rec: dict[str, list] = {k: [] for k in ("t", "p", "v", "q", "bg", "ba", "cov", "flags", "ratios")}
    n_imu = 0
    cpu = 0.0
    for s in samples:
        t0 = time.process_time()
        est.handle(s)
        cpu += time.process_time() - t0
        if not isinstance(s, ImuSample) or not est.aligned:
            continue
        n_imu += 1
        if n_imu % every_n_imu:
            continue
        sol = est.solution()
        h = est.status()
        rec["t"].append(sol.t_s)
        rec["p"].append(sol.pos_ned_m)
        rec["v"].append(sol.vel_ned_mps)
        rec["q"].append(sol.q_wxyz)
        rec["bg"].append(sol.gyro_bias_rad_s)
        rec["ba"].append(sol.accel_bias_mps2)
        rec["cov"].append(est.covariance())
        rec["flags"].append(h.flags)
        rec["ratios"].append([h.vel_ratio, h.pos_horiz_ratio, h.pos_vert_ratio, h.mag_ratio, h.hagl_ratio])
    o = est.origin
    shape = {"p": (0, 3), "v": (0, 3), "q": (0, 4), "bg": (0, 3), "ba": (0, 3), "cov": (0, N_ERR15, N_ERR15), "ratios": (0, 5)}
    arr = {k: (np.array(v, dtype=float) if v else np.zeros(shape.get(k, (0,)))) for k, v in rec.items()}
    return EstimateHistory(
        t_s=arr["t"], pos_ned_m=arr["p"], vel_ned_mps=arr["v"], q_wxyz=arr["q"], gyro_bias_rad_s=arr["bg"],
        accel_bias_mps2=arr["ba"], cov=arr["cov"], flags=np.array(rec["flags"], dtype=int),
        ratios=arr["ratios"], origin=(o.lat_deg, o.lon_deg, o.alt_amsl_m) if o else None,
        cpu_s=cpu, refused=sum(est.refused.values()), resets=est.resets,
    )
