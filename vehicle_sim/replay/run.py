"""Run one estimator over a log's samples and record its history.

The estimator is the flight computer's own (``nav.estimator.Estimator``),
configured for the log: the magnetic declination from the geomagnetic model at
the log's first GPS fix (0 without one) on the log's date. Every IMU sample in
the window gives one row; before the filter has aligned, and wherever the
estimator itself says a part of its solution is invalid, that part is NaN.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from vehicle_sim.replay.logdata import LogData, LogReadError
from vehicle_sim.samples import BaroSample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample

#: Aiding sources reported, in column order; each is driven by one sample type.
AID_SOURCES = ("gps_p", "gps_v", "mag", "baro", "flow", "accel", "hagl")
_OWN_SOURCES = {
    ImuSample: ("accel",), MagSample: ("mag",), BaroSample: ("baro",), GpsSample: ("gps_p", "gps_v"),
    FlowSample: ("flow",), RangeSample: ("hagl",),
}
#: Columns of `ReplayResult.valid`.
VALID_FLAGS = ("attitude_valid", "velocity_valid", "pos_horiz_valid", "pos_vert_valid")
#: ESTIMATOR_STATUS flags are sampled at this period (the rate a vehicle sends them), s.
FLAGS_PERIOD_S = 0.1


@dataclass(frozen=True, slots=True)
class AidEvents:
    """Every gated measurement of one aiding source.

    Attributes:
        t_s: sample times, s, shape (K,).
        test_ratio: sqrt test ratio (ESTIMATOR_STATUS form), shape (K,); > 1 rejects.
        fused: True where fused, False where rejected, shape (K,).
    """

    t_s: np.ndarray
    test_ratio: np.ndarray
    fused: np.ndarray


@dataclass(frozen=True, slots=True)
class ReplayResult:
    """One estimator's history over a log.

    Attributes:
        estimator, attitude: the filter ("srcdkf" / "ekf") and attitude mode.
        t_s: one row per IMU sample, s on the log's clock, shape (N,).
        q_wxyz: attitude body FRD -> NED, shape (N, 4); NaN before alignment.
        pos_ned_m: position NED about `origin`, m, shape (N, 3); NaN where invalid.
        vel_ned_mps: velocity NED, m/s, shape (N, 3); NaN where invalid.
        flags: ESTIMATOR_STATUS_FLAGS per row (sampled every `FLAGS_PERIOD_S`
            and held), shape (N,).
        valid: the solution's validity flags per row (`VALID_FLAGS`), shape (N, 4).
        accuracy_m: 1-sigma horizontal and vertical position accuracy, shape (N, 2).
        aid_ratio: latest gated sqrt test ratio of each source (`AID_SOURCES`)
            per row, NaN before its first, shape (N, S).
        aid_fused: 1 if that latest measurement was fused, 0 if rejected, NaN
            before the first, shape (N, S).
        events: source -> every gated measurement.
        origin: (lat_deg, lon_deg, alt_m) of the NED origin, or None.
        fused, rejected: per-source counts of fused / rejected measurements.
        refused: samples the estimator refused at the door, by reason.
        resets: divergence resets.
        position_aided: False when nothing could aid position (attitude-only run).
        wall_s: wall-clock time spent in the estimator, s.
    """

    estimator: str
    attitude: str
    t_s: np.ndarray
    q_wxyz: np.ndarray
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    flags: np.ndarray
    valid: np.ndarray
    accuracy_m: np.ndarray
    aid_ratio: np.ndarray
    aid_fused: np.ndarray
    events: Mapping[str, AidEvents]
    origin: tuple[float, float, float] | None
    fused: Mapping[str, int]
    rejected: Mapping[str, int]
    refused: Mapping[str, int]
    resets: int
    position_aided: bool
    wall_s: float

    @property
    def duration_s(self) -> float:
        """Span of the replayed rows, s."""
        return float(self.t_s[-1] - self.t_s[0]) if self.t_s.size else 0.0


def window(log: LogData, t_from_s: float | None, t_to_s: float | None) -> tuple:
    """The log's samples with ``t_from_s <= t_s <= t_to_s`` (None: unbounded).

    Raises:
        LogReadError: the window is empty or holds no IMU sample.
    """
    lo = -math.inf if t_from_s is None else t_from_s
    hi = math.inf if t_to_s is None else t_to_s
    if lo > hi:
        raise LogReadError(f"--from {t_from_s} is after --to {t_to_s}")
    samples = tuple(s for s in log.samples if lo <= s.t_s <= hi)
    if not any(isinstance(s, ImuSample) for s in samples):
        first, last = log.imu_span_s
        raise LogReadError(
            f"no IMU samples between --from/--to; the log's IMU data spans"
            f" {first:.3f} to {last:.3f} s on its own clock"
        )
    return samples


def nav_config(log: LogData):
    """The estimator tuning for this log: declination at its first fix, on its date."""
    from vehicle_sim import geodesy
    from vehicle_sim.nav.config import NavConfig

    cfg = NavConfig()
    date = log.utc_date or cfg.field_date
    declination_rad = 0.0
    fix = log.first_fix
    if fix is not None:
        field = geodesy.magnetic_field(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m, date)
        declination_rad = math.radians(field.declination_deg)
    return dataclasses.replace(cfg, declination_default_rad=declination_rad, field_date=date)


def replay(
    log: LogData,
    estimator: str = "srcdkf",
    attitude: str = "error15",
    t_from_s: float | None = None,
    t_to_s: float | None = None,
) -> ReplayResult:
    """Run one estimator over the log and record a row per IMU sample.

    Args:
        log: the log, as read by `formats.read_log`.
        estimator: "srcdkf" or "ekf".
        attitude: "error15" or "additive16" (the EKF has error15 only).
        t_from_s, t_to_s: window on the log's clock, s (None: whole log).

    Returns:
        The estimate history and per-source aiding statistics.

    Raises:
        LogReadError: the window holds no IMU data.
        ValueError: an unknown estimator / attitude combination.
    """
    from vehicle_sim.nav.estimator import Estimator

    samples = window(log, t_from_s, t_to_s)
    est = Estimator(kind=estimator, attitude=attitude, config=nav_config(log))
    n_rows = sum(1 for s in samples if isinstance(s, ImuSample))
    rec = _Recorder(n_rows)
    events: dict[str, list[tuple[float, float, bool]]] = {k: [] for k in AID_SOURCES}
    latest = np.full((2, len(AID_SOURCES)), np.nan)
    index = {name: i for i, name in enumerate(AID_SOURCES)}
    wall = 0.0
    for s in samples:
        own = _OWN_SOURCES[type(s)]
        before = [est.aid[name] for name in own]
        t0 = time.perf_counter()
        est.handle(s)
        wall += time.perf_counter() - t0
        for name, old in zip(own, before):
            status = est.aid[name]
            if status is not old and (status.fused or status.rejected):
                events[name].append((s.t_s, status.max_ratio, status.fused))
                latest[:, index[name]] = (status.max_ratio, 1.0 if status.fused else 0.0)
        if isinstance(s, ImuSample):
            rec.row(s.t_s, est, latest)
    position_aided = bool(events["gps_p"] or events["flow"])
    return ReplayResult(
        estimator=estimator,
        attitude=attitude,
        **rec.arrays(position_aided),
        events=MappingProxyType({k: _events(v) for k, v in events.items()}),
        origin=(est.origin.lat_deg, est.origin.lon_deg, est.origin.alt_amsl_m) if est.origin else None,
        fused=MappingProxyType({k: sum(1 for e in v if e[2]) for k, v in events.items()}),
        rejected=MappingProxyType({k: sum(1 for e in v if not e[2]) for k, v in events.items()}),
        refused=MappingProxyType(dict(est.refused)),
        resets=est.resets,
        position_aided=position_aided,
        wall_s=wall,
    )


def _events(rows: list[tuple[float, float, bool]]) -> AidEvents:
    if not rows:
        return AidEvents(np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool))
    t, ratio, fused = zip(*rows)
    return AidEvents(np.array(t), np.array(ratio), np.array(fused, dtype=bool))


class _Recorder:
    """Preallocated row storage; one row per IMU sample."""

    def __init__(self, n: int) -> None:
        self.i = 0
        self._flags = 0
        self._next_flags_t = -np.inf
        self.t = np.full(n, np.nan)
        self.q = np.full((n, 4), np.nan)
        self.pos = np.full((n, 3), np.nan)
        self.vel = np.full((n, 3), np.nan)
        self.flags = np.zeros(n, dtype=np.int64)
        self.valid = np.zeros((n, len(VALID_FLAGS)), dtype=bool)
        self.acc = np.full((n, 2), np.nan)
        self.ratio = np.full((n, len(AID_SOURCES)), np.nan)
        self.fused = np.full((n, len(AID_SOURCES)), np.nan)

    def row(self, t_s: float, est, latest: np.ndarray) -> None:
        i = self.i
        self.i += 1
        self.t[i] = t_s
        self.ratio[i] = latest[0]
        self.fused[i] = latest[1]
        if not est.aligned:
            return
        sol = est.solution()
        self.q[i] = sol.q_wxyz
        valid = (sol.attitude_valid, sol.velocity_valid, sol.pos_horiz_valid, sol.pos_vert_valid)
        self.valid[i] = valid
        if sol.pos_horiz_valid:
            self.pos[i, :2] = sol.pos_ned_m[:2]
        if sol.pos_vert_valid:
            self.pos[i, 2] = sol.pos_ned_m[2]
        if sol.velocity_valid:
            self.vel[i] = sol.vel_ned_mps
        self.acc[i] = (sol.pos_horiz_accuracy_m, sol.pos_vert_accuracy_m)
        if t_s >= self._next_flags_t:
            self._flags = est.status().flags
            self._next_flags_t = t_s + FLAGS_PERIOD_S
        self.flags[i] = self._flags

    def arrays(self, position_aided: bool) -> dict:
        pos, vel = self.pos, self.vel
        if not position_aided:  # attitude-only: no position or velocity to report
            pos = np.full_like(pos, np.nan)
            vel = np.full_like(vel, np.nan)
        return {
            "t_s": self.t, "q_wxyz": self.q, "pos_ned_m": pos, "vel_ned_mps": vel,
            "flags": self.flags, "valid": self.valid, "accuracy_m": self.acc,
            "aid_ratio": self.ratio, "aid_fused": self.fused,
        }
