"""PX4 ULog -> `LogData`, with pyulog (the only module that imports it).

Topic and field variants handled, newest first where a log may hold several:

- IMU: ``sensor_combined`` (``gyro_rad`` or ``gyro_rad_s``; ``gyro_integral_dt``
  in us (integer, v1.8+) or s (float, older); ``accelerometer_m_s2``), else
  ``vehicle_imu`` (delta angle / delta velocity).
- Magnetometer: ``vehicle_magnetometer``, else ``sensor_mag``, else the
  ``magnetometer_ga`` columns of an old ``sensor_combined``.
- Barometer: ``vehicle_air_data``, else ``sensor_baro`` (Pa, or hPa in old
  logs), else the ``baro_alt_meter`` columns of an old ``sensor_combined``.
- GPS: ``vehicle_gps_position``, else ``sensor_gps``; ``latitude_deg`` /
  ``longitude_deg`` / ``altitude_msl_m`` floats or ``lat`` / ``lon`` in 1e-7
  degrees and ``alt`` in mm.
- Flow: ``vehicle_optical_flow``, ``sensor_optical_flow`` or the old
  ``optical_flow``; range: ``distance_sensor`` (downward facing).
- Onboard estimate: ``vehicle_attitude``, ``vehicle_local_position`` (else
  ``vehicle_global_position`` about its first fix).

Each sample uses ``timestamp_sample`` where the topic has a non-zero one, else
``timestamp``; a GPS sample arrives at ``timestamp`` and is valid
``EKF2_GPS_DELAY`` before it, as EKF2 treats it.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import numpy as np

from vehicle_sim.files import MAX_LOG_BYTES, UnreadableFile, read_bytes
from vehicle_sim.replay import build
from vehicle_sim.replay.logdata import (
    LogData,
    LogReadError,
    NothingToEstimate,
    OnboardEstimate,
    alt_to_pressure_pa,
    assemble,
    date_from_unix_us,
    geodetic_to_ned_m,
    gps_delay_from_params,
    increasing_mask,
    onboard_estimate,
    pressure_to_alt_m,
)

_HEADER_BYTES = 16
_MSG_HEADER_BYTES = 3
_RELATIVE_TIMESTAMP_INVALID = 2147483647
_ROTATION_DOWNWARD_FACING = 25
_TOPICS = (
    "sensor_combined", "vehicle_imu", "vehicle_magnetometer", "sensor_mag",
    "vehicle_air_data", "sensor_baro", "vehicle_gps_position", "sensor_gps",
    "vehicle_optical_flow", "sensor_optical_flow", "optical_flow", "distance_sensor",
    "vehicle_attitude", "vehicle_local_position", "vehicle_global_position",
)

Columns = dict[str, np.ndarray]


def read_ulog(path: str | Path, gps_delay_ms: float | None = None) -> LogData:
    """Read a PX4 ULog file.

    Args:
        path: the .ulg file.
        gps_delay_ms: GPS latency override; None uses ``EKF2_GPS_DELAY`` from
            the log, else 110 ms.

    Returns:
        The log's samples, onboard estimate and parameters.

    Raises:
        LogReadError: the file is not a readable ULog, is cut before any
            data, or holds no IMU data.
    """
    path = Path(path)
    warnings: list[str] = []
    try:
        blob = read_bytes(path, MAX_LOG_BYTES)
    except OSError as exc:
        raise LogReadError(f"{path}: cannot read the file ({exc.strerror})") from None
    except UnreadableFile as exc:
        raise LogReadError(str(exc)) from None
    if len(blob) < _HEADER_BYTES:
        raise LogReadError(
            f"{path.name}: truncated ULog: {len(blob)} bytes, shorter than its 16-byte header"
        )
    ulog = _parse(path.name, blob)
    cut_at = _cut_offset(blob)
    if not ulog.data_list and cut_at is not None:
        raise NothingToEstimate(
            f"{path.name}: truncated ULog: the file ends at byte {len(blob)}, before any"
            " logged data"
        )
    if ulog.file_corruption:
        warnings.append("corrupt ULog: pyulog skipped damaged bytes")
    if cut_at is not None:
        warnings.append(
            f"truncated ULog: the last message is cut at byte {len(blob)}; using the"
            f" {cut_at} bytes before it"
        )
    topics = _Topics(ulog)
    params = dict(ulog.initial_parameters)
    delay_s, delay_source = gps_delay_from_params(params, ["EKF2_GPS_DELAY"], gps_delay_ms)
    sources: dict[str, str] = {}

    imu_t, imu_gyro, imu_built = _imu(topics, sources)
    if not imu_built.samples:
        damage = "; the file is corrupt" if ulog.file_corruption else ""
        why = f"{sources['imu']}: {imu_built.absent}" if "imu" in sources else "no usable sensor_combined or vehicle_imu rows"
        raise NothingToEstimate(
            f"{path.name}: no IMU data ({why}; topics read: {', '.join(topics.names) or 'none'}){damage}"
        )
    qnh_pa = 100.0 * float(params.get("SENS_BARO_QNH", 1013.25))
    built = {
        "imu": imu_built,
        "mag": _mag(topics, sources),
        "baro": _baro(topics, qnh_pa, sources),
        "gps": _gps(topics, delay_s, sources),
        "flow": _flow(topics, imu_t, imu_gyro, sources, warnings),
        "range": _range(topics, sources),
    }
    for kind, source in sources.items():
        topic = source.split(".")[0]
        if len(topics.instances(topic)) > 1:
            warnings.append(f"{kind}: {len(topics.instances(topic))} {topic} instances; the first is used")
    gps_cols = topics.get(sources.get("gps", ""))
    utc_date = None
    if gps_cols is not None and "time_utc_usec" in gps_cols:
        utc_date = date_from_unix_us(gps_cols["time_utc_usec"])
    estimator = "EKF2" if any(k.startswith("EKF2_") for k in params) else "onboard"
    return assemble(
        path, "ulog", built, _onboard(topics, estimator), params, delay_s, delay_source, sources, warnings,
        utc_date,
    )


def _cut_offset(blob: bytes) -> int | None:
    """Where the last complete message ends when the file stops inside a message, else None.

    pyulog stops silently at a cut message; walking the message framing says
    whether (and where) the file was cut.
    """
    pos, size = _HEADER_BYTES, len(blob)
    while pos + _MSG_HEADER_BYTES <= size:
        end = pos + _MSG_HEADER_BYTES + (blob[pos] | blob[pos + 1] << 8)  # little-endian uint16 msg_size
        if end > size:
            break
        pos = end
    return pos if pos < size else None


def _parse(name: str, blob: bytes):
    # Heavy import inside: keeps `vehicle-sim --help` fast.
    from pyulog import ULog
    from pyulog.core import ULogException

    chatter = io.StringIO()
    try:
        with contextlib.redirect_stdout(chatter):
            return ULog(io.BytesIO(blob), _TOPICS)
    except ULogException as exc:
        raise LogReadError(f"{name}: not a readable ULog ({exc})") from None
    except (ValueError, KeyError, IndexError, OverflowError, UnicodeDecodeError) as exc:
        raise LogReadError(f"{name}: corrupt ULog definitions ({type(exc).__name__}: {exc})") from None


class _Topics:
    """Instance-0 columns of each logged topic, as float arrays keyed by field name."""

    def __init__(self, ulog) -> None:
        self._data: dict[tuple[str, int], Columns] = {}
        for d in ulog.data_list:
            self._data[(d.name, d.multi_id)] = d.data
        self.names = sorted({name for name, _ in self._data})

    def get(self, name: str, instance: int = 0) -> Columns | None:
        return self._data.get((name, instance))

    def instances(self, name: str) -> list[Columns]:
        return [v for (n, _), v in sorted(self._data.items(), key=lambda kv: kv[0][1]) if n == name]


def _first(cols: Columns, *names: str) -> str | None:
    return next((n for n in names if n in cols), None)


def _vec(cols: Columns, base: str, n: int = 3) -> np.ndarray | None:
    names = [f"{base}[{i}]" for i in range(n)]
    if not all(name in cols for name in names):
        return None
    return np.column_stack([np.asarray(cols[name], dtype=float) for name in names])


def _sample_time_s(cols: Columns) -> np.ndarray:
    """``timestamp_sample`` where present and non-zero, else ``timestamp``, in s."""
    t = np.asarray(cols["timestamp"], dtype=float)
    if "timestamp_sample" in cols:
        ts = np.asarray(cols["timestamp_sample"], dtype=float)
        t = np.where(ts > 0, ts, t)
    return t / 1e6


def _col(cols: Columns, name: str | None, default: float = np.nan) -> np.ndarray:
    n = len(cols["timestamp"])
    if name is None or name not in cols:
        return np.full(n, default)
    return np.asarray(cols[name], dtype=float)


def _integral_dt_s(values: np.ndarray) -> np.ndarray:
    """An IMU window length in s from a log that stores it in us (v1.8+) or in s (older)."""
    finite = values[np.isfinite(values)]
    if finite.size and np.median(finite) > 1.0:
        return values / 1e6
    return values


def _imu(topics: _Topics, sources: dict[str, str]):
    sc = topics.get("sensor_combined")
    if sc is not None:
        gyro = _vec(sc, "gyro_rad")
        name = "sensor_combined.gyro_rad"
        if gyro is None:
            gyro, name = _vec(sc, "gyro_rad_s"), "sensor_combined.gyro_rad_s"
        accel = _vec(sc, "accelerometer_m_s2")
        if gyro is not None and accel is not None:
            t = _sample_time_s(sc)
            dt = _integral_dt_s(_col(sc, _first(sc, "gyro_integral_dt")))
            built = build.imu(t, dt, gyro, accel)
            sources["imu"] = name
            return t, gyro, built
    vi = topics.get("vehicle_imu")
    if vi is not None:
        dang, dvel = _vec(vi, "delta_angle"), _vec(vi, "delta_velocity")
        if dang is not None and dvel is not None:
            t = _sample_time_s(vi)
            dt_ang = _integral_dt_s(_col(vi, "delta_angle_dt"))
            dt_vel = _integral_dt_s(_col(vi, "delta_velocity_dt", np.nan))
            dt_vel = np.where(np.isfinite(dt_vel), dt_vel, dt_ang)
            with np.errstate(divide="ignore", invalid="ignore"):
                gyro = dang / dt_ang[:, None]
                accel = dvel / dt_vel[:, None]
            sources["imu"] = "vehicle_imu"
            return t, gyro, build.imu(t, dt_ang, gyro, accel)
    return np.zeros(0), np.zeros((0, 3)), build.Built([], 0)


def _relative_stream(sc: Columns, rel_name: str) -> tuple[np.ndarray, np.ndarray]:
    """Times (s) and row indices of the distinct readings an old sensor_combined repeats."""
    rel = np.asarray(sc[rel_name], dtype=float)
    t = (np.asarray(sc["timestamp"], dtype=float) + rel) / 1e6
    valid = rel != _RELATIVE_TIMESTAMP_INVALID
    t = np.where(valid, t, np.nan)
    rows = np.flatnonzero(increasing_mask(t))
    return t[rows], rows


def _never_valid(sc: Columns, rel_name: str) -> build.Built:
    """A sensor embedded in sensor_combined whose relative timestamp is never set: absent."""
    n = len(sc["timestamp"])
    return build.Built([], n, 0, f"every one of its {n} {rel_name} is invalid (INT32_MAX)")


def _mag(topics: _Topics, sources: dict[str, str]) -> build.Built | None:
    vm = topics.get("vehicle_magnetometer")
    if vm is not None and (field := _vec(vm, "magnetometer_ga")) is not None:
        sources["mag"] = "vehicle_magnetometer"
        return build.mag(_sample_time_s(vm), field)
    sm = topics.get("sensor_mag")
    if sm is not None and all(k in sm for k in ("x", "y", "z")):
        sources["mag"] = "sensor_mag"
        field = np.column_stack([_col(sm, k) for k in ("x", "y", "z")])
        return build.mag(_sample_time_s(sm), field)
    sc = topics.get("sensor_combined")
    if sc is not None and (field := _vec(sc, "magnetometer_ga")) is not None:
        sources["mag"] = "sensor_combined.magnetometer_ga"
        if "magnetometer_timestamp_relative" in sc:
            t, rows = _relative_stream(sc, "magnetometer_timestamp_relative")
            return build.mag(t, field[rows]) if rows.size else _never_valid(sc, "magnetometer_timestamp_relative")
        return build.mag(_sample_time_s(sc), field)
    return None


def _baro(topics: _Topics, qnh_pa: float, sources: dict[str, str]) -> build.Built | None:
    ad = topics.get("vehicle_air_data")
    if ad is not None and "baro_alt_meter" in ad:
        sources["baro"] = "vehicle_air_data"
        alt = _col(ad, "baro_alt_meter")
        press = _col(ad, "baro_pressure_pa")
        press = np.where(np.isfinite(press), press, alt_to_pressure_pa(alt, qnh_pa))
        temp = _col(ad, _first(ad, "baro_temp_celcius", "ambient_temperature"))
        return build.baro(_sample_time_s(ad), alt, press, temp)
    sb = topics.get("sensor_baro")
    if sb is not None and "pressure" in sb:
        sources["baro"] = "sensor_baro"
        press = _col(sb, "pressure")
        finite = press[np.isfinite(press)]
        if finite.size and np.median(finite) < 2000.0:  # hPa (mbar) in logs before v1.13
            press = press * 100.0
        alt = _col(sb, "altitude") if "altitude" in sb else pressure_to_alt_m(press, qnh_pa)
        return build.baro(_sample_time_s(sb), alt, press, _col(sb, "temperature"))
    sc = topics.get("sensor_combined")
    if sc is not None and "baro_alt_meter" in sc:
        sources["baro"] = "sensor_combined.baro_alt_meter"
        if "baro_timestamp_relative" in sc:
            t, rows = _relative_stream(sc, "baro_timestamp_relative")
            if not rows.size:
                return _never_valid(sc, "baro_timestamp_relative")
        else:
            t, rows = _sample_time_s(sc), np.arange(len(sc["timestamp"]))
        alt = _col(sc, "baro_alt_meter")[rows]
        temp = _col(sc, "baro_temp_celcius")[rows]
        return build.baro(t, alt, alt_to_pressure_pa(alt, qnh_pa), temp)
    return None


def _degrees(cols: Columns, float_name: str, int_name: str) -> np.ndarray | None:
    if float_name in cols:
        return np.asarray(cols[float_name], dtype=float)
    if int_name in cols:
        raw = cols[int_name]
        scale = 1e-7 if np.issubdtype(np.asarray(raw).dtype, np.integer) else 1.0
        return np.asarray(raw, dtype=float) * scale
    return None


def _gps(topics: _Topics, delay_s: float, sources: dict[str, str]) -> build.Built | None:
    for name in ("vehicle_gps_position", "sensor_gps"):
        g = topics.get(name)
        if g is None:
            continue
        lat = _degrees(g, "latitude_deg", "lat")
        lon = _degrees(g, "longitude_deg", "lon")
        if "altitude_msl_m" in g:
            alt = _col(g, "altitude_msl_m")
        elif "alt" in g:
            raw = np.asarray(g["alt"])
            alt = raw.astype(float) * (1e-3 if np.issubdtype(raw.dtype, np.integer) else 1.0)
        else:
            alt = None
        if lat is None or lon is None or alt is None:
            continue
        sources["gps"] = name
        vel = np.column_stack([_col(g, f"vel_{a}_m_s", 0.0) for a in "ned"])
        return build.gps(
            # EKF2 takes a fix as measured EKF2_GPS_DELAY before its `timestamp`
            # (not `timestamp_sample`); the replay does the same
            t_s=np.asarray(g["timestamp"], dtype=float) / 1e6,
            delay_s=delay_s,
            lat_deg=lat,
            lon_deg=lon,
            alt_amsl_m=alt,
            vel_ned_mps=vel,
            fix_type=_col(g, "fix_type", 0.0),
            satellites=_col(g, "satellites_used", 0.0),
            eph_m=_col(g, "eph"),
            epv_m=_col(g, "epv"),
            sacc_mps=_col(g, "s_variance_m_s"),
        )
    return None


def _flow(topics: _Topics, imu_t: np.ndarray, imu_gyro: np.ndarray, sources: dict[str, str],
          warnings: list[str]) -> build.Built | None:
    for name in ("vehicle_optical_flow", "sensor_optical_flow", "optical_flow"):
        f = topics.get(name)
        if f is None:
            continue
        pix = _vec(f, "pixel_flow", 2)
        if pix is None and "pixel_flow_x_integral" in f:
            pix = np.column_stack([_col(f, "pixel_flow_x_integral"), _col(f, "pixel_flow_y_integral")])
        if pix is None:
            continue
        gyro = _vec(f, "delta_angle")
        if gyro is None and "gyro_x_rate_integral" in f:
            gyro = np.column_stack([_col(f, f"gyro_{a}_rate_integral") for a in "xyz"])
        n = len(f["timestamp"])
        if gyro is None:
            gyro = np.full((n, 3), np.nan)
        if "delta_angle_available" in f:
            gyro[np.asarray(f["delta_angle_available"]) == 0] = np.nan
        dt = _col(f, _first(f, "integration_timespan_us", "integration_timespan", "dt")) / 1e6
        dist = _col(f, _first(f, "distance_m", "ground_distance_m"))
        if "distance_available" in f:
            dist = np.where(np.asarray(f["distance_available"]) != 0, dist, np.nan)
        t = _sample_time_s(f)
        # Every PX4 version documents these in the MAVLink sign convention (EKF2
        # negates both on input), but drivers have differed: the IMU may overrule.
        flow_sign = build.flow_sign_vs_imu(t, dt, pix, imu_t, imu_gyro)
        gyro_sign = build.flow_sign_vs_imu(t, dt, gyro, imu_t, imu_gyro)
        if np.any(flow_sign < 0):
            pix = pix * np.where(flow_sign < 0, -1.0, 1.0)
            warnings.append(f"{name}: flow sign is opposite to MAVLink's against the IMU; negated")
        if np.any(gyro_sign < 0):
            gyro = gyro * np.where(gyro_sign < 0, -1.0, 1.0)
            warnings.append(f"{name}: flow-gyro sign is opposite to the IMU's; negated")
        sources["flow"] = name
        return build.flow(t, dt, pix, gyro, _col(f, "quality", 255.0), dist)
    return None


def _range(topics: _Topics, sources: dict[str, str]) -> build.Built | None:
    for cols in topics.instances("distance_sensor"):
        if "current_distance" not in cols:
            continue
        if "orientation" in cols and not np.any(np.asarray(cols["orientation"]) == _ROTATION_DOWNWARD_FACING):
            continue
        quality = _col(cols, "signal_quality", -1.0)
        sources["range"] = "distance_sensor"
        return build.range_finder(
            _sample_time_s(cols),
            _col(cols, "current_distance"),
            _col(cols, "min_distance", 0.0),
            _col(cols, "max_distance", np.inf),
            quality != 0,  # -1 unknown, 0 invalid, 1-100 usable
        )
    return None


def _onboard(topics: _Topics, estimator: str) -> OnboardEstimate:
    """The onboard estimate; `estimator` names its filter (EKF2 when the log has its parameters)."""
    att = topics.get("vehicle_attitude")
    lp = topics.get("vehicle_local_position")
    gp = topics.get("vehicle_global_position")
    parts = []
    t_att = q = t_pos = pos = vel = None
    if att is not None and (q := _vec(att, "q", 4)) is not None:
        t_att = _sample_time_s(att)
        parts.append("vehicle_attitude")
    if lp is not None and all(k in lp for k in ("x", "y", "z")):
        t_pos = _sample_time_s(lp)
        pos = np.column_stack([_col(lp, k) for k in ("x", "y", "z")])
        vel = np.column_stack([_col(lp, k) for k in ("vx", "vy", "vz")])
        for values, flag, axes in (
            (pos, "xy_valid", slice(0, 2)), (pos, "z_valid", slice(2, 3)),
            (vel, "v_xy_valid", slice(0, 2)), (vel, "v_z_valid", slice(2, 3)),
        ):
            if flag in lp:
                values[np.asarray(lp[flag]) == 0, axes] = np.nan
        parts.append("vehicle_local_position")
    elif gp is not None and all(k in gp for k in ("lat", "lon", "alt")):
        t_pos = _sample_time_s(gp)
        lat, lon, alt = (_col(gp, k) for k in ("lat", "lon", "alt"))  # float64 degrees, m
        ok = np.flatnonzero(np.isfinite(lat) & np.isfinite(lon) & np.isfinite(alt))
        pos = np.full((t_pos.size, 3), np.nan)
        if ok.size:
            pos = geodetic_to_ned_m(lat, lon, alt, lat[ok[0]], lon[ok[0]], alt[ok[0]])
        vel = np.full_like(pos, np.nan)
        parts.append("vehicle_global_position")
    return onboard_estimate(t_att, q, t_pos, pos, vel, "+".join(parts), f"{estimator} ({'+'.join(parts)})" if parts else "")
