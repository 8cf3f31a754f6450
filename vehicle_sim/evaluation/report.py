"""Score one eval run: the JSON object of issue 8 and the table beside the paper's figures.

`score(...)` turns a `SimResult` and the proxy's `Recording` into the report
dict with exactly the documented keys (plus a few extra ones): floats, ints for
counts and the seed, None where a key does not apply. Frames: the estimate and
the mission live in the estimator's NED frame (origin at its first good GPS
fix); truth is moved into it with the recorded origin offset, so "true" figures
are geographic (they include the GPS bias the estimate follows).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehicle_sim.autopilot.mission import MavCmd
from vehicle_sim.autopilot.status import EventKind, LandedState
from vehicle_sim.evaluation import metrics
from vehicle_sim.evaluation.recorder import Recording
from vehicle_sim.evaluation.scenarios import EvalScenario
from vehicle_sim.simulate import SimResult

#: Mission items counted as waypoints (NAV commands).
NAV_COMMANDS = frozenset(c for c in MavCmd if c.name.startswith("NAV_"))
#: Items the track deviation is measured along.
ROUTE_COMMANDS = frozenset({MavCmd.NAV_WAYPOINT, MavCmd.NAV_LOITER_TIME})
#: The aid sources whose rejections are counted, report key -> estimator source.
REJECTION_SOURCES = {"gps": "gps_p", "mag": "mag", "baro": "baro", "flow": "flow"}
#: Seconds a hold must have lasted before it is scored.
HOVER_SETTLE_S = 5.0
#: The yaw error bound of ``yaw_settle_s``, deg.
YAW_SETTLE_BOUND_DEG = 5.0
#: Single-run two-sided 95 % band of a chi2(15) NEES (2.5 % and 97.5 % points).
NEES15_BAND = (6.262, 27.488)


@dataclass(frozen=True, slots=True)
class MissionTrack:
    """The scored part of a mission flight.

    Attributes:
        route_ne_m: (M, 2) planned polyline, estimator frame, m.
        mask: (N,) bool, the samples between starting the first route leg and
            reaching the last route item.
        t_reached_s: item seq -> time it was reached, s.
        lap_time_s: duration of the scored window when the last route item was reached.
    """

    route_ne_m: np.ndarray
    mask: np.ndarray
    t_reached_s: dict[int, float]
    lap_time_s: float | None


def _f(v: float) -> float | None:
    """A float for the JSON, None when it is not finite."""
    v = float(v)
    return v if math.isfinite(v) else None


def _fl(a: np.ndarray) -> list[float | None]:
    return [_f(x) for x in np.asarray(a, float).ravel()]


def truth_in_estimator_frame(pos_world_ned_m: np.ndarray, offset_ned_m: np.ndarray) -> np.ndarray:
    """True positions moved from the world frame into the estimator's, (N, 3) m."""
    return np.asarray(pos_world_ned_m, float) - np.asarray(offset_ned_m, float)


def in_air_mask(result: SimResult) -> np.ndarray:
    """(N,) bool: the autopilot reports the vehicle in the air."""
    return np.asarray(result.setpoints.landed_state) == int(LandedState.IN_AIR)


def hover_figures(result: SimResult, offset_ned_m: np.ndarray) -> tuple[dict | None, dict | None, np.ndarray]:
    """The hold scatter about its setpoint, navigation solution and truth.

    Returns:
        (hover, hover_true, mask): the two key sets (None without a scored hold)
        and the samples scored.
    """
    sp = result.setpoints.pos_sp_ned_m
    mask = metrics.hold_mask(result.t_s, sp, in_air_mask(result), HOVER_SETTLE_S)
    if np.count_nonzero(mask) < 2:
        return None, None, mask
    true_pos = truth_in_estimator_frame(result.truth.pos_ned_m, offset_ned_m)
    zero = np.zeros(3)
    nav = metrics.hover_stats(result.estimate.pos_ned_m[mask] - sp[mask], result.estimate.vel_ned_mps[mask], zero)
    true = metrics.hover_stats(true_pos[mask] - sp[mask], result.truth.vel_ned_mps[mask], zero)
    return ({k: _f(v) for k, v in nav.as_dict().items()}, {k: _f(v) for k, v in true.as_dict().items()}, mask)


def mission_track(result: SimResult) -> MissionTrack | None:
    """The planned route and the samples it is scored over (None without a NAV_WAYPOINT)."""
    items = result.mission
    route_idx = [i for i, it in enumerate(items) if it.command in ROUTE_COMMANDS]
    if not any(items[i].command == MavCmd.NAV_WAYPOINT for i in route_idx):
        return None
    reached: dict[int, float] = {}
    for e in result.events:
        if e.kind == EventKind.ITEM_REACHED and e.seq >= 0 and e.seq not in reached:
            reached[e.seq] = e.t_s
    ned = result.mission_ned_m
    seq = np.asarray(result.setpoints.mission_seq)
    first, last = route_idx[0], route_idx[-1]
    started = np.nonzero(seq >= first)[0]
    t = result.t_s
    vertices = [ned[i, :2] for i in route_idx if np.all(np.isfinite(ned[i, :2]))]
    prev = [i for i in range(first) if items[i].command in NAV_COMMANDS and (items[i].x or items[i].y)]
    if prev and np.all(np.isfinite(ned[prev[-1], :2])):
        vertices.insert(0, ned[prev[-1], :2])
    elif len(started):
        vertices.insert(0, result.estimate.pos_ned_m[started[0], :2])
    if not vertices or not len(started):
        return MissionTrack(np.zeros((0, 2)), np.zeros(len(t), bool), reached, None)
    t0 = t[started[0]]
    t1 = reached.get(last, t[-1])
    mask = (t >= t0) & (t <= t1)
    lap = t1 - t0 if last in reached else None
    return MissionTrack(np.array(vertices), mask, reached, lap)


def mission_figures(result: SimResult, offset_ned_m: np.ndarray) -> dict | None:
    """The mission keys (None without a mission)."""
    items = result.mission
    if not items:
        return None
    track = mission_track(result)
    nav_seqs = {it.seq for it in items if it.command in NAV_COMMANDS}
    reached = {e.seq for e in result.events if e.kind == EventKind.ITEM_REACHED and e.seq in nav_seqs}
    out = {
        # The schema: every number is a float (only the rejected counts are ints).
        "waypoints_total": float(len(nav_seqs)),
        "waypoints_reached": float(len(reached)),
        "mean_track_deviation_m": None,
        "max_track_deviation_m": None,
        "mean_track_deviation_true_m": None,
        "max_track_deviation_true_m": None,
        "lap_time_s": None,
        "landed": result.exit_reason == "landed",
    }
    if track is not None and len(track.route_ne_m) >= 2 and np.count_nonzero(track.mask) >= 2:
        m = track.mask
        true_pos = truth_in_estimator_frame(result.truth.pos_ned_m, offset_ned_m)
        d_nav = metrics.distance_to_polyline(result.estimate.pos_ned_m[m, :2], track.route_ne_m)
        d_true = metrics.distance_to_polyline(true_pos[m, :2], track.route_ne_m)
        out.update(
            mean_track_deviation_m=_f(np.mean(d_nav)),
            max_track_deviation_m=_f(np.max(d_nav)),
            mean_track_deviation_true_m=_f(np.mean(d_true)),
            max_track_deviation_true_m=_f(np.max(d_true)),
            lap_time_s=_f(track.lap_time_s) if track.lap_time_s is not None else None,
        )
    return out


@dataclass(frozen=True, slots=True)
class EstimationErrors:
    """Estimate minus truth at the recorded epochs (K rows), estimator frame.

    Attributes:
        t_s: (K,). pos_m, vel_mps: (K, 3). euler_deg: (K, 3) roll/pitch/yaw
        differences. angle_deg: (K,) rotation angle. err15: (K, 15) the filter's
        error vector (truth minus estimate, dtheta body frame). P15: (K, 15, 15).
    """

    t_s: np.ndarray
    pos_m: np.ndarray
    vel_mps: np.ndarray
    euler_deg: np.ndarray
    angle_deg: np.ndarray
    err15: np.ndarray
    P15: np.ndarray


def estimation_errors(rec: Recording) -> EstimationErrors:
    """The estimation errors of a recording."""
    true_pos = truth_in_estimator_frame(rec.true_pos_ned_m, rec.origin_offset_ned_m)
    dp = rec.pos_ned_m - true_pos
    dv = rec.vel_ned_mps - rec.true_vel_ned_mps
    euler, angle = metrics.attitude_error_deg(rec.q_wxyz, rec.true_q_wxyz)
    dtheta = metrics.attitude_error_rotvec(rec.q_wxyz, rec.true_q_wxyz)
    err15 = np.column_stack([-dp, -dv, dtheta, rec.true_accel_bias_mps2 - rec.accel_bias_mps2,
                             rec.true_gyro_bias_rad_s - rec.gyro_bias_rad_s]) if len(dp) else np.zeros((0, 15))
    return EstimationErrors(rec.t_s, dp, dv, euler, angle, err15, rec.P15)


def yaw_settle_s(t_s: np.ndarray, yaw_error_deg: np.ndarray, bound_deg: float = YAW_SETTLE_BOUND_DEG) -> float:
    """Time from the first epoch until the yaw error stays within `bound_deg` for good, s."""
    outside = np.nonzero(np.abs(yaw_error_deg) > bound_deg)[0]
    if not len(outside):
        return 0.0
    last = outside[-1]
    return float(t_s[last + 1] - t_s[0]) if last + 1 < len(t_s) else math.inf


def estimation_figures(rec: Recording) -> dict:
    """The estimation keys: RMSEs over the whole run after alignment, NEES, raw GPS.

    Extra keys: ``horizontal_rmse_m``, ``yaw_settle_s`` (see `yaw_settle_s`; None
    when the error never settles), ``nees_band_fraction`` (epochs inside
    `NEES15_BAND`), ``nees_dof`` and ``epochs``.
    """
    e = estimation_errors(rec)
    nan3 = [None, None, None]
    out: dict = {
        "position_rmse_m": nan3, "velocity_rmse_mps": nan3, "attitude_rmse_deg": nan3,
        "max_attitude_error_deg": None, "nees_mean": None, "nees_band_fraction": None,
        "gps_raw_position_rmse_m": nan3,
        "horizontal_rmse_m": None, "yaw_settle_s": None, "nees_dof": 15, "epochs": int(len(e.t_s)),
    }
    if len(e.t_s):
        nees = metrics.nees(e.err15, e.P15)
        out.update(
            position_rmse_m=_fl(metrics.rmse(e.pos_m)),
            velocity_rmse_mps=_fl(metrics.rmse(e.vel_mps)),
            attitude_rmse_deg=_fl(metrics.rmse(e.euler_deg)),
            max_attitude_error_deg=_f(np.max(e.angle_deg)),
            nees_mean=_f(np.mean(nees)),
            nees_band_fraction=_f(np.mean((nees > NEES15_BAND[0]) & (nees < NEES15_BAND[1]))),
            horizontal_rmse_m=_f(np.sqrt(np.mean(np.sum(e.pos_m[:, :2] ** 2, axis=1)))),
            yaw_settle_s=_f(yaw_settle_s(e.t_s, e.euler_deg[:, 2])),
        )
    if len(rec.gps_t_pps_s):
        gps_err = rec.gps_pos_ned_m - truth_in_estimator_frame(rec.gps_true_pos_ned_m, rec.origin_offset_ned_m)
        out["gps_raw_position_rmse_m"] = _fl(metrics.rmse(gps_err))
    return out


def fault_figures(scenario: EvalScenario, result: SimResult, rec: Recording) -> dict | None:
    """The fault keys (None when the scenario schedules no fault)."""
    if not scenario.has_faults:
        return None
    drift = None
    outages = scenario.gps_outages_s
    if outages and len(rec.t_s):
        e = estimation_errors(rec)
        horiz = np.hypot(e.pos_m[:, 0], e.pos_m[:, 1])
        drifts = [metrics.outage_drift_m(e.t_s, horiz, a, b) for a, b in outages if np.any((e.t_s >= a) & (e.t_s <= b))]
        drift = _f(max(drifts)) if drifts else None
    rejected = {}
    for key, source in REJECTION_SOURCES.items():
        try:
            rejected[key] = int(np.count_nonzero(result.aid_source(source).rejected))
        except KeyError:
            rejected[key] = 0
    return {"gps_outage_drift_m": drift, "rejected": rejected}


def cost_figures(rec: Recording) -> dict:
    """Median CPU time per time update (IMU sample) and per measurement update, microseconds."""
    imu = rec.update_us.get("imu", np.zeros(0))
    by_source = {k: _f(np.median(rec.update_us[k])) if len(rec.update_us.get(k, ())) else None
                 for k in ("gps", "mag", "baro", "flow")}
    meas = [rec.update_us[k] for k in ("gps", "mag", "baro", "flow") if len(rec.update_us.get(k, ()))]
    return {
        "time_update_median": _f(np.median(imu)) if len(imu) else None,
        "measurement_update_median": _f(np.median(np.concatenate(meas))) if meas else None,
        "measurement_update_median_by_source": by_source,
    }


def score(scenario: EvalScenario, estimator: str, attitude_mode: str, seed: int, result: SimResult,
          rec: Recording, wall_s: float) -> dict:
    """The report object of one run (issue 8's keys, plus a few).

    Args:
        scenario: what was flown.
        estimator: "srcdkf" or "ekf". attitude_mode: "error15" or "additive16".
        seed: the world seed.
        result: the closed-loop histories.
        rec: the estimator proxy's recording.
        wall_s: wall time of the simulation itself, s.
    """
    sim_s = float(result.t_s[-1]) if len(result.t_s) else 0.0
    offset = rec.origin_offset_ned_m
    hover, hover_true = (None, None)
    if scenario.hover:
        hover, hover_true, _ = hover_figures(result, offset)
    return {
        "scenario": scenario.name,
        "world_profile": scenario.world_profile,
        "estimator": estimator,
        "attitude_mode": attitude_mode,
        "seed": int(seed),
        "sim_duration_s": sim_s,
        "wall_s": float(wall_s),
        "realtime_factor": sim_s / wall_s if wall_s > 0 else None,
        "hover": hover,
        "hover_true": hover_true,
        "estimation": estimation_figures(rec),
        "mission": mission_figures(result, offset),
        "faults": fault_figures(scenario, result, rec),
        "estimator_cost_us": cost_figures(rec),
        "description": scenario.description,
        "exit_reason": result.exit_reason,
    }


#: (label, the paper's figure, path into the report) for the printed table.
TABLE_ROWS: tuple[tuple[str, str, tuple[str, ...]], ...] = (
    ("hover north 1σ (m), nav", "0.26", ("hover", "north_1sigma_m")),
    ("hover east 1σ (m), nav", "0.11", ("hover", "east_1sigma_m")),
    ("hover height 1σ (m), nav", "0.05", ("hover", "down_1sigma_m")),
    ("hover max horizontal (m), nav", "< 1", ("hover", "max_horizontal_m")),
    ("hover max speed (m/s), nav", "≤ 1", ("hover", "max_speed_mps")),
    ("hover north 1σ (m), true", "—", ("hover_true", "north_1sigma_m")),
    ("hover east 1σ (m), true", "—", ("hover_true", "east_1sigma_m")),
    ("hover height 1σ (m), true", "—", ("hover_true", "down_1sigma_m")),
    ("hover max horizontal (m), true", "< 3 req.", ("hover_true", "max_horizontal_m")),
    ("waypoints reached", "all", ("mission", "waypoints_reached")),
    ("waypoints total", "—", ("mission", "waypoints_total")),
    ("mean track deviation (m), nav", "0.87", ("mission", "mean_track_deviation_m")),
    ("max track deviation (m), nav", "—", ("mission", "max_track_deviation_m")),
    ("mean track deviation (m), true", "—", ("mission", "mean_track_deviation_true_m")),
    ("max track deviation (m), true", "< 5 req.", ("mission", "max_track_deviation_true_m")),
    ("lap time (s)", "65", ("mission", "lap_time_s")),
    ("position RMSE N (m)", "—", ("estimation", "position_rmse_m", 0)),
    ("position RMSE E (m)", "—", ("estimation", "position_rmse_m", 1)),
    ("position RMSE D (m)", "—", ("estimation", "position_rmse_m", 2)),
    ("raw GPS RMSE N (m)", "—", ("estimation", "gps_raw_position_rmse_m", 0)),
    ("raw GPS RMSE E (m)", "—", ("estimation", "gps_raw_position_rmse_m", 1)),
    ("velocity RMSE N (m/s)", "—", ("estimation", "velocity_rmse_mps", 0)),
    ("velocity RMSE E (m/s)", "—", ("estimation", "velocity_rmse_mps", 1)),
    ("velocity RMSE D (m/s)", "—", ("estimation", "velocity_rmse_mps", 2)),
    ("attitude RMSE roll (°)", "< 3 req.", ("estimation", "attitude_rmse_deg", 0)),
    ("attitude RMSE pitch (°)", "< 3 req.", ("estimation", "attitude_rmse_deg", 1)),
    ("attitude RMSE yaw (°)", "< 3 req.", ("estimation", "attitude_rmse_deg", 2)),
    ("max attitude error (°)", "—", ("estimation", "max_attitude_error_deg")),
    ("yaw within 5° of truth from (s)", "—", ("estimation", "yaw_settle_s")),
    ("NEES mean (15 states; 15 if consistent)", "—", ("estimation", "nees_mean")),
    ("NEES epochs inside the single-run chi2(15) 95 % band", "—", ("estimation", "nees_band_fraction")),
    ("GPS outage drift (m)", "—", ("faults", "gps_outage_drift_m")),
    ("GPS rejected", "—", ("faults", "rejected", "gps")),
    ("mag rejected", "—", ("faults", "rejected", "mag")),
    ("baro rejected", "—", ("faults", "rejected", "baro")),
    ("flow rejected", "—", ("faults", "rejected", "flow")),
    ("time update (µs, median)", "—", ("estimator_cost_us", "time_update_median")),
    ("measurement update (µs, median)", "—", ("estimator_cost_us", "measurement_update_median")),
    ("simulated (s)", "—", ("sim_duration_s",)),
    ("real-time factor", "—", ("realtime_factor",)),
)


def _lookup(report: dict, path: tuple) -> object:
    v: object = report
    for k in path:
        if v is None:
            return None
        v = v[k]  # type: ignore[index]
    return v


def _cell(v: object) -> str:
    if v is None:
        return "–"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, int):
        return str(v)
    return f"{v:.3g}" if abs(float(v)) < 1000 else f"{v:.0f}"  # type: ignore[arg-type]


def _row_cell(path: tuple, v: object) -> str:
    # A yaw error inside the bound from the first epoch settles at 0 s: say it, a bare 0 reads as a bug.
    if path == ("estimation", "yaw_settle_s") and v == 0.0:
        return "the start"
    return _cell(v)


def format_table(reports: list[dict]) -> str:
    """The paper's figures beside ours, one column per run; rows that apply to no run are left out."""
    heads = [f"{r['estimator']}" + ("" if r["attitude_mode"] == "error15" else f"/{r['attitude_mode']}") for r in reports]
    rows = []
    for label, paper, path in TABLE_ROWS:
        values = [_lookup(r, path) for r in reports]
        if all(v is None for v in values):
            continue
        rows.append([label, paper, *(_row_cell(path, v) for v in values)])
    header = ["figure", "paper", *heads]
    widths = [max(len(row[i]) for row in [header, *rows]) for i in range(len(header))]

    def line(cells: list[str]) -> str:
        return "  ".join(c.ljust(widths[0]) if i == 0 else c.rjust(widths[i]) for i, c in enumerate(cells))

    title = f"vehicle-sim eval {reports[0]['scenario']} (seed {reports[0]['seed']}): {reports[0]['description']}"
    out = [title, line(header), line(["-" * w for w in widths])]
    out += [line(r) for r in rows]
    if len(reports) == 2:
        a, b = (_lookup(r, ("estimator_cost_us", "time_update_median")) for r in reports)
        if a and b:
            out.append(f"{heads[0]}/{heads[1]} time-update cost ratio: {a / b:.2f} (paper: SPKF 2-3x EKF)")
    return "\n".join(out)
