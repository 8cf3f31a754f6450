"""What a flight log holds once read: sensor samples, the onboard estimate, parameters.

Both readers (`ulog`, `dataflash`) return a `LogData`; everything downstream
(the replay, the metrics, the CSV) sees only this. Times are seconds on the
log's own clock (ULog ``timestamp`` / DataFlash ``TimeUS`` divided by 1e6).
"""

from __future__ import annotations

import datetime as dt
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

from vehicle_sim.samples import GpsSample, ImuSample, Sample

#: PX4's EKF2_GPS_DELAY default, used when a log carries no GPS delay parameter.
DEFAULT_GPS_DELAY_S = 0.110

#: ISA sea-level pressure, Pa (PX4 SENS_BARO_QNH default 1013.25 hPa).
ISA_SEA_LEVEL_PA = 101325.0
_ISA_T0_K = 288.15
_ISA_LAPSE_K_PER_M = 0.0065
_ISA_EXPONENT = 0.190263  # R * L / (g * M) for dry air


class LogReadError(Exception):
    """A log that cannot be replayed; the message says what is wrong or missing."""


class NothingToEstimate(LogReadError):
    """A readable log from which nothing at all can be estimated (no usable IMU data)."""


@dataclass(frozen=True, slots=True)
class OnboardEstimate:
    """The autopilot's own estimate as logged, on the attitude topic's time base.

    Attributes:
        t_s: sample times, s, shape (N,), increasing.
        q_wxyz: attitude body FRD -> NED, scalar first, shape (N, 4); NaN rows
            where the log has no attitude.
        pos_ned_m: position NED about the autopilot's own origin, m, shape (N, 3);
            NaN where the autopilot reported it invalid or did not log it.
        vel_ned_mps: velocity NED, m/s, shape (N, 3); NaN likewise.
        source: the topics / messages these came from, e.g.
            ``"vehicle_attitude+vehicle_local_position"``; empty when absent.
        reference: which onboard estimator that is, e.g. ``"EKF2"``,
            ``"EKF1 (EKF)"``, ``"ATT (DCM)"``; empty when absent.
    """

    t_s: np.ndarray
    q_wxyz: np.ndarray
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    source: str = ""
    reference: str = ""

    @property
    def empty(self) -> bool:
        """True when the log holds no onboard estimate at all."""
        return self.t_s.size == 0


def empty_onboard() -> OnboardEstimate:
    """An `OnboardEstimate` with no rows (the log has no estimator output)."""
    return OnboardEstimate(
        np.zeros(0), np.zeros((0, 4)), np.zeros((0, 3)), np.zeros((0, 3)), ""
    )


@dataclass(frozen=True, slots=True)
class LogData:
    """A flight log converted to the estimator's sample types.

    Attributes:
        path: the file read.
        log_format: ``"ulog"`` or ``"dataflash"``.
        samples: every sensor sample, ordered by ``t_s`` (ties: IMU first).
        onboard: the autopilot's own estimate, for comparison.
        params: the log's parameters, name -> value (initial values).
        gps_delay_s: GPS latency applied to the GPS samples (``t_s - t_pps_s``
            beyond any latency the log itself records), s.
        gps_delay_source: where `gps_delay_s` came from: a parameter name,
            ``"override"`` or ``"default"``.
        first_fix: the first GPS sample with a 3D fix, or None.
        sources: sensor kind (``"imu"``, ``"mag"``, ``"baro"``, ``"gps"``,
            ``"flow"``, ``"range"``) -> the topic or message it was read from.
        absent: sensor kind -> why the replay has none of it (``"not in the
            log"``, or the stream and why none of its rows is usable); only
            the expected sensors (`EXPECTED_SENSORS`) and streams the log
            names but leaves empty are listed.
        warnings: things the reader worked around (truncated tail, dropped
            out-of-order samples, sign conventions fixed), one line each.
        utc_date: the flight's UTC date from GPS time, or None.
        second_opinion: another onboard attitude to compare with (ArduPilot's
            DCM ``ATT`` when the EKF is the reference), or None.
        gps_accuracy: how the GPS samples' eph / epv / sAcc were made when the
            receiver reports none (empty when it does); the replay then makes
            no accuracy check on them, as the autopilot does not.
    """

    path: str
    log_format: str
    samples: tuple[Sample, ...]
    onboard: OnboardEstimate
    params: Mapping[str, float]
    gps_delay_s: float
    gps_delay_source: str
    first_fix: GpsSample | None
    sources: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    absent: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    warnings: tuple[str, ...] = ()
    utc_date: dt.date | None = None
    second_opinion: OnboardEstimate | None = None
    gps_accuracy: str = ""

    @property
    def imu_span_s(self) -> tuple[float, float]:
        """(first, last) IMU sample time, s."""
        times = [s.t_s for s in self.samples if isinstance(s, ImuSample)]
        return times[0], times[-1]

    def count(self, kind: type) -> int:
        """Number of samples of one type (e.g. ``count(GpsSample)``)."""
        return sum(1 for s in self.samples if isinstance(s, kind))


def freeze_params(params: Mapping[str, object]) -> Mapping[str, float]:
    """A read-only copy of a parameter table, numeric values only (corrupt entries dropped)."""
    return MappingProxyType(
        {
            str(k): float(v)
            for k, v in params.items()
            if isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
        }
    )


def gps_delay_from_params(
    params: Mapping[str, float], names: Sequence[str], override_ms: float | None
) -> tuple[float, str]:
    """Pick the GPS delay: the override, else the first parameter present, else 110 ms.

    Args:
        params: the log's parameters.
        names: parameter names holding the delay in ms, in order of preference.
        override_ms: the user's ``--gps-delay-ms``, or None.

    Returns:
        (delay_s, source) where source names the parameter, ``"override"`` or
        ``"default"``.

    Raises:
        LogReadError: the override is negative or not finite.
    """
    if override_ms is not None:
        if not np.isfinite(override_ms) or override_ms < 0.0:
            raise LogReadError(f"--gps-delay-ms must be a finite value >= 0, got {override_ms}")
        return override_ms / 1000.0, "override"
    for name in names:
        value = params.get(name)
        if value is not None and np.isfinite(value) and 0.0 <= value < 1000.0:
            return float(value) / 1000.0, name
    return DEFAULT_GPS_DELAY_S, "default"


def pressure_to_alt_m(pressure_pa: np.ndarray, qnh_pa: float = ISA_SEA_LEVEL_PA) -> np.ndarray:
    """ISA pressure altitude (troposphere), as PX4 computes ``baro_alt_meter``.

    Args:
        pressure_pa: static pressure, Pa.
        qnh_pa: sea-level reference pressure, Pa.

    Returns:
        Altitude above the reference, m.
    """
    ratio = np.asarray(pressure_pa, dtype=float) / qnh_pa
    return _ISA_T0_K / _ISA_LAPSE_K_PER_M * (1.0 - np.power(ratio, _ISA_EXPONENT))


def alt_to_pressure_pa(alt_m: np.ndarray, qnh_pa: float = ISA_SEA_LEVEL_PA) -> np.ndarray:
    """Inverse of `pressure_to_alt_m`: the ISA static pressure at an altitude, Pa."""
    base = 1.0 - np.asarray(alt_m, dtype=float) * _ISA_LAPSE_K_PER_M / _ISA_T0_K
    return qnh_pa * np.power(base, 1.0 / _ISA_EXPONENT)


def euler_to_q_wxyz(roll_rad: np.ndarray, pitch_rad: np.ndarray, yaw_rad: np.ndarray) -> np.ndarray:
    """Aerospace ZYX Euler angles to a body FRD -> NED quaternion, scalar first.

    Args:
        roll_rad, pitch_rad, yaw_rad: Euler angles, rad, shape (N,).

    Returns:
        Unit quaternions ``q = q_z(yaw) q_y(pitch) q_x(roll)``, shape (N, 4),
        with ``q_w >= 0``.
    """
    cr, sr = np.cos(0.5 * roll_rad), np.sin(0.5 * roll_rad)
    cp, sp = np.cos(0.5 * pitch_rad), np.sin(0.5 * pitch_rad)
    cy, sy = np.cos(0.5 * yaw_rad), np.sin(0.5 * yaw_rad)
    q = np.column_stack(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )
    return np.where(q[:, :1] < 0.0, -q, q)


def readonly(array: np.ndarray) -> np.ndarray:
    """A float64 copy of `array` that cannot be written (rows of it stay read-only)."""
    out = np.array(array, dtype=float)
    out.flags.writeable = False
    return out


def increasing_mask(t_s: np.ndarray) -> np.ndarray:
    """Mask keeping the samples whose time is finite and later than every earlier one."""
    t = np.asarray(t_s, dtype=float)
    finite = np.isfinite(t)
    running_max = np.maximum.accumulate(np.where(finite, t, -np.inf))
    keep = finite.copy()
    keep[1:] &= t[1:] > running_max[:-1]
    return keep


def order_samples(streams: Sequence[Sequence[Sample]]) -> tuple[Sample, ...]:
    """Merge per-sensor sample lists into one tuple ordered by ``t_s``.

    Args:
        streams: one list per sensor; the first list wins ties (put the IMU first).

    Returns:
        All samples, stably sorted by time.
    """
    times = np.concatenate([np.fromiter((s.t_s for s in st), float, len(st)) for st in streams])
    ranks = np.concatenate([np.full(len(st), i) for i, st in enumerate(streams)])
    flat = [s for st in streams for s in st]
    order = np.lexsort((np.arange(len(flat)), ranks, times))
    return tuple(flat[i] for i in order)


def interp_columns(t_s: np.ndarray, tp_s: np.ndarray, values: np.ndarray, max_gap_s: float = 1.0) -> np.ndarray:
    """Linearly interpolate each column of `values` (sampled at `tp_s`) at `t_s`.

    NaN outside the data, where a neighbour is NaN, or across gaps longer
    than `max_gap_s`.

    Args:
        t_s: query times, s, shape (N,).
        tp_s: sample times, increasing, s, shape (M,).
        values: samples, shape (M, k).
        max_gap_s: longest gap interpolated across, s.

    Returns:
        Interpolated values, shape (N, k).
    """
    out = np.full((t_s.size, values.shape[1]), np.nan)
    if tp_s.size < 2:
        return out
    idx = np.clip(np.searchsorted(tp_s, t_s), 1, tp_s.size - 1)
    t0, t1 = tp_s[idx - 1], tp_s[idx]
    span = np.where(t1 > t0, t1 - t0, 1.0)
    w = np.clip((t_s - t0) / span, 0.0, 1.0)[:, None]
    inside = (t_s >= tp_s[0]) & (t_s <= tp_s[-1]) & (t1 - t0 <= max_gap_s)
    v = values[idx - 1] * (1.0 - w) + values[idx] * w
    out[inside] = v[inside]
    return out


def geodetic_to_ned_m(
    lat_deg: np.ndarray, lon_deg: np.ndarray, alt_m: np.ndarray,
    lat0_deg: float, lon0_deg: float, alt0_m: float,
) -> np.ndarray:
    """WGS-84 geodetic positions to NED about an origin, m, shape (N, 3); NaN for a bad origin."""
    from vehicle_sim import geodesy

    try:
        origin = geodesy.Home(float(lat0_deg), float(lon0_deg), float(alt0_m))
    except ValueError:  # a corrupt log's origin: nothing to compare against
        return np.full((np.size(lat_deg), 3), np.nan)
    return np.atleast_2d(geodesy.geodetic_to_ned(lat_deg, lon_deg, alt_m, origin))


def onboard_estimate(
    t_att_s: np.ndarray | None, q_wxyz: np.ndarray | None,
    t_pos_s: np.ndarray | None, pos_ned_m: np.ndarray | None, vel_ned_mps: np.ndarray | None,
    source: str,
    reference: str = "",
) -> OnboardEstimate:
    """Put a log's attitude and position streams on one time base (the attitude's).

    Args:
        t_att_s, q_wxyz: attitude times (s) and quaternions (N, 4), or None.
        t_pos_s, pos_ned_m, vel_ned_mps: position/velocity times (s) and
            values (M, 3), or None.
        source: the topics / messages they came from.
        reference: which onboard estimator that is (`OnboardEstimate.reference`).

    Returns:
        The estimate; position and velocity interpolated at the attitude times
        (the position times when there is no attitude).
    """
    if q_wxyz is None and pos_ned_m is None:
        return empty_onboard()
    if q_wxyz is None:
        t_att_s, q_wxyz = t_pos_s, np.full((t_pos_s.size, 4), np.nan)
    keep = increasing_mask(t_att_s)
    t, q = t_att_s[keep], q_wxyz[keep]
    if pos_ned_m is None:
        nan = np.full((t.size, 3), np.nan)
        return OnboardEstimate(t, q, nan, nan.copy(), source, reference)
    keep_p = increasing_mask(t_pos_s)
    pos = interp_columns(t, t_pos_s[keep_p], pos_ned_m[keep_p])
    vel = interp_columns(t, t_pos_s[keep_p], vel_ned_mps[keep_p])
    return OnboardEstimate(t, q, pos, vel, source, reference)


#: Order of the sensor kinds in `LogData.sources` and in tie-breaking.
SENSOR_KINDS = ("imu", "mag", "baro", "gps", "flow", "range")
#: An IMU hole longer than this and the filter's state is no longer the vehicle's: the
#: replay starts a fresh estimator (and baseline) after it, s.
RESTART_AFTER_GAP_S = 1.0
#: Sensors a flight log normally has: their absence is worth a line (flow and range are extras).
EXPECTED_SENSORS = ("imu", "mag", "baro", "gps")


def assemble(
    path, log_format: str, built: Mapping, onboard: OnboardEstimate, params: Mapping[str, float],
    gps_delay_s: float, gps_delay_source: str, sources: Mapping[str, str], warnings: list[str],
    utc_date: dt.date | None = None,
    second_opinion: OnboardEstimate | None = None,
    gps_accuracy: str = "",
) -> LogData:
    """Build the `LogData` both readers return from their per-sensor samples.

    Args:
        path: the file read.
        log_format: ``"ulog"`` or ``"dataflash"``.
        built: sensor kind -> `build.Built` (or None when the log lacks it).
        onboard: the onboard estimate.
        params: parameters, name -> value.
        gps_delay_s, gps_delay_source: as chosen by `gps_delay_from_params`.
        sources: sensor kind -> topic / message read.
        warnings: the reader's notes; dropped-row counts are appended here.
        utc_date: the flight's UTC date, or None.
        second_opinion, gps_accuracy: as in `LogData`.
    """
    streams, absent = [], {}
    sources = dict(sources)
    for kind in SENSOR_KINDS:
        b = built.get(kind)
        if b is None:
            if kind in EXPECTED_SENSORS:
                absent[kind] = "not in the log"
            continue
        if b.absent is not None:
            absent[kind] = f"{sources.pop(kind, kind)}: {b.absent}"
            continue
        invalid = b.dropped - b.backwards
        if b.backwards:
            warnings.append(f"{kind}: dropped {b.backwards} rows with a duplicated or backwards timestamp")
        if invalid:
            warnings.append(f"{kind}: dropped {invalid} rows with a missing or invalid value")
        if b.gaps:
            longest = sorted(b.gaps, key=lambda g: -g[1])[:3]
            warnings.append(
                f"{kind}: {len(b.gaps)} holes in the data, longest "
                + ", ".join(f"{length:.1f} s after {t:.1f} s" for t, length in longest)
                + f"; the replay restarts the filter after any longer than {RESTART_AFTER_GAP_S:g} s"
            )
        streams.append(b.samples)
    gps = built.get("gps") if "gps" not in absent else None
    first_fix = next((g for g in gps.samples if g.fix_type >= 3), None) if gps else None
    return LogData(
        path=str(path),
        log_format=log_format,
        samples=order_samples(streams),
        onboard=onboard,
        params=freeze_params(params),
        gps_delay_s=gps_delay_s,
        gps_delay_source=gps_delay_source,
        first_fix=first_fix,
        sources=MappingProxyType({k: sources[k] for k in SENSOR_KINDS if k in sources}),
        absent=MappingProxyType(absent),
        warnings=tuple(warnings),
        utc_date=utc_date,
        second_opinion=second_opinion,
        gps_accuracy=gps_accuracy if gps is not None else "",
    )


_GPS_EPOCH = dt.date(1980, 1, 6)
_UNIX_EPOCH = dt.date(1970, 1, 1)
_FIRST_PLAUSIBLE_DATE = dt.date(2000, 1, 1)


def date_from_unix_us(time_utc_us: np.ndarray) -> dt.date | None:
    """The UTC date of the first plausible (>= 2000) Unix time in microseconds, or None."""
    for t in np.asarray(time_utc_us, dtype=float):
        if np.isfinite(t) and t > 0:
            date = _UNIX_EPOCH + dt.timedelta(days=int(t // 86_400e6))
            if _FIRST_PLAUSIBLE_DATE <= date <= dt.date(2100, 1, 1):
                return date
    return None


def date_from_gps_week(week: np.ndarray, week_ms: np.ndarray) -> dt.date | None:
    """The UTC date of the first GPS week / time-of-week pair that is set, or None."""
    for w, ms in zip(np.asarray(week, dtype=float), np.asarray(week_ms, dtype=float)):
        if np.isfinite(w) and np.isfinite(ms) and w > 0:
            date = _GPS_EPOCH + dt.timedelta(days=int(w) * 7 + int(ms // 86_400_000))
            if _FIRST_PLAUSIBLE_DATE <= date <= dt.date(2100, 1, 1):
                return date
    return None
