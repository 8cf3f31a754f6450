"""A recording proxy around the navigation estimator, for what `SimResult` does not log.

`RecordingEstimator` is what `eval` hands to `simulate(estimator_factory=...)`.
It passes every sample to the real `Estimator` and, being part of the
evaluation harness (not the flight computer), also reads the world's truth to
record:

- at a fixed rate, the estimate, its 15-state error covariance (p, v, dtheta,
  b_a, b_g) and the truth at the same instant (for NEES and 3-sigma plots);
- each raw GPS fix in the estimator's NED frame beside the true position at
  the fix's epoch (``gps_raw_position_rmse_m``);
- the CPU time (thread time, so other processes do not count) of each
  `handle` call, per sample type (``estimator_cost_us``): the whole call, the
  estimator's bookkeeping included, not just the core filter step.

It can also play the agile scenario's harness-side disturbances: a heading
error written into the filter right after alignment, and magnetometer samples
withheld for a while after it.
"""

from __future__ import annotations

import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from vehicle_sim import geodesy
from vehicle_sim.nav import state as st
from vehicle_sim.nav.estimator import Estimator
from vehicle_sim.nav.ins import quat_to_euler
from vehicle_sim.nav.solution import NavSolution
from vehicle_sim.samples import BaroSample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample, Sample
from vehicle_sim.world.world import World

#: Sample type -> key of the per-update timing table.
_SAMPLE_KINDS: dict[type, str] = {ImuSample: "imu", GpsSample: "gps", MagSample: "mag", BaroSample: "baro",
                                  FlowSample: "flow", RangeSample: "range"}


@dataclass(frozen=True, slots=True)
class HarnessDisturbance:
    """Harness-side disturbances of the estimator (the agile scenario's).

    Attributes:
        initial_yaw_error_deg: added to the aligned yaw right after alignment, deg.
        initial_yaw_std_deg: the 1-sigma the filter is told for that yaw, deg.
        mag_withheld_s: magnetometer samples are not delivered for this long
            after alignment, s (0: none withheld).
    """

    initial_yaw_error_deg: float = 0.0
    initial_yaw_std_deg: float = 10.0
    mag_withheld_s: float = 0.0


@dataclass(frozen=True, slots=True)
class Recording:
    """What the proxy recorded, as arrays (K filter epochs, G GPS fixes).

    Attributes:
        t_s: (K,) epoch times, s.
        pos_ned_m, vel_ned_mps: (K, 3) estimate in the estimator's frame.
        q_wxyz: (K, 4) estimated attitude.
        accel_bias_mps2, gyro_bias_rad_s: (K, 3) estimated IMU biases.
        P15: (K, 15, 15) error covariance, error15 layout.
        true_pos_ned_m, true_vel_ned_mps: (K, 3) truth, world frame.
        true_q_wxyz: (K, 4). true_accel_bias_mps2, true_gyro_bias_rad_s: (K, 3).
        gps_t_pps_s: (G,) fix epochs, s. gps_pos_ned_m: (G, 3) fixes in the
            estimator's frame. gps_true_pos_ned_m: (G, 3) truth at the epoch, world frame.
        origin_offset_ned_m: (3,) the estimator's origin in the world frame, m
            (truth in the estimator's frame = truth - offset); NaN before an origin.
        update_us: sample kind -> (M,) CPU time of each `handle` call, microseconds.
        t_aligned_s: when the filter aligned, s (NaN if it never did).
    """

    t_s: np.ndarray
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    q_wxyz: np.ndarray
    accel_bias_mps2: np.ndarray
    gyro_bias_rad_s: np.ndarray
    P15: np.ndarray
    true_pos_ned_m: np.ndarray
    true_vel_ned_mps: np.ndarray
    true_q_wxyz: np.ndarray
    true_accel_bias_mps2: np.ndarray
    true_gyro_bias_rad_s: np.ndarray
    gps_t_pps_s: np.ndarray
    gps_pos_ned_m: np.ndarray
    gps_true_pos_ned_m: np.ndarray
    origin_offset_ned_m: np.ndarray
    update_us: dict[str, np.ndarray]
    t_aligned_s: float


class RecordingEstimator:
    """Wraps an `Estimator`; satisfies the flight computer's `NavEstimator` protocol.

    Args:
        inner: the estimator that does the work.
        world: the simulated world (truth source for the records).
        record_rate_hz: covariance/truth sampling rate.
        disturbance: harness-side disturbances (default none).
        progress: called with the simulated time every `progress_period_s`.
        progress_period_s: simulated seconds between progress calls.
    """

    def __init__(
        self,
        inner: Estimator,
        world: World,
        record_rate_hz: float = 25.0,
        disturbance: HarnessDisturbance | None = None,
        progress: Callable[[float], None] | None = None,
        progress_period_s: float = 30.0,
    ) -> None:
        self.inner = inner
        self.world = world
        self.disturbance = disturbance or HarnessDisturbance()
        self._record_period_s = 1.0 / record_rate_hz
        self._t_next_record_s = 0.0
        self._progress = progress
        self._progress_period_s = progress_period_s
        self._t_next_progress_s = progress_period_s
        self._t_aligned_s = math.nan
        self._truth_ring: deque[tuple[float, np.ndarray]] = deque(maxlen=50)
        self._rows: dict[str, list] = {}
        self._gps: list[tuple[float, np.ndarray, np.ndarray]] = []
        self._update_us: dict[str, list[float]] = {}

    # Pass-throughs the flight computer and simulate() read.
    @property
    def aid(self):
        """The inner estimator's aid-source status records."""
        return self.inner.aid

    @property
    def fault_flags(self) -> int:
        """The inner estimator's fault flags."""
        return self.inner.fault_flags

    def solution(self) -> NavSolution:
        """The inner estimator's navigation solution."""
        return self.inner.solution()

    def handle(self, sample: Sample) -> None:
        """Forward one sample, timing it, and record around it."""
        inner = self.inner
        if isinstance(sample, MagSample) and self._withheld(sample.t_s):
            return
        was_aligned = inner.aligned
        t0 = time.thread_time_ns()
        inner.handle(sample)
        dt_us = (time.thread_time_ns() - t0) * 1e-3
        if was_aligned:
            self._update_us.setdefault(_SAMPLE_KINDS.get(type(sample), "other"), []).append(dt_us)
        if isinstance(sample, ImuSample):
            self._after_imu(sample, was_aligned)
        elif isinstance(sample, GpsSample):
            self._after_gps(sample)

    def _withheld(self, t_s: float) -> bool:
        d = self.disturbance
        return d.mag_withheld_s > 0.0 and math.isfinite(self._t_aligned_s) and t_s < self._t_aligned_s + d.mag_withheld_s

    def _after_imu(self, s: ImuSample, was_aligned: bool) -> None:
        inner = self.inner
        if inner.aligned and not was_aligned:
            self._t_aligned_s = s.t_s
            d = self.disturbance
            if d.initial_yaw_error_deg != 0.0:
                _, _, yaw = quat_to_euler(inner.filt.x[st.QUAT])
                inner.reset_yaw(yaw + math.radians(d.initial_yaw_error_deg), math.radians(d.initial_yaw_std_deg))
        if self._progress is not None and s.t_s >= self._t_next_progress_s:
            self._t_next_progress_s += self._progress_period_s
            self._progress(s.t_s)
        if s.t_s + 1e-9 < self._t_next_record_s:
            return
        # Truth is read at the record rate only (reading it costs more than a filter step);
        # GPS epochs are interpolated between these samples (< 1 mm error at 8 m/s).
        self._t_next_record_s = s.t_s + self._record_period_s - 1e-6
        truth = self.world.truth
        self._truth_ring.append((truth.t_s, np.array(truth.pos_ned_m, dtype=float)))
        if not inner.aligned:
            return
        x = inner.filt.x
        q = x[st.QUAT] / np.linalg.norm(x[st.QUAT])
        self._add(
            t=s.t_s, pos=x[st.POS].copy(), vel=x[st.VEL].copy(), q=q, ba=x[st.BA].copy(), bg=x[st.BG].copy(),
            P=inner.covariance(), tpos=truth.pos_ned_m, tvel=truth.vel_ned_mps, tq=truth.q_wxyz,
            tba=truth.accel_bias_mps2, tbg=truth.gyro_bias_rad_s,
        )

    def _add(self, **values) -> None:
        for k, v in values.items():
            self._rows.setdefault(k, []).append(np.array(v, dtype=float))

    def _after_gps(self, s: GpsSample) -> None:
        origin = self.inner.origin
        if origin is None or s.fix_type < 3 or not self._truth_ring:
            return
        truth = _interpolate(self._truth_ring, s.t_pps_s)
        if truth is None:
            return
        pos = geodesy.geodetic_to_ned(s.lat_deg, s.lon_deg, s.alt_amsl_m, origin)
        self._gps.append((s.t_pps_s, pos, truth))

    def recording(self) -> Recording:
        """Freeze what was recorded."""

        def stack(key: str, shape: tuple[int, ...]) -> np.ndarray:
            rows = self._rows.get(key)
            return np.array(rows) if rows else np.zeros((0, *shape))

        origin = self.inner.origin
        offset = (geodesy.geodetic_to_ned(origin.lat_deg, origin.lon_deg, origin.alt_amsl_m, self.world.home)
                  if origin is not None else np.full(3, np.nan))
        g = self._gps
        return Recording(
            t_s=np.array([r for r in self._rows.get("t", [])], dtype=float),
            pos_ned_m=stack("pos", (3,)),
            vel_ned_mps=stack("vel", (3,)),
            q_wxyz=stack("q", (4,)),
            accel_bias_mps2=stack("ba", (3,)),
            gyro_bias_rad_s=stack("bg", (3,)),
            P15=stack("P", (15, 15)),
            true_pos_ned_m=stack("tpos", (3,)),
            true_vel_ned_mps=stack("tvel", (3,)),
            true_q_wxyz=stack("tq", (4,)),
            true_accel_bias_mps2=stack("tba", (3,)),
            true_gyro_bias_rad_s=stack("tbg", (3,)),
            gps_t_pps_s=np.array([t for t, _, _ in g], dtype=float),
            gps_pos_ned_m=np.array([p for _, p, _ in g], dtype=float).reshape(-1, 3),
            gps_true_pos_ned_m=np.array([p for _, _, p in g], dtype=float).reshape(-1, 3),
            origin_offset_ned_m=np.asarray(offset, dtype=float),
            update_us={k: np.array(v) for k, v in self._update_us.items()},
            t_aligned_s=self._t_aligned_s,
        )


def _interpolate(ring: deque[tuple[float, np.ndarray]], t_s: float) -> np.ndarray | None:
    """Linear interpolation of the truth ring at t_s (None outside it)."""
    if t_s < ring[0][0] or t_s > ring[-1][0]:
        return None
    prev_t, prev_p = ring[0]
    for t, p in ring:
        if t >= t_s:
            if t == prev_t:
                return p.copy()
            a = (t_s - prev_t) / (t - prev_t)
            return prev_p + a * (p - prev_p)
        prev_t, prev_p = t, p
    return None
