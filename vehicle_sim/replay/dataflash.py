"""ArduPilot DataFlash (.bin) -> `LogData`, with pymavlink's DFReader.

DFReader (the only importer of it here) parses the FMT definitions and indexes
every message; the columns of the few message types used are then decoded in
bulk with numpy from DFReader's own formats, which keeps a 30-minute log to a
second or two instead of a minute of per-message attribute access.

Messages used (first instance, ``I`` / ``C`` = 0, where the log has several):
``IMU`` (GyrX.., AccX..), ``MAG`` (milligauss), ``BARO``, ``GPS`` (+ ``GPA``
accuracies), ``OF`` (flow rates) and ``RFND`` (downward range finder), ``ATT``
for the onboard attitude, ``XKF1`` / ``NKF1`` / ``EKF1`` (or ``POS``) for its
position and velocity, ``PARM`` for parameters. Time is
``TimeUS``; older logs have ``TimeMS`` (ms since boot), except an old ``GPS``
message whose ``TimeMS`` is GPS time of week and whose boot time is ``T``.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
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
    date_from_gps_week,
    euler_to_q_wxyz,
    geodetic_to_ned_m,
    gps_delay_from_params,
    increasing_mask,
    onboard_estimate,
)

_MAG_MILLIGAUSS_PER_GAUSS = 1000.0
#: ArduCopter's legacy EKF default for EKF_POSNE_NOISE and EKF_VELNE_NOISE.
_AP_GPS_NOISE_DEFAULT = 0.5
#: Older logs put a second / third sensor in messages of their own.
_SECOND_SENSORS = ("IMU2", "IMU3", "MAG2", "MAG3", "BARO2", "GPS2")
_ROTATION_PITCH_270 = 25  # ArduPilot's "down" orientation
_RANGEFINDER_GOOD = 4  # RangeFinder::Status::Good
#: numpy layout and multiplier of each DataFlash format character (DFReader's table).
_FORMAT_CHARS: dict[str, tuple[str, float | None]] = {
    "a": ("(32,)<i2", None), "b": ("i1", None), "B": ("u1", None), "g": ("<f2", None),
    "h": ("<i2", None), "H": ("<u2", None), "i": ("<i4", None), "I": ("<u4", None),
    "f": ("<f4", None), "n": ("S4", None), "N": ("S16", None), "Z": ("S64", None),
    "c": ("<i2", 0.01), "C": ("<u2", 0.01), "e": ("<i4", 0.01), "E": ("<u4", 0.01),
    "L": ("<i4", 1e-7), "d": ("<f8", None), "M": ("u1", None), "q": ("<i8", None),
    "Q": ("<u8", None),
}

Columns = dict[str, np.ndarray]


def read_dataflash(path: str | Path, gps_delay_ms: float | None = None) -> LogData:
    """Read an ArduPilot DataFlash binary log.

    Args:
        path: the .bin file.
        gps_delay_ms: GPS latency override; None uses ``EK3_GPS_DELAY`` /
            ``EK2_GPS_DELAY`` (the active EKF's first) or ``GPS_DELAY_MS``,
            else 110 ms.

    Returns:
        The log's samples, onboard estimate and parameters.

    Raises:
        LogReadError: the file is not a readable DataFlash log or holds no
            IMU data.
    """
    path = Path(path)
    warnings: list[str] = []
    log = _Messages(path, warnings)
    params = _params(log)
    ekf3_first = params.get("AHRS_EKF_TYPE", 3.0) != 2.0
    names = ["EK3_GPS_DELAY", "EK2_GPS_DELAY"] if ekf3_first else ["EK2_GPS_DELAY", "EK3_GPS_DELAY"]
    names.append("EKF_POS_DELAY")  # the legacy EKF (EKF1, ArduPilot <= 3.3)
    delay_params = {k: v for k, v in params.items() if k in names}
    if params.get("GPS_DELAY_MS", 0.0) > 0.0:  # 0 means "the driver's per-receiver default"
        delay_params["GPS_DELAY_MS"] = params["GPS_DELAY_MS"]
    delay_s, delay_source = gps_delay_from_params(delay_params, names + ["GPS_DELAY_MS"], gps_delay_ms)
    vel_delay_ms = params.get("EKF_VEL_DELAY")
    if delay_source == "EKF_POS_DELAY" and vel_delay_ms is not None and vel_delay_ms != delay_s * 1000.0:
        warnings.append(f"EKF_VEL_DELAY {vel_delay_ms:.0f} ms differs from EKF_POS_DELAY; the replay"
                        f" applies {delay_s * 1000.0:.0f} ms to both")

    sources: dict[str, str] = {}
    imu_built = _imu(log, sources)
    if imu_built is None or not imu_built.samples:
        cut = " (the file is truncated)" if log.truncated else ""
        why = imu_built.absent if imu_built is not None else "no usable IMU messages"
        raise NothingToEstimate(
            f"{path.name}: no IMU data{cut}: {why}"
            f" (found: {', '.join(log.names) or 'no messages'})"
        )
    for extra in _SECOND_SENSORS:
        if extra in log.names:
            warnings.append(f"{extra} (a second {extra.rstrip('23')}) is in the log; the replay uses the first")
    for name in ("IMU", "MAG", "BARO", "GPS"):
        cols = log.table(name)
        if cols is not None and "I" in cols and np.unique(cols["I"]).size > 1:
            warnings.append(f"{name}: {np.unique(cols['I']).size} instances; the replay uses the first")
    built = {
        "imu": imu_built,
        "mag": _mag(log, sources),
        "baro": _baro(log, sources),
        "gps": _gps(log, delay_s, params, sources, warnings),
        "flow": _flow(log, imu_built, sources, warnings),
        "range": _range(log, sources),
    }
    onboard, second_opinion = _onboard(log, ekf3_first)
    gps_accuracy = ""
    if "gps" in sources and sources["gps"] == "GPS":
        gps_accuracy = _noise_rule(params)[2]
    gps = log.table("GPS")
    utc_date = None
    if gps is not None and "GWk" in gps and "GMS" in gps:
        utc_date = date_from_gps_week(gps["GWk"], gps["GMS"])
    elif gps is not None and "Week" in gps and "TimeMS" in gps:
        utc_date = date_from_gps_week(gps["Week"], gps["TimeMS"])
    return assemble(
        path, "dataflash", built, onboard, params, delay_s, delay_source, sources, warnings,
        utc_date, second_opinion, gps_accuracy,
    )


class _Messages:
    """DFReader's index of a log plus bulk column decoding of one message type."""

    def __init__(self, path: Path, warnings: list[str]) -> None:
        # Heavy import inside: keeps `vehicle-sim --help` fast.
        from pymavlink import DFReader

        try:
            self._blob = read_bytes(path, MAX_LOG_BYTES)
        except OSError as exc:
            raise LogReadError(f"{path}: cannot read the file ({exc.strerror})") from None
        except UnreadableFile as exc:
            raise LogReadError(str(exc)) from None
        try:
            with _captured_output() as chatter:
                reader = DFReader.DFReader_binary(str(path), zero_time_base=True)
        except Exception as exc:  # DFReader raises bare Exception for a bad FMT
            raise LogReadError(f"{path.name}: not a readable DataFlash log ({exc})") from None
        self._formats = {fmt.name: fmt for fmt in reader.formats.values()}
        self._offsets = {
            fmt.name: np.asarray(reader.offsets[mtype], dtype=np.int64)
            for mtype, fmt in reader.formats.items()
            if mtype < len(reader.offsets)
        }
        reader.close()
        self.names = sorted(n for n, o in self._offsets.items() if o.size and n != "FMT")
        self._warnings = warnings
        self._tables: dict[str, Columns | None] = {}
        ends = [o[-1] + self._formats[n].len for n, o in self._offsets.items() if o.size]
        self.truncated = bool(ends) and max(ends) > len(self._blob)
        if self.truncated:
            warnings.append(f"truncated DataFlash: the last message is cut at byte {len(self._blob)}")
        if "bad header" in chatter.text or "Skipped" in chatter.text:
            warnings.append("DataFlash: skipped corrupt bytes between messages")

    def table(self, name: str) -> Columns | None:
        """The columns of every complete `name` message (multipliers applied), or None."""
        if name not in self._tables:
            self._tables[name] = self._decode(name)
        return self._tables[name]

    def _decode(self, name: str) -> Columns | None:
        fmt = self._formats.get(name)
        offsets = self._offsets.get(name)
        if fmt is None or offsets is None or offsets.size == 0:
            return None
        body = fmt.len - 3
        complete = offsets + fmt.len <= len(self._blob)
        offsets = offsets[complete]
        try:
            dtype = np.dtype(
                {
                    "names": fmt.columns,
                    "formats": [_FORMAT_CHARS[c][0] for c in fmt.format],
                }
            )
        except (KeyError, ValueError) as exc:
            self._warnings.append(f"DataFlash: cannot decode {name} ({exc}); ignored")
            return None
        if dtype.itemsize != body:
            self._warnings.append(
                f"DataFlash: {name} is declared {fmt.len} bytes but its format {fmt.format!r}"
                f" needs {dtype.itemsize + 3}; ignored"
            )
            return None
        blob = self._blob
        rows = np.frombuffer(b"".join(blob[o + 3:o + fmt.len] for o in offsets.tolist()), dtype)
        cols: Columns = {}
        for col, char in zip(fmt.columns, fmt.format):
            mult = _FORMAT_CHARS[char][1]
            if char in "nNZ":
                cols[col] = rows[col]
            elif char != "a":
                with np.errstate(invalid="ignore", over="ignore"):  # corrupt bytes: NaN/inf, dropped later
                    cols[col] = rows[col].astype(float) * (mult if mult is not None else 1.0)
        return cols


class _Chatter:
    text = ""


@contextlib.contextmanager
def _captured_output():
    """Capture what DFReader prints, including its compiled indexer's C-level output.

    DFReader reports corrupt bytes by printing, one line per byte; the replay
    turns that into one warning instead of flooding the terminal.
    """
    chatter = _Chatter()
    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    with tempfile.TemporaryFile() as sink:
        os.dup2(sink.fileno(), 1)
        os.dup2(sink.fileno(), 2)
        py_out = io.StringIO()
        try:
            with contextlib.redirect_stdout(py_out), contextlib.redirect_stderr(py_out):
                yield chatter
        finally:
            os.dup2(saved[0], 1)
            os.dup2(saved[1], 2)
            os.close(saved[0])
            os.close(saved[1])
            sink.seek(0)
            chatter.text = py_out.getvalue() + sink.read(65536).decode("ascii", "replace")


def _time_s(cols: Columns, gps: bool = False) -> np.ndarray | None:
    """Boot time of each row, s: TimeUS, else (old logs) TimeMS, or T for an old GPS."""
    if "TimeUS" in cols:
        return cols["TimeUS"] / 1e6
    if gps and "T" in cols:
        return cols["T"] / 1e3
    if "TimeMS" in cols and not (gps and ("Week" in cols or "GWk" in cols)):
        return cols["TimeMS"] / 1e3
    return None


def _first_instance(cols: Columns, field: str = "I") -> Columns:
    if field not in cols:
        return cols
    first = np.min(cols[field])
    keep = cols[field] == first
    return {k: v[keep] for k, v in cols.items()}


def _params(log: _Messages) -> dict[str, float]:
    table = log.table("PARM")
    params: dict[str, float] = {}
    if table is None or "Name" not in table:
        return params
    for raw, value in zip(table["Name"].tolist(), table["Value"].tolist()):
        params.setdefault(raw.split(b"\0")[0].decode("ascii", "replace"), float(value))
    return params


def _imu(log: _Messages, sources: dict[str, str]) -> build.Built | None:
    cols = log.table("IMU")
    if cols is None:
        return None
    cols = _first_instance(cols)
    t = _time_s(cols)
    axes = [f"Gyr{a}" for a in "XYZ"] + [f"Acc{a}" for a in "XYZ"]
    if t is None or not all(a in cols for a in axes):
        return None
    sources["imu"] = "IMU"
    gyro = np.column_stack([cols[a] for a in axes[:3]])
    accel = np.column_stack([cols[a] for a in axes[3:]])
    return build.imu(t, np.full(t.size, np.nan), gyro, accel)


def _mag(log: _Messages, sources: dict[str, str]) -> build.Built | None:
    cols = log.table("MAG")
    if cols is None:
        return None
    cols = _first_instance(cols)
    t = _time_s(cols)
    if t is None or not all(f"Mag{a}" in cols for a in "XYZ"):
        return None
    if "Health" in cols:
        t = np.where(cols["Health"] != 0, t, np.nan)
    sources["mag"] = "MAG"
    field = np.column_stack([cols[f"Mag{a}"] for a in "XYZ"]) / _MAG_MILLIGAUSS_PER_GAUSS
    return build.mag(t, field)


def _baro(log: _Messages, sources: dict[str, str]) -> build.Built | None:
    cols = log.table("BARO")
    if cols is None:
        return None
    cols = _first_instance(cols)
    t = _time_s(cols)
    if t is None or "Alt" not in cols:
        return None
    if "Health" in cols:
        t = np.where(cols["Health"] != 0, t, np.nan)
    sources["baro"] = "BARO"
    alt = cols["Alt"]
    press = cols.get("Press", alt_to_pressure_pa(alt))
    return build.baro(t, alt, press, cols.get("Temp", np.full(t.size, np.nan)))


def _noise_rule(params: dict[str, float]) -> tuple[float, float, str]:
    """ArduPilot's GPS noise when the receiver reports no accuracy: (pos m, vel m/s, description).

    Its EKFs then take the position and velocity noise from their parameters
    (``EKF_POSNE_NOISE`` / ``EKF_VELNE_NOISE``, EK2/EK3 alike), scaled by 1.4
    at 5 satellites and 2 below, and make no accuracy check; HDOP is not a noise.
    """
    def first(names: tuple[str, ...]) -> tuple[float, str]:
        for name in names:
            value = params.get(name)
            if value is not None and np.isfinite(value) and value > 0.0:
                return float(value), name
        return _AP_GPS_NOISE_DEFAULT, "default"

    pos, pos_name = first(("EK3_POSNE_M_NSE", "EK2_POSNE_M_NSE", "EKF_POSNE_NOISE"))
    vel, vel_name = first(("EK3_VELNE_M_NSE", "EK2_VELNE_M_NSE", "EKF_VELNE_NOISE"))
    return pos, vel, (
        f"the receiver reports none; ArduPilot's rule: {pos_name} {pos:g} m, {vel_name} {vel:g} m/s"
        " (x1.4 at 5 satellites, x2 below), no accuracy check"
    )


def _gps(log: _Messages, delay_s: float, params: dict[str, float], sources: dict[str, str],
         warnings: list[str]) -> build.Built | None:
    cols = log.table("GPS")
    if cols is None:
        return None
    cols = _first_instance(cols)
    t = _time_s(cols, gps=True)
    if t is None:
        warnings.append("GPS messages carry GPS time of week but no boot time (T); GPS ignored")
        return None
    if not all(k in cols for k in ("Status", "Lat", "Lng", "Alt", "Spd", "GCrs", "VZ")):
        warnings.append("GPS messages lack Status/Lat/Lng/Alt/Spd/GCrs/VZ; GPS ignored")
        return None
    sources["gps"] = "GPS"
    course = np.radians(cols["GCrs"])
    vel = np.column_stack([cols["Spd"] * np.cos(course), cols["Spd"] * np.sin(course), cols["VZ"]])
    sats = cols.get("NSats", np.zeros(t.size))
    pos_noise, vel_noise, _ = _noise_rule(params)
    scaler = np.where(sats >= 6, 1.0, np.where(sats == 5, 1.4, 2.0))
    # EKF3 floors its GPS height accuracy at 1.5 x the horizontal position noise
    eph, epv, sacc = pos_noise * scaler, 1.5 * pos_noise * scaler, vel_noise * scaler
    gpa = log.table("GPA")
    if gpa is not None and (t_gpa := _time_s(_first_instance(gpa))) is not None:
        gpa = _first_instance(gpa)
        acc = np.column_stack([gpa.get(k, np.full(t_gpa.size, np.nan)) for k in ("HAcc", "VAcc", "SAcc")])
        keep = increasing_mask(t_gpa)
        matched = _nearest(t, t_gpa[keep], acc[keep], max_dt_s=0.1)
        eph = np.where(np.isfinite(matched[:, 0]), matched[:, 0], eph)
        epv = np.where(np.isfinite(matched[:, 1]), matched[:, 1], epv)
        sacc = np.where(np.isfinite(matched[:, 2]), matched[:, 2], sacc)
        sources["gps"] = "GPS+GPA"
    return build.gps(
        t_s=t, delay_s=delay_s,
        lat_deg=cols["Lat"], lon_deg=cols["Lng"], alt_amsl_m=cols["Alt"], vel_ned_mps=vel,
        fix_type=cols["Status"], satellites=sats,
        eph_m=eph, epv_m=epv, sacc_mps=sacc,
    )


def _flow(log: _Messages, imu: build.Built, sources: dict[str, str], warnings: list[str]) -> build.Built | None:
    """OF: flow rates (rad/s, PX4FLOW sign convention, as EKF3 reads them) -> integrated windows.

    The logged body rates are the vehicle's own gyro, so the samples carry no
    sensor gyro and the estimator compensates with its IMU.
    """
    cols = log.table("OF")
    if cols is None or (t := _time_s(cols)) is None or not {"flowX", "flowY"} <= cols.keys():
        return None
    keep = increasing_mask(t)
    t = t[keep]
    rate = np.column_stack([cols["flowX"][keep], cols["flowY"][keep]])
    steps = np.diff(t)
    dt = np.concatenate([[np.median(steps) if steps.size else np.nan], steps])
    integrated = rate * dt[:, None]
    imu_t = np.array([s.t_s for s in imu.samples])
    imu_gyro = np.array([s.gyro_rad_s for s in imu.samples])
    sign = build.flow_sign_vs_imu(t, dt, integrated, imu_t, imu_gyro)
    if np.any(sign < 0):
        integrated = integrated * np.where(sign < 0, -1.0, 1.0)
        warnings.append("OF: flow sign is opposite to MAVLink's against the IMU; negated")
    sources["flow"] = "OF"
    quality = cols["Qual"][keep] if "Qual" in cols else np.full(t.size, 255.0)
    return build.flow(t, dt, integrated, np.full((t.size, 3), np.nan), quality, np.full(t.size, np.nan))


def _range(log: _Messages, sources: dict[str, str]) -> build.Built | None:
    """RFND: the first downward range finder (``Dist`` + ``Stat``, or the old ``Dist1``)."""
    cols = log.table("RFND")
    if cols is None or _time_s(cols) is None:
        return None
    dist_name, orient_name = ("Dist", "Orient") if "Dist" in cols else ("Dist1", "Orient1")
    if dist_name not in cols:
        return None
    if orient_name in cols:
        down = cols[orient_name] == _ROTATION_PITCH_270
        if not down.any():
            return None
        cols = {k: v[down] for k, v in cols.items()}
    cols = _first_instance(cols, "Instance")
    t = _time_s(cols)
    ok = cols["Stat"] == _RANGEFINDER_GOOD if "Stat" in cols else np.ones(t.size, dtype=bool)
    sources["range"] = "RFND"
    n = t.size
    return build.range_finder(t, cols[dist_name], np.zeros(n), np.full(n, np.inf), ok)


def _nearest(t: np.ndarray, tp: np.ndarray, values: np.ndarray, max_dt_s: float) -> np.ndarray:
    """Rows of `values` (at increasing times `tp`) nearest each `t`; NaN when none is close."""
    out = np.full((t.size, values.shape[1]), np.nan)
    if tp.size == 0:
        return out
    idx = np.searchsorted(tp, t).clip(0, tp.size - 1)
    prev = (idx - 1).clip(0)
    idx = np.where(np.abs(t - tp[prev]) < np.abs(tp[idx] - t), prev, idx)
    close = np.abs(tp[idx] - t) <= max_dt_s
    out[close] = values[idx[close]]
    return out


def _euler_q(cols: Columns) -> np.ndarray | None:
    if not {"Roll", "Pitch", "Yaw"} <= cols.keys():
        return None
    return euler_to_q_wxyz(*(np.radians(cols[k]) for k in ("Roll", "Pitch", "Yaw")))


def _onboard(log: _Messages, ekf3_first: bool) -> tuple[OnboardEstimate, OnboardEstimate | None]:
    """The reference estimate and the second opinion.

    The active EKF (``XKF1`` / ``NKF1`` / ``EKF1``) is the reference for
    attitude, position and velocity when the log has one; DCM's ``ATT`` is then
    the second opinion (it is the attitude the vehicle flew on when
    ``AHRS_EKF_USE`` is 0, but a complementary filter, less accurate in
    manoeuvres). Without an EKF, ``ATT`` with ``POS`` is the reference.
    """
    t_att = q_att = None
    att = log.table("ATT")
    if att is not None and (t := _time_s(att)) is not None and (q := _euler_q(att)) is not None:
        t_att, q_att = t, q
    order = ["XKF1", "NKF1", "EKF1"] if ekf3_first else ["NKF1", "XKF1", "EKF1"]
    for name in order:
        cols = log.table(name)
        if cols is None or not {"PN", "PE", "PD", "VN", "VE", "VD"} <= cols.keys():
            continue
        cols = _first_instance(cols, "C")
        if (t := _time_s(cols)) is None:
            continue
        pos = np.column_stack([cols[k] for k in ("PN", "PE", "PD")])
        vel = np.column_stack([cols[k] for k in ("VN", "VE", "VD")])
        q_ekf = _euler_q(cols)
        if q_ekf is None:  # an EKF message without attitude: DCM's attitude, the EKF's position
            parts = "ATT+" + name if q_att is not None else name
            return onboard_estimate(t_att, q_att, t, pos, vel, parts, f"{name} position, ATT attitude"), None
        second = None
        if q_att is not None:
            second = onboard_estimate(t_att, q_att, None, None, None, "ATT", "ATT (DCM)")
        return onboard_estimate(t, q_ekf, t, pos, vel, name, f"{name} (EKF)"), second
    t_pos = pos = vel = None
    cols = log.table("POS")
    if cols is not None and (t := _time_s(cols)) is not None and {"Lat", "Lng", "Alt"} <= cols.keys():
        ok = np.flatnonzero(np.isfinite(cols["Lat"]) & (cols["Lat"] != 0.0))
        if ok.size:
            i0 = ok[0]
            t_pos = t
            pos = geodetic_to_ned_m(
                cols["Lat"], cols["Lng"], cols["Alt"], cols["Lat"][i0], cols["Lng"][i0], cols["Alt"][i0],
            )
            vel = np.full_like(pos, np.nan)
    parts = "+".join(n for n, v in (("ATT", q_att), ("POS", pos)) if v is not None)
    return onboard_estimate(t_att, q_att, t_pos, pos, vel, parts, "ATT (DCM)" if q_att is not None else parts), None
