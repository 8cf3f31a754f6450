"""GPS position and velocity (docs/estimator.md 3.3).

Model p_gps = p(t_pps) + n_p, v_gps = v(t_pps) + n_v; the caller (``delay.py``)
puts the filter at the fix's PPS time first. Noise is the receiver's
eph/epv/sacc floored at ``gps_pos_noise_min_m`` / ``gps_vel_noise_min_mps``;
horizontally only eph's white part, since the filter runs relative to the
receiver's slow bias (``datum.py``). ``gps_updates_attitude=False`` zeroes the
attitude rows of the gain (consider update).
Horizontal position, down position and velocity are gated separately (5 sigma):
all pass -> one 6-dim update; only the down position fails -> the horizontal
position (and velocity) alone, so a bad height never costs a good horizontal fix;
horizontal position fails -> a GPS glitch (position rejected, velocity alone if it
passes). A down position rejected for ``gps_height_reset_s`` while the baro agrees
with it against the estimate (or for ``gps_reset_timeout_s`` alone) resets the
height to the fix: the estimate gives way to two sensors that agree.
A reset after a long rejection (horizontal, or the height alone) also needs the
GPS consistent with itself and with the IMU over the rejection window
(``reset_inconsistency``), so a GPS that jumped is never followed (issue #21 item 10).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vehicle_sim import geodesy
from vehicle_sim.nav.aiding.common import AidingSource, AidStatus, finish, skipped, test_ratios, try_fuse
from vehicle_sim.nav import state as st
from vehicle_sim.nav.config import NavConfig
from vehicle_sim.nav.core import FilterCore, covariance15, set_covariance15
from vehicle_sim.nav.datum import gps_white_std_m
from vehicle_sim.nav.ins import (
    SENSOR_GPS_P, SENSOR_GPS_PH, SENSOR_GPS_PH_V, SENSOR_GPS_PV, SENSOR_GPS_V, UpdateCandidate, factor_ok,
)
from vehicle_sim.samples import GpsSample

_NO_PAR = np.zeros(1)


@dataclass(frozen=True, slots=True)
class GpsObservation:
    """A quality-checked GPS fix in the navigation frame.

    Attributes:
        t_pps_s: time of validity, s. pos_ned_m, vel_ned_mps: (3,) each.
        pos_std_m, vel_std_mps: 1-sigma noise per axis (3,) each.
    """

    t_pps_s: float
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    pos_std_m: np.ndarray
    vel_std_mps: np.ndarray


def quality_reason(s: GpsSample, cfg: NavConfig) -> str | None:
    """Why a fix fails the quality checks (4.6), or None when it passes."""
    if s.fix_type < cfg.gps_min_fix_type:
        return f"gps: fix type {s.fix_type} < {cfg.gps_min_fix_type}"
    if s.satellites < cfg.gps_min_sats:
        return f"gps: {s.satellites} satellites < {cfg.gps_min_sats}"
    if s.eph_m > cfg.gps_max_eph_m:
        return f"gps: eph {s.eph_m:.1f} m > {cfg.gps_max_eph_m}"
    if s.sacc_mps > cfg.gps_max_sacc_mps:
        return f"gps: sacc {s.sacc_mps:.2f} m/s > {cfg.gps_max_sacc_mps}"
    return None


def observation(s: GpsSample, pos_ned_m: np.ndarray, cfg: NavConfig) -> GpsObservation:
    """Attach the noise model to a fix already converted to NED."""
    ph = gps_white_std_m(s.eph_m, cfg.gps_pos_bias_std_horiz_m, cfg.gps_pos_noise_min_m)
    pv = max(s.epv_m, cfg.gps_pos_noise_min_m)
    v = max(s.sacc_mps, cfg.gps_vel_noise_min_mps)
    return GpsObservation(
        s.t_pps_s, np.asarray(pos_ned_m, dtype=float), np.asarray(s.vel_ned_mps, dtype=float),
        np.array([ph, ph, pv]), np.array([v, v, v]),
    )


def fuse_gps(
    filt, obs: GpsObservation, cfg: NavConfig, t_s: float, prev_p: AidStatus, prev_v: AidStatus
) -> tuple[AidStatus, AidStatus]:
    """Gate and fuse one fix at the filter's current time.

    Returns:
        (position status, velocity status).
    """
    y = np.concatenate([obs.pos_ned_m, obs.vel_ned_mps])
    sigma = np.concatenate([obs.pos_std_m, obs.vel_std_mps])
    mask = None if cfg.gps_updates_attitude else attitude_consider_mask(filt.mode)
    c = filt.candidate(SENSOR_GPS_PV, y, sigma, _NO_PAR, mask)
    if not (factor_ok(c.x, c.cov) and np.isfinite(c.nis)):
        return (skipped(prev_p, obs.pos_ned_m, obs.pos_std_m**2, "gps: non-finite update skipped"),
                skipped(prev_v, obs.vel_ned_mps, obs.vel_std_mps**2, "gps: non-finite update skipped"))
    tr = np.concatenate([test_ratios(c, cfg.gps_pos_gate_sigma)[:3], test_ratios(c, cfg.gps_vel_gate_sigma)[3:]])
    ph_ok = bool(np.max(tr[:2]) <= 1.0)
    pd_ok = bool(tr[2] <= 1.0)
    p_ok = ph_ok and pd_ok
    v_ok = bool(np.max(tr[3:]) <= 1.0)
    var = sigma * sigma
    if p_ok and v_ok and np.all(c.innovation_var >= var * (1.0 - 1e-9)):
        filt.commit(c)
        sp = finish(_half(c, 0), obs.pos_ned_m, var[:3], tr[:3], True, t_s, prev_p, "gps_p: fused")
        sv = finish(_half(c, 3), obs.vel_ned_mps, var[3:], tr[3:], True, t_s, prev_v, "gps_v: fused")
        return sp, sv
    if ph_ok and not pd_ok:
        return _fuse_without_down(filt, c, obs, y, sigma, var, tr, v_ok, mask, t_s, prev_p, prev_v)
    if p_ok:
        sv = finish(_half(c, 3), obs.vel_ned_mps, var[3:], tr[3:], False, t_s, prev_v,
                    f"gps_v: rejected, test ratio {np.max(tr[3:]):.2f} > 1")
        sp = try_fuse(filt, SENSOR_GPS_P, obs.pos_ned_m, obs.pos_std_m, _NO_PAR, cfg.gps_pos_gate_sigma,
                      t_s, prev_p, "gps_p", gain_map=mask)
        return sp, sv
    sp = finish(_half(c, 0), obs.pos_ned_m, var[:3], tr[:3], False, t_s, prev_p,
                f"gps_p: rejected, test ratio {np.max(tr[:3]):.2f} > 1 (glitch)")
    if v_ok:
        sv = try_fuse(filt, SENSOR_GPS_V, obs.vel_ned_mps, obs.vel_std_mps, _NO_PAR, cfg.gps_vel_gate_sigma,
                      t_s, prev_v, "gps_v", gain_map=mask)
    else:
        sv = finish(_half(c, 3), obs.vel_ned_mps, var[3:], tr[3:], False, t_s, prev_v,
                    f"gps_v: rejected, test ratio {np.max(tr[3:]):.2f} > 1")
    return sp, sv


def _fuse_without_down(
    filt, c: UpdateCandidate, obs: GpsObservation, y: np.ndarray, sigma: np.ndarray, var: np.ndarray,
    tr: np.ndarray, v_ok: bool, mask: np.ndarray | None, t_s: float, prev_p: AidStatus, prev_v: AidStatus,
) -> tuple[AidStatus, AidStatus]:
    """A fix whose down position failed its gate: fuse its horizontal position (and velocity if it passed).

    The components kept passed their gates on the same prior, so the reduced
    update needs no second gate. The position status counts as fused (the
    horizontal part was); its test ratios show the rejected down component.
    """
    keep = [0, 1, 3, 4, 5] if v_ok else [0, 1]
    r = filt.candidate(SENSOR_GPS_PH_V if v_ok else SENSOR_GPS_PH, y[keep], sigma[keep], _NO_PAR, mask)
    if not (factor_ok(r.x, r.cov) and np.isfinite(r.nis)):
        return (skipped(prev_p, obs.pos_ned_m, var[:3], "gps: non-finite update skipped"),
                skipped(prev_v, obs.vel_ned_mps, var[3:], "gps: non-finite update skipped"))
    filt.commit(r)
    sp = finish(_half(c, 0), obs.pos_ned_m, var[:3], tr[:3], True, t_s, prev_p,
                f"gps_p: horizontal fused, down rejected (test ratio {tr[2]:.2f} > 1)")
    v_reason = "gps_v: fused" if v_ok else f"gps_v: rejected, test ratio {np.max(tr[3:]):.2f} > 1"
    sv = finish(_half(c, 3), obs.vel_ned_mps, var[3:], tr[3:], v_ok, t_s, prev_v, v_reason)
    return sp, sv


@dataclass(frozen=True, slots=True)
class FixRecord:
    """One fix as the reset consistency check sees it.

    Attributes:
        t_pps_s: time of validity, s. pos_ned_m, vel_ned_mps: the fix (3,) each.
        est_vel_ned_mps: the filter's velocity at that time, before the fix (3,): the INS.
        horiz_fused, down_fused: whether its horizontal / down position was fused.
    """

    t_pps_s: float
    pos_ned_m: np.ndarray
    vel_ned_mps: np.ndarray
    est_vel_ned_mps: np.ndarray
    horiz_fused: bool
    down_fused: bool


def reset_inconsistency(records: list[FixRecord], axes: slice, cfg: NavConfig) -> str | None:
    """Why a reset onto the newest fix would follow a GPS jump, or None when the GPS can be trusted.

    The window runs from the last fix whose position (on ``axes``) was fused, or
    from the first fix after a gap longer than ``gps_reset_max_gap_s`` (after an
    outage nothing joins the old fixes to the new ones), to the newest fix. Over it
    the fixes' displacement must match their own velocity, integrated (the GPS is
    consistent with itself), and the INS velocity, integrated (it is consistent
    with the IMU), within ``gps_reset_consistency_m`` plus
    ``gps_reset_consistency_mps`` per second of window. A jump fails both: its
    step is in the displacement and in neither velocity. A wrong estimate with a
    right GPS passes: its velocity is right even where its position is not.
    """
    start = len(records) - 1
    while start > 0:
        prev, cur = records[start - 1], records[start]
        if cur.t_pps_s - prev.t_pps_s > cfg.gps_reset_max_gap_s:
            break
        start -= 1
        if prev.down_fused if axes.start == 2 else prev.horiz_fused:
            break
    w = records[start:]
    if len(w) < 2:
        return None
    t = np.array([r.t_pps_s for r in w])
    dt = np.diff(t)[:, None]
    moved = w[-1].pos_ned_m[axes] - w[0].pos_ned_m[axes]
    tol = cfg.gps_reset_consistency_m + cfg.gps_reset_consistency_mps * float(t[-1] - t[0])
    for name, vel in (("their own velocity", np.array([r.vel_ned_mps[axes] for r in w])),
                      ("the INS", np.array([r.est_vel_ned_mps[axes] for r in w]))):
        travelled = np.sum(0.5 * (vel[1:] + vel[:-1]) * dt, axis=0)
        off = float(np.linalg.norm(moved - travelled))
        if off > tol:
            return (f"gps: reset refused, the fixes moved {off:.1f} m more than {name} over"
                    f" {t[-1] - t[0]:.1f} s (> {tol:.1f} m: a jump)")
    return None


def attitude_consider_mask(mode: int) -> np.ndarray:
    """Gain map (diagonal) with zeros on the attitude rows of the error space of ``mode``."""
    mask = np.ones(st.n_err(mode))
    mask[st.err_blocks(mode)["att"]] = 0.0
    return np.diag(mask)


def _half(c: UpdateCandidate, start: int) -> UpdateCandidate:
    """The position (start 0) or velocity (start 3) rows of a 6-dim candidate."""
    return UpdateCandidate(c.innovation[start : start + 3], c.innovation_var[start : start + 3], c.nis, c.x, c.cov)


class GpsAiding(AidingSource):
    """GPS: the origin, the quality checks, position/velocity fusion and the reset after a long glitch.

    Starting conditions: the fix passes the quality checks ``gps_origin_checks``
    times in a row (the origin is set then). Continuing conditions: each fix
    passes them. A position rejected for ``gps_reset_timeout_s`` resets position
    and velocity to the fix (4.5).
    """

    def __init__(self, board: dict[str, AidStatus], cfg: NavConfig) -> None:
        super().__init__("gps_p", board, cfg)
        self.origin: geodesy.Home | None = None
        self._origin_passes = 0
        self._reject_since_s: float | None = None
        self._down_reject_since_s: float | None = None
        self._records: list[FixRecord] = []  # recent fixes, in time order (reset consistency)
        self._max_records = 64 + int(20.0 * cfg.gps_reset_timeout_s)  # the reset window at 20 Hz

    @property
    def vel_status(self) -> AidStatus:
        """The velocity half's latest verdict."""
        return self._board["gps_v"]

    @vel_status.setter
    def vel_status(self, value: AidStatus) -> None:
        self._board["gps_v"] = value

    def continuing_conditions_passing(self, s: GpsSample) -> bool:
        """The fix passes the quality checks (else the status says which failed)."""
        bad = quality_reason(s, self.cfg)
        if bad is not None:
            self._origin_passes = 0
            self.status = skipped(self.status, np.zeros(3), np.zeros(3), bad)
        return bad is None

    def starting_conditions_passing(self) -> bool:
        """For a good fix before the origin: True when it completes ``gps_origin_checks`` in a row.

        That fix becomes the origin (``set_origin``); it is not fused.
        """
        self._origin_passes += 1
        return self._origin_passes >= self.cfg.gps_origin_checks

    def set_origin(self, s: GpsSample) -> float:
        """Take this fix as the NED origin; returns the declination there, rad."""
        self.origin = geodesy.Home(s.lat_deg, s.lon_deg, s.alt_amsl_m, self.cfg.field_date)
        field = geodesy.magnetic_field(s.lat_deg, s.lon_deg, s.alt_amsl_m, self.cfg.field_date)
        return math.radians(field.declination_deg)

    def observe(self, s: GpsSample) -> GpsObservation:
        """The fix in the navigation frame with its noise."""
        pos = geodesy.geodetic_to_ned(s.lat_deg, s.lon_deg, s.alt_amsl_m, self.origin)
        return observation(s, pos, self.cfg)

    def skip(self, obs: GpsObservation, reason: str) -> None:
        """A fix not tried."""
        self.status = skipped(self.status, obs.pos_ned_m, obs.pos_std_m**2, reason)

    def fuse(self, filt: FilterCore, obs: GpsObservation, t_s: float) -> None:
        """Gate and fuse one fix at the filter's current time (also in GPS replays)."""
        est_vel = filt.x[st.VEL].copy()
        self.status, self.vel_status = fuse_gps(filt, obs, self.cfg, t_s, self.status, self.vel_status)
        p = self.status
        rec = FixRecord(obs.t_pps_s, obs.pos_ned_m, obs.vel_ned_mps, est_vel, p.fused,
                        p.fused and p.test_ratio.size == 3 and p.test_ratio[2] <= 1.0)
        r = self._records
        i = len(r) - 1
        while i >= 0 and r[i].t_pps_s > obs.t_pps_s:
            i -= 1
        if i >= 0 and r[i].t_pps_s == obs.t_pps_s:  # a replay fuses it again: keep the latest verdict
            r[i] = rec
        else:
            r.insert(i + 1, rec)
            if len(r) > self._max_records:
                del r[0]

    def reset_due(self, t_s: float) -> bool:
        """True when the position has been rejected for longer than ``gps_reset_timeout_s``
        and the GPS is consistent with itself and the IMU over that window (``reset_inconsistency``)."""
        if not self.status.rejected:
            self._reject_since_s = None
            return False
        if self._reject_since_s is None:
            self._reject_since_s = t_s
            return False
        if t_s - self._reject_since_s > self.cfg.gps_reset_timeout_s:
            if self._refused(slice(0, 2)):
                return False
            self._reject_since_s = None
            return True
        return False

    def _refused(self, axes: slice) -> bool:
        """The reset onto the newest fix is refused (the status says why)."""
        why = reset_inconsistency(self._records, axes, self.cfg)
        if why is not None:
            p = self.status
            self.status = AidStatus(p.observation, p.observation_var, p.innovation, p.innovation_var,
                                    p.test_ratio, p.fused, p.rejected, p.t_last_fuse_s, why, p.nis)
        return why is not None

    def height_reset_due(self, t_s: float, baro_agrees: bool) -> bool:
        """True when the down position alone has been rejected long enough to reset the height.

        Long enough: ``gps_height_reset_s`` when the baro agrees with the fix against the
        estimate, else ``gps_reset_timeout_s``.
        """
        p = self.status
        if not (p.fused and p.test_ratio.size == 3 and p.test_ratio[2] > 1.0):
            self._down_reject_since_s = None
            return False
        if self._down_reject_since_s is None:
            self._down_reject_since_s = t_s
        waited = t_s - self._down_reject_since_s
        if baro_agrees and waited >= self.cfg.gps_height_reset_s:
            self._down_reject_since_s = None
            return True
        if waited > self.cfg.gps_reset_timeout_s and not self._refused(slice(2, 3)):
            self._down_reject_since_s = None
            return True
        return False

    def reset_height(self, filt: FilterCore, obs: GpsObservation, s: GpsSample, t_now_s: float) -> float:
        """Reset the down position and velocity to a fix, propagated over its lag.

        Returns:
            The change of the down position, m.
        """
        lag = max(0.0, t_now_s - s.t_pps_s)
        x = filt.x.copy()
        old_down = float(x[st.I_POS + 2])
        x[st.I_POS + 2] = obs.pos_ned_m[2] + obs.vel_ned_mps[2] * lag
        x[st.I_VEL + 2] = obs.vel_ned_mps[2]
        filt.x = x
        P = covariance15(filt)
        rows = [st.E_POS.start + 2, st.E_VEL.start + 2]
        P[rows, :] = 0.0
        P[:, rows] = 0.0
        P[rows[0], rows[0]] = max(s.epv_m, self.cfg.gps_pos_noise_min_m) ** 2
        P[rows[1], rows[1]] = max(s.sacc_mps, self.cfg.gps_vel_noise_min_mps) ** 2
        set_covariance15(filt, P)
        p = self.status
        self.status = skipped(p, p.observation, p.observation_var, "gps: height reset (down rejected)")
        return float(x[st.I_POS + 2]) - old_down

    def reset(self, filt: FilterCore, pos: np.ndarray, vel: np.ndarray, s: GpsSample, t_now_s: float,
              why: str) -> float:
        """Reset position and velocity to a fix (4.5), propagated over its lag.

        Returns:
            The change of the down position, m (what moved with it must follow).
        """
        lag = max(0.0, t_now_s - s.t_pps_s)
        x = filt.x.copy()
        old_down = float(x[st.I_POS + 2])
        x[st.POS] = pos + vel * lag
        x[st.VEL] = vel
        filt.x = x
        P = covariance15(filt)
        pv_rows = slice(st.E_POS.start, st.E_VEL.stop)
        P[pv_rows, :] = 0.0
        P[:, pv_rows] = 0.0
        ph = max(s.eph_m, self.cfg.gps_pos_noise_min_m)
        pv = max(s.epv_m, self.cfg.gps_pos_noise_min_m)
        sv = max(s.sacc_mps, self.cfg.gps_vel_noise_min_mps)
        P[pv_rows, pv_rows] = np.diag([ph, ph, pv, sv, sv, sv]) ** 2
        set_covariance15(filt, P)
        self.status = skipped(self.status, pos, np.array([ph, ph, pv]) ** 2, f"gps: reset ({why})")
        return float(x[st.I_POS + 2]) - old_down
