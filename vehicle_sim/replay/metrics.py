"""Compare a replayed estimate with the autopilot's own onboard estimate.

Metrics (all RMSE over the rows where both estimates are valid):

- tilt: the angle between the two estimates' body-frame gravity directions,
  so a yaw difference does not count;
- yaw: the heading difference after removing its constant (circular-mean)
  offset, e.g. a different declination;
- horizontal / vertical position: after removing the constant offset, since
  the two filters need not share an origin (the onboard one is not always
  logged);
- velocity: the 3-D difference, no offset removed.

The onboard estimate is interpolated at the replay's row times (normalised
linear interpolation for the quaternion); gaps over 1 s are not bridged.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vehicle_sim.replay.logdata import OnboardEstimate, interp_columns
from vehicle_sim.replay.run import ReplayResult

_MAX_GAP_S = 1.0


@dataclass(frozen=True, slots=True)
class Comparison:
    """Replay versus onboard estimate; NaN where the two never overlap.

    Attributes:
        tilt_rmse_deg: roll/pitch (gravity direction) error RMSE, degrees.
        yaw_rmse_deg: heading error RMSE after removing `yaw_offset_deg`, degrees.
        yaw_offset_deg: the constant heading offset removed (replay - onboard), degrees.
        hpos_rmse_m: horizontal position error RMSE after removing the mean offset, m.
        vpos_rmse_m: vertical position error RMSE after removing the mean offset, m.
        vel_rmse_mps: 3-D velocity error RMSE, m/s.
        n_attitude, n_position, n_velocity: rows compared for each.
    """

    tilt_rmse_deg: float
    yaw_rmse_deg: float
    yaw_offset_deg: float
    hpos_rmse_m: float
    vpos_rmse_m: float
    vel_rmse_mps: float
    n_attitude: int
    n_position: int
    n_velocity: int


def interp_quaternions(t_s: np.ndarray, tp_s: np.ndarray, q_wxyz: np.ndarray) -> np.ndarray:
    """Normalised linear interpolation of unit quaternions at `t_s`; NaN outside or across gaps.

    Args:
        t_s: query times, s, shape (N,).
        tp_s: sample times, increasing, s, shape (M,).
        q_wxyz: samples, shape (M, 4).

    Returns:
        Unit quaternions, shape (N, 4).
    """
    out = np.full((t_s.size, 4), np.nan)
    if tp_s.size < 2:
        return out
    idx = np.clip(np.searchsorted(tp_s, t_s), 1, tp_s.size - 1)
    q0, q1 = q_wxyz[idx - 1], q_wxyz[idx]
    # q and -q are the same attitude: interpolate along the short way
    q1 = np.where(np.sum(q0 * q1, axis=1, keepdims=True) < 0.0, -q1, q1)
    t0, t1 = tp_s[idx - 1], tp_s[idx]
    w = np.clip((t_s - t0) / np.where(t1 > t0, t1 - t0, 1.0), 0.0, 1.0)[:, None]
    q = q0 * (1.0 - w) + q1 * w
    with np.errstate(invalid="ignore", divide="ignore"):
        q = q / np.linalg.norm(q, axis=1, keepdims=True)
    inside = (t_s >= tp_s[0]) & (t_s <= tp_s[-1]) & (t1 - t0 <= _MAX_GAP_S)
    out[inside] = q[inside]
    return out


def body_down_axis(q_wxyz: np.ndarray) -> np.ndarray:
    """The NED down direction expressed in the body frame (the third row of C_b^n), (N, 3)."""
    w, x, y, z = q_wxyz.T
    return np.column_stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)])


def yaw_rad(q_wxyz: np.ndarray) -> np.ndarray:
    """ZYX yaw of body FRD -> NED quaternions, rad, (N,)."""
    w, x, y, z = q_wxyz.T
    return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


def tilt_error_rad(q_a: np.ndarray, q_b: np.ndarray) -> np.ndarray:
    """Angle between the gravity directions two attitudes put in the body frame, rad, (N,)."""
    a, b = body_down_axis(q_a), body_down_axis(q_b)
    return np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1))


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(x))) if x.size else float("nan")


def attitude_rmse(t_s: np.ndarray, q_wxyz: np.ndarray, onboard: OnboardEstimate,
                  heading_known: np.ndarray | None = None) -> tuple[float, float, float, int]:
    """Tilt and yaw (constant offset removed) RMSE of an attitude history against the onboard one.

    Args:
        t_s: row times, s, (N,). q_wxyz: attitudes, (N, 4); NaN rows are skipped.
        onboard: the reference.
        heading_known: rows whose yaw is an estimate (N,) (a tilt-only alignment's placeholder
            yaw is not scored); None: every row with an attitude.

    Returns:
        (tilt_deg, yaw_deg, yaw_offset_deg, rows compared); NaN when none overlap.
    """
    q_ref = interp_quaternions(t_s, onboard.t_s, onboard.q_wxyz)
    att = np.all(np.isfinite(q_wxyz), axis=1) & np.all(np.isfinite(q_ref), axis=1)
    tilt = tilt_error_rad(q_wxyz[att], q_ref[att])
    hdg = att if heading_known is None else att & heading_known
    dyaw = _wrap(yaw_rad(q_wxyz[hdg]) - yaw_rad(q_ref[hdg]))
    offset = float(np.arctan2(np.mean(np.sin(dyaw)), np.mean(np.cos(dyaw)))) if dyaw.size else np.nan
    yaw_resid = _wrap(dyaw - offset)
    return (float(np.degrees(_rms(tilt**2))), float(np.degrees(_rms(yaw_resid**2))),
            float(np.degrees(offset)), int(att.sum()))


def compare(result: ReplayResult, onboard: OnboardEstimate) -> Comparison:
    """RMSE of the replay against the onboard estimate (see the module docstring).

    Args:
        result: the replay.
        onboard: the log's own estimate.

    Returns:
        The metrics; NaN (and count 0) for any part the two do not share.
    """
    t = result.t_s
    tilt_deg, yaw_deg, offset_deg, n_att = attitude_rmse(t, result.q_wxyz, onboard, result.heading_known)
    p_ref = interp_columns(t, onboard.t_s, onboard.pos_ned_m, _MAX_GAP_S)
    v_ref = interp_columns(t, onboard.t_s, onboard.vel_ned_mps, _MAX_GAP_S)

    h = np.all(np.isfinite(result.pos_ned_m[:, :2]), axis=1) & np.all(np.isfinite(p_ref[:, :2]), axis=1)
    eh = result.pos_ned_m[h, :2] - p_ref[h, :2]
    eh = eh - eh.mean(axis=0) if eh.size else eh
    v = np.isfinite(result.pos_ned_m[:, 2]) & np.isfinite(p_ref[:, 2])
    ev = result.pos_ned_m[v, 2] - p_ref[v, 2]
    ev = ev - ev.mean() if ev.size else ev
    vel = np.all(np.isfinite(result.vel_ned_mps), axis=1) & np.all(np.isfinite(v_ref), axis=1)
    evel = result.vel_ned_mps[vel] - v_ref[vel]

    return Comparison(
        tilt_rmse_deg=tilt_deg,
        yaw_rmse_deg=yaw_deg,
        yaw_offset_deg=offset_deg,
        hpos_rmse_m=_rms(np.sum(eh**2, axis=1)),
        vpos_rmse_m=_rms(ev**2),
        vel_rmse_mps=_rms(np.sum(evel**2, axis=1)),
        n_attitude=n_att,
        n_position=int(h.sum()),
        n_velocity=int(vel.sum()),
    )
