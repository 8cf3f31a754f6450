"""Column arrays (as both readers extract them) -> the estimator's sample types.

The readers pull per-sensor numpy columns out of a log, already in SI units,
body FRD and NED; the functions here drop rows that cannot be used (non-finite
values, time going backwards), build the frozen samples and say how many rows
they dropped, so each reader reports it the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehicle_sim.replay.logdata import increasing_mask, readonly
from vehicle_sim.samples import (
    BaroSample,
    FlowSample,
    GpsSample,
    ImuSample,
    MagSample,
    RangeSample,
)

#: A flow channel's sign is only overruled on strong evidence: |correlation| with
#: the IMU's rotation at least this, over at least `_SIGN_MIN_SAMPLES` windows.
_SIGN_EVIDENCE = 0.5
_SIGN_MIN_SAMPLES = 50


#: A stream this long whose every reading is identical is a stuck sensor (a real one
#: always shows noise; the real 20150331_83 flight logs its compass offsets, nothing else).
_STUCK_MIN_READINGS = 200
#: Longest step between IMU samples that is still one window (the estimator
#: accepts windows up to 0.1 s); a longer one is a hole in the log.
IMU_GAP_S = 0.1


@dataclass(frozen=True, slots=True)
class Built:
    """Samples of one sensor, with the count of rows that were unusable.

    Attributes:
        samples: the usable samples, in time order.
        dropped: rows left out, whatever the reason.
        backwards: of those, rows whose time repeats or goes back (the rest
            had a missing or non-finite value).
        absent: why a sensor the log names holds nothing usable (every row
            invalid, or every reading zero), or None when it has samples.
        gaps: (last time before, length) of each hole in the stream longer
            than `IMU_GAP_S`, s (IMU only).
    """

    samples: list
    dropped: int
    backwards: int = 0
    absent: str | None = None
    gaps: tuple[tuple[float, float], ...] = ()


def _finite_rows(t_s: np.ndarray, *columns: np.ndarray) -> np.ndarray:
    """Rows whose time and every value are finite (an empty stream has none)."""
    keep = np.isfinite(t_s)
    if t_s.size == 0:
        return keep
    for col in columns:
        keep &= np.all(np.isfinite(np.asarray(col, dtype=float).reshape(t_s.size, -1)), axis=1)
    return keep


def _keep(t_s: np.ndarray, *columns: np.ndarray) -> np.ndarray:
    keep = _finite_rows(t_s, *columns)
    return keep & increasing_mask(np.where(keep, t_s, np.nan))


def _dead(*readings: np.ndarray) -> str | None:
    """"zero" or "the same" when a stream's readings never change (a dead or stuck sensor), else None."""
    if not readings[0].size:
        return None
    if not any(np.any(r) for r in readings):
        return "zero"
    if len(readings[0]) >= _STUCK_MIN_READINGS and all(np.ptp(r, axis=0).max(initial=0.0) == 0.0 for r in readings):
        return "the same"
    return None


def _built(samples: list, t_s: np.ndarray, finite: np.ndarray, what: str, dead: str | None = None) -> Built:
    """Package samples with their drop counts; no samples, or readings that never change, is an absent sensor."""
    dropped = int(t_s.size - len(samples))
    backwards = int(finite.sum() - len(samples))
    if t_s.size and not samples:
        return Built([], dropped, backwards, f"all {t_s.size} {what} rows invalid")
    if samples and dead:
        return Built([], int(t_s.size), backwards, f"every one of its {len(samples)} {what} readings is {dead}")
    return Built(samples, dropped, backwards, None if samples else f"no {what} rows")


def imu(t_s: np.ndarray, dt_s: np.ndarray, gyro_rad_s: np.ndarray, accel_mps2: np.ndarray) -> Built:
    """IMU samples; a window length that is missing or not positive becomes the time step.

    Args:
        t_s: end of each averaging window, s, shape (N,).
        dt_s: window lengths, s, shape (N,) (NaN where unknown).
        gyro_rad_s: mean body rates FRD, rad/s, shape (N, 3).
        accel_mps2: mean specific force FRD, m/s^2, shape (N, 3).
    """
    t_s = np.asarray(t_s, dtype=float)
    keep = _keep(t_s, gyro_rad_s, accel_mps2)
    t = t_s[keep]
    dt = np.asarray(dt_s, dtype=float)[keep]
    steps = np.diff(t)
    nominal = float(np.median(steps)) if steps.size else 0.004
    gap = np.concatenate([[nominal], steps])
    # a step longer than IMU_GAP_S is a hole in the log, not a window: the sample
    # after it stands for one ordinary period
    dt = np.where(np.isfinite(dt) & (dt > 0.0) & (dt < 1.0), dt, np.where(gap <= IMU_GAP_S, gap, nominal))
    gyro = readonly(np.asarray(gyro_rad_s)[keep])
    accel = readonly(np.asarray(accel_mps2)[keep])
    samples = [ImuSample(*row) for row in zip(t.tolist(), dt.tolist(), gyro, accel)]
    zero = "zero" if gyro.size and not np.any(gyro) and not np.any(accel) else None
    built = _built(samples, t_s, _finite_rows(t_s, gyro_rad_s, accel_mps2), "IMU", zero)
    holes = np.flatnonzero(steps > IMU_GAP_S)
    gaps = tuple((float(t[i]), float(steps[i])) for i in holes)
    return Built(built.samples, built.dropped, built.backwards, built.absent, gaps)


def mag(t_s: np.ndarray, field_body_gauss: np.ndarray) -> Built:
    """Magnetometer samples from body-frame fields in gauss, shape (N, 3)."""
    t_s = np.asarray(t_s, dtype=float)
    keep = _keep(t_s, field_body_gauss)
    fields = readonly(np.asarray(field_body_gauss)[keep])
    t = t_s[keep]
    samples = [MagSample(*row) for row in zip(t.tolist(), fields)]
    return _built(samples, t_s, _finite_rows(t_s, field_body_gauss), "magnetometer", _dead(fields))


def baro(t_s: np.ndarray, alt_m: np.ndarray, pressure_pa: np.ndarray, temperature_c: np.ndarray) -> Built:
    """Barometer samples; a missing temperature becomes 25 deg C."""
    t_s = np.asarray(t_s, dtype=float)
    keep = _keep(t_s, alt_m, pressure_pa)
    temp = np.asarray(temperature_c, dtype=float)[keep]
    temp = np.where(np.isfinite(temp), temp, 25.0)
    alt = np.asarray(alt_m, dtype=float)[keep]
    press = np.asarray(pressure_pa, dtype=float)[keep]
    t = t_s[keep]
    samples = [
        BaroSample(*row) for row in zip(t.tolist(), alt.tolist(), press.tolist(), temp.tolist())
    ]
    dead = "zero" if press.size and not np.any(press) else _dead(alt, press)
    return _built(samples, t_s, _finite_rows(t_s, alt_m, pressure_pa), "barometer", dead)


def gps(
    t_s: np.ndarray,
    delay_s: float,
    lat_deg: np.ndarray,
    lon_deg: np.ndarray,
    alt_amsl_m: np.ndarray,
    vel_ned_mps: np.ndarray,
    fix_type: np.ndarray,
    satellites: np.ndarray,
    eph_m: np.ndarray,
    epv_m: np.ndarray,
    sacc_mps: np.ndarray,
) -> Built:
    """GPS samples: arrival at `t_s`, valid `delay_s` earlier (as PX4 EKF2 and EKF3 treat them).

    Args:
        t_s: time the solution reached the flight computer (the log's timestamp), s.
        delay_s: receiver latency (the log's GPS delay parameter), s.
        lat_deg, lon_deg: WGS-84 position, degrees.
        alt_amsl_m: altitude above mean sea level, m.
        vel_ned_mps: velocity NED, m/s, shape (N, 3).
        fix_type: MAVLink GPS_FIX_TYPE.
        satellites: satellites used.
        eph_m, epv_m: position accuracy, m; sacc_mps: speed accuracy, m/s.
            A missing (NaN or negative) accuracy becomes 99, which no quality
            check passes.
    """
    t_s = np.asarray(t_s, dtype=float)
    fix = np.nan_to_num(np.asarray(fix_type, dtype=float), nan=0.0).astype(int)
    has_position = fix >= 2
    lat = np.where(has_position, lat_deg, 0.0)
    lon = np.where(has_position, lon_deg, 0.0)
    alt = np.where(has_position, alt_amsl_m, 0.0)
    vel = np.asarray(vel_ned_mps, dtype=float)
    # a fix without a velocity keeps its position, flagged by an unusable speed accuracy
    no_vel = ~np.all(np.isfinite(vel), axis=1)
    vel = np.where(has_position[:, None] & ~no_vel[:, None], vel, 0.0)
    valid = _finite_rows(t_s, lat, lon, alt) & (np.abs(lat) <= 90.0) & (np.abs(lon) <= 180.0)
    keep = valid & increasing_mask(np.where(valid, t_s, np.nan))
    epoch = t_s - delay_s
    vel = readonly(vel[keep])
    sats = np.nan_to_num(np.asarray(satellites, dtype=float), nan=0.0).astype(int)

    def acc(values: np.ndarray) -> np.ndarray:
        v = np.asarray(values, dtype=float)
        return np.where(np.isfinite(v) & (v >= 0.0), v, 99.0)[keep]

    eph, epv = acc(eph_m), acc(epv_m)
    sacc = acc(np.where(no_vel, np.nan, sacc_mps))
    t, ep = t_s[keep], epoch[keep]
    lat, lon, alt, fix, sats = lat[keep], lon[keep], alt[keep], fix[keep], sats[keep]
    samples = [
        GpsSample(*row)
        for row in zip(
            t.tolist(), ep.tolist(), lat.tolist(), lon.tolist(), alt.tolist(), vel, fix.tolist(),
            sats.tolist(), eph.tolist(), epv.tolist(), sacc.tolist(),
        )
    ]
    zero = not np.any(lat) and not np.any(lon)  # never a position: a receiver that never had a fix
    return _built(samples, t_s, valid, "GPS", "zero" if zero and not np.any(fix >= 2) else None)


def flow(
    t_s: np.ndarray,
    integration_time_s: np.ndarray,
    integrated_flow_rad: np.ndarray,
    integrated_gyro_rad: np.ndarray,
    quality: np.ndarray,
    distance_m: np.ndarray,
) -> Built:
    """Optical-flow samples in the MAVLink OPTICAL_FLOW_RAD convention.

    Args:
        t_s: end of each integration window, s.
        integration_time_s: window lengths, s; rows with none are dropped.
        integrated_flow_rad: flow integrals about x, y, rad, shape (N, 2).
        integrated_gyro_rad: the sensor's gyro integrals, rad, shape (N, 3);
            NaN rows where the sensor has no gyro.
        quality: 0-255.
        distance_m: boresight range, m; NaN or negative when unknown.
    """
    t_s = np.asarray(t_s, dtype=float)
    dt = np.asarray(integration_time_s, dtype=float)
    valid = _finite_rows(t_s, integrated_flow_rad, dt) & (dt > 0.0) & (dt < 1.0)
    keep = valid & increasing_mask(np.where(valid, t_s, np.nan))
    flows = readonly(np.asarray(integrated_flow_rad)[keep])
    gyros = np.asarray(integrated_gyro_rad, dtype=float)[keep]
    has_gyro = np.all(np.isfinite(gyros), axis=1)
    gyros = readonly(np.where(has_gyro[:, None], gyros, 0.0))
    qual = np.clip(np.nan_to_num(np.asarray(quality, dtype=float)[keep]), 0, 255).astype(int)
    dist = np.asarray(distance_m, dtype=float)[keep]
    dist = np.where(np.isfinite(dist) & (dist > 0.0), dist, -1.0)
    t, dt = t_s[keep], dt[keep]
    samples = [
        FlowSample(t_i, dt_i, f_i, g_i if ok else None, q_i, d_i)
        for t_i, dt_i, f_i, g_i, ok, q_i, d_i in zip(
            t.tolist(), dt.tolist(), flows, gyros, has_gyro.tolist(), qual.tolist(), dist.tolist()
        )
    ]
    return _built(samples, t_s, valid, "optical-flow")


def range_finder(
    t_s: np.ndarray,
    distance_m: np.ndarray,
    min_distance_m: np.ndarray,
    max_distance_m: np.ndarray,
    signal_ok: np.ndarray,
) -> Built:
    """Range-finder samples; valid when in [min, max] and the signal is usable."""
    t_s = np.asarray(t_s, dtype=float)
    keep = _keep(t_s)
    d = np.asarray(distance_m, dtype=float)[keep]
    lo = np.nan_to_num(np.asarray(min_distance_m, dtype=float)[keep], nan=0.0)
    hi = np.nan_to_num(np.asarray(max_distance_m, dtype=float)[keep], nan=np.inf)
    ok = np.asarray(signal_ok, dtype=bool)[keep]
    valid = ok & np.isfinite(d) & (d >= lo) & (d <= hi)
    d = np.where(np.isfinite(d), d, -1.0)
    hi = np.where(np.isfinite(hi), hi, 1e9)
    t = t_s[keep]
    samples = [
        RangeSample(*row)
        for row in zip(t.tolist(), d.tolist(), lo.tolist(), hi.tolist(), valid.tolist())
    ]
    return _built(samples, t_s, _finite_rows(t_s), "range-finder")


def flow_sign_vs_imu(
    flow_t_s: np.ndarray,
    flow_dt_s: np.ndarray,
    integrated: np.ndarray,
    imu_t_s: np.ndarray,
    imu_gyro_rad_s: np.ndarray,
) -> np.ndarray:
    """Sign of each flow channel relative to the IMU's own rotation over the same window.

    In the MAVLink convention a right-handed body rotation about x gives a
    positive x flow (and a positive gyro integral), so during rotation the
    integrals track ``gyro * dt`` with positive correlation; translation adds
    flow uncorrelated with it. A log whose driver used the opposite convention
    shows a clear negative correlation.

    Args:
        flow_t_s, flow_dt_s: window ends and lengths, s, shape (N,).
        integrated: the channels to test, shape (N, k) with k = 2 or 3, rad.
        imu_t_s, imu_gyro_rad_s: the IMU history, s and rad/s FRD, (M,), (M, 3).

    Returns:
        +1, -1 per channel, or 0 where the log gives no clear evidence, shape (k,).
    """
    k = integrated.shape[1]
    signs = np.zeros(k)
    if flow_t_s.size < _SIGN_MIN_SAMPLES or imu_t_s.size < _SIGN_MIN_SAMPLES:
        return signs
    rotation = np.column_stack(
        [np.interp(flow_t_s, imu_t_s, imu_gyro_rad_s[:, j]) * flow_dt_s for j in range(k)]
    )
    for j in range(k):
        a, b = integrated[:, j], rotation[:, j]
        ok = np.isfinite(a) & np.isfinite(b)
        if ok.sum() < _SIGN_MIN_SAMPLES or np.std(a[ok]) == 0.0 or np.std(b[ok]) == 0.0:
            continue
        r = float(np.corrcoef(a[ok], b[ok])[0, 1])
        if abs(r) >= _SIGN_EVIDENCE:
            signs[j] = np.sign(r)
    return signs
