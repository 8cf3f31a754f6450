"""What `vehicle-sim replay` writes: the estimate CSV, the JSON summary and the printed table."""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from vehicle_sim.files import atomic_writer, write_text_atomic
from vehicle_sim.replay.baseline import Baseline
from vehicle_sim.replay.logdata import LogData
from vehicle_sim.replay.metrics import Comparison
from vehicle_sim.replay.run import AID_SOURCES, VALID_FLAGS, ReplayResult
from vehicle_sim.replay.tuning import Tuning

#: The fixed leading columns of the CSV, in order.
STATE_COLUMNS = ("t_s", "q_w", "q_x", "q_y", "q_z", "n_m", "e_m", "d_m", "vn_mps", "ve_mps", "vd_mps")
#: The aid-status columns that follow them.
STATUS_COLUMNS = (
    "flags", *VALID_FLAGS, "pos_horiz_accuracy_m", "pos_vert_accuracy_m",
    *(f"{src}_{what}" for src in AID_SOURCES for what in ("test_ratio", "fused")),
)
_FORMATS = (
    ["%.6f"] + ["%.8f"] * 4 + ["%.4f"] * 6 + ["%d"] * (1 + len(VALID_FLAGS)) + ["%.4f"] * 2
    + ["%.4f", "%.0f"] * len(AID_SOURCES)
)
#: printf format of one CSV row (the companion's log shares it).
ROW_FORMAT = ",".join(_FORMATS) + "\n"
_CSV_BLOCK_ROWS = 2048


def csv_header() -> str:
    """The CSV header line (without newline)."""
    return ",".join(STATE_COLUMNS + STATUS_COLUMNS)


def write_csv(path: str | Path, result: ReplayResult) -> None:
    """Write the estimate history, one row per IMU sample; unknown cells are ``nan``.

    Args:
        path: the CSV file to create (replaced atomically).
        result: the replay.

    Raises:
        OSError: the file cannot be written.
    """
    ratio_fused = np.empty((result.t_s.size, 2 * len(AID_SOURCES)))
    ratio_fused[:, 0::2] = result.aid_ratio
    ratio_fused[:, 1::2] = result.aid_fused
    table = np.column_stack([
        result.t_s, result.q_wxyz, result.pos_ned_m, result.vel_ned_mps,
        result.flags.astype(float), result.valid.astype(float), result.accuracy_m, ratio_fused,
    ])
    # inf (accuracy before the first fix) is "unknown" too: keep every cell a plain number
    table[~np.isfinite(table)] = np.nan
    with atomic_writer(path, newline="") as f:
        f.write(csv_header() + "\n")
        # np.savetxt's text (`fmt % row` per row), formatted a block of rows per % operation
        for start in range(0, len(table), _CSV_BLOCK_ROWS):
            block = table[start:start + _CSV_BLOCK_ROWS]
            f.write(ROW_FORMAT * len(block) % tuple(block.ravel().tolist()))


def _number(x: float) -> float | None:
    return None if x is None or not math.isfinite(x) else round(float(x), 6)


def summary(log: LogData, result: ReplayResult, comparison: Comparison,
            second: Comparison | None = None, tuning: Tuning | None = None,
            baseline: Baseline | None = None) -> dict:
    """The JSON summary of one estimator's replay.

    Keys: log, duration_s, estimator, tilt_rmse_deg, yaw_rmse_deg, hpos_rmse_m,
    vpos_rmse_m, vel_rmse_mps, rejected, origin, plus attitude, fused,
    yaw_offset_deg, onboard, gps_delay_ms, gps_delay_source, realtime_factor,
    refused, resets, restarts (fresh filters after holes in the IMU data),
    aligned_at_s (when the filter aligned, s from the
    log's first IMU sample; null if it never did), heading_at_s (when its yaw became an
    estimate: the alignment, or after a tilt-only one the heading from GPS velocity; the
    yaw figures are over the rows from then on), aligned_fraction (of the
    rows, those with an attitude: the figures are over these), reference (the onboard
    estimator compared with), second_opinion (attitude against another onboard
    estimate, ArduPilot's DCM, or null), profile (the noise profile run, why,
    and the autopilot's figures applied; null when not given) and baseline (a
    Madgwick MARG filter's tilt and yaw on the same samples, over the rows
    where this filter had an attitude; null without the ahrs package).
    Unknown metrics are null.
    """
    origin = None
    if result.origin is not None:
        lat, lon, alt = result.origin
        origin = {"lat_deg": lat, "lon_deg": lon, "alt_m": alt}
    return {
        "log": log.path,
        "duration_s": _number(result.duration_s),
        "estimator": result.estimator,
        "tilt_rmse_deg": _number(comparison.tilt_rmse_deg),
        "yaw_rmse_deg": _number(comparison.yaw_rmse_deg),
        "hpos_rmse_m": _number(comparison.hpos_rmse_m),
        "vpos_rmse_m": _number(comparison.vpos_rmse_m),
        "vel_rmse_mps": _number(comparison.vel_rmse_mps),
        "rejected": dict(result.rejected),
        "origin": origin,
        "attitude": result.attitude,
        "fused": dict(result.fused),
        "yaw_offset_deg": _number(comparison.yaw_offset_deg),
        "onboard": log.onboard.source or None,
        "gps_delay_ms": _number(log.gps_delay_s * 1000.0),
        "gps_delay_source": log.gps_delay_source,
        "realtime_factor": _number(result.duration_s / result.wall_s) if result.wall_s > 0 else None,
        "refused": dict(result.refused),
        "resets": result.resets,
        "restarts": result.restarts,
        "aligned_at_s": _number(aligned_at_s(log, result)),
        "heading_at_s": _number(heading_at_s(log, result)),
        "aligned_fraction": _number(float(np.mean(np.all(np.isfinite(result.q_wxyz), axis=1)))
                                    if result.t_s.size else 0.0),
        "reference": log.onboard.reference or None,
        "second_opinion": None if second is None or log.second_opinion is None else {
            "reference": log.second_opinion.reference,
            "tilt_rmse_deg": _number(second.tilt_rmse_deg),
            "yaw_rmse_deg": _number(second.yaw_rmse_deg),
        },
        "baseline": _baseline(log, result, baseline),
        "profile": None if tuning is None else {
            "name": tuning.profile, "requested": tuning.requested, "reason": tuning.reason,
            "vibration_mps2_rthz": _number(tuning.vibration_mps2_rthz),
            "from_autopilot": {k: {"value": _number(v), "parameter": n} for k, (v, n) in tuning.from_autopilot.items()},
        },
    }


def _baseline(log: LogData, result: ReplayResult, baseline: Baseline | None) -> dict | None:
    if baseline is None:
        return None
    from vehicle_sim.replay.metrics import attitude_rmse

    q = baseline.q_wxyz
    aligned = np.all(np.isfinite(result.q_wxyz), axis=1)
    if aligned.any() and result.t_s.size == baseline.t_s.size:
        q = np.where(aligned[:, None], q, np.nan)  # the same rows as the filter's figures
    tilt, yaw, _, _ = attitude_rmse(baseline.t_s, q, log.onboard)
    return {"filter": baseline.name, "tilt_rmse_deg": _number(tilt), "yaw_rmse_deg": _number(yaw)}


def aligned_at_s(log: LogData, result: ReplayResult) -> float | None:
    """When the filter first had an attitude, s from the log's first IMU sample; None if never."""
    rows = np.flatnonzero(np.all(np.isfinite(result.q_wxyz), axis=1))
    return float(result.t_s[rows[0]] - log.imu_span_s[0]) if rows.size else None


def heading_at_s(log: LogData, result: ReplayResult) -> float | None:
    """When the filter's yaw first was an estimate, s from the log's first IMU sample; None if never."""
    if result.heading_known is None:
        return aligned_at_s(log, result)
    rows = np.flatnonzero(result.heading_known & np.all(np.isfinite(result.q_wxyz), axis=1))
    return float(result.t_s[rows[0]] - log.imu_span_s[0]) if rows.size else None


def write_json(path: str | Path, summaries: Sequence[dict], as_list: bool) -> None:
    """Write one summary (or a list of them, for ``--estimator both``) atomically.

    Raises:
        OSError: the file cannot be written.
    """
    payload = list(summaries) if as_list else summaries[0]
    write_text_atomic(path, json.dumps(payload, indent=2, allow_nan=False) + "\n")


def _cell(x: float | None, digits: int) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def format_table(summaries: Sequence[dict]) -> str:
    """The comparison table printed after a replay."""
    head = ("estimator", "attitude", "tilt_deg", "yaw_deg", "hpos_m", "vpos_m", "vel_mps", "rejected", "x_realtime")
    rows = [head]
    for s in summaries:
        rows.append((
            s["estimator"], s["attitude"], _cell(s["tilt_rmse_deg"], 2), _cell(s["yaw_rmse_deg"], 2),
            _cell(s["hpos_rmse_m"], 3), _cell(s["vpos_rmse_m"], 3), _cell(s["vel_rmse_mps"], 3),
            str(sum(s["rejected"].values())), _cell(s["realtime_factor"], 1),
        ))
        if s.get("second_opinion"):
            o = s["second_opinion"]
            rows.append((f"  vs {o['reference']}", "", _cell(o["tilt_rmse_deg"], 2), _cell(o["yaw_rmse_deg"], 2),
                         "-", "-", "-", "-", "-"))
        if s.get("baseline"):
            b = s["baseline"]
            rows.append((f"  {b['filter']}", "marg", _cell(b["tilt_rmse_deg"], 2), _cell(b["yaw_rmse_deg"], 2),
                         "-", "-", "-", "-", "-"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    lines = ["  ".join(c.ljust(w) if i < 2 else c.rjust(w) for i, (c, w) in enumerate(zip(r, widths))) for r in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines) + (
        "\n(RMSE against the onboard estimate; yaw and position after removing a constant offset;"
        " 'vs': the same filter against the second opinion; madgwick: the baseline on the same samples and rows)")


def describe_log(log: LogData) -> str:
    """A few lines on what the reader found in the log."""
    from vehicle_sim.samples import BaroSample, FlowSample, GpsSample, ImuSample, MagSample, RangeSample

    kinds = {"imu": ImuSample, "mag": MagSample, "baro": BaroSample, "gps": GpsSample,
             "flow": FlowSample, "range": RangeSample}
    first, last = log.imu_span_s
    name = {"ulog": "PX4 ULog", "dataflash": "ArduPilot DataFlash"}[log.log_format]
    lines = [
        f"log: {Path(log.path).name} ({name}), {last - first:.1f} s of IMU data"
        f" ({first:.3f} to {last:.3f} s on the log's clock)",
        "sensors: " + "; ".join(
            f"{kind} {src} ({log.count(kinds[kind])})" for kind, src in log.sources.items()
        ),
        f"gps delay: {log.gps_delay_s * 1000:.0f} ms ({log.gps_delay_source})",
    ]
    if log.first_fix is not None:
        f = log.first_fix
        lines.append(f"first 3D fix: {f.lat_deg:.7f}, {f.lon_deg:.7f}, {f.alt_amsl_m:.1f} m at {f.t_s:.3f} s")
    else:
        lines.append("no 3D GPS fix: declination 0")
    if log.absent:
        lines.append("absent: " + "; ".join(f"{kind} ({why})" for kind, why in log.absent.items()))
    onboard = f"{log.onboard.reference} from {log.onboard.source}" if log.onboard.source else ""
    if log.second_opinion is not None:
        onboard += f"; second opinion {log.second_opinion.reference}"
    lines.append(f"onboard estimate: {onboard or 'none in the log (no comparison)'}")
    if log.gps_accuracy:
        lines.append(f"gps accuracy: {log.gps_accuracy}")
    lines.extend(f"warning: {w}" for w in log.warnings)
    return "\n".join(lines)
