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

from vehicle_sim.nav import state as st
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.estimator import position_accuracy_m, solution_validity
from vehicle_sim.replay.logdata import RESTART_AFTER_GAP_S, LogData, LogReadError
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
        restarts: fresh estimators started after holes in the IMU data
            (`logdata.RESTART_AFTER_GAP_S`); positions stay about the first origin.
        position_aided: False when nothing could aid position (attitude-only run).
        wall_s: wall-clock time spent in the estimator, s.
        heading_known: per row, the yaw is an estimate (False before alignment and, after a
            tilt-only alignment without a compass, until the heading from GPS velocity), shape
            (N,); None: wherever there is an attitude.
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
    restarts: int
    position_aided: bool
    wall_s: float
    heading_known: np.ndarray | None = None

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


def nav_config(log: LogData, base: NavConfig | None = None) -> NavConfig:
    """The estimator configuration for this log: `base` (a noise profile's; default
    `NavConfig()`) with the declination at its first fix, on its date, and, when
    the receiver reports no accuracy, no accuracy check on the figures the reader
    gave its fixes (the autopilot makes none either; see `LogData.gps_accuracy`)."""
    from vehicle_sim import geodesy

    cfg = base if base is not None else NavConfig()
    date = log.utc_date or cfg.field_date
    declination_rad = 0.0
    fix = log.first_fix
    if fix is not None:
        field = geodesy.magnetic_field(fix.lat_deg, fix.lon_deg, fix.alt_amsl_m, date)
        declination_rad = math.radians(field.declination_deg)
    cfg = dataclasses.replace(cfg, declination_default_rad=declination_rad, field_date=date)
    if log.gps_accuracy:
        fixes = [s for s in log.samples if isinstance(s, GpsSample)]
        cfg = dataclasses.replace(
            cfg,
            gps_max_eph_m=max([cfg.gps_max_eph_m, *(g.eph_m for g in fixes)]),
            gps_max_sacc_mps=max([cfg.gps_max_sacc_mps, *(g.sacc_mps for g in fixes)]),
        )
    return cfg


#: Log time the untimed warm-up replays, s: alignment plus every source's first fusions.
WARMUP_LOG_S = 20.0
_warm: set[tuple[str, str]] = set()


def warm_up(log: LogData, estimator: str = "srcdkf", attitude: str = "error15") -> None:
    """Replay a short stretch of the log untimed, once per filter kind and process.

    numba compiles a kernel on its first call (tens of seconds on a fresh install):
    without this the first run's ``x_realtime`` counted the compilation (0.6 for the
    EKF where it runs at 40x). The stretch starts 5 s before the first GPS fix, so the
    filter aligns and fuses GPS, magnetometer and baro (flow and range if logged).
    """
    if (estimator, attitude) in _warm:
        return
    start = log.imu_span_s[0] if log.first_fix is None else max(log.imu_span_s[0], log.first_fix.t_s - 5.0)
    try:
        replay(log, estimator, attitude, start, start + WARMUP_LOG_S)
    except LogReadError:  # no IMU in that stretch: the timed run compiles, nothing worse
        return
    _warm.add((estimator, attitude))


def replay(
    log: LogData,
    estimator: str = "srcdkf",
    attitude: str = "error15",
    t_from_s: float | None = None,
    t_to_s: float | None = None,
    config: NavConfig | None = None,
) -> ReplayResult:
    """Run one estimator over the log and record a row per IMU sample.

    Args:
        log: the log, as read by `formats.read_log`.
        estimator: "srcdkf" or "ekf".
        attitude: "error15" or "additive16" (the EKF has error15 only).
        t_from_s, t_to_s: window on the log's clock, s (None: whole log).
        config: the `NavConfig` to run (`tuning.tune`); None: `nav_config(log)`.

    Returns:
        The estimate history and per-source aiding statistics.

    Raises:
        LogReadError: the window holds no IMU data.
        ValueError: an unknown estimator / attitude combination.
    """
    from vehicle_sim.nav.estimator import Estimator

    samples = window(log, t_from_s, t_to_s)
    cfg = config if config is not None else nav_config(log)
    est = Estimator(kind=estimator, attitude=attitude, config=cfg)
    rec = _Recorder(np.array([s.t_s for s in samples if type(s) is ImuSample]), cfg.valid_timeout_s)
    events = _EventLog()
    clock, record = time.perf_counter, rec.row
    imu_sources = _OWN_SOURCES[ImuSample]
    wall = 0.0
    retired: list = []  # estimators a hole in the IMU data ended
    first_origin = None
    offset = _NO_OFFSET  # the current estimator's origin in the first one's NED frame
    last_imu_t = None
    for s in samples:
        is_imu = type(s) is ImuSample
        if last_imu_t is not None and s.t_s - last_imu_t > RESTART_AFTER_GAP_S:
            # the IMU stopped for longer than the filter can coast: start again, as after a reboot
            retired.append(est)
            first_origin = first_origin or est.origin
            est = Estimator(kind=estimator, attitude=attitude, config=cfg)
            offset, last_imu_t = None, None
        sources = _OWN_SOURCES[type(s)]
        aid = est.aid
        before = [aid[name] for name in sources]
        t0 = clock()
        est.handle(s)
        wall += clock() - t0
        for name, old in zip(sources, before):
            status = aid[name]
            if status is not old and (status.fused or status.rejected):
                events.add(name, s.t_s, status.max_ratio, status.fused, rec.i)
        if is_imu:
            last_imu_t = s.t_s
            if offset is None and est.origin is not None:
                offset = _origin_offset_m(est.origin, first_origin)
            record(est, _NO_OFFSET if offset is None else offset)
    position_aided = bool(events.rows["gps_p"] or events.rows["flow"])
    ratio, fused = events.held(rec.n)
    origin = first_origin or est.origin
    refused: dict[str, int] = {}
    for e in (*retired, est):
        for reason, n in e.refused.items():
            refused[reason] = refused.get(reason, 0) + n
    return ReplayResult(
        estimator=estimator,
        attitude=attitude,
        **rec.arrays(position_aided),
        aid_ratio=ratio,
        aid_fused=fused,
        events=MappingProxyType({k: _events(v) for k, v in events.rows.items()}),
        origin=(origin.lat_deg, origin.lon_deg, origin.alt_amsl_m) if origin else None,
        fused=MappingProxyType({k: sum(1 for e in v if e[2]) for k, v in events.rows.items()}),
        rejected=MappingProxyType({k: sum(1 for e in v if not e[2]) for k, v in events.rows.items()}),
        refused=MappingProxyType(refused),
        resets=sum(e.resets for e in (*retired, est)),
        restarts=len(retired),
        position_aided=position_aided,
        wall_s=wall,
    )


_NO_OFFSET = np.zeros(3)


def _origin_offset_m(origin, first_origin) -> np.ndarray:
    """Where a restarted estimator's origin lies in the first estimator's NED frame, m."""
    from vehicle_sim import geodesy

    if first_origin is None:
        return _NO_OFFSET
    return np.asarray(geodesy.geodetic_to_ned(origin.lat_deg, origin.lon_deg, origin.alt_amsl_m, first_origin),
                      dtype=float).reshape(3)


def _events(rows: list[tuple[float, float, bool, int]]) -> AidEvents:
    if not rows:
        return AidEvents(np.zeros(0), np.zeros(0), np.zeros(0, dtype=bool))
    t, ratio, fused, _ = zip(*rows)
    return AidEvents(np.array(t), np.array(ratio), np.array(fused, dtype=bool))


class _EventLog:
    """Every gated measurement, with the row it happened before (for the held columns)."""

    def __init__(self) -> None:
        self.rows: dict[str, list[tuple[float, float, bool, int]]] = {k: [] for k in AID_SOURCES}

    def add(self, name: str, t_s: float, ratio: float, fused: bool, row: int) -> None:
        """One gated measurement of `name`, seen before row `row` was recorded."""
        self.rows[name].append((t_s, ratio, fused, row))

    def held(self, n: int) -> tuple[np.ndarray, np.ndarray]:
        """Each source's latest (test ratio, fused 0/1) at every row, NaN before its first; (n, S) each."""
        ratio = np.full((n, len(AID_SOURCES)), np.nan)
        fused = np.full((n, len(AID_SOURCES)), np.nan)
        rows = np.arange(n)
        for col, name in enumerate(AID_SOURCES):
            ev = self.rows[name]
            if not ev:
                continue
            _, r, f, at = zip(*ev)
            # an event seen before row k was recorded shows from row k on, until the next one
            last = np.searchsorted(np.array(at), rows, side="right") - 1
            seen = last >= 0
            ratio[seen, col] = np.array(r)[last[seen]]
            fused[seen, col] = np.where(np.array(f), 1.0, 0.0)[last[seen]]
        return ratio, fused


class _Recorder:
    """Row storage, one row per IMU sample, filled in chunks from the estimator's raw state.

    Building an ``Estimator.solution()`` per row costs more than the rest of the
    replay layer together, so a row keeps only what the solution is made of
    (the state vector, the position variances, the times the aiding sources
    last fused, the fault flags); every `_CHUNK_ROWS` rows `_flush` turns them
    into the solution's values, column at once, with the solution's own
    arithmetic (`tests/replay/test_run.py` holds the two equal row by row).
    """

    _CHUNK_ROWS = 4096

    def __init__(self, t_s: np.ndarray, valid_timeout_s: float) -> None:
        n = t_s.size
        self.n = n
        self.i = 0
        self._valid_timeout_s = valid_timeout_s
        self._next_flags_t = -np.inf
        self._pending: list = []  # one per row from `_done`: raw state tuple, or None before alignment
        self._done = 0
        self._flag_rows: list[int] = []
        self._flag_values: list[int] = []
        self.t = t_s
        self._t = t_s.tolist()
        self.q = np.full((n, 4), np.nan)
        self.pos = np.full((n, 3), np.nan)
        self.vel = np.full((n, 3), np.nan)
        self.valid = np.zeros((n, len(VALID_FLAGS)), dtype=bool)
        self.acc = np.full((n, 2), np.nan)
        self.aligned = np.zeros(n, dtype=bool)
        self.heading = np.zeros(n, dtype=bool)

    def row(self, est, pos_offset_m: np.ndarray) -> None:
        """Record the estimate after the IMU sample of row `i`; its origin is `pos_offset_m` from the first."""
        i = self.i
        self.i += 1
        f = est.filt
        if f is None:  # not aligned yet
            self._pending.append(None)
        else:
            self.heading[i] = not est.awaiting_heading
            aid = est.aid
            self._pending.append((
                f.x.copy(), est.pos_variances_m2(), est.t_s, est.fault_flags, aid["gps_p"].t_last_fuse_s,
                aid["gps_v"].t_last_fuse_s, aid["flow"].t_last_fuse_s, aid["baro"].t_last_fuse_s, pos_offset_m,
            ))
            t_s = self._t[i]
            if t_s >= self._next_flags_t:
                self._flag_rows.append(i)
                self._flag_values.append(est.status().flags)
                self._next_flags_t = t_s + FLAGS_PERIOD_S
        if len(self._pending) >= self._CHUNK_ROWS:
            self._flush()

    def _flush(self) -> None:
        rows = [self._done + k for k, r in enumerate(self._pending) if r is not None]
        raw = [r for r in self._pending if r is not None]
        self._done += len(self._pending)
        self._pending = []
        if not raw:
            return
        xs, pvs, t_s, faults, t_gps_p, t_gps_v, t_flow, t_baro, offsets = zip(*raw)
        x = np.array(xs)
        pv = np.array(pvs)
        t = np.array(t_s)
        # Estimator.solution(): q normalised by ins.norm (sqrt of the dot), a row at a time
        norms = np.array([math.sqrt(q.dot(q)) for q in (xi[st.QUAT] for xi in xs)])
        age_p, age_v, age_f, age_b = (t - np.array(tl) for tl in (t_gps_p, t_gps_v, t_flow, t_baro))
        valid = np.column_stack(solution_validity(np.array(faults), age_p, age_v, age_f, age_b, self._valid_timeout_s))
        self.aligned[rows] = True
        self.q[rows] = x[:, st.QUAT] / norms[:, None]
        self.valid[rows] = valid
        pos, vel = x[:, st.POS] + np.array(offsets), x[:, st.VEL]
        self.pos[rows, :2] = np.where(valid[:, 2:3], pos[:, :2], np.nan)
        self.pos[rows, 2] = np.where(valid[:, 3], pos[:, 2], np.nan)
        self.vel[rows] = np.where(valid[:, 1:2], vel, np.nan)
        self.acc[rows] = np.column_stack(position_accuracy_m(pv))

    def arrays(self, position_aided: bool) -> dict:
        self._flush()
        # ESTIMATOR_STATUS flags: each sample held until the next, 0 before alignment
        flags = np.zeros(self.n, dtype=np.int64)
        if self._flag_rows:
            last = np.searchsorted(np.array(self._flag_rows), np.arange(self.n), side="right") - 1
            held = np.array(self._flag_values, dtype=np.int64)[np.maximum(last, 0)]
            flags = np.where(self.aligned & (last >= 0), held, 0)
        pos, vel = self.pos, self.vel
        if not position_aided:  # attitude-only: no position or velocity to report
            pos = np.full_like(pos, np.nan)
            vel = np.full_like(vel, np.nan)
        return {
            "t_s": self.t, "q_wxyz": self.q, "pos_ned_m": pos, "vel_ned_mps": vel,
            "flags": flags, "valid": self.valid, "accuracy_m": self.acc, "heading_known": self.heading,
        }
